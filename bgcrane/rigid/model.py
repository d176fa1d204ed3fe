"""Native Lagrange dynamics of a kinematic tree (a serial chain, or branches): M(q), analytic
dM/dq, Christoffel C, g, energies, Newton-Euler."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bgcrane.errors import InputError, ModelStructureError, NumericalError
from bgcrane.io.chain import Chain
from bgcrane.io.urdf import load_chain
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.spatial import axis_rotation, crf, crm, spatial_inertia_world
from bgcrane.rigid.kernels import ModelKernels
from bgcrane.rigid.newton_euler import bias, link_constants, root_terms

__all__ = [
    "KERNEL_BATCH",
    "STANDARD_GRAVITY_M_S2",
    "Kinematics",
    "Model",
    "RobotDescription",
    "ancestry",
    "load_model",
    "subtree_sums",
]

#: Standard gravity [m/s^2], acting along -z as in Pinocchio.
STANDARD_GRAVITY_M_S2 = 9.81
#: Doubles one batch of ∂M/∂q may hold (256 MB): a larger batch of a large tree is taken in
#: chunks (a 64-joint tree: 128 states at a time), with the same results.
DM_DOUBLES = 2**25
#: Batches of at least this many states run :meth:`Model.kernels` (compiled; below it the
#: reference path's numpy calls cost less than a thread split).
KERNEL_BATCH = 2048


def subtree_sums(x: np.ndarray, parents) -> np.ndarray:
    """``out[:, i] = x[:, i] + Σ out[:, c]`` over the children c of body i: each body's sum
    over its subtree, x shape (batch, n, ...). For a chain, the reversed cumulative sum."""
    out = x.copy()
    for i in range(len(parents) - 1, -1, -1):
        p = parents[i]
        if p >= 0:
            out[:, p] = out[:, p] + out[:, i]
    return out


def ancestry(parents) -> np.ndarray:
    """``A[a, b] = 1`` when body a is body b or one of its ancestors, else 0, shape (n, n).
    For a chain, the upper triangle."""
    n = len(parents)
    a = np.zeros((n, n))
    for b in range(n):
        i = b
        while i >= 0:
            a[i, b] = 1.0
            i = parents[i]
    return a


class Kinematics:
    """World poses and joint motion subspaces of a tree at a batch of configurations.

    Attributes:
        rotation: body rotations in the world, shape (batch, n, 3, 3).
        position: body frame origins in the world [m], shape (batch, n, 3).
        axis: joint axes in world coordinates, shape (batch, n, 3).
        S: joint motion subspaces in the world frame at the world origin, (v, ω) order,
            shape (batch, n, 6).
        com: body centres of mass in the world [m], shape (batch, n, 3).
        inertia: body spatial inertias about the world origin in world axes, shape
            (batch, n, 6, 6).
        composite: ``composite[:, i]``, the sum of ``inertia`` over body i's subtree (for a
            chain Σ_{l ≥ i}), shape (batch, n, 6, 6).
    """

    def __init__(self, chain: Chain, q: np.ndarray):
        n = chain.dof
        batch = q.shape[0]
        self.rotation = np.empty((batch, n, 3, 3))
        self.position = np.empty((batch, n, 3))
        self.axis = np.empty((batch, n, 3))
        self.S = np.empty((batch, n, 6))
        self.com = np.empty((batch, n, 3))
        self.inertia = np.empty((batch, n, 6, 6))
        root_rot = np.broadcast_to(np.eye(3), (batch, 3, 3))
        root_pos = np.zeros((batch, 3))
        for i, (joint, body) in enumerate(zip(chain.joints, chain.bodies, strict=True)):
            p = chain.parents[i]
            rot, pos = (root_rot, root_pos) if p < 0 else (self.rotation[:, p], self.position[:, p])
            r0 = joint.origin[:3, :3]
            pos = pos + rot @ joint.origin[:3, 3]
            rot = rot @ r0
            axis_w = rot @ joint.axis
            if joint.is_revolute:
                rot = rot @ axis_rotation(joint.axis, q[:, i])
                self.S[:, i, :3] = np.cross(pos, axis_w)
                self.S[:, i, 3:] = axis_w
            else:
                pos = pos + axis_w * q[:, i, None]
                self.S[:, i, :3] = axis_w
                self.S[:, i, 3:] = 0.0
            self.rotation[:, i] = rot
            self.position[:, i] = pos
            self.axis[:, i] = axis_w
            self.com[:, i] = pos + rot @ body.com_m
            i_world = rot @ body.inertia_com @ np.swapaxes(rot, -1, -2)
            self.inertia[:, i] = spatial_inertia_world(body.mass_kg, self.com[:, i], i_world)
        self.composite = subtree_sums(self.inertia, chain.parents)


class RobotDescription:
    """What every native model of a URDF has: its chain, a name, a tip frame, gravity, and
    the description properties (the common part of :class:`Model` and
    :class:`bgcrane.rigid.floating.FloatingModel`).

    Args:
        chain: the kinematic description (from :func:`bgcrane.io.urdf.load_chain`).
        name: a name for messages and reports (defaults to the robot name).
        tip_frame: frame used as the tip (defaults to the chain's leaf frame).
    """

    #: A fixed base (:class:`bgcrane.rigid.floating.FloatingModel` has a free-flyer root).
    floating = False
    #: Whether batches of :data:`KERNEL_BATCH` or more states may run the compiled kernels
    #: (:meth:`kernels`); False keeps every call on the reference path.
    fast = True

    def __init__(self, chain: Chain, *, name: str | None = None, tip_frame: str | None = None):
        self.chain = chain
        self.name = name or chain.name
        self.tip_frame = tip_frame or chain.leaf_frame
        if self.tip_frame not in chain.frames:
            raise InputError("tip_frame", f"one of {sorted(chain.frames)}", self.tip_frame)
        #: Gravity [m/s^2] in the world, (3,).
        self.gravity_m_s2 = np.array([0.0, 0.0, -STANDARD_GRAVITY_M_S2])
        self._kernels = None

    def kernels(self):
        """This model's compiled kernels (:class:`bgcrane.rigid.kernels.ModelKernels`, backend
        ``auto``), built once per model and gravity."""

        gravity = tuple(float(g) for g in self.gravity_m_s2)
        if self._kernels is None or self._kernels[0] != gravity:
            self._kernels = (gravity, ModelKernels(self))
        return self._kernels[1]

    def _kernel(self, batch: int):
        """The compiled kernels when a batch of this size should use them, else None."""
        if not self.fast or batch < KERNEL_BATCH:
            return None

        if c_compiler() is None:
            return None
        return self.kernels()

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF's moving joints from base to tip (depth first), length n."""
        return self.chain.joint_names

    @property
    def urdf_path(self) -> Path:
        """The URDF file the model was read from."""
        return Path(self.chain.path)

    @staticmethod
    def _out(single: bool, x: np.ndarray) -> np.ndarray:
        return x[0] if single else x

    def _mass_of(self, qb: np.ndarray) -> np.ndarray:  # pragma: no cover - each model's own
        raise NotImplementedError

    def kinetic_energy(self, q, v) -> np.ndarray:
        """T = ½ vᵀ M(q) v [J], shape () or (batch,)."""
        single, qb, (vb,) = self._args(q, ("v", v))
        return self._out(single, 0.5 * np.sum(vb * _mv(self._mass_of(qb), vb), axis=-1))

    def momentum(self, q, v) -> np.ndarray:
        """Generalized momenta p = M(q) v, shape of v."""
        single, qb, (vb,) = self._args(q, ("v", v))
        return self._out(single, _mv(self._mass_of(qb), vb))


class Model(RobotDescription):
    """A kinematic tree's rigid-body dynamics, the seed's way (Lagrange, M = Σ Jᵢᵀ Mᵢ Jᵢ, each
    body's Jacobian over its ancestors' joints); a serial chain is the tree without branches.

    Conventions are Pinocchio's, so that every quantity compares one to one: fixed base,
    gravity 9.81 m/s² along −z, ``M(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` with C in Christoffel form,
    potential energy ``V = −Σ mᵢ g·cᵢ`` (zero at the world origin), Jacobians
    ``LOCAL_WORLD_ALIGNED`` with rows (linear; angular).

    Every method takes a single configuration, shape (n,), or a batch, shape (batch, n), and
    returns results with the same leading dimension.

    Large batches (at least :data:`KERNEL_BATCH` states) of :meth:`mass_matrix`,
    :meth:`coriolis_matrix`, :meth:`gravity_torque`, :meth:`nonlinear_effects`,
    :meth:`inverse_dynamics` and :meth:`forward_dynamics` (fixed base) run this model's
    compiled kernels (:meth:`kernels`, :mod:`bgcrane.rigid.kernels`, when a C compiler works): the
    same quantities by Newton-Euler, CRBA, an O(n²) Coriolis matrix in link frames
    (:func:`bgcrane.rigid.newton_euler.coriolis_matrix`) and a sparse Lᵀ D L solve, within 1.1e-13
    of the spatial-algebra path relative to the largest entry (C: 1.7e-13; q̈: 5.1e-12, M's
    condition; ``tests/test_kernels.py``), 20-90× Pinocchio's Python loop. The first such
    call compiles them (0.3-1.6 s for an arm, then cached on disk). ``fast = False``
    (attribute) keeps every call on the reference path.

    Args:
        chain: the kinematic description (from :func:`bgcrane.io.urdf.load_chain`).
        name: a name for messages and reports (defaults to the robot name).
        tip_frame: frame used as the tip (defaults to the chain's leaf frame).
    """

    def __init__(self, chain: Chain, *, name: str | None = None, tip_frame: str | None = None):
        super().__init__(chain, name=name, tip_frame=tip_frame)
        self._masses = np.array([b.mass_kg for b in chain.bodies])
        self._parents = chain.parents
        self._serial = chain.is_serial
        self._ancestry = ancestry(chain.parents)  # A[a, b]: a is b or an ancestor of b
        self._last_kinematics: tuple | None = None
        self._check_not_singular()

    # ------------------------------------------------------------------ description
    @property
    def dof(self) -> int:
        """Number of degrees of freedom n."""
        return self.chain.dof

    def __repr__(self) -> str:
        return f"Model({self.name!r}, dof={self.dof}, joints={list(self.joint_names)})"

    def _check_not_singular(self) -> None:
        """A moving body whose whole subtree is massless leaves M singular at every q."""
        rng = np.random.default_rng(0)
        qs = [np.zeros(self.dof)] + [rng.uniform(-np.pi, np.pi, self.dof) for _ in range(2)]
        if regular_somewhere(self.chain.path, self.mass_matrix, qs):
            return
        diag = np.diag(self.mass_matrix(np.zeros(self.dof)))
        bad = [self.joint_names[i] for i in np.flatnonzero(diag <= 1e-12 * max(diag.max(), 1e-300))]
        raise ModelStructureError(
            self.chain.path,
            "the mass matrix is singular: nothing with mass or inertia moves "
            f"with joint(s) {bad or list(self.joint_names)}; give the moved links an <inertial>",
            element=f"joint '{(bad or self.joint_names)[0]}'",
        )

    # ------------------------------------------------------------------ argument handling
    def _batch(self, name: str, x) -> np.ndarray:
        return checked_batch(name, x, self.dof)

    def _args(self, q, *others):
        return batch_args(self._batch("q", q), q, others, self._batch)

    def _in_chunks(self, fn, *arrays):
        """``fn(*arrays)``, over chunks of the batch when ∂M/∂q of the whole batch would
        exceed :data:`DM_DOUBLES` (results concatenated: the same numbers)."""
        batch = arrays[0].shape[0]
        step = max(1, DM_DOUBLES // self.dof**3)
        if batch <= step:
            return fn(*arrays)
        parts = [fn(*(a[i : i + step] for a in arrays)) for i in range(0, batch, step)]
        if isinstance(parts[0], tuple):
            return tuple(np.concatenate(p) for p in zip(*parts, strict=True))
        return np.concatenate(parts)

    def _kinematics(self, qb: np.ndarray) -> Kinematics:
        """Kinematics at a batch qb (batch, n), kept for the last batch seen.

        Callers ask for several quantities at one state (M, C, g, energies); the kinematics
        are a pure function of q, so the last result is reused when q's values repeat. The
        object is shared: nothing may write into it.
        """
        key = (qb.shape, qb.tobytes())
        last = self._last_kinematics
        if last is not None and last[0] == key:
            return last[1]
        kin = Kinematics(self.chain, qb)
        self._last_kinematics = (key, kin)
        return kin

    def kinematics(self, q) -> Kinematics:
        """Body poses, joint motion subspaces and inertias at q, shape (batch, n) or (n,)."""
        return Kinematics(self.chain, self._batch("q", q))

    def integrate(self, q, v, dt: float = 1.0) -> np.ndarray:
        """q + v dt, the configuration reached with the constant velocity v after dt [s]
        (as ``pinocchio.integrate``; a floating base needs more), shape of q."""
        single, qb, (vb,) = self._args(q, ("v", v))
        return self._out(single, qb + vb * float(dt))

    # ------------------------------------------------------------------ frames
    def _frame(self, frame: str):
        return frame_of(self.chain, frame)

    def _body_pose(self, kin: Kinematics, body: int, batch: int):
        if body < 0:
            return np.broadcast_to(np.eye(3), (batch, 3, 3)), np.zeros((batch, 3))
        return kin.rotation[:, body], kin.position[:, body]

    def point_position(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of a point fixed in a link [m].

        Args:
            q: configuration, shape (n,) or (batch, n).
            link: URDF link (or fixed frame) name.
            point_m: the point in that link's frame [m], shape (3,).

        Returns:
            Position, shape (3,) or (batch, 3).
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        return self._out(single, self._point(kin, qb.shape[0], link, point_m))

    def _point(self, kin, batch, link, point_m):
        fr = self._frame(link)
        rot, pos = self._body_pose(kin, fr.body, batch)
        local = fr.placement[:3, :3] @ np.asarray(point_m, dtype=float) + fr.placement[:3, 3]
        return pos + rot @ local

    def point_jacobian(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Jacobian of the world velocity of a point fixed in a link.

        Args:
            q: configuration, shape (n,) or (batch, n).
            link: URDF link (or fixed frame) name.
            point_m: the point in that link's frame [m], shape (3,).

        Returns:
            ``J`` with ``ṗ = J q̇``, shape (3, n) or (batch, 3, n).
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        batch = qb.shape[0]
        p = self._point(kin, batch, link, point_m)
        return self._out(single, self._linear_jacobian(kin, batch, self._frame(link).body, p))

    def _linear_jacobian(self, kin, batch, body, p):
        jac = np.zeros((batch, 3, self.dof))
        for j in np.flatnonzero(self._ancestry[:, body]) if body >= 0 else ():
            # Velocity of the point = v_O + ω × p with (v_O, ω) the column S_j.
            jac[:, :, j] = kin.S[:, j, :3] + np.cross(kin.S[:, j, 3:], p)
        return jac

    def frame_position(self, q, frame: str) -> np.ndarray:
        """World position of a frame's origin [m], shape (3,) or (batch, 3)."""
        return self.point_position(q, frame)

    def frame_placement(self, q, frame: str) -> np.ndarray:
        """World pose of a frame, homogeneous, shape (4, 4) or (batch, 4, 4)."""
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        fr = self._frame(frame)
        rot, pos = self._body_pose(kin, fr.body, qb.shape[0])
        out = np.zeros((qb.shape[0], 4, 4))
        out[:, :3, :3] = rot @ fr.placement[:3, :3]
        out[:, :3, 3] = pos + rot @ fr.placement[:3, 3]
        out[:, 3, 3] = 1.0
        return self._out(single, out)

    def frame_jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Frame Jacobian in Pinocchio's ``LOCAL_WORLD_ALIGNED`` convention.

        Args:
            q: configuration, shape (n,) or (batch, n).
            frame: frame name (default: :attr:`tip_frame`).

        Returns:
            ``J`` with rows (velocity of the frame origin; angular velocity), world axes,
            shape (6, n) or (batch, 6, n).
        """
        frame = self.tip_frame if frame is None else frame
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        batch = qb.shape[0]
        fr = self._frame(frame)
        p = self._point(kin, batch, frame, (0.0, 0.0, 0.0))
        jac = np.zeros((batch, 6, self.dof))
        jac[:, :3] = self._linear_jacobian(kin, batch, fr.body, p)
        for j in np.flatnonzero(self._ancestry[:, fr.body]) if fr.body >= 0 else ():
            jac[:, 3:, j] = kin.S[:, j, 3:]
        return self._out(single, jac)

    def tip_jacobian(self, q) -> np.ndarray:
        """Linear velocity Jacobian of the tip frame (the seed's J(θ) of section 6), (3, n)."""
        return self.point_jacobian(q, self.tip_frame)

    def com_jacobians(self, q) -> np.ndarray:
        """Linear Jacobians of every body's centre of mass, shape (n, 3, n) or (batch, n, 3, n).

        ``com_jacobians(q)[i]`` is the seed's Jᵢ(θ) (translational part) of section 4.
        """
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        out = np.stack(
            [self._linear_jacobian(kin, qb.shape[0], i, kin.com[:, i]) for i in range(self.dof)],
            axis=1,
        )
        return self._out(single, out)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrix M(q) = Σᵢ Jᵢᵀ Mᵢ Jᵢ (as Pinocchio's ``crba``).

        Args:
            q: configuration [rad or m], shape (n,) or (batch, n).

        Returns:
            M [kg m² / kg m / kg], shape (n, n) or (batch, n, n), symmetric positive definite.
        """
        single, qb, _ = self._args(q)
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast.mass_matrix(qb))
        return self._out(single, self._mass_matrix(self._kinematics(qb)))

    def _mass_matrix(self, kin: Kinematics) -> np.ndarray:
        # M_ab = S_aᵀ Ic_b S_b for a = b or an ancestor of b (Ic_b: b's subtree), 0 between
        # branches. With F_b = Ic_b S_b, M_ab = S_a · F_b, and M is symmetric: no
        # (batch, n, n, 6, 6) gather of composites.
        g = kin.S @ np.swapaxes(_mv(kin.composite, kin.S), 1, 2)
        return _sym_from_upper(g if self._serial else g * self._ancestry)

    def mass_matrix_derivative(self, q) -> np.ndarray:
        """Exact partial derivatives of M, from spatial algebra (no finite differences).

        Args:
            q: configuration, shape (n,) or (batch, n).

        Returns:
            ``dM`` with ``dM[k, i, j] = ∂M_ij/∂q_k``, shape (n, n, n) or (batch, n, n, n).
        """
        single, qb, _ = self._args(q)
        return self._out(single, self._mass_matrix_derivative(self._kinematics(qb)))

    def _mass_matrix_derivative(self, kin: Kinematics) -> np.ndarray:
        n = self.dof
        batch = kin.S.shape[0]
        S, ic = kin.S, kin.composite
        crm_s = crm(S)  # (batch, n, 6, 6)
        crf_s = crf(S)
        st = np.swapaxes(S, 1, 2)
        f_t = np.swapaxes(_mv(ic, S), 1, 2)  # columns F_b = Ic_b S_b
        dm = np.zeros((batch, n, n, n))
        anc = self._ancestry  # anc[a, b]: a is b or an ancestor of b
        below = anc - np.eye(n)  # below[a, b]: a is a strict ancestor of b
        idx = np.arange(n)
        for k in range(n):
            # ∂S_a/∂q_k = S_k × S_a for a below k; ∂Ic_m/∂q_k = S_k ×* Ic − Ic S_k × with Ic
            # the composite of the deeper of k and m when one is the other's ancestor, else 0.
            # (For a chain: a > k and the composite of body max(k, m).)
            desc = np.flatnonzero(below[k])
            dS = np.zeros_like(S)
            dS[:, desc] = np.einsum("bxy,bay->bax", crm_s[:, k], S[:, desc])
            # dS_aᵀ Ic_deeper S_b: dS_a · F_b for a above or at b, (Ic_a dS_a) · S_b for b
            # strictly above a, nothing between branches.
            if self._serial:
                term = np.triu(dS @ f_t) + np.tril(_mv(ic, dS) @ st, -1)
                c = ic[:, np.maximum(k, idx)]
                d_ic = crf_s[:, k, None] @ c - c @ crm_s[:, k, None]  # symmetric, like Ic
                term2 = _sym_from_upper(S @ np.swapaxes(_mv(d_ic, S), 1, 2))
            else:
                term = (dS @ f_t) * anc + (_mv(ic, dS) @ st) * below.T
                c = ic[:, np.where(anc[k] > 0, idx, k)]
                related = ((anc[k] + anc[:, k]) > 0).astype(float)
                d_ic = (crf_s[:, k, None] @ c - c @ crm_s[:, k, None]) * related[:, None, None]
                term2 = _sym_from_upper((S @ np.swapaxes(_mv(d_ic, S), 1, 2)) * anc)
            dm[:, k] = term + np.swapaxes(term, 1, 2) + term2
        return dm

    @staticmethod
    def _christoffel(dm: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C_ij = Σ_k ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) v_k, shape (batch, n, n)."""
        a = np.einsum("bkij,bk->bij", dm, v)
        b = np.einsum("bjik,bk->bij", dm, v)
        c = np.einsum("bijk,bk->bij", dm, v)
        return 0.5 * (a + b - c)

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """Coriolis/centrifugal matrix in Christoffel form (as ``computeCoriolisMatrix``).

        Args:
            q: configuration, shape (n,) or (batch, n).
            v: joint velocities [rad/s or m/s], same shape.

        Returns:
            C(q, v) with ``Ṁ − 2C`` skew-symmetric, shape (n, n) or (batch, n, n)
            [kg m²/s, kg m/s, kg/s].

        Batches of :data:`KERNEL_BATCH` or more run the compiled kernel
        (:meth:`bgcrane.rigid.kernels.ModelKernels.coriolis_matrix`), the same C by another
        construction: :func:`bgcrane.rigid.newton_euler.coriolis_matrix`, O(n²) in link frames
        (the Christoffel C's column j is Newton-Euler's bias made bilinear in (e_j, q̇)),
        no ∂M/∂q; ``tests/test_kernels.py`` holds it to this path.
        """
        single, qb, (vb,) = self._args(q, ("v", v))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast.coriolis_matrix(qb, vb))

        def one(qs, vs):
            return self._christoffel(self._mass_matrix_derivative(self._kinematics(qs)), vs)

        return self._out(single, self._in_chunks(one, qb, vb))

    def gravity_torque(self, q) -> np.ndarray:
        """Generalized gravity g(q) = ∂V/∂q (as ``computeGeneralizedGravity``).

        Args:
            q: configuration, shape (n,) or (batch, n).

        Returns:
            g [N m or N], shape (n,) or (batch, n).
        """
        single, qb, _ = self._args(q)
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast.gravity(qb))
        return self._out(single, self._gravity(self._kinematics(qb)))

    def _gravity(self, kin: Kinematics) -> np.ndarray:
        grav = self.gravity_m_s2
        # Gravity wrench on body l about the world origin: (m g, c × m g); g_a = −S_aᵀ Σ over
        # a's subtree.
        f = np.zeros((kin.S.shape[0], self.dof, 6))
        f[:, :, :3] = self._masses[None, :, None] * grav
        f[:, :, 3:] = np.cross(kin.com, f[:, :, :3])
        f_sub = subtree_sums(f, self._parents)
        return -np.einsum("bax,bax->ba", kin.S, f_sub)

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """C(q, v) v + g(q) (as ``nonLinearEffects``), shape (n,) or (batch, n)."""
        single, qb, (vb,) = self._args(q, ("v", v))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast.bias(qb, vb))

        def one(qs, vs):
            kin = self._kinematics(qs)
            c = self._christoffel(self._mass_matrix_derivative(kin), vs)
            return _mv(c, vs) + self._gravity(kin)

        return self._out(single, self._in_chunks(one, qb, vb))

    def _mass_of(self, qb: np.ndarray) -> np.ndarray:
        return self._mass_matrix(self._kinematics(qb))

    def potential_energy(self, q) -> np.ndarray:
        """Gravity potential V = −Σ mᵢ g·cᵢ [J] (Pinocchio's zero), shape () or (batch,)."""
        single, qb, _ = self._args(q)
        kin = self._kinematics(qb)
        return self._out(single, -np.einsum("i,bi->b", self._masses, kin.com @ self.gravity_m_s2))

    def forward_dynamics(self, q, v, tau, *, base=None) -> np.ndarray:
        """Joint accelerations q̈ = M⁻¹(τ − C v − g) (as ``aba``), or on a moving base.

        Args:
            q: configuration, shape (n,) or (batch, n).
            v: velocities, same shape.
            tau: joint efforts [N m or N], same shape.
            base: a :class:`bgcrane.BaseState` (the root frame's motion in the world; a
                single one or one per state), or None for the fixed base. Then q̈ =
                M⁻¹(τ − b) with b the bias of :meth:`base_bias` (gravity in the root frame,
                Coriolis, centrifugal and Euler terms of the moving frame, exactly).

        Returns:
            q̈, shape (n,) or (batch, n).

        Raises:
            NumericalError: M is singular at q.
        """
        single, qb, (vb, tb) = self._args(q, ("v", v), ("tau", tau))
        if base is not None:
            kin = self._kinematics(qb)
            m = self._mass_matrix(kin)
            return self._out(single, _solve_spd(m, tb - self._rnea_bias(kin, vb, base, qb)))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            qdd = fast.forward_dynamics(qb, vb, tb)
            if np.all(np.isfinite(qdd)):  # else the reference path names the singular M
                return self._out(single, qdd)

        def one(qs, vs, ts):
            kin = self._kinematics(qs)
            m = self._mass_matrix(kin)
            c = self._christoffel(self._mass_matrix_derivative(kin), vs)
            return _solve_spd(m, ts - _mv(c, vs) - self._gravity(kin))

        return self._out(single, self._in_chunks(one, qb, vb, tb))

    def inverse_dynamics(self, q, v, a, *, base=None) -> np.ndarray:
        """τ = M a + C v + g (as ``rnea``), or M a + b on a moving ``base`` (see
        :meth:`forward_dynamics`); shape (n,) or (batch, n)."""
        single, qb, (vb, ab) = self._args(q, ("v", v), ("a", a))
        if base is not None:
            kin = self._kinematics(qb)
            m = self._mass_matrix(kin)
            return self._out(single, _mv(m, ab) + self._rnea_bias(kin, vb, base, qb))
        fast = self._kernel(qb.shape[0])
        if fast is not None:
            return self._out(single, fast.inverse_dynamics(qb, vb, ab))

        def one(qs, vs, accs):
            kin = self._kinematics(qs)
            m = self._mass_matrix(kin)
            c = self._christoffel(self._mass_matrix_derivative(kin), vs)
            return _mv(m, accs) + _mv(c, vs) + self._gravity(kin)

        return self._out(single, self._in_chunks(one, qb, vb, ab))

    def base_bias(self, q, v, base) -> np.ndarray:
        """The joint efforts that hold q̈ = 0 on a moving base, b(q, v, base) [N m or N].

        Newton-Euler in the root frame: the root's twist V₀ and spatial acceleration V̇₀
        (:meth:`bgcrane.BaseState.in_root_frame`), gravity as the root accelerating by −g
        (in root axes, Rᵀ g), V_i = V_{i−1} + S_i v_i, A_i = A_{i−1} + V_{i−1} × S_i v_i,
        F_i = I_i A_i + V_i ×* I_i V_i, b_i = S_iᵀ Σ_{l≥i} F_l. With the base at rest it is
        C v + g; the base enters through V₀ (Coriolis and centrifugal terms of the moving
        frame) and V̇₀ (its linear and Euler accelerations).

        Args:
            q, v: shapes (n,) or (batch, n).
            base: a :class:`bgcrane.BaseState`.

        Returns:
            b, shape (n,) or (batch, n).
        """
        single, qb, (vb,) = self._args(q, ("v", v))
        if qb.shape[0] == 1 and base.rotation.ndim == 2 and self._serial:  # one state: floats
            return self._out(single, np.array([self._bias_floats(qb[0], vb[0], base)]))
        return self._out(single, self._rnea_bias(self._kinematics(qb), vb, base, qb))

    def moving_base_energy(self, q, v, qdd, base) -> dict[str, object]:
        """Energy and the root's power on a moving base, one state (for energy budgets).

        Newton-Euler with the joint accelerations ``qdd`` (:func:`bgcrane.rigid.newton_euler.
        root_terms`, link frames, Python floats): body twists V_l,
        body forces F_l (gravity included, as the root accelerating by −g), so that Σ F_l is
        the wrench the root and any external force apply to the chain, at the root origin in
        root axes, (force, moment) order.

        Args:
            q, v, qdd: shapes (n,). base: a :class:`bgcrane.BaseState` (one).

        Returns:
            dict: ``kinetic`` ½ Σ V_lᵀ I_l V_l [J] (world, absolute), ``gravity``
            −Σ m_l g·c_l in the world [J], ``total_force`` Σ F_l (6,) [N, N m] and
            ``root_twist`` V₀ (6,) in root axes [m/s, rad/s].
        """
        if not self._serial:
            raise InputError(
                "model", "a serial chain (the moving-base energy of a tree: not yet)", self.name
            )
        q, v, qdd = (np.asarray(x, float) for x in (q, v, qdd))
        v0, a0, rt = base.in_root_frame()
        links = self._link_constants()
        joints = [
            (math.cos(x), math.sin(x)) if link.revolute else x
            for x, link in zip(q.tolist(), links, strict=True)
        ]
        accel = a0[:3] - rt @ self.gravity_m_s2
        r = root_terms(
            links, joints, v.tolist(), qdd.tolist(), v0[3:].tolist(), v0[:3].tolist(),
            a0[3:].tolist(), accel.tolist(),
        )  # fmt: skip
        com_world = base.position + np.array(r["com"]) @ base.rotation.T
        gravity = -float(self._masses @ (com_world @ self.gravity_m_s2))
        return {
            "kinetic": float(r["kinetic"]),
            "gravity": gravity,
            "total_force": np.array([*r["force"], *r["moment"]]),
            "root_twist": v0,
        }

    def _newton_euler(self, kin: Kinematics, v: np.ndarray, qdd, base):
        """The body twists and forces of Newton-Euler in the root frame, batched.

        V_i = V_{i−1} + S_i v_i, A_i = A_{i−1} + V_{i−1} × S_i v_i + S_i q̈_i (A₀ = V̇₀ − (Rᵀg, 0)),
        F_i = I_i A_i + V_i ×* I_i V_i, all at the root origin in root axes.

        Args:
            kin: kinematics of the batch. v: (batch, n). qdd: (batch, n) or None (zero).
            base: a :class:`bgcrane.BaseState`.

        Returns:
            (twists (batch, n, 6), forces (batch, n, 6), V₀).
        """
        batch = v.shape[0]
        v0, a0, rt = base.in_root_frame()
        g_root = (rt @ self.gravity_m_s2[:, None])[..., 0]
        vel_root = np.broadcast_to(v0, (batch, 6)).copy()
        acc_root = np.broadcast_to(a0, (batch, 6)).copy()
        acc_root[:, :3] -= g_root
        vels = np.empty((batch, self.dof, 6))
        accs = np.empty((batch, self.dof, 6))
        forces = np.empty((batch, self.dof, 6))
        for i in range(self.dof):
            p = self._parents[i]
            vel, acc = (vel_root, acc_root) if p < 0 else (vels[:, p], accs[:, p])
            s = kin.S[:, i]
            sv = s * v[:, i, None]
            acc = acc + _mv(crm(vel), sv)
            if qdd is not None:
                acc = acc + s * qdd[:, i, None]
            vel = vel + sv
            inertia = kin.inertia[:, i]
            vels[:, i] = vel
            accs[:, i] = acc
            forces[:, i] = _mv(inertia, acc) + _mv(crf(vel), _mv(inertia, vel))
        return vels, forces, v0

    def _rnea_bias(self, kin: Kinematics, v: np.ndarray, base, q: np.ndarray) -> np.ndarray:
        if v.shape[0] == 1 and base.rotation.ndim == 2 and self._serial:
            # One state: Newton-Euler in link frames on Python floats, the source the compiled
            # vessel rollout traces (bgcrane.rigid.newton_euler; tests hold it to the batched one).
            return np.array([self._bias_floats(q[0], v[0], base)])
        _, forces, _ = self._newton_euler(kin, v, None, base)
        total = subtree_sums(forces, self._parents)
        return np.einsum("bix,bix->bi", kin.S, total)

    def _link_constants(self):
        """:func:`bgcrane.rigid.newton_euler.link_constants` of the chain (computed once)."""
        links = self.__dict__.get("_links")
        if links is None:
            links = self.__dict__["_links"] = link_constants(self.chain)
        return links

    def _bias_floats(self, q: np.ndarray, v: np.ndarray, base) -> list[float]:
        """:func:`bgcrane.rigid.newton_euler.bias` of one state on Python floats."""
        links = self._link_constants()
        rt = base.rotation.T
        accel = rt @ (base.linear_acceleration - self.gravity_m_s2)
        joints = [
            (math.cos(x), math.sin(x)) if link.revolute else x
            for x, link in zip(q.tolist(), links, strict=True)
        ]
        return bias(
            links,
            joints,
            v.tolist(),
            (rt @ base.angular_velocity).tolist(),
            (rt @ base.angular_acceleration).tolist(),
            accel.tolist(),
        )

    # ------------------------------------------------------------------ IC-field form
    def ic_field_rhs(self, q, p, E) -> tuple[np.ndarray, np.ndarray]:
        """The seed's IC-field (Hamiltonian form of Lagrange's equations, section 3.1).

        State (q, p) with the generalized momenta p = ∂L/∂q̇ = M(q) q̇; then
        ``q̇ = M⁻¹ p`` and ``ṗ = ∂L/∂q + E = ½ q̇ᵀ (∂M/∂q) q̇ − g(q) + E``.

        Args:
            q: configuration, shape (n,) or (batch, n).
            p: generalized momenta [N m s or N s], same shape.
            E: external generalized forces [N m or N], same shape.

        Returns:
            (q̇, ṗ), each with the shape of q.
        """
        single, qb, (pb, eb) = self._args(q, ("p", p), ("E", E))

        def one(qs, ps, es):
            kin = self._kinematics(qs)
            v = _solve_spd(self._mass_matrix(kin), ps)
            dm = self._mass_matrix_derivative(kin)
            dl_dq = 0.5 * np.einsum("bi,bkij,bj->bk", v, dm, v) - self._gravity(kin)
            return v, dl_dq + es

        v, pdot = self._in_chunks(one, qb, pb, eb)
        return self._out(single, v), self._out(single, pdot)

    def random_state(
        self,
        rng: np.random.Generator,
        size: int,
        *,
        speed_rad_s: float = 2.0,
        effort_scale: float | None = None,
    ):
        """Random (q, v, τ) for cross-checks: angles in [−π, π], prismatic in [−1, 1] m.

        Args:
            rng: the random generator (seeded by the caller).
            size: number of samples.
            speed_rad_s: half-width of the uniform joint velocities.
            effort_scale: half-width of the uniform efforts; default: the gravity scale of
                the model (the largest |g| over a few samples).

        Returns:
            (q, v, tau), each shape (size, n).
        """
        n = self.dof
        q = random_joints(self.chain, rng, size)
        v = rng.uniform(-speed_rad_s, speed_rad_s, (size, n))
        if effort_scale is None:
            effort_scale = float(np.max(np.abs(self.gravity_torque(q[: min(size, 16)])))) or 1.0
        tau = rng.uniform(-effort_scale, effort_scale, (size, n))
        return q, v, tau


def regular_somewhere(path, mass_matrix, configurations) -> bool:
    """True when M is positive definite (λmin > 1e-12 λmax) at one of the configurations;
    a NumericalError naming the file when M is not finite (units too large for float64)."""
    for q in configurations:
        m = mass_matrix(q)
        if not np.all(np.isfinite(m)):
            raise NumericalError(
                f"{path}: the mass matrix is not finite; a mass, inertia or "
                "length is too large for float64 (check the units)"
            )
        eig = np.linalg.eigvalsh(m)
        if eig[0] > 1e-12 * max(eig[-1], 1e-300):
            return True
    return False


def checked_batch(name: str, x, size: int, label: str = "n") -> np.ndarray:
    """``x`` as a finite float batch of shape (batch, size), from (size,) or (batch, size);
    anything else is an InputError naming the argument and what it should be."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name, "an array of numbers", type(x).__name__) from None
    if arr.ndim not in (1, 2) or arr.shape[-1] != size:
        raise InputError(
            name,
            f"shape ({label},) or (batch, {label}) with {label} = {size}",
            f"shape {arr.shape}",
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(name, "finite numbers", "NaN or Inf")
    return np.atleast_2d(arr)


def batch_args(qb: np.ndarray, q, others, check):
    """(single, q batch, [other batches]) with a batch of one broadcast against the rest:
    ``others`` are (name, value) pairs, each checked by ``check(name, value)``; ``single``
    when q and all others were single states."""
    rest = []
    for nm, x in others:
        xb = check(nm, x)
        if xb.shape[0] != qb.shape[0]:
            if xb.shape[0] == 1:
                xb = np.broadcast_to(xb, (qb.shape[0], xb.shape[1]))
            elif qb.shape[0] == 1:
                qb = np.broadcast_to(qb, (xb.shape[0], qb.shape[1]))
            else:
                raise InputError(nm, f"batch size {qb.shape[0]}", xb.shape[0])
        rest.append(xb)
    single = np.asarray(q).ndim == 1 and all(np.asarray(x).ndim == 1 for _, x in others)
    return single, qb, rest


def frame_of(chain: Chain, frame: str):
    """The :class:`bgcrane.io.chain.Frame` of a link name, or an InputError listing the names."""
    try:
        return chain.frames[frame]
    except KeyError:
        raise InputError("frame", f"one of {sorted(chain.frames)}", repr(frame)) from None


def random_joints(chain: Chain, rng: np.random.Generator, size: int) -> np.ndarray:
    """Random joint coordinates, shape (size, n): angles uniform in [−π, π], prismatic
    joints in [−1, 1] m."""
    q = rng.uniform(-np.pi, np.pi, (size, chain.dof))
    for i, j in enumerate(chain.joints):
        if not j.is_revolute:
            q[:, i] = rng.uniform(-1.0, 1.0, size)
    return q


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product, shape (batch, n); the same arithmetic for any batch."""
    return (m @ v[..., None])[..., 0]


def _sym_from_upper(g: np.ndarray) -> np.ndarray:
    """The symmetric matrices whose upper triangles are those of g, shape (batch, n, n)."""
    return np.triu(g) + np.swapaxes(np.triu(g, 1), 1, 2)


def _solve_spd(m: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve M x = rhs for a batch of SPD matrices, with a clear error when M is singular."""
    try:
        return np.linalg.solve(m, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise NumericalError("the mass matrix is singular") from None


def load_model(path: str | Path, *, name: str | None = None, tip_frame: str | None = None) -> Model:
    """Load a URDF file into a :class:`Model` (see :func:`bgcrane.load` for shipped names)."""
    return Model(load_chain(path), name=name, tip_frame=tip_frame)
