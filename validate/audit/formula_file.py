"""Audit your own formulas: a TOML file of hand-derived equations on any robot file.

``validate audit --formulas FILE`` reads the file (:func:`load_formula_file`), binds every
symbol to the robot file's values, evaluates each formula at seeded random states and judges
it against Pinocchio, with the native model and MuJoCo (its import of the URDF) as second and
third references (:func:`audit_formulas`). The verdicts and the correction search are the seed
audit's (:func:`validate.audit.judge`); the symbols that may stand for each other (``m1`` ↔
``m2``, ``theta1`` ↔ ``theta2``, ``sin`` ↔ ``cos``) come from the file's own names, and the
missing terms the search may add are the model's own: each link's translational and rotational
share of M, T, V, g and τ.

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
import functools
import itertools
import json
import math
import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import bgcrane
from bgcrane.errors import BgcraneError, ModelFileError
from bgcrane.io.seed_published import (
    FORMULAS,
    HELPERS,
    Formula,
    FormulaOverflowError,
    as_floats,
    evaluate_expression,
)
from bgcrane.io.tomlfile import read_toml
from bgcrane.io.urdf import parse_xml_safely
from bgcrane.numerics.integrators import rk4_step
from bgcrane.numerics.spatial import axis_rotation, spatial_inertia_world
from bgcrane.rigid.urdf_links import check_urdf

from ..engines import mujoco_backend as mb
from ..engines.pinocchio_backend import PinocchioModel
from ..engines.urdf_mujoco import derive
from ..report.figures import plt, save
from ..report.html import Figure, Paragraph, Section, Table, render_html
from .latex import LatexError, parse_latex, to_latex
from .mathsvg import render_math
from .search import Case, _error, judge

__all__ = [
    "FormulaFile",
    "UserFormula",
    "audit_formulas",
    "dimension_of",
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


def _unit_text(u) -> str:
    if u is None:
        return "?"
    parts = [f"{n}^{e}" if e != 1 else n for n, e in zip(("kg", "m", "s"), u, strict=True) if e]
    return " ".join(parts) or "1"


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
#: Seconds the audit of one file may take; the formulas after are reported as not evaluated.
AUDIT_BUDGET_S = 120.0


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


# ---------------------------------------------------------------------------- binding
@functools.lru_cache(maxsize=16)
def _urdf_tables(urdf: Path):
    """Raw URDF values: link → (mass, com xyz, inertia 3×3 about the COM in link axes); joint →
    (origin xyz, rpy, axis)."""

    root, _ = parse_xml_safely(urdf)

    def nums(el, attr, default):
        text = el.get(attr) if el is not None else None
        return np.array([float(x) for x in text.split()]) if text else np.array(default, float)

    def rpy_matrix(rpy):
        r, p, y = rpy
        return (
            axis_rotation(np.array([0, 0, 1.0]), y)
            @ axis_rotation(np.array([0, 1.0, 0]), p)
            @ axis_rotation(np.array([1.0, 0, 0]), r)
        )

    links, joints = {}, {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = (0.0, np.zeros(3), np.zeros((3, 3)))
            continue
        origin = inertial.find("origin")
        mass_el = inertial.find("mass")
        mass = float(mass_el.get("value")) if mass_el is not None else 0.0
        tensor_el = inertial.find("inertia")

        def get(k, el=tensor_el):
            return float(el.get(k, 0.0)) if el is not None else 0.0

        tensor = np.array(
            [
                [get("ixx"), get("ixy"), get("ixz")],
                [get("ixy"), get("iyy"), get("iyz")],
                [get("ixz"), get("iyz"), get("izz")],
            ]
        )
        rot = rpy_matrix(nums(origin, "rpy", [0, 0, 0]))
        links[link.get("name")] = (mass, nums(origin, "xyz", [0, 0, 0]), rot @ tensor @ rot.T)
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        joints[joint.get("name")] = (
            nums(origin, "xyz", [0, 0, 0]),
            nums(origin, "rpy", [0, 0, 0]),
            nums(joint.find("axis"), "xyz", [1, 0, 0]),
        )
    return links, joints


_AXES = {"x": 0, "y": 1, "z": 2}
_INERTIA = {
    "ixx": (0, 0),
    "iyy": (1, 1),
    "izz": (2, 2),
    "ixy": (0, 1),
    "ixz": (0, 2),
    "iyz": (1, 2),
}


def _model_quantity(text: str, links, joints):
    """(value, unit) of ``link.mass``, ``link.com.x``, ``link.inertia.iyy``, ``joint.origin.z``,
    ``joint.origin.roll|pitch|yaw``, ``joint.axis.x``; None when ``text`` is not of that form
    (an expression); a str saying what is wrong when it names something that does not exist."""
    parts = text.strip().split(".")
    if len(parts) < 2 or not all(p.isidentifier() for p in parts):
        return None
    owner = parts[0]
    if owner in links:
        mass, com, inertia = links[owner]
        if parts[1:] == ["mass"]:
            return mass, KG
        if len(parts) == 3 and parts[1] == "com" and parts[2] in _AXES:
            return float(com[_AXES[parts[2]]]), M_
        if len(parts) == 3 and parts[1] == "inertia" and parts[2] in _INERTIA:
            return float(inertia[_INERTIA[parts[2]]]), (1, 2, 0)
        return (
            f"link '{owner}' has no quantity '{'.'.join(parts[1:])}' "
            "(mass, com.x|y|z, inertia.ixx|iyy|izz|ixy|ixz|iyz)"
        )
    if owner in joints:
        xyz, rpy, axis = joints[owner]
        if len(parts) == 3 and parts[1] == "origin" and parts[2] in _AXES:
            return float(xyz[_AXES[parts[2]]]), M_
        if len(parts) == 3 and parts[1] == "origin" and parts[2] in ("roll", "pitch", "yaw"):
            return float(rpy[("roll", "pitch", "yaw").index(parts[2])]), DIMENSIONLESS
        if len(parts) == 3 and parts[1] == "axis" and parts[2] in _AXES:
            return float(axis[_AXES[parts[2]]]), DIMENSIONLESS
        return (
            f"joint '{owner}' has no quantity '{'.'.join(parts[1:])}' "
            "(origin.x|y|z|roll|pitch|yaw, axis.x|y|z)"
        )
    if len(parts) >= 2 and parts[1] in ("mass", "com", "inertia", "origin", "axis"):
        return f"'{owner}' is neither a link nor a joint of the robot file"
    return None


def bind(ff: FormulaFile, q, qd, qdd):
    """Every name's value and unit at the states: (values, units, problems), values arrays of
    shape (S,) or floats, units (kg, m, s) exponents or None (unknown), problems name →
    why the name has no value."""

    links, joints = _urdf_tables(ff.urdf)
    values: dict[str, object] = {}
    units: dict[str, tuple | None] = {}
    problems: dict[str, str] = {}
    for k, joint in enumerate(ff.model.chain.joints):
        angle = joint.is_revolute
        for names, arr, unit in (
            (ff.q, q, DIMENSIONLESS if angle else M_),
            (ff.qd, qd, (0, 0, -1) if angle else (0, 1, -1)),
            (ff.qdd, qdd, (0, 0, -2) if angle else (0, 1, -2)),
        ):
            if names:
                values[names[k]] = arr[:, k]
                units[names[k]] = unit
    pending = {}
    for name, spec in ff.symbols.items():
        if isinstance(spec, tuple):
            values[name], units[name] = spec
        elif isinstance(spec, int | float):
            values[name], units[name] = float(spec), None
        else:
            found = _model_quantity(spec, links, joints)
            if isinstance(found, tuple):
                values[name], units[name] = found
            elif isinstance(found, str):
                problems[name] = found
            else:
                pending[name] = spec
    # Expressions of other symbols, in any order (a cycle is a problem).
    helpers = dict(HELPERS)
    while pending:
        progress = False
        for name, spec in list(pending.items()):
            try:
                tree = ast.parse(spec, mode="eval")
            except SyntaxError:
                problems[name] = f"cannot be read: {spec!r}"
                del pending[name]
                continue
            bad = expression_problem(tree)
            if bad:  # nothing but arithmetic is ever evaluated
                problems[name] = bad
                del pending[name]
                continue
            used = (
                {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS) - {"pi"}
            )
            missing = [u for u in used if u not in values]
            if any(u in problems for u in missing):
                bad = next(u for u in missing if u in problems)
                problems[name] = f"uses '{bad}': {problems[bad]}"
                del pending[name]
                continue
            if any(u not in pending for u in missing):
                bad = next(u for u in missing if u not in pending)
                problems[name] = f"uses '{bad}', which is not defined"
                del pending[name]
                continue
            if missing:
                continue
            try:  # in floating point, as every formula (as_floats)
                with np.errstate(all="ignore"):
                    value = eval(
                        compile(as_floats(tree), name, "eval"),
                        {"__builtins__": {}},
                        {**helpers, **values},
                    )
                if not np.all(np.isfinite(np.asarray(value, dtype=float))):
                    raise OverflowError("not finite (inf or NaN)")
            except (OverflowError, FormulaOverflowError) as exc:
                problems[name] = f"its definition overflows ({exc})"
                del pending[name]
                continue
            values[name] = value
            try:
                units[name] = dimension_of(spec, units)
            except ValueError:
                units[name] = None
            del pending[name]
            progress = True
        if not progress and pending:
            for name in pending:
                problems[name] = "its definition is circular"
            break
    return values, units, problems


# ---------------------------------------------------------------------------- units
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


# ---------------------------------------------------------------------------- references
def _references(ff: FormulaFile, q, qd, qdd, mjcf: str | None):
    """Every quantity at the states from Pinocchio, the native model and MuJoCo (None where
    it does not give it): name → dict engine → array (S, ...)."""

    model = ff.model
    pin_model = PinocchioModel(model.urdf_path, model.joint_names)
    acc = qdd if ff.qdd else np.zeros_like(q)
    out = {}
    for engine, src in (("pinocchio", pin_model), ("native", model)):
        m = src.mass_matrix(q)
        c = src.coriolis_matrix(q, qd)
        g = src.gravity_torque(q)
        t = src.kinetic_energy(q, qd)
        v = src.potential_energy(q)
        out[engine] = {
            "M": m,
            "C": c,
            "Cqd": np.einsum("bij,bj->bi", c, qd),
            "g": g,
            "tau": src.inverse_dynamics(q, qd, acc),
            "T": t,
            "V": v,
            "L": t - v,
            "tip": src.frame_position(q, ff.tip_frame),
            "J": src.frame_jacobian(q, ff.tip_frame),
        }
    if mjcf is not None:
        import mujoco

        system = mb.MujocoSystem.from_model(mb.load_model(mjcf))
        mm, dd = system.model, system.data
        idx = system.dof_index[: model.dof]
        full = np.zeros((mm.nv, mm.nv))
        ms, gs, bs, taus = [], [], [], []
        for k in range(len(q)):
            x = np.zeros(system.n)
            x[: model.dof] = q[k]
            system.set_state(x, np.zeros(system.n))
            mujoco.mj_forward(mm, dd)
            mujoco.mj_fullM(mm, dd, full)
            ms.append(full[np.ix_(idx, idx)].copy())
            gs.append(dd.qfrc_bias[idx].copy())
            w = np.zeros(system.n)
            w[: model.dof] = qd[k]
            system.set_state(x, w)
            mujoco.mj_forward(mm, dd)
            bs.append(dd.qfrc_bias[idx].copy())
            dd.qacc[:] = 0.0
            dd.qacc[idx] = acc[k]
            mujoco.mj_inverse(mm, dd)
            taus.append(dd.qfrc_inverse[idx].copy())
        g_mj = np.array(gs)
        out["mujoco"] = {
            "M": np.array(ms),
            "g": g_mj,
            "Cqd": np.array(bs) - g_mj,
            "tau": np.array(taus),
        }
    return out


def _select(refs: dict, quantity: str):
    """The reference values of one quantity and the scale of its whole array."""
    m = _QUANTITY.match(quantity)
    if m["whole"]:
        arr = refs.get("M")
        return (None, None) if arr is None else (arr, float(np.abs(arr).max()))
    if m["energy"]:
        arr = refs.get(m["energy"])
        return (None, None) if arr is None else (arr, float(np.abs(arr).max()))
    if m["axis"]:
        arr = refs.get("tip")
        return (None, None) if arr is None else (arr[:, _AXES[m["axis"]]], float(np.abs(arr).max()))
    key = m["mat"] or m["vec"]
    arr = refs.get(key)
    if arr is None:
        return None, None
    if m["mat"]:
        return arr[:, int(m["i"]) - 1, int(m["j"]) - 1], float(np.abs(arr).max())
    return arr[:, int(m["k"]) - 1], float(np.abs(arr).max())


def _body_terms(ff: FormulaFile, q, qd, qdd, quantity):
    """The model's own terms the search may add: each link's translational and rotational
    share of M, T, V, g and τ (native model, per body), name → (values, description)."""

    m = _QUANTITY.match(quantity)
    what = m["whole"] or m["energy"] or m["mat"] or m["vec"]
    if what not in ("M", "T", "V", "L", "g", "tau"):
        return {}
    model = ff.model
    kin = model.kinematics(q)
    anc = model._ancestry
    grav = model.gravity_m_s2
    terms = {}
    for b, body in enumerate(model.chain.bodies):
        cols = kin.S * anc[None, :, b, None]  # (S, n, 6): the joints that move body b
        rot = kin.rotation[:, b]
        i_world = rot @ body.inertia_com @ np.swapaxes(rot, 1, 2)
        parts = {
            "translation": spatial_inertia_world(
                body.mass_kg, kin.com[:, b], np.zeros((len(q), 3, 3))
            ),
            "rotation": spatial_inertia_world(0.0, kin.com[:, b], i_world),
        }
        f = np.zeros((len(q), 6))
        f[:, :3] = body.mass_kg * grav
        f[:, 3:] = np.cross(kin.com[:, b], f[:, :3])
        g_b = -np.einsum("bax,bx->ba", cols, f)
        v_b = -body.mass_kg * (kin.com[:, b] @ grav)
        for part, inertia in parts.items():
            mb = cols @ inertia @ np.swapaxes(cols, 1, 2)
            t_b = 0.5 * np.einsum("bi,bij,bj->b", qd, mb, qd)
            value = {
                "M": mb,
                "T": t_b,
                "L": t_b,
                "tau": np.einsum("bij,bj->bi", mb, qdd) if ff.qdd else None,
            }.get(what)
            if m["mat"] and value is not None:
                value = value[:, int(m["i"]) - 1, int(m["j"]) - 1]
            elif m["vec"] and value is not None:
                value = value[:, int(m["k"]) - 1]
            if value is not None and np.abs(value).max() > 0:
                terms[f"_{body.name}_{part}"] = (value, f"the {part} share of link '{body.name}'")
        if body.mass_kg > 0:
            value = {"V": v_b, "L": -v_b, "g": g_b, "tau": g_b}.get(what)
            if m["vec"] and value is not None:
                value = value[:, int(m["k"]) - 1]
            if value is not None and np.abs(value).max() > 0:
                terms[f"_{body.name}_weight"] = (value, f"the weight share of link '{body.name}'")
    return {k: v for k, v in terms.items() if k.replace("_", "a").isidentifier()}


def swap_pairs(names) -> list[tuple[str, str]]:
    """Symbols that may stand for each other: the same letters with other digits (``m1`` ↔
    ``m2``, ``dtheta1`` ↔ ``dtheta2``, ``c1`` ↔ ``c12``), and ``sin`` ↔ ``cos``."""
    names = sorted(set(names))
    pairs = [("sin", "cos")]
    for a, b in itertools.combinations(names, 2):
        if re.sub(r"\d+", "#", a) == re.sub(r"\d+", "#", b) and re.search(r"\d", a):
            pairs.append((a, b))
    return pairs


# ---------------------------------------------------------------------------- the audit
def audit_formulas(
    ff: FormulaFile,
    *,
    samples: int = 24,
    seed: int = 0,
    mujoco: bool = True,
    budget_s: float = AUDIT_BUDGET_S,
) -> list[dict]:
    """Judge every formula of the file (module docstring). Once ``budget_s`` seconds have
    passed, the formulas left are not evaluated: each is ``incomplete``, saying so.

    Returns:
        One dict per formula: ``name``, ``quantity``, ``source``, ``printed``, ``expr``,
        ``verdict``, ``error``, ``explanation``, ``correction``, ``corrected`` (the corrected
        formula in the user's notation: LaTeX for a LaTeX formula), ``units`` (the dimensional
        finding, or None), ``references`` (error against each engine).
    """

    model = ff.model
    rng = np.random.default_rng(seed)
    q, qd, _ = model.random_state(rng, samples)
    qdd = rng.uniform(-2.0, 2.0, q.shape)
    values, units, problems = bind(ff, q, qd, qdd)
    mjcf = _mujoco_copy(ff) if mujoco else None
    refs = _references(ff, q, qd, qdd, mjcf)
    pairs = swap_pairs([*values, *(n for f in ff.formulas if f.expr for n in _names(f.expr))])
    rows = []
    deadline = time.monotonic() + budget_s
    for f in ff.formulas:
        row = {
            "name": f.name,
            "quantity": f.quantity,
            "source": f.source,
            "printed": f.text,
            "expr": f.expr,
            "verdict": "incomplete",
            "error": None,
            "explanation": "",
            "correction": None,
            "corrected": None,
            "units": None,
            "references": {},
        }
        rows.append(row)
        if time.monotonic() > deadline:
            row["explanation"] = (
                f"Not evaluated: the audit of this file ran past its time budget of {budget_s:g} s."
            )
            continue
        if f.problem:
            row["explanation"] = f.problem + "."
            continue
        used = _names(f.expr)
        undefined = [n for n in used if n not in values]
        if undefined:
            n = undefined[0]
            row["explanation"] = (
                f"Uses `{n}`: {problems[n]}."
                if n in problems
                else f"Uses `{n}`, which the file does not define."
            )
            continue
        try:
            unit = dimension_of(f.expr, units)
        except ValueError as exc:
            row["units"] = f"terms of different units: {exc}"
            unit = None
        want = expected_unit(f.quantity, model)
        if row["units"] is None and unit is not None and want is not None and unit != want:
            row["units"] = (
                f"the formula is in {_unit_text(unit)}, {f.quantity} in {_unit_text(want)}"
            )
        reference, scale = _select(refs["pinocchio"], f.quantity)
        extra = _body_terms(ff, q, qd, qdd, f.quantity)
        symbols = dict(values)
        symbols.update({k: v for k, (v, _) in extra.items()})
        case = Case(
            symbols=symbols,
            reference=reference,
            source="Pinocchio",
            scale=scale or 1.0,
            up_to_constant=f.quantity in ("V", "L"),
            extra_terms={k: d for k, (_, d) in extra.items()},
        )
        formula = Formula(
            id=f.name,
            section="",
            quantity=f.quantity,
            printed=f.text,
            expr=f.expr,
            reading="",
            system="user",
        )
        outcome = judge(formula, case, swap_pairs=pairs, available=["sin", "cos"])
        for engine, table in refs.items():
            ref_e, _ = _select(table, f.quantity)
            if ref_e is None:
                continue
            try:
                with np.errstate(all="ignore"):
                    value = formula.evaluate(values)
                row["references"][engine] = _error(
                    value,
                    Case(
                        symbols=values,
                        reference=ref_e,
                        source=engine,
                        scale=scale or 1.0,
                        up_to_constant=case.up_to_constant,
                    ),
                )
            except BgcraneError:
                row["references"][engine] = None
        verdict = outcome.verdict
        explanation = outcome.explanation
        if row["units"]:
            explanation = f"Dimensions: {row['units']}. " + explanation
            if verdict == "agrees":  # a unit-less number hides it: still flag it
                verdict = "disagrees"
        row.update(
            verdict=verdict,
            error=outcome.error,
            explanation=explanation,
            correction=outcome.correction,
        )
        if outcome.corrected_expr:
            fixed = ast.unparse(ast.parse(outcome.corrected_expr, mode="eval"))
            if f.source == "latex":
                names = dict(f.names)
                names.update(
                    {k: r"\mathrm{" + k.strip("_").replace("_", r"\_") + "}" for k in extra}
                )
                try:
                    row["corrected"] = to_latex(fixed, names)
                except Exception:  # SymPy cannot print it: give the expression
                    row["corrected"] = fixed
            else:
                row["corrected"] = fixed
        if outcome.error is not None and not math.isfinite(outcome.error):
            row["error"] = None
    return rows


def _names(expr: str) -> set[str]:
    """The symbols an expression uses (functions, ``pi`` and the matrix helper excluded)."""
    tree = ast.parse(expr, mode="eval")
    return (
        {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS) - {"pi", "mat"}
    )


def _mujoco_copy(ff: FormulaFile) -> str | None:
    """MuJoCo's import of the robot file (a temporary copy), or None when it refuses it."""

    folder = Path(tempfile.mkdtemp(prefix="bgcrane-formulas-"))
    target = folder / f"{ff.urdf.stem}.mujoco.urdf"
    try:
        derive(ff.urdf, target)
    except ModelFileError:
        return None
    return str(target)


# ---------------------------------------------------------------------------- consequences
#: Free motion of a formula file's equations of motion: duration [s], RK4 step [s].
EOM_DURATION_S, EOM_DT_S = 2.0, 2e-3


def equations_of_motion(ff: FormulaFile):
    """The file's M, C q̇ (or C) and g as one right-hand side q̈(q, q̇), when it has every
    entry of them readable (M as a whole or M[i,j] for all i ≤ j or all i, j; Cqd[i] or every
    C[i,j]; every g[i]); else None. The formulas are used as written."""
    n = ff.model.dof
    by_q = {}
    for f in ff.formulas:
        if f.expr is not None and not f.problem:
            by_q.setdefault(f.quantity.replace(" ", ""), f.expr)
    m_entries = {}
    if "M" in by_q:
        m_entries["whole"] = by_q["M"]
    else:
        for i in range(n):
            for j in range(n):
                e = by_q.get(f"M[{i + 1},{j + 1}]") or by_q.get(f"M[{j + 1},{i + 1}]")
                if e is None:
                    return None
                m_entries[(i, j)] = e
    cqd = [by_q.get(f"Cqd[{i + 1}]") for i in range(n)]
    c = {(i, j): by_q.get(f"C[{i + 1},{j + 1}]") for i in range(n) for j in range(n)}
    g = [by_q.get(f"g[{i + 1}]") for i in range(n)]
    if None in g or (None in cqd and None in c.values()):
        return None

    def qdd(q, v):
        values, _, _ = bind(ff, q[None], v[None], np.zeros((1, n)))
        if "whole" in m_entries:
            mm = evaluate_expression(m_entries["whole"], values).reshape(n, n)
        else:
            mm = np.array([[float(evaluate_expression(m_entries[i, j], values).ravel()[0])
                            for j in range(n)] for i in range(n)])  # fmt: skip
        if None not in cqd:
            b = np.array([float(evaluate_expression(e, values).ravel()[0]) for e in cqd])
        else:
            cm = np.array([[float(evaluate_expression(c[i, j], values).ravel()[0])
                            for j in range(n)] for i in range(n)])  # fmt: skip
            b = cm @ v
        b = b + np.array([float(evaluate_expression(e, values).ravel()[0]) for e in g])
        return np.linalg.solve(mm, -b)

    return qdd


class _Accelerations:
    """q̈(q, v) as the :class:`bgcrane.numerics.integrators.System` that ``rk4_step`` integrates."""

    nu = 0

    def __init__(self, fn, n: int):
        self.fn, self.n = fn, n

    def acceleration(self, q, v, u, *, implicit_dt: float = 0.0):
        return self.fn(q, v)


def simulate_eom(ff: FormulaFile):
    """Free motion (no effort) of the file's equations of motion beside Pinocchio's aba, RK4
    at :data:`EOM_DT_S` for :data:`EOM_DURATION_S` from 0.3 rad (0.1 m) on every joint, at
    rest; None when the file has no complete equations. Returns dict t, formulas (stops where
    it diverges), pinocchio, each (steps, n)."""

    rhs = equations_of_motion(ff)
    if rhs is None:
        return None
    model = ff.model
    ref = PinocchioModel(model.urdf_path, model.joint_names)
    n = model.dof
    q0 = np.array([0.3 if j.is_revolute else 0.1 for j in model.chain.joints])
    steps = round(EOM_DURATION_S / EOM_DT_S)
    out = {"t": np.arange(steps + 1) * EOM_DT_S}
    for name, f in (
        ("formulas", rhs),
        ("pinocchio", lambda q, v: ref.forward_dynamics(q, v, np.zeros(n))),
    ):
        system = _Accelerations(f, n)
        q, v, traj = q0.copy(), np.zeros(n), [q0.copy()]
        with np.errstate(all="ignore"):
            for _ in range(steps):
                try:
                    q, v = rk4_step(system, q, v, np.zeros(0), EOM_DT_S)
                except (np.linalg.LinAlgError, BgcraneError, ValueError):
                    break
                if not (np.all(np.isfinite(q)) and np.abs(q).max() < 1e3):
                    break
                traj.append(q.copy())
        out[name] = np.array(traj)
    return out


# ---------------------------------------------------------------------------- the report
def _latex_of(row: dict, names: dict[str, str], corrected: bool = False) -> list[str]:
    """LaTeX lines for a formula (its entries, for a matrix); empty when none can be made."""

    if corrected:
        if not row["corrected"]:
            return []
        if row["source"] == "latex":
            return [row["corrected"]]
        expr = row["corrected"]
    else:
        if row["source"] == "latex":
            return [row["printed"].strip().strip("$")]
        expr = row["expr"]
    if expr is None or "Overflow: " in row["explanation"]:
        return []  # SymPy would compute the integers exactly (9**9**9**9): the text is shown
    tree = ast.parse(expr, mode="eval").body
    if isinstance(tree, ast.Call) and getattr(tree.func, "id", "") == "mat":
        rows = tree.args[0].elts
        return [
            f"M_{{{i + 1}{j + 1}}} = " + to_latex(ast.unparse(entry), names)
            for i, r in enumerate(rows)
            for j, entry in enumerate(r.elts)
        ]
    try:
        return [to_latex(expr, names)]
    except Exception:  # SymPy cannot read it: no math, the text is shown instead
        return []


def robot_inertia(ff: FormulaFile) -> tuple[list[str], list[list[object]], bool]:
    """The formula file's robot judged link by link (:mod:`bgcrane.rigid.plausibility`): formulas
    may agree with the engines on a robot no body could be.

    Returns:
        (lines to print, table rows of the links that are not plausible, whether a link is
        unrealizable or impossible in its geometry: the audit then exits 1).
    """

    verdicts = check_urdf(ff.urdf)
    rows, bad = [], False
    for v in verdicts:
        verdict = "unrealizable" if not v.realizability.passed else v.plausibility.verdict
        if verdict in ("plausible", "not judged"):
            continue
        bad = bad or verdict in ("unrealizable", "impossible")
        why = v.realizability.failures if not v.realizability.passed else v.plausibility.reasons
        rows.append([v.mass.name, f"{v.mass.mass_kg:.4g}", verdict, "; ".join(why)])
    lines = [
        f"robot file {ff.urdf.name}: {len(verdicts)} links with an <inertial>, "
        + (f"{len(rows)} not plausible: " + ", ".join(f"{r[0]} ({r[2]})" for r in rows[:6])
           + (" …" if len(rows) > 6 else "") if rows else "every one realizable and plausible")
    ]  # fmt: skip
    return lines, rows, bad


def write_formula_report(
    ff: FormulaFile, rows: list[dict], out: Path, *, samples: int, seed: int
) -> None:
    """The audit report (``--out``): index.html with every formula rendered as math (SVG files
    beside it), its verdict, error against each engine, dimensional finding and correction;
    results.json with the rows."""

    out.mkdir(parents=True, exist_ok=True)
    names_of = {f.name: f.names for f in ff.formulas}
    summary = Table(
        ["formula", "quantity", "verdict", "error", "units", "correction"],
        [
            [
                r["name"],
                r["quantity"],
                r["verdict"],
                r["error"] if r["error"] is not None else "—",
                r["units"] or "—",
                r["correction"] or "—",
            ]
            for r in rows
        ],
        ["pass" if r["verdict"] == "agrees" else "fail" for r in rows],
    )
    sections = [
        Section(
            "summary",
            "Summary",
            [
                Paragraph(
                    f"{len(rows)} formulas of {ff.path.name} on {ff.urdf.name}, evaluated at "
                    f"{samples} seeded random states (seed {seed}: angles in [−π, π], rates and "
                    "accelerations in [−2, 2]) against Pinocchio (the verdict), the native model "
                    "and MuJoCo's import of the URDF (M, g, C q̇, τ). A formula agrees when its "
                    "largest error, relative to the largest entry of the quantity, is below "
                    "1e-7; otherwise the smallest correction is searched (flipped signs, "
                    "exchanged symbols, a factor 2, ½ or g, a term dropped, or a link's missing "
                    "share of the quantity)."
                ),
                summary,
            ],
        )
    ]
    for k, r in enumerate(rows):
        blocks: list[object] = [
            Paragraph(
                f"{r['verdict'].upper()}: {r['explanation']}",
                "" if r["verdict"] == "agrees" else "warn",
            )
        ]
        for label, corrected in (("as written", False), ("corrected", True)):
            for j, tex in enumerate(_latex_of(r, names_of.get(r["name"], {}), corrected)):
                fname = f"formula_{k + 1}_{'fixed' if corrected else 'given'}_{j + 1}.svg"
                if render_math(tex, out / fname):
                    blocks.append(Figure(fname, f"{r['name']} {label}", alt=tex))
                else:
                    blocks.append(Paragraph(f"{label}: {tex}", "note"))
        if r["references"]:
            blocks.append(
                Table(
                    ["engine", "error"],
                    [[e, v if v is not None else "—"] for e, v in r["references"].items()],
                )
            )
        sections.append(Section(f"f{k + 1}", f"{r['name']}: {r['quantity']}", blocks))
    sim = simulate_eom(ff)
    if sim is not None:
        fig, ax = plt().subplots(figsize=(8, 3.6))
        for j in range(ff.model.dof):
            line = ax.plot(sim["t"][: len(sim["pinocchio"])], sim["pinocchio"][:, j],
                           label=f"{ff.q[j]}: Pinocchio")[0]  # fmt: skip
            ax.plot(sim["t"][: len(sim["formulas"])], sim["formulas"][:, j], "--",
                    color=line.get_color(), label=f"{ff.q[j]}: your equations")  # fmt: skip
        ax.set_xlabel("t [s]")
        ax.set_ylabel("joint coordinate [rad or m]")
        ax.legend(fontsize=7, ncol=2)
        save(fig, out / "consequence.png")
        k = min(len(sim["formulas"]), len(sim["pinocchio"]))
        gap = float(np.abs(sim["formulas"][:k] - sim["pinocchio"][:k]).max())
        stopped = len(sim["formulas"]) < len(sim["t"])
        text = (
            f"The file's M, C q̇ and g as written, solved for q̈ and run from rest at 0.3 rad "
            f"(0.1 m) on every joint for {EOM_DURATION_S:g} s (RK4, {EOM_DT_S:g} s), beside "
            f"Pinocchio's aba on the robot file: they differ by up to {gap:.3g}"
            + (f"; your equations diverge at t = {sim['t'][len(sim['formulas']) - 1]:.3g} s"
               if stopped else "") + "."
        )  # fmt: skip
        sections.append(Section("consequence", "What your equations of motion do",
                                [Paragraph(text), Figure("consequence.png", text)]))  # fmt: skip
    lines, bad_links, impossible = robot_inertia(ff)
    blocks = [Paragraph(
        lines[0] + ". Formulas can agree with the engines on a robot no body could be: the "
        "engines read the same numbers. Each link's inertia is judged on its own (the README, "
        "'Inertias no body could have'): an unrealizable or impossible one fails the audit."
    )]  # fmt: skip
    if bad_links:
        blocks.append(
            Table(["link", "mass [kg]", "verdict", "why"], bad_links,
                  ["fail" if r[2] in ("unrealizable", "impossible") else "pass" for r in bad_links])
        )  # fmt: skip
    sections.insert(1, Section("robot-inertia", "The robot file's inertias", blocks))
    passed = all(r["verdict"] == "agrees" for r in rows) and not impossible
    page = render_html(
        title=f"bgcrane formula audit: {ff.path.name}",
        passed=passed,
        subtitle=f"{sum(r['verdict'] == 'agrees' for r in rows)} of {len(rows)} formulas agree",
        sections=sections,
    )
    (out / "index.html").write_text(page, encoding="utf-8")
    (out / "results.json").write_text(
        json.dumps(rows, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
    )
