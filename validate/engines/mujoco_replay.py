"""MuJoCo replaying joint efforts open loop: RK4 at a fixed step from an initial state, the
efforts applied as generalized forces (the FMU check's MuJoCo side,
:func:`validate.stages.fmu_replays.replay_mujoco`)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from bgcrane.errors import ModelFileError

from .mujoco_backend import load_model

__all__ = ["replay_efforts"]


def replay_efforts(mjcf: Path, joint_names, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray,
                   h: float, gravity: float) -> np.ndarray:  # fmt: skip
    """MuJoCo (RK4, step h [s], gravity [m/s^2] down z) from (q0, v0) (n,) with the effort
    ``tau[k]`` (N, n) held over step k, the joints named ``joint_names``; q (N+1, n).

    Raises:
        ModelFileError: the MJCF lacks a joint, or has other degrees of freedom.
    """
    m = load_model(mjcf)
    m.opt.timestep = h
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.gravity[:] = (0.0, 0.0, -gravity)
    d = mujoco.MjData(m)
    try:
        qadr = [m.joint(nm).qposadr[0] for nm in joint_names]
        dadr = [m.joint(nm).dofadr[0] for nm in joint_names]
    except KeyError as exc:
        raise ModelFileError(mjcf, f"no joint {exc} of the URDF") from None
    if m.nv != len(joint_names):
        raise ModelFileError(mjcf, f"{m.nv} degrees of freedom, the URDF has {len(joint_names)}")
    d.qpos[qadr], d.qvel[dadr] = q0, v0
    mujoco.mj_forward(m, d)
    out = np.empty((len(tau) + 1, len(q0)))
    out[0] = q0
    for k in range(len(tau)):
        d.qfrc_applied[dadr] = tau[k]
        mujoco.mj_step(m, d)
        out[k + 1] = d.qpos[qadr]
    return out
