"""The audit of printed formulas: the seed's (:mod:`.search`, ``validate audit``), your own
formula file's (:mod:`.formula_file`, ``validate audit --formulas``; LaTeX: :mod:`.latex`),
and its report section (:mod:`.section`).

The names below are the package's public interface (and were those of the single module
``validate/audit.py`` that this package replaces).
"""

from .search import (
    AGREE_TOL,
    JSON_KEYS,
    ROLES,
    SIM_DURATION_S,
    SIM_START,
    SYSTEM_MODELS,
    Case,
    Edit,
    Outcome,
    apply_edits,
    audit_figures,
    build_cases,
    candidate_edits,
    format_table,
    judge,
    main_audit,
    run_audit,
    search_correction,
    simulate_consequence,
)
from .search import _Prepared as _Prepared  # the evaluator, for its tests

__all__ = [
    "AGREE_TOL",
    "JSON_KEYS",
    "ROLES",
    "SIM_DURATION_S",
    "SIM_START",
    "SYSTEM_MODELS",
    "Case",
    "Edit",
    "Outcome",
    "apply_edits",
    "audit_figures",
    "build_cases",
    "candidate_edits",
    "format_table",
    "judge",
    "main_audit",
    "run_audit",
    "search_correction",
    "simulate_consequence",
]
