"""The seed-formula audit as a section of every report."""

from __future__ import annotations

from pathlib import Path

from ..report.html import Figure, Paragraph, Section, Table
from .search import JSON_KEYS as AUDIT_KEYS

__all__ = ["AUDIT_KEYS", "AUDIT_SAMPLES", "audit_section", "run_report_audit"]

#: Random states per system of the report's audit (``validate audit`` uses 24 by default).
AUDIT_SAMPLES = 8


def _digest(seed: int) -> str:
    """SHA-256 of everything the report's audit depends on: bgcrane's sources and the shipped
    model files (:func:`bgcrane.scenarios._inputs_digest`, with numpy's and scipy's versions),
    the audit's and the engines' modules, every file under ``models/`` (the seed's formula
    files included), the versions of Pinocchio, MuJoCo and matplotlib (the references and the
    figures), the sample count and the seed."""
    import hashlib
    from importlib.metadata import PackageNotFoundError, version

    from bgcrane.package_data import data_dir
    from bgcrane.scenarios import _inputs_digest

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


def run_report_audit(*, seed: int, folder: Path | None) -> tuple[list[dict], list[Path]]:
    """Audit every printed formula of the seed; draw the consequence figures into ``folder``.

    The rows and figures are kept in the run cache (:func:`bgcrane.scenarios.run_cache_dir`,
    ``audit_<digest>/``) under the hash of every input (:func:`_digest`): the audit is the
    same for every run until a source, a model file or an engine changes, and a warm run reads
    it back (its correction search alone is about 10 s). The cache is an optimisation only:
    with it off (``BGCRANE_RUN_CACHE=off``) every run computes the audit.
    """
    import json
    import os
    import shutil
    import tempfile

    from bgcrane.scenarios import run_cache_dir

    from .consequences import audit_figures
    from .seed import run_audit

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
    rows = [{k: r[k] for k in AUDIT_KEYS} for r in run_audit(samples=AUDIT_SAMPLES, seed=seed)]
    if folder is None:
        return rows, []
    paths = audit_figures(rows, folder / "audit")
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
