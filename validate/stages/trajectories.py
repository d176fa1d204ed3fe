"""The rollout stage: every scenario of a model run natively and in MuJoCo, with figures."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np

from bgcrane.io.equipment import load_equipment
from bgcrane.rigid.chain_system import ChainSystem
from bgcrane.scenarios import get_scenario, scenario_names

from ..engines import mujoco_backend
from ..engines.mujoco_backend import load_model
from ..engines.mujoco_scene import body_poses, scene_model
from ..engines.probes import engine_wire_law
from ..report.animation import crane_lift_animation
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..report.view3d import LICENSE_FILE, ViewTrack, license_text, not_built, view_block
from ..results.tolerances import tolerance
from .diagnosis import describe
from .geometry import joint_mismatch
from .scenario_runs import (
    _native_post,
    budget,
    compare,
    diagnose_run,
    energy_metrics,
    integrate_native,
    run_native,
    run_reference,
    trajectory_errors,
)
from .static_check import CheckResult, check_table
from .wire_laws import wire_law_blocks, wire_law_runs

__all__ = ["rollout_stage", "scenario_figure"]


#: The conditions under which the shipped models' errors were measured
#: (validate.results.tolerances.MEASURED_BY): the default step and durations.
MEASURED_DT_S = 1e-3


def measured_conditions(run, opts) -> bool:
    """True when a run of a shipped model is under the measured conditions, so that the
    shipped bounds apply (:meth:`validate.results.tolerances.Tolerance.bound`); a user's model, or
    another step or duration, is judged by the general bounds."""
    return bool(run.shipped and opts.dt_s == MEASURED_DT_S and opts.duration_s is None)


def _check(
    run, name: str, error: float, tol_key: str, *, tight: bool, note: str = ""
) -> CheckResult:
    t = tolerance(tol_key)
    value = t.bound(tight, case=name.split(":", 1)[0])
    ok = bool(np.isfinite(error) and error <= value)
    c = CheckResult(f"{run.name}/{name}", "rollout", float(error), value, t.why, ok, note=note)
    run.checks.append(c)
    return c


def _entry(name: str, description: str, duration_s: float, opts, err, en: dict, em: dict) -> dict:
    """The JSON-ready summary of one scenario run (README, "JSON results")."""
    return {
        "name": name,
        "description": description,
        "duration_s": duration_s,
        "dt_s": opts.dt_s,
        "integrator": opts.integrator,
        "joint_max_error_rad": err.joint_max_rad,
        "joint_rms_error_rad": err.joint_rms_rad,
        "energy_native": {k: float(v) for k, v in en.items()},
        "energy_mujoco": {k: float(v) for k, v in em.items()},
    }


def _drift_ratio_check(run, name: str, en: dict, em: dict, *, tight: bool) -> CheckResult:
    """Native energy drift over MuJoCo's on the same scenario, integrator and step."""
    ratio = en["drift_rel"] / max(em["drift_rel"], 1e-300)
    return _check(
        run,
        f"{name}: native drift / MuJoCo drift",
        ratio,
        "drift_ratio",
        tight=tight,
        note=f"MuJoCo drift {em['drift_rel']:.2e}",
    )


def _sway_deg(q: np.ndarray, tip_m: np.ndarray) -> np.ndarray:
    """Angle of the wire from the vertical [deg], from the payload centre q[:, 3:6] and the
    sheave positions, shapes (T, 3)."""
    d = q[:, 3:6] - tip_m
    return np.degrees(np.arctan2(np.hypot(d[:, 0], d[:, 1]), -d[:, 2]))


def scenario_figure(res: dict, path: Path, *, title: str, tip=None) -> Path:
    """Trajectories (native over MuJoCo), their error against time (log), and the energy;
    with a payload also the wire's sway from the vertical.

    Args:
        res: the result of :func:`validate.stages.scenario_runs.compare`.
        path: the PNG to write.
        title: figure title.
        tip: with a payload, a function from joint angles (T, 3) to the sheave's world
            positions (T, 3) [m].
    """
    pyplot = plt()
    nat, mj = res["native"], res["mujoco"]
    t = nat.t_s
    names = list(nat.coordinate_names or [f"q{i}" for i in range(nat.q.shape[1])])
    joints = res["errors"].joint_error_rad.shape[1]
    sway = tip is not None and nat.q.shape[1] == joints + 3
    rows = 4 if sway else 3
    fig, axes = pyplot.subplots(rows, 1, figsize=(9, 3.1 * rows + 0.2), sharex=True)
    if sway:
        ax = axes[3]
        ax.plot(t, _sway_deg(nat.q, tip(nat.q[:, :joints])), lw=1.6, label="native")
        ax.plot(
            t,
            _sway_deg(mj.q, tip(mj.q[:, :joints])),
            lw=1.0,
            ls="--",
            color="k",
            label="MuJoCo",
        )
        ax.set_ylabel("wire from vertical [deg]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8, loc="upper right")
    ax = axes[0]
    for i in range(joints):
        ax.plot(t, nat.q[:, i], lw=1.6, label=f"{names[i]} native")
        ax.plot(t, mj.q[:, i], lw=1.0, ls="--", color="k", alpha=0.7)
    ax.plot([], [], ls="--", color="k", label="MuJoCo (dashed)")
    ax.set_ylabel("joint angle [rad]")
    ax.legend(fontsize=8, ncol=4, loc="upper right")
    ax.set_title(textwrap.fill(title, 95), fontsize=10)
    ax = axes[1]
    tiny = 1e-18
    for i in range(joints):
        ax.semilogy(
            t,
            np.maximum(np.abs(res["errors"].joint_error_rad[:, i]), tiny),
            lw=1.0,
            label=f"{names[i]} [rad]",
        )
    if res["errors"].payload_error_m is not None:
        ax.semilogy(
            t,
            np.maximum(res["errors"].payload_error_m, tiny),
            lw=1.0,
            color="k",
            label="payload [m]",
        )
    ax.set_ylabel("|native − MuJoCo|")
    ax.set_ylim(bottom=tiny)
    ax.legend(fontsize=8, ncol=4, loc="upper left")
    ax = axes[2]
    for traj, label, ls in ((nat, "native", "-"), (mj, "MuJoCo", "--")):
        e = np.asarray(traj.energy["total"])
        ax.plot(t, e - e[0], ls=ls, label=f"E(t) − E(0), {label}")
    if "budget" in res:
        ax.plot(
            t,
            res["budget"]["work_actuators"] - res["budget"]["work_dissipated"],
            lw=0.8,
            color="0.4",
            label="W_act − W_diss (native)",
        )
    if not sway:
        ax.set_xlabel("t [s]")
    ax.set_ylabel("energy [J]")
    ax.legend(fontsize=8, loc="best")
    return save(fig, path)


#: Simulated time of the free-motion rollout of a user's own chain [s] (on the compiled
#: kernels ~µs per RK4 step; the generic builder, where there is no C compiler, ~1 ms).
USER_DURATION_S = 2.0
#: A free-falling robot is often chaotic: two native runs from states this far apart [rad, m]
#: (a few hundred ulps of a joint angle) say how fast round-off alone grows...
CHAOS_PROBE = 1e-13
#: ...and the comparison is judged while they stay closer than this [rad, m] (a tenth of the
#: trajectory bound): beyond it no engine comparison can tell a model error from round-off.
CHAOS_LIMIT = 1e-9


def user_rollout(run, model, opts, fig_dir: Path | None) -> None:
    """A user's URDF + MJCF: free motion from a seeded random state, both sides, same step."""

    rng = np.random.default_rng(opts.seed)
    q0 = rng.uniform(-0.5, 0.5, model.dof)
    v0 = np.zeros(model.dof)
    duration = opts.duration_s or USER_DURATION_S
    system = ChainSystem(model, dynamics="model")

    def native(q_start):  # the compiled kernels where bgcrane has them (native_backend)
        return _native_post(
            system,
            integrate_native(
                system, q_start, v0, dt_s=opts.dt_s, duration_s=duration, method=opts.integrator
            ),
        )

    nat = native(q0)
    mj = mujoco_backend.simulate(
        run.mjcf, q0, v0, duration_s=duration, dt_s=opts.dt_s, integrator=opts.integrator
    )
    mj = dataclasses.replace(mj, energy={**mj.energy, "wire": mj.energy["tendon"]})
    err = trajectory_errors(nat, mj, joints=model.dof)
    en, em = energy_metrics(nat), energy_metrics(mj)
    name = "free_motion"
    # The horizon over which the two sides can be judged: until two native runs CHAOS_PROBE
    # apart separate by CHAOS_LIMIT (the whole run for a machine that is not chaotic).
    probe = native(q0 + CHAOS_PROBE * rng.choice([-1.0, 1.0], model.dof))
    apart = np.abs(probe.q[:, : model.dof] - nat.q[:, : model.dof]).max(axis=1)
    over = np.flatnonzero(apart > CHAOS_LIMIT)
    end = int(over[0]) if over.size else len(apart)
    horizon_s = float(nat.t_s[end - 1])
    judged = float(np.abs(err.joint_error_rad[:end]).max())
    note = (
        f"over the whole {duration:g} s"
        if end == len(apart)
        else f"over the first {horizon_s:.3g} s of {duration:g} s: then two native runs "
        f"{CHAOS_PROBE:g} rad apart are {CHAOS_LIMIT:g} rad apart (chaotic motion; error "
        f"{max(err.joint_max_rad):.3g} rad over the whole run)"
    )
    checks = [
        _check(
            run,
            f"{name}: joints native vs MuJoCo [rad]",
            judged,
            "trajectory",
            tight=False,
            note=note,
        )
    ]
    checks.append(_drift_ratio_check(run, name, en, em, tight=False))
    entry = _entry(name, "free motion from a seeded random state", duration, opts, err, en, em)
    entry["judged_s"] = horizon_s
    entry["native_backend"] = nat.backend
    run.data["scenarios"] = [entry]
    blocks: list[object] = [
        Paragraph(
            f"Free motion of {run.name} for {duration:g} s from a seeded random state "
            f"(seed {opts.seed}), natively (on the {nat.backend} path: bgcrane's compiled "
            f"kernels, or its generic builder in Python) and in MuJoCo, with "
            f"{opts.integrator} at {opts.dt_s:g} s. Judged {note}: a second native run from "
            f"a state {CHAOS_PROBE:g} rad away measures how fast round-off alone grows, and "
            f"the sides are compared while it stays below {CHAOS_LIMIT:g} rad."
        ),
        check_table(checks),
    ]
    if fig_dir is not None:
        fname = f"{slug(run.name)}_{name}.png"
        scenario_figure(
            {"native": nat, "mujoco": mj, "errors": err},
            fig_dir / fname,
            title=f"{run.name}: free motion",
        )
        blocks.append(
            Figure(fname, "Native (solid) over MuJoCo (dashed), their difference and the energy.")
        )
    run.sections.append(
        Section(f"{slug(run.name)}-rollouts", f"{run.name}: trajectories against MuJoCo", blocks)
    )


#: The scenarios of the rollouts stage that get a 3-D view, and what each view shows.
VIEW_SCENARIOS = {
    "crane_lift": "the lift",
    "crane_hydraulic_lift": "the hydraulic lift (the efforts recorded from the oil)",
}


def record_view(run, scenario: str, info: dict) -> None:
    """A view's numbers in the results' JSON (``views``): frames kept, display error, bytes."""
    entry = {"scenario": scenario, **{k: v for k, v in info.items() if k != "id"}}
    run.data.setdefault("views", []).append(entry)


def scenario_view(
    run, name: str, res: dict, fallback: Figure | None, fig_dir: Path, *, what: str | None = None
) -> Section:
    """A scenario's interactive 3-D replay (issue 40): native solid, MuJoCo ghosted, the
    fallback figure when scripts are off or WebGL is missing. When the viewer library is not
    built (tools/build_viewer.sh) the section says so, visibly, and shows the figure."""

    what = what or VIEW_SCENARIOS.get(name, name)
    sid, title = f"{slug(run.name)}-{slug(name)}-3d", f"{run.name}: {name} in 3-D (interactive)"
    m = load_model(run.mjcf)
    tracks = []
    for key, label in (("native", "native"), ("mujoco", "MuJoCo")):
        if key not in res:
            continue
        q = res[key].q  # (T, 6): the three joints, the payload's centre; it does not spin
        qpos = np.hstack([q, np.tile([1.0, 0.0, 0.0, 0.0], (len(q), 1))])
        tracks.append(ViewTrack(label, *body_poses(m, qpos)))
    missing = None if len(tracks) > 1 else "no MuJoCo track in this run"
    made = view_block(
        f"{sid}-view",
        scene_model(m),
        res["native"].t_s,
        tracks,
        fallback=fallback,
        missing=missing,
    )
    if made is None:
        return Section(sid, title, [not_built(what)] + ([fallback] if fallback else []))
    block, info = made
    record_view(run, name, info)
    (fig_dir / LICENSE_FILE).write_text(license_text(), encoding="utf-8")
    return Section(
        sid,
        title,
        [
            Paragraph(
                f"{what[0].upper()}{what[1:]} replayed from both recorded trajectories, drawn "
                "from the MJCF's geoms (bodies posed by MuJoCo's forward kinematics of each "
                "side's coordinates; the cylinders and the wire as the tendons between their "
                f"sites). Page data: {info['scene_json_bytes']} bytes of scene and "
                f"trajectories; the viewer ({info['library_bytes']} bytes, three.js and its "
                "script) is inlined once in the page for all its views."
            ),
            block,
        ],
    )


#: The paragraph that opens a model's rollout sections.
INTRO = (
    "Each scenario runs natively (bgcrane) and in MuJoCo with the same integrator and step, "
    "controls held over each step (the controller is a pure function of time and measured "
    "state). Energies are computed by each side from its own states (MuJoCo's after "
    "mj_forward). The wire is compared like with like: before the runs, a probe measures "
    "which wire law the installed MuJoCo applies to the wire tendon (validate.engines.probes), "
    "and the native side runs that law (bgcrane.laws.wire: 'physical', 'smooth_cable', "
    "'slack_damped'). When a trajectory check fails, the report names the first step at "
    "which the two sides differ beyond round-off and the generalized-force part that "
    "differs most there. The native side steps on bgcrane's compiled kernels where it has "
    "them (the crane with its wire and payload on bgcrane.crane.rollout.CraneRollout, the feedback "
    "controller traced into the kernel; the chains on bgcrane.rigid.kernels.ModelKernels; JSON "
    "native_backend), held by the tests to the Python integrator (bgcrane.numerics.integrators) it "
    "stands in for."
)


def budget_key(name: str) -> str:
    """The tolerance row of a scenario's energy budget with RK4 (validate.results.tolerances)."""
    return {"crane_slack": "budget_slack", "crane_hydraulic_lift": "budget_recorded"}.get(
        name, "budget"
    )


def model_scenarios(name: str) -> list[str]:
    """Names of the scenarios of a shipped model, in their order."""

    return [
        n
        for n in scenario_names()
        if get_scenario(n).model == name and get_scenario(n).vessel is None
    ]


def rollout_stage(
    run, model, opts, fig_dir: Path | None, *, scenarios: list[str] | None = None
) -> None:
    """Run scenarios of a shipped model on both sides; check trajectories and energy.

    Args:
        run: the ModelRun to fill (one section per scenario).
        model: the native model.
        opts: run options.
        fig_dir: figure folder or None.
        scenarios: the scenario names (default: all of the model's).
    """

    if run.mjcf is None:
        return
    if not run.shipped:
        if joint_mismatch(model, run.mjcf) is not None:
            run.sections.append(
                Section(
                    f"{slug(run.name)}-rollouts",
                    f"{run.name}: trajectories against MuJoCo",
                    [Paragraph("Not run: the two files do not move the same joints (see the "
                               "geometry section's table).", "warn")],
                )
            )  # fmt: skip
            return
        user_rollout(run, model, opts, fig_dir)
        return
    names = model_scenarios(run.name) if scenarios is None else scenarios
    tight = measured_conditions(run, opts)
    data = []
    for name in names:
        rows, status, after = [], [], []
        blocks: list[object] = []
        if name == model_scenarios(run.name)[0]:
            blocks.append(Paragraph(INTRO))
        blocks.append(
            Paragraph(
                f"{name} ({opts.integrator}, dt = {opts.dt_s:g} s): "
                f"{get_scenario(name).description}"
            )
        )
        s = get_scenario(name)
        if opts.duration_s is not None:
            s = dataclasses.replace(s, duration_s=opts.duration_s)
        res = compare(s, method=opts.integrator, dt=opts.dt_s)
        err = res["errors"]
        en, em = res["energy_native"], res["energy_mujoco"]
        res["budget"] = budget(res["native"])
        entry = _entry(name, s.description, s.duration_s, opts, err, en, em)
        entry["energy_cross_j"] = res["energy_cross_j"]
        entry["native_backend"] = res["native"].backend
        if s.payload:
            probe = engine_wire_law(s.model)
            entry["wire_law"] = {"native": res["wire_law"], "engine": probe.law}
            run.data["engine_probes"] = {"wire": probe.as_dict()}
            blocks.append(Paragraph(probe.summary()))
        closed_loop = s.controller is not None and s.payload
        jerr = max(err.joint_max_rad)
        checks = [
            _check(
                run,
                f"{name}: joints native vs MuJoCo [rad]",
                jerr,
                "trajectory_lift" if closed_loop else "trajectory",
                tight=tight,
            )
        ]
        if err.payload_max_m is not None:
            entry["payload_max_error_m"] = err.payload_max_m
            entry["payload_rms_error_m"] = err.payload_rms_m
            checks.append(
                _check(
                    run,
                    f"{name}: payload native vs MuJoCo [m]",
                    err.payload_max_m,
                    "payload",
                    tight=tight,
                )
            )
        if s.conservative:
            if opts.integrator == "rk4":
                checks.append(
                    _check(
                        run,
                        f"{name}: native energy drift (RK4)",
                        en["drift_rel"],
                        "energy_drift",
                        tight=tight,
                    )
                )
            checks.append(_drift_ratio_check(run, name, en, em, tight=tight))
            ref = run_reference(s)
            e_ref = np.asarray(ref.energy["total"])
            ref_drift = float(np.max(np.abs(e_ref - e_ref[0])) / np.max(ref.energy["kinetic"]))
            entry["reference_drift_rel"] = ref_drift
            checks.append(
                _check(
                    run,
                    f"{name}: DOP853 reference energy drift",
                    ref_drift,
                    "reference_drift",
                    tight=tight,
                )
            )
        elif "budget_rel" in en and opts.integrator == "rk4":
            key = budget_key(name)
            checks.append(
                _check(
                    run, f"{name}: energy budget residual (RK4)", en["budget_rel"], key, tight=tight
                )
            )
        elif "budget_rel" in en:
            # A first-order method's budget residual is large by nature: judge it against
            # MuJoCo's with the same method and step, as the drift of a conservative run.
            ratio = en["budget_rel"] / max(em.get("budget_rel", 0.0), 1e-300)
            checks.append(
                _check(
                    run,
                    f"{name}: native budget residual / MuJoCo's",
                    ratio,
                    "budget_ratio",
                    tight=tight,
                    note=f"MuJoCo residual {em.get('budget_rel', 0.0):.2e}",
                )
            )
        if not all(c.passed for c in checks if "native vs MuJoCo" in c.name):
            diag = diagnose_run(res, s, method=opts.integrator, dt=opts.dt_s)
            if diag is not None:
                entry["diagnosis"] = diag
                names = res["native"].coordinate_names or ()
                blocks.append(Paragraph(describe(diag, coordinate_names=names), "warn"))
        if s.payload and opts.integrator == "rk4":
            # The physical wire (no engine has it) gets its own energy budget; in the
            # slack-wire run every law does, beside the engine's.

            if name == "crane_slack":
                law_runs = wire_law_runs(
                    s, method=opts.integrator, dt=opts.dt_s, known={res["wire_law"]: res["native"]}
                )
            else:
                law_runs = {
                    "physical": (run_native(s, dt=opts.dt_s, wire_semantics="physical"), None)
                }
            for law, (traj, *_) in law_runs.items():
                if law == res["wire_law"]:
                    continue
                key = {"physical": "budget_physical"}.get(law, "budget_slack")
                key = key if name == "crane_slack" else budget_key(name)
                checks.append(
                    _check(
                        run,
                        f"{name}: energy budget residual, {law} wire (RK4)",
                        energy_metrics(traj)["budget_rel"],
                        key,
                        tight=tight,
                    )
                )
        if name == "crane_slack" and opts.integrator == "rk4":
            runs = law_runs
            more, rows_json = wire_law_blocks(
                runs, engine_wire_law(s.model), run_name=run.name, fig_dir=fig_dir
            )
            run.data["wire_laws"] = {"scenario": name, "laws": rows_json}
            after.append(
                Section(
                    f"{slug(run.name)}-wire-laws",
                    f"{run.name}: the wire laws in the slack-wire run",
                    more,
                )
            )
        data.append(entry)
        for c in checks:
            rows.append([c.name.split("/", 1)[1], c.error, c.tolerance, c.passed])
            status.append("pass" if c.passed else "fail")
        if fig_dir is not None:
            fname = f"{slug(run.name)}_{slug(name)}.png"
            scenario_figure(
                res,
                fig_dir / fname,
                title=f"{name}: {s.description}",
                tip=lambda th: model.frame_position(th, model.tip_frame),
            )
            blocks.append(
                Figure(
                    fname,
                    f"{name} ({s.duration_s:g} s): {s.description} "
                    "Top: trajectories, native (solid) over MuJoCo (dashed). "
                    "Then: their difference against time; the energy"
                    + ("; the wire's sway from the vertical." if s.payload else "."),
                )
            )
        if name == "crane_lift" and fig_dir is not None:
            nat = res["native"]
            gif = f"{slug(run.name)}_lift_animation.gif"
            crane_lift_animation(
                model, load_equipment(), nat.t_s, nat.q[:, :3], nat.q[:, 3:6], fig_dir / gif
            )
            gif_figure = Figure(
                gif,
                "The crane lift in 3D (seed Figure 15): boom, jib, "
                "cylinders (red), wire and the swinging 20 t ball, from "
                "the native trajectory; rendered headless.",
            )
            after.insert(0, scenario_view(run, name, res, gif_figure, fig_dir))
        elif name in VIEW_SCENARIOS and fig_dir is not None:
            after.insert(0, scenario_view(run, name, res, blocks[-1], fig_dir))
        blocks.insert(
            len(blocks) - len([b for b in blocks if isinstance(b, Figure)]),
            Table(["check", "error", "tolerance", "verdict"], rows, status),
        )
        run.sections.append(
            Section(f"{slug(run.name)}-{slug(name)}", f"{run.name}: {name} against MuJoCo", blocks)
        )
        run.sections.extend(after)
    run.data.setdefault("scenarios", []).extend(data)
