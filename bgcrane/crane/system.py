"""The crane with its lifting wire and ball payload (seed sections 5 and 6) as one system."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bgcrane.crane.cylinders import planar_triangle, triangle_arm
from bgcrane.crane.winch import Winch
from bgcrane.errors import InputError, NumericalError
from bgcrane.io.equipment import Equipment, load_equipment
from bgcrane.laws.wire import WIRE_LAWS, check_law
from bgcrane.laws.wire import tension as law_tension
from bgcrane.laws.wire import tension as wire_tension
from bgcrane.rigid import closed_form as cf
from bgcrane.rigid.chain_system import ClosedFormTerms, make_terms, solve_small
from bgcrane.rigid.root_motion import cross3
from bgcrane.rigid.shipped import load
from bgcrane.sea.vessel import RegularMotion, motion_states

__all__ = ["ACTUATORS", "WIRE_SEMANTICS", "CraneSystem", "WireState"]

#: Actuator efforts, in order: slew torque [N m], boom and jib cylinder forces [N] (these names
#: are those of models/mjcf/crane.xml).
ACTUATORS = ("slew_motor", "boom_cylinder_force", "jib_cylinder_force")
#: The wire laws of :mod:`bgcrane.laws.wire`: ``'physical'`` (a real wire: no force when slack,
#: F = max(0, k Δl + c_d l̇) when taut), ``'smooth_cable'`` (MuJoCo >= 4.1's cable: a smooth
#: pull-only combination of spring and damper) and ``'slack_damped'`` (MuJoCo < 4.1's tendon,
#: F = k max(0, Δl) + c_d l̇, whose damper acts, and may push, slack or not).
WIRE_SEMANTICS = WIRE_LAWS


@dataclass(frozen=True)
class WireState:
    """The lifting wire at a state, as :meth:`CraneSystem.wire_state` and
    :meth:`CraneSystem.wire_on_vessel` give it.

    Attributes:
        length_m: l, the distance from the sheave to the payload centre [m].
        rate_m_s: l̇ = eᵀ (ẋ − ṗ_tip), its rate [m/s].
        stretch_rate_m_s: l̇ − L̇₀, the rate the wire's damper acts on (L̇₀ a winch's payout
            rate; l̇ without a winch) [m/s].
        direction: e, the unit vector from the sheave to the payload centre, shape (3,).
        stretch_m: max(0, l − l₀) [m] (l₀ the rest length, or a winch's paid-out length L₀).
        tension_n: F [N], per the system's ``wire_semantics``.
        tip_m: the sheave's position [m], shape (3,) (in the world on a vessel).
        jacobian_m: the sheave's Jacobian ∂p_tip/∂θ [m/rad], shape (3, 3) (in root axes on a
            vessel).
    """

    length_m: float
    rate_m_s: float
    stretch_rate_m_s: float
    direction: np.ndarray
    stretch_m: float
    tension_n: float
    tip_m: np.ndarray
    jacobian_m: np.ndarray


class ScalarCraneTerms(ClosedFormTerms):
    """M(θ), C(θ, θ̇) θ̇ + g(θ) and V(θ) of the crane for one state, in plain floats.

    The crane case of :class:`bgcrane.rigid.chain_system.ClosedFormTerms`, whatever the robot's
    name: it evaluates :func:`bgcrane.rigid.closed_form.crane_terms` (the one source of the crane's
    closed form) on floats with ``math`` functions, ~10x faster than the batched numpy path for
    one state, so a 10 s rollout at 1 ms takes seconds.
    """

    def __init__(self, model):
        super().__init__(model, kind="crane")


def tip_terms(h, l1, l2, c1, s1, c2, s2, c23, s23):
    """The closed-form sheave position and Jacobian, elementwise (floats, arrays, tracers).

    With ρ = l1 c2 + l2 c23 (the reach) and z = l1 s2 + l2 s23: p = (ρ c1, ρ s1, h + z),
    J = ∂p/∂θ, rows x, y, z.

    Args:
        h: the luff hinge's height above the root [m]. l1: boom length [m]. l2: the sheave's
            distance along the jib [m].
        c1, s1, c2, s2, c23, s23: cos and sin of θ1, θ2 and θ2 + θ3.

    Returns:
        (p, J): 3 values, and 3 rows of 3 values [m, m/rad].
    """
    rho = l1 * c2 + l2 * c23
    up = l1 * s2 + l2 * s23
    pos = (rho * c1, rho * s1, h + up)
    jac = (
        (-rho * s1, -up * c1, -l2 * s23 * c1),
        (rho * c1, -up * s1, -l2 * s23 * s1),
        (0.0, rho, l2 * c23),
    )
    return pos, jac


class CraneSystem:
    """Crane joints θ = (slew, luff, knuckle) and payload centre x = (x, y, z), q = (θ, x).

    The wire runs from the sheave at the jib tip to the payload's centre: with d = x − p_tip(θ),
    l = |d|, e = d / l and l̇ = eᵀ (ẋ − J(θ) θ̇), its tension F pulls the payload by −F e and
    the tip by +F e, which the tip Jacobian J (the MTF of seed section 6) maps to the joint
    torques Jᵀ F e. Cylinder forces and the slew torque enter through τ = T(θ) u (seed 6).

        M(θ) θ̈ + C θ̇ + g(θ) + D θ̇ = T(θ) u + Jᵀ F e,    m ẍ = m g⃗ − F e.

    The ball's rotation is left out: the wire acts through its centre, so nothing turns it.

    Attributes:
        model: the crane's :class:`bgcrane.Model`.
        equipment: the crane's equipment.
        n: 6. nu: 3.
        coordinate_names: ``('slew', 'luff', 'knuckle', 'payload_x', 'payload_y', 'payload_z')``.
        actuator_names: :data:`ACTUATORS`.
        wire_semantics: one of :data:`WIRE_SEMANTICS`.
        stiffness_n_m, damping_n_s_m, rest_length_m: the wire's k, c_d, l₀.
        mass_kg: the payload's mass.
        damping_n_m_s: viscous damping of the three joints [N m s/rad], shape (3,).
    """

    n = 6
    nu = 3
    actuator_names = ACTUATORS

    def __init__(
        self,
        model=None,
        equipment: Equipment | None = None,
        *,
        wire_semantics: str = "physical",
        damping_n_m_s: Sequence[float] | None = None,
        dynamics: str = "closed_form",
        vessel=None,
        winch=None,
    ):
        if model is None:
            model = load("crane")
        if model.dof != 3:
            raise InputError("model", "the three-joint crane", model.dof)
        check_law(wire_semantics)
        self.model = model
        self.equipment = load_equipment() if equipment is None else equipment
        eq = self.equipment
        self.wire_semantics = wire_semantics
        self.coordinate_names = (*model.joint_names, "payload_x", "payload_y", "payload_z")
        self.stiffness_n_m = eq.wire.stiffness_n_m
        self.damping_n_s_m = eq.wire_damping_n_s_m
        self.rest_length_m = eq.wire.unstretched_length_m
        self.mass_kg = eq.payload.mass_kg
        self.gravity_m_s2 = np.asarray(model.gravity_m_s2, float)
        d = np.zeros(3) if damping_n_m_s is None else np.asarray(damping_n_m_s, float)
        if d.shape != (3,) or np.any(d < 0) or not np.all(np.isfinite(d)):
            raise InputError("damping_n_m_s", "3 non-negative numbers", damping_n_m_s)
        self.damping_n_m_s = d
        self._terms = (
            ScalarCraneTerms(model) if dynamics == "closed_form" else make_terms(model, dynamics)
        )
        self._motor_joint = model.joint_names.index(eq.slew_motor.joint)
        self._triangles = [planar_triangle(model.chain, c) for c in eq.cylinders.values()]
        self._tip = self._closed_form_tip() if dynamics == "closed_form" else None
        #: The root's motion (an object with ``.at(t) -> BaseState``, such as
        #: :class:`bgcrane.sea.vessel.RegularMotion`), or None for a fixed base.
        #: The winch (:class:`bgcrane.crane.winch.Winch`), or None: the wire's unstretched length
        #: is then the state q[6] (paid out [m]), v[6] its rate, and u[3] the drive's
        #: payout acceleration [m/s²]. A winch on fixed ground stands on a vessel at rest.
        self.winch = winch
        if winch is not None:
            if not isinstance(winch, Winch):
                raise InputError("winch", "a bgcrane.crane.winch.Winch", type(winch).__name__)
            if vessel is None:
                vessel = RegularMotion((0.0,) * 6, (0.0,) * 6)
            self.n, self.nu = 7, 4
            self.coordinate_names = (*self.coordinate_names, "wire_payout")
            self.actuator_names = (*ACTUATORS, "winch_acceleration")
        self.vessel = vessel
        self.time_dependent = vessel is not None

    # ------------------------------------------------------------------ kinematics
    def _closed_form_tip(self):
        """(h, l1, l2) of p_tip = (ρ c1, ρ s1, h + l1 s2 + l2 s23), ρ = l1 c2 + l2 c23, if the
        sheave lies on the jib axis of a crane that fits the closed form; else None."""

        chain, wire = self.model.chain, self.equipment.wire
        p = cf.crane_params(chain)
        fr = chain.frames[wire.link]
        local = fr.placement[:3, :3] @ wire.point_m + fr.placement[:3, 3]
        if fr.body != 2 or abs(local[1]) > 1e-12 or abs(local[2]) > 1e-12:
            return None
        return float(p.h), float(p.l1), float(local[0])

    def tip(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position of the sheave [m], shape (3,), and its Jacobian J(θ), shape (3, 3)."""
        if self._tip is None:
            wire = self.equipment.wire
            return (
                self.model.point_position(theta, wire.link, wire.point_m),
                self.model.point_jacobian(theta, wire.link, wire.point_m),
            )
        pos, jac = self._tip_floats(float(theta[0]), float(theta[1]), float(theta[2]))
        return np.array(pos), np.array(jac)

    def _tip_floats(self, t1: float, t2: float, t3: float):
        """The closed-form sheave position (3 floats) and Jacobian (3 rows of 3 floats)."""
        h, l1, l2 = self._tip
        t23 = t2 + t3
        return tip_terms(
            h, l1, l2, math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2),
            math.cos(t23), math.sin(t23),
        )  # fmt: skip

    def _wire_floats(self, q: list[float], v: list[float]):
        """((e, J), l, l̇) of the closed-form crane in floats, q and v as lists of 6: the unit
        vector e from the sheave to the payload (3 floats), the tip Jacobian (3 rows), the
        wire length [m] and its rate [m/s], l̇ = eᵀ (ẋ − J θ̇), as :meth:`wire_state`."""
        t1, t2, t3, x, y, z = q
        w1, w2, w3, vx, vy, vz = v
        (px, py, pz), (ja, jb, jc) = self._tip_floats(t1, t2, t3)
        dx, dy, dz = x - px, y - py, z - pz
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        ex, ey, ez = dx / length, dy / length, dz / length
        rate = (
            ex * (vx - (ja[0] * w1 + ja[1] * w2 + ja[2] * w3))
            + ey * (vy - (jb[0] * w1 + jb[1] * w2 + jb[2] * w3))
            + ez * (vz - (jc[0] * w1 + jc[1] * w2 + jc[2] * w3))
        )
        return ((ex, ey, ez), (ja, jb, jc)), length, rate

    def _tension(self, length: float, rate: float, rest=None) -> tuple[float, float]:
        """(stretch max(0, l − l₀) [m], tension F [N]) per :attr:`wire_semantics`; ``rate``
        is the stretch rate (l̇, or l̇ − L̇₀ with a winch), ``rest`` l₀ if not the fixed one."""
        stretch = max(0.0, length - (self.rest_length_m if rest is None else rest))
        law = self.wire_semantics
        return stretch, wire_tension(stretch, rate, self.stiffness_n_m, self.damping_n_s_m, law)

    def wire_state(self, q: np.ndarray, v: np.ndarray) -> WireState:
        """Wire geometry and force at a state q, v, shapes (6,).

        Returns:
            :class:`WireState`: length l [m], rate l̇ [m/s], direction e (3,) from the tip to
            the payload, stretch max(0, l − l₀) [m], tension F [N] (per
            :attr:`wire_semantics`), the tip (3,) [m] and its Jacobian (3, 3) [m/rad].
        """
        self._fixed_base_only("wire_state")
        p_tip, jac = self.tip(q[:3])
        return self._wire_between(q[3:], v[3:], p_tip, jac @ v[:3], jac)

    def _wire_between(self, x, xd, tip, tip_velocity, jac, rest=None, payout_rate=0.0) -> WireState:
        """The wire's state from the payload centre x and velocity ẋ and the sheave's
        position and velocity (all in one frame), as :meth:`wire_state` returns it; with a
        winch, ``rest`` is the paid-out length L₀ and ``payout_rate`` L̇₀ (the damper acts
        on the stretch rate l̇ − L̇₀)."""
        d = x - tip
        length = math.sqrt(float(d @ d))
        e = d / length
        rate = float(e @ (xd - tip_velocity))
        stretch, tension = self._tension(length, rate - payout_rate, rest)
        return WireState(
            length_m=length,
            rate_m_s=rate,
            stretch_rate_m_s=rate - payout_rate,
            direction=e,
            stretch_m=stretch,
            tension_n=tension,
            tip_m=tip,
            jacobian_m=jac,
        )

    def wire_series(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`wire_state`'s length [m], rate [m/s], stretch [m] and tension [N] as
        ``length``, ``rate``, ``stretch`` and ``tension`` along a trajectory, q and v of
        shape (T, 6); arrays (T,)."""
        self._fixed_base_only("wire_series")
        q, v = np.asarray(q, float), np.asarray(v, float)
        out = np.zeros((4, len(q)))
        for i, (qi, vi) in enumerate(zip(q, v, strict=True)):
            if self._tip is not None:
                _, length, rate = self._wire_floats(qi.tolist(), vi.tolist())
            else:
                w = self.wire_state(qi, vi)
                length, rate = w.length_m, w.rate_m_s
            stretch, tension = self._tension(length, rate)
            out[:, i] = length, rate, stretch, tension
        return dict(zip(("length", "rate", "stretch", "tension"), out, strict=True))

    # ------------------------------------------------------------------ actuators
    def transformer(self, theta: np.ndarray) -> np.ndarray:
        """T(θ), shape (3, 3): joint torques τ = T(θ) u from u = (slew torque, cylinder forces)."""
        t = np.zeros((3, 3))
        for row, col, value in self._transformer_entries(theta):
            t[row, col] = value
        return t

    def _transformer_entries(self, theta) -> list[tuple[int, int, float]]:
        """The non-zero entries (joint, actuator, value) of T(θ): the slew motor's 1 and each
        cylinder's moment arm dL/dθ = a b sin θ' / L [m]."""
        out = [(self._motor_joint, 0, 1.0)]
        for c, tri in enumerate(self._triangles):
            ang = float(theta[tri.joint_index])
            arm = triangle_arm(tri, math.cos(ang), math.sin(ang), math.sqrt)
            out.append((tri.joint_index, 1 + c, arm))
        return out

    def actuator_lengths(self, q: np.ndarray) -> np.ndarray:
        """(slew angle [rad], cylinder lengths [m]), shape (3,) for q (6,), or (b, 3) for a
        batch (b, 6): the work of efforts u held over a step is exactly u · Δ(lengths), since
        T = d(lengths)/dθ. With a winch a fourth column of zeros (its command is an
        acceleration; its work is counted as ``winch_power``)."""
        q = np.asarray(q, float)
        cols = [q[..., self._motor_joint]]
        cols += [np.asarray(tri.length(q[..., tri.joint_index])) for tri in self._triangles]
        if self.winch is not None:
            # The drive's acceleration command does no work by itself: the winch's work is
            # vessel_energy's winch_power.
            cols.append(np.zeros_like(cols[0]))
        return np.stack(cols, axis=-1)

    def generalized_force(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """T(θ) u on the joints, zero on the payload, shape (6,)."""
        out = np.zeros(6)
        out[:3] = self.transformer(q[:3]) @ u
        return out

    # ------------------------------------------------------------------ dynamics
    def _fixed_base_only(self, method: str) -> None:
        """A fixed-base quantity asked of a crane on a vessel would be a silent wrong answer."""
        if self.vessel is not None:
            raise InputError(
                f"CraneSystem.{method}",
                "a crane on fixed ground (on a vessel: wire_on_vessel, vessel_energy)",
                "a CraneSystem with a vessel",
            )

    def dissipation(self, v, stretch, tension, rate):
        """Σ dᵢ θ̇ᵢ² + (F − k Δl₊) l̇ [W]: the joint dampers and what the wire's law adds to
        its spring, times l̇, from the joint rates v[:3] [rad/s], the stretch Δl₊ [m], the
        tension F [N] and the stretch rate l̇ [m/s]; floats or the code generator's tracers
        (the hydraulic drive's kernel traces it)."""
        wire = (tension - self.stiffness_n_m * stretch) * rate
        joints = 0.0  # elementwise, so that a kernel traces this very sum (floats or tracers)
        for d, rate_i in zip(self.damping_n_m_s.tolist(), v[:3], strict=True):
            joints = joints + d * (rate_i * rate_i)
        return joints + wire

    def wire_on_vessel(self, q, v, base) -> WireState:
        """:meth:`wire_state` with the root moving as ``base`` (a :class:`bgcrane.BaseState`):
        the payload centre q[3:] and its velocity are in world coordinates, the joints are
        relative to the root. The sheave is at p + R p_tip(θ) moving with
        ṗ + ω × R p_tip + R J θ̇.

        Returns:
            :class:`WireState` as :meth:`wire_state`'s, with ``tip_m`` in the world and
            ``jacobian_m`` the sheave's in root axes.
        """
        p_tip, jac = self.tip(q[:3])
        rot = base.rotation
        r = rot @ p_tip
        v_tip = base.linear_velocity + cross3(base.angular_velocity, r) + rot @ (jac @ v[:3])
        if self.winch is None:
            return self._wire_between(q[3:6], v[3:6], base.position + r, v_tip, jac)
        payout = float(q[6])
        if not (self.winch.min_length_m <= payout <= self.winch.capacity_m):
            raise NumericalError(
                f"the winch's paid-out length {payout:.6g} m left the drum's range "
                f"[{self.winch.min_length_m:g}, {self.winch.capacity_m:g}] m"
            )
        return self._wire_between(
            q[3:6], v[3:6], base.position + r, v_tip, jac, payout, float(v[6])
        )

    def _acceleration_on_vessel(self, q, v, u, t: float, implicit_dt: float) -> np.ndarray:
        """q̈ with the root moving as ``self.vessel.at(t)``: the crane by Newton-Euler in the
        root frame (:meth:`bgcrane.Model.base_bias`), the payload in the world,
        m ẍ = m g⃗ − F e, the wire's pull F e on the sheave mapped by Jᵀ Rᵀ."""
        base = self.vessel.at(t)
        theta, dtheta = q[:3], v[:3]
        w = self.wire_on_vessel(q, v, base)
        fe = w.tension_n * w.direction
        tau = (
            self.transformer(theta) @ np.asarray(u, float)[:3]
            - self.damping_n_m_s * dtheta
            + w.jacobian_m.T @ (base.rotation.T @ fe)
        )
        if isinstance(self._terms, ScalarCraneTerms):  # M does not depend on the base
            m11, m22, m23, m33, *_ = self._terms.crane_floats(
                float(theta[1]), float(theta[2]), 0.0, 0.0, 0.0
            )
            m = np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])
        else:
            m = self.model.mass_matrix(theta)
        if implicit_dt:
            m = m + implicit_dt * np.diag(self.damping_n_m_s)
        out = np.empty(self.n)
        out[:3] = solve_small(m, tau - self.model.base_bias(theta, dtheta, base))
        out[3:6] = self.gravity_m_s2 - fe / self.mass_kg
        if self.winch is not None:
            out[6] = float(u[3])  # the drive's payout acceleration, held over the step
        return out

    def vessel_energy(self, q, v, u, t: float) -> dict[str, float]:
        """Energies in the world and the powers that change them, on the vessel at time t.

        Returns:
            dict [J, W]: ``kinetic`` (crane and payload, absolute), ``gravity`` (world),
            ``wire`` (spring), ``total``; ``base_power`` the power the deck delivers to the
            crane, W_base · V₀ with W_base = Σ F_l − W_wire (Newton-Euler's total body force
            less the wire's pull on the sheave, at the root origin in root axes);
            ``dissipation`` the joint and wire dampers' power; ``winch_power`` −F L̇₀, what
            the winch delivers (0 without one). :meth:`vessel_energies` at one state.
        """
        q, v = np.asarray(q, float)[None], np.asarray(v, float)[None]
        out = self.vessel_energies(q, v, np.asarray(u, float)[None], np.array([float(t)]))
        return {key: float(value[0]) for key, value in out.items()}

    def vessel_energies(self, q, v, u, t) -> dict[str, np.ndarray]:
        """:meth:`vessel_energy` at a batch of states, all at once.

        The vessel's motion at every t (:func:`bgcrane.sea.vessel.motion_states`), the sheave
        (:func:`tip_terms`), the wire's law, the joint accelerations (:meth:`bgcrane.Model.
        forward_dynamics` on the moving base, M + b from Newton-Euler), the body forces with
        those accelerations (``Model._newton_euler``, whose total is the root's wrench), all
        on arrays.

        Args:
            q, v: states, shape (b, n). u: the efforts held there, shape (b, nu).
            t: times [s], shape (b,).

        Returns:
            dict of arrays (b,), the keys of :meth:`vessel_energy`.
        """

        if self.vessel is None:
            raise InputError("CraneSystem.vessel_energies", "a crane on a vessel", "no vessel")
        q, v, u = (np.atleast_2d(np.asarray(x, float)) for x in (q, v, u))
        t = np.atleast_1d(np.asarray(t, float))
        if self._tip is None:
            raise InputError("CraneSystem.vessel_energies", "the closed-form crane", self._tip)
        base = motion_states(self.vessel, t)
        rot = base.rotation
        theta, dtheta = q[:, :3], v[:, :3]
        h, l1, l2 = self._tip
        c, sn = np.cos(theta), np.sin(theta)
        t23 = theta[:, 1] + theta[:, 2]
        pos, jac = tip_terms(
            h, l1, l2, c[:, 0], sn[:, 0], c[:, 1], sn[:, 1], np.cos(t23), np.sin(t23)
        )
        zero = np.zeros(len(t))
        p_tip = np.stack([np.broadcast_to(x, zero.shape) for x in pos], axis=-1)
        j = np.stack(
            [np.stack([np.broadcast_to(x, zero.shape) for x in row], -1) for row in jac], -2
        )  # (b, 3, 3)
        r = np.einsum("bij,bj->bi", rot, p_tip)
        v_tip = (
            base.linear_velocity
            + cross3(base.angular_velocity, r)
            + np.einsum("bij,bj->bi", rot, np.einsum("bij,bj->bi", j, dtheta))
        )
        d = q[:, 3:6] - (base.position + r)
        length = np.sqrt(np.sum(d * d, axis=1))
        e = d / length[:, None]
        rate = np.sum(e * (v[:, 3:6] - v_tip), axis=1)
        if self.winch is None:
            rest, payout_rate = self.rest_length_m, 0.0
        else:
            rest, payout_rate = q[:, 6], v[:, 6]
        stretch = np.maximum(length - rest, 0.0)
        stretch_rate = rate - payout_rate
        tension = law_tension(
            stretch, stretch_rate, self.stiffness_n_m, self.damping_n_s_m, self.wire_semantics,
            np,
        )  # fmt: skip
        fe = tension[:, None] * e  # F e on the sheave, world
        f_root = np.einsum("bji,bj->bi", rot, fe)  # Rᵀ F e
        # τ = T(θ) u − D θ̇ + Jᵀ Rᵀ F e, then θ̈ = M⁻¹ (τ − b)
        drive = np.zeros_like(theta)
        drive[:, self._motor_joint] += u[:, 0]

        for col, tri in enumerate(self._triangles):
            ji = tri.joint_index
            drive[:, ji] += triangle_arm(tri, c[:, ji], sn[:, ji], np.sqrt) * u[:, 1 + col]
        tau = drive - self.damping_n_m_s * dtheta + np.einsum("bji,bj->bi", j, f_root)
        qdd = self.model.forward_dynamics(theta, dtheta, tau, base=base)
        kin = self.model._kinematics(theta)
        vel, forces, v0 = self.model._newton_euler(kin, dtheta, qdd, base)
        iv = np.einsum("blij,blj->bli", kin.inertia, vel)
        kinetic_crane = 0.5 * np.sum(vel * iv, axis=(1, 2))
        com_world = base.position[:, None, :] + np.einsum("bij,blj->bli", rot, kin.com)
        gravity_crane = -np.einsum("l,bl->b", self.model._masses, com_world @ self.gravity_m_s2)
        total_force = forces.sum(axis=1)
        wire_wrench = np.concatenate([f_root, cross3(p_tip, f_root)], axis=1)
        base_power = np.sum((total_force - wire_wrench) * v0, axis=1)
        kinetic = kinetic_crane + 0.5 * self.mass_kg * np.sum(v[:, 3:6] ** 2, axis=1)
        gravity = gravity_crane - self.mass_kg * (q[:, 3:6] @ self.gravity_m_s2)
        spring = 0.5 * self.stiffness_n_m * stretch**2
        diss = (
            np.sum(self.damping_n_m_s * dtheta**2, axis=1)
            + (tension - self.stiffness_n_m * stretch) * stretch_rate
        )
        winch = zero if self.winch is None else -tension * payout_rate
        return {
            "winch_power": winch,
            "kinetic": kinetic,
            "gravity": gravity,
            "wire": spring,
            "total": kinetic + gravity + spring,
            "base_power": base_power,
            "dissipation": diss,
        }

    def acceleration(self, q, v, u, *, implicit_dt: float = 0.0, t: float = 0.0) -> np.ndarray:
        """q̈, shape (6,). With ``implicit_dt`` h > 0 the joint damping is implicit (M + h D),
        as in MuJoCo's Euler; the wire's damper stays explicit. ``t`` [s] is the time of the
        vessel's motion (used only with a vessel)."""
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        if self.vessel is not None:
            return self._acceleration_on_vessel(q, v, u, t, implicit_dt)
        if self._tip is not None and isinstance(self._terms, ScalarCraneTerms):
            return self._acceleration_floats(q, v, u, implicit_dt)
        w = self.wire_state(q, v)
        fe = w.tension_n * w.direction
        m, h_term, _ = self._terms.terms(q[:3], v[:3])
        tau = (
            self.transformer(q[:3]) @ u - h_term - self.damping_n_m_s * v[:3] + w.jacobian_m.T @ fe
        )
        if implicit_dt:
            m = m + implicit_dt * np.diag(self.damping_n_m_s)
        out = np.empty(6)
        out[:3] = solve_small(m, tau)
        out[3:] = self.gravity_m_s2 - fe / self.mass_kg
        return out

    def _acceleration_floats(self, q, v, u, implicit_dt: float) -> np.ndarray:
        """:meth:`acceleration` of the closed-form crane in Python floats (a rollout step does
        four; numpy's per-call cost on 3-vectors is most of the array version's time). The
        same sources: :meth:`_tip_floats`, :meth:`_tension`, :meth:`_transformer_entries`,
        ``crane_terms``; the tests hold it to the array path."""
        ql, vl = q.tolist(), v.tolist()
        t1, t2, t3 = ql[:3]
        w1, w2, w3 = vl[:3]
        ((ex, ey, ez), (ja, jb, jc)), length, rate = self._wire_floats(ql, vl)
        _, tension = self._tension(length, rate)
        fx, fy, fz = tension * ex, tension * ey, tension * ez
        m11, m22, m23, m33, h1, h2, h3 = self._terms.crane_floats(t2, t3, w1, w2, w3)
        d1, d2, d3 = self.damping_n_m_s.tolist()
        tau = [
            ja[0] * fx + jb[0] * fy + jc[0] * fz - h1 - d1 * w1,
            ja[1] * fx + jb[1] * fy + jc[1] * fz - h2 - d2 * w2,
            ja[2] * fx + jb[2] * fy + jc[2] * fz - h3 - d3 * w3,
        ]
        uu = u.tolist() if isinstance(u, np.ndarray) else list(u)
        for row, col, value in self._transformer_entries((t1, t2, t3)):
            tau[row] += value * uu[col]
        if implicit_dt:
            m11, m22, m33 = m11 + implicit_dt * d1, m22 + implicit_dt * d2, m33 + implicit_dt * d3
        # M = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]] (M12 = M13 = 0 in the closed form).
        det = m22 * m33 - m23 * m23
        if m11 == 0.0 or det == 0.0:
            raise NumericalError("the mass matrix is singular")
        m = self.mass_kg
        gx, gy, gz = self.gravity_m_s2.tolist()
        return np.array(
            [
                tau[0] / m11,
                (m33 * tau[1] - m23 * tau[2]) / det,
                (m22 * tau[2] - m23 * tau[1]) / det,
                gx - fx / m,
                gy - fy / m,
                gz - fz / m,
            ]
        )

    def force_parts(self, q, v, u) -> dict[str, np.ndarray]:
        """The generalized forces by origin at one state, each shape (6,) [N m on the joints,
        N on the payload]: M q̈ = actuators + wire + damping + constraints − gravity − bias.

        ``actuators`` T(θ) u; ``wire`` (Jᵀ F e, −F e); ``damping`` (−D θ̇, 0); ``constraints``
        zero; ``gravity`` (g(θ), −m g⃗); ``bias`` (C(θ, θ̇) θ̇, 0). For the harness's diagnosis
        of a trajectory that departs from an engine's.
        """
        self._fixed_base_only("force_parts")
        q, v = np.asarray(q, float), np.asarray(v, float)
        w = self.wire_state(q, v)
        fe = w.tension_n * w.direction
        _, h_term, _ = self._terms.terms(q[:3], v[:3])
        _, g_term, _ = self._terms.terms(q[:3], np.zeros(3))
        parts = {key: np.zeros(6) for key in ("wire", "damping", "constraints", "gravity")}
        parts["actuators"] = self.generalized_force(q, np.asarray(u, float))
        parts["wire"][:3], parts["wire"][3:] = w.jacobian_m.T @ fe, -fe
        parts["damping"][:3] = -self.damping_n_m_s * v[:3]
        parts["gravity"][:3] = g_term
        parts["gravity"][3:] = -self.mass_kg * self.gravity_m_s2
        parts["bias"] = np.concatenate([np.asarray(h_term, float) - g_term, np.zeros(3)])
        return parts

    def energies(self, q, v) -> dict[str, float]:
        """Kinetic, gravity (Pinocchio's zero: −Σ m g·c, payload included) and wire spring
        ½ k max(0, l − l₀)² energies [J], and their total."""
        self._fixed_base_only("energies")
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        m, _, pot = self._terms.terms(q[:3], v[:3])
        kin = 0.5 * float(v[:3] @ m @ v[:3]) + 0.5 * self.mass_kg * float(v[3:] @ v[3:])
        grav = pot - self.mass_kg * float(self.gravity_m_s2 @ q[3:])
        stretch = self.wire_state(q, v).stretch_m
        wire = 0.5 * self.stiffness_n_m * stretch * stretch
        return {"kinetic": kin, "gravity": grav, "wire": wire, "total": kin + grav + wire}

    def batch_energies(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`energies` at a batch of states, q and v of shape (b, 6); arrays (b,)."""
        self._fixed_base_only("batch_energies")
        m, pot = self._terms.batch_energy_terms(q[:, :3], v[:, :3])
        kin = 0.5 * np.einsum("bi,bij,bj->b", v[:, :3], m, v[:, :3])
        kin = kin + 0.5 * self.mass_kg * np.sum(v[:, 3:] ** 2, axis=1)
        grav = pot - self.mass_kg * (q[:, 3:] @ self.gravity_m_s2)
        if self._tip is None:
            wire = self.equipment.wire
            tip = self.model.point_position(q[:, :3], wire.link, wire.point_m)
        else:
            h, l1, l2 = self._tip
            t1, t2, t23 = q[:, 0], q[:, 1], q[:, 1] + q[:, 2]
            rho = l1 * np.cos(t2) + l2 * np.cos(t23)
            tip = np.stack(
                [rho * np.cos(t1), rho * np.sin(t1), h + l1 * np.sin(t2) + l2 * np.sin(t23)], axis=1
            )
        length = np.linalg.norm(q[:, 3:] - tip, axis=1)
        stretch = np.maximum(0.0, length - self.rest_length_m)
        spring = 0.5 * self.stiffness_n_m * stretch**2
        return {
            "kinetic": kin,
            "gravity": grav,
            "wire": spring,
            "total": kin + grav + spring,
            "wire_length": length,
        }

    def dissipation_power(self, q, v) -> float | np.ndarray:
        """Power lost in the joint dampers and the wire [W]: Σ dᵢ θ̇ᵢ² + (F − k Δl₊) l̇, the
        wire's part being what its law adds to the spring, times l̇ (``'physical'``: c_d l̇²
        while taut and pulling, zero when slack; ``'slack_damped'``: c_d l̇² always).
        q, v of shape (6,) (a float) or (b, 6) (an array (b,))."""
        self._fixed_base_only("dissipation_power")
        q, v = np.asarray(q, float), np.asarray(v, float)
        if q.ndim == 2:
            return np.array([self.dissipation_power(a, b) for a, b in zip(q, v, strict=True)])
        if self._tip is not None:
            _, length, rate = self._wire_floats(q.tolist(), v.tolist())
            stretch, tension = self._tension(length, rate)
        else:
            w = self.wire_state(q, v)
            stretch, tension, rate = w.stretch_m, w.tension_n, w.rate_m_s
        return self.dissipation(v, stretch, tension, rate)

    def hanging_state(self, theta: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) with the crane at rest at θ and the payload at rest at static equilibrium
        under the tip (wire stretched by m g / k)."""
        theta = np.asarray(theta, float)
        p_tip, _ = self.tip(theta)
        g = float(np.linalg.norm(self.gravity_m_s2))
        drop = self.rest_length_m + self.mass_kg * g / self.stiffness_n_m
        x = p_tip + drop * self.gravity_m_s2 / g
        return np.concatenate([theta, x]), np.zeros(6)
