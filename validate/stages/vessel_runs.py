"""The crane on a moving vessel, run: natively and in MuJoCo on the same motion and step
(:func:`vessel_compare` on the reference path, :func:`vessel_long_compare` on the compiled one,
its kernels built once by :func:`prepare_kernels`), with the wire's statistics over the run
(:func:`wire_statistics`). The energy budget is :mod:`validate.stages.vessel_energy`'s, the
stage's checks, tables, figures and 3-D view :mod:`validate.stages.vessel`'s.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from bgcrane.numerics.integrators import Trajectory, integrate
from bgcrane.numerics.numba_jit import resolve_backend
from bgcrane.offshore.vessel_rollout import BACKENDS, VesselRollout
from bgcrane.scenarios import VESSEL_SCENARIOS, get_scenario
from bgcrane.sea.vessel import MotionTable, motion_states

from ..engines.vessel_backend import VesselRig
from .scenario_runs import engine_law, mujoco_controller, trajectory_errors
from .vessel_energy import vessel_budget

__all__ = [
    "VESSEL_BUDGET_S",
    "VESSEL_CHECK_S",
    "VESSEL_STRIDE",
    "compiled_path_available",
    "prepare_kernels",
    "table_error",
    "vessel_compare",
    "vessel_long_compare",
    "wire_statistics",
]


def wire_statistics(t: np.ndarray, series: dict, static_n: float) -> dict[str, float]:
    """Tension figures of a run: mean, max, min [N], the dynamic amplification factor
    max / static, and the number of slack intervals (l ≤ l₀) and snaps (slack → taut).

    Args:
        t: times (T,) [s]. series: ``length``, ``stretch``, ``tension`` (T,).
        static_n: the static tension, the payload's weight m g [N].
    """
    tension = np.asarray(series["tension"])
    taut = np.asarray(series["stretch"]) > 0.0
    snaps = int(np.count_nonzero(taut[1:] & ~taut[:-1]))
    slack = int(np.count_nonzero(~taut[1:] & taut[:-1])) + int(not taut[0])
    return {
        "tension_mean_n": float(np.mean(tension)),
        "tension_max_n": float(np.max(tension)),
        "tension_min_n": float(np.min(tension)),
        "static_tension_n": float(static_n),
        "daf": float(np.max(tension) / static_n),
        "slack_intervals": slack,
        "snaps": snaps,
    }


def vessel_compare(scenario, *, dt: float, wire_semantics: str | None = None) -> dict:
    """Run a vessel scenario natively and in MuJoCo (the harness driving MuJoCo's stages on
    the prescribed vessel motion, :class:`validate.engines.vessel_backend.VesselRig`), the same RK4
    and step on both sides.

    Returns:
        dict: ``native``, ``mujoco`` (trajectories), ``errors``
        (:func:`validate.stages.scenario_runs.trajectory_errors`), ``wire_law``, ``series``
        (the native wire along the run plus ``tip`` (T, 3) and ``sway_deg`` (T,) and the
        ``root`` (T, 3) position), ``statistics`` (:func:`wire_statistics`).
    """

    s = get_scenario(scenario) if isinstance(scenario, str) else scenario
    law = engine_law(s) if wire_semantics is None else wire_semantics
    system = s.native_system(wire_semantics=law)
    q0, v0 = np.array(s.q0, float), np.array(s.v0, float)
    kw = dict(dt_s=dt, duration_s=s.duration_s, controller=s.controller)
    nat = integrate(system, q0, v0, **kw)
    rig = VesselRig(s.vessel, damping_n_m_s=s.damping_n_m_s, actuators=s.actuators)
    mj = integrate(rig, q0, v0, **kw)
    t = nat.t_s
    cols = {k: [] for k in ("length", "stretch", "tension", "rate")}
    tip, root = np.empty((len(t), 3)), np.empty((len(t), 3))
    for k, (q, v) in enumerate(zip(nat.q, nat.v, strict=True)):
        base = s.vessel.at(float(t[k]))
        w = system.wire_on_vessel(q, v, base)
        for key, value in zip(
            cols, (w.length_m, w.stretch_m, w.tension_n, w.rate_m_s), strict=True
        ):
            cols[key].append(value)
        tip[k], root[k] = w.tip_m, base.position
    series = {key: np.array(val) for key, val in cols.items()}
    d = nat.q[:, 3:] - tip
    series.update(
        tip=tip, root=root, sway_deg=np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), -d[:, 2]))
    )
    static = system.mass_kg * float(np.linalg.norm(system.gravity_m_s2))
    budget = vessel_budget(system, nat)
    return {
        "budget": budget,
        "native": nat,
        "mujoco": mj,
        "errors": trajectory_errors(nat, mj, joints=3),
        "wire_law": law,
        "series": series,
        "statistics": wire_statistics(t, series, static),
    }


#: The part of a long vessel run checked against MuJoCo [s] (a shorter run is checked whole);
#: the whole run is the compiled path's, held to the reference path by the tests. MuJoCo's
#: side is a Python loop over its stages (~40 us each): ~1 s for these 5 s; 10 minutes would
#: take ~2 min.
VESSEL_CHECK_S = 5.0
#: The part of a long run in the energy budget [s].
VESSEL_BUDGET_S = 3.0
#: Keep every this many steps of a long compiled run for the figure and the series.
VESSEL_STRIDE = 100


def table_error(table, motion, *, samples: int = 200, seed: int = 0) -> dict[str, float]:
    """How far a :class:`bgcrane.sea.vessel.MotionTable` is from the motion it tabulates: the
    largest difference of the degrees of freedom, their rates and accelerations at random
    times, relative to the largest degree of freedom's magnitude there."""
    rng = np.random.default_rng(seed)
    worst = np.zeros(3)
    for t in rng.uniform(0.0, table.duration_s, samples):
        for i, (mine, ref) in enumerate(zip(table.dofs(t), motion.dofs(t), strict=True)):
            worst[i] = max(worst[i], float(np.max(np.abs(mine - ref)) / np.max(np.abs(ref))))
    return {"position": worst[0], "velocity": worst[1], "acceleration": worst[2]}


def compiled_path_available() -> bool:
    """Whether the compiled path runs compiled (numba imports): then every vessel scenario
    runs on it; without, a run of at most :data:`VESSEL_CHECK_S` on the reference path."""

    return resolve_backend("auto", BACKENDS, "python") == "numba"


def _kernel_rollout(s, law: str, vessel):
    """The scenario's system on ``vessel`` and its
    :class:`bgcrane.offshore.vessel_rollout.VesselRollout` (whose kernel depends on the crane, the
    wire law and the controller, not on the motion: the vessel scenarios share one)."""

    system = dataclasses.replace(s, vessel=vessel).native_system(wire_semantics=law)
    return system, VesselRollout(system, controller=s.controller)


def prepare_kernels() -> float:
    """Build the vessel scenarios' kernels in this process: the rollout's, and the hold
    controller's MuJoCo's loop calls (:func:`validate.stages.scenario_runs.mujoco_controller`).
    The runner calls it before its workers fork, so that the two scenario jobs do not both
    compile them. Returns the seconds it took (0 without numba)."""

    if not compiled_path_available():
        return 0.0
    start = time.perf_counter()
    s = get_scenario(VESSEL_SCENARIOS[0])
    _, roll = _kernel_rollout(s, engine_law(s), s.vessel)
    roll.prepare()
    mujoco_controller(s, 1e-3, 1)
    return time.perf_counter() - start


def _sheave_and_root(system, table, t, q) -> tuple[np.ndarray, np.ndarray]:
    """The sheave's and the crane root's world positions (T, 3) at the kept states: the
    root's motion batched (:func:`bgcrane.sea.vessel.motion_states`), p + R p_tip(θ)."""

    base = motion_states(table, t)
    local = np.array([system.tip(theta)[0] for theta in q[:, :3]])
    return base.position + np.einsum("tij,tj->ti", base.rotation, local), base.position


def vessel_long_compare(scenario, *, dt: float, wire_semantics: str | None = None) -> dict:
    """A vessel run on the compiled path (:class:`bgcrane.offshore.vessel_rollout.VesselRollout`, on
    the sea's :class:`bgcrane.sea.vessel.MotionTable`): the whole run compiled, its first
    :data:`VESSEL_CHECK_S` (a shorter run: all of it) against MuJoCo on the same table, its
    first :data:`VESSEL_BUDGET_S` in the energy budget, the statistics over every step.

    Without numba the generated kernel runs uncompiled, ~300x slower: then only the checked
    part is run (``compiled`` False in the result).

    Returns:
        as :func:`vessel_compare` (``native`` and ``mujoco`` the checked part), plus
        ``long`` (the kept states of the whole run, every state if it is no longer than
        the check), ``check_s``, ``budget_s``, ``compiled``, ``table``
        (:func:`table_error`) and ``rollout_s`` (the compiled run's wall time).
    """

    s = get_scenario(scenario) if isinstance(scenario, str) else scenario
    law = engine_law(s) if wire_semantics is None else wire_semantics
    table = MotionTable(s.vessel, s.duration_s + dt)
    system, roll = _kernel_rollout(s, law, table)
    q0, v0 = np.array(s.q0, float), np.array(s.v0, float)
    check_s = min(VESSEL_CHECK_S, s.duration_s)
    head = roll.run(q0, v0, dt_s=dt, duration_s=check_s)
    compiled = roll.backend == "numba"
    long = head
    if compiled and s.duration_s > check_s:
        long = roll.run(q0, v0, dt_s=dt, duration_s=s.duration_s, stride=VESSEL_STRIDE)
    n = len(head["t"])
    m = min(n, round(VESSEL_BUDGET_S / dt) + 1)
    # The efforts the kernel held over each step (the hold controller's, traced).
    nat = Trajectory(
        head["t"], head["q"], head["v"], head["u"][:-1], wall_s=head["wall_s"], backend=roll.backend
    )
    part = Trajectory(
        nat.t_s[:m], nat.q[:m], nat.v[:m], nat.u[: m - 1], wall_s=nat.wall_s, backend=nat.backend
    )
    rig = VesselRig(table, damping_n_m_s=s.damping_n_m_s, actuators=s.actuators)
    rig.prepare(dt, check_s)
    # The hold controller as MuJoCo's loops call it: its traced effort compiled, bitwise
    # its efforts (a Python controller per step would take ~80 us of the ~250).
    ctrl = mujoco_controller(s, dt, round(check_s / dt))
    mj = integrate(rig, q0, v0, dt_s=dt, duration_s=check_s, controller=ctrl)
    tip, root = _sheave_and_root(system, table, long["t"], long["q"])
    series = {
        "tension": long["tension_n"],
        "stretch": long["stretch_m"],
        "sway_deg": long["sway_deg"],
        "tip": tip,
        "root": root,
    }
    return {
        "budget": vessel_budget(system, part),
        "budget_s": float(part.t_s[-1]),
        "native": nat,
        "mujoco": mj,
        "errors": trajectory_errors(nat, mj, joints=3),
        "wire_law": law,
        "series": series,
        "statistics": long["statistics"],
        "long": long,
        "check_s": check_s,
        "compiled": compiled,
        "table": table_error(table, s.vessel),
        "rollout_s": long["wall_s"],
    }
