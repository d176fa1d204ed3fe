"""Native Lagrange dynamics of a kinematic tree (a serial chain, or branches): M(q), analytic
dM/dq, Christoffel C, g, energies, forward and inverse dynamics, the IC-field form.

:class:`Model` is one class; two of its jobs are mixins in their own modules: where things
are (frames, Jacobians: :class:`bgcrane.rigid.kinematics.TreeKinematics`) and the terms of a
moving base (Newton-Euler in the root frame: :class:`bgcrane.rigid.moving_base.MovingBaseTerms`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.errors import InputError, ModelStructureError, NumericalError
from bgcrane.io.chain import Chain
from bgcrane.io.urdf import load_chain
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.spatial import crf, crm
from bgcrane.rigid.kernels import ModelKernels
from bgcrane.rigid.kinematics import Kinematics, TreeKinematics, _mv, ancestry, subtree_sums
from bgcrane.rigid.moving_base import MovingBaseTerms

__all__ = [
    "KERNEL_BATCH",
    "STANDARD_GRAVITY_M_S2",
    "Model",
    "RobotDescription",
    "load_model",
]

#: Standard gravity [m/s^2], acting along -z as in Pinocchio.
STANDARD_GRAVITY_M_S2 = 9.81
#: Doubles one batch of ∂M/∂q may hold (256 MB): a larger batch of a large tree is taken in
#: chunks (a 64-joint tree: 128 states at a time), with the same results.
DM_DOUBLES = 2**25
#: Batches of at least this many states run :meth:`Model.kernels` (compiled; below it the
#: reference path's numpy calls cost less than a thread split).
KERNEL_BATCH = 2048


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


class Model(TreeKinematics, MovingBaseTerms, RobotDescription):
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
    (:func:`bgcrane.rigid.joint_space.coriolis_matrix`) and a sparse Lᵀ D L solve, within 1.1e-13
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
        construction: :func:`bgcrane.rigid.joint_space.coriolis_matrix`, O(n²) in link frames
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
            return self._out(single, fast.gravity_torque(qb))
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
            return self._out(single, fast.nonlinear_effects(qb, vb))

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


def random_joints(chain: Chain, rng: np.random.Generator, size: int) -> np.ndarray:
    """Random joint coordinates, shape (size, n): angles uniform in [−π, π], prismatic
    joints in [−1, 1] m."""
    q = rng.uniform(-np.pi, np.pi, (size, chain.dof))
    for i, j in enumerate(chain.joints):
        if not j.is_revolute:
            q[:, i] = rng.uniform(-1.0, 1.0, size)
    return q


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
