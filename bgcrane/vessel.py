"""Vessel motion: the ship's six degrees of freedom, and the crane's root frame riding on it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .base import BaseState, cross3
from .errors import InputError

__all__ = ["DOF_NAMES", "IrregularSea", "Mount", "RegularMotion", "euler_zyx", "ship_state"]

#: The vessel's degrees of freedom, in order: surge, sway, heave [m]; roll, pitch, yaw [rad].
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _cached_at(motion, t: float) -> BaseState:
    """``motion.mount.root(motion.ship(t))``, reusing the previous call's result for the same
    t (the BaseState is immutable, so sharing it is safe)."""
    t = float(t)
    last = motion.__dict__.get("_last_at")
    if last is not None and last[0] == t:
        return last[1]
    state = motion.mount.root(motion.ship(t))
    object.__setattr__(motion, "_last_at", (t, state))
    return state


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


def ship_state(x, xd, xdd) -> BaseState:
    """The ship's frame from its six degrees of freedom and their first two derivatives
    (surge, sway, heave [m] along the world axes; zyx Euler roll, pitch, yaw [rad]), each
    shape (6,): ω = ψ̇ ẑ + θ̇ R_z ŷ + φ̇ R_z R_y x̂ and its derivative, exactly."""
    x, xd, xdd = (np.asarray(a, float).tolist() for a in (x, xd, xdd))
    roll, pitch, yaw = x[3:]
    dr, dp, dy = xd[3:]
    ddr, ddp, ddy = xdd[3:]
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    y_axis = (-sy, cy, 0.0)  # R_z ŷ
    x_axis = (cy * cp, sy * cp, -sp)  # R_z R_y x̂
    w_zy = (dp * y_axis[0], dp * y_axis[1], dy)  # ψ̇ ẑ + θ̇ R_z ŷ, the R_z R_y frame's
    omega = [w_zy[k] + dr * x_axis[k] for k in range(3)]
    a1 = _cross3f((0.0, 0.0, dy), y_axis)  # ψ̇ ẑ × R_z ŷ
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
        return ship_state(*self.dofs(t))

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the ship's motion carried to the mount).
        The last time asked is remembered (RK4's two midpoint stages share theirs)."""
        return _cached_at(self, t)


#: Length between perpendiculars and beam of the MSS supply vessel [m] (supply.mat).
MSS_SUPPLY_SIZE_M = (82.8, 19.2)
#: From MSS's body axes (x forward, y starboard, z down) to bgcrane's (x forward, y port,
#: z up): a half turn about x flips sway, heave, pitch and yaw.
MSS_TO_Z_UP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


class IrregularSea:
    """Vessel motion in an irregular long-crested sea: a JONSWAP spectrum through the
    vessel's RAOs, synthesized as a sum of harmonic components.

    The spectrum (:func:`bgcrane.waves.jonswap`, DNV-RP-C205's form) is split over the RAO
    table's frequency range into ``components`` bins of equal width Δω; each component has a
    seeded random frequency inside its bin (so the record does not repeat: no common period)
    and a seeded random phase φ_i, and the amplitude a_i = √(2 S(ω_i) Δω). The wave elevation
    is η(t) = Σ a_i cos(ω_i t + φ_i) and each degree of freedom
    ξ_k(t) = Σ a_i |H_k(ω_i, β)| cos(ω_i t + φ_i + ∠H_k) with H the RAO at the wave heading β
    relative to the ship (as MSS's ``waveMotionRAO``, zero speed: encounter frequency ω),
    derivatives analytic. The RAOs' body axes are turned to bgcrane's z-up frame
    (:data:`MSS_TO_Z_UP`).

    Args:
        hs_m: significant wave height [m], > 0.
        tp_s: peak period [s]; the table must hold 98 % of the spectrum's energy (the rest
            would lower Hs by 1 %).
        heading_deg: wave heading relative to the ship [deg] (the table's convention; MSS:
            0 following, 90 beam, 180 head sea).
        gamma: JONSWAP peak enhancement (1-7).
        seed: seed of the frequencies and phases.
        rao: a :class:`bgcrane.waves.RaoTable` (default: the shipped MSS supply vessel).
        components: number of harmonic components.
        mount: the crane's root on the ship.
        size_m: the ship's length and beam [m], for the mount check (default: the shipped
            MSS supply vessel's 82.8 m x 19.2 m with the shipped table, else unchecked).

    Raises:
        InputError: Hs ≤ 0, a Tp whose spectrum the table's frequencies do not cover, γ out
            of range, fewer than 10 components, a mount outside the ship's length and beam.
    """

    def __init__(
        self,
        hs_m: float,
        tp_s: float,
        heading_deg: float = 90.0,
        *,
        gamma: float = 3.3,
        seed: int = 0,
        rao=None,
        components: int = 400,
        mount: Mount | None = None,
        size_m: tuple[float, float] | None = None,
    ):
        from scipy.integrate import trapezoid

        from .waves import jonswap, load_rao_csv

        if int(components) < 10:
            raise InputError("components", "at least 10 harmonic components", components)
        table = load_rao_csv() if rao is None else rao
        mount = mount or Mount()
        size = MSS_SUPPLY_SIZE_M if (size_m is None and rao is None) else size_m
        if size is not None:
            x, y = float(mount.position_m[0]), float(mount.position_m[1])
            if abs(x) > size[0] / 2.0 or abs(y) > size[1] / 2.0:
                raise InputError(
                    "Mount.position_m",
                    f"a point on the ship (|x| <= {size[0] / 2:g} m, |y| <= {size[1] / 2:g} m)",
                    mount.position_m,
                )
        lo, hi = float(table.omega_rad_s[0]), float(table.omega_rad_s[-1])
        fine = np.linspace(lo / 4.0, hi * 4.0, 20001)
        s_fine = jonswap(fine, hs_m, tp_s, gamma)
        inside = (fine >= lo) & (fine <= hi)
        share = float(trapezoid(s_fine * inside, fine) / trapezoid(s_fine, fine))
        if share < 0.98:
            raise InputError(
                "tp_s",
                f"a peak period whose spectrum lies in the RAO table's {lo:g}-{hi:g} rad/s "
                f"(it holds {100 * share:.1f} % of the energy)",
                tp_s,
            )
        rng = np.random.default_rng(seed)
        n = int(components)
        dw = (hi - lo) / n
        omega = lo + (np.arange(n) + rng.uniform(0.0, 1.0, n)) * dw
        phase = rng.uniform(0.0, 2.0 * np.pi, n)
        amp = np.sqrt(2.0 * jonswap(omega, hs_m, tp_s, gamma) * dw)
        h = table.at(omega, heading_deg) * MSS_TO_Z_UP[:, None]  # (6, n)
        self.hs_m, self.tp_s, self.heading_deg, self.gamma = hs_m, tp_s, heading_deg, gamma
        self.seed, self.rao, self.mount = seed, table, mount
        self.omega_rad_s, self.phase_rad, self.amplitude_m = omega, phase, amp
        self._c = amp * h * np.exp(1j * phase)  # complex response per component, (6, n)

    def elevation(self, t) -> np.ndarray:
        """Wave elevation η(t) [m] at the ship's reference point, t [s] scalar or array."""
        t = np.asarray(t, float)
        arg = np.multiply.outer(t, self.omega_rad_s) + self.phase_rad
        return np.cos(arg) @ self.amplitude_m

    def dofs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) of the six degrees of freedom at time t [s], each shape (6,)."""
        e = np.exp(1j * self.omega_rad_s * float(t))
        z = self._c * e
        w = self.omega_rad_s
        return (
            z.sum(axis=1).real,
            (z * (1j * w)).sum(axis=1).real,
            (z * (-(w**2))).sum(axis=1).real,
        )

    def ship(self, t: float) -> BaseState:
        """The ship's reference frame at time t [s]."""
        return ship_state(*self.dofs(t))

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the last time asked is remembered)."""
        return _cached_at(self, t)
