"""Benchmarks of bgcrane against Pinocchio and MuJoCo: ``python -m benchmarks.run [--quick]
[--json FILE]`` from the repository root.

Each goal of the performance issue is a ratio measured side by side in one process (or, for
the ``validate`` command, by subprocess from it): the crane's static terms and rollouts
(:mod:`validate.stages.performance`, which the report also runs at small sizes), every
model's kernels (:mod:`benchmarks.generic`), the whole job (:mod:`benchmarks.jobs`), the
vessel at scale, the FMU and the sweep (:mod:`benchmarks.offshore`). :func:`run` returns the
dict that ``--json`` writes; :func:`read_results` reads such a file back and
:func:`format_table` renders it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

if not __package__:  # run as a file (python benchmarks/run.py, as the README shows): the
    # repository's root first, where the benchmarks package and the harness are
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.generic import bench_generic, bench_generic_rollout, rollout_agrees
from benchmarks.jobs import bench_hydraulic_lift, bench_main_job, bench_validate
from benchmarks.offshore import (
    SWEEP_PROJECTED_WORKERS,
    SWEEP_STUDY_CASES,
    VESSEL_REFERENCE_BOUND,
    VESSEL_SEA,
    bench_fmu,
    bench_sweep,
    bench_vessel,
)
from validate.stages.performance import agreement_bounds, bench_rollout, bench_static

__all__ = ["GOALS", "KEYS", "format_table", "machine", "main", "read_results", "run"]

#: Top-level keys of the results, each a number.
KEYS = (
    "static_speedup_vs_pinocchio",
    "generic_static_speedup_vs_pinocchio",
    "rollout_speedup_vs_mujoco",
    "generic_rollout_speedup_vs_mujoco",
    "generic_cpp_speedup_vs_pinocchio",
    "generic_first_call_7dof_seconds",
    "validate_all_seconds",
    "crane_cold_seconds",
    "crane_warm_seconds",
    "all_warm_seconds",
    "hydraulic_lift_realtime_factor",
    "help_seconds",
    "peak_memory_mib",
    "vessel_3h_seconds",
    "sweep_cases_per_second_per_worker",
)
#: The issue's goals: (key, comparison, bound).
GOALS = {
    "static_speedup_vs_pinocchio": (">=", 20.0),
    "generic_static_speedup_vs_pinocchio": (">=", 20.0),
    "rollout_speedup_vs_mujoco": (">=", 3.0),
    "generic_rollout_speedup_vs_mujoco": (">=", 3.0),
    "generic_cpp_speedup_vs_pinocchio": (">=", 1.0),
    "generic_first_call_7dof_seconds": ("<=", 2.0),
    "validate_all_seconds": ("<", 20.0),
    # The main job's (issue 35): the first run on a machine, with every cache empty, and
    # after it; --model all warm is validate_all_seconds under the name the issue gives.
    "crane_cold_seconds": ("<=", 60.0),
    "crane_warm_seconds": ("<=", 15.0),
    "all_warm_seconds": ("<=", 20.0),
    "hydraulic_lift_realtime_factor": (">=", 50.0),
    "help_seconds": ("<", 0.5),
    "peak_memory_mib": ("<", 1024.0),
    "vessel_3h_seconds": ("<=", 10.0),
}


def _numba_version() -> str | None:
    """numba's version, or None when it is not installed."""
    from importlib import metadata

    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def machine() -> dict[str, object]:
    """The machine and library versions the numbers were measured with."""
    import mujoco
    import pinocchio

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "numba": _numba_version(),
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }


def run(*, quick: bool = False, seed: int = 0) -> dict[str, object]:
    """Measure every goal; the dict that ``--json`` writes.

    Args:
        quick: smaller runs (1 s rollouts, 2 s of the bare crane, one repeat) for under a
            minute in all; the full run takes the issue's sizes (256 × 10 000 steps).
        seed: seed of the random states.

    Returns:
        dict with the :data:`KEYS` (numbers), ``goals`` (each key's bound and whether it is
        met), ``static``, ``rollout``, ``validate`` (details) and ``machine``.
    """
    started = time.perf_counter()
    static = bench_static(repeats=3 if quick else 5, seed=seed)
    generic = bench_generic(batch=20_000 if quick else 100_000, repeats=1 if quick else 3)
    generic_roll = bench_generic_rollout(
        batch=64 if quick else 256, steps=500 if quick else 2000, repeats=1 if quick else 3
    )
    roll = bench_rollout(
        steps=1000 if quick else 10_000,
        bare_steps=2000 if quick else 10_000,
        seed=seed,
    )
    val = bench_validate(repeats=1 if quick else 3, help_repeats=3 if quick else 5)
    main_job = bench_main_job(repeats=1 if quick else 3)
    hyd = bench_hydraulic_lift(repeats=3 if quick else 7)
    ves = bench_vessel(hours=(1.0 / 6.0) if quick else 3.0, seed=seed)
    fmu = bench_fmu(seconds=5.0 if quick else 20.0)
    sweep = bench_sweep(duration_s=300.0 if quick else 1800.0, cases=4 if quick else 8)
    # The quick run's 10 minutes, scaled to 3 hours, so that the key means the same thing.
    scale = 3.0 * 3600.0 / ves["duration_s"]
    results: dict[str, object] = {
        "static_speedup_vs_pinocchio": static["speedup"],
        "generic_static_speedup_vs_pinocchio": generic["speedup"],
        "generic_rollout_speedup_vs_mujoco": generic_roll["speedup"],
        "generic_cpp_speedup_vs_pinocchio": generic["cpp_speedup"],
        "generic_first_call_7dof_seconds": generic["first_call_7dof_s"],
        "rollout_speedup_vs_mujoco": roll["speedup"],
        "validate_all_seconds": val["validate_all_seconds"],
        "crane_cold_seconds": main_job["crane_cold_seconds"],
        "crane_warm_seconds": main_job["crane_warm_seconds"],
        "all_warm_seconds": main_job["all_warm_seconds"],
        "hydraulic_lift_realtime_factor": hyd["realtime_factor"],
        "help_seconds": val["help_seconds"],
        "peak_memory_mib": val["peak_memory_mib"],
        "vessel_3h_seconds": ves["seconds"] * scale,
        "sweep_cases_per_second_per_worker": sweep["cases_per_second_per_worker"],
    }
    goals = {}
    for key, (op, bound) in GOALS.items():
        value = results[key]
        met = value >= bound if op == ">=" else value <= bound if op == "<=" else value < bound
        if key == "rollout_speedup_vs_mujoco":
            met = met and roll["agreement_ok"]
        if key == "generic_rollout_speedup_vs_mujoco":
            bound_rad = agreement_bounds()["joint_rad"]
            met = met and all(
                rollout_agrees(m, bound_rad) and m["threads_bitwise_equal"]
                for m in generic_roll["models"].values()
            )
        if key == "validate_all_seconds":
            met = met and val["validate_all_status"] == 0
        if key in ("crane_cold_seconds", "crane_warm_seconds", "all_warm_seconds"):
            met = met and main_job["status"] == 0
        if key == "vessel_3h_seconds":
            met = met and ves["reference_max_difference"] < VESSEL_REFERENCE_BOUND
        goals[key] = {"bound": f"{op} {bound:g}", "met": bool(met)}
    results.update(
        goals=goals,
        quick=quick,
        static=static,
        generic=generic,
        generic_rollout=generic_roll,
        rollout=roll,
        validate=val,
        main_job=main_job,
        hydraulic_lift=hyd,
        vessel=ves,
        fmu=fmu,
        sweep=sweep,
        machine=machine(),
        benchmark_seconds=time.perf_counter() - started,
    )
    return results


def read_results(path: str | os.PathLike) -> dict[str, object]:
    """Read a ``--json`` file back, checking that it holds the :data:`KEYS`.

    Raises:
        bgcrane.errors.ReportError: the file is missing, not JSON, or lacks a key.
    """
    from bgcrane.errors import ReportError

    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        raise ReportError(f"{path}: cannot read benchmark results: {exc}") from None
    missing = [k for k in KEYS if not isinstance(data.get(k), int | float)]
    if missing:
        raise ReportError(f"{path}: benchmark results lack {missing}")
    return data


def format_generic(g: dict | None, verdict: str = "", cpp: str = "", first: str = "") -> list[str]:
    """The generic-kernel section of the table (:func:`bench_generic`), as lines."""
    if not g:
        return []
    lines = [
        f"1b. every model's dynamics, bgcrane.load(path).<method> (its generated kernels, "
        f"bgcrane.rigid.kernels), batch {g['batch']}, ns per configuration (Pinocchio's Python "
        "per-call loop; speedup):"
    ]
    for label, m in g["models"].items():
        lines.append(
            f"   {label}: "
            + (
                f"nv {m['dof']} (free flyer + {m['dof'] - 6} joints)"
                if m.get("floating")
                else f"{m['dof']} joints"
            )
            + f", {m['backend']} on {m['threads']} thread(s), first "
            f"call (trace, generate, compile) {m['first_call_s']:.2f} s"
        )
        for name, f in m["functions"].items():
            lines.append(
                f"     {name:17s} {f['ns_per_config']:8.1f}  {f['pinocchio']:26s} "
                f"{f['pinocchio_loop_ns_per_config']:8.1f}  {f['speedup']:5.1f}x  (loop less "
                f"binding: {f['pinocchio_cpp_estimate_ns']:6.1f} ns; rel. diff. "
                f"{f['agreement_rel']:.0e})"
            )
            if "numpy_ns_per_config" in f:
                lines.append(
                    f"     {'':17s} {f['numpy_ns_per_config']:8.1f}  "
                    f"{'numpy fallback (no compiler)':26s} {'':8s}  {f['numpy_speedup']:5.2f}x"
                )
            if "cpp_speedup" in f:
                lines.append(
                    f"     {'':17s} {'':8s}  {f['pinocchio_batched'] + ' (C++)':26s} "
                    f"{f['pinocchio_batched_ns_per_config']:8.1f}  {f['cpp_speedup']:5.1f}x  "
                    f"(Pinocchio's OpenMP batch on {m['threads']} thread(s); rel. diff. "
                    f"{f['batched_agreement_rel']:.0e})"
                )
    lines.append(
        f"   smallest speedup over the crane, UR5, Z1 and panda: {g['speedup']:.1f}x "
        f"(goal >= 20x: {verdict})"
    )
    if g.get("floating_speedup") is not None:
        lines.append(
            f"   free-flyer model (beside the goal's models): smallest {g['floating_speedup']:.1f}x"
            f" the per-call loop, {g['floating_cpp_speedup']:.1f}x the batched C++"
        )
    lines.append(
        f"   smallest speedup vs Pinocchio's batched C++ (the goal's models): "
        f"{g['cpp_speedup']:.1f}x "
        f"(goal >= 1x: {cpp})"
    )
    if g.get("first_call_7dof_s") is not None:
        lines.append(
            f"   first call of the 7-joint arm: {g['first_call_7dof_s']:.2f} s "
            f"(goal <= 2 s: {first})"
        )
    return lines


def format_generic_rollout(g: dict | None, verdict: str = "") -> list[str]:
    """The generic-rollout section of the table (:func:`bench_generic_rollout`), as lines."""
    if not g:
        return []
    lines = [
        f"2b. every model's RK4 rollouts (bgcrane.rigid.kernels), {g['batch']} states x "
        f"{g['steps']} steps, dt {g['dt_s'] * 1e3:g} ms, damping and held efforts, vs "
        "mujoco.rollout on MuJoCo's import of the URDF (env-steps/s):"
    ]
    for label, m in g["models"].items():
        per = "; ".join(
            f"{k} thread(s) {r['native_env_steps_per_s']:,.0f} vs "
            f"{r['mujoco_env_steps_per_s']:,.0f} ({r['speedup']:.1f}x)"
            for k, r in m["threads"].items()
        )
        lines.append(
            f"   {label} ({m['backend']}): {per}; every state vs MuJoCo "
            f"{m['mujoco_joint_max_rad']:.1e} rad (MuJoCo vs itself one ulp away: "
            f"{m.get('mujoco_one_ulp_rad', float('nan')):.1e} rad)"
        )
    lines.append(f"   smallest speedup: {g['speedup']:.1f}x (goal >= 3x: {verdict})")
    return lines


def format_table(results: dict[str, object]) -> str:
    """The results as a plain-text table (the one benchmarks/README.md shows)."""
    s, r, v, m = results["static"], results["rollout"], results["validate"], results["machine"]
    goals = results["goals"]

    def verdict(key):
        return "met" if goals[key]["met"] else "NOT MET"

    mj = r["mujoco_env_steps_per_s"]
    bounds = r["agreement_bounds"]
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, load {m['load_average_1min']:.2f}; "
        f"python {m['python']}, numpy {m['numpy']}, mujoco {m['mujoco']}, "
        f"pinocchio {m['pinocchio']}, numba {m.get('numba')}"
        f"{' (quick run)' if results['quick'] else ''}",
        "",
        f"1. static M, C q̇, g of the crane, batch {s['batch']}:",
        f"   native bgcrane.crane.rollout               {s['native_ns_per_config']:9.1f} ns/config",
        f"   closed_form.crane_dynamics (M,C,g){s['closed_form_ns_per_config']:9.1f} ns/config",
        "   pinocchio loop crba+Coriolis+grav "
        f"{s['pinocchio_coriolis_loop_ns_per_config']:9.1f} ns/config",
        "   pinocchio loop crba+nle+grav      "
        f"{s['pinocchio_nle_loop_ns_per_config']:9.1f} ns/config",
        f"   speedup vs the faster Pinocchio loop: {s['speedup']:.1f}x (goal >= 20x: "
        f"{verdict('static_speedup_vs_pinocchio')}); max rel. difference "
        f"{s['agreement_rel']:.1e}",
        "",
        *format_generic(
            results.get("generic"),
            verdict("generic_static_speedup_vs_pinocchio"),
            verdict("generic_cpp_speedup_vs_pinocchio"),
            verdict("generic_first_call_7dof_seconds"),
        ),
        *format_generic_rollout(
            results.get("generic_rollout"), verdict("generic_rollout_speedup_vs_mujoco")
        ),
        "",
        f"2. RK4 rollouts, crane + wire + payload, {r['batch']} states x {r['steps']} steps, "
        f"dt {r['dt_s'] * 1e3:g} ms:",
    ]
    backend = r.get("backend", "numpy")
    if backend == "numba":
        lines.append(
            f"   numba compile of the kernel (or its load from the cache; not in the rates) "
            f"{r['compile_seconds']:6.2f} s"
        )
    for k, rate in mj.items():
        lines += [
            f"   native bgcrane.crane.rollout ({backend}), {k} thread(s) "
            f"{r['native_env_steps_per_s'][k]:12,.0f} env-steps/s",
            f"   mujoco.rollout, {k} thread(s)             {rate:12,.0f} env-steps/s "
            f"(native on {k} thread(s): {r['speedup_same_threads'][k]:.1f}x)",
        ]
    if backend == "numba":
        lines.append(
            "   native bgcrane.crane.rollout (numpy), 1 thread   "
            f"{r['numpy_env_steps_per_s']:12,.0f} "
            "env-steps/s (the fallback; vs mujoco.rollout on 1: "
            f"{r['numpy_speedup_1_thread']:.1f}x)"
        )
    lines += [
        f"   speedup at the same thread count (smallest): {r['speedup']:.1f}x (goal >= 3x: "
        f"{verdict('rollout_speedup_vs_mujoco')}); in CPU time, 1 thread: "
        f"{r['speedup_cpu_time_1_thread']:.1f}x",
        f"   agreement with MuJoCo over every state: joints {r['payload_joint_max_rad']:.1e} rad "
        f"(bound {bounds['joint_rad']:.0e}), payload {r['payload_centre_max_m']:.1e} m "
        f"(bound {bounds['payload_centre_m']:.0e}); numpy path {r['numpy_joint_max_rad']:.1e} "
        f"rad, {r['numpy_centre_max_m']:.1e} m; bare crane {r['bare_batch']} states x "
        f"{r['bare_steps']} steps: {r['bare_joint_max_rad']:.1e} rad "
        f"(bound {bounds['joint_rad']:.0e})",
        f"   native vs numpy path: {r['native_vs_numpy_max_difference']:.1e} (rad, m); "
        f"native on {' and '.join(str(t) for t in r['threads'])} thread(s): largest "
        f"difference {r['native_split_max_difference']:.0e} (must be 0)",
        "",
        "3. the whole job:",
        f"   validate --model all              {v['validate_all_seconds']:9.2f} s "
        f"(exit {v['validate_all_status']}; goal < 20 s: {verdict('validate_all_seconds')}; "
        + (
            "median of " + ", ".join(f"{x:.2f}" for x in v["validate_all_runs_seconds"]) + " s; "
            if len(v.get("validate_all_runs_seconds", ())) > 1
            else ""
        )
        + f"unwatched; the memory-sampled run: {v.get('memory_run_seconds', float('nan')):.2f} s)",
        f"   validate --help                   {v['help_seconds']:9.3f} s "
        f"(goal < 0.5 s: {verdict('help_seconds')})",
        f"   peak memory of validate --model all {v['peak_memory_mib']:7.0f} MiB "
        f"(goal < 1024 MiB: {verdict('peak_memory_mib')}; largest process "
        f"{v['maxrss_mib']:.0f} MiB, whole process tree {v['tree_peak_mib']:.0f} MiB PSS)",
    ]
    mj = results.get("main_job")
    if mj:
        lines += [
            "",
            "3b. the main job (issue 35), validate --model crane by subprocess, 2 jobs:",
            f"   cold (every cache empty)          {mj['crane_cold_seconds']:9.2f} s "
            f"(goal <= 60 s: {verdict('crane_cold_seconds')})",
            f"   warm                              {mj['crane_warm_seconds']:9.2f} s "
            f"(goal <= 15 s: {verdict('crane_warm_seconds')})",
            f"   --model all, warm                 {mj['all_warm_seconds']:9.2f} s "
            f"(goal <= 20 s: {verdict('all_warm_seconds')}; exit {mj['status']})",
        ]
    hyd = results.get("hydraulic_lift")
    if hyd:
        lines.append(
            f"   the 12 s hydraulic lift, compiled ({hyd['integrator']}, {hyd['steps']} steps, "
            f"{hyd['rejected']} rejected): {hyd['seconds']:.3f} s = "
            f"{results['hydraulic_lift_realtime_factor']:.0f}x real time "
            f"(goal >= 50x: {verdict('hydraulic_lift_realtime_factor')})"
        )
    ves = results.get("vessel")
    if ves:
        st = ves["statistics"]
        hours = ves["duration_s"] / 3600.0
        lines += [
            "",
            f"4. the crane on the vessel, irregular sea (Hs {VESSEL_SEA['hs_m']:g} m, Tp "
            f"{VESSEL_SEA['tp_s']:g} s, beam), RK4 dt 1 ms, {hours:g} h = {ves['steps']:,} steps, "
            f"{'one core' if ves['one_core'] else 'cores not pinned'} ({ves['backend']}):",
            f"   wall time {ves['seconds']:.2f} s (table {ves['table_seconds']:.2f} s, stepping "
            f"{ves['stepping_seconds']:.2f} s = {ves['ns_per_step']:.0f} ns/step; compile or "
            f"cache load {ves['compile_seconds']:.2f} s apart); as 3 h: "
            f"{results['vessel_3h_seconds']:.2f} s (goal <= 10 s: {verdict('vessel_3h_seconds')})",
            f"   wire: tension mean {st['tension_mean_n'] / 1e3:.1f} kN, max "
            f"{st['tension_max_n'] / 1e3:.1f} kN, min {st['tension_min_n'] / 1e3:.1f} kN, DAF "
            f"{st['daf']:.3f}, {st['slack_intervals']} slack intervals, {st['snaps']} snaps, "
            f"sway up to {st['sway_max_deg']:.1f} deg",
            f"   compiled vs reference path (1 s, same motion table): "
            f"{ves['reference_max_difference']:.1e} (bound {VESSEL_REFERENCE_BOUND:.0e})",
        ]
    fm = results.get("fmu")
    if fm:
        lines += [
            "",
            f"5. the exported crane FMU (validate export-fmu), one trajectory, {fm['steps']:,} RK4 "
            "steps of 1 ms (communication interval 1 s, through fmpy):",
            f"   FMU {fm['fmu_ns_per_step']:.0f} ns/step, native compiled kernel "
            f"({fm['backend']}, 1 thread) {fm['native_ns_per_step']:.0f} ns/step: the FMU "
            f"costs {fm['ratio']:.2f}x; final states within {fm['max_difference']:.1e}",
        ]
    lines += format_sweep(results.get("sweep"))
    return "\n".join(lines)


def format_sweep(sw: dict | None) -> list[str]:
    """The sweep section of the table (:func:`bench_sweep`), as lines."""
    if not sw:
        return []
    proj = sw["projected_study_seconds"]
    hours = ", ".join(
        f"{w} worker(s) {proj[str(w)] / 3600.0:.2f} h" for w in SWEEP_PROJECTED_WORKERS
    )
    return [
        "",
        f"6. validate sweep: {sw['cases']} cases of {sw['duration_s']:g} s (crane, winch, AHC; "
        f"RK4 1 ms) on a LocalCluster of {sw['workers']}, {sw['batch_cases']} case(s) per task:",
        f"   one case {sw['case_seconds']:.2f} s (the first, compiling or loading the kernel, "
        f"{sw['first_case_seconds']:.2f} s); {sw['cases_per_second_per_worker']:.3f} cases/s "
        f"per worker; scheduling overhead {100.0 * sw['overhead']:.1f} % (goal < 5 %); "
        f"cluster start {sw['cluster_start_seconds']:.1f} s",
        f"   projected {SWEEP_STUDY_CASES:,} cases (a projection from the measured case cost "
        f"and overhead, not a run): {hours}",
    ]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks, print the table; exit status 0 when every goal is met, else 1."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="a run of under a minute")
    parser.add_argument("--json", metavar="FILE", help="also write the results here")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random states")
    args = parser.parse_args(argv)
    results = run(quick=args.quick, seed=args.seed)
    print(format_table(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2, sort_keys=True)
            fh.write("\n")
    return 0 if all(g["met"] for g in results["goals"].values()) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
