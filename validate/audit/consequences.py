"""What a wrong printed equation does: free motion of a model whose equations use it, beside
Pinocchio and MuJoCo from the same start, and the audit's figures of it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from bgcrane.errors import BgcraneError, ReportError
from bgcrane.io.seed_published import (
    FORMULAS,
    Formula,
    evaluate_expression,
)

from ..engines.mujoco_backend import simulate
from .cases import _System, _trig

__all__ = [
    "ROLES",
    "SIM_DURATION_S",
    "SIM_START",
    "audit_figures",
    "consequence_note",
    "simulate_consequence",
]


# =============================================================================== consequences
#: How a printed term enters the IC-field ṗ = ∂L/∂θ + E when its consequence is simulated.
ROLES = {
    "2.2.dL_dtheta": "dL_dq",
    "2.3.dL_dtheta": "dL_dq",
    "3.1.generalised_force": "dL_dq",
    "4.dT_dtheta": "dT_dq",
    "4.dV_dtheta": "dV_dq",
    "6.gravity_transformer": "gravity_matrix",
}


def _printed_rhs(f: Formula, system: str, sys_: _System, sym_fn: Callable) -> Callable | None:
    """q̈(q, v) of the model whose equations use the printed formula, or None."""
    role = ROLES.get(f.id)
    if not (f.eom and f.kind == "residual") and role is None:
        return None
    n = sys_.model.dof

    def residual(q, v, qdd):
        sym = sym_fn(q, v, qdd)
        value = evaluate_expression(f.expr, sym)  # type: ignore[arg-type]
        if role is None:
            return value.reshape(q.shape[0], -1)
        gen = sym
        value = value.reshape(q.shape[0], -1) if role != "gravity_matrix" else value
        if role == "dL_dq":
            dl = value
        elif role == "dT_dq":
            dl = value + gen["minus_dV_dq"]
        elif role == "dV_dq":
            dl = gen["dT_dq"] - value
        else:
            dl = gen["dT_dq"] + np.einsum("bij->bi", value)
        return gen["ddt_dL_dqdot"] - dl - gen["E"]

    def qdd_of(q, v):
        qs = np.repeat(q[None], n + 1, axis=0)
        vs = np.repeat(v[None], n + 1, axis=0)
        probes = np.vstack([np.zeros(n), np.eye(n)])
        r = residual(qs, vs, probes)
        a = (r[1:] - r[0]).T
        return np.linalg.solve(a, -r[0])

    return qdd_of


def _symbols_for(f: Formula, system: str, sys_: _System) -> Callable:
    """Symbols of a formula at arbitrary (q, v, q̈) with zero efforts (for simulation)."""

    def fn(q, v, qdd):
        tau = np.zeros_like(q)
        gen = sys_.bind(q, v, qdd, tau)
        if system == "pendulum":
            body = sys_.model.chain.bodies[0]
            tip = sys_.model.chain.frames[sys_.model.tip_frame].placement[:3, 3]
            gen.update(
                m=body.mass_kg, l=float(np.linalg.norm(tip)), th=q[:, 0], td=v[:, 0], tdd=qdd[:, 0]
            )
        elif system == "arm":
            chain = sys_.model.chain
            b1, b2 = chain.bodies
            ax = chain.joints[0].axis / np.linalg.norm(chain.joints[0].axis)
            gen.update(
                m1=b1.mass_kg,
                m2=b2.mass_kg,
                r1=float(b1.com_m[0]),
                r2=float(b2.com_m[0]),
                l1=float(chain.joints[1].origin[0, 3]),
                I1=float(ax @ b1.inertia_com @ ax),
                I2=float(ax @ b2.inertia_com @ ax),
                td1=v[:, 0],
                td2=v[:, 1],
                tdd1=qdd[:, 0],
                tdd2=qdd[:, 1],
                E1=tau[:, 0],
                E2=tau[:, 1],
                **_trig([q[:, 0], q[:, 1]]),
            )
        elif system == "crane":
            chain = sys_.model.chain
            _c, boom, jib = chain.bodies
            gen.update(
                m2=boom.mass_kg,
                m3=jib.mass_kg,
                l1=float(chain.joints[2].origin[0, 3]),
                r1=float(boom.com_m[0]),
                r2=float(jib.com_m[0]),
                dI_dtheta=sys_.model.coriolis_matrix(q, v),
                **{f"td{i + 1}": v[:, i] for i in range(3)},
                **_trig([q[:, 0], q[:, 1], q[:, 2]]),
            )
        return gen

    return fn


#: Initial states of the consequence simulations (rad, rad/s), free motion (no effort).
SIM_START = {
    "pendulum": (np.array([1.0]), np.array([0.0])),
    "arm": (np.array([0.3, 0.4]), np.array([0.0, 0.0])),
    "crane": (np.array([0.0, 0.6, -0.6]), np.array([0.2, 0.0, 0.0])),
}
SIM_DURATION_S = {"pendulum": 4.0, "arm": 3.0, "crane": 3.0}


def simulate_consequence(
    formula_id: str,
    system: str,
    *,
    duration_s: float | None = None,
    dt: float = 2e-3,
    cache: dict | None = None,
) -> dict[str, np.ndarray] | None:
    """Free motion of a model whose equations use one printed formula, beside the engines.

    The printed formula either is an equation of motion (solved for θ̈, as it is affine in θ̈)
    or supplies a term of the IC-field ṗ = ∂L/∂θ + E (:data:`ROLES`); the rest of the
    equations are the model's. The same start is run in Pinocchio (``aba``, RK45 in scipy) and
    in MuJoCo (RK4, ``dt``).

    Args:
        formula_id: the printed formula.
        system: 'pendulum', 'arm' or 'crane'.
        duration_s: simulated time [s] (default: the system's).
        dt: output and MuJoCo step [s].
        cache: a dict shared between calls: the engines' runs, which do not depend on the
            formula, are computed once per (system, duration, dt).

    Returns:
        dict with ``t``, ``printed``, ``pinocchio``, ``mujoco`` (each (steps, n) joint angles;
        ``printed`` stops where it diverges), or None when the formula cannot be simulated.
    """

    f = FORMULAS[formula_id]
    rng = np.random.default_rng(0)
    sys_ = _System(system, 2, rng)
    qdd_of = _printed_rhs(f, system, sys_, _symbols_for(f, system, sys_))
    if qdd_of is None:
        return None
    q0, v0 = SIM_START[system]
    T = duration_s or SIM_DURATION_S[system]
    t = np.arange(0.0, T + dt / 2, dt)
    n = len(q0)

    def f_printed(_t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([v, qdd_of(q, v)])

    def f_engine(_t, x):
        q, v = x[:n], x[n:]
        return np.concatenate([v, sys_.pin.forward_dynamics(q, v, np.zeros(n))])

    def blow_up(_t, x):
        return 1e3 - np.max(np.abs(x))

    blow_up.terminal = True  # type: ignore[attr-defined]
    x0 = np.concatenate([q0, v0])
    out: dict[str, np.ndarray] = {"t": t}
    with np.errstate(all="ignore"):
        try:
            # A figure of a wrong equation (it departs by O(1) from the engines): rtol 1e-4
            # moves its curves by at most 2e-3 rad against rtol 1e-6 (measured on every
            # figure; under a pixel), at 2.4x fewer evaluations of the printed formula, each
            # costing a millisecond.
            sol = solve_ivp(f_printed, (0, T), x0, t_eval=t, rtol=1e-4, atol=1e-6, events=blow_up)
            out["printed"] = sol.y[:n].T
            out["t_printed"] = sol.t
        except (np.linalg.LinAlgError, BgcraneError, ValueError):
            out["printed"] = np.zeros((0, n))
            out["t_printed"] = np.zeros(0)
    key = (system, T, dt)
    if cache is not None and key in cache:
        out.update(cache[key])
        return out
    ref = solve_ivp(f_engine, (0, T), x0, t_eval=t, rtol=1e-10, atol=1e-12)
    out["pinocchio"] = ref.y[:n].T
    try:
        mj = simulate(
            system,
            q0,
            v0,
            duration_s=T,
            dt_s=dt,
            integrator="rk4",
            without_payload=(system == "crane"),
        )
        out["mujoco"] = np.asarray(mj.q)[:, :n]
        out["t_mujoco"] = np.asarray(mj.t_s)
    except BgcraneError:
        pass
    if cache is not None:
        cache[key] = {k: out[k] for k in ("pinocchio", "mujoco", "t_mujoco") if k in out}
    return out


#: A printed equation "leaves" the engines' motion when a coordinate is this far off [rad].
LEAVES_RAD = 0.1


def consequence_note(sim: dict) -> str:
    """What a simulated consequence means, in one sentence (the report's "what this means")."""
    t, ref, got = sim["t"], sim["pinocchio"], sim["printed"]
    k = min(len(got), len(ref))
    if k == 0:
        return "As printed, the equations cannot be solved for the accelerations at the start."
    gap = np.abs(got[:k] - ref[:k]).max(axis=1)
    off = np.flatnonzero(gap > LEAVES_RAD)
    span = f"{t[-1]:g} s"
    if off.size == 0:
        return (f"As printed, the motion stays within {LEAVES_RAD:g} rad of Pinocchio's over "
                f"{span} (largest difference {gap.max():.2g} rad).")  # fmt: skip
    text = (f"As printed, the motion leaves Pinocchio's by more than {LEAVES_RAD:g} rad at "
            f"t = {t[off[0]]:.2g} s and is up to {gap.max():.2g} rad away")  # fmt: skip
    if k < len(t):
        return text + f"; it diverges at t = {sim['t_printed'][k - 1]:.2g} s."
    return text + f" within {span}."


def audit_figures(
    results: Sequence[dict], out_dir: str | Path, notes: dict[str, str] | None = None
) -> list[Path]:
    """Figures of the consequence of each disagreeing equation of motion (and IC-field term).

    Args:
        results: rows of :func:`run_audit`.
        out_dir: directory for the PNG files (created if missing).
        notes: filled, when given, with each figure's file name -> what it means
            (:func:`consequence_note`).

    Returns:
        The paths written, one per disagreeing (formula, system) that can be simulated.

    Raises:
        ReportError: the directory cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"cannot create {out}: {exc}") from None
    paths = []
    engine_runs: dict = {}
    for r in results:
        f = FORMULAS[r["formula_id"]]
        if r["verdict"] != "disagrees" or not (f.eom or f.id in ROLES):
            continue
        if r["system"] not in SIM_START:
            continue
        sim = simulate_consequence(f.id, r["system"], cache=engine_runs)
        if sim is None:
            continue
        n = sim["pinocchio"].shape[1]
        fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n + 0.8), sharex=True, squeeze=False)
        for i in range(n):
            ax = axes[i, 0]
            ax.plot(sim["t"], sim["pinocchio"][:, i], "k-", lw=2, label="Pinocchio (aba)")
            if "mujoco" in sim:
                ax.plot(sim["t_mujoco"], sim["mujoco"][:, i], "c--", lw=1.2, label="MuJoCo (RK4)")
            if len(sim["t_printed"]):
                ax.plot(sim["t_printed"], sim["printed"][:, i], "r-", lw=1.2, label="as printed")
            ax.set_ylabel(f"θ{i + 1} [rad]")
            ax.grid(alpha=0.3)
        axes[0, 0].legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        fig.suptitle(
            f"{f.id} ({r['system']}): free motion, printed equation vs engines", fontsize=10
        )
        fig.tight_layout()
        path = out / f"audit_{f.id.replace('.', '_')}_{r['system']}.png"
        try:
            fig.savefig(path, dpi=110)
        except OSError as exc:
            raise ReportError(f"cannot write {path}: {exc}") from None
        finally:
            plt.close(fig)
        paths.append(path)
        if notes is not None:
            notes[path.name] = consequence_note(sim)
    return paths
