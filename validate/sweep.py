"""``validate sweep``: an operability study on a Dask cluster, stored as it runs.

The cases of a :class:`bgcrane.offshore.operability.SweepSpec` are cut into batches of consecutive
case indices (:func:`validate.sweep_spec.batches`: sized from the case's cost so that the
scheduler's per-task cost stays well below 5 % of the compute; the spec's ``batch_cases``
overrides it) and mapped over Dask's distributed scheduler: a :class:`distributed.LocalCluster`
on this machine's cores by default, or the cluster at ``--scheduler tcp://host:port`` (or
``DASK_SCHEDULER_ADDRESS``), however it was deployed (dask-jobqueue, dask-kubernetes, ``dask
scheduler`` by hand). A worker that dies takes its running batch with it; the scheduler runs
the batch again on another worker, and since a case's numbers depend on its coordinates only
(:func:`bgcrane.offshore.operability.case_seed`), the results are the same bits.

Only this process writes (workers need no shared disk). Each finished batch goes into
``OUT/cases.zarr`` at once: its rows of the (case, value) array, one chunk per batch, then the
batch's ``done`` flags (two small files per batch). An interrupted sweep keeps every batch written;
``--resume`` runs the rest. When every case is done, ``OUT/results.zarr`` holds the labelled
:class:`xarray.Dataset` (one dimension per axis; no clock in it, so that two sweeps of one
spec write identical bytes), and ``OUT/report.html`` the operability diagrams.

This module runs the cases and is the command; what it reads and checks first is
:mod:`validate.sweep_spec`'s, the store and the labelled results :mod:`validate.sweep_store`'s,
the report :func:`validate.report.sweep.write_report` with one case's 3-D replay
(:mod:`validate.sweep_report`).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import logging
import math
import os
import shutil
import signal
import socket
import sys
import time
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError, EngineError, NumericalError, ReportError
from bgcrane.offshore.operability import SweepSpec, case_seed, check_cases, load_spec, run_case

from .options import positive_int
from .report.sweep import write_report
from .sweep_report import case_view
from .sweep_spec import (
    INLINE,
    TIMING,
    _require,
    _spec_from_json,
    _spec_json,
    batch_size,
    batches,
    check_scheduler,
    variables,
    view_case,
)
from .sweep_store import (
    MANIFEST,
    REPORT,
    RESULTS,
    STORE,
    _columns,
    _create_store,
    _dataset,
    _done_mask,
    _open_store,
    _write_batch,
)

__all__ = [
    "SCHEDULER_ENV",
    "SweepResult",
    "run_batch",
    "run_sweep",
]

#: The environment variable Dask itself reads for the scheduler's address.
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: Seconds to wait for a scheduler's answer.
CONNECT_TIMEOUT_S = 5.0


class SweepResult:
    """What :func:`run_sweep` returns.

    Attributes:
        out: the output folder. dataset: the labelled results
            (:func:`validate.sweep_store.open_results`).
        ran: cases run by this call. resumed: cases found done. failed: the failed cases'
            (index, message). wall_s: from the first task submitted to the last stored [s].
        compute_s: the cases' own time, summed [s]. workers: the workers seen.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def run_batch(spec_json: str, lo: int, hi: int) -> dict:
    """Run cases lo..hi-1 (on a worker); ``spec_json`` the spec as
    :func:`validate.sweep_spec._spec_json` writes it (:meth:`SweepSpec.canonical` with the
    name, batch size and labels).

    Returns:
        dict: ``lo``, ``hi``, ``values`` (name -> list, :func:`validate.sweep_spec.variables`
        and :data:`validate.sweep_spec.TIMING`), ``errors`` ([index, message] of failed
        cases), ``host``, ``pid``.
    """

    spec = _spec_from_json(spec_json)
    names = [*variables(spec), *TIMING]
    values = {k: [] for k in names}
    errors = []
    for i in range(lo, hi):
        try:
            res = run_case(spec, spec.case(i))
            res["failed"] = 0.0
        except BgcraneError as exc:  # the model refused or the rollout diverged: recorded
            c = spec.case(i)
            res = {k: math.nan for k in names}
            res.update(
                workable=0.0,
                failed=1.0,
                governing=-1.0,
                wall_s=0.0,
                compile_s=0.0,
                seed=float(case_seed(spec.seed, c["hs_m"], c["tp_s"], c["heading_deg"])),
            )
            text = str(exc)
            if isinstance(exc, NumericalError) and exc.state is not None:
                text = text.split(", state = ")[0]  # one line: the state is not for a log
            errors.append([i, f"{type(exc).__name__}: {text}"])
        for k in names:
            values[k].append(float(res[k]))
    return {
        "lo": lo,
        "hi": hi,
        "values": values,
        "errors": errors,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


# ---------------------------------------------------------------------------- the client
def _client(scheduler: str | None, workers: int | None):
    """(client, cluster or None): a LocalCluster of ``workers`` single-threaded processes,
    or a client of the scheduler at the address (EngineError if it does not answer)."""

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # TypeError: tls://
            raise EngineError(
                "dask", f"the scheduler at {scheduler} does not answer ({type(exc).__name__})"
            ) from None
        return client, None
    n = workers or len(os.sched_getaffinity(0))
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


class _Progress:
    """A line on stderr as batches finish (rewritten in place on a terminal)."""

    def __init__(self, total: int, already: int, enabled: bool):
        self.total, self.done, self.enabled = total, already, enabled
        self.start, self.ran, self.workable, self.failed = time.perf_counter(), 0, 0, 0
        self.tty = enabled and sys.stderr.isatty()
        self.last = 0.0

    def update(self, res: dict) -> None:
        n = res["hi"] - res["lo"]
        self.done += n
        self.ran += n
        self.workable += int(sum(x == 1.0 for x in res["values"]["workable"]))
        self.failed += len(res["errors"])
        now = time.perf_counter()
        if not self.enabled or (not self.tty and now - self.last < 2.0 and self.done < self.total):
            return
        self.last = now
        rate = self.ran / max(now - self.start, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        line = (
            f"sweep: {self.done}/{self.total} cases ({100.0 * self.done / self.total:.0f} %), "
            f"{rate:.2f} cases/s, ~{left:.0f} s left; this run: {self.workable} of "
            f"{self.ran} workable, {self.failed} failed"
        )
        if self.tty:
            print(
                "\r" + line,
                end="\n" if self.done >= self.total else "",
                file=sys.stderr,
                flush=True,
            )
        else:
            print(line, file=sys.stderr, flush=True)


def default_out(spec) -> Path:
    """``reports/sweep-<name>-<UTC date and time>``."""

    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d-%H%M%S")
    return Path("reports") / f"sweep-{spec.name}-{stamp}"


def run_sweep(
    spec,
    *,
    out: str | os.PathLike | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    report: bool = True,
    view: int | str | None = None,
) -> SweepResult:
    """Run a study (``validate sweep``'s Python form).

    Args:
        spec: a :class:`bgcrane.offshore.operability.SweepSpec` or the path of its TOML file.
        out: the output folder (default :func:`default_out`); it must not exist unless
            ``resume``.
        scheduler: ``tcp://host:port`` of a Dask scheduler,
            :data:`validate.sweep_spec.INLINE` (this process, no Dask), or None:
            ``$DASK_SCHEDULER_ADDRESS`` if set, else a LocalCluster.
        workers: the LocalCluster's worker processes (default: this process's cores).
        resume: continue the sweep stored in ``out`` (the same spec), running the cases not
            yet done.
        progress: a progress line on stderr. report: write report.html and its figures.
        view: a case's index: report.html gets that case's interactive 3-D replay
            (:func:`validate.sweep_report.case_view`; the case is run again here, its states kept).

    Raises:
        ModelFileError: a bad spec file. EngineError: the scheduler does not answer.
        ReportError: ``out`` exists (without resume), or holds another spec's sweep.
        Nothing is written before the spec is read and the scheduler answers.
    """

    if scheduler is not None:
        check_scheduler(scheduler)
    _require(("zarr", "xarray") if scheduler == INLINE else ("zarr", "xarray", "distributed"))
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    check_cases(spec)
    if view is not None:
        view = view_case(spec, view)
    out = Path(out) if out is not None else default_out(spec)
    if scheduler is None:
        scheduler = os.environ.get(SCHEDULER_ENV) or None
        if scheduler is not None:
            check_scheduler(scheduler)
    store = out / STORE
    if resume:
        if not store.exists():
            raise ReportError(f"{out}: no sweep to resume ({STORE} missing)")
        _open_store(store, spec)  # refuses another spec's store before any work
    elif out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ReportError(f"{out}: already exists; choose another --out, or --resume the sweep")
    client = cluster = None
    if scheduler != INLINE:
        client, cluster = _client(scheduler, workers)
    try:
        if resume:
            g = _open_store(store, spec)
        else:
            out.mkdir(parents=True, exist_ok=True)
            g = _create_store(store, spec, batch_size(spec))
            if spec.path:  # the study as given, beside its results
                (out / "spec.toml").write_bytes(Path(spec.path).read_bytes())
        size = int(g.attrs["batch_cases"])
        done = _done_mask(g, spec)
        todo = [(lo, hi) for lo, hi in batches(spec, size) if not done[lo:hi].all()]
        already = int(done.sum())
        if progress and resume:
            print(
                f"sweep: resuming {out}: {already} of {spec.size} cases done, "
                f"{spec.size - already} to run",
                file=sys.stderr,
            )
        bar = _Progress(spec.size, already, progress)
        started = time.perf_counter()
        seen: set = set()
        text = _spec_json(spec)
        if client is None:
            for lo, hi in todo:
                res = run_batch(text, lo, hi)
                _write_batch(g, res)
                seen.add((res["host"], res["pid"]))
                bar.update(res)
        else:
            from distributed import as_completed

            futures = [
                client.submit(
                    run_batch,
                    text,
                    lo,
                    hi,
                    key=f"bgcrane-sweep-{spec.digest()[:12]}-{lo}",
                    pure=False,
                )
                for lo, hi in todo
            ]
            try:
                for fut in as_completed(futures):
                    res = fut.result()
                    _write_batch(g, res)
                    seen.add((res["host"], res["pid"]))
                    bar.update(res)
                    fut.release()
            except (KeyboardInterrupt, BgcraneError):
                raise
            except Exception as exc:  # the cluster lost a batch beyond Dask's retries, or itself
                done_now = int(_done_mask(g, spec).sum())
                raise EngineError(
                    "dask",
                    f"the sweep stopped: {type(exc).__name__}: {exc} ({done_now} of {spec.size} "
                    f"cases are stored; --resume --out {out} runs the rest)",
                ) from exc
        wall = time.perf_counter() - started
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    cols = _columns(g)
    flat = {k: cols[k] for k in variables(spec)}
    timing = {k: cols[k] for k in TIMING}
    done = _done_mask(g, spec)
    ds = _dataset(spec, flat, done)
    ran = sum(hi - lo for lo, hi in todo)
    ran_index = np.array([i for lo, hi in todo for i in range(lo, hi)], int)
    errors = [tuple(e) for e in g.attrs.get("errors", [])]
    manifest = {
        "name": spec.name,
        "digest": spec.digest(),
        "cases": spec.size,
        "ran": ran,
        "resumed": already,
        "batch_cases": size,
        "batches": len(todo),
        "wall_s": wall,
        "compute_s": float(np.nansum(timing["wall_s"][ran_index])),
        "workers": len(seen),
        "scheduler": scheduler or "LocalCluster",
        "failed": [list(e) for e in errors],
    }
    if done.all():
        tmp = out / (RESULTS + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        ds.to_zarr(tmp, mode="w", consolidated=False)
        shutil.rmtree(out / RESULTS, ignore_errors=True)
        os.replace(tmp, out / RESULTS)
        if report:
            extra = []
            if view is not None:
                section, info = case_view(spec, view, out)
                extra.append(section)
                manifest["view"] = {"case": view, **(info or {"built": False})}
            write_report(out, spec, ds, timing, extra=extra)
    (out / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return SweepResult(
        out=out,
        dataset=ds,
        ran=ran,
        resumed=already,
        failed=errors,
        wall_s=wall,
        compute_s=manifest["compute_s"],
        workers=len(seen),
    )


# ---------------------------------------------------------------------------- the command
def main_sweep(argv: list[str]) -> int:
    """``validate sweep SPEC.toml [--scheduler ADDRESS] [--workers N] [--out DIR]
    [--resume]``: exit 0 when every case ran, 1 when some failed (diverged; they are in the
    store and the report), 2 on bad input (nothing written) or a cluster that stopped
    answering mid-sweep, 130 when interrupted (in both the finished cases are kept;
    ``--resume`` runs the rest)."""

    p = argparse.ArgumentParser(
        prog="validate sweep",
        description="An operability study: run the crane on the vessel over a grid of sea "
        "states and lift set-ups (SPEC.toml: axes, duration, step, criteria; see "
        "examples/operability.toml) on a Dask cluster, store each case as it finishes "
        "(OUT/cases.zarr), then the labelled results (OUT/results.zarr) and the operability "
        "diagrams (OUT/report.html).",
        epilog="Exit status: 0 every case ran, 1 some cases failed (diverged), 2 a usage or "
        "input error (nothing written) or a cluster that failed mid-sweep, 130 interrupted "
        "(--resume continues).",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="the study")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help=f"a Dask scheduler, tcp://host:port (default: ${SCHEDULER_ENV}, else a "
        "LocalCluster on this machine's cores); 'inline' runs every case in this process",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="the LocalCluster's worker processes (default: this machine's cores)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        help="output folder (default: reports/sweep-NAME-DATE); must not exist unless --resume",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in --out: run only the cases not yet done",
    )
    p.add_argument(
        "--view",
        metavar="CASE",
        help="add case CASE's interactive 3-D replay (its index, as in sweep.json and the "
        "report's tables) to report.html; the case is run again with its states kept",
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    args = p.parse_args(argv)
    if args.resume and args.out is None:
        p.error("--resume needs --out DIR (the sweep to continue)")
    if args.workers and (args.scheduler or os.environ.get(SCHEDULER_ENV)):
        p.error("--workers sizes the LocalCluster; a --scheduler's cluster has its own workers")
    # SIGINT and SIGTERM stop the sweep as Ctrl-C does (KeyboardInterrupt: the finished cases
    # are kept). SIGINT too, explicitly: a process started in the background by a shell
    # without job control (nohup ... &, CI runners) inherits SIGINT ignored.
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, signal.default_int_handler)
    try:
        res = run_sweep(
            args.spec,
            out=args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            progress=not args.quiet,
            view=args.view,
        )
    except BgcraneError as exc:
        if args.debug:
            raise
        print(f"validate sweep: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "\nvalidate sweep: interrupted; finished cases are kept: run again with "
            "--resume --out DIR to finish",
            file=sys.stderr,
        )
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    ds = res.dataset
    print(
        f"validate sweep: {int(ds['workable'].sum())} of {ds['workable'].size} cases workable; "
        f"{res.ran} run here ({res.resumed} found done) on {res.workers} worker(s) in "
        f"{res.wall_s:.1f} s; {res.out / RESULTS}, {res.out / REPORT}"
    )
    for index, message in res.failed:
        print(f"validate sweep: case {index} failed: {message}", file=sys.stderr)
    return 1 if res.failed else 0
