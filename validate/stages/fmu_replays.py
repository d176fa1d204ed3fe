"""The engines' side of the FMU check: the FMU's recorded columns in the robot's coordinates,
Pinocchio (ABA, RK4) and MuJoCo (RK4, stepped by :mod:`validate.engines.mujoco_replay`)
replaying its joint efforts open loop from its initial state, and the robot file's energy at
the FMU's states against the work of those efforts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.numerics.integrators import rk4_step

from ..engines.mujoco_replay import replay_efforts
from .fmu_map import FmuMap
from .fmu_runs import SandboxRun

__all__ = ["Recorded", "energy_balance", "recorded", "replay_mujoco", "replay_pinocchio"]


@dataclass
class Recorded:
    """The FMU's trajectory in the robot's coordinates: q, v (N+1, n) [rad, rad/s or m, m/s];
    tau_act, tau_passive (N+1, n) [N.m or N]; port_power (N+1,) [W]; and the dynamics
    blocks (N+1, n, n) / (N+1, n) or None."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau_act: np.ndarray
    tau_passive: np.ndarray
    port_power: np.ndarray | None
    mass: np.ndarray | None
    coriolis: np.ndarray | None
    ic_effort: np.ndarray | None


def recorded(fmap: FmuMap, run: SandboxRun) -> Recorded:
    """The child's columns turned into the robot's coordinates (:class:`JointMap`)."""
    col = {name: run.values[:, i] for i, name in enumerate(fmap.read_list())}
    n = len(fmap.joints)
    q = np.column_stack([j.scale * col[j.angle] + j.offset for j in fmap.joints])
    v = np.column_stack([j.scale * col[j.rate] for j in fmap.joints])

    def effort(which):
        return np.column_stack(
            [sum((s * col[nm] for s, nm in getattr(j, which)), np.zeros_like(q[:, 0])) / j.scale
             for j in fmap.joints]
        )  # fmt: skip

    def mat(names, shape):
        if names is None:
            return None
        return np.stack([col[nm] for nm in names], axis=1).reshape(len(run.time_s), *shape)

    port = None
    if fmap.ports:
        port = sum(col[e] * col[f] for e, f in fmap.ports)
    return Recorded(
        run.time_s, q, v, effort("effort"), effort("passive"), port,
        mat(fmap.mass, (n, n)), mat(fmap.coriolis, (n, n)), mat(fmap.ic_effort, (n,)),
    )  # fmt: skip


def _held(tau: np.ndarray) -> np.ndarray:
    """The effort held over each step: the mean of its two ends, (N, n)."""
    return 0.5 * (tau[:-1] + tau[1:])


def replay_pinocchio(pm, rec: Recorded, h: float) -> np.ndarray:
    """Pinocchio's ABA under RK4 from the FMU's initial state with its efforts, q (N+1, n)."""

    class Driven:  # the integrators' System: Pinocchio's ABA with the efforts as u
        n = nu = len(rec.q[0])

        @staticmethod
        def acceleration(q, v, u, *, implicit_dt=0.0):
            return pm.forward_dynamics(q, v, u)

    tau = _held(rec.tau_act + rec.tau_passive)
    q, v = rec.q[0].copy(), rec.v[0].copy()
    out = np.empty_like(rec.q)
    out[0] = q
    for k in range(len(tau)):
        q, v = rk4_step(Driven, q, v, tau[k], h)
        out[k + 1] = q
    return out


def replay_mujoco(mjcf: Path, joint_names, rec: Recorded, h: float, gravity: float) -> np.ndarray:
    """MuJoCo (RK4, step h, the map's gravity) from the FMU's initial state, q (N+1, n)."""
    tau = _held(rec.tau_act + rec.tau_passive)
    return replay_efforts(mjcf, joint_names, rec.q[0], rec.v[0], tau, h, gravity)


def _cumtrapz(p: np.ndarray, h: float) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * h * (p[1:] + p[:-1]))])


def energy_balance(pm, rec: Recorded, h: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(relative error, ΔE (N+1,) [J], work (N+1,) [J]): T + V from Pinocchio at the FMU's
    states against the trapezoidal work of every joint effort."""
    energy = pm.kinetic_energy(rec.q, rec.v) + pm.potential_energy(rec.q)
    work = _cumtrapz(np.sum((rec.tau_act + rec.tau_passive) * rec.v, axis=1), h)
    de = energy - energy[0]
    scale = max(np.abs(de).max(), np.abs(work).max(), 1e-300)
    return float(np.abs(de - work).max() / scale), de, work
