"""The values the bond-graph equations run on: numbers, tracers and dual numbers; their math
hooks (:func:`ops_of`) and the linear solve that works on all three (:func:`solve`).
"""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.codegen import TRACE_OPS
from bgcrane.numerics.codegen import Var as _Tracer
from bgcrane.numerics.codegen import Vec as _TracerVec

__all__ = [
    "DUAL_OPS",
    "NUMERIC_OPS",
    "TRACED_OPS",
    "Affine",
    "Dual",
    "NotAffine",
    "NotTraceable",
    "is_traced",
    "ops_of",
    "solve",
    "unit_duals",
]

# The element equations (signal_flow.py) and the laws of the graph builders are written once
# and evaluated on three kinds of value: numbers (float or complex numpy arrays: the
# reference path, StateEquations.rhs; complex for the complex-step derivative of an
# eliminated storage element's input); tracers (bgcrane.numerics.codegen.Var in numpy object arrays:
# the compiled path, StateEquations.compiled, evaluates the same equations once on them and
# records straight-line code); and Dual numbers over either (forward-mode derivatives, exact
# to round-off: the compiled path's elimination of derivative causality and the derivatives
# of a model's terms). A law picks its math hooks with ops_of and solves with solve.


class NotTraceable(InputError):
    """A graph's equations cannot be traced into a kernel (an element's law casts to float,
    branches on a value, or solves an algebraic loop): its Python path still works."""

    def __init__(self, graph: str, why: str):
        super().__init__(
            f"graph {graph!r}",
            "equations that trace into a kernel (laws of float arithmetic and the hooks of "
            "bgcrane.bondgraph.ops_of, no algebraic loop); StateEquations.simulate "
            "runs it in Python",
            why,
        )
        self.why = why


class NotAffine(Exception):
    """A value depends nonlinearly on the eliminated outputs z (a product of two of them, a
    hook or a comparison of one): the compiled elimination assumes ẋ affine in z."""


def _is_zero(x) -> bool:
    return not isinstance(x, _Tracer | Dual) and x == 0


def _elements(xs):
    for x in xs:
        if isinstance(x, np.ndarray) and x.dtype == object:
            yield from x.flat
        elif isinstance(x, list | tuple):
            yield from _elements(x)
        else:
            yield x


def is_traced(*xs) -> bool:
    """Whether any of ``xs`` (or of their elements) is a tracer or a dual number."""
    return any(isinstance(x, _Tracer | _TracerVec | Dual) for x in _elements(xs))


# -- dual numbers


class Dual:
    """A value with its derivatives along k directions: v + Σ dᵢ εᵢ (εᵢ εⱼ = 0).

    Arithmetic applies the sum, product and quotient rules; the hooks of :data:`DUAL_OPS` the
    chain rule. The value and the derivatives are floats, complex numbers or tracers, so a
    dual over tracers traces its derivative as code. A numpy array operand is left to numpy
    (``NotImplemented``), which applies the operation element by element.

    Attributes:
        value: v.
        der: (d₁, …, d_k).
    """

    __slots__ = ("der", "value")
    #: Refuse nonlinear operations on a value with a derivative (:class:`Affine`).
    affine = False

    def __init__(self, value, der):
        self.value = value
        self.der = tuple(der)

    def _new(self, value, der) -> Dual:
        return type(self)(value, der)

    def _live(self) -> bool:
        return any(not _is_zero(d) for d in self.der)

    def _nonlinear(self, what: str) -> None:
        if self.affine and self._live():
            raise NotAffine(what)

    def __repr__(self) -> str:
        return f"Dual({self.value!r}, {self.der!r})"

    # -- arithmetic -------------------------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            return self._new(
                self.value + other.value,
                (a + b for a, b in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value + other, self.der)

    def __radd__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other + self.value, self.der)

    def __sub__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            return self._new(
                self.value - other.value,
                (a - b for a, b in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value - other, self.der)

    def __rsub__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other - self.value, (-d for d in self.der))

    def __neg__(self):
        return self._new(-self.value, (-d for d in self.der))

    def __mul__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            if self._live() and other._live():
                self._nonlinear("a product of two values that move with z")
                other._nonlinear("a product of two values that move with z")
            a, b = self.value, other.value
            return self._new(
                a * b, (a * db + da * b for da, db in zip(self.der, other.der, strict=True))
            )
        return self._new(self.value * other, (d * other for d in self.der))

    def __rmul__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        return self._new(other * self.value, (other * d for d in self.der))

    def __truediv__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        if isinstance(other, Dual):
            other._nonlinear("a division by a value that moves with z")
            q = self.value / other.value
            return self._new(
                q,
                ((da - q * db) / other.value for da, db in zip(self.der, other.der, strict=True)),
            )
        return self._new(self.value / other, (d / other for d in self.der))

    def __rtruediv__(self, other):
        if isinstance(other, np.ndarray):
            return NotImplemented
        self._nonlinear("a division by a value that moves with z")
        q = other / self.value
        return self._new(q, (-(q * d) / self.value for d in self.der))

    def __pow__(self, c):
        if isinstance(c, Dual | _Tracer | np.ndarray):
            raise InputError("exponent", "a constant (a dual raised to a number)", c)
        if c == 1:
            return self
        self._nonlinear("a power of a value that moves with z")
        return self._new(self.value**c, ((c * self.value ** (c - 1)) * d for d in self.der))

    # -- comparisons (of the values; a branch on one follows the value) ----------------------
    def _compare(self, other, op):
        self._nonlinear("a comparison of a value that moves with z")
        b = other.value if isinstance(other, Dual) else other
        return op(self.value, b)

    def __gt__(self, other):
        return self._compare(other, lambda a, b: a > b)

    def __lt__(self, other):
        return self._compare(other, lambda a, b: a < b)

    def __ge__(self, other):
        return self._compare(other, lambda a, b: a >= b)

    def __le__(self, other):
        return self._compare(other, lambda a, b: a <= b)

    def __bool__(self):
        raise InputError("traced function", "no branch on a dual number", repr(self))

    # -- numpy's ufuncs on object arrays call these ---------------------------------------------
    def cos(self):
        return DUAL_OPS.cos(self)

    def sin(self):
        return DUAL_OPS.sin(self)

    def sqrt(self):
        return DUAL_OPS.sqrt(self)

    def exp(self):
        return DUAL_OPS.exp(self)

    def log(self):
        return DUAL_OPS.log(self)


class Affine(Dual):
    """A :class:`Dual` whose derivatives must stay those of an affine function: a product of
    two values with derivatives, a division by one, a hook or a comparison of one raise
    :class:`NotAffine`."""

    affine = True


def unit_duals(values, cls=Dual) -> list[Dual]:
    """``values[i]`` with the derivative direction e_i: the seeds of ∂/∂values."""
    n = len(values)
    return [cls(v, tuple(1.0 if j == i else 0.0 for j in range(n))) for i, v in enumerate(values)]


# ---------------------------------------------------------------------------- the hooks


class _NumericOps:
    """numpy's functions, for numbers and numeric arrays (floats or complex)."""

    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    tan = staticmethod(np.tan)
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    log = staticmethod(np.log)
    expm1 = staticmethod(np.expm1)
    log1p = staticmethod(np.log1p)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)

    @staticmethod
    def where(cond, a, b):
        """``a`` where ``cond`` else ``b``; a scalar for scalar arguments."""
        out = np.where(cond, a, b)
        return out[()] if out.ndim == 0 else out

    @staticmethod
    def norm(x):
        """|x| of a vector (numpy's ``linalg.norm``)."""
        return np.linalg.norm(x)


#: The hooks on numbers (numpy's).
NUMERIC_OPS = _NumericOps()


def _traced_unary(name: str):
    hook = getattr(TRACE_OPS, name)
    numeric = getattr(np, name)

    def fn(x):
        if isinstance(x, np.ndarray):
            return np.array([fn(e) for e in x.flat], dtype=object).reshape(x.shape)
        if isinstance(x, _Tracer | _TracerVec):
            return hook(x)
        return numeric(x)  # a constant the tracer folded

    return fn


def _traced_where(cond, a, b):
    if isinstance(cond, _Tracer):
        return TRACE_OPS.where(cond, a, b)
    return a if cond else b


def _traced_extremum(hook, numeric):
    def fn(a, b):
        if isinstance(a, _Tracer) or isinstance(b, _Tracer):
            return hook(a, b)
        return numeric(a, b)

    return fn


class _TracedOps:
    """The tracer's hooks (:data:`bgcrane.numerics.codegen.TRACE_OPS`), numpy's on constants."""

    cos = staticmethod(_traced_unary("cos"))
    sin = staticmethod(_traced_unary("sin"))
    tan = staticmethod(_traced_unary("tan"))
    sqrt = staticmethod(_traced_unary("sqrt"))
    exp = staticmethod(_traced_unary("exp"))
    log = staticmethod(_traced_unary("log"))
    expm1 = staticmethod(_traced_unary("expm1"))
    log1p = staticmethod(_traced_unary("log1p"))
    maximum = staticmethod(_traced_extremum(TRACE_OPS.maximum, np.maximum))
    minimum = staticmethod(_traced_extremum(TRACE_OPS.minimum, np.minimum))
    where = staticmethod(_traced_where)

    @staticmethod
    def norm(x):
        """|x| = √(Σ xᵢ²) of a vector."""
        total = 0.0
        for e in np.asarray(x, dtype=object).flat:
            total = total + e * e
        return _TracedOps.sqrt(total)


#: The hooks on tracers.
TRACED_OPS = _TracedOps()


def _base_ops(*xs):
    return TRACED_OPS if any(isinstance(x, _Tracer) for x in xs) else NUMERIC_OPS


def _dual_unary(name: str, rate):
    """The hook ``name`` on a dual: value f(v), derivatives f'(v) d (``rate(v, f(v), ops)``
    gives f'(v))."""

    def fn(x):
        if isinstance(x, np.ndarray):
            return np.array([fn(e) for e in x.flat], dtype=object).reshape(x.shape)
        if not isinstance(x, Dual):
            return getattr(_base_ops(x), name)(x)
        x._nonlinear(f"{name} of a value that moves with z")
        ops = _base_ops(x.value)
        fv = getattr(ops, name)(x.value)
        slope = rate(x.value, fv, ops)
        return x._new(fv, (slope * d for d in x.der))

    return fn


def _dual_where(cond, a, b):
    if isinstance(cond, Dual):
        raise InputError("where", "a condition without derivatives", repr(cond))
    da = a if isinstance(a, Dual) else None
    db = b if isinstance(b, Dual) else None
    if da is None and db is None:
        return _base_ops(cond, a, b).where(cond, a, b)
    k = len((da or db).der)
    cls = type(da or db)
    av, ad = (da.value, da.der) if da is not None else (a, (0.0,) * k)
    bv, bd = (db.value, db.der) if db is not None else (b, (0.0,) * k)
    ops = _base_ops(cond, av, bv)
    value = ops.where(cond, av, bv)
    return cls(value, (_pick(cond, x, y) for x, y in zip(ad, bd, strict=True)))


def _pick(cond, x, y):
    """``x`` if ``cond`` else ``y``, for a derivative."""
    if _is_zero(x) and _is_zero(y):
        return 0.0
    if isinstance(cond, _Tracer):
        return TRACE_OPS.where(cond, x, y)
    return x if cond else y


def _dual_extremum(larger: bool):
    def fn(a, b):
        for x in (a, b):
            if isinstance(x, Dual):
                x._nonlinear("maximum or minimum of a value that moves with z")
        if not isinstance(a, Dual) and not isinstance(b, Dual):
            ops = _base_ops(a, b)
            return ops.maximum(a, b) if larger else ops.minimum(a, b)
        va = a.value if isinstance(a, Dual) else a
        vb = b.value if isinstance(b, Dual) else b
        ops = _base_ops(va, vb)
        value = ops.maximum(va, vb) if larger else ops.minimum(va, vb)
        # the derivatives of the argument selected (numpy's rule: the first when it wins)
        cond = (va >= vb) if larger else (va <= vb)
        k = len((a if isinstance(a, Dual) else b).der)
        ad = a.der if isinstance(a, Dual) else (0.0,) * k
        bd = b.der if isinstance(b, Dual) else (0.0,) * k
        cls = type(a if isinstance(a, Dual) else b)
        return cls(value, (_pick(cond, x, y) for x, y in zip(ad, bd, strict=True)))

    return fn


class _DualOps:
    """The hooks on :class:`Dual` numbers (the chain rule), over numbers or tracers."""

    cos = staticmethod(_dual_unary("cos", lambda v, f, o: -o.sin(v)))
    sin = staticmethod(_dual_unary("sin", lambda v, f, o: o.cos(v)))
    tan = staticmethod(_dual_unary("tan", lambda v, f, o: 1.0 + f * f))
    sqrt = staticmethod(_dual_unary("sqrt", lambda v, f, o: 0.5 / f))
    exp = staticmethod(_dual_unary("exp", lambda v, f, o: f))
    log = staticmethod(_dual_unary("log", lambda v, f, o: 1.0 / v))
    expm1 = staticmethod(_dual_unary("expm1", lambda v, f, o: f + 1.0))
    log1p = staticmethod(_dual_unary("log1p", lambda v, f, o: 1.0 / (1.0 + v)))
    maximum = staticmethod(_dual_extremum(True))
    minimum = staticmethod(_dual_extremum(False))
    where = staticmethod(_dual_where)

    @staticmethod
    def norm(x):
        """|x| = √(Σ xᵢ²) of a vector."""
        total = 0.0
        for e in np.asarray(x, dtype=object).flat:
            total = total + e * e
        return _DualOps.sqrt(total)


#: The hooks on dual numbers.
DUAL_OPS = _DualOps()


def ops_of(*xs):
    """The math hooks for these arguments (numbers, arrays, tracers or duals, in any nesting of
    lists and object arrays): :data:`DUAL_OPS` if one is a :class:`Dual`, the tracer's if one
    is traced, else numpy's (:data:`NUMERIC_OPS`, which keeps a complex step's imaginary
    part). Each has ``cos sin tan sqrt exp log expm1 log1p maximum minimum where norm``."""
    kind = NUMERIC_OPS
    for x in _elements(xs):
        if isinstance(x, Dual):
            return DUAL_OPS
        if isinstance(x, _Tracer | _TracerVec):
            kind = TRACED_OPS
    return kind


# ---------------------------------------------------------------------------- linear solve


def solve(a, b):
    """x with a x = b: numpy's LU solve on numbers; on traced values (an object array) Gaussian
    elimination in scalar arithmetic, the pivot chosen by the structure: the largest of a
    column's constants, else the first entry that is not a structural zero (for the mass
    matrices and the eliminated inertias' equations, whose leading minors are positive,
    that is the diagonal).

    Args:
        a: (n, n). b: (n,) or (n, k).

    Returns:
        x, the shape of b.
    """
    a = np.asarray(a)
    b = np.asarray(b)
    if a.dtype != object and b.dtype != object:
        return np.linalg.solve(a, b)
    n = a.shape[0]
    if a.shape != (n, n) or b.shape[0] != n:
        raise InputError("solve", f"a square matrix and {n} rows", (a.shape, b.shape))
    vector = b.ndim == 1
    m = [[a[i, j] for j in range(n)] for i in range(n)]
    rhs = [[b[i]] if vector else list(b[i]) for i in range(n)]
    for k in range(n):
        rows = range(k, n)
        column = [m[i][k] for i in rows]
        if all(not isinstance(x, _Tracer | Dual) for x in column):
            p = k + int(np.argmax([abs(x) for x in column]))
            if column[p - k] == 0:
                raise InputError("solve", "a matrix that is not structurally singular", a)
        else:
            p = next((i for i in rows if not _is_zero(m[i][k])), None)
            if p is None:
                raise InputError("solve", "a matrix that is not structurally singular", a)
        if p != k:
            m[k], m[p] = m[p], m[k]
            rhs[k], rhs[p] = rhs[p], rhs[k]
        pivot = m[k][k]
        for i in range(k + 1, n):
            if _is_zero(m[i][k]):
                continue
            f = m[i][k] / pivot
            for j in range(k + 1, n):
                if not _is_zero(m[k][j]):
                    m[i][j] = m[i][j] - f * m[k][j]
            rhs[i] = [r if _is_zero(s) else r - f * s for r, s in zip(rhs[i], rhs[k], strict=True)]
    x: list = [None] * n
    for i in range(n - 1, -1, -1):
        acc = list(rhs[i])
        for j in range(i + 1, n):
            if not _is_zero(m[i][j]):
                acc = [r - m[i][j] * s for r, s in zip(acc, x[j], strict=True)]
        x[i] = [r / m[i][i] for r in acc]
    out = np.empty((n,) if vector else (n, len(x[0])), dtype=object)
    for i in range(n):
        if vector:
            out[i] = x[i][0]
        else:
            out[i, :] = x[i]
    return out
