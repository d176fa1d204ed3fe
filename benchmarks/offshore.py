"""Sections 4-6 of the benchmark: the crane on its vessel for 3 hours on one core
(:func:`bench_vessel`), the exported FMU against the native kernel (:func:`bench_fmu`) and an
operability sweep on a LocalCluster (:func:`bench_sweep`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import REPO

#: Largest difference [rad, m, rad/s, m/s] allowed between the compiled vessel rollout and
#: the reference path over 1 s (measured 2.4e-15 in q and 8.9e-15 in v; tests/test_fast_vessel.py
#: holds the same bound).
VESSEL_REFERENCE_BOUND = 1e-12
#: The vessel benchmark's sea: the report's ``vessel_irregular`` (Hs 2.5 m, Tp 8 s, beam).
VESSEL_SEA = {"hs_m": 2.5, "tp_s": 8.0, "heading_deg": 90.0}


def _vessel_child(duration_s: float, seed: int) -> dict[str, object]:
    """The vessel run, measured in this process (the child :func:`bench_vessel` starts)."""
    from bgcrane.control.lift import HoldController
    from bgcrane.numerics.integrators import integrate
    from bgcrane.offshore.vessel_rollout import VesselRollout
    from bgcrane.scenarios import vessel_irregular
    from bgcrane.sea.vessel import MotionTable

    s = vessel_irregular(
        VESSEL_SEA["hs_m"],
        VESSEL_SEA["tp_s"],
        heading_deg=VESSEL_SEA["heading_deg"],
        duration_s=duration_s,
        seed=seed,
    )
    system = s.native_system(wire_semantics="smooth_cable")
    q0, v0 = np.array(s.q0, float), np.array(s.v0, float)
    roll = VesselRollout(system, controller=HoldController())
    compile_s = roll.compile_seconds
    roll.run(q0, v0, dt_s=1e-3, duration_s=0.01)  # compile (or load from the kernel cache)
    compile_s = roll.compile_seconds - compile_s
    start = time.perf_counter()
    out = roll.run(q0, v0, dt_s=1e-3, duration_s=duration_s, stride=1000)
    total = time.perf_counter() - start
    # The compiled path against the reference path on the same tabulated motion, 1 s.
    table = MotionTable(s.vessel, 2.0)
    system.vessel = table
    ref = integrate(system, q0, v0, dt_s=1e-3, duration_s=1.0, controller=s.controller)
    check = VesselRollout(system, controller=HoldController()).run(
        q0, v0, dt_s=1e-3, duration_s=1.0
    )
    return {
        "duration_s": duration_s,
        "steps": out["steps"],
        "seconds": total,
        "stepping_seconds": out["wall_s"],
        "table_seconds": out["table_s"],
        "compile_seconds": compile_s,
        "ns_per_step": out["wall_s"] / out["steps"] * 1e9,
        "statistics": out["statistics"],
        "reference_max_difference": float(
            max(np.max(np.abs(check["q"] - ref.q)), np.max(np.abs(check["v"] - ref.v)))
        ),
        "backend": roll.backend,
    }


def bench_vessel(*, hours: float = 3.0, seed: int = 0) -> dict[str, object]:
    """A long irregular-sea run of the crane on the vessel, compiled, on one core.

    A child process pinned to one core (``sched_setaffinity``, one BLAS thread) tabulates the
    sea's motion, runs RK4 at dt = 1 ms for ``hours`` keeping every 1000th state and the
    wire's statistics over every step, and checks the compiled path against
    ``integrate(CraneSystem)`` on the same motion over 1 s.

    Returns:
        dict: ``seconds`` (table and stepping; the kernel's compile apart,
        ``compile_seconds``), ``steps``, ``ns_per_step``, ``statistics``,
        ``reference_max_difference`` [rad, m, rad/s, m/s], ``one_core``.
    """
    code = (
        "import json, os, sys\n"
        "one = hasattr(os, 'sched_setaffinity')\n"
        "if one:\n"
        "    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})\n"
        "from benchmarks.offshore import _vessel_child\n"
        f"r = _vessel_child({float(hours) * 3600.0!r}, {int(seed)})\n"
        "r['one_core'] = one\n"
        "print(json.dumps(r))\n"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=REPO
    )
    if proc.returncode != 0:
        from bgcrane.errors import ReportError

        raise ReportError(f"the vessel benchmark failed: {proc.stderr.strip()[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


#: The operability study the sweep benchmark projects to (issue: 20 Hs × 15 Tp × 12 headings ×
#: 3 payloads), and the worker counts it projects for.
SWEEP_STUDY_CASES = 10_800
SWEEP_PROJECTED_WORKERS = (1, 16, 256)


def bench_sweep(*, duration_s: float = 1800.0, cases: int = 8, workers: int = 2) -> dict:
    """``validate sweep`` at a case's real size: ``cases`` sea states of ``duration_s`` each
    (the crane with winch and AHC, RK4 at 1 ms) on a LocalCluster of ``workers``.

    Measured: one case's cost in this process (after a first case has compiled the kernel),
    the sweep's wall time from the first task to the last result stored, and the cluster's
    start; from them the cases per second per worker, the scheduling overhead (workers ×
    wall / the cases' own summed time − 1: Dask's share, the store's writes and any idle
    worker at the end) and the projected wall time of :data:`SWEEP_STUDY_CASES` cases.
    """
    from bgcrane.offshore.operability import load_spec, run_case
    from validate.sweep import run_sweep
    from validate.sweep_spec import batch_size

    hs = [1.5, 2.5, 3.5, 4.5]
    tp = [7.0, 9.0, 11.0, 13.0][: max(1, cases // len(hs))]
    text = (
        f'[sweep]\nname = "bench"\nduration_s = {duration_s!r}\ndt_s = 0.001\n'
        f"[axes]\nhs_m = {hs!r}\ntp_s = {tp!r}\nheading_deg = [180.0]\n"
        "[criteria]\nsway_max_deg = { max = 5.0 }\nresidual_heave_max_m = { max = 0.2 }\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(text, encoding="utf-8")
        spec = load_spec(path)
        first = run_case(spec, spec.case(0))  # compiles (or loads) the kernel
        one = run_case(spec, spec.case(spec.size - 1))
        case_s = one["wall_s"]
        start = time.perf_counter()
        res = run_sweep(spec, out=Path(tmp) / "out", workers=workers, progress=False,
                        report=False)  # fmt: skip
        total = time.perf_counter() - start
    n = spec.size
    overhead = workers * res.wall_s / res.compute_s - 1.0
    per_worker = n / (res.wall_s * workers)
    startup = total - res.wall_s
    projected = {
        str(w): startup + SWEEP_STUDY_CASES * case_s * (1.0 + max(overhead, 0.0)) / w
        for w in SWEEP_PROJECTED_WORKERS
    }
    return {
        "cases": n,
        "duration_s": duration_s,
        "workers": workers,
        "batch_cases": batch_size(spec),
        "case_seconds": case_s,
        "first_case_seconds": first["wall_s"],
        "compile_seconds": first["compile_s"],
        "sweep_wall_seconds": res.wall_s,
        "sweep_compute_seconds": res.compute_s,
        "cluster_start_seconds": startup,
        "overhead": overhead,
        "cases_per_second_per_worker": per_worker,
        "projected_study_seconds": projected,
    }


def bench_fmu(*, seconds: float = 20.0) -> dict[str, object]:
    """The exported crane FMU's cost per RK4 step against the compiled native kernel.

    The FMU (``validate export-fmu``, built into a temporary folder) is loaded by fmpy and
    stepped in communication intervals of 1 s, each 1000 internal RK4 steps of 1 ms, so that
    fmpy's per-call cost is spread thin; the native kernel
    (:class:`bgcrane.crane.rollout.CraneRollout`, numba) runs the same single trajectory (the ball
    hanging, the hold controller's efforts held) on one thread. Both states are compared at the end.

    The FMU's right-hand side is the vessel rollout's (the crane on a moving deck, here at
    rest), so its cost is also set against that kernel's (:class:`VesselRollout`, numba).

    Returns:
        dict: ``fmu_ns_per_step``, ``native_ns_per_step`` (the fixed crane's kernel),
        ``vessel_native_ns_per_step`` (the vessel kernel), ``ratio``, ``vessel_ratio`` (FMU /
        each), ``steps``, ``max_difference`` [rad, m] (FMU against the fixed crane's kernel).
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from bgcrane.control.lift import LIFT_START, HoldController
    from bgcrane.crane.rollout import CraneRollout
    from bgcrane.crane.system import CraneSystem
    from validate.engines.fmu_export import export_crane_fmu
    from validate.engines.fmu_variables import VARIABLES

    system = CraneSystem(wire_semantics="physical")
    q0, v0 = system.hanging_state(LIFT_START)
    u = HoldController()(0.0, q0, v0)
    steps = round(seconds / 1e-3)
    with tempfile.TemporaryDirectory() as tmp:
        path = export_crane_fmu(Path(tmp) / "crane.fmu")
        md = read_model_description(str(path))
        unzip = extract(str(path), unzipdir=str(Path(tmp) / "x"))
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzip,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="crane",
        )
        fmu.instantiate()
        vr = {v[0]: i for i, v in enumerate(VARIABLES)}
        fmu.setReal([vr["slew_torque"], vr["boom_cylinder_force"], vr["jib_cylinder_force"]],
                    u.tolist())  # fmt: skip
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        start = time.perf_counter()
        for k in range(round(seconds)):
            fmu.doStep(currentCommunicationPoint=float(k), communicationStepSize=1.0)
        fmu_s = time.perf_counter() - start
        names = ("slew", "luff", "knuckle", "payload_x", "payload_y", "payload_z")
        q_fmu = np.array(fmu.getReal([vr[f"q.{n}"] for n in names]))
        fmu.terminate()
        fmu.freeInstance()
    roll = CraneRollout(system)
    roll.compile(control=True)
    start = time.perf_counter()
    out = roll.rollout(q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, u=u, record=False, threads=1)
    native_s = time.perf_counter() - start
    # The kernel the FMU's C is traced from (the crane on a vessel, here at rest; no efforts:
    # the per-step cost is the same).
    from bgcrane.offshore.vessel_rollout import VesselRollout
    from validate.engines.fmu_export import fmu_system

    vessel = VesselRollout(fmu_system(), controller=None)
    vessel.run(q0, v0, dt_s=1e-3, duration_s=0.01)  # compile
    start = time.perf_counter()
    vessel.run(q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, stride=steps)
    vessel_s = time.perf_counter() - start
    return {
        "steps": steps,
        "fmu_ns_per_step": fmu_s / steps * 1e9,
        "native_ns_per_step": native_s / steps * 1e9,
        "vessel_native_ns_per_step": vessel_s / steps * 1e9,
        "ratio": fmu_s / native_s,
        "vessel_ratio": fmu_s / vessel_s,
        "max_difference": float(np.max(np.abs(q_fmu - out["q"][0]))),
        "backend": roll.backend,
    }
