"""The batch rollout of :class:`bgcrane.rigid.kernels.ModelKernels`: fixed-step RK4 over a
batch of initial states, the efforts held over each step, on the compiled C loop of
:meth:`bgcrane.rigid.kernel_source.KernelSource.rollout_c_source` or in numpy stages calling
the kernels' forward dynamics (a fixed base, or a free flyer with its root quaternion
integrated in R⁴ and normalized).
"""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError
from bgcrane.numerics.integrators import step_count
from bgcrane.numerics.spatial import check_root_quaternions

__all__ = ["KernelRollout"]


class KernelRollout:
    """The rollouts of :class:`bgcrane.rigid.kernels.ModelKernels` (a mixin: it runs the
    kernels, ``forward_dynamics``, ``_run``, ``_evaluate``, ``_c_libraries`` and ``_split``,
    of the class it is mixed into)."""

    def rollout(
        self,
        q0,
        v0,
        *,
        dt_s: float,
        duration_s: float,
        u=None,
        damping_n_m_s=None,
        record: bool = True,
    ) -> dict[str, np.ndarray]:
        """Fixed-step RK4 rollouts of a batch, joint efforts held over each step.

        q̈ = M⁻¹ (τ − D q̇ − C q̇ − g), the stages of :func:`bgcrane.numerics.integrators.rk4_step`.
        On a free flyer, y = (q, v) with dq/dt = :func:`bgcrane.rigid.newton_euler.
        configuration_rate`, the root quaternion integrated in R⁴ and divided by its norm in
        each stage's rates and after each step (:meth:`bgcrane.rigid.floating.FloatingModel.
        rollout`). On the ``c`` backend one compiled loop per batch row (threads over rows);
        otherwise a numpy RK4 over the batch, calling :meth:`forward_dynamics`.

        Args:
            q0, v0: initial states (batch, nq) and (batch, n) [rad, m; rad/s, m/s] (nq = n
                on a fixed base; a free flyer's q and v: :mod:`bgcrane.rigid.floating`).
            dt_s: the fixed step [s]. duration_s: the simulated time [s], a whole number of
                steps (steps = :func:`bgcrane.numerics.integrators.step_count` (duration_s,
                dt_s)).
            u: the inputs held over each step, here (nu = n) the generalized efforts τ
                [N m, N]: None (zero), (batch, n) held throughout, or (batch, steps, n), row
                k held over step k.
            damping_n_m_s: viscous damping (n,) [N m s/rad, N s/m], each velocity's; None:
                zero.
            record: keep every state (else only the first and last).

        Returns:
            dict: ``q`` (batch, steps + 1, nq), ``v`` (batch, steps + 1, n) with ``record``
            (else (batch, 1, ·): the initial state), ``q_end`` (batch, nq), ``v_end``
            (batch, n).

        Raises:
            InputError: shapes, a step not positive, a duration not a whole number of steps,
                negative damping, or (free flyer) a root quaternion off unit norm.
        """
        q0 = np.ascontiguousarray(np.atleast_2d(np.asarray(q0, dtype=float)))
        v0 = np.ascontiguousarray(np.atleast_2d(np.asarray(v0, dtype=float)))
        nq, n = self.nq, self.n
        batch = q0.shape[0]
        if q0.shape != (batch, nq) or v0.shape != (batch, n):
            raise InputError(
                "q0/v0", f"shapes (batch, {nq}) and (batch, {n})", (q0.shape, v0.shape)
            )
        if self.floating:
            check_root_quaternions(q0)
        steps = step_count(duration_s, dt_s)
        if u is None:
            u = np.zeros((batch, 1, n))
        tau = np.asarray(u, dtype=float)
        if tau.shape == (batch, n):
            tau = tau[:, None, :]
        if tau.shape not in ((batch, 1, n), (batch, steps, n)):
            raise InputError("u", f"None, ({batch}, {n}) or ({batch}, {steps}, {n})", tau.shape)
        per_step = tau.shape[1] == steps and steps > 1
        tau = np.ascontiguousarray(tau)
        d = np.zeros(n) if damping_n_m_s is None else np.asarray(damping_n_m_s, dtype=float)
        if d.shape != (n,) or np.any(d < 0):
            raise InputError("damping_n_m_s", f"{n} values >= 0", d)
        d = np.ascontiguousarray(d)
        rows = steps + 1 if record else 1
        qh, vh = np.empty((batch, rows, nq)), np.empty((batch, rows, n))
        y_end = np.empty((batch, nq + n))
        if self.backend == "c":
            fn = self._rollout_function()
            y0 = np.ascontiguousarray(np.concatenate([q0, v0], axis=1))

            def part(lo, hi):
                fn(
                    y0.ctypes.data, tau.ctypes.data, d.ctypes.data, int(per_step),
                    tau.shape[1], float(dt_s), steps, int(record), qh.ctypes.data,
                    vh.ctypes.data, y_end.ctypes.data, lo, hi,
                )  # fmt: skip

            self._split(batch, part)
        elif self.floating:
            self._floating_numpy_rollout(q0, v0, tau, per_step, d, dt_s, steps, qh, vh, y_end)
        else:
            q, v = q0.copy(), v0.copy()
            qh[:, 0], vh[:, 0] = q, v
            half, sixth = 0.5 * dt_s, dt_s / 6.0
            for k in range(steps):
                u = tau[:, k if per_step else 0]

                def acc(qs, vs, u=u):
                    return self.forward_dynamics(qs, vs, u - d * vs)

                a1 = acc(q, v)
                q2, v2 = q + half * v, v + half * a1
                a2 = acc(q2, v2)
                q3, v3 = q + half * v2, v + half * a2
                a3 = acc(q3, v3)
                q4, v4 = q + dt_s * v3, v + dt_s * a3
                a4 = acc(q4, v4)
                q = q + sixth * (((v + 2.0 * v2) + 2.0 * v3) + v4)
                v = v + sixth * (((a1 + 2.0 * a2) + 2.0 * a3) + a4)
                if record:
                    qh[:, k + 1], vh[:, k + 1] = q, v
            y_end[:, :n], y_end[:, n:] = q, v
        return {"q": qh, "v": vh, "q_end": y_end[:, :nq], "v_end": y_end[:, nq:]}

    def _columns(self, name: str, q, v=None) -> np.ndarray:
        """Block ``name`` of :meth:`_evaluate` on numpy columns of the batch, (batch, k)."""
        cols = [q[:, i] for i in range(q.shape[1])]
        vcols = cols if v is None else [v[:, i] for i in range(v.shape[1])]
        vals = self._evaluate(name, cols, vcols, vcols, np)
        return np.stack([np.broadcast_to(x, (q.shape[0],)) for x in vals], axis=1)

    def _floating_numpy_rollout(self, q0, v0, tau, per_step, d, dt_s, steps, qh, vh, y_end):
        """A free flyer's RK4 of :meth:`rollout` on numpy arrays (the C loop's stages)."""
        nq = self.nq
        q, v = q0.copy(), v0.copy()
        qh[:, 0], vh[:, 0] = q, v
        half, sixth = 0.5 * dt_s, dt_s / 6.0
        for k in range(steps):
            u = tau[:, k if per_step else 0]

            def rates(qs, vs, u=u):
                unit = self._columns("unit_quaternion", qs)
                qd = self._columns("configuration_rate", unit, vs)
                return qd, self._run("forward_dynamics", unit, vs, u - d * vs, checked=True)

            k1, a1 = rates(q, v)
            k2, a2 = rates(q + half * k1, v + half * a1)
            k3, a3 = rates(q + half * k2, v + half * a2)
            k4, a4 = rates(q + dt_s * k3, v + dt_s * a3)
            q = self._columns("unit_quaternion", q + sixth * (((k1 + 2.0 * k2) + 2.0 * k3) + k4))
            v = v + sixth * (((a1 + 2.0 * a2) + 2.0 * a3) + a4)
            if qh.shape[1] > 1:
                qh[:, k + 1], vh[:, k + 1] = q, v
        y_end[:, :nq], y_end[:, nq:] = q, v

    def _rollout_function(self):
        self._c_libraries(["rollout"])
        return self._compiled["rollout"]
