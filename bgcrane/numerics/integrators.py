"""Integrators with MuJoCo's step semantics (RK4, semi-implicit Euler) and a DOP853 reference."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from bgcrane.errors import InputError, NumericalError

__all__ = [
    "METHODS",
    "Controller",
    "System",
    "Trajectory",
    "check_history",
    "euler_step",
    "integrate",
    "rk4_stages",
    "rk4_step",
    "solve_reference",
    "step_count",
]

#: Fixed-step methods accepted by :func:`integrate`.
METHODS = ("rk4", "euler")

#: u = controller(t [s], q, v): actuator efforts, shape (nu,).
Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


class System(Protocol):
    """What the integrators need of a mechanical system with coordinates q and velocities v."""

    n: int
    nu: int

    def acceleration(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, *, implicit_dt: float = 0.0
    ) -> np.ndarray:
        """q̈, shape (n,); with ``implicit_dt`` = h > 0 the viscous damping D is taken
        implicitly, q̈ = (M + h D)⁻¹ f(q, v, u), as MuJoCo's Euler does."""
        ...


class ReadOnlyMapping(Mapping):
    """A copy of a mapping that cannot be changed and, unlike ``types.MappingProxyType``,
    pickles (a trajectory crosses process boundaries: the runner's workers, Dask)."""

    def __init__(self, items: Mapping):
        self._items = dict(items)

    def __getitem__(self, key):
        return self._items[key]

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"ReadOnlyMapping({self._items!r})"


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """One run's history on its time grid: what :func:`integrate`, :func:`solve_reference`,
    :func:`bgcrane.crane.compiled_runs.integrate_compiled`, the MuJoCo backend's ``simulate``
    and the harness's runs return, and the stages, the diagnosis and the figures read.

    ``m`` is the number of stored states (steps + 1 for a fixed-step run), ``n`` the
    coordinates, ``nu`` the actuators. The fields after ``backend`` are None where the run
    did not compute them; mappings are read-only.

    Attributes:
        t_s: the times of the states, (m,) [s].
        q: the coordinates, (m, n) [rad or m].
        v: the velocities, (m, n) [rad/s or m/s].
        u: the controls held over each step, (m - 1, nu) [N m or N]; (0, nu) for a run
            whose controls are evaluated continuously (the DOP853 reference).
        wall_s: the stepping's wall time [s].
        backend: the path that ran: ``"python"`` (:func:`integrate`), ``"numba"`` or
            ``"c"`` (the compiled kernels), ``"mujoco"``, ``"dop853"`` (:func:`solve_reference`).
        energy: energies of each state, name → (m,) [J] (``kinetic``, ``gravity``,
            ``total``, ... as the producer names them).
        dissipation_w: the power lost in the dampers, (m,) [W].
        lengths: the actuator lengths (joint angle, cylinder length), (m, nu) [rad or m].
        wire_length: the wire's length, (m,) [m] (a native run with a payload).
        tendon_length, tendon_velocity: MuJoCo's tendons, (m, ntendon) [m, m/s].
        warnings: MuJoCo's warning counts at the end of the run, name → count.
        limit_active: whether a MuJoCo joint-limit constraint was active at any state.
        coordinate_names: the names of the n coordinates.
        nfev: the right-hand side evaluations of an adaptive solve.
    """

    t_s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    wall_s: float
    backend: str
    energy: Mapping[str, np.ndarray] | None = None
    dissipation_w: np.ndarray | None = None
    lengths: np.ndarray | None = None
    wire_length: np.ndarray | None = None
    tendon_length: np.ndarray | None = None
    tendon_velocity: np.ndarray | None = None
    warnings: Mapping[str, int] | None = None
    limit_active: bool | None = None
    coordinate_names: tuple[str, ...] | None = None
    nfev: int | None = None

    def __post_init__(self):
        for name in ("energy", "warnings"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, ReadOnlyMapping):
                object.__setattr__(self, name, ReadOnlyMapping(value))


def step_count(duration_s: float, dt_s: float) -> int:
    """The number of fixed steps of dt_s [s] in duration_s [s]: every rollout's one rule.

    duration_s must be a whole number of steps (to 1e-6 of a step): a run never ends at a
    time other than the one asked, nor steps at a step other than dt_s.

    Raises:
        InputError: dt_s or duration_s not positive and finite, or not a whole number of steps.
    """
    if not (np.isfinite(dt_s) and dt_s > 0.0):
        raise InputError("dt_s", "a positive step [s]", dt_s)
    if not (np.isfinite(duration_s) and duration_s >= 0.0):
        raise InputError("duration_s", "a time [s] >= 0", duration_s)
    ratio = duration_s / dt_s
    steps = round(ratio)
    if abs(ratio - steps) > 1e-6:
        raise InputError("duration_s", f"a whole number of steps of dt_s = {dt_s:g} s", duration_s)
    return int(steps)


def rk4_step(
    system: System, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt_s: float, t_s: float = 0.0
):
    """One classical Runge-Kutta step of (q̇, v̇) = (v, q̈(q, v, u)) with u held constant.

    The stages are MuJoCo's ``mj_RungeKutta`` (Butcher tableau c = (0, ½, ½, 1),
    b = (⅙, ⅓, ⅓, ⅙)): four evaluations of the acceleration, ``ctrl`` unchanged across them.

    Args:
        system: the system.
        q, v: state at the step start, shapes (n,).
        u: actuator efforts held over the step, shape (nu,).
        dt_s: step [s].
        t_s: time at the step start [s]; a system with ``time_dependent = True`` (a crane on
            a moving vessel) is called with ``t=`` the stage's time.

    Returns:
        (q, v) at the step end, shapes (n,).
    """
    if getattr(system, "time_dependent", False):  # a moving base: stages at t, t + h/2, t + h

        def acc(qs, vs, ts):
            return system.acceleration(qs, vs, u, t=ts)
    else:

        def acc(qs, vs, ts):
            return system.acceleration(qs, vs, u)

    return rk4_stages(acc, q, v, dt_s, t_s)


def rk4_stages(acc: Callable, q: np.ndarray, v: np.ndarray, dt_s: float, t_s: float = 0.0):
    """The classical RK4 step of (q̇, v̇) = (v, q̈), written once for every second-order
    rollout of bgcrane and of the harness: :func:`rk4_step`, ``LoopModel.simulate``, the
    cylinder study, the loops stage's Pinocchio run.

    Args:
        acc: q̈ = acc(q, v, t) [rad/s² or m/s²], shape (n,); t the stage's time [s]
            (t_s, t_s + h/2, t_s + h/2, t_s + h).
        q, v: state at the step start, shapes (n,).
        dt_s: step h [s]. t_s: time at the step start [s].

    Returns:
        (q, v) at the step end, shapes (n,).
    """
    dt, t = dt_s, t_s
    th = t + 0.5 * dt
    a1 = acc(q, v, t)
    q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = acc(q2, v2, th)
    q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = acc(q3, v3, th)
    q4, v4 = q + dt * v3, v + dt * a3
    a4 = acc(q4, v4, t + dt)
    q_new = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, v_new


def euler_step(
    system: System, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt_s: float, t_s: float = 0.0
):
    """One semi-implicit Euler step, MuJoCo's ``mj_Euler``.

    v⁺ = v + h q̈ with q̈ = (M + h D)⁻¹ f(q, v, u) (viscous damping implicit, MuJoCo's default
    ``eulerdamp``), then q⁺ = q + h v⁺ (positions with the new velocity).

    Args and returns: as :func:`rk4_step`.
    """
    if getattr(system, "time_dependent", False):
        a = system.acceleration(q, v, u, implicit_dt=dt_s, t=t_s)
    else:
        a = system.acceleration(q, v, u, implicit_dt=dt_s)
    v_new = v + dt_s * a
    return q + dt_s * v_new, v_new


_STEPS = {"rk4": rk4_step, "euler": euler_step}


def _check_state(system: System, q0, v0) -> tuple[np.ndarray, np.ndarray]:
    q = np.array(q0, dtype=float)
    v = np.array(v0, dtype=float)
    if q.shape != (system.n,) or v.shape != (system.n,):
        raise InputError("q0, v0", f"shape ({system.n},)", (q.shape, v.shape))
    return q, v


def _controls(system: System, controller: Controller | None, t: float, q, v) -> np.ndarray:
    if controller is None:
        return np.zeros(system.nu)
    u = np.asarray(controller(t, q, v), dtype=float)
    if u.shape != (system.nu,):
        raise InputError("controller(t, q, v)", f"shape ({system.nu},)", u.shape)
    return u


def integrate(
    system: System,
    q0: np.ndarray,
    v0: np.ndarray,
    *,
    dt_s: float,
    duration_s: float,
    method: str = "rk4",
    controller: Controller | None = None,
) -> Trajectory:
    """Fixed-step integration with controls held over each step (MuJoCo's ``ctrl`` semantics).

    At step k the controller sees (t_k, q_k, v_k); its output is held while the step runs.

    Args:
        system: the system.
        q0, v0: initial state, shapes (n,).
        dt_s: step [s].
        duration_s: simulated time [s]; a whole number of steps,
            :func:`step_count` (duration_s, dt_s) of them.
        method: ``'rk4'`` or ``'euler'``.
        controller: u = controller(t, q, v), shape (nu,); None applies zero.

    Returns:
        :class:`Trajectory`: ``t_s`` (steps+1,), ``q``, ``v`` (steps+1, n), ``u``
        (steps, nu), ``wall_s``, ``backend`` ``"python"``.

    Raises:
        InputError: bad method, step, duration (not a whole number of steps) or shapes.
        NumericalError: the state became NaN or Inf.
    """
    if method not in _STEPS:
        raise InputError("method", f"one of {METHODS}", method)
    steps = step_count(duration_s, dt_s)
    step = _STEPS[method]
    q, v = _check_state(system, q0, v0)
    dt = dt_s
    t = np.arange(steps + 1) * dt
    qs = np.zeros((steps + 1, system.n))
    vs = np.zeros((steps + 1, system.n))
    us = np.zeros((steps, system.nu))
    qs[0], vs[0] = q, v
    start = time.perf_counter()
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for k in range(steps):
            u = _controls(system, controller, float(t[k]), q, v)
            if u.size and not np.isfinite(u).all():
                raise NumericalError(
                    f"the controller returned a non-finite input {u}",
                    time_s=float(t[k]),
                    state=np.concatenate([q, v]),
                )
            us[k] = u
            try:
                q, v = step(system, q, v, u, dt, float(t[k]))
            except (NumericalError, np.linalg.LinAlgError) as exc:
                # e.g. a singular mass matrix: say when and where
                raise NumericalError(
                    f"the step failed: {exc}",
                    time_s=float(t[k]),
                    state=np.concatenate(qs[k : k + 1].tolist() + vs[k : k + 1].tolist()),
                ) from None
            _check_step(q, v, float(t[k + 1]), dt)
            qs[k + 1], vs[k + 1] = q, v
    return Trajectory(t, qs, vs, us, wall_s=time.perf_counter() - start, backend="python")


#: A coordinate or rate beyond this [rad, m, rad/s, m/s] means the rollout has diverged (a
#: crane joint turning at 1e6 rad/s is no physical state); caught at once, before Inf/NaN.
DIVERGENCE_LIMIT = 1e6


def _check_step(q: np.ndarray, v: np.ndarray, time_s: float, dt: float) -> None:
    """Raise at the first step whose state is not finite or has diverged."""
    # One comparison catches all three: NaN compares False, Inf and divergence exceed.
    if abs(q).max() <= DIVERGENCE_LIMIT >= abs(v).max():
        return
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise NumericalError(
            "the state is not finite (NaN or Inf)", time_s=time_s, state=np.concatenate([q, v])
        )
    if max(float(np.max(np.abs(q))), float(np.max(np.abs(v)))) > DIVERGENCE_LIMIT:
        raise NumericalError(
            f"the rollout diverges (a coordinate or rate exceeds {DIVERGENCE_LIMIT:g}); the "
            f"step dt = {dt:g} s is probably too large for the stiffest element (such as the "
            "crane's wire): try a smaller step",
            time_s=time_s,
            state=np.concatenate([q, v]),
        )


def check_history(t_s, q, v, u=None, *, dt_s: float) -> None:
    """Raise the :class:`~bgcrane.errors.NumericalError` :func:`integrate` raises, for a
    fixed-step history computed elsewhere (a compiled rollout of the same steps, which runs
    on without stopping): at the first step whose control is not finite, or whose new state
    is not finite or beyond :data:`DIVERGENCE_LIMIT`, in :func:`integrate`'s order (step k's
    control, then the state it leads to), with the same message, time and state.

    Args:
        t_s: times (m,) [s]. q, v: states (m, n). u: the controls held over each step,
            (m - 1, nu), or None. dt_s: the step [s] (named in the message).
    """
    t, dt = t_s, dt_s
    q, v = np.asarray(q, float), np.asarray(v, float)
    with np.errstate(invalid="ignore"):
        good = np.all(np.abs(q) <= DIVERGENCE_LIMIT, axis=1)
        good &= np.all(np.abs(v) <= DIVERGENCE_LIMIT, axis=1)
    bad_state = np.flatnonzero(~good[1:])  # step k leads to state k + 1
    k_state = int(bad_state[0]) if bad_state.size else None
    k_u = None
    if u is not None and np.size(u):
        bad_u = np.flatnonzero(~np.all(np.isfinite(np.asarray(u, float)), axis=1))
        k_u = int(bad_u[0]) if bad_u.size else None
    if k_u is not None and (k_state is None or k_u <= k_state):
        raise NumericalError(
            f"the controller returned a non-finite input {np.asarray(u)[k_u]}",
            time_s=float(t[k_u]),
            state=np.concatenate([q[k_u], v[k_u]]),
        )
    if k_state is not None:
        k = k_state + 1
        with np.errstate(invalid="ignore", over="ignore"):
            _check_step(q[k], v[k], float(t[k]), dt)


def solve_reference(
    system: System,
    q0: np.ndarray,
    v0: np.ndarray,
    *,
    duration_s: float,
    t_eval: np.ndarray | None = None,
    controller: Controller | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Trajectory:
    """Adaptive high-order reference: scipy ``solve_ivp`` with DOP853 at tight tolerances.

    The controller, if any, is evaluated continuously (no hold), so for an actuated system this
    is the continuous-time limit of :func:`integrate`, not the same discrete system.

    Args:
        system: the system.
        q0, v0: initial state, shapes (n,).
        duration_s: simulated time [s].
        t_eval: output times [s], shape (m,); default the 1 ms grid.
        controller: as in :func:`integrate`.
        rtol, atol: solver tolerances.

    Returns:
        :class:`Trajectory`: ``t_s`` (m,), ``q``, ``v`` (m, n), ``u`` (0, nu) (the controls
        are not held), ``wall_s``, ``backend`` ``"dop853"``, ``nfev``.

    Raises:
        NumericalError: the solver failed.
    """
    from scipy.integrate import solve_ivp

    q, v = _check_state(system, q0, v0)
    n = system.n
    if t_eval is None:
        t_eval = np.arange(round(duration_s / 1e-3) + 1) * 1e-3

    def rhs(t, x):
        qq, vv = x[:n], x[n:]
        u = _controls(system, controller, float(t), qq, vv)
        if getattr(system, "time_dependent", False):
            return np.concatenate([vv, system.acceleration(qq, vv, u, t=float(t))])
        return np.concatenate([vv, system.acceleration(qq, vv, u)])

    start = time.perf_counter()
    sol = solve_ivp(
        rhs,
        (0.0, float(t_eval[-1])),
        np.concatenate([q, v]),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise NumericalError(f"DOP853 failed: {sol.message}", time_s=float(sol.t[-1]))
    return Trajectory(
        sol.t,
        sol.y[:n].T.copy(),
        sol.y[n:].T.copy(),
        np.zeros((0, system.nu)),
        wall_s=time.perf_counter() - start,
        backend="dop853",
        nfev=int(sol.nfev),
    )
