"""The report's performance section: bgcrane's fast paths against Pinocchio and MuJoCo,
measured side by side in this one process at small sizes.

1. static terms: :func:`bgcrane.crane.static_terms.crane_static_terms` (M, C q̇, g: the
   generated kernels of the crane's chain) over a batch of crane configurations against
   Pinocchio's Python per-call loop over the same configurations (:func:`bench_static`);
2. rollouts: :class:`bgcrane.crane.rollout.CraneRollout` (RK4, crane with wire and payload) against
   ``mujoco.rollout`` with the same thread count, dt, model and initial states, with the
   trajectories compared (:func:`bench_rollout`).

The full benchmark (these two at the issue's sizes, every model's kernels, the whole
``validate`` job, the vessel at scale, the FMU, the sweep; its table and its ``main``) is the
``benchmarks`` package beside the harness: ``python -m benchmarks.run`` from the repository
root (benchmarks/README.md). It imports these two from here; nothing here imports it.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import bgcrane
from bgcrane.crane.rollout import CraneRollout
from bgcrane.crane.static_terms import crane_static_terms
from bgcrane.crane.system import CraneSystem
from bgcrane.rigid import closed_form as cf
from validate.results.tolerances import tolerance

from ..engines.benchmark_peers import (
    MujocoStepper,
    full_physics_states,
    pinocchio_loops,
    rollout_model,
)
from ..engines.probes import engine_wire_law
from ..report.html import Paragraph, Section, Table

__all__ = [
    "AGREEMENT_KEYS",
    "DT_S",
    "agreement_bounds",
    "bench_rollout",
    "bench_static",
    "median_time",
    "performance_stage",
]

#: Trajectory agreement required of the benchmark's rollouts, from the harness's tolerance
#: table (validate/results/tolerances.py): open-loop runs, joints to 1e-8 rad ("trajectory",
#: the MuJoCo issue's bound, with and without payload) and the payload centre to 1e-8 m ("payload").
AGREEMENT_KEYS = {"joint_rad": "trajectory_random", "payload_centre_m": "payload_random"}


def agreement_bounds() -> dict[str, float]:
    """The bounds of :data:`AGREEMENT_KEYS`, read from ``validate.results.tolerances``."""

    return {key: tolerance(name).value for key, name in AGREEMENT_KEYS.items()}


DT_S = 1e-3


# ---------------------------------------------------------------------------- helpers
def median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


# ---------------------------------------------------------------------------- goal 1
def bench_static(*, batch: int = 100_000, repeats: int = 3, seed: int = 0) -> dict[str, object]:
    """M, C q̇, g of the crane over ``batch`` random states: native fast path vs Pinocchio.

    The Pinocchio peer is its Python per-call loop over the same configurations (converted to
    Pinocchio's (cos, sin) form of the continuous slew joint beforehand, untimed), storing each
    result: ``crba``, ``computeCoriolisMatrix`` and ``computeGeneralizedGravity`` per
    configuration, then C q̇ formed vectorized; the faster alternative loop ``crba``,
    ``nonLinearEffects``, ``computeGeneralizedGravity`` (C q̇ = nle − g) is timed too, and the
    speedup is taken against the faster of the two. The native results are checked against
    Pinocchio's (max relative difference reported).
    """
    model = bgcrane.load("crane")
    params = cf.crane_params(model.chain)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (batch, 3))
    v = rng.uniform(-2.0, 2.0, (batch, 3))
    pin_coriolis_loop, pin_nle_loop = pinocchio_loops(model.urdf_path, q, v)

    def native():
        return crane_static_terms(params, q, v)

    def closed_form():
        return cf.crane_dynamics(params, q, v)

    native()  # warm up
    t_native, t_coriolis, t_nle, t_closed = [], [], [], []
    for _ in range(repeats):  # interleaved, so that a load change hits every contender
        t_native.append(median_time(native, 5))
        t_coriolis.append(median_time(pin_coriolis_loop, 1))
        t_nle.append(median_time(pin_nle_loop, 1))
        t_closed.append(median_time(closed_form, 1))
    ours = native()
    ref_m, ref_cv, ref_g = pin_coriolis_loop()

    def rel(a, b):
        return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))

    tn, tc, tl, tcf = (statistics.median(t) for t in (t_native, t_coriolis, t_nle, t_closed))
    peer = min(tc, tl)
    return {
        "batch": batch,
        "native_ns_per_config": tn / batch * 1e9,
        "closed_form_ns_per_config": tcf / batch * 1e9,
        "pinocchio_coriolis_loop_ns_per_config": tc / batch * 1e9,
        "pinocchio_nle_loop_ns_per_config": tl / batch * 1e9,
        "speedup": peer / tn,
        "agreement_rel": max(rel(ours.M, ref_m), rel(ours.Cv, ref_cv), rel(ours.g, ref_g)),
    }


# ---------------------------------------------------------------------------- goal 2
def _initial_states(system, batch: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random crane poses inside the joint ranges, the payload displaced from equilibrium
    under the tip by up to 1 m, small random velocities. Shapes (batch, 6)."""
    rng = np.random.default_rng(seed)
    theta = np.column_stack(
        [
            rng.uniform(-np.pi, np.pi, batch),
            rng.uniform(0.0, 1.0, batch),
            rng.uniform(-1.5, 0.0, batch),
        ]
    )
    q0 = np.array([system.hanging_state(t)[0] for t in theta])
    q0[:, 3:] += rng.uniform(-1.0, 1.0, (batch, 3))
    v0 = np.concatenate(
        [rng.uniform(-0.2, 0.2, (batch, 3)), rng.uniform(-1.0, 1.0, (batch, 3))], axis=1
    )
    return q0, v0


class _NativeStepper:
    """The native rollout in the same chunks, zero efforts given (so T(θ) u is evaluated), on
    ``threads`` threads (the compiled backend; the numpy one runs on one)."""

    def __init__(self, fast_rollout, q0: np.ndarray, v0: np.ndarray, threads: int = 1):
        self.fast, self.q, self.v = fast_rollout, q0, v0
        self.threads = threads
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def advance(self, steps: int) -> np.ndarray:
        """Run ``steps`` steps; the coordinates after each, shape (batch, steps, n)."""
        u = np.zeros((self.q.shape[0], 3))
        wall, cpu = time.perf_counter(), time.process_time()
        out = self.fast.rollout(
            self.q, self.v, dt_s=DT_S, duration_s=steps * DT_S, u=u, threads=self.threads
        )
        self.wall_s += time.perf_counter() - wall
        self.cpu_s += time.process_time() - cpu
        self.q, self.v = out["q"][:, -1], out["v"][:, -1]
        return out["q"][:, 1:]


def bench_rollout(
    *,
    batch: int = 256,
    steps: int = 10_000,
    chunk: int = 500,
    threads: tuple[int, ...] = (1, 2),
    bare_batch: int = 8,
    bare_steps: int = 10_000,
    seed: int = 0,
    backend: str = "auto",
) -> dict[str, object]:
    """RK4 rollouts of the crane with wire and payload: native vs ``mujoco.rollout``.

    Same model (MJCF of the shipped crane, joint limits off as the native model has none),
    dt = 1 ms, RK4, the same ``batch`` initial states, zero efforts, ``steps`` steps, the
    state history kept on both sides. At each thread count N, :class:`CraneRollout` (the
    compiled backend with ``backend="auto"`` and numba installed) runs on N threads and MuJoCo
    on N threads, and the speedup is the smallest ratio of their rates over N (the CPU-time
    ratio at N = 1 is reported too). The numpy backend (the fallback without numba) runs on
    one thread beside them, for its rate. Every contender runs interleaved with the others,
    chunk by chunk, so that a change of the machine's load hits each alike; rates are taken
    after warm-up, the compile time (like MuJoCo's model compile) is reported apart.

    Trajectory agreement is the largest difference over every state of every rollout: native
    (first N) and numpy against MuJoCo (first N), the native runs at other N against the first
    (they must be bitwise equal), and compiled against numpy; the bare crane (no payload) is
    compared too, on ``bare_batch`` states for ``bare_steps`` steps.
    """

    # The law the installed MuJoCo applies to the wire (probed), so that like meets like.
    system = CraneSystem(wire_semantics=engine_wire_law("crane").law)
    fast = CraneRollout(system, backend=backend)
    compile_s = fast.compile()
    numpy_path = CraneRollout(system, backend="numpy")
    threads = tuple(threads) if fast.backend == "numba" else (1,)
    q0, v0 = _initial_states(system, batch, seed)
    model, msys = rollout_model(payload=True, dt_s=DT_S)
    init = full_physics_states(model, msys, q0, v0)
    for roll in (fast, numpy_path):  # warm up (the constants of this batch size, the pools)
        roll.rollout(q0, v0, dt_s=DT_S, duration_s=2 * DT_S, u=np.zeros(3))
    natives = {n: _NativeStepper(fast, q0, v0, n) for n in threads}
    slow = _NativeStepper(numpy_path, q0, v0) if fast.backend != "numpy" else None
    engines = {n: MujocoStepper(model, msys, init, n) for n in threads}
    err = dict.fromkeys(("joint", "centre", "split", "np_joint", "np_centre", "vs_np"), 0.0)
    done = 0
    try:
        while done < steps:
            k = min(chunk, steps - done)
            q_nat = [native.advance(k) for native in natives.values()]
            q_np = slow.advance(k) if slow is not None else q_nat[0]
            q_mj = [engine.advance(k) for engine in engines.values()]
            diff = np.abs(q_nat[0] - q_mj[0])
            err["joint"] = max(err["joint"], float(np.max(diff[:, :, :3])))
            err["centre"] = max(err["centre"], float(np.max(diff[:, :, 3:])))
            diff = np.abs(q_np - q_mj[0])
            err["np_joint"] = max(err["np_joint"], float(np.max(diff[:, :, :3])))
            err["np_centre"] = max(err["np_centre"], float(np.max(diff[:, :, 3:])))
            err["vs_np"] = max(err["vs_np"], float(np.max(np.abs(q_nat[0] - q_np))))
            err["split"] = max(
                [err["split"]] + [float(np.max(np.abs(q - q_nat[0]))) for q in q_nat]
            )
            done += k
    finally:
        for engine in engines.values():
            engine.close()

    # The bare crane: the MuJoCo issue's 1e-8 rad over 10 s.
    bare = CraneRollout(system, payload=False, backend=fast.backend)
    bmodel, bsys = rollout_model(payload=False, dt_s=DT_S)
    bq0, bv0 = q0[:bare_batch, :3], v0[:bare_batch, :3]
    b_native = _NativeStepper(bare, bq0, bv0)
    b_mj = MujocoStepper(bmodel, bsys, full_physics_states(bmodel, bsys, bq0, bv0), 1)
    bare_err = 0.0
    try:
        done = 0
        while done < bare_steps:
            k = min(chunk, bare_steps - done)
            bare_err = max(bare_err, float(np.max(np.abs(b_native.advance(k) - b_mj.advance(k)))))
            done += k
    finally:
        b_mj.close()

    env_steps = batch * steps
    native_rate = {str(n): env_steps / e.wall_s for n, e in natives.items()}
    mj_rate = {str(n): env_steps / e.wall_s for n, e in engines.items()}
    numpy_rate = env_steps / (slow or natives[1]).wall_s
    same = {n: native_rate[n] / mj_rate[n] for n in mj_rate}
    out = {
        "batch": batch,
        "steps": steps,
        "dt_s": DT_S,
        "threads": list(threads),
        "backend": fast.backend,
        "compile_seconds": compile_s,
        "native_env_steps_per_s": native_rate,
        "numpy_env_steps_per_s": numpy_rate,
        "mujoco_env_steps_per_s": mj_rate,
        "speedup_same_threads": same,
        "speedup": min(same.values()),
        "numpy_speedup_1_thread": numpy_rate / mj_rate["1"] if "1" in mj_rate else float("nan"),
        "speedup_cpu_time_1_thread": (
            engines[1].cpu_s / natives[1].cpu_s if 1 in engines else float("nan")
        ),
        "native_split_max_difference": err["split"],
        "native_vs_numpy_max_difference": err["vs_np"],
        "payload_joint_max_rad": err["joint"],
        "payload_centre_max_m": err["centre"],
        "numpy_joint_max_rad": err["np_joint"],
        "numpy_centre_max_m": err["np_centre"],
        "bare_batch": bare_batch,
        "bare_steps": bare_steps,
        "bare_joint_max_rad": bare_err,
    }
    bounds = agreement_bounds()
    out["agreement_bounds"] = bounds
    out["agreement_ok"] = bool(
        err["split"] == 0.0
        and max(err["joint"], err["np_joint"], bare_err) <= bounds["joint_rad"]
        and max(err["centre"], err["np_centre"]) <= bounds["payload_centre_m"]
    )
    return out


# ---------------------------------------------------------------------------- report
#: Sizes of the report's quick measurement (the full benchmark: python -m benchmarks.run):
#: the issue's 256 states, 100 steps (MuJoCo's 25 600 env-steps take ~0.3 s).
REPORT_STATIC_BATCH = 20_000
REPORT_ROLLOUT = {
    "batch": 256,
    "steps": 100,
    "chunk": 100,
    "threads": (1,),
    "bare_batch": 2,
    "bare_steps": 200,
}


def performance_stage(run, model, opts, fig_dir) -> None:
    """A quick measurement of goals 1 and 2 for the crane's report (wall-clock figures: they
    go to provenance.json's timings, not to the deterministic results)."""

    if not (run.shipped and run.name == "crane") or run.mjcf is None:
        return
    st = bench_static(batch=REPORT_STATIC_BATCH, repeats=1, seed=opts.seed)
    ro = bench_rollout(seed=opts.seed, **REPORT_ROLLOUT)
    run.timings_s["perf/static_speedup_vs_pinocchio"] = st["speedup"]
    run.timings_s["perf/rollout_speedup_vs_mujoco"] = ro["speedup"]
    pin_ns = min(
        st["pinocchio_coriolis_loop_ns_per_config"], st["pinocchio_nle_loop_ns_per_config"]
    )
    agree = (
        f"joints {ro['payload_joint_max_rad']:.1e} rad, payload {ro['payload_centre_max_m']:.1e} m"
    )
    rows = [
        [
            "M, C q̇, g of the crane (bgcrane.crane.static_terms.crane_static_terms), "
            f"{st['batch']} configurations",
            f"{st['native_ns_per_config']:.0f} ns/config",
            f"Pinocchio per-call loop {pin_ns:.0f} ns/config",
            f"{st['speedup']:.1f}x",
            f"max rel. diff {st['agreement_rel']:.1e}",
        ],
        [
            f"RK4 rollouts, crane + wire + payload, {ro['batch']} states x {ro['steps']} steps, "
            f"dt 1 ms, 1 thread (bgcrane.crane.rollout.CraneRollout, {ro['backend']} backend)",
            f"{ro['native_env_steps_per_s']['1']:.0f} env-steps/s",
            f"mujoco.rollout {ro['mujoco_env_steps_per_s']['1']:.0f} env-steps/s",
            f"{ro['speedup']:.1f}x",
            agree,
        ],
    ]
    run.sections.append(
        Section(
            "crane-performance",
            "crane: performance",
            [
                Paragraph(
                    "Measured in this run, side by side in one process, at small sizes; wall "
                    "clock, so they vary with the machine's load. The full benchmark (100 000 "
                    "configurations; 256 states x 10 000 steps on 1 and 2 threads; the whole "
                    "validate job, --help and peak memory) is python -m benchmarks.run, whose "
                    "last table is in benchmarks/README.md. The trajectories of the rollout "
                    "agree with MuJoCo's as shown."
                ),
                Table(["what", "bgcrane", "peer", "speedup", "agreement"], rows),
            ],
        )
    )
