"""Run every stage of every model into its results: the :data:`STAGES` table (each stage a
module of :mod:`validate.stages`), the independent pieces in worker processes, merged in a
fixed order so that the results do not depend on how many."""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError

from .report.html import Paragraph, Section
from .results.model_run import ModelRun, RunOptions

__all__ = ["ModelRun", "RunOptions", "run_all"]


def _progress(opts: RunOptions, text: str) -> None:
    if not opts.quiet:
        print(f"validate: {text}", file=sys.stderr, flush=True)


def static_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Static cross-check with Pinocchio, closed forms and properties
    (:func:`validate.stages.static_check.static_stage`)."""
    from .stages.static_check import static_stage as stage

    stage(run, model, opts, fig_dir)


def bond_graph_stage(run: ModelRun, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """The seed's bond graphs of a shipped model
    (:func:`validate.stages.bond_graphs.bond_graph_stage`)."""
    from .stages.bond_graphs import bond_graph_stage as stage

    stage(run, model, opts, fig_dir)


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
