"""The seed-formula audit as a section of every report."""

from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import shutil
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from bgcrane.io.seed_published import FORMULAS, SECTION_TITLES, SECTIONS
from bgcrane.paths import data_dir, run_cache_dir
from bgcrane.scenarios import _inputs_digest

from ..report.html import Figure, Heading, Image, Link, Paragraph, Section, Table
from .consequences import audit_figures
from .latex import to_latex
from .mathsvg import plain_tex, render_math
from .search import JSON_KEYS as AUDIT_KEYS
from .seed import run_audit

__all__ = [
    "AUDIT_KEYS",
    "AUDIT_SAMPLES",
    "audit_math",
    "audit_section",
    "run_report_audit",
    "seed_symbol_tex",
]

#: Random states per system of the report's audit (``validate audit`` uses 24 by default).
AUDIT_SAMPLES = 8


def _digest(seed: int) -> str:
    """SHA-256 of everything the report's audit depends on: bgcrane's sources and the shipped
    model files (:func:`bgcrane.scenarios._inputs_digest`, with numpy's and scipy's versions),
    the audit's and the engines' modules, every file under ``models/`` (the seed's formula
    files included), the versions of Pinocchio, MuJoCo and matplotlib (the references and the
    figures), the sample count and the seed."""

    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256(_inputs_digest().encode())
    files = [*sorted((root / "validate" / "audit").glob("*.py"))]
    files += sorted((root / "validate" / "engines").glob("*.py"))
    named = [(f.relative_to(root).as_posix(), f) for f in files]
    data = data_dir()  # models/ named as in the repository, wherever bgcrane is installed
    named += [
        (f"models/{f.relative_to(data).as_posix()}", f)
        for f in sorted(data.rglob("*"))
        if f.is_file() and f.suffix != ".pyc"
    ]
    for name, f in named:
        h.update(name.encode())
        h.update(f.read_bytes())
    for dist in ("pin", "mujoco", "matplotlib"):
        try:
            h.update(f"{dist} {version(dist)}".encode())
        except PackageNotFoundError:
            h.update(f"{dist} none".encode())
    h.update(f"samples {AUDIT_SAMPLES} seed {seed}".encode())
    return h.hexdigest()


def seed_symbol_tex(name: str) -> str:
    """LaTeX of a symbol of the seed's formulas as the seed writes it: ``th`` → θ, ``td1`` →
    θ̇₁, ``tdd2`` → θ̈₂, ``th2p`` → θ′₂, ``a1p`` → a′₁, ``m_i`` → mᵢ, ``Ix2`` → I_{x2},
    ``c1_2`` → c_{1,2}, ``dL_dq`` → ∂L/∂q."""
    special = {
        "dL_dq": r"\frac{\partial L}{\partial q}",
        "dL_dqdot": r"\frac{\partial L}{\partial \dot{q}}",
        "ddt_dL_dqdot": r"\frac{d}{dt}\frac{\partial L}{\partial \dot{q}}",
        "dI_dtheta": r"\frac{\partial I}{\partial \theta}",
        "e_prime": "e'",
        "pdot": r"\dot{p}",
        "zdot": r"\dot{z}",
        "dz": r"\Delta z",
    }
    if name in special:
        return special[name]
    m = re.fullmatch(r"(th|tdd|td)(\d*)(p?)", name)
    if m:
        base = {"th": r"\theta", "td": r"\dot{\theta}", "tdd": r"\ddot{\theta}"}[m[1]]
        prime = "'" if m[3] else ""
        return base + prime + (f"_{{{m[2]}}}" if m[2] else "")
    m = re.fullmatch(r"([A-Za-z])(\d+)_(\d+)", name)
    if m:
        return f"{m[1]}_{{{m[2]},{m[3]}}}"
    m = re.fullmatch(r"([A-Za-z])(\d)p", name)
    if m:
        return f"{m[1]}'_{{{m[2]}}}"
    m = re.fullmatch(r"([A-Za-z])_?([a-z]?\d+|[a-z])", name)
    if m:
        return f"{m[1]}_{{{m[2]}}}"
    return name


def _slug(row: dict) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", f"{row['formula_id']}_{row['system']}")


def audit_math(rows: list[dict], folder: Path, notes: dict[str, str]) -> list[Path]:
    """Draw every row's formula as the seed prints it and, for each that disagrees or is
    incomplete with a correction, as corrected with the changed terms boxed (SVG,
    :func:`validate.audit.mathsvg.render_math`, the formula-file report's renderer), into
    ``folder``; ``folder/math.json`` lists per row (in order) the files, their LaTeX and the
    consequence figure with what it means (``notes``: figure name -> sentence).

    Returns:
        The files written (math.json last).
    """

    folder.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    entries = []
    for r in rows:
        f = FORMULAS[r["formula_id"]]
        entry: dict[str, object] = {"printed_tex": f.printed}
        name = "math_" + re.sub(r"[^A-Za-z0-9_-]+", "_", f.id) + "_printed.svg"
        if name not in written and render_math(f.printed, folder / name):
            written[name] = folder / name
        entry["printed_svg"] = name if name in written else None
        entry["corrected_tex"] = entry["corrected_svg"] = None
        if r["verdict"] != "agrees" and r.get("marked_expr"):
            names = {n: seed_symbol_tex(n) for n in _identifiers(r["marked_expr"])}
            try:
                tex = to_latex(r["marked_expr"], names)
            except Exception:  # SymPy cannot print it: the correction in words stays
                tex = None
            if tex is not None:
                entry["corrected_tex"] = plain_tex(tex)
                name = f"math_{_slug(r)}_corrected.svg"
                if render_math(tex, folder / name):
                    written[name] = folder / name
                    entry["corrected_svg"] = name
        figure = f"audit_{f.id.replace('.', '_')}_{r['system']}.png"
        entry["figure"] = figure if figure in notes else None
        entry["meaning"] = notes.get(figure)
        entries.append(entry)
    index = folder / "math.json"
    index.write_text(json.dumps(entries, ensure_ascii=False), encoding="utf-8")
    return [*written.values(), index]


def _identifiers(expr: str) -> set[str]:

    return {n.id for n in ast.walk(ast.parse(expr, mode="eval")) if isinstance(n, ast.Name)}


def run_report_audit(*, seed: int, folder: Path | None) -> tuple[list[dict], list[Path]]:
    """Audit every printed formula of the seed; draw the consequence figures into ``folder``.

    The rows and figures are kept in the run cache (:func:`bgcrane.paths.run_cache_dir`,
    ``audit_<digest>/``) under the hash of every input (:func:`_digest`): the audit is the
    same for every run until a source, a model file or an engine changes, and a warm run reads
    it back (its correction search alone is about 10 s). The cache is an optimisation only:
    with it off (``BGCRANE_RUN_CACHE=off``) every run computes the audit.
    """

    cache = run_cache_dir()
    entry = None if cache is None else cache / f"audit_{_digest(seed)[:32]}"
    if entry is not None and (entry / "rows.json").is_file():
        try:
            rows = json.loads((entry / "rows.json").read_text(encoding="utf-8"))
            paths = []
            if folder is not None:
                (folder / "audit").mkdir(parents=True, exist_ok=True)
                for name in rows["figures"]:
                    paths.append(Path(shutil.copy2(entry / name, folder / "audit" / name)))
            return rows["rows"], paths
        except (OSError, ValueError, KeyError):
            pass  # unreadable: compute it again
    full = run_audit(samples=AUDIT_SAMPLES, seed=seed)
    rows = [{k: r[k] for k in AUDIT_KEYS} for r in full]
    if folder is None:
        return rows, []
    notes: dict[str, str] = {}
    paths = audit_figures(rows, folder / "audit", notes)
    paths += audit_math(full, folder / "audit", notes)
    if entry is not None:
        tmp = None
        try:
            cache.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=cache, prefix=".audit-"))
            for p in paths:
                shutil.copy2(p, tmp / p.name)
            data = {"rows": rows, "figures": [p.name for p in paths]}
            (tmp / "rows.json").write_text(json.dumps(data), encoding="utf-8")
            os.replace(tmp, entry)  # whole or not at all; a racing writer's copy is the same
        except OSError:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
    return rows, paths


#: The columns of each section's table.
AUDIT_COLUMNS = (
    "formula",
    "verdict",
    "error",
    "as the seed prints it / corrected",
    "correction / explanation",
)
#: The order of verdicts within a section of the seed: the findings first.
VERDICT_ORDER = {"disagrees": 0, "incomplete": 1, "agrees": 2}


def audit_section(rows: list[dict], paths: list[Path]) -> Section:
    """The audit as the seed's sections: per section (its title) a table of its formulas,
    disagreements first, each drawn as printed and as corrected (``audit/math.json`` among
    ``paths``, :func:`audit_math`), then the consequence figures, linked from their rows."""

    counts = {
        v: sum(r["verdict"] == v for r in rows) for v in ("agrees", "disagrees", "incomplete")
    }
    index = next((p for p in paths if p.name == "math.json"), None)
    math = json.loads(index.read_text(encoding="utf-8")) if index is not None else []
    if len(math) != len(rows):
        math = [{} for _ in rows]  # no drawings (an older cache): the table in words
    blocks: list[object] = [
        Paragraph(
            "Every equation the seed report prints (sections 2.1-6), kept verbatim in "
            "models/formulas/seed_*.toml, evaluated at random states of the shipped geometry "
            "and compared with Pinocchio, MuJoCo or the native model. 'agrees' means within "
            "1e-7 relative; 'disagrees' gives the size of the discrepancy and the smallest "
            "correction found (a sign, a swapped symbol, a missing factor), drawn as the "
            "corrected formula with the changed term in a red box; 'incomplete' marks a "
            "formula that lacks a term or a definition. The verdicts are findings about the "
            "seed, not failures of this model, and do not change the exit status. "
            f"Totals: {counts['agrees']} agree, {counts['disagrees']} disagree, "
            f"{counts['incomplete']} incomplete."
        )
    ]
    figures = {p.name for p in paths if p.suffix == ".png"}
    order = {s: k for k, s in enumerate(SECTIONS)}
    sections = sorted({r["section"] for r in rows}, key=lambda s: (order.get(s, len(order)), s))
    for sec in sections:
        picked = sorted(
            (k for k, r in enumerate(rows) if r["section"] == sec),
            key=lambda k: (VERDICT_ORDER.get(rows[k]["verdict"], 3), k),
        )
        blocks.append(Heading(f"{sec} {SECTION_TITLES.get(sec, '')}".strip(), f"audit-{sec}"))
        table = []
        for k in picked:
            r, m = rows[k], math[k]
            drawn: list[object] = []
            if m.get("printed_svg"):
                drawn.append(Image(f"audit/{m['printed_svg']}", f"as printed: {m['printed_tex']}"))
            else:
                drawn.append(f"as printed: {m.get('printed_tex') or r['formula_id']}")
            if m.get("corrected_svg"):
                drawn += ["corrected:", Image(f"audit/{m['corrected_svg']}",
                                             f"corrected: {m['corrected_tex']}")]  # fmt: skip
            words: list[object] = [r["correction"] or r["explanation"]]
            fig = m.get("figure")
            if fig in figures:
                words += [f"What this means: {m['meaning']}",
                          Link(_anchor(fig), "the figure of it")]  # fmt: skip
            table.append([
                f"{r['formula_id']} ({r['system']})",
                r["verdict"],
                "-" if r["error"] is None else float(r["error"]),
                drawn,
                words,
            ])  # fmt: skip
        blocks.append(
            Table(
                list(AUDIT_COLUMNS),
                table,
                ["pass" if rows[k]["verdict"] == "agrees" else "fail" for k in picked],
            )
        )
    for p in paths:
        if p.suffix != ".png":
            continue
        blocks.append(
            Figure(
                f"audit/{p.name}",
                f"{p.stem}: the printed equation simulated next to Pinocchio and MuJoCo.",
                id=_anchor(p.name),
            )
        )
    return Section("audit", "Seed-formula audit", blocks)


def _anchor(figure: str) -> str:
    return "fig-" + re.sub(r"[^A-Za-z0-9_-]+", "-", Path(figure).stem)
