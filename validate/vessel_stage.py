"""The crane on a moving vessel: native against MuJoCo, and what the sea does to the lift."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np

from .figures import plt, save, slug
from .report import Figure, Paragraph, Section, Table
from .static_check import CheckResult
from .tolerances import tolerance

__all__ = ["vessel_compare", "vessel_stage", "wire_statistics"]


def wire_statistics(t: np.ndarray, series: dict, static_n: float) -> dict[str, float]:
    """Tension figures of a run: mean, max, min [N], the dynamic amplification factor
    max / static, and the number of slack intervals (l ≤ l₀) and snaps (slack → taut).

    Args:
        t: times (T,) [s]. series: ``length``, ``stretch``, ``tension`` (T,).
        static_n: the static tension, the payload's weight m g [N].
    """
    tension = np.asarray(series["tension"])
    taut = np.asarray(series["stretch"]) > 0.0
    snaps = int(np.count_nonzero(taut[1:] & ~taut[:-1]))
    slack = int(np.count_nonzero(~taut[1:] & taut[:-1])) + int(not taut[0])
    return {
        "tension_mean_n": float(np.mean(tension)),
        "tension_max_n": float(np.max(tension)),
        "tension_min_n": float(np.min(tension)),
        "static_tension_n": float(static_n),
        "daf": float(np.max(tension) / static_n),
        "slack_intervals": slack,
        "snaps": snaps,
    }


def vessel_compare(scenario, *, dt: float, wire_semantics: str | None = None) -> dict:
    """Run a vessel scenario natively and in MuJoCo (the harness driving MuJoCo's stages on
    the prescribed vessel motion, :class:`validate.vessel_backend.VesselRig`), the same RK4
    and step on both sides.

    Returns:
        dict: ``native``, ``mujoco`` (trajectories), ``errors``
        (:func:`validate.rollouts.trajectory_errors`), ``wire_law``, ``series`` (the native
        wire along the run plus ``tip`` (T, 3) and ``sway_deg`` (T,) and the ``root`` (T, 3)
        position), ``statistics`` (:func:`wire_statistics`).
    """
    from bgcrane.integrators import integrate
    from bgcrane.scenarios import get_scenario

    from .rollouts import engine_law, trajectory_errors
    from .vessel_backend import VesselRig

    s = get_scenario(scenario) if isinstance(scenario, str) else scenario
    law = engine_law(s) if wire_semantics is None else wire_semantics
    system = s.native_system(wire_semantics=law)
    q0, v0 = np.array(s.q0, float), np.array(s.v0, float)
    kw = dict(dt=dt, duration_s=s.duration_s, controller=s.controller)
    nat = integrate(system, q0, v0, **kw)
    rig = VesselRig(s.vessel, damping_n_m_s=s.damping_n_m_s, actuators=s.actuators)
    mj = integrate(rig, q0, v0, **kw)
    t = nat["t"]
    cols = {k: [] for k in ("length", "stretch", "tension", "rate")}
    tip, root = np.empty((len(t), 3)), np.empty((len(t), 3))
    for k, (q, v) in enumerate(zip(nat["q"], nat["v"], strict=True)):
        base = s.vessel.at(float(t[k]))
        w = system.wire_on_vessel(q, v, base)
        for key in cols:
            cols[key].append(w[key])
        tip[k], root[k] = w["tip"], base.position
    series = {key: np.array(val) for key, val in cols.items()}
    d = nat["q"][:, 3:] - tip
    series.update(
        tip=tip, root=root, sway_deg=np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), -d[:, 2]))
    )
    static = system.mass_kg * float(np.linalg.norm(system.gravity_m_s2))
    budget = vessel_budget(system, nat)
    return {
        "budget": budget,
        "native": nat,
        "mujoco": mj,
        "errors": trajectory_errors(nat, mj, joints=3),
        "wire_law": law,
        "series": series,
        "statistics": wire_statistics(t, series, static),
    }


def vessel_budget(system, traj: dict) -> dict[str, object]:
    """The energy budget of a native run on the vessel, with the deck's work on the crane.

    E(t) − E(0) − W_act − W_base + W_diss = 0 for the exact solution of the held-control
    system: W_act = Σ u_k · Δ(lengths) exactly; W_base = Σ ½ dt (P(t_k) + P(t_{k+1})), both
    ends with the control u_k held over the step (the power is discontinuous where the control
    steps, so a rule across steps would be first order); W_diss by Simpson's rule. So the
    residual is RK4's error plus the trapezoid's O(dt²) on W_base.

    Returns:
        dict: ``residual`` (T,) [J], ``work_base`` (T,) [J], ``scale_j`` and ``budget_rel``
        (max |residual| over the largest of the kinetic energy, |W_base|, |W_act|).
    """
    from scipy.integrate import cumulative_simpson

    t, q, v, u = traj["t"], traj["q"], traj["v"], traj["u"]
    n = len(u)
    left = [system.vessel_energy(q[k], v[k], u[k], float(t[k])) for k in range(n)]
    last = system.vessel_energy(q[n], v[n], u[n - 1], float(t[n]))
    right = [system.vessel_energy(q[k + 1], v[k + 1], u[k], float(t[k + 1])) for k in range(n)]
    total = np.array([r["total"] for r in [*left, last]])
    p_left = np.array([r["base_power"] for r in left])
    p_right = np.array([r["base_power"] for r in right])
    w_base = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (p_left + p_right))])
    lengths = system.actuator_lengths(q)
    w_act = np.concatenate([[0.0], np.cumsum(np.sum(u * np.diff(lengths, axis=0), axis=1))])
    diss = np.array([r["dissipation"] for r in [*left, last]])
    w_diss = cumulative_simpson(diss, x=t, initial=0.0)
    residual = total - total[0] - w_act - w_base + w_diss
    kinetic = max(r["kinetic"] for r in [*left, last])
    scale = max(kinetic, float(np.max(np.abs(w_base))), float(np.max(np.abs(w_act))))
    return {
        "residual": residual,
        "work_base": w_base,
        "scale_j": scale,
        "budget_rel": float(np.max(np.abs(residual)) / scale),
    }


def _figure(res: dict, path: Path, title: str) -> Path:
    pyplot = plt()
    nat, ser = res["native"], res["series"]
    t = nat["t"]
    fig, axes = pyplot.subplots(4, 1, figsize=(9, 11), sharex=True)
    ax = axes[0]
    ax.plot(t, ser["root"][:, 2], label="crane root (deck) height")
    ax.plot(t, ser["tip"][:, 2] - ser["tip"][0, 2], label="sheave height − start")
    ax.plot(t, nat["q"][:, 5] - nat["q"][0, 5], label="payload height − start")
    ax.set_ylabel("[m]")
    ax.legend(fontsize=8)
    ax.set_title(textwrap.fill(title, 95), fontsize=10)
    ax = axes[1]
    tiny = 1e-18
    err = res["errors"]
    for i, name in enumerate(("slew", "luff", "knuckle")):
        ax.semilogy(t, np.maximum(np.abs(err["joint_error_rad"][:, i]), tiny), lw=1, label=name)
    ax.semilogy(t, np.maximum(err["payload_error_m"], tiny), lw=1, color="k", label="payload [m]")
    ax.set_ylabel("|native − MuJoCo|")
    ax.legend(fontsize=8, ncol=4)
    axes[2].plot(t, ser["sway_deg"])
    axes[2].set_ylabel("wire from vertical [deg]")
    ax = axes[3]
    ax.plot(t, ser["tension"] / 1e3, label="tension")
    ax.axhline(res["statistics"]["static_tension_n"] / 1e3, color="0.5", ls="--", label="m g")
    ax.set_ylabel("wire tension [kN]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    return save(fig, path)


def vessel_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The shipped crane's vessel scenarios: native vs MuJoCo on the moving deck, with the
    sea's effect on the lift (tension, dynamic amplification, sway, slack and snaps)."""
    from bgcrane.scenarios import VESSEL_SCENARIOS, get_scenario

    from .rollout_stage import measured_conditions

    if not (run.shipped and run.name == "crane") or run.mjcf is None:
        return
    if opts.integrator != "rk4":
        # Said in the report, not passed over in silence: no check is made, none is counted.
        run.sections.append(
            Section(
                f"{slug(run.name)}-vessel-not-run",
                f"{run.name}: the vessel scenarios were not run",
                [
                    Paragraph(
                        f"The vessel scenarios run with RK4 only (the harness drives MuJoCo's "
                        f"stages on the prescribed deck motion with an explicit method); this "
                        f"run asked for {opts.integrator}.",
                        "warn",
                    )
                ],
            )
        )
        return
    tight = measured_conditions(run, opts)
    data = []
    scenarios = []
    for name in VESSEL_SCENARIOS:
        s = get_scenario(name)
        if opts.duration_s is not None:
            s = dataclasses.replace(s, duration_s=opts.duration_s)
        scenarios.append(s)
    if opts.sea is not None:
        from bgcrane.scenarios import vessel_irregular

        from .cli import VESSEL_IRREGULAR_S

        duration = opts.duration_s or VESSEL_IRREGULAR_S
        scenarios.append(
            vessel_irregular(
                *opts.sea, heading_deg=opts.heading_deg, duration_s=duration, seed=opts.seed
            )
        )
    for s in scenarios:
        name = s.name
        res = vessel_compare(s, dt=opts.dt_s)
        err, st = res["errors"], res["statistics"]
        checks = []
        for label, value, key in (
            ("joints native vs MuJoCo [rad]", max(err["joint_max_rad"]), "vessel_trajectory"),
            ("payload native vs MuJoCo [m]", err["payload_max_m"], "vessel_payload"),
            (
                "energy budget with the deck's work (RK4, native)",
                res["budget"]["budget_rel"],
                "vessel_budget",
            ),
        ):
            t = tolerance(key)
            bound = t.bound(tight and name in VESSEL_SCENARIOS)  # measured there only
            c = CheckResult(
                f"{run.name}/{name}: {label}",
                "rollout",
                float(value),
                bound,
                t.why,
                bool(np.isfinite(value) and value <= bound),
            )
            checks.append(c)
            run.checks.append(c)
        data.append(
            {
                "name": name,
                "description": s.description,
                "duration_s": s.duration_s,
                "dt_s": opts.dt_s,
                "wire_law": res["wire_law"],
                "joint_max_error_rad": err["joint_max_rad"],
                "payload_max_error_m": err["payload_max_m"],
                "statistics": st,
                "budget_rel": res["budget"]["budget_rel"],
                "work_base_j": float(res["budget"]["work_base"][-1]),
            }
        )
        blocks: list[object] = [
            Paragraph(
                f"{name} ({s.duration_s:g} s, RK4 at {opts.dt_s:g} s): {s.description} "
                "MuJoCo has no exact prescribed motion (a mocap weld or joint equalities are "
                "soft constraints), so the harness puts the pedestal on a free joint, writes "
                "the vessel's pose and velocity into it at each RK4 stage, and solves MuJoCo's "
                "own mass matrix and forces (mj_forward) for the crane and payload with the "
                "vessel's acceleration prescribed; the native side uses Newton-Euler in the "
                "moving root frame. Both take the same stages, so they agree to round-off. "
                "The native energy budget counts the work the deck does on the crane, "
                "W_base = ∫ W·V₀ dt (W the wrench the deck applies at the crane's root, V₀ "
                "the root's twist)."
            ),
            Table(
                ["check", "error", "tolerance", "verdict"],
                [[c.name.split("/", 1)[1], c.error, c.tolerance, c.passed] for c in checks],
                ["pass" if c.passed else "fail" for c in checks],
            ),
            Table(
                ["wire tension", "value"],
                [
                    ["mean [kN]", f"{st['tension_mean_n'] / 1e3:.1f}"],
                    ["max [kN]", f"{st['tension_max_n'] / 1e3:.1f}"],
                    ["min [kN]", f"{st['tension_min_n'] / 1e3:.1f}"],
                    ["static m g [kN]", f"{st['static_tension_n'] / 1e3:.1f}"],
                    ["dynamic amplification max / static", f"{st['daf']:.3f}"],
                    ["slack intervals / snaps", f"{st['slack_intervals']} / {st['snaps']}"],
                    ["largest sway [deg]", f"{float(np.max(res['series']['sway_deg'])):.2f}"],
                ],
            ),
        ]
        if fig_dir is not None:
            fname = f"{slug(run.name)}_{slug(name)}.png"
            _figure(res, fig_dir / fname, f"{name}: {s.description}")
            blocks.append(
                Figure(
                    fname,
                    "The deck, sheave and payload heights; native − MuJoCo against time; the "
                    "wire's angle from the vertical; the wire tension against the static m g.",
                )
            )
        run.sections.append(
            Section(f"{slug(run.name)}-{slug(name)}", f"{run.name}: {name} on the vessel", blocks)
        )
    run.data["vessel_scenarios"] = data
