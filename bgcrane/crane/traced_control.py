"""The crane's feedback controller traced for the compiled loops.

With a feedback controller (:class:`bgcrane.control.lift.LiftController`) the controller's one
source, its ``effort``, is traced into straight-line scalar source (:func:`control_source`) and
evaluated at each step's start state in the loop ``rollout_feedback`` (:func:`_feedback_loop`:
the RK4 loop of :func:`bgcrane.numerics.emit.rk4_module_source` with the efforts computed,
not read), its reference sampled per step (:func:`reference_rows`).
:class:`CompiledController` is the traced controller for a stepping loop elsewhere (MuJoCo's).
:class:`bgcrane.crane.rollout.CraneRollout` compiles these with its right-hand side.
"""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics import codegen, emit, numba_jit
from bgcrane.numerics.integrators import step_count

__all__ = ["REFERENCE_WIDTH", "CompiledController", "control_source", "reference_rows"]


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


def reference_rows(controller, dt_s: float, steps: int) -> np.ndarray:
    """A LiftController's reference at each step's start, shape (steps, 9): θ_ref, θ̇_ref,
    θ̈_ref [rad, rad/s, rad/s²] of :meth:`~bgcrane.control.lift.LiftController.reference` at
    t_k = k dt_s as :func:`bgcrane.numerics.integrators.integrate` forms it, k < steps.

    The reference is a pure function of time, so it is sampled, not traced; once per
    controller, step and count in this process (read-only: shared).
    """
    dt = dt_s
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
        dt_s, duration_s: the grid t_k = k dt_s [s], k < steps =
            :func:`bgcrane.numerics.integrators.step_count` (duration_s, dt_s), at which the
            reference is sampled once (:func:`reference_rows`); at any other t it is evaluated
            there.

    Attributes:
        controller: the controller. compile_seconds: the time its compile (or load from the
            kernel cache) took [s].

    Raises:
        InputError: not a LiftController, a duration not a whole number of steps, or numba
            missing.
    """

    def __init__(self, controller, *, dt_s: float, duration_s: float):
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
        self._dt = float(dt_s)
        self._rows = reference_rows(controller, dt_s, step_count(duration_s, dt_s))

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
