"""Pinocchio as a reference: the same URDF through ``pin.buildModelFromUrdf``, batched calls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from bgcrane.errors import EngineError, InputError

__all__ = ["FloatingPinocchioModel", "PinocchioModel", "body_twists"]


class PinocchioModel:
    """A fixed-base Pinocchio model of a URDF, called with bgcrane's joint coordinates.

    Conventions applied explicitly:

    * fixed base (``buildModelFromUrdf`` without a root joint); fixed joints are merged into
      their parent body and kept as frames, as bgcrane does;
    * joint order: Pinocchio's depth-first order, checked equal to ``joint_names``;
    * configuration: a continuous joint has nq = 2 in Pinocchio, (cos θ, sin θ); bgcrane
      uses θ. :meth:`to_pin_q` converts; velocities and efforts are the same (nv = 1);
    * gravity: Pinocchio's default, 9.81 m/s² along −z;
    * Jacobians: ``LOCAL_WORLD_ALIGNED``, rows (linear; angular).

    With ``floating=True`` the root is Pinocchio's ``JointModelFreeFlyer``, and q, v are
    :class:`bgcrane.rigid.floating.FloatingModel`'s, which are Pinocchio's: q = (position,
    quaternion x y z w, joints), v = (local linear, local angular, joint rates).

    Args:
        urdf_path: the URDF file.
        joint_names: the native joint order, to check against Pinocchio's.
        floating: a free-flyer root.

    Raises:
        EngineError: Pinocchio cannot build the model, or its joints differ.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        joint_names: tuple[str, ...] | None = None,
        *,
        floating: bool = False,
    ):

        self._pin = pin
        self.path = Path(urdf_path)
        self.floating = floating
        try:
            if floating:
                self.model = pin.buildModelFromUrdf(str(self.path), pin.JointModelFreeFlyer())
            else:
                self.model = pin.buildModelFromUrdf(str(self.path))
        except (RuntimeError, ValueError) as exc:
            raise EngineError(
                "pinocchio", f"buildModelFromUrdf failed: {exc}", path=self.path
            ) from None
        self.data = self.model.createData()
        first = 2 if floating else 1  # names[0] is the universe; then the free flyer
        names = tuple(self.model.names[first:])
        if joint_names is not None and names != tuple(joint_names):
            raise EngineError(
                "pinocchio",
                f"joint order {names} differs from bgcrane's {tuple(joint_names)}",
                path=self.path,
            )
        self.joint_names = names
        self.nv = self.model.nv
        self._idx_q = [self.model.joints[i].idx_q for i in range(first, self.model.njoints)]
        self._nq = [self.model.joints[i].nq for i in range(first, self.model.njoints)]
        self._root_nq = 7 if floating else 0  # q[:7] passes through unchanged
        self.gravity_m_s2 = np.array(self.model.gravity.linear)

    def to_pin_q(self, q: np.ndarray) -> np.ndarray:
        """bgcrane's q (n,) to Pinocchio's configuration (nq,): (cos, sin) for continuous
        (on a floating base, q's first seven entries, the root's, are copied)."""
        q = np.asarray(q, dtype=float)
        size = self.nv + (1 if self.floating else 0)
        if q.shape != (size,):
            raise InputError("q", f"shape ({size},)", f"shape {q.shape}")
        out = np.empty(self.model.nq)
        out[: self._root_nq] = q[: self._root_nq]
        q = q[self._root_nq :] if self.floating else q
        for i, (iq, nq) in enumerate(zip(self._idx_q, self._nq, strict=True)):
            if nq == 1:
                out[iq] = q[i]
            else:
                out[iq], out[iq + 1] = np.cos(q[i]), np.sin(q[i])
        return out

    def _map(self, fn, *arrays):
        arrays = [np.asarray(a, dtype=float) for a in arrays]
        single = arrays[0].ndim == 1
        batch = [np.atleast_2d(a) for a in arrays]
        out = np.array([fn(self.to_pin_q(row[0]), *row[1:]) for row in zip(*batch, strict=True)])
        return out[0] if single else out

    def mass_matrix(self, q) -> np.ndarray:
        """``crba`` (fully symmetric in Pinocchio >= 4), shape (n, n) or (batch, n, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp: pin.crba(model, data, qp).reshape(model.nv, model.nv), q)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """``computeCoriolisMatrix``, shape (n, n) or (batch, n, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(
            lambda qp, vv: pin.computeCoriolisMatrix(model, data, qp, vv).reshape(
                model.nv, model.nv
            ),
            q,
            v,
        )

    def gravity_torque(self, q) -> np.ndarray:
        """``computeGeneralizedGravity``, shape (n,) or (batch, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp: pin.computeGeneralizedGravity(model, data, qp).copy(), q)

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """``nonLinearEffects`` = C v + g, shape (n,) or (batch, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp, vv: pin.nonLinearEffects(model, data, qp, vv).copy(), q, v)

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """``rnea``, shape (n,) or (batch, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp, vv, aa: pin.rnea(model, data, qp, vv, aa).copy(), q, v, a)

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """``aba`` (argument order q, v, τ), shape (n,) or (batch, n)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp, vv, tt: pin.aba(model, data, qp, vv, tt).copy(), q, v, tau)

    def kinetic_energy(self, q, v) -> np.ndarray:
        """``computeKineticEnergy`` [J], shape () or (batch,)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp, vv: pin.computeKineticEnergy(model, data, qp, vv), q, v)

    def potential_energy(self, q) -> np.ndarray:
        """``computePotentialEnergy`` [J], shape () or (batch,)."""
        pin, model, data = self._pin, self.model, self.data
        return self._map(lambda qp: pin.computePotentialEnergy(model, data, qp), q)

    def frame_jacobian(self, q, frame: str) -> np.ndarray:
        """``computeFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``, shape (6, n) or (batch, 6, n)."""
        pin, model, data = self._pin, self.model, self.data
        if not model.existFrame(frame):
            raise InputError("frame", "a frame of the Pinocchio model", repr(frame))
        fid = model.getFrameId(frame)
        return self._map(
            lambda qp: pin.computeFrameJacobian(
                model, data, qp, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ).reshape(6, model.nv),
            q,
        )

    def frame_position(self, q, frame: str) -> np.ndarray:
        """World position of a frame [m], shape (3,) or (batch, 3)."""
        pin, model, data = self._pin, self.model, self.data
        fid = model.getFrameId(frame)

        def one(qp):
            pin.framesForwardKinematics(model, data, qp)
            return data.oMf[fid].translation.copy()

        return self._map(one, q)


class FloatingPinocchioModel:
    """Pinocchio's model of a URDF on a free-flyer root, to judge moving-base dynamics.

    Pinocchio's free flyer has q = (p, quaternion (x, y, z, w), joints) and v = (Rᵀ ṗ, Rᵀ ω,
    joint rates): the root's velocity in its **local** frame (a continuous joint again has
    (cos, sin) in q). A prescribed root motion in world coordinates (a
    :class:`bgcrane.BaseState`) becomes the local twist (Rᵀ ṗ, Rᵀ ω) and the local
    acceleration (Rᵀ p̈ − ω_l × v_l, Rᵀ ω̇); ``rnea`` with it gives the joint efforts.

    Args:
        urdf_path: the URDF file.
        joint_names: the native joint order, checked against Pinocchio's (after the root).
    """

    def __init__(self, urdf_path, joint_names: tuple[str, ...] | None = None):

        self._pin = pin
        try:
            self.model = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as exc:
            raise EngineError(
                "pinocchio", f"buildModelFromUrdf failed: {exc}", path=urdf_path
            ) from None
        self.data = self.model.createData()
        self._fixed = PinocchioModel(urdf_path, joint_names)

    def _root(self, base, k: int):
        """(q, v, a) of the free-flyer root for state ``k`` of a (possibly batched) base."""
        pin = self._pin

        def pick(x):  # a (3,) vector shared by the batch, or row k of (batch, 3)
            return x if x.ndim == 1 else x[k]

        rot = base.rotation if base.rotation.ndim == 2 else base.rotation[k]
        rt = rot.T
        v_l = rt @ pick(base.linear_velocity)
        w_l = rt @ pick(base.angular_velocity)
        a_l = rt @ pick(base.linear_acceleration) - np.cross(w_l, v_l)
        al_l = rt @ pick(base.angular_acceleration)
        q_root = np.concatenate([pick(base.position), pin.Quaternion(rot).coeffs()])
        return q_root, np.concatenate([v_l, w_l]), np.concatenate([a_l, al_l])

    def _pin_states(self, q, v, x, base):
        """(k, Pinocchio's q, v, the root's local acceleration, row k of x) per state."""
        q, v, x = (np.atleast_2d(np.asarray(y, float)) for y in (q, v, x))
        for k in range(len(q)):
            qr, vr, ar = self._root(base, k)
            yield (
                k,
                np.concatenate([qr, self._fixed.to_pin_q(q[k])]),
                np.concatenate([vr, v[k]]),
                ar,
                x[k],
            )

    def inverse_dynamics(self, q, v, a, base) -> np.ndarray:
        """Joint efforts of ``rnea`` with the root moving as ``base``, shape (batch, n)."""
        pin = self._pin
        out = np.empty_like(np.atleast_2d(np.asarray(q, float)))
        for k, qp, vp, ar, ak in self._pin_states(q, v, a, base):
            out[k] = pin.rnea(self.model, self.data, qp, vp, np.concatenate([ar, ak]))[6:]
        return out

    def forward_dynamics(self, q, v, tau, base) -> np.ndarray:
        """Joint accelerations with the root's motion prescribed: crba's joint block M_jj and
        ``rnea`` at zero joint acceleration, M_jj q̈ = τ − rnea(q, v, (a_root, 0))_j."""
        pin = self._pin
        out = np.empty_like(np.atleast_2d(np.asarray(q, float)))
        for k, qp, vp, ar, tk in self._pin_states(q, v, tau, base):
            bias = pin.rnea(self.model, self.data, qp, vp, np.concatenate([ar, 0.0 * tk]))[6:]
            m = pin.crba(self.model, self.data, qp)[6:, 6:]
            out[k] = np.linalg.solve(m, tk - bias)
        return out


def body_twists(pm: PinocchioModel, q: np.ndarray, v: np.ndarray):
    """Per-body COM position and velocity (world), local twist at the COM and energy, at the
    states q, v (S, n): com, vcom (S, nb, 3) [m, m/s], twist (S, nb, 6) (linear, angular) [m/s,
    rad/s] in the body's axes, energy (S, nb) [J] (nb Pinocchio's joints but the universe)."""
    model, data = pm.model, pm.data
    nb = model.njoints - 1
    S = q.shape[0]
    com = np.zeros((S, nb, 3))
    vcom = np.zeros((S, nb, 3))
    twist = np.zeros((S, nb, 6))
    energy = np.zeros((S, nb))
    for s in range(S):
        pin.forwardKinematics(model, data, pm.to_pin_q(q[s]), v[s])
        for j in range(1, model.njoints):
            oMi = data.oMi[j]
            lever = np.array(model.inertias[j].lever)
            vel = data.v[j]
            w = np.array(vel.angular)
            vl = np.array(vel.linear) + np.cross(w, lever)
            com[s, j - 1] = np.array(oMi.act(lever))
            vcom[s, j - 1] = np.array(oMi.rotation) @ vl
            twist[s, j - 1, :3] = vl
            twist[s, j - 1, 3:] = w
            vv = np.array(vel.vector)
            energy[s, j - 1] = 0.5 * vv @ np.array(model.inertias[j].matrix()) @ vv
    return com, vcom, twist, energy
