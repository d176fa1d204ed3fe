"""The signal flow of a causal bond graph: each element's output equation, their order, the
algebraic loops.

Once every bond carries a causal stroke, each element computes some of its bonds' efforts and
flows from the others: one :class:`Equation` per output (:func:`build_equations`). Sorted by
what they read (strongly connected components, Tarjan), they evaluate in order, except where a
component is a cycle without a state in it: an algebraic loop (:func:`algebraic_loops`).

This needs only the graph and the strokes (anything with ``receives(bond, element)``), not how
they were chosen: the causality assignment (:mod:`.causality`) asks it for the loops it
reports, and the state equations (:mod:`.equations`) evaluate what it builds. The order of the
modules is elements and graph (:mod:`.core`, :mod:`.graph`) → signal flow → causality → equations.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from bgcrane.bondgraph.arithmetic import solve
from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    C,
    Df,
    Element,
    Equation,
    I,
    ICField,
    OneJunction,
    R,
    Se,
    Sf,
    Var,
    ZeroJunction,
    _derivative_fn,
    derivative_output,
)
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.two_ports import MGY, MTF


class Strokes(Protocol):
    """Where the causal strokes are (a :class:`~.causality.CausalAnalysis`, for one)."""

    def receives(self, bond: Any, element: Element) -> str:
        """'e' if ``element`` receives the effort of ``bond``, else 'f'."""
        ...


__all__ = [
    "Equation",
    "Strokes",
    "Var",
    "algebraic_loops",
    "build_equations",
    "derivative_output",
]


def _sign(b, el: Element) -> float:
    return 1.0 if b.head.element is el else -1.0


def build_equations(graph: BondGraph, analysis: Strokes) -> tuple[list[Equation], dict]:
    """The output equations of every element under ``analysis``'s causality.

    Returns:
        (equations, state_inputs): state_inputs maps a storage element's name to the list of
        variables its state derivative is made of (a C: its flow, an I: its effort, an IC-field:
        (flow of 'q', effort of 'p'), a Df: its flow).
    """
    eqs: list[Equation] = []
    state_in: dict[str, list[Var]] = {}
    rec = analysis.receives

    for el in graph.elements.values():
        bonds = graph.bonds_of(el)
        name = el.name
        own = getattr(el, "causal_equations", None)
        if own is not None:
            # An element that writes its own equations, (equations, state inputs or None):
            # e.g. moving_base_field.MovingBaseICField, whose outputs read its base port's flow.
            more, reads = own(graph, analysis)
            eqs.extend(more)
            if reads is not None:
                state_in[name] = reads
            continue
        if isinstance(el, ZeroJunction | OneJunction):
            strong = "e" if isinstance(el, ZeroJunction) else "f"
            weak = "f" if strong == "e" else "e"
            (s,) = [b for b in bonds if rec(b, el) == strong]
            others = [b for b in bonds if b is not s]
            for b in others:
                eqs.append(
                    Equation(name, (b.index, strong), [(s.index, strong)], lambda v, env: v[0])
                )
            signs = np.array([_sign(b, el) for b in others])
            ss = _sign(s, el)
            eqs.append(
                Equation(
                    name,
                    (s.index, weak),
                    [(b.index, weak) for b in others],
                    lambda v, env, signs=signs, ss=ss: (
                        -ss * sum(sg * vi for sg, vi in zip(signs, v, strict=True))
                    ),
                )
            )
        elif isinstance(el, MTF | MGY):
            # With M the modulus and k_b the variable at b that a's flow sets (a transformer's
            # flow, a gyrator's effort): k_b = M f_a and e_a = ±Mᵀ (the other variable at b);
            # in the inverse causality the same two relations solved the other way.
            ba, bb = graph.bond_at(el, "a"), graph.bond_at(el, "b")
            sigma = -_sign(ba, el) * _sign(bb, el)
            kb = "e" if isinstance(el, MGY) else "f"
            ob = "f" if kb == "e" else "e"
            if rec(ba, el) == "f":
                pairs = (
                    ((bb.index, kb), (ba.index, "f"), lambda m, x, sg: m @ x),
                    ((ba.index, "e"), (bb.index, ob), lambda m, x, sg: sg * (m.T @ x)),
                )
            else:
                pairs = (
                    ((ba.index, "f"), (bb.index, kb), lambda m, x, sg: solve(m, x)),
                    ((bb.index, ob), (ba.index, "e"),
                     lambda m, x, sg: sg * solve(m.T, x)),
                )  # fmt: skip
            for out_var, in_var, rel in pairs:
                eqs.append(
                    Equation(
                        name,
                        out_var,
                        [in_var],
                        lambda v, env, el=el, rel=rel, sg=sigma: rel(el.matrix(env), v[0], sg),
                    )
                )
        elif isinstance(el, Se | MSE):
            (b,) = bonds
            eqs.append(Equation(name, (b.index, "e"), [], lambda v, env, el=el: el.value(env)))
        elif isinstance(el, Sf | MSF):
            (b,) = bonds
            eqs.append(Equation(name, (b.index, "f"), [], lambda v, env, el=el: el.value(env)))
        elif isinstance(el, Df):
            (b,) = bonds
            eqs.append(Equation(name, (b.index, "e"), [], lambda v, env, d=el.dim: np.zeros(d)))
            state_in[name] = [(b.index, "f")]
        elif isinstance(el, R):
            (b,) = bonds
            if rec(b, el) == "f":
                eqs.append(
                    Equation(
                        name,
                        (b.index, "e"),
                        [(b.index, "f")],
                        lambda v, env, el=el: el.effort(v[0], env),
                    )
                )
            else:
                eqs.append(
                    Equation(
                        name,
                        (b.index, "f"),
                        [(b.index, "e")],
                        lambda v, env, el=el: el.flow(v[0], env),
                    )
                )
        elif isinstance(el, C | I):
            (b,) = bonds
            integral = rec(b, el) == ("f" if isinstance(el, C) else "e")
            out = "e" if isinstance(el, C) else "f"
            if integral:
                fn = (
                    (lambda v, env, el=el: el.effort(env.state(el.name)))
                    if isinstance(el, C)
                    else (lambda v, env, el=el: el.flow(env.state(el.name)))
                )
                eqs.append(Equation(name, (b.index, out), [], fn))
                state_in[name] = [(b.index, "f" if isinstance(el, C) else "e")]
            else:
                eqs.append(
                    Equation(
                        name,
                        (b.index, "f" if out == "e" else "e"),
                        [],
                        _derivative_fn(el),
                        derivative=True,
                    )
                )
        elif isinstance(el, ICField):
            bp, bq = graph.bond_at(el, "p"), graph.bond_at(el, "q")
            if rec(bp, el) == "e":
                eqs.append(
                    Equation(
                        name,
                        (bp.index, "f"),
                        [],
                        lambda v, env, el=el: el.outputs(env)[0],
                    )
                )
            else:
                eqs.append(Equation(name, (bp.index, "e"), [], _derivative_fn(el), derivative=True))
            if rec(bq, el) == "f":
                eqs.append(
                    Equation(
                        name,
                        (bq.index, "e"),
                        [],
                        lambda v, env, el=el: el.outputs(env)[1],
                    )
                )
            else:
                eqs.append(Equation(name, (bq.index, "f"), [], _derivative_fn(el), derivative=True))
            state_in[name] = [(bq.index, "f"), (bp.index, "e")]
    return eqs, state_in


def _components(eqs: list[Equation]) -> list[list[int]]:
    """Strongly connected components of the equations, in evaluation (topological) order."""
    producer = {e.out: i for i, e in enumerate(eqs)}
    succ_of = [[producer[v] for v in e.ins if v in producer] for e in eqs]
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    comps: list[list[int]] = []
    counter = [0]

    def strong(v: int) -> None:
        # iterative Tarjan; edges point from an equation to the equations it reads
        work = [(v, 0)]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        while work:
            node, i = work.pop()
            if i < len(succ_of[node]):
                work.append((node, i + 1))
                w = succ_of[node][i]
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, 0))
                elif w in on_stack:
                    low[node] = min(low[node], index[w])
            else:
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    comps.append(sorted(comp))

    for v in range(len(eqs)):
        if v not in index:
            strong(v)
    return comps  # Tarjan emits dependencies first, which is evaluation order here


def _is_cycle(comp: list[int], eqs: list[Equation]) -> bool:
    if len(comp) > 1:
        return True
    e = eqs[comp[0]]
    return e.out in e.ins


def algebraic_loops(graph: BondGraph, analysis: Strokes) -> list[list[str]]:
    """Each algebraic loop of the causal graph: the names of the elements whose equations form a
    cycle without a state in it (junctions included), in graph order."""
    eqs, _ = build_equations(graph, analysis)
    order = list(graph.elements)
    loops = []
    for comp in _components(eqs):
        if _is_cycle(comp, eqs):
            names = {eqs[i].element for i in comp}
            loops.append([n for n in order if n in names])
    return loops
