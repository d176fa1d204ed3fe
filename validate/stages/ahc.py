"""Active heave compensation in the crane's report: ``ahc_hold`` and ``ahc_lowering``.

``ahc_hold``: the 20 t ball held at its world height on 5 m of wire for 10 minutes in an
irregular head sea (:data:`bgcrane.offshore.heave.AHC_HOLD`), compensation off (the winch holding
its length) and on, both on the compiled path; the key figure is the payload's heave reduction
1 − σ(z, on) / σ(z, off), with the winch's peak speed, acceleration and power and the residual
motion's spectrum. Its first seconds (compensation on) are run in MuJoCo too, the wire paid
out through the rig's winch slide (:func:`validate.engines.vessel_backend.load_vessel_model`), and
closed by the energy budget with the winch's work. A sweep of Hs shows where the winch
saturates and the compensation stops working.

``ahc_lowering``: the ball lowered at a constant world speed through the same sea with the
compensation on; the wire's tension must stay above DNV's slack-sling criterion.
"""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np

from bgcrane.crane.system import ACTUATORS
from bgcrane.numerics.integrators import Trajectory, integrate
from bgcrane.offshore.heave import AHC_HOLD, ahc_case, heave_reduction
from bgcrane.offshore.vessel_rollout import VesselRollout

from ..engines.probes import engine_wire_law
from ..engines.vessel_backend import VesselRig
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..results.tolerances import tolerance
from .scenario_runs import trajectory_errors
from .static_check import CheckResult, check_table
from .trajectories import measured_conditions
from .vessel_energy import vessel_budget

__all__ = [
    "AHC_CHECK_S",
    "AHC_SWEEP_HS_M",
    "SLACK_SLING_FRACTION",
    "ahc_hold",
    "ahc_lowering",
    "ahc_stage",
]

#: The first seconds of ``ahc_hold`` (on) run in MuJoCo and in the energy budget [s].
AHC_CHECK_S = 2.0
#: The saturation sweep: Hs [m] in a long head swell of Tp = :data:`AHC_SWEEP_TP_S` (the
#: vessel heaves with nearly the whole wave there; every Hs within DNV-RP-C205's steepness
#: limit, about 1/19 at 12 s), :data:`AHC_SWEEP_S` of each with compensation off and on.
AHC_SWEEP_HS_M = (2.0, 4.0, 6.0, 8.0, 10.0, 11.0)
AHC_SWEEP_TP_S = 12.0
AHC_SWEEP_S = 120.0
#: Keep every this many steps of the 10-minute runs.
AHC_STRIDE = 50
#: The required heave reduction (the level offshore AHC systems are sold on).
AHC_REQUIRED = 0.90
#: The slack-sling criterion of DNV-RP-H103 (Modelling and analysis of marine operations,
#: 2011; carried into DNV-ST-N001): snap loads are avoided when the dynamic (hydrodynamic)
#: force stays below 90 % of the static weight, i.e. the wire's tension above 10 % of it.
SLACK_SLING_FRACTION = 0.10
#: ``ahc_lowering``: the payout speed [m/s] and duration [s] (10 m lowered).
LOWERING_M_S = 0.2
LOWERING_S = 50.0


def _run(case, on: bool, duration_s: float, stride: int, **gains):

    c = case.controller(on, **gains)
    roll = VesselRollout(case.system, controller=c)
    return roll.run(case.q0, case.v0, dt_s=1e-3, duration_s=duration_s, stride=stride), roll


def _crane_coordinates(traj: Trajectory) -> Trajectory:
    """``traj`` of the crane with its winch with the crane's six coordinates (the three joints,
    the payload's centre) only, the payout left out, as :func:`trajectory_errors` reads them."""
    return dataclasses.replace(traj, q=traj.q[:, :6], v=traj.v[:, :6])


def _welch(x, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """Welch's one-sided power spectral density of x, as ``scipy.signal.welch``'s defaults
    compute it (periodic Hann window, half overlap, each segment's mean removed, density
    scaling): (f [Hz], P [x²/Hz]). Here so that the figure does not import scipy.signal
    (~0.5 s)."""
    x = np.asarray(x, float)
    step = nperseg - nperseg // 2
    starts = np.arange(0, len(x) - nperseg + 1, step)
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    seg = x[starts[:, None] + np.arange(nperseg)]
    seg = (seg - seg.mean(axis=1, keepdims=True)) * window
    p = np.abs(np.fft.rfft(seg, axis=1)) ** 2 / (fs * np.sum(window**2))
    p[:, 1 : None if nperseg % 2 else -1] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), p.mean(axis=0)


def _spectrum(t, z):
    fs = 1.0 / float(t[1] - t[0])
    f, p = _welch(z - np.mean(z), fs, min(len(z), int(120 * fs)))
    return 2.0 * np.pi * f, p / (2.0 * np.pi)  # ω [rad/s], S(ω) [m² s/rad]


def _sheave_height(case, out) -> np.ndarray:
    table, system = case.system.vessel, case.system
    return np.array(
        [
            table.at(float(t)).position[2] + (table.at(float(t)).rotation @ system.tip(q[:3])[0])[2]
            for t, q in zip(out["t"], out["q"], strict=True)
        ]
    )


def ahc_hold(law: str, *, duration_s: float | None = None) -> dict:
    """``ahc_hold``: the runs, the KPI, the MuJoCo check and the budget (see the module).

    Returns:
        dict: ``case``, ``off``, ``on`` (the compiled runs), ``reduction``, ``z_off``,
        ``z_on``, ``check`` (errors against MuJoCo over :data:`AHC_CHECK_S`, and
        ``budget_rel``), ``errors`` (:class:`validate.stages.scenario_runs.TrajectoryErrors`)
        and ``payout_error_m`` (the payout, native vs MuJoCo [m]), ``sweep`` (rows of Hs,
        reduction, limited fraction, peak speed).
    """

    cfg = dict(AHC_HOLD)
    if duration_s is not None:
        cfg["duration_s"] = float(duration_s)
    case = ahc_case(**cfg, wire_semantics=law)
    dur = case.duration_s
    off, _ = _run(case, False, dur, AHC_STRIDE)
    on, roll = _run(case, True, dur, AHC_STRIDE)
    settle = on["t"] >= min(30.0, dur / 4.0)  # the start-up transient left out of σ
    z_off, z_on = off["q"][settle, 5], on["q"][settle, 5]
    reduction = heave_reduction(z_off, z_on)
    # The first seconds against MuJoCo, and in the budget, on the same table.
    check_s = min(AHC_CHECK_S, dur)
    head, head_roll = _run(case, True, check_s, 1)
    c = case.controller(True)
    rig = VesselRig(
        case.system.vessel, damping_n_m_s=case.system.damping_n_m_s, actuators=ACTUATORS,
        winch=True,
    )  # fmt: skip
    rig.prepare(1e-3, check_s)
    mj = integrate(rig, case.q0, case.v0, dt_s=1e-3, duration_s=check_s, controller=c)
    # the efforts the kernel held over each step (AhcController's, traced)
    nat = Trajectory(
        head["t"],
        head["q"],
        head["v"],
        head["u"][:-1],
        wall_s=head["wall_s"],
        backend=head_roll.backend,
    )
    errors = trajectory_errors(_crane_coordinates(nat), _crane_coordinates(mj), joints=3)
    payout_error_m = float(np.max(np.abs(nat.q[:, 6] - mj.q[:, 6])))
    budget = vessel_budget(case.system, nat)
    sweep = []
    for hs in AHC_SWEEP_HS_M:
        sc = ahc_case(hs, AHC_SWEEP_TP_S, heading_deg=cfg["heading_deg"], duration_s=AHC_SWEEP_S,
                      payout_m=cfg["payout_m"], wire_semantics=law)  # fmt: skip
        a, _ = _run(sc, False, AHC_SWEEP_S, AHC_STRIDE)
        b, _ = _run(sc, True, AHC_SWEEP_S, AHC_STRIDE)
        keep = b["t"] >= 30.0
        st = b["statistics"]
        sweep.append(
            {
                "hs_m": hs,
                "tp_s": AHC_SWEEP_TP_S,
                "reduction": heave_reduction(a["q"][keep, 5], b["q"][keep, 5]),
                "limited_fraction": st["winch_limited_steps"] / b["steps"],
                "winch_speed_max_m_s": st["winch_speed_max_m_s"],
            }
        )
    return {
        "case": case,
        "off": off,
        "on": on,
        "settle_s": float(on["t"][settle][0]),
        "reduction": reduction,
        "sigma_off_m": float(np.std(z_off)),
        "sigma_on_m": float(np.std(z_on)),
        "check_s": check_s,
        "errors": errors,
        "payout_error_m": payout_error_m,
        "budget_rel": budget.budget_rel,
        "work_winch_j": float(budget.work_winch_j[-1]),
        "sweep": sweep,
        "compile_s": roll.compile_seconds,
    }


def ahc_lowering(law: str) -> dict:
    """``ahc_lowering``: the ball lowered :data:`LOWERING_M_S` for :data:`LOWERING_S` with
    the compensation on; the tension's minimum against the slack-sling criterion."""

    cfg = dict(AHC_HOLD, duration_s=LOWERING_S)
    case = ahc_case(**cfg, wire_semantics=law)
    out, _ = _run(case, True, LOWERING_S, AHC_STRIDE, lowering_m_s=LOWERING_M_S)
    z_ref = case.z_ref_m - LOWERING_M_S * out["t"]
    st = out["statistics"]
    return {
        "out": out,
        "lowered_m": float(out["q"][-1, 6] - out["q"][0, 6]),
        "tracking_sigma_m": float(np.std(out["q"][:, 5] - z_ref)),
        "tension_min_n": st["tension_min_n"],
        "static_n": st["static_tension_n"],
        "snaps": st["snaps"],
        "statistics": st,
    }


def _figures(hold, low, fig_dir: Path, name: str) -> list[str]:
    pyplot = plt()
    off, on = hold["off"], hold["on"]
    fig, axes = pyplot.subplots(4, 1, figsize=(9, 12))
    fig.subplots_adjust(hspace=0.35)
    ax = axes[0]
    t = on["t"]
    ax.plot(t, off["q"][:, 5] - hold["case"].z_ref_m, lw=0.7, label="payload, compensation off")
    ax.plot(t, on["q"][:, 5] - hold["case"].z_ref_m, lw=0.7, label="payload, compensation on")
    ax.set_ylabel("height − target [m]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.set_title(
        textwrap.fill(
            f"ahc_hold: 1 − σ_on/σ_off = {100 * hold['reduction']:.1f} % "
            f"(σ {hold['sigma_off_m']:.3f} m → {hold['sigma_on_m']:.4f} m)",
            95,
        ),
        fontsize=10,
    )
    ax = axes[1]
    ax.plot(t, on["v"][:, 6], lw=0.6, label="payout speed L̇₀ [m/s]")
    ax.plot(t, on["tension_n"] / on["statistics"]["static_tension_n"], lw=0.6,
            label="tension / m g")  # fmt: skip
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax = axes[2]
    for lab, run in (("off", off), ("on", on)):
        keep = run["t"] >= hold["settle_s"]
        w, s = _spectrum(run["t"][keep], run["q"][keep, 5])
        ax.semilogy(w, np.maximum(s, 1e-14), lw=0.9, label=f"payload heave, {lab}")
    ax.set_xlim(0.0, 3.0)
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("S(ω) [m² s/rad]")
    ax.legend(fontsize=8)
    ax = axes[3]
    hs = [r["hs_m"] for r in hold["sweep"]]
    ax.plot(hs, [100 * r["reduction"] for r in hold["sweep"]], "o-", label="heave reduction [%]")
    ax.plot(hs, [100 * r["limited_fraction"] for r in hold["sweep"]], "s--",
            label="steps the winch limited its command [%]")  # fmt: skip
    ax.axhline(100 * AHC_REQUIRED, color="0.5", ls=":", label="90 %")
    ax.set_xlabel(f"Hs [m] (head swell, Tp {AHC_SWEEP_TP_S:g} s; {AHC_SWEEP_S:g} s each)")
    ax.legend(fontsize=8)
    fname = f"{slug(name)}_ahc_hold.png"
    save(fig, fig_dir / fname)
    fig, ax = pyplot.subplots(1, 1, figsize=(9, 4))
    out = low["out"]
    ax.plot(out["t"], out["tension_n"] / 1e3, lw=0.7, label="tension")
    ax.axhline(SLACK_SLING_FRACTION * low["static_n"] / 1e3, color="r", ls="--",
               label="slack-sling criterion 0.1 m g")  # fmt: skip
    ax.axhline(low["static_n"] / 1e3, color="0.5", ls=":", label="m g")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("wire tension [kN]")
    ax.legend(fontsize=8)
    lname = f"{slug(name)}_ahc_lowering.png"
    save(fig, fig_dir / lname)
    return [fname, lname]


def ahc_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The shipped crane's heave compensation scenarios (RK4 only, like the vessel's)."""

    if not (run.shipped and run.name == "crane") or run.mjcf is None:
        return
    if opts.integrator != "rk4":
        run.sections.append(
            Section(
                f"{slug(run.name)}-ahc-not-run",
                f"{run.name}: the heave compensation scenarios were not run",
                [
                    Paragraph(
                        f"They run with RK4 only; this run asked for {opts.integrator}.", "warn"
                    )
                ],
            )
        )
        return
    law = engine_wire_law("crane").law
    tight = measured_conditions(run, opts)
    # --duration does not shorten it: the KPI is defined over the 10 minutes.
    hold = ahc_hold(law)
    low = ahc_lowering(law)
    on = hold["on"]["statistics"]
    err = hold["errors"]
    rows = [
        (
            f"ahc_hold: residual heave σ_on/σ_off (must be ≤ {1 - AHC_REQUIRED:g})",
            1.0 - hold["reduction"],
            1.0 - AHC_REQUIRED,
            "The required heave reduction, 1 − σ(z, on)/σ(z, off) ≥ 90 %: a requirement on "
            "the compensation, not an error bound.",
        ),
        (
            f"ahc_hold: joints native vs MuJoCo (first {hold['check_s']:g} s) [rad]",
            max(err.joint_max_rad),
            tolerance("vessel_trajectory").bound(tight),
            tolerance("vessel_trajectory").why,
        ),
        (
            f"ahc_hold: payload native vs MuJoCo (first {hold['check_s']:g} s) [m]",
            err.payload_max_m,
            tolerance("vessel_payload").bound(tight),
            tolerance("vessel_payload").why,
        ),
        (
            f"ahc_hold: energy budget with the winch's work (first {hold['check_s']:g} s)",
            hold["budget_rel"],
            tolerance("vessel_budget").bound(tight),
            tolerance("vessel_budget").why,
        ),
        (
            "ahc_lowering: 0.1 m g / minimum tension (slack-sling criterion, must be ≤ 1)",
            SLACK_SLING_FRACTION * low["static_n"] / max(low["tension_min_n"], 1e-300),
            1.0,
            "DNV-RP-H103's slack-sling criterion (dynamic force ≤ 0.9 of the static "
            "weight): the tension stays above 10 % of m g, so that no snap loads occur.",
        ),
    ]
    checks = []
    for label, value, bound, why in rows:
        c = CheckResult(
            f"{run.name}/{label}", "ahc", float(value), float(bound), why,
            bool(np.isfinite(value) and value <= bound),
        )  # fmt: skip
        checks.append(c)
        run.checks.append(c)
    run.data["ahc"] = {
        "ahc_hold": {
            "heave_reduction": hold["reduction"],
            "sigma_off_m": hold["sigma_off_m"],
            "sigma_on_m": hold["sigma_on_m"],
            "settle_s": hold["settle_s"],
            "duration_s": hold["case"].duration_s,
            "winch_speed_max_m_s": on["winch_speed_max_m_s"],
            "winch_accel_max_m_s2": on["winch_accel_max_m_s2"],
            "winch_power_max_w": on["winch_power_max_w"],
            "winch_limited_steps": on["winch_limited_steps"],
            "checked_s": hold["check_s"],
            "joint_max_error_rad": err.joint_max_rad,
            "payload_max_error_m": err.payload_max_m,
            "budget_rel": hold["budget_rel"],
            "work_winch_j": hold["work_winch_j"],
            "sweep": hold["sweep"],
            "wire_law": law,
        },
        "ahc_lowering": {
            "lowered_m": low["lowered_m"],
            "speed_m_s": LOWERING_M_S,
            "tracking_sigma_m": low["tracking_sigma_m"],
            "tension_min_n": low["tension_min_n"],
            "static_tension_n": low["static_n"],
            "slack_sling_fraction": SLACK_SLING_FRACTION,
            "snaps": low["snaps"],
        },
    }
    w = hold["case"].system.winch
    blocks: list[object] = [
        Paragraph(
            "Active heave compensation: the winch pays the wire out and hauls it in so that "
            "the payload keeps its world height while the deck heaves. The controller "
            "(bgcrane.control.ahc.AhcController) measures only what a crane's controller can: the "
            "vessel's motion at the crane from a motion reference unit, the joints' and the "
            "drum's encoders, and the wire tension from a load cell; it estimates the "
            "payload's height as if the wire hung plumb, and commands the drive's "
            "acceleration from the sheave's measured heave (feed-forward) and that estimate "
            f"(feedback), within the winch's limits ({w.max_speed_m_s:g} m/s, "
            f"{w.max_accel_m_s2:g} m/s², {w.max_power_w / 1e6:g} MW). ahc_hold: "
            f"{hold['case'].duration_s:g} s of JONSWAP Hs 2.5 m, Tp 8 s in head seas, the "
            "20 t ball on 5 m of wire (a 4.5 s pendulum: on 15 m it swings at the waves' "
            "peak, and the vertical motion of a swinging payload is what a plumb-line "
            "estimate cannot see), compensation off (winch holding) and on, both on the "
            "compiled path; σ is taken after the first "
            f"{hold['settle_s']:g} s. The first {hold['check_s']:g} s with compensation on "
            "are run in MuJoCo too (the wire continued into the jib to a carriage on a "
            "prescribed slide: MuJoCo's own wire law acts on the paid-out wire) and closed "
            "by the energy budget with the winch's work ∫ −F L̇₀ dt. ahc_lowering: the ball "
            f"lowered {LOWERING_M_S:g} m/s for {LOWERING_S:g} s through the same sea."
        ),
        check_table(checks, value="value", bound="bound"),
        Table(
            ["ahc_hold, compensation on", "value"],
            [
                ["heave reduction 1 − σ_on/σ_off", f"{100 * hold['reduction']:.2f} %"],
                ["σ(z) off / on [m]", f"{hold['sigma_off_m']:.3f} / {hold['sigma_on_m']:.4f}"],
                ["winch peak speed [m/s]", f"{on['winch_speed_max_m_s']:.2f}"],
                ["winch peak acceleration [m/s²]", f"{on['winch_accel_max_m_s2']:.2f}"],
                ["winch peak power [kW]", f"{on['winch_power_max_w'] / 1e3:.0f}"],
                ["steps the drive limited its command", f"{on['winch_limited_steps']}"],
                ["ahc_lowering: lowered [m]", f"{low['lowered_m']:.2f}"],
                ["ahc_lowering: σ(z − z_ref) [m]", f"{low['tracking_sigma_m']:.4f}"],
                [
                    "ahc_lowering: minimum tension / m g",
                    f"{low['tension_min_n'] / low['static_n']:.3f} (criterion ≥ "
                    f"{SLACK_SLING_FRACTION:g}; {low['snaps']} snaps)",
                ],
            ],
        ),
        Table(
            ["Hs [m]", "heave reduction", "steps limited", "winch peak speed [m/s]"],
            [
                [
                    f"{r['hs_m']:g}",
                    f"{100 * r['reduction']:.1f} %",
                    f"{100 * r['limited_fraction']:.2f} %",
                    f"{r['winch_speed_max_m_s']:.2f}",
                ]
                for r in hold["sweep"]
            ],
        ),
    ]
    if fig_dir is not None:
        hold_png, low_png = _figures(hold, low, fig_dir, run.name)
        blocks.append(
            Figure(
                hold_png,
                "ahc_hold: the payload's height against its target with compensation off "
                "and on; the payout speed and the tension over m g; the residual heave's "
                "spectrum; the Hs sweep, where the winch's limits take over.",
            )
        )
        blocks.append(Figure(low_png, "ahc_lowering: the tension against the slack-sling "
                                      "criterion."))  # fmt: skip
    run.sections.append(
        Section(f"{slug(run.name)}-ahc", f"{run.name}: active heave compensation", blocks)
    )
