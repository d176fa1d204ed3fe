"""Bond-graph diagrams with half-arrows and causal strokes, drawn with matplotlib (Agg)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from bgcrane.bondgraph.core import OneJunction, ZeroJunction
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.errors import InputError

if TYPE_CHECKING:
    from bgcrane.bondgraph.causality import CausalAnalysis

__all__ = ["draw", "layout"]

_CHAR_W = 0.056  # half-width of one label character in data units (font 9 pt, see _scale)
_HALF_H = 0.22


def layout(graph: BondGraph, *, seed: int = 0) -> dict[str, np.ndarray]:
    """Positions (2,) of every element: the graph's own, else a small spring layout."""
    names = list(graph.elements)
    fixed = {n: np.asarray(graph.positions[n], dtype=float) for n in names if n in graph.positions}
    if len(fixed) == len(names):
        return fixed
    rng = np.random.default_rng(seed)
    pos = {n: fixed.get(n, rng.uniform(-3, 3, 2)) for n in names}
    edges = [(b.tail.element.name, b.head.element.name) for b in graph.bonds]
    for it in range(300):
        step = 0.2 * (1 - it / 300) + 0.01
        force = {n: np.zeros(2) for n in names}
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                d = pos[a] - pos[b]
                dist = max(float(np.hypot(*d)), 0.1)
                f = d / dist * (4.0 / dist**2)
                force[a] += f
                force[b] -= f
        for a, b in edges:
            d = pos[b] - pos[a]
            dist = max(float(np.hypot(*d)), 0.1)
            f = d / dist * (dist - 2.2)
            force[a] += f
            force[b] -= f
        for n in names:
            if n not in fixed:
                pos[n] = pos[n] + step * np.clip(force[n], -1, 1)
    return pos


def _label(el) -> str:
    if isinstance(el, ZeroJunction | OneJunction):
        return el.kind
    return el.label


def _half_size(el) -> tuple[float, float]:
    if isinstance(el, ZeroJunction | OneJunction):
        return 0.34, 0.34
    return _CHAR_W * len(_label(el)) + 0.12, _HALF_H


def _edge_point(center: np.ndarray, half: tuple[float, float], d: np.ndarray) -> np.ndarray:
    """Where the ray from ``center`` along unit ``d`` leaves the box of half-sizes ``half``."""
    tx = half[0] / abs(d[0]) if abs(d[0]) > 1e-12 else np.inf
    ty = half[1] / abs(d[1]) if abs(d[1]) > 1e-12 else np.inf
    return center + min(tx, ty) * d


def draw(
    graph: BondGraph, analysis: CausalAnalysis | None = None, *, title: str | None = None
) -> Any:
    """Draw ``graph``: element labels, bonds with half-arrows (power direction) and, when an
    analysis is given, causal strokes, with derivative-causal elements in red and elements of
    algebraic loops in orange.

    Args:
        graph: the bond graph.
        analysis: its causality (from :func:`assign_causality`), or None for no strokes.
        title: figure title (default: the graph's name and description).

    Returns:
        A ``matplotlib.figure.Figure`` (Agg canvas; no global backend is changed).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    pos = layout(graph)
    xy = np.array(list(pos.values()))
    lo, hi = xy.min(axis=0) - 1.6, xy.max(axis=0) + 1.6
    span = hi - lo
    scale = 0.62  # inches per data unit: keeps 9 pt labels inside their boxes
    fig = Figure(figsize=(max(span[0] * scale, 5.0), max(span[1] * scale, 3.5) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.01, 0.08, 0.98, 0.84))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.axis("off")

    derivative = set(analysis.derivative_causality) if analysis else set()
    looped = set(analysis.algebraic_loops) if analysis else set()

    for name, el in graph.elements.items():
        colour = "tab:red" if name in derivative else ("tab:orange" if name in looped else "black")
        junction = isinstance(el, ZeroJunction | OneJunction)
        ax.text(
            *pos[name],
            _label(el),
            ha="center",
            va="center",
            fontsize=11 if junction else 9,
            fontweight="bold" if junction else "normal",
            color=colour,
            zorder=3,
            bbox={
                "boxstyle": "round,pad=0.25",
                "fc": "white",
                "ec": colour if not junction else "none",
                "lw": 0.8,
            },
        )
        if junction and el.name not in ("0", "1"):
            ax.text(
                pos[name][0] + 0.28,
                pos[name][1] + 0.28,
                el.name,
                ha="left",
                va="bottom",
                fontsize=6.5,
                color="dimgray",
                zorder=3,
            )

    pairs: dict[frozenset, list[int]] = {}
    for b in graph.bonds:
        pairs.setdefault(frozenset((b.tail.element.name, b.head.element.name)), []).append(b.index)
    for b in graph.bonds:
        t_el, h_el = b.tail.element, b.head.element
        pt, ph = pos[t_el.name], pos[h_el.name]
        group = pairs[frozenset((t_el.name, h_el.name))]
        d = ph - pt
        length = float(np.hypot(*d))
        if length < 1e-9:
            raise InputError(
                "positions",
                f"distinct positions for the ends of bond {b.name}",
                (t_el.name, h_el.name),
            )
        d = d / length
        nrm = np.array([-d[1], d[0]])
        # parallel bonds between the same two elements are spread sideways
        shift = (group.index(b.index) - (len(group) - 1) / 2) * 0.3
        sgn = 1.0 if t_el.name < h_el.name else -1.0
        a = _edge_point(pt, _half_size(t_el), d) + 0.05 * d + sgn * shift * nrm
        z = _edge_point(ph, _half_size(h_el), -d) - 0.05 * d + sgn * shift * nrm
        lw = 1.0 if b.dim == 1 else 2.0
        ax.plot(*np.c_[a, z], color="black", lw=lw, zorder=2, solid_capstyle="butt")
        # half-arrow at the head, on the left of the bond
        barb = z - 0.28 * d + 0.17 * nrm
        ax.plot(*np.c_[z, barb], color="black", lw=lw, zorder=2)
        if b.dim > 1:
            mid = 0.5 * (a + z) - 0.2 * nrm
            ax.text(*mid, str(b.dim), fontsize=6.5, color="dimgray", ha="center", va="center")
        if b.tail.name or b.head.name:
            for port, end in ((b.tail, a), (b.head, z)):
                if port.name:
                    ax.text(
                        *(end - 0.25 * nrm + (0.18 * d if end is a else -0.18 * d)),
                        port.name,
                        fontsize=6,
                        color="tab:blue",
                        ha="center",
                        va="center",
                    )
        if analysis is not None:
            at = z if analysis.strokes[b.index] == "head" else a
            ax.plot(*np.c_[at - 0.2 * nrm, at + 0.2 * nrm], color="tab:blue", lw=1.6, zorder=2)

    ax.set_title(title or f"{graph.name}: {graph.description}", fontsize=10)
    if analysis is not None:
        text = (
            f"states: {analysis.states}   derivative causality: "
            f"{', '.join(analysis.derivative_causality) or 'none'}   algebraic loops: "
            f"{', '.join(analysis.algebraic_loops) or 'none'}"
        )
        fig.text(0.5, 0.02, text, ha="center", fontsize=8)
    return fig
