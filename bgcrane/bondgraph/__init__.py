"""Bond graphs as first-class objects: elements (:mod:`.core`, :mod:`.two_ports`, and the
moving base's :mod:`.moving_base_field`), bonds and the graph (:mod:`.graph`), the values
their equations run on (:mod:`.arithmetic`), their signal flow (:mod:`.signal_flow`),
causality (SCAP, :mod:`.causality`), the state equations (:mod:`.equations`), their RK4
rollout (:mod:`.rollout`) and compiled form (:mod:`.traced`, :mod:`.compiled`), constraints
by Lagrange multipliers (:mod:`.loops`) and diagrams (:mod:`.diagram`). No machine is built
here: the seed's and the crane's graphs are :mod:`bgcrane.graphs`, the hydraulic chamber
:mod:`bgcrane.hydraulics.chamber`."""

from __future__ import annotations

from bgcrane.bondgraph.arithmetic import Dual, NotTraceable, ops_of
from bgcrane.bondgraph.causality import CausalAnalysis, assign_causality, preferred_input
from bgcrane.bondgraph.compiled import CompiledEquations
from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    C,
    Df,
    Element,
    Env,
    Equation,
    I,
    ICField,
    ModulatedC,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
)
from bgcrane.bondgraph.diagram import draw
from bgcrane.bondgraph.equations import Eliminated, StateEquations, assemble
from bgcrane.bondgraph.graph import Bond, BondGraph, Port
from bgcrane.bondgraph.moving_base_field import BaseMotionSource, MovingBaseICField
from bgcrane.bondgraph.signal_flow import algebraic_loops, build_equations
from bgcrane.bondgraph.two_ports import GY, MGY, MTF, TF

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
