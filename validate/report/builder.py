"""Assemble the report folder: index.html, results.json, provenance.json and the figures."""

from __future__ import annotations

import json
from pathlib import Path

from ..audit.section import audit_section
from ..results.document import dumps
from .html import Paragraph, Section, Table, render_html

__all__ = ["summary_section", "write_report_files"]


GROUP_TITLES = {
    "static": "static terms vs Pinocchio",
    "closed_form": "closed forms vs generic builder",
    "property": "properties (M SPD, Ṁ − 2C skew, rnea∘aba)",
    "geometry": "MJCF = URDF",
    "cylinders": "cylinder transmission vs MuJoCo",
    "rollout": "trajectories and energy vs MuJoCo",
    "bond_graph": "bond-graph causality",
}

INTRO = (
    "bgcrane's native bond-graph/Lagrange models are checked against two engines on the same "
    "geometry: Pinocchio for the static terms (mass matrix, Coriolis, gravity, dynamics, "
    "Jacobian) at random states, MuJoCo for the compiled geometry, the cylinder transmission "
    "and rollouts of each scenario (trajectories, energy). Every check states its measured "
    "error, its tolerance and why the tolerance has that size; a check passes when the error "
    "is at most the tolerance. 'margin' is error / tolerance: the closer to 1, the nearer to "
    "failing."
)


def summary_section(runs) -> Section:
    """At a glance (per model and group), then every check, then why each tolerance."""
    blocks: list[object] = [Paragraph(INTRO)]
    for r in runs:
        if r.mjcf is None:
            blocks.append(
                Paragraph(
                    f"{r.name}: no MJCF was given (--mjcf), so nothing of this model was compared "
                    "with MuJoCo (geometry, rollouts, energy): only the static cross-check with "
                    "Pinocchio ran.",
                    "warn",
                )
            )
        for f in r.failures:
            where = f" at t = {f['time_s']:.6g} s" if "time_s" in f else ""
            blocks.append(
                Paragraph(
                    f"{r.name}: stage '{f['stage']}' could not finish{where}: {f['message']}",
                    "warn",
                )
            )
    glance, glance_status = [], []
    for r in runs:
        groups: dict[str, list] = {}
        for c in r.checks:
            groups.setdefault(c.group, []).append(c)
        for g, checks in groups.items():
            ok = all(c.passed for c in checks)
            margins = [c.error / c.tolerance for c in checks if c.tolerance > 0]
            glance.append(
                [
                    r.name,
                    GROUP_TITLES.get(g, g),
                    f"{sum(c.passed for c in checks)} / {len(checks)}",
                    max(margins) if margins else 0.0,
                    ok,
                ]
            )
            glance_status.append("pass" if ok else "fail")
    blocks.append(
        Table(
            ["model", "what", "passed", "worst margin", "verdict"],
            glance,
            glance_status,
            caption="At a glance",
        )
    )
    reasons: dict[str, int] = {}
    rows, status = [], []
    for r in runs:
        for c in r.checks:
            k = reasons.setdefault(c.reason, len(reasons) + 1)
            rows.append([c.name, c.error, c.tolerance, c.passed, f"[{k}]", c.note])
            status.append("pass" if c.passed else "fail")
    blocks.append(
        Table(
            ["check", "error", "tolerance", "verdict", "why", "note"],
            rows,
            status,
            caption="Every check",
        )
    )
    blocks.append(
        Table(
            ["", "why the tolerance has that size"],
            [[f"[{k}]", text] for text, k in reasons.items()],
            caption="Why each tolerance",
        )
    )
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
    (folder / "results.json").write_text(dumps(doc), encoding="utf-8")
    (folder / "provenance.json").write_text(json.dumps(prov, indent=2) + "\n", encoding="utf-8")
