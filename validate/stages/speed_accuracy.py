"""Speed against accuracy: trajectory error and energy drift against dt and wall time, for
MuJoCo's Euler, implicitfast and RK4 and bgcrane's RK4 and semi-implicit Euler."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from bgcrane.scenarios import get_scenario

from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from .scenario_runs import run_mujoco, run_native, run_reference

__all__ = ["DTS_S", "SWEEP_DURATION_S", "speed_accuracy_figure", "sweep"]

#: Time steps of the sweep [s]; each divides the 10 ms comparison grid.
DTS_S = (1e-2, 5e-3, 2e-3, 1e-3)
#: Simulated time of each sweep run [s] (shorter than the scenarios, to keep the sweep cheap).
SWEEP_DURATION_S = 3.0
#: Spacing of the comparison grid [s].
GRID_S = 1e-2
METHODS = (
    ("mujoco", "euler"),
    ("mujoco", "implicitfast"),
    ("mujoco", "rk4"),
    ("native", "euler"),
    ("native", "rk4"),
)


def sweep_scenario(model_name: str):
    """The conservative scenario of a shipped model the sweep runs (the arm's, undamped)."""

    if model_name == "pendulum":
        return get_scenario("pendulum_free")
    if model_name == "crane":
        return get_scenario("crane_free")
    s = get_scenario("arm_damped")
    return dataclasses.replace(
        s,
        name="arm_free",
        damping_n_m_s=None,
        q0=(0.3, 0.0),
        description="the arm without damping, released 0.3 rad above "
        "the horizontal (a double pendulum)",
    )


def sweep(model_name: str, *, duration_s: float = SWEEP_DURATION_S) -> dict:
    """Run every (engine, integrator, dt) on the model's conservative scenario.

    Returns:
        dict with ``scenario`` and ``runs``: a list of dicts with ``engine``, ``integrator``,
        ``dt_s``, ``error_rad`` (max joint error against the DOP853 reference on a 10 ms grid),
        ``drift_rel`` (max |E − E0| / max T) and ``wall_s`` (stepping time only).
    """

    s = dataclasses.replace(sweep_scenario(model_name), duration_s=duration_s)
    ref = run_reference(s)
    stride_ref = round(GRID_S / 1e-3)
    q_ref = ref.q[::stride_ref]
    runs = []
    for engine, method in METHODS:
        for dt in DTS_S:
            # The native side on bgcrane's Python integrator for both methods (no kernel has
            # Euler): the wall times the section shows are those of one interpreted path.
            traj = (
                run_mujoco(s, integrator=method, dt=dt)
                if engine == "mujoco"
                else run_native(s, method=method, dt=dt, backend="python")
            )
            stride = round(GRID_S / dt)
            if abs(stride * dt - GRID_S) > 1e-12:
                raise ValueError(f"the step {dt} s does not divide the {GRID_S} s grid")
            q = traj.q[::stride]
            e = np.asarray(traj.energy["total"])
            scale = float(np.max(traj.energy["kinetic"]))
            runs.append(
                {
                    "engine": engine,
                    "integrator": method,
                    "dt_s": dt,
                    "error_rad": float(np.max(np.abs(q - q_ref))),
                    "drift_rel": float(np.max(np.abs(e - e[0])) / scale),
                    "wall_s": float(traj.wall_s),
                }
            )
    return {
        "scenario": s.name,
        "description": s.description,
        "duration_s": SWEEP_DURATION_S,
        "runs": runs,
    }


def speed_accuracy_figure(result: dict, path: Path, *, title: str) -> Path:
    """Error and drift against dt, and error against wall time, one line per integrator."""
    pyplot = plt()
    fig, axes = pyplot.subplots(1, 3, figsize=(13, 4.2))
    styles = {
        ("mujoco", "euler"): ("tab:orange", "--", "o"),
        ("mujoco", "implicitfast"): ("tab:red", "--", "s"),
        ("mujoco", "rk4"): ("tab:blue", "--", "^"),
        ("native", "euler"): ("tab:orange", "-", "o"),
        ("native", "rk4"): ("tab:blue", "-", "^"),
    }
    floor = 1e-16
    for key, (color, ls, marker) in styles.items():
        rows = [r for r in result["runs"] if (r["engine"], r["integrator"]) == key]
        if not rows:
            continue
        dt = [r["dt_s"] for r in rows]
        label = f"{key[0]} {key[1]}"
        kw = {"color": color, "ls": ls, "marker": marker, "label": label, "ms": 4}
        axes[0].loglog(dt, [max(r["error_rad"], floor) for r in rows], **kw)
        axes[1].loglog(dt, [max(r["drift_rel"], floor) for r in rows], **kw)
        axes[2].loglog(
            [r["wall_s"] for r in rows], [max(r["error_rad"], floor) for r in rows], **kw
        )
    axes[0].set_xlabel("dt [s]")
    axes[0].set_ylabel("max joint error vs DOP853 [rad]")
    axes[1].set_xlabel("dt [s]")
    axes[1].set_ylabel("max |E − E0| / max T")
    axes[2].set_xlabel("wall time of the run [s]")
    axes[2].set_ylabel("max joint error vs DOP853 [rad]")
    from matplotlib.ticker import NullFormatter

    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def speed_accuracy_stage(run, model, opts, fig_dir) -> None:
    """The sweep as a report section (shipped models with an MJCF)."""

    if not run.shipped or run.mjcf is None:
        return
    duration = (
        SWEEP_DURATION_S if opts.duration_s is None else min(opts.duration_s, SWEEP_DURATION_S)
    )
    result = sweep(run.name, duration_s=duration)
    # Wall times change from run to run: they go to the timings (provenance.json), not to the
    # deterministic results.
    run.data["speed_accuracy"] = {
        **result,
        "runs": [{k: v for k, v in r.items() if k != "wall_s"} for r in result["runs"]],
    }
    for r in result["runs"]:
        run.timings_s[f"sweep/{r['engine']}/{r['integrator']}/dt={r['dt_s']:g}"] = r["wall_s"]
    blocks: list[object] = [
        Paragraph(
            f"{result['scenario']} ({result['description']}) for {result['duration_s']:g} s at "
            f"dt = {', '.join(f'{d:g}' for d in DTS_S)} s with each integrator. Error: largest "
            "joint-angle difference from the adaptive DOP853 reference (rtol = atol = 1e-12) on a "
            "10 ms grid; drift: largest |E − E0| over the largest kinetic energy; wall time: the "
            "stepping only (MuJoCo steps in its own compiled loop, mujoco.rollout, as nothing is "
            "computed between steps here; bgcrane's integrator is a Python loop, so its wall "
            "times show an interpreted step, not the compiled kernel of the performance "
            "section). Dashed: MuJoCo; solid: "
            "bgcrane. Euler is MuJoCo's semi-implicit Euler (velocities first); implicitfast "
            "differs from it only through velocity-dependent forces, which this undamped scenario "
            "has none of beyond Coriolis (that implicitfast leaves explicit), so their lines "
            "coincide. An error that stops falling at ~1e-11 rad has reached the reference's own "
            "accuracy."
        )
    ]
    if fig_dir is not None:
        fname = f"{slug(run.name)}_speed_accuracy.png"
        speed_accuracy_figure(
            result,
            fig_dir / fname,
            title=f"{run.name}: speed against accuracy ({result['scenario']})",
        )
        blocks.append(
            Figure(
                fname,
                "Trajectory error and energy drift against dt, and error "
                "against wall time, per integrator.",
            )
        )
    blocks.append(
        Table(
            ["engine", "integrator", "dt [s]", "error [rad]", "drift", "wall [s]"],
            [
                [
                    r["engine"],
                    r["integrator"],
                    r["dt_s"],
                    r["error_rad"],
                    r["drift_rel"],
                    r["wall_s"],
                ]
                for r in result["runs"]
            ],
        )
    )
    run.sections.append(
        Section(f"{slug(run.name)}-speed-accuracy", f"{run.name}: speed against accuracy", blocks)
    )
