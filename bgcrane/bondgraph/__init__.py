"""Bond graphs as first-class objects: elements (:mod:`.core`, and the moving
base's :mod:`.moving_base_field`), their signal flow, causality
(SCAP, :mod:`.causality`), the state equations and their compiled form (:mod:`.equations`),
constraints by Lagrange multipliers (:mod:`.loops`) and diagrams (:mod:`.diagram`). No
machine is built here: the seed's and the crane's graphs are :mod:`bgcrane.graphs`."""

from __future__ import annotations

from bgcrane.bondgraph.causality import CausalAnalysis, assign_causality, preferred_input
from bgcrane.bondgraph.core import (
    GY,
    MGY,
    MSE,
    MSF,
    MTF,
    TF,
    Bond,
    BondGraph,
    C,
    Chamber,
    Df,
    Dual,
    Element,
    Env,
    I,
    ICField,
    ModulatedC,
    NotTraceable,
    OneJunction,
    Port,
    R,
    Se,
    Sf,
    ZeroJunction,
    ops_of,
)
from bgcrane.bondgraph.diagram import draw
from bgcrane.bondgraph.equations import (
    CompiledEquations,
    Eliminated,
    Equation,
    StateEquations,
    algebraic_loops,
    assemble,
    build_equations,
)
from bgcrane.bondgraph.moving_base_field import BaseMotionSource, MovingBaseICField

__all__ = [
    "GY",
    "MGY",
    "MSE",
    "MSF",
    "MTF",
    "TF",
    "BaseMotionSource",
    "Bond",
    "BondGraph",
    "C",
    "CausalAnalysis",
    "Chamber",
    "CompiledEquations",
    "Df",
    "Dual",
    "Element",
    "Eliminated",
    "Env",
    "Equation",
    "I",
    "ICField",
    "ModulatedC",
    "MovingBaseICField",
    "NotTraceable",
    "OneJunction",
    "Port",
    "R",
    "Se",
    "Sf",
    "StateEquations",
    "ZeroJunction",
    "algebraic_loops",
    "assemble",
    "assign_causality",
    "build_equations",
    "draw",
    "ops_of",
    "preferred_input",
]
