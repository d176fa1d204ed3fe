"""Audit your own formulas: a TOML file of hand-derived equations on any robot file. This
module reads and checks the file; the rest of the audit is in the modules named below.

``validate audit --formulas FILE`` reads the file (:func:`load_formula_file`), binds every
symbol to the robot file's values (:mod:`.formula_bind`; units by :mod:`.formula_units`),
evaluates each formula at seeded random states and judges it against Pinocchio, with the
native model and MuJoCo (its import of the URDF) as second and third references
(:func:`validate.audit.formula_audit.audit_formulas`), simulates its equations of motion
(:mod:`.formula_motion`) and writes the report (:mod:`.formula_report`). The verdicts and
the correction search are the seed audit's (:func:`validate.audit.judge`); the symbols that may
stand for each other (``m1`` ↔ ``m2``, ``theta1`` ↔ ``theta2``, ``sin`` ↔ ``cos``) come from the
file's own names, and the missing terms the search may add are the model's own: each link's
translational and rotational share of M, T, V, g and τ.

The file (README, "Check your own equations"):

.. code-block:: toml

    model = "double_pendulum.urdf"     # relative to this file, or a shipped model name
    tip_frame = "link2"                # optional
    [coordinates]
    q = ["theta1", "theta2"]
    qd = ["dtheta1", "dtheta2"]
    qdd = ["ddtheta1", "ddtheta2"]     # optional
    [symbols]
    g = 9.81                           # a number (or {value = 9.81, unit = "m/s^2"})
    m1 = "link1.mass"                  # a quantity of the robot file
    s12 = "sin(theta1 + theta2)"       # or an expression of other symbols
    [[formula]]
    name = "M11"
    quantity = "M[1,1]"
    expr = "..."                       # Python, or latex = "..."
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

import bgcrane
from bgcrane.errors import ModelFileError
from bgcrane.io.seed_published import FORMULAS
from bgcrane.io.tomlfile import read_toml

from .latex import LatexError, parse_latex

__all__ = [
    "FormulaFile",
    "UserFormula",
    "load_formula_file",
]

#: Functions a formula may call (the audit's helpers).
FUNCTIONS = ("sin", "cos", "tan", "sqrt", "arctan", "atan2", "exp", "log", "abs")
_QUANTITY = re.compile(
    r"^(?:(?P<mat>M|C|J)\[\s*(?P<i>\d+)\s*,\s*(?P<j>\d+)\s*\]|(?P<vec>Cqd|g|tau)\[\s*(?P<k>\d+)\s*\]"
    r"|(?P<whole>M)|(?P<energy>T|V|L)|tip\.(?P<axis>[xyz]))$"
)
_TOP_KEYS = {"model", "tip_frame", "coordinates", "symbols", "formula"}
_FORMULA_KEYS = {"name", "quantity", "expr", "latex", "note"}
#: Units as exponents of (kg, m, s).
KG, M_, S_ = (1, 0, 0), (0, 1, 0), (0, 0, 1)
DIMENSIONLESS = (0, 0, 0)
_UNIT_WORDS = {"kg": KG, "m": M_, "s": S_, "N": (1, 1, -2), "J": (1, 2, -2), "rad": DIMENSIONLESS}


def _unit(text: str, where: str, path) -> tuple[int, int, int]:
    """A unit string such as ``kg m^2``, ``m/s^2``, ``N m`` as exponents of (kg, m, s)."""
    total = [0, 0, 0]
    sign = 1
    for tok in re.findall(r"/|[A-Za-z]+(?:\^-?\d+)?|\*|\.", text):
        if tok == "/":
            sign = -1
            continue
        if tok in ("*", "."):
            continue
        word, _, power = tok.partition("^")
        if word not in _UNIT_WORDS:
            raise ModelFileError(
                path, "unknown unit (kg, m, s, N, J, rad)", element=where, value=word
            )
        for k, e in enumerate(_UNIT_WORDS[word]):
            total[k] += sign * e * int(power or 1)
    return tuple(total)


@dataclass
class UserFormula:
    """One formula of the file.

    Attributes:
        name: its name. quantity: what it claims (``M[1,1]``...). source: ``'expr'`` or
        ``'latex'``. text: as written. expr: the Python expression (None when it cannot be
        read). names: identifier → LaTeX of its symbols (LaTeX formulas). problem: why it
        cannot be read, or None.
    """

    name: str
    quantity: str
    source: str
    text: str
    expr: str | None = None
    names: dict[str, str] = field(default_factory=dict)
    problem: str | None = None


@dataclass
class FormulaFile:
    """A formula file, read and checked (:func:`load_formula_file`).

    Attributes:
        path: the file. urdf: the robot file. model: the native :class:`bgcrane.Model`.
        tip_frame: the frame of ``tip.*`` and ``J``. q, qd, qdd: coordinate names (qdd may be
        empty). symbols: name → spec (a number, a (number, unit) pair or a string).
        formulas: the formulas in the file's order.
    """

    path: Path
    urdf: Path
    model: object
    tip_frame: str
    q: list[str]
    qd: list[str]
    qdd: list[str]
    symbols: dict[str, object]
    formulas: list[UserFormula]


def _bad(path, message, element=None, value=None):
    return ModelFileError(path, message, element=element, value=value)


#: Limits of one formula's text (an expression, its LaTeX, a symbol's definition), so that
#: reading a file someone passed around is bounded: the seed's largest is 569 characters,
#: brackets 4 deep, its tree 15 deep. Beyond a limit the file is refused, naming the formula.
MAX_FORMULA_CHARS = 10_000
#: Deepest nesting of brackets ((), [], {}) in a formula's text.
MAX_FORMULA_NESTING = 50
#: Deepest parsed expression tree (a sum of n terms is n deep): Python's own parser gives up
#: (RecursionError) at a few thousand.
MAX_FORMULA_DEPTH = 200


def _nesting(text: str) -> int:
    depth = deepest = 0
    for ch in text:
        if ch in "([{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in ")]}":
            depth -= 1
    return deepest


def _tree_depth(tree: ast.AST) -> int:
    deepest, stack = 0, [(tree, 1)]
    while stack:  # iterative: the tree may be deep
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((child, d + 1) for child in ast.iter_child_nodes(node))
    return deepest


def check_formula_text(path, where: str, text: str) -> None:
    """Refuse a formula text beyond :data:`MAX_FORMULA_CHARS` or nested deeper than
    :data:`MAX_FORMULA_NESTING` brackets: a one-line :class:`ModelFileError` naming it."""
    if len(text) > MAX_FORMULA_CHARS:
        raise _bad(path, f"longer than the limit of {MAX_FORMULA_CHARS} characters",
                   element=where, value=len(text))  # fmt: skip
    nesting = _nesting(text)
    if nesting > MAX_FORMULA_NESTING:
        raise _bad(path, f"brackets nested deeper than the limit of {MAX_FORMULA_NESTING}",
                   element=where, value=nesting)  # fmt: skip


def parse_formula(path, where: str, text: str) -> ast.Expression:
    """A formula text parsed within the limits (:func:`check_formula_text`, then a tree at
    most :data:`MAX_FORMULA_DEPTH` deep).

    Raises:
        ModelFileError: beyond a limit (one line, naming the formula).
        SyntaxError: not an expression.
    """
    check_formula_text(path, where, text)
    try:
        tree = ast.parse(text, mode="eval")
    except (RecursionError, MemoryError):
        raise _bad(path, f"nested deeper than the limit of {MAX_FORMULA_DEPTH}",
                   element=where) from None  # fmt: skip
    except ValueError as exc:  # e.g. an integer literal of more than 4300 digits
        raise SyntaxError(str(exc)) from None
    depth = _tree_depth(tree)
    if depth > MAX_FORMULA_DEPTH:
        raise _bad(path, f"nested deeper than the limit of {MAX_FORMULA_DEPTH}",
                   element=where, value=depth)  # fmt: skip
    return tree


def load_formula_file(path: str | Path) -> FormulaFile:
    """Read a formula file; a malformed file is a one-line :class:`ModelFileError` naming the
    entry. A formula that cannot be read gets ``problem`` set (its verdict: incomplete).

    Raises:
        ModelFileError: the file is missing, not TOML, lacks a key, has a wrong type, names a
            robot file that does not load, or its coordinates do not match the joints.
    """

    path = Path(path)
    data = read_toml(path, "formula file")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _bad(path, f"unknown key (known: {', '.join(sorted(_TOP_KEYS))})", element=unknown[0])
    model_spec = data.get("model")
    if not isinstance(model_spec, str) or not model_spec:
        raise _bad(
            path,
            "'model' must name the robot file (a path relative to this file, or a "
            "shipped model name)",
            element="model",
        )
    if model_spec in bgcrane.SHIPPED_MODELS:
        model = bgcrane.load(model_spec)
    else:
        urdf = (path.parent / model_spec).resolve()
        if not urdf.is_file():
            raise _bad(path, "the robot file does not exist", element="model", value=model_spec)
        model = bgcrane.load(urdf)
    tip = data.get("tip_frame", model.tip_frame)
    if not isinstance(tip, str) or tip not in model.chain.frames:
        raise _bad(
            path,
            f"tip_frame must be a link of the robot file ({', '.join(model.chain.frames)})",
            element="tip_frame",
            value=tip,
        )
    coords = data.get("coordinates")
    if not isinstance(coords, dict):
        raise _bad(path, "a [coordinates] table with q and qd is required", element="coordinates")
    names: dict[str, list[str]] = {}
    for key in ("q", "qd", "qdd"):
        value = coords.get(key, [] if key == "qdd" else None)
        if not isinstance(value, list) or not all(
            isinstance(v, str) and v.isidentifier() for v in value
        ):
            raise _bad(
                path,
                "a list of identifiers, one per joint",
                element=f"coordinates.{key}",
                value=value,
            )
        if value and len(value) != model.dof:
            raise _bad(
                path,
                f"{len(value)} names for the robot file's {model.dof} joints "
                f"{list(model.joint_names)}",
                element=f"coordinates.{key}",
            )
        names[key] = value
    extra = sorted(set(coords) - {"q", "qd", "qdd"})
    if extra:
        raise _bad(path, "unknown key (q, qd, qdd)", element=f"coordinates.{extra[0]}")
    symbols = data.get("symbols", {})
    if not isinstance(symbols, dict):
        raise _bad(path, "[symbols] must be a table", element="symbols")
    taken = set(names["q"]) | set(names["qd"]) | set(names["qdd"])
    for name, spec in symbols.items():
        where = f"symbols.{name}"
        if not name.isidentifier() or name in FUNCTIONS or name == "pi":
            raise _bad(
                path, "a symbol's name must be an identifier other than a function's", element=where
            )
        if name in taken:
            raise _bad(path, "also a coordinate's name", element=where)
        if isinstance(spec, dict):
            if set(spec) != {"value", "unit"} or not isinstance(spec["value"], int | float):
                raise _bad(path, 'a table symbol is {value = number, unit = "..."}', element=where)
            symbols[name] = (float(spec["value"]), _unit(str(spec["unit"]), where, path))
        elif isinstance(spec, bool) or not isinstance(spec, int | float | str):
            raise _bad(
                path, "a number, a quantity of the robot file or an expression", element=where
            )
        elif isinstance(spec, str):
            try:  # within the limits, or refused here (bind reads it again, safely)
                parse_formula(path, where, spec)
            except SyntaxError:
                pass  # not an expression: maybe a quantity of the robot file (bind says)
    entries = data.get("formula", [])
    if not isinstance(entries, list) or not entries:
        raise _bad(path, "no [[formula]] entries", element="formula")
    formulas, seen = [], set()
    for k, entry in enumerate(entries):
        where = f"formula {k + 1}"
        if not isinstance(entry, dict):
            raise _bad(path, "each [[formula]] is a table", element=where)
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise _bad(path, "a formula needs a name", element=where)
        where = f"formula '{name}'"
        if name in seen:
            raise _bad(path, "two formulas have the same name", element=where)
        seen.add(name)
        bad_keys = sorted(set(entry) - _FORMULA_KEYS)
        if bad_keys:
            raise _bad(
                path,
                f"unknown key (known: {', '.join(sorted(_FORMULA_KEYS))})",
                element=f"{where} / {bad_keys[0]}",
            )
        quantity = entry.get("quantity")
        if not isinstance(quantity, str):
            raise _bad(
                path,
                "a formula needs a quantity (M[i,j], C[i,j], Cqd[i], g[i], tau[i], M, T, V, L, "
                "tip.x, J[i,j])",
                element=where,
            )
        has = [key for key in ("expr", "latex") if key in entry]
        if len(has) != 1 or not isinstance(entry[has[0]], str):
            raise _bad(path, "give exactly one of expr or latex, as a string", element=where)
        check_formula_text(path, where, entry[has[0]])
        formulas.append(
            _read_formula(name, quantity.strip(), has[0], entry[has[0]], model, names, path)
        )
    return FormulaFile(
        path,
        Path(model.urdf_path),
        model,
        tip,
        names["q"],
        names["qd"],
        names["qdd"],
        symbols,
        formulas,
    )


def seed_file_ids(path: str | Path) -> set[str] | None:
    """The formula ids of a seed formula file (``audit = "seed"``, ``models/formulas/``), whose
    symbols the seed audit binds; None for a file of your own.

    Raises:
        ModelFileError: the file cannot be read, or names a formula the seed does not print.
    """

    path = Path(path)
    data = read_toml(path, "formula file")
    if data.get("audit") != "seed":
        if "audit" in data:
            raise _bad(path, "the only value of 'audit' is \"seed\"", element="audit",
                       value=data["audit"])  # fmt: skip
        return None
    ids = {e.get("name") for e in data.get("formula", []) if isinstance(e, dict)}
    unknown = sorted(i for i in ids if i not in FORMULAS)
    if unknown:
        raise _bad(path, "not a formula the seed prints", element=f"formula '{unknown[0]}'")
    return ids


_ALLOWED_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Load, ast.Constant,
                  ast.Call, ast.List, ast.operator, ast.unaryop)  # fmt: skip


def expression_problem(tree: ast.Expression) -> str | None:
    """Why a parsed expression is not a formula (it may only combine numbers, names, lists,
    arithmetic and calls of :data:`FUNCTIONS`: no attribute, subscript, keyword or string, so
    that evaluating it can do nothing else), or None."""
    for node in ast.walk(tree):
        if (
            not isinstance(node, _ALLOWED_NODES)
            or (
                isinstance(node, ast.Call)
                and (not isinstance(node.func, ast.Name) or node.keywords)
            )
            or (isinstance(node, ast.Constant) and not isinstance(node.value, int | float))
        ):
            return f"not a formula: {type(node).__name__} in {ast.unparse(node)!r}"
        if isinstance(node, ast.Call) and node.func.id not in FUNCTIONS:
            return f"unknown function {node.func.id!r} (known: {', '.join(FUNCTIONS)})"
    return None


def _read_formula(name, quantity, source, text, model, names, path=None) -> UserFormula:
    f = UserFormula(name, quantity, source, text)
    m = _QUANTITY.match(quantity)
    if m is None:
        f.problem = (
            f"unknown quantity {quantity!r} (M[i,j], M, C[i,j], Cqd[i], g[i], tau[i], "
            "T, V, L, tip.x|y|z, J[i,j])"
        )
        return f
    n = model.dof
    idx = [int(x) for x in (m["i"], m["j"], m["k"]) if x is not None]
    limits = [6 if (m["mat"] == "J" and k == 0) else n for k in range(len(idx))]
    if any(not 1 <= i <= lim for i, lim in zip(idx, limits, strict=True)):
        f.problem = f"{quantity}: indices are 1-based, at most {limits}"
        return f
    if m["vec"] == "tau" and not names["qdd"]:
        f.problem = "tau[i] needs the accelerations: give coordinates.qdd"
        return f
    if source == "latex":
        try:
            parsed = parse_latex(text)
        except LatexError as exc:
            f.problem = f"the LaTeX cannot be read: {exc}"
            return f
        f.expr, f.names = parsed.expr, parsed.names
    else:
        f.expr = text.strip()
    try:
        tree = parse_formula(path, f"formula '{name}'", f.expr)
    except SyntaxError as exc:
        at = f" at character {exc.offset}" if exc.offset else ""
        f.problem = f"the expression cannot be read: {exc.msg}{at}"
        f.expr = None
        return f
    problem = expression_problem(tree)
    if problem:
        f.problem = problem
        f.expr = None
        return f
    body = tree.body
    if isinstance(body, ast.List) and body.elts and all(isinstance(r, ast.List) for r in body.elts):
        f.expr = f"mat({ast.unparse(body)})"  # a nested list is a matrix (rows)
    elif m["whole"]:
        f.problem = "M is given as a nested list of rows, [[M11, M12], [M21, M22]]"
        f.expr = None
    return f
