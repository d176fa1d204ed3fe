"""The bond graphs of the seed's systems and of the crane, built on :mod:`bgcrane.bondgraph`.

:mod:`.seed` (the seed's figures: pendulum, arm, crane with its IC-field, wire and winch),
:mod:`.moving_base` (them on a moving base, with the base's IC-field of
:mod:`bgcrane.bondgraph.moving_base_field`), :mod:`.hydraulic` (the
cylinders' oil circuit), :mod:`.crane_loops` (the luffing crane with its cylinders as bodies,
closed by multipliers), :mod:`.summary` (their summaries for the JSON results, and their
diagrams). The bond-graph engine below knows none of them.
"""

from __future__ import annotations

from bgcrane.graphs.hydraulic import add_circuit, crane_hydraulic, cylinder_bench
from bgcrane.graphs.moving_base import (
    BASE_GRAPHS_BY_MODEL,
    arm_on_base,
    crane_on_base,
    pendulum_on_base,
    stored_energy,
)
from bgcrane.graphs.seed import (
    GRAPHS_BY_MODEL,
    WIRE_SEMANTICS,
    WireCField,
    add_gravity,
    add_ic_field,
    arm_ic,
    arm_plain,
    crane_ic,
    crane_with_winch,
    crane_with_wire,
    pendulum_actuated,
    pendulum_ic,
    seed_graphs,
)
from bgcrane.graphs.summary import save_diagrams, summaries

__all__ = [
    "BASE_GRAPHS_BY_MODEL",
    "GRAPHS_BY_MODEL",
    "WIRE_SEMANTICS",
    "WireCField",
    "add_circuit",
    "add_gravity",
    "add_ic_field",
    "arm_ic",
    "arm_on_base",
    "arm_plain",
    "crane_hydraulic",
    "crane_ic",
    "crane_on_base",
    "crane_with_winch",
    "crane_with_wire",
    "cylinder_bench",
    "pendulum_actuated",
    "pendulum_ic",
    "pendulum_on_base",
    "save_diagrams",
    "seed_graphs",
    "stored_energy",
    "summaries",
]
