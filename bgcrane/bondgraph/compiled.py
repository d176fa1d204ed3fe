"""A bond graph's state equations traced once into a compiled kernel: the kernel's source
(:func:`kernel_source`) and :class:`CompiledEquations`, its ``rhs`` and RK4 ``simulate``."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from bgcrane.bondgraph.arithmetic import NotTraceable
from bgcrane.bondgraph.rollout import rk4_rollout
from bgcrane.bondgraph.traced import TracedEnv
from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics.codegen import (
    MAXIMUM_SOURCE,
    MINIMUM_SOURCE,
    Trace,
    _operand,
    live_lines,
)
from bgcrane.numerics.codegen import Var as _Tracer
from bgcrane.numerics.integrators import step_count
from bgcrane.numerics.numba_jit import compile_module, resolve_backend

if TYPE_CHECKING:
    from bgcrane.bondgraph.equations import StateEquations

__all__ = ["KERNEL_SIGNATURES", "CompiledEquations", "kernel_source"]

# :class:`CompiledEquations` evaluates a :class:`~bgcrane.bondgraph.StateEquations` once on
# tracers (:class:`bgcrane.numerics.codegen.Var` in numpy object arrays, a :class:`TracedEnv`)
# instead of numbers: the same element equations in the same order (:meth:`StateEquations._run`),
# the same laws of the graph's elements, so the assembly of the graph becomes straight-line scalar
# code ``rhs(x0.., u0.., t) -> ẋ`` with the graph's constants folded in. Storage in derivative
# causality (the seed's Fig. 10) is eliminated by the same linear equations as on the
# reference path, their derivatives by dual numbers
# (:meth:`StateEquations._trace_eliminated`); a model's terms (an IC-field's M and ∂M/∂θ,
# gravity, Jacobians) come from :class:`TracedDynamics`.
#
# The generated module has ``rhs``, a loop over a batch of states ``rhs_batch`` and the
# classical RK4 rollout ``rollout`` with the operations of :meth:`StateEquations.simulate` in
# its order; numba compiles it (IEEE semantics, no fast-math; cached on disk,
# :func:`bgcrane.paths.kernel_cache_dir`), or, without numba, Python runs the same
# module. The compiled values differ from :meth:`StateEquations.rhs` by round-off only (another
# summation order, another linear solver: tests/test_bondgraph_compiled.py).
#
# Not traced (:class:`~bgcrane.bondgraph.arithmetic.NotTraceable`, naming the element): an
# algebraic loop (solved by a root finder per evaluation on the reference path; no shipped
# graph has one), a law that casts to float or branches on a value, a junction structure that
# is not affine in the eliminated outputs, the moving-base IC-field (its spatial algebra is
# numpy's). The checks that branch on values (an element's volume or content <= 0, any bond
# not finite) become one check that ẋ, or the rollout's states, are finite.

#: numba signatures of the generated loops (C-contiguous float64 arrays).
KERNEL_SIGNATURES = {
    "rhs_batch": "void(f8[:, ::1], f8[:, ::1], f8[::1], f8[:, ::1])",
    "rollout": "void(f8[:, ::1], f8[:, ::1], f8, f8, f8, i8, f8[:, :, ::1])",
}


def _join(names) -> str:
    return ", ".join(names)


def kernel_source(lines: list[str], outputs: list, *, n: int, nu: int, label: str = "") -> str:
    """Python source of the compiled module of a traced right-hand side ẋ = f(x, u, t).

    The module defines ``_maximum``/``_minimum`` (numpy's rules), ``rhs(x0.., u0.., t)``
    returning the n rates (the traced ``lines`` and ``outputs``), and two loops:

    * ``rhs_batch(x, u, t, out)``: x, out (batch, n), u (batch, nu), t (batch,);
    * ``rollout(x_init, u_tab, h, half, sixth, steps, out)``: classical RK4 from x_init
      (batch, n) with the inputs u_tab (batch, nu) held, h the step [s], ``half`` = 0.5 h and
      ``sixth`` = h/6;
      the operations of :meth:`StateEquations.simulate` in its order (stage times k h,
      k h + half, k h + h; stages y + half f₁, y + half f₂, y + h f₃; the update
      y + sixth (((f₁ + 2 f₂) + 2 f₃) + f₄)); the states to out (batch, steps + 1, n).

    Args:
        lines: the traced body over ``x0..``, ``u0..``, ``t``. outputs: the n rates
            (:class:`bgcrane.numerics.codegen.Var` or numbers). n: states (>= 1). nu: inputs.
            label: a comment line.
    """
    xs = [f"x{i}" for i in range(n)]
    us = [f"u{i}" for i in range(nu)]
    body = [f"def rhs({_join([*xs, *us, 't'])}):"]
    body += [f"    {line}" for line in lines]
    body.append(f"    return ({''.join(_operand(o) + ', ' for o in outputs)})")
    res = [f"r{i}" for i in range(n)]
    call = _join([f"x[b, {i}]" for i in range(n)] + [f"u[b, {i}]" for i in range(nu)] + ["t[b]"])
    batch = [
        "def rhs_batch(x, u, t, out):",
        "    for b in range(x.shape[0]):",
        f"        {''.join(r + ', ' for r in res)}= rhs({call})",
        *(f"        out[b, {i}] = r{i}" for i in range(n)),
    ]

    def stage(k: str, y: str, when: str) -> str:
        args = _join([f"{y}{i}" for i in range(n)] + us + [when])
        return f"            {''.join(f'{k}{i}, ' for i in range(n))}= rhs({args})"

    roll = [
        "def rollout(x_init, u_tab, h, half, sixth, steps, out):",
        "    for b in range(x_init.shape[0]):",
        *(f"        y{i} = x_init[b, {i}]" for i in range(n)),
        *(f"        out[b, 0, {i}] = y{i}" for i in range(n)),
        *(f"        u{i} = u_tab[b, {i}]" for i in range(nu)),
        "        for step in range(steps):",
        "            t = step * h",
        stage("f", "y", "t"),
        *(f"            ya{i} = y{i} + half * f{i}" for i in range(n)),
        stage("g", "ya", "t + half"),
        *(f"            yb{i} = y{i} + half * g{i}" for i in range(n)),
        stage("p", "yb", "t + half"),
        *(f"            yc{i} = y{i} + h * p{i}" for i in range(n)),
        stage("r", "yc", "t + h"),
        *(
            f"            y{i} = y{i} + sixth * (((f{i} + 2.0 * g{i}) + 2.0 * p{i}) + r{i})"
            for i in range(n)
        ),
        *(f"            out[b, step + 1, {i}] = y{i}" for i in range(n)),
    ]
    header = [
        f'"""Bond-graph kernel generated by bgcrane.bondgraph.equations (n = {n}, nu = {nu}).',
        *([label] if label else []),
        '"""',
        "",
        "import numpy as np",
        "",
    ]
    return "\n".join([*header, MAXIMUM_SOURCE, MINIMUM_SOURCE, *body, "", *batch, "", *roll, ""])


class _Kernel:
    """The compiled loops of one input signature."""

    def __init__(self, source: str, backend: str, lines: int):
        self.source = source
        self.backend = backend
        self.lines = lines
        self.seconds = 0.0
        if backend == "numba":
            self._module = compile_module(
                source, signatures=KERNEL_SIGNATURES, helpers=("_maximum", "_minimum", "rhs")
            )
            self._namespace = None
        else:
            self._module = None
            self._namespace = {"np": np}
            exec(compile(source, "<bgcrane.bondgraph kernel>", "exec"), self._namespace)

    def function(self, name: str) -> Callable:
        if self._module is None:
            return self._namespace[name]
        fn, seconds = self._module.function(name)
        self.seconds += seconds
        return fn


class CompiledEquations:
    """The state equations of a causal bond graph as a compiled kernel.

    Made by :meth:`StateEquations.compiled`; traced and compiled on first use, once per set
    of input names and sizes (the inputs are the kernel's arguments ``u0..`` in sorted
    name order). :meth:`rhs` and :meth:`simulate` take what those of
    :class:`~bgcrane.bondgraph.StateEquations` take (and a batch of states).

    Args:
        equations: the reference equations.
        backend: ``"numba"``, ``"python"`` (the generated module without a compiler) or
            ``"auto"`` (numba when it imports).

    Attributes:
        equations: the reference :class:`~bgcrane.bondgraph.StateEquations`.
        backend: the backend that runs.

    Raises:
        InputError: an unknown backend, or ``"numba"`` without numba.
    """

    def __init__(self, equations: StateEquations, *, backend: str = "auto"):
        if equations.n_states < 1:
            raise InputError("equations", "a graph with a state to integrate", 0)
        self.equations = equations
        self.backend = resolve_backend(backend, ("auto", "numba", "python"), "python")
        self._kernels: dict[tuple, _Kernel] = {}
        self.trace_seconds = 0.0

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.equations.n_states

    # -- tracing -----------------------------------------------------------------------------
    def trace(self, inputs: Mapping[str, int] | None = None) -> tuple[list[str], list, list]:
        """The traced right-hand side: (live lines, the n rates (_Tracer or float), the input
        names in the order of ``u0..`` with their sizes).

        Args:
            inputs: input name -> size (default none).

        Raises:
            NotTraceable: the graph's equations do not trace (naming why).
        """
        eq = self.equations
        sig = self._signature_of_sizes(inputs or {})
        trace = Trace()
        x = np.array([trace.var(f"x{i}") for i in range(eq.n_states)], dtype=object)
        values, k = {}, 0
        for name, size in sig:
            values[name] = np.array([trace.var(f"u{k + i}") for i in range(size)], dtype=object)
            k += size
        t = trace.var("t")
        env = TracedEnv(eq.unpack_any(x), values, t, eq.graph.elements)
        if eq.eliminated:
            xd = eq._trace_eliminated(x, env)[1]
        else:
            xd = eq._xdot(eq._run(env, {}, eq._comps))
        outs = []
        for i, o in enumerate(np.asarray(xd, dtype=object).reshape(-1)):
            if isinstance(o, _Tracer):
                outs.append(o)
            elif isinstance(o, int | float | np.floating) and not isinstance(o, bool):
                outs.append(float(o))
            else:
                raise NotTraceable(eq.graph.name, f"rate {i} is {o!r}, not a traced value")
        return live_lines(trace.lines, outs), outs, list(sig)

    @staticmethod
    def _signature_of_sizes(inputs: Mapping[str, int]) -> tuple:
        return tuple(sorted((str(k), int(v)) for k, v in inputs.items()))

    def source(self, inputs: Mapping[str, int] | None = None) -> str:
        """The generated module's source for these inputs (name -> size)."""
        lines, outs, sig = self.trace(inputs)
        nu = sum(s for _, s in sig)
        label = f"graph {self.equations.graph.name!r}, inputs {list(sig)}"
        return kernel_source(lines, outs, n=self.n_states, nu=nu, label=label)

    def _kernel(self, sig: tuple) -> _Kernel:
        kernel = self._kernels.get(sig)
        if kernel is None:
            start = time.perf_counter()
            lines, outs, _ = self.trace(dict(sig))
            nu = sum(s for _, s in sig)
            label = f"graph {self.equations.graph.name!r}, inputs {list(sig)}"
            source = kernel_source(lines, outs, n=self.n_states, nu=nu, label=label)
            self.trace_seconds += time.perf_counter() - start
            kernel = self._kernels[sig] = _Kernel(source, self.backend, len(lines))
        return kernel

    def compile(self, inputs: Mapping[str, int] | None = None) -> float:
        """Trace and compile the loops for these inputs (name -> size) now; the seconds
        spent (0 when done before)."""
        start = time.perf_counter()
        kernel = self._kernel(self._signature_of_sizes(inputs or {}))
        kernel.function("rhs_batch")
        kernel.function("rollout")
        return time.perf_counter() - start

    def report(self) -> dict:
        """:meth:`StateEquations.report` with ``compiled``: the backend, the traced lines of
        each input signature and the seconds spent tracing and compiling."""
        rep = self.equations.report()
        if self.equations.eliminated:
            rep["derivative_method"] = "dual numbers"
            rep["derivative_note"] = (
                "compiled: the eliminated inputs' rates by forward-mode dual numbers (exact)"
            )
        rep["compiled"] = {
            "backend": self.backend,
            "lines": {repr(list(k)): v.lines for k, v in self._kernels.items()},
            "trace_s": self.trace_seconds,
            "compile_s": sum(v.seconds for v in self._kernels.values()),
        }
        return rep

    # -- evaluation --------------------------------------------------------------------------
    def _inputs(self, u: Mapping[str, Any] | None, batch: int) -> tuple[tuple, np.ndarray]:
        """(signature, inputs (batch, nu)) of the mapping u (values (dim,) or (batch, dim))."""
        u = dict(u or {})
        arrays = {}
        for k in sorted(u):
            a = np.asarray(u[k], dtype=float)
            if a.ndim == 0:
                a = a.reshape(1)
            if a.ndim == 1:
                a = np.broadcast_to(a, (batch, a.size))
            if a.ndim != 2 or a.shape[0] != batch:
                raise InputError(f"u[{k!r}]", f"shape (dim,) or ({batch}, dim)", a.shape)
            arrays[k] = a
        sig = tuple((k, a.shape[1]) for k, a in arrays.items())
        table = (
            np.ascontiguousarray(np.concatenate(list(arrays.values()), axis=1))
            if arrays
            else np.zeros((batch, 0))
        )
        return sig, table

    def _states(self, x: Any, what: str) -> tuple[np.ndarray, bool]:
        a = np.asarray(x, dtype=float)
        n = self.n_states
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] != n:
            raise InputError(what, f"shape ({n},) or (batch, {n})", np.shape(x))
        return np.ascontiguousarray(a), single

    def rhs(self, x: Any, u: Mapping[str, Any] | None = None, t: Any = 0.0) -> np.ndarray:
        """ẋ at state x (n_states,) or a batch (batch, n_states), inputs u (name -> (dim,) or
        (batch, dim)), time t [s] (scalar or (batch,)); the shape of x.

        Raises:
            NumericalError: ẋ is not finite.
            NotTraceable: the graph does not trace.
        """
        xb, single = self._states(x, "x")
        batch = xb.shape[0]
        sig, table = self._inputs(u, batch)
        tb = np.empty(batch)
        tb[:] = np.asarray(t, dtype=float)
        out = np.empty_like(xb)
        self._kernel(sig).function("rhs_batch")(xb, table, tb, out)
        if not np.all(np.isfinite(out)):
            raise NumericalError(
                f"graph {self.equations.graph.name!r}: the compiled rates are not finite "
                "(StateEquations.rhs names the bond)",
                time_s=float(tb[0]),
                state=xb[0],
            )
        return out[0] if single else out

    def simulate(
        self,
        x0: Any,
        *,
        dt_s: float,
        duration_s: float,
        u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fixed-step classical RK4 rollout from x0, as :meth:`StateEquations.simulate`.

        Args:
            x0: initial state (n_states,), or a batch (batch, n_states).
            dt_s: step [s].
            duration_s: duration [s], a whole number of steps
                (:func:`~bgcrane.numerics.integrators.step_count`).
            u: constant inputs (name -> value, or (batch, dim) per state of a batch): the
                whole rollout runs in the kernel; or a function (t, x) -> inputs, called at
                each stage as the reference path calls it (x the step's start state), with
                the kernel's rates.

        Returns:
            (t, X): times (k+1,) [s] and states (k+1, n_states) (a batch: (batch, k+1,
            n_states)).

        Raises:
            NumericalError: a state is not finite (with the time of the first such step).
        """
        steps = step_count(duration_s, dt_s)
        h = dt_s
        xb, single = self._states(x0, "x0")
        batch = xb.shape[0]
        times = np.arange(steps + 1) * h
        if callable(u):
            out = np.stack(
                [rk4_rollout(self.rhs, x, dt_s=dt_s, duration_s=duration_s, u=u)[1] for x in xb]
            )
        else:
            sig, table = self._inputs(u, batch)
            out = np.empty((batch, steps + 1, self.n_states))
            roll = self._kernel(sig).function("rollout")
            roll(xb, table, h, 0.5 * h, h / 6.0, steps, out)
        bad = ~np.all(np.isfinite(out), axis=2)
        if np.any(bad):
            b, k = (int(i) for i in np.argwhere(bad)[0])
            start = max(k - 1, 0)  # the step that left the finite states (x0 itself at k = 0)
            raise NumericalError(
                f"graph {self.equations.graph.name!r}: the compiled rollout's step from "
                f"t = {times[start]:.6g} s gives a state that is not finite "
                "(StateEquations.rhs there names the bond)",
                time_s=float(times[start]),
                state=out[b, start],
            )
        return times, (out[0] if single else out)
