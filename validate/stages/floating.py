"""A floating-base robot against MuJoCo's free joint: conventions, geometry, free flight.

bgcrane's :class:`bgcrane.rigid.floating.FloatingModel` has Pinocchio's coordinates; MuJoCo's free
joint others. What MuJoCo's are is measured (:func:`validate.engines.probes.probe_free_joint`),
not assumed; on mujoco 4.x the probe finds:

* qpos = (x, y, z, **w, x, y, z**, joints): the quaternion's scalar first (Pinocchio: last);
* qvel = (**ṗ in world axes**, ω in body axes, joint rates), ṗ the velocity of the body
  frame's origin (Pinocchio: both in body axes, v = Rᵀ ṗ).

So v_mj = T v with T = diag(R, I₃, I): M_mj = T M Tᵀ, generalized forces τ_mj = T τ (T is
orthogonal, power is the same), and accelerations a_mj = T a + Ṫ v, where Ṫ v = (R (ω × v),
0, 0): the derivative of a world-axes velocity carries the rotation of the axes, the trap of
comparing "accelerations" of a free body between the two engines. The bias is then
b_mj = T b − M_mj Ṫ v.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.rigid.floating import quaternion_to_rotation

from ..engines.mujoco_free_joint import free_flight_mujoco, free_joint_terms
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..results.tolerances import tolerance
from .static_check import CheckResult, check_table

__all__ = [
    "floating_geometry_checks",
    "floating_geometry_stage",
    "floating_rollout_stage",
    "free_flight",
]


def floating_geometry_checks(model, mjcf: str, *, samples: int = 20, seed: int = 0):
    """MuJoCo's free-joint model against the native floating model, at random states.

    Per body (the root's included, by link name): mass, world COM and world inertia; then
    mj_fullM = T M Tᵀ, qfrc_bias = T b − M_mj Ṫ v and qacc = T a + Ṫ v with the generalized
    forces T τ applied (module docstring), the conventions as probed.

    Returns:
        (checks, rows [quantity, worst element, error, tolerance, verdict], layout).
    """
    bodies = [model.chain.base_body, *model.chain.bodies]
    rng = np.random.default_rng(seed)
    q, v, tau = model.random_state(rng, samples)
    layout, m_mjs, biases, accs, mj_bodies = free_joint_terms(model, mjcf, q, v, tau)
    worst: dict[str, tuple[float, str]] = {}

    def note(key, err, where):
        if key not in worst or err > worst[key][0]:
            worst[key] = (float(err), where)

    mass_scale = max(b.mass_kg for b in bodies)
    for k in range(samples):
        rot = quaternion_to_rotation(q[k, 3:7])
        t = layout.transform(rot)
        m_mj = m_mjs[k]
        m_nat = t @ model.mass_matrix(q[k]) @ t.T
        tdv = layout.tdot_v(q[k], v[k])
        for key, mine, theirs in (
            ("mass matrix (mj_fullM = T M Tᵀ)", m_nat, m_mj),
            ("bias (qfrc_bias = T b − M Ṫv)",
             t @ model.nonlinear_effects(q[k], v[k]) - m_mj @ tdv, biases[k]),
            ("acceleration (qacc = T a + Ṫv)",
             t @ model.forward_dynamics(q[k], v[k], tau[k]) + tdv, accs[k]),
        ):  # fmt: skip
            diff = np.abs(np.asarray(mine) - theirs)
            idx = np.unravel_index(int(np.argmax(diff)), diff.shape)
            note(
                key,
                diff.max() / max(np.abs(mine).max(), 1e-300),
                f"entry {tuple(int(i) for i in idx)}",
            )
        *_, com_l, _, kin = model._terms(q[k][None])
        p = q[k, :3]
        for i, b in enumerate(bodies):
            mass, com, inertia = mj_bodies[k][i]
            note("body mass [kg]", abs(mass - b.mass_kg) / mass_scale, f"body '{b.name}'")
            if b.mass_kg == 0.0:
                continue
            rb = rot if i == 0 else rot @ kin.rotation[0, i - 1]
            c_nat = p + rot @ com_l[0, i]
            note("body COM in the world [m]", np.abs(com - c_nat).max(), f"body '{b.name}'")
            i_nat = rb @ b.inertia_com @ rb.T
            scale = max(float(np.abs(i_nat).max()), 1e-300)
            note("body inertia about its COM, world axes", np.abs(inertia - i_nat).max() / scale,
                 f"body '{b.name}'")  # fmt: skip
    tol = tolerance("geometry")
    checks, rows = [], []
    for key, (err, where) in worst.items():
        t = tol if key.startswith(("body", "mass")) else tolerance("static")
        ok = bool(err <= t.bound(False))
        checks.append(
            CheckResult(f"{model.name}/MuJoCo free joint: {key}", "geometry", err, t.bound(False),
                        t.why, ok, note=where)
        )  # fmt: skip
        rows.append([key, where, err, t.bound(False), ok])
    return checks, rows, layout


def floating_geometry_stage(run, model, opts, fig_dir) -> None:
    """The floating model in MuJoCo (free joint): the probed conventions, bodies, M, bias."""
    if run.mjcf is None:
        return
    checks, rows, layout = floating_geometry_checks(model, run.mjcf, seed=opts.seed)
    run.checks.extend(checks)
    conv = layout.conventions
    run.data["free_joint"] = dict(conv)
    run.sections.append(
        Section(
            f"{run.name}-geometry",
            f"{run.name}: MuJoCo's free joint against the floating model",
            [
                Paragraph(
                    f"Probed on mujoco {conv['mujoco']} "
                    "(validate.engines.probes.probe_free_joint): "
                    f"the free joint's quaternion is ({', '.join(conv['quaternion'])}), its "
                    f"linear velocity is that of the {conv['point']} in {conv['linear']} axes, its "
                    f"angular velocity in {conv['angular']} axes. bgcrane (as Pinocchio): "
                    "quaternion (x, y, z, w), both velocities in the root's local axes. So "
                    "v_mj = T v with T = diag(R, I, I), M_mj = T M Tᵀ, forces T τ, and "
                    "accelerations a_mj = T a + Ṫ v with Ṫ v = (R (ω × v), 0, 0): without that "
                    "term a free body's accelerations differ between the engines although both "
                    "are right. 20 random states. " + tolerance("geometry").why
                ),
                Table(
                    ["quantity", "worst element", "error", "tolerance", "verdict"],
                    rows,
                    ["pass" if r[-1] else "fail" for r in rows],
                ),
            ],
        )
    )


#: Duration of the free-flight runs [s] (``--duration`` overrides).
FLIGHT_DURATION_S = 1.0


def free_flight(model, mjcf: str, *, gravity: bool, duration_s: float, dt_s: float, seed: int):
    """One free flight from a seeded state (root turning and drifting, joints moving, no
    joint effort), natively (:meth:`FloatingModel.rollout`, RK4) and in MuJoCo (RK4, same
    step; contacts, limits, damping off as in the derived model).

    Returns:
        dict: ``t`` (steps+1,), ``native`` and ``mujoco`` each with ``q`` (steps+1, nq) and
        ``v`` (steps+1, nv) in bgcrane's coordinates.
    """
    rng = np.random.default_rng(seed)
    q0 = model.neutral()
    quat = rng.normal(size=4)
    q0[3:7] = quat / np.linalg.norm(quat)
    q0[7:] = rng.uniform(-0.5, 0.5, model.chain.dof)
    v0 = rng.uniform(-1.0, 1.0, model.nv)
    steps = round(duration_s / dt_s)
    g = np.array([0.0, 0.0, -9.81]) if gravity else np.zeros(3)
    saved = model.gravity_m_s2
    model.gravity_m_s2 = g
    try:
        qn, vn = model.rollout(q0, v0, dt_s=dt_s, duration_s=steps * dt_s)
    finally:
        model.gravity_m_s2 = saved
    qm, vm = free_flight_mujoco(model, mjcf, q0, v0, g, dt_s, steps)
    return {
        "t": np.arange(steps + 1) * dt_s,
        "native": {"q": qn, "v": vn},
        "mujoco": {"q": qm, "v": vm},
    }


def _orientation_error_rad(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle between two orientations (unit quaternions, either order of sign), (steps,)."""
    # The relative rotation conj(a) ⊗ b (x, y, z, w): angle 2 atan2(|vector|, |scalar|),
    # accurate to round-off near zero (2 arccos(a·b) loses half the digits there).
    av, aw = qa[:, 3:6], qa[:, 6:7]
    bv, bw = qb[:, 3:6], qb[:, 6:7]
    vec = aw * bv - bw * av - np.cross(av, bv)
    scalar = np.abs(aw[:, 0] * bw[:, 0] + np.sum(av * bv, axis=1))
    return 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), scalar)


def floating_rollout_stage(run, model, opts, fig_dir) -> None:
    """Free flight without gravity (momentum conserved) and with it (COM falls at g),
    native against MuJoCo."""
    if run.mjcf is None:
        return

    duration = opts.duration_s or FLIGHT_DURATION_S
    checks, entries, flights = [], [], {}
    mass = float(model._masses.sum())
    for name, gravity in (("free_flight", False), ("free_fall", True)):
        res = free_flight(model, run.mjcf, gravity=gravity, duration_s=duration,
                          dt_s=opts.dt_s, seed=opts.seed)  # fmt: skip
        flights[name] = res
        nat, mj = res["native"], res["mujoco"]
        joints = float(np.abs(nat["q"][:, 7:] - mj["q"][:, 7:]).max())
        pos = float(np.abs(nat["q"][:, :3] - mj["q"][:, :3]).max())
        ang = float(_orientation_error_rad(nat["q"], mj["q"]).max())
        t_traj = tolerance("trajectory")
        for label, err in ((f"{name}: joints native vs MuJoCo [rad]", joints),
                           (f"{name}: root orientation native vs MuJoCo [rad]", ang),
                           (f"{name}: root position native vs MuJoCo [m]", pos)):  # fmt: skip
            b = t_traj.bound(False)
            checks.append(
                CheckResult(f"{run.name}/{label}", "rollout", err, b, t_traj.why, err <= b)
            )
        entry = {"name": name, "gravity": gravity, "duration_s": duration, "dt_s": opts.dt_s,
                 "joint_max_error_rad": joints, "root_position_max_error_m": pos,
                 "root_orientation_max_error_rad": ang}  # fmt: skip
        if not gravity:
            t_mom = tolerance("momentum")
            for side in ("native", "mujoco"):
                h = model.spatial_momentum(res[side]["q"], res[side]["v"])
                drift = float(np.abs(h - h[0]).max() / max(np.abs(h[0]).max(), 1e-300))
                entry[f"momentum_drift_{side}"] = drift
                b = t_mom.bound(False)
                checks.append(CheckResult(
                    f"{run.name}/{name}: spatial momentum drift ({side})", "rollout", drift, b,
                    t_mom.why, drift <= b))  # fmt: skip
        else:
            t_com = tolerance("com_fall")
            g = np.array([0.0, 0.0, -9.81])
            for side in ("native", "mujoco"):
                qq, vv = res[side]["q"], res[side]["v"]
                c = model.center_of_mass(qq)
                c_dot0 = model.spatial_momentum(qq[0], vv[0])[:3] / mass
                tt = res["t"][:, None]
                ballistic = c[0] + c_dot0 * tt + 0.5 * g * tt**2
                err = float(np.abs(c - ballistic).max() / (0.5 * 9.81 * duration**2))
                entry[f"com_error_{side}"] = err
                b = t_com.bound(False)
                checks.append(CheckResult(
                    f"{run.name}/{name}: COM − ballistic c₀ + ċ₀t + ½gt² ({side})", "rollout",
                    err, b, t_com.why, err <= b))  # fmt: skip
        entries.append(entry)
    run.checks.extend(checks)
    run.data["free_flights"] = entries
    blocks: list[object] = [
        Paragraph(
            f"Two free flights of {duration:g} s from a seeded state (seed {opts.seed}: a random "
            "orientation, joints within ±0.5 rad, every velocity within ±1), no joint effort, "
            f"RK4 at {opts.dt_s:g} s on both sides (bgcrane's FloatingModel.rollout: the "
            "quaternion integrated in R⁴ and normalized each step; MuJoCo's RK4 on its free "
            "joint). Without gravity the spatial momentum in the world must stay constant; "
            "with gravity the centre of mass must follow c₀ + ċ₀ t + ½ g t² whatever the "
            "joints do. Both are judged on each side's own states."
        ),
        check_table(checks),
    ]
    if fig_dir is not None:
        fig, axes = plt().subplots(1, 2, figsize=(10, 3.5))
        for ax, (name, res) in zip(axes, flights.items(), strict=True):
            diff = np.abs(res["native"]["q"][:, 7:] - res["mujoco"]["q"][:, 7:]).max(axis=1)
            ax.semilogy(res["t"], np.maximum(diff, 1e-18), label="joints [rad]")
            ax.semilogy(res["t"], np.maximum(_orientation_error_rad(res["native"]["q"],
                        res["mujoco"]["q"]), 1e-18), label="root orientation [rad]")  # fmt: skip
            ax.set_title(name.replace("_", " "))
            ax.set_xlabel("t [s]")
            ax.legend(fontsize=8)
        axes[0].set_ylabel("|native − MuJoCo|")
        fname = f"{slug(run.name)}_free_flight.png"
        save(fig, Path(fig_dir) / fname)
        blocks.append(Figure(fname, "Native against MuJoCo over both flights (log scale)."))
    run.sections.append(
        Section(f"{slug(run.name)}-rollouts", f"{run.name}: free flight against MuJoCo", blocks)
    )
