"""Bonds and the bond graph: :class:`Port` (one end of a bond), :class:`Bond` (a power bond)
and :class:`BondGraph` (named elements joined by bonds, and its structural check)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from bgcrane.bondgraph.core import Element, _Junction
from bgcrane.errors import InputError, ModelStructureError

__all__ = ["Bond", "BondGraph", "Port"]


@dataclass(frozen=True)
class Port:
    """One end of a bond: an element and the name of its port ('' for one-ports/junctions)."""

    element: Element
    name: str = ""

    def __str__(self) -> str:
        return f"{self.element.name}.{self.name}" if self.name else self.element.name


@dataclass(eq=False)
class Bond:
    """A power bond; the half-arrow points from ``tail`` to ``head`` (positive power).

    Attributes:
        index: position in the graph's bond list.
        name: bond name (default 'b<index>').
        tail: the port power leaves.
        head: the port power enters.
        dim: dimension of the (multi)bond.
    """

    index: int
    name: str
    tail: Port
    head: Port
    dim: int
    meta: dict = field(default_factory=dict)

    def __str__(self) -> str:
        return f"{self.name}: {self.tail} -> {self.head}"

    def end(self, element: Element) -> str:
        """'head' or 'tail': the end of this bond that is at ``element``."""
        if self.head.element is element:
            return "head"
        if self.tail.element is element:
            return "tail"
        raise InputError("element", f"an end of bond {self.name}", element.name)

    def port_at(self, element: Element) -> Port:
        """The port of this bond at ``element``."""
        return self.head if self.end(element) == "head" else self.tail


class BondGraph:
    """A bond graph: named elements joined by power bonds.

    Args:
        name: the graph's name (used in reports and file names).
        description: one line saying what it models (e.g. the seed figure).

    Example:
        >>> g = BondGraph("rc")
        >>> j = g.add(OneJunction("1"))
        >>> _ = g.connect(g.add(Se("u", 1.0)), j)
        >>> _ = g.connect(j, g.add(R("R", 2.0)))
    """

    def __init__(self, name: str, *, description: str = ""):
        self.name = name
        self.description = description
        self.elements: dict[str, Element] = {}
        self.bonds: list[Bond] = []
        self.positions: dict[str, tuple[float, float]] = {}

    def add(self, element: Element, *, at: tuple[float, float] | None = None) -> Any:
        """Add ``element`` (drawn at ``at`` = (x, y) in a diagram) and return it."""
        if not isinstance(element, Element):
            raise InputError("element", "a bond-graph Element", type(element).__name__)
        if element.name in self.elements:
            raise InputError("element", "a name not yet in the graph", element.name)
        self.elements[element.name] = element
        if at is not None:
            self.positions[element.name] = (float(at[0]), float(at[1]))
        return element

    def _port(self, end: Any, which: str) -> Port:
        el, pname = end if isinstance(end, tuple) else (end, "")
        if isinstance(el, str):
            el = self.elements.get(el)
        if el is None or self.elements.get(el.name) is not el:
            raise InputError(which, "an element of this graph", end)
        if isinstance(el, _Junction):
            if pname:
                raise InputError(which, "a junction without a port name", end)
            return Port(el, "")
        if pname not in el.ports:
            raise InputError(which, f"a port of {el.name} among {sorted(el.ports)}", pname)
        if any(
            str(b.tail) == str(Port(el, pname)) or str(b.head) == str(Port(el, pname))
            for b in self.bonds
        ):
            raise InputError(which, "a port not yet bonded", str(Port(el, pname)))
        return Port(el, pname)

    def connect(self, tail: Any, head: Any, *, name: str | None = None) -> Bond:
        """Add a bond with power from ``tail`` to ``head`` and return it.

        Args:
            tail: an element (or its name), or (element, port name) for a multi-port element
                ('a'/'b' of an MTF, 'p'/'q' of an IC-field).
            head: likewise.
            name: bond name; default 'b<index>'.
        """
        t = self._port(tail, "tail")
        h = self._port(head, "head")
        dims = {p.element.ports[p.name] for p in (t, h) if not isinstance(p.element, _Junction)}
        if len(dims) > 1:
            raise ModelStructureError(
                self.name,
                f"bond {t} -> {h} joins ports of different dimensions",
                value=sorted(dims),
            )
        if not dims:
            dims = {self._junction_dim(t.element) or self._junction_dim(h.element) or 1}
        dim = dims.pop()
        for p in (t, h):
            if isinstance(p.element, _Junction):
                jd = self._junction_dim(p.element)
                if jd is not None and jd != dim:
                    raise ModelStructureError(
                        self.name,
                        f"junction {p.element.name} has bonds "
                        f"of dimension {jd}; cannot add one of {dim}",
                        element=p.element.name,
                        value=dim,
                    )
        bond = Bond(len(self.bonds), name or f"b{len(self.bonds)}", t, h, dim)
        if any(b.name == bond.name for b in self.bonds):
            raise InputError("name", "a bond name not yet used", bond.name)
        self.bonds.append(bond)
        return bond

    def _junction_dim(self, junction: Element) -> int | None:
        for b in self.bonds_of(junction):
            return b.dim
        return None

    def bonds_of(self, element: Element) -> list[Bond]:
        """The bonds at ``element``, in the order they were added."""
        return [b for b in self.bonds if b.head.element is element or b.tail.element is element]

    def bond_at(self, element: Element, port: str) -> Bond:
        """The bond on port ``port`` of ``element``."""
        for b in self.bonds_of(element):
            if b.port_at(element).name == port:
                return b
        raise ModelStructureError(
            self.name, f"port {element.name}.{port} is not bonded", element=element.name
        )

    def check(self) -> None:
        """Raise ModelStructureError unless every port is bonded and storage bonds point in."""
        for el in self.elements.values():
            if isinstance(el, _Junction):
                if len(self.bonds_of(el)) < 2:
                    raise ModelStructureError(
                        self.name, "a junction needs two bonds or more", element=el.name
                    )
                continue
            for pname in el.ports:
                b = self.bond_at(el, pname)
                if el.power_in and b.end(el) != "head":
                    raise ModelStructureError(
                        self.name,
                        "the bond of an R, C, I or IC port must point into it (power in)",
                        element=f"{el.name}.{pname}",
                    )

    @property
    def storage_elements(self) -> list[Element]:
        """Elements with a state (C, I, IC, Df), in the order added."""
        return [e for e in self.elements.values() if e.state_size]
