"""Operability sweeps (validate sweep): the spec and its errors, one case's reduction against
the reference path, and the Dask runs: a real scheduler and two workers on loopback with one
killed mid-sweep, an interrupted run resumed, each ending in the bytes of a one-process run."""

from __future__ import annotations

import contextlib
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bgcrane.errors import ModelFileError
from bgcrane.offshore.operability import (
    AXES,
    Criterion,
    case_seed,
    check_cases,
    evaluate,
    load_spec,
    run_case,
)

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "operability.toml"

#: A small study: 8 cases of 120 s (about 0.2-0.4 s each here), one case per task so that a
#: worker is busy when it is killed.
SMALL = """
[sweep]
name = "small"
duration_s = {duration}
dt_s = 0.001
settle_s = {settle}
stride = 10
seed = 3
batch_cases = 1

[axes]
hs_m = [1.5, 3.0]
tp_s = [7.0, 10.0]
heading_deg = [180.0, 150.0]

[criteria]
sway_max_deg = {{ max = 5.0 }}
slack_intervals = {{ max = 0 }}
daf = {{ max = 1.3 }}
residual_heave_max_m = {{ max = 0.2 }}
cylinder_force_ratio = {{ max = 0.9 }}
"""


def _spec(
    tmp_path: Path, duration: float = 120.0, name: str = "small.toml", settle: float = 20.0
) -> Path:
    path = tmp_path / name
    path.write_text(SMALL.format(duration=duration, settle=settle), encoding="utf-8")
    return path


#: The longest a ``validate`` child may take here (each run is 1-30 s when well): past it the
#: child's threads are dumped (``-X faulthandler``, SIGABRT) into the failure, so a hang in CI
#: says where it waits instead of stopping the suite.
CHILD_TIMEOUT_S = 600.0


def _command(*args: str) -> list[str]:
    return [sys.executable, "-X", "faulthandler", "-m", "validate.cli", *args]


def _communicate(proc: subprocess.Popen, timeout_s: float = CHILD_TIMEOUT_S) -> tuple[str, str]:
    """``proc.communicate`` bounded: on a hang, the child's stacks in the test's failure."""
    try:
        return proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)  # faulthandler prints every thread, then it dies
        try:
            _, stderr = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            stderr = "(no stacks: the child did not die on SIGABRT)"
        pytest.fail(f"{proc.args[5:]} still running after {timeout_s:.0f} s:\n{stderr[-6000:]}")


def _validate(*args: str, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(
        _command(*args),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        **kw,
    )
    stdout, stderr = _communicate(proc)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _tree_bytes(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _done(out: Path) -> int:
    """Finished cases in a sweep's store, as a resume reads them (read when no run is writing
    it; a batch whose done flags were cut off counts as not done)."""
    from validate.sweep_store import open_results

    if not (out / "cases.zarr").exists():
        return 0
    return int(open_results(out)["done"].sum())


def _chunks_written(out: Path) -> int:
    """Batches whose ``done`` chunk file exists (a running sweep's progress, read without
    opening the store it is writing: zarr writes no chunk of the fill value 0)."""
    folder = out / "cases.zarr" / "done" / "c"
    return len(list(folder.iterdir())) if folder.is_dir() else 0


def _start_sweep(spec: Path, out: Path, *args: str) -> subprocess.Popen:
    """``validate sweep SPEC --out OUT ARGS`` in the background."""
    return subprocess.Popen(
        _command("sweep", str(spec), "--out", str(out), *args),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_done(out: Path, cases: int, proc: subprocess.Popen, timeout_s: float = 300.0) -> None:
    """Until the store at ``out`` holds ``cases`` finished cases (or the run ends)."""
    deadline = time.monotonic() + timeout_s
    while _chunks_written(out) < cases and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small study run in this one process, no Dask: what every other run must equal."""
    from validate.sweep import run_sweep

    tmp = tmp_path_factory.mktemp("sweep_ref")
    res = run_sweep(_spec(tmp), out=tmp / "ref", scheduler="inline", progress=False)
    return res


# ---------------------------------------------------------------------------- the spec
def test_example_spec_and_the_full_study_it_describes(tmp_path):
    spec = load_spec(EXAMPLE)
    assert spec.size == 24 and spec.shape == (3, 2, 2, 1, 1, 1, 2)
    assert [c.quantity for c in spec.criteria] == [
        "sway_max_deg",
        "slack_intervals",
        "daf",
        "residual_heave_max_m",
        "cylinder_force_ratio",
    ]
    # The file's comment says how to scale it to the 10 800 cases: do that.
    text = EXAMPLE.read_text(encoding="utf-8")
    full = dict(
        line[1:].strip().split(" = ", 1)
        for line in text.splitlines()
        if line.startswith("#     ") and " = " in line
    )
    lines = []
    for line in text.splitlines():
        key = line.split(" = ", 1)[0].strip()
        lines.append(f"{key} = {full[key]}" if key in full and not line.startswith("#") else line)
    body = "\n".join(lines) + "\n"
    path = tmp_path / "full.toml"
    path.write_text(body, encoding="utf-8")
    big = load_spec(path)
    assert big.duration_s == 1800.0
    assert (
        len(big.axes["hs_m"]),
        len(big.axes["tp_s"]),
        len(big.axes["heading_deg"]),
        len(big.axes["payload_kg"]),
    ) == (20, 15, 12, 3)
    assert big.size == 10_800
    assert big.axes["heading_deg"][-1] == 330.0
    check_cases(big)  # every Tp of it within the RAO table, the wire on the drum


def test_cases_are_the_c_order_product_and_seeds_come_from_the_sea(tmp_path):
    spec = load_spec(_spec(tmp_path))
    assert spec.size == 8 and tuple(AXES) == tuple(spec.axes)
    assert spec.case(1)["heading_deg"] == 150.0 and spec.case(2)["tp_s"] == 10.0
    assert spec.case(4)["hs_m"] == 3.0
    # the same sea state in another grid (another base grid, AHC off) gets the same seed
    s1 = case_seed(3, 1.5, 7.0, 180.0)
    assert s1 == case_seed(3, 1.5, 7.0, 180.0) and 0 <= s1 < 2**53
    others = {
        case_seed(3, 1.5, 7.0, 150.0),
        case_seed(3, 3.0, 7.0, 180.0),
        case_seed(3, 1.5, 10.0, 180.0),
        case_seed(4, 1.5, 7.0, 180.0),
    }
    assert s1 not in others and len(others) == 4


def test_margins_verdict_and_governing_criterion(tmp_path):
    spec = load_spec(_spec(tmp_path))
    values = {
        "sway_max_deg": 4.0,
        "slack_intervals": 0.0,
        "daf": 1.43,
        "residual_heave_max_m": 0.05,
        "cylinder_force_ratio": 0.45,
    }
    out = evaluate(spec, values)
    assert out["margin_sway_max_deg"] == pytest.approx(1.0)
    assert out["margin_daf"] == pytest.approx(-0.13)
    assert out["margin_slack_intervals"] == 0.0
    assert out["workable"] == 0.0 and out["governing"] == 2.0  # the DAF fails
    values["daf"] = 1.2  # workable: the nearest to its limit governs (sway 0.2, DAF 0.077)
    out = evaluate(spec, values)
    assert out["workable"] == 1.0 and out["governing"] == 2.0
    values["slack_intervals"] = 2.0  # a count over a limit of 0: -2, below everything
    out = evaluate(spec, values)
    assert out["workable"] == 0.0 and out["governing"] == 1.0
    c = Criterion("tension_min_n", 1e4, "min", "tension above 10 kN")
    assert c.margin(1.5e4) == 5e3 and c.normalised(5e3) == -0.5


BAD = [
    (
        "unknown axis",
        "[axes]\nhs_m = [1.0]\ntp_s = [8.0]\nheading_deg = [180.0]\nswell_m = [1.0]",
        "axes.swell_m",
    ),
    ("empty list", "[axes]\nhs_m = []\ntp_s = [8.0]\nheading_deg = [180.0]", "axes.hs_m"),
    (
        "empty range",
        "[axes]\nhs_m = { start = 1.0, stop = 3.0, num = 0 }\ntp_s = [8.0]\nheading_deg = [180.0]",
        "axes.hs_m.num",
    ),
    (
        "range backwards",
        "[axes]\nhs_m = { start = 3.0, stop = 1.0, step = 0.5 }\ntp_s = [8.0]\n"
        "heading_deg = [180.0]",
        "axes.hs_m",
    ),
    ("unknown quantity", None, "criteria.sway_deg"),
    (
        "a Tp beyond the RAO table",
        "[axes]\nhs_m = [1.0]\ntp_s = [8.0, 4.0]\nheading_deg = [180.0]",
        "axes.tp_s[1]",
    ),
    (
        "wire off the drum",
        "[axes]\nhs_m = [1.0]\ntp_s = [8.0]\nheading_deg = [180.0]\nwire_m = [250.0]",
        "axes.wire_m[0]",
    ),
]


@pytest.mark.parametrize(("what", "axes", "element"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_spec_is_one_line_exit_2_and_nothing_written(tmp_path, what, axes, element):
    from validate.cli import main

    text = SMALL.format(duration=60.0, settle=20.0)
    if axes is not None:
        text = text.split("[axes]")[0] + axes + "\n[criteria]" + text.split("[criteria]")[1]
    else:
        text = text.replace("sway_max_deg =", "sway_deg =")
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    proc = _validate("sweep", str(path), "--out", str(out), "--scheduler", "inline")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert str(path) in lines[0] and element in lines[0]
    assert not out.exists()
    with pytest.raises(ModelFileError):  # by the spec's reader, or the check of its values
        check_cases(load_spec(path))
    assert main  # the in-process entry point exists too (tests/test_cli.py covers it)


@pytest.mark.parametrize("how", ["--scheduler", "DASK_SCHEDULER_ADDRESS"])
def test_a_scheduler_that_does_not_answer_is_exit_2_and_nothing_written(tmp_path, how):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    t0 = time.perf_counter()
    args = ["sweep", str(_spec(tmp_path)), "--out", str(out)]
    env = dict(os.environ)
    if how == "--scheduler":
        args += ["--scheduler", f"tcp://127.0.0.1:{port}"]
    else:
        env[how] = f"tcp://127.0.0.1:{port}"
    proc = _validate(*args, env=env)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"tcp://127.0.0.1:{port}" in lines[0] and "answer" in lines[0]
    assert not out.exists() and time.perf_counter() - t0 < 60.0


# ---------------------------------------------------------------------------- one case
def test_a_case_reduces_to_what_the_reference_path_gives(tmp_path):
    """run_case's in-kernel statistics (every step from settle_s on) and kept-state figures
    against numpy reductions of a stride-1 record, the Python controller and the vessel's own
    motion."""
    from bgcrane.offshore.heave import ahc_case
    from bgcrane.offshore.vessel_rollout import VesselRollout

    spec = load_spec(_spec(tmp_path, duration=20.0, settle=5.0))
    spec = type(spec)(**{**spec.__dict__, "stride": 1})
    case = {**spec.case(5), "payload_kg": 30000.0, "pose": (0.4, 0.7, -0.9), "wire_m": 8.0}
    res = run_case(spec, case)
    seed = case_seed(spec.seed, case["hs_m"], case["tp_s"], case["heading_deg"])
    c = ahc_case(
        case["hs_m"],
        case["tp_s"],
        heading_deg=case["heading_deg"],
        duration_s=20.0,
        payout_m=8.0,
        seed=seed,
        payload_kg=30000.0,
        pose_rad=(0.4, 0.7, -0.9),
    )
    ctrl = c.controller(True)
    out = VesselRollout(c.system, controller=ctrl).run(c.q0, c.v0, dt_s=1e-3, duration_s=20.0)
    after = slice(5000, None)  # row k is step k (stride 1): the steps from settle_s = 5 s on
    ten = out["tension_n"][after]
    assert ten.size == 15001
    # the start-up is left out: σ over the whole record is another number
    assert abs(np.std(out["tension_n"]) - res["tension_std_n"]) > 1e-3 * res["tension_std_n"]
    # σ and mean of every counted step's tension: the kernel's shifted sums against numpy
    assert abs(res["tension_std_n"] - np.std(ten)) < 1e-9 * np.std(ten)
    assert abs(res["tension_mean_n"] - np.mean(ten)) < 1e-12 * np.mean(ten)
    assert res["tension_max_n"] == np.max(ten) and res["static_tension_n"] == 30000.0 * 9.81
    # the efforts' maxima: the Python controller on every 10th state bounds them from below
    u = np.array(
        [
            ctrl(float(t), q, v)
            for t, q, v in zip(
                out["t"][5000:-1:10], out["q"][5000:-1:10], out["v"][5000:-1:10], strict=True
            )
        ]
    )
    for j, key in enumerate(
        ("slew_torque_max_n_m", "boom_cylinder_force_max_n", "jib_cylinder_force_max_n")
    ):
        assert np.max(np.abs(u[:, j])) <= res[key] * (1 + 1e-12)
        assert np.max(np.abs(u[:, j])) >= res[key] * (1 - 1e-3)
    rating = [cy.max_force_n for cy in c.system.equipment.cylinders.values()]
    assert res["cylinder_force_ratio"] == max(
        res["boom_cylinder_force_max_n"] / rating[0], res["jib_cylinder_force_max_n"] / rating[1]
    )
    # the residual heave and the sheave's excursion after settle_s, by the reference path
    keep = out["t"] >= 5.0
    dz = out["q"][keep, 5] - c.z_ref_m
    assert res["residual_heave_max_m"] == pytest.approx(np.max(np.abs(dz)), rel=1e-12)
    tips = np.array(
        [
            c.system.vessel.at(float(t)).position
            + c.system.vessel.at(float(t)).rotation @ c.system.tip(q[:3])[0]
            for t, q in zip(out["t"][keep], out["q"][keep], strict=True)
        ]
    )
    exc = np.max(np.linalg.norm(tips - tips.mean(axis=0), axis=1))
    assert abs(res["tip_excursion_m"] - exc) < 1e-9
    assert res["seed"] == float(seed) and not math.isnan(res["daf"])


# ---------------------------------------------------------------------------- Dask
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _cluster(n_workers: int):
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (no nanny: a killed
    worker stays dead), stopped at the end."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = [sys.executable, "-m", "dask"]
    procs = [
        subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        workers = [
            subprocess.Popen(
                [
                    *dask,
                    "worker",
                    addr,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                env=env,
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for _ in range(n_workers)
        ]
        procs += workers
        from distributed import Client

        with Client(addr, timeout="60s") as client:
            client.wait_for_workers(n_workers, timeout=120)
        yield addr, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_a_real_cluster_survives_a_killed_worker_with_identical_results(tmp_path, reference):
    spec = _spec(tmp_path)
    out = tmp_path / "dist"
    with _cluster(2) as (addr, workers):
        proc = _start_sweep(spec, out, "--scheduler", addr)
        _wait_done(out, 1, proc)
        at_kill = _chunks_written(out)
        workers[0].kill()  # SIGKILL: its running case is lost with it
        workers[0].wait(timeout=30)
        stdout, stderr = _communicate(proc)
    assert proc.returncode == 0, stderr
    assert 1 <= at_kill < 8, "the worker was killed mid-sweep"
    assert _tree_bytes(out / "results.zarr") == _tree_bytes(reference.out / "results.zarr")
    ds = reference.dataset
    assert ds["done"].all() and ds["failed"].sum() == 0
    assert "8 cases" in stdout or "of 8 cases" in stdout


def test_an_interrupted_sweep_resumes_to_the_same_results(tmp_path, reference):
    spec = _spec(tmp_path)
    out = tmp_path / "resumed"
    proc = _start_sweep(spec, out, "--scheduler", "inline")
    _wait_done(out, 2, proc)
    proc.send_signal(signal.SIGINT)
    _, stderr = _communicate(proc, 120.0)
    assert proc.returncode == 130, stderr
    kept = _done(out)
    assert 2 <= kept < 8 and not (out / "results.zarr").exists()
    assert "--resume" in stderr
    # a fresh run into the same folder is refused (nothing of the first run is lost)
    again = _validate("sweep", str(spec), "--out", str(out), "--scheduler", "inline")
    assert again.returncode == 2 and "--resume" in again.stderr and _done(out) == kept
    # resume on a LocalCluster of one worker: only the rest runs
    res = _validate("sweep", str(spec), "--out", str(out), "--resume", "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert f"{kept} of 8 cases done, {8 - kept} to run" in res.stderr
    import json

    manifest = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert manifest["ran"] == 8 - kept and manifest["resumed"] == kept
    assert _tree_bytes(out / "results.zarr") == _tree_bytes(reference.out / "results.zarr")
    # another spec cannot resume this store
    other = _spec(tmp_path, duration=60.0, name="other.toml")
    bad = _validate("sweep", str(other), "--out", str(out), "--resume", "--scheduler", "inline")
    assert bad.returncode == 2 and "another spec" in bad.stderr


def test_the_hold_compensates_the_cases_payload_at_the_cases_pose():
    """A 30 t payload held at another pose in a near-calm sea (Hs 5 cm): the joints stay
    within 1e-3 rad (measured 0.1-0.8e-3); the shipped 20 t hold would let the jib sag by
    0.08 rad (measured), so a hold that ignored the case's payload fails this."""
    from bgcrane.offshore.heave import ahc_case
    from bgcrane.offshore.vessel_rollout import VesselRollout

    pose = (0.4, 0.7, -0.9)
    c = ahc_case(0.05, 8.0, duration_s=10.0, payout_m=8.0, payload_kg=30000.0, pose_rad=pose)
    assert c.system.mass_kg == 30000.0 and c.hold.pose_rad == pose
    out = VesselRollout(c.system, controller=c.controller(True)).run(
        c.q0, c.v0, dt_s=1e-3, duration_s=10.0, stride=10
    )
    assert np.max(np.abs(out["q"][:, :3] - np.array(pose))) < 1e-3


def test_a_seas_motion_does_not_depend_on_blas_threads():
    """The motion table of a case in a process with OpenBLAS on one thread (as in a Dask
    worker, which sets OPENBLAS_NUM_THREADS=1) and on all: the same bits (they differed when
    the sum over components was a BLAS product)."""
    code = (
        "import hashlib; from bgcrane.offshore.heave import ahc_case; "
        "c = ahc_case(3.0, 10.0, duration_s=120.0, seed=12345); "
        "print(hashlib.sha256(c.system.vessel.coefficients.tobytes()).hexdigest())"
    )
    digests = set()
    for threads in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}
        proc = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=env,
            cwd=ROOT,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        digests.add(proc.stdout.strip())
    assert len(digests) == 1


def test_a_diverging_case_is_recorded_and_the_sweep_exits_1(tmp_path):
    """RK4 at 0.25 s on the stiff wire diverges within a second: each case is stored as
    failed with its seed and a one-line message, the report says so, the exit status is 1."""
    text = SMALL.format(duration=10.0, settle=1.0).replace("dt_s = 0.001", "dt_s = 0.25")
    path = tmp_path / "diverging.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    proc = _validate("sweep", str(path), "--out", str(out), "--scheduler", "inline", "--quiet")
    assert proc.returncode == 1, proc.stderr
    failed = [line for line in proc.stderr.splitlines() if "failed:" in line]
    assert len(failed) == 8 and all("NumericalError: the rollout diverges" in x for x in failed)
    assert "Traceback" not in proc.stderr and "state =" not in proc.stderr
    from validate.sweep_store import open_results

    ds = open_results(out)
    assert bool(ds["failed"].all()) and not bool(ds["workable"].any())
    assert bool((ds["governing"] == -1).all()) and bool(np.isnan(ds["daf"]).all())
    spec = load_spec(path)
    c = spec.case(3)
    seeds = ds["seed"].values.ravel()
    assert seeds[3] == case_seed(spec.seed, c["hs_m"], c["tp_s"], c["heading_deg"])
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "8 case(s) failed" in html and "SOME CASES FAILED" in html
