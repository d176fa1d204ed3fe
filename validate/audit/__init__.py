"""The audit of printed formulas: the seed's and your own, against the engines.

Two audits on the same parts:

* the seed audit (:mod:`.seed`: ``validate audit``, a section of every report): each formula the
  seed prints (``models/formulas/seed_*.toml``) on the cases of :mod:`.cases` (its symbols
  bound from the shipped geometry, its reference from Pinocchio, MuJoCo or the native model);
* the formula-file audit (``validate audit --formulas FILE``), your own formulas for your robot
  file, written in Python or LaTeX (:mod:`.latex`): the file read and checked
  (:mod:`.formula_file`), its units (:mod:`.formula_units`), its symbols bound
  (:mod:`.formula_bind`), its formulas judged (:mod:`.formula_audit`), its equations of motion
  run (:mod:`.formula_motion`), its report (:mod:`.formula_report`).

Both judge a formula on a :class:`Case` with :func:`judge`, which searches the smallest
correction when it disagrees (:mod:`.search`, on the edits of :mod:`.edits` applied by
:mod:`.rewrite`); :mod:`.consequences` simulates what a wrong equation of motion does beside
the engines; :mod:`.section` is the report's section and :mod:`.cli` the command.

The names below are what the package exports.
"""

from .cases import SYSTEM_MODELS, build_cases
from .cli import format_table, main_audit
from .consequences import ROLES, SIM_DURATION_S, SIM_START, audit_figures, simulate_consequence
from .edits import Edit, candidate_edits
from .rewrite import _Prepared as _Prepared  # the evaluator, for its tests
from .rewrite import apply_edits
from .search import (
    AGREE_TOL,
    JSON_KEYS,
    Case,
    Outcome,
    judge,
    search_correction,
)
from .seed import run_audit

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
