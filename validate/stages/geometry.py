"""MJCF against URDF: the same bodies, inertias, joints and mass matrix; cylinder transmission."""

from __future__ import annotations

import numpy as np

from bgcrane.crane import cylinders as cy
from bgcrane.errors import ModelFileError
from bgcrane.io.equipment import load_equipment
from bgcrane.numerics.spatial import spatial_inertia_world

from ..engines import mujoco_backend as mb
from ..engines.mujoco_geometry import (
    body_id,
    full_mass_matrix,
    joint_id,
    mujoco_body,
    one_dof_joints,
    welded_subtree,
)
from ..report.html import Paragraph, Section, Table
from ..results.tolerances import tolerance
from .static_check import CheckResult, check_table

__all__ = ["cylinder_stage", "geometry_checks", "geometry_stage"]


def geometry_checks(
    model,
    mjcf: str,
    *,
    samples: int = 20,
    seed: int = 0,
    shipped: bool = False,
    details: dict | None = None,
) -> tuple[list[CheckResult], list[list[object]]]:
    """Compare a compiled MJCF with the native (URDF) model.

    Per moving body (by link name): mass, world COM and world inertia about the COM at random
    configurations; per joint: world axis and anchor; and ``mj_fullM`` against native M.

    Args:
        model: the native :class:`bgcrane.Model`.
        mjcf: the MJCF file of the same machine.
        samples: random configurations.
        seed: their seed.
        details: if given, receives ``pairing`` (URDF joint, MJCF joint) pairs when the names
            differ and the joints were paired in order, else None, and ``differences``: one row
            per element and quantity that differs beyond the tolerance, [element, quantity,
            URDF, MJCF, difference, effect on M] (the effect: max over the samples of |ΔM| /
            max |M| that the difference alone makes; for an inertial parameter ΔM =
            Sᵀ ΔI S over the body's ancestors' joints, for armature its value on M's diagonal;
            '—' where the difference is kinematic or does not enter M).
    Returns:
        (checks, table rows [quantity, worst element, error, tolerance, verdict]).

    Raises:
        ModelFileError: the MJCF lacks a body or joint of the URDF (named).
    """
    mj = mb.load_model(mjcf)
    system = mb.MujocoSystem.from_model(mj)
    m, d = system.model, system.data
    n = model.dof
    names = system.coordinate_names[:n]
    pairing = None
    if tuple(names) != model.joint_names:
        # Two files written by different people name things differently: pair the joints in
        # order when both have the same number of 1-DOF joints (the report lists the pairs).
        one_dof = one_dof_joints(m)
        if len(one_dof) != n or m.nq != n:
            raise ModelFileError(
                mjcf,
                f"the MJCF has {len(one_dof)} hinge/slide joints ({m.nq} coordinates), the URDF "
                f"{n}: no joint-by-joint comparison",
                element="joints",
                value=f"{list(names)} vs {list(model.joint_names)}",
            )
        pairing = list(zip(model.joint_names, names, strict=True))
    joint_names_mj = list(names)
    bodies = []
    for i, b in enumerate(model.chain.bodies):
        if pairing is None:
            bid = body_id(m, b.name)
        else:  # the body the paired joint moves
            bid = int(m.jnt_bodyid[joint_id(m, names[i])])
        if bid < 0:
            raise ModelFileError(
                mjcf, "the MJCF has no body for a URDF link", element=f"body '{b.name}'"
            )
        bodies.append(bid)
    joints = [joint_id(m, j) for j in joint_names_mj]
    rng = np.random.default_rng(seed)
    worst: dict[str, tuple[float, str]] = {}

    def note(key: str, err: float, where: str) -> None:
        if key not in worst or err > worst[key][0]:
            worst[key] = (err, where)

    mass_scale = max(b.mass_kg for b in model.chain.bodies)
    for i, b in enumerate(model.chain.bodies):
        m_mj = mujoco_body(m, d, bodies[i])[0]
        note(
            "body mass [kg]",
            abs(m_mj - b.mass_kg) / mass_scale,
            f"body '{b.name}': MJCF {m_mj:.17g} kg, URDF {b.mass_kg:.17g} kg",
        )
    q_rand, _, _ = model.random_state(rng, samples)
    full = np.zeros((m.nv, m.nv))
    m_scale = 0.0  # the largest |M| entry over the samples
    effect = np.zeros(n)  # per body: the largest |ΔM| / max|M| its inertial difference makes
    per_body = {i: [0.0, 0.0] for i in range(n)}  # largest COM [m] and inertia differences
    per_joint = {i: [0.0, 0.0] for i in range(n)}  # largest axis and anchor [m] differences
    anc = model._ancestry

    for q in q_rand:
        x = np.zeros(system.n)
        x[:n] = q
        system.set_state(x, np.zeros(system.n))
        kin = model.kinematics(q)
        m_nat = model.mass_matrix(q)
        full_mass_matrix(m, d, full)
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
        scale_m = float(np.abs(m_nat).max())
        m_scale = max(m_scale, scale_m)
        for i, b in enumerate(model.chain.bodies):
            mass_mj, com, inertia = mujoco_body(m, d, bodies[i])
            d_inertia = spatial_inertia_world(mass_mj, com, inertia) - kin.inertia[0, i]
            cols = kin.S[0] * anc[:, i, None]
            effect[i] = max(effect[i], float(np.abs(cols @ d_inertia @ cols.T).max()) / scale_m)
            if b.mass_kg > 0 or mass_mj > 0:
                per_body[i][0] = max(per_body[i][0], float(np.abs(com - kin.com[0, i]).max()))
                rot = kin.rotation[0, i]
                per_body[i][1] = max(
                    per_body[i][1], float(np.abs(inertia - rot @ b.inertia_com @ rot.T).max())
                )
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
            per_joint[i][0] = max(per_joint[i][0], da)
            per_joint[i][1] = max(per_joint[i][1], dp)
            note(
                "joint anchor in the world [m]",
                dp / length,
                f"joint '{model.joint_names[i]}' off by {dp:.3g} m",
            )
    checks, rows = [], []
    tol = tolerance("geometry")
    bound = tol.bound(shipped)
    if details is not None:
        details["pairing"] = pairing
        details["differences"] = _differences(
            model, m, bodies, joints, effect, per_body, per_joint, m_scale, bound, names
        )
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


def _differences(model, m, bodies, joints, effect, per_body, per_joint, m_scale, bound,
                 mj_names):  # fmt: skip
    """The rows of :func:`geometry_checks`'s ``differences`` (see there)."""
    rows: list[list[object]] = []
    for i, b in enumerate(model.chain.bodies):
        mass_mj = float(sum(m.body_mass[x] for x in welded_subtree(m, bodies[i])))
        label = f"body '{b.name}'" + (
            "" if m.body(bodies[i]).name == b.name else f" (MJCF '{m.body(bodies[i]).name}')"
        )
        eff = float(effect[i])
        mass_scale = max(b.mass_kg, mass_mj, 1e-300)
        if abs(mass_mj - b.mass_kg) / mass_scale > bound:
            rows.append([label, "mass [kg]", b.mass_kg, mass_mj, mass_mj - b.mass_kg, eff])
        if per_body[i][0] > bound:
            rows.append([label, "centre of mass [m]", "", "", per_body[i][0], eff])
        if per_body[i][1] / max(float(np.abs(b.inertia_com).max()), 1e-300) > bound:
            rows.append([label, "inertia about the COM [kg m^2]", "", "", per_body[i][1], eff])
    for i, jt in enumerate(model.chain.joints):
        label = f"joint '{jt.name}'" + (
            "" if mj_names[i] == jt.name else f" (MJCF '{mj_names[i]}')"
        )
        dof = int(m.jnt_dofadr[joints[i]])
        if per_joint[i][0] > bound:
            rows.append([label, "axis in the world", "", "", per_joint[i][0], "—"])
        if per_joint[i][1] > bound:
            rows.append([label, "anchor in the world [m]", "", "", per_joint[i][1], "—"])
        arm = float(m.dof_armature[dof])
        if arm > 0.0:
            rows.append([label, "armature [kg m^2 or kg]", 0.0, arm, arm, arm / m_scale])
        damp = float(m.dof_damping[dof])
        if abs(damp - jt.damping) > bound * max(abs(jt.damping), abs(damp), 1e-300):
            rows.append([label, "damping", jt.damping, damp, damp - jt.damping, "—"])
    for what, count in (("equality constraints", m.neq), ("actuators", m.nu),
                        ("tendons", m.ntendon)):  # fmt: skip
        if count:
            rows.append(["MJCF only", what, 0, int(count), int(count), "—"])
    return rows


_MJ_JOINT_TYPES = {0: "free", 1: "ball", 2: "prismatic (slide)", 3: "revolute (hinge)"}


def joint_mismatch(model, mjcf: str) -> list[list[object]] | None:
    """When the MJCF lacks a URDF joint by name and the two files' moving joints differ in
    number (so they cannot be paired in order either), one row per joint that only one file
    has, by name: [element, quantity, URDF, MJCF, difference, effect on M]; else None."""

    m = mb.load_model(mjcf)
    mj = {m.joint(i).name: _MJ_JOINT_TYPES.get(int(m.jnt_type[i]), "?") for i in range(m.njnt)}
    if all(name in mj for name in model.joint_names):
        return None  # every URDF joint by name (the MJCF may add more: a payload, a winch)
    one_dof = [i for i in range(m.njnt) if int(m.jnt_type[i]) in (2, 3)]
    if len(one_dof) == model.dof and m.nq == model.dof:
        return None  # paired in order
    rows: list[list[object]] = []
    for j in model.chain.joints:
        if j.name not in mj:
            rows.append([f"joint '{j.name}'", "only in the URDF", j.type, "—", "", "—"])
    urdf = set(model.joint_names)
    for name, kind in mj.items():
        if name not in urdf:
            rows.append([f"joint '{name or '(unnamed)'}'", "only in the MJCF", "—", kind, "", "—"])
    rows.insert(
        0,
        ["joints", "moving joints", model.dof, m.njnt, m.njnt - model.dof, "M not compared"],
    )  # fmt: skip
    return rows


def geometry_stage(run, model, opts, fig_dir) -> None:
    """The MJCF describes the same machine as the URDF (bodies, inertias, joints, M)."""
    if run.mjcf is None:
        return
    rows = joint_mismatch(model, run.mjcf)
    if rows is not None:
        # Not the same joints: a finding (exit 1) with the table, not a stage failure.
        unmatched = len(rows) - 1
        run.checks.append(
            CheckResult(
                f"{model.name}/MJCF = URDF: the same moving joints",
                "geometry",
                float(unmatched),
                0.0,
                "Both files must move the same joints to be compared body by body and M "
                "entry by entry; the error is the number of joints only one file has.",
                False,
                note=f"URDF {model.dof} joints, MJCF {rows[0][3]}",
            )
        )
        run.data["mjcf_differences"] = [
            {"element": r[0], "quantity": r[1], "urdf": r[2], "mjcf": r[3], "difference": r[4],
             "effect_on_m": r[5]}
            for r in rows
        ]  # fmt: skip
        run.sections.append(
            Section(
                f"{run.name}-geometry",
                f"{run.name}: MJCF against URDF",
                [
                    Paragraph(
                        "The two files do not move the same joints, so neither bodies nor M can "
                        "be compared one to one: each joint only one file has is listed (by "
                        "name). Make the files describe the same machine (or remove the extra "
                        "joints from one) and run again.",
                        "warn",
                    ),
                    Table(
                        ["element", "quantity", "URDF", "MJCF", "difference", "effect on M"],
                        rows,
                        ["fail"] * len(rows),
                    ),
                ],
            )
        )
        return
    details: dict = {}
    checks, rows = geometry_checks(
        model, run.mjcf, samples=20, seed=opts.seed, shipped=run.shipped, details=details
    )
    run.checks.extend(checks)
    extra: list[object] = []
    if details["pairing"]:
        pairs = ", ".join(f"{a} ↔ {b}" for a, b in details["pairing"] if a != b)
        extra.append(
            Paragraph(
                "The two files name their joints differently: they are paired in order "
                f"({pairs}), and each URDF body with the MJCF body its joint moves."
            )
        )
    diffs = details["differences"]
    if run.urdf in opts.derived_mjcf:  # the derived copy drops the damping on purpose
        diffs = [r for r in diffs if r[1] != "damping"]
    if diffs:
        extra.append(
            Table(
                ["element", "quantity", "URDF", "MJCF", "difference", "effect on M"],
                diffs,
                ["fail" if r[0] != "MJCF only" else "" for r in diffs],
                caption="Every difference between the two files beyond the tolerance, with the "
                "largest relative change it alone makes in M(q) over the sampled "
                "configurations (an inertial difference: Sᵀ ΔI S over the body's joints; "
                "armature: its value on M's diagonal).",
            )
        )
        run.data["mjcf_differences"] = [
            {"element": r[0], "quantity": r[1], "urdf": r[2], "mjcf": r[3], "difference": r[4],
             "effect_on_m": r[5]}
            for r in diffs
        ]  # fmt: skip
    if details["pairing"]:
        run.data["joint_pairing"] = [list(p) for p in details["pairing"]]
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
                *extra,
            ],
        )
    )


def cylinder_stage(run, model, opts, fig_dir) -> None:
    """The crane's cylinder transmission T(θ): native vs MuJoCo and vs virtual work."""
    if not (run.shipped and run.name == "crane") or run.mjcf is None:
        return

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
