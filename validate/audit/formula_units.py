"""Units of a formula file's expressions: what an expression's unit is (from its symbols'), what
a quantity's unit must be, and a unit in words. Units are exponents of (kg, m, s)."""

from __future__ import annotations

import ast

from .formula_file import _QUANTITY, DIMENSIONLESS, M_

__all__ = ["dimension_of", "expected_unit"]


def _unit_text(u) -> str:
    if u is None:
        return "?"
    parts = [f"{n}^{e}" if e != 1 else n for n, e in zip(("kg", "m", "s"), u, strict=True) if e]
    return " ".join(parts) or "1"


def dimension_of(expr: str, units: dict[str, tuple | None]):
    """The unit of an expression as (kg, m, s) exponents, None when a symbol's unit is unknown.

    Raises:
        ValueError: terms of a sum have different units, or a function's argument has a unit
            (the message names the terms and their units).
    """

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant):
            return None if node.value == 0 else DIMENSIONLESS  # zero has every unit
        if isinstance(node, ast.Name):
            return DIMENSIONLESS if node.id == "pi" else units.get(node.id)
        if isinstance(node, ast.UnaryOp):
            return walk(node.operand)
        if isinstance(node, ast.List):
            found = [walk(e) for e in node.elts]
            known = {u for u in found if u is not None}
            return known.pop() if len(known) == 1 else None
        if isinstance(node, ast.Call):
            args = [walk(a) for a in node.args]
            name = node.func.id
            if name == "sqrt":
                return None if args[0] is None else tuple(e / 2 for e in args[0])
            if name in ("abs", "mat"):
                return args[0]
            for a, arg in zip(args, node.args, strict=True):
                if a is not None and a != DIMENSIONLESS and name != "atan2":
                    raise ValueError(
                        f"{name}() of `{ast.unparse(arg)}`, which has the unit {_unit_text(a)}"
                    )
            return DIMENSIONLESS
        if isinstance(node, ast.BinOp):
            left, right = walk(node.left), walk(node.right)
            if isinstance(node.op, ast.Add | ast.Sub):
                if left is not None and right is not None and left != right:
                    raise ValueError(
                        f"`{ast.unparse(node.left)}` is in {_unit_text(left)} but "
                        f"`{ast.unparse(node.right)}` in {_unit_text(right)}"
                    )
                return left if left is not None else right
            if isinstance(node.op, ast.Mult):
                return (
                    None
                    if left is None or right is None
                    else tuple(a + b for a, b in zip(left, right, strict=True))
                )
            if isinstance(node.op, ast.Div):
                return (
                    None
                    if left is None or right is None
                    else tuple(a - b for a, b in zip(left, right, strict=True))
                )
            if isinstance(node.op, ast.Pow):
                if left is None:
                    return None
                if isinstance(node.right, ast.Constant):
                    return tuple(e * node.right.value for e in left)
                return DIMENSIONLESS if left == DIMENSIONLESS else None
        return None

    out = walk(ast.parse(expr, mode="eval"))
    return None if out is None else tuple(round(e, 9) if isinstance(e, float) else e for e in out)


def expected_unit(quantity: str, model):
    """The unit the quantity has (joint types decide: a revolute coordinate is dimensionless,
    a prismatic one in m)."""
    m = _QUANTITY.match(quantity)
    lin = [0 if j.is_revolute else 1 for j in model.chain.joints]  # metres per coordinate
    energy = (1, 2, -2)
    if m["energy"]:
        return energy
    if m["axis"]:
        return M_
    if m["mat"] in ("M", "C"):
        i, j = int(m["i"]) - 1, int(m["j"]) - 1
        base = (1, 2 - lin[i] - lin[j], 0)
        return base if m["mat"] == "M" else (base[0], base[1], -1)
    if m["whole"]:
        return (1, 2, 0) if not any(lin) else None
    if m["vec"]:
        k = int(m["k"]) - 1
        return (1, 2 - lin[k], -2)
    if m["mat"] == "J":
        i, j = int(m["i"]) - 1, int(m["j"]) - 1
        return (0, 1 - lin[j], 0) if i < 3 else DIMENSIONLESS
    return None
