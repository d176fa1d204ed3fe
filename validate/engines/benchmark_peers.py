"""The engines' side of the performance benchmark (:mod:`validate.stages.performance`).

Pinocchio's Python per-call loops over a batch of crane configurations
(:func:`pinocchio_loops`), and ``mujoco.rollout`` on the shipped crane's MJCF with a
persistent pool, advanced chunk by chunk (:func:`rollout_model`,
:func:`full_physics_states`, :class:`MujocoStepper`).
"""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
from mujoco import rollout

from .mujoco_backend import MujocoSystem, load_model

__all__ = ["MujocoStepper", "full_physics_states", "pinocchio_loops", "rollout_model"]


def pinocchio_loops(urdf_path: Path, q: np.ndarray, v: np.ndarray):
    """Pinocchio's two per-call loops over the crane's configurations q, v (batch, 3),
    converted beforehand to Pinocchio's (cos, sin) form of the continuous slew joint.

    Returns:
        (coriolis_loop, nle_loop): callables, each returning (M (batch, 3, 3), C q̇ (batch, 3),
        g (batch, 3)); the first by ``crba``, ``computeCoriolisMatrix`` and
        ``computeGeneralizedGravity`` (C q̇ formed vectorized), the second by ``crba``,
        ``nonLinearEffects`` and ``computeGeneralizedGravity`` (C q̇ = nle − g).
    """
    batch = q.shape[0]
    pm = pin.buildModelFromUrdf(str(urdf_path))
    pd = pm.createData()
    qp = np.empty((batch, pm.nq))
    for i in range(1, pm.njoints):
        j = pm.joints[i]
        if j.nq == 1:
            qp[:, j.idx_q] = q[:, i - 1]
        else:
            qp[:, j.idx_q], qp[:, j.idx_q + 1] = np.cos(q[:, i - 1]), np.sin(q[:, i - 1])
    qp_rows, v_rows = list(qp), list(v)

    def pin_coriolis_loop():
        m_out = np.empty((batch, 3, 3))
        c_out = np.empty((batch, 3, 3))
        g_out = np.empty((batch, 3))
        for i, (qi, vi) in enumerate(zip(qp_rows, v_rows, strict=True)):
            m_out[i] = pin.crba(pm, pd, qi)
            c_out[i] = pin.computeCoriolisMatrix(pm, pd, qi, vi)
            g_out[i] = pin.computeGeneralizedGravity(pm, pd, qi)
        return m_out, np.einsum("bij,bj->bi", c_out, v), g_out

    def pin_nle_loop():
        m_out = np.empty((batch, 3, 3))
        n_out = np.empty((batch, 3))
        g_out = np.empty((batch, 3))
        for i, (qi, vi) in enumerate(zip(qp_rows, v_rows, strict=True)):
            m_out[i] = pin.crba(pm, pd, qi)
            n_out[i] = pin.nonLinearEffects(pm, pd, qi, vi)
            g_out[i] = pin.computeGeneralizedGravity(pm, pd, qi)
        return m_out, n_out - g_out, g_out

    return pin_coriolis_loop, pin_nle_loop


def rollout_model(*, payload: bool, dt_s: float):
    """The shipped crane's MJCF (with or without its payload) set for the benchmark: RK4 at
    ``dt_s`` [s], joint limits off (the native model has none); (model, its MujocoSystem)."""
    model = load_model("crane", without_payload=not payload)
    model.opt.timestep = dt_s
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)  # native has no limits
    return model, MujocoSystem.from_model(model)


def full_physics_states(model, msys, q0, v0) -> np.ndarray:
    """MuJoCo's full-physics state of each (q0, v0) row (batch, n), shape (batch, state size)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.empty((q0.shape[0], mujoco.mj_stateSize(model, spec)))
    for i in range(q0.shape[0]):
        msys.set_state(q0[i], v0[i])
        mujoco.mj_getState(model, msys.data, out[i], spec)
    return out


class MujocoStepper:
    """``mujoco.rollout`` with a persistent pool, advanced chunk by chunk (each chunk's full
    state history stays small); the last state of a chunk starts the next."""

    def __init__(self, model, msys, init: np.ndarray, nthread: int):
        self.model, self.nthread = model, nthread
        self.datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
        self.pool = rollout.Rollout(nthread=nthread)
        self.state = init
        self.qpos = 1 + msys.qpos_index  # the full-physics state is (time, qpos, qvel, ...)
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def advance(self, steps: int) -> np.ndarray:
        """Run ``steps`` steps; the coordinates after each, shape (batch, steps, n)."""
        ctrl = np.zeros((self.state.shape[0], steps, self.model.nu))
        wall, cpu = time.perf_counter(), time.process_time()
        hist, _ = self.pool.rollout(self.model, self.datas, self.state, ctrl)
        self.wall_s += time.perf_counter() - wall
        self.cpu_s += time.process_time() - cpu
        self.state = hist[:, -1]
        return hist[:, :, self.qpos]

    def close(self) -> None:
        """Stop the thread pool."""
        self.pool.close()
