"""A serial chain with viscous joint damping and joint torque motors, as an integrable system."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bgcrane.errors import InputError, NumericalError
from bgcrane.rigid import closed_form as cf

__all__ = ["DYNAMICS", "ChainSystem", "solve_small"]

#: Ways to evaluate M, C, g: the closed forms of :mod:`bgcrane.rigid.closed_form` (fast, shipped
#: models only) or the generic :class:`bgcrane.Model` (any chain).
DYNAMICS = ("closed_form", "model")


def _solve_floats(m: list[list[float]], f: list[float]) -> list[float]:
    """:func:`solve_small` on Python floats: M as n ≤ 3 rows, f as n floats.

    Raises:
        NumericalError: M is singular.
    """
    n = len(f)
    if n == 1:
        det = m[0][0]
        if det == 0.0:
            raise NumericalError("the mass matrix is singular")
        return [f[0] / det]
    if n == 2:
        (a, b), (c, d) = m
        det = a * d - b * c
        if det == 0.0:
            raise NumericalError("the mass matrix is singular")
        f0, f1 = f
        return [(d * f0 - b * f1) / det, (a * f1 - c * f0) / det]
    (a, b, c), (d, e, g), (h, i, k) = m
    co0, co1, co2 = e * k - g * i, g * h - d * k, d * i - e * h
    det = a * co0 + b * co1 + c * co2
    if det == 0.0:
        raise NumericalError("the mass matrix is singular")
    f0, f1, f2 = f
    return [
        (co0 * f0 + (c * i - b * k) * f1 + (b * g - c * e) * f2) / det,
        (co1 * f0 + (a * k - c * h) * f1 + (c * d - a * g) * f2) / det,
        (co2 * f0 + (b * h - a * i) * f1 + (a * e - b * d) * f2) / det,
    ]


def solve_small(m: np.ndarray, f: np.ndarray) -> np.ndarray:
    """x = M⁻¹ f for one SPD matrix M, shape (n, n), by the adjugate for n ≤ 3.

    A rollout solves M x = f four times a step; for n ≤ 3 the explicit inverse costs ~1 µs
    against ~15 µs of ``numpy.linalg.solve``'s call overhead, and for the well-conditioned mass
    matrices here (cond(M) < 1e3) it agrees with LAPACK to round-off (tested).

    Raises:
        NumericalError: M is singular.
    """
    n = m.shape[0]
    if n <= 3:
        return np.array(_solve_floats(m.tolist(), np.asarray(f, float).tolist()))
    try:
        return np.linalg.solve(m, f)
    except np.linalg.LinAlgError:
        raise NumericalError("the mass matrix is singular") from None


class ClosedFormTerms:
    """M(q), C(q, v) v + g(q) and V(q) of a shipped chain from its closed form."""

    def __init__(self, model, *, kind: str | None = None):
        name = kind or model.name
        if name not in ("pendulum", "arm", "crane"):
            raise InputError("dynamics", "'model' for a chain without a closed form", name)
        self._name = name
        self._params = getattr(cf, f"{name}_params")(model.chain)
        self._dynamics = getattr(cf, f"{name}_dynamics")

    def terms(self, q: np.ndarray, v: np.ndarray):
        """(M (n, n), C v + g (n,), V [J]) at one state, on floats (``math``): the same
        closed-form source as the batched path, ~10x faster for a single state."""
        m, h, pot = self.floats(np.asarray(q, float).tolist(), np.asarray(v, float).tolist())
        return np.array(m), np.array(h), pot

    def floats(self, q: list[float], v: list[float]):
        """(M as n rows of floats, C v + g as n floats, V [J]) at one state given as lists."""
        p, name = self._params, self._name
        if name == "pendulum":
            m, g, pot = cf.pendulum_terms(p, q[0], cos=math.cos, sin=math.sin)
            return [[m]], [g], pot
        if name == "arm":
            t = cf.arm_terms(p, q[0], q[1], cos=math.cos, sin=math.sin)
            cv1, cv2 = cf.arm_coriolis_times_v(t, v[0], v[1])
            return [[t.M11, t.M12], [t.M12, t.M22]], [cv1 + t.g1, cv2 + t.g2], t.V
        t, (cv1, cv2, cv3) = self._crane(q[1], q[2], v[0], v[1], v[2])
        m = [[t.M11, 0.0, 0.0], [0.0, t.M22, t.M23], [0.0, t.M23, t.M33]]
        return m, [cv1, cv2 + t.g2, cv3 + t.g3], t.V

    def _crane(self, theta2: float, theta3: float, d1: float, d2: float, d3: float):
        t = cf.crane_terms(self._params, theta2, theta3, cos=math.cos, sin=math.sin)
        return t, cf.crane_coriolis_times_v(t, d1, d2, d3)

    def crane_floats(self, theta2: float, theta3: float, d1: float, d2: float, d3: float):
        """The crane's entries as Python floats: (M11, M22, M23, M33, h1, h2, h3), h = C θ̇ + g
        (M12 = M13 = 0 in the closed form), from the same source as :meth:`terms`."""
        t, (cv1, cv2, cv3) = self._crane(theta2, theta3, d1, d2, d3)
        return t.M11, t.M22, t.M23, t.M33, cv1, cv2 + t.g2, cv3 + t.g3

    def batch_energy_terms(self, q: np.ndarray, v: np.ndarray):
        """(M (b, n, n), V (b,)) at a batch of states."""
        r = self._dynamics(self._params, q, v)
        return r.M, r.V


class ModelTerms:
    """The same terms from the generic model."""

    def __init__(self, model):
        self._model = model

    def terms(self, q: np.ndarray, v: np.ndarray):
        """(M (n, n), C v + g (n,), V [J]) at one state."""
        m = self._model
        return m.mass_matrix(q), m.nonlinear_effects(q, v), float(m.potential_energy(q))

    def batch_energy_terms(self, q: np.ndarray, v: np.ndarray):
        """(M (b, n, n), V (b,)) at a batch of states."""
        return self._model.mass_matrix(q), self._model.potential_energy(q)


def make_terms(model, dynamics: str):
    """The evaluator of M, C v + g, V named by ``dynamics`` (one of :data:`DYNAMICS`)."""
    if dynamics == "closed_form":
        return ClosedFormTerms(model)
    if dynamics == "model":
        return ModelTerms(model)
    raise InputError("dynamics", f"one of {DYNAMICS}", dynamics)


class ChainSystem:
    """M q̈ + C q̇ + g + D q̇ = B u: a chain with joint damping D = diag(d) and torque motors.

    Attributes:
        model: the :class:`bgcrane.Model`.
        n: number of coordinates (the joints).
        nu: number of motors.
        coordinate_names: joint names, length n.
        actuator_joints: index of the joint each motor drives, length nu.
        damping_n_m_s: d, viscous damping of each joint [N m s/rad], shape (n,).
    """

    def __init__(
        self,
        model,
        *,
        damping_n_m_s: Sequence[float] | None = None,
        actuated_joints: Sequence[str] = (),
        dynamics: str = "closed_form",
    ):
        self.model = model
        self.n = model.dof
        self.coordinate_names = tuple(model.joint_names)
        d = np.zeros(self.n) if damping_n_m_s is None else np.asarray(damping_n_m_s, float)
        if d.shape != (self.n,) or np.any(d < 0) or not np.all(np.isfinite(d)):
            raise InputError("damping_n_m_s", f"{self.n} non-negative numbers", damping_n_m_s)
        self.damping_n_m_s = d
        idx = []
        for name in actuated_joints:
            if name not in self.coordinate_names:
                raise InputError("actuated_joints", f"joints of {model.name}", name)
            idx.append(self.coordinate_names.index(name))
        self.actuator_joints = tuple(idx)
        self.nu = len(idx)
        self._b = np.zeros((self.n, self.nu))
        self._b[idx, np.arange(self.nu)] = 1.0
        self._terms = make_terms(model, dynamics)

    def generalized_force(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """B u [N m], shape (n,)."""
        return self._b @ u

    def acceleration(self, q, v, u, *, implicit_dt: float = 0.0) -> np.ndarray:
        """q̈ = (M + h D)⁻¹ (B u − C v − g − D v), h = ``implicit_dt`` (0: explicit), (n,)."""
        if isinstance(self._terms, ClosedFormTerms) and self.n <= 3:
            # In Python floats: numpy's per-call cost on 1-3-vectors was most of the time.
            vl = np.asarray(v, float).tolist()
            m, h_term, _ = self._terms.floats(np.asarray(q, float).tolist(), vl)
            d = self.damping_n_m_s.tolist()
            bu = [0.0] * self.n  # B u
            for k, uk in enumerate(np.asarray(u, float).tolist()):
                bu[self.actuator_joints[k]] += uk
            f = [b - hi - di * vi for b, hi, di, vi in zip(bu, h_term, d, vl, strict=True)]
            if implicit_dt:
                for i in range(self.n):
                    m[i][i] += implicit_dt * d[i]
            return np.array(_solve_floats(m, f))
        m, h_term, _ = self._terms.terms(q, v)
        f = self._b @ u - h_term - self.damping_n_m_s * v
        if implicit_dt:
            m = m + implicit_dt * np.diag(self.damping_n_m_s)
        return solve_small(m, f)

    def force_parts(self, q, v, u) -> dict[str, np.ndarray]:
        """The generalized forces by origin at one state, each shape (n,) [N m]: so that
        M q̈ = actuators + wire + damping + constraints − gravity − bias.

        ``actuators`` B u, ``wire`` zero, ``damping`` −D v, ``constraints`` zero, ``gravity``
        g(q) and ``bias`` C(q, v) v (the sides' split of MuJoCo's ``qfrc_bias``), for the
        harness's diagnosis of a trajectory that departs from an engine's.
        """
        q, v = np.asarray(q, float), np.asarray(v, float)
        _, h_term, _ = self._terms.terms(q, v)
        _, g_term, _ = self._terms.terms(q, np.zeros_like(v))
        zero = np.zeros(self.n)
        return {
            "actuators": self._b @ np.asarray(u, float) if self.nu else zero,
            "wire": zero,
            "damping": -self.damping_n_m_s * v,
            "constraints": zero,
            "gravity": np.asarray(g_term, float),
            "bias": np.asarray(h_term, float) - np.asarray(g_term, float),
        }

    def energies(self, q, v) -> dict[str, float]:
        """Kinetic ½ vᵀ M v and gravity V (Pinocchio's zero) energies [J], and their total."""
        m, _, pot = self._terms.terms(q, v)
        kin = 0.5 * float(v @ m @ v)
        return {"kinetic": kin, "gravity": pot, "wire": 0.0, "total": kin + pot}

    def batch_energies(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`energies` at a batch of states, q and v of shape (b, n); arrays (b,)."""
        m, pot = self._terms.batch_energy_terms(q, v)
        kin = 0.5 * np.einsum("bi,bij,bj->b", v, m, v)
        return {"kinetic": kin, "gravity": pot, "wire": np.zeros(len(q)), "total": kin + pot}

    def dissipation_power(self, q, v) -> float | np.ndarray:
        """Power lost in the joint dampers, Σ dᵢ q̇ᵢ² [W]; v of shape (n,) or (b, n)."""
        return np.sum(self.damping_n_m_s * np.asarray(v) ** 2, axis=-1)

    def actuator_lengths(self, q) -> np.ndarray:
        """Motor 'lengths' (the driven joint angles) [rad], shape (nu,) or (b, nu): the work
        of a held torque u over a step is u · Δ(length)."""
        return np.asarray(q, float)[..., list(self.actuator_joints)]
