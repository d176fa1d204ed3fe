"""The moving-base terms of :class:`bgcrane.rigid.model.Model`: a fixed-base tree whose root
frame moves in the world as prescribed (:class:`bgcrane.rigid.root_motion.BaseState`).

Newton-Euler in the root frame, batched (spatial algebra at the root origin) or on one state
in link frames on Python floats (:func:`bgcrane.rigid.newton_euler.bias`, the source the
compiled vessel rollout traces): the joint efforts that hold q̈ = 0 (:meth:`MovingBaseTerms.
base_bias`, which :meth:`bgcrane.rigid.model.Model.forward_dynamics` and ``inverse_dynamics``
take with ``base=``), and one state's energy and the root's wrench and twist for energy
budgets (:meth:`MovingBaseTerms.moving_base_energy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.spatial import crf, crm
from bgcrane.rigid.kinematics import Kinematics, _mv, subtree_sums
from bgcrane.rigid.newton_euler import bias, link_constants, root_terms

__all__ = ["MovingBaseEnergy", "MovingBaseTerms"]


@dataclass(frozen=True)
class MovingBaseEnergy:
    """One state's energy and the root's wrench and twist on a moving base
    (:meth:`MovingBaseTerms.moving_base_energy`, for energy budgets).

    Attributes:
        kinetic_j: ½ Σ V_lᵀ I_l V_l [J], in the world, absolute.
        potential_j: the gravity potential −Σ m_l g·c_l in the world [J] (Pinocchio's zero).
        total_force_n_nm: Σ F_l, the wrench the root and any external force apply to the
            chain, at the root origin in root axes, (force [N]; moment [N m]), shape (6,).
        root_twist_m_s_rad_s: the root's twist V₀ in root axes, (linear [m/s]; angular
            [rad/s]), shape (6,).
    """

    kinetic_j: float
    potential_j: float
    total_force_n_nm: np.ndarray
    root_twist_m_s_rad_s: np.ndarray


class MovingBaseTerms:
    """The moving-base part of :class:`bgcrane.rigid.model.Model` (a mixin: it reads the
    model's ``dof``, ``gravity_m_s2``, ``chain``, ``_masses``, ``_parents``, ``_serial`` and
    ``_args``, ``_out``, ``_kinematics``)."""

    def base_bias(self, q, v, base) -> np.ndarray:
        """The joint efforts that hold q̈ = 0 on a moving base, b(q, v, base) [N m or N].

        Newton-Euler in the root frame: the root's twist V₀ and spatial acceleration V̇₀
        (:meth:`bgcrane.BaseState.in_root_frame`), gravity as the root accelerating by −g
        (in root axes, Rᵀ g), V_i = V_{i−1} + S_i v_i, A_i = A_{i−1} + V_{i−1} × S_i v_i,
        F_i = I_i A_i + V_i ×* I_i V_i, b_i = S_iᵀ Σ_{l≥i} F_l. With the base at rest it is
        C v + g; the base enters through V₀ (Coriolis and centrifugal terms of the moving
        frame) and V̇₀ (its linear and Euler accelerations).

        Args:
            q, v: shapes (n,) or (batch, n).
            base: a :class:`bgcrane.BaseState`.

        Returns:
            b, shape (n,) or (batch, n).
        """
        single, qb, (vb,) = self._args(q, ("v", v))
        if qb.shape[0] == 1 and base.rotation.ndim == 2 and self._serial:  # one state: floats
            return self._out(single, np.array([self._bias_floats(qb[0], vb[0], base)]))
        return self._out(single, self._rnea_bias(self._kinematics(qb), vb, base, qb))

    def moving_base_energy(self, q, v, qdd, base) -> MovingBaseEnergy:
        """Energy and the root's power on a moving base, one state (for energy budgets).

        Newton-Euler with the joint accelerations ``qdd`` (:func:`bgcrane.rigid.newton_euler.
        root_terms`, link frames, Python floats): body twists V_l,
        body forces F_l (gravity included, as the root accelerating by −g), so that Σ F_l is
        the wrench the root and any external force apply to the chain, at the root origin in
        root axes, (force, moment) order.

        Args:
            q, v, qdd: shapes (n,). base: a :class:`bgcrane.BaseState` (one).

        Returns:
            :class:`MovingBaseEnergy`: ``kinetic_j`` ½ Σ V_lᵀ I_l V_l [J] (world, absolute),
            ``potential_j`` −Σ m_l g·c_l in the world [J], ``total_force_n_nm`` Σ F_l (6,)
            [N, N m] and ``root_twist_m_s_rad_s`` V₀ (6,) in root axes [m/s, rad/s].
        """
        if not self._serial:
            raise InputError(
                "model", "a serial chain (the moving-base energy of a tree: not yet)", self.name
            )
        q, v, qdd = (np.asarray(x, float) for x in (q, v, qdd))
        v0, a0, rt = base.in_root_frame()
        links = self._link_constants()
        joints = [
            (math.cos(x), math.sin(x)) if link.revolute else x
            for x, link in zip(q.tolist(), links, strict=True)
        ]
        accel = a0[:3] - rt @ self.gravity_m_s2
        r = root_terms(
            links, joints, v.tolist(), qdd.tolist(), v0[3:].tolist(), v0[:3].tolist(),
            a0[3:].tolist(), accel.tolist(),
        )  # fmt: skip
        com_world = base.position + np.array(r["com"]) @ base.rotation.T
        gravity = -float(self._masses @ (com_world @ self.gravity_m_s2))
        return MovingBaseEnergy(
            kinetic_j=float(r["kinetic"]),
            potential_j=gravity,
            total_force_n_nm=np.array([*r["force"], *r["moment"]]),
            root_twist_m_s_rad_s=v0,
        )

    def _newton_euler(self, kin: Kinematics, v: np.ndarray, qdd, base):
        """The body twists and forces of Newton-Euler in the root frame, batched.

        V_i = V_{i−1} + S_i v_i, A_i = A_{i−1} + V_{i−1} × S_i v_i + S_i q̈_i (A₀ = V̇₀ − (Rᵀg, 0)),
        F_i = I_i A_i + V_i ×* I_i V_i, all at the root origin in root axes.

        Args:
            kin: kinematics of the batch. v: (batch, n). qdd: (batch, n) or None (zero).
            base: a :class:`bgcrane.BaseState`.

        Returns:
            (twists (batch, n, 6), forces (batch, n, 6), V₀).
        """
        batch = v.shape[0]
        v0, a0, rt = base.in_root_frame()
        g_root = (rt @ self.gravity_m_s2[:, None])[..., 0]
        vel_root = np.broadcast_to(v0, (batch, 6)).copy()
        acc_root = np.broadcast_to(a0, (batch, 6)).copy()
        acc_root[:, :3] -= g_root
        vels = np.empty((batch, self.dof, 6))
        accs = np.empty((batch, self.dof, 6))
        forces = np.empty((batch, self.dof, 6))
        for i in range(self.dof):
            p = self._parents[i]
            vel, acc = (vel_root, acc_root) if p < 0 else (vels[:, p], accs[:, p])
            s = kin.S[:, i]
            sv = s * v[:, i, None]
            acc = acc + _mv(crm(vel), sv)
            if qdd is not None:
                acc = acc + s * qdd[:, i, None]
            vel = vel + sv
            inertia = kin.inertia[:, i]
            vels[:, i] = vel
            accs[:, i] = acc
            forces[:, i] = _mv(inertia, acc) + _mv(crf(vel), _mv(inertia, vel))
        return vels, forces, v0

    def _rnea_bias(self, kin: Kinematics, v: np.ndarray, base, q: np.ndarray) -> np.ndarray:
        if v.shape[0] == 1 and base.rotation.ndim == 2 and self._serial:
            # One state: Newton-Euler in link frames on Python floats, the source the compiled
            # vessel rollout traces (bgcrane.rigid.newton_euler; tests hold it to the batched one).
            return np.array([self._bias_floats(q[0], v[0], base)])
        _, forces, _ = self._newton_euler(kin, v, None, base)
        total = subtree_sums(forces, self._parents)
        return np.einsum("bix,bix->bi", kin.S, total)

    def _link_constants(self):
        """:func:`bgcrane.rigid.newton_euler.link_constants` of the chain (computed once)."""
        links = self.__dict__.get("_links")
        if links is None:
            links = self.__dict__["_links"] = link_constants(self.chain)
        return links

    def _bias_floats(self, q: np.ndarray, v: np.ndarray, base) -> list[float]:
        """:func:`bgcrane.rigid.newton_euler.bias` of one state on Python floats."""
        links = self._link_constants()
        rt = base.rotation.T
        accel = rt @ (base.linear_acceleration - self.gravity_m_s2)
        joints = [
            (math.cos(x), math.sin(x)) if link.revolute else x
            for x, link in zip(q.tolist(), links, strict=True)
        ]
        return bias(
            links,
            joints,
            v.tolist(),
            (rt @ base.angular_velocity).tolist(),
            (rt @ base.angular_acceleration).tolist(),
            accel.tolist(),
        )
