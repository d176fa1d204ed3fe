"""A printed expression with edits applied (:class:`_Prepared`, :func:`apply_edits`): its
source, its source with the changed terms marked (``MARK(...)``, what the reports draw boxed),
and its value, evaluated sharing the unchanged subtrees between the search's trials."""

from __future__ import annotations

import ast
import copy
import functools
import operator
from collections.abc import Sequence

from bgcrane.io.seed_published import as_floats

from .edits import Edit, _parse, _preorder

__all__ = ["apply_edits"]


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
