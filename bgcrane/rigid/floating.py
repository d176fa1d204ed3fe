"""A kinematic tree on a free-flying root (a legged robot, a humanoid, a vessel's payload):
M, Coriolis in Christoffel form, g, energies, dynamics and rollouts, in Pinocchio's conventions.

Coordinates (Pinocchio's ``JointModelFreeFlyer``; MuJoCo's free joint differs, see
``docs/engines.md``):

* ``q = (x, y, z, qx, qy, qz, qw, joints)``, nq = n + 7: the root link's origin in the world
  [m], its orientation as a unit quaternion in **(x, y, z, w)** order (MuJoCo: w first), then
  the URDF's joints as in :class:`bgcrane.Model`;
* ``v = (v, ω, joint rates)``, nv = n + 6: the velocity of the root origin and the angular
  velocity, both in the root's **local** axes (MuJoCo: the linear part in world axes), so
  ``ṗ = R v`` and ``Ṙ = R [ω]×``; nq ≠ nv, and a configuration moves by :meth:`integrate`,
  never by ``q + v dt``;
* generalized efforts have nv components, the first six a wrench on the root in its local
  axes (force; moment about the root origin); a free-floating robot has zero there.

The root link (with every link welded to it) is a body of its own; the joints' bodies follow.
Everything is computed in the root frame, where the joints' kinematics are those of the fixed
tree (:class:`bgcrane.rigid.kinematics.Kinematics`) and the root's six motion axes are constant.

The Coriolis matrix is the one of Echeandia and Wensing (2021, "Numerical methods to compute
the Coriolis matrix and Christoffel symbols for rigid-body systems", J. Comput. Nonlinear
Dyn.), for quasi-velocities: with Jᵢ body i's Jacobian (columns S_a of its ancestors' motion
axes), vᵢ = Jᵢ v, ``C = Σᵢ Jᵢᵀ (Iᵢ J̇ᵢ + B(Iᵢ, vᵢ) Jᵢ)``, J̇ᵢ's column a being ``v_a × S_a``
(v_a: the twist of the body axis a moves), ``B(I, v) = ½ ((v×*) I − I (v×) + (I v)×̄*)`` with
``(f ×̄*) v = v ×* f``. Then ``C v`` is the bias of Newton-Euler and ``Ṁ − 2C`` is skew,
although v is not the time derivative of q: the Christoffel symbols of ∂M/∂q (the fixed-base
:class:`bgcrane.Model`'s way) do not apply to the root's local twist.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.errors import InputError, ModelStructureError
from bgcrane.io.chain import Chain
from bgcrane.io.urdf import load_chain
from bgcrane.numerics.integrators import step_count
from bgcrane.numerics.spatial import (
    QUATERNION_TOLERANCE,
    check_root_quaternions,
    crf,
    crm,
    skew,
    spatial_inertia_world,
)
from bgcrane.rigid.kinematics import Kinematics, _mv, frame_of, subtree_sums
from bgcrane.rigid.model import (
    RobotDescription,
    _solve_spd,
    _sym_from_upper,
    batch_args,
    checked_batch,
    random_joints,
    regular_somewhere,
)
from bgcrane.rigid.newton_euler import configuration_rate, quaternion_rotation, unit_quaternion

__all__ = [
    "NQ_ROOT",
    "NV_ROOT",
    "QUATERNION_TOLERANCE",
    "ROOT_JOINT",
    "FloatingModel",
    "check_root_quaternions",
    "load_floating",
    "quaternion_to_rotation",
]

#: Configuration and velocity sizes of the free-flyer root.
NQ_ROOT, NV_ROOT = 7, 6
#: The name of the root joint (Pinocchio's, for its free flyer).
ROOT_JOINT = "root_joint"


def quaternion_to_rotation(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions in (x, y, z, w) order, shape (..., 4) → (..., 3, 3)."""
    x, y, z, w = np.moveaxis(np.asarray(quat_xyzw, dtype=float), -1, 0)
    out = np.empty((*x.shape, 3, 3))
    for i, row in enumerate(quaternion_rotation(x, y, z, w)):  # the kernels' formula
        for j, entry in enumerate(row):
            out[..., i, j] = entry
    return out


def _quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions in (x, y, z, w) order, shape (..., 4)."""
    av, aw = a[..., :3], a[..., 3:]
    bv, bw = b[..., :3], b[..., 3:]
    return np.concatenate(
        [aw * bv + bw * av + np.cross(av, bv), aw * bw - np.sum(av * bv, -1, keepdims=True)], -1
    )


def _exp_se3(v: np.ndarray, w: np.ndarray):
    """SE(3) exponential of body twists (v, ω) [m, rad], shape (..., 3) each: the quaternion
    (x, y, z, w) of exp([ω]×) and the translation V(ω) v, V = I + (1 − cos θ)/θ² [ω]× +
    (θ − sin θ)/θ³ [ω]×² (Taylor series below θ = 1e-4, as Pinocchio)."""
    theta = np.linalg.norm(w, axis=-1, keepdims=True)
    small = theta < 1e-4
    t = np.where(small, 1.0, theta)
    t2 = theta * theta
    half_sinc = np.where(small, 0.5 - t2 / 48.0, np.sin(t / 2) / t)
    quat = np.concatenate([half_sinc * w, np.cos(theta / 2)], -1)
    a = np.where(small, 0.5 - t2 / 24.0, (1 - np.cos(t)) / t**2)
    b = np.where(small, 1.0 / 6.0 - t2 / 120.0, (t - np.sin(t)) / t**3)
    wxv = np.cross(w, v)
    return quat, v + a * wxv + b * np.cross(w, wxv)


def _bar_force(f: np.ndarray) -> np.ndarray:
    """The matrix of ``v ↦ v ×* f`` for spatial forces f = (force; moment), shape (..., 6, 6)."""
    out = np.zeros((*f.shape[:-1], 6, 6))
    fx, mx = skew(f[..., :3]), skew(f[..., 3:])
    out[..., :3, 3:] = -fx
    out[..., 3:, :3] = -fx
    out[..., 3:, 3:] = -mx
    return out


class FloatingModel(RobotDescription):
    """A URDF tree on a free-flyer root, the seed's way (M = Σ Jᵢᵀ Mᵢ Jᵢ over every body,
    the root link's included), in Pinocchio's conventions (module docstring).

    Every method takes one state, q shape (nq,) and v shape (nv,), or a batch, (batch, nq)
    and (batch, nv), and returns results with the same leading dimension.

    Args:
        chain: the kinematic description (:func:`bgcrane.io.urdf.load_chain`); its root link
            becomes the free-flying body.
        name: a name for messages and reports (defaults to the robot name).
        tip_frame: frame used as the tip (defaults to the chain's leaf frame).
    """

    floating = True

    def __init__(self, chain: Chain, *, name: str | None = None, tip_frame: str | None = None):
        super().__init__(chain, name=name, tip_frame=tip_frame)
        n = chain.dof
        base = chain.base_body
        self._base_inertia = spatial_inertia_world(base.mass_kg, base.com_m, base.inertia_com)
        self._masses = np.array([base.mass_kg] + [b.mass_kg for b in chain.bodies])
        self._base_com = np.asarray(base.com_m, dtype=float)
        # Bodies: 0 the root, 1 + i the body of joint i. Columns: six on the root, then one
        # per joint; col_body[a] is the body column a moves.
        self._parents = (-1, *(p + 1 for p in chain.parents))
        self._col_body = np.array([0] * NV_ROOT + list(range(1, n + 1)))
        anc = np.zeros((n + 1, n + 1))  # anc[a, b]: body a is b or one of b's ancestors
        for b in range(n + 1):
            i = b
            while i >= 0:
                anc[i, b] = 1.0
                i = self._parents[i]
        self._body_ancestry = anc
        cb = self._col_body
        self._above = anc[np.ix_(cb, cb)]  # column a's body at or above column b's
        self._strictly_below = self._above.T * (1.0 - self._above)
        self._last: tuple | None = None
        self._check_not_singular()

    # ------------------------------------------------------------------ description
    @property
    def nq(self) -> int:
        """Configuration size, n + 7."""
        return self.chain.dof + NQ_ROOT

    @property
    def nv(self) -> int:
        """Velocity size, n + 6."""
        return self.chain.dof + NV_ROOT

    @property
    def dof(self) -> int:
        """Degrees of freedom, nv."""
        return self.nv

    def __repr__(self) -> str:
        return f"FloatingModel({self.name!r}, nq={self.nq}, nv={self.nv})"

    def neutral(self) -> np.ndarray:
        """The root at the world origin, unrotated, joints at zero, shape (nq,)."""
        q = np.zeros(self.nq)
        q[6] = 1.0
        return q

    def _check_not_singular(self) -> None:
        rng = np.random.default_rng(0)
        qs = [self.neutral() for _ in range(3)]
        for q in qs[1:]:
            q[7:] = rng.uniform(-np.pi, np.pi, self.chain.dof)
        if regular_somewhere(self.chain.path, self.mass_matrix, qs):
            return
        why = (
            "the root is massless, so a joint at it moves the same mass as the root's own "
            "rotation; give the root link an <inertial>"
            if self.chain.base_body.mass_kg == 0.0
            else "something moves without mass or rotational inertia; give the links an <inertial>"
        )
        raise ModelStructureError(
            self.chain.path,
            f"the mass matrix of the floating robot is singular: {why}",
            element=f"link '{self.chain.base_link}'",
        )

    # ------------------------------------------------------------------ arguments
    def _array(self, name: str, x, size: int) -> np.ndarray:
        return checked_batch(name, x, size, "nq" if size == self.nq else "nv")

    def _args(self, q, *others):
        qb = self._array("q", q, self.nq)
        check_root_quaternions(qb)
        return batch_args(qb, q, others, lambda nm, x: self._array(nm, x, self.nv))

    # ------------------------------------------------------------------ kinematics
    def _terms(self, qb: np.ndarray):
        """(S (batch, nv, 6) the motion axes in root coordinates, I (batch, n+1, 6, 6) the
        bodies' spatial inertias about the root origin in root axes, composite inertias of
        each body's subtree, the bodies' centres of mass (batch, n+1, 3) in root coordinates,
        and the root rotation R (batch, 3, 3)); the last batch's are kept."""
        key = (qb.shape, qb.tobytes())
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        batch, n = qb.shape[0], self.chain.dof
        kin = Kinematics(self.chain, qb[:, NQ_ROOT:])
        s = np.zeros((batch, self.nv, 6))
        s[:, :NV_ROOT] = np.eye(6)
        s[:, NV_ROOT:] = kin.S
        inertia = np.empty((batch, n + 1, 6, 6))
        inertia[:, 0] = self._base_inertia
        inertia[:, 1:] = kin.inertia
        com = np.empty((batch, n + 1, 3))
        com[:, 0] = self._base_com
        com[:, 1:] = kin.com
        terms = (s, inertia, subtree_sums(inertia, self._parents), com,
                 quaternion_to_rotation(qb[:, 3:7]), kin)  # fmt: skip
        self._last = (key, terms)
        return terms

    def _twists(self, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each body's twist in root coordinates, shape (batch, n+1, 6)."""
        out = np.empty((v.shape[0], self.chain.dof + 1, 6))
        out[:, 0] = v[:, :NV_ROOT]
        for i, p in enumerate(self.chain.parents):
            out[:, i + 1] = out[:, p + 1] + s[:, NV_ROOT + i] * v[:, NV_ROOT + i, None]
        return out

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """M(q) = Σᵢ Jᵢᵀ Mᵢ Jᵢ (as Pinocchio's ``crba`` with a free flyer), shape (nv, nv) or
        (batch, nv, nv); it depends on the joints only, not on the root's pose."""
        single, qb, _ = self._args(q)
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast._run("mass_matrix", qb, checked=True))
        return self._out(single, self._mass_matrix(self._terms(qb)))

    def _mass_matrix(self, terms) -> np.ndarray:
        s, _, comp, *_ = terms
        f = _mv(comp[:, self._col_body], s)  # F_b = Ic_b S_b
        return _sym_from_upper((s @ np.swapaxes(f, 1, 2)) * self._above)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """C(q, v) of Echeandia and Wensing (module docstring; as ``computeCoriolisMatrix``):
        C v is the Coriolis, centrifugal and gyroscopic bias, Ṁ − 2C is skew-symmetric.
        Shape (nv, nv) or (batch, nv, nv); batches of
        :data:`bgcrane.rigid.model.KERNEL_BATCH` or more run the compiled kernel (the same C,
        O(n²) in link frames: :func:`bgcrane.rigid.joint_space.coriolis_matrix`)."""
        single, qb, (vb,) = self._args(q, ("v", v))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast._run("coriolis_matrix", qb, vb, checked=True))
        return self._out(single, self._coriolis(self._terms(qb), vb))

    def _coriolis(self, terms, v: np.ndarray) -> np.ndarray:
        s, inertia, comp, *_ = terms
        cb = self._col_body
        tw = self._twists(s, v)
        h = _mv(inertia, tw)
        b = 0.5 * (crf(tw) @ inertia - inertia @ crm(tw) + _bar_force(h))
        bc = subtree_sums(b, self._parents)[:, cb]
        ic = comp[:, cb]
        x = _mv(crm(tw[:, cb]), s)  # J̇ columns: v_a × S_a
        # a at or above b: S_a · (Ic_b X_b + Bc_b S_b); b strictly above a: (Ic_a S_a) · X_b
        # + (Bc_aᵀ S_a) · S_b (the deeper body's subtree in both).
        t1 = s @ np.swapaxes(_mv(ic, x) + _mv(bc, s), 1, 2)
        t2 = _mv(ic, s) @ np.swapaxes(x, 1, 2) + _mv(np.swapaxes(bc, -1, -2), s) @ np.swapaxes(
            s, 1, 2
        )
        return t1 * self._above + t2 * self._strictly_below

    def gravity_torque(self, q) -> np.ndarray:
        """g(q) (as ``computeGeneralizedGravity``): the root's rows are minus the weight
        wrench in root axes (force; moment about the root origin), shape (nv,) or (batch, nv)."""
        single, qb, _ = self._args(q)
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast._run("gravity_torque", qb, checked=True))
        return self._out(single, self._gravity(self._terms(qb)))

    def _gravity(self, terms) -> np.ndarray:
        s, _, _, com, rot, _ = terms
        g_root = (np.swapaxes(rot, 1, 2) @ self.gravity_m_s2)[:, None, :]  # Rᵀ g
        f = np.zeros((s.shape[0], self.chain.dof + 1, 6))
        f[:, :, :3] = self._masses[None, :, None] * g_root
        f[:, :, 3:] = np.cross(com, f[:, :, :3])
        fsub = subtree_sums(f, self._parents)[:, self._col_body]
        return -np.einsum("bax,bax->ba", s, fsub)

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """C(q, v) v + g(q) (as ``nonLinearEffects``), shape (nv,) or (batch, nv)."""
        single, qb, (vb,) = self._args(q, ("v", v))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast._run("nonlinear_effects", qb, vb, checked=True))
        terms = self._terms(qb)
        return self._out(single, _mv(self._coriolis(terms, vb), vb) + self._gravity(terms))

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Accelerations a = M⁻¹(τ − C v − g) (as ``aba``): the root's local (v̇, ω̇) and the
        joints' q̈; τ's first six entries are a wrench on the root (zero: free floating).
        Shape (nv,) or (batch, nv)."""
        single, qb, (vb, tb) = self._args(q, ("v", v), ("tau", tau))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            acc = fast._run("forward_dynamics", qb, vb, tb, checked=True)
            if np.all(np.isfinite(acc)):  # else the reference path names the singular M
                return self._out(single, acc)
        terms = self._terms(qb)
        rhs = tb - _mv(self._coriolis(terms, vb), vb) - self._gravity(terms)
        return self._out(single, _solve_spd(self._mass_matrix(terms), rhs))

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """τ = M a + C v + g (as ``rnea``), shape (nv,) or (batch, nv)."""
        single, qb, (vb, ab) = self._args(q, ("v", v), ("a", a))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast._run("inverse_dynamics", qb, vb, ab, checked=True))
        terms = self._terms(qb)
        out = _mv(self._mass_matrix(terms), ab) + _mv(self._coriolis(terms, vb), vb)
        return self._out(single, out + self._gravity(terms))

    def _mass_of(self, qb: np.ndarray) -> np.ndarray:
        return self._mass_matrix(self._terms(qb))

    def potential_energy(self, q) -> np.ndarray:
        """V = −Σ mᵢ g·cᵢ [J] over every body, the root's included, shape () or (batch,)."""
        single, qb, _ = self._args(q)
        return self._out(single, -self._masses.sum() * (self._com(qb) @ self.gravity_m_s2))

    def center_of_mass(self, q) -> np.ndarray:
        """The robot's centre of mass in the world [m], shape (3,) or (batch, 3)."""
        single, qb, _ = self._args(q)
        return self._out(single, self._com(qb))

    def _com(self, qb: np.ndarray) -> np.ndarray:
        *_, com, rot, _ = self._terms(qb)
        local = np.einsum("i,bix->bx", self._masses, com) / self._masses.sum()
        return qb[:, :3] + _mv(rot, local)

    def spatial_momentum(self, q, v) -> np.ndarray:
        """The robot's momentum in the world: (linear [kg m/s]; angular about the world origin
        [kg m²/s]), world axes, shape (6,) or (batch, 6). Constant in free flight without
        gravity; with gravity its linear part grows as (Σ m) g t."""
        single, qb, (vb,) = self._args(q, ("v", v))
        rot = self._terms(qb)[4]
        h = _mv(self._mass_matrix(self._terms(qb)), vb)[:, :NV_ROOT]  # root rows: h in root
        lin = _mv(rot, h[:, :3])
        ang = _mv(rot, h[:, 3:]) + np.cross(qb[:, :3], lin)
        return self._out(single, np.concatenate([lin, ang], axis=1))

    # ------------------------------------------------------------------ frames
    def frame_placement(self, q, frame: str) -> np.ndarray:
        """World pose of a URDF link frame, homogeneous, shape (4, 4) or (batch, 4, 4)."""
        single, qb, _ = self._args(q)
        rot, pos = self._frame_pose(qb, frame)
        out = np.zeros((qb.shape[0], 4, 4))
        out[:, :3, :3], out[:, :3, 3], out[:, 3, 3] = rot, pos, 1.0
        return self._out(single, out)

    def _frame_local(self, qb, frame):
        """(rotation, origin) of a frame in root coordinates."""
        fr = frame_of(self.chain, frame)
        kin = self._terms(qb)[5]
        if fr.body < 0:
            rot = np.broadcast_to(np.eye(3), (qb.shape[0], 3, 3))
            pos = np.zeros((qb.shape[0], 3))
        else:
            rot, pos = kin.rotation[:, fr.body], kin.position[:, fr.body]
        return fr, rot @ fr.placement[:3, :3], pos + rot @ fr.placement[:3, 3]

    def _frame_pose(self, qb, frame):
        _, rot_l, pos_l = self._frame_local(qb, frame)
        rot = self._terms(qb)[4]
        return rot @ rot_l, qb[:, :3] + _mv(rot, pos_l)

    def frame_jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Frame Jacobian, ``LOCAL_WORLD_ALIGNED`` (Pinocchio's): rows (velocity of the frame
        origin; angular velocity) in world axes, shape (6, nv) or (batch, 6, nv)."""
        frame = self.tip_frame if frame is None else frame
        single, qb, _ = self._args(q)
        s, *_, rot, _ = self._terms(qb)
        fr, _, p = self._frame_local(qb, frame)
        mask = self._body_ancestry[self._col_body, fr.body + 1]  # columns moving the frame
        jac = np.zeros((qb.shape[0], 6, self.nv))
        jac[:, :3] = np.swapaxes(s[:, :, :3] + np.cross(s[:, :, 3:], p[:, None, :]), 1, 2)
        jac[:, 3:] = np.swapaxes(s[:, :, 3:], 1, 2)
        jac = jac * mask
        jac[:, :3] = rot @ jac[:, :3]
        jac[:, 3:] = rot @ jac[:, 3:]
        return self._out(single, jac)

    # ------------------------------------------------------------------ motion
    def integrate(self, q, v, dt: float = 1.0) -> np.ndarray:
        """The configuration reached from q moving with the constant velocity v for dt [s]
        (as ``pinocchio.integrate(model, q, v * dt)``): the root by the SE(3) exponential of
        its local twist, the joints by q + v dt. Shape (nq,) or (batch, nq)."""
        single, qb, (vb,) = self._args(q, ("v", v))
        d = vb * float(dt)
        dq, dp = _exp_se3(d[:, :3], d[:, 3:6])
        rot = quaternion_to_rotation(qb[:, 3:7])
        out = np.empty_like(qb)
        out[:, :3] = qb[:, :3] + _mv(rot, dp)
        quat = _quaternion_multiply(qb[:, 3:7], dq)
        out[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        out[:, 7:] = qb[:, 7:] + d[:, NV_ROOT:]
        return self._out(single, out)

    def configuration_rate(self, q, v) -> np.ndarray:
        """dq/dt for the velocity v: (R v, ½ quat ⊗ (ω, 0), joint rates), shape (nq,) or
        (batch, nq); with :meth:`rollout` the ODE integrated in the quaternion's R⁴."""
        single, qb, (vb,) = self._args(q, ("v", v))
        return self._out(single, self._qdot(qb, vb))

    def _qdot(self, qb, vb):
        # the compiled rollout's formula (bgcrane.rigid.newton_euler), on the batch's columns
        return np.stack(configuration_rate(list(qb.T), list(vb.T)), axis=1)

    @staticmethod
    def _unit(qb: np.ndarray) -> np.ndarray:
        """qb with each root quaternion divided by its norm (the compiled rollout's formula)."""
        out = qb.copy()
        out[:, 3:7] = np.stack(unit_quaternion(*qb[:, 3:7].T, np.sqrt), axis=1)
        return out

    def rollout(self, q0, v0, *, dt_s: float, duration_s: float, u=None):
        """Free flight by classical RK4 on (q, v), the quaternion integrated in R⁴ and
        normalized after each step (fourth order; the normalization changes it by O(dt_s⁵)).

        When ``fast`` holds, a C compiler works and the rollout evaluates the dynamics at
        least :data:`bgcrane.rigid.model.KERNEL_BATCH` times (batch × steps × 4 stages: one state
        over 512 steps), it runs the compiled loop (:meth:`bgcrane.rigid.kernels.ModelKernels.
        rollout`: the same stages from the same formulas, traced), else these numpy stages.

        Args:
            q0: shape (nq,) or (batch, nq). v0: shape (nv,) or (batch, nv).
            dt_s: the fixed step [s]. duration_s: the simulated time [s], a whole number of
                steps, at least one (steps = :func:`bgcrane.numerics.integrators.step_count`
                (duration_s, dt_s)).
            u: the inputs held over each step, here (nu = nv) the generalized efforts τ
                [N m, N], constant: (nv,) or (batch, nv), default zero (free floating).

        Returns:
            (q (steps + 1, nq), v (steps + 1, nv)), or with a batch (batch, steps + 1, nq)
            and (batch, steps + 1, nv).
        """
        single, qb, (vb,) = self._args(q0, ("v0", v0))
        tb = np.zeros((1, self.nv)) if u is None else self._array("u", u, self.nv)
        steps = step_count(duration_s, dt_s)
        if steps < 1:
            raise InputError("duration_s", f"at least one step of dt_s = {dt_s:g} s", duration_s)
        if tb.shape[0] not in (1, qb.shape[0]):
            raise InputError("u", f"shape (nv,) or ({qb.shape[0]}, nv)", tb.shape)
        dt = float(dt_s)
        fast = self._kernel(qb.shape[0] * steps * 4)
        if fast is not None:
            tau_b = np.broadcast_to(tb, vb.shape)
            out = fast.rollout(qb, vb, dt_s=dt, duration_s=float(duration_s), u=tau_b)
            qs, vs = out["q"], out["v"]
            return (qs[0], vs[0]) if single else (qs, vs)
        qs, vs = [qb.copy()], [vb.copy()]
        q, v = qb.copy(), vb.copy()

        def f(qq, vv):
            qq = self._unit(qq)
            return self._qdot(qq, vv), self.forward_dynamics(qq, vv, tb)

        for _ in range(steps):
            k1q, k1v = f(q, v)
            k2q, k2v = f(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v)
            k3q, k3v = f(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v)
            k4q, k4v = f(q + dt * k3q, v + dt * k3v)
            q = self._unit(q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q))
            v = v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            qs.append(q.copy())
            vs.append(v.copy())
        qs, vs = np.stack(qs, axis=1), np.stack(vs, axis=1)
        return (qs[0], vs[0]) if single else (qs, vs)

    def random_state(
        self,
        rng: np.random.Generator,
        size: int,
        *,
        speed_rad_s: float = 2.0,
        effort_scale: float | None = None,
    ):
        """Random (q, v, τ): the root within 1 m of the origin, uniformly random orientation,
        joints as :meth:`bgcrane.Model.random_state`, velocities uniform in ±speed (m/s for
        the root's linear part), efforts in ± the gravity scale.

        Returns:
            (q (size, nq), v (size, nv), tau (size, nv)).
        """
        q = np.empty((size, self.nq))
        q[:, :3] = rng.uniform(-1.0, 1.0, (size, 3))
        quat = rng.normal(size=(size, 4))
        q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        q[:, 7:] = random_joints(self.chain, rng, size)
        v = rng.uniform(-speed_rad_s, speed_rad_s, (size, self.nv))
        if effort_scale is None:
            effort_scale = float(np.max(np.abs(self.gravity_torque(q[: min(size, 16)])))) or 1.0
        tau = rng.uniform(-effort_scale, effort_scale, (size, self.nv))
        return q, v, tau


def load_floating(
    path: str | Path, *, name: str | None = None, tip_frame: str | None = None
) -> FloatingModel:
    """Load a URDF tree on a free-flyer root (see :func:`bgcrane.load` with ``floating=True``)."""
    return FloatingModel(load_chain(path), name=name, tip_frame=tip_frame)
