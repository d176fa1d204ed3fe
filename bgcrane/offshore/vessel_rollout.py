"""The compiled rollout of the crane with its wire and payload on a moving vessel.

The right-hand side is that of :class:`bgcrane.crane.system.CraneSystem` with a vessel: the
crane by Newton-Euler in its root frame, moving with the deck
(:func:`bgcrane.rigid.newton_euler.bias`, the base's angular velocity and acceleration and its
origin's acceleration entering exactly), M(θ) by the composite-rigid-body algorithm
(:func:`bgcrane.rigid.joint_space.mass_matrix`, solved by its sparse Lᵀ D L; the base does not
change it), the payload a point mass in the world on the wire (:func:`bgcrane.laws.wire.tension`),
the sheave where the deck carries it (:func:`bgcrane.crane.system.tip_terms`), and the hold
controller (:meth:`bgcrane.control.lift.LiftController.effort`) held over each step. Each of those
is written once, elementwise, and traced by :mod:`bgcrane.numerics.codegen` into straight-line
scalar source; numba compiles it with an RK4 loop (IEEE semantics, no fast-math).

The vessel motion reaches the kernel as a :class:`bgcrane.sea.vessel.MotionTable` (quintic
Hermite splines of the six degrees of freedom, :func:`bgcrane.sea.vessel.hermite_value`), and the
ship's frame and the mount are :func:`bgcrane.sea.vessel.ship_terms` and
:func:`bgcrane.sea.vessel.mount_terms`, traced too. :class:`CraneSystem` with the same table is
the reference the kernel is held to (tests/test_fast_vessel.py).

A run keeps the state every ``stride`` steps and the wire's statistics over every step
(tension mean, max, min, slack intervals and snaps, the largest sway angle), so that a 3-hour
record at dt = 1 ms (10.8 M steps) needs no memory for its history.
"""

from __future__ import annotations

import math
import time

import numpy as np

from bgcrane.control.ahc import AhcController
from bgcrane.control.lift import HoldController
from bgcrane.crane.batch_rhs import CraneEquations, _cos_sin
from bgcrane.crane.cylinders import triangle_arm
from bgcrane.crane.system import tip_terms
from bgcrane.errors import InputError, NumericalError
from bgcrane.laws.wire import tension as wire_tension
from bgcrane.numerics import codegen, numba_jit
from bgcrane.numerics.integrators import DIVERGENCE_LIMIT, step_count
from bgcrane.offshore.vessel_loop import (
    _AUX_COLS,
    _BASE_NAMES,
    _CONTROL_PARAMS,
    _HELPERS,
    _SIGNATURES,
    _rollout_source,
)
from bgcrane.rigid import closed_form as cf
from bgcrane.rigid.joint_space import mass_matrix, solve_mass_matrix
from bgcrane.rigid.newton_euler import bias, link_constants
from bgcrane.sea.vessel import TABLE_KNOT_S, MotionTable, hermite_value, mount_terms, ship_terms

__all__ = ["BACKENDS", "EFFORT_STAT_KEYS", "STAT_KEYS", "WINCH_STAT_KEYS", "VesselRollout"]

#: Backends of :class:`VesselRollout`: numba compiles the generated source; ``python`` runs
#: the very same source uncompiled (slow: for checks without numba).
BACKENDS = ("auto", "numba", "python")


#: The statistics a run returns (see :meth:`VesselRollout.run`).
STAT_KEYS = (
    "tension_mean_n",
    "tension_max_n",
    "tension_min_n",
    "tension_std_n",
    "static_tension_n",
    "daf",
    "slack_intervals",
    "snaps",
    "sway_max_deg",
)
#: With a controller, also: the largest |effort| of each actuator over every step (the held
#: effort of the step; :data:`bgcrane.crane.system.ACTUATORS`: slew torque [N m], boom and jib
#: cylinder forces [N]).
EFFORT_STAT_KEYS = ("slew_torque_max_n_m", "boom_cylinder_force_max_n", "jib_cylinder_force_max_n")
#: With a winch, also: the largest payout speed [m/s], acceleration [m/s²] and power |F L̇₀|
#: [W], the steps on which the drive limited the command, and the paid-out length's range.
WINCH_STAT_KEYS = (
    "winch_speed_max_m_s",
    "winch_accel_max_m_s2",
    "winch_power_max_w",
    "winch_limited_steps",
    "payout_min_m",
    "payout_max_m",
)


class _K:
    """Named constants for tracing (Python floats)."""


class VesselRollout:
    """RK4 at a fixed step of the crane, wire and payload on a vessel, compiled.

    Args:
        system: a :class:`bgcrane.crane.system.CraneSystem` with ``vessel`` set (the closed
            form; its sheave on the jib axis, as :class:`bgcrane.crane.rollout.CraneRollout`
            checks). A vessel that is not a :class:`bgcrane.sea.vessel.MotionTable` is tabulated for
            each run's span.
        controller: None (no efforts), a :class:`bgcrane.control.lift.HoldController`, or with
            a winch (``system.winch``: n = 7, nu = 4) a :class:`bgcrane.control.ahc.AhcController`
            of this system (evaluated at each step's start, held over the step, as
            :func:`bgcrane.numerics.integrators.integrate` does; its gains, limits and targets are
            the kernel's run-time inputs).
        backend: ``"numba"``, ``"python"`` (the same generated source, not compiled) or
            ``"auto"`` (numba if it imports, else python).

    Raises:
        InputError: no vessel, a crane outside the closed form, an unsupported controller, an
            unknown backend or ``"numba"`` without numba.
    """

    def __init__(self, system, *, controller=None, backend: str = "auto"):

        backend = numba_jit.resolve_backend(backend, BACKENDS, "python")
        if getattr(system, "vessel", None) is None:
            raise InputError("system", "a CraneSystem with a vessel", system)
        winch = getattr(system, "winch", None) is not None
        allowed = (AhcController,) if winch else (HoldController,)
        if controller is not None and not isinstance(controller, allowed):
            raise InputError(
                "controller",
                "None or an AhcController (a crane with a winch)"
                if winch
                else "None or a HoldController",
                type(controller).__name__,
            )
        if isinstance(controller, AhcController) and controller.system is not system:
            raise InputError("controller", "an AhcController of this system", controller)
        self.n, self.nu = (7, 4) if winch else (6, 3)
        self.winch = winch
        if system._tip is None:
            raise InputError("system", "a CraneSystem with the closed form", system)
        CraneEquations._sheave_on_jib_axis(_SheaveCheck(system), system)
        self.backend, self.system, self.controller = backend, system, controller
        self.compile_seconds = 0.0
        self._modules: dict[float, object] = {}

    # ------------------------------------------------------------------ traced pieces
    def _constants(self) -> _K:
        s = self.system
        k = _K()
        k.params = cf.crane_params(s.model.chain)
        k.links = link_constants(s.model.chain)
        k.h, k.l1, k.l2 = (float(x) for x in s._tip)
        k.damping = tuple(float(d) for d in s.damping_n_m_s)
        k.stiffness, k.wire_damping = float(s.stiffness_n_m), float(s.damping_n_s_m)
        k.rest, k.inv_mass = float(s.rest_length_m), 1.0 / float(s.mass_kg)
        k.gravity = tuple(float(x) for x in s.gravity_m_s2)
        k.law = s.wire_semantics
        k.winch = self.winch
        k.tris = {tri.joint_index: tri for tri in s._triangles}
        k.motor = s._motor_joint
        mount = s.vessel.mount
        k.mount_offset = tuple(float(x) for x in mount.position_m)
        k.mount_rot = tuple(tuple(float(x) for x in row) for row in mount.rotation)
        return k

    @staticmethod
    def _base(k: _K, ops, coef, u, inv_h):
        """The stage's base quantities (:data:`_BASE_NAMES`) from the table's coefficients
        of one interval, ``coef[d][j]`` (degree of freedom d, power j), at u ∈ [0, 1]."""
        x, xd, xdd = [], [], []
        for d in range(6):
            p, dp, ddp = hermite_value(coef[d], u, inv_h)
            x.append(p)
            xd.append(dp)
            xdd.append(ddp)
        return VesselRollout.base_terms(k, ops, x, xd, xdd)

    @staticmethod
    def base_terms(k: _K, ops, x, xd, xdd):
        """The base quantities (:data:`_BASE_NAMES`) from the ship's six degrees of freedom
        and their derivatives (:func:`bgcrane.sea.vessel.ship_terms`, then the mount)."""
        rot, omega, alpha = ship_terms(x, xd, xdd, cos=ops.cos, sin=ops.sin)
        p, root, v, a = mount_terms(x, rot, omega, alpha, xd, xdd, k.mount_offset, k.mount_rot)

        def to_root(vec):  # Rᵀ vec
            return [root[0][i] * vec[0] + root[1][i] * vec[1] + root[2][i] * vec[2]
                    for i in range(3)]  # fmt: skip

        accel = [a[i] - k.gravity[i] for i in range(3)]
        flat = [root[i][j] for i in range(3) for j in range(3)]
        return [
            *p, *flat, *v, *omega, *to_root(omega), *to_root(alpha), *to_root(accel), *a, *alpha
        ]  # fmt: skip

    @staticmethod
    def _trig(ops, q):
        (c1, c2, c3), (s1, s2, s3) = (
            tuple(x) for x in _cos_sin(codegen.Vec(q[:3]), 0.5, 1.0, tan=ops.tan)
        )
        return [(c1, s1), (c2, s2), (c3, s3)]

    @staticmethod
    def _wire(k: _K, ops, q, v, b, trig):
        """The sheave and the wire at a state: a dict of the sheave's root-frame position
        ``pos`` and Jacobian ``jac``, its world offset ``r`` from the root and velocity
        ``v_tip``, the wire ``dx`` (payload − sheave, world), ``inv_l``, ``tension``,
        ``stretch``, and F e on the sheave ``fw`` (world)."""
        p, rot, vb, w = b[0:3], [b[3:6], b[6:9], b[9:12]], b[12:15], b[15:18]
        (c1, s1), (c2, s2), (c3, s3) = trig
        d = [v[0], v[1], v[2]]
        pos, jac = _tip(k, c1, s1, c2, s2, c2 * c3 - s2 * s3, s2 * c3 + c2 * s3)
        tip_v = [jac[i][0] * d[0] + jac[i][1] * d[1] + jac[i][2] * d[2] for i in range(3)]
        r = [rot[i][0] * pos[0] + rot[i][1] * pos[1] + rot[i][2] * pos[2] for i in range(3)]
        rv = [rot[i][0] * tip_v[0] + rot[i][1] * tip_v[1] + rot[i][2] * tip_v[2]
              for i in range(3)]  # fmt: skip
        wr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0])
        v_tip = [(vb[i] + wr[i]) + rv[i] for i in range(3)]
        dx = [q[3 + i] - (p[i] + r[i]) for i in range(3)]
        rel = [v[3 + i] - v_tip[i] for i in range(3)]
        length = ops.sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2])
        inv_l = 1.0 / length
        rate = (dx[0] * rel[0] + dx[1] * rel[1] + dx[2] * rel[2]) * inv_l
        if k.winch:  # the paid-out length, and the damper on the stretch rate l̇ − L̇₀
            stretch = ops.maximum(length - q[6], 0.0)
            rate = rate - v[6]
        else:
            stretch = ops.maximum(length - k.rest, 0.0)
        tension = wire_tension(stretch, rate, k.stiffness, k.wire_damping, k.law, ops)
        sc = tension * inv_l
        return {
            "pos": pos,
            "jac": jac,
            "r": r,
            "v_tip": v_tip,
            "dx": dx,
            "inv_l": inv_l,
            "tension": tension,
            "stretch": stretch,
            "fw": [sc * dx[i] for i in range(3)],
        }

    def _rhs(self, k: _K, ops, q, v, u, b, aux=None):
        """(q̈ (n), tension [N], stretch [m], cos sway) at a state, efforts u (nu or None)
        and base quantities b (:data:`_BASE_NAMES`); ``aux`` (a dict), if given, receives
        the sheave's world position ``tip`` (3) [m] and ``actuator_rates`` (the slew rate,
        then each cylinder's dL/dt, the flows of the efforts' power bonds)."""
        rot = [b[3:6], b[6:9], b[9:12]]
        w_r, al_r, ac_r = b[18:21], b[21:24], b[24:27]
        trig = self._trig(ops, q)
        d = [v[0], v[1], v[2]]
        hb = bias(k.links, trig, d, w_r, al_r, ac_r)  # C θ̇ + g on the moving base
        wire = self._wire(k, ops, q, v, b, trig)
        jac, fw = wire["jac"], wire["fw"]
        fr = [rot[0][i] * fw[0] + rot[1][i] * fw[1] + rot[2][i] * fw[2] for i in range(3)]
        out = [None] * self.n
        drive = [0.0, 0.0, 0.0]
        if u is not None or aux is not None:
            arms = {j: triangle_arm(k.tris[j], trig[j][0], trig[j][1], ops.sqrt) for j in k.tris}
        if u is not None:
            for j in range(3):
                if j == k.motor:
                    drive[j] = u[0]
                elif j in k.tris:
                    drive[j] = arms[j] * u[1 + sorted(k.tris).index(j)]
        if aux is not None:
            aux["tip"] = [b[i] + wire["r"][i] for i in range(3)]
            aux["actuator_rates"] = [d[k.motor]] + [arms[j] * d[j] for j in sorted(k.tris)]
        tau = []
        for i in range(3):
            jtf = jac[0][i] * fr[0] + jac[1][i] * fr[1] + jac[2][i] * fr[2]
            tau.append(((drive[i] + jtf) - k.damping[i] * d[i]) - hb[i])
        # M(θ) by the composite-rigid-body algorithm (the moving base does not change it),
        # solved by its sparse Lᵀ D L: the generic source of every model's kernels
        out[0:3] = solve_mass_matrix(mass_matrix(k.links, trig), tau)
        for i in range(3):
            out[3 + i] = k.gravity[i] - k.inv_mass * fw[i]
        if k.winch:
            out[6] = 0.0 if u is None else u[3]
        return [*out, wire["tension"], wire["stretch"], -wire["dx"][2] * wire["inv_l"]]

    def _control(self, k: _K, ops, t, params, q, v, b):
        """The controller's efforts at a state (nu), and with a winch the drive's demand
        before its limits (one more value)."""
        trig = self._trig(ops, q)
        ctrl = self.controller
        hold = ctrl.hold if self.winch else ctrl
        ref, dref, ddref = (x.tolist() for x in hold.reference(0.0))
        u = hold.effort(ops, trig, list(q[:3]), list(v[:3]), ref, dref, ddref)
        if not self.winch:
            return u
        wire = self._wire(k, ops, q, v, b, trig)
        r, w = wire["r"], b[15:18]
        aw, alw = b[27:30], b[30:33]
        # the sheave's vertical acceleration with the crane rigid: a + α × r + ω × (ω × r)
        wr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0])
        a_z = (aw[2] + (alw[0] * r[1] - alw[1] * r[0])) + (w[0] * wr[1] - w[1] * wr[0])
        args = (b[2] + r[2], wire["v_tip"][2], a_z, q[6], v[6], wire["tension"])
        demand = ctrl.winch_demand(
            t, *args, z_ref=params[0], payout0=params[1], kz=params[2], kv=params[3],
            feedforward=params[4], lowering=params[5], on=params[9],
        )  # fmt: skip
        limited = ctrl.winch.limit(
            demand, v[6], wire["tension"], ctrl.dt_s, ops=ops, limits=params[6:9]
        )
        return [*u, limited, demand]

    # ------------------------------------------------------------------ generated module
    def kernel_source(self, knot_s: float) -> str:
        """Python source of the module the backend runs: ``base(t, tab)``, ``rhs(...)``,
        ``control(...)`` traced from :meth:`_base`, :meth:`_rhs`, :meth:`_control`, and the
        RK4 loop ``rollout``.

        Args:
            knot_s: the motion table's knot spacing [s] (written into the source).
        """
        k = self._constants()
        inv_h = 1.0 / float(knot_s)
        blocks = [
            '"""RK4 kernel of a crane on a vessel, generated by '
            'bgcrane.offshore.vessel_rollout."""',
            "",
            "import numpy as np",
            "",
            codegen.MAXIMUM_SOURCE,
            codegen.MINIMUM_SOURCE,
        ]
        # base(t, tab)
        tr = codegen.Trace()
        u = tr.var("u")
        coef = [[tr.var(f"c{d}_{j}") for j in range(6)] for d in range(6)]
        outs = self._base(k, codegen.TRACE_OPS, coef, u, inv_h)
        body = [
            "def base(t, tab):",
            f"    x = t * {codegen.literal(inv_h)}",
            "    i = int(x)",
            "    if i > tab.shape[0] - 1:",
            "        i = tab.shape[0] - 1",
            "    u = x - i",
            *(f"    c{d}_{j} = tab[i, {d}, {j}]" for d in range(6) for j in range(6)),
            *(f"    {line}" for line in tr.lines),
            f"    return ({', '.join(codegen._operand(o) for o in outs)},)",
        ]
        blocks += [*body, ""]
        # rhs(q.., v.., u.., b..)
        n, nu = self.n, self.nu
        qs, vs = [f"q{i}" for i in range(n)], [f"v{i}" for i in range(n)]
        us = [f"u{i}" for i in range(nu)] if self.controller is not None else []
        tr = codegen.Trace()
        q = [tr.var(x) for x in qs]
        v = [tr.var(x) for x in vs]
        uu = [tr.var(x) for x in us] or None
        b = [tr.var(x) for x in _BASE_NAMES]
        outs = self._rhs(k, codegen.TRACE_OPS, q, v, uu, b)
        blocks += [
            f"def rhs({', '.join(qs + vs + us + list(_BASE_NAMES))}):",
            *(f"    {line}" for line in tr.lines),
            f"    return ({', '.join(codegen._operand(o) for o in outs)},)",
            "",
        ]
        if self.controller is not None:
            tr = codegen.Trace()
            t = tr.var("t")
            params = [tr.var(f"cp{i}") for i in range(len(_CONTROL_PARAMS))]
            q = [tr.var(x) for x in qs]
            v = [tr.var(x) for x in vs]
            b = [tr.var(x) for x in _BASE_NAMES]
            outs = self._control(k, codegen.TRACE_OPS, t, params, q, v, b)
            blocks += [
                f"def control(t, {', '.join(f'cp{i}' for i in range(len(_CONTROL_PARAMS)))}, "
                f"{', '.join(qs + vs + list(_BASE_NAMES))}):",
                *(f"    {line}" for line in tr.lines),
                f"    return ({', '.join(codegen._operand(o) for o in outs)},)",
                "",
            ]
        blocks += _rollout_source(n, nu if us else 0, self.winch and bool(us), self.winch)
        return "\n".join(blocks)

    def _module(self, knot_s: float):
        module = self._modules.get(knot_s)
        if module is None:
            source = self.kernel_source(knot_s)
            if self.backend == "numba":
                module = numba_jit.compile_module(source, signatures=_SIGNATURES, helpers=_HELPERS)
            else:
                namespace = {"np": np, "math": math}
                exec(compile(source, "<bgcrane vessel kernel>", "exec"), namespace)
                module = _PythonModule(namespace)
            self._modules[knot_s] = module
        fn, seconds = module.function("rollout")
        self.compile_seconds += seconds
        return fn

    def prepare(self, knot_s: float | None = None) -> float:
        """Build the kernel now rather than at the first run (with numba: compile it, or load
        it from the on-disk cache): for motion tables of knot spacing ``knot_s`` (default
        :data:`bgcrane.sea.vessel.TABLE_KNOT_S`). The compiled module is kept per process by its
        source (:func:`bgcrane.numerics.numba_jit.compile_module`), so any rollout with the same
        source uses it, in this process and in processes forked after.

        Returns:
            the seconds it took (next to nothing if it was built before).
        """
        start = time.perf_counter()
        self._module(TABLE_KNOT_S if knot_s is None else float(knot_s))
        return time.perf_counter() - start

    # ------------------------------------------------------------------ runs
    def run(
        self,
        q0,
        v0,
        *,
        dt_s: float,
        duration_s: float,
        stride: int = 1,
        chunk_steps: int = 200_000,
        stats_from_s: float = 0.0,
    ) -> dict[str, object]:
        """RK4 from (q0, v0) at t = 0 for :func:`bgcrane.numerics.integrators.step_count`
        (duration_s, dt_s) steps.

        Args:
            q0, v0: the state (joints [rad], payload centre [m] in the world, with a winch
                the paid-out length [m]), shape (n,).
            dt_s: step [s]. duration_s: simulated time [s], a whole number of steps.
            stride: keep every ``stride``-th state (the first and the last always).
            chunk_steps: steps per call of the kernel (the statistics carry across).
            stats_from_s: the statistics count the steps from ``round(stats_from_s / dt_s)`` on
                (a start-up left out: the payload starts at rest relative to the deck, and
                the swing that sets off is the start's, not the sea's) [s].

        Returns:
            dict: ``t`` (m,) [s], ``q``, ``v`` (m, n) the kept states, ``tension_n``,
            ``stretch_m``, ``sway_deg`` (m,) at them; with a controller ``u`` (m, nu), the
            efforts held over the step each kept state starts (the controller's output at
            the last one), those :func:`bgcrane.numerics.integrators.integrate` returns;
            ``statistics`` (:data:`STAT_KEYS`, over every step: tension mean, max, min and
            standard deviation [N], the static tension m g [N], the dynamic amplification
            factor max / static, slack intervals and snaps as
            ``validate.stages.vessel_runs.wire_statistics`` counts them, the largest sway [deg];
            with a controller also :data:`EFFORT_STAT_KEYS`, with a winch
            :data:`WINCH_STAT_KEYS`);
            ``steps``, ``counted_steps`` (the steps the statistics count), ``wall_s``
            (stepping only) and ``table_s`` (tabulating the motion).

        Raises:
            InputError: bad step, duration (not a whole number of steps), stride or state
                shapes.
            NumericalError: the state diverged or became NaN or Inf, or the winch left its
                drum's range (with the time).
        """
        if not (isinstance(dt_s, int | float) and dt_s > 0.0 and math.isfinite(dt_s)):
            raise InputError("dt_s", "a positive step [s]", dt_s)
        if not (isinstance(duration_s, int | float) and duration_s > 0.0):
            raise InputError("duration_s", "a positive time [s]", duration_s)
        if isinstance(stride, bool) or int(stride) != stride or stride < 1:
            raise InputError("stride", "a positive integer", stride)
        if not (isinstance(stats_from_s, int | float) and 0.0 <= stats_from_s < duration_s):
            raise InputError("stats_from_s", "a time in [0, duration_s) [s]", stats_from_s)
        n = self.n
        y0 = np.concatenate([np.asarray(q0, float).ravel(), np.asarray(v0, float).ravel()])
        if y0.shape != (2 * n,):
            raise InputError("q0, v0", f"shapes ({n},) and ({n},)", y0.shape)
        steps = step_count(duration_s, dt_s)
        dt = dt_s
        start = time.perf_counter()
        table = self.system.vessel
        if not isinstance(table, MotionTable) or table.duration_s < steps * dt:
            table = MotionTable(table, steps * dt + dt)
        table_s = time.perf_counter() - start
        loop = self._module(table.knot_s)
        tab = np.ascontiguousarray(table.coefficients)
        stride = int(stride)
        kept = steps // stride + 1 + (1 if steps % stride else 0)
        efforts = self.nu if self.controller is not None else 0
        hist = np.zeros((kept, 2 * n + _AUX_COLS + efforts))
        stats = np.array([0.0, -np.inf, np.inf, 0.0, 0.0, 0.0, np.inf, 0.0,
                          0.0, 0.0, 0.0, 0.0, np.inf, -np.inf, -1.0, -1.0,
                          0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # fmt: skip
        par = self._parameters(y0, round(stats_from_s / dt))
        y = y0.copy()
        y_end = np.empty(2 * n)
        half, sixth = 0.5 * dt, dt / 6.0
        start = time.perf_counter()
        for lo in range(0, steps, int(chunk_steps)):
            count = min(int(chunk_steps), steps - lo)
            loop(y, lo, count, steps, stride, half, dt, sixth, tab, par, hist, stats, y_end)
            if stats[14] >= 0.0:
                w = self.system.winch
                raise NumericalError(
                    f"the winch's paid-out length left the drum's range [{w.min_length_m:g}, "
                    f"{w.capacity_m:g}] m",
                    time_s=float(stats[14]) * dt,
                    state=None,
                )
            if stats[15] >= 0.0 or not np.all(np.isfinite(y_end)):
                at = float(stats[15]) if stats[15] >= 0.0 else float(lo + count)
                raise NumericalError(
                    f"the rollout diverges (a coordinate or rate exceeds {DIVERGENCE_LIMIT:g} "
                    "or is not finite): the step or a controller gain is too large for the "
                    "loop it closes",
                    time_s=at * dt,
                    state=np.array(y_end),
                )
            y = y_end.copy()
        if steps == 0:
            loop(y, 0, 0, 0, stride, half, dt, sixth, tab, par, hist, stats, y_end)
        wall = time.perf_counter() - start
        idx = np.arange(0, steps + 1, stride)
        if idx[-1] != steps:
            idx = np.append(idx, steps)
        static = float(self.system.mass_kg * np.linalg.norm(self.system.gravity_m_s2))
        d_mean = stats[17] / stats[7]
        statistics = {
            "tension_mean_n": float(stats[0] / stats[7]),
            "tension_max_n": float(stats[1]),
            "tension_min_n": float(stats[2]),
            "tension_std_n": float(math.sqrt(max(stats[18] / stats[7] - d_mean * d_mean, 0.0))),
            "static_tension_n": static,
            "daf": float(stats[1] / static),
            "slack_intervals": int(stats[3]),
            "snaps": int(stats[4]),
            "sway_max_deg": float(np.degrees(np.arccos(min(1.0, max(-1.0, stats[6]))))),
        }
        if self.controller is not None:
            statistics.update(zip(EFFORT_STAT_KEYS, (float(x) for x in stats[19:22]), strict=True))
        if self.winch:
            statistics.update(
                winch_speed_max_m_s=float(stats[8]),
                winch_accel_max_m_s2=float(stats[9]),
                winch_power_max_w=float(stats[10]),
                winch_limited_steps=int(stats[11]),
                payout_min_m=float(stats[12]),
                payout_max_m=float(stats[13]),
            )
        m = 2 * n
        out = {
            "t": idx * dt,
            "q": hist[:, :n],
            "v": hist[:, n:m],
            "tension_n": hist[:, m],
            "stretch_m": hist[:, m + 1],
            "sway_deg": np.degrees(np.arccos(np.clip(hist[:, m + 2], -1.0, 1.0))),
            "statistics": statistics,
            "steps": steps,
            "counted_steps": int(stats[7]),
            "wall_s": wall,
            "table_s": table_s,
        }
        if efforts:
            out["u"] = hist[:, m + _AUX_COLS :]
        return out

    def _parameters(self, y0, k_from: int = 0) -> np.ndarray:
        """The kernel's run inputs: the drum's range, then the heave compensation's
        :meth:`bgcrane.control.ahc.AhcController.kernel_parameters` (:data:`_CONTROL_PARAMS`), so
        that one compiled kernel serves any gains, limits and targets; last the first step
        the statistics count."""
        par = np.zeros(3 + len(_CONTROL_PARAMS))
        ctrl = self.controller
        if self.winch:
            w = self.system.winch
            par[0], par[1] = w.min_length_m, w.capacity_m
            if ctrl is not None:
                par[2 : 2 + len(_CONTROL_PARAMS)] = ctrl.kernel_parameters()
        par[-1] = float(k_from)
        return par


def _tip(k: _K, c1, s1, c2, s2, c23, s23):

    return tip_terms(k.h, k.l1, k.l2, c1, s1, c2, s2, c23, s23)


class _SheaveCheck:
    """What :meth:`bgcrane.crane.batch_rhs.CraneEquations._sheave_on_jib_axis` reads of a
    rollout."""

    def __init__(self, system):
        h, l1, _ = system._tip
        self._l1, self._h = float(l1), float(h)


class _PythonModule:
    """The generated module run by Python (the ``python`` backend)."""

    def __init__(self, namespace):
        self._ns = namespace

    def function(self, name):
        return self._ns[name], 0.0
