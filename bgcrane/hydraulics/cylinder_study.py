"""The cylinder-mass study (issue 39): the crane with its cylinders as bodies against the
massless modulated transformer of seed section 6, as the cylinders' mass goes to zero.

Two models of the same crane, driven by the same efforts u = (slew torque [N m], cylinder
forces [N] in the equipment's order):

* **loop**: ``models/mjcf/crane_cylinders.xml`` read by :class:`bgcrane.rigid.loops.LoopModel` (the
  tree x of crane and cylinder joints, the connects Φ(x) = 0 with G = ∂Φ/∂x and γ = −Ġẋ),
  the barrels' and rods' masses and inertias × s. Reduced to the crane's coordinates q by the
  null space of G: ẋ = T q̇ with T = [I; −G_y⁺ G_q] (y the cylinder joints), ẍ = T q̈ + b with
  b = [0; G_y⁺ γ], so that Tᵀ M T q̈ + Tᵀ (M b + h) = Tᵀ S u (S puts u on the slew and the
  slides). The tree's M and h are linear in the cylinder masses and the crane's bodies move
  with the crane's joints only, so M(s) = M₀ + s (M₁ − M₀) with M₀ the crane's M embedded in
  the tree (its cylinder rows zero) and M₁ the loop model's at s = 1; likewise h. That is what
  makes s = 0 computable (the tree's M is singular there, and MuJoCo refuses the file).
* **mtf**: :class:`bgcrane.Model` of ``crane.urdf`` with τ = T(θ) u,
  :func:`bgcrane.crane.cylinders.transformer_matrix` (the cylinder moment arms dL/dθ).

At s = 0 the loop model is the MTF exactly when Tᵀ S = T(θ) (the same mechanism); the
difference is then linear in s for the efforts and first order in s for the frequencies and
the trajectories, which is what :func:`cylinder_mass_study` measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bgcrane.crane.cylinder_bodies import CylinderTree, crane_cylinders_path
from bgcrane.crane.cylinders import cylinder_length, transformer_matrix
from bgcrane.errors import InputError
from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.parameters import Hydraulics
from bgcrane.io.equipment import Equipment, load_equipment
from bgcrane.numerics.integrators import rk4_stages, step_count
from bgcrane.paths import data_path
from bgcrane.rigid.loops import LoopModel
from bgcrane.rigid.model import Model, load_model

__all__ = [
    "DEFAULT_SCALES",
    "CylinderStudy",
    "LoopCrane",
    "MtfCrane",
    "StudyRow",
    "cylinder_mass_study",
    "forward_dynamics",
    "inverse_dynamics",
    "natural_frequencies_hz",
    "oil_stiffness_n_m",
    "rollout",
]

#: The cylinder mass factors s of the study (1: steel cylinders, 0: massless).
DEFAULT_SCALES = (1.0, 0.1, 0.01, 0.001, 0.0)
#: The moving state of the effort comparison, at home: joint rates [rad/s] within the URDF's
#: velocity limits (0.3, 0.2, 0.3) and accelerations [rad/s²] of a brisk start.
MOVING_RATE_RAD_S = (0.1, 0.1, -0.1)
MOVING_ACCEL_RAD_S2 = (0.2, 0.2, -0.2)


class MtfCrane:
    """The crane with massless cylinders: M(q) q̈ + h(q, q̇) = T(q) u.

    Args:
        crane: :class:`bgcrane.Model` of crane.urdf (None: read it).
        equipment: the equipment (None: read it).
    """

    def __init__(self, crane: Model | None = None, equipment: Equipment | None = None):
        self.crane = load_model(data_path("urdf", "crane.urdf")) if crane is None else crane
        self.equipment = load_equipment() if equipment is None else equipment

    def reduced(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M [kg m²], h [N m], B = T(q)) at (q [rad], q̇ [rad/s]): M q̈ + h = B u; shapes
        (n, n), (n,), (n, 1 + ncyl)."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        return (
            self.crane.mass_matrix(q),
            self.crane.nonlinear_effects(q, v),
            transformer_matrix(self.crane, self.equipment, q),
        )


class LoopCrane:
    """The crane with its cylinders as bodies (masses × s), reduced to the crane's joints.

    Args:
        mass_scale: s >= 0 on the barrels' and rods' masses and inertias.
        loop: the loop model of crane_cylinders.xml at s = 1 (None: read it).
        mtf: the crane without cylinders (its M₀, h₀; None: build it).
        tree: the file's joint map (None: build it).
    """

    def __init__(
        self,
        mass_scale: float,
        *,
        loop: LoopModel | None = None,
        mtf: MtfCrane | None = None,
        tree: CylinderTree | None = None,
    ):
        if not (math.isfinite(mass_scale) and mass_scale >= 0.0):
            raise InputError("mass_scale", "a finite number >= 0", mass_scale)
        self.s = float(mass_scale)
        self.loop = LoopModel.from_mjcf(crane_cylinders_path()) if loop is None else loop
        self.mtf = MtfCrane() if mtf is None else mtf
        self.tree = CylinderTree(equipment=self.mtf.equipment) if tree is None else tree
        if tuple(self.tree.names) != tuple(self.loop.joint_names):
            raise InputError("loop", f"the joints {self.tree.names}", self.loop.joint_names)
        n, nx = self.mtf.crane.dof, self.loop.n
        self._crane = self.tree.crane_index
        self._cyl = np.setdiff1d(np.arange(nx), self._crane)
        slew = self.mtf.crane.joint_names.index(self.mtf.equipment.slew_motor.joint)
        self.actuation = np.zeros((nx, 1 + len(self.tree.stroke_index)))
        self.actuation[self._crane[slew], 0] = 1.0
        self.actuation[self.tree.stroke_index, np.arange(1, 1 + len(self.tree.stroke_index))] = 1
        self._embed = np.zeros((nx, n))
        self._embed[self._crane, np.arange(n)] = 1.0

    def tree_state(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, T, b) at crane state (q [rad], q̇ [rad/s]): the closed tree's qpos, its rate
        T q̇, the null-space basis T of G (shape (nx, n)) and ẍ's bias b (shape (nx,))."""
        x = self.tree.qpos(q)
        g = self.loop.jacobian(x)
        gy, gq = g[:, self._cyl], g[:, self._crane]
        t = np.zeros((self.loop.n, len(self._crane)))
        t[self._crane] = np.eye(len(self._crane))
        t[self._cyl] = -np.linalg.lstsq(gy, gq, rcond=None)[0]
        xdot = t @ np.asarray(v, dtype=float)
        b = np.zeros(self.loop.n)
        b[self._cyl] = np.linalg.lstsq(gy, self.loop.gamma(x, xdot), rcond=None)[0]
        return x, xdot, t, b

    def tree_terms(self, x, xdot, q, v) -> tuple[np.ndarray, np.ndarray]:
        """The tree's M(x) [kg m², kg m, kg] and h(x, ẋ) at mass scale s, linear in s between
        the crane's own (s = 0) and the loop model's (s = 1); shapes (nx, nx), (nx,)."""
        e = self._embed
        m0, h0, _ = self.mtf.reduced(q, v)
        m1, h1 = self.loop.tree_terms(x, xdot)
        m0, h0 = e @ m0 @ e.T, e @ h0
        return m0 + self.s * (m1 - m0), h0 + self.s * (h1 - h0)

    def reduced(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Tᵀ M T, Tᵀ (M b + h), Tᵀ S) at (q [rad], q̇ [rad/s]): the loop model in the
        crane's coordinates, M_red q̈ + h_red = B u; shapes (n, n), (n,), (n, 1 + ncyl)."""
        x, xdot, t, b = self.tree_state(q, v)
        m, h = self.tree_terms(x, xdot, q, v)
        return t.T @ m @ t, t.T @ (m @ b + h), t.T @ self.actuation


def inverse_dynamics(model, q, v, a) -> np.ndarray:
    """The efforts u (slew [N m], cylinder forces [N]) that give q̈ = a at (q, q̇): B u = M a + h
    (B square: one actuator per joint), shape (1 + ncyl,)."""
    m, h, b = model.reduced(q, v)
    return np.linalg.solve(b, m @ np.asarray(a, dtype=float) + h)


def forward_dynamics(model, q, v, u) -> np.ndarray:
    """q̈ [rad/s²] at (q, q̇) under efforts u: M q̈ = B u − h, shape (n,)."""
    m, h, b = model.reduced(q, v)
    return np.linalg.solve(m, b @ np.asarray(u, dtype=float) - h)


def rollout(model, q0, v0, *, dt_s: float, duration_s: float, u) -> np.ndarray:
    """RK4 at the fixed step dt_s [s] for duration_s [s] (a whole number of steps,
    :func:`bgcrane.numerics.integrators.step_count`) under constant efforts u (slew [N m],
    cylinder forces [N]..., shape (nu,)) from (q0, q̇0): the positions [rad] at every step,
    shape (steps + 1, n)."""
    q, v = np.asarray(q0, dtype=float), np.asarray(v0, dtype=float)
    steps = step_count(duration_s, dt_s)
    out = [q.copy()]

    def acc(qs, vs, _t_s):
        return forward_dynamics(model, qs, vs, u)

    for _ in range(steps):
        q, v = rk4_stages(acc, q, v, dt_s)
        out.append(q.copy())
    return np.array(out)


def oil_stiffness_n_m(hydraulics: Hydraulics, crane: Model, equipment: Equipment, q) -> np.ndarray:
    """Each cylinder's oil-column stiffness with both chambers shut, β (A_A²/V_A + A_B²/V_B)
    [N/m] at crane configuration q [rad] (piston position L(q) − retracted length), shape
    (ncyl,) in the equipment's order."""
    beta = hydraulics.oil.bulk_modulus_pa
    out = []
    for cyl in equipment.cylinders.values():
        h = hydraulics.cylinders[cyl.name]
        v_a, v_b = h.volumes(float(cylinder_length(crane, cyl, q)) - h.retracted_length_m)
        out.append(beta * (h.area_a_m2**2 / v_a + h.area_b_m2**2 / v_b))
    return np.array(out)


def natural_frequencies_hz(mass: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """√(eig(M⁻¹ K)) / 2π [Hz], ascending, of symmetric M (positive definite) and K."""
    low = np.linalg.cholesky(mass)
    inv = np.linalg.inv(low)
    lam = np.linalg.eigvalsh(inv @ stiffness @ inv.T)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)


@dataclass(frozen=True)
class StudyRow:
    """One model's numbers (the MTF, or the loop model at one mass scale).

    Attributes:
        mass_scale: s (None: the MTF).
        holding_u: efforts holding the crane still at home, (slew [N m], forces [N]...),
            shape (1 + ncyl,).
        moving_u: efforts at home with q̇ = MOVING_RATE_RAD_S, q̈ = MOVING_ACCEL_RAD_S2.
        frequencies_hz: luff/knuckle natural frequencies about home on the shut oil columns
            [Hz], ascending, shape (2,).
        lift_q: the lift's positions [rad], shape (steps + 1, n).
        lift_tip_m: the jib tip's world position along the lift [m], shape (steps + 1, 3).
    """

    mass_scale: float | None
    holding_u: np.ndarray
    moving_u: np.ndarray
    frequencies_hz: np.ndarray
    lift_q: np.ndarray
    lift_tip_m: np.ndarray


@dataclass(frozen=True)
class CylinderStudy:
    """The loop model at each mass scale against the MTF.

    Attributes:
        mtf: the MTF's row. rows: the loop model's, one per scale.
        home_rad: the home configuration [rad]. lift_u: the lift's constant efforts.
        t_s: the lift's times [s].
    """

    mtf: StudyRow
    rows: tuple[StudyRow, ...]
    home_rad: np.ndarray
    lift_u: np.ndarray
    t_s: np.ndarray

    def errors(self) -> dict[str, np.ndarray]:
        """Per scale (``rows`` order): ``holding`` and ``moving`` (largest relative difference
        of a cylinder force), ``frequency`` (largest relative difference of a natural
        frequency), ``lift_rad`` (largest joint difference along the lift [rad]) and
        ``lift_tip_m`` (largest jib-tip distance [m]); each shape (rows,)."""
        m = self.mtf

        def rel(a, b):
            return np.max(np.abs(a - b) / np.abs(b))

        return {
            "holding": np.array([rel(r.holding_u[1:], m.holding_u[1:]) for r in self.rows]),
            "moving": np.array([rel(r.moving_u[1:], m.moving_u[1:]) for r in self.rows]),
            "frequency": np.array([rel(r.frequencies_hz, m.frequencies_hz) for r in self.rows]),
            "lift_rad": np.array([np.max(np.abs(r.lift_q - m.lift_q)) for r in self.rows]),
            "lift_tip_m": np.array(
                [np.max(np.linalg.norm(r.lift_tip_m - m.lift_tip_m, axis=1)) for r in self.rows]
            ),
        }

    def orders(self) -> dict[str, float]:
        """Observed order p of each error, error ∝ s^p, between the two smallest positive
        scales."""
        scales = np.array([r.mass_scale for r in self.rows])
        pos = np.flatnonzero(scales > 0)
        i, j = pos[np.argsort(scales[pos])[:2]]
        ratio = math.log(scales[j] / scales[i])
        return {k: float(math.log(e[j] / e[i]) / ratio) for k, e in self.errors().items()}


def cylinder_mass_study(
    scales=DEFAULT_SCALES,
    *,
    duration_s: float = 2.0,
    dt_s: float = 5e-3,
    overforce: float = 1.02,
) -> CylinderStudy:
    """The loop model with cylinder masses × s against the MTF, at the crane's home.

    (a) the efforts that hold the crane at home and that move it there (q̇, q̈ given); (b) the
    luff/knuckle natural frequencies about home with both oil columns shut (the same stiffness
    K = Tᵀ diag(k) T for both models, :func:`oil_stiffness_n_m`, so the difference is the
    reduced inertia Tᵀ M T against the crane's M); (c) a lift from rest at home under constant
    efforts: zero slew torque and ``overforce`` × the MTF's holding force in each cylinder,
    for ``duration_s`` by RK4 at ``dt_s``, the same in both models.

    Returns:
        :class:`CylinderStudy`.
    """
    mtf = MtfCrane()
    loop = LoopModel.from_mjcf(crane_cylinders_path())
    tree = CylinderTree(equipment=mtf.equipment)
    hyd = load_hydraulics(equipment=mtf.equipment)
    home = np.asarray(loop.description.keyframes["home"][0], dtype=float)[tree.crane_index]
    zero = np.zeros_like(home)
    rate, accel = np.array(MOVING_RATE_RAD_S), np.array(MOVING_ACCEL_RAD_S2)
    k_oil = oil_stiffness_n_m(hyd, mtf.crane, mtf.equipment, home)
    arms = transformer_matrix(mtf.crane, mtf.equipment, home)[:, 1:]
    stiffness = (arms * k_oil) @ arms.T
    planar = np.array([1, 2])  # luff, knuckle: the slew has no stiffness and decouples
    holding = inverse_dynamics(mtf, home, zero, zero)
    lift_u = np.r_[0.0, overforce * holding[1:]]
    tip = mtf.equipment.wire.link

    def row(model, s) -> StudyRow:
        m = model.reduced(home, zero)[0]
        q = rollout(model, home, zero, dt_s=dt_s, duration_s=duration_s, u=lift_u)
        return StudyRow(
            mass_scale=s,
            holding_u=inverse_dynamics(model, home, zero, zero),
            moving_u=inverse_dynamics(model, home, rate, accel),
            frequencies_hz=natural_frequencies_hz(
                m[np.ix_(planar, planar)], stiffness[np.ix_(planar, planar)]
            ),
            lift_q=q,
            lift_tip_m=mtf.crane.point_position(q, tip),
        )

    rows = tuple(row(LoopCrane(s, loop=loop, mtf=mtf, tree=tree), float(s)) for s in scales)
    steps = step_count(duration_s, dt_s)
    return CylinderStudy(
        mtf=row(mtf, None),
        rows=rows,
        home_rad=home,
        lift_u=lift_u,
        t_s=np.arange(steps + 1) * dt_s,
    )
