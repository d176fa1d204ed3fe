"""Whole runs of a scenario's system on the compiled kernels.

:func:`integrate_compiled`: :func:`bgcrane.numerics.integrators.integrate`'s RK4 run of a
scenario's system on these kernels (the crane with wire and payload on
:class:`bgcrane.crane.rollout.CraneRollout`, a chain on
:meth:`bgcrane.rigid.kernels.ModelKernels.rollout`), where :func:`compiled_backend` says there
is one; the tests (``tests/test_compiled_rollouts.py``) hold the runs to ``integrate``.
"""

from __future__ import annotations

import time

import numpy as np

from bgcrane.crane.rollout import BACKENDS, CraneRollout
from bgcrane.crane.system import CraneSystem
from bgcrane.crane.traced_control import _feedback_controller
from bgcrane.errors import InputError
from bgcrane.numerics import numba_jit
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.integrators import Trajectory, _check_state, check_history, step_count
from bgcrane.rigid.chain_system import ChainSystem

__all__ = ["compiled_backend", "integrate_compiled", "is_time_function"]


def is_time_function(controller) -> bool:
    """Whether a controller is a pure function of time with ``at_times`` (sampled per step:
    :class:`bgcrane.control.lift.TimeFunction`, :class:`bgcrane.scenarios.RecordedEfforts`)."""
    return callable(getattr(controller, "at_times", None))


def compiled_backend(system, controller=None, method: str = "rk4") -> str | None:
    """The compiled path :func:`integrate_compiled` runs a system and controller on, or None
    where there is none (the caller runs :func:`bgcrane.numerics.integrators.integrate`).

    * ``"numba"``: a :class:`bgcrane.crane.system.CraneSystem` with its wire and payload on
      fixed ground (no vessel, no winch) with no controller, a feedback
      :class:`~bgcrane.control.lift.LiftController` (traced into the kernel) or a pure function
      of time (sampled per step), on :class:`CraneRollout`; numba installed.
    * ``"c"``: a :class:`bgcrane.rigid.chain_system.ChainSystem` with no controller or a pure
      function of time, on :meth:`bgcrane.rigid.kernels.ModelKernels.rollout`; a C compiler.

    Only RK4 (``method``): the kernels have no semi-implicit Euler.
    """

    if method != "rk4":
        return None
    if isinstance(system, CraneSystem):
        if system.vessel is not None or system.winch is not None or system._tip is None:
            return None
        if not (controller is None or is_time_function(controller)):
            try:
                _feedback_controller(controller)
            except InputError:
                return None
        if numba_jit.resolve_backend("auto", BACKENDS, "numpy") != "numba":
            return None
        return "numba"
    if isinstance(system, ChainSystem) and not getattr(system.model, "floating", False):
        if not (controller is None or is_time_function(controller)):
            return None

        return "c" if c_compiler() is not None else None
    return None


def integrate_compiled(
    system, q0, v0, *, dt_s: float, duration_s: float, controller=None
) -> Trajectory:
    """:func:`bgcrane.numerics.integrators.integrate` with RK4 on the compiled kernels: the same
    steps (MuJoCo's ``mj_RungeKutta``, controls held over each step: a feedback controller's from
    the step's start state, a function of time's at the step's start), the same result and
    the same errors for a run that goes bad (:func:`bgcrane.numerics.integrators.check_history`).

    ``integrate`` on the system stays the reference: the kernels evaluate the same equations
    in other arithmetic (Newton-Euler and the composite-rigid-body algorithm for M, C q̇ and
    g, not the closed form), so the two runs agree to round-off grown over the run (held to
    it by tests/test_compiled_rollouts.py).

    Args:
        system: see :func:`compiled_backend`.
        q0, v0: the initial state, shapes (n,). dt_s: step [s]. duration_s: simulated time
            [s], a whole number of steps (:func:`bgcrane.numerics.integrators.step_count`).
        controller: None, a LiftController, or a pure function of time (``at_times``).

    Returns:
        :class:`bgcrane.numerics.integrators.Trajectory` as ``integrate``'s: ``t_s``
        (steps + 1,), ``q``, ``v`` (steps + 1, n), ``u`` (steps, nu), ``wall_s`` (stepping
        only), and ``backend`` (:func:`compiled_backend`).

    Raises:
        InputError: no compiled path for this system and controller, a bad step, duration
            or shapes.
        NumericalError: the run diverged or became NaN, or the controller returned NaN.
    """

    backend = compiled_backend(system, controller)
    if backend is None:
        raise InputError(
            "system", "a CraneSystem or ChainSystem with a compiled path", type(system).__name__
        )
    steps = step_count(duration_s, dt_s)
    dt = dt_s
    q, v = _check_state(system, q0, v0)
    t = np.arange(steps + 1) * dt
    sampled = is_time_function(controller)
    u = np.asarray(controller.at_times(t[:-1]), float) if sampled else None
    if u is not None and u.shape != (steps, system.nu):
        raise InputError("controller.at_times", f"shape ({steps}, {system.nu})", u.shape)
    if backend == "numba":
        feedback = None if sampled else controller
        roll = CraneRollout(system, backend="numba", controller=feedback)
        out = roll.rollout(
            q[None], v[None], dt_s=dt_s, duration_s=duration_s, threads=1, checked=False,
            u=None if u is None else u[None],
        )  # fmt: skip
        qs, vs, wall = out["q"][0], out["v"][0], float(out["wall_s"])
        if feedback is not None:
            u = out["u"][0]
    else:
        tau = None
        if u is not None:
            tau = np.zeros((1, steps, system.n))
            for k, joint in enumerate(system.actuator_joints):
                tau[0, :, joint] += u[:, k]  # B u, as ChainSystem.acceleration forms it
        kernels = system.model.kernels()
        start = time.perf_counter()
        out = kernels.rollout(
            q[None], v[None], dt_s=dt, duration_s=duration_s, u=tau,
            damping_n_m_s=system.damping_n_m_s,
        )  # fmt: skip
        wall = time.perf_counter() - start
        qs, vs = out["q"][0], out["v"][0]
    if u is None:
        u = np.zeros((steps, system.nu))
    check_history(t, qs, vs, u, dt_s=dt)
    return Trajectory(t, qs, vs, u, wall_s=wall, backend=backend)
