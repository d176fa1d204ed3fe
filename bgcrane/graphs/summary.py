"""Per-model summaries of the seed bond graphs, for the JSON results of ``validate``."""

from __future__ import annotations

from typing import Any

from bgcrane.bondgraph.causality import assign_causality
from bgcrane.graphs.seed import seed_graphs

__all__ = ["summaries"]


def summaries(model_name: str, *, model: Any = None, extra=()) -> list[dict]:
    """One entry per seed bond graph of a shipped model, with its causality diagnostics.

    Args:
        model_name: 'pendulum', 'arm' or 'crane'.
        model: the loaded Model (default ``bgcrane.load(model_name)``).
        extra: more graphs to summarize after the seed's (e.g. the model on a moving base,
            :data:`bgcrane.bondgraph.BASE_GRAPHS_BY_MODEL`).

    Returns:
        A list of dicts with the keys ``name`` (str), ``states`` (int, the number of states of
        the explicit equations), ``derivative_causality`` (names of the elements in derivative
        causality, empty when none), ``algebraic_loops`` (names of the elements in algebraic
        loops, empty when none), and extras: ``description``, ``integral_ports``,
        ``derivative_ports``, ``arbitrary_choices``, ``loops``, ``elements``, ``bonds``,
        ``strokes`` (bond name -> the port at its causal stroke).
    """
    out = []
    for g in [*seed_graphs(model_name, model), *extra]:
        a = assign_causality(g)
        d = a.summary()
        d["description"] = g.description
        d["strokes"] = a.stroke_table()
        out.append(d)
    return out
