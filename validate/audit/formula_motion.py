"""What a formula file's equations of motion do: its M, C q̇ (or C) and g solved for q̈ and run
free from rest, beside Pinocchio's aba on the robot file."""

from __future__ import annotations

import numpy as np

from bgcrane.errors import BgcraneError
from bgcrane.io.seed_published import evaluate_expression
from bgcrane.numerics.integrators import rk4_step

from ..engines.pinocchio_backend import PinocchioModel
from .formula_bind import bind
from .formula_file import FormulaFile

__all__ = ["equations_of_motion", "simulate_eom"]

#: Free motion of a formula file's equations of motion: duration [s], RK4 step [s].
EOM_DURATION_S, EOM_DT_S = 2.0, 2e-3


def equations_of_motion(ff: FormulaFile):
    """The file's M, C q̇ (or C) and g as one right-hand side q̈(q, q̇), when it has every
    entry of them readable (M as a whole or M[i,j] for all i ≤ j or all i, j; Cqd[i] or every
    C[i,j]; every g[i]); else None. The formulas are used as written."""
    n = ff.model.dof
    by_q = {}
    for f in ff.formulas:
        if f.expr is not None and not f.problem:
            by_q.setdefault(f.quantity.replace(" ", ""), f.expr)
    m_entries = {}
    if "M" in by_q:
        m_entries["whole"] = by_q["M"]
    else:
        for i in range(n):
            for j in range(n):
                e = by_q.get(f"M[{i + 1},{j + 1}]") or by_q.get(f"M[{j + 1},{i + 1}]")
                if e is None:
                    return None
                m_entries[(i, j)] = e
    cqd = [by_q.get(f"Cqd[{i + 1}]") for i in range(n)]
    c = {(i, j): by_q.get(f"C[{i + 1},{j + 1}]") for i in range(n) for j in range(n)}
    g = [by_q.get(f"g[{i + 1}]") for i in range(n)]
    if None in g or (None in cqd and None in c.values()):
        return None

    def qdd(q, v):
        values, _, _ = bind(ff, q[None], v[None], np.zeros((1, n)))
        if "whole" in m_entries:
            mm = evaluate_expression(m_entries["whole"], values).reshape(n, n)
        else:
            mm = np.array([[float(evaluate_expression(m_entries[i, j], values).ravel()[0])
                            for j in range(n)] for i in range(n)])  # fmt: skip
        if None not in cqd:
            b = np.array([float(evaluate_expression(e, values).ravel()[0]) for e in cqd])
        else:
            cm = np.array([[float(evaluate_expression(c[i, j], values).ravel()[0])
                            for j in range(n)] for i in range(n)])  # fmt: skip
            b = cm @ v
        b = b + np.array([float(evaluate_expression(e, values).ravel()[0]) for e in g])
        return np.linalg.solve(mm, -b)

    return qdd


class _Accelerations:
    """q̈(q, v) as the :class:`bgcrane.numerics.integrators.System` that ``rk4_step`` integrates."""

    nu = 0

    def __init__(self, fn, n: int):
        self.fn, self.n = fn, n

    def acceleration(self, q, v, u, *, implicit_dt: float = 0.0):
        return self.fn(q, v)


def simulate_eom(ff: FormulaFile):
    """Free motion (no effort) of the file's equations of motion beside Pinocchio's aba, RK4
    at :data:`EOM_DT_S` for :data:`EOM_DURATION_S` from 0.3 rad (0.1 m) on every joint, at
    rest; None when the file has no complete equations. Returns dict t, formulas (stops where
    it diverges), pinocchio, each (steps, n)."""

    rhs = equations_of_motion(ff)
    if rhs is None:
        return None
    model = ff.model
    ref = PinocchioModel(model.urdf_path, model.joint_names)
    n = model.dof
    q0 = np.array([0.3 if j.is_revolute else 0.1 for j in model.chain.joints])
    steps = round(EOM_DURATION_S / EOM_DT_S)
    out = {"t": np.arange(steps + 1) * EOM_DT_S}
    for name, f in (
        ("formulas", rhs),
        ("pinocchio", lambda q, v: ref.forward_dynamics(q, v, np.zeros(n))),
    ):
        system = _Accelerations(f, n)
        q, v, traj = q0.copy(), np.zeros(n), [q0.copy()]
        with np.errstate(all="ignore"):
            for _ in range(steps):
                try:
                    q, v = rk4_step(system, q, v, np.zeros(0), EOM_DT_S)
                except (np.linalg.LinAlgError, BgcraneError, ValueError):
                    break
                if not (np.all(np.isfinite(q)) and np.abs(q).max() < 1e3):
                    break
                traj.append(q.copy())
        out[name] = np.array(traj)
    return out
