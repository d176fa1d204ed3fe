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
"""

from __future__ import annotations

import ast
import copy
import functools
import itertools
import math
import operator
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
    as_floats,
    evaluate_expression,
)

__all__ = [
    "AGREE_TOL",
    "JSON_KEYS",
    "Case",
    "Edit",
    "Outcome",
    "apply_edits",
    "candidate_edits",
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

    def _rebuild(self, node: ast.AST, plan, locate: bool, mark: bool = False) -> ast.AST:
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
                new = _marked(new) if mark else new
            here = local.get(i, ())
            for e in here:
                new = _edit_node(e, new)
                new = _locate(new, node) if locate else new
                if mark and e.kind == "add":  # the added term, not what it is added to
                    new.right = _marked(new.right)  # type: ignore[attr-defined]
            if mark and any(e.kind not in ("add", "drop") for e in here):
                new = _marked(new)  # a dropped term leaves nothing to mark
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

    def marked_source(self, edits: Sequence[Edit]) -> str:
        """:meth:`source` with what each edit changed inside ``MARK(...)``: the edited term
        (in its new form), the renamed symbol, the added term (a dropped one leaves nothing).
        :func:`validate.audit.latex.to_latex` draws it as ``\\MARK{...}``, the report as a box."""
        return ast.unparse(self._rebuild(self.tree.body, self._plan(edits), True, mark=True))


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
    elif kind is ast.Constant:  # in floating point, as evaluate_expression (as_floats)
        out = node.value
        if isinstance(out, int) and not isinstance(out, bool):
            out = float(out)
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
        expr = as_floats(ast.Expression(node))
        out = eval(compile(expr, "<edited>", "eval"), {"__builtins__": {}}, names)
    if original:
        memo[node] = out
    return out


def _marked(node: ast.AST) -> ast.AST:
    """``MARK(node)``: the term an edit changed (see :meth:`_Prepared.marked_source`)."""
    return ast.Call(ast.Name("MARK", ast.Load()), [node], [])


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
