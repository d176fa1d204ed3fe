"""Formulas drawn as mathematics: LaTeX to SVG by matplotlib's mathtext, offline.

One renderer for both audit reports (the formula-file report of ``validate audit --formulas
FILE --out DIR`` and the seed audit's section of the main report). mathtext draws one line of
TeX; this module adds what the audits' formulas need beyond it:

* matrices: ``\\begin{bmatrix} a & b \\\\ c & d \\end{bmatrix}`` (as the seed prints them) and
  SymPy's ``\\left[\\begin{matrix} … \\end{matrix}\\right]`` are laid out as a grid of cells
  between brackets, the text around them on the same baseline;
* marked terms: ``\\MARK{…}`` (what :func:`validate.audit.latex.to_latex` writes for the terms
  a correction changed) is drawn as the term inside a red box. The box is measured by mathtext
  itself: the term is set as ``\\overline{\\underline{…}}``, and the rules that disappear when
  it is set as a ``\\phantom`` of the same (the same layout) are its top and bottom.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

from .latex import MARK_TEX

__all__ = ["MARK", "plain_tex", "render_math"]

#: The command that marks a changed term (not TeX: :func:`render_math` draws it as a box).
MARK = MARK_TEX
#: Font size of the formulas [pt] (the SVG's unit is the point).
FONT_PT = 12.0
#: The box of a marked term: edge and fill colour (the report's "fail" red).
MARK_EDGE = "#cf222e"
MARK_FILL = (0.81, 0.13, 0.18, 0.10)
_GAP_PT = 3.0  # between the pieces of a line
_CELL_GAP_PT = (12.0, 4.0)  # between matrix columns, rows
_PAD_PT = 2.0
_MATRIX = re.compile(
    r"(?:\\left\s*\[\s*)?\\begin\{(?:b?matrix)\}(?P<body>.*?)\\end\{(?:b?matrix)\}"
    r"(?:\s*\\right\s*\])?",
    re.S,
)


def _group_end(tex: str, start: int) -> int:
    """Index just past the brace group opening at ``tex[start]`` (``{``)."""
    depth, i = 0, start
    while i < len(tex):
        if tex[i] == "\\":
            i += 2  # an escaped character (\{, \}) or a command's first letter
            continue
        if tex[i] == "{":
            depth += 1
        elif tex[i] == "}":
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    raise ValueError(f"unbalanced braces in {tex!r}")


def _marks(tex: str, phantom: int | None = None, *, plain: bool = False) -> tuple[str, int]:
    """``tex`` with every ``\\MARK{x}`` set as ``\\overline{\\underline{x}}`` (the ``phantom``-th,
    counted in reading order, as its ``\\phantom``; with ``plain``, as ``{x}``), and the number of
    marks."""
    out, count, i = [], 0, 0
    while True:
        j = tex.find(MARK + "{", i)
        if j < 0:
            out.append(tex[i:])
            return "".join(out), count
        out.append(tex[i:j])
        end = _group_end(tex, j + len(MARK))
        k = count
        inner, n = _marks(tex[j + len(MARK) + 1 : end - 1], None if phantom is None else
                          phantom - k - 1, plain=plain)  # fmt: skip
        count += 1 + n
        if plain:
            out.append("{" + inner + "}")
        elif phantom == k:
            out.append(r"\phantom{\overline{\underline{" + inner + "}}}")
        else:
            out.append(r"\overline{\underline{" + inner + "}}")
        i = end


def _unmark_matrices(tex: str) -> str:
    """``tex`` without the marks around a matrix (a matrix is set apart from the line, the box
    cannot hold it): a sign flipped on a whole matrix expression is left to the words."""
    i = 0
    while (j := tex.find(MARK + "{", i)) >= 0:
        end = _group_end(tex, j + len(MARK))
        inner = tex[j + len(MARK) + 1 : end - 1]
        if r"\begin{" in inner:
            tex = tex[:j] + inner + tex[end:]
        else:
            i = j + len(MARK)
    return tex


def plain_tex(tex: str) -> str:
    """The LaTeX without its marks (for alt text and for a reader's copy)."""
    return _marks(tex, plain=True)[0]


class _Piece:
    """One mathtext string measured: width, ascent, descent [pt], the boxes of its marks
    (x0, y0, x1, y1 from its origin on the baseline)."""

    def __init__(self, tex: str, parser, prop):
        shown, n = _marks(tex)
        self.tex = shown
        full = parser.parse(f"${shown}$", dpi=72, prop=prop)
        self.width, self.descent = float(full.width), float(full.depth)
        self.ascent = float(full.height) - self.descent
        self.boxes = []
        rects = Counter(full.rects)
        for k in range(n):
            ph = parser.parse(f"${_marks(tex, k)[0]}$", dpi=72, prop=prop)
            gone = list((rects - Counter(ph.rects)).elements())
            if gone:
                x0 = min(r[0] for r in gone)
                x1 = max(r[0] + r[2] for r in gone)
                y0 = min(r[1] for r in gone)
                y1 = max(r[1] + r[3] for r in gone)
                self.boxes.append((x0, y0, x1, y1))


def _split(tex: str) -> list[str | list[list[str]]]:
    """Text pieces and matrices (rows of cells) in reading order."""
    out: list[str | list[list[str]]] = []
    i = 0
    for m in _MATRIX.finditer(tex):
        if tex[i : m.start()].strip():
            out.append(tex[i : m.start()])
        rows = [r for r in re.split(r"\\\\", m["body"]) if r.strip()]
        out.append([[c.strip() or r"\," for c in r.split("&")] for r in rows])
        i = m.end()
    if tex[i:].strip():
        out.append(tex[i:])
    return out


def render_math(tex: str, path: Path, *, fontsize: float = FONT_PT) -> bool:
    """Draw a formula as an SVG file.

    Args:
        tex: LaTeX (mathtext's subset, matrices and ``\\MARK{…}`` as the module says), without
            ``$``.
        path: the SVG file to write.
        fontsize: [pt].

    Returns:
        False (nothing written) when mathtext cannot read it: the caller shows the text.
    """
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure
    from matplotlib.font_manager import FontProperties
    from matplotlib.lines import Line2D
    from matplotlib.mathtext import MathTextParser
    from matplotlib.patches import Rectangle

    parser = MathTextParser("path")
    prop = FontProperties(size=fontsize)
    # layout: (kind, x, width, ascent, descent, payload), x from the left [pt]
    items = []
    x = _PAD_PT
    axis = 0.25 * fontsize  # height of the math axis above the baseline (matrices centre on it)
    try:
        for part in _split(_unmark_matrices(tex.strip())):
            if isinstance(part, str):
                p = _Piece(part, parser, prop)
                items.append(("text", x, p.width, p.ascent, p.descent, p))
                x += p.width + _GAP_PT
                continue
            cells = [[_Piece(c, parser, prop) for c in row] for row in part]
            ncol = max(len(r) for r in cells)
            widths = [max((r[j].width for r in cells if j < len(r)), default=0.0)
                      for j in range(ncol)]  # fmt: skip
            heights = [(max(c.ascent for c in r), max(c.descent for c in r)) for r in cells]
            total = sum(a + d for a, d in heights) + _CELL_GAP_PT[1] * (len(cells) - 1)
            width = sum(widths) + _CELL_GAP_PT[0] * (ncol - 1) + 2 * (_GAP_PT + 2)
            top = axis + total / 2 + _PAD_PT
            items.append(("matrix", x, width, top, total + 2 * _PAD_PT - top,
                          (cells, widths, heights)))  # fmt: skip
            x += width + _GAP_PT
    except (ValueError, RuntimeError):
        return False
    if not items:
        return False
    ascent = max(it[3] for it in items) + _PAD_PT
    descent = max(it[4] for it in items) + _PAD_PT
    width_pt, height_pt = x - _GAP_PT + _PAD_PT, ascent + descent
    fig = Figure(figsize=(width_pt / 72, height_pt / 72), dpi=72)
    FigureCanvasSVG(fig)
    base = descent  # the baseline, from the bottom [pt]

    def text(p: _Piece, x0: float, y0: float) -> None:
        fig.text(x0 / width_pt, y0 / height_pt, f"${p.tex}$", fontproperties=prop,
                 va="baseline", ha="left")  # fmt: skip
        for bx0, by0, bx1, by1 in p.boxes:
            fig.add_artist(Rectangle(
                ((x0 + bx0 - 1) / width_pt, (y0 + by0) / height_pt),
                (bx1 - bx0 + 2) / width_pt, (by1 - by0) / height_pt,
                transform=fig.transFigure, facecolor=MARK_FILL, edgecolor=MARK_EDGE, lw=1.0,
                zorder=5,
            ))  # fmt: skip

    def line(xs, ys) -> None:
        fig.add_artist(Line2D([v / width_pt for v in xs], [v / height_pt for v in ys],
                              transform=fig.transFigure, color="black", lw=0.8))  # fmt: skip

    for kind, x0, width, top, bottom, payload in items:
        if kind == "text":
            text(payload, x0, base)
            continue
        cells, widths, heights = payload
        y_top, y_bot = base + top, base - bottom
        for xb, tick in ((x0 + 1, 3.0), (x0 + width - 1, -3.0)):  # the brackets
            line([xb + tick, xb, xb, xb + tick], [y_top, y_top, y_bot, y_bot])
        y = y_top - _PAD_PT
        for r, (a, d) in zip(cells, heights, strict=True):
            y -= a
            cx = x0 + _GAP_PT + 2
            for j, c in enumerate(r):
                text(c, cx + (widths[j] - c.width) / 2, y)
                cx += widths[j] + _CELL_GAP_PT[0]
            y -= d + _CELL_GAP_PT[1]
    try:
        fig.savefig(path, format="svg")
    except ValueError:  # mathtext refuses what the measurement read (should not happen)
        return False
    return True
