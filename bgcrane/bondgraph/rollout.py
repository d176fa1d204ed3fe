"""The fixed-step classical Runge-Kutta (RK4) rollout of state equations ẋ = f(x, u, t): the
reference path's :meth:`~bgcrane.bondgraph.StateEquations.simulate` and the compiled path's
rollouts with inputs that are functions; its steps those of
:func:`bgcrane.numerics.integrators.step_count`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from bgcrane.numerics.integrators import step_count

__all__ = ["rk4_rollout"]


def rk4_rollout(
    rhs: Callable[[np.ndarray, Any, float], np.ndarray],
    x0: np.ndarray,
    *,
    dt_s: float,
    duration_s: float,
    u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical RK4 from x0 (n,) with ``rhs(x, u, t)``: inputs ``u`` constant or ``u(t, x)``
    (x the step's start state) at each stage; k = duration_s / dt_s steps of dt_s [s]
    (:func:`~bgcrane.numerics.integrators.step_count`: a whole number of them).

    Returns:
        (t, X): times (k+1,) [s] and states (k+1, n).

    Raises:
        InputError: dt_s not positive, duration_s negative, or not a whole number of steps.
    """
    steps = step_count(duration_s, dt_s)
    h = dt_s
    ufun = u if callable(u) else (lambda t, x: u)
    x = np.array(x0, dtype=float)
    out = np.empty((steps + 1, x.size))
    out[0] = x
    for k in range(steps):
        t = k * h
        k1 = rhs(x, ufun(t, x), t)
        k2 = rhs(x + 0.5 * h * k1, ufun(t + 0.5 * h, x), t + 0.5 * h)
        k3 = rhs(x + 0.5 * h * k2, ufun(t + 0.5 * h, x), t + 0.5 * h)
        k4 = rhs(x + h * k3, ufun(t + h, x), t + h)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = x
    return np.arange(steps + 1) * h, out
