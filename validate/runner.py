"""Run every stage of every model into its results: the :data:`STAGES` table (each stage a
module of :mod:`validate.stages`), the independent pieces in worker processes, merged in a
fixed order so that the results do not depend on how many."""

from __future__ import annotations

import functools
import multiprocessing
import os
import sys
import threading
import time
import traceback
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError
from bgcrane.scenarios import VESSEL_SCENARIOS, hydraulic_lift_run

from .audit.section import run_report_audit
from .report.html import Paragraph, Section
from .results.model_run import ModelRun, RunOptions
from .stages.ahc import ahc_stage
from .stages.bond_graphs import bond_graph_stage
from .stages.floating import floating_geometry_stage, floating_rollout_stage
from .stages.fmu_import import fmu_stage
from .stages.geometry import cylinder_stage, geometry_stage
from .stages.hydraulics import hydraulic_stage
from .stages.inertia import inertia_stage
from .stages.loops import loops_stage
from .stages.performance import performance_stage
from .stages.speed_accuracy import speed_accuracy_stage
from .stages.static_check import static_stage
from .stages.trajectories import model_scenarios, rollout_stage
from .stages.vessel import vessel_stage
from .stages.vessel_runs import prepare_kernels

__all__ = ["ModelRun", "RunOptions", "run_all"]


#: The stages, in order; each takes (run, model, options, figure folder or None).
def _rollouts(run, model, opts, fig_dir, scenarios=None):

    if getattr(model, "floating", False):
        floating_rollout_stage(run, model, opts, fig_dir)
        return
    rollout_stage(run, model, opts, fig_dir, scenarios=scenarios)


def _geometry(run, model, opts, fig_dir):

    if getattr(model, "floating", False):
        floating_geometry_stage(run, model, opts, fig_dir)
        return
    geometry_stage(run, model, opts, fig_dir)


def _cylinders(run, model, opts, fig_dir):

    cylinder_stage(run, model, opts, fig_dir)


def _speed_accuracy(run, model, opts, fig_dir):

    speed_accuracy_stage(run, model, opts, fig_dir)


def _vessel(run, model, opts, fig_dir, scenarios=None):

    vessel_stage(run, model, opts, fig_dir, scenarios=scenarios)


def _ahc(run, model, opts, fig_dir):

    ahc_stage(run, model, opts, fig_dir)


def _hydraulics(run, model, opts, fig_dir):

    hydraulic_stage(run, model, opts, fig_dir)


def _performance(run, model, opts, fig_dir):

    performance_stage(run, model, opts, fig_dir)


def _inertia(run, model, opts, fig_dir):

    inertia_stage(run, model, opts, fig_dir)


def _loops(run, model, opts, fig_dir):

    loops_stage(run, model, opts, fig_dir)


def _fmu(run, model, opts, fig_dir):

    fmu_stage(run, model, opts, fig_dir)


STAGES = [
    ("inertia", _inertia),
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
    ("loops", _loops),
    ("performance", _performance),
]
#: The stages of an MJCF with loops and no URDF (``validate --mjcf FILE``, ``--benchmark``).
LOOP_STAGES = ("inertia", "loops")


def _run_stage(run: ModelRun, name: str, fn, model, opts: RunOptions, fig_dir: Path | None) -> None:
    """Run one stage into ``run``; a failure is recorded and shown, the others still run."""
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

    jobs = []
    for i, (model, mjcf, shipped) in enumerate(targets):
        loops = getattr(model, "loops", False)
        for name, _ in STAGES:
            if opts.stages is not None and name not in opts.stages:
                continue
            if loops and name not in LOOP_STAGES:
                continue
            if name == "loops" and not loops and not (shipped and model.name == "crane"):
                continue
            if name == "fmu" and opts.fmu_map is None:
                continue
            if name == "rollouts" and shipped and mjcf is not None:
                for sc in model_scenarios(model.name):
                    jobs.append((i, name, sc, _SCENARIO_COST_S.get(sc, 1.0)))
            elif name == "vessel" and _vessel_pieces(model, mjcf, shipped, opts):
                for sc in VESSEL_SCENARIOS:
                    jobs.append((i, name, sc, _SCENARIO_COST_S.get(sc, 1.0)))
            else:
                cost = {
                    "rollouts": 1.0,
                    "speed_accuracy": 1.5,
                    "performance": 1.0,
                    "fmu": 3.0,
                    "loops": 8.0,
                }
                cost = cost.get(name, 0.3)
                if name == "vessel":
                    cost = 0.1
                if name == "ahc":
                    cost = 5.0 if model.name == "crane" and shipped else 0.1
                if name == "hydraulics":
                    cost = 40.0 if model.name == "crane" and shipped else 0.1
                jobs.append((i, name, None, cost))
    return jobs


def _job_label(job: tuple, targets) -> str:
    """What the progress calls a job: ``crane: rollouts/crane_lift``, ``seed-formula audit``."""
    i, name, scenario, _ = job
    if name == "audit":
        return "seed-formula audit"
    return f"{targets[i][0].name}: {name if scenario is None else f'{name}/{scenario}'}"


def _run_job(job: tuple):
    """Run one job on a fresh partial ModelRun (in a worker or in this process).

    Returns:
        (job, its result, the seconds it took here).
    """
    start = time.perf_counter()
    i, name, scenario, _ = job
    targets, opts, fig_dir = (_JOB_CONTEXT[k] for k in ("targets", "opts", "fig_dir"))
    if name == "audit":
        rows, paths = run_report_audit(seed=opts.seed, folder=fig_dir)
        seconds = time.perf_counter() - start
        return job, (rows, paths, seconds), seconds
    model, mjcf, shipped = targets[i]
    part = ModelRun(model.name, _urdf(model), mjcf, shipped=shipped)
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
    return job, part, time.perf_counter() - start


def _urdf(model) -> str | None:
    """The model's URDF path for its results (None: an MJCF with loops, no URDF)."""
    return None if model.urdf_path is None else str(model.urdf_path)


def _failed(result) -> bool:
    """Whether a job's result is a partial run with a stage that could not finish."""
    return bool(getattr(result, "failures", None))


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
    """Import what every worker needs before the workers are forked: matplotlib (the engines
    came with the stages this module imports)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot


#: The jobs that read the hydraulic lift's run (bgcrane.scenarios.hydraulic_lift_run).
_HYDRAULIC_JOBS = {("hydraulics", None), ("rollouts", "crane_hydraulic_lift")}


def shared_work(jobs, targets) -> dict[str, float]:
    """Compute, in this process and before any worker starts, what more than one job reads:
    the hydraulic lift's run (the ``hydraulics`` stage and the ``crane_hydraulic_lift``
    rollout both use it), and the vessel scenarios' compiled kernels (each scenario's job
    runs them). The workers, forked after, inherit it in memory (it is cached per
    process), so no two jobs compute it, and a warm on-disk cache is read once. Returns the
    seconds each part took (for the provenance's timings)."""
    seconds: dict[str, float] = {}
    needs = any(
        (name, scenario) in _HYDRAULIC_JOBS and targets[i][0].name == "crane" and targets[i][2]
        for i, name, scenario, _ in jobs
        if i >= 0
    )
    if needs:
        start = time.perf_counter()
        hydraulic_lift_run()
        seconds["shared: hydraulic lift run"] = time.perf_counter() - start
    # The vessel scenarios' compiled kernels (one rollout for both: the motion is its input;
    # the hold controller MuJoCo's loop calls), built here once rather than by two workers
    # at the same time.
    if any(
        name == "vessel" and scenario is not None and targets[i][0].name == "crane"
        for i, name, scenario, _ in jobs
        if i >= 0
    ):
        start = time.perf_counter()
        prepare_kernels()
        seconds["shared: vessel kernels"] = time.perf_counter() - start
    return seconds


# ---------------------------------------------------------------------------- progress
def _clock(seconds: float) -> str:
    """``MM:SS``, or ``H:MM:SS`` past an hour (tqdm's own format of the elapsed time)."""
    m, s = divmod(max(0, round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class JobProgress:
    """How far :func:`run_all` is, on stderr, driven by the parent process as jobs finish.

    On a terminal: one line rewritten in place by tqdm (jobs done out of the total, the
    elapsed time, an estimate of the time left, the jobs running), refreshed every second.
    Otherwise: one plain line when the run starts and one per finished job
    (``validate: 5/23 crane: rollouts/crane_lift done (12.3 s); 00:41 elapsed, ~01:10 left``),
    with no carriage return or escape code. Disabled (``--quiet``): nothing at all.

    The estimate of the time left is weighted by the jobs' costs (the last field of a job:
    seconds measured on the project's 2-core machine, :data:`_SCENARIO_COST_S` and
    :func:`_jobs_for`), not a count of jobs. The workers take the jobs in the order given,
    one at a time, so the jobs running now, and since when, follow from the ones finished.
    The costs are scaled by how long the jobs really take on this machine now: the ratio of
    the finished jobs' seconds to their costs, or if larger the same ratio with the running
    jobs counted at the time they have run so far (a slow machine shows before its first job
    finishes); both start from the table itself, weighted as :attr:`PRIOR_S` seconds of
    cost. The estimate is the scaled cost still to run (a running job's less the time it has
    run, never below zero) shared by the workers still busy, but never less than the
    longest single job left. It is an estimate: a job over its scaled cost counts as done.
    """

    #: Weight, in seconds of cost, of the cost table itself against the measured times.
    PRIOR_S = 10.0

    def __init__(
        self, jobs, label, *, workers: int = 1, stream=None, enabled=True, clock=time.monotonic
    ):
        self.order = list(jobs)  # the order in which the workers take them
        self.label = label  # job -> its name on the line
        self.workers = max(1, workers)
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and _isatty(self.stream)
        self.clock = clock
        self.finished: dict[tuple, float] = {}  # job -> its seconds
        self.started: dict[tuple, float] = {}  # job -> when it started (clock)
        self._bar = None
        self._stop = None
        self._lock = threading.Lock()  # the ticker thread reads what done() writes

    # -- the estimate
    def _scale(self, now: float) -> float:
        cost = sum(j[3] for j in self.finished) + self.PRIOR_S
        took = sum(self.finished.values()) + self.PRIOR_S
        running = self.running()
        # A running job will take at least as long as it has run so far.
        so_far = (took + sum(now - self.started[j] for j in running)) / (
            cost + sum(j[3] for j in running)
        )
        return max(took / cost, so_far)

    def running(self) -> list[tuple]:
        """The jobs started and not finished, in the order they started."""
        return [j for j in self.started if j not in self.finished]

    def left_s(self) -> float:
        """Estimated seconds until the last job finishes (see the class's docstring)."""
        now = self.clock()
        k = self._scale(now)
        left = [max(k * j[3] - (now - self.started[j]), 0.0) for j in self.running()]
        left += [k * j[3] for j in self.order if j not in self.started]
        if not left:
            return 0.0
        return max(sum(left) / min(self.workers, len(left)), max(left))

    def _start_next(self, now: float) -> None:
        while len(self.running()) < self.workers and len(self.started) < len(self.order):
            self.started[self.order[len(self.started)]] = now

    # -- what it shows
    def _postfix(self) -> str:
        """The line after the count and the elapsed time, cut to the terminal's width."""
        text = f"~{_clock(self.left_s())} left"
        running = self.running()
        if running:
            text += "; running " + ", ".join(self.label(j) for j in running)
        n = len(self.order)
        room = self._width() - len(f"validate: {n}/{n} jobs, 0:00:00 elapsed, ")
        if len(text) > room:
            text = text[: room - 3] + "..." if room > 3 else ""
        return text

    def _say(self, text: str) -> None:
        print(f"validate: {text}", file=self.stream, flush=True)

    def begin(self, *, ticker: bool = False) -> JobProgress:
        """Start the clock and show the line (on a terminal, ``ticker``: a thread refreshes
        it every second; without, call :meth:`tick`)."""
        self.t0 = self.clock()
        self._start_next(self.t0)
        if not self.enabled:
            return self
        if not self.tty:
            procs = f"{self.workers} processes" if self.workers > 1 else "1 process"
            self._say(
                f"0/{len(self.order)} jobs in {procs}; ~{_clock(self.left_s())} by the cost table"
            )
            return self
        from tqdm import tqdm

        class _Bar(tqdm):
            monitor_interval = 0  # no monitor thread (the pool forks from this process)

        self._bar = _Bar(
            total=len(self.order),
            file=self.stream,
            desc="validate",
            bar_format="{desc}: {n_fmt}/{total_fmt} jobs, {elapsed} elapsed{postfix}",
            ncols=self._width(),
            mininterval=0,
            miniters=1,
            smoothing=0,
            leave=True,
        )
        self._bar.set_postfix_str(self._postfix(), refresh=True)
        if ticker:
            self._stop = threading.Event()
            threading.Thread(target=self._tick_every_second, daemon=True).start()
        return self

    def _width(self) -> int:
        """The terminal's width less one (a full line would wrap), 80 if it says 0."""
        try:
            columns = os.get_terminal_size(self.stream.fileno()).columns
        except (AttributeError, OSError, ValueError):
            columns = 0
        return (columns or 80) - 1

    def _tick_every_second(self) -> None:
        while not self._stop.wait(1.0):
            self.tick()

    def tick(self) -> None:
        """Refresh the line on a terminal (the elapsed time and the estimate move on)."""
        with self._lock:
            if self._bar is not None:
                self._bar.ncols = self._width()
                self._bar.set_postfix_str(self._postfix(), refresh=True)

    def done(self, job: tuple, seconds: float, *, failed: bool = False) -> None:
        """``job`` has finished (in ``seconds``, measured where it ran)."""
        with self._lock:
            now = self.clock()
            self.finished[job] = seconds
            self.started.setdefault(job, now - seconds)
            self._start_next(now)
            if not self.enabled:
                return
            if self._bar is not None:
                self._bar.ncols = self._width()
                self._bar.set_postfix_str(self._postfix(), refresh=False)
                self._bar.update(1)
                return
        self._say(
            f"{len(self.finished)}/{len(self.order)} {self.label(job)} "
            f"{'FAILED' if failed else 'done'} ({seconds:.1f} s); "
            f"{_clock(now - self.t0)} elapsed, ~{_clock(self.left_s())} left"
        )

    def close(self) -> None:
        """End the line (on a terminal: a newline, the line left as it is)."""
        if self._stop is not None:
            self._stop.set()
        with self._lock:
            self._close_bar()

    def _close_bar(self) -> None:
        if self._bar is not None:
            if len(self.finished) == len(self.order):
                self._bar.set_postfix_str("", refresh=False)
            self._bar.close()
            self._bar = None

    def __enter__(self) -> JobProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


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
    shared = shared_work(jobs, targets)
    label = functools.partial(_job_label, targets=targets)
    if workers == 1 or opts.debug:
        progress = JobProgress(jobs, label, enabled=not opts.quiet)
        done = []
        with progress.begin(ticker=True):
            for j in jobs:
                done.append(_run_job(j))
                progress.done(j, done[-1][2], failed=_failed(done[-1][1]))
    else:
        _preload()
        # fork: the workers inherit the loaded models and the imported engines (each would
        # otherwise import them again, ~1-2 s); heaviest pieces first for balance.
        order = sorted(jobs, key=lambda j: -j[3])
        progress = JobProgress(order, label, workers=workers, enabled=not opts.quiet)
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            # The progress starts once the workers are forked, and is driven from here as
            # the results come (a second's timeout refreshes the line meanwhile).
            results = pool.imap_unordered(_run_job, order, chunksize=1)
            done = []
            with progress.begin():
                while len(done) < len(order):
                    try:
                        done.append(results.next(timeout=1.0))
                    except multiprocessing.TimeoutError:
                        progress.tick()
                        continue
                    progress.done(done[-1][0], done[-1][2], failed=_failed(done[-1][1]))
    by_job = {j: r for j, r, _ in done}
    runs = [ModelRun(m.name, _urdf(m), mjcf, shipped=sh) for m, mjcf, sh in targets]
    if runs:
        runs[0].timings_s.update(shared)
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
