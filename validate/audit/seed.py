"""The seed audit: every formula the seed prints, judged on its cases (``validate audit``).

The formulas are data (``models/formulas/seed_*.toml``, read by
:mod:`bgcrane.io.seed_published`); :func:`run_audit` judges each on the cases of
:mod:`.cases` with the search of :mod:`.search`. A formula file of your own goes through the
same search (:mod:`.formula_audit`).
"""

from __future__ import annotations

from bgcrane.errors import InputError
from bgcrane.io.seed_published import (
    FORMULAS,
    Formula,
)

from .cases import build_cases
from .search import Outcome, judge

__all__ = ["run_audit"]


def run_audit(
    *, samples: int = 24, seed: int = 0, max_depth: int = 3, only: set[str] | None = None
) -> list[dict]:
    """Audit every printed formula of :data:`bgcrane.io.seed_published.FORMULAS`.

    Args:
        samples: random states per system (at least 2).
        seed: seed of the random states.
        max_depth: the correction search's depth.
        only: the formula ids to judge (default: all).

    Returns:
        One dict per (formula, system), in the seed's order, with keys ``section``,
        ``quantity``, ``formula_id``, ``system``, ``printed``, ``verdict``, ``error``,
        ``explanation``, ``correction``, ``corrected_expr``, ``marked_expr`` (the corrected
        expression with the changed terms in ``MARK(...)``), ``reading``.

    Raises:
        InputError: fewer than 2 samples.
    """
    if samples < 2:
        raise InputError("samples", "at least 2", samples)
    cases = build_cases(samples=samples, seed=seed)
    out = []
    for f in FORMULAS.values():
        if only is not None and f.id not in only:
            continue
        keys = [k for k in cases if k[0] == f.id]
        if not keys:
            out.append(_row(f, "-", Outcome("incomplete", None, "No reference is bound.")))
            continue
        for key in keys:
            out.append(_row(f, key[1], judge(f, cases[key], max_depth=max_depth)))
    return out


def _row(f: Formula, system: str, o: Outcome) -> dict:
    return {
        "section": f.section,
        "quantity": f.quantity,
        "formula_id": f.id,
        "system": system,
        "printed": f.printed,
        "verdict": o.verdict,
        "error": o.error,
        "explanation": o.explanation,
        "correction": o.correction,
        "corrected_expr": o.corrected_expr,
        "marked_expr": o.marked_expr,
        "reading": f.reading,
    }
