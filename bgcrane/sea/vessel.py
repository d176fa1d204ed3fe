"""Vessel motion: the ship's six degrees of freedom, and the crane's root frame riding on it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bgcrane.errors import InputError
from bgcrane.rigid.root_motion import BaseState
from bgcrane.sea.waves import jonswap, load_rao_csv

__all__ = [
    "DOF_NAMES",
    "IrregularSea",
    "MotionTable",
    "Mount",
    "QuadraticMotion",
    "RegularMotion",
    "euler_zyx",
    "extrapolate",
    "hermite_coefficients",
    "hermite_value",
    "motion_states",
    "mount_terms",
    "ship_state",
    "ship_terms",
]

#: The vessel's degrees of freedom, in order: surge, sway, heave [m]; roll, pitch, yaw [rad].
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _six(argument: str, raw) -> np.ndarray:
    """One value per degree of freedom (:data:`DOF_NAMES`), finite, as a (6,) array."""
    x = np.asarray(raw, dtype=float)
    if x.shape != (6,) or not np.all(np.isfinite(x)):
        raise InputError(argument, f"6 finite numbers {DOF_NAMES}", x)
    return x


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


def _product(a, b) -> np.ndarray:
    """a @ b, shapes (i, k) and (k, j), by numpy's own loop (einsum without BLAS): the same
    bits whatever BLAS's thread count (OpenBLAS splits a product differently on 1 thread and
    on many, and a Dask worker runs it on one), so that a sea's motion, and every case of a
    sweep, repeats exactly."""
    return np.einsum("ik,kj->ij", a, b, optimize=False)


def euler_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the ship's orientation (SNAME / Fossen's zyx
    convention, axes fixed in the world), shape (3, 3) (:func:`ship_terms`)."""
    zero = (0.0,) * 6
    rot, _, _ = ship_terms((0.0, 0.0, 0.0, float(roll), float(pitch), float(yaw)), zero, zero)
    return np.array(rot)


def ship_terms(x, xd, xdd, *, cos=math.cos, sin=math.sin):
    """The ship's frame from its six degrees of freedom, elementwise (floats, arrays or the
    code generator's tracers): (R, ω, α) with R = Rz(ψ) Ry(θ) Rx(φ) as 3 rows of 3, and
    ω = ψ̇ ẑ + θ̇ R_z ŷ + φ̇ R_z R_y x̂ and its derivative α, 3 values each (world axes).

    Args:
        x, xd, xdd: the six degrees of freedom (surge, sway, heave [m]; zyx Euler roll,
            pitch, yaw [rad]) and their first two derivatives, 6 values each.
        cos, sin: the trigonometric functions to use.
    """
    roll, pitch, yaw = x[3], x[4], x[5]
    dr, dp, dy = xd[3], xd[4], xd[5]
    ddr, ddp, ddy = xdd[3], xdd[4], xdd[5]
    cr, sr = cos(roll), sin(roll)
    cp, sp = cos(pitch), sin(pitch)
    cy, sy = cos(yaw), sin(yaw)
    rot = (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )
    y_axis = (-sy, cy, 0.0)  # R_z ŷ
    x_axis = (cy * cp, sy * cp, -sp)  # R_z R_y x̂
    w_zy = (dp * y_axis[0], dp * y_axis[1], dy)  # ψ̇ ẑ + θ̇ R_z ŷ, the R_z R_y frame's
    omega = tuple(w_zy[k] + dr * x_axis[k] for k in range(3))
    a1 = _cross3f((0.0, 0.0, dy), y_axis)  # ψ̇ ẑ × R_z ŷ
    a2 = _cross3f(w_zy, x_axis)
    alpha = tuple(
        (ddy if k == 2 else 0.0) + ddp * y_axis[k] + dp * a1[k] + ddr * x_axis[k] + dr * a2[k]
        for k in range(3)
    )
    return rot, omega, alpha


def mount_terms(ship_x, rot, omega, alpha, xd, xdd, offset, mount_rot):
    """The root frame's motion from the ship's, elementwise: r = R r_m, p = p_s + r,
    R_root = R R_m, v = v_s + ω × r, a = a_s + α × r + ω × (ω × r).

    Args:
        ship_x, xd, xdd: the ship's degrees of freedom and derivatives (the first three are
            its reference point's position, velocity, acceleration [m, m/s, m/s²]).
        rot, omega, alpha: from :func:`ship_terms`.
        offset: the mount's position in the ship frame [m], 3 floats.
        mount_rot: the mount's axes in ship axes, 3 rows of 3 floats.

    Returns:
        (p, R_root (3 rows), v, a), 3 values each (world).
    """
    r = tuple(rot[i][0] * offset[0] + rot[i][1] * offset[1] + rot[i][2] * offset[2]
              for i in range(3))  # fmt: skip
    p = tuple(ship_x[i] + r[i] for i in range(3))
    root = tuple(
        tuple(sum_of_products(rot[i], [mount_rot[k][j] for k in range(3)]) for j in range(3))
        for i in range(3)
    )
    wr = _cross3f(omega, r)
    v = tuple(xd[i] + wr[i] for i in range(3))
    ar, wwr = _cross3f(alpha, r), _cross3f(omega, wr)
    a = tuple(xdd[i] + ar[i] + wwr[i] for i in range(3))
    return p, root, v, a


def sum_of_products(a, b):
    """a₀b₀ + a₁b₁ + a₂b₂, elementwise."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def ship_state(x, xd, xdd) -> BaseState:
    """The ship's frame from its six degrees of freedom and their first two derivatives
    (surge, sway, heave [m] along the world axes; zyx Euler roll, pitch, yaw [rad]), each
    shape (6,): ω = ψ̇ ẑ + θ̇ R_z ŷ + φ̇ R_z R_y x̂ and its derivative, exactly
    (:func:`ship_terms`)."""
    x, xd, xdd = (np.asarray(a, float).tolist() for a in (x, xd, xdd))
    rot, omega, alpha = ship_terms(x, xd, xdd)
    return BaseState.trusted(
        np.array(x[:3]),
        np.array(rot),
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
        w, al = ship.angular_velocity, ship.angular_acceleration
        p, rot, v, a = mount_terms(
            ship.position.tolist(),
            ship.rotation.tolist(),
            w.tolist(),
            al.tolist(),
            ship.linear_velocity.tolist(),
            ship.linear_acceleration.tolist(),
            self.position_m.tolist(),
            self.rotation.tolist(),
        )
        return BaseState.trusted(np.array(p), np.array(rot), np.array(v), w, np.array(a), al)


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
            object.__setattr__(self, name, _six(f"RegularMotion.{name}", getattr(self, name)))
        bad = (self.amplitude != 0.0) & ~(self.period_s > 0.0)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"RegularMotion.period_s[{DOF_NAMES[k]}]", "a period > 0 [s]", self.period_s[k]
            )

    def dofs_many(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) at the times t [s], shape (T,), each shape (T, 6)."""
        x, xd, xdd = self.dofs(np.asarray(t, float)[:, None])
        return x, xd, xdd

    def dofs_grid(self, spacing_s: float, count: int):
        """(ξ, ξ̇, ξ̈) at the times k h, k = 0 .. count − 1, each shape (count, 6)."""
        return self.dofs_many(np.arange(count) * float(spacing_s))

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


def extrapolate(x0, xd0, xdd0, tau):
    """(ξ, ξ̇, ξ̈) at τ after a time where they were (x0, xd0, xdd0), the acceleration held:
    ξ = x0 + xd0 τ + ½ xdd0 τ², ξ̇ = xd0 + xdd0 τ, elementwise (floats, arrays or the code
    generator's tracers), 6 values each. An exported FMU extrapolates its vessel inputs so
    over a communication step; :class:`QuadraticMotion` is that motion for all time."""
    x = [x0[i] + (xd0[i] * tau + (0.5 * xdd0[i]) * (tau * tau)) for i in range(6)]
    xd = [xd0[i] + xdd0[i] * tau for i in range(6)]
    return x, xd, [xdd0[i] for i in range(6)]


@dataclass(frozen=True)
class QuadraticMotion:
    """The vessel moving with constant accelerations: ξ(t) = ξ0 + ξ̇0 t + ½ ξ̈0 t² for each
    degree of freedom (:func:`extrapolate`), e.g. a ship at rest (the default) or a test
    motion that an FMU's input extrapolation reproduces exactly.

    Args:
        position, rate, acceleration: ξ0 [m, rad], ξ̇0 [m/s, rad/s], ξ̈0 [m/s², rad/s²],
            6 values each (:data:`DOF_NAMES`; default zeros).
        mount: the crane's root frame on the ship.

    Raises:
        InputError: a wrong length or a non-finite value.
    """

    position: Sequence[float] = (0.0,) * 6
    rate: Sequence[float] = (0.0,) * 6
    acceleration: Sequence[float] = (0.0,) * 6
    mount: Mount = field(default_factory=Mount)

    def __post_init__(self):
        for name in ("position", "rate", "acceleration"):
            object.__setattr__(self, name, _six(f"QuadraticMotion.{name}", getattr(self, name)))

    def dofs_many(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) at the times t [s], shape (T,), each shape (T, 6)."""
        tau = np.asarray(t, float)[:, None]
        x, xd, xdd = extrapolate(self.position, self.rate, self.acceleration, tau)
        return (np.column_stack(x), np.column_stack(xd),
                np.column_stack([np.broadcast_to(a, tau.shape[0]) for a in xdd]))  # fmt: skip

    def dofs_grid(self, spacing_s: float, count: int):
        """(ξ, ξ̇, ξ̈) at the times k h, k = 0 .. count − 1, each shape (count, 6)."""
        return self.dofs_many(np.arange(count) * float(spacing_s))

    def dofs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) of the six degrees of freedom at time t [s], each shape (6,)."""
        x, xd, xdd = extrapolate(self.position, self.rate, self.acceleration, float(t))
        return np.array(x), np.array(xd), np.array(xdd)

    def ship(self, t: float) -> BaseState:
        """The ship's reference frame at time t [s]."""
        return ship_state(*self.dofs(t))

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the ship's motion carried to the mount)."""
        return _cached_at(self, t)


#: Length between perpendiculars and beam of the MSS supply vessel [m] (supply.mat).
MSS_SUPPLY_SIZE_M = (82.8, 19.2)
#: From MSS's body axes (x forward, y starboard, z down) to bgcrane's (x forward, y port,
#: z up): a half turn about x flips sway, heave, pitch and yaw.
MSS_TO_Z_UP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


class IrregularSea:
    """Vessel motion in an irregular long-crested sea: a JONSWAP spectrum through the
    vessel's RAOs, synthesized as a sum of harmonic components.

    The spectrum (:func:`bgcrane.sea.waves.jonswap`, DNV-RP-C205's form) is split over the RAO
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
        rao: a :class:`bgcrane.sea.waves.RaoTable` (default: the shipped MSS supply vessel).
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
        if not share >= 0.98:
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
        return np.einsum("...k,k->...", np.cos(arg), self.amplitude_m, optimize=False)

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

    def dofs_many(self, t, *, chunk: int = 2048) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) at the times t [s], shape (T,), each shape (T, 6): the sum of
        :meth:`dofs` as one complex matrix product per chunk of times."""
        t = np.asarray(t, float).ravel()
        out = np.empty((t.size, 18))
        coeffs = self._response_rows()
        w = self.omega_rad_s
        for lo in range(0, t.size, chunk):
            ts = t[lo : lo + chunk]
            out[lo : lo + ts.size] = _product(coeffs, np.exp(1j * np.multiply.outer(w, ts))).real.T
        return out[:, :6], out[:, 6:12], out[:, 12:]

    def dofs_grid(self, spacing_s: float, count: int, *, chunk: int = 2048):
        """(ξ, ξ̇, ξ̈) at the times k h, k = 0 .. count − 1, each shape (count, 6): as
        :meth:`dofs_many`, with the phases factored, e^{iω(t₀ + j h)} = e^{iωt₀} e^{iωjh},
        so that one chunk's e^{iωjh} serve every chunk (t₀ = (lo) h, exactly as k h)."""
        h = float(spacing_s)
        out = np.empty((count, 18))
        coeffs = self._response_rows()
        w = self.omega_rad_s
        local = np.exp(1j * np.multiply.outer(w, np.arange(min(chunk, count)) * h))
        # Re(a b) = Re a Re b − Im a Im b: one real product of twice the inner length.
        local_ri = np.concatenate([local.real, local.imag])
        for lo in range(0, count, chunk):
            m = min(chunk, count - lo)
            rows = coeffs * np.exp(1j * w * (lo * h))
            rows_ri = np.concatenate([rows.real, -rows.imag], axis=1)
            out[lo : lo + m] = _product(rows_ri, local_ri[:, :m]).T
        return out[:, :6], out[:, 6:12], out[:, 12:]

    def _response_rows(self) -> np.ndarray:
        """The complex responses of ξ, ξ̇, ξ̈ per component, shape (18, n)."""
        w = self.omega_rad_s
        return np.concatenate([self._c, self._c * (1j * w), self._c * (-(w**2))])

    def ship(self, t: float) -> BaseState:
        """The ship's reference frame at time t [s]."""
        return ship_state(*self.dofs(t))

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the last time asked is remembered)."""
        return _cached_at(self, t)


def hermite_coefficients(x, xd, xdd, knot_s: float) -> np.ndarray:
    """The quintic Hermite polynomial on each interval between evenly spaced knots, matching
    value, first and second derivative at both ends, in the interval's own variable
    u = (t − t_k) / h ∈ [0, 1]: p(u) = Σ_j c_j u^j, c₀ = y₀, c₁ = h y₀', c₂ = h² y₀''/2,
    c₃ = 10Δ − 6d₀ − 4d₁ − 1.5s₀ + 0.5s₁, c₄ = −15Δ + 8d₀ + 7d₁ + 1.5s₀ − s₁,
    c₅ = 6Δ − 3(d₀ + d₁) − 0.5(s₀ − s₁), with Δ = y₁ − y₀, d = h y', s = h² y''.

    Args:
        x, xd, xdd: values and derivatives at the knots, shape (K, m).
        knot_s: the knot spacing h [s].

    Returns:
        c, shape (K − 1, m, 6).
    """
    h = float(knot_s)
    y0, y1 = x[:-1], x[1:]
    d0, d1 = h * xd[:-1], h * xd[1:]
    s0, s1 = h * h * xdd[:-1], h * h * xdd[1:]
    delta = y1 - y0
    return np.stack(
        [
            y0,
            d0,
            0.5 * s0,
            10.0 * delta - 6.0 * d0 - 4.0 * d1 - 1.5 * s0 + 0.5 * s1,
            -15.0 * delta + 8.0 * d0 + 7.0 * d1 + 1.5 * s0 - s1,
            6.0 * delta - 3.0 * (d0 + d1) - 0.5 * (s0 - s1),
        ],
        axis=-1,
    )


def hermite_value(c, u, inv_h):
    """(p, p', p'') of :func:`hermite_coefficients`' polynomial at u, in time units (p' =
    dp/du / h), by Horner's rule, elementwise (floats, arrays or tracers); ``c`` indexable
    0..5, ``inv_h`` = 1 / h [1/s]."""
    c0, c1, c2, c3, c4, c5 = (c[j] for j in range(6))
    p = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
    dp = (c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * (5.0 * c5))))) * inv_h
    ddp = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * (20.0 * c5)))) * (inv_h * inv_h)
    return p, dp, ddp


#: Knot spacing of :class:`MotionTable` [s]. Its quintic splines through the supply vessel's
#: motion in a JONSWAP sea (components up to π rad/s) were measured within 1.6e-11 of the
#: positions, 5.8e-10 of the velocities and 1.2e-7 of the accelerations (relative to the
#: largest degree of freedom; the error falls as h⁶, h⁵, h⁴; tests/test_vessel.py).
TABLE_KNOT_S = 0.05


def motion_states(motion, t, *, cos=np.cos, sin=np.sin) -> BaseState:
    """The root frame's motion at many times t [s], shape (T,), as one batched
    :class:`bgcrane.BaseState` (fields (T, 3), rotation (T, 3, 3)): the degrees of freedom
    from the motion's ``dofs_many``, then :func:`ship_terms` and :func:`mount_terms`,
    elementwise on arrays (the same source as ``.at(t)``).

    Args:
        cos, sin: the trigonometric functions on arrays (numpy's by default; the math
            library's elementwise gives the bits ``.at(t)`` computes, where numpy's own loops
            differ from it in the last place).
    """
    x, xd, xdd = (a.T for a in motion.dofs_many(np.asarray(t, float)))  # (6, T) each
    rot, omega, alpha = ship_terms(x, xd, xdd, cos=cos, sin=sin)
    mount = motion.mount
    p, root, v, a = mount_terms(
        x, rot, omega, alpha, xd, xdd, mount.position_m.tolist(), mount.rotation.tolist()
    )
    size = np.asarray(t).size

    def vec(c):
        return np.stack([np.broadcast_to(np.asarray(e, float), (size,)) for e in c], axis=-1)

    rotation = np.stack([vec(row) for row in root], axis=-2)
    return BaseState.trusted(vec(p), rotation, vec(v), vec(omega), vec(a), vec(alpha))


class MotionTable:
    """A vessel motion tabulated for the compiled rollouts: each degree of freedom a quintic
    Hermite spline through its values, first and second derivatives at evenly spaced knots
    (exact there), so that a kernel evaluates it with a few products instead of the
    motion's hundreds of components. It is a vessel motion itself (``.at(t)``,
    ``.dofs(t)``), so the reference path integrates exactly the motion the kernel does.

    Args:
        motion: a vessel motion with ``dofs_grid(spacing, count)`` and ``mount``
            (:class:`RegularMotion`, :class:`IrregularSea`).
        duration_s: the time span to cover, from 0 [s].
        knot_s: the knot spacing [s] (default :data:`TABLE_KNOT_S`).

    Attributes:
        coefficients: shape (K, 6, 6), interval × degree of freedom × power of u.
        knot_s, mount, source (the tabulated motion), duration_s.

    Raises:
        InputError: a duration or spacing that is not positive and finite; a motion without
            ``dofs_grid``.
    """

    def __init__(self, motion, duration_s: float, *, knot_s: float = TABLE_KNOT_S):
        for name, value in (("duration_s", duration_s), ("knot_s", knot_s)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"MotionTable.{name}", "a positive number of seconds", value)
        if not hasattr(motion, "dofs_grid") or not hasattr(motion, "mount"):
            raise InputError(
                "MotionTable.motion", "a vessel motion (RegularMotion, IrregularSea)", motion
            )
        intervals = max(1, math.ceil(duration_s / knot_s))
        knots = motion.dofs_grid(float(knot_s), intervals + 1)
        self.coefficients = hermite_coefficients(*knots, knot_s)
        self.knot_s, self.duration_s = float(knot_s), float(duration_s)
        self.mount, self.source = motion.mount, motion

    def dofs_many(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) at the times t [s], shape (T,), each shape (T, 6)."""
        x = np.asarray(t, float) / self.knot_s
        i = np.clip(x.astype(int), 0, self.coefficients.shape[0] - 1)
        u = (x - i)[:, None]
        c = np.moveaxis(self.coefficients[i], 2, 0)  # (6 powers, T, 6 dofs)
        return hermite_value(c, u, 1.0 / self.knot_s)

    def _interval(self, t: float) -> tuple[int, float]:
        x = float(t) / self.knot_s
        i = min(max(int(x), 0), self.coefficients.shape[0] - 1)
        return i, x - i

    def dofs(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ξ, ξ̇, ξ̈) of the six degrees of freedom at time t [s], each shape (6,)."""
        i, u = self._interval(t)
        inv_h = 1.0 / self.knot_s
        rows = [hermite_value(c, u, inv_h) for c in self.coefficients[i].tolist()]
        return tuple(np.array([r[j] for r in rows]) for j in range(3))

    def ship(self, t: float) -> BaseState:
        """The ship's reference frame at time t [s]."""
        return ship_state(*self.dofs(t))

    def at(self, t: float) -> BaseState:
        """The crane's root frame at time t [s] (the last time asked is remembered)."""
        return _cached_at(self, t)
