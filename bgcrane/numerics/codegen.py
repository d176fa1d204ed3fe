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
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import re
import sys
import tempfile
import threading
import time

import numpy as np

from bgcrane.errors import InputError
from bgcrane.paths import kernel_cache_dir

__all__ = [
    "MAXIMUM_SOURCE",
    "MINIMUM_SOURCE",
    "SCALAR_OPS",
    "SIGNATURES",
    "TRACE_OPS",
    "CompiledModule",
    "Outputs",
    "Trace",
    "Var",
    "Vec",
    "c_function_source",
    "compile_module",
    "differentiate",
    "folded",
    "import_numba",
    "literal",
    "live_lines",
    "ops_for",
    "resolve_backend",
    "rk4_module_source",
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


# ---------------------------------------------------------------------------- the module


def _join(names) -> str:
    return ", ".join(names)


def rk4_module_source(lines: list[str], outputs: list, *, n: int, nu: int, control: bool) -> str:
    """Python source of a module with the traced right-hand side and RK4 loops over a batch.

    The module defines ``_maximum`` (:data:`MAXIMUM_SOURCE`), ``rhs(q0.., v0.., [u0..])``
    returning the ``n`` accelerations (the traced ``lines`` and ``outputs``), and two loops
    over the states of a batch, one state at a time:

    * ``accel(q, v, u, out)``: q, v, out (batch, n), u (batch, nu) [unused without control];
    * ``rollout(y0, u, per_step, half, dt, sixth, steps, record, q_hist, v_hist, y_end)``:
      fixed-step RK4 from y0 (batch, 2n) = (q, v), controls u (batch, S, nu) (row ``step``
      if ``per_step`` else row 0) held over each step, the stage states and the update in
      the order of :func:`bgcrane.numerics.integrators.rk4_step` and of the numpy rollout:
      y + h/2 f1, y + h/2 f2, y + h f3, then y + (((f1 + f2 2) + f3 2) + f4) (h/6), with
      ``half`` = 0.5 h and ``sixth`` = h / 6. States after each step go to
      q_hist, v_hist (batch, steps + 1, n) at index step + 1 if ``record`` (index 0 is the
      initial state, always written); the last state to y_end (batch, 2n).

    Args:
        lines: the traced body (:attr:`Trace.lines`) over inputs ``q0..``, ``v0..``, ``u0..``.
        outputs: the n values of q̈ (:class:`Var` or numbers).
        n: coordinates. nu: controls. control: whether ``rhs`` takes the controls.
    """
    qs = [f"q{i}" for i in range(n)]
    vs = [f"v{i}" for i in range(n)]
    us = [f"u{i}" for i in range(nu)] if control else []
    rhs = [MAXIMUM_SOURCE, f"def rhs({_join(qs + vs + us)}):"]
    rhs += [f"    {line}" for line in lines]
    rhs.append(f"    return ({_join(_operand(x) for x in outputs)},)")
    acc = [f"a{i}" for i in range(n)]
    accel = [
        "def accel(q, v, u, out):",
        "    for b in range(q.shape[0]):",
        f"        {_join(acc)}, = rhs("
        + _join(
            [f"q[b, {i}]" for i in range(n)]
            + [f"v[b, {i}]" for i in range(n)]
            + [f"u[b, {i}]" for i in range(len(us))]
        )
        + ")",
        *(f"        out[b, {i}] = a{i}" for i in range(n)),
    ]
    m = 2 * n

    def stage(dst: str, f: str, h: str) -> list[str]:
        # dst_j = y_j + f_j * h, f_j the stage derivative (v of the stage state, then q̈).
        return [f"            {dst}{j} = y{j} + {f}{j} * {h}" for j in range(m)]

    def call(k: str, src: str) -> list[str]:
        # k_j = v_j of the stage state (j < n), k_j = q̈ (j ≥ n).
        args = [f"{src}{j}" for j in range(m)] + us
        out = [f"            {k}{j} = {src}{n + j}" for j in range(n)]
        out.append(f"            {_join(f'{k}{n + j}' for j in range(n))}, = rhs({_join(args)})")
        return out

    roll = [
        "def rollout(y_init, u, per_step, half, dt, sixth, steps, record, q_hist, v_hist, y_end):",
        "    for b in range(y_init.shape[0]):",
        *(f"        y{j} = y_init[b, {j}]" for j in range(m)),
        *(f"        q_hist[b, 0, {j}] = y{j}" for j in range(n)),
        *(f"        v_hist[b, 0, {j}] = y{n + j}" for j in range(n)),
        "        for step in range(steps):",
    ]
    if control:
        roll.append("            s = step if per_step else 0")
        roll += [f"            u{i} = u[b, s, {i}]" for i in range(nu)]
    roll += call("f", "y")
    roll += stage("ya", "f", "half")
    roll += call("g", "ya")
    roll += stage("yb", "g", "half")
    roll += call("p", "yb")
    roll += stage("yc", "p", "dt")
    roll += call("r", "yc")
    roll += [
        f"            y{j} = y{j} + ((((f{j} + g{j} * 2.0) + p{j} * 2.0) + r{j}) * sixth)"
        for j in range(m)
    ]
    roll.append("            if record:")
    roll += [f"                q_hist[b, step + 1, {j}] = y{j}" for j in range(n)]
    roll += [f"                v_hist[b, step + 1, {j}] = y{n + j}" for j in range(n)]
    roll += [f"        y_end[b, {j}] = y{j}" for j in range(m)]
    header = [
        f'"""RK4 kernel generated by bgcrane.numerics.codegen (n = {n}, nu = {nu}, '
        f'control = {control})."""',
        "",
        "import numpy as np",
        "",
    ]
    return "\n".join([*header, *rhs, "", *accel, "", *roll, ""])


def resolve_backend(backend: str, choices, fallback: str) -> str:
    """The backend to use: ``backend`` if it is one of ``choices``; ``"auto"`` becomes
    ``"numba"`` when numba imports, else ``fallback``.

    Raises:
        InputError: an unknown backend, or ``"numba"`` without numba installed.
    """
    if backend not in choices:
        raise InputError("backend", f"one of {tuple(choices)}", repr(backend))
    if backend == "auto":
        try:
            import_numba()
        except InputError:
            return fallback
        return "numba"
    if backend == "numba":
        import_numba()
    return backend


def import_numba():
    """The numba module.

    Raises:
        InputError: numba is not installed (or does not import).
    """
    try:
        import numba
    except ImportError as exc:
        raise InputError(
            "backend",
            "'numba' with numba installed: pip install numba, or the jit extra "
            "(pip install -e '.[jit]')",
            f"numba not importable ({exc})",
        ) from None
    return numba


#: numba signatures of the generated loops (C-contiguous float64 arrays).
SIGNATURES = {
    "accel": "void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])",
    "rollout": (
        "void(f8[:, ::1], f8[:, :, ::1], b1, f8, f8, f8, i8, b1, f8[:, :, ::1], f8[:, :, ::1],"
        " f8[:, ::1])"
    ),
}


def _cached_namespace(source: str, digest: str) -> dict[str, object] | None:
    """The generated module imported from its file in the cache (written if missing), or None
    if the cache is off or cannot be written (the caller then compiles in memory)."""
    folder = kernel_cache_dir()
    if folder is None:
        return None
    text = "import numpy as np\n\n" + source
    path = folder / f"kernel_{hashlib.sha256(text.encode()).hexdigest()[:32]}.py"
    try:
        if not (path.is_file() and path.read_text(encoding="utf-8") == text):
            folder.mkdir(parents=True, exist_ok=True)
            # Written whole or not at all: a process that reads it never sees half a file.
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".kernel-", suffix=".tmp")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        name = f"bgcrane_kernel_{digest}"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)  # type: ignore[union-attr]
    except OSError:
        return None
    sys.modules.setdefault(name, module)  # numba's cache finds functions by their module
    return module.__dict__


class CompiledModule:
    """A :func:`rk4_module_source` module whose loops numba compiles on first use.

    Each loop is compiled eagerly for its signature in :data:`SIGNATURES` the first time
    :meth:`function` asks for it, with IEEE semantics (``fastmath`` off; numpy's error model,
    so x / 0 gives inf or NaN as numpy does) and ``nogil``, so that threads run it on separate
    parts of a batch in parallel.

    Attributes:
        source: the module's source.
        seconds: total compile time so far [s] (with a warm on-disk cache: the time to load
            the cached machine code).
        cached: numba's on-disk cache is used (:func:`bgcrane.paths.kernel_cache_dir`).
    """

    def __init__(self, source: str, *, signatures=None, helpers=("_maximum", "rhs")):
        numba = import_numba()
        self.source = source
        self._signatures = SIGNATURES if signatures is None else dict(signatures)
        self.seconds = 0.0
        self._numba = numba
        self._lock = threading.Lock()
        self._funcs: dict[str, object] = {}
        digest = hashlib.sha256(source.encode()).hexdigest()[:16]
        namespace = _cached_namespace(source, digest)
        self.cached = namespace is not None
        if namespace is None:
            namespace = {"np": np}
            exec(compile(source, f"<bgcrane kernel {digest}>", "exec"), namespace)
        self._opts = {
            "nogil": True,
            "error_model": "numpy",
            "fastmath": False,
            "cache": self.cached,
        }
        # Called, not inlined by numba (LLVM still inlines them): inlining in numba's IR
        # doubled the compile time and ran slower.
        for name in helpers:
            if name in namespace:
                namespace[name] = numba.njit(**self._opts)(namespace[name])
        self._namespace = namespace

    def function(self, name: str) -> tuple[object, float]:
        """The compiled loop ``name`` (a key of :data:`SIGNATURES`), and the seconds this call
        spent compiling it (0 if it was compiled before)."""
        with self._lock:
            fn = self._funcs.get(name)
            if fn is not None:
                return fn, 0.0
            start = time.perf_counter()
            fn = self._numba.njit(self._signatures[name], **self._opts)(self._namespace[name])
            seconds = time.perf_counter() - start
            self.seconds += seconds
            self._funcs[name] = fn
            return fn, seconds


#: Compiled modules by source, so that one process compiles each kernel once.
_MODULES: dict[str, CompiledModule] = {}
_MODULES_LOCK = threading.Lock()


def compile_module(source: str, *, signatures=None, helpers=("_maximum", "rhs")) -> CompiledModule:
    """The :class:`CompiledModule` of ``source``, one per source in this process.

    Args:
        source: the module's source.
        signatures: numba signatures of its loops by name (default :data:`SIGNATURES`, those
            of :func:`rk4_module_source`).
        helpers: the module's functions the loops call, compiled lazily (those missing from
            the source are skipped).

    Raises:
        InputError: numba is not installed.
    """
    with _MODULES_LOCK:
        module = _MODULES.get(source)
        if module is None:
            module = _MODULES[source] = CompiledModule(
                source, signatures=signatures, helpers=helpers
            )
        return module


# ---------------------------------------------------------------------------- C


#: C helpers the emitted functions call: numpy's ``maximum``/``minimum`` on doubles (the
#: first argument when it is NaN or wins, so NaN propagates as in numpy).
C_HELPERS = """static double bg_maximum(double a, double b) { return (a >= b || a != a) ? a : b; }
static double bg_minimum(double a, double b) { return (a <= b || a != a) ? a : b; }
"""


def _c_expr(expr: str) -> str:
    """One traced line's right-hand side in C: the hooks renamed, the ternary rewritten."""
    if " if " in expr and " else " in expr:
        a, rest = expr.split(" if ", 1)
        cond, b = rest.split(" else ", 1)
        return f"(({cond}) ? ({a}) : ({b}))"
    for py, c in (("np.tan(", "tan("), ("np.sqrt(", "sqrt("), ("np.cos(", "cos("),
                  ("np.sin(", "sin("), ("np.log(", "log("), ("np.exp(", "exp("),
                  ("np.expm1(", "expm1("), ("np.log1p(", "log1p("), ("_maximum(", "bg_maximum("),
                  ("_minimum(", "bg_minimum(")):  # fmt: skip
        expr = expr.replace(py, c)
    power = re.fullmatch(r"(\w+) \*\* (\(?-?[0-9.e+-]+\)?)", expr)
    if power:
        return f"pow({power.group(1)}, {power.group(2)})"
    return expr


def c_function_source(name: str, inputs: list[str], lines: list[str], outputs: list) -> str:
    """A C function ``void name(const double *in, double *out)`` computing a traced body:
    ``in[i]`` is the input variable ``inputs[i]``, ``out[j]`` the j-th output. Every
    temporary is a ``const double`` (comparisons give 0 or 1), operations in the traced
    order, so a C compiler that keeps IEEE semantics (no fast-math, no contraction into
    fused multiply-adds: ``-ffp-contract=off``) computes what numpy computes, up to the math
    library's last bit in ``tan``, ``cos``, ``sin``.

    Args:
        name: the C function's name.
        inputs: the traced inputs' names, in the order of ``in``.
        lines: :attr:`Trace.lines`. outputs: the values (:class:`Var` or numbers).
    """
    body = [f"static void {name}(const double *in, double *out)", "{"]
    body += [f"    const double {x} = in[{i}];" for i, x in enumerate(inputs)]
    for line in lines:
        target, expr = line.split(" = ", 1)
        body.append(f"    const double {target} = {_c_expr(expr)};")
    body += [f"    out[{j}] = {_operand(o)};" for j, o in enumerate(outputs)]
    body.append("}")
    return "\n".join(body) + "\n"


# ---------------------------------------------------------------------------- derivatives

_UNARY_CALL = re.compile(r"^np\.(tan|sqrt|cos|sin|log|exp|expm1|log1p)\((\w+)\)$")
_BINARY_CALL = re.compile(r"^_(maximum|minimum)\(([^,]+), ([^)]+(?:\))?)\)$")
_TERNARY = re.compile(r"^(\S+) if (\S+) else (\S+)$")
_POWER = re.compile(r"^(\w+) \*\* (\S+)$")
_NEGATION = re.compile(r"^-(\w+)$")
_BINARY = re.compile(r"^(\S+) (\+|-|\*|/|>=|<=|>|<) (\S+)$")


def _value(token: str, vals: dict):
    """The traced value of an operand in a recorded line: a name, or a literal float."""
    if token in vals:
        return vals[token]
    return float(token.strip("()"))


def differentiate(lines: list[str], inputs: list[str], outputs: list, *, wrt=None):
    """Forward-mode automatic differentiation of a traced function, as a traced function.

    ``lines`` and ``outputs`` are a trace over the variables ``inputs`` (:attr:`Trace.lines`
    and the values it returned). Each line is replayed on a new :class:`Trace`, with, beside
    its value, its partial derivatives with respect to the inputs ``wrt`` (default all) it
    depends on, by the rules of each operation (sum, product and quotient rules; the chain
    rule through the math hooks; ``maximum``, ``minimum`` and ``where`` pass on the partials
    of the operand they select, so a kink's derivative is the one-sided derivative of the
    branch taken; comparisons have none). The partials are themselves traced operations on
    the same values, so they are exact to round-off (no finite differences), sparse (only
    the inputs a value depends on) and share their subexpressions with the values.

    Args:
        lines: the recorded body. inputs: the traced inputs' names.
        outputs: the function's values (:class:`Var` or numbers).
        wrt: names of the inputs to differentiate by (default ``inputs``).

    Returns:
        (trace, values, jacobian): the new :class:`Trace`, the outputs' values in it, and
        ``jacobian[i][j]`` = ∂ output i / ∂ ``wrt[j]`` (:class:`Var` or a number).

    Raises:
        InputError: a line this function does not know how to differentiate.
    """
    wrt = list(inputs if wrt is None else wrt)
    tr = Trace()
    vals: dict[str, object] = {name: tr.var(name) for name in inputs}
    ders: dict[str, dict[str, object]] = {name: {} for name in inputs}
    for name in wrt:
        ders[name] = {name: 1.0}
    ops = TRACE_OPS

    def d(token):
        return ders.get(token, {})

    def combine(pa, pb, fa, fb):
        """Σ fa(∂a) + fb(∂b) over the union of the partials' keys."""
        out = {}
        for key in list(pa) + [k for k in pb if k not in pa]:
            terms = []
            if key in pa:
                terms.append(fa(pa[key]))
            if key in pb:
                terms.append(fb(pb[key]))
            out[key] = terms[0] if len(terms) == 1 else terms[0] + terms[1]
        return out

    def select(cond, pa, pb):
        out = {}
        for key in list(pa) + [k for k in pb if k not in pa]:
            out[key] = ops.where(cond, pa.get(key, 0.0), pb.get(key, 0.0))
        return out

    for line in lines:
        target, expr = line.split(" = ", 1)
        m = _UNARY_CALL.match(expr)
        if m:
            fname, arg = m.groups()
            a, pa = _value(arg, vals), d(arg)
            r = getattr(ops, fname)(a)
            if fname == "tan":
                slope = 1.0 + r * r
            elif fname == "sqrt":
                slope = 0.5 / r
            elif fname == "cos":
                slope = -ops.sin(a)
            elif fname == "sin":
                slope = ops.cos(a)
            elif fname == "log":
                slope = 1.0 / a
            elif fname == "exp":
                slope = r
            elif fname == "expm1":
                slope = r + 1.0
            else:  # log1p
                slope = 1.0 / (1.0 + a)
            vals[target], ders[target] = r, {k: slope * x for k, x in pa.items()}
            continue
        m = _BINARY_CALL.match(expr)
        if m:
            fname, x, y = m.groups()
            a, b = _value(x, vals), _value(y, vals)
            r = getattr(ops, fname)(a, b)
            # numpy's rule: the first operand when it is NaN or wins (ties: the first).
            cond = (a >= b) if fname == "maximum" else (a <= b)
            vals[target], ders[target] = r, select(cond, d(x), d(y))
            continue
        m = _TERNARY.match(expr)
        if m:
            x, c, y = m.groups()
            cond = _value(c, vals)
            vals[target] = ops.where(cond, _value(x, vals), _value(y, vals))
            ders[target] = select(cond, d(x), d(y))
            continue
        m = _POWER.match(expr)
        if m:
            x, c = m.groups()
            a, e = _value(x, vals), float(c.strip("()"))
            r = a**e
            slope = e * a ** (e - 1.0)
            vals[target], ders[target] = r, {k: slope * p for k, p in d(x).items()}
            continue
        m = _NEGATION.match(expr)
        if m:
            x = m.group(1)
            vals[target] = -_value(x, vals)
            ders[target] = {k: -p for k, p in d(x).items()}
            continue
        m = _BINARY.match(expr)
        if m:
            x, op, y = m.groups()
            a, b = _value(x, vals), _value(y, vals)
            pa, pb = d(x), d(y)
            if op in (">", "<", ">=", "<="):
                vals[target], ders[target] = _binary(op, a, b), {}
            elif op == "+":
                vals[target] = a + b
                ders[target] = combine(pa, pb, lambda p: p, lambda p: p)
            elif op == "-":
                vals[target] = a - b
                ders[target] = combine(pa, pb, lambda p: p, lambda p: -p)
            elif op == "*":
                vals[target] = a * b
                ders[target] = combine(pa, pb, lambda p, b=b: b * p, lambda p, a=a: a * p)
            else:  # a / b: (∂a − r ∂b) / b
                r = a / b
                vals[target] = r
                ders[target] = combine(
                    pa, pb, lambda p, b=b: p / b, lambda p, b=b, r=r: -(r * p) / b
                )
            continue
        raise InputError("traced line", "an operation differentiate knows", line)

    def out_value(o):
        return vals[o.name] if isinstance(o, Var) else o

    values = [out_value(o) for o in outputs]
    jac = []
    for o in outputs:
        partials = ders.get(o.name, {}) if isinstance(o, Var) else {}
        jac.append([partials.get(name, 0.0) for name in wrt])
    return tr, values, jac
