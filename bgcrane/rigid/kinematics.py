"""The kinematics of a kinematic tree at a batch of configurations, and the frames and
Jacobians of :class:`bgcrane.rigid.model.Model`.

:class:`Kinematics` holds each body's world pose, joint motion subspace and spatial inertia
(the spatial-algebra path's one pass over the tree that M, C, g and the energies read);
:class:`TreeKinematics` is the part of ``Model`` that answers where things are and how fast
they move: frame and point positions, placements, the Pinocchio-convention frame Jacobians
(``LOCAL_WORLD_ALIGNED``, rows linear; angular) and the centre-of-mass Jacobians. Lengths [m],
angles [rad].
"""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError
from bgcrane.io.chain import Chain
from bgcrane.numerics.spatial import axis_rotation, spatial_inertia_world

__all__ = ["Kinematics", "TreeKinematics", "ancestry", "frame_of", "subtree_sums"]


def subtree_sums(x: np.ndarray, parents) -> np.ndarray:
    """``out[:, i] = x[:, i] + Σ out[:, c]`` over the children c of body i: each body's sum
    over its subtree, x shape (batch, n, ...). For a chain, the reversed cumulative sum."""
    out = x.copy()
    for i in range(len(parents) - 1, -1, -1):
        p = parents[i]
        if p >= 0:
            out[:, p] = out[:, p] + out[:, i]
    return out


def ancestry(parents) -> np.ndarray:
    """``A[a, b] = 1`` when body a is body b or one of its ancestors, else 0, shape (n, n).
    For a chain, the upper triangle."""
    n = len(parents)
    a = np.zeros((n, n))
    for b in range(n):
        i = b
        while i >= 0:
            a[i, b] = 1.0
            i = parents[i]
    return a


class Kinematics:
    """World poses and joint motion subspaces of a tree at a batch of configurations.

    Attributes:
        rotation: body rotations in the world, shape (batch, n, 3, 3).
        position: body frame origins in the world [m], shape (batch, n, 3).
        axis: joint axes in world coordinates, shape (batch, n, 3).
        S: joint motion subspaces in the world frame at the world origin, (v, ω) order,
            shape (batch, n, 6).
        com: body centres of mass in the world [m], shape (batch, n, 3).
        inertia: body spatial inertias about the world origin in world axes, shape
            (batch, n, 6, 6).
        composite: ``composite[:, i]``, the sum of ``inertia`` over body i's subtree (for a
            chain Σ_{l ≥ i}), shape (batch, n, 6, 6).
    """

    def __init__(self, chain: Chain, q: np.ndarray):
        n = chain.dof
        batch = q.shape[0]
        self.rotation = np.empty((batch, n, 3, 3))
        self.position = np.empty((batch, n, 3))
        self.axis = np.empty((batch, n, 3))
        self.S = np.empty((batch, n, 6))
        self.com = np.empty((batch, n, 3))
        self.inertia = np.empty((batch, n, 6, 6))
        root_rot = np.broadcast_to(np.eye(3), (batch, 3, 3))
        root_pos = np.zeros((batch, 3))
        for i, (joint, body) in enumerate(zip(chain.joints, chain.bodies, strict=True)):
            p = chain.parents[i]
            rot, pos = (root_rot, root_pos) if p < 0 else (self.rotation[:, p], self.position[:, p])
            r0 = joint.origin[:3, :3]
            pos = pos + rot @ joint.origin[:3, 3]
            rot = rot @ r0
            axis_w = rot @ joint.axis
            if joint.is_revolute:
                rot = rot @ axis_rotation(joint.axis, q[:, i])
                self.S[:, i, :3] = np.cross(pos, axis_w)
                self.S[:, i, 3:] = axis_w
            else:
                pos = pos + axis_w * q[:, i, None]
                self.S[:, i, :3] = axis_w
                self.S[:, i, 3:] = 0.0
            self.rotation[:, i] = rot
            self.position[:, i] = pos
            self.axis[:, i] = axis_w
            self.com[:, i] = pos + rot @ body.com_m
            i_world = rot @ body.inertia_com @ np.swapaxes(rot, -1, -2)
            self.inertia[:, i] = spatial_inertia_world(body.mass_kg, self.com[:, i], i_world)
        self.composite = subtree_sums(self.inertia, chain.parents)


def frame_of(chain: Chain, frame: str):
    """The :class:`bgcrane.io.urdf.Frame` of a link name, or an InputError listing the names."""
    try:
        return chain.frames[frame]
    except KeyError:
        raise InputError("frame", f"one of {sorted(chain.frames)}", repr(frame)) from None


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product, shape (batch, n); the same arithmetic for any batch."""
    return (m @ v[..., None])[..., 0]


class TreeKinematics:
    """The kinematics part of :class:`bgcrane.rigid.model.Model` (a mixin: it reads the
    model's ``chain``, ``dof``, ``tip_frame``, ``_ancestry`` and argument handling ``_args``,
    ``_batch``, ``_out``); every method takes q (n,) or (batch, n)."""

    def _kinematics(self, qb: np.ndarray) -> Kinematics:
        """Kinematics at a batch qb (batch, n), kept for the last batch seen.

        Callers ask for several quantities at one state (M, C, g, energies); the kinematics
        are a pure function of q, so the last result is reused when q's values repeat. The
        object is shared: nothing may write into it.
        """
        key = (qb.shape, qb.tobytes())
        last = self._last_kinematics
        if last is not None and last[0] == key:
            return last[1]
        kin = Kinematics(self.chain, qb)
        self._last_kinematics = (key, kin)
        return kin

    def kinematics(self, q) -> Kinematics:
        """Body poses, joint motion subspaces and inertias at q, shape (batch, n) or (n,)."""
        return Kinematics(self.chain, self._batch("q", q))

    def integrate(self, q, v, dt: float = 1.0) -> np.ndarray:
        """q + v dt, the configuration reached with the constant velocity v after dt [s]
        (as ``pinocchio.integrate``; a floating base needs more), shape of q."""
        single, qb, (vb,) = self._args(q, ("v", v))
        return self._out(single, qb + vb * float(dt))

    # ------------------------------------------------------------------ frames
    def _frame(self, frame: str):
        return frame_of(self.chain, frame)

    def _body_pose(self, kin: Kinematics, body: int, batch: int):
        if body < 0:
            return np.broadcast_to(np.eye(3), (batch, 3, 3)), np.zeros((batch, 3))
        return kin.rotation[:, body], kin.position[:, body]

    def point_position(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of a point fixed in a link [m].

        Args:
            q: configuration, shape (n,) or (batch, n).
            link: URDF link (or fixed frame) name.
            point_m: the point in that link's frame [m], shape (3,).

        Returns:
            Position, shape (3,) or (batch, 3).
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        return self._out(single, self._point(kin, qb.shape[0], link, point_m))

    def _point(self, kin, batch, link, point_m):
        fr = self._frame(link)
        rot, pos = self._body_pose(kin, fr.body, batch)
        local = fr.placement[:3, :3] @ np.asarray(point_m, dtype=float) + fr.placement[:3, 3]
        return pos + rot @ local

    def point_jacobian(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Jacobian of the world velocity of a point fixed in a link.

        Args:
            q: configuration, shape (n,) or (batch, n).
            link: URDF link (or fixed frame) name.
            point_m: the point in that link's frame [m], shape (3,).

        Returns:
            ``J`` with ``ṗ = J q̇``, shape (3, n) or (batch, 3, n).
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        batch = qb.shape[0]
        p = self._point(kin, batch, link, point_m)
        return self._out(single, self._linear_jacobian(kin, batch, self._frame(link).body, p))

    def _linear_jacobian(self, kin, batch, body, p):
        jac = np.zeros((batch, 3, self.dof))
        for j in np.flatnonzero(self._ancestry[:, body]) if body >= 0 else ():
            # Velocity of the point = v_O + ω × p with (v_O, ω) the column S_j.
            jac[:, :, j] = kin.S[:, j, :3] + np.cross(kin.S[:, j, 3:], p)
        return jac

    def frame_position(self, q, frame: str) -> np.ndarray:
        """World position of a frame's origin [m], shape (3,) or (batch, 3)."""
        return self.point_position(q, frame)

    def frame_placement(self, q, frame: str) -> np.ndarray:
        """World pose of a frame, homogeneous, shape (4, 4) or (batch, 4, 4)."""
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        fr = self._frame(frame)
        rot, pos = self._body_pose(kin, fr.body, qb.shape[0])
        out = np.zeros((qb.shape[0], 4, 4))
        out[:, :3, :3] = rot @ fr.placement[:3, :3]
        out[:, :3, 3] = pos + rot @ fr.placement[:3, 3]
        out[:, 3, 3] = 1.0
        return self._out(single, out)

    def frame_jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Frame Jacobian in Pinocchio's ``LOCAL_WORLD_ALIGNED`` convention.

        Args:
            q: configuration, shape (n,) or (batch, n).
            frame: frame name (default: :attr:`tip_frame`).

        Returns:
            ``J`` with rows (velocity of the frame origin; angular velocity), world axes,
            shape (6, n) or (batch, 6, n).
        """
        frame = self.tip_frame if frame is None else frame
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        batch = qb.shape[0]
        fr = self._frame(frame)
        p = self._point(kin, batch, frame, (0.0, 0.0, 0.0))
        jac = np.zeros((batch, 6, self.dof))
        jac[:, :3] = self._linear_jacobian(kin, batch, fr.body, p)
        for j in np.flatnonzero(self._ancestry[:, fr.body]) if fr.body >= 0 else ():
            jac[:, 3:, j] = kin.S[:, j, 3:]
        return self._out(single, jac)

    def tip_jacobian(self, q) -> np.ndarray:
        """Linear velocity Jacobian of the tip frame (the seed's J(θ) of section 6), (3, n)."""
        return self.point_jacobian(q, self.tip_frame)

    def com_jacobians(self, q) -> np.ndarray:
        """Linear Jacobians of every body's centre of mass, shape (n, 3, n) or (batch, n, 3, n).

        ``com_jacobians(q)[i]`` is the seed's Jᵢ(θ) (translational part) of section 4.
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        out = np.stack(
            [self._linear_jacobian(kin, qb.shape[0], i, kin.com[:, i]) for i in range(self.dof)],
            axis=1,
        )
        return self._out(single, out)
