"""The seed's printed formulas, encoded verbatim (apparent errors included) for the audit.

Every equation that the seed prints for its systems (sections 2.1, 2.2, 2.3, 3.1, 4, 5 and 6)
is a :class:`Formula`: its section, the quantity it claims to give, the printed LaTeX, a Python
transliteration of the printed expression and a note on how each ambiguous symbol was read.
They live in one TOML file per seed system, ``models/formulas/seed_*.toml``, in the format of
``validate audit --formulas`` (:data:`SEED_FORMULA_FILES`, read by :func:`load_seed_formulas`).
Nothing here is corrected: ``validate.audit`` evaluates these expressions with symbols bound from
the shipped geometry and decides, by computation, which ones agree with the engines.

Expressions are plain Python over named symbols (arrays whose first axis is the sample) and the
helpers of :data:`HELPERS`; equations printed as ``lhs = rhs`` with no single quantity on one
side are written as the residual ``lhs - rhs`` (``kind='residual'``), which must vanish.

Symbol names used throughout (each formula's ``reading`` says how the seed's symbol maps):

* ``th1, th2, th3`` joint angles θᵢ [rad], ``td1..`` rates θ̇ᵢ [rad/s], ``tdd1..`` θ̈ᵢ [rad/s²];
  ``s1 = sin θ1``, ``c12 = cos(θ1 + θ2)``, ``s23 = sin(θ2 + θ3)`` and so on;
* ``th``, ``td``, ``tdd`` the vectors θ, θ̇, θ̈ (shape (S, n)); ``E`` external efforts;
* masses ``m*`` [kg], lengths ``l*`` (joint to joint) and ``r*`` (joint to COM) [m], inertias
  ``I*`` [kg m²], ``g`` = 9.81 m/s².
"""

from __future__ import annotations

import ast
import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError, InputError, ModelFileError
from bgcrane.io.tomlfile import read_toml
from bgcrane.paths import data_path

__all__ = [
    "FORMULAS",
    "HELPERS",
    "SECTIONS",
    "SECTION_TITLES",
    "SEED_FORMULA_FILES",
    "Formula",
    "FormulaOverflowError",
    "PrintedShapeError",
    "UndefinedSymbolError",
    "as_floats",
    "evaluate_expression",
    "formula",
    "formulas_in_section",
    "load_seed_formulas",
    "seed_formula_dir",
]

#: The sections whose printed formulas are encoded here.
SECTIONS = ("2.1", "2.2", "2.3", "3.1", "4", "5", "6")
#: The titles of those sections, as the seed's headings give them.
SECTION_TITLES = {
    "2.1": "Lagrange's equations",
    "2.2": "Example: dynamics of a 1-DOF revolute pendulum link",
    "2.3": "Example: dynamics of a 2-DOF revolute planar robot",
    "3.1": "IC-field",
    "4": "Dynamics of the 3-DOF revolute maritime crane and bond graph representation using "
    "IC-field",
    "5": "Wire and payload",
    "6": "Simulation of maritime crane lifting operation",
}


class PrintedShapeError(BgcraneError):
    """A printed matrix or vector cannot be formed as printed (ragged rows, mismatched sizes)."""


class FormulaOverflowError(BgcraneError):
    """A formula's numbers leave the floats: an overflow (``9 ** 9 ** 9 ** 9``, a literal
    beyond 1.8e308) or a value that is not finite (inf, NaN) at a sampled state."""


class UndefinedSymbolError(BgcraneError):
    """A printed formula uses a symbol that the seed never defines (and no binding was given).

    Attributes:
        symbol: the symbol's name.
    """

    def __init__(self, symbol: str):
        self.symbol = symbol
        super().__init__(f"symbol '{symbol}' is not defined")


# ---------------------------------------------------------------------------- helpers
def _samples(*xs) -> int | None:
    for x in xs:
        a = np.asarray(x)
        if a.ndim >= 1:
            return a.shape[0]
    return None


def _expand(x, ndim: int) -> np.ndarray:
    """Insert axes after the sample axis until ``x`` has ``ndim`` axes (for per-link stacks)."""
    a = np.asarray(x, dtype=float)
    while a.ndim < ndim:
        a = a[:, None, ...] if a.ndim >= 1 else a[None]
    return a


def vec(*entries) -> np.ndarray:
    """A printed column vector from its entries (scalars or (S,) arrays), shape (S, k)."""
    arrs = np.broadcast_arrays(*[np.asarray(e, dtype=float) for e in entries])
    return np.stack(arrs, axis=-1)


def mat(rows) -> np.ndarray:
    """A printed matrix from nested rows of entries, shape (S, r, c) (or (r, c) if constant).

    A row printed with extra trailing entries that are all zero is read without them (the seed
    prints a 3x3 matrix with a first row of four zeros); any other ragged matrix raises.

    Raises:
        PrintedShapeError: rows of different lengths.
    """
    if isinstance(rows, np.ndarray):
        return rows
    rows = [list(r) for r in rows]
    width = min(len(r) for r in rows)
    for r in rows:
        extra = r[width:]
        if any(np.any(np.asarray(e, dtype=float) != 0.0) for e in extra):
            raise PrintedShapeError(f"printed matrix has rows of lengths {[len(x) for x in rows]}")
    trimmed = [r[:width] for r in rows]
    flat = np.broadcast_arrays(*[np.asarray(e, dtype=float) for r in trimmed for e in r])
    shape = flat[0].shape
    out = np.stack(flat, axis=-1).reshape((*shape, len(rows), width))
    return out


def _vector(x) -> np.ndarray:
    if isinstance(x, list | tuple):
        return vec(*x)
    return np.asarray(x, dtype=float)


def matvec(a, x) -> np.ndarray:
    """Matrix times vector, ``a`` (S, ..., r, c) and ``x`` (S, c) or a printed list of entries.

    Returns:
        Shape (S, ..., r).

    Raises:
        PrintedShapeError: the matrix has c columns and the vector another length.
    """
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    x = _vector(x)
    if x.ndim == 0:
        x = np.broadcast_to(x, a.shape[-1:])
    if x.shape[-1] != a.shape[-1]:
        raise PrintedShapeError(
            f"a matrix with {a.shape[-1]} columns times a vector of {x.shape[-1]} entries"
        )
    if a.ndim == 2 and x.ndim == 1:
        return a @ x
    nd = max(a.ndim - 1, x.ndim)
    if a.ndim - 1 < nd:
        a = _expand(a, nd + 1)
    x = _expand(x, nd) if x.ndim > 1 else x
    return np.einsum("...ij,...j->...i", a, x)


def quad(a, x) -> np.ndarray:
    """The quadratic form xᵀ a x, ``a`` (S, ..., n, n), ``x`` (S, n) or (S, ..., n)."""
    return bilinear(x, a, x)


def bilinear(x, a, y) -> np.ndarray:
    """xᵀ a y with ``a`` (S, ..., n, n) and ``x``, ``y`` (S, n) or (S, ..., n), shape (S, ...)."""
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    x, y = _vector(x), _vector(y)
    nd = a.ndim - 1
    x = _expand(x, nd) if x.ndim > 1 else x
    y = _expand(y, nd) if y.ndim > 1 else y
    return np.einsum("...i,...ij,...j->...", x, a, y)


def T_(a) -> np.ndarray:
    """Transpose of a matrix (last two axes)."""
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    return np.swapaxes(a, -1, -2)


def matmul(*arrays) -> np.ndarray:
    """Product of matrices (last two axes), left to right."""
    out = np.asarray(arrays[0], dtype=float)
    for b in arrays[1:]:
        out = np.matmul(out, np.asarray(b, dtype=float))
    return out


def sum_links(x) -> np.ndarray:
    """Σᵢ over the link axis (axis 1, after the sample axis) of a per-link stack."""
    a = np.asarray(x, dtype=float)
    return a.sum(axis=1) if a.ndim >= 2 else a


#: Functions and constants an expression may use besides its symbols.
HELPERS: dict[str, object] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "log": np.log,
    "abs": np.abs,
    "sqrt": np.sqrt,
    "arctan": np.arctan,
    "atan2": np.arctan2,
    "pi": np.pi,
    "vec": vec,
    "mat": mat,
    "matvec": matvec,
    "quad": quad,
    "bilinear": bilinear,
    "T_": T_,
    "matmul": matmul,
    "sum_links": sum_links,
}

_CODE_CACHE: dict[str, object] = {}


class _Floats(ast.NodeTransformer):
    """Every integer literal as a float, so that a formula is evaluated in floating point:
    ``9 ** 9 ** 9 ** 9`` overflows at once instead of computing an integer of 3.7e8 digits
    (Python's integers have no bound)."""

    def visit_Constant(self, node: ast.Constant) -> ast.Constant:
        if isinstance(node.value, int) and not isinstance(node.value, bool):
            try:
                value = float(node.value)
            except OverflowError:
                raise FormulaOverflowError(
                    f"the number {str(node.value)[:20]}... is beyond the floats (1.8e308)"
                ) from None
            return ast.copy_location(ast.Constant(value), node)
        return node


def as_floats(tree: ast.AST) -> ast.AST:
    """``tree`` (parsed, not modified) with its integer literals made floats.

    Raises:
        FormulaOverflowError: a literal beyond the floats.
    """

    return ast.fix_missing_locations(_Floats().visit(copy.deepcopy(tree)))


def evaluate_expression(expr: str, symbols: Mapping[str, object]) -> np.ndarray:
    """Evaluate a formula expression with the given symbols, in floating point (integer
    literals are floats: :func:`as_floats`).

    Args:
        expr: Python expression over symbols and :data:`HELPERS`.
        symbols: name -> value (float or array whose first axis is the sample).

    Returns:
        The value as an array.

    Raises:
        UndefinedSymbolError: a name is neither a symbol nor a helper.
        PrintedShapeError: a printed matrix or product cannot be formed.
        FormulaOverflowError: the value overflows, or is not finite.
    """
    code = _CODE_CACHE.get(expr)
    if code is None:
        code = compile(as_floats(ast.parse(expr, mode="eval")), "<seed formula>", "eval")
        _CODE_CACHE[expr] = code
    names = dict(HELPERS)
    names.update(symbols)
    try:
        value = eval(code, {"__builtins__": {}}, names)
    except NameError as exc:
        raise UndefinedSymbolError(getattr(exc, "name", None) or str(exc)) from None
    except OverflowError as exc:  # float arithmetic beyond 1.8e308 (e.g. 9.0 ** 9.0 ** 9.0)
        raise FormulaOverflowError(f"the arithmetic overflows ({exc})") from None
    except ValueError as exc:  # numpy shape errors
        raise PrintedShapeError(str(exc)) from None
    if isinstance(value, list | tuple):
        value = vec(*value)
    out = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(out)):
        raise FormulaOverflowError("its value is not finite (inf or NaN) at a sampled state")
    return out


# ---------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Formula:
    """One printed formula of the seed.

    Attributes:
        id: unique id, ``SECTION.name`` (e.g. ``'2.3.M11'``).
        section: the seed section (``'2.2'``).
        quantity: what the formula claims to give, with units.
        printed: the formula as printed (LaTeX, copied from the seed).
        expr: the printed expression in Python, or None when the seed announces the formula but
            prints nothing to evaluate.
        reading: how ambiguous symbols were read (frame, angle and sign conventions).
        system: ``'pendulum'``, ``'arm'``, ``'crane'``, ``'wire'`` or ``'all'`` (general
            formulas checked on every multibody model).
        kind: ``'value'`` (compare with the quantity), ``'angle'`` (compare modulo 2π) or
            ``'residual'`` (an equation ``lhs - rhs`` that must vanish).
        eom: True for an equation of motion (its consequence is simulated by the audit).
    """

    id: str
    section: str
    quantity: str
    printed: str
    expr: str | None
    reading: str
    system: str = "crane"
    kind: str = "value"
    eom: bool = False

    @property
    def symbols(self) -> tuple[str, ...]:
        """The symbol names the expression uses (helpers excluded), sorted."""
        if self.expr is None:
            return ()
        names = {
            n.id for n in ast.walk(ast.parse(self.expr, mode="eval")) if isinstance(n, ast.Name)
        }
        return tuple(sorted(names - set(HELPERS)))

    def evaluate(self, symbols: Mapping[str, object]) -> np.ndarray:
        """The printed expression evaluated with ``symbols`` (see :func:`evaluate_expression`).

        Raises:
            UndefinedSymbolError: a symbol is missing, or nothing is printed (``expr`` None).
        """
        if self.expr is None:
            raise UndefinedSymbolError(self.quantity)
        return evaluate_expression(self.expr, symbols)


# ---------------------------------------------------------------------------- the seed
#: The shipped formula files, one per seed system (``models/formulas/``): the seed's formulas
#: in the format of ``validate audit --formulas`` (with ``audit = "seed"``).
SEED_FORMULA_FILES = (
    "seed_general.toml",
    "seed_pendulum.toml",
    "seed_arm.toml",
    "seed_crane.toml",
    "seed_wire.toml",
)
_SEED_KEYS = {
    "name",
    "seed_order",
    "section",
    "quantity",
    "printed",
    "expr",
    "reading",
    "kind",
    "eom",
}


def seed_formula_dir() -> Path:
    """The shipped formula files, ``models/formulas/``."""
    return data_path("formulas")


def load_seed_formulas(folder: Path | None = None) -> list[Formula]:
    """The seed's formulas from its shipped files, in the seed's order (``seed_order``).

    Raises:
        ModelFileError: a file is missing, not TOML, or an entry lacks a key or has an
            unknown one (named).
    """

    folder = seed_formula_dir() if folder is None else folder
    out: list[tuple[int, Formula]] = []
    for name in SEED_FORMULA_FILES:
        path = folder / name
        data = read_toml(path, "seed formula file")
        for entry in data.get("formula", []):
            where = f"formula '{entry.get('name', '?')}'"
            unknown = sorted(set(entry) - _SEED_KEYS)
            missing = sorted({"name", "seed_order", "section", "quantity", "printed",
                              "reading"} - set(entry))  # fmt: skip
            if unknown or missing:
                raise ModelFileError(
                    path, f"unknown key {unknown} / missing {missing}", element=where
                )
            out.append(
                (
                    int(entry["seed_order"]),
                    Formula(
                        id=entry["name"],
                        section=entry["section"],
                        quantity=entry["quantity"],
                        printed=entry["printed"],
                        expr=entry.get("expr"),
                        reading=entry["reading"],
                        system=data["system"],
                        kind=entry.get("kind", "value"),
                        eom=bool(entry.get("eom", False)),
                    ),
                )
            )
    return [f for _, f in sorted(out, key=lambda x: x[0])]


_F: list[Formula] = load_seed_formulas()

#: Every printed formula, by id, in the seed's order.
FORMULAS: dict[str, Formula] = {f.id: f for f in _F}
if len(FORMULAS) != len(_F):  # pragma: no cover - a duplicated id is a programming error
    raise RuntimeError("duplicate formula id in bgcrane.io.seed_published")


def formula(formula_id: str) -> Formula:
    """The formula with this id.

    Raises:
        InputError: unknown id.
    """

    try:
        return FORMULAS[formula_id]
    except KeyError:
        raise InputError(
            "formula_id", "an id of bgcrane.io.seed_published.FORMULAS", repr(formula_id)
        ) from None


def formulas_in_section(section: str) -> list[Formula]:
    """The formulas of one seed section, in the seed's order."""
    return [f for f in _F if f.section == section]
