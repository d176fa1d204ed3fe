"""The seed-formula audit as a section of every report."""

from __future__ import annotations

from pathlib import Path

from ..report.html import Figure, Paragraph, Section, Table
from .search import JSON_KEYS as AUDIT_KEYS

__all__ = ["AUDIT_KEYS", "AUDIT_SAMPLES", "audit_section", "run_report_audit"]

#: Random states per system of the report's audit (``validate audit`` uses 24 by default).
AUDIT_SAMPLES = 8


def run_report_audit(*, seed: int, folder: Path | None) -> tuple[list[dict], list[Path]]:
    """Audit every printed formula of the seed; draw the consequence figures into ``folder``."""
    from .consequences import audit_figures
    from .seed import run_audit

    rows = run_audit(samples=AUDIT_SAMPLES, seed=seed)
    paths = audit_figures(rows, folder / "audit") if folder is not None else []
    return [{k: r[k] for k in AUDIT_KEYS} for r in rows], paths


def audit_section(rows: list[dict], paths: list[Path]) -> Section:
    """Verdict table and consequence figures."""
    counts = {
        v: sum(r["verdict"] == v for r in rows) for v in ("agrees", "disagrees", "incomplete")
    }
    blocks: list[object] = [
        Paragraph(
            "Every equation the seed report prints (sections 2.1-6), encoded verbatim in "
            "bgcrane/seed_published.py, evaluated at random states of the shipped geometry and "
            "compared with Pinocchio, MuJoCo or the native model. 'agrees' means within 1e-7 "
            "relative; 'disagrees' gives the size of the discrepancy and the smallest correction "
            "found (a sign, a swapped symbol, a missing factor); 'incomplete' marks a formula "
            "that lacks a term or a definition. The verdicts are findings about the seed, not "
            "failures of this model, and do not change the exit status. "
            f"Totals: {counts['agrees']} agree, {counts['disagrees']} disagree, "
            f"{counts['incomplete']} incomplete."
        ),
        Table(
            ["section", "formula", "system", "verdict", "error", "correction / explanation"],
            [
                [
                    r["section"],
                    r["formula_id"],
                    r["system"],
                    r["verdict"],
                    "-" if r["error"] is None else float(r["error"]),
                    r["correction"] or r["explanation"],
                ]
                for r in rows
            ],
            ["pass" if r["verdict"] == "agrees" else "fail" for r in rows],
        ),
    ]
    for p in paths:
        blocks.append(
            Figure(
                f"audit/{p.name}",
                f"{p.stem}: the printed equation simulated next to Pinocchio and MuJoCo.",
            )
        )
    return Section("audit", "Seed-formula audit", blocks)
