"""What a compiled MJCF holds of a chain's bodies and joints, for the geometry stages.

A body's mass, world COM and world inertia about the COM with its welded children
(:func:`mujoco_body`), the hinge and slide joints (:func:`one_dof_joints`), a body or joint by
name (:func:`body_id`, :func:`joint_id`), and MuJoCo's joint-space mass matrix at the state
its data holds (:func:`full_mass_matrix`).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = [
    "body_id",
    "full_mass_matrix",
    "joint_id",
    "mujoco_body",
    "one_dof_joints",
    "welded_subtree",
]


def welded_subtree(m, body: int) -> list[int]:
    """The body and its descendants attached to it without any joint."""
    out = [body]
    for child in range(m.nbody):
        if child != body and m.body_parentid[child] in out and m.body_jntnum[child] == 0:
            out.append(child)
    return out


def mujoco_body(m, d, body: int):
    """(mass, world COM, world inertia about the COM) of a MuJoCo body and its welded children."""
    parts = []
    for b in welded_subtree(m, body):
        mass = float(m.body_mass[b])
        if mass == 0.0:
            continue
        rot = d.ximat[b].reshape(3, 3)
        parts.append((mass, d.xipos[b].copy(), rot @ np.diag(m.body_inertia[b]) @ rot.T))
    total = sum(p[0] for p in parts)
    if total == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(p[0] * p[1] for p in parts) / total
    inertia = np.zeros((3, 3))
    for mass, c, i_c in parts:
        dd = c - com
        inertia += i_c + mass * (dd @ dd * np.eye(3) - np.outer(dd, dd))
    return total, com, inertia


def one_dof_joints(m) -> list[int]:
    """The indices of the compiled model's hinge and slide joints, in order."""
    return [
        i for i in range(m.njnt)
        if int(m.jnt_type[i])
        in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    ]  # fmt: skip


def body_id(m, name: str) -> int:
    """The index of the body of this name, −1 when the model has none."""
    return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name))


def joint_id(m, name: str) -> int:
    """The index of the joint of this name, −1 when the model has none."""
    return int(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name))


def full_mass_matrix(m, d, full: np.ndarray) -> np.ndarray:
    """``mj_fullM`` of the state ``d`` holds (after ``mj_forward``), written into ``full``
    (nv, nv) and returned."""
    mujoco.mj_fullM(m, d, full)
    return full
