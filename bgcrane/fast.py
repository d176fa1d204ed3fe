"""Fast batched paths of the crane: its M, C q̇, g over many states, and RK4 rollouts with the
wire and payload.

The arm's dynamics come from the generic source every model's kernels use,
:mod:`bgcrane.newton_euler` (Newton-Euler for C q̇ + g, the composite-rigid-body algorithm for
M, its sparse Lᵀ D L solve), not from a re-expression of the crane's closed form; the closed
form (:func:`bgcrane.closed_form.crane_dynamics`, the seed's Lagrange derivation) is what
the tests hold them to, a derivation of its own.

* :func:`crane_static_terms`: M (batch, 3, 3), C q̇ (batch, 3), g (batch, 3) for a batch of
  states: the generated kernels (:class:`bgcrane.kernels.ModelKernels`) of the crane's chain
  (:func:`bgcrane.closed_form.crane_chain` of its parameters).
* :class:`CraneRollout`: the right-hand side of :class:`bgcrane.crane_system.CraneSystem`
  (crane, lifting wire, ball payload, cylinders, slew motor, joint damping) for a batch of
  states, and fixed-step RK4 rollouts of it with MuJoCo's ``mj_RungeKutta`` semantics
  (controls held over each step), the arithmetic of :func:`bgcrane.integrators.rk4_step`.
  Two backends evaluate the same source, :meth:`CraneRollout._rhs`: numpy over the whole
  batch, or, with numba installed (the ``jit`` extra), a compiled kernel: ``_rhs`` is
  traced once into straight-line scalar source (:mod:`bgcrane.codegen`, constants written
  exactly by ``repr``), which numba compiles with IEEE semantics together with the RK4 loop,
  one state at a time, the batch shared by threads (the loop releases the GIL). The numpy
  path runs the arm's terms as the same traced, folded operations
  (:func:`bgcrane.codegen.folded`); its arrays are component-major (one contiguous row per
  quantity), its constants arrays of the batch's length, and cos and sin come from
  t = tan(θ/2) (numpy's float64 ``tan`` is vectorized, its ``cos`` and ``sin`` are not).

The tests (``tests/test_fast_paths.py``) check both against the reference paths: the static
terms against ``closed_form.crane_dynamics`` and the generic :class:`bgcrane.Model`, the
right-hand side against ``CraneSystem.acceleration`` (the closed form, whose tip and wire
formulas the rollout evaluates in batched form), and rollouts against
``integrators.integrate`` and MuJoCo.
"""

from __future__ import annotations

import functools
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import closed_form as cf
from . import codegen
from .cylinders import planar_triangle
from .errors import InputError, NumericalError
from .newton_euler import bias, link_constants, mass_matrix, solve_mass_matrix
from .wire import tension as wire_tension

__all__ = ["BACKENDS", "CraneRollout", "StaticTerms", "crane_static_terms"]

_ZERO3 = (0.0, 0.0, 0.0)

#: Backends of :class:`CraneRollout`.
BACKENDS = ("auto", "numba", "numpy")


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


@dataclass(frozen=True)
class StaticTerms:
    """The crane's static terms at a batch of states.

    Attributes:
        M: mass matrix [kg m²], shape (batch, 3, 3).
        Cv: Coriolis and centrifugal torques C(q, q̇) q̇ [N m], shape (batch, 3).
        g: generalized gravity [N m], shape (batch, 3).
    """

    M: np.ndarray
    Cv: np.ndarray
    g: np.ndarray


def _states(name: str, x, n: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != n:
        raise InputError(name, f"shape ({n},) or (batch, {n})", f"shape {arr.shape}")
    return np.atleast_2d(arr)


def crane_static_terms(params: cf.CraneParams, q, v, *, chunk: int | None = None) -> StaticTerms:
    """M, C q̇ and g of the crane at a batch of states, fast: the generated kernels of the
    general path (:class:`bgcrane.kernels.ModelKernels` of
    :func:`bgcrane.closed_form.crane_chain`, ``static_terms``), so that every robot and the
    crane share one source, :mod:`bgcrane.newton_euler`.

    Equal to the seed's closed form ``closed_form.crane_dynamics(params, q, v)``'s ``M``,
    ``C @ v`` and ``g`` up to round-off (the tests bound the difference by 1e-13 of the
    largest entry), and to ``bgcrane.load("crane")``'s reference path alike.

    Args:
        params: from :func:`bgcrane.closed_form.crane_params`.
        q: joint angles (slew, luff, knuckle) [rad], shape (batch, 3) or (3,).
        v: joint rates [rad/s], same shape.
        chunk: states per kernel call (None: the whole batch in one call, split over the
            threads).

    Returns:
        :class:`StaticTerms` with a leading batch dimension (1 for a single state).

    Raises:
        InputError: bad shapes or chunk.
    """
    qb, vb = _states("q", q, 3), _states("v", v, 3)
    if qb.shape != vb.shape:
        raise InputError("v", f"shape {qb.shape} like q", f"shape {vb.shape}")
    if chunk is not None and int(chunk) < 1:
        raise InputError("chunk", "a positive number of states, or None", chunk)
    kern = _crane_kernels(params)
    n = qb.shape[0]
    if chunk is None or int(chunk) >= n:
        return StaticTerms(*kern.static_terms(qb, vb))
    parts = [kern.static_terms(qb[lo : lo + int(chunk)], vb[lo : lo + int(chunk)])
             for lo in range(0, n, int(chunk))]  # fmt: skip
    return StaticTerms(*(np.concatenate(p) for p in zip(*parts, strict=True)))


@functools.lru_cache(maxsize=8)
def _crane_kernels(params: cf.CraneParams):
    """The generated kernels of the crane of ``params`` (built once per parameters)."""
    from .kernels import ModelKernels
    from .model import Model

    return ModelKernels(Model(cf.crane_chain(params)))


def _cos_sin_off(tri) -> tuple[float, float]:
    return float(np.cos(tri.offset_rad)), float(np.sin(tri.offset_rad))


class CraneRollout:
    """Batched right-hand side and RK4 rollouts of the crane with its wire and payload.

    The equations are those of :class:`bgcrane.crane_system.CraneSystem` (read from the given
    system: wire stiffness, damping, rest length and semantics, payload mass, joint damping,
    cylinder triangles, slew motor):

        M(θ) θ̈ + C θ̇ + g(θ) + D θ̇ = T(θ) u + Jᵀ F e,    m ẍ = m g⃗ − F e,

    or, with ``payload=False``, the bare three-joint crane M θ̈ + C θ̇ + g + D θ̇ = T(θ) u (the
    MJCF without its payload body and wire). M, C θ̇ and g are the generic Newton-Euler and
    composite-rigid-body terms of the URDF's links (:meth:`_arm_bias`, :meth:`_arm_accel`),
    the crane's closed form checking them.

    The sheave must lie on the jib axis (as in the shipped crane) so that its position has the
    closed form p = (ρ c1, ρ s1, h + l1 s2 + l2 s23), ρ = l1 c2 + l2 c23.

    Args:
        system: a :class:`bgcrane.crane_system.CraneSystem` (default: the shipped crane with
            the ``'smooth_cable'`` wire, MuJoCo >= 4.1's cable law).
        payload: include the wire and payload (coordinates (θ, x), n = 6), or not (n = 3).
        backend: ``"numba"`` (the right-hand side traced from :meth:`_rhs` into scalar source,
            :meth:`kernel_source`, compiled by numba with a fixed-step RK4 loop; needs numba,
            the ``jit`` extra), ``"numpy"`` (the batch at once, component-major arrays; no
            compiler) or ``"auto"`` (numba if it imports, else numpy).

    Attributes:
        n: number of coordinates (6 or 3). nu: 3 (slew torque [N m], cylinder forces [N]).
        system: the system the parameters were read from.
        backend: ``"numba"`` or ``"numpy"``, the one in use.
        compile_seconds: wall time this object spent waiting for numba compiles [s] (0 when
            the kernels were compiled before in this process, or with numpy).

    Raises:
        InputError: the crane does not fit the closed form, or its sheave is off the jib axis;
            an unknown backend, or ``"numba"`` without numba installed.
    """

    nu = 3

    def __init__(self, system=None, *, payload: bool = True, backend: str = "auto"):
        backend = codegen.resolve_backend(backend, BACKENDS, "numpy")
        self.backend = backend
        self.compile_seconds = 0.0
        self._kernels: dict[bool, codegen.CompiledModule] = {}
        if system is None:
            from .crane_system import CraneSystem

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
        # The cylinders' triangles (L² = a² + b² − 2ab cos θ', T = ab sin θ' / L), stacked:
        # one row per cylinder, computed together.
        tris = [planar_triangle(chain, cyl) for cyl in eq.cylinders.values()]
        joints = [t.joint_index for t in tris]
        self._cyl_joints = tuple(joints)
        contiguous = joints == list(range(joints[0], joints[0] + len(joints))) if joints else True
        self._cyl_rows = slice(joints[0], joints[0] + len(joints)) if contiguous else joints
        self._cyl_table = np.array(
            [
                (t.a_m**2 + t.b_m**2, 2.0 * t.a_m * t.b_m, t.a_m * t.b_m, *_cos_sin_off(t))
                for t in tris
            ]
        ).reshape(len(tris), 5)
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
            rows = [np.repeat(col[:, None], batch, axis=1) for col in self._cyl_table.T]
            k.cyl_a2b2, k.cyl_two_ab, k.cyl_ab, k.cyl_c_off, k.cyl_s_off = rows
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
        folded (:func:`bgcrane.codegen.folded`), the operations the compiled kernel runs,
        not newton_euler itself on arrays (which multiplies by every structural zero)."""
        names = ("c1", "s1", "c2", "s2", "c3", "s3")
        self._arm = (
            codegen.folded(self._arm_bias, (*names, "d1", "d2", "d3"), label="arm_bias"),
            codegen.folded(self._arm_accel, (*names, "tau1", "tau2", "tau3"), label="arm_accel"),
        )

    def _arm_bias(self, c1, s1, c2, s2, c3, s3, d1, d2, d3) -> list:
        """C(θ, θ̇) θ̇ + g(θ) of the arm [N m] by Newton-Euler (:func:`bgcrane.newton_euler.bias`
        on the URDF's links, the generic source every model's kernels use), from the joints'
        cos and sin and rates [rad/s]."""
        joints = ((c1, s1), (c2, s2), (c3, s3))
        return bias(self._links, joints, [d1, d2, d3], _ZERO3, _ZERO3, self._accel0)

    def _arm_accel(self, c1, s1, c2, s2, c3, s3, tau1, tau2, tau3) -> list:
        """θ̈ = M(θ)⁻¹ τ [rad/s²]: M by the composite-rigid-body algorithm, solved by its
        sparse Lᵀ D L (:mod:`bgcrane.newton_euler`), from cos, sin and the net efforts [N m]."""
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
        traces it once with :data:`bgcrane.codegen.TRACE_OPS`, q, v, u as
        :class:`bgcrane.codegen.Vec` of tracers and ``k`` the constants as floats, into the
        scalar source numba compiles (:meth:`kernel_source`). So it may only do arithmetic,
        compare, index rows, and call ``ops.tan``, ``sqrt``, ``maximum``, ``where``,
        ``subtract``, ``multiply``, ``divide``; its branches depend on the system, not on
        the state.

        M, C q̇ and g come from :mod:`bgcrane.newton_euler` (:meth:`_arm_bias`,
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
            cj, sj = trig_c[self._cyl_rows], trig_s[self._cyl_rows]
            cos_t = cj * k.cyl_c_off - sj * k.cyl_s_off  # cos(θ + θ'₀), (ncyl, batch)
            sin_t = sj * k.cyl_c_off + cj * k.cyl_s_off
            arm = k.cyl_ab * sin_t / ops.sqrt(k.cyl_a2b2 - k.cyl_two_ab * cos_t)  # dL/dθ
        if aux is not None:
            aux["actuator_rates"] = [v[self._motor]] + [
                arm[i] * v[j] for i, j in enumerate(self._cyl_joints)
            ]
        if u is not None:
            drive[self._motor] = u[0]
            if self._cyl_joints:
                forces = arm * u[1 : 1 + len(self._cyl_joints)]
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

    def _batch(self, name, x, batch=None) -> np.ndarray:
        arr = np.asarray(x, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.n:
            raise InputError(name, f"shape ({self.n},) or (batch, {self.n})", f"shape {arr.shape}")
        arr = np.atleast_2d(arr)
        if batch is not None and arr.shape[0] != batch:
            raise InputError(name, f"batch size {batch}", arr.shape[0])
        return arr

    def _control_rows(self, control, batch: int, steps: int):
        """None, or (u (batch, 1, 3) held for every step) or (u (batch, steps, 3), per step);
        C-contiguous, with a flag telling which."""
        if control is None:
            return None, False
        u = np.asarray(control, dtype=float)
        if u.shape in ((self.nu,), (batch, self.nu)):
            held = np.broadcast_to(u, (batch, self.nu))[:, None, :]
            return np.array(held, order="C"), False
        if u.shape == (batch, steps, self.nu):
            return np.require(u, requirements=["C_CONTIGUOUS", "WRITEABLE"]), True
        raise InputError(
            "control",
            f"shape ({self.nu},), ({batch}, {self.nu}) or ({batch}, {steps}, {self.nu})",
            f"shape {u.shape}",
        )

    def _controls(self, control, batch: int, steps: int):
        """None, or (u (3, batch) held for every step) or (u (steps, 3, batch), per step)."""
        u, per_step = self._control_rows(control, batch, steps)
        if u is None:
            return None, False
        if per_step:
            return np.ascontiguousarray(np.transpose(u, (1, 2, 0))), True
        return np.ascontiguousarray(u[:, 0].T), False

    # ------------------------------------------------------------------ compiled kernel
    def _trace_constants(self) -> _Constants:
        """The constants for tracing: floats (written into the source by ``repr``), the
        stacked cylinder rows as :class:`bgcrane.codegen.Vec` of floats."""
        k = object.__new__(_Constants)
        k.__dict__.update(vars(self._k))
        k.half3, k.one3 = 0.5, 1.0
        cols = [codegen.Vec(float(x) for x in col) for col in self._cyl_table.T]
        k.cyl_a2b2, k.cyl_two_ab, k.cyl_ab, k.cyl_c_off, k.cyl_s_off = cols
        return k

    def traced_acceleration(self, q, v, u=None, aux=None) -> list:
        """q̈ (n values) as traced operations, from :meth:`_rhs`: for a kernel that embeds
        the crane's equations in a larger system (the hydraulic drive's).

        Args:
            q, v: n traced coordinates and velocities each (:class:`bgcrane.codegen.Var`).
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
        code (``rhs``), and the loops of :func:`bgcrane.codegen.rk4_module_source`.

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
        return codegen.rk4_module_source(
            trace.lines, out.values(), n=self.n, nu=self.nu, control=control
        )

    def _kernel(self, control: bool, name: str):
        """The compiled loop ``name`` (``"accel"`` or ``"rollout"``) of :meth:`kernel_source`,
        compiled on first use in this process (the time added to :attr:`compile_seconds`)."""
        module = self._kernels.get(control)
        if module is None:
            module = self._kernels[control] = codegen.compile_module(
                self.kernel_source(control=control)
            )
        fn, seconds = module.function(name)
        self.compile_seconds += seconds
        return fn

    def compile(self, *, control: bool = True, names=("rollout",)) -> float:
        """Compile the kernels now (else the first call does); the compile time [s] (0 if this
        process compiled them before, or with the numpy backend).

        Args:
            control: the kernel with efforts (True) or without (False).
            names: which loops: ``"rollout"``, ``"accel"``.
        """
        if self.backend != "numba":
            return 0.0
        before = self.compile_seconds
        for name in names:
            self._kernel(control, name)
        return self.compile_seconds - before

    def acceleration(self, q, v, u=None) -> np.ndarray:
        """q̈ at a batch of states.

        Args:
            q: coordinates (θ [rad], payload centre x [m] if ``payload``), shape (batch, n)
                or (n,).
            v: velocities [rad/s, m/s], same shape.
            u: efforts (slew torque [N m], boom and jib cylinder forces [N]), shape
                (batch, 3) or (3,); None applies none.

        Returns:
            q̈, shape (batch, n) (or (n,) for a single state).
        """
        single = np.asarray(q).ndim == 1
        qb = self._batch("q", q)
        vb = self._batch("v", v, qb.shape[0])
        if self.backend == "numba":
            ub, _ = self._control_rows(u, qb.shape[0], 1)
            out = np.empty((qb.shape[0], self.n))
            control = ub is not None
            u2 = ub[:, 0] if control else np.zeros((qb.shape[0], self.nu))
            self._kernel(control, "accel")(
                np.ascontiguousarray(qb), np.ascontiguousarray(vb), u2, out
            )
            return out[0] if single else out
        ub, _ = self._controls(u, qb.shape[0], 1)
        out = np.empty((self.n, qb.shape[0]))
        self._accel(np.ascontiguousarray(qb.T), np.ascontiguousarray(vb.T), ub, out)
        return out[:, 0] if single else out.T.copy()

    # ------------------------------------------------------------------ rollouts
    def rollout(
        self,
        q0,
        v0,
        *,
        dt: float,
        steps: int,
        control=None,
        record: bool = True,
        threads: int | None = None,
    ) -> dict[str, object]:
        """Fixed-step RK4 from a batch of initial states, controls held over each step.

        Each step is :func:`bgcrane.integrators.rk4_step` (MuJoCo's ``mj_RungeKutta``: c = (0,
        ½, ½, 1), b = (⅙, ⅓, ⅓, ⅙), ``ctrl`` constant over the step) on every state, in the
        same order of operations with either backend.

        Args:
            q0, v0: initial states, shape (batch, n) or (n,).
            dt: step [s].
            steps: number of steps.
            control: None (no effort), efforts held for the whole run, shape (3,) or
                (batch, 3), or one row per step as ``mujoco.rollout``'s ``control``, shape
                (batch, steps, 3).
            record: keep every state (else only the last).
            threads: with the numba backend, the threads sharing the batch (each a contiguous
                part of it; the compiled loop releases the GIL); None: one per available core,
                at most one per state. The result does not depend on it (each state's
                trajectory is computed alone). The numpy backend runs on one: None or 1.

        Returns:
            dict with ``q`` and ``v``, shape (batch, steps + 1, n) if ``record`` else
            (batch, n), ``t`` (steps + 1,) [s] or the end time, ``wall_s`` the wall-clock
            time of the stepping [s] (not counting a first compile, which goes to
            :attr:`compile_seconds`), and ``threads`` the number of threads used.

        Raises:
            InputError: bad shapes, step, count or thread count.
            NumericalError: a state became NaN or Inf.
        """
        if not (dt > 0.0 and np.isfinite(dt)):
            raise InputError("dt", "a positive step [s]", dt)
        if int(steps) != steps or steps < 0:
            raise InputError("steps", "a non-negative integer", steps)
        steps = int(steps)
        qb = self._batch("q0", q0)
        batch = qb.shape[0]
        vb = self._batch("v0", v0, batch)
        nthreads = self._threads(threads, batch)
        if self.backend == "numba":
            u_rows, per_step = self._control_rows(control, batch, steps)
            q, v, wall = self._rollout_numba(qb, vb, u_rows, per_step, dt, steps, record, nthreads)
        else:
            u_all, per_step = self._controls(control, batch, steps)
            q, v, wall = self._rollout_numpy(qb, vb, u_all, per_step, dt, steps, record)
        last = (q[:, -1], v[:, -1]) if record else (q, v)
        if not (np.all(np.isfinite(last[0])) and np.all(np.isfinite(last[1]))):
            bad = -1
            if record:
                finite = np.all(np.isfinite(q), axis=(0, 2)) & np.all(np.isfinite(v), axis=(0, 2))
                bad = int(np.argmin(finite))
            raise NumericalError(
                "the rollout state is not finite",
                time_s=(bad * dt if bad >= 0 else steps * dt),
                state=None,
            )
        return {
            "q": q,
            "v": v,
            "t": np.arange(steps + 1) * dt if record else steps * dt,
            "wall_s": wall,
            "threads": nthreads,
        }

    def _threads(self, threads, batch: int) -> int:
        """The thread count to use (see :meth:`rollout`)."""
        if self.backend != "numba":
            if threads not in (None, 1):
                raise InputError("threads", "None or 1 with the numpy backend", threads)
            return 1
        if threads is None:
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
            return max(1, min(cores or os.cpu_count() or 1, batch))
        if isinstance(threads, bool) or int(threads) != threads or threads < 1:
            raise InputError("threads", "a positive integer or None", threads)
        return max(1, min(int(threads), batch))

    def _rollout_numba(self, qb, vb, u_rows, per_step, dt, steps, record, threads):
        """The compiled rollout: (q, v, wall time [s]), as :meth:`rollout` returns them."""
        n, batch = self.n, qb.shape[0]
        control = u_rows is not None
        loop = self._kernel(control, "rollout")
        if not control:
            u_rows = np.zeros((batch, 1, self.nu))
        y0 = np.ascontiguousarray(np.concatenate([qb, vb], axis=1))
        depth = steps + 1 if record else 1
        q_hist, v_hist = np.empty((batch, depth, n)), np.empty((batch, depth, n))
        y_end = np.empty((batch, 2 * n))
        half, sixth = 0.5 * dt, dt / 6.0
        parts = [p for p in np.array_split(np.arange(batch), threads) if p.size]

        def run(part) -> None:
            s = slice(int(part[0]), int(part[-1]) + 1)
            loop(y0[s], u_rows[s], per_step, half, dt, sixth, steps, record,
                 q_hist[s], v_hist[s], y_end[s])  # fmt: skip

        start = time.perf_counter()
        if len(parts) == 1:
            run(parts[0])
        else:
            with ThreadPoolExecutor(len(parts)) as pool:
                list(pool.map(run, parts))
        wall = time.perf_counter() - start
        if record:
            return q_hist, v_hist, wall
        return y_end[:, :n].copy(), y_end[:, n:].copy(), wall

    def _rollout_numpy(self, qb, vb, u_all, per_step, dt, steps, record):
        """The numpy rollout: (q, v, wall time [s]), as :meth:`rollout` returns them."""
        batch = qb.shape[0]
        n = self.n
        y = np.empty((2 * n, batch))
        y[:n], y[n:] = qb.T, vb.T
        f1, f2, f3, f4 = (np.empty((2 * n, batch)) for _ in range(4))
        y2, y3, y4 = (np.empty((2 * n, batch)) for _ in range(3))
        tmp = np.empty((2 * n, batch))
        hist = np.empty((steps + 1, 2 * n, batch)) if record else None
        if record:
            hist[0] = y
        half, sixth = 0.5 * dt, dt / 6.0
        accel = self._accel
        start = time.perf_counter()
        for step in range(steps):
            u = None if u_all is None else (u_all[step] if per_step else u_all)
            # Stage derivatives f = (v, q̈); the stage states as integrators.rk4_step forms them.
            f1[:n] = y[n:]
            accel(y[:n], y[n:], u, f1[n:])
            np.multiply(f1, half, out=tmp)
            np.add(y, tmp, out=y2)
            f2[:n] = y2[n:]
            accel(y2[:n], y2[n:], u, f2[n:])
            np.multiply(f2, half, out=tmp)
            np.add(y, tmp, out=y3)
            f3[:n] = y3[n:]
            accel(y3[:n], y3[n:], u, f3[n:])
            np.multiply(f3, dt, out=tmp)
            np.add(y, tmp, out=y4)
            f4[:n] = y4[n:]
            accel(y4[:n], y4[n:], u, f4[n:])
            # y + dt/6 (f1 + 2 f2 + 2 f3 + f4), in rk4_step's order of operations.
            np.multiply(f2, 2.0, out=tmp)
            np.add(f1, tmp, out=tmp)
            np.multiply(f3, 2.0, out=y2)
            np.add(tmp, y2, out=tmp)
            np.add(tmp, f4, out=tmp)
            np.multiply(tmp, sixth, out=tmp)
            np.add(y, tmp, out=y)
            if record:
                hist[step + 1] = y
        wall = time.perf_counter() - start
        if record:
            states = np.transpose(hist, (2, 0, 1))
            return states[:, :, :n].copy(), states[:, :, n:].copy(), wall
        return y[:n].T.copy(), y[n:].T.copy(), wall
