"""The crane on a moving vessel in the report: the stage's checks of the runs
(:mod:`validate.stages.vessel_runs`: native against MuJoCo, the energy budget of
:mod:`validate.stages.vessel_energy`), the wire's table, the figures and the interactive 3-D
view, and what the sea does to the lift."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from bgcrane.scenarios import VESSEL_IRREGULAR, VESSEL_SCENARIOS, get_scenario, vessel_irregular
from bgcrane.sea.vessel import MSS_SUPPLY_SIZE_M, motion_states

from ..engines.mujoco_backend import load_model
from ..engines.mujoco_scene import GeomShape, SceneModel, body_poses, scene_model
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..report.view3d import LICENSE_FILE, ViewTrack, license_text, not_built, view_block
from ..results.tolerances import tolerance
from .static_check import CheckResult, check_table
from .trajectories import measured_conditions, record_view
from .vessel_runs import (
    VESSEL_CHECK_S,
    compiled_path_available,
    vessel_compare,
    vessel_long_compare,
)

__all__ = [
    "vessel_poses",
    "vessel_scene_view",
    "vessel_stage",
    "vessel_view",
]


def _figure(res: dict, path: Path, title: str) -> Path:
    pyplot = plt()
    nat, ser = res["native"], res["series"]
    t = nat.t_s
    fig, axes = pyplot.subplots(4, 1, figsize=(9, 11), sharex=True)
    ax = axes[0]
    ax.plot(t, ser["root"][:, 2], label="crane root (deck) height")
    ax.plot(t, ser["tip"][:, 2] - ser["tip"][0, 2], label="sheave height − start")
    ax.plot(t, nat.q[:, 5] - nat.q[0, 5], label="payload height − start")
    ax.set_ylabel("[m]")
    ax.legend(fontsize=8)
    ax.set_title(textwrap.fill(title, 95), fontsize=10)
    ax = axes[1]
    tiny = 1e-18
    err = res["errors"]
    for i, name in enumerate(("slew", "luff", "knuckle")):
        ax.semilogy(t, np.maximum(np.abs(err.joint_error_rad[:, i]), tiny), lw=1, label=name)
    ax.semilogy(t, np.maximum(err.payload_error_m, tiny), lw=1, color="k", label="payload [m]")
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


def _long_figure(res: dict, path: Path, title: str) -> Path:
    """:func:`_figure` for a long run: the whole run's kept states, the check's errors."""
    pyplot = plt()
    lg, ser = res["long"], res["series"]
    t = lg["t"]
    fig, axes = pyplot.subplots(4, 1, figsize=(9, 11))
    ax = axes[0]
    ax.plot(t, ser["root"][:, 2], lw=0.8, label="crane root (deck) height")
    ax.plot(t, ser["tip"][:, 2] - ser["tip"][0, 2], lw=0.8, label="sheave height − start")
    ax.plot(t, lg["q"][:, 5] - lg["q"][0, 5], lw=0.8, label="payload height − start")
    ax.set_ylabel("[m]")
    ax.legend(fontsize=8)
    ax.set_title(textwrap.fill(title, 95), fontsize=10)
    ax = axes[1]
    tiny = 1e-18
    err, tc = res["errors"], res["native"].t_s
    for i, name in enumerate(("slew", "luff", "knuckle")):
        ax.semilogy(tc, np.maximum(np.abs(err.joint_error_rad[:, i]), tiny), lw=1, label=name)
    ax.semilogy(tc, np.maximum(err.payload_error_m, tiny), lw=1, color="k", label="payload [m]")
    ax.set_ylabel("|native − MuJoCo|")
    ax.set_xlabel(f"t [s] (the first {res['check_s']:g} s)", labelpad=0)
    ax.legend(fontsize=8, ncol=4)
    axes[2].plot(t, ser["sway_deg"], lw=0.8)
    axes[2].set_ylabel("wire from vertical [deg]")
    ax = axes[3]
    ax.plot(t, ser["tension"] / 1e3, lw=0.8, label="tension")
    ax.axhline(res["statistics"]["static_tension_n"] / 1e3, color="0.5", ls="--", label="m g")
    ax.set_ylabel("wire tension [kN]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    return save(fig, path)


#: The deck drawn in the vessel's 3-D view: a plate of the MSS supply vessel's length and beam
#: [m] (bgcrane.sea.vessel.MSS_SUPPLY_SIZE_M) and this thickness [m], its top at the crane's mount.
DECK_THICKNESS_M = 0.4
#: The vessel scenario with a 3-D view (the one whose whole run is checked against MuJoCo).
VIEW_SCENARIO = "vessel_regular"


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of quaternions (w, x, y, z), broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def _matrix_quat(rot: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of rotation matrices, shape (..., 3, 3) -> (..., 4)."""

    xyzw = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat()
    return np.roll(xyzw, 1, axis=-1).reshape(*rot.shape[:-2], 4)


def vessel_poses(m, motion, t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every body's world pose on the moving vessel, plus one more body, the vessel itself
    (posed as the crane's root frame): the crane posed in its root frame by MuJoCo's forward
    kinematics of the joints and of the payload's centre brought into that frame, then carried
    by the root's motion (bgcrane.sea.vessel.motion_states).

    Args:
        m: the crane's ``mujoco.MjModel`` (fixed base).
        motion: the scenario's vessel motion.
        t: times [s], shape (T,); q: the states' coordinates (T, 6), the payload in the world.

    Returns:
        positions (T, nbody + 1, 3) and orientations (w, x, y, z) (T, nbody + 1, 4).
    """

    base = motion_states(motion, t)
    rot, p0 = base.rotation, base.position  # (T, 3, 3), (T, 3)
    q_root = _matrix_quat(rot)
    local = np.einsum("tji,tj->ti", rot, q[:, 3:6] - p0)  # R^T (p - p0)
    conj = q_root * np.array([1.0, -1.0, -1.0, -1.0])  # the payload level in the world
    pos_r, quat_r = body_poses(m, np.hstack([q[:, :3], local, conj]))
    pos = p0[:, None] + np.einsum("tij,tbj->tbi", rot, pos_r)
    quat = _quat_mul(q_root[:, None], quat_r)
    return (
        np.concatenate([pos, p0[:, None]], axis=1),
        np.concatenate([quat, q_root[:, None]], axis=1),
    )


def vessel_scene_view(
    mjcf, motion, t: np.ndarray, coords: dict, view_id: str, *, fallback=None, what: str = ""
) -> tuple[list, dict | None]:
    """A 3-D replay of the crane on a moving vessel: the crane posed by each track's
    coordinates (:func:`vessel_poses`), the deck as a see-through plate, the sea's mean
    surface. Shared by the vessel scenario's section and ``validate sweep --view CASE``.

    Args:
        mjcf: the crane's MJCF (a name or path, :func:`validate.engines.mujoco_backend.
            load_model`). motion: the vessel's motion (its ``mount`` places the crane).
        t: times [s] (T,). coords: track name -> coordinates (T, >= 6), the first solid.
        view_id: the element's id. fallback: the figure for pages without scripts or WebGL.
        what: what the view shows, for the note when the library is not built.

    Returns:
        the blocks (a paragraph and the view, or the not-built warning and the fallback)
        and the view's numbers (:func:`validate.report.view3d.view_block`), None if not built.
    """

    m = load_model(mjcf)
    mount = motion.mount
    base = scene_model(m)
    # The deck in the root frame: its top at the mount, centred on the ship's reference point.
    centre_ship = np.array([0.0, 0.0, mount.position_m[2] - DECK_THICKNESS_M / 2])
    length, beam = MSS_SUPPLY_SIZE_M
    deck = GeomShape(
        body=len(base.body_names),
        kind="box",
        size=np.array([length / 2, beam / 2, DECK_THICKNESS_M / 2]),
        pos=mount.rotation.T @ (centre_ship - mount.position_m),
        quat=_matrix_quat(mount.rotation.T),
        rgba=np.array([0.62, 0.52, 0.40, 0.45]),
    )
    scene = SceneModel((*base.body_names, "vessel"), (*base.geoms, deck), base.tendons)
    tracks = [
        ViewTrack(label, *vessel_poses(m, motion, t, np.asarray(q)[:, :6]))
        for label, q in coords.items()
    ]
    missing = None if len(tracks) > 1 else "no MuJoCo track: the native run only"
    made = view_block(
        view_id,
        scene,
        t,
        tracks,
        fallback=fallback,
        sea_z=0.0,
        missing=missing,
        frame_bodies=tuple(range(1, len(base.body_names))),
    )
    if made is None:
        return [not_built(what)] + ([fallback] if fallback else []), None
    block, info = made
    both = "both recorded trajectories" if len(tracks) > 1 else "the recorded trajectory"
    text = (
        f"{what[0].upper()}{what[1:]} replayed from {both}: the bodies posed by MuJoCo's "
        "forward kinematics in the crane's root frame, carried by the deck's prescribed "
        "motion. The deck is drawn as a see-through plate of the MSS supply vessel's length "
        f"and beam ({length:g} × {beam:g} m) with its top at the crane's mount; the model has "
        "no contact with it, so the ball, which hangs below the deck's level, is seen through "
        "it. The sea is drawn as its still mean surface (z = 0): the scenario prescribes the "
        f"ship's motion, not a wave field. Page data: {info['scene_json_bytes']} bytes of "
        "scene and trajectories; the viewer is inlined once in the page."
    )
    return [Paragraph(text), block], info


def vessel_view(run, s, res: dict, fallback: Figure | None, fig_dir: Path) -> Section:
    """The vessel scenario's interactive 3-D replay: the crane native solid, MuJoCo ghosted,
    on the moving deck over the sea's mean surface."""

    name = s.name
    sid = f"{slug(run.name)}-{slug(name)}-3d"
    t = res["native"].t_s
    coords = {
        label: res[key].q
        for key, label in (("native", "native"), ("mujoco", "MuJoCo"))
        if key in res and len(res[key].q) == len(t)
    }
    blocks, info = vessel_scene_view(
        run.mjcf,
        s.vessel,
        t,
        coords,
        f"{sid}-view",
        fallback=fallback,
        what=f"the crane on the vessel ({name})",
    )
    if info is not None:
        record_view(run, name, info)
        (fig_dir / LICENSE_FILE).write_text(license_text(), encoding="utf-8")
    return Section(sid, f"{run.name}: {name} in 3-D (interactive)", blocks)


def vessel_stage(run, model, opts, fig_dir: Path | None, *, scenarios=None) -> None:
    """The shipped crane's vessel scenarios: native vs MuJoCo on the moving deck, with the
    sea's effect on the lift (tension, dynamic amplification, sway, slack and snaps).

    Args:
        scenarios: names out of ``VESSEL_SCENARIOS`` to run (the runner gives each its own
            job), or None for all.
    """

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
    names = [n for n in VESSEL_SCENARIOS if scenarios is None or n in scenarios]
    scenarios = []
    for name in names:
        s = get_scenario(name)
        if name == "vessel_irregular" and (
            opts.sea is not None or opts.seed != 0 or opts.rao is not None
        ):
            sea = opts.sea or (VESSEL_IRREGULAR["hs_m"], VESSEL_IRREGULAR["tp_s"])
            heading = opts.heading_deg if opts.sea is not None else VESSEL_IRREGULAR["heading_deg"]
            s = vessel_irregular(
                *sea, heading_deg=heading, duration_s=s.duration_s, seed=opts.seed, rao=opts.rao
            )
        if opts.duration_s is not None:
            s = dataclasses.replace(s, duration_s=opts.duration_s)
        scenarios.append(s)
    compiled = compiled_path_available()
    for s in scenarios:
        name = s.name
        long = s.duration_s > VESSEL_CHECK_S
        if long or compiled:
            res = vessel_long_compare(s, dt=opts.dt_s)
        else:
            res = vessel_compare(s, dt=opts.dt_s)
        err, st = res["errors"], res["statistics"]
        checks = []
        window = f" (first {res['check_s']:g} s)" if long else ""
        rows = [
            (
                f"joints native vs MuJoCo{window} [rad]",
                max(err.joint_max_rad),
                "vessel_trajectory",
            ),
            (f"payload native vs MuJoCo{window} [m]", err.payload_max_m, "vessel_payload"),
            (
                "energy budget with the deck's work"
                + (f" (first {res['budget_s']:g} s)" if long else "")
                + " (RK4, native)",
                res["budget"].budget_rel,
                "vessel_budget",
            ),
        ]
        if long:
            rows.append(
                (
                    "tabulated deck motion vs the sea's sum (accelerations, relative)",
                    res["table"]["acceleration"],
                    "vessel_table",
                )
            )
        for label, value, key in rows:
            t = tolerance(key)
            bound = t.bound(tight)  # measured at the shipped conditions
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
        entry = {
            "name": name,
            "description": s.description,
            "duration_s": s.duration_s,
            "dt_s": opts.dt_s,
            "wire_law": res["wire_law"],
            "joint_max_error_rad": err.joint_max_rad,
            "payload_max_error_m": err.payload_max_m,
            "statistics": st,
            "budget_rel": res["budget"].budget_rel,
            "work_base_j": float(res["budget"].work_base_j[-1]),
        }
        if long:
            entry.update(
                checked_s=res["check_s"],
                budget_s=res["budget_s"],
                native_path="compiled" if res["compiled"] else "generated kernel, uncompiled",
                statistics_over_s=float(res["long"]["t"][-1]),
                table_error=res["table"],
            )
        data.append(entry)
        if long:
            how = (
                f"The whole {s.duration_s:g} s run ({res['long']['steps']:,} RK4 steps) is "
                "native on the compiled path "
                "(bgcrane.offshore.vessel_rollout.VesselRollout, numba, "
                f"{res['rollout_s']:.2f} s here), the deck's motion tabulated as quintic "
                "splines (bgcrane.sea.vessel.MotionTable, checked against the sea's sum below); "
                f"its first {res['check_s']:g} s are compared with MuJoCo on the same table "
                f"and its first {res['budget_s']:g} s closed by the energy budget, and the "
                "statistics cover every step. The "
                "compiled path is held to the pure-Python reference (CraneSystem, integrate) "
                "on the same motion to round-off by tests/test_fast_vessel.py."
                if res["compiled"]
                else f"numba is not installed: the generated kernel ran uncompiled over the "
                f"first {res['check_s']:g} s only, so the statistics cover those (install the "
                "jit extra for the whole run)."
            )
        elif compiled:
            how = (
                "The native side is the compiled path "
                "(bgcrane.offshore.vessel_rollout.VesselRollout, "
                "numba), the deck's motion tabulated as quintic splines "
                "(bgcrane.sea.vessel.MotionTable) for both sides (within "
                f"{res['table']['acceleration']:.1e} of the motion's accelerations, "
                "relative); the compiled path is held to the pure-Python reference "
                "(CraneSystem, integrate) on the same motion to round-off by "
                "tests/test_fast_vessel.py."
            )
        else:
            how = (
                "The native side is the reference path (CraneSystem on the vessel, "
                "bgcrane.numerics.integrators)."
            )
        st_span = float(res["long"]["t"][-1]) if long else s.duration_s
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
                f"the root's twist). {how}"
            ),
            check_table(checks),
            Table(
                [f"wire tension (over {st_span:g} s)", "value"],
                [
                    ["mean [kN]", f"{st['tension_mean_n'] / 1e3:.1f}"],
                    ["max [kN]", f"{st['tension_max_n'] / 1e3:.1f}"],
                    ["min [kN]", f"{st['tension_min_n'] / 1e3:.1f}"],
                    ["static m g [kN]", f"{st['static_tension_n'] / 1e3:.1f}"],
                    ["dynamic amplification max / static", f"{st['daf']:.3f}"],
                    ["slack intervals / snaps", f"{st['slack_intervals']} / {st['snaps']}"],
                    [
                        "largest sway [deg]",
                        f"{st.get('sway_max_deg', float(np.max(res['series']['sway_deg']))):.2f}",
                    ],
                ],
            ),
        ]
        if fig_dir is not None:
            fname = f"{slug(run.name)}_{slug(name)}.png"
            (_long_figure if long else _figure)(res, fig_dir / fname, f"{name}: {s.description}")
            blocks.append(
                Figure(
                    fname,
                    "The deck, sheave and payload heights; native − MuJoCo against time"
                    + (f" (the first {res['check_s']:g} s)" if long else "")
                    + "; the wire's angle from the vertical; the wire tension against the "
                    "static m g.",
                )
            )
        run.sections.append(
            Section(f"{slug(run.name)}-{slug(name)}", f"{run.name}: {name} on the vessel", blocks)
        )
        if name == VIEW_SCENARIO and fig_dir is not None and not long:
            run.sections.append(vessel_view(run, s, res, blocks[-1], fig_dir))
    run.data["vessel_scenarios"] = data
