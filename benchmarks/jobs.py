"""Section 3 of the benchmark: the whole ``validate`` job by subprocess (``--model all``, its
peak memory, ``--help``; the main job cold and warm) and the hydraulic lift's real-time
factor."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from validate.stages.performance import median_time

from . import REPO


def validate_command() -> list[str]:
    """The ``validate`` script beside this interpreter, or ``python -m validate.cli``."""
    script = Path(sys.executable).with_name("validate")
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, "-m", "validate.cli"]


def _descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (Linux ``/proc``; just ``pid`` elsewhere)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children", encoding="ascii") as fh:
                    todo.extend(int(c) for c in fh.read().split())
        except OSError:
            continue
    return out


def _tree_memory_mib(pid: int) -> float:
    """Memory of a process tree now [MiB]: the sum of each process's proportional set size
    (PSS: shared pages split among their users, so forked workers are not counted twice), or of
    its resident set size where PSS cannot be read."""
    total_kib = 0
    for p in _descendants(pid):
        for path, key in ((f"/proc/{p}/smaps_rollup", "Pss:"), (f"/proc/{p}/status", "VmRSS:")):
            try:
                with open(path, encoding="ascii") as fh:
                    line = next((ln for ln in fh if ln.startswith(key)), None)
            except OSError:
                continue
            if line is not None:
                total_kib += int(line.split()[1])
                break
    return total_kib / 1024.0


def _timed_child(
    args: list[str], cwd: Path, *, sample_s: float | None = 0.05, env: dict | None = None
) -> dict[str, object]:
    """Run a command; its wall time [s], exit status and peak memory [MiB].

    Two memory figures: ``maxrss_mib``, the child's ``ru_maxrss`` (``os.wait4`` gives that one
    child's resource usage, the figure ``getrusage(RUSAGE_CHILDREN)`` reports when it is the
    only child; with worker processes it is the largest single process), and ``tree_mib``, the
    largest total PSS of the child and its workers, sampled every ``sample_s`` (None: not
    sampled, 0.0; reading a large process's PSS takes milliseconds of a core, which a timed
    run should not pay).
    """
    import threading

    with tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=err, env=env)
        peak = [0.0]
        done = threading.Event()

        def sample():
            while not done.wait(sample_s):
                peak[0] = max(peak[0], _tree_memory_mib(proc.pid))

        sampler = threading.Thread(target=sample, daemon=True)
        if sample_s is not None:
            sampler.start()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        done.set()
        if sample_s is not None:
            sampler.join()
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        tail = err.read()[-2000:].decode("utf-8", "replace")
    return {
        "seconds": wall,
        "status": proc.returncode,
        "maxrss_mib": usage.ru_maxrss / 1024.0,
        "tree_mib": peak[0],
        "stderr_tail": tail if proc.returncode else "",
    }


def bench_validate(*, repeats: int = 1, help_repeats: int = 5) -> dict[str, object]:
    """``validate --model all`` (into a temporary report folder) and ``validate --help``.

    The ``repeats`` timed runs are not watched (the PSS sampler would take CPU from the job);
    one more run, after them, samples the process tree's memory. The peak memory reported is
    the larger of the two figures of :func:`_timed_child` over all runs.
    """
    cmd = validate_command()
    helps = [_timed_child([*cmd, "--help"], REPO, sample_s=None) for _ in range(help_repeats)]
    runs = []
    with tempfile.TemporaryDirectory(prefix="bgcrane-bench-") as tmp:
        for i in range(repeats + 1):
            out = Path(tmp) / f"report-{i}"
            args = [*cmd, "--model", "all", "--out", str(out), "--quiet"]
            runs.append(_timed_child(args, REPO, sample_s=None if i < repeats else 0.05))
    memory_run = runs.pop()
    return {
        "command": " ".join(["validate", *cmd[1:]] if len(cmd) == 1 else ["python", *cmd[1:]]),
        "help_seconds": statistics.median(h["seconds"] for h in helps),
        "help_status": max(h["status"] for h in helps),
        "validate_all_seconds": statistics.median(r["seconds"] for r in runs),
        "validate_all_status": max(r["status"] for r in (*runs, memory_run)),
        "validate_all_stderr_tail": next(
            (r["stderr_tail"] for r in (*runs, memory_run) if r["status"]), ""
        ),
        "validate_all_runs_seconds": [r["seconds"] for r in runs],
        "memory_run_seconds": memory_run["seconds"],
        "maxrss_mib": max(r["maxrss_mib"] for r in (*runs, memory_run)),
        "tree_peak_mib": memory_run["tree_mib"],
        "peak_memory_mib": max(max(r["maxrss_mib"], r["tree_mib"]) for r in (*runs, memory_run)),
    }


#: The caches a first run on a new machine does not have (bgcrane.paths.CACHE_ENV,
#: bgcrane.paths.RUN_CACHE_ENV): unset, so that they fall under XDG_CACHE_HOME.
_CACHE_VARIABLES = ("BGCRANE_KERNEL_CACHE", "BGCRANE_RUN_CACHE")


def bench_main_job(*, repeats: int = 1) -> dict[str, object]:
    """``validate --model crane`` with every cache empty (a fresh ``XDG_CACHE_HOME``, under
    which the kernel cache and the run cache then live: what a first run on a new machine
    does, compiles included), then warm (``repeats`` runs, the median), then ``--model all``
    warm (the median of ``repeats``), each by subprocess with 2 jobs (the default)."""
    cmd = validate_command()
    out: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="bgcrane-main-") as tmp:
        env = {k: v for k, v in os.environ.items() if k not in _CACHE_VARIABLES}
        env["XDG_CACHE_HOME"] = str(Path(tmp) / "cache")

        def job(model: str, name: str) -> dict[str, object]:
            args = [*cmd, "--model", model, "--out", str(Path(tmp) / name), "--quiet"]
            return _timed_child(args, REPO, sample_s=None, env=env)

        cold = job("crane", "cold")
        warm = [job("crane", f"warm-{i}") for i in range(repeats)]
        every = [job("all", f"all-{i}") for i in range(repeats)]
    runs = [cold, *warm, *every]
    out.update(
        crane_cold_seconds=cold["seconds"],
        crane_warm_seconds=statistics.median(r["seconds"] for r in warm),
        all_warm_seconds=statistics.median(r["seconds"] for r in every),
        status=max(r["status"] for r in runs),
        stderr_tail=next((r["stderr_tail"] for r in runs if r["status"]), ""),
        runs_seconds={"crane_warm": [r["seconds"] for r in warm],
                      "all_warm": [r["seconds"] for r in every]},
    )  # fmt: skip
    return out


def bench_hydraulic_lift(*, repeats: int = 5) -> dict[str, object]:
    """The 12 s hydraulic lift (``crane_hydraulic_lift``, rtol 1e-7, 12 001 samples) on the
    compiled path, warm (kernel traced and compiled before the timing), on one core (the
    integrator is one thread): simulated seconds per wall second, the median of ``repeats``;
    and the reference's agreement is the tests' (tests/test_hydraulic_kernel.py)."""
    from bgcrane.control.lift import (
        HYDRAULIC_DT_S,
        HYDRAULIC_DURATION_S,
        HYDRAULIC_START,
        hydraulic_lift_commands,
    )
    from bgcrane.hydraulics.kernel import simulate
    from bgcrane.scenarios import hydraulic_plant

    plant = hydraulic_plant()
    x0 = plant.holding_state(
        HYDRAULIC_START, supply_pa=plant.hydraulics.pump.compensator_pressure_pa
    )
    samples = round(HYDRAULIC_DURATION_S / HYDRAULIC_DT_S) + 1

    def once():
        return simulate(
            plant, x0, hydraulic_lift_commands, HYDRAULIC_DURATION_S, samples=samples,
            rtol=1e-7, backend="compiled",
        )  # fmt: skip

    run = once()  # warm-up: trace, compile (or load), first call
    seconds = median_time(once, repeats)
    return {
        "seconds": seconds,
        "realtime_factor": HYDRAULIC_DURATION_S / seconds,
        "integrator": str(run["integrator"]),
        "steps": int(run["steps"]),
        "rejected": int(run["rejected"]),
        "nfev": int(run["nfev"]),
        "njev": int(run["njev"]),
    }
