"""Fast batched RK4 rollouts of the crane with the wire and payload.

* :class:`CraneRollout`: fixed-step RK4 rollouts of the right-hand side of
  :class:`bgcrane.crane.system.CraneSystem` (crane, lifting wire, ball payload, cylinders, slew
  motor, joint damping; :class:`bgcrane.crane.batch_rhs.CraneEquations`, its base class) for a
  batch of states with MuJoCo's ``mj_RungeKutta`` semantics (controls held over each step),
  the arithmetic of :func:`bgcrane.numerics.integrators.rk4_step`.
  Two backends evaluate the same source, :meth:`CraneRollout._rhs`: numpy over the whole
  batch, or, with numba installed (the ``jit`` extra), a compiled kernel: ``_rhs`` is
  traced once into straight-line scalar source (:mod:`bgcrane.numerics.codegen`, constants written
  exactly by ``repr``), which numba compiles with IEEE semantics together with the RK4 loop,
  one state at a time, the batch shared by threads (the loop releases the GIL).
  With a feedback controller (``controller=``, :class:`bgcrane.control.lift.LiftController`)
  the controller's one source, its ``effort``, is traced into the same kernel and evaluated
  at each step's start state (:func:`bgcrane.crane.traced_control.control_source`, the loop
  ``rollout_feedback``: the RK4 loop above with the efforts computed, not read), its reference
  sampled per step.

The tests (``tests/test_fast_paths.py``) check the right-hand side against
``CraneSystem.acceleration`` (the closed form, whose tip and wire formulas the rollout
evaluates in batched form), and rollouts against ``integrators.integrate`` and MuJoCo.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from bgcrane.crane.batch_rhs import CraneEquations
from bgcrane.crane.traced_control import (
    _CONTROL_ROWS,
    _FEEDBACK_HELPERS,
    _FEEDBACK_SIGNATURES,
    REFERENCE_WIDTH,
    _feedback_controller,
    _feedback_loop,
    control_source,
    reference_rows,
)
from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics import codegen, numba_jit
from bgcrane.numerics.integrators import step_count

__all__ = ["BACKENDS", "CraneRollout"]

#: Backends of :class:`CraneRollout`.
BACKENDS = ("auto", "numba", "numpy")


class CraneRollout(CraneEquations):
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

    def __init__(
        self, system=None, *, payload: bool = True, backend: str = "auto", controller=None
    ):
        backend = numba_jit.resolve_backend(backend, BACKENDS, "numpy")
        self.backend = backend
        self.compile_seconds = 0.0
        self._kernels: dict[bool | str, numba_jit.CompiledModule] = {}
        self.controller = _feedback_controller(controller)
        super().__init__(system, payload=payload)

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
            "u",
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

    def reference_rows(self, dt_s: float, steps: int) -> np.ndarray:
        """The controller's reference at each step's start, (steps, 9): :func:`reference_rows`."""
        return reference_rows(self.controller, dt_s, steps)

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
        dt_s: float,
        duration_s: float,
        u=None,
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
            dt_s: step [s].
            duration_s: simulated time [s], a whole number of steps:
                :func:`bgcrane.numerics.integrators.step_count` (duration_s, dt_s) of them.
            u: the efforts held over each step (slew torque [N m], cylinder forces [N]):
                None (no effort), held for the whole run, shape (3,) or (batch, 3), or one
                row per step as ``mujoco.rollout``'s ``control``, shape (batch, steps, 3).
                With a :attr:`controller`: None (the controller gives the efforts).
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
            InputError: bad shapes, step, duration (not a whole number of steps) or thread
                count; efforts given with a controller, or a reference without one.
            NumericalError: a state became NaN or Inf (with ``checked``).
        """
        steps = step_count(duration_s, dt_s)
        dt = dt_s
        qb = self._batch("q0", q0)
        batch = qb.shape[0]
        vb = self._batch("v0", v0, batch)
        nthreads = self._threads(threads, batch)
        efforts = None
        if self.controller is not None:
            if u is not None:
                raise InputError("u", "None: the controller gives the efforts", "efforts")
            ref = self._reference(reference, dt, steps)
            run = self._feedback_numba if self.backend == "numba" else self._feedback_numpy
            q, v, efforts, wall = run(qb, vb, ref, dt, steps, record, nthreads)
        elif reference is not None:
            raise InputError("reference", "None without a controller", "a reference")
        elif self.backend == "numba":
            u_rows, per_step = self._control_rows(u, batch, steps)
            q, v, wall = self._rollout_numba(qb, vb, u_rows, per_step, dt, steps, record, nthreads)
        else:
            u_all, per_step = self._controls(u, batch, steps)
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
