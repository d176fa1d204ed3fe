"""The seed-formula audit: each printed formula on the shipped geometry against the engines.

For every :class:`bgcrane.seed_published.Formula` the audit binds its symbols from the shipped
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
"""

from __future__ import annotations

import argparse
import ast
import copy
import functools
import itertools
import json
import math
import operator
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError, InputError, ReportError
from bgcrane.seed_published import (
    FORMULAS,
    HELPERS,
    Formula,
    PrintedShapeError,
    UndefinedSymbolError,
    evaluate_expression,
)

__all__ = [
    "AGREE_TOL",
    "Edit",
    "Outcome",
    "apply_edits",
    "audit_figures",
    "candidate_edits",
    "format_table",
    "judge",
    "main_audit",
    "run_audit",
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
#: Finite-difference step for the references built from Pinocchio's energies [rad, rad/s].
FD_STEP = 1e-6
#: Pairs of symbols the correction search may exchange (one occurrence, or all of them).
SWAP_PAIRS: tuple[tuple[str, str], ...] = (
    ("l1", "l2"),
    ("r1", "r2"),
    ("m1", "m2"),
    ("m2", "m3"),
    ("I1", "I2"),
    ("s1", "c1"),
    ("s2", "c2"),
    ("s3", "c3"),
    ("s12", "c12"),
    ("s23", "c23"),
    ("c2", "c23"),
    ("s2", "s23"),
    ("td1", "td2"),
    ("td2", "td3"),
    ("td1", "td3"),
    ("td2", "td12"),
    ("tdd1", "tdd2"),
    ("td1", "tdd1"),
    ("td2", "tdd2"),
    ("th", "td"),
    ("dL_dqdot", "dL_dq"),
    ("Ix2", "Iy2"),
    ("Iy2", "Iz2"),
    ("Ix3", "Iy3"),
    ("Iy3", "Iz3"),
    ("a1", "b1"),
    ("a2", "b2"),
    ("c1_1", "c1_2"),
    ("c2_1", "c2_2"),
)
#: Factors the search may multiply a term by (missing factor) or divide it by (extra factor).
FACTORS: tuple[tuple[str, str], ...] = (("2", "2"), ("0.5", "1/2"), ("g", "g"), ("(1/g)", "1/g"))
#: Largest number of single edits for which pairs, and triples, of edits are tried.
PAIR_LIMIT = 160
TRIPLE_LIMIT = 45


# =============================================================================== edits
@dataclass(frozen=True)
class Edit:
    """One edit of a printed expression.

    Attributes:
        kind: ``'sign'``, ``'drop'``, ``'factor'``, ``'subst'``, ``'swap'``, ``'unit'``,
            ``'ones'``, ``'transpose'``, ``'atan2'`` or ``'add'``.
        target: index of the node edited (pre-order), or None for edits of every occurrence.
        arg: the edit's argument (factor, new name, pair, term name).
        text: the edit in words.
    """

    kind: str
    target: int | None
    arg: object
    text: str


def _parse(expr: str) -> ast.Expression:
    tree = ast.parse(expr, mode="eval")
    for i, node in enumerate(_preorder(tree.body)):
        node._idx = i  # type: ignore[attr-defined]
    return tree


def _preorder(node: ast.AST):
    yield node
    for child in ast.iter_child_nodes(node):
        yield from _preorder(child)


def _is_matrix_literal(node: ast.AST) -> bool:
    return (
        isinstance(node, ast.List)
        and len(node.elts) > 1
        and all(isinstance(e, ast.List) for e in node.elts)
        and len({len(e.elts) for e in node.elts}) == 1
    )


def _call_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        return node.func.id
    return None


def _terms(tree: ast.Expression) -> list[ast.AST]:
    """Nodes that are terms: the whole expression, entries of printed matrices and vectors,
    arguments of functions, and every operand of a sum or difference."""
    out: dict[int, ast.AST] = {tree.body._idx: tree.body}  # type: ignore[attr-defined]
    for node in _preorder(tree.body):
        kids: list[ast.AST] = []
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub):
            kids = [node.left, node.right]
        elif isinstance(node, ast.List):
            kids = [e for e in node.elts if not isinstance(e, ast.List)]
        elif isinstance(node, ast.Call) and _call_name(node) not in ("mat", "matvec", "vec"):
            kids = list(node.args)
        elif isinstance(node, ast.Call) and _call_name(node) == "vec":
            kids = list(node.args)
        for k in kids:
            if isinstance(k, ast.Constant) and k.value == 0:
                continue
            out[k._idx] = k  # type: ignore[attr-defined]
    return [out[i] for i in sorted(out)]


def _short(node: ast.AST, width: int = 48) -> str:
    text = ast.unparse(node)
    return text if len(text) <= width else text[: width - 3] + "..."


def candidate_edits(
    expr: str,
    *,
    available: Sequence[str] = (),
    extra_terms: dict[str, str] | None = None,
    matrix_symbols: Sequence[str] = (),
    swap_pairs: Sequence[tuple[str, str]] = SWAP_PAIRS,
) -> list[Edit]:
    """The explicit space of single edits the correction search tries on an expression.

    * flip the sign of a term; drop a term (an extra term);
    * multiply a term by 2, 1/2, g or 1/g (a missing or extra factor; g only if bound);
    * replace one occurrence of a symbol by its partner in :data:`SWAP_PAIRS`, or exchange the
      two symbols of a pair everywhere (l1↔l2, r1↔r2, sin↔cos, θ̇ index, ...);
    * replace g by 1 everywhere; replace the vector a printed matrix multiplies by ones (an
      extra factor θ̇);
    * transpose a printed matrix or a matrix-valued symbol; arctan(y/x) → atan2(y, x);
    * add or subtract a named missing term (``extra_terms``: symbol -> description).

    Args:
        expr: the printed expression.
        available: names of bound symbols (a substitution needs both names bound).
        extra_terms: candidate missing terms, by the symbol that holds their value.
        matrix_symbols: bound symbols whose values are square matrices.
        swap_pairs: the symbols that may stand for each other (default: the seed's,
            :data:`SWAP_PAIRS`; a formula file's come from its own names).

    Returns:
        Edits, in the order the search prefers among equally small corrections.
    """
    tree = _parse(expr)
    avail = set(available)
    names_here = {n.id for n in _preorder(tree.body) if isinstance(n, ast.Name)}
    terms = _terms(tree)
    root = tree.body._idx  # type: ignore[attr-defined]
    sign, drop, factor, subst, swap, other = [], [], [], [], [], []
    for t in terms:
        i = t._idx  # type: ignore[attr-defined]
        where = "the whole expression" if i == root else f"the term `{_short(t)}`"
        sign.append(Edit("sign", i, None, f"flip the sign of {where}"))
        if i != root:
            drop.append(Edit("drop", i, None, f"drop {where}"))
        for code, label in FACTORS:
            if "g" in code and "g" not in avail:
                continue
            factor.append(Edit("factor", i, code, f"multiply {where} by {label}"))
    partners: dict[str, list[str]] = {}
    for a, b in swap_pairs:
        partners.setdefault(a, []).append(b)
        partners.setdefault(b, []).append(a)
    for node in _preorder(tree.body):
        if isinstance(node, ast.Name) and node.id in partners and node.id in avail:
            for p in partners[node.id]:
                if p in avail:
                    subst.append(
                        Edit("subst", node._idx, p, f"replace one `{node.id}` by `{p}`")  # type: ignore[attr-defined]
                    )
    for a, b in swap_pairs:
        if (a in names_here or b in names_here) and a in avail and b in avail:
            if a in names_here and b in names_here:
                swap.append(Edit("swap", None, (a, b), f"exchange `{a}` and `{b}` everywhere"))
            else:
                old, new = (a, b) if a in names_here else (b, a)
                swap.append(
                    Edit("swap", None, (old, new), f"replace `{old}` by `{new}` everywhere")
                )
    if "g" in names_here:
        other.append(Edit("unit", None, "g", "replace `g` by 1 everywhere (an extra factor g)"))
    for node in _preorder(tree.body):
        i = getattr(node, "_idx", None)
        if _call_name(node) == "matvec" and len(node.args) == 2:
            vec_node = node.args[1]
            if isinstance(vec_node, ast.List):
                other.append(
                    Edit(
                        "ones",
                        i,
                        None,
                        f"drop the vector ({_short(vec_node)}) the matrix multiplies",
                    )
                )
        if _is_matrix_literal(node):
            other.append(Edit("transpose", i, None, "transpose the printed matrix"))
        if isinstance(node, ast.Name) and node.id in matrix_symbols:
            other.append(Edit("transpose", i, None, f"transpose `{node.id}`"))
        if (
            _call_name(node) == "arctan"
            and len(node.args) == 1
            and isinstance(node.args[0], ast.BinOp)
            and isinstance(node.args[0].op, ast.Div)
        ):
            other.append(Edit("atan2", i, None, f"take `{_short(node)}` in its quadrant (atan2)"))
    for name, desc in (extra_terms or {}).items():
        other.append(Edit("add", root, (name, +1), f"add the missing term {desc}"))
        other.append(Edit("add", root, (name, -1), f"subtract the missing term {desc}"))
    return sign + subst + swap + drop + factor + other


class _Prepared:
    """A parsed expression ready for fast edited copies (unchanged subtrees are shared)."""

    def __init__(self, expr: str):
        self.tree = _parse(expr)
        self.size: dict[int, int] = {}
        self.names: dict[str, list[int]] = {}
        #: The node and its ancestors, by node index (what an edit of the node marks).
        self.path: dict[int, tuple[int, ...]] = {}

        def visit(node: ast.AST, above: tuple[int, ...]) -> None:
            i = node._idx  # type: ignore[attr-defined]
            self.path[i] = (*above, i)
            for child in ast.iter_child_nodes(node):
                visit(child, self.path[i])

        visit(self.tree.body, ())
        for node in _preorder(self.tree.body):
            i = node._idx  # type: ignore[attr-defined]
            self.size[i] = sum(1 for _ in _preorder(node))
            if isinstance(node, ast.Name):
                self.names.setdefault(node.id, []).append(i)

    def _plan(self, edits: Sequence[Edit]):
        """(edits by target node, renamed symbols, has_mark): ``has_mark(i)`` says whether
        node i or a node under it is edited."""
        local: dict[int, list[Edit]] = {}
        rename: dict[str, ast.AST] = {}
        for e in edits:
            if e.target is None:
                if e.kind == "swap":
                    a, b = e.arg  # type: ignore[misc]
                    rename[a] = ast.Name(b, ast.Load())
                    if e.text.startswith("exchange"):
                        rename[b] = ast.Name(a, ast.Load())
                elif e.kind == "unit":
                    rename[str(e.arg)] = ast.Constant(1.0)
            else:
                local.setdefault(e.target, []).append(e)
        touched = set(local)
        for name in rename:
            touched.update(self.names.get(name, ()))
        marked: set[int] = set()
        for i in touched:
            marked.update(self.path[i])
        return local, rename, marked.__contains__

    def _rebuild(self, node: ast.AST, plan, locate: bool) -> ast.AST:
        local, rename, has_mark = plan

        def rebuild(node: ast.AST) -> ast.AST:
            i = getattr(node, "_idx", None)
            if i is None or not has_mark(i):
                return node
            new = type(node).__new__(type(node))  # a shallow copy, without copy.copy's detour
            new.__dict__.update(node.__dict__)
            del new._idx  # a copy is no printed node: _eval_node must not memoize it
            for fname in node._fields:
                value = getattr(node, fname, None)
                if isinstance(value, list):
                    setattr(
                        new, fname, [rebuild(v) if isinstance(v, ast.AST) else v for v in value]
                    )
                elif isinstance(value, ast.AST):
                    setattr(new, fname, rebuild(value))
            if isinstance(new, ast.Name) and new.id in rename:
                new = rename[new.id]
                new = _locate(copy.deepcopy(new), node) if locate else new
            for e in local.get(i, ()):
                new = _edit_node(e, new)
                new = _locate(new, node) if locate else new
            return new

        return rebuild(node)

    def edited(self, edits: Sequence[Edit], *, locate: bool = True) -> ast.AST:
        """The edited expression body (inner edits before the outer ones).

        ``locate=False`` leaves the new nodes without source locations and shares the renamed
        symbols' nodes: enough for :func:`_eval_node`, not for ``compile``.
        """
        return self._rebuild(self.tree.body, self._plan(edits), locate)

    def value(self, edits: Sequence[Edit], names: dict[str, object], memo: dict):
        """The edited expression's value, as ``eval`` of the compiled :meth:`edited` tree would
        give it.

        The search's trials share the unchanged subtrees of the printed expression, and so
        their values: ``memo`` (one dict per set of ``names``) keeps the value of each
        original node once computed. Above the edits nothing is copied: a node with an edit
        below it applies its own operation to its children's values; only the subtree of an
        edited node is rebuilt (an edit may look at the shape of what it edits). Each node is
        evaluated by the operation ``eval`` applies (same operands, same order), so the values
        are the same to the bit.

        Raises:
            NameError: an unknown name; whatever the operations raise.
        """
        plan = self._plan(edits)
        local, _, has_mark = plan

        def ev(node: ast.AST):
            i = node._idx  # type: ignore[attr-defined]
            if not has_mark(i):
                return _eval_node(node, names, memo)
            kind = type(node)
            if i in local or kind not in _PASS_THROUGH:
                return _eval_node(self._rebuild(node, plan, False), names, memo)
            if kind is ast.BinOp and type(node.op) in _BINARY:
                left = ev(node.left)
                return _BINARY[type(node.op)](left, ev(node.right))
            if kind is ast.UnaryOp and type(node.op) in _UNARY:
                return _UNARY[type(node.op)](ev(node.operand))
            if kind is ast.List:
                return [ev(e) for e in node.elts]
            if kind is ast.Call and not node.keywords:
                func = ev(node.func)
                return func(*[ev(a) for a in node.args])
            return _eval_node(self._rebuild(node, plan, False), names, memo)

        return ev(self.tree.body)

    def source(self, edits: Sequence[Edit]) -> str:
        """Python source of the edited expression."""
        return ast.unparse(self.edited(edits))


_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.MatMult: operator.matmul,
}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
#: Node types :meth:`_Prepared.value` evaluates from their children's values when only a
#: descendant is edited (a renamed Name is rebuilt: its value changes).
_PASS_THROUGH = (ast.BinOp, ast.UnaryOp, ast.List, ast.Call)


def _eval_node(node: ast.AST, names: dict[str, object], memo: dict):
    """Value of an expression node; original nodes (with ``_idx``) are memoized."""
    original = hasattr(node, "_idx")
    if original:
        try:
            return memo[node]
        except KeyError:
            pass
    kind = type(node)
    if kind is ast.BinOp and type(node.op) in _BINARY:
        left = _eval_node(node.left, names, memo)
        out = _BINARY[type(node.op)](left, _eval_node(node.right, names, memo))
    elif kind is ast.UnaryOp and type(node.op) in _UNARY:
        out = _UNARY[type(node.op)](_eval_node(node.operand, names, memo))
    elif kind is ast.Constant:
        out = node.value
    elif kind is ast.Name:
        try:
            out = names[node.id]
        except KeyError:
            raise NameError(f"name '{node.id}' is not defined", name=node.id) from None
    elif kind is ast.List:
        out = [_eval_node(e, names, memo) for e in node.elts]
    elif kind is ast.Call and not node.keywords:
        func = _eval_node(node.func, names, memo)
        out = func(*[_eval_node(a, names, memo) for a in node.args])
    else:  # anything else: Python's own evaluation of this subtree
        expr = ast.fix_missing_locations(ast.Expression(node))
        out = eval(compile(expr, "<edited>", "eval"), {"__builtins__": {}}, names)
    if original:
        memo[node] = out
    return out


def _locate(new: ast.AST, like: ast.AST) -> ast.AST:
    """Give the nodes an edit created the source location of the node they replace."""
    if isinstance(new, ast.expr) and not hasattr(new, "lineno"):
        ast.copy_location(new, like)
        for child in ast.iter_child_nodes(new):
            _locate(child, like)
    return new


@functools.lru_cache(maxsize=64)
def _factor_node(text: str) -> ast.AST:
    """The parsed factor of a ``factor`` edit (shared between trees: nothing writes to it)."""
    return ast.parse(text, mode="eval").body


def _edit_node(e: Edit, node: ast.AST) -> ast.AST:
    if e.kind == "sign":
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return node.operand
        return ast.UnaryOp(ast.USub(), node)
    if e.kind == "drop":
        return ast.Constant(0.0)
    if e.kind == "factor":
        return ast.BinOp(node, ast.Mult(), _factor_node(str(e.arg)))
    if e.kind == "subst":
        return ast.Name(str(e.arg), ast.Load())
    if e.kind == "ones" and isinstance(node, ast.Call):
        vec_node = node.args[1]
        n = len(vec_node.elts) if isinstance(vec_node, ast.List) else 1
        return ast.Call(
            node.func,
            [node.args[0], ast.List([ast.Constant(1.0) for _ in range(n)], ast.Load())],
            [],
        )
    if e.kind == "transpose":
        if isinstance(node, ast.List) and all(isinstance(r, ast.List) for r in node.elts):
            rows = [r.elts for r in node.elts]
            return ast.List(
                [ast.List(list(col), ast.Load()) for col in zip(*rows, strict=True)], ast.Load()
            )
        return ast.Call(ast.Name("T_", ast.Load()), [node], [])
    if e.kind == "atan2" and isinstance(node, ast.Call):
        frac = node.args[0]
        if not (isinstance(frac, ast.BinOp) and isinstance(frac.op, ast.Div)):
            return node
        return ast.Call(ast.Name("atan2", ast.Load()), [frac.left, frac.right], [])  # type: ignore[attr-defined]
    if e.kind == "add":
        name, sgn = e.arg  # type: ignore[misc]
        op = ast.Add() if sgn > 0 else ast.Sub()
        return ast.BinOp(node, op, ast.Name(name, ast.Load()))
    return node


def apply_edits(expr: str, edits: Sequence[Edit]) -> str:
    """The expression with the edits applied (inner edits before the outer ones).

    Args:
        expr: the printed expression.
        edits: edits from :func:`candidate_edits` of the same expression.

    Returns:
        The edited expression (Python source).
    """
    return _Prepared(expr).source(edits)


# =============================================================================== judging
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
    """

    verdict: str
    error: float | None
    explanation: str
    correction: str | None = None
    corrected_expr: str | None = None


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
        except (BgcraneError, ValueError, TypeError, ZeroDivisionError, IndexError):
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
    )


# =============================================================================== bindings
SYSTEM_MODELS = ("pendulum", "arm", "crane")
#: Joint ranges sampled on the crane [rad]: slew all round, luff and knuckle inside the URDF
#: limits (the cylinder triangles are only meaningful there).
CRANE_RANGES = ((-np.pi, np.pi), (-0.1, 1.2), (-2.3, 0.2))


def _trig(th: Sequence[np.ndarray]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    n = len(th)
    for i in range(n):
        out[f"s{i + 1}"] = np.sin(th[i])
        out[f"c{i + 1}"] = np.cos(th[i])
        for j in range(i + 1, n):
            out[f"s{i + 1}{j + 1}"] = np.sin(th[i] + th[j])
            out[f"c{i + 1}{j + 1}"] = np.cos(th[i] + th[j])
    return out


class _System:
    """Samples of one multibody model with its native and Pinocchio quantities."""

    def __init__(self, name: str, samples: int, rng: np.random.Generator):
        import bgcrane

        from ..engines.pinocchio_backend import PinocchioModel

        self.name = name
        self.model = bgcrane.load(name)
        self.pin = PinocchioModel(self.model.urdf_path, self.model.joint_names)
        n = self.model.dof
        if name == "crane":
            q = np.column_stack([rng.uniform(lo, hi, samples) for lo, hi in CRANE_RANGES])
        else:
            q = rng.uniform(-np.pi, np.pi, (samples, n))
        v = rng.uniform(-1.0, 1.0, (samples, n))
        gscale = float(np.max(np.abs(self.pin.gravity_torque(q))))
        tau = rng.uniform(-gscale, gscale, (samples, n))
        if name == "pendulum":
            tau[:] = 0.0  # the printed equation of motion is the free swing
        self.q, self.v, self.tau = q, v, tau
        self.qdd = self.pin.forward_dynamics(q, v, tau)
        self.gscale = gscale

    # -------------------------------------------------------------- native symbols
    def bind(self, q, v, qdd, tau) -> dict[str, object]:
        """Symbols of the general formulas (2.1, 3.1) from the native model."""
        m = self.model
        mm = m.mass_matrix(q)
        dm = m.mass_matrix_derivative(q)  # [b, k, i, j] = dM_ij/dq_k
        mdot = np.einsum("bkij,bk->bij", dm, v)
        grav = m.gravity_torque(q)
        dl_dq = 0.5 * np.einsum("bi,bkij,bj->bk", v, dm, v) - grav
        mv = np.einsum("bij,bj->bi", mm, v)
        pdot = np.einsum("bij,bj->bi", mm, qdd) + np.einsum("bij,bj->bi", mdot, v)
        return {
            "E": tau,
            "dL_dq": dl_dq,
            "dL_dqdot": mv,
            "ddt_dL_dqdot": pdot,
            "pdot": pdot,
            "e_prime": dl_dq,
            "T": m.kinetic_energy(q, v),
            "V": m.potential_energy(q),
            "g": -float(m.gravity_m_s2[2]),
            "th": q,
            "td": v,
            "tdd": qdd,
            "Mdot_v": np.einsum("bij,bj->bi", mdot, v),
            "dT_dq": 0.5 * np.einsum("bi,bkij,bj->bk", v, dm, v),
            "minus_dV_dq": -grav,
        }

    # -------------------------------------------------------------- Pinocchio references
    def pin_energy_gradients(self):
        """∂T/∂q, ∂L/∂q and ∂T/∂q̇ by central differences of Pinocchio's energies."""
        pin, q, v = self.pin, self.q, self.v
        n = q.shape[1]
        dT = np.zeros_like(q)
        dV = np.zeros_like(q)
        dTv = np.zeros_like(q)
        h = FD_STEP
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            dT[:, k] = (pin.kinetic_energy(q + e, v) - pin.kinetic_energy(q - e, v)) / (2 * h)
            dV[:, k] = (pin.potential_energy(q + e) - pin.potential_energy(q - e)) / (2 * h)
            dTv[:, k] = (pin.kinetic_energy(q, v + e) - pin.kinetic_energy(q, v - e)) / (2 * h)
        return dT, dT - dV, dTv

    def pin_links(self):
        """Per-body COM position and velocity (world), local twist at the COM and energy."""
        import pinocchio

        pm = self.pin
        model, data = pm.model, pm.data
        nb = model.njoints - 1
        S = self.q.shape[0]
        com = np.zeros((S, nb, 3))
        vcom = np.zeros((S, nb, 3))
        twist = np.zeros((S, nb, 6))
        energy = np.zeros((S, nb))
        for s in range(S):
            pinocchio.forwardKinematics(model, data, pm.to_pin_q(self.q[s]), self.v[s])
            for j in range(1, model.njoints):
                oMi = data.oMi[j]
                lever = np.array(model.inertias[j].lever)
                vel = data.v[j]
                w = np.array(vel.angular)
                vl = np.array(vel.linear) + np.cross(w, lever)
                com[s, j - 1] = np.array(oMi.act(lever))
                vcom[s, j - 1] = np.array(oMi.rotation) @ vl
                twist[s, j - 1, :3] = vl
                twist[s, j - 1, 3:] = w
                vv = np.array(vel.vector)
                energy[s, j - 1] = 0.5 * vv @ np.array(model.inertias[j].matrix()) @ vv
        return com, vcom, twist, energy

    def pin_dynamics(self):
        """Pinocchio's M, C(q, v), g, Ṁ = C + Cᵀ and the residual scale."""
        pm = self.pin
        mm = pm.mass_matrix(self.q)
        cc = pm.coriolis_matrix(self.q, self.v)
        grav = pm.gravity_torque(self.q)
        mdot = cc + np.swapaxes(cc, -1, -2)
        mqdd = np.einsum("bij,bj->bi", mm, self.qdd)
        scale = float(
            np.max(np.abs(mqdd))
            + np.max(np.abs(np.einsum("bij,bj->bi", cc, self.v)))
            + np.max(np.abs(grav))
            + np.max(np.abs(self.tau))
        )
        return mm, cc, grav, mdot, scale


def _general_cases(sys_: _System, fid: str) -> Case | None:
    """Cases of the general formulas of sections 2.1 and 3.1 on one model."""
    sym = sys_.bind(sys_.q, sys_.v, sys_.qdd, sys_.tau)
    _mm, _cc, _g, _mdot, scale = sys_.pin_dynamics()
    _dT, dL, dTv = sys_.pin_energy_gradients()
    zero = np.zeros_like(sys_.q)
    src = f"Pinocchio ({sys_.name})"
    if fid == "2.1.lagrange_equation":
        return Case(sym, zero, src + ": aba's motion", kind="residual", scale=scale)
    if fid == "2.1.lagrangian":
        ref = sys_.pin.kinetic_energy(sys_.q, sys_.v) - sys_.pin.potential_energy(sys_.q)
        return Case(sym, ref, src + ": T − V", up_to_constant=True)
    if fid == "3.1.momentum":
        return Case(sym, dTv, src + ": ∂T/∂q̇ (central differences)")
    if fid == "3.1.generalised_force":
        return Case(sym, dL, src + ": ∂L/∂q (central differences)")
    if fid == "3.1.momentum_equation":
        return Case(sym, zero, src + ": aba's motion", kind="residual", scale=scale)
    return None


def _pendulum_cases(sys_: _System) -> dict[str, Case]:
    chain = sys_.model.chain
    body = chain.bodies[0]
    joint = chain.joints[0]
    axis = joint.axis / np.linalg.norm(joint.axis)
    q, v, qdd = sys_.q[:, 0], sys_.v[:, 0], sys_.qdd[:, 0]
    jc = sys_.model.point_jacobian(sys_.q, body.name, body.com_m)[:, :, 0]  # (S, 3)
    tangent = jc / np.linalg.norm(jc, axis=-1, keepdims=True)
    tip = chain.frames[sys_.model.tip_frame].placement[:3, 3]
    sym: dict[str, object] = {
        "m": body.mass_kg,
        "l": float(np.linalg.norm(tip)),
        "I": float(axis @ body.inertia_com @ axis),
        "g": 9.81,
        "th": q,
        "td": v,
        "tdd": qdd,
        "v": np.einsum("bi,bi->b", tangent, jc * v[:, None]),
    }
    mm, _cc, _grav, mdot, scale = sys_.pin_dynamics()
    _dT, dL, _dTv = sys_.pin_energy_gradients()
    _com, vcom, _tw, _en = sys_.pin_links()
    inertia_pin = np.array(sys_.pin.model.inertias[1].inertia)
    T = sys_.pin.kinetic_energy(sys_.q, sys_.v)
    src = "Pinocchio (pendulum)"
    return {
        "2.2.kinetic_energy.parts": Case(sym, T, src + ": kinetic energy"),
        "2.2.kinetic_energy.closed": Case(sym, T, src + ": kinetic energy"),
        "2.2.com_speed": Case(
            sym, np.einsum("bi,bi->b", tangent, vcom[:, 0]), src + ": COM velocity along its path"
        ),
        "2.2.inertia": Case(
            sym, np.full(q.shape, axis @ inertia_pin @ axis), src + ": the body's COM inertia"
        ),
        "2.2.potential_energy": Case(
            sym, sys_.pin.potential_energy(sys_.q), src + ": potential energy", up_to_constant=True
        ),
        "2.2.ddt_dL_dthetadot": Case(
            sym,
            (np.einsum("bij,bj->bi", mm, sys_.qdd) + np.einsum("bij,bj->bi", mdot, sys_.v))[:, 0],
            src + ": M θ̈ + Ṁ θ̇",
        ),
        "2.2.dL_dtheta": Case(sym, dL[:, 0], src + ": ∂L/∂θ (central differences)"),
        "2.2.equation_of_motion": Case(
            sym, np.zeros(q.shape), src + ": aba's free swing", kind="residual", scale=scale
        ),
    }


def _arm_cases(sys_: _System) -> dict[str, Case]:
    model = sys_.model
    chain = model.chain
    b1, b2 = chain.bodies
    ax1 = chain.joints[0].axis / np.linalg.norm(chain.joints[0].axis)
    ax2 = chain.joints[1].axis / np.linalg.norm(chain.joints[1].axis)
    q, v, qdd, tau = sys_.q, sys_.v, sys_.qdd, sys_.tau
    vc1 = np.einsum("bij,bj->bi", model.point_jacobian(q, b1.name, b1.com_m), v)
    vc2 = np.einsum("bij,bj->bi", model.point_jacobian(q, b2.name, b2.com_m), v)
    sym: dict[str, object] = {
        "m1": b1.mass_kg,
        "m2": b2.mass_kg,
        "r1": float(b1.com_m[0]),
        "r2": float(b2.com_m[0]),
        "l1": float(chain.joints[1].origin[0, 3]),
        "l2": float(chain.frames[model.tip_frame].placement[0, 3]),
        "I1": float(ax1 @ b1.inertia_com @ ax1),
        "I2": float(ax2 @ b2.inertia_com @ ax2),
        "g": 9.81,
        "th1": q[:, 0],
        "th2": q[:, 1],
        "td1": v[:, 0],
        "td2": v[:, 1],
        "td12": v[:, 0] + v[:, 1],
        "tdd1": qdd[:, 0],
        "tdd2": qdd[:, 1],
        "E1": tau[:, 0],
        "E2": tau[:, 1],
        "v1": np.linalg.norm(vc1, axis=-1),
        "v2": np.linalg.norm(vc2, axis=-1),
        **_trig([q[:, 0], q[:, 1]]),
    }
    gen = sys_.bind(q, v, qdd, tau)
    sym["dT_dq"] = gen["dT_dq"]
    sym["minus_dV_dq"] = gen["minus_dV_dq"]
    sym["Mdot_v"] = gen["Mdot_v"]
    mm, _cc, _g, mdot, scale = sys_.pin_dynamics()
    _dT, dL, _dTv = sys_.pin_energy_gradients()
    com, vcom, _tw, _en = sys_.pin_links()
    z0 = float(chain.joints[0].origin[2, 3])
    src = "Pinocchio (arm)"
    T = sys_.pin.kinetic_energy(q, v)
    pdot = np.einsum("bij,bj->bi", mm, qdd) + np.einsum("bij,bj->bi", mdot, v)
    cases = {
        "2.3.kinetic_energy": Case(sym, T, src + ": kinetic energy"),
        "2.3.x1": Case(sym, com[:, 0, 0], src + ": COM 1 world x"),
        "2.3.y1": Case(sym, com[:, 0, 2] - z0, src + ": COM 1 height above the shoulder"),
        "2.3.xd1": Case(sym, vcom[:, 0, 0], src + ": COM 1 velocity x"),
        "2.3.yd1": Case(sym, vcom[:, 0, 2], src + ": COM 1 velocity z"),
        "2.3.x2": Case(sym, com[:, 1, 0], src + ": COM 2 world x"),
        "2.3.y2": Case(sym, com[:, 1, 2] - z0, src + ": COM 2 height above the shoulder"),
        "2.3.xd2": Case(sym, vcom[:, 1, 0], src + ": COM 2 velocity x"),
        "2.3.yd2": Case(sym, vcom[:, 1, 2], src + ": COM 2 velocity z"),
        "2.3.potential_energy": Case(
            sym, sys_.pin.potential_energy(q), src + ": potential energy", up_to_constant=True
        ),
        "2.3.M11": Case(sym, mm[:, 0, 0], src + ": crba M[0,0]"),
        "2.3.M12": Case(sym, mm[:, 0, 1], src + ": crba M[0,1]"),
        "2.3.M21": Case(sym, mm[:, 1, 0], src + ": crba M[1,0]"),
        "2.3.M22": Case(sym, mm[:, 1, 1], src + ": crba M[1,1]"),
        "2.3.ddt_dL_dthetadot": Case(sym, pdot, src + ": M θ̈ + Ṁ θ̇", extra_terms={"Mdot_v": "Ṁ θ̇"}),
        "2.3.dL_dtheta": Case(
            sym,
            dL,
            src + ": ∂L/∂θ (central differences)",
            extra_terms={"dT_dq": "∂T/∂θ", "minus_dV_dq": "−∂V/∂θ"},
        ),
        "2.3.equation_of_motion": Case(
            sym, np.zeros_like(q), src + ": aba's motion", kind="residual", scale=scale
        ),
    }
    return cases


def _crane_geometry(model, equipment):
    """The seed's a', b', a, b, c of each cylinder (magnitudes) from the mounts, see 6.*."""
    chain = model.chain
    out = {}
    for k, cyl in enumerate(equipment.cylinders.values(), start=1):
        j = chain.joint_names.index(cyl.joint)
        joint = chain.joints[j]
        hinge = joint.origin[:3, 3]
        e_parent = hinge / np.linalg.norm(hinge)
        if j + 1 < chain.dof:
            nxt = chain.joints[j + 1].origin[:3, 3]
        else:
            nxt = chain.frames[model.tip_frame].placement[:3, 3]
        e_child = nxt / np.linalg.norm(nxt)
        base = chain.frames[cyl.base_link].placement
        u0 = base[:3, :3] @ cyl.base_point_m + base[:3, 3] - hinge
        rod = chain.frames[cyl.rod_link].placement
        w0 = rod[:3, :3] @ cyl.rod_point_m + rod[:3, 3]
        out[f"a{k}"] = abs(float(u0 @ e_parent))
        out[f"c{k}_1"] = float(np.linalg.norm(u0 - (u0 @ e_parent) * e_parent))
        out[f"b{k}"] = abs(float(w0 @ e_child))
        out[f"c{k}_2"] = float(np.linalg.norm(w0 - (w0 @ e_child) * e_child))
    return out


def _crane_cases(sys_: _System) -> dict[str, Case]:
    from bgcrane.cylinders import transformer_matrix
    from bgcrane.equipment import load_equipment

    from ..engines.mujoco_backend import MujocoSystem
    from ..engines.mujoco_backend import load_model as load_mjcf

    model = sys_.model
    chain = model.chain
    column, boom, jib = chain.bodies
    q, v = sys_.q, sys_.v
    S, n = q.shape
    mm_n = model.mass_matrix(q)
    dm = model.mass_matrix_derivative(q)  # [b, k, i, j]
    cor_n = model.coriolis_matrix(q, v)
    # Christoffel symbols c_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), native.
    chris = 0.5 * (
        np.einsum("bkij->bijk", dm) + np.einsum("bjik->bijk", dm) - np.einsum("bijk->bijk", dm)
    )
    sym: dict[str, object] = {
        "m2": boom.mass_kg,
        "m3": jib.mass_kg,
        "l1": float(chain.joints[2].origin[0, 3]),
        "l2": float(chain.frames[model.tip_frame].placement[0, 3]),
        "r1": float(boom.com_m[0]),
        "r2": float(jib.com_m[0]),
        "Iz1": float(column.inertia_com[2, 2]),
        "Ix2": float(boom.inertia_com[1, 1]),
        "Iy2": float(boom.inertia_com[0, 0]),
        "Iz2": float(boom.inertia_com[2, 2]),
        "Ix3": float(jib.inertia_com[1, 1]),
        "Iy3": float(jib.inertia_com[0, 0]),
        "Iz3": float(jib.inertia_com[2, 2]),
        "g": 9.81,
        "th": q,
        "td": v,
        "M": mm_n,
        "I": mm_n,
        "C": cor_n,
        "dI_dtheta": cor_n,
        **{f"th{i + 1}": q[:, i] for i in range(n)},
        **{f"td{i + 1}": v[:, i] for i in range(n)},
        **_trig([q[:, 0], q[:, 1], q[:, 2]]),
    }
    for i, j, k in itertools.product(range(3), repeat=3):
        name = f"C{i + 1}{j + 1}{k + 1}"
        if name != "C211":
            sym[name] = chris[:, i, j, k]
    undefined: dict[str, tuple[object, str]] = {
        "C211": (chris[:, 1, 0, 0], "the Christoffel symbol c_211 of the model"),
        "I_1": (sym["l1"], "l_1 (the boom length)"),
    }
    # Section 4 per-link stacks: body axes at the COM.
    names = [b.name for b in chain.bodies]
    rot = np.stack([model.frame_placement(q, nm)[:, :3, :3] for nm in names], axis=1)
    jlin = model.com_jacobians(q)  # (S, links, 3, n) world
    jang = np.stack([model.frame_jacobian(q, nm)[:, 3:] for nm in names], axis=1)
    rt = np.swapaxes(rot, -1, -2)
    j_local = np.concatenate([rt @ jlin, rt @ jang], axis=-2)  # (S, links, 6, n)
    m_i = np.array([b.mass_kg for b in chain.bodies])
    big_m = np.zeros((len(names), 6, 6))
    for li, b in enumerate(chain.bodies):
        big_m[li, :3, :3] = b.mass_kg * np.eye(3)
        big_m[li, 3:, 3:] = b.inertia_com
    sym["v_i"] = np.einsum("blij,bj->bli", j_local, v)
    sym["m_i"] = m_i
    sym["h_i"] = np.stack(
        [model.point_position(q, b.name, b.com_m)[:, 2] for b in chain.bodies], axis=1
    )
    undefined["J_i"] = (j_local, "the model's COM Jacobians in body axes")
    undefined["M_i"] = (big_m, "diag(m_i, m_i, m_i, I_i) from the URDF")
    # Cylinders.
    eq = load_equipment()
    sym.update(_crane_geometry(model, eq))
    for k, cyl in enumerate(eq.cylinders.values(), start=1):
        p_b = model.point_position(q, cyl.base_link, cyl.base_point_m)
        p_r = model.point_position(q, cyl.rod_link, cyl.rod_point_m)
        hinge = model.frame_position(q, cyl.rod_link)
        u, w = p_b - hinge, p_r - hinge
        nu, nw = np.linalg.norm(u, axis=-1), np.linalg.norm(w, axis=-1)
        cosang = np.clip(np.einsum("bi,bi->b", u, w) / (nu * nw), -1.0, 1.0)
        sym[f"th{k + 1}p"] = np.arccos(cosang)
        sym[f"a{k}p"] = float(nu[0])
        sym[f"b{k}p"] = float(nw[0])
        sym[f"L{k}"] = np.linalg.norm(p_r - p_b, axis=-1)
    sym["T"] = transformer_matrix(model, eq, q, method="general")
    rng = np.random.default_rng(12345)
    limits = np.array(
        [eq.slew_motor.max_torque_n_m] + [c.max_force_n for c in eq.cylinders.values()]
    )
    force = rng.uniform(-1.0, 1.0, (S, 3)) * limits
    sym["F"] = force
    sym["J"] = model.tip_jacobian(q)
    # References.
    mm, cc, grav, _mdot, _scale = sys_.pin_dynamics()
    dT, _dL, dTv = sys_.pin_energy_gradients()
    _com, _vcom, twist, energy = sys_.pin_links()
    pin = sys_.pin
    chris_pin = np.zeros((S, 3, 3, 3))
    for k in range(3):
        e = np.zeros((S, 3))
        e[:, k] = 1.0
        chris_pin[:, :, :, k] = pin.coriolis_matrix(q, e)
    h = FD_STEP
    mdot_fd = (pin.mass_matrix(q + h * v) - pin.mass_matrix(q - h * v)) / (2 * h)
    mj = MujocoSystem.from_model(load_mjcf("crane", without_payload=True))
    ids = mj.actuator_ids(["slew_motor", "boom_cylinder_force", "jib_cylinder_force"])
    lengths = np.zeros((S, 3))
    moments = np.zeros((S, 3, 3))
    qfrc = np.zeros((S, 3))
    for s in range(S):
        moments[s] = mj.actuator_moments(q[s])[ids].T
        lengths[s] = mj.actuator_lengths()[ids]
        mj.data.ctrl[:] = 0.0
        mj.data.ctrl[ids] = force[s]
        import mujoco

        mujoco.mj_forward(mj.model, mj.data)
        qfrc[s] = mj.data.qfrc_actuator[mj.dof_index]
    jtip = pin.frame_jacobian(q, model.tip_frame)[:, :3]
    src = "Pinocchio (crane)"
    msrc = "MuJoCo (crane)"
    gdiag = np.zeros((S, 3, 3))
    for i in range(3):
        gdiag[:, i, i] = -grav[:, i]
    cases = {
        "4.com_velocity": Case(sym, twist.reshape(S, 3, 6), src + ": body twists at the COMs"),
        "4.link_kinetic_energy": Case(sym, energy, src + ": ½ vᵀ I v per body"),
        "4.link_kinetic_energy.jacobian": Case(sym, energy, src + ": ½ vᵀ I v per body"),
        "4.kinetic_energy": Case(sym, pin.kinetic_energy(q, v), src + ": kinetic energy"),
        "4.mass_matrix.sum": Case(sym, mm, src + ": crba"),
        "4.potential_energy": Case(sym, pin.potential_energy(q), src + ": potential energy"),
        "4.lagrangian": Case(
            sym, pin.kinetic_energy(q, v) - pin.potential_energy(q), src + ": T − V"
        ),
        "4.I11": Case(sym, mm[:, 0, 0], src + ": crba M[0,0]"),
        "4.I22": Case(sym, mm[:, 1, 1], src + ": crba M[1,1]"),
        "4.I23": Case(sym, mm[:, 1, 2], src + ": crba M[1,2]"),
        "4.I32": Case(sym, mm[:, 2, 1], src + ": crba M[2,1]"),
        "4.I33": Case(sym, mm[:, 2, 2], src + ": crba M[2,2]"),
        "4.I_zero": Case(
            sym,
            np.stack([mm[:, 0, 1], mm[:, 0, 2], mm[:, 1, 0], mm[:, 2, 0]], axis=-1),
            src + ": crba",
            scale=float(np.max(np.abs(mm))),
        ),
        "4.momentum": Case(sym, dTv, src + ": ∂T/∂θ̇ (central differences)"),
        "4.dT_dtheta": Case(sym, dT, src + ": ∂T/∂θ (central differences)"),
        "4.C_matrix": Case(sym, cc, src + ": computeCoriolisMatrix", undefined=undefined),
        "4.C_is_dI_dtheta": Case(sym, mdot_fd, src + ": İ (central differences of crba)"),
        "4.dV_dtheta": Case(sym, grav, src + ": computeGeneralizedGravity"),
        "6.gravity_transformer": Case(
            sym, gdiag, src + ": diag(−g(θ))", scale=float(np.max(np.abs(grav)))
        ),
        "6.actuator_transformer": Case(sym, moments, msrc + ": actuator moments (dL/dθ)ᵀ"),
        "6.joint_torques": Case(sym, qfrc, msrc + ": qfrc_actuator"),
        "6.L1": Case(sym, lengths[:, 1], msrc + ": boom cylinder tendon length"),
        "6.L2": Case(sym, lengths[:, 2], msrc + ": jib cylinder tendon length"),
        "6.theta2": Case(sym, q[:, 1], "the sampled joint angle θ2", kind="angle"),
        "6.theta3": Case(sym, q[:, 2], "the sampled joint angle θ3", kind="angle"),
        "6.tip_jacobian": Case(sym, jtip, src + ": frame Jacobian of jib_tip (linear rows)"),
        "6.tip_velocity": Case(sym, np.einsum("bij,bj->bi", jtip, v), src + ": jib_tip velocity"),
    }
    christoffel = {
        "4.C112": (0, 0, 1),
        "4.C113": (0, 0, 2),
        "4.C121": (0, 1, 0),
        "4.C131": (0, 2, 0),
        "4.C223": (1, 1, 2),
        "4.C232": (1, 2, 1),
        "4.C233": (1, 2, 2),
        "4.C233.repeated": (1, 2, 2),
        "4.C311": (2, 0, 0),
        "4.C322": (2, 1, 1),
    }
    cscale = float(np.max(np.abs(chris_pin)))
    for fid, (i, j, k) in christoffel.items():
        cases[fid] = Case(
            sym,
            chris_pin[:, i, j, k],
            src + f": Christoffel c_{i + 1}{j + 1}{k + 1} (C(q, e_{k + 1}))",
            scale=cscale,
        )
    for fid in (
        "4.com_velocity",
        "4.link_kinetic_energy",
        "4.link_kinetic_energy.jacobian",
        "4.mass_matrix.sum",
        "4.C112",
        "4.C113",
    ):
        cases[fid].undefined = undefined
    return cases


def _wire_cases(samples: int, rng: np.random.Generator) -> dict[str, Case]:
    import mujoco

    import bgcrane
    from bgcrane.equipment import load_equipment

    from ..engines.mujoco_backend import MujocoSystem
    from ..engines.mujoco_backend import load_model as load_mjcf

    eq = load_equipment()
    wire, payload = eq.wire, eq.payload
    mj = MujocoSystem.from_model(load_mjcf("crane"))
    m, d = mj.model, mj.data
    tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "wire")
    k_mj = float(m.tendon_stiffness[tid])
    c_mj = float(m.tendon_damping[tid])
    l0 = float(m.tendon_lengthspring[tid][1])
    crane = bgcrane.load("crane")
    dz = np.zeros(samples)
    zdot = np.zeros(samples)
    tension = np.zeros(samples)
    qa = int(m.jnt_dofadr[mj.free_joint])
    for s in range(samples):
        qc = np.array([rng.uniform(lo, hi) for lo, hi in CRANE_RANGES])
        tip = crane.point_position(qc, wire.link, wire.point_m)
        direction = np.array([*rng.normal(0.0, 0.2, 2), -1.0])
        direction /= np.linalg.norm(direction)
        stretch = rng.uniform(0.005, 0.05)  # taut: 'the wire is assumed always tensioned'
        pos = tip + direction * (l0 + stretch)
        state_q = np.concatenate([qc, pos])
        state_v = rng.uniform(-0.3, 0.3, 6)
        # The stretch rate set so that the damper force is at most 1e-3 of the spring's:
        # there every wire law MuJoCo has had is the seed's F = k Δz + c ż, a cable
        # (MuJoCo >= 4.1) up to its cubic term (D/S)³/2 ≤ 5e-10 of F, far below the
        # audit's 1e-7, while the damping term (~1e-3 of F) is still seen.
        jac = crane.point_jacobian(qc, wire.link, wire.point_m)
        rate = rng.uniform(-1.0, 1.0) * 1e-3 * k_mj * stretch / c_mj
        rel = state_v[3:] - jac @ state_v[:3]
        state_v[3:] += (rate - float(rel @ direction)) * direction
        mj.set_state(state_q, state_v)
        hook = d.xpos[m.jnt_bodyid[mj.free_joint]]
        unit = (hook - tip) / np.linalg.norm(hook - tip)
        dz[s] = float(d.ten_length[tid]) - l0
        zdot[s] = float(d.ten_velocity[tid])
        passive = d.qfrc_spring[qa : qa + 3] + d.qfrc_damper[qa : qa + 3]
        tension[s] = -float(passive @ unit)
    ones = np.ones(samples)
    area_mj = k_mj * wire.unstretched_length_m / wire.e_modulus_pa
    sym: dict[str, object] = {
        "E": wire.e_modulus_pa,
        "A": area_mj,
        "l": wire.unstretched_length_m,
        "d": wire.diameter_m,
        "m": payload.mass_kg,
        "k": k_mj,
        "c_d": c_mj,
        "dz": dz,
        "zdot": zdot,
    }
    src = "MuJoCo (crane with wire)"
    return {
        "5.force": Case(sym, tension, src + ": wire tension from qfrc_spring + qfrc_damper"),
        "5.stiffness": Case(sym, k_mj * ones, src + ": tendon stiffness"),
        "5.area": Case(
            sym, area_mj * ones, src + ": area implied by the tendon stiffness, k l / E"
        ),
        "5.damping": Case(sym, c_mj * ones, src + ": tendon damping"),
    }


def build_cases(*, samples: int = 24, seed: int = 0) -> dict[tuple[str, str], Case]:
    """Every (formula id, system) case of the audit.

    Args:
        samples: random states per system.
        seed: seed of the random states.

    Returns:
        {(formula_id, system): Case}.
    """
    rng = np.random.default_rng(seed)
    cases: dict[tuple[str, str], Case] = {}
    systems = {name: _System(name, samples, rng) for name in SYSTEM_MODELS}
    for f in FORMULAS.values():
        if f.system == "all":
            for name, s in systems.items():
                c = _general_cases(s, f.id)
                if c is not None:
                    cases[(f.id, name)] = c
    for fid, c in _pendulum_cases(systems["pendulum"]).items():
        cases[(fid, "pendulum")] = c
    for fid, c in _arm_cases(systems["arm"]).items():
        cases[(fid, "arm")] = c
    for fid, c in _crane_cases(systems["crane"]).items():
        cases[(fid, "crane")] = c
    for fid, c in _wire_cases(samples, rng).items():
        cases[(fid, "wire")] = c
    return cases


def run_audit(
    *, samples: int = 24, seed: int = 0, max_depth: int = 3, only: set[str] | None = None
) -> list[dict]:
    """Audit every printed formula of :data:`bgcrane.seed_published.FORMULAS`.

    Args:
        samples: random states per system (at least 2).
        seed: seed of the random states.
        max_depth: the correction search's depth.
        only: the formula ids to judge (default: all).

    Returns:
        One dict per (formula, system), in the seed's order, with keys ``section``,
        ``quantity``, ``formula_id``, ``system``, ``printed``, ``verdict``, ``error``,
        ``explanation``, ``correction``, ``corrected_expr``, ``reading``.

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
        "reading": f.reading,
    }


# =============================================================================== consequences
#: How a printed term enters the IC-field ṗ = ∂L/∂θ + E when its consequence is simulated.
ROLES = {
    "2.2.dL_dtheta": "dL_dq",
    "2.3.dL_dtheta": "dL_dq",
    "3.1.generalised_force": "dL_dq",
    "4.dT_dtheta": "dT_dq",
    "4.dV_dtheta": "dV_dq",
    "6.gravity_transformer": "gravity_matrix",
}


def _printed_rhs(f: Formula, system: str, sys_: _System, sym_fn: Callable) -> Callable | None:
    """q̈(q, v) of the model whose equations use the printed formula, or None."""
    role = ROLES.get(f.id)
    if not (f.eom and f.kind == "residual") and role is None:
        return None
    n = sys_.model.dof

    def residual(q, v, qdd):
        sym = sym_fn(q, v, qdd)
        value = evaluate_expression(f.expr, sym)  # type: ignore[arg-type]
        if role is None:
            return value.reshape(q.shape[0], -1)
        gen = sym
        value = value.reshape(q.shape[0], -1) if role != "gravity_matrix" else value
        if role == "dL_dq":
            dl = value
        elif role == "dT_dq":
            dl = value + gen["minus_dV_dq"]
        elif role == "dV_dq":
            dl = gen["dT_dq"] - value
        else:
            dl = gen["dT_dq"] + np.einsum("bij->bi", value)
        return gen["ddt_dL_dqdot"] - dl - gen["E"]

    def qdd_of(q, v):
        qs = np.repeat(q[None], n + 1, axis=0)
        vs = np.repeat(v[None], n + 1, axis=0)
        probes = np.vstack([np.zeros(n), np.eye(n)])
        r = residual(qs, vs, probes)
        a = (r[1:] - r[0]).T
        return np.linalg.solve(a, -r[0])

    return qdd_of


def _symbols_for(f: Formula, system: str, sys_: _System) -> Callable:
    """Symbols of a formula at arbitrary (q, v, q̈) with zero efforts (for simulation)."""

    def fn(q, v, qdd):
        tau = np.zeros_like(q)
        gen = sys_.bind(q, v, qdd, tau)
        if system == "pendulum":
            body = sys_.model.chain.bodies[0]
            tip = sys_.model.chain.frames[sys_.model.tip_frame].placement[:3, 3]
            gen.update(
                m=body.mass_kg, l=float(np.linalg.norm(tip)), th=q[:, 0], td=v[:, 0], tdd=qdd[:, 0]
            )
        elif system == "arm":
            chain = sys_.model.chain
            b1, b2 = chain.bodies
            ax = chain.joints[0].axis / np.linalg.norm(chain.joints[0].axis)
            gen.update(
                m1=b1.mass_kg,
                m2=b2.mass_kg,
                r1=float(b1.com_m[0]),
                r2=float(b2.com_m[0]),
                l1=float(chain.joints[1].origin[0, 3]),
                I1=float(ax @ b1.inertia_com @ ax),
                I2=float(ax @ b2.inertia_com @ ax),
                td1=v[:, 0],
                td2=v[:, 1],
                tdd1=qdd[:, 0],
                tdd2=qdd[:, 1],
                E1=tau[:, 0],
                E2=tau[:, 1],
                **_trig([q[:, 0], q[:, 1]]),
            )
        elif system == "crane":
            chain = sys_.model.chain
            _c, boom, jib = chain.bodies
            gen.update(
                m2=boom.mass_kg,
                m3=jib.mass_kg,
                l1=float(chain.joints[2].origin[0, 3]),
                r1=float(boom.com_m[0]),
                r2=float(jib.com_m[0]),
                dI_dtheta=sys_.model.coriolis_matrix(q, v),
                **{f"td{i + 1}": v[:, i] for i in range(3)},
                **_trig([q[:, 0], q[:, 1], q[:, 2]]),
            )
        return gen

    return fn


#: Initial states of the consequence simulations (rad, rad/s), free motion (no effort).
SIM_START = {
    "pendulum": (np.array([1.0]), np.array([0.0])),
    "arm": (np.array([0.3, 0.4]), np.array([0.0, 0.0])),
    "crane": (np.array([0.0, 0.6, -0.6]), np.array([0.2, 0.0, 0.0])),
}
SIM_DURATION_S = {"pendulum": 4.0, "arm": 3.0, "crane": 3.0}


def simulate_consequence(
    formula_id: str,
    system: str,
    *,
    duration_s: float | None = None,
    dt: float = 2e-3,
    cache: dict | None = None,
) -> dict[str, np.ndarray] | None:
    """Free motion of a model whose equations use one printed formula, beside the engines.

    The printed formula either is an equation of motion (solved for θ̈, as it is affine in θ̈)
    or supplies a term of the IC-field ṗ = ∂L/∂θ + E (:data:`ROLES`); the rest of the
    equations are the model's. The same start is run in Pinocchio (``aba``, RK45 in scipy) and
    in MuJoCo (RK4, ``dt``).

    Args:
        formula_id: the printed formula.
        system: 'pendulum', 'arm' or 'crane'.
        duration_s: simulated time [s] (default: the system's).
        dt: output and MuJoCo step [s].
        cache: a dict shared between calls: the engines' runs, which do not depend on the
            formula, are computed once per (system, duration, dt).

    Returns:
        dict with ``t``, ``printed``, ``pinocchio``, ``mujoco`` (each (steps, n) joint angles;
        ``printed`` stops where it diverges), or None when the formula cannot be simulated.
    """
    from scipy.integrate import solve_ivp

    from ..engines.mujoco_backend import simulate

    f = FORMULAS[formula_id]
    rng = np.random.default_rng(0)
    sys_ = _System(system, 2, rng)
    qdd_of = _printed_rhs(f, system, sys_, _symbols_for(f, system, sys_))
    if qdd_of is None:
        return None
    q0, v0 = SIM_START[system]
    T = duration_s or SIM_DURATION_S[system]
    t = np.arange(0.0, T + dt / 2, dt)
    n = len(q0)

    def f_printed(_t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([v, qdd_of(q, v)])

    def f_engine(_t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([v, sys_.pin.forward_dynamics(q, v, np.zeros(n))])

    def blow_up(_t, x):
        return 1e3 - np.max(np.abs(x))

    blow_up.terminal = True  # type: ignore[attr-defined]
    x0 = np.concatenate([q0, v0])
    out: dict[str, np.ndarray] = {"t": t}
    with np.errstate(all="ignore"):
        try:
            # A figure of a wrong equation (it departs by O(1) from the engines): rtol 1e-4
            # moves its curves by at most 2e-3 rad against rtol 1e-6 (measured on every
            # figure; under a pixel), at 2.4x fewer evaluations of the printed formula, each
            # costing a millisecond.
            sol = solve_ivp(f_printed, (0, T), x0, t_eval=t, rtol=1e-4, atol=1e-6, events=blow_up)
            out["printed"] = sol.y[:n].T
            out["t_printed"] = sol.t
        except (np.linalg.LinAlgError, BgcraneError, ValueError):
            out["printed"] = np.zeros((0, n))
            out["t_printed"] = np.zeros(0)
    key = (system, T, dt)
    if cache is not None and key in cache:
        out.update(cache[key])
        return out
    ref = solve_ivp(f_engine, (0, T), x0, t_eval=t, rtol=1e-10, atol=1e-12)
    out["pinocchio"] = ref.y[:n].T
    try:
        mj = simulate(
            system,
            q0,
            v0,
            duration_s=T,
            dt=dt,
            integrator="rk4",
            without_payload=(system == "crane"),
        )
        out["mujoco"] = np.asarray(mj["q"])[:, :n]
        out["t_mujoco"] = np.asarray(mj["t"])
    except BgcraneError:
        pass
    if cache is not None:
        cache[key] = {k: out[k] for k in ("pinocchio", "mujoco", "t_mujoco") if k in out}
    return out


def audit_figures(results: Sequence[dict], out_dir: str | Path) -> list[Path]:
    """Figures of the consequence of each disagreeing equation of motion (and IC-field term).

    Args:
        results: rows of :func:`run_audit`.
        out_dir: directory for the PNG files (created if missing).

    Returns:
        The paths written, one per disagreeing (formula, system) that can be simulated.

    Raises:
        ReportError: the directory cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"cannot create {out}: {exc}") from None
    paths = []
    engine_runs: dict = {}
    for r in results:
        f = FORMULAS[r["formula_id"]]
        if r["verdict"] != "disagrees" or not (f.eom or f.id in ROLES):
            continue
        if r["system"] not in SIM_START:
            continue
        sim = simulate_consequence(f.id, r["system"], cache=engine_runs)
        if sim is None:
            continue
        n = sim["pinocchio"].shape[1]
        fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n + 0.8), sharex=True, squeeze=False)
        for i in range(n):
            ax = axes[i, 0]
            ax.plot(sim["t"], sim["pinocchio"][:, i], "k-", lw=2, label="Pinocchio (aba)")
            if "mujoco" in sim:
                ax.plot(sim["t_mujoco"], sim["mujoco"][:, i], "c--", lw=1.2, label="MuJoCo (RK4)")
            if len(sim["t_printed"]):
                ax.plot(sim["t_printed"], sim["printed"][:, i], "r-", lw=1.2, label="as printed")
            ax.set_ylabel(f"θ{i + 1} [rad]")
            ax.grid(alpha=0.3)
        axes[0, 0].legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        fig.suptitle(
            f"{f.id} ({r['system']}): free motion, printed equation vs engines", fontsize=10
        )
        fig.tight_layout()
        path = out / f"audit_{f.id.replace('.', '_')}_{r['system']}.png"
        try:
            fig.savefig(path, dpi=110)
        except OSError as exc:
            raise ReportError(f"cannot write {path}: {exc}") from None
        finally:
            plt.close(fig)
        paths.append(path)
    return paths


# =============================================================================== CLI
def format_table(results: Sequence[dict]) -> str:
    """A readable table of the audit (one line per formula and system, then the totals)."""
    lines = [f"{'formula':<32} {'system':<8} {'verdict':<10} {'error':>9}  correction"]
    for r in results:
        err = "-" if r["error"] is None else _fmt(r["error"])
        corr = r["correction"] or ""
        lines.append(f"{r['formula_id']:<32} {r['system']:<8} {r['verdict']:<10} {err:>9}  {corr}")
    counts = {
        v: sum(r["verdict"] == v for r in results) for v in ("agrees", "disagrees", "incomplete")
    }
    lines.append(
        f"{len(results)} checks: {counts['agrees']} agree, {counts['disagrees']} disagree, "
        f"{counts['incomplete']} incomplete"
    )
    return "\n".join(lines)


def main_audit(argv: Sequence[str] | None = None) -> int:
    """``validate audit [--formulas FILE] [--json FILE] [--samples N] [--seed S] [--out DIR]``.

    Returns:
        The seed audit: 0 when it ran (whatever the verdicts), 2 on a usage or input error.
        ``--formulas``: 0 when every formula agrees, 1 when any disagrees or is incomplete,
        2 on a bad formula file (one line naming the formula and the problem).
    """
    p = argparse.ArgumentParser(
        prog="validate audit",
        description="Audit printed formulas against Pinocchio, MuJoCo and the native model: "
        "the seed's (exit 0 when the audit ran), or your own with --formulas FILE (exit 0 "
        "when every formula agrees, 1 when any does not, 2 on a bad file).",
    )
    p.add_argument(
        "--formulas",
        metavar="FILE",
        help="your formula file (TOML: the robot file, coordinates, symbols, formulas; README, "
        "'Check your own equations')",
    )
    p.add_argument("--json", metavar="FILE", help="write every formula's verdict as JSON")
    p.add_argument("--out", metavar="DIR", type=Path, help="with --formulas: the HTML report")
    p.add_argument(
        "--samples",
        type=int,
        default=24,
        metavar="N",
        help="random states per system (default: 24)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default: 0)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    try:
        args = p.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    if args.samples < 2:
        print(
            f"validate audit: error: --samples must be at least 2, got {args.samples}",
            file=sys.stderr,
        )
        return 2
    if args.out and not args.formulas:
        print("validate audit: error: --out goes with --formulas", file=sys.stderr)
        return 2
    from ..results.atomic import _refuse_existing, write_dir_atomically, write_file_atomically

    try:
        if args.json:  # refuse before the work: an earlier file is never replaced unasked
            _refuse_existing(Path(args.json), args.force)
        if args.out:
            _refuse_existing(args.out, args.force)
        seed_ids = None
        if args.formulas:
            from .formula_file import (
                audit_formulas,
                load_formula_file,
                seed_file_ids,
                write_formula_report,
            )

            seed_ids = seed_file_ids(args.formulas)
        if args.formulas and seed_ids is None:
            ff = load_formula_file(args.formulas)
            rows = audit_formulas(ff, samples=args.samples, seed=args.seed)
        else:
            results = run_audit(samples=args.samples, seed=args.seed, only=seed_ids)
            if seed_ids is not None and args.out:
                why = "a formula file of your own (a seed file's report: validate --model NAME)"
                raise InputError("--out", why, args.formulas)
    except BgcraneError as exc:
        print(f"validate audit: error: {exc}", file=sys.stderr)
        return 2
    if args.formulas and seed_ids is None:
        for r in rows:
            err = "—" if r["error"] is None else f"{r['error']:.2g}"
            head = f"{r['name']:<16} {r['quantity']:<10} {r['verdict']:<11} {err:>8}"
            print(f"{head}  {r['explanation']}")
            if r["corrected"]:
                print(f"{'':<16} corrected: {r['corrected']}")
        text = json.dumps(rows, indent=2, ensure_ascii=False) + "\n"
        try:
            if args.out:
                write_dir_atomically(
                    args.out,
                    lambda folder: write_formula_report(
                        ff, rows, folder, samples=args.samples, seed=args.seed
                    ),
                    force=args.force,
                )
            if args.json:
                write_file_atomically(args.json, text, force=args.force)
        except BgcraneError as exc:
            print(f"validate audit: error: {exc}", file=sys.stderr)
            return 2
        return 0 if all(r["verdict"] == "agrees" for r in rows) else 1
    print(format_table(results))
    if seed_ids is not None:  # a seed file through --formulas: its exit code
        code = 0 if all(r["verdict"] == "agrees" for r in results) else 1
    else:
        code = 0
    if args.json:
        text = (
            json.dumps(
                [{k: r[k] for k in JSON_KEYS} for r in results], indent=2, ensure_ascii=False
            )
            + "\n"
        )
        try:
            write_file_atomically(args.json, text, force=args.force)
        except BgcraneError as exc:
            print(f"validate audit: error: {exc}", file=sys.stderr)
            return 2
    return code
