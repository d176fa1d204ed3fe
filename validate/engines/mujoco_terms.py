"""MuJoCo's terms at given states, for the formula audits (:mod:`validate.audit`).

The joint-space M, g, C q̇ and the τ of inverse dynamics of an MJCF at S states
(:func:`joint_space_terms`); the actuators' lengths, moments and joint forces under given
actuator forces (:func:`actuator_terms`); the wire tendon's constants (:func:`wire_tendon`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .mujoco_backend import MujocoSystem, load_model

__all__ = ["actuator_terms", "joint_space_terms", "wire_tendon"]


def joint_space_terms(mjcf: str, dof: int, q: np.ndarray, qd: np.ndarray, acc: np.ndarray):
    """MuJoCo's M (S, n, n), g (S, n), C q̇ (S, n) and τ = ID(q, q̇, q̈) (S, n) at the states
    q, qd, acc (S, n) of the first ``dof`` = n coordinates (the others at rest): g is
    ``qfrc_bias`` at rest, C q̇ the bias at q̇ less g, τ ``qfrc_inverse``.

    Returns:
        dict ``M``, ``g``, ``Cqd``, ``tau``.
    """
    system = MujocoSystem.from_model(load_model(mjcf))
    mm, dd = system.model, system.data
    idx = system.dof_index[:dof]
    full = np.zeros((mm.nv, mm.nv))
    ms, gs, bs, taus = [], [], [], []
    for k in range(len(q)):
        x = np.zeros(system.n)
        x[:dof] = q[k]
        system.set_state(x, np.zeros(system.n))
        mujoco.mj_forward(mm, dd)
        mujoco.mj_fullM(mm, dd, full)
        ms.append(full[np.ix_(idx, idx)].copy())
        gs.append(dd.qfrc_bias[idx].copy())
        w = np.zeros(system.n)
        w[:dof] = qd[k]
        system.set_state(x, w)
        mujoco.mj_forward(mm, dd)
        bs.append(dd.qfrc_bias[idx].copy())
        dd.qacc[:] = 0.0
        dd.qacc[idx] = acc[k]
        mujoco.mj_inverse(mm, dd)
        taus.append(dd.qfrc_inverse[idx].copy())
    g_mj = np.array(gs)
    return {
        "M": np.array(ms),
        "g": g_mj,
        "Cqd": np.array(bs) - g_mj,
        "tau": np.array(taus),
    }


def actuator_terms(mj: MujocoSystem, ids, q: np.ndarray, force: np.ndarray):
    """The actuators ``ids`` (k,) of a system at the coordinates q (S, n), the others' controls
    zero and theirs ``force`` (S, k) [N or N.m].

    Returns:
        (lengths (S, k) [m], moments (S, nv, k) (dL/dq)ᵀ, qfrc_actuator (S, nv) [N.m or N]).
    """
    S = q.shape[0]
    lengths = np.zeros((S, len(ids)))
    moments = np.zeros((S, len(mj.dof_index), len(ids)))
    qfrc = np.zeros((S, len(mj.dof_index)))
    for s in range(S):
        moments[s] = mj.actuator_moments(q[s])[ids].T
        lengths[s] = mj.actuator_lengths()[ids]
        mj.data.ctrl[:] = 0.0
        mj.data.ctrl[ids] = force[s]
        mujoco.mj_forward(mj.model, mj.data)
        qfrc[s] = mj.data.qfrc_actuator[mj.dof_index]
    return lengths, moments, qfrc


def wire_tendon(m) -> tuple[int, float, float, float]:
    """The tendon ``wire`` of a compiled model: (its index, stiffness [N/m], damping [N s/m],
    rest length [m] (the upper end of its ``springlength``))."""
    tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "wire")
    k_mj = float(m.tendon_stiffness[tid])
    c_mj = float(m.tendon_damping[tid])
    l0 = float(m.tendon_lengthspring[tid][1])
    return tid, k_mj, c_mj, l0
