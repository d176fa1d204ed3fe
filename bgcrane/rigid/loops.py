"""Closed kinematic loops: a tree with loop-closure constraints, its rigid constrained dynamics.

A mechanism with loops (a four-bar, a slider-crank, a crane whose cylinders are bodies pinned
at both ends) is described as a spanning tree of 1-DOF joints (:class:`bgcrane.rigid.model.Model`,
Pinocchio's conventions) plus closures Φ(q) = 0 (:class:`bgcrane.io.mjcf.Closure`: two anchors
that coincide, as points or as frames). The constrained Lagrange equations (index 1)::

    M(q) q̈ + h(q, q̇) = τ + Gᵀ λ,        G q̈ = γ(q, q̇),

with G = ∂Φ/∂q (rows: the anchors' relative linear, then angular, velocity in world axes) and
γ = −Ġ q̇ computed exactly from the bodies' bias accelerations (classical accelerations of the
anchors at q̈ = 0), so that a consistent state has Φ̈ = 0 to round-off. They are solved through
the Cholesky factor of M and a singular value decomposition of G M^{-1/2}: λ is the minimum-norm
multiplier when the closures are redundant (the z-rows of a planar loop, Bricard's mechanism),
and the rank is reported. λ of a point closure is the force on body2 at its anchor [N], world
axes (−λ on body1); of a frame closure also the moment [N m]; Gᵀλ [N m or N] is the same
whatever the frames and however redundant the equations are, and is what engines compare.

Integration (:meth:`LoopModel.simulate`): RK4 at a fixed step on (q, q̇), with the drift of
Φ and G q̇ recorded at every step and one of three stabilisations, named in every result:
``none`` (the raw index-1 equations: Φ drifts, at the integrator's error), ``baumgarte``
(γ − 2α Φ̇ − β² Φ) and ``projection`` (after each step q ← q − G⁺Φ by Newton and q̇ ← q̇ −
G⁺ G q̇: Φ and G q̇ at round-off; the projection is Euclidean, not mass-weighted, so it removes
a little energy: recorded as well).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from bgcrane.errors import InputError, NumericalError
from bgcrane.io.mjcf import Closure, MjcfModel, Spring, load_mjcf
from bgcrane.numerics.integrators import rk4_stages, step_count
from bgcrane.rigid.loop_kernels import (
    LoopKernels,
    LoopStructure,
    reference_dynamics,
    reference_terms,
)
from bgcrane.rigid.model import Model

__all__ = ["STABILISATIONS", "LoopDynamics", "LoopModel", "LoopTrajectory"]

#: The stabilisations of :meth:`LoopModel.simulate`.
STABILISATIONS = ("none", "baumgarte", "projection")
#: Singular values of G M^{-1/2} below this fraction of the largest are a redundancy (the rank
#: drops). A planar loop's out-of-plane rows give ~1e-17 of the largest; a four-bar within
#: 1e-4 rad of its singular (aligned) position gives ~1e-4: 1e-9 separates them by five
#: orders either side.
RANK_RTOL = 1e-9
#: Smallest reciprocal condition number (LAPACK's estimate) of K = G M⁻¹ Gᵀ (or G Gᵀ) solved
#: by Cholesky; below it the SVD with :data:`RANK_RTOL` decides the rank. A numerically
#: singular K (Bricard's redundant rows) estimates at ~1e-16, its round-off, never below:
#: 1e-12 sits four orders above that (singular values 1e-6 apart), so a redundant set always
#: reaches the SVD, and a four-bar 1e-4 rad from its singular position (1e-8) does not.
KKT_RCOND_MIN = 1e-12
#: Newton's assembly stops when max |Φ| is below this [m or rad] (or after ASSEMBLY_ITERATIONS).
ASSEMBLY_TOL = 1e-13
ASSEMBLY_ITERATIONS = 60


@dataclass(frozen=True)
class LoopDynamics:
    """The constrained dynamics at one state.

    Attributes:
        qdd: joint accelerations q̈ [rad/s² or m/s²], shape (n,).
        lam: the closures' multipliers λ (min-norm) [N, N m], shape (m,).
        generalized_force: Gᵀλ, the closures' joint efforts [N m or N], shape (n,).
        rank: rank of G at this state (m minus the redundant equations).
        residual: Φ(q) [m, rad], shape (m,).
        velocity_residual: G q̇ [m/s, rad/s], shape (m,).
    """

    qdd: np.ndarray
    lam: np.ndarray
    generalized_force: np.ndarray
    rank: int
    residual: np.ndarray
    velocity_residual: np.ndarray


@dataclass(frozen=True)
class LoopTrajectory:
    """A rollout of :meth:`LoopModel.simulate`.

    Attributes:
        t_s: times [s], shape (k,).
        q, v: joint positions and velocities, shape (k, n).
        residual_m: max |Φ| at each time [m or rad], shape (k,).
        velocity_residual: max |G q̇| at each time [m/s or rad/s], shape (k,).
        energy_j: kinetic + gravity + spring energy [J], shape (k,).
        work_j: work done by the motors and the efforts τ since t = 0 [J], shape (k,)
            (trapezoidal), so that energy − work is constant for a conservative model.
        stabilisation: ``'none'``, ``'baumgarte'`` or ``'projection'``.
        dt_s: the step [s].
    """

    t_s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    residual_m: np.ndarray
    velocity_residual: np.ndarray
    energy_j: np.ndarray
    work_j: np.ndarray
    stabilisation: str
    dt_s: float


class LoopModel:
    """A kinematic tree with loop closures (rigid), springs and motors, read from an MJCF.

    Args:
        mjcf: the description (:func:`bgcrane.io.mjcf.load_mjcf`).

    Attributes:
        model: the spanning tree's dynamics (:class:`bgcrane.rigid.model.Model`, with the file's
            gravity).
        closures, springs, motors: as in the file.
        n: tree degrees of freedom. m: closure equations (3 per point, 6 per frame).
    """

    def __init__(self, mjcf: MjcfModel):
        self.description = mjcf
        self.model = Model(mjcf.chain)
        self.model.gravity_m_s2 = np.array(mjcf.gravity_m_s2, dtype=float)
        self.closures: tuple[Closure, ...] = mjcf.closures
        self.springs: tuple[Spring, ...] = mjcf.springs
        self.motors = mjcf.motors
        self.n = mjcf.chain.dof
        self.m = mjcf.constraint_rows
        # The terms' one source (bgcrane.rigid.loop_kernels), compiled on first use when a C
        # compiler works (self._kern: the LoopKernels, False without a compiler).
        self._structure = LoopStructure.of(mjcf)
        self._nframes = self._structure.frames
        self._kern = None
        self._gears = np.zeros((self.n, len(self.motors)))
        for k, mot in enumerate(self.motors):
            self._gears[mot.joint, k] = mot.gear
        starts = np.cumsum([0] + [c.rows for c in self.closures])
        self._frame_rows = [
            int(starts[k]) for k, c in enumerate(self.closures) if c.kind == "frame"
        ]
        self._k_spring = np.array([s.stiffness_n_m for s in self.springs])
        self._l0_spring = np.array([s.rest_length_m for s in self.springs])

    @classmethod
    def from_mjcf(cls, path: str | os.PathLike) -> LoopModel:
        """Read the file and build the model."""
        return cls(load_mjcf(path))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in the file's depth-first order (MuJoCo's qpos order)."""
        return self.model.joint_names

    # ------------------------------------------------------------------ kinematics
    def _vec(self, name: str, x, size: int) -> np.ndarray:
        arr = np.asarray(x, dtype=float)
        if arr.shape != (size,) or not np.all(np.isfinite(arr)):
            raise InputError(name, f"{size} finite numbers, shape ({size},)", arr.shape)
        return arr

    def _kernels(self):
        """The compiled terms (:class:`bgcrane.rigid.loop_kernels.LoopKernels`), or None without a
        C compiler (then the same source runs on Python floats)."""
        if self._kern is None:
            self._kern = LoopKernels.build(self._structure) or False
        return self._kern or None

    def _phi(self, point: np.ndarray, r1: np.ndarray, rel: np.ndarray) -> np.ndarray:
        """Φ (m,) from the anchors' offsets (3 per closure) and, per frame closure, R1 and
        R1ᵀ R2 (9 each): the rotation rows R1 log(R1ᵀ R2)."""
        if not self._nframes:
            return point
        rows, k = [], 0
        for c, closure in enumerate(self.closures):
            rows.append(point[3 * c : 3 * c + 3])
            if closure.kind == "frame":
                rot1 = r1[9 * k : 9 * k + 9].reshape(3, 3)
                rows.append(rot1 @ _log3(rel[9 * k : 9 * k + 9].reshape(3, 3)))
                k += 1
        return np.concatenate(rows)

    def _closure_terms(self, q, v=None, *, need_jacobian: bool = True):
        """(Φ (m,), G (m, n), γ (m,) or empty without v, spring lengths, spring efforts (n,)
        or None without v), from :func:`bgcrane.rigid.loop_kernels.kinematics` (compiled: ~4 µs
        a call for a 7-joint model, against 0.2-0.4 ms for the vectorised numpy it
        replaced)."""
        q = self._vec("q", q, self.n)
        n, m = self.n, self.m
        kern = self._kernels()
        if v is not None:
            v = self._vec("v", v, self.n)
        if kern is None:
            try:
                t = reference_terms(self._structure, q, v)
            except ZeroDivisionError:
                self._coincident(None)
            arr = {key: np.array(val, dtype=float) for key, val in t.items()}
        elif v is None:
            out = kern.run("position", q)
            arr = {key: out[a:b] for key, (a, b) in kern.layouts["position"].items()}
        else:
            x = np.zeros(3 * n + 2 + 3 * self._nframes)  # q, v, efforts (0), a2, b2, Φ_rot
            x[:n], x[n : 2 * n] = q, v
            out = kern.run("dynamics", x)
            arr = {key: out[a:b] for key, (a, b) in kern.layouts["dynamics"].items()}
        phi = self._phi(arr["point"], arr["frame_r1"], arr["frame_rel"])
        g = arr["g"].reshape(m, n)
        gamma = arr["gamma"] if v is not None else np.zeros(0)
        if self.springs and not np.all(arr["length"] > 0):
            self._coincident(arr["length"])
        spring = arr.get("spring") if v is not None else None
        return phi, g, gamma, arr["length"], spring

    def _coincident(self, length):
        k = 0 if length is None else int(np.argmin(length))
        name = self.springs[k].name if length is not None else "?"
        raise NumericalError(f"spring {name!r}: its two points coincide (no direction)")

    def residual(self, q) -> np.ndarray:
        """Φ(q): per closure the anchors' world offset x2 − x1 [m] (and, for a frame, the
        rotation vector of body2's anchor frame relative to body1's, world axes [rad]),
        shape (m,)."""
        return self._closure_terms(q, need_jacobian=False)[0]

    def jacobian(self, q) -> np.ndarray:
        """G(q), shape (m, n): G q̇ is the anchors' relative velocity (linear; angular), world
        axes; the exact ∂Φ/∂q where Φ = 0 (the rotation rows differ from ∂Φ/∂q by O(|Φ|))."""
        return self._closure_terms(q)[1]

    def gamma(self, q, v) -> np.ndarray:
        """γ = −Ġ q̇ [m/s², rad/s²], shape (m,): G q̈ = γ keeps the closures' accelerations zero."""
        return self._closure_terms(q, v)[2]

    def spring_force(self, q, v) -> np.ndarray:
        """The springs' joint efforts [N m or N], shape (n,): tension T = k (l − l0) + c l̇
        pulls the two points together."""
        v = self._vec("v", v, self.n)
        if not self.springs:
            return np.zeros(self.n)
        return self._closure_terms(q, v)[4].copy()

    def spring_energy(self, q) -> float:
        """½ k (l − l0)² summed over the springs [J]."""
        if not self.springs:
            return 0.0
        length = self._closure_terms(q)[3]
        return float(np.sum(0.5 * self._k_spring * (length - self._l0_spring) ** 2))

    def motor_force(self, ctrl) -> np.ndarray:
        """The motors' joint efforts gear · ctrl [N m or N], shape (n,), from ctrl (motors,)."""
        ctrl = self._vec("ctrl", ctrl, len(self.motors))
        return self._gears @ ctrl

    def energy(self, q, v) -> float:
        """Kinetic + gravity (Pinocchio's zero) + spring energy [J]."""
        v = self._vec("v", v, self.n)
        terms = self._dynamics_terms(q, v, np.zeros(self.n), 0.0, 0.0, None)[0]
        m = terms["m"].reshape(self.n, self.n)
        spring = 0.0
        if self.springs:
            spring = float(np.sum(0.5 * self._k_spring * (terms["length"] - self._l0_spring) ** 2))
        return float(0.5 * v @ m @ v + terms["potential"][0] + spring)

    # ------------------------------------------------------------------ dynamics
    def dynamics(
        self, q, v, tau=None, *, ctrl=None, baumgarte: tuple[float, float] | None = None
    ) -> LoopDynamics:
        """Accelerations and closure forces: M q̈ + h = τ + springs + motors + Gᵀλ, G q̈ = γ.

        Args:
            q, v: the state, shape (n,) each.
            tau: joint efforts [N m or N], shape (n,) (default 0).
            ctrl: motor controls, shape (motors,) (default 0).
            baumgarte: (α [1/s], β [1/s]): G q̈ = γ − 2α G q̇ − β² Φ (default: none).

        Returns:
            :class:`LoopDynamics`.
        """
        q = self._vec("q", q, self.n)
        v = self._vec("v", v, self.n)
        n, st = self.n, self._structure
        x = np.zeros(n)
        if tau is not None:
            x = x + self._vec("tau", tau, self.n)
        if ctrl is not None:
            x = x + self.motor_force(ctrl)
        a2, b2 = (0.0, 0.0) if baumgarte is None else (2.0 * baumgarte[0], baumgarte[1] ** 2)
        phi_rot = np.zeros(3 * self._nframes)
        if self._nframes and baumgarte is not None:  # the rotation rows of Φ, from R1ᵀ R2
            phi = self.residual(q)
            phi_rot = np.concatenate([phi[r + 3 : r + 6] for r in self._frame_rows])
        terms, solved = self._dynamics_terms(q, v, x, a2, b2, phi_rot)
        phi = self._phi(terms["point"], terms["frame_r1"], terms["frame_rel"])
        g = terms["g"].reshape(self.m, n)
        qdd, lam, rank = _solve_kkt(st, terms, g, solved)
        return LoopDynamics(qdd, lam, g.T @ lam, rank, phi, terms["gv"].copy())

    def _dynamics_terms(self, q, v, x, a2: float, b2: float, phi_rot):
        """:func:`bgcrane.rigid.loop_kernels.dynamics_terms` (compiled, with the Cholesky solve on
        the kernel's rows, ``solved``; else on Python floats, ``solved`` None), as arrays."""
        q = self._vec("q", q, self.n)
        if phi_rot is None:
            phi_rot = np.zeros(3 * self._nframes)
        kern = self._kernels()
        if kern is None:
            try:
                t = reference_dynamics(self._structure, q, v, x, a2, b2, phi_rot)
            except ZeroDivisionError:
                self._coincident(None)
            terms = {key: np.array(val, dtype=float) for key, val in t.items()}
            solved = None
        else:
            out = kern.run("dynamics", np.concatenate([q, v, x, (a2, b2), phi_rot]))
            terms = {key: out[i:j] for key, (i, j) in kern.layouts["dynamics"].items()}
            solved = kern.live
        if self.springs and not np.all(terms["length"] > 0):
            self._coincident(terms["length"])
        return terms, solved

    def tree_terms(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """The spanning tree's M(q) [kg m², kg m, kg] and h(q, v) = C v + g [N m or N] (no
        springs, no closures), from the loop kernel (compiled when a C compiler works): the
        same quantities as ``self.model.mass_matrix`` and ``nonlinear_effects``, ~20× faster
        on single states; shapes (n, n), (n,)."""
        v = self._vec("v", v, self.n)
        terms, _ = self._dynamics_terms(q, v, np.zeros(self.n), 0.0, 0.0, None)
        m = np.asarray(terms["m"], dtype=float).reshape(self.n, self.n)
        # f = x − h + springs with x = 0
        h = np.asarray(terms["spring"], dtype=float) - np.asarray(terms["f"], dtype=float)
        return m, h

    def rank(self, q) -> int:
        """Rank of G M^{-1/2} (of G) at q (:data:`RANK_RTOL`)."""
        g = self.jacobian(q)
        if g.size == 0:
            return 0
        s = np.linalg.svd(g, compute_uv=False)
        return int(np.sum(s > RANK_RTOL * s[0])) if s[0] > 0 else 0

    # ------------------------------------------------------------------ states
    def assemble(self, q_guess, *, tol: float = ASSEMBLY_TOL) -> np.ndarray:
        """Close the loops from a guess: Newton's q ← q − G⁺ Φ (minimum-norm steps).

        Raises:
            NumericalError: Φ does not fall below ``tol`` (the guess is too far from any
                assembly, or the loops cannot close).
        """
        q = self._vec("q", q_guess, self.n).copy()
        for _ in range(ASSEMBLY_ITERATIONS):
            phi, g = self._closure_terms(q)[:2]
            if phi.size == 0 or np.max(np.abs(phi)) < tol:
                return q
            q = q - _min_norm(g, phi)
        raise NumericalError(
            f"{self.model.name}: the loops do not close from this guess "
            f"(max |Φ| = {np.max(np.abs(phi)):.3g} after {ASSEMBLY_ITERATIONS} Newton steps)"
        )

    def project_velocity(self, q, v) -> np.ndarray:
        """v − G⁺ G v: the nearest velocity (Euclidean) that keeps the loops closed."""
        g = self.jacobian(q)
        v = self._vec("v", v, self.n)
        if g.size == 0:
            return v.copy()
        return v - _min_norm(g, g @ v)

    def random_consistent_states(
        self, rng: np.random.Generator, count: int, *, spread_rad: float = 0.3,
        speed_rad_s: float = 1.0, around=None,
    ):  # fmt: skip
        """Random (q, v) on the constraint manifold: guesses around ``around`` (default q = 0,
        the file's assembly) spread by ``spread_rad``, closed by :meth:`assemble`, velocities
        uniform in ±``speed_rad_s`` projected by :meth:`project_velocity`; guesses that do not
        close, or close at another rank than at ``around`` (a singular position), are drawn
        again.

        Returns:
            (q, v), each shape (count, n).
        """
        centre = np.zeros(self.n) if around is None else self._vec("around", around, self.n)
        want = self.rank(centre)
        qs, vs = [], []
        for _ in range(50 * count):
            if len(qs) == count:
                break
            guess = centre + rng.uniform(-spread_rad, spread_rad, self.n)
            try:
                q = self.assemble(guess)
            except NumericalError:
                continue
            if self.rank(q) != want:
                continue
            qs.append(q)
            vs.append(self.project_velocity(q, rng.uniform(-speed_rad_s, speed_rad_s, self.n)))
        if len(qs) < count:
            raise NumericalError(f"{self.model.name}: found only {len(qs)} consistent states")
        return np.array(qs), np.array(vs)

    # ------------------------------------------------------------------ rollouts
    def simulate(
        self,
        q0,
        v0,
        *,
        dt_s: float,
        duration_s: float,
        u=None,
        ctrl=None,
        stabilisation: str = "projection",
        baumgarte: tuple[float, float] = (10.0, 10.0),
        record_every: int = 1,
    ) -> LoopTrajectory:
        """RK4 at the fixed step ``dt_s`` for ``duration_s``, from (q0, v0).

        Args:
            q0, v0: initial state, shape (n,) each (should be consistent: see
                :meth:`assemble`, :meth:`project_velocity`).
            dt_s: the step [s]. duration_s: simulated time [s], a whole number of steps
                (:func:`bgcrane.numerics.integrators.step_count`).
            u: constant generalized efforts τ on the tree's joints, shape (n,) [N·m or N].
            ctrl: constant motor controls.
            stabilisation: ``'none'``, ``'baumgarte'`` (with ``baumgarte`` (α, β) [1/s]) or
                ``'projection'``.
            record_every: keep every k-th step (and the last).

        Returns:
            :class:`LoopTrajectory`.
        """
        if stabilisation not in STABILISATIONS:
            raise InputError("stabilisation", f"one of {STABILISATIONS}", stabilisation)
        steps = step_count(duration_s, dt_s)
        q = self._vec("q0", q0, self.n).copy()
        v = self._vec("v0", v0, self.n).copy()
        effort = np.zeros(self.n)
        if u is not None:
            effort = effort + self._vec("u", u, self.n)
        if ctrl is not None:
            effort = effort + self.motor_force(ctrl)
        stab = baumgarte if stabilisation == "baumgarte" else None

        t_now = [0.0]

        def acc(qs, vs, _t_s):
            if not (np.all(np.isfinite(qs)) and np.all(np.isfinite(vs))):
                raise NumericalError(
                    f"{self.model.name}: the rollout ({stabilisation}) diverged at "
                    f"t = {t_now[0]:g} s"
                )
            return self.dynamics(qs, vs, effort, baumgarte=stab).qdd

        rec_t, rec_q, rec_v, rec_r, rec_rv, rec_e, rec_w = [], [], [], [], [], [], []
        work = 0.0

        def record(k):
            phi, g = self._closure_terms(q)[:2]
            rec_t.append(k * dt_s)
            rec_q.append(q.copy())
            rec_v.append(v.copy())
            rec_r.append(float(np.max(np.abs(phi))) if phi.size else 0.0)
            rec_rv.append(float(np.max(np.abs(g @ v))) if phi.size else 0.0)
            rec_e.append(self.energy(q, v))
            rec_w.append(work)

        record(0)
        for k in range(1, steps + 1):
            t_now[0] = (k - 1) * dt_s
            p0 = float(effort @ v)
            q, v = rk4_stages(acc, q, v, dt_s)
            if stabilisation == "projection":
                q = self.assemble(q, tol=ASSEMBLY_TOL)
                v = self.project_velocity(q, v)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                raise NumericalError(
                    f"{self.model.name}: the rollout ({stabilisation}) diverged at "
                    f"t = {k * dt_s:g} s"
                )
            work += 0.5 * dt_s * (p0 + float(effort @ v))
            if k % record_every == 0 or k == steps:
                record(k)
        return LoopTrajectory(
            t_s=np.array(rec_t),
            q=np.array(rec_q),
            v=np.array(rec_v),
            residual_m=np.array(rec_r),
            velocity_residual=np.array(rec_rv),
            energy_j=np.array(rec_e),
            work_j=np.array(rec_w),
            stabilisation=stabilisation,
            dt_s=float(dt_s),
        )


def _log3(r: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix [rad], shape (3,) (accurate near 0 and π)."""
    cos = min(1.0, max(-1.0, 0.5 * (np.trace(r) - 1.0)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    angle = math.acos(cos)
    if angle < 1e-6:
        return 0.5 * axis * (1.0 + angle**2 / 6.0)
    if math.pi - angle < 1e-6:
        _, vecs = np.linalg.eigh(0.5 * (r + r.T))
        return vecs[:, -1] * angle
    return axis * (angle / (2.0 * math.sin(angle)))


def _min_norm(g: np.ndarray, r: np.ndarray) -> np.ndarray:
    """G⁺ r, the minimum-norm x with G x = r (least squares where r is not in G's range):
    Gₗᵀ (Gₗ Gₗᵀ)⁻¹ rₗ on the rows that do not vanish when Gₗ Gₗᵀ is well conditioned (the
    common case: 0.2 ms on the N-four-bar's 80 rows), else LAPACK's SVD least squares (a
    redundant set or a singular position: ~3 ms there)."""
    norms = np.max(np.abs(g), axis=1)
    live = norms > RANK_RTOL * max(float(norms.max()), 1e-300)
    gl = g[live]
    a = gl @ gl.T
    try:
        low = np.linalg.cholesky(a)
        if _rcond(low, a) > KKT_RCOND_MIN:
            return gl.T @ np.linalg.solve(low.T, np.linalg.solve(low, r[live]))
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(g, r, rcond=None)[0]


def _rcond(low: np.ndarray, k: np.ndarray) -> float:
    """LAPACK's estimate of K's reciprocal condition number from its Cholesky factor."""
    return float(linalg.lapack.dpocon(low, float(np.abs(k).sum(axis=0).max()), uplo="L")[0])


def _solve_kkt(st: LoopStructure, terms: dict, g: np.ndarray, solved: tuple | None):
    """q̈, min-norm λ and the rank of M q̈ − Gᵀλ = f, G q̈ = γ (M symmetric positive definite).

    ``terms`` holds M (``m``), f, γ (:func:`bgcrane.rigid.loop_kernels.dynamics_terms`) and, when
    the compiled kernel solved on the rows ``solved``, its ``qdd``, ``lam``, ``chol``, ``k``.
    Rows of G that vanish (a planar loop's out-of-plane equations) get λ = 0, as the
    minimum-norm solution gives them; the rest are solved by the Cholesky factor of
    K = G M⁻¹ Gᵀ (:func:`bgcrane.rigid.loop_kernels.kkt_cholesky` compiled, on the rows that are
    not structurally zero; LAPACK's when this state's live rows differ, or without a C
    compiler) when its reciprocal condition number (LAPACK's estimate) is above
    :data:`KKT_RCOND_MIN`, else (a redundant set, a singular position) by the singular values of
    B = G L⁻ᵀ (M = L Lᵀ) above :data:`RANK_RTOL` of the largest. Both give the same λ where
    both apply.
    """
    n = g.shape[1]
    lam = np.zeros(g.shape[0])
    norms = np.max(np.abs(g), axis=1) if g.size else np.zeros(0)
    live = norms > RANK_RTOL * max(float(norms.max()), 1e-300) if g.size else norms > 0
    rows = tuple(int(r) for r in np.flatnonzero(live))
    if solved is not None and rows == tuple(solved):  # the compiled solve on exactly these
        k = len(rows)
        if k == 0:
            return np.array(terms["qdd"], dtype=float), lam, 0
        low = np.asarray(terms["chol"], dtype=float).reshape(k, k)
        kk = np.asarray(terms["k"], dtype=float).reshape(k, k)
        if math.isfinite(float(low.sum())) and _rcond(low, kk) > KKT_RCOND_MIN:
            lam[list(rows)] = terms["lam"]
            return np.array(terms["qdd"], dtype=float), lam, k
    # Another row set (a structurally live row that vanishes here), or a redundant or singular
    # one: LAPACK on M, f, γ from the kernel (numpy's calls: scipy's solve_triangular costs
    # ~4 ms a call on these 7 x 7 systems under load, against ~10 µs).
    m = terms["m"].reshape(n, n)
    f, gamma = np.asarray(terms["f"], dtype=float), np.asarray(terms["gamma"], dtype=float)
    try:
        chol = np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        raise NumericalError("the mass matrix is not positive definite at this state") from None

    def m_solve(x):
        return np.linalg.solve(chol.T, np.linalg.solve(chol, x))

    a_free = m_solve(f)
    if not rows:
        return a_free, lam, 0
    gl = g[list(rows)]
    b = np.linalg.solve(chol, gl.T).T  # G L⁻ᵀ
    rhs = gamma[list(rows)] - gl @ a_free
    kk = b @ b.T
    try:
        ck = np.linalg.cholesky(kk)
        ok = _rcond(ck, kk) > KKT_RCOND_MIN
    except np.linalg.LinAlgError:
        ok = False
    if ok:
        lam[list(rows)] = np.linalg.solve(ck.T, np.linalg.solve(ck, rhs))
        return a_free + m_solve(g.T @ lam), lam, len(rows)
    u, sv, _ = np.linalg.svd(b, full_matrices=False)
    keep = sv > RANK_RTOL * sv[0] if sv[0] > 0 else np.zeros(sv.shape, dtype=bool)
    lam[list(rows)] = u[:, keep] @ ((u[:, keep].T @ rhs) / sv[keep] ** 2)
    qdd = a_free + m_solve(g.T @ lam)
    return qdd, lam, int(keep.sum())
