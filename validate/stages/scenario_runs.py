"""Run a scenario in bgcrane and in MuJoCo and measure trajectory and energy agreement."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import cumulative_simpson

from bgcrane.control.lift import LiftController
from bgcrane.crane.compiled_runs import compiled_backend, integrate_compiled, is_time_function
from bgcrane.crane.rollout import BACKENDS
from bgcrane.crane.traced_control import CompiledController
from bgcrane.errors import InputError
from bgcrane.numerics.integrators import Trajectory, integrate, solve_reference
from bgcrane.numerics.numba_jit import resolve_backend
from bgcrane.scenarios import Scenario, get_scenario

from ..engines import mujoco_backend
from ..engines.mujoco_backend import prepare_system
from ..engines.probes import engine_wire_law
from .diagnosis import diagnose

__all__ = [
    "TrajectoryErrors",
    "budget",
    "compare",
    "diagnose_run",
    "energy_metrics",
    "engine_law",
    "mujoco_controller",
    "run_mujoco",
    "run_native",
    "run_reference",
    "trajectory_errors",
]


def _scenario(s: Scenario | str) -> Scenario:
    return get_scenario(s) if isinstance(s, str) else s


def _cumulative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """∫₀ᵗ y dt on the samples, composite Simpson where possible (scipy), shape (m,)."""

    if len(t) < 3:
        return np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (y[1:] + y[:-1]))])
    return cumulative_simpson(y, x=t, initial=0.0)


def budget(traj: Trajectory) -> dict[str, np.ndarray]:
    """Energy budget of a trajectory with ``energy``, ``u``, ``lengths``, ``dissipation_w``.

    W_act(t_k) = Σ_{i<k} u_i · (y(t_{i+1}) − y(t_i)) is exact for efforts held over each step
    (y the actuator lengths: joint angle, cylinder length); W_diss is the Simpson integral of
    the damper power on the stored samples. The residual E(t) − E(0) − W_act + W_diss is zero
    for the exact solution of the held-control system, so it measures integration error (plus
    the quadrature error of W_diss, O(dt⁴) between control switches).

    Returns:
        dict of (m,) arrays [J]: ``work_actuators``, ``work_dissipated``, ``residual``.
    """
    t = np.asarray(traj.t_s)
    total = np.asarray(traj.energy["total"])
    u, lengths = np.asarray(traj.u), np.asarray(traj.lengths)
    if u.size:
        per_step = np.sum(u * np.diff(lengths, axis=0), axis=1)
        w_act = np.concatenate([[0.0], np.cumsum(per_step)])
    else:
        w_act = np.zeros_like(t)
    w_diss = _cumulative(t, np.asarray(traj.dissipation_w))
    return {
        "work_actuators": w_act,
        "work_dissipated": w_diss,
        "residual": total - total[0] - w_act + w_diss,
    }


def engine_law(scenario: Scenario) -> str:
    """The wire law the installed MuJoCo applies to a scenario's wire
    (:func:`validate.engines.probes.engine_wire_law`); ``'physical'`` for a scenario without
    one (the law is then unused)."""
    if not scenario.payload:
        return "physical"

    return engine_wire_law(scenario.model).law


def _native_post(system, traj: Trajectory) -> Trajectory:
    """``traj`` with the energies, dissipation, actuator lengths, coordinate names and
    (with a payload) wire length of its states on ``system``."""
    q, v = np.asarray(traj.q), np.asarray(traj.v)
    energy = system.batch_energies(q, v)
    return dataclasses.replace(
        traj,
        wire_length=energy.pop("wire_length", None),
        energy=energy,
        dissipation_w=np.asarray(system.dissipation_power(q, v), float),  # (T,)
        lengths=np.asarray(system.actuator_lengths(q), float).reshape(len(q), -1),
        coordinate_names=tuple(system.coordinate_names),
    )


#: Backends of :func:`run_native`: ``auto`` the compiled kernels where bgcrane has them, else
#: the Python integrator; ``python`` always :func:`bgcrane.numerics.integrators.integrate`.
NATIVE_BACKENDS = ("auto", "python")


def run_native(
    scenario: Scenario | str,
    *,
    method: str = "rk4",
    dt: float = 1e-3,
    wire_semantics: str | None = None,
    dynamics: str = "closed_form",
    backend: str = "auto",
) -> Trajectory:
    """Integrate a scenario with bgcrane's fixed-step integrator.

    ``wire_semantics`` None takes the law the installed MuJoCo applies (:func:`engine_law`),
    so that the run compares like with like.

    ``backend``: ``"auto"`` runs RK4 on the compiled kernels where they exist
    (:func:`bgcrane.crane.compiled_runs.integrate_compiled`: the crane with its wire and payload on
    :class:`bgcrane.crane.rollout.CraneRollout`, its feedback controller traced into the kernel, and
    the chains on :meth:`bgcrane.rigid.kernels.ModelKernels.rollout`), else (Euler, no numba or C
    compiler, another controller) the Python integrator; ``"python"`` always
    :func:`bgcrane.numerics.integrators.integrate` on the scenario's system, the reference the tests
    hold the compiled path to.

    Returns:
        :class:`bgcrane.numerics.integrators.Trajectory` with ``t_s``, ``q``, ``v``, ``u``,
        ``energy`` (name → array: kinetic, gravity, wire, total [J]), ``dissipation_w``,
        ``lengths``, ``coordinate_names``, ``wall_s``, ``backend`` (the path that ran:
        ``"numba"``, ``"c"`` or ``"python"``) and, with a payload, ``wire_length`` [m].

    Raises:
        InputError: an unknown backend.
    """

    if backend not in NATIVE_BACKENDS:
        raise InputError("backend", f"one of {NATIVE_BACKENDS}", repr(backend))
    s = _scenario(scenario)
    law = engine_law(s) if wire_semantics is None else wire_semantics
    system = s.native_system(wire_semantics=law, dynamics=dynamics)
    q0, v0 = np.array(s.q0), np.array(s.v0)
    traj = integrate_native(
        system,
        q0,
        v0,
        dt_s=dt,
        duration_s=s.duration_s,
        method=method,
        controller=s.controller,
        backend=backend,
    )
    return _native_post(system, traj)


def integrate_native(
    system,
    q0,
    v0,
    *,
    dt_s: float,
    duration_s: float,
    method: str,
    controller=None,
    backend: str = "auto",
) -> Trajectory:
    """One native run of ``system`` from (q0, v0), shapes (n,): with ``backend`` ``"auto"``
    on the compiled kernels where they exist
    (:func:`bgcrane.crane.compiled_runs.compiled_backend`), else, or with ``"python"``, on
    :func:`bgcrane.numerics.integrators.integrate`: a
    :class:`bgcrane.numerics.integrators.Trajectory` whose ``backend`` says which ran
    (``"numba"``, ``"c"`` or ``"python"``)."""

    if backend == "auto" and compiled_backend(system, controller, method) is not None:
        return integrate_compiled(
            system, q0, v0, dt_s=dt_s, duration_s=duration_s, controller=controller
        )
    return integrate(
        system, q0, v0, dt_s=dt_s, duration_s=duration_s, method=method, controller=controller
    )


def run_reference(
    scenario: Scenario | str,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    dynamics: str = "closed_form",
    wire_semantics: str | None = None,
) -> Trajectory:
    """The DOP853 reference of a scenario on the 1 ms grid (controls evaluated continuously);
    ``wire_semantics`` as in :func:`run_native`.

    Returns:
        as :func:`run_native` (``u`` empty: the controls are not held; ``backend``
        ``"dop853"``), plus ``nfev``.
    """
    s = _scenario(scenario)
    law = engine_law(s) if wire_semantics is None else wire_semantics
    system = s.native_system(wire_semantics=law, dynamics=dynamics)
    traj = solve_reference(
        system,
        np.array(s.q0),
        np.array(s.v0),
        duration_s=s.duration_s,
        controller=s.controller,
        rtol=rtol,
        atol=atol,
    )
    return _native_post(system, traj)


def mujoco_controller(s: Scenario, dt: float, steps: int, *, backend: str = "auto"):
    """The controller MuJoCo's stepping loop calls, u = controller(t, q, v): the scenario's,
    or with ``backend`` ``"auto"`` the same function faster where bgcrane has it compiled: a
    LiftController's traced effort (:class:`bgcrane.crane.traced_control.CompiledController`,
    numba), or a pure function of time sampled once on the run's grid t_k = k dt
    (:class:`_Sampled`)."""
    c = s.controller
    if backend == "python" or c is None:
        return c

    if is_time_function(c):
        return _Sampled(c, dt, steps)
    if isinstance(c, LiftController) and resolve_backend("auto", BACKENDS, "numpy") == "numba":
        return CompiledController(c, dt_s=dt, duration_s=steps * dt)
    return c


class _Sampled:
    """A pure function of time (``at_times``) sampled once at t_k = k dt, k < steps; called
    at another time, the function itself."""

    def __init__(self, controller, dt: float, steps: int):
        self._controller, self._dt = controller, float(dt)
        self._rows = np.asarray(controller.at_times(np.arange(steps) * self._dt), float)

    def __call__(self, t: float, q, v) -> np.ndarray:
        k = round(t / self._dt)
        if 0 <= k < len(self._rows) and float(np.float64(k) * self._dt) == t:
            return self._rows[k].copy()
        return self._controller(t, q, v)


def run_mujoco(
    scenario: Scenario | str, *, integrator: str = "rk4", dt: float = 1e-3, backend: str = "auto"
) -> Trajectory:
    """Run a scenario in MuJoCo (see :func:`validate.engines.mujoco_backend.simulate`); the
    energy dict gets ``wire`` (the tendon spring energy) for symmetry with :func:`run_native`.
    The controller is the scenario's, compiled where bgcrane has it (:func:`mujoco_controller`,
    ``backend``)."""

    s = _scenario(scenario)
    controller = mujoco_controller(s, dt, round(s.duration_s / dt), backend=backend)
    traj = mujoco_backend.simulate(
        s.model,
        np.array(s.q0),
        np.array(s.v0),
        duration_s=s.duration_s,
        dt_s=dt,
        integrator=integrator,
        controller=controller,
        actuators=s.actuators,
        damping_n_m_s=s.damping_n_m_s,
        joint_limits=s.joint_limits,
        without_payload=(s.model == "crane" and not s.payload),
    )
    return dataclasses.replace(traj, energy={**traj.energy, "wire": traj.energy["tendon"]})


@dataclasses.dataclass(frozen=True)
class TrajectoryErrors:
    """Errors of one trajectory against another on the same time grid
    (:func:`trajectory_errors`).

    Attributes:
        joint_max_rad, joint_rms_rad: per joint, lists of floats [rad].
        joint_error_rad: the joints' difference against time, (m, joints) [rad].
        payload_max_m, payload_rms_m: of the distance between the two payload centres [m];
            None without a payload.
        payload_error_m: that distance against time, (m,) [m]; None without a payload.
    """

    joint_max_rad: list[float]
    joint_rms_rad: list[float]
    joint_error_rad: np.ndarray
    payload_max_m: float | None = None
    payload_rms_m: float | None = None
    payload_error_m: np.ndarray | None = None


def trajectory_errors(a: Trajectory, b: Trajectory, *, joints: int) -> TrajectoryErrors:
    """Errors of trajectory ``a`` against ``b`` on the same time grid.

    Args:
        a, b: trajectories with ``t_s`` (m,), ``q`` (m, n).
        joints: the first ``joints`` coordinates are joint angles; the rest, if three, the
            payload position.

    Returns:
        :class:`TrajectoryErrors`: ``joint_max_rad`` and ``joint_rms_rad`` (per joint, lists
        of floats), ``joint_error_rad`` ((m, joints) array against time), and with a payload
        ``payload_max_m``, ``payload_rms_m`` (floats) and ``payload_error_m`` ((m,) array of
        the distance between the two payload centres; all three None without).
    """
    if len(a.t_s) != len(b.t_s) or np.max(np.abs(a.t_s - b.t_s)) > 1e-9:
        raise ValueError("trajectories are not on the same time grid")
    err = a.q[:, :joints] - b.q[:, :joints]
    out: dict[str, object] = {
        "joint_max_rad": np.max(np.abs(err), axis=0).tolist(),
        "joint_rms_rad": np.sqrt(np.mean(err**2, axis=0)).tolist(),
        "joint_error_rad": err,
    }
    if a.q.shape[1] == joints + 3:
        dist = np.linalg.norm(a.q[:, joints:] - b.q[:, joints:], axis=1)
        out.update(
            payload_max_m=float(dist.max()),
            payload_rms_m=float(np.sqrt(np.mean(dist**2))),
            payload_error_m=dist,
        )
    return TrajectoryErrors(**out)


def energy_metrics(traj: Trajectory) -> dict[str, float]:
    """Energy drift and budget residual of one trajectory.

    The scale is the largest energy that moves in the run, max_t max(T, |W_act|, W_diss),
    which does not depend on the zero of the potential, floored at 1e-6 max |E| so that a run
    in which nothing moves is not judged relative to zero.

    Returns:
        dict of floats: ``scale_j``, ``drift_j`` = max |E − E₀|, ``drift_rel`` = drift / scale,
        ``budget_j`` = max |residual|, ``budget_rel`` = budget / scale.
    """
    total = np.asarray(traj.energy["total"])
    b = budget(traj) if traj.dissipation_w is not None else None
    scale = float(np.max(traj.energy["kinetic"]))
    if b is not None:
        scale = max(
            scale, float(np.max(np.abs(b["work_actuators"]))), float(np.max(b["work_dissipated"]))
        )
    # Floor: a run in which nothing moves (a held crane) is not judged relative to zero; a
    # millionth of the energy's magnitude is far above its round-off (~1e-16 of it).
    scale = max(scale, 1e-6 * float(np.max(np.abs(total))))
    drift = float(np.max(np.abs(total - total[0])))
    out = {"scale_j": scale, "drift_j": drift, "drift_rel": drift / scale}
    if b is not None and (len(traj.u) or "work_actuators" in b):
        res = float(np.max(np.abs(b["residual"])))
        out.update(budget_j=res, budget_rel=res / scale)
    return out


def compare(
    scenario: Scenario | str,
    *,
    method: str = "rk4",
    dt: float = 1e-3,
    wire_semantics: str | None = None,
    backend: str = "auto",
) -> dict:
    """Run a scenario on both sides with the same integrator and step and measure.

    Args:
        scenario: a Scenario or its name.
        method, dt: integrator and step of both sides.
        wire_semantics: the native wire law; None (the comparison) takes the one the installed
            MuJoCo applies, found by :func:`validate.engines.probes.engine_wire_law`.
        backend: ``"auto"`` (compiled where bgcrane has it) or ``"python"``, for the native
            run (:func:`run_native`) and MuJoCo's controller (:func:`mujoco_controller`).

    Returns:
        dict: ``scenario``, ``native`` and ``mujoco`` (the trajectories), ``errors``
        (:func:`trajectory_errors` of native against MuJoCo), ``energy_native`` and
        ``energy_mujoco`` (:func:`energy_metrics`), ``energy_cross_j`` (max |E_native(state) −
        E_mujoco(state)| on MuJoCo's own states: the two energy functions agree), ``wall_s``
        of each side, ``wire_law`` (the native law) and, with a payload, ``engine_probe``
        (the probe's :meth:`~validate.engines.probes.WireLawProbe.as_dict`).
    """
    s = _scenario(scenario)
    law = engine_law(s) if wire_semantics is None else wire_semantics
    native = run_native(s, method=method, dt=dt, wire_semantics=law, backend=backend)
    mj = run_mujoco(s, integrator=method, dt=dt, backend=backend)
    system = s.native_system(wire_semantics=law)
    cross = max(
        abs(system.energies(q, v)["total"] - e)
        for q, v, e in zip(mj.q[::50], mj.v[::50], mj.energy["total"][::50], strict=True)
    )
    joints = len(s.q0) - (3 if s.payload else 0)
    return {
        "scenario": s.name,
        "native": native,
        "mujoco": mj,
        "errors": trajectory_errors(native, mj, joints=joints),
        "energy_native": energy_metrics(native),
        "energy_mujoco": energy_metrics(mj),
        "energy_cross_j": float(cross),
        "wall_s": {"native": native.wall_s, "mujoco": mj.wall_s},
        "wire_law": law,
        **({"engine_probe": _probe(s).as_dict()} if s.payload else {}),
    }


def _probe(s: Scenario):

    return engine_wire_law(s.model)


def diagnose_run(res: dict, scenario: Scenario | str, *, method: str, dt: float) -> dict | None:
    """:func:`validate.stages.diagnosis.diagnose` of a :func:`compare` result: where native and
    MuJoCo part, and which generalized-force part differs most there (None if never)."""

    s = _scenario(scenario)
    engine = prepare_system(
        s.model,
        dt=dt,
        integrator=method,
        damping_n_m_s=s.damping_n_m_s,
        joint_limits=s.joint_limits,
        without_payload=(s.model == "crane" and not s.payload),
    )
    native_system = s.native_system(wire_semantics=res["wire_law"])
    return diagnose(s, native_system, engine, res["native"], res["mujoco"])
