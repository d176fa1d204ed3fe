"""MuJoCo's free joint in bgcrane's floating coordinates (:mod:`validate.stages.floating`).

Where a :class:`bgcrane.rigid.floating.FloatingModel`'s coordinates sit in a compiled MuJoCo
model with a free joint, with the conversions by the probed conventions
(:class:`FreeJointLayout`); MuJoCo's mass matrix, bias and accelerations and each body's
mass, COM and inertia at given states (:func:`free_joint_terms`); a free flight stepped by
MuJoCo's RK4 (:func:`free_flight_mujoco`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.rigid.floating import NV_ROOT, quaternion_to_rotation

from . import mujoco_backend as mb
from .mujoco_geometry import body_id, full_mass_matrix, mujoco_body
from .probes import probe_free_joint

__all__ = ["FreeJointLayout", "free_flight_mujoco", "free_joint_terms"]


class FreeJointLayout:
    """Where a FloatingModel's coordinates sit in a MuJoCo model with a free joint, and the
    conversions (:mod:`validate.stages.floating`'s docstring), by the probed conventions.

    Args:
        model: the :class:`bgcrane.rigid.floating.FloatingModel`.
        m: the compiled ``mujoco.MjModel``.
        path: its file, for messages.

    Raises:
        ModelFileError: the MJCF's first joint is not a free joint, or a URDF joint is missing.
    """

    def __init__(self, model, m, path):
        self.conventions = probe_free_joint()
        if m.njnt == 0 or int(m.jnt_type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise ModelFileError(
                path,
                "the MJCF has no free joint on its root body: it is not a floating-base model",
                element="joint 0",
            )
        self.free_body = int(m.jnt_bodyid[0])
        qadr, dadr = [], []
        for name in model.joint_names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ModelFileError(
                    path, "the MJCF has no joint of this name", element=f"joint '{name}'"
                )
            qadr.append(int(m.jnt_qposadr[j]))
            dadr.append(int(m.jnt_dofadr[j]))
        q0, d0 = int(m.jnt_qposadr[0]), int(m.jnt_dofadr[0])
        self.qpos_index = np.array([*range(q0, q0 + 7), *qadr])
        self.dof_index = np.array([*range(d0, d0 + 6), *dadr])
        self.nq, self.nv = m.nq, m.nv

    def _quat_to_mj(self, quat_xyzw):
        if self.conventions["quaternion"] == "wxyz":
            return np.concatenate([quat_xyzw[..., 3:], quat_xyzw[..., :3]], -1)
        return quat_xyzw

    def _quat_from_mj(self, quat):
        if self.conventions["quaternion"] == "wxyz":
            return np.concatenate([quat[..., 1:], quat[..., :1]], -1)
        return quat

    def transform(self, rot: np.ndarray) -> np.ndarray:
        """T with v_mj = T v (in bgcrane's order of coordinates), shape (nv, nv)."""

        nv = len(self.dof_index)
        t = np.eye(nv)
        if self.conventions["linear"] == "world":
            t[:3, :3] = rot
        if self.conventions["angular"] == "world":
            t[3:NV_ROOT, 3:NV_ROOT] = rot
        return t

    def to_mujoco(self, q: np.ndarray, v: np.ndarray):
        """(qpos, qvel) of MuJoCo for bgcrane's (q (nq,), v (nv,))."""

        rot = quaternion_to_rotation(q[3:7])
        qpos = np.zeros(self.nq)
        qvel = np.zeros(self.nv)
        qpos[self.qpos_index] = np.concatenate([q[:3], self._quat_to_mj(q[3:7]), q[7:]])
        qvel[self.dof_index] = self.transform(rot) @ v
        return qpos, qvel

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray):
        """bgcrane's (q, v) for MuJoCo's (qpos, qvel)."""

        x = qpos[self.qpos_index]
        quat = self._quat_from_mj(x[3:7])
        q = np.concatenate([x[:3], quat, x[7:]])
        v = self.transform(quaternion_to_rotation(quat)).T @ qvel[self.dof_index]
        return q, v

    def tdot_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ṫ v in MuJoCo's order of bgcrane's coordinates, shape (nv,)."""

        rot = quaternion_to_rotation(q[3:7])
        out = np.zeros(len(v))
        if self.conventions["linear"] == "world":
            out[:3] = rot @ np.cross(v[3:6], v[:3])
        return out


def free_joint_terms(model, mjcf: str, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
    """MuJoCo's side of the free-joint comparison at S states of the floating model.

    Each state (q (S, nq), v (S, nv)) is converted to MuJoCo's (qpos, qvel), the generalized
    forces T τ (τ (S, nv)) applied, ``mj_forward`` run.

    Returns:
        (layout, mass (S, nv, nv) from ``mj_fullM``, bias (S, nv) ``qfrc_bias``, qacc (S, nv),
        bodies): the matrices in MuJoCo's order of bgcrane's coordinates; ``bodies[k]`` one
        (mass [kg], world COM (3,) [m], world inertia about the COM (3, 3) [kg m^2]) per body
        of the model, the root first (the body of the free joint, whatever its name), each
        with its welded children.

    Raises:
        ModelFileError: no free joint on the root, or no MJCF body or joint of a URDF name.
    """
    m = mb.load_model(mjcf)
    d = mujoco.MjData(m)
    layout = FreeJointLayout(model, m, mjcf)
    ids = [layout.free_body]  # the root: the body of the free joint, whatever its name
    for b in model.chain.bodies:
        bid = body_id(m, b.name)
        if bid < 0:
            raise ModelFileError(
                mjcf, "the MJCF has no body for a URDF link", element=f"body '{b.name}'"
            )
        ids.append(bid)
    full = np.zeros((m.nv, m.nv))
    masses, biases, accs, bodies = [], [], [], []
    for k in range(len(q)):
        qpos, qvel = layout.to_mujoco(q[k], v[k])
        d.qpos[:], d.qvel[:] = qpos, qvel
        t = layout.transform(quaternion_to_rotation(q[k, 3:7]))
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[layout.dof_index] = t @ tau[k]
        mujoco.mj_forward(m, d)
        full_mass_matrix(m, d, full)
        masses.append(full[np.ix_(layout.dof_index, layout.dof_index)].copy())
        biases.append(d.qfrc_bias[layout.dof_index].copy())
        accs.append(d.qacc[layout.dof_index].copy())
        bodies.append([mujoco_body(m, d, bid) for bid in ids])
    return layout, np.array(masses), np.array(biases), np.array(accs), bodies


def free_flight_mujoco(model, mjcf: str, q0: np.ndarray, v0: np.ndarray, gravity: np.ndarray,
                       dt_s: float, steps: int):  # fmt: skip
    """MuJoCo's free flight from bgcrane's (q0 (nq,), v0 (nv,)): RK4 at ``dt_s`` [s] for
    ``steps`` steps under ``gravity`` (3,) [m/s^2], contacts and limits off.

    Returns:
        (q (steps+1, nq), v (steps+1, nv)) in bgcrane's coordinates.
    """
    m = mb.load_model(mjcf)
    m.opt.timestep = dt_s
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.gravity[:] = gravity
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT
    )
    d = mujoco.MjData(m)
    layout = FreeJointLayout(model, m, mjcf)
    d.qpos[:], d.qvel[:] = layout.to_mujoco(q0, v0)
    qm, vm = [q0], [v0]
    for _ in range(steps):
        mujoco.mj_step(m, d)
        a, b = layout.from_mujoco(d.qpos.copy(), d.qvel.copy())
        qm.append(a)
        vm.append(b)
    return np.array(qm), np.array(vm)
