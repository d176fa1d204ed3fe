"""Cross-check someone else's FMU against the engines (``validate --fmu FILE --map MAP.toml``).

The map (TOML, README "Checking someone else's FMU") says which of the FMU's variables are each
joint's angle, rate and effort, which inputs to drive and how, which parameters to set, and,
where the FMU exposes them, its mass matrix, Coriolis terms and IC-field effort. The robot file
(URDF, and MJCF for MuJoCo) is the same machine, written independently.

What is compared:

* **Dynamics at the FMU's own states** (every recorded state): its mass matrix against
  Pinocchio's ``crba``, its Coriolis term against ``computeCoriolisMatrix`` in the FMU's form
  (``momentum``: ṗ = C q̇ − G + τ, the 20-sim IC-field's, so C q̇ = ∂T/∂q = C_pinᵀ q̇;
  ``velocity``: M q̈ + C q̇ + g = τ, Pinocchio's own), and its IC-field effort ∂L/∂q against
  C_pinᵀ q̇ − g. Round-off, like the static checks.
* **Trajectories**: Pinocchio (ABA, RK4) and MuJoCo (RK4) are driven open loop with the joint
  efforts the FMU applied (read at each communication point, the mean of a step's two ends
  held over the step) from the FMU's initial state. The FMU's internals (its integrator, when
  it samples its inputs) are unknown, so the tolerance is not a guess: the whole comparison
  runs at the communication step h and at h/2, and the error must shrink as a sampling error
  does: ``e(h/2) ≤ 2 |e(h) − e(h/2)|`` (twice Richardson's estimate of e(h/2) for a first-order
  error). A model difference (a wrong inertia, a wrong axis) does not shrink and fails.
* **Energy**: T + V from Pinocchio at the FMU's states against the work of the joint efforts
  (actuators and the FMU's own joint friction and springs), with the same convergence test.
* **Port power**: a power bond's e·f at the FMU's ports against the power its actuator efforts
  deliver to the joints, instant by instant: equal to round-off for a power-conserving
  transmission.

An FMU is code: it runs in a child process (:mod:`validate.engines.fmu_sandbox`) with a time
limit, so that a crash, a hang or a NaN fails this stage with a message and the rest of the run
survives.

This module is the stage, its checks and figures; the map is read by
:mod:`validate.stages.fmu_map`, the child started by :mod:`validate.stages.fmu_runs`, and the
engines replay the FMU in :mod:`validate.stages.fmu_replays`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from bgcrane.errors import NumericalError

from ..engines.pinocchio_backend import PinocchioModel
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section
from ..results.tolerances import tolerance
from .fmu_map import FmuMap
from .fmu_replays import (
    Recorded,
    _cumtrapz,
    energy_balance,
    recorded,
    replay_mujoco,
    replay_pinocchio,
)
from .fmu_runs import run_sandboxed
from .static_check import CheckResult, check_table

__all__ = ["fmu_stage"]

#: Round-off floor of a replay's angle error [rad]: N ≤ 1e5 steps × ε × |q| ≲ 1e-10, ×10.
REPLAY_FLOOR_RAD = 1e-9
#: Round-off floor of the energy balance, relative: the same N ε argument.
ENERGY_FLOOR = 1e-9
#: Instantaneous port power against the joints' actuator power, relative to the largest:
#: both are sums of n products of the same state's numbers, ~n ε ≈ 1e-15; ×1000.
PORT_POWER_TOL = 1e-12


def _converged(e_h: float, e_h2: float, floor: float) -> float:
    """The tolerance of a comparison whose error must shrink with the step."""
    return max(2.0 * abs(e_h - e_h2), floor)


def _dynamics_checks(pm, fmap: FmuMap, rec: Recorded, label: str, CheckResult, reason):

    tol = tolerance("static").value
    checks, stride = [], max(1, len(rec.t) // 200)
    q, v = rec.q[::stride], rec.v[::stride]
    pin_m = pm.mass_matrix(q)
    pin_c = pm.coriolis_matrix(q, v)
    grav = pm.gravity_torque(q)
    cv = np.einsum("bji,bj->bi", pin_c, v)  # C_pinᵀ q̇ = ∂T/∂q (momentum form)
    if fmap.coriolis_form == "velocity":
        cv = np.einsum("bij,bj->bi", pin_c, v)
    rows = []
    if rec.mass is not None:
        err = np.abs(rec.mass[::stride] - pin_m).max() / np.abs(pin_m).max()
        rows.append(("M vs pinocchio crba", err, "the FMU's mass matrix at its own states"))
    if rec.coriolis is not None:
        fmu_cv = np.einsum("bij,bj->bi", rec.coriolis[::stride], v)
        scale = max(np.abs(cv).max(), 1e-300)
        err = np.abs(fmu_cv - cv).max() / scale
        what = "C_pinᵀ q̇ = ∂T/∂q" if fmap.coriolis_form == "momentum" else "C_pin q̇"
        rows.append((f"C q̇ vs pinocchio ({fmap.coriolis_form} form)", err, f"against {what}"))
    if rec.ic_effort is not None:
        ref = np.einsum("bji,bj->bi", pin_c, v) - grav
        err = np.abs(rec.ic_effort[::stride] - ref).max() / max(np.abs(ref).max(), 1e-300)
        rows.append(("IC-field effort vs pinocchio", err, "∂L/∂q against C_pinᵀ q̇ − g"))
    for name, err, note in rows:
        checks.append(
            CheckResult(f"{label}/{name}", "fmu", float(err), tol, reason, bool(err <= tol),
                        note=f"{note}, relative to the largest entry, {len(q)} states")
        )  # fmt: skip
    return checks


def fmu_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The ``fmu`` stage: run the FMU (sandboxed), replay it in the engines, check, report."""

    fmap = opts.fmu_map
    h = fmap.step_s
    runs = run_sandboxed(fmap, [h, h / 2.0])
    label = f"{run.name}/fmu"
    digest = hashlib.sha256(fmap.fmu.read_bytes()).hexdigest()
    data = {
        "fmu": str(fmap.fmu),
        "map": str(fmap.path),
        "sha256": digest,
        "step_s": h,
        "duration_s": fmap.duration_s,
        "runs": [
            {"step_s": r.step_s, "status": r.status, "message": r.message,
             "fault_time_s": r.fault_time_s, "steps": max(len(r.time_s) - 1, 0)}
            for r in runs
        ],
    }  # fmt: skip
    run.data["fmu"] = data
    bad = [r for r in runs if r.status != "ok"]
    if bad or len(runs) < 2:
        r = bad[0] if bad else runs[-1]
        kind = {
            "nan": "returned a non-finite value",
            "error": "failed",
            "crash": "crashed",
            "timeout": "hung",
        }[r.status]
        raise NumericalError(
            f"{fmap.fmu.name} (h = {r.step_s:g} s) {kind} in its child process (the rest of the "
            f"run is unaffected): {r.message}",
            time_s=r.fault_time_s,
        )
    pm = PinocchioModel(fmap.urdf, tuple(j.name for j in fmap.joints))
    pm.model.gravity.linear = np.array([0.0, 0.0, -fmap.gravity_m_s2])
    recs = [recorded(fmap, r) for r in runs]
    steps = [h, h / 2.0]
    reason_dyn = tolerance("static").reason
    checks = _dynamics_checks(pm, fmap, recs[1], label, CheckResult, reason_dyn)

    traj: dict[str, list] = {}
    engines = [("pinocchio", lambda rec, hh: replay_pinocchio(pm, rec, hh))]
    if fmap.mjcf is not None:
        names = [j.name for j in fmap.joints]
        engines.append(
            ("mujoco", lambda rec, hh: replay_mujoco(fmap.mjcf, names, rec, hh, fmap.gravity_m_s2))
        )
    for engine, replay in engines:
        qs = [replay(rec, hh) for rec, hh in zip(recs, steps, strict=True)]
        errs = [np.abs(qe - rec.q).max(axis=1) for qe, rec in zip(qs, recs, strict=True)]
        e1, e2 = float(errs[0].max()), float(errs[1].max())
        traj[engine] = [e1, e2, qs[1], errs]
        tol = _converged(e1, e2, REPLAY_FLOOR_RAD)
        checks.append(
            CheckResult(
                f"{label}/trajectory vs {engine} [rad]", "fmu", e2, tol,
                "The engine is driven open loop with the efforts the FMU applied, sampled at "
                "the communication points; that sampling errs to first order in the step, so "
                "the error must shrink with it: tolerance = 2 |e(h) − e(h/2)| (twice "
                f"Richardson's estimate of e(h/2)), at least {REPLAY_FLOOR_RAD:g} rad of "
                "round-off. A model difference does not shrink and fails.",
                bool(e2 <= tol),
                note=f"largest joint error over {fmap.duration_s:g} s: {e1:.3g} rad at "
                f"h = {h:g} s, {e2:.3g} rad at h/2",
            )
        )  # fmt: skip
    bal = [energy_balance(pm, rec, hh) for rec, hh in zip(recs, steps, strict=True)]
    tol = _converged(bal[0][0], bal[1][0], ENERGY_FLOOR)
    checks.append(
        CheckResult(
            f"{label}/energy balance", "fmu", bal[1][0], tol,
            "T + V of the robot file (Pinocchio) at the FMU's states against the work of the "
            "joint efforts (trapezoid on the communication grid), relative to the larger of "
            "the two; the same convergence test as the trajectories.",
            bool(bal[1][0] <= tol),
            note=f"{bal[0][0]:.3g} at h = {h:g} s, {bal[1][0]:.3g} at h/2",
        )
    )  # fmt: skip
    ratio = None
    rec = recs[1]
    if rec.port_power is not None:
        joint_power = np.sum(rec.tau_act * rec.v, axis=1)
        scale = max(np.abs(joint_power).max(), 1e-300)
        err = float(np.abs(rec.port_power - joint_power).max() / scale)
        big = np.abs(joint_power) > 0.01 * scale
        ratio = float(np.median(rec.port_power[big] / joint_power[big])) if big.any() else None
        checks.append(
            CheckResult(
                f"{label}/port power vs joint power", "fmu", err, PORT_POWER_TOL,
                "A power bond: Σ e·f at the FMU's ports must equal the power its actuator "
                "efforts deliver to the joints, instant by instant (both sums of n products of "
                "the same state's numbers: round-off ~n ε, ×1000).",
                bool(err <= PORT_POWER_TOL),
                note=("median port power / joint power = "
                      + (f"{ratio:.6g}" if ratio is not None else "n/a")),
            )
        )  # fmt: skip
    run.checks.extend(checks)
    data.update(
        trajectory_error_rad={k: [v[0], v[1]] for k, v in traj.items()},
        energy_error=[bal[0][0], bal[1][0]],
        port_power_ratio=ratio,
        states_checked=len(recs[1].t[:: max(1, len(recs[1].t) // 200)]),
    )
    blocks = [
        Paragraph(
            f"{fmap.fmu.name} (sha256 {digest[:12]}…) against {fmap.urdf.name}"
            + (f" and {fmap.mjcf.name}" if fmap.mjcf else "")
            + f", map {fmap.path.name}: {fmap.duration_s:g} s at communication steps h = {h:g} s"
            " and h/2, run in a child process. The engines replay the FMU's joint efforts "
            "open loop from its initial state; its mass matrix and Coriolis terms are compared "
            "with Pinocchio's at the FMU's own states."
        ),
        check_table(checks),
    ]
    if ratio is not None and abs(ratio - 1.0) > 1e-6:
        blocks.append(
            Paragraph(
                f"Finding: the ports deliver {1 / ratio:.6g} × the power they declare (e·f at "
                f"the ports is {ratio:.6g} × the actuators' power at the joints).", "warn"
            )
        )  # fmt: skip
    if fig_dir is not None:
        blocks += _figures(fig_dir, run.name, fmap, recs, traj, bal, steps)
    run.sections.append(Section(f"{run.name}-fmu", f"{run.name}: {fmap.fmu.name}", blocks))


def _figures(fig_dir: Path, name: str, fmap, recs, traj, bal, steps):

    pyplot = plt()
    rec = recs[1]
    n = len(fmap.joints)
    fig, axes = pyplot.subplots(n + 1, 1, figsize=(8, 1.9 * (n + 1)), sharex=True)
    for i, j in enumerate(fmap.joints):
        ax = axes[i]
        ax.plot(rec.t, rec.q[:, i], "k-", lw=2.2, label="FMU")
        for engine, (_, _, q, _) in traj.items():
            ax.plot(rec.t, q[:, i], "--", lw=1.2, label=engine)
        ax.set_ylabel(f"{j.name} [rad]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    ax = axes[-1]
    for engine, (_, _, _, errs) in traj.items():
        for r, e, hh in zip(recs, errs, steps, strict=True):
            ax.semilogy(r.t[1:], np.maximum(e[1:], 1e-17), label=f"{engine}, h = {hh:g} s")
    ax.set_ylabel("|q − q_FMU| [rad]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{fmap.fmu.name}: the FMU and the engines driven with its efforts")
    p1 = save(fig, fig_dir / f"{slug(name)}_fmu_trajectory.png")
    fig, ax = pyplot.subplots(figsize=(8, 3.2))
    _, de, work = bal[1]
    ax.plot(rec.t, de / 1e3, "k-", lw=2, label="ΔE = Δ(T + V), Pinocchio at the FMU's states")
    ax.plot(rec.t, work / 1e3, "--", label="∫ τ·q̇ dt (actuators + friction + springs)")
    if rec.port_power is not None:
        port_work = _cumtrapz(rec.port_power, steps[1])
        ax.plot(rec.t, port_work / 1e3, ":", lw=2, label="∫ e·f dt at the FMU's ports")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[kJ]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle("Energy: the robot file's energy against the work done on the FMU")
    p2 = save(fig, fig_dir / f"{slug(name)}_fmu_energy.png")
    return [
        Figure(p1.name, "Joint angles of the FMU and of the engines replaying its efforts; "
               "below, the error at both communication steps (it halves with the step)."),
        Figure(p2.name, "Energy of the robot file at the FMU's states against the work of the "
               "joint efforts and against the work declared at the FMU's ports."),
    ]  # fmt: skip
