"""The fixed-step classical Runge-Kutta (RK4) rollout of state equations ẋ = f(x, u, t): the
reference path's :meth:`~bgcrane.bondgraph.StateEquations.simulate` and the compiled path's
rollouts with inputs that are functions."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from bgcrane.errors import InputError

__all__ = ["rk4_rollout", "rk4_steps"]


def rk4_steps(t_final_s: float, dt_s: float) -> tuple[int, float]:
    """(steps, h): the fixed steps of a rollout to t_final_s [s] no longer than dt_s [s],
    the last ending exactly at t_final_s."""
    if not (dt_s > 0 and t_final_s > 0):
        raise InputError("dt_s/t_final_s", "positive times", (dt_s, t_final_s))
    steps = int(np.ceil(t_final_s / dt_s - 1e-9))
    return steps, t_final_s / steps


def rk4_rollout(
    rhs: Callable[[np.ndarray, Any, float], np.ndarray],
    x0: np.ndarray,
    *,
    t_final_s: float,
    dt_s: float,
    u: Mapping[str, Any] | Callable[[float, np.ndarray], Mapping] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical RK4 from x0 (n,) with ``rhs(x, u, t)``: inputs ``u`` constant or ``u(t, x)``
    (x the step's start state) at each stage; the steps of :func:`rk4_steps`.

    Returns:
        (t, X): times (k+1,) [s] and states (k+1, n).
    """
    steps, h = rk4_steps(t_final_s, dt_s)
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
    return np.linspace(0.0, t_final_s, steps + 1), out
