"""Run every check of a model (static, rollouts, energy, bond graphs, cylinders) into results."""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError

from .report.html import Figure, Paragraph, Section, Table
from .results.model_run import CheckResult, ModelRun, RunOptions
from .stages.static_check import check_table

__all__ = ["ModelRun", "RunOptions", "run_all"]


def _progress(opts: RunOptions, text: str) -> None:
    if not opts.quiet:
        print(f"validate: {text}", file=sys.stderr, flush=True)


def static_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Static cross-check with Pinocchio, closed forms and properties."""
    from .report.figures import slug, static_error_figure
    from .results.tolerances import tolerance
    from .stages.static_check import run_static_check

    skipped: list[str] = []
    checks = run_static_check(
        model, samples=opts.samples, seed=opts.seed, shipped=run.shipped, skipped=skipped
    )
    run.checks.extend(checks)
    blocks: list[object] = [
        Paragraph(
            f"{opts.samples} seeded random states (q, q̇, τ) (seed {opts.seed}); angles uniform in "
            "[−π, π], rates in [−2, 2] rad/s, efforts up to the model's gravity torque. Each error "
            "is the largest difference over the samples divided by the largest norm of Pinocchio's "
            "value. " + tolerance("static").why
        )
    ]
    if fig_dir is not None:
        fname = f"{slug(run.name)}_static_errors.png"
        static_error_figure(
            checks,
            fig_dir / fname,
            title=f"{run.name}: native vs Pinocchio over {opts.samples} states",
        )
        blocks.append(
            Figure(
                fname,
                "Error distributions of every static quantity against "
                "Pinocchio (log scale), with the tolerance.",
            )
        )
    blocks.append(check_table(checks, first="quantity"))
    blocks.append(
        Paragraph(
            "Not checks: M's symmetry (the builder forms the upper triangle and mirrors it, so "
            "it is symmetric by construction; both triangles are compared with Pinocchio's "
            "full crba above)"
            + (
                f"; {', '.join(skipped)}, which vanish identically because M does not depend "
                "on q for this model (a comparison of zero with zero)."
                if skipped
                else "."
            )
        )
    )
    if skipped:
        run.data["not_checked"] = skipped
    chain = model.chain
    if getattr(model, "floating", False):
        blocks.insert(
            1,
            Paragraph(
                f"A floating base: the root link '{chain.base_link}' on a free flyer, compared "
                "with Pinocchio's JointModelFreeFlyer: q = (position, quaternion x y z w, "
                f"joints), nq = {model.nq}; v = (linear and angular velocity in the root's "
                f"local axes, joint rates), nv = {model.nv}. The root's states are a random "
                "position within 1 m and a uniformly random orientation; C is Echeandia and "
                "Wensing's for quasi-velocities (bgcrane.floating); Ṁ − 2C is checked along "
                "the exponential map (FloatingModel.integrate), not along q + v dt."
            ),
        )
    if not chain.is_serial:
        branches = sum(1 for i in range(-1, chain.dof) if list(chain.parents).count(i) > 1)
        blocks.insert(
            1,
            Paragraph(
                f"A kinematic tree: {chain.dof} moving joints, {branches} branching bod"
                f"{'y' if branches == 1 else 'ies'}, joints in Pinocchio's depth-first order "
                "(its joint order is checked equal)."
            ),
        )
    mimics = [(j.name, *j.mimic) for j in chain.joints if j.mimic is not None]
    if mimics:
        text = "; ".join(f"'{n}' mimics '{of}' (× {k:g} + {c:g})" for n, of, k, c in mimics)
        blocks.insert(
            1,
            Paragraph(
                f"Mimic joints count as independent joints, as Pinocchio's URDF parser makes "
                f"them (its default, mimic=False): {text}. The coupling is not applied.",
                "warn",
            ),
        )
        run.data["mimic_joints"] = [
            {"joint": n, "mimics": of, "multiplier": k, "offset": c} for n, of, k, c in mimics
        ]
    run.sections.append(Section(f"{run.name}-static", f"{run.name}: static cross-check", blocks))


#: What the seed says of each graph's causality: the plain rigid-body arm of Figure 10 "cannot
#: be solved explicitly as derivative causality exists"; every IC-field graph is explicit.
SEED_DERIVATIVE_CAUSALITY = {"arm_plain": True}


def _simulated_graph_checks(run: ModelRun, sims: dict[str, dict]) -> tuple[list, list]:
    """The checks and table rows of the simulated seed graphs (validate.bond_graph_runs)."""
    from .results.tolerances import tolerance

    rows, status = [], []
    for name, a in sims.items():
        window = f"{a['scenario']}, first {a['duration_s']:g} s, RK4 {a['dt_s'] * 1e3:g} ms"
        checks = []
        if "order" not in a:
            checks.append(("bond_graph_rollout", a["mujoco_rad"], "path = MuJoCo's (round-off)"))
        else:
            checks.append(("bond_graph_truncation", a["mujoco_rad"], "path vs MuJoCo's [rad]"))
            checks.append(("bond_graph_order", abs(a["order"] - 4.0), "the gap is RK4's (order 4)"))
        if "ic_field_rad" in a:
            checks.append(
                ("bond_graph_rhs", a["ic_field_rhs_rel"], "momentum rates = the IC-field's")
            )
            checks.append(
                ("bond_graph_truncation", a["ic_field_rad"], "path vs the IC-field graph's [rad]")
            )
        ok_all = True
        for key, err, what in checks:
            tol = tolerance(key)
            bound = tol.bound(True)
            ok = bool(err <= bound)
            ok_all &= ok
            run.checks.append(
                CheckResult(
                    f"{run.name}/bond graph {name} simulated: {what}",
                    "bond_graph",
                    float(err),
                    bound,
                    tol.why,
                    ok,
                    note=window,
                )
            )
        half = f"{a['mujoco_half_step_rad']:.2g} ({a['order']:.2f})" if "order" in a else "—"
        vs_ic = (
            f"rates {a['ic_field_rhs_rel']:.1e} rel., path {a['ic_field_rad']:.2g} rad"
            if "ic_field_rad" in a
            else "—"
        )
        eliminated = ", ".join(a["eliminated"]) or "none"
        if a["derivative_method"]:
            eliminated += f" ({a['derivative_method']})"
        rows.append([name, window, eliminated, f"{a['mujoco_rad']:.2g}", half, vs_ic])
        status.append("pass" if ok_all else "fail")
    return rows, status


def bond_graph_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """The seed's bond graphs of a shipped model: causality, states, simulations against
    MuJoCo (validate.bond_graph_runs), diagrams."""
    from bgcrane.bondgraph import BASE_GRAPHS_BY_MODEL, save_diagrams, summaries
    from bgcrane.scenarios import vessel_regular_motion

    from .stages.bond_graphs import DT_S, WINDOW_S, simulate_graphs

    if not run.shipped:
        return
    # The model on the supply vessel's regular sea: the deck's twist a flow source (MSf).
    extra = (BASE_GRAPHS_BY_MODEL[run.name](vessel_regular_motion(), model),)
    entries = summaries(run.name, model=model, extra=extra)
    sims = simulate_graphs(run.name, model)
    keep = ("name", "states", "derivative_causality", "algebraic_loops", "description")
    run.data["bond_graphs"] = [
        {
            **{k: e[k] for k in keep},
            "simulated": e["name"] in sims,
            "agreement": sims.get(e["name"]),
        }
        for e in entries
    ]
    rows, status = [], []
    for e in entries:
        expect = SEED_DERIVATIVE_CAUSALITY.get(e["name"], False)
        got = bool(e["derivative_causality"])
        ok = got == expect and not e["algebraic_loops"]
        run.checks.append(
            CheckResult(
                f"{run.name}/bond graph {e['name']}: causality as the seed states",
                "bond_graph",
                0.0 if ok else 1.0,
                0.0,
                "The seed says Figure 10 (plain rigid-body arm) has derivative causality and every "
                "IC-field graph is explicit; error 1 means the analysis disagrees.",
                ok,
                note=f"derivative causality: {e['derivative_causality'] or 'none'}",
            )
        )
        rows.append(
            [
                e["name"],
                e["states"],
                ", ".join(e["derivative_causality"]) or "none",
                ", ".join(e["algebraic_loops"]) or "none",
                e["description"],
            ]
        )
        status.append("pass" if ok else "fail")
    sim_rows, sim_status = _simulated_graph_checks(run, sims)
    blocks: list[object] = [
        Paragraph(
            "Each graph is built from elements (Se/MSe, Sf/MSf, R, C, I, TF/MTF, 0/1 "
            "junctions and the IC-field of seed section 3.1) and given causality by the "
            "sequential causality assignment procedure with preferred integral "
            "causality. Its state equations are assembled numerically from the graph and "
            "checked in the test suite against the direct Lagrange/IC-field right-hand "
            "side to 1e-12. The last graph stands the model on the supply vessel's deck "
            "in the regular sea of vessel_regular: the deck's twist is a modulated flow "
            "source MSf_base on a third port of the IC-field, whose states stay θ and "
            "p = M θ̇ + M_qb V₀ (integral causality), checked against Newton-Euler on the "
            "moving base to round-off in the test suite."
        ),
        Table(
            ["graph", "states", "derivative causality", "algebraic loops", "what it is"],
            rows,
            status,
        ),
    ]
    if sims:
        blocks += [
            Paragraph(
                "Simulated from their own equations: each graph below is rolled out by RK4 "
                f"at {DT_S * 1e3:g} ms over the first {WINDOW_S:g} s of a scenario (with its "
                "joint friction) and compared with MuJoCo's RK4 at the same step. Storage in "
                "derivative causality (Figure 10's translational inertias) is eliminated "
                "through the junction structure, as 20-sim does: its effort is the inertia "
                "times the derivative of the flow the junctions give it, differentiated by "
                "complex steps, and the resulting equations are solved at every evaluation. "
                "Where the graph's state is a constant linear map of MuJoCo's (qpos, qvel) — "
                "Figure 10's angular momenta and body angles, the pendulum's (θ, J θ̇) — RK4 "
                "gives the same path to round-off. An IC-field state p = M(θ) θ̇ is not such "
                "a map, so its RK4 path differs from MuJoCo's by RK4's own truncation error: "
                "halving the step shrinks that gap 16-fold (order 4), which a modelling error "
                "would not. Figure 10 against Figure 11: the same momentum rates at every "
                "state of the run, to round-off: the seed's two drawings of the arm are one "
                "machine."
            ),
            Table(
                [
                    "graph",
                    "run",
                    "eliminated",
                    "vs MuJoCo [rad]",
                    "at dt/2 (order)",
                    "vs IC-field (Fig. 11)",
                ],
                sim_rows,
                sim_status,
            ),
        ]
    if fig_dir is not None:
        paths = save_diagrams(run.name, fig_dir / "bond_graphs", model=model, dpi=90, extra=extra)
        for path in paths:
            blocks.append(
                Figure(
                    f"bond_graphs/{path.name}",
                    f"{path.stem}: bonds with half-arrows (power direction) and causal strokes.",
                )
            )
    run.sections.append(Section(f"{run.name}-bond-graphs", f"{run.name}: bond graphs", blocks))


#: The stages, in order; each takes (run, model, options, figure folder or None).
def _rollouts(run, model, opts, fig_dir, scenarios=None):
    from .stages.rollout import rollout_stage

    if getattr(model, "floating", False):
        from .stages.floating import floating_rollout_stage

        floating_rollout_stage(run, model, opts, fig_dir)
        return
    rollout_stage(run, model, opts, fig_dir, scenarios=scenarios)


def _geometry(run, model, opts, fig_dir):
    from .stages.geometry import geometry_stage

    if getattr(model, "floating", False):
        from .stages.floating import floating_geometry_stage

        floating_geometry_stage(run, model, opts, fig_dir)
        return
    geometry_stage(run, model, opts, fig_dir)


def _cylinders(run, model, opts, fig_dir):
    from .stages.geometry import cylinder_stage

    cylinder_stage(run, model, opts, fig_dir)


def _speed_accuracy(run, model, opts, fig_dir):
    from .stages.speed_accuracy import speed_accuracy_stage

    speed_accuracy_stage(run, model, opts, fig_dir)


def _vessel(run, model, opts, fig_dir, scenarios=None):
    from .stages.vessel import vessel_stage

    vessel_stage(run, model, opts, fig_dir, scenarios=scenarios)


def _ahc(run, model, opts, fig_dir):
    from .stages.ahc import ahc_stage

    ahc_stage(run, model, opts, fig_dir)


def _hydraulics(run, model, opts, fig_dir):
    from .stages.hydraulics import hydraulic_stage

    hydraulic_stage(run, model, opts, fig_dir)


def _performance(run, model, opts, fig_dir):
    from .stages.performance import performance_stage

    performance_stage(run, model, opts, fig_dir)


def _fmu(run, model, opts, fig_dir):
    from .stages.fmu_import import fmu_stage

    fmu_stage(run, model, opts, fig_dir)


STAGES = [
    ("static", static_stage),
    ("fmu", _fmu),
    ("geometry", _geometry),
    ("cylinders", _cylinders),
    ("rollouts", _rollouts),
    ("vessel", _vessel),
    ("ahc", _ahc),
    ("hydraulics", _hydraulics),
    ("speed_accuracy", _speed_accuracy),
    ("bond_graphs", bond_graph_stage),
    ("performance", _performance),
]


def _run_stage(run: ModelRun, name: str, fn, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Run one stage into ``run``; a failure is recorded and shown, the others still run."""
    _progress(opts, f"{run.name}: {name}")
    start = time.perf_counter()
    try:
        fn(run, model, opts, fig_dir)
    except BgcraneError as exc:
        if opts.debug:
            raise
        entry = {"stage": name, "message": str(exc)}
        time_s = getattr(exc, "time_s", None)
        state = getattr(exc, "state", None)
        if time_s is not None:
            entry["time_s"] = float(time_s)
        if state is not None:
            entry["state"] = [float(x) for x in np.ravel(state)]
        run.failures.append(entry)
        run.sections.append(
            Section(
                f"{run.name}-{name}-failure",
                f"{run.name}: {name} FAILED",
                [Paragraph(str(exc), "warn")],
            )
        )
    except Exception as exc:  # a bug, not bad input: keep the other results, show it
        if opts.debug:
            raise
        run.failures.append(
            {
                "stage": name,
                "message": f"internal error: {exc!r}",
                "traceback": traceback.format_exc(limit=5),
            }
        )
        run.sections.append(
            Section(
                f"{run.name}-{name}-failure",
                f"{run.name}: {name} FAILED (internal error)",
                [Paragraph(repr(exc), "warn")],
            )
        )
    run.timings_s[name] = time.perf_counter() - start


# ---------------------------------------------------------------------------- jobs
_JOB_CONTEXT: dict[str, object] = {}


#: Seconds a piece takes (measured on the project's 2-core machine): the pool starts the
#: longest first, so that the two workers finish together. Only the order depends on them.
_SCENARIO_COST_S = {
    "crane_lift": 4.6,
    "crane_hydraulic_lift": 40.0,
    "crane_slack": 2.5,
    "crane_free": 2.2,
    "vessel_regular": 4.3,
    "vessel_irregular": 5.5,
}


def _vessel_pieces(model, mjcf, shipped, opts) -> bool:
    """Whether the vessel stage runs its scenarios (then one job each)."""
    return model.name == "crane" and shipped and mjcf is not None and opts.integrator == "rk4"


_AUDIT_COST_S = 6.0


def _jobs_for(targets, opts: RunOptions) -> list[tuple]:
    """Independent pieces of work: (target index, stage, scenario or None, cost estimate)."""
    from .stages.rollout import model_scenarios

    jobs = []
    for i, (model, mjcf, shipped) in enumerate(targets):
        for name, _ in STAGES:
            if name == "fmu" and opts.fmu_map is None:
                continue
            if name == "rollouts" and shipped and mjcf is not None:
                for sc in model_scenarios(model.name):
                    jobs.append((i, name, sc, _SCENARIO_COST_S.get(sc, 1.0)))
            elif name == "vessel" and _vessel_pieces(model, mjcf, shipped, opts):
                from bgcrane.scenarios import VESSEL_SCENARIOS

                for sc in VESSEL_SCENARIOS:
                    jobs.append((i, name, sc, _SCENARIO_COST_S.get(sc, 1.0)))
            else:
                cost = {"rollouts": 1.0, "speed_accuracy": 1.5, "performance": 1.0, "fmu": 3.0}
                cost = cost.get(name, 0.3)
                if name == "vessel":
                    cost = 0.1
                if name == "ahc":
                    cost = 5.0 if model.name == "crane" and shipped else 0.1
                if name == "hydraulics":
                    cost = 40.0 if model.name == "crane" and shipped else 0.1
                jobs.append((i, name, None, cost))
    return jobs


def _run_job(job: tuple):
    """Run one job on a fresh partial ModelRun (in a worker or in this process)."""
    i, name, scenario, _ = job
    targets, opts, fig_dir = (_JOB_CONTEXT[k] for k in ("targets", "opts", "fig_dir"))
    if name == "audit":
        from .audit.section import run_report_audit

        _progress(opts, "seed-formula audit")
        start = time.perf_counter()
        rows, paths = run_report_audit(seed=opts.seed, folder=fig_dir)
        return job, (rows, paths, time.perf_counter() - start)
    model, mjcf, shipped = targets[i]
    part = ModelRun(model.name, str(model.urdf_path), mjcf, shipped=shipped)
    fn = dict(STAGES)[name]
    if scenario is not None and name == "vessel":
        label = f"vessel/{scenario}"

        def fn(run, m, o, f, _sc=scenario):
            _vessel(run, m, o, f, scenarios=[_sc])
    elif scenario is not None:
        label = f"rollouts/{scenario}"

        def fn(run, m, o, f, _sc=scenario):
            _rollouts(run, m, o, f, scenarios=[_sc])
    else:
        label = name
    _run_stage(part, label, fn, model, opts, fig_dir)
    return job, part


def _merge(into: ModelRun, part: ModelRun) -> None:
    into.checks.extend(part.checks)
    into.sections.extend(part.sections)
    into.failures.extend(part.failures)
    into.timings_s.update(part.timings_s)
    for key, value in part.data.items():
        if isinstance(value, list) and isinstance(into.data.get(key), list):
            into.data[key].extend(value)
        else:
            into.data[key] = value


def _preload() -> None:
    """Import what every worker needs before the workers are forked."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot
    import mujoco  # noqa: F401
    import pinocchio  # noqa: F401
    import scipy.integrate  # noqa: F401


def run_all(targets, opts: RunOptions, fig_dir: Path | None, *, audit: bool):
    """Run every stage of every target, the independent pieces in ``opts.jobs`` processes.

    Args:
        targets: (model, mjcf path or None, shipped) triples.
        opts: run options.
        fig_dir: where figures go (None: no figures).
        audit: also run the seed-formula audit.

    Returns:
        (ModelRuns in target order, audit rows or None, audit figure paths). The results are
        the same for any number of jobs: pieces are merged in a fixed order.
    """
    jobs = _jobs_for(targets, opts)
    if audit:
        jobs.append((-1, "audit", None, _AUDIT_COST_S))
    _JOB_CONTEXT.update(targets=targets, opts=opts, fig_dir=fig_dir)
    workers = max(1, min(opts.jobs, len(jobs)))
    if workers == 1 or opts.debug:
        done = [_run_job(j) for j in jobs]
    else:
        import multiprocessing

        _preload()
        # fork: the workers inherit the loaded models and the imported engines (each would
        # otherwise import them again, ~1-2 s); heaviest pieces first for balance.
        order = sorted(jobs, key=lambda j: -j[3])
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            done = list(pool.imap_unordered(_run_job, order, chunksize=1))
    by_job = {j: r for j, r in done}
    runs = [ModelRun(m.name, str(m.urdf_path), mjcf, shipped=sh) for m, mjcf, sh in targets]
    audit_rows, audit_paths = None, []
    for j in jobs:
        if j[1] == "audit":
            audit_rows, audit_paths, seconds = by_job[j]
            if runs:
                runs[0].timings_s["audit (whole report)"] = seconds
        else:
            _merge(runs[j[0]], by_job[j])
    for run in runs:
        info = opts.derived_mjcf.get(run.urdf)
        if info is not None:
            run.data["mjcf_derived"] = info
            if "error" in info:
                text = (
                    "No MJCF was given, and MuJoCo's URDF import refused the file, so nothing "
                    f"was compared with MuJoCo: {info['error']}"
                )
            else:
                text = (
                    f"No MJCF was given: MuJoCo {info['mujoco']} compiled a copy of "
                    f"{Path(info['from']).name} ({info['file']}, in this report), and the "
                    "geometry comparison and the rollouts ran on it. Changes: "
                    + "; ".join(info["changes"])
                    + "."
                )
            run.sections.insert(
                0,
                Section(
                    f"{run.name}-derived-mjcf",
                    f"{run.name}: MuJoCo's model derived from the URDF",
                    [Paragraph(text, "warn" if "error" in info else "")],
                ),
            )
    return runs, audit_rows, audit_paths
