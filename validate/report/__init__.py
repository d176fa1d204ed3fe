"""The report: figures (:mod:`.figures`, :mod:`.animation`), the HTML of sections of
paragraphs, tables and figures (:mod:`.html`), the report folder (:mod:`.builder`) and the
operability sweep's report (:mod:`.sweep`).

The names of :mod:`.html` are this package's too (``from validate.report import Section``).
"""

from .html import Figure, Paragraph, Section, Table, render_html

__all__ = ["Figure", "Paragraph", "Section", "Table", "render_html"]
