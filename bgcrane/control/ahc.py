"""Active heave compensation: the winch keeps the payload at a world height on a moving deck.

The controller sees what an offshore crane's controller sees:

* the vessel's motion at the crane's root from a motion reference unit (MRU: position,
  orientation, velocities and accelerations; here the vessel motion object, an ideal MRU);
* the crane's joint angles and rates (encoders) and the winch's paid-out length and speed
  (the drum's encoder);
* the wire tension (a load cell at the sheave).

It does not see the payload. From these it forms the sheave's world height z_t and vertical
velocity ż_t (the MRU through the crane's kinematics, :func:`bgcrane.crane.system.tip_terms`)
and estimates the payload's height as if the wire hung plumb, z_est = z_t − L₀ − F / k
(paid-out length plus the elastic stretch from the measured tension). The winch's payout
rate is commanded as

    L̇₀,ref = ż_t + K_z (z_est − z_ref)        (compensation on)
    L̇₀,ref = −K_z (L₀ − L₀(0))                  (compensation off: the winch holds)

and the drive as L̈₀ = a_t + K_v (L̇₀,ref − L̇₀), with a_t the sheave's vertical acceleration
from the MRU (the crane taken rigid), limited by the drive
(:meth:`bgcrane.crane.winch.Winch.limit`). A payload swinging on the wire leaves z_est wrong by l (1
− cos φ) at a sway angle φ: the compensation does not see it (as a plumb-line estimate cannot).

The joints are held by :class:`bgcrane.control.lift.HoldController`. The one source of the winch
law is :meth:`AhcController.winch_command`, elementwise: on floats for the reference path and
traced for the compiled rollout (:mod:`bgcrane.offshore.vessel_rollout`). The cases of a sea
state it runs in are :mod:`bgcrane.offshore.heave`.
"""

from __future__ import annotations

import math

import numpy as np

from bgcrane.control.lift import HoldController
from bgcrane.errors import InputError
from bgcrane.laws.wire import FLOAT_OPS
from bgcrane.numerics.codegen import ops_for

__all__ = ["AhcController"]


class AhcController:
    """The joints held and the winch compensating the deck's heave (see the module).

    Args:
        system: the :class:`bgcrane.crane.system.CraneSystem` with ``vessel`` and ``winch``
            (its kinematics, wire stiffness k and winch limits are the controller's model).
        z_ref_m: the payload's world height to hold [m].
        dt_s: the control step [s] (the drive's limits hold over it).
        on: compensate (True) or hold the winch (False).
        gain_position_1_s: K_z [1/s]. gain_speed_1_s: K_v [1/s].
        lowering_m_s: a payout speed added to the reference [m/s] (> 0 lowers the payload at
            that world speed; z_ref then moves down with it from z_ref_m at t = 0).
        accel_feedforward: add the sheave's vertical acceleration a_t to the drive's command
            (without it the drive follows the rate reference with the lag of K_v).
        hold: the joints' :class:`bgcrane.control.lift.HoldController` (default: the lift's
            start, the shipped 20 t payload).

    Raises:
        InputError: a system without vessel or winch, a gain ≤ 0 or not finite, dt ≤ 0.
    """

    def __init__(
        self,
        system,
        *,
        z_ref_m: float,
        dt_s: float,
        on: bool = True,
        gain_position_1_s: float = 0.5,
        gain_speed_1_s: float = 10.0,
        lowering_m_s: float = 0.0,
        accel_feedforward: bool = True,
        hold=None,
    ):

        if getattr(system, "winch", None) is None or system.vessel is None:
            raise InputError("system", "a CraneSystem with a vessel and a winch", system)
        for name, value in (
            ("gain_position_1_s", gain_position_1_s),
            ("gain_speed_1_s", gain_speed_1_s),
            ("dt_s", dt_s),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"AhcController.{name}", "a positive number", value)
        if not (isinstance(lowering_m_s, int | float) and math.isfinite(lowering_m_s)):
            raise InputError("AhcController.lowering_m_s", "a finite speed [m/s]", lowering_m_s)
        self.system, self.winch = system, system.winch
        self.z_ref_m, self.dt_s, self.on = float(z_ref_m), float(dt_s), bool(on)
        self.kz, self.kv = float(gain_position_1_s), float(gain_speed_1_s)
        self.lowering_m_s = float(lowering_m_s)
        self.accel_feedforward = bool(accel_feedforward)
        self.stiffness_n_m = float(system.stiffness_n_m)
        if hold is not None and not isinstance(hold, HoldController):
            raise InputError("AhcController.hold", "None or a HoldController", hold)
        self.hold = HoldController() if hold is None else hold
        self.payout0_m: float | None = None

    def start(self, payout_m: float) -> AhcController:
        """Set the winch's length to hold when off (the run's initial L₀ [m]); returns self."""
        self.payout0_m = float(payout_m)
        return self

    def winch_demand(
        self,
        t,
        tip_z,
        tip_vz,
        tip_az,
        payout,
        payout_rate,
        tension,
        *,
        z_ref=None,
        payout0=None,
        kz=None,
        kv=None,
        feedforward=None,
        lowering=None,
        on=None,
    ):
        """The drive's payout acceleration L̈₀ [m/s²] before the drive's limits, elementwise
        (floats or the code generator's tracers).

        Args:
            t: time [s]. tip_z, tip_vz, tip_az: the sheave's world height [m], vertical
                velocity [m/s] and (rigid-crane) vertical acceleration [m/s²].
            payout, payout_rate: L₀ [m], L̇₀ [m/s]. tension: F [N].
            z_ref, payout0, kz, kv, feedforward, lowering: :attr:`z_ref_m`, the held
                length (:meth:`start`), the gains, the feed-forward's factor (1 or 0) and the
                lowering speed, if None (a compiled kernel passes them as inputs, so that one
                kernel serves any run).
            on: 1 to compensate, 0 to hold, if None :attr:`on`. Given (a compiled kernel's
                input), both laws are evaluated and the ``where`` hook takes one, exactly
                the value the branch on :attr:`on` gives: one kernel runs the compensation on
                and off.
        """
        z_ref = self.z_ref_m if z_ref is None else z_ref
        payout0 = self.payout0_m if payout0 is None else payout0
        kz = self.kz if kz is None else kz
        kv = self.kv if kv is None else kv
        lowering = self.lowering_m_s if lowering is None else lowering

        def compensating():
            z_est = (tip_z - payout) - tension * (1.0 / self.stiffness_n_m)
            rate_ref = (tip_vz + lowering) + kz * (z_est - (z_ref - lowering * t))
            feedback = kv * (rate_ref - payout_rate)
            if feedforward is not None:
                return tip_az * feedforward + feedback
            return tip_az + feedback if self.accel_feedforward else feedback

        def holding():
            if payout0 is None:
                raise InputError("AhcController", "start(payout) called before a run", None)
            rate_ref = -kz * (payout - payout0)
            return kv * (rate_ref - payout_rate)

        if on is None:
            return compensating() if self.on else holding()

        return ops_for(on).where(on > 0.5, compensating(), holding())

    def kernel_parameters(self) -> list[float]:
        """The values a compiled kernel takes as inputs (:meth:`winch_demand`'s overrides and
        the winch's limits): z_ref, held length, K_z, K_v, feed-forward factor, lowering
        speed, max speed, max acceleration, max power, and 1 to compensate or 0 to hold."""
        if self.payout0_m is None:
            raise InputError("AhcController", "start(payout) called before a run", None)
        w = self.winch
        return [
            self.z_ref_m,
            self.payout0_m,
            self.kz,
            self.kv,
            1.0 if self.accel_feedforward else 0.0,
            self.lowering_m_s,
            w.max_speed_m_s,
            w.max_accel_m_s2,
            w.max_power_w,
            1.0 if self.on else 0.0,
        ]

    def winch_command(self, ops, t, tip_z, tip_vz, tip_az, payout, payout_rate, tension):
        """:meth:`winch_demand` within the drive's limits (:meth:`bgcrane.crane.winch.Winch.limit`),
        elementwise; ``ops`` the math hooks (``minimum``, ``maximum``)."""
        demand = self.winch_demand(t, tip_z, tip_vz, tip_az, payout, payout_rate, tension)
        return self.winch.limit(demand, payout_rate, tension, self.dt_s, ops=ops)

    def measure(self, t: float, q, v) -> tuple[float, float, float, float]:
        """(z_t, ż_t, a_t, F): what the MRU, the encoders and the load cell give at (t, q, v)
        (the sheave's world height, vertical velocity and rigid-crane vertical acceleration;
        the wire's tension)."""
        s = self.system
        base = s.vessel.at(t)
        p_tip, jac = s.tip(q[:3])
        r = (base.rotation @ p_tip).tolist()
        rv = (base.rotation @ (jac @ v[:3])).tolist()
        w = base.angular_velocity.tolist()
        al = base.angular_acceleration.tolist()
        # z-components of ω × r, α × r and ω × (ω × r)
        wr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2])
        tip_vz = float(base.linear_velocity[2]) + (w[0] * r[1] - w[1] * r[0]) + rv[2]
        tip_az = (
            float(base.linear_acceleration[2])
            + (al[0] * r[1] - al[1] * r[0])
            + (w[0] * wr[1] - w[1] * wr[0])
        )
        tension = s.wire_on_vessel(q, v, base).tension_n
        return float(base.position[2]) + r[2], tip_vz, tip_az, float(tension)

    def __call__(self, t: float, q, v) -> np.ndarray:
        """u = (the hold controller's three efforts, the winch's L̈₀), shape (4,)."""

        q, v = np.asarray(q, float), np.asarray(v, float)
        tip_z, tip_vz, tip_az, tension = self.measure(t, q, v)
        accel = self.winch_command(
            FLOAT_OPS, t, tip_z, tip_vz, tip_az, float(q[6]), float(v[6]), tension
        )
        return np.array([*self.hold(t, q[:6], v[:6]), accel])
