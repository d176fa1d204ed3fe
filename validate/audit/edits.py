"""The correction search's space: the single edits of a printed expression
(:func:`candidate_edits`: flipped signs, dropped terms, factors, exchanged symbols, transposes,
missing terms), each an :class:`Edit`."""

from __future__ import annotations

import ast
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["FACTORS", "SWAP_PAIRS", "Edit", "candidate_edits"]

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
