"""MJCF against URDF: the same bodies, inertias, joints and mass matrix; cylinder transmission."""

from __future__ import annotations

import numpy as np

from .report import Paragraph, Section, Table
from .static_check import CheckResult, check_table
from .tolerances import tolerance

__all__ = ["cylinder_stage", "geometry_checks", "geometry_stage"]


def _welded_subtree(m, body: int) -> list[int]:
    """The body and its descendants attached to it without any joint."""
    out = [body]
    for child in range(m.nbody):
        if child != body and m.body_parentid[child] in out and m.body_jntnum[child] == 0:
            out.append(child)
    return out


def _mujoco_body(m, d, body: int):
    """(mass, world COM, world inertia about the COM) of a MuJoCo body and its welded children."""
    parts = []
    for b in _welded_subtree(m, body):
        mass = float(m.body_mass[b])
        if mass == 0.0:
            continue
        rot = d.ximat[b].reshape(3, 3)
        parts.append((mass, d.xipos[b].copy(), rot @ np.diag(m.body_inertia[b]) @ rot.T))
    total = sum(p[0] for p in parts)
    if total == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(p[0] * p[1] for p in parts) / total
    inertia = np.zeros((3, 3))
    for mass, c, i_c in parts:
        dd = c - com
        inertia += i_c + mass * (dd @ dd * np.eye(3) - np.outer(dd, dd))
    return total, com, inertia


def geometry_checks(
    model, mjcf: str, *, samples: int = 20, seed: int = 0, shipped: bool = False
) -> tuple[list[CheckResult], list[list[object]]]:
    """Compare a compiled MJCF with the native (URDF) model.

    Per moving body (by link name): mass, world COM and world inertia about the COM at random
    configurations; per joint: world axis and anchor; and ``mj_fullM`` against native M.

    Args:
        model: the native :class:`bgcrane.Model`.
        mjcf: the MJCF file of the same machine.
        samples: random configurations.
        seed: their seed.

    Returns:
        (checks, table rows [quantity, worst element, error, tolerance, verdict]).

    Raises:
        ModelFileError: the MJCF lacks a body or joint of the URDF (named).
    """
    import mujoco

    from bgcrane.errors import ModelFileError

    from . import mujoco_backend as mb

    mj = mb.load_model(mjcf)
    system = mb.MujocoSystem.from_model(mj)
    m, d = system.model, system.data
    n = model.dof
    names = system.coordinate_names[:n]
    if tuple(names) != model.joint_names:
        raise ModelFileError(
            mjcf,
            "the MJCF's joints differ from the URDF's",
            element="joints",
            value=f"{list(names)} vs {list(model.joint_names)}",
        )
    bodies = []
    for b in model.chain.bodies:
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b.name)
        if bid < 0:
            raise ModelFileError(
                mjcf, "the MJCF has no body for a URDF link", element=f"body '{b.name}'"
            )
        bodies.append(bid)
    joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in model.joint_names]
    rng = np.random.default_rng(seed)
    worst: dict[str, tuple[float, str]] = {}

    def note(key: str, err: float, where: str) -> None:
        if key not in worst or err > worst[key][0]:
            worst[key] = (err, where)

    mass_scale = max(b.mass_kg for b in model.chain.bodies)
    for i, b in enumerate(model.chain.bodies):
        m_mj = _mujoco_body(m, d, bodies[i])[0]
        note(
            "body mass [kg]",
            abs(m_mj - b.mass_kg) / mass_scale,
            f"body '{b.name}': MJCF {m_mj:.17g} kg, URDF {b.mass_kg:.17g} kg",
        )
    q_rand, _, _ = model.random_state(rng, samples)
    full = np.zeros((m.nv, m.nv))
    for q in q_rand:
        x = np.zeros(system.n)
        x[:n] = q
        system.set_state(x, np.zeros(system.n))
        kin = model.kinematics(q)
        m_nat = model.mass_matrix(q)
        mujoco.mj_fullM(m, d, full)
        m_mj = full[np.ix_(system.dof_index[:n], system.dof_index[:n])]
        dm = np.abs(m_mj - m_nat)
        a, b_ = np.unravel_index(int(np.argmax(dm)), dm.shape)
        note(
            "mass matrix (mj_fullM)",
            float(dm.max() / np.abs(m_nat).max()),
            f"entry ({a}, {b_}) off by {dm[a, b_]:.3g}",
        )
        length = max(float(np.abs(kin.position[0]).max()), 1.0)
        inertia_scale = max(float(np.abs(kin.inertia[0, :, 3:, 3:]).max()), 1e-300)
        for i, b in enumerate(model.chain.bodies):
            _, com, inertia = _mujoco_body(m, d, bodies[i])
            if b.mass_kg > 0:
                dc = float(np.abs(com - kin.com[0, i]).max())
                note("body COM in the world [m]", dc / length, f"body '{b.name}' off by {dc:.3g} m")
                rot = kin.rotation[0, i]
                i_nat = rot @ b.inertia_com @ rot.T
                di = float(np.abs(inertia - i_nat).max())
                note(
                    "body inertia about its COM, world axes",
                    di / inertia_scale,
                    f"body '{b.name}' off by {di:.3g} kg m^2",
                )
            j = joints[i]
            axis = np.asarray(d.xaxis[j])
            da = float(np.abs(axis - kin.axis[0, i]).max())
            note("joint axis in the world", da, f"joint '{model.joint_names[i]}' off by {da:.3g}")
            # MuJoCo's xanchor of a slide joint is where the joint frame is before the slide
            # (mj_kinematics translates the body after setting it); bgcrane's body frame has
            # slid by q along the axis. Both lie on the joint's line: compare the same point.
            anchor = kin.position[0, i]
            if not model.chain.joints[i].is_revolute:
                anchor = anchor - kin.axis[0, i] * q[i]
            dp = float(np.abs(d.xanchor[j] - anchor).max())
            note(
                "joint anchor in the world [m]",
                dp / length,
                f"joint '{model.joint_names[i]}' off by {dp:.3g} m",
            )
    checks, rows = [], []
    tol = tolerance("geometry")
    bound = tol.bound(shipped)
    for key, (err, where) in worst.items():
        ok = err <= bound
        checks.append(
            CheckResult(
                f"{model.name}/MJCF = URDF: {key}",
                "geometry",
                err,
                bound,
                tol.why,
                ok,
                note=where,
            )
        )
        rows.append([key, where, err, bound, ok])
    return checks, rows


def geometry_stage(run, model, opts, fig_dir) -> None:
    """The MJCF describes the same machine as the URDF (bodies, inertias, joints, M)."""
    if run.mjcf is None:
        return
    checks, rows = geometry_checks(model, run.mjcf, samples=20, seed=opts.seed, shipped=run.shipped)
    run.checks.extend(checks)
    run.sections.append(
        Section(
            f"{run.name}-geometry",
            f"{run.name}: MJCF against URDF",
            [
                Paragraph(
                    "After compilation, MuJoCo's bodies (with their welded children) must have "
                    "the URDF's masses, centres of mass and inertias about the same point and "
                    "axes, its joints the same world axes and anchors, and mj_fullM must equal "
                    "the native M, at 20 random configurations. " + tolerance("geometry").why
                ),
                Table(
                    ["quantity", "worst element", "error", "tolerance", "verdict"],
                    rows,
                    ["pass" if r[-1] else "fail" for r in rows],
                ),
            ],
        )
    )


def cylinder_stage(run, model, opts, fig_dir) -> None:
    """The crane's cylinder transmission T(θ): native vs MuJoCo and vs virtual work."""
    if not (run.shipped and run.name == "crane") or run.mjcf is None:
        return
    from bgcrane import cylinders as cy
    from bgcrane.equipment import load_equipment

    from . import mujoco_backend as mb

    eq = load_equipment()
    system = mb.MujocoSystem.from_model(mb.load_model(run.mjcf))
    names = ["slew_motor", *(f"{c}_force" for c in eq.cylinders)]
    ids = system.actuator_ids(names)
    rng = np.random.default_rng(opts.seed)
    lo = np.array([j.lower if j.lower is not None else -np.pi for j in model.chain.joints])
    hi = np.array([j.upper if j.upper is not None else np.pi for j in model.chain.joints])
    qs = rng.uniform(lo, hi, (100, 3))
    err_mj, err_vw, err_tri = 0.0, 0.0, 0.0
    h = 1e-5
    for q in qs:
        x = np.concatenate([q, model.frame_position(q, "jib_tip") - [0, 0, 15.0]])
        moment = system.actuator_moments(x)[ids][:, :3]
        t_3d = cy.transformer_matrix(model, eq, q, method="general")
        t_tri = cy.transformer_matrix(model.chain, eq, q)
        err_mj = max(err_mj, float(np.abs(moment.T - t_3d).max()))
        err_tri = max(err_tri, float(np.abs(t_tri - t_3d).max()))
        for k, cyl in enumerate(eq.cylinders.values(), start=1):
            for j in range(3):
                e = np.zeros(3)
                e[j] = h
                dl = (
                    cy.cylinder_length(model, cyl, q + e) - cy.cylinder_length(model, cyl, q - e)
                ) / (2 * h)
                err_vw = max(err_vw, abs(float(dl) - float(t_3d[j, k])))
    cyl, vw = tolerance("cylinder"), tolerance("virtual_work")
    b_cyl, b_vw = cyl.bound(True), vw.bound(True)  # the shipped crane only
    checks = [
        CheckResult(
            "crane/cylinders: native T(θ) vs MuJoCo actuator moment [m]",
            "cylinders",
            err_mj,
            b_cyl,
            cyl.why,
            err_mj <= b_cyl,
        ),
        CheckResult(
            "crane/cylinders: seed triangle form vs 3D form [m]",
            "cylinders",
            err_tri,
            b_cyl,
            "The seed's planar triangle (L = √(a'² + b'² − 2a'b' cos θ'), "
            "T = a'b' sin θ'/L) against the 3D mount points: exact both, round-off "
            "only. " + cyl.why,
            err_tri <= b_cyl,
        ),
        CheckResult(
            "crane/cylinders: T(θ) = dL/dθ (virtual work) [m]",
            "cylinders",
            err_vw,
            b_vw,
            vw.why,
            err_vw <= b_vw,
        ),
    ]
    run.checks.extend(checks)
    run.sections.append(
        Section(
            "crane-cylinders",
            "crane: hydraulic cylinder transmission",
            [
                Paragraph(
                    "The boom and jib cylinders push between their mount points (seed section "
                    "6, Figure 13); the joint torques are τ = T(θ) F with T the modulated "
                    "transformer of the bond graph. MuJoCo computes the same transmission "
                    "independently, as the moment arm of a spatial tendon between the mount "
                    "sites, at 100 random configurations within the joint ranges."
                ),
                check_table(checks),
            ],
        )
    )
