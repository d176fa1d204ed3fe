"""The crane's batched right-hand side, one source for the numpy and the compiled paths.

:class:`CraneEquations`: the right-hand side of :class:`bgcrane.crane.system.CraneSystem`
(crane, lifting wire, ball payload, cylinders, slew motor, joint damping) for a batch of
states, :meth:`CraneEquations._rhs`, evaluated by numpy over the whole batch or traced once
into straight-line scalar source (:mod:`bgcrane.numerics.codegen`, constants written exactly
by ``repr``, :meth:`CraneEquations.kernel_source`) that
:class:`bgcrane.crane.rollout.CraneRollout` compiles with its RK4 loop. The numpy path runs
the arm's terms as the same traced, folded operations
(:func:`bgcrane.numerics.codegen.folded`); its arrays are component-major (one contiguous row
per quantity), its constants arrays of the batch's length, and cos and sin come from
t = tan(θ/2) (numpy's float64 ``tan`` is vectorized, its ``cos`` and ``sin`` are not).

The arm's dynamics come from :mod:`bgcrane.rigid.newton_euler` (Newton-Euler for C q̇ + g, the
composite-rigid-body algorithm for M, its sparse Lᵀ D L solve), the generic source every
model's kernels use; the tests (``tests/test_fast_paths.py``) hold the right-hand side to
``CraneSystem.acceleration`` (the closed form).
"""

from __future__ import annotations

import numpy as np

from bgcrane.crane.cylinders import planar_triangle, triangle_arm
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError
from bgcrane.laws.wire import tension as wire_tension
from bgcrane.numerics import codegen, emit
from bgcrane.rigid import closed_form as cf
from bgcrane.rigid.joint_space import mass_matrix, solve_mass_matrix
from bgcrane.rigid.newton_euler import bias, link_constants

__all__ = ["CraneEquations"]

_ZERO3 = (0.0, 0.0, 0.0)


class _Constants:
    """Named constants; :meth:`filled` turns every number into an array of one length.

    numpy multiplies two arrays of a few hundred numbers faster than a Python float and an
    array (the scalar is converted on every call), so the rollout's kernels take their
    constants as arrays the length of the batch; the static path keeps floats.
    """

    def filled(self, n: int):
        """A copy with each float an array of shape (n,) (nested constants too)."""
        out = object.__new__(type(self))
        for key, value in vars(self).items():
            if isinstance(value, float):
                value = np.full(n, value)
            elif isinstance(value, _Constants):
                value = value.filled(n)
            elif isinstance(value, tuple) and value and isinstance(value[0], _Constants):
                value = tuple(c.filled(n) for c in value)
            out.__dict__[key] = value
        return out


def _cos_sin(theta: np.ndarray, half, one, *, tan=np.tan) -> tuple[np.ndarray, np.ndarray]:
    """(cos θ, sin θ) from t = tan(θ/2): c = (1 − t²)/(1 + t²), s = 2t/(1 + t²).

    numpy's float64 ``tan`` is vectorized (SIMD) where ``cos`` and ``sin`` are not, which makes
    this several times faster; both results are within 3e-16 of ``cos``/``sin`` (checked in
    the tests over |θ| ≤ 100 rad, and at θ = ±π where t is 1.6e16 and t² still finite).
    ``half`` and ``one`` are 0.5 and 1, as floats or as arrays shaped like θ (numpy broadcasts
    slowly, so the rollout passes full arrays). ``tan`` is the function to use (numpy's, or
    a tracer's for the compiled path).
    """
    t = tan(half * theta)
    t2 = t * t
    inv = one / (one + t2)
    return (one - t2) * inv, (t + t) * inv


class CraneEquations:
    """The equations of :class:`bgcrane.crane.rollout.CraneRollout` (its base class): the
    constants read from a :class:`bgcrane.crane.system.CraneSystem`, the batched right-hand
    side :meth:`_rhs` and its traced source (:meth:`kernel_source`).

    Args:
        system: the system (default: the shipped crane with the ``'smooth_cable'`` wire).
        payload: include the wire and payload (n = 6), or not (n = 3).

    Raises:
        InputError: the crane does not fit the closed form, or its sheave is off the jib axis.
    """

    nu = 3

    def __init__(self, system=None, *, payload: bool = True):
        if system is None:
            system = CraneSystem(wire_semantics="smooth_cable")
        self.system = system
        self.payload = bool(payload)
        self.n = 6 if self.payload else 3
        chain = system.model.chain
        params = cf.crane_params(chain)  # the crane must fit the closed form (sheave, tip)
        self._params = params
        self._links = link_constants(chain)
        self._accel0 = tuple(-float(x) for x in system.gravity_m_s2)
        self._fold_arm()
        k = _Constants()
        k.l1, k.one = float(params.l1), 1.0
        eq = system.equipment
        self._motor = system.model.joint_names.index(eq.slew_motor.joint)
        # The cylinders' triangles (L² = a² + b² − 2ab cos θ', T = ab sin θ' / L): their
        # moment arms by cylinders.triangle_arm, the formula CraneSystem's transformer uses.
        tris = [planar_triangle(chain, cyl) for cyl in eq.cylinders.values()]
        self._tris = tuple(tris)
        self._cyl_joints = tuple(t.joint_index for t in tris)
        k.damping = tuple(float(d) for d in system.damping_n_m_s)
        k.d1, k.d2, k.d3 = k.damping
        k.h = float(params.h)
        self._l1 = k.l1
        self._h = k.h
        k.l2 = self._sheave_on_jib_axis(system)
        self._law = system.wire_semantics
        k.stiffness = float(system.stiffness_n_m)
        k.wire_damping = float(system.damping_n_s_m)
        k.rest = float(system.rest_length_m)
        k.inv_mass = 1.0 / float(system.mass_kg)
        k.gx, k.gy, k.gz = (float(x) for x in system.gravity_m_s2)
        k.zero = 0.0
        self._k = k
        self._filled: dict[int, _Constants] = {}

    def _constants(self, batch: int) -> _Constants:
        """The constants as arrays of the batch's length (cached per length)."""
        k = self._filled.get(batch)
        if k is None:
            if len(self._filled) > 8:
                self._filled.clear()
            k = self._filled[batch] = self._k.filled(batch)
            k.half3, k.one3 = np.full((3, batch), 0.5), np.ones((3, batch))
        return k

    def _sheave_on_jib_axis(self, system) -> float:
        """l2, the sheave's distance along the jib axis, checked at random angles [m]."""
        pos0, _ = system.tip(np.zeros(3))
        l2 = float(pos0[0]) - self._l1
        rng = np.random.default_rng(0)
        for theta in rng.uniform(-np.pi, np.pi, (4, 3)):
            pos, _ = system.tip(theta)
            c1, s1, c2, s2 = np.cos(theta[0]), np.sin(theta[0]), np.cos(theta[1]), np.sin(theta[1])
            t23 = theta[1] + theta[2]
            rho = self._l1 * c2 + l2 * np.cos(t23)
            mine = np.array([rho * c1, rho * s1, self._h + self._l1 * s2 + l2 * np.sin(t23)])
            if np.max(np.abs(mine - pos)) > 1e-9 * (1.0 + np.max(np.abs(pos))):
                raise InputError(
                    "system", "a crane whose sheave lies on the jib axis", system.equipment.wire
                )
        return l2

    # ------------------------------------------------------------------ right-hand side
    def _fold_arm(self) -> None:
        """The numpy path's arm terms: :meth:`_arm_bias` and :meth:`_arm_accel` traced and
        folded (:func:`bgcrane.numerics.codegen.folded`), the operations the compiled kernel runs,
        not newton_euler itself on arrays (which multiplies by every structural zero)."""
        names = ("c1", "s1", "c2", "s2", "c3", "s3")
        self._arm = (
            codegen.folded(self._arm_bias, (*names, "d1", "d2", "d3"), label="arm_bias"),
            codegen.folded(self._arm_accel, (*names, "tau1", "tau2", "tau3"), label="arm_accel"),
        )

    def _arm_bias(self, c1, s1, c2, s2, c3, s3, d1, d2, d3) -> list:
        """C(θ, θ̇) θ̇ + g(θ) of the arm [N m] by Newton-Euler
        (:func:`bgcrane.rigid.newton_euler.bias` on the URDF's links, the generic source every
        model's kernels use), from the joints' cos and sin and rates [rad/s]."""
        joints = ((c1, s1), (c2, s2), (c3, s3))
        return bias(self._links, joints, [d1, d2, d3], _ZERO3, _ZERO3, self._accel0)

    def _arm_accel(self, c1, s1, c2, s2, c3, s3, tau1, tau2, tau3) -> list:
        """θ̈ = M(θ)⁻¹ τ [rad/s²]: M by the composite-rigid-body algorithm, solved by its
        sparse Lᵀ D L (:mod:`bgcrane.rigid.newton_euler`), from cos, sin and the net efforts [N
        m]."""
        joints = ((c1, s1), (c2, s2), (c3, s3))
        return solve_mass_matrix(mass_matrix(self._links, joints), [tau1, tau2, tau3])

    def _accel(self, q, v, u, out):
        """q̈ into ``out``; q, v, out shape (n, batch) component-major, u (3, batch) or None."""
        return self._rhs(self._constants(q.shape[1]), np, q, v, u, out)

    def _rhs(self, k, ops, q, v, u, out, aux=None):
        """The right-hand side, elementwise: q̈ into ``out[0] ... out[n - 1]``.

        The one source of the rollout's equations, for both backends. The numpy path calls it
        with ``ops = numpy``, q, v, out component-major arrays (n, batch), u (3, batch) or
        None, and ``k`` the constants as arrays of the batch's length; the compiled path
        traces it once with :data:`bgcrane.numerics.codegen.TRACE_OPS`, q, v, u as
        :class:`bgcrane.numerics.codegen.Vec` of tracers and ``k`` the constants as floats, into the
        scalar source numba compiles (:meth:`kernel_source`). So it may only do arithmetic,
        compare, index rows, and call ``ops.tan``, ``sqrt``, ``maximum``, ``where``,
        ``subtract``, ``multiply``, ``divide``; its branches depend on the system, not on
        the state.

        M, C q̇ and g come from :mod:`bgcrane.rigid.newton_euler` (:meth:`_arm_bias`,
        :meth:`_arm_accel`); the tip, wire and cylinder terms
        are the batched form of ``CraneSystem.tip``, ``wire_state`` and ``transformer``, held
        to ``CraneSystem.acceleration`` within 1e-12 by the tests.

        ``aux``, a dict or None: filled with the outputs of an exported FMU, from the same
        expressions: ``tension`` [N], ``tip`` (3) [m], ``actuator_rates`` (the slew rate
        [rad/s] and each cylinder's dL/dt [m/s]); with the payload also the wire's
        ``stretch`` max(0, l − l₀) [m] and ``rate`` l̇ [m/s].
        """
        trig_c, trig_s = _cos_sin(q[:3], k.half3, k.one3, tan=ops.tan)
        c1, c2, c3 = trig_c
        s1, s2, s3 = trig_s
        c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
        d1, d2, d3 = v[0], v[1], v[2]
        trig = (c1, s1, c2, s2, c3, s3)
        arm_bias, arm_accel = self._arm if ops is np else (self._arm_bias, self._arm_accel)
        # τ = T u + Jᵀ F e − C q̇ − g − D q̇, collected as h = (C q̇ + g + D q̇) − Jᵀ F e, so
        # that τ = T u − h; C q̇ + g by Newton-Euler (the generic source, as every model's).
        h1, h2, h3 = arm_bias(*trig, d1, d2, d3)
        damping = self._k.damping
        if damping[0] != 0.0:
            h1 = h1 + k.d1 * d1
        if damping[1] != 0.0:
            h2 = h2 + k.d2 * d2
        if damping[2] != 0.0:
            h3 = h3 + k.d3 * d3
        drive = [None, None, None]  # T u, by joint
        if (u is not None or aux is not None) and self._cyl_joints:
            # dL/dθ of each cylinder by the triangle's one formula (cylinders.triangle_arm, as
            # CraneSystem's transformer), on the joint's cos and sin rows or tracers
            arm = [
                triangle_arm(tri, trig_c[j], trig_s[j], ops.sqrt)
                for tri, j in zip(self._tris, self._cyl_joints, strict=True)
            ]
        if aux is not None:
            aux["actuator_rates"] = [v[self._motor]] + [
                arm[i] * v[j] for i, j in enumerate(self._cyl_joints)
            ]
        if u is not None:
            drive[self._motor] = u[0]
            if self._cyl_joints:
                forces = [arm[i] * u[1 + i] for i in range(len(self._cyl_joints))]
                for i, j in enumerate(self._cyl_joints):
                    drive[j] = forces[i] if drive[j] is None else drive[j] + forces[i]
        if self.payload:
            l2s23, l2c23 = k.l2 * s23, k.l2 * c23
            rho = k.l1 * c2 + l2c23
            up = k.l1 * s2 + l2s23
            px, py = rho * c1, rho * s1
            dx, dy, dz = q[3] - px, q[4] - py, (q[5] - k.h) - up
            length = ops.sqrt(dx * dx + dy * dy + dz * dz)
            inv_l = k.one / length
            # Payload velocity relative to the tip, v_x − J θ̇ (with ρ̇ = −w).
            w = up * d2 + l2s23 * d3
            rx = (v[3] + py * d1) + c1 * w
            ry = (v[4] - px * d1) + s1 * w
            rz = v[5] - (rho * d2 + l2c23 * d3)
            rate = (dx * rx + dy * ry + dz * rz) * inv_l
            stretch = ops.maximum(length - k.rest, k.zero)
            tension = wire_tension(stretch, rate, k.stiffness, k.wire_damping, self._law, ops)
            if aux is not None:
                aux["tension"], aux["tip"] = tension, [px, py, k.h + up]
                aux["stretch"], aux["rate"] = stretch, rate
            sc = tension * inv_l  # F e = sc d
            fx, fy, fz = sc * dx, sc * dy, sc * dz
            fr = c1 * fx + s1 * fy  # radial component
            h1 = h1 - (px * fy - py * fx)
            h2 = h2 - (rho * fz - up * fr)
            h3 = h3 - (l2c23 * fz - l2s23 * fr)
            ops.subtract(k.gx, k.inv_mass * fx, out=out[3])
            ops.subtract(k.gy, k.inv_mass * fy, out=out[4])
            ops.subtract(k.gz, k.inv_mass * fz, out=out[5])
        tau1, tau2, tau3 = (
            -h if f is None else f - h for f, h in zip(drive, (h1, h2, h3), strict=True)
        )
        acc = arm_accel(*trig, tau1, tau2, tau3)
        for i in range(3):
            ops.multiply(acc[i], k.one, out=out[i])  # exact: stored in the caller's row
        return out

    # ------------------------------------------------------------------ compiled kernel
    def _trace_constants(self) -> _Constants:
        """The constants for tracing: floats (written into the source by ``repr``)."""
        k = object.__new__(_Constants)
        k.__dict__.update(vars(self._k))
        k.half3, k.one3 = 0.5, 1.0
        return k

    def traced_acceleration(self, q, v, u=None, aux=None) -> list:
        """q̈ (n values) as traced operations, from :meth:`_rhs`: for a kernel that embeds
        the crane's equations in a larger system (the hydraulic drive's).

        Args:
            q, v: n traced coordinates and velocities each (:class:`bgcrane.numerics.codegen.Var`).
            u: the nu efforts (traced values or numbers), or None.
            aux: a dict for :meth:`_rhs`'s auxiliary outputs, or None.
        """
        out = codegen.Outputs(self.n)
        uv = None if u is None else codegen.Vec(u)
        self._rhs(
            self._trace_constants(), codegen.TRACE_OPS, codegen.Vec(q), codegen.Vec(v), uv, out,
            aux,
        )  # fmt: skip
        return out.values()

    def kernel_source(self, *, control: bool = True) -> str:
        """Python source of the compiled backend's module: :meth:`_rhs` traced into scalar
        code (``rhs``), and the loops of :func:`bgcrane.numerics.emit.rk4_module_source`.

        Args:
            control: whether the right-hand side takes the efforts (T(θ) u evaluated) or
                none are applied.
        """
        trace = codegen.Trace()
        q = codegen.Vec(trace.var(f"q{i}") for i in range(self.n))
        v = codegen.Vec(trace.var(f"v{i}") for i in range(self.n))
        u = codegen.Vec(trace.var(f"u{i}") for i in range(self.nu)) if control else None
        out = codegen.Outputs(self.n)
        self._rhs(self._trace_constants(), codegen.TRACE_OPS, q, v, u, out)
        return emit.rk4_module_source(
            trace.lines, out.values(), n=self.n, nu=self.nu, control=control
        )
