"""Straight-line Python source traced from elementwise numpy code, for a compiled kernel.

An elementwise function (one that takes scalars or arrays and only adds, multiplies, compares
and calls the math hooks it is given) is evaluated once on :class:`Var` tracers instead of
arrays. Each operation appends one line ``tN = a op b`` to a :class:`Trace`; Python floats met
on the way (the model's parameters, folded where the function combines them in Python) are
written by ``repr``, which reads back as the same double. The result is the function's body as
scalar source, with the operations in the order and grouping the numpy evaluation uses, so a
compiler that keeps IEEE semantics (no fast-math) computes what numpy computes, up to the
math library's last bit in the hooks (``tan``, ``sqrt``).

:class:`Vec` stands for a stack of rows (numpy's (k, batch) arrays, one ufunc call for k
quantities): the same operations, applied element by element.

A traced function must not branch on a traced value (``if x > 0`` with ``x`` a tracer raises
:class:`bgcrane.errors.InputError`): branches are decided by Python values only (the model's
structure), and value-dependent choices go through the ``where``/``maximum`` hooks.

This module's job is the tracer and the math hooks (:data:`TRACE_OPS`, :data:`SCALAR_OPS`,
:func:`ops_for`). A trace's derivatives are :mod:`bgcrane.numerics.autodiff`'s, the module and
C sources emitted from it :mod:`bgcrane.numerics.emit`'s, their numba compilation
:mod:`bgcrane.numerics.numba_jit`'s.
"""

from __future__ import annotations

import math
import re

import numpy as np

from bgcrane.errors import InputError

__all__ = [
    "MAXIMUM_SOURCE",
    "MINIMUM_SOURCE",
    "SCALAR_OPS",
    "TRACE_OPS",
    "Outputs",
    "Trace",
    "Var",
    "Vec",
    "folded",
    "literal",
    "live_lines",
    "ops_for",
]


def literal(x) -> str:
    """Python source of a constant: a float by ``repr`` (exact), parenthesized if negative.

    Raises:
        InputError: not a real number, or not finite.
    """
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise InputError("constant", "a float or int", type(x).__name__)
    x = float(x)
    if not math.isfinite(x):
        raise InputError("constant", "a finite number", x)
    text = repr(x)
    return f"({text})" if text.startswith("-") else text


class Trace:
    """The recorded lines of one traced function.

    Attributes:
        lines: the body, one assignment per operation.
    """

    def __init__(self):
        self.lines: list[str] = []
        self._seen: dict[str, Var] = {}
        self._negated: dict[str, Var] = {}  # name of −x -> x

    def var(self, name: str) -> Var:
        """An input of the traced function, named ``name`` in the source."""
        return Var(self, name)

    def emit(self, expr: str) -> Var:
        """Record ``tN = expr``; the new variable. An expression recorded before (the same
        operation on the same operands) returns its variable instead of a new line: every
        traced operation is pure, so this common-subexpression elimination changes no
        value, only the length of the code."""
        seen = self._seen.get(expr)
        if seen is not None:
            return seen
        name = f"t{len(self.lines)}"
        self.lines.append(f"{name} = {expr}")
        var = self._seen[expr] = Var(self, name)
        return var


def _operand(x) -> str:
    return x.name if isinstance(x, Var) else literal(x)


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


def live_lines(lines: list[str], outputs) -> list[str]:
    """The traced ``lines`` an output depends on, in order (dead ones dropped: a folded
    product can leave its factors unused)."""
    need = {o.name for o in outputs if isinstance(o, Var)}
    keep = []
    for line in reversed(lines):
        target, expr = line.split(" = ", 1)
        if target in need:
            keep.append(line)
            need.update(_IDENTIFIER.findall(expr))
    return keep[::-1]


def folded(fn, names, *, label: str = "folded"):
    """``fn`` traced once with inputs named ``names`` (its constants folded by the rules of
    :func:`_fold`, repeated subexpressions shared), returned as a plain Python function of
    those inputs that runs the traced straight-line code and returns its outputs as a tuple.

    It evaluates on floats or on numpy arrays alike: the way a numpy path runs the same
    folded operations a compiled kernel of ``fn`` runs, instead of ``fn`` itself on arrays
    (which would multiply by every structural zero and one). ``fn`` may only do what a traced
    function may (arithmetic and ``np.`` calls of :data:`TRACE_OPS`) and returns a sequence.
    """
    trace = Trace()
    outs = list(fn(*(trace.var(name) for name in names)))
    body = [f"def {label}({', '.join(names)}):"]
    body += [f"    {line}" for line in live_lines(trace.lines, outs)]
    body.append(f"    return ({''.join(_operand(o) + ', ' for o in outs)})")
    namespace: dict[str, object] = {"np": np}
    exec(MAXIMUM_SOURCE + MINIMUM_SOURCE, namespace)  # the hooks' helpers, on floats
    exec(
        compile("\n".join(body) + "\n", f"<bgcrane.numerics.codegen.folded {label}>", "exec"),
        namespace,
    )
    return namespace[label]


def _trace_of(*xs) -> Trace:
    for x in xs:
        if isinstance(x, Var):
            return x.trace
    raise InputError("operands", "at least one traced value", xs)


def _binary(op: str, a, b):
    if isinstance(a, Vec) or isinstance(b, Vec):
        return Vec.map2(lambda x, y: _binary(op, x, y), a, b)
    if not isinstance(a, Var) and not isinstance(b, Var):
        return _PY_BINARY[op](a, b)
    folded = _fold(op, a, b)
    if folded is not _NOT_FOLDED:
        return folded
    left, right = _operand(a), _operand(b)
    if op in "+*" and right < left:  # IEEE + and * commute: one spelling, so CSE finds it
        left, right = right, left
    return _trace_of(a, b).emit(f"{left} {op} {right}")


_NOT_FOLDED = object()


def _is_number(x, value: float) -> bool:
    return not isinstance(x, Var) and not isinstance(x, bool) and x == value


def _fold(op: str, a, b):
    """The value of ``a op b`` without a line when a constant makes it trivial: x · 0 = 0,
    x · 1 = x, x · (−1) = −x, x ± 0 = x, 0 − x = −x, x / 1 = x, x − x = 0 (a model's
    structural zeros and ones: joint axes, frame origins, diagonal inertias). Exact for
    finite x, up to the sign of a zero (x · 0 is −0 for negative x, folded to +0; no sum or
    product with it differs, except a result that is itself zero); not for x = inf or NaN,
    which a traced function must not produce from finite inputs anyway (the rollouts check
    their states)."""
    if op == "*":
        for x, c in ((a, b), (b, a)):
            if _is_number(c, 0.0):
                return 0.0
            if _is_number(c, 1.0):
                return x
            if _is_number(c, -1.0):
                return -x
    elif op == "+":
        if _is_number(a, 0.0):
            return b
        if _is_number(b, 0.0):
            return a
    elif op == "-":
        if _is_number(b, 0.0):
            return a
        if _is_number(a, 0.0):
            return -b
        if isinstance(a, Var) and a is b:
            return 0.0
    elif op == "/" and _is_number(b, 1.0):
        return a
    return _NOT_FOLDED


_PY_BINARY = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": lambda a, b: a / b,
    ">": lambda a, b: a > b,
    "<": lambda a, b: a < b,
    ">=": lambda a, b: a >= b,
    "<=": lambda a, b: a <= b,
}


class _Arithmetic:
    """+, -, *, / of traced values, each recorded by :func:`_binary` (both operand orders)."""

    __slots__ = ()

    def __add__(self, other):
        return _binary("+", self, other)

    def __radd__(self, other):
        return _binary("+", other, self)

    def __sub__(self, other):
        return _binary("-", self, other)

    def __rsub__(self, other):
        return _binary("-", other, self)

    def __mul__(self, other):
        return _binary("*", self, other)

    def __rmul__(self, other):
        return _binary("*", other, self)

    def __truediv__(self, other):
        return _binary("/", self, other)

    def __rtruediv__(self, other):
        return _binary("/", other, self)

    def __pow__(self, other):
        return _power(self, other)


def _power(a, c):
    """``a ** c`` for a constant exponent ``c`` (a Python number): one line ``a ** c``, which
    Python, numba and C (``pow``) evaluate by the same libm ``pow``; ``x ** 1`` is ``x``.

    Raises:
        InputError: the exponent is traced (a traced function raises only to constants).
    """
    if isinstance(a, Vec):
        return a.map(lambda x: _power(x, c))
    if isinstance(c, Var | Vec):
        raise InputError("exponent", "a constant (a traced value raised to a number)", c)
    if not isinstance(a, Var):
        return a**c
    if _is_number(c, 1.0):
        return a
    return a.trace.emit(f"{a.name} ** {literal(c)}")


class Var(_Arithmetic):
    """One traced scalar: a name in the emitted source.

    Arithmetic with another :class:`Var` or a Python number records one line.
    """

    __slots__ = ("name", "trace")

    def __init__(self, trace: Trace, name: str):
        self.trace, self.name = trace, name

    def __neg__(self):
        negated = self.trace._negated.get(self.name)
        if negated is not None:  # −(−x) = x, exactly
            return negated
        out = self.trace.emit(f"-{self.name}")
        self.trace._negated[out.name] = self
        return out

    def __gt__(self, other):
        return _binary(">", self, other)

    def __lt__(self, other):
        return _binary("<", self, other)

    def __ge__(self, other):
        return _binary(">=", self, other)

    def __le__(self, other):
        return _binary("<=", self, other)

    def __bool__(self):
        raise InputError(
            "traced function", "no branch on a traced value (use the where hook)", self.name
        )

    def __repr__(self):
        return f"Var({self.name})"


class Vec(_Arithmetic):
    """A stack of traced scalars (or numbers) standing for numpy's (k, batch) rows.

    Indexing by an int gives an element; by a slice or a list of ints, a :class:`Vec`.
    Arithmetic is element by element, a scalar or :class:`Var` broadcast.
    """

    __slots__ = ("items",)

    def __init__(self, items):
        self.items = list(items)

    @staticmethod
    def map2(fn, a, b) -> Vec:
        """``fn`` element by element over ``a`` and ``b`` (either may be a scalar)."""
        n = len(a.items) if isinstance(a, Vec) else len(b.items)
        xs = a.items if isinstance(a, Vec) else [a] * n
        ys = b.items if isinstance(b, Vec) else [b] * n
        if len(xs) != len(ys):
            raise InputError("Vec operands", f"{len(xs)} elements each", len(ys))
        return Vec(fn(x, y) for x, y in zip(xs, ys, strict=True))

    def map(self, fn) -> Vec:
        """``fn`` applied to each element."""
        return Vec(fn(x) for x in self.items)

    def __len__(self):
        return len(self.items)

    def __iter__(self):
        return iter(self.items)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return Vec(self.items[index])
        if isinstance(index, list | tuple):
            return Vec(self.items[i] for i in index)
        return self.items[index]

    def __neg__(self):
        return self.map(lambda x: -x)


class Slot:
    """One output of a traced function: what a numpy hook would write with ``out=``."""

    __slots__ = ("value",)

    def __init__(self):
        self.value = None


class Outputs:
    """The ``out`` argument of a traced function: ``out[i]`` is a :class:`Slot`."""

    def __init__(self, n: int):
        self.slots = [Slot() for _ in range(n)]

    def __getitem__(self, i: int) -> Slot:
        return self.slots[i]

    def values(self) -> list:
        """The values written, in order.

        Raises:
            InputError: an output was never written.
        """
        missing = [i for i, s in enumerate(self.slots) if s.value is None]
        if missing:
            raise InputError("traced function", "every output written", f"unset {missing}")
        return [s.value for s in self.slots]


def _unary_hook(fname: str):
    def hook(x):
        if isinstance(x, Vec):
            return x.map(hook)
        if not isinstance(x, Var):
            raise InputError(fname, "a traced value", x)
        return x.trace.emit(f"{fname}({x.name})")

    return hook


def _store(fn):
    def hook(a, b, out=None):
        value = fn(a, b)
        if out is not None:
            out.value = value
        return value

    return hook


def _maximum(a, b):
    if isinstance(a, Vec) or isinstance(b, Vec):
        return Vec.map2(_maximum, a, b)
    return _trace_of(a, b).emit(f"_maximum({_operand(a)}, {_operand(b)})")


def _minimum(a, b):
    if isinstance(a, Vec) or isinstance(b, Vec):
        return Vec.map2(_minimum, a, b)
    return _trace_of(a, b).emit(f"_minimum({_operand(a)}, {_operand(b)})")


def _where(cond, a, b):
    if isinstance(cond, Vec):
        return Vec(_where(c, x, y) for c, x, y in zip(cond, a, b, strict=True))
    return _trace_of(cond, a, b).emit(f"{_operand(a)} if {_operand(cond)} else {_operand(b)}")


class _Ops:
    """The math hooks of a traced function, with numpy's names and ``out=`` signatures."""

    tan = staticmethod(_unary_hook("np.tan"))
    sqrt = staticmethod(_unary_hook("np.sqrt"))
    cos = staticmethod(_unary_hook("np.cos"))
    sin = staticmethod(_unary_hook("np.sin"))
    log = staticmethod(_unary_hook("np.log"))
    exp = staticmethod(_unary_hook("np.exp"))
    expm1 = staticmethod(_unary_hook("np.expm1"))
    log1p = staticmethod(_unary_hook("np.log1p"))
    maximum = staticmethod(_maximum)  # numpy's: NaN if either is NaN (see MAXIMUM_SOURCE)
    minimum = staticmethod(_minimum)  # likewise (MINIMUM_SOURCE)
    where = staticmethod(_where)
    add = staticmethod(_store(lambda a, b: a + b))
    subtract = staticmethod(_store(lambda a, b: a - b))
    multiply = staticmethod(_store(lambda a, b: a * b))
    divide = staticmethod(_store(lambda a, b: a / b))


#: The hooks for tracing (numpy's are the ``numpy`` module itself).
TRACE_OPS = _Ops()


def _scalar_maximum(a, b):
    return a if (a >= b or a != a) else b


def _scalar_minimum(a, b):
    return a if (a <= b or a != a) else b


class _ScalarOps:
    """The same hooks on Python floats (``math``'s functions, numpy's NaN rules for
    ``maximum``/``minimum``): a traced function evaluated on floats, one state at a time, as
    a reference path evaluates it."""

    tan = staticmethod(math.tan)
    sqrt = staticmethod(math.sqrt)
    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    log = staticmethod(math.log)
    exp = staticmethod(math.exp)
    expm1 = staticmethod(math.expm1)
    log1p = staticmethod(math.log1p)
    maximum = staticmethod(_scalar_maximum)
    minimum = staticmethod(_scalar_minimum)
    where = staticmethod(lambda cond, a, b: a if cond else b)
    add = staticmethod(_store(lambda a, b: a + b))
    subtract = staticmethod(_store(lambda a, b: a - b))
    multiply = staticmethod(_store(lambda a, b: a * b))
    divide = staticmethod(_store(lambda a, b: a / b))


#: The hooks on floats (:class:`_ScalarOps`).
SCALAR_OPS = _ScalarOps()


def ops_for(*xs):
    """The math hooks for these arguments: :data:`TRACE_OPS` if any is traced (a :class:`Var`
    or :class:`Vec`), ``numpy`` if any is an array, else :data:`SCALAR_OPS`; a function
    written once with hooks picks them from its arguments."""
    for x in xs:  # plain numbers first, by exact type: the reference path's millions of calls
        if type(x) not in _PLAIN_SCALARS:
            break
    else:
        return SCALAR_OPS
    if any(isinstance(x, Var | Vec) for x in xs):
        return TRACE_OPS
    if any(isinstance(x, np.ndarray) for x in xs):
        return np
    return SCALAR_OPS


#: Argument types that are plain numbers (``ops_for``'s first test, by exact type).
_PLAIN_SCALARS = frozenset({float, int, bool, np.float64})


#: Source of the ``_maximum`` helper the traced lines call: numpy's ``maximum`` for floats
#: (the first argument when it is NaN or not smaller, else the second, so NaN propagates).
MAXIMUM_SOURCE = "def _maximum(a, b):\n    return a if (a >= b or a != a) else b\n"
#: Source of ``_minimum``: numpy's ``minimum`` for floats.
MINIMUM_SOURCE = "def _minimum(a, b):\n    return a if (a <= b or a != a) else b\n"
