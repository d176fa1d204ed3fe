"""The audit's verdicts: a printed formula on its case, and the search for its smallest correction.

For every :class:`bgcrane.io.seed_published.Formula` the audit binds its symbols from the shipped
models (URDF through ``bgcrane.load(...).chain``, ``models/crane_equipment.toml``), evaluates it at
random states and compares it with the same quantity from Pinocchio, MuJoCo or the native model.
Each symbol takes its true value, so that a formula is judged on its own content (formula by
formula): a printed relation that uses a quantity printed wrongly elsewhere is not blamed for it.

Verdicts, all computed:

* ``agrees``: the largest error, relative to the reference's scale, is within
  :data:`AGREE_TOL`;
* ``disagrees``: it is not; the explanation gives the error and, if the search finds one, the
  smallest correction (fewest edits from :func:`candidate_edits`) that makes the formula agree;
* ``incomplete``: the formula cannot be evaluated as printed: nothing is printed, a symbol is
  never defined (the audit then also reports what a natural definition gives), the printed terms
  have inconsistent sizes, or the only corrections found add a missing term.

The space of edits is :mod:`.edits`'s; :mod:`.rewrite` applies them (and marks what they change).
"""

from __future__ import annotations

import ast
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bgcrane.errors import BgcraneError
from bgcrane.io.seed_published import (
    HELPERS,
    Formula,
    FormulaOverflowError,
    PrintedShapeError,
    UndefinedSymbolError,
    evaluate_expression,
)

from .edits import SWAP_PAIRS, Edit, _short, candidate_edits
from .rewrite import _Prepared

__all__ = [
    "AGREE_TOL",
    "JSON_KEYS",
    "Case",
    "Outcome",
    "judge",
    "search_correction",
]

#: Largest relative error for ``agrees``. The references are exact to round-off (~1e-14) except
#: the central differences of Pinocchio's energies (step 1e-6: truncation ~1e-12, round-off
#: ~1e-10 relative); 1e-7 leaves three orders of margin, while every error found in the seed is
#: above 1e-3.
AGREE_TOL = 1e-7
#: The keys of each formula's entry in the audit's JSON (``--json`` and the report's results).
JSON_KEYS = (
    "section",
    "quantity",
    "formula_id",
    "system",
    "verdict",
    "error",
    "explanation",
    "correction",
)
#: Largest number of single edits for which pairs, and triples, of edits are tried.
PAIR_LIMIT = 160
TRIPLE_LIMIT = 45


@dataclass
class Case:
    """What one formula is compared with on one system.

    Attributes:
        symbols: bound symbols (arrays with the sample axis first).
        reference: the reference value, shape (S, ...).
        source: where the reference comes from, in words.
        kind: ``'value'``, ``'angle'`` or ``'residual'``.
        scale: the scale the error is divided by.
        up_to_constant: compare after removing the mean difference (potentials).
        undefined: natural definitions of symbols the seed never defines: name ->
            (value, description).
        extra_terms: candidate missing terms: symbol -> description (values in ``symbols``).
    """

    symbols: dict[str, object]
    reference: np.ndarray
    source: str
    kind: str = "value"
    scale: float | None = None
    up_to_constant: bool = False
    undefined: dict[str, tuple[object, str]] = field(default_factory=dict)
    extra_terms: dict[str, str] = field(default_factory=dict)


@dataclass
class Outcome:
    """The verdict on one formula.

    Attributes:
        verdict: ``'agrees'``, ``'disagrees'`` or ``'incomplete'``.
        error: the relative error as printed (with natural definitions of undefined symbols),
            or None when it cannot be evaluated.
        explanation: one or two sentences.
        correction: the smallest correction found, in words, or None.
        corrected_expr: the corrected expression, or None.
        marked_expr: the corrected expression with the changed terms in ``MARK(...)``
            (:meth:`_Prepared.marked_source`), or None.
    """

    verdict: str
    error: float | None
    explanation: str
    correction: str | None = None
    corrected_expr: str | None = None
    marked_expr: str | None = None


def _scale(case: Case) -> float:
    """What :func:`_error` divides by: the case's scale, else max |reference| (1 for angles)."""
    if case.scale is not None:
        return case.scale
    scale = float(np.max(np.abs(case.reference))) if case.kind != "angle" else 1.0
    return scale if scale > 0.0 else 1.0


def _error(value: np.ndarray, case: Case, scale: float | None = None) -> float:
    """Largest error of ``value`` against the case's reference over the samples, divided by
    ``scale`` (default :func:`_scale`; the search passes it once computed)."""
    ref = np.asarray(case.reference, dtype=float)
    try:
        value = np.broadcast_to(np.asarray(value, dtype=float), ref.shape)
    except ValueError:
        raise PrintedShapeError(
            f"value of shape {np.shape(value)[1:]} for a quantity of shape {ref.shape[1:]}"
        ) from None
    diff = value - ref
    if case.kind == "angle":
        diff = (diff + np.pi) % (2.0 * np.pi) - np.pi
    if case.up_to_constant:
        diff = diff - diff.mean(axis=0, keepdims=True)
    if scale is None:
        scale = _scale(case)
    err = float(np.max(np.abs(diff))) / scale if diff.size else 0.0
    return err if math.isfinite(err) else math.inf


def _term_shapes(expr: str, symbols: dict[str, object]) -> list[tuple[str, tuple]]:
    """Shapes (after the sample axis) of the top-level terms of a sum."""
    body = ast.parse(expr, mode="eval").body
    terms: list[ast.AST] = []

    def walk(n):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Add | ast.Sub):
            walk(n.left)
            walk(n.right)
        else:
            terms.append(n)

    walk(body)
    out = []
    for t in terms:
        v = evaluate_expression(ast.unparse(t), symbols)
        out.append((_short(t, 40), v.shape[1:] if v.ndim else ()))
    return out


def _fmt(err: float) -> str:
    return f"{err:.3g}" if math.isfinite(err) else "inf"


def search_correction(
    expr: str,
    case: Case,
    *,
    max_depth: int = 3,
    max_evaluations: int = 40000,
    swap_pairs: Sequence[tuple[str, str]] = SWAP_PAIRS,
    available: Sequence[str] = (),
) -> tuple[list[Edit], str, float, list[str]] | None:
    """The smallest set of edits (fewest, then first in :func:`candidate_edits` order) that
    makes the expression agree with the reference.

    Every trial is also judged with the sign of the whole expression flipped (one more edit), so
    a sign error costs no search depth. Pairs are tried when there are at most
    :data:`PAIR_LIMIT` single edits, triples among the :data:`TRIPLE_LIMIT` single edits that
    bring the error down most.

    Args:
        expr: the expression as printed.
        case: symbols and reference.
        max_depth: most edits combined in a trial (the sign flip comes on top).
        max_evaluations: budget of edited expressions evaluated.
        swap_pairs: see :func:`candidate_edits`.
        available: names besides the case's symbols an edit may bring in (helpers such as
            ``sin`` and ``cos`` when a pair exchanges them).

    Returns:
        (edits, corrected expression, its error, other corrections of the same size in words),
        or None if nothing in the space agrees.
    """
    matrix_symbols = [
        k
        for k, v in case.symbols.items()
        if isinstance(v, np.ndarray) and v.ndim >= 3 and v.shape[-1] == v.shape[-2]
    ]
    edits = candidate_edits(
        expr,
        available=[*case.symbols, *available],
        extra_terms=case.extra_terms,
        matrix_symbols=matrix_symbols,
        swap_pairs=swap_pairs,
    )
    prep = _Prepared(expr)
    root = prep.tree.body._idx  # type: ignore[attr-defined]
    whole = next(e for e in edits if e.kind == "sign" and e.target == root)
    edits = [e for e in edits if e is not whole]
    names = dict(HELPERS)
    names.update(case.symbols)
    budget = [max_evaluations]
    hits: list[tuple[int, list[Edit]]] = []
    single_err: dict[int, float] = {}
    memo: dict = {}  # values of the printed expression's subtrees
    scale = _scale(case)

    def trial(combo: Sequence[Edit]) -> None:
        budget[0] -= 1
        try:
            value = np.asarray(prep.value(combo, names, memo), dtype=float)
            err = _error(value, case, scale)
            err_neg = _error(-value, case, scale) if case.kind != "residual" else math.inf
        except (
            BgcraneError, ValueError, TypeError, ZeroDivisionError, IndexError, OverflowError
        ):  # fmt: skip
            return
        if len(combo) == 1:
            single_err[id(combo[0])] = min(err, err_neg)
        if err <= AGREE_TOL:
            hits.append((len(combo), list(combo)))
        elif err_neg <= AGREE_TOL:
            hits.append((len(combo) + 1, [*combo, whole]))

    def compatible(combo: Sequence[Edit]) -> bool:
        targets = [e.target for e in combo if e.target is not None]
        return len(targets) == len(set(targets))

    with np.errstate(all="ignore"):
        trial([])
        for depth in range(1, max_depth + 1):
            if hits and min(h[0] for h in hits) <= depth:
                break
            if depth == 1:
                pool = edits
            elif depth == 2:
                if len(edits) > PAIR_LIMIT:
                    pool = sorted(edits, key=lambda e: single_err.get(id(e), math.inf))
                    pool = pool[:PAIR_LIMIT]
                else:
                    pool = edits
            else:
                pool = sorted(edits, key=lambda e: single_err.get(id(e), math.inf))
                pool = pool[:TRIPLE_LIMIT]
            order = {id(e): k for k, e in enumerate(edits)}
            pool = sorted(pool, key=lambda e: order[id(e)])
            for combo in itertools.combinations(pool, depth):
                if budget[0] <= 0:
                    break
                if depth > 1 and not compatible(combo):
                    continue
                trial(combo)
    if not hits:
        return None
    best = min(h[0] for h in hits)
    same = [h[1] for h in hits if h[0] == best]
    chosen = same[0]
    new = prep.source(chosen)
    err = _error(evaluate_expression(new, case.symbols), case)
    others = ["; ".join(e.text for e in c) for c in same[1:4]]
    return chosen, new, err, others


def judge(
    f: Formula,
    case: Case,
    *,
    max_depth: int = 3,
    swap_pairs: Sequence[tuple[str, str]] = SWAP_PAIRS,
    available: Sequence[str] = (),
) -> Outcome:
    """Evaluate one formula against one case and decide its verdict (see the module docstring).

    Args:
        f: the formula.
        case: symbols, reference and natural definitions.
        max_depth: the correction search's depth (see :func:`search_correction`).
        swap_pairs, available: see :func:`search_correction`.

    Returns:
        The outcome.
    """
    if f.expr is None:
        return Outcome("incomplete", None, "Announced but not printed: nothing to evaluate.")
    symbols = dict(case.symbols)
    notes: list[str] = []
    incomplete = False
    # Symbols the seed never defines: incomplete, then judged with a natural definition.
    for _ in range(len(case.undefined) + 1):
        try:
            with np.errstate(all="ignore"):
                value = evaluate_expression(f.expr, symbols)
            break
        except UndefinedSymbolError as exc:
            name = exc.symbol
            if name not in case.undefined or name in symbols:
                return Outcome("incomplete", None, f"Uses `{name}`, which the seed never defines.")
            symbols[name] = case.undefined[name][0]
            notes.append(f"`{name}` is never defined; taken as {case.undefined[name][1]}")
            incomplete = True
        except PrintedShapeError as exc:
            return Outcome("incomplete", None, f"Cannot be formed as printed: {exc}.")
        except FormulaOverflowError as exc:
            return Outcome("incomplete", None, f"Overflow: {exc}.")
    work = Case(**{**case.__dict__, "symbols": symbols})
    # Terms of inconsistent size (a matrix printed with a row missing).
    shapes = _term_shapes(f.expr, symbols)
    sized = {s for _, s in shapes if s != ()}
    if len(sized) > 1:
        listing = "; ".join(f"`{t}` has shape {s}" for t, s in shapes if s != ())
        return Outcome("incomplete", None, f"Terms of different sizes as printed: {listing}.")
    try:
        err = _error(value, work)
    except PrintedShapeError as exc:
        return Outcome("incomplete", None, f"Wrong size as printed: {exc}.")
    prefix = ("; ".join(notes) + ". ") if notes else ""
    if err <= AGREE_TOL:
        if incomplete:
            return Outcome("incomplete", err, prefix + f"With that, it agrees with {case.source}.")
        return Outcome("agrees", err, f"Agrees with {case.source} (error {_fmt(err)}).")
    hit = search_correction(
        f.expr, work, max_depth=max_depth, swap_pairs=swap_pairs, available=available
    )
    base = prefix + f"Differs from {case.source} by {_fmt(err)} (relative)"
    if hit is None:
        return Outcome(
            "incomplete" if incomplete else "disagrees",
            err,
            base + f"; no correction in the search space (up to {max_depth} edits) makes it agree.",
        )
    edits, new, new_err, others = hit
    words = "; ".join(e.text for e in edits)
    if others:
        words += " (or: " + " | ".join(others) + ")"
    adds = any(e.kind == "add" for e in edits)
    verdict = "incomplete" if (incomplete or adds) else "disagrees"
    return Outcome(
        verdict,
        err,
        base + f"; it agrees (error {_fmt(new_err)}) after: {words}.",
        correction=words,
        corrected_expr=new,
        marked_expr=_Prepared(f.expr).marked_source(edits),
    )
