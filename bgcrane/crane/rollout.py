"""Fast batched paths of the crane: its M, C q̇, g over many states, and RK4 rollouts with the
wire and payload.

The arm's dynamics come from the generic source every model's kernels use,
:mod:`bgcrane.rigid.newton_euler` (Newton-Euler for C q̇ + g, the composite-rigid-body algorithm for
M, its sparse Lᵀ D L solve), not from a re-expression of the crane's closed form; the closed
form (:func:`bgcrane.rigid.closed_form.crane_dynamics`, the seed's Lagrange derivation) is what
the tests hold them to, a derivation of its own.

* :func:`crane_static_terms`: M (batch, 3, 3), C q̇ (batch, 3), g (batch, 3) for a batch of
  states: the generated kernels (:class:`bgcrane.rigid.kernels.ModelKernels`) of the crane's chain
  (:func:`bgcrane.rigid.closed_form.crane_chain` of its parameters).
* :class:`CraneRollout`: the right-hand side of :class:`bgcrane.crane.system.CraneSystem`
  (crane, lifting wire, ball payload, cylinders, slew motor, joint damping) for a batch of
  states, and fixed-step RK4 rollouts of it with MuJoCo's ``mj_RungeKutta`` semantics
  (controls held over each step), the arithmetic of :func:`bgcrane.numerics.integrators.rk4_step`.
  Two backends evaluate the same source, :meth:`CraneRollout._rhs`: numpy over the whole
  batch, or, with numba installed (the ``jit`` extra), a compiled kernel: ``_rhs`` is
  traced once into straight-line scalar source (:mod:`bgcrane.numerics.codegen`, constants written
  exactly by ``repr``), which numba compiles with IEEE semantics together with the RK4 loop,
  one state at a time, the batch shared by threads (the loop releases the GIL). The numpy
  path runs the arm's terms as the same traced, folded operations
  (:func:`bgcrane.numerics.codegen.folded`); its arrays are component-major (one contiguous row per
  quantity), its constants arrays of the batch's length, and cos and sin come from
  t = tan(θ/2) (numpy's float64 ``tan`` is vectorized, its ``cos`` and ``sin`` are not).
  With a feedback controller (``controller=``, :class:`bgcrane.control.lift.LiftController`)
  the controller's one source, its ``effort``, is traced into the same kernel and evaluated
  at each step's start state (:func:`control_source`, the loop ``rollout_feedback``: the RK4
  loop above with the efforts computed, not read), its reference sampled per step.
* :func:`integrate_compiled`: :func:`bgcrane.numerics.integrators.integrate`'s RK4 run of a
  scenario's system on these kernels (the crane with wire and payload on
  :class:`CraneRollout`, a chain on :meth:`bgcrane.rigid.kernels.ModelKernels.rollout`), and
  :class:`CompiledController`, the traced controller for a stepping loop elsewhere
  (MuJoCo's).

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

from bgcrane.crane.cylinders import planar_triangle, triangle_arm
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError, NumericalError
from bgcrane.laws.wire import tension as wire_tension
from bgcrane.numerics import codegen, emit, numba_jit
from bgcrane.numerics.compiler import c_compiler
from bgcrane.numerics.integrators import _check_state, check_history
from bgcrane.rigid import closed_form as cf
from bgcrane.rigid.chain_system import ChainSystem
from bgcrane.rigid.joint_space import mass_matrix, solve_mass_matrix
from bgcrane.rigid.kernels import ModelKernels
from bgcrane.rigid.model import Model
from bgcrane.rigid.newton_euler import bias, link_constants

__all__ = [
    "BACKENDS",
    "CompiledController",
    "CraneRollout",
    "StaticTerms",
    "compiled_backend",
    "control_source",
    "crane_static_terms",
    "integrate_compiled",
    "is_time_function",
    "reference_rows",
]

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
    general path (:class:`bgcrane.rigid.kernels.ModelKernels` of
    :func:`bgcrane.rigid.closed_form.crane_chain`, ``static_terms``), so that every robot and the
    crane share one source, :mod:`bgcrane.rigid.newton_euler`.

    Equal to the seed's closed form ``closed_form.crane_dynamics(params, q, v)``'s ``M``,
    ``C @ v`` and ``g`` up to round-off (the tests bound the difference by 1e-13 of the
    largest entry), and to ``bgcrane.load("crane")``'s reference path alike.

    Args:
        params: from :func:`bgcrane.rigid.closed_form.crane_params`.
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

    return ModelKernels(Model(cf.crane_chain(params)))


# ---------------------------------------------------------------------------- feedback control
#: The reference a feedback controller tracks, per step: θ_ref, θ̇_ref, θ̈_ref of the three
#: joints [rad, rad/s, rad/s²].
REFERENCE_WIDTH = 9

#: A loop over rows of inputs (q1..q3, θ̇1..θ̇3, the reference) to the traced controller's
#: efforts: what :class:`CompiledController` calls, one row per MuJoCo step.
_CONTROL_ROWS = """def control_rows(x, out):
    for b in range(x.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = control(
            x[b, 0], x[b, 1], x[b, 2], x[b, 3], x[b, 4], x[b, 5], x[b, 6], x[b, 7], x[b, 8],
            x[b, 9], x[b, 10], x[b, 11], x[b, 12], x[b, 13], x[b, 14])
"""

#: numba signatures of the feedback loops (the other loops:
#: :data:`bgcrane.numerics.emit.SIGNATURES`).
_FEEDBACK_SIGNATURES = {
    **emit.SIGNATURES,
    "rollout_feedback": (
        "void(f8[:, ::1], f8[:, ::1], b1, f8, f8, f8, i8, b1, f8[:, :, ::1], f8[:, :, ::1],"
        " f8[:, ::1], f8[:, :, ::1])"
    ),
    "control_rows": "void(f8[:, ::1], f8[:, ::1])",
}
_FEEDBACK_HELPERS = ("_maximum", "_minimum", "rhs", "control")


def _feedback_controller(controller):
    """``controller`` if None or a controller written to be traced: one with
    ``effort(ops, trig, theta, dtheta, ref, dref, ddref)`` and ``reference(t)``, as
    :class:`bgcrane.control.lift.LiftController` and its
    :class:`~bgcrane.control.lift.HoldController` (told by what they have: bgcrane.scenarios
    comes after this module).

    Raises:
        InputError: another controller.
    """
    if controller is None:
        return None
    if not all(callable(getattr(controller, name, None)) for name in ("effort", "reference")):
        raise InputError(
            "controller",
            "None, a LiftController or a HoldController (bgcrane.scenarios)",
            type(controller).__name__,
        )
    return controller


def control_source(controller) -> list[str]:
    """The lines of ``control(q0, q1, q2, v0, v1, v2, ref0, ..., ref8)``: the efforts (slew
    torque [N m], boom and jib cylinder forces [N]) of a LiftController at the joints' angles
    [rad] and rates [rad/s] and the reference (:data:`REFERENCE_WIDTH` values), traced from
    its one source, :meth:`bgcrane.control.lift.LiftController.effort`, with the joints' cos and
    sin as its ``__call__`` takes them."""
    trace = codegen.Trace()
    ops = codegen.TRACE_OPS
    names = [*(f"q{i}" for i in range(3)), *(f"v{i}" for i in range(3))]
    names += [f"ref{j}" for j in range(REFERENCE_WIDTH)]
    x = [trace.var(name) for name in names]
    theta, rate, ref = x[0:3], x[3:6], x[6:]
    trig = [(ops.cos(th), ops.sin(th)) for th in theta]
    u = controller.effort(ops, trig, theta, rate, ref[0:3], ref[3:6], ref[6:9])
    return [
        f"def control({', '.join(names)}):",
        *(f"    {line}" for line in trace.lines),
        f"    return ({', '.join(codegen._operand(value) for value in u)},)",
    ]


_LOOP_HEAD = (
    "def rollout(y_init, u, per_step, half, dt, sixth, steps, record, q_hist, v_hist, y_end):"
)
_FEEDBACK_HEAD = (
    "def rollout_feedback(y_init, ref, per_step, half, dt, sixth, steps, record, q_hist,"
    " v_hist, y_end, u_hist):"
)


def _feedback_loop(source: str, n: int, nu: int) -> str:
    """``rollout_feedback``: the RK4 loop of :func:`bgcrane.numerics.emit.rk4_module_source` in
    ``source`` (its stages and update, unchanged), with the efforts of each step computed by
    ``control`` from the step's start state and ``ref`` row (row ``step`` if ``per_step``,
    else 0) instead of read from an array, and written to ``u_hist`` (batch, steps, nu).

    Raises:
        RuntimeError: the loop is not in the form this expects (emit changed).
    """
    start = source.find(_LOOP_HEAD)
    end = source.find("\ndef ", start + 1)
    loop = source[start:] if end < 0 else source[start : end + 1]
    held = "".join(f"            u{i} = u[b, s, {i}]\n" for i in range(nu))
    if start < 0 or loop.count(held) != 1:
        raise RuntimeError("bgcrane.numerics.emit's rollout loop is not in the form fast expects")
    state = ", ".join(f"y{j}" for j in (*range(3), *range(n, n + 3)))
    refs = ", ".join(f"ref[s, {j}]" for j in range(REFERENCE_WIDTH))
    outs = ", ".join(f"u{i}" for i in range(nu))
    computed = f"            {outs}, = control({state}, {refs})\n" + "".join(
        f"            u_hist[b, step, {i}] = u{i}\n" for i in range(nu)
    )
    loop = loop.replace(held, computed).replace(_LOOP_HEAD, _FEEDBACK_HEAD)
    if "u[" in loop:
        raise RuntimeError("bgcrane.numerics.emit's rollout loop reads the efforts elsewhere")
    return loop


#: Sampled references by (controller, dt, steps): see :func:`reference_rows`.
_REFERENCES: dict[tuple, tuple] = {}


def reference_rows(controller, dt: float, steps: int) -> np.ndarray:
    """A LiftController's reference at each step's start, shape (steps, 9): θ_ref, θ̇_ref,
    θ̈_ref [rad, rad/s, rad/s²] of :meth:`~bgcrane.control.lift.LiftController.reference` at
    t_k = k dt as :func:`bgcrane.numerics.integrators.integrate` forms it, k < steps.

    The reference is a pure function of time, so it is sampled, not traced; once per
    controller, step and count in this process (read-only: shared).
    """
    key = (id(controller), float(dt), int(steps))
    hit = _REFERENCES.get(key)
    if hit is not None and hit[0] is controller:
        return hit[1]
    t = np.arange(int(steps)) * float(dt)
    rows = np.empty((int(steps), REFERENCE_WIDTH))
    for k in range(int(steps)):
        rows[k] = np.concatenate(controller.reference(float(t[k])))
    rows.flags.writeable = False
    if len(_REFERENCES) >= 16:
        _REFERENCES.clear()
    _REFERENCES[key] = (controller, rows)
    return rows


class CompiledController:
    """``u = controller(t, q, v)`` of a LiftController (or HoldController) computed by the
    compiled trace of its effort (:func:`control_source`, numba): the same function as the
    controller's ``__call__``, for a stepping loop outside bgcrane (MuJoCo's) that calls a
    controller per step.

    Args:
        controller: the :class:`bgcrane.control.lift.LiftController`.
        dt, steps: the grid t_k = k dt, k < steps, at which the reference is sampled once
            (:func:`reference_rows`); at any other t it is evaluated there.

    Attributes:
        controller: the controller. compile_seconds: the time its compile (or load from the
            kernel cache) took [s].

    Raises:
        InputError: not a LiftController, or numba missing.
    """

    def __init__(self, controller, *, dt: float, steps: int):
        if _feedback_controller(controller) is None:
            raise InputError("controller", "a LiftController or a HoldController", None)
        self.controller = controller
        source = "\n".join(
            [
                codegen.MAXIMUM_SOURCE,
                codegen.MINIMUM_SOURCE,
                *control_source(controller),
                "",
                _CONTROL_ROWS,
            ]
        )
        module = numba_jit.compile_module(
            source,
            signatures={"control_rows": _FEEDBACK_SIGNATURES["control_rows"]},
            helpers=("_maximum", "_minimum", "control"),
        )
        self._fn, self.compile_seconds = module.function("control_rows")
        self._dt = float(dt)
        self._rows = reference_rows(controller, dt, steps)

    def __call__(self, t: float, q, v) -> np.ndarray:
        """The efforts (slew torque [N m], cylinder forces [N]), shape (3,), at time t [s]
        and the state's joint angles q[:3] [rad] and rates v[:3] [rad/s]."""
        k = round(t / self._dt)
        if 0 <= k < len(self._rows) and float(np.float64(k) * self._dt) == t:
            row = self._rows[k]
        else:
            row = np.concatenate(self.controller.reference(float(t)))
        x = np.empty((1, 6 + REFERENCE_WIDTH))
        x[0, 0:3] = np.asarray(q, float)[:3]
        x[0, 3:6] = np.asarray(v, float)[:3]
        x[0, 6:] = row
        out = np.empty((1, 3))
        self._fn(x, out)
        return out[0]


class CraneRollout:
    """Batched right-hand side and RK4 rollouts of the crane with its wire and payload.

    The equations are those of :class:`bgcrane.crane.system.CraneSystem` (read from the given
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
        system: a :class:`bgcrane.crane.system.CraneSystem` (default: the shipped crane with
            the ``'smooth_cable'`` wire, MuJoCo >= 4.1's cable law).
        payload: include the wire and payload (coordinates (θ, x), n = 6), or not (n = 3).
        backend: ``"numba"`` (the right-hand side traced from :meth:`_rhs` into scalar source,
            :meth:`kernel_source`, compiled by numba with a fixed-step RK4 loop; needs numba,
            the ``jit`` extra), ``"numpy"`` (the batch at once, component-major arrays; no
            compiler) or ``"auto"`` (numba if it imports, else numpy).
        controller: None, or a feedback controller of :mod:`bgcrane.scenarios`
            (:class:`~bgcrane.control.lift.LiftController` or
            :class:`~bgcrane.control.lift.HoldController`) evaluated in the rollout at each
            step's start from that state and held over the step, as
            :func:`bgcrane.numerics.integrators.integrate` does: its one source,
            :meth:`~bgcrane.control.lift.LiftController.effort`, traced into the kernel (numba)
            or run on the batch's arrays (numpy); its reference, a pure function of time,
            sampled at each step's start (:meth:`reference_rows`).

    Attributes:
        n: number of coordinates (6 or 3). nu: 3 (slew torque [N m], cylinder forces [N]).
        system: the system the parameters were read from.
        controller: the feedback controller, or None.
        backend: ``"numba"`` or ``"numpy"``, the one in use.
        compile_seconds: wall time this object spent waiting for numba compiles [s] (0 when
            the kernels were compiled before in this process, or with numpy).

    Raises:
        InputError: the crane does not fit the closed form, or its sheave is off the jib axis;
            an unknown backend, or ``"numba"`` without numba installed; a controller that is
            not a LiftController.
    """

    nu = 3

    def __init__(
        self, system=None, *, payload: bool = True, backend: str = "auto", controller=None
    ):
        backend = numba_jit.resolve_backend(backend, BACKENDS, "numpy")
        self.backend = backend
        self.compile_seconds = 0.0
        self._kernels: dict[bool | str, numba_jit.CompiledModule] = {}
        self.controller = _feedback_controller(controller)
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

    def _kernel(self, control: bool, name: str):
        """The compiled loop ``name`` (``"accel"`` or ``"rollout"``) of :meth:`kernel_source`,
        compiled on first use in this process (the time added to :attr:`compile_seconds`)."""
        module = self._kernels.get(control)
        if module is None:
            module = self._kernels[control] = numba_jit.compile_module(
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

    # ------------------------------------------------------------------ feedback control
    def feedback_source(self) -> str:
        """Python source of the feedback kernel's module: :meth:`kernel_source` (``rhs`` with
        the efforts, its loops), ``control`` (:func:`control_source` of :attr:`controller`),
        ``control_rows`` and ``rollout_feedback`` (the module's RK4 loop with each step's
        efforts from ``control`` at the step's start state, :func:`_feedback_loop`).

        Raises:
            InputError: no controller.
        """
        if self.controller is None:
            raise InputError("controller", "a LiftController (this rollout has none)", None)
        base = self.kernel_source(control=True)
        lines = [base, codegen.MINIMUM_SOURCE, *control_source(self.controller), "", _CONTROL_ROWS]
        return "\n".join([*lines, _feedback_loop(base, self.n, self.nu), ""])

    def _feedback_kernel(self, name: str):
        """The compiled loop ``name`` of :meth:`feedback_source` (compiled on first use)."""
        module = self._kernels.get("feedback")
        if module is None:
            module = self._kernels["feedback"] = numba_jit.compile_module(
                self.feedback_source(), signatures=_FEEDBACK_SIGNATURES, helpers=_FEEDBACK_HELPERS
            )
        fn, seconds = module.function(name)
        self.compile_seconds += seconds
        return fn

    def reference_rows(self, dt: float, steps: int) -> np.ndarray:
        """The controller's reference at each step's start, (steps, 9): :func:`reference_rows`."""
        return reference_rows(self.controller, dt, steps)

    def _reference(self, reference, dt: float, steps: int) -> tuple[np.ndarray, bool]:
        """(rows (S, 9) C-contiguous, whether row k is step k's), from :meth:`rollout`'s
        ``reference``."""
        if reference is None:
            rows = np.array(self.reference_rows(dt, steps))
            return rows, True
        ref = np.asarray(reference, dtype=float)
        if ref.shape == (REFERENCE_WIDTH,):
            return np.array(ref[None, :], order="C"), False
        if ref.shape == (steps, REFERENCE_WIDTH):
            return np.array(ref, order="C"), True
        raise InputError(
            "reference",
            f"shape ({REFERENCE_WIDTH},) or ({steps}, {REFERENCE_WIDTH})",
            f"shape {ref.shape}",
        )

    def _feedback_numba(self, qb, vb, ref, dt, steps, record, threads):
        """The compiled feedback rollout: (q, v, efforts (batch, steps, 3), wall time [s])."""
        rows, per_step = ref
        n, batch = self.n, qb.shape[0]
        loop = self._feedback_kernel("rollout_feedback")
        y0 = np.ascontiguousarray(np.concatenate([qb, vb], axis=1))
        depth = steps + 1 if record else 1
        q_hist, v_hist = np.empty((batch, depth, n)), np.empty((batch, depth, n))
        u_hist = np.empty((batch, steps, self.nu))
        y_end = np.empty((batch, 2 * n))
        half, sixth = 0.5 * dt, dt / 6.0
        parts = [p for p in np.array_split(np.arange(batch), threads) if p.size]

        def run(part) -> None:
            s = slice(int(part[0]), int(part[-1]) + 1)
            loop(y0[s], rows, per_step, half, dt, sixth, steps, record,
                 q_hist[s], v_hist[s], y_end[s], u_hist[s])  # fmt: skip

        start = time.perf_counter()
        if len(parts) == 1:
            run(parts[0])
        else:
            with ThreadPoolExecutor(len(parts)) as pool:
                list(pool.map(run, parts))
        wall = time.perf_counter() - start
        if record:
            return q_hist, v_hist, u_hist, wall
        return y_end[:, :n].copy(), y_end[:, n:].copy(), u_hist, wall

    def _effort_numpy(self, q, v, row) -> np.ndarray:
        """The controller's efforts (3, batch) at states q, v (batch, n): its
        :meth:`~bgcrane.control.lift.LiftController.effort` on the batch's arrays."""
        theta = [np.ascontiguousarray(q[:, i]) for i in range(3)]
        rate = [np.ascontiguousarray(v[:, i]) for i in range(3)]
        trig = [(np.cos(th), np.sin(th)) for th in theta]
        ref = [float(x) for x in row]
        u = self.controller.effort(np, trig, theta, rate, ref[0:3], ref[3:6], ref[6:9])
        return np.array([np.broadcast_to(x, (q.shape[0],)) for x in u])

    def _feedback_numpy(self, qb, vb, ref, dt, steps, record, threads):
        """The numpy feedback rollout: each step's efforts from its start state, then one
        step of :meth:`_rollout_numpy` with them held: (q, v, efforts, wall time [s])."""
        rows, per_step = ref
        batch, n = qb.shape
        q_hist = np.empty((batch, steps + 1, n)) if record else None
        v_hist = np.empty((batch, steps + 1, n)) if record else None
        u_hist = np.empty((batch, steps, self.nu))
        q, v = qb.copy(), vb.copy()
        if record:
            q_hist[:, 0], v_hist[:, 0] = q, v
        wall = 0.0
        for k in range(steps):
            u = self._effort_numpy(q, v, rows[k if per_step else 0])
            u_hist[:, k] = u.T
            q, v, seconds = self._rollout_numpy(q, v, np.ascontiguousarray(u), False, dt, 1, False)
            wall += seconds
            if record:
                q_hist[:, k + 1], v_hist[:, k + 1] = q, v
        if record:
            return q_hist, v_hist, u_hist, wall
        return q, v, u_hist, wall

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
        reference=None,
        checked: bool = True,
    ) -> dict[str, object]:
        """Fixed-step RK4 from a batch of initial states, controls held over each step.

        Each step is :func:`bgcrane.numerics.integrators.rk4_step` (MuJoCo's ``mj_RungeKutta``: c =
        (0, ½, ½, 1), b = (⅙, ⅓, ⅓, ⅙), ``ctrl`` constant over the step) on every state, in the
        same order of operations with either backend.

        Args:
            q0, v0: initial states, shape (batch, n) or (n,).
            dt: step [s].
            steps: number of steps.
            control: None (no effort), efforts held for the whole run, shape (3,) or
                (batch, 3), or one row per step as ``mujoco.rollout``'s ``control``, shape
                (batch, steps, 3). With a :attr:`controller`: None (the controller gives
                the efforts).
            record: keep every state (else only the last).
            threads: with the numba backend, the threads sharing the batch (each a contiguous
                part of it; the compiled loop releases the GIL); None: one per available core,
                at most one per state. The result does not depend on it (each state's
                trajectory is computed alone). The numpy backend runs on one: None or 1.
            reference: with a :attr:`controller`, its reference θ_ref, θ̇_ref, θ̈_ref [rad,
                rad/s, rad/s²] at each step's start, shape (steps, 9), or held, shape (9,);
                None samples the controller's own (:meth:`reference_rows`). Without one:
                None.
            checked: raise when the last state is not finite (False: return the history as
                computed, for a caller that checks it as
                :func:`bgcrane.numerics.integrators.check_history` does).

        Returns:
            dict with ``q`` and ``v``, shape (batch, steps + 1, n) if ``record`` else
            (batch, n), ``t`` (steps + 1,) [s] or the end time, ``wall_s`` the wall-clock
            time of the stepping [s] (not counting a first compile, which goes to
            :attr:`compile_seconds`), and ``threads`` the number of threads used; with a
            :attr:`controller` also ``u`` (batch, steps, 3), the efforts held over each
            step (slew torque [N m], cylinder forces [N]).

        Raises:
            InputError: bad shapes, step, count or thread count; efforts given with a
                controller, or a reference without one.
            NumericalError: a state became NaN or Inf (with ``checked``).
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
        efforts = None
        if self.controller is not None:
            if control is not None:
                raise InputError("control", "None: the controller gives the efforts", "efforts")
            ref = self._reference(reference, dt, steps)
            run = self._feedback_numba if self.backend == "numba" else self._feedback_numpy
            q, v, efforts, wall = run(qb, vb, ref, dt, steps, record, nthreads)
        elif reference is not None:
            raise InputError("reference", "None without a controller", "a reference")
        elif self.backend == "numba":
            u_rows, per_step = self._control_rows(control, batch, steps)
            q, v, wall = self._rollout_numba(qb, vb, u_rows, per_step, dt, steps, record, nthreads)
        else:
            u_all, per_step = self._controls(control, batch, steps)
            q, v, wall = self._rollout_numpy(qb, vb, u_all, per_step, dt, steps, record)
        last = (q[:, -1], v[:, -1]) if record else (q, v)
        if checked and not (np.all(np.isfinite(last[0])) and np.all(np.isfinite(last[1]))):
            bad = -1
            if record:
                finite = np.all(np.isfinite(q), axis=(0, 2)) & np.all(np.isfinite(v), axis=(0, 2))
                bad = int(np.argmin(finite))
            raise NumericalError(
                "the rollout state is not finite",
                time_s=(bad * dt if bad >= 0 else steps * dt),
                state=None,
            )
        out = {
            "q": q,
            "v": v,
            "t": np.arange(steps + 1) * dt if record else steps * dt,
            "wall_s": wall,
            "threads": nthreads,
        }
        if efforts is not None:
            out["u"] = efforts
        return out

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


# ---------------------------------------------------------------------------- whole runs
def is_time_function(controller) -> bool:
    """Whether a controller is a pure function of time with ``at_times`` (sampled per step:
    :class:`bgcrane.control.lift.TimeFunction`, :class:`bgcrane.scenarios.RecordedEfforts`)."""
    return callable(getattr(controller, "at_times", None))


def compiled_backend(system, controller=None, method: str = "rk4") -> str | None:
    """The compiled path :func:`integrate_compiled` runs a system and controller on, or None
    where there is none (the caller runs :func:`bgcrane.numerics.integrators.integrate`).

    * ``"numba"``: a :class:`bgcrane.crane.system.CraneSystem` with its wire and payload on
      fixed ground (no vessel, no winch) with no controller, a feedback
      :class:`~bgcrane.control.lift.LiftController` (traced into the kernel) or a pure function
      of time (sampled per step), on :class:`CraneRollout`; numba installed.
    * ``"c"``: a :class:`bgcrane.rigid.chain_system.ChainSystem` with no controller or a pure
      function of time, on :meth:`bgcrane.rigid.kernels.ModelKernels.rollout`; a C compiler.

    Only RK4 (``method``): the kernels have no semi-implicit Euler.
    """

    if method != "rk4":
        return None
    if isinstance(system, CraneSystem):
        if system.vessel is not None or system.winch is not None or system._tip is None:
            return None
        if not (controller is None or is_time_function(controller)):
            try:
                _feedback_controller(controller)
            except InputError:
                return None
        if numba_jit.resolve_backend("auto", BACKENDS, "numpy") != "numba":
            return None
        return "numba"
    if isinstance(system, ChainSystem) and not getattr(system.model, "floating", False):
        if not (controller is None or is_time_function(controller)):
            return None

        return "c" if c_compiler() is not None else None
    return None


def integrate_compiled(
    system, q0, v0, *, dt: float, duration_s: float, controller=None
) -> dict[str, object]:
    """:func:`bgcrane.numerics.integrators.integrate` with RK4 on the compiled kernels: the same
    steps (MuJoCo's ``mj_RungeKutta``, controls held over each step: a feedback controller's from
    the step's start state, a function of time's at the step's start), the same result and
    the same errors for a run that goes bad (:func:`bgcrane.numerics.integrators.check_history`).

    ``integrate`` on the system stays the reference: the kernels evaluate the same equations
    in other arithmetic (Newton-Euler and the composite-rigid-body algorithm for M, C q̇ and
    g, not the closed form), so the two runs agree to round-off grown over the run (held to
    it by tests/test_compiled_rollouts.py).

    Args:
        system: see :func:`compiled_backend`.
        q0, v0: the initial state, shapes (n,). dt: step [s]. duration_s: simulated time
            [s]; round(duration_s / dt) steps.
        controller: None, a LiftController, or a pure function of time (``at_times``).

    Returns:
        dict as ``integrate``'s: ``t`` (steps + 1,), ``q``, ``v`` (steps + 1, n), ``u``
        (steps, nu), ``wall_s`` (stepping only), and ``backend`` (:func:`compiled_backend`).

    Raises:
        InputError: no compiled path for this system and controller, a bad step or shapes.
        NumericalError: the run diverged or became NaN, or the controller returned NaN.
    """

    backend = compiled_backend(system, controller)
    if backend is None:
        raise InputError(
            "system", "a CraneSystem or ChainSystem with a compiled path", type(system).__name__
        )
    if not (dt > 0.0 and np.isfinite(dt)):
        raise InputError("dt", "a positive step [s]", dt)
    q, v = _check_state(system, q0, v0)
    steps = round(duration_s / dt)
    t = np.arange(steps + 1) * dt
    sampled = is_time_function(controller)
    u = np.asarray(controller.at_times(t[:-1]), float) if sampled else None
    if u is not None and u.shape != (steps, system.nu):
        raise InputError("controller.at_times", f"shape ({steps}, {system.nu})", u.shape)
    if backend == "numba":
        feedback = None if sampled else controller
        roll = CraneRollout(system, backend="numba", controller=feedback)
        out = roll.rollout(
            q[None], v[None], dt=dt, steps=steps, threads=1, checked=False,
            control=None if u is None else u[None],
        )  # fmt: skip
        qs, vs, wall = out["q"][0], out["v"][0], float(out["wall_s"])
        if feedback is not None:
            u = out["u"][0]
    else:
        tau = None
        if u is not None:
            tau = np.zeros((1, steps, system.n))
            for k, joint in enumerate(system.actuator_joints):
                tau[0, :, joint] += u[:, k]  # B u, as ChainSystem.acceleration forms it
        kernels = system.model.kernels()
        start = time.perf_counter()
        out = kernels.rollout(
            q[None], v[None], dt_s=dt, duration_s=steps * dt, u=tau,
            damping_n_m_s=system.damping_n_m_s,
        )  # fmt: skip
        wall = time.perf_counter() - start
        qs, vs = out["q"][0], out["v"][0]
    if u is None:
        u = np.zeros((steps, system.nu))
    check_history(t, qs, vs, u, dt=dt)
    return {"t": t, "q": qs, "v": vs, "u": u, "wall_s": wall, "backend": backend}
