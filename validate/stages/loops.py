"""Closed kinematic loops, three ways: bgcrane's rigid constrained dynamics
(:mod:`bgcrane.rigid.loops`, read by :mod:`bgcrane.io.mjcf`) against Pinocchio's
``constraintDynamics`` and MuJoCo's soft equalities, on the same MJCF; and the IFToMM benchmark
problems against their references.

What each check can see:

* **readings**: the three readings of the file (bgcrane's, Pinocchio's parser's, MuJoCo's
  compiler's) at qpos = 0: joints, the mass each carries, the closures' anchors. An engine that
  drops a body, a site or a constraint, or places one elsewhere, shows here before any dynamics.
* **q̈ and Gᵀλ against Pinocchio** at random consistent states: the constrained equations, the
  exact γ = −Ġq̇ and the min-norm multipliers; Pinocchio shares only the file with bgcrane.
  They cannot see an error in the file itself (both read the same numbers).
* **MuJoCo's softness**: MuJoCo's equalities are springs; at a consistent state its
  acceleration differs from the rigid one by c (1 − d)/d with d its impedance (solimp). The
  check measures c at d = 0.999 and requires the error at d = 0.9999 (MuJoCo's largest) to have
  shrunk at that rate: the limit MuJoCo approaches is bgcrane's rigid solution.
* **trajectories against MuJoCo**: the bound is the softness extrapolated from two impedances
  (Richardson in s = (1 − d)/d) plus the integration error estimated by halving the step.
* **benchmarks**: each computation (bgcrane, Pinocchio's dynamics under the same RK4 and
  projection, MuJoCo) against the published reference value, within three times its own
  estimated error (step halving; MuJoCo also its softness), and that estimate within the
  precision the problem states. Where no reference is public the closed form or the three
  computations' agreement is what there is, and the report says so.

This module is the stage and its checks; the case it runs is
:mod:`validate.stages.loop_cases`'s, the engines' runs and their error estimates
:mod:`validate.stages.loop_runs`', the benchmark's references
:mod:`validate.stages.loop_benchmarks`' and the report's section
:mod:`validate.stages.loop_report`'s.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bgcrane.crane.cylinder_bodies import crane_cylinders_path
from bgcrane.errors import NumericalError
from bgcrane.hydraulics.cylinder_study import cylinder_mass_study
from bgcrane.rigid.loops import LoopModel

from ..engines.mujoco_loops import MujocoLoops
from ..engines.pinocchio_loops import PinocchioLoops
from ..results.model_run import CheckResult
from ..results.tolerances import tolerance
from .loop_benchmarks import _benchmark_checks
from .loop_cases import _initial_state, loop_target
from .loop_report import _section
from .loop_runs import (
    CRANE_DURATION_S,
    ESTIMATE_FACTOR,
    SOFT_D1,
    SOFT_D2,
    _extras,
    _pinocchio_force,
    _rollouts,
    _softness_estimate,
    _work,
)

__all__ = ["loops_stage"]

#: Random consistent states of the static comparison (at most; fewer with --samples).
LOOP_STATES = 24
#: A difference of the readings worth naming in the report (the check's bound is
#: validate.results.tolerances' ``loop_reading``).
READING_NOTE = 1e-12
#: The softness law: the error at d₂ may exceed c (1 − d₂)/d₂ (c measured at d₁) by this factor
#: (measured ratios 1.00-1.08 on a connect and a weld: c at d = 0.999 and 0.9999 differ by
#: 0.3 %, tests/test_loop_engines.py); a MuJoCo converging elsewhere gives ~10.
SOFTNESS_FACTOR = 2.0
#: Why the trajectory comparison's bound has its size (the report's reason).
TRAJECTORY_REASON = (
    "bgcrane (RK4, projection) against MuJoCo (RK4, solimp d = mjMAXIMP), largest joint "
    "difference [rad or m]. The bound at each instant is 3 × (MuJoCo's softness there, "
    "extrapolated from its runs at d = 0.999 and 0.9999 in s = (1 − d)/d, + MuJoCo's step "
    "error, twice its change when the step is halved (its equalities' springs are stiff for "
    "RK4: first order assumed), + bgcrane's RK4 error, from halving the step): what the two "
    "computations are expected to differ by."
)


# ---------------------------------------------------------------------------- readings


def _native_reading(lm: LoopModel) -> dict:
    """bgcrane's reading at qpos = 0 in the shape of the engines' (world axes)."""
    q0 = np.zeros(lm.n)
    kin = lm.model.kinematics(q0)
    joints = []
    for i, (jt, body) in enumerate(zip(lm.model.chain.joints, lm.model.chain.bodies, strict=True)):
        rot, pos = kin.rotation[0, i], kin.position[0, i]
        joints.append(
            {
                "name": jt.name,
                "axis": rot @ jt.axis,
                "anchor": pos,
                "mass": body.mass_kg,
                "com": pos + rot @ body.com_m,
                "inertia": rot @ body.inertia_com @ rot.T,
            }
        )

    def world(body, anchor):
        if body < 0:
            return anchor[:3, 3]
        return kin.position[0, body] + kin.rotation[0, body] @ anchor[:3, 3]

    closures = [
        {
            "kind": "connect" if c.kind == "point" else "weld",
            "anchor1": world(c.body1, c.anchor1),
            "anchor2": world(c.body2, c.anchor2),
        }
        for c in lm.closures
    ]
    return {"gravity": lm.model.gravity_m_s2, "joints": joints, "closures": closures}


def _compare_readings(native: dict, engines: list) -> tuple[float, list[str]]:
    """The largest difference between bgcrane's reading and each engine's, and what differs."""
    worst, notes = 0.0, []
    for reading in engines:
        eng = reading.engine

        def note(what, a, b, scale=1.0, _eng=eng):
            nonlocal worst
            d = float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))
            d /= max(scale, 1e-300)
            worst = max(worst, d)
            if d > READING_NOTE:
                notes.append(f"{_eng}: {what} differs by {d:.3g}")

        names = [j.name for j in reading.joints]
        if names != [j["name"] for j in native["joints"]]:
            notes.append(
                f"{eng}: joints {names} (bgcrane: {[j['name'] for j in native['joints']]})"
            )
            worst = 1.0  # a structural difference: all of it
            continue
        note("gravity", reading.gravity_m_s2, native["gravity"], 9.81)
        mass_scale = max(j["mass"] for j in native["joints"]) or 1.0
        for j, r in zip(native["joints"], reading.joints, strict=True):
            note(f"joint {j['name']} axis", r.axis_world, j["axis"])
            note(f"joint {j['name']} anchor", r.anchor_world_m, j["anchor"])
            note(f"joint {j['name']} mass", r.mass_kg, j["mass"], mass_scale)
            if j["mass"] > 0:
                note(f"joint {j['name']} centre of mass", r.com_world_m, j["com"])
                scale = float(np.max(np.abs(j["inertia"])))
                note(f"joint {j['name']} inertia", r.inertia_world_kg_m2, j["inertia"], scale)
        if len(reading.constraints) != len(native["closures"]):
            notes.append(
                f"{eng}: {len(reading.constraints)} constraints "
                f"(bgcrane: {len(native['closures'])})"
            )
            worst = 1.0  # a structural difference: all of it
            continue
        for k, (c, r) in enumerate(zip(native["closures"], reading.constraints, strict=True)):
            if c["kind"] != r.kind:
                notes.append(f"{eng}: constraint {k} is a {r.kind} (bgcrane: {c['kind']})")
                worst = 1.0  # a structural difference: all of it
            note(f"constraint {k} anchor 1", r.anchor1_world_m, c["anchor1"])
            note(f"constraint {k} anchor 2", r.anchor2_world_m, c["anchor2"])
    return worst, notes


# ---------------------------------------------------------------------------- the stage


def loops_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The loop checks of an MJCF with closures; on the shipped crane, of its variant with the
    cylinders as bodies (``models/mjcf/crane_cylinders.xml``), with the cylinder-mass study."""
    if getattr(model, "loops", False):
        target = model
    elif run.shipped and model.name == "crane":
        target = loop_target(crane_cylinders_path())
        target.name = "crane with cylinder bodies"
    else:
        return
    label = run.name if getattr(model, "loops", False) else f"{run.name}/cylinder bodies"
    lm = target.loop
    extras = _extras(target.mjcf)
    pl = PinocchioLoops(target.mjcf)
    mj = {d: MujocoLoops(target.mjcf, solimp_d=d) for d in (SOFT_D1, SOFT_D2)}
    data: dict = {
        "file": target.mjcf.name,
        "joints": list(lm.joint_names),
        "closures": [{"name": c.name, "kind": c.kind} for c in lm.closures],
        "constraint_rows": lm.m,
    }

    # 1. what each engine loaded
    reading_bound = tolerance("loop_reading").bound(run.shipped)
    dynamics_bound = tolerance("loop_dynamics").bound(run.shipped)
    worst, notes = _compare_readings(_native_reading(lm), [pl.loaded(), mj[SOFT_D2].loaded()])
    run.checks.append(
        CheckResult(
            f"{label}: engines read the same mechanism ({lm.n} joints, {len(lm.closures)} "
            "closures)",
            "loops",
            float(worst),
            reading_bound,
            tolerance("loop_reading").why,
            worst <= reading_bound,
            note="; ".join(notes[:3]),
        )
    )
    data["readings"] = {
        "worst": float(worst),
        "notes": notes,
        "engine_notes": list(pl.loaded().notes),
    }

    # 2. q̈ and Gᵀλ against Pinocchio, MuJoCo's softness, at random consistent states
    rng = np.random.default_rng(opts.seed)
    count = max(2, min(LOOP_STATES, opts.samples))
    around, _, _ = _initial_state(target)
    qs, vs = lm.random_consistent_states(rng, count, spread_rad=0.2, around=around)
    scale_tau = float(np.max(np.abs(lm.model.gravity_torque(qs[0])))) or 1.0
    err_a, err_f, err_soft = [], [], {SOFT_D1: [], SOFT_D2: []}
    ranks = set()
    for q, v in zip(qs, vs, strict=True):
        tau = rng.uniform(-scale_tau, scale_tau, lm.n)
        nd = lm.dynamics(q, v, tau)
        pd = pl.dynamics(q, v, tau + _pinocchio_force(pl, extras, q, v))
        ranks.add(nd.rank)
        a_scale = max(float(np.max(np.abs(pd.qdd))), 1e-300)
        f_scale = max(float(np.max(np.abs(pd.generalized_force))), scale_tau)
        err_a.append(float(np.max(np.abs(nd.qdd - pd.qdd))) / a_scale)
        err_f.append(float(np.max(np.abs(nd.generalized_force - pd.generalized_force))) / f_scale)
        for d in (SOFT_D1, SOFT_D2):
            qacc = mj[d].constraint_force(q, v, tau)[1]
            err_soft[d].append(float(np.max(np.abs(qacc - nd.qdd))) / a_scale)
    for what, errs, reason in (
        ("q̈", err_a, "relative to max |q̈|"),
        ("closure forces Gᵀλ", err_f, "relative to max |Gᵀλ| (or the gravity torque)"),
    ):
        run.checks.append(
            CheckResult(
                f"{label}: {what} vs Pinocchio ({count} consistent states)",
                "loops",
                max(errs),
                dynamics_bound,
                "bgcrane.rigid.loops (Cholesky/SVD of the index-1 KKT, exact γ, min-norm λ) "
                "against "
                "Pinocchio's constraintDynamics (proximal, μ = 1e-10) at states assembled by "
                f"Newton, random efforts, {reason}. " + tolerance("loop_dynamics").why,
                max(errs) <= dynamics_bound,
                samples=np.array(errs),
            )
        )
    s1, s2 = (1 - SOFT_D1) / SOFT_D1, (1 - SOFT_D2) / SOFT_D2
    c1 = max(err_soft[SOFT_D1]) / s1
    e2 = max(err_soft[SOFT_D2])
    bound = SOFTNESS_FACTOR * c1 * s2
    if lm.m == 0:  # a tree: no equality, nothing soft; MuJoCo's qacc is the same dynamics
        run.checks.append(
            CheckResult(
                f"{label}: q̈ vs MuJoCo (no closures, {count} states)",
                "loops",
                e2,
                dynamics_bound,
                "A benchmark without loops: MuJoCo's qacc against bgcrane's q̈ at random "
                "states, relative. " + tolerance("loop_dynamics").why,
                e2 <= dynamics_bound,
            )
        )
    else:
        run.checks.append(
            CheckResult(
                f"{label}: MuJoCo reaches the rigid q̈ as its equalities stiffen",
                "loops",
                e2,
                bound,
                f"MuJoCo's equalities are soft: at a consistent state its qacc differs from the "
                f"rigid one by c (1 − d)/d. Measured c = {c1:.3g} at d = {SOFT_D1} (error "
                f"{max(err_soft[SOFT_D1]):.3g}); at d = {SOFT_D2} (mjMAXIMP) the error must be "
                f"at most {SOFTNESS_FACTOR:g} c (1 − d)/d: MuJoCo then converges to bgcrane's "
                "rigid solution at the rate of its softness (a different mechanism would not).",
                e2 <= bound,
            )
        )
    data["states"] = {
        "count": count,
        "ranks": sorted(ranks),
        "qdd_vs_pinocchio": max(err_a),
        "force_vs_pinocchio": max(err_f),
        "mujoco_qacc": {str(d): max(e) for d, e in err_soft.items()},
        "softness_c": c1,
    }

    # 3. rollouts (the crane: first its cylinder-mass study, whose lift efforts it replays)
    if not getattr(model, "loops", False):
        data["cylinder_study"], target.ctrl = _cylinder_study(run, label)
    ro = _rollouts(target, opts, extras)
    native, half, raw = ro["native"], ro["half"], ro["raw"]
    if isinstance(raw, NumericalError):
        raw_text = f"the raw index-1 equations fail: {raw}"
        drift_none = None
    else:
        drift_none = float(np.max(raw.residual_m))
        raw_text = f"without stabilisation the same run drifts to {drift_none:.3g} (RK4's error)"
    m1, m2, mh = ro["mujoco"][SOFT_D1], ro["mujoco"][SOFT_D2], ro["mujoco"]["half"]
    k = min(len(native.q), len(half.q), len(m1.qpos), len(m2.qpos), len(mh.qpos))
    integ = np.max(np.abs(native.q[:k] - half.q[:k]), axis=1) * 16 / 15
    soft = np.max(_softness_estimate(m1.qpos[:k], m2.qpos[:k]), axis=1)
    mj_step = 2 * np.max(np.abs(m2.qpos[:k] - mh.qpos[:k]), axis=1)
    diff = np.max(np.abs(native.q[:k] - m2.qpos[:k]), axis=1)
    bound_t = ESTIMATE_FACTOR * (soft + mj_step + integ) + 1e-12
    ro["compared"] = (native.t_s[:k], diff, bound_t)
    ok = bool(np.all(diff <= bound_t))
    worst_i = int(np.argmax(diff / bound_t))
    singular = target.benchmark.meta.get("singular_positions") if target.benchmark else None
    if singular:  # reported, not judged: the report says why
        data["trajectory_not_judged"] = (
            f"The trajectories differ by up to {np.max(diff):.3g} (the estimates' bound "
            f"{bound_t[worst_i]:.3g} at t = {native.t_s[worst_i]:.3g} s), not judged: {singular}; "
            "there the constrained accelerations are ill-conditioned, and the difference "
            "between two computations is not bounded by their step or softness estimates."
        )
    else:
        run.checks.append(
            CheckResult(
                f"{label}: trajectory vs MuJoCo ({ro['duration_s']:g} s at {ro['dt_s']:g} s)",
                "loops",
                float(np.max(diff)),
                float(bound_t[worst_i]) if not ok else float(np.max(bound_t)),
                TRAJECTORY_REASON,
                ok,
                note=f"worst at t = {native.t_s[worst_i]:.3g} s" if not ok else "",
            )
        )
    run.checks.append(
        CheckResult(
            f"{label}: closures held by the projection ({ro['duration_s']:g} s)",
            "loops",
            float(np.max(native.residual_m)),
            1e-10,
            "max |Φ| of bgcrane's rollout with projection (Newton to 1e-13 after each step) "
            "[m or rad]; bound 1e-10, round-off of the assembly on metre-sized mechanisms. "
            f"{raw_text[0].upper() + raw_text[1:]}; MuJoCo's equalities (d = {SOFT_D2}) open by "
            f"{np.max(m2.violation):.3g}.",
            bool(np.max(native.residual_m) <= 1e-10),
        )
    )
    e_native = native.energy_j - native.work_j
    data["rollout"] = {
        "duration_s": ro["duration_s"],
        "dt_s": ro["dt_s"],
        "max_difference": float(np.max(diff)),
        "bound": float(np.max(bound_t)),
        "softness_estimate": float(np.max(soft)),
        "integration_estimate": float(np.max(integ)),
        "mujoco_step_estimate": float(np.max(mj_step)),
        "drift_projection": float(np.max(native.residual_m)),
        "drift_none": drift_none,
        "drift_none_note": "" if drift_none is not None else raw_text,
        "mujoco_violation": {
            str(SOFT_D1): float(np.max(m1.violation)),
            str(SOFT_D2): float(np.max(m2.violation)),
        },
        "energy_change_native_j": float(np.ptp(e_native)),
        "energy_change_mujoco_j": float(np.ptp(m2.energy_j - _work(m2.t_s, m2.qvel, ro["tau"]))),
    }
    if target.benchmark is not None:
        data["benchmark"] = _benchmark_checks(run, label, target, ro)
    run.data["loops"] = data
    run.sections.append(_section(run, label, target, data, ro, fig_dir, opts))


def _cylinder_study(run, label: str) -> tuple[dict, np.ndarray]:
    """The seed's massless cylinders (MTF) as the limit of the cylinder bodies, measured;
    returns its JSON and the lift's efforts (slew torque, cylinder forces: the file's motors'
    order) for the rollout comparison."""
    study = cylinder_mass_study(duration_s=CRANE_DURATION_S, dt_s=1e-2)
    errors = study.errors()
    orders = study.orders()
    scales = [r.mass_scale for r in study.rows]
    zero = scales.index(0.0) if 0.0 in scales else None
    worst_zero = max(float(e[zero]) for e in errors.values()) if zero is not None else math.nan
    run.checks.append(
        CheckResult(
            f"{label}: massless cylinders give the seed's MTF model",
            "loops",
            worst_zero,
            1e-9,
            "The loop model with the barrels' and rods' masses × 0 against the crane with "
            "massless cylinders as modulated transformers (τ = Tᵀ F, seed section 6): holding "
            "and moving forces, frequencies, a 0.5 s lift (relative, rad, m). The same "
            "mechanism by two routes: round-off (bound 1e-9).",
            worst_zero <= 1e-9,
        )
    )
    order_min = min(orders.values())
    run.checks.append(
        CheckResult(
            f"{label}: the MTF limit is reached at first order in the mass",
            "loops",
            abs(order_min - 1.0),
            0.1,
            "The observed order p of every difference (error ∝ s^p between the two smallest "
            "mass scales) must be 1 ± 0.1: the cylinders' inertia enters the equations "
            "linearly, so the reduction's error is O(s).",
            abs(order_min - 1.0) <= 0.1,
            note=", ".join(f"{k} {v:.3f}" for k, v in orders.items()),
        )
    )
    real = scales.index(1.0) if 1.0 in scales else 0
    r1, m = study.rows[real], study.mtf
    return {
        "scales": scales,
        "errors": {k: [float(x) for x in v] for k, v in errors.items()},
        "orders": orders,
        "holding_force_n": {
            "mtf": [float(x) for x in m.holding_u[1:]],
            "bodies": [float(x) for x in r1.holding_u[1:]],
        },
        "moving_force_n": {
            "mtf": [float(x) for x in m.moving_u[1:]],
            "bodies": [float(x) for x in r1.moving_u[1:]],
        },
        "frequencies_hz": {
            "mtf": [float(x) for x in m.frequencies_hz],
            "bodies": [float(x) for x in r1.frequencies_hz],
        },
        "lift_duration_s": float(study.t_s[-1]),
    }, np.asarray(study.lift_u, dtype=float)
