"""``validate sweep``: an operability study on a Dask cluster, stored as it runs.

The cases of a :class:`bgcrane.offshore.operability.SweepSpec` are cut into batches of consecutive
case indices (:func:`batches`: sized from the case's cost so that the scheduler's per-task
cost stays well below 5 % of the compute; the spec's ``batch_cases`` overrides it) and mapped over
Dask's distributed scheduler: a :class:`distributed.LocalCluster` on this machine's cores by
default, or the cluster at ``--scheduler tcp://host:port`` (or ``DASK_SCHEDULER_ADDRESS``),
however it was deployed (dask-jobqueue, dask-kubernetes, ``dask scheduler`` by hand). A worker
that dies takes its running batch with it; the scheduler runs the batch again on another
worker, and since a case's numbers depend on its coordinates only
(:func:`bgcrane.offshore.operability.case_seed`), the results are the same bits.

Only this process writes (workers need no shared disk). Each finished batch goes into
``OUT/cases.zarr`` at once: its rows of the (case, value) array, one chunk per batch, then the
batch's ``done`` flags (two small files per batch). An interrupted sweep keeps every batch written;
``--resume`` runs the rest. When every case is done, ``OUT/results.zarr`` holds the labelled
:class:`xarray.Dataset` (one dimension per axis; no clock in it, so that two sweeps of one
spec write identical bytes), and ``OUT/report.html`` the operability diagrams.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.util
import json
import logging
import math
import os
import re
import shutil
import signal
import socket
import sys
import time
from pathlib import Path

import numpy as np

from bgcrane.errors import BgcraneError, EngineError, InputError, NumericalError, ReportError
from bgcrane.offshore.operability import _rollout_for, case_seed, run_case

from .options import positive_int
from .report.html import Section
from .report.sweep import write_report
from .report.view3d import LICENSE_FILE, license_text
from .stages.vessel import vessel_scene_view

__all__ = [
    "SCHEDULER_ENV",
    "SweepResult",
    "batches",
    "check_scheduler",
    "open_results",
    "run_batch",
    "run_sweep",
]

#: The environment variable Dask itself reads for the scheduler's address.
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: ``--scheduler inline``: every case in this process, no Dask (debugging, the reference run).
INLINE = "inline"
#: The compute a task should carry [s]: Dask's cost per task is a few ms (scheduling,
#: serialising the batch's results, the round trip: measured by benchmarks/run.py), so this
#: keeps it well below 5 %, with batches small enough to spread a short study's cases.
TARGET_BATCH_S = 0.5
#: A case's cost before measuring [s per RK4 step, s per case]: the crane with winch and AHC
#: on this project's 2-core machine (benchmarks/README.md), and the sea's set-up.
STEP_S_ESTIMATE = 1.3e-6
CASE_SETUP_S = 0.1
#: Seconds to wait for a scheduler's answer.
CONNECT_TIMEOUT_S = 5.0
STORE, RESULTS, MANIFEST, REPORT = "cases.zarr", "results.zarr", "sweep.json", "report.html"
#: Values of the store beside the quantities and margins: the case's verdict, the governing
#: criterion, the sea's seed, whether it failed (diverged or refused by the model), and this
#: machine's clock (``wall_s``, ``compile_s``: kept in the store and the report, not in
#: results.zarr).
EXTRA = ("workable", "governing", "seed", "failed")
TIMING = ("wall_s", "compile_s")


class SweepResult:
    """What :func:`run_sweep` returns.

    Attributes:
        out: the output folder. dataset: the labelled results (:func:`open_results`).
        ran: cases run by this call. resumed: cases found done. failed: the failed cases'
            (index, message). wall_s: from the first task submitted to the last stored [s].
        compute_s: the cases' own time, summed [s]. workers: the workers seen.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def variables(spec) -> list[str]:
    """The store's per-case values: the quantities, each criterion's margin, :data:`EXTRA`."""
    from bgcrane.offshore.operability import QUANTITIES

    return [*QUANTITIES, *(f"margin_{c.quantity}" for c in spec.criteria), *EXTRA]


def batch_size(spec) -> int:
    """Cases per task: the spec's ``batch_cases``, else enough for :data:`TARGET_BATCH_S`."""
    if spec.batch_cases:
        return int(spec.batch_cases)
    case_s = spec.steps * STEP_S_ESTIMATE + CASE_SETUP_S
    return max(1, min(spec.size, math.ceil(TARGET_BATCH_S / case_s)))


def batches(spec, size: int | None = None) -> list[tuple[int, int]]:
    """The batches [lo, hi) of consecutive case indices (every one ``size`` long but the
    last); the same for any number of workers, so a resumed sweep meets its own chunks."""
    size = batch_size(spec) if size is None else int(size)
    return [(lo, min(lo + size, spec.size)) for lo in range(0, spec.size, size)]


def run_batch(spec_json: str, lo: int, hi: int) -> dict:
    """Run cases lo..hi-1 (on a worker); ``spec_json`` the spec as :func:`_spec_json` writes
    it (:meth:`SweepSpec.canonical` with the name, batch size and labels).

    Returns:
        dict: ``lo``, ``hi``, ``values`` (name -> list, :func:`variables` and
        :data:`TIMING`), ``errors`` ([index, message] of failed cases), ``host``, ``pid``.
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


def _spec_from_json(text: str):
    from bgcrane.offshore.operability import Criterion, SweepSpec

    d = json.loads(text)
    axes = {
        a: tuple(tuple(v) if isinstance(v, list) else v for v in vals)
        for a, vals in d["axes"].items()
    }
    crit = tuple(Criterion(q, float(lim), kind, label) for q, kind, lim, label in d["criteria"])
    return SweepSpec(
        name=d["name"],
        axes=axes,
        duration_s=d["duration_s"],
        dt_s=d["dt_s"],
        settle_s=d["settle_s"],
        stride=d["stride"],
        seed=d["seed"],
        wire_law=d["wire_law"],
        criteria=crit,
        batch_cases=d["batch_cases"],
    )


def _spec_json(spec) -> str:
    d = spec.canonical()
    d["name"] = spec.name
    d["batch_cases"] = spec.batch_cases
    d["criteria"] = [[c.quantity, c.kind, c.limit, c.label] for c in spec.criteria]
    return json.dumps(d, sort_keys=True)


# ---------------------------------------------------------------------------- the store
def _create_store(path: Path, spec, size: int):
    """``values`` (case, value) float64 in chunks of one batch's rows (column names in
    ``attrs['variables']``), ``done`` (case,) uint8: two files per batch."""
    import zarr

    names = [*variables(spec), *TIMING]
    g = zarr.open_group(str(path), mode="w-")
    g.create_array(
        "values",
        shape=(spec.size, len(names)),
        chunks=(size, len(names)),
        dtype="f8",
        fill_value=math.nan,
    )
    g.create_array("done", shape=(spec.size,), chunks=(size,), dtype="u1", fill_value=0)
    g.attrs.update(
        digest=spec.digest(), spec=_spec_json(spec), batch_cases=size, errors=[], variables=names
    )
    return g


def _columns(g) -> dict[str, np.ndarray]:
    """The store's values by name, each (case,)."""
    table = np.asarray(g["values"][:])
    return {name: table[:, j] for j, name in enumerate(g.attrs["variables"])}


def _open_store(path: Path, spec):
    import zarr

    try:
        g = zarr.open_group(str(path), mode="r+")
        digest = g.attrs["digest"]
    except Exception as exc:
        raise ReportError(f"{path}: not a sweep store to resume ({type(exc).__name__})") from None
    if digest != spec.digest():
        raise ReportError(
            f"{path}: made by another spec (its axes, duration, step, seed or criteria "
            "differ); --resume continues the same study only"
        )
    return g


def _done_mask(g, spec) -> np.ndarray:
    """The finished cases; a chunk that cannot be read (a write cut off) counts as not done."""
    size = int(g.attrs["batch_cases"])
    done = np.zeros(spec.size, bool)
    arr = g["done"]
    for lo, hi in batches(spec, size):
        try:
            done[lo:hi] = np.asarray(arr[lo:hi]) == 1
        except Exception:
            continue
    return done


def _write_batch(g, res: dict) -> None:
    lo, hi = res["lo"], res["hi"]
    names = g.attrs["variables"]
    g["values"][lo:hi] = np.column_stack([np.asarray(res["values"][k], float) for k in names])
    if res["errors"]:
        g.attrs["errors"] = [*g.attrs.get("errors", []), *res["errors"]]
    g["done"][lo:hi] = 1  # last: a batch is done only once all its values are stored


def open_results(out: str | os.PathLike):
    """The labelled results of a sweep folder as an :class:`xarray.Dataset`: one dimension
    per axis of :data:`bgcrane.offshore.operability.AXES` (``pose`` labelled
    ``"slew,luff,knuckle"``, its angles in ``pose_rad``), a variable per quantity and margin,
    ``workable`` (bool), ``governing`` (the criterion's index, labels in ``attrs['criteria']``),
    ``seed``, ``failed``, ``done`` (False where an unfinished sweep has no result yet).

    Reads ``results.zarr`` when the sweep finished, else assembles the store (cases.zarr).
    """
    import xarray as xr

    out = Path(out)
    if (out / RESULTS).exists():
        return xr.open_zarr(out / RESULTS, consolidated=False).load()
    spec = _spec_from_json(_read_attrs(out / STORE)["spec"])
    import zarr

    g = zarr.open_group(str(out / STORE), mode="r")
    cols = _columns(g)
    return _dataset(spec, {k: cols[k] for k in variables(spec)}, _done_mask(g, spec))


def _read_attrs(path: Path) -> dict:
    import zarr

    try:
        return zarr.open_group(str(path), mode="r").attrs.asdict()
    except Exception as exc:
        raise ReportError(f"{path}: not a sweep store ({type(exc).__name__})") from None


def _dataset(spec, flat: dict, done: np.ndarray):
    """The labelled Dataset of flat per-case arrays (C order over the axes)."""
    import xarray as xr

    from bgcrane.offshore.operability import AXES, QUANTITIES

    shape = spec.shape
    dims = list(AXES)
    coords = {a: list(spec.axes[a]) for a in AXES if a != "pose"}
    coords["pose"] = np.array([",".join(f"{x:g}" for x in p) for p in spec.axes["pose"]], object)
    coords["pose_rad"] = (("pose", "joint"), np.array(spec.axes["pose"], float))
    coords["joint"] = np.array(["slew", "luff", "knuckle"], object)
    data = {}
    for name, vals in flat.items():
        arr = np.asarray(vals, float).reshape(shape)
        if name == "workable":
            arr = arr == 1.0
        elif name == "governing":
            arr = np.where(np.isnan(arr), -1, arr).astype(np.int16)
        elif name == "seed":
            arr = np.where(np.isnan(arr), 0, arr).astype(np.uint64)
        elif name == "failed":
            arr = arr == 1.0
        attrs = {}
        if name in QUANTITIES:
            attrs = {"long_name": QUANTITIES[name][0], "units": QUANTITIES[name][1]}
        data[name] = (dims, arr, attrs)
    data["done"] = (dims, np.asarray(done, bool).reshape(shape))
    ds = xr.Dataset(data, coords=coords)
    for a in AXES:
        ds[a].attrs.update(long_name=AXES[a][0], units=AXES[a][1])
    ds.attrs.update(
        name=spec.name,
        spec=_spec_json(spec),
        digest=spec.digest(),
        criteria=json.dumps([c.label for c in spec.criteria]),
        criteria_quantities=json.dumps([c.quantity for c in spec.criteria]),
    )
    return ds


# ---------------------------------------------------------------------------- the client
#: A scheduler's address as ``--scheduler`` takes it: ``tcp://`` or ``ws://`` (or no
#: scheme: tcp), a host name, IPv4 or [IPv6] address, and a port. TLS and UCX need settings
#: this command does not take (distributed raised TypeError for them).
_ADDRESS = re.compile(
    r"(?:(?:tcp|ws)://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]{0,252}):(?P<port>[0-9]{1,5})"
)


def check_scheduler(address: str) -> str:
    """The address, if ``--scheduler`` can take it (:data:`INLINE` or ``[tcp://]HOST:PORT``,
    ``ws://HOST:PORT``), checked before any connection.

    Raises:
        InputError: naming ``--scheduler`` and the address.
    """

    m = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    if address != INLINE and not (m and 1 <= int(m["port"]) <= 65535):
        raise InputError(
            "--scheduler", f"'{INLINE}' or a Dask scheduler's tcp://HOST:PORT", repr(address)
        )
    return address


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


def _require(modules) -> None:
    """EngineError naming the extra when one of the sweep's libraries is not installed."""

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise EngineError(
            "dask",
            f"validate sweep needs {', '.join(missing)}: pip install -e '.[sweep]' (the sweep "
            "extra: Dask's distributed, xarray, zarr)",
        )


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
        scheduler: ``tcp://host:port`` of a Dask scheduler, :data:`INLINE` (this process, no
            Dask), or None: ``$DASK_SCHEDULER_ADDRESS`` if set, else a LocalCluster.
        workers: the LocalCluster's worker processes (default: this process's cores).
        resume: continue the sweep stored in ``out`` (the same spec), running the cases not
            yet done.
        progress: a progress line on stderr. report: write report.html and its figures.
        view: a case's index: report.html gets that case's interactive 3-D replay
            (:func:`case_view`; the case is run again here, its states kept).

    Raises:
        ModelFileError: a bad spec file. EngineError: the scheduler does not answer.
        ReportError: ``out`` exists (without resume), or holds another spec's sweep.
        Nothing is written before the spec is read and the scheduler answers.
    """
    from bgcrane.offshore.operability import SweepSpec, check_cases, load_spec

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


def view_case(spec, value) -> int:
    """``--view CASE``'s case index, checked against the study (before anything runs).

    Raises:
        InputError: not an integer index of one of the study's cases.
    """

    try:
        index = int(str(value), 10)
    except ValueError:
        index = -1
    if not 0 <= index < spec.size:
        raise InputError(
            "--view", f"a case index of this study, 0 to {spec.size - 1}", repr(str(value))
        )
    return index


def case_view(spec, index: int, out: Path):
    """The 3-D replay of one case of the study, as a report section: the case run again in
    this process with its kept states (every ``stride``-th), native only (a sweep runs no
    MuJoCo), on the moving deck (:func:`validate.stages.vessel.vessel_scene_view`).

    Returns:
        the section and the view's numbers (frames, display error, bytes; None when the
        viewer library is not built: the section says so).
    """

    case = spec.case(index)
    c, roll, _ = _rollout_for(spec, case)
    run = roll.run(c.q0, c.v0, dt_s=spec.dt_s, duration_s=spec.duration_s, stride=spec.stride)
    where = ", ".join(f"{k} {v}" for k, v in case.items())
    blocks, info = vessel_scene_view(
        "crane",
        c.system.vessel,
        np.asarray(run["t"]),
        {"native": np.asarray(run["q"])},
        f"case-{index}-view",
        what=f"case {index} ({where})",
    )
    if info is not None:
        (out / LICENSE_FILE).write_text(license_text(), encoding="utf-8")
        info = {k: v for k, v in info.items() if k != "id"}
    return Section(f"case-{index}-3d", f"Case {index} in 3-D (interactive)", blocks), info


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
