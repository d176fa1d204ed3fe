"""The lift's controllers and commands, each effort written once (floats, and traced into the
compiled rollouts).

* :class:`LiftController`: the lift of Figures 14-15 as gravity-compensated PD tracking of
  :func:`lift_reference`, mapped to the slew torque and the cylinder forces through T(θ);
  :class:`HoldController` the same holding a pose;
* :class:`TimeFunction`: a control that is a function of time only;
* :func:`hydraulic_lift_commands`: the operator's valve commands of the hydraulic lift.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

import numpy as np

from bgcrane.crane.cylinders import triangle_arm
from bgcrane.crane.system import CraneSystem, tip_terms
from bgcrane.errors import InputError
from bgcrane.laws.wire import FLOAT_OPS
from bgcrane.numerics.codegen import ops_for
from bgcrane.rigid.newton_euler import bias, link_constants

__all__ = [
    "HYDRAULIC_DT_S",
    "HYDRAULIC_DURATION_S",
    "HYDRAULIC_START",
    "LIFT_MOVES",
    "LIFT_OMEGA_RAD_S",
    "LIFT_START",
    "LIFT_ZETA",
    "HoldController",
    "LiftController",
    "TimeFunction",
    "hydraulic_lift_commands",
    "lift_plant",
    "lift_reference",
    "smoothstep",
]


def smoothstep(t, t0: float, t1: float):
    """Quintic rest-to-rest profile s(t) from 0 at t0 to 1 at t1, and ṡ, s̈ [1/s, 1/s²].

    ``t`` may be a float (the controllers' per-step path, kept free of numpy overhead) or an
    array; both give the same numbers.
    """
    if isinstance(t, float | int):
        tau = min(max((float(t) - t0) / (t1 - t0), 0.0), 1.0)
    else:
        tau = np.clip((np.asarray(t, float) - t0) / (t1 - t0), 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / (t1 - t0)
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / (t1 - t0) ** 2
    return s, ds, dds


class TimeFunction:
    """A controller that is a pure function of time, u(t) (the state unused): called as every
    controller, ``u = controller(t, q, v)``, and sampled at many times by :meth:`at_times`
    for a compiled rollout, which takes its efforts per step.

    Args:
        fn: u = fn(t [s], q, v), the state ignored, shape (nu,).
    """

    def __init__(self, fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray]):
        self._fn = fn

    def __call__(self, t: float, q, v) -> np.ndarray:
        return np.asarray(self._fn(t, q, v), float)

    def at_times(self, t) -> np.ndarray:
        """u at each of the times t (m,) [s], shape (m, nu): one call each, the same numbers."""
        return np.array([self(float(x), None, None) for x in np.asarray(t, float)])


#: Lift trajectory (Figures 14-15): (joint, start [rad], end [rad], t0 [s], t1 [s]) -- luff the
#: boom up, slew, then lower the payload by folding the jib, each a quintic rest-to-rest move.
LIFT_MOVES = (
    (1, 0.5, 0.8, 1.0, 6.0),
    (0, 0.0, 0.6, 3.0, 10.0),
    (2, -0.6, -1.0, 9.0, 14.0),
)
#: Start of the lift: slew, luff, knuckle [rad].
LIFT_START = (0.0, 0.5, -0.6)
#: Closed-loop natural frequency [rad/s] and damping ratio of the lift's joint PD loops.
LIFT_OMEGA_RAD_S = 2.0
LIFT_ZETA = 1.0


def lift_reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ_ref(t), θ̇_ref, θ̈_ref of the lift [rad, rad/s, rad/s²], shapes (3,)."""
    th = np.array(LIFT_START, float)
    dth, ddth = np.zeros(3), np.zeros(3)
    for j, a, b, t0, t1 in LIFT_MOVES:
        s, ds, dds = smoothstep(t, t0, t1)
        th[j] += (b - a) * s
        dth[j] += (b - a) * ds
        ddth[j] += (b - a) * dds
    return th, dth, ddth


@cache
def lift_plant():
    """The shipped crane whose kinematics, M and g the lift controllers use (cached)."""
    return CraneSystem()  # kinematics and M, g only: the wire law plays no part


class LiftController:
    """Gravity-compensated PD tracking of :func:`lift_reference`, mapped to the slew torque and
    the cylinder forces through T(θ) (seed section 6).

    τ = g(θ) − Jᵀ m g⃗ + M₀ (θ̈_ref + K_d (θ̇_ref − θ̇) + K_p (θ_ref − θ)), with the static
    payload weight m g⃗ hanging from the tip, M₀ the crane's mass matrix (payload as a point
    mass at the tip) at the start, K_p = ω², K_d = 2ζω; then u = T(θ)⁻¹ τ (T is diagonal),
    clipped to the actuator limits. A pure function of (t, measured state).
    """

    def __init__(self, system=None, pose_rad=None):
        plant = lift_plant() if system is None else system
        self._plant = plant
        theta0 = np.array(LIFT_START if pose_rad is None else pose_rad, float)
        if theta0.shape != (3,) or not np.all(np.isfinite(theta0)):
            raise InputError("pose_rad", "3 finite joint angles [rad]", pose_rad)
        self.pose_rad = tuple(float(x) for x in theta0)
        m0, _, _ = plant._terms.terms(theta0, np.zeros(3))
        _, jac = plant.tip(theta0)
        self._m0 = m0 + plant.mass_kg * jac.T @ jac
        self._kp = LIFT_OMEGA_RAD_S**2
        self._kd = 2.0 * LIFT_ZETA * LIFT_OMEGA_RAD_S
        eq = plant.equipment
        self._limits = tuple(
            float(x)
            for x in (eq.slew_motor.max_torque_n_m, *(c.max_force_n for c in eq.cylinders.values()))
        )
        self._m0_rows = tuple(tuple(float(x) for x in row) for row in self._m0)
        self._weight = tuple(float(x) for x in plant.mass_kg * plant.gravity_m_s2)
        self._links = link_constants(plant.model.chain)  # g(θ) by Newton-Euler, as the plant
        self._accel0 = tuple(-float(x) for x in plant.gravity_m_s2)
        # T(θ) is diagonal (actuator i drives joint i): None for the slew motor, else the
        # cylinder's triangle.
        diagonal = [None, None, None]
        for c, tri in enumerate(plant._triangles):
            if tri.joint_index != 1 + c:
                raise InputError("equipment", "cylinder i on joint i (T diagonal)", tri)
            diagonal[tri.joint_index] = tri
        if plant._motor_joint != 0:
            raise InputError("equipment", "the slew motor on joint 0", plant._motor_joint)
        self._diagonal = tuple(diagonal)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ_ref(t), θ̇_ref, θ̈_ref [rad, rad/s, rad/s²], shapes (3,): :func:`lift_reference`."""
        return lift_reference(t)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        theta = q[:3].tolist()
        trig = [(math.cos(x), math.sin(x)) for x in theta]
        ref, dref, ddref = (x.tolist() for x in self.reference(t))
        return np.array(self.effort(FLOAT_OPS, trig, theta, v[:3].tolist(), ref, dref, ddref))

    def effort(self, ops, trig, theta, dtheta, ref, dref, ddref) -> list:
        """u = clip(T⁻¹ τ) from the joints' state, elementwise: the one source of the
        controller, on Python floats (:meth:`__call__`) and traced for the compiled rollouts
        (:mod:`bgcrane.offshore.vessel_rollout`).

        Args:
            ops: math hooks with ``sqrt``, ``minimum``, ``maximum``
                (:data:`bgcrane.laws.wire.FLOAT_OPS`, or the code generator's).
            trig: (cos θ_i, sin θ_i) of the three joints.
            theta, dtheta: joint angles [rad] and rates [rad/s], 3 values each.
            ref, dref, ddref: the reference and its two derivatives, 3 values each.

        Returns:
            the 3 efforts (slew torque [N m], boom and jib cylinder forces [N]).
        """
        plant = self._plant
        (c1, s1), (c2, s2), (c3, s3) = trig
        zero = (0.0, 0.0, 0.0)
        g = bias(self._links, trig, [0.0, 0.0, 0.0], zero, zero, self._accel0)  # g(θ)
        h, l1, l2 = plant._tip
        _, jac = tip_terms(h, l1, l2, c1, s1, c2, s2, c2 * c3 - s2 * s3, s2 * c3 + c2 * s3)
        wx, wy, wz = self._weight
        kp, kd = self._kp, self._kd
        pd = [ddref[i] + kd * (dref[i] - dtheta[i]) + kp * (ref[i] - theta[i]) for i in range(3)]
        out = []
        for i in range(3):
            hold = g[i] - (jac[0][i] * wx + jac[1][i] * wy + jac[2][i] * wz)
            row = self._m0_rows[i]
            tau = hold + (row[0] * pd[0] + row[1] * pd[1] + row[2] * pd[2])
            tri = self._diagonal[i]  # T is diagonal: the slew motor's 1, or a cylinder's arm
            arm = 1.0 if tri is None else triangle_arm(tri, trig[i][0], trig[i][1], ops.sqrt)
            lim = self._limits[i]
            out.append(ops.minimum(ops.maximum(tau / arm, -lim), lim))
        return out


class HoldController(LiftController):
    """The lift controller holding a pose: by default the lift's start (the slack test, the
    vessel scenarios), the 20 t ball of the shipped equipment.

    Args:
        system: the :class:`bgcrane.crane.system.CraneSystem` whose kinematics, payload mass
            (the static weight compensated) and actuator limits the controller uses
            (default: the shipped crane and equipment).
        pose_rad: the held (slew, luff, knuckle) [rad] (default :data:`LIFT_START`); M₀ is
            taken there.

    Raises:
        InputError: a pose that is not 3 finite angles.
    """

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The held pose, at rest, at every t."""
        return np.array(self.pose_rad), np.zeros(3), np.zeros(3)


#: Where the hydraulic lift starts: θ = (slew, luff, knuckle) [rad], the crane held by its oil.
HYDRAULIC_START = (0.0, 0.2, -0.9)
#: Its duration [s] and the step [s] its efforts are recorded at (MuJoCo's and RK4's step).
HYDRAULIC_DURATION_S = 12.0
HYDRAULIC_DT_S = 1e-3


def _window(t: float, start: float, end: float, rise: float = 0.5) -> float:
    """0 outside [start, end], 1 inside, with half-cosine ramps of ``rise`` seconds; t a float
    or a traced value (the hydraulic kernel traces the commands,
    :mod:`bgcrane.hydraulics.kernel`)."""
    ops = ops_for(t)
    x = ops.minimum(ops.minimum((t - start) / rise, (end - t) / rise), 1.0)
    inside = 0.5 * (1.0 - ops.cos(math.pi * x))
    return ops.where(t <= start, 0.0, ops.where(t >= end, 0.0, inside))


def hydraulic_lift_commands(t: float) -> dict[str, float]:
    """The operator's valve commands of ``crane_hydraulic_lift`` at t [s], each in [-1, 1]:
    boom and jib up (0.5-4 s), slew (3-9 s), boom and jib down (8-11.5 s), then centred."""
    return {
        "luff": 0.7 * _window(t, 0.5, 4.0) - 0.5 * _window(t, 8.0, 11.5),
        "knuckle": 0.3 * _window(t, 0.5, 4.0) - 0.3 * _window(t, 8.0, 11.5),
        "slew": 0.6 * _window(t, 3.0, 9.0),
    }
