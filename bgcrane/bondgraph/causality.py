"""Sequential causality assignment (SCAP) with preferred integral causality, and its report."""

from __future__ import annotations

from dataclasses import dataclass, field

from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    C,
    Df,
    Element,
    I,
    ICField,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
)
from bgcrane.bondgraph.graph import Bond, BondGraph
from bgcrane.bondgraph.signal_flow import algebraic_loops
from bgcrane.bondgraph.two_ports import MGY, MTF
from bgcrane.errors import CausalityError

__all__ = ["CausalAnalysis", "assign_causality", "preferred_input"]


class _Conflict(Exception):
    def __init__(self, element: Element, why: str):
        self.element = element
        self.why = why
        super().__init__(f"{element.label}: {why}")


def _fixed(element: Element) -> dict[str, str]:
    """Ports whose causality is fixed: port -> the input they must receive."""
    if isinstance(element, Se | MSE | Df):
        return {"": "f"}
    if isinstance(element, Sf | MSF):
        return {"": "e"}
    if isinstance(element, R) and element.fixed_input is not None:
        return {"": element.fixed_input}
    return dict(element.fixed_ports)


def _storage(element: Element) -> dict[str, str]:
    """Storage ports -> the input integral causality gives them."""
    if isinstance(element, C):
        return dict.fromkeys(element.ports, "f")  # a C-field (the winch's wire) has several
    if isinstance(element, I):
        return dict.fromkeys(element.ports, "e")
    if isinstance(element, ICField):
        # 'p' takes effort, 'q' (and a moving base's 'b') flow
        return {port: "e" if port == "p" else "f" for port in element.ports}
    return dict(element.storage_ports)


def preferred_input(element: Element, port: str = "") -> str | None:
    """What a port prefers to receive: 'e' (effort) or 'f' (flow); None if it has no preference.

    Sources and detectors have a fixed input (an Se receives flow, an Sf effort, a Df flow);
    storage ports prefer integral causality (a C, an IC's 'q' port and a port an element
    lists in ``storage_ports`` with 'f' receive flow, an I and an IC's 'p' port receive
    effort); a non-invertible R (or one with a nonlinear resistance law) can only receive flow,
    one with a conductance law only effort; a modulated C and the ports an element lists in
    ``fixed_ports`` receive what they list.
    """
    return {**_storage(element), **_fixed(element)}.get(port)


def _is_fixed(element: Element) -> bool:
    return bool(_fixed(element))


def _is_storage(element: Element) -> bool:
    return bool(_storage(element))


@dataclass
class CausalAnalysis:
    """The causality of a bond graph and its diagnostics.

    Attributes:
        graph: the analysed graph.
        strokes: bond index -> 'head' or 'tail', the end carrying the causal stroke; the element
            at that end receives the effort and returns the flow.
        integral: storage ports in integral causality, as 'name' or 'name.port'.
        derivative: storage ports in derivative causality, likewise.
        arbitrary: R elements and bonds whose causality SCAP had to choose freely (a sign of
            algebraic loops).
        loops: each algebraic loop as the names of the elements whose equations form it
            (junctions included), from the strongly connected parts of the equations.
        steps: the SCAP steps in order: (phase, what, choice).
    """

    graph: BondGraph
    strokes: dict[int, str]
    integral: list[str] = field(default_factory=list)
    derivative: list[str] = field(default_factory=list)
    arbitrary: list[str] = field(default_factory=list)
    loops: list[list[str]] = field(default_factory=list)
    steps: list[tuple[str, str, str]] = field(default_factory=list)

    def receives(self, bond: Bond, element: Element) -> str:
        """'e' if ``element`` receives the effort of ``bond`` (stroke at its end), else 'f'."""
        return "e" if self.strokes[bond.index] == bond.end(element) else "f"

    @property
    def derivative_causality(self) -> list[str]:
        """Names of the elements with a port in derivative causality (empty when none)."""
        return list(dict.fromkeys(d.split(".")[0] for d in self.derivative))

    @property
    def algebraic_loops(self) -> list[str]:
        """Names of the non-junction elements in algebraic loops (empty when none)."""
        names: list[str] = []
        for loop in self.loops:
            els = [
                n
                for n in loop
                if not isinstance(self.graph.elements[n], ZeroJunction | OneJunction)
            ]
            names.extend(els or loop)
        return list(dict.fromkeys(names))

    @property
    def state_names(self) -> list[str]:
        """One label per state: 'name[i]' (IC-field: 'name.q[i]', 'name.p[i]')."""
        names: list[str] = []
        for el in self.graph.storage_elements:
            names.extend(_state_labels(el))
        return names

    @property
    def states(self) -> int:
        """Number of states of the explicit state equations (integral storage and Df)."""
        n = 0
        der = set(self.derivative)
        for el in self.graph.storage_elements:
            if isinstance(el, ICField):
                n += el.dof * ((f"{el.name}.q" not in der) + (f"{el.name}.p" not in der))
            elif not any(k == el.name or k.startswith(f"{el.name}.") for k in der):
                n += el.state_size
        return n

    @property
    def is_integral(self) -> bool:
        """True when no storage port is in derivative causality."""
        return not self.derivative

    def stroke_table(self) -> dict[str, str]:
        """Bond name -> the element (port) at the causal stroke, i.e. receiving the effort."""
        out = {}
        for b in self.graph.bonds:
            out[b.name] = str(b.head if self.strokes[b.index] == "head" else b.tail)
        return out

    def summary(self) -> dict:
        """Name, state count and diagnostics as plain JSON-able data."""
        return {
            "name": self.graph.name,
            "states": self.states,
            "derivative_causality": self.derivative_causality,
            "algebraic_loops": self.algebraic_loops,
            "integral_ports": list(self.integral),
            "derivative_ports": list(self.derivative),
            "arbitrary_choices": list(self.arbitrary),
            "loops": [list(lp) for lp in self.loops],
            "elements": len(self.graph.elements),
            "bonds": len(self.graph.bonds),
        }


def _state_labels(el: Element) -> list[str]:
    if isinstance(el, ICField):
        return [f"{el.name}.q[{i}]" for i in range(el.dof)] + [
            f"{el.name}.p[{i}]" for i in range(el.dof)
        ]
    return [f"{el.name}[{i}]" for i in range(el.state_size)]


class _Scap:
    def __init__(self, graph: BondGraph):
        self.g = graph
        self.assign: dict[int, str] = {}
        self.origin: dict[int, str] = {}
        self.bonds_of = {name: graph.bonds_of(el) for name, el in graph.elements.items()}

    # -- helpers -------------------------------------------------------------------------------
    def recv(self, b: Bond, el: Element) -> str | None:
        s = self.assign.get(b.index)
        if s is None:
            return None
        return "e" if s == b.end(el) else "f"

    def set_recv(self, b: Bond, el: Element, what: str, queue: list[Element]) -> None:
        """Make ``el`` receive ``what`` on ``b``; conflicting with an earlier choice raises."""
        end = b.end(el)
        other = "tail" if end == "head" else "head"
        stroke = end if what == "e" else other
        old = self.assign.get(b.index)
        if old is not None:
            if old != stroke:
                raise _Conflict(el, f"bond {b.name} already has the opposite causality")
            return
        self.assign[b.index] = stroke
        self.origin[b.index] = el.name
        queue.extend([b.head.element, b.tail.element])

    def rule(self, el: Element, queue: list[Element]) -> None:
        bonds = self.bonds_of[el.name]
        if isinstance(el, ZeroJunction | OneJunction):
            strong = "e" if isinstance(el, ZeroJunction) else "f"
            weak = "f" if strong == "e" else "e"
            got = [b for b in bonds if self.recv(b, el) == strong]
            free = [b for b in bonds if self.recv(b, el) is None]
            word = "effort" if strong == "e" else "flow"
            if len(got) > 1:
                raise _Conflict(
                    el,
                    f"{len(got)} bonds ({', '.join(b.name for b in got)}) "
                    f"impose the {word} of this junction",
                )
            if len(got) == 1:
                for b in free:
                    self.set_recv(b, el, weak, queue)
            elif len(free) == 1:
                self.set_recv(free[0], el, strong, queue)
            elif not free:
                raise _Conflict(el, f"no bond imposes the {word} of this junction")
            return
        if isinstance(el, MTF | MGY):
            # A transformer passes one flow and one effort through (opposite kinds in at its
            # ports); a gyrator takes two flows (impedance) or two efforts (admittance).
            same = isinstance(el, MGY)
            ba, bb = self.g.bond_at(el, "a"), self.g.bond_at(el, "b")
            ra, rb = self.recv(ba, el), self.recv(bb, el)

            def other(kind: str) -> str:
                return kind if same else ("e" if kind == "f" else "f")

            if ra is not None and rb is None:
                self.set_recv(bb, el, other(ra), queue)
            elif rb is not None and ra is None:
                self.set_recv(ba, el, other(rb), queue)
            ra, rb = self.recv(ba, el), self.recv(bb, el)
            if ra is not None and rb is not None:
                if (ra == rb) != same:
                    what = "two flows or two efforts" if same else "one flow and one effort"
                    kind = "gyrator" if same else "transformer"
                    raise _Conflict(el, f"a {kind} needs {what} in")
                if ra == "e" and not el.invertible:
                    where = "efforts into both ports" if same else "flow into port b"
                    raise _Conflict(
                        el,
                        f"this causality needs the inverse of its modulus ({where}), "
                        "which it does not allow",
                    )
            return
        for port, what in _fixed(el).items():
            b = self.g.bond_at(el, port)
            if self.recv(b, el) is None:
                self.set_recv(b, el, what, queue)
            elif self.recv(b, el) != what:
                raise _Conflict(
                    el,
                    f"its fixed causality is contradicted by {self.origin.get(b.index)} "
                    f"on bond {b.name}",
                )

    def propagate(self, queue: list[Element]) -> None:
        while queue:
            self.rule(queue.pop(), queue)

    def attempt(self, port_bonds: list[tuple[Bond, Element, str]]) -> bool:
        """Try assignments and propagate; on conflict undo them and return False."""
        saved = dict(self.assign)
        queue: list[Element] = []
        try:
            for b, el, what in port_bonds:
                self.set_recv(b, el, what, queue)
            self.propagate(queue)
        except _Conflict:
            self.assign = saved
            return False
        return True


def assign_causality(graph: BondGraph) -> CausalAnalysis:
    """Run SCAP on ``graph``, preferring integral causality, and diagnose the result.

    Phases (Karnopp, Margolis & Rosenberg): (1) sources, detectors and fixed-causality R's, each
    followed by propagation through junctions and transformers; (2) storage ports, each given
    integral causality and propagated; a choice that leads to a conflict is undone and retried
    later, and when no storage port can take integral causality any more, the next one is given
    derivative causality; (3) R's still free, given resistance causality (an arbitrary choice);
    (4) bonds still free (between junctions), chosen arbitrarily. Algebraic loops are then found
    as the cycles of the equations the causality defines.

    Args:
        graph: a complete bond graph (every port bonded).

    Returns:
        The causal strokes and the diagnostics.

    Raises:
        CausalityError: when the graph admits no consistent causality (e.g. two flow sources
            on one 1-junction), naming the element where the conflict shows.
    """
    graph.check()
    s = _Scap(graph)
    res = CausalAnalysis(graph=graph, strokes={})

    def fail(exc: _Conflict, step: str) -> CausalityError:
        return CausalityError(f"graph {graph.name!r}: no consistent causality while {step}: {exc}")

    # Phase 1: fixed-causality elements.
    for el in graph.elements.values():
        for port, what in _fixed(el).items():
            b = graph.bond_at(el, port)
            try:
                q: list[Element] = []
                s.set_recv(b, el, what, q)
                s.propagate(q)
            except _Conflict as exc:
                raise fail(exc, f"assigning the fixed causality of {el.label}") from None
            res.steps.append(("fixed", f"{el.name}.{port}" if port else el.name, what))

    # Phase 2: storage ports, integral preferred.
    ports = [(el, p) for el in graph.elements.values() for p in _storage(el)]

    def key(el: Element, p: str) -> str:
        return f"{el.name}.{p}" if p else el.name

    pending = list(ports)
    while pending:
        progress = True
        while progress:
            progress = False
            for el, p in list(pending):
                b = graph.bond_at(el, p)
                if s.recv(b, el) is not None:
                    continue
                if s.attempt([(b, el, preferred_input(el, p))]):
                    res.steps.append(("integral", key(el, p), preferred_input(el, p)))
                    progress = True
            # ports settled by propagation drop out
            pending = [(el, p) for el, p in pending if s.recv(graph.bond_at(el, p), el) is None]
        if pending:
            el, p = pending.pop(0)
            b = graph.bond_at(el, p)
            other = "f" if preferred_input(el, p) == "e" else "e"
            if not s.attempt([(b, el, other)]):
                raise CausalityError(
                    f"graph {graph.name!r}: {key(el, p)} can take neither "
                    "integral nor derivative causality"
                )
            res.steps.append(("derivative (forced)", key(el, p), other))

    # Phase 3: free R's.
    for el in graph.elements.values():
        if isinstance(el, R):
            (b,) = s.bonds_of[el.name]
            if s.recv(b, el) is None:
                if not (s.attempt([(b, el, "f")]) or s.attempt([(b, el, "e")])):
                    raise CausalityError(f"graph {graph.name!r}: no causality fits {el.label}")
                res.arbitrary.append(el.name)
                res.steps.append(("arbitrary R", el.name, s.recv(b, el)))

    # Phase 4: free bonds (between junctions and transformers).
    for b in graph.bonds:
        if b.index not in s.assign:
            el = b.head.element
            if not (s.attempt([(b, el, "e")]) or s.attempt([(b, el, "f")])):
                raise CausalityError(f"graph {graph.name!r}: no causality fits bond {b}")
            res.arbitrary.append(b.name)
            res.steps.append(("arbitrary bond", b.name, s.recv(b, el)))

    # Final consistency check of every rule (a junction may be left without its strong bond).
    try:
        for el in graph.elements.values():
            s.rule(el, [])
    except _Conflict as exc:
        raise fail(exc, "checking the final causality") from None

    res.strokes = dict(s.assign)
    for el, p in ports:
        b = graph.bond_at(el, p)
        (res.integral if s.recv(b, el) == preferred_input(el, p) else res.derivative).append(
            key(el, p)
        )

    res.loops = algebraic_loops(graph, res)
    return res
