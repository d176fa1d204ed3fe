"""Assemble the report folder: index.html, results.json, provenance.json and the figures."""

from __future__ import annotations

import json
from pathlib import Path

from .report import Paragraph, Section, Table, render_html

__all__ = ["summary_section", "write_report_files"]


def summary_section(runs) -> Section:
    """The table of every check: measured error, tolerance, why, verdict."""
    rows, status = [], []
    for r in runs:
        for c in r.checks:
            rows.append([c.name, c.error, c.tolerance, c.passed, c.reason])
            status.append("pass" if c.passed else "fail")
    blocks: list[object] = [
        Table(["check", "error", "tolerance", "verdict", "why this tolerance"], rows, status)
    ]
    for r in runs:
        for f in r.failures:
            text = f"{r.name}: stage '{f['stage']}' could not finish: {f['message']}"
            blocks.insert(0, Paragraph(text, "warn"))
    return Section("summary", "Summary", blocks)


def provenance_section(prov: dict) -> Section:
    """Versions, git revision, command line, date, seed."""
    rows = [
        ["command", prov["command"]],
        ["date (UTC)", prov["date_utc"]],
        ["git revision", prov["git_revision"]],
        ["seed", str(prov["seed"])],
        ["platform", prov["platform"]],
    ]
    rows += [[k, v] for k, v in prov["versions"].items()]
    return Section(
        "provenance",
        "Provenance",
        [
            Table(["item", "value"], rows),
            Paragraph(
                "Reproduce this report with the command above from the top of the "
                "repository at the git revision shown. results.json beside this page holds "
                "the results (byte-identical for the same command and seed); provenance.json "
                "holds this table and the wall-clock timings."
            ),
        ],
    )


def write_report_files(
    folder: Path, runs, doc: dict, prov: dict, opts, *, audit: dict | None = None
) -> None:
    """Write index.html, results.json and provenance.json into ``folder`` (figures are there)."""
    passed = doc["passed"]
    names = ", ".join(r.name for r in runs)
    sections = [summary_section(runs)]
    for r in runs:
        sections.extend(r.sections)
    if audit and audit.get("rows") is not None:
        from .audit_section import audit_section

        sections.append(audit_section(audit["rows"], audit["paths"]))
    sections.append(provenance_section(prov))
    page = render_html(
        title=f"bgcrane validation: {names}",
        passed=passed,
        subtitle=f"{doc['summary']['passed']} of {doc['summary']['checks']} "
        f"checks pass; seed {opts.seed}; {prov['date_utc']}",
        sections=sections,
    )
    (folder / "index.html").write_text(page, encoding="utf-8")
    (folder / "results.json").write_text(
        json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False, default=float) + "\n",
        encoding="utf-8",
    )
    (folder / "provenance.json").write_text(json.dumps(prov, indent=2) + "\n", encoding="utf-8")
