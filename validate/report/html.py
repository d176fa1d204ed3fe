"""The HTML report: sections of paragraphs, tables and figures, every text HTML-escaped."""

from __future__ import annotations

import html
from dataclasses import dataclass, field

__all__ = [
    "Figure",
    "Heading",
    "Image",
    "Link",
    "Markup",
    "Paragraph",
    "Section",
    "Table",
    "render_html",
]


@dataclass
class Paragraph:
    """Plain text (escaped when rendered; no markup from any input can pass)."""

    text: str
    css: str = ""


@dataclass
class Table:
    """A table of plain-text cells; ``status`` per row marks 'pass'/'fail' rows. A cell may
    also be an :class:`Image`, a :class:`Link` or a list of cells (one under the other)."""

    headers: list[str]
    rows: list[list[object]]
    status: list[str] | None = None
    caption: str = ""


@dataclass
class Figure:
    """An image file in the report folder, with a caption (``id``: an anchor to link to)."""

    filename: str
    caption: str
    alt: str = ""
    id: str = ""


@dataclass
class Heading:
    """A heading inside a section (``<h3>``)."""

    text: str
    id: str = ""


@dataclass
class Image:
    """An image file in the report folder inside a table cell."""

    filename: str
    alt: str


@dataclass
class Link:
    """A link to an anchor of the page (``#id``) inside a table cell."""

    href: str
    text: str


@dataclass
class Markup:
    """Markup made by the report's own code (validate.report.view3d), not from any input: it
    escapes every text it puts in. ``scripts`` are inline scripts the page runs once, after
    its body, however many blocks ask for them."""

    markup: str
    scripts: tuple[str, ...] = ()


@dataclass
class Section:
    """A report section."""

    id: str
    title: str
    blocks: list[object] = field(default_factory=list)


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1100px;
padding:1.5em;color:#1b1f24;line-height:1.45}
h1{margin-bottom:.2em}h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em;width:100%}
th,td{border:1px solid #d0d7de;padding:.3em .5em;text-align:left;vertical-align:top}
th{background:#f6f8fa}tr.fail td{background:#ffebe9}tr.pass td.v{color:#1a7f37;font-weight:600}
tr.fail td.v{color:#cf222e;font-weight:700}
td.num{font-family:ui-monospace,monospace;white-space:nowrap}
.verdict{display:inline-block;padding:.3em .8em;border-radius:6px;font-weight:700;color:#fff}
.verdict.pass{background:#1a7f37}.verdict.fail{background:#cf222e}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #d0d7de}
figcaption{font-size:.88em;color:#57606a}nav a{margin-right:1em}p.note{color:#57606a}
p.warn{background:#fff8c5;border:1px solid #d4a72c;padding:.5em}
td img{display:block;max-width:100%;height:auto;margin:.2em 0}
.view3d{margin:1em 0}.v3d-canvas canvas{display:block;max-width:100%;border:1px solid #d0d7de}
.v3d-controls{margin:.4em 0;font-size:.9em}.v3d-time{width:40%;vertical-align:middle}
"""


def _cell(value: object) -> tuple[str, str]:
    if isinstance(value, float):
        return f"{value:.3g}", "num"
    if isinstance(value, bool):
        return ("pass" if value else "FAIL"), "v"
    return str(value), ""


def _render_cell(value: object) -> str:
    """A table cell: text (numbers formatted), an image, a link, or a list of them."""
    e = html.escape
    if isinstance(value, Image):
        return f'<img src="{e(value.filename)}" alt="{e(value.alt)}">'
    if isinstance(value, Link):
        return f'<a href="#{e(value.href.lstrip("#"))}">{e(value.text)}</a>'
    if isinstance(value, list):
        return "".join(f"<div>{_render_cell(v)}</div>" for v in value)
    text, cls = _cell(value)
    return f'<span class="{cls}">{e(text)}</span>' if cls else e(text)


def _render_block(block) -> str:
    e = html.escape
    if isinstance(block, Paragraph):
        cls = f' class="{e(block.css)}"' if block.css else ""
        return f"<p{cls}>{e(block.text)}</p>"
    if isinstance(block, Table):
        head = "".join(f"<th>{e(h)}</th>" for h in block.headers)
        body = []
        for i, row in enumerate(block.rows):
            status = block.status[i] if block.status else ""
            cells = []
            for v in row:
                if isinstance(v, Image | Link | list):
                    cells.append(f"<td>{_render_cell(v)}</td>")
                    continue
                text, cls = _cell(v)
                cells.append(f'<td class="{cls}">{e(text)}</td>' if cls else f"<td>{e(text)}</td>")
            body.append(f'<tr class="{e(status)}">{"".join(cells)}</tr>')
        cap = f"<caption>{e(block.caption)}</caption>" if block.caption else ""
        return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
    if isinstance(block, Heading):
        anchor = f' id="{e(block.id)}"' if block.id else ""
        return f"<h3{anchor}>{e(block.text)}</h3>"
    if isinstance(block, Figure):
        anchor = f' id="{e(block.id)}"' if block.id else ""
        return (
            f'<figure{anchor}><img src="{e(block.filename)}" alt="{e(block.alt or block.caption)}">'
            f"<figcaption>{e(block.caption)}</figcaption></figure>"
        )
    if isinstance(block, Markup):
        return block.markup
    raise TypeError(f"unknown report block {type(block).__name__}")


def render_html(
    *,
    title: str,
    passed: bool,
    subtitle: str,
    sections: list[Section],
    verdict: tuple[str, str] = ("ALL CHECKS PASS", "SOME CHECKS FAIL"),
) -> str:
    """The whole report as one HTML page (nothing fetched from the network; the only scripts
    are those of :class:`Markup` blocks, inlined).

    Args:
        title: page title.
        passed: the overall verdict.
        subtitle: a line under the title.
        sections: the sections in order.
        verdict: the badge's words when passed and when not.
    """
    e = html.escape
    verdict = (
        f'<span class="verdict pass">{e(verdict[0])}</span>'
        if passed
        else f'<span class="verdict fail">{e(verdict[1])}</span>'
    )
    nav = "".join(f'<a href="#{e(s.id)}">{e(s.title)}</a>' for s in sections)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{e(title)}</h1><p>{verdict} {e(subtitle)}</p><nav>{nav}</nav>",
    ]
    for s in sections:
        parts.append(f'<section id="{e(s.id)}"><h2>{e(s.title)}</h2>')
        parts.extend(_render_block(b) for b in s.blocks)
        parts.append("</section>")
    scripts: list[str] = []
    for s in sections:
        for b in s.blocks:
            for js in getattr(b, "scripts", ()):
                if js not in scripts:
                    scripts.append(js)
    parts.extend(f"<script>{js}</script>" for js in scripts)
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
