"""A stiff integrator for traced right-hand sides: Rodas4P in C, with dense output.

Rodas4P (G. Steinebach, "Order-reduction of ROW-methods for DAEs and method of lines
applications", Preprint 1741, TU Darmstadt 1995; the scheme of Hairer and Wanner's ``RODAS``,
*Solving Ordinary Differential Equations II*, 2nd ed., Springer 1996, section IV.7, with
coefficients chosen against the order reduction Rodas4 suffers on stiff problems driven by
time-dependent inputs, as the valve commands drive the oil; the coefficients as in
OrdinaryDiffEq.jl's ``Rodas4PTableau``) is a Rosenbrock method: each
step solves six linear systems with one matrix W = I/(γh) − J, J = ∂f/∂y at the step's start,
instead of iterating a nonlinear solve as an implicit Runge-Kutta method does. It is L-stable
and stiffly accurate, of order 4 with an embedded solution of order 3 (the local error
estimate is the last stage, k₆). Output between steps is the cubic Hermite interpolant of the
step's ends and slopes f(t₀, y₀), f(t₁, y₁) (error O(h⁴), no worse on the tests than the
order-3 extension built from the stages, and needing no coefficients of its own).

A Rosenbrock method needs the exact Jacobian for its order: :class:`StiffKernel` gets it
by automatic differentiation of the traced right-hand side
(:func:`bgcrane.numerics.autodiff.differentiate`), with ∂f/∂t for a non-autonomous f (valve
commands).

Step control as scipy's ``solve_ivp``: the error is the RMS norm of
k₆ / (atol + rtol max(|y₀|, |y₁|)); a step is accepted at ≤ 1, the next size
h · min(6, max(0.2, 0.9 err^{−1/4})), no growth right after a rejection.
"""

from __future__ import annotations

import ctypes
import math
import time

import numpy as np

from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics import autodiff, codegen, emit
from bgcrane.numerics.compiler import build_c_library, c_compiler

__all__ = ["COEFFICIENTS", "INTEGRATOR_C", "STATUS", "StiffKernel"]

#: Rodas4P's coefficients (Steinebach 1995, as in OrdinaryDiffEq.jl's ``Rodas4PTableau``): γ,
#: the stage weights a_ij and C_ij, the nodes c_i (``CN``) and the time-derivative weights d_i.
#: (Rodas4's, tried first, took 30 times the steps on a Prothero-Robinson problem for the
#: same error.)
COEFFICIENTS = {
    "GAMMA": 0.25,
    "A21": 3.0,
    "A31": 1.831036793486759,
    "A32": 0.4955183967433795,
    "A41": 2.304376582692669,
    "A42": -0.05249275245743001,
    "A43": -1.176798761832782,
    "A51": -7.170454962423024,
    "A52": -4.741636671481785,
    "A53": -16.31002631330971,
    "A54": -1.062004044111401,
    "C21": -12.0,
    "C31": -8.791795173947035,
    "C32": -2.207865586973518,
    "C41": 10.81793056857153,
    "C42": 6.780270611428266,
    "C43": 19.5348594464241,
    "C51": 34.19095006749676,
    "C52": 15.49671153725963,
    "C53": 54.7476087596413,
    "C54": 14.16005392148534,
    "C61": 34.62605830930532,
    "C62": 15.30084976114473,
    "C63": 56.99955578662667,
    "C64": 18.40807009793095,
    "C65": -5.714285714285717,
    "CN2": 0.75,
    "CN3": 0.21,
    "CN4": 0.63,
    "D1": 0.25,
    "D2": -0.5,
    "D3": -0.023504,
    "D4": -0.0362,
}

#: :func:`integrate`'s return codes.
STATUS = {
    0: "success",
    1: "too many steps",
    2: "step size below the smallest allowed",
    3: "out of memory",
}

#: The integrator in C (the one source of its steps), compiled with the model's traced
#: functions ``rhs(in, out)`` and ``jac(in, out)`` (``in`` = (t, y); ``jac``'s ``out`` row by
#: row (∂f_i/∂t, ∂f_i/∂y_0, …)), which the generated file defines before it.
INTEGRATOR_C = r"""
static int bg_lu_factor(int n, double *a, int *piv)
{
    for (int k = 0; k < n; ++k) {
        int p = k;
        double big = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(a[i * n + k]) > big) { big = fabs(a[i * n + k]); p = i; }
        piv[k] = p;
        if (big == 0.0) return 0;
        if (p != k)
            for (int j = 0; j < n; ++j) {
                double tmp = a[k * n + j]; a[k * n + j] = a[p * n + j]; a[p * n + j] = tmp;
            }
        double inv = 1.0 / a[k * n + k];
        for (int i = k + 1; i < n; ++i) {
            a[i * n + k] *= inv;
            double f = a[i * n + k];
            if (f != 0.0)
                for (int j = k + 1; j < n; ++j) a[i * n + j] -= f * a[k * n + j];
        }
    }
    return 1;
}

static void bg_lu_solve(int n, const double *a, const int *piv, double *b)
{
    for (int k = 0; k < n; ++k) {
        int p = piv[k];
        if (p != k) { double tmp = b[k]; b[k] = b[p]; b[p] = tmp; }
    }
    for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int j = 0; j < i; ++j) s -= a[i * n + j] * b[j];
        b[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (int j = i + 1; j < n; ++j) s -= a[i * n + j] * b[j];
        b[i] = s / a[i * n + i];
    }
}

/* f(t, y) into out through the traced rhs (in = (t, y)). */
static void bg_f(int n, double *in, double t, const double *y, double *out)
{
    in[0] = t;
    for (int i = 0; i < n; ++i) in[1 + i] = y[i];
    rhs(in, out);
}

int bg_integrate(int n, const double *y0, double t0, double t1, int m, const double *t_eval,
                 double rtol, const double *atol, double h, double h_max, long max_steps,
                 double *ys, long *stats)
{
    double *buf = malloc(sizeof(double) * (size_t)(2 * n * n + n * (n + 1) + 14 * n + 1));
    int *piv = malloc(sizeof(int) * (size_t)n);
    if (!buf || !piv) { free(buf); free(piv); return 3; }
    double *J = buf, *W = J + n * n, *jrow = W + n * n, *ft = jrow + n * (n + 1);
    double *y = ft + n, *f0 = y + n, *k1 = f0 + n, *k2 = k1 + n, *k3 = k2 + n, *k4 = k3 + n;
    double *k5 = k4 + n, *k6 = k5 + n, *u = k6 + n, *du = u + n, *f1 = du + n, *in = f1 + n;
    for (int i = 0; i < n; ++i) y[i] = y0[i];
    double t = t0;
    bg_f(n, in, t, y, f0);
    long nfev = 1, njev = 0, accepted = 0, rejected = 0;
    int ie = 0, need_jac = 1, last_rejected = 0, status = 0;
    while (ie < m && t_eval[ie] <= t) {
        for (int i = 0; i < n; ++i) ys[ie * n + i] = y[i];
        ++ie;
    }
    double scale_t = fmax(fmax(fabs(t0), fabs(t1)), 1.0);
    double h_min = 1e-14 * scale_t;
    while (t < t1) {
        if (accepted + rejected >= max_steps) { status = 1; break; }
        if (h < h_min) { status = 2; break; }
        if (h > h_max) h = h_max;
        if (t + 1.0001 * h >= t1) h = t1 - t;
        if (need_jac) {
            in[0] = t;
            for (int i = 0; i < n; ++i) in[1 + i] = y[i];
            jac(in, jrow);
            for (int i = 0; i < n; ++i) {
                ft[i] = jrow[i * (n + 1)];
                for (int j = 0; j < n; ++j) J[i * n + j] = jrow[i * (n + 1) + 1 + j];
            }
            ++njev;
            need_jac = 0;
        }
        double dtg = 1.0 / (GAMMA * h);
        for (int i = 0; i < n * n; ++i) W[i] = -J[i];
        for (int i = 0; i < n; ++i) W[i * n + i] += dtg;
        if (!bg_lu_factor(n, W, piv)) { h *= 0.25; ++rejected; last_rejected = 1; continue; }
        for (int i = 0; i < n; ++i) k1[i] = f0[i] + h * D1 * ft[i];
        bg_lu_solve(n, W, piv, k1);
        for (int i = 0; i < n; ++i) u[i] = y[i] + A21 * k1[i];
        bg_f(n, in, t + CN2 * h, u, du);
        for (int i = 0; i < n; ++i) k2[i] = du[i] + h * D2 * ft[i] + (C21 * k1[i]) / h;
        bg_lu_solve(n, W, piv, k2);
        for (int i = 0; i < n; ++i) u[i] = y[i] + (A31 * k1[i] + A32 * k2[i]);
        bg_f(n, in, t + CN3 * h, u, du);
        for (int i = 0; i < n; ++i)
            k3[i] = du[i] + h * D3 * ft[i] + (C31 * k1[i] + C32 * k2[i]) / h;
        bg_lu_solve(n, W, piv, k3);
        for (int i = 0; i < n; ++i) u[i] = y[i] + (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        bg_f(n, in, t + CN4 * h, u, du);
        for (int i = 0; i < n; ++i)
            k4[i] = du[i] + h * D4 * ft[i] + (C41 * k1[i] + C42 * k2[i] + C43 * k3[i]) / h;
        bg_lu_solve(n, W, piv, k4);
        for (int i = 0; i < n; ++i)
            u[i] = y[i] + (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        bg_f(n, in, t + h, u, du);
        for (int i = 0; i < n; ++i)
            k5[i] = du[i] + (C51 * k1[i] + C52 * k2[i] + C53 * k3[i] + C54 * k4[i]) / h;
        bg_lu_solve(n, W, piv, k5);
        for (int i = 0; i < n; ++i) u[i] += k5[i];
        bg_f(n, in, t + h, u, du);
        for (int i = 0; i < n; ++i)
            k6[i] = du[i]
                + (C61 * k1[i] + C62 * k2[i] + C63 * k3[i] + C64 * k4[i] + C65 * k5[i]) / h;
        bg_lu_solve(n, W, piv, k6);
        nfev += 5;
        double err = 0.0;
        for (int i = 0; i < n; ++i) {
            double y_new = u[i] + k6[i];
            double sc = atol[i] + rtol * fmax(fabs(y[i]), fabs(y_new));
            double e = k6[i] / sc;
            err += e * e;
        }
        err = sqrt(err / n);
        if (!(err <= 1.0)) { /* too large, or NaN */
            double factor = 0.2;
            if (err < INFINITY) factor = fmax(0.2, 0.9 * pow(err, -0.25));
            h *= factor;
            ++rejected;
            last_rejected = 1;
            continue;
        }
        double t_new = t + h;
        for (int i = 0; i < n; ++i) u[i] += k6[i];
        bg_f(n, in, t_new, u, f1);
        ++nfev;
        while (ie < m && t_eval[ie] <= t_new) { /* the dense output on (t, t_new] */
            double th = (t_eval[ie] - t) / h, th2 = th * th, th3 = th2 * th;
            double c0 = 2.0 * th3 - 3.0 * th2 + 1.0, c1 = -2.0 * th3 + 3.0 * th2;
            double d0 = h * (th3 - 2.0 * th2 + th), d1 = h * (th3 - th2);
            for (int i = 0; i < n; ++i)
                ys[ie * n + i] = c0 * y[i] + c1 * u[i] + d0 * f0[i] + d1 * f1[i];
            ++ie;
        }
        for (int i = 0; i < n; ++i) { y[i] = u[i]; f0[i] = f1[i]; }
        t = t_new;
        ++accepted;
        need_jac = 1;
        double factor = err == 0.0 ? 6.0 : fmin(6.0, fmax(0.2, 0.9 * pow(err, -0.25)));
        if (last_rejected && factor > 1.0) factor = 1.0;
        last_rejected = 0;
        h *= factor;
    }
    stats[0] = accepted; stats[1] = rejected; stats[2] = nfev; stats[3] = njev;
    free(buf);
    free(piv);
    return status;
}
"""


def _c_function(name: str, inputs: list[str], lines: list[str], outputs: list) -> str:
    """A traced function as C ``static void name(const double *in, double *out)``, dead lines
    dropped (:func:`bgcrane.numerics.emit.c_function_source`)."""
    return emit.c_function_source(name, inputs, codegen.live_lines(lines, outputs), outputs)


def _trace(fn, names: list[str]):
    trace = codegen.Trace()
    t = trace.var("t")
    return trace, list(fn(t, [trace.var(nm) for nm in names]))


class StiffKernel:
    """A right-hand side ẏ = f(t, y) traced once into C: ``rhs``, its Jacobian (by
    :func:`bgcrane.numerics.autodiff.differentiate` of the same trace: ∂f/∂y and ∂f/∂t), optionally
    outputs g(t, y) over a batch of samples, and the Rodas4P loop (:data:`INTEGRATOR_C`),
    compiled into one shared library by the kernels' C compiler
    (:func:`bgcrane.numerics.compiler.build_c_library`: IEEE arithmetic in the traced order, cached
    on disk under the source's hash).

    C, not numba: the Jacobian of the crane's hydraulic drive is 3 600 straight-line
    operations, which numba compiled in 56 s and the C compiler in 0.9 s (measured).

    Args:
        fn: f(t, y) -> n values, written with the hooks of :func:`bgcrane.numerics.codegen.ops_for`
            (branches on the model's structure only); called once, on tracers.
        n: the state's size.
        outputs: g(t, y) -> a sequence of values (e.g. powers at the samples), or None.
        label: a name for error messages.

    Attributes:
        source: the C source. compile_seconds: time spent compiling [s] (0 when cached).
        jacobian_lines: the Jacobian function's length (operations).

    Raises:
        InputError: ``fn`` or ``outputs`` cannot be traced (a branch on a state's value, an
            operation the tracer does not know), or no C compiler works.
    """

    def __init__(self, fn, n: int, *, outputs=None, label: str = "system"):

        if c_compiler() is None:
            raise InputError("stiff kernel", "a C compiler ($CC or cc)", "none works")
        self.n = int(n)
        self.label = label
        names = [f"y{i}" for i in range(self.n)]
        inputs = ["t", *names]
        trace, values = _trace(fn, names)
        if len(values) != self.n:
            raise InputError(f"{label} right-hand side", f"{self.n} values", len(values))
        tr, _, jac = autodiff.differentiate(trace.lines, inputs, values)
        flat = [x for row in jac for x in row]  # row i: ∂f_i/∂t, ∂f_i/∂y_0, ...
        self.jacobian_lines = len(codegen.live_lines(tr.lines, flat))
        parts = [
            f"/* Stiff kernel of {label} generated by bgcrane.numerics.stiff (n = {self.n}). */",
            "#include <math.h>",
            "#include <stdlib.h>",
            emit.C_HELPERS,
            *(f"static const double {k} = {v!r};" for k, v in COEFFICIENTS.items()),
            _c_function("rhs", inputs, trace.lines, values),
            _c_function("jac", inputs, tr.lines, flat),
            INTEGRATOR_C,
            "void bg_rhs(const double *in, double *out) { rhs(in, out); }",
            "void bg_jac(const double *in, double *out) { jac(in, out); }",
        ]
        self.n_outputs = 0
        if outputs is not None:
            trace_o, g = _trace(outputs, names)
            self.n_outputs = len(g)
            parts += [
                _c_function("output_row", inputs, trace_o.lines, g),
                "void bg_outputs(long k, const double *ts, const double *ys, double *out)",
                "{",
                f"    double in[{self.n + 1}];",
                "    for (long b = 0; b < k; ++b) {",
                "        in[0] = ts[b];",
                f"        for (int i = 0; i < {self.n}; ++i) in[1 + i] = ys[b * {self.n} + i];",
                f"        output_row(in, out + b * {max(self.n_outputs, 1)});",
                "    }",
                "}",
            ]
        self.source = "\n".join(parts) + "\n"
        start = time.perf_counter()
        path = build_c_library(self.source)
        self.compile_seconds = time.perf_counter() - start
        self._lib = ctypes.CDLL(str(path))
        dp, lp = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
        self._lib.bg_integrate.restype = ctypes.c_int
        self._lib.bg_integrate.argtypes = [
            ctypes.c_int, dp, ctypes.c_double, ctypes.c_double, ctypes.c_int, dp,
            ctypes.c_double, dp, ctypes.c_double, ctypes.c_double, ctypes.c_long, dp, lp,
        ]  # fmt: skip
        for name in ("bg_rhs", "bg_jac"):
            getattr(self._lib, name).argtypes = [dp, dp]
        if outputs is not None:
            self._lib.bg_outputs.argtypes = [ctypes.c_long, dp, dp, dp]

    @staticmethod
    def _ptr(a: np.ndarray, kind=ctypes.c_double):
        return a.ctypes.data_as(ctypes.POINTER(kind))

    def _input(self, t: float, y) -> np.ndarray:
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape != (self.n,):
            raise InputError("y", f"shape ({self.n},)", y.shape)
        return np.concatenate([[float(t)], y])

    def rhs(self, t: float, y) -> np.ndarray:
        """f(t, y) (n,) from the compiled kernel."""
        xin, out = self._input(t, y), np.empty(self.n)
        self._lib.bg_rhs(self._ptr(xin), self._ptr(out))
        return out

    def jacobian(self, t: float, y) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂y (n, n), ∂f/∂t (n,)) from the compiled kernel."""
        xin, out = self._input(t, y), np.empty((self.n, self.n + 1))
        self._lib.bg_jac(self._ptr(xin), self._ptr(out))
        return out[:, 1:].copy(), out[:, 0].copy()

    def outputs(self, t, y) -> np.ndarray:
        """g at samples t (k,), y (k, n): (k, number of outputs)."""
        ts = np.ascontiguousarray(t, dtype=float).reshape(-1)
        ys = np.ascontiguousarray(y, dtype=float)
        if ys.shape != (ts.size, self.n):
            raise InputError("y", f"shape ({ts.size}, {self.n})", ys.shape)
        out = np.empty((ts.size, self.n_outputs))
        self._lib.bg_outputs(ts.size, self._ptr(ts), self._ptr(ys), self._ptr(out))
        return out

    def integrate(
        self,
        y0,
        duration_s: float,
        t_eval,
        *,
        rtol: float,
        atol,
        first_step_s: float = 1e-6,
        max_step_s: float = math.inf,
        max_steps: int = 10_000_000,
    ) -> dict[str, object]:
        """Rodas4P from y0 (n,) at t = 0 to ``duration_s`` [s], the solution at ``t_eval``
        (sorted, within [0, duration_s]).

        Args:
            rtol: relative tolerance. atol: absolute tolerance, a number or one per state.
            first_step_s: the first step [s]. max_step_s: the largest [s].
            max_steps: steps allowed, accepted and rejected.

        Returns:
            ``t`` (k,), ``y`` (k, n), ``steps`` (accepted), ``rejected``, ``nfev``, ``njev``.

        Raises:
            NumericalError: the integrator gave up (too many steps, a step too small).
        """
        y0 = np.array(y0, dtype=float).reshape(-1)
        if y0.shape != (self.n,):
            raise InputError("y0", f"shape ({self.n},)", y0.shape)
        t_eval = np.array(t_eval, dtype=float).reshape(-1)
        if t_eval.size and (
            np.any(np.diff(t_eval) < 0) or t_eval[0] < 0 or t_eval[-1] > duration_s
        ):
            raise InputError("t_eval", f"sorted times within [0, {duration_s}] s", t_eval)
        atol = np.array(np.broadcast_to(np.asarray(atol, dtype=float), (self.n,)))
        ys = np.full((t_eval.size, self.n), np.nan)
        stats = np.zeros(4, dtype=np.int64)
        status = self._lib.bg_integrate(
            self.n, self._ptr(y0), 0.0, float(duration_s), t_eval.size, self._ptr(t_eval),
            float(rtol), self._ptr(atol), float(first_step_s), float(max_step_s),
            int(max_steps), self._ptr(ys), self._ptr(stats, ctypes.c_long),
        )  # fmt: skip
        if status != 0:
            reached = int(np.sum(np.all(np.isfinite(ys), axis=1)))
            t_last = float(t_eval[reached - 1]) if reached else 0.0
            raise NumericalError(
                f"Rodas4P on {self.label} failed: {STATUS.get(int(status), status)} "
                f"(after t = {t_last:g} s)",
                time_s=t_last,
            )
        return {
            "t": t_eval,
            "y": ys,
            "steps": int(stats[0]),
            "rejected": int(stats[1]),
            "nfev": int(stats[2]),
            "njev": int(stats[3]),
        }
