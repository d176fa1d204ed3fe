"""The report of a formula file's audit (``--out``): index.html with every formula drawn as
mathematics, its verdict, errors, dimensional finding and correction, the robot file's inertias
judged and the equations of motion's run; results.json with the rows."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np

from bgcrane.rigid.urdf_links import check_urdf

from ..report.figures import plt, save
from ..report.html import Figure, Paragraph, Section, Table, render_html
from .formula_file import FormulaFile
from .formula_motion import EOM_DT_S, EOM_DURATION_S, simulate_eom
from .latex import to_latex
from .mathsvg import render_math

__all__ = ["robot_inertia", "write_formula_report"]


def _latex_of(row: dict, names: dict[str, str], corrected: bool = False) -> list[str]:
    """LaTeX lines for a formula (its entries, for a matrix); empty when none can be made."""

    if corrected:
        if not row["corrected"]:
            return []
        if row["source"] == "latex":
            return [row["corrected"]]
        expr = row["corrected"]
    else:
        if row["source"] == "latex":
            return [row["printed"].strip().strip("$")]
        expr = row["expr"]
    if expr is None or "Overflow: " in row["explanation"]:
        return []  # SymPy would compute the integers exactly (9**9**9**9): the text is shown
    tree = ast.parse(expr, mode="eval").body
    if isinstance(tree, ast.Call) and getattr(tree.func, "id", "") == "mat":
        rows = tree.args[0].elts
        return [
            f"M_{{{i + 1}{j + 1}}} = " + to_latex(ast.unparse(entry), names)
            for i, r in enumerate(rows)
            for j, entry in enumerate(r.elts)
        ]
    try:
        return [to_latex(expr, names)]
    except Exception:  # SymPy cannot read it: no math, the text is shown instead
        return []


def robot_inertia(ff: FormulaFile) -> tuple[list[str], list[list[object]], bool]:
    """The formula file's robot judged link by link (:mod:`bgcrane.rigid.plausibility`): formulas
    may agree with the engines on a robot no body could be.

    Returns:
        (lines to print, table rows of the links that are not plausible, whether a link is
        unrealizable or impossible in its geometry: the audit then exits 1).
    """

    verdicts = check_urdf(ff.urdf)
    rows, bad = [], False
    for v in verdicts:
        verdict = "unrealizable" if not v.realizability.passed else v.plausibility.verdict
        if verdict in ("plausible", "not judged"):
            continue
        bad = bad or verdict in ("unrealizable", "impossible")
        why = v.realizability.failures if not v.realizability.passed else v.plausibility.reasons
        rows.append([v.mass.name, f"{v.mass.mass_kg:.4g}", verdict, "; ".join(why)])
    lines = [
        f"robot file {ff.urdf.name}: {len(verdicts)} links with an <inertial>, "
        + (f"{len(rows)} not plausible: " + ", ".join(f"{r[0]} ({r[2]})" for r in rows[:6])
           + (" …" if len(rows) > 6 else "") if rows else "every one realizable and plausible")
    ]  # fmt: skip
    return lines, rows, bad


def write_formula_report(
    ff: FormulaFile, rows: list[dict], out: Path, *, samples: int, seed: int
) -> None:
    """The audit report (``--out``): index.html with every formula rendered as math (SVG files
    beside it), its verdict, error against each engine, dimensional finding and correction;
    results.json with the rows."""

    out.mkdir(parents=True, exist_ok=True)
    names_of = {f.name: f.names for f in ff.formulas}
    summary = Table(
        ["formula", "quantity", "verdict", "error", "units", "correction"],
        [
            [
                r["name"],
                r["quantity"],
                r["verdict"],
                r["error"] if r["error"] is not None else "—",
                r["units"] or "—",
                r["correction"] or "—",
            ]
            for r in rows
        ],
        ["pass" if r["verdict"] == "agrees" else "fail" for r in rows],
    )
    sections = [
        Section(
            "summary",
            "Summary",
            [
                Paragraph(
                    f"{len(rows)} formulas of {ff.path.name} on {ff.urdf.name}, evaluated at "
                    f"{samples} seeded random states (seed {seed}: angles in [−π, π], rates and "
                    "accelerations in [−2, 2]) against Pinocchio (the verdict), the native model "
                    "and MuJoCo's import of the URDF (M, g, C q̇, τ). A formula agrees when its "
                    "largest error, relative to the largest entry of the quantity, is below "
                    "1e-7; otherwise the smallest correction is searched (flipped signs, "
                    "exchanged symbols, a factor 2, ½ or g, a term dropped, or a link's missing "
                    "share of the quantity)."
                ),
                summary,
            ],
        )
    ]
    for k, r in enumerate(rows):
        blocks: list[object] = [
            Paragraph(
                f"{r['verdict'].upper()}: {r['explanation']}",
                "" if r["verdict"] == "agrees" else "warn",
            )
        ]
        for label, corrected in (("as written", False), ("corrected", True)):
            for j, tex in enumerate(_latex_of(r, names_of.get(r["name"], {}), corrected)):
                fname = f"formula_{k + 1}_{'fixed' if corrected else 'given'}_{j + 1}.svg"
                if render_math(tex, out / fname):
                    blocks.append(Figure(fname, f"{r['name']} {label}", alt=tex))
                else:
                    blocks.append(Paragraph(f"{label}: {tex}", "note"))
        if r["references"]:
            blocks.append(
                Table(
                    ["engine", "error"],
                    [[e, v if v is not None else "—"] for e, v in r["references"].items()],
                )
            )
        sections.append(Section(f"f{k + 1}", f"{r['name']}: {r['quantity']}", blocks))
    sim = simulate_eom(ff)
    if sim is not None:
        fig, ax = plt().subplots(figsize=(8, 3.6))
        for j in range(ff.model.dof):
            line = ax.plot(sim["t"][: len(sim["pinocchio"])], sim["pinocchio"][:, j],
                           label=f"{ff.q[j]}: Pinocchio")[0]  # fmt: skip
            ax.plot(sim["t"][: len(sim["formulas"])], sim["formulas"][:, j], "--",
                    color=line.get_color(), label=f"{ff.q[j]}: your equations")  # fmt: skip
        ax.set_xlabel("t [s]")
        ax.set_ylabel("joint coordinate [rad or m]")
        ax.legend(fontsize=7, ncol=2)
        save(fig, out / "consequence.png")
        k = min(len(sim["formulas"]), len(sim["pinocchio"]))
        gap = float(np.abs(sim["formulas"][:k] - sim["pinocchio"][:k]).max())
        stopped = len(sim["formulas"]) < len(sim["t"])
        text = (
            f"The file's M, C q̇ and g as written, solved for q̈ and run from rest at 0.3 rad "
            f"(0.1 m) on every joint for {EOM_DURATION_S:g} s (RK4, {EOM_DT_S:g} s), beside "
            f"Pinocchio's aba on the robot file: they differ by up to {gap:.3g}"
            + (f"; your equations diverge at t = {sim['t'][len(sim['formulas']) - 1]:.3g} s"
               if stopped else "") + "."
        )  # fmt: skip
        sections.append(Section("consequence", "What your equations of motion do",
                                [Paragraph(text), Figure("consequence.png", text)]))  # fmt: skip
    lines, bad_links, impossible = robot_inertia(ff)
    blocks = [Paragraph(
        lines[0] + ". Formulas can agree with the engines on a robot no body could be: the "
        "engines read the same numbers. Each link's inertia is judged on its own (the README, "
        "'Inertias no body could have'): an unrealizable or impossible one fails the audit."
    )]  # fmt: skip
    if bad_links:
        blocks.append(
            Table(["link", "mass [kg]", "verdict", "why"], bad_links,
                  ["fail" if r[2] in ("unrealizable", "impossible") else "pass" for r in bad_links])
        )  # fmt: skip
    sections.insert(1, Section("robot-inertia", "The robot file's inertias", blocks))
    passed = all(r["verdict"] == "agrees" for r in rows) and not impossible
    page = render_html(
        title=f"bgcrane formula audit: {ff.path.name}",
        passed=passed,
        subtitle=f"{sum(r['verdict'] == 'agrees' for r in rows)} of {len(rows)} formulas agree",
        sections=sections,
    )
    (out / "index.html").write_text(page, encoding="utf-8")
    (out / "results.json").write_text(
        json.dumps(rows, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
