"""Vessel motion: the ship's six degrees of freedom, and the crane's root frame riding on it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .base import BaseState, cross3
from .errors import InputError

__all__ = ["DOF_NAMES", "Mount", "RegularMotion", "euler_zyx"]

#: The vessel's degrees of freedom, in order: surge, sway, heave [m]; roll, pitch, yaw [rad].
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _cross3f(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def euler_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the ship's orientation (SNAME / Fossen's zyx
    convention, axes fixed in the world), shape (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Mount:
    """Where the crane's root frame sits on the ship.

    Attributes:
        position_m: the root's origin in the ship frame [m], shape (3,).
        rotation: the root's axes in ship axes, shape (3, 3).
    """

    position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        p = np.asarray(self.position_m, dtype=float)
        r = np.asarray(self.rotation, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError("Mount.position_m", "3 finite numbers [m]", self.position_m)
        if r.shape != (3, 3) or np.abs(r.T @ r - np.eye(3)).max() > 1e-9 or np.linalg.det(r) < 0:
            raise InputError("Mount.rotation", "a rotation matrix", self.rotation)
        object.__setattr__(self, "position_m", p)
        object.__setattr__(self, "rotation", r)

    def root(self, ship: BaseState) -> BaseState:
        """The root frame's motion from the ship's (a rigid offset r = R_ship r_m):
        p = p_s + r, R = R_s R_m, v = v_s + ω × r, a = a_s + α × r + ω × (ω × r)."""
        r = ship.rotation @ self.position_m
        w, al = ship.angular_velocity, ship.angular_acceleration
        return BaseState.trusted(
            ship.position + r,
            ship.rotation @ self.rotation,
            ship.linear_velocity + cross3(w, r),
            w,
            ship.linear_acceleration + cross3(al, r) + cross3(w, cross3(w, r)),
            al,
        )


@dataclass(frozen=True)
class RegularMotion:
    """Harmonic vessel motion, each degree of freedom ξ_k(t) = A_k sin(2π t / T_k + φ_k).

    Translations (surge, sway, heave) move the ship's reference point along the world axes;
    the rotations (roll, pitch, yaw) are zyx Euler angles (:func:`euler_zyx`). Velocities and
    accelerations are analytic: ω = ψ̇ ẑ + θ̇ R_z ŷ + φ̇ R_z R_y x̂, and its derivative.

    Args:
        amplitude: per degree of freedom, [m] for surge, sway, heave, [rad] for roll, pitch,
            yaw, length 6 (:data:`DOF_NAMES`).
        period_s: per degree of freedom [s], > 0 where the amplitude is not zero.
        phase_rad: per degree of freedom [rad] (default zeros).
        mount: the crane's root frame on the ship (default: at the ship's reference point).

    Raises:
        InputError: a wrong length, a non-finite value, a period ≤ 0 with a non-zero
            amplitude.
    """

    amplitude: Sequence[float]
    period_s: Sequence[float]
    phase_rad: Sequence[float] = (0.0,) * 6
    mount: Mount = field(default_factory=Mount)

    def __post_init__(self):
        for name in ("amplitude", "period_s", "phase_rad"):
            x = np.asarray(getattr(self, name), dtype=float)
            if x.shape != (6,) or not np.all(np.isfinite(x)):
                raise InputError(f"RegularMotion.{name}", f"6 finite numbers {DOF_NAMES}", x)
            object.__setattr__(self, name, x)
        bad = (self.amplitude != 0.0) & ~(self.period_s > 0.0)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"RegularMotion.period_s[{DOF_NAMES[k]}]", "a period > 0 [s]", self.period_s[k]
            )

    def dofs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) of the six degrees of freedom at time t [s], each shape (6,)."""
        positive = self.period_s > 0.0
        w = np.where(positive, 2.0 * np.pi / np.where(positive, self.period_s, 1.0), 0.0)
        arg = w * t + self.phase_rad
        s, c = np.sin(arg), np.cos(arg)
        a = self.amplitude
        return a * s, a * w * c, -a * w * w * s

    def ship(self, t: float) -> BaseState:
        """The ship's reference frame at time t [s]."""
        x, xd, xdd = (a.tolist() for a in self.dofs(t))
        roll, pitch, yaw = x[3:]
        dr, dp, dy = xd[3:]
        ddr, ddp, ddy = xdd[3:]
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        y_axis = (-sy, cy, 0.0)  # R_z ŷ
        x_axis = (cy * cp, sy * cp, -sp)  # R_z R_y x̂
        w_zy = (dp * y_axis[0], dp * y_axis[1], dy)  # ψ̇ ẑ + θ̇ R_z ŷ, the R_z R_y frame's
        omega = [w_zy[k] + dr * x_axis[k] for k in range(3)]
        a1 = _cross3f((0.0, 0.0, dy), y_axis)  # ẑ ψ̇ × R_z ŷ
        a2 = _cross3f(w_zy, x_axis)
        alpha = [
            (ddy if k == 2 else 0.0) + ddp * y_axis[k] + dp * a1[k] + ddr * x_axis[k] + dr * a2[k]
            for k in range(3)
        ]
        return BaseState.trusted(
            np.array(x[:3]),
            euler_zyx(roll, pitch, yaw),
            np.array(xd[:3]),
            np.array(omega),
            np.array(xdd[:3]),
            np.array(alpha),
        )

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the ship's motion carried to the mount)."""
        return self.mount.root(self.ship(t))
