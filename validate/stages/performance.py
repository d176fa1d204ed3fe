"""Performance of bgcrane's fast paths against Pinocchio and MuJoCo, and of the validate job.

Each goal of the performance issue is a ratio measured side by side in this one process (or,
for the ``validate`` command, by subprocess from it):

1. static terms: :func:`bgcrane.crane.rollout.crane_static_terms` (M, C q̇, g: the generated kernels
   of the crane's chain) over a batch of crane
   configurations against Pinocchio's Python per-call loop over the same configurations;
2. rollouts: :class:`bgcrane.crane.rollout.CraneRollout` (RK4, crane with wire and payload) against
   ``mujoco.rollout`` with the same thread count, dt, model and initial states, with the
   trajectories compared;
3. the whole job: ``validate --model all`` (wall time, peak memory) and ``validate --help``;
4. the vessel at scale: a 3-hour irregular-sea run of the crane with wire and payload at
   dt = 1 ms on the compiled path (:class:`bgcrane.offshore.vessel_rollout.VesselRollout`), in a
   child process held to one core, with its wire statistics.

Run ``python -m benchmarks.run`` from the repository root (``--quick`` for a run of under a
minute, ``--json FILE`` to write the results). :func:`run` returns the same dict that
``--json`` writes; :func:`read_results` reads such a file back. The report's performance
section runs :func:`bench_static` and :func:`bench_rollout` at small sizes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["KEYS", "format_table", "main", "read_results", "run"]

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
#: Trajectory agreement required of the benchmark's rollouts, from the harness's tolerance
#: table (validate/results/tolerances.py): open-loop runs, joints to 1e-8 rad ("trajectory",
#: the MuJoCo issue's bound, with and without payload) and the payload centre to 1e-8 m ("payload").
AGREEMENT_KEYS = {"joint_rad": "trajectory_random", "payload_centre_m": "payload_random"}


def agreement_bounds() -> dict[str, float]:
    """The bounds of :data:`AGREEMENT_KEYS`, read from ``validate.results.tolerances``."""
    from validate.results.tolerances import tolerance

    return {key: tolerance(name).value for key, name in AGREEMENT_KEYS.items()}


REPO = Path(__file__).resolve().parents[2]
DT_S = 1e-3


# ---------------------------------------------------------------------------- helpers
def _median_time(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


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
    import pinocchio as pin

    import bgcrane
    from bgcrane.crane import rollout as fast
    from bgcrane.rigid import closed_form as cf

    model = bgcrane.load("crane")
    params = cf.crane_params(model.chain)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (batch, 3))
    v = rng.uniform(-2.0, 2.0, (batch, 3))
    pm = pin.buildModelFromUrdf(str(model.urdf_path))
    pd = pm.createData()
    qp = np.empty((batch, pm.nq))
    for i in range(1, pm.njoints):
        j = pm.joints[i]
        if j.nq == 1:
            qp[:, j.idx_q] = q[:, i - 1]
        else:
            qp[:, j.idx_q], qp[:, j.idx_q + 1] = np.cos(q[:, i - 1]), np.sin(q[:, i - 1])
    qp_rows, v_rows = list(qp), list(v)

    def pin_coriolis_loop():
        m_out = np.empty((batch, 3, 3))
        c_out = np.empty((batch, 3, 3))
        g_out = np.empty((batch, 3))
        for i, (qi, vi) in enumerate(zip(qp_rows, v_rows, strict=True)):
            m_out[i] = pin.crba(pm, pd, qi)
            c_out[i] = pin.computeCoriolisMatrix(pm, pd, qi, vi)
            g_out[i] = pin.computeGeneralizedGravity(pm, pd, qi)
        return m_out, np.einsum("bij,bj->bi", c_out, v), g_out

    def pin_nle_loop():
        m_out = np.empty((batch, 3, 3))
        n_out = np.empty((batch, 3))
        g_out = np.empty((batch, 3))
        for i, (qi, vi) in enumerate(zip(qp_rows, v_rows, strict=True)):
            m_out[i] = pin.crba(pm, pd, qi)
            n_out[i] = pin.nonLinearEffects(pm, pd, qi, vi)
            g_out[i] = pin.computeGeneralizedGravity(pm, pd, qi)
        return m_out, n_out - g_out, g_out

    def native():
        return fast.crane_static_terms(params, q, v)

    def closed_form():
        return cf.crane_dynamics(params, q, v)

    native()  # warm up
    t_native, t_coriolis, t_nle, t_closed = [], [], [], []
    for _ in range(repeats):  # interleaved, so that a load change hits every contender
        t_native.append(_median_time(native, 5))
        t_coriolis.append(_median_time(pin_coriolis_loop, 1))
        t_nle.append(_median_time(pin_nle_loop, 1))
        t_closed.append(_median_time(closed_form, 1))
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


# ------------------------------------------------------------ generic kernels, every model
#: The models of the generic-kernel benchmark: (label, path relative to the repository or a
#: shipped name). z1 is a 7-joint serial arm, the panda a 9-joint tree (arm and two fingers).
GENERIC_MODELS = (
    ("crane", "crane"),
    ("ur5", "tests/data/robots/ur5_robot.urdf"),
    ("z1 (7-joint chain)", "tests/data/robots/z1.urdf"),
    ("panda (9-joint tree)", "tests/data/robots/panda.urdf"),
)

#: bgcrane.rigid.kernels function -> the Pinocchio call it is timed against (one call per state).
#: Floating-base models of the static section (a free-flyer root; rollouts are fixed-base).
GENERIC_FLOATING = (("solo12 (free-flyer quadruped)", "tests/data/robots/solo12.urdf"),)

#: The public methods (Model, FloatingModel) timed for each kernel.
PUBLIC = {
    "mass_matrix": "mass_matrix",
    "coriolis_matrix": "coriolis_matrix",
    "gravity": "gravity_torque",
    "bias": "nonlinear_effects",
    "inverse_dynamics": "inverse_dynamics",
    "forward_dynamics": "forward_dynamics",
}

GENERIC_PEERS = {
    "mass_matrix": "crba",
    "coriolis_matrix": "computeCoriolisMatrix",
    "gravity": "computeGeneralizedGravity",
    "bias": "nonLinearEffects",
    "inverse_dynamics": "rnea",
    "forward_dynamics": "aba",
}


def bench_generic(*, batch: int = 100_000, repeats: int = 3, seed: int = 0) -> dict[str, object]:
    """Every model's public batched dynamics (``bgcrane.load(path).mass_matrix`` etc.,
    :data:`PUBLIC`: large batches run :class:`bgcrane.rigid.kernels.ModelKernels`, the ``auto``
    backend on every core; :data:`GENERIC_MODELS` and the free-flyer :data:`GENERIC_FLOATING`)
    over ``batch`` random states against Pinocchio's Python per-call
    loop (:data:`GENERIC_PEERS`; each result stored, configurations converted to Pinocchio's
    beforehand, untimed), interleaved, medians. The Coriolis matrix (``coriolis_matrix``,
    the Christoffel C the skew-symmetry check and the IC-field use) is timed against
    ``computeCoriolisMatrix`` like the others, so the goal's smallest ratio covers it.

    The first-call cost is measured with an empty kernel cache (a temporary folder): tracing,
    generating and compiling every kernel of the model. ``pinocchio_cpp_estimate_ns`` is the
    loop time less that of a loop of ``pin.computeTotalMass`` (a binding call that takes no
    array): the conversion of q stays in it, so it is an upper bound on Pinocchio's C++ time,
    and ``cpp_ratio_estimate`` an upper bound on the ratio to it, not a measurement of it
    (it keeps the conversion of each q, and the binding's argument checks).

    Pinocchio's C++ throughput is measured by its own batched calls, ``rneaInParallel`` and
    ``abaInParallel`` over a ``ModelPool`` (OpenMP, the same number of threads as ours, the
    batch as (nq, batch) columns): ``cpp_speedup`` is the smaller of the two ratios per
    model, ``out["cpp_speedup"]`` the smallest over the models.
    """
    import pinocchio as pin

    import bgcrane
    from bgcrane.rigid.kernels import ModelKernels
    from bgcrane.rigid.model import KERNEL_BATCH

    from ..engines.pinocchio_backend import PinocchioModel

    out: dict[str, object] = {"batch": batch, "models": {}}
    cases = [(label, where, False) for label, where in GENERIC_MODELS]
    cases += [(label, where, True) for label, where in GENERIC_FLOATING]
    for label, where, floating in cases:
        model = bgcrane.load(where if "/" not in where else REPO / where, floating=floating)
        n = model.nv if floating else model.dof
        rng = np.random.default_rng(seed)
        q, v, x = (rng.uniform(-1.5, 1.5, (batch, n)) for _ in range(3))
        if floating:  # the root anywhere, turned by a random unit quaternion
            quat = rng.normal(size=(batch, 4))
            q = np.concatenate(
                [q[:, :3], quat / np.linalg.norm(quat, axis=1, keepdims=True), q[:, 6:]], axis=1
            )
        with tempfile.TemporaryDirectory() as tmp:
            saved = os.environ.get("BGCRANE_KERNEL_CACHE")
            os.environ["BGCRANE_KERNEL_CACHE"] = tmp
            try:
                kern = ModelKernels(model)
                start = time.perf_counter()
                kern.compile()
                first_call = time.perf_counter() - start
            finally:
                if saved is None:
                    os.environ.pop("BGCRANE_KERNEL_CACHE", None)
                else:
                    os.environ["BGCRANE_KERNEL_CACHE"] = saved
        ref = PinocchioModel(model.urdf_path, model.joint_names, floating=floating)
        pm, pd = ref.model, ref.data
        qp = [ref.to_pin_q(row) for row in q]
        rows_v, rows_x = list(v), list(x)
        args = {
            "mass_matrix": (q,),
            "coriolis_matrix": (q, v),
            "gravity": (q,),
            "bias": (q, v),
            "inverse_dynamics": (q, v, x),
            "forward_dynamics": (q, v, x),
        }

        def peer_loop(name, pm=pm, pd=pd, qp=qp, rows_v=rows_v, rows_x=rows_x, n=n):
            fn = getattr(pin, GENERIC_PEERS[name])
            matrix = name in ("mass_matrix", "coriolis_matrix")
            res = np.empty((batch, n, n) if matrix else (batch, n))
            if name in ("mass_matrix", "gravity"):
                for i, qi in enumerate(qp):
                    res[i] = fn(pm, pd, qi)
            elif name in ("bias", "coriolis_matrix"):
                for i, (qi, vi) in enumerate(zip(qp, rows_v, strict=True)):
                    res[i] = fn(pm, pd, qi, vi)
            else:
                for i, (qi, vi, xi) in enumerate(zip(qp, rows_v, rows_x, strict=True)):
                    res[i] = fn(pm, pd, qi, vi, xi)
            if name == "mass_matrix":  # crba fills the upper triangle
                res = np.triu(res) + np.swapaxes(np.triu(res, 1), 1, 2)
            return res

        def empty_loop(pm=pm, pd=pd, qp=qp):
            res = np.empty(batch)
            for i, _ in enumerate(qp):
                res[i] = pin.computeTotalMass(pm, pd)
            return res

        funcs = {}
        for name in GENERIC_PEERS:
            ours = getattr(model, PUBLIC[name])  # the public API: its large batches run kern
            ours(*(a[: max(KERNEL_BATCH, 256)] for a in args[name]))  # warm up (and compile)
            t_ours, t_peer = [], []
            for _ in range(repeats):
                t_ours.append(_median_time(lambda ours=ours, a=args[name]: ours(*a), 3))
                t_peer.append(_median_time(lambda name=name: peer_loop(name), 1))
            got, want = ours(*args[name]), peer_loop(name)
            err = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
            to, tp = statistics.median(t_ours), statistics.median(t_peer)
            funcs[name] = {
                "pinocchio": GENERIC_PEERS[name],
                "ns_per_config": to / batch * 1e9,
                "pinocchio_loop_ns_per_config": tp / batch * 1e9,
                "speedup": tp / to,
                "agreement_rel": err,
            }
        pool = pin.ModelPool(pm, kern.threads)
        cols = [np.asfortranarray(a) for a in (np.array(qp).T, v.T, x.T)]
        for name, batched in (("inverse_dynamics", "rneaInParallel"),
                              ("forward_dynamics", "abaInParallel")):  # fmt: skip
            fn, ours = getattr(pin, batched), getattr(model, PUBLIC[name])
            res = np.asfortranarray(np.empty((n, batch)))
            fn(kern.threads, pool, *cols, res)  # warm up
            t_ours, t_peer = [], []
            for _ in range(repeats):
                t_ours.append(_median_time(lambda ours=ours, a=args[name]: ours(*a), 3))
                t_peer.append(
                    _median_time(
                        lambda fn=fn, res=res, k=kern.threads, p=pool, c=cols: fn(k, p, *c, res), 3
                    )
                )
            err = float(np.max(np.abs(ours(*args[name]) - res.T)) / np.max(np.abs(res)))
            to, tp = statistics.median(t_ours), statistics.median(t_peer)
            funcs[name].update(
                pinocchio_batched=batched,
                pinocchio_batched_ns_per_config=tp / batch * 1e9,
                cpp_speedup=tp / to,
                batched_agreement_rel=err,
            )
        # The fallback without a C compiler or numba: the same source on numpy columns.
        slow = ModelKernels(model, backend="numpy")
        for name, f in funcs.items():
            call = getattr(slow, name)
            t_np = _median_time(lambda call=call, a=args[name]: call(*a), 1)
            f["numpy_ns_per_config"] = t_np / batch * 1e9
            f["numpy_speedup"] = f["pinocchio_loop_ns_per_config"] / f["numpy_ns_per_config"]
        overhead = _median_time(empty_loop, 3) / batch * 1e9
        for f in funcs.values():
            f["pinocchio_cpp_estimate_ns"] = max(f["pinocchio_loop_ns_per_config"] - overhead, 0.0)
            f["cpp_ratio_estimate"] = f["pinocchio_cpp_estimate_ns"] / f["ns_per_config"]
        out["models"][label] = {
            "dof": n,
            "floating": floating,
            "method": "bgcrane.load(path).<method>",
            "tree": not model.chain.is_serial,
            "backend": kern.backend,
            "threads": kern.threads,
            "first_call_s": first_call,
            "binding_overhead_ns": overhead,
            "functions": funcs,
            "cpp_speedup": min(f["cpp_speedup"] for f in funcs.values() if "cpp_speedup" in f),
        }
    # The goal's models are the issue's (crane, UR5, a 7-joint arm, a tree); the free flyer's
    # ratios are reported beside them.
    fixed = [m for m in out["models"].values() if not m["floating"]]
    out["speedup"] = min(f["speedup"] for m in fixed for f in m["functions"].values())
    out["cpp_speedup"] = min(m["cpp_speedup"] for m in fixed)
    floating = [m for m in out["models"].values() if m["floating"]]
    out["floating_speedup"] = (
        min(f["speedup"] for m in floating for f in m["functions"].values()) if floating else None
    )
    out["floating_cpp_speedup"] = min(m["cpp_speedup"] for m in floating) if floating else None
    sevens = [m["first_call_s"] for m in out["models"].values() if m["dof"] == 7]
    out["first_call_7dof_s"] = max(sevens) if sevens else None
    return out


def _mujoco_of_urdf(model, dt: float, damping: np.ndarray):
    """MuJoCo's import of a model's URDF (:func:`validate.engines.urdf_mujoco.derive`), set up
    as the generic rollout runs: RK4 at ``dt``, joint damping ``damping`` (n,), contacts and joint
    limits off, efforts through ``qfrc_applied``."""
    import mujoco

    from ..engines.urdf_mujoco import derive

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "model.urdf"
        derive(model.urdf_path, out)
        mj = mujoco.MjModel.from_xml_path(str(out))
    mj.opt.timestep = dt
    mj.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    mj.dof_damping[:] = damping
    return mj


#: A generic rollout agrees with MuJoCo to round-off when their gap is at most this many
#: times MuJoCo's own divergence from a one-ulp change of the initial positions: the two
#: differ per step by a few ulps (another algorithm's order of operations; libmvec's cos and
#: sin within 4 ulp), not by one.
ROUND_OFF_REACH = 10.0


def rollout_agrees(m: dict, bound_rad: float) -> bool:
    """Whether one model's rollout (:func:`bench_generic_rollout`) agrees with MuJoCo: within
    the open-loop bound, or within :data:`ROUND_OFF_REACH` × MuJoCo's one-ulp divergence."""
    gap = m["mujoco_joint_max_rad"]
    return gap <= bound_rad or gap <= ROUND_OFF_REACH * m.get("mujoco_one_ulp_rad", 0.0)


def bench_generic_rollout(
    *, batch: int = 256, steps: int = 2000, repeats: int = 3, seed: int = 0
) -> dict[str, object]:
    """RK4 rollouts of every model of :data:`GENERIC_MODELS` (joint damping, efforts held per
    step: each joint's gravity load at the start times a random 0.5-1.5 per step):
    :meth:`bgcrane.rigid.kernels.ModelKernels.rollout` against ``mujoco.rollout``
    on MuJoCo's import of the same URDF (efforts as ``qfrc_applied``), at 1 and 2 threads,
    interleaved, medians; every state compared.

    ``mujoco_one_ulp_rad`` is round-off's own reach on the run: MuJoCo against itself with
    every initial position moved by one ulp. The trajectories agree to round-off when the
    gap to MuJoCo is within :data:`ROUND_OFF_REACH` times that, or within the open-loop
    bound (``validate/results/tolerances.py``, 1e-8 rad)."""
    import mujoco
    from mujoco import rollout as mj_rollout

    import bgcrane
    from bgcrane.rigid.kernels import ModelKernels

    out: dict[str, object] = {"batch": batch, "steps": steps, "dt_s": DT_S, "models": {}}
    for label, where in GENERIC_MODELS:
        model = bgcrane.load(where if "/" not in where else REPO / where)
        n = model.dof
        rng = np.random.default_rng(seed)
        q0, v0 = rng.uniform(-1.0, 1.0, (batch, n)), rng.uniform(-1.0, 1.0, (batch, n))
        # damping with a decay rate of 2 /s at the home pose: a fixed value would make a
        # light wrist joint stiff (d/J ≫ 1/dt) and RK4 unstable
        damping = 2.0 * np.diag(model.mass_matrix(np.zeros(n)))
        # efforts near each joint's gravity load at the start (a light gripper joint gets a
        # light effort), varied per step: the arms move without blowing up at dt = 1 ms
        tau = model.gravity_torque(q0)[:, None, :] * rng.uniform(0.5, 1.5, (batch, steps, n))
        mj = _mujoco_of_urdf(model, DT_S, damping)
        spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        states = np.zeros((batch, mujoco.mj_stateSize(mj, spec)))
        data = mujoco.MjData(mj)
        for b in range(batch):
            data.qpos[:], data.qvel[:] = q0[b], v0[b]
            mujoco.mj_getState(mj, data, states[b], spec)
        rates, runs = {}, {}
        for threads in (1, 2):
            kern = ModelKernels(model, threads=threads)
            datas = [mujoco.MjData(mj) for _ in range(threads)]

            def ours(kern=kern, q0=q0, v0=v0, tau=tau, damping=damping):
                return kern.rollout(q0, v0, dt_s=DT_S, steps=steps, tau=tau, damping_n_m_s=damping)

            def theirs(datas=datas, mj=mj, states=states, tau=tau):
                return mj_rollout.rollout(
                    mj, datas, states, tau,
                    control_spec=int(mujoco.mjtState.mjSTATE_QFRC_APPLIED),
                )  # fmt: skip

            ours(), theirs()  # warm up (and compile)
            t_o, t_m = [], []
            for _ in range(repeats):
                t_o.append(_median_time(ours, 1))
                t_m.append(_median_time(theirs, 1))
            rates[threads] = {
                "native_env_steps_per_s": batch * steps / statistics.median(t_o),
                "mujoco_env_steps_per_s": batch * steps / statistics.median(t_m),
            }
            rates[threads]["speedup"] = (
                rates[threads]["native_env_steps_per_s"] / rates[threads]["mujoco_env_steps_per_s"]
            )
            runs[threads] = (ours(), theirs())
        nat, (mstate, _) = runs[1]
        qpos = mstate[:, :, 1 : 1 + n]  # FULLPHYSICS: time, qpos, ...
        gap = float(np.max(np.abs(nat["q"][:, 1:] - qpos)))
        # What round-off does on this run: MuJoCo against itself from initial positions one
        # ulp away (random efforts on an arm amplify a last-bit change by up to ~1e8 in 2 s).
        shifted = states.copy()
        shifted[:, 1 : 1 + n] = np.nextafter(shifted[:, 1 : 1 + n], np.inf)
        mself, _ = mj_rollout.rollout(
            mj, [mujoco.MjData(mj)], shifted, tau,
            control_spec=int(mujoco.mjtState.mjSTATE_QFRC_APPLIED),
        )  # fmt: skip
        self_gap = float(np.max(np.abs(mself[:, :, 1 : 1 + n] - qpos)))
        out["models"][label] = {
            "dof": n,
            "backend": ModelKernels(model).backend,
            "threads": rates,
            "speedup": min(r["speedup"] for r in rates.values()),
            "mujoco_joint_max_rad": gap,
            "mujoco_one_ulp_rad": self_gap,
            "threads_bitwise_equal": bool(np.array_equal(runs[1][0]["q"], runs[2][0]["q"])),
        }
    out["speedup"] = min(m["speedup"] for m in out["models"].values())
    return out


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


def _mujoco_model(*, payload: bool):
    import mujoco

    from validate.engines.mujoco_backend import MujocoSystem, load_model

    model = load_model("crane", without_payload=not payload)
    model.opt.timestep = DT_S
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)  # native has no limits
    return model, MujocoSystem.from_model(model)


def _mujoco_states(model, msys, q0, v0) -> np.ndarray:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.empty((q0.shape[0], mujoco.mj_stateSize(model, spec)))
    for i in range(q0.shape[0]):
        msys.set_state(q0[i], v0[i])
        mujoco.mj_getState(model, msys.data, out[i], spec)
    return out


class _MujocoStepper:
    """``mujoco.rollout`` with a persistent pool, advanced chunk by chunk (each chunk's full
    state history stays small); the last state of a chunk starts the next."""

    def __init__(self, model, msys, init: np.ndarray, nthread: int):
        import mujoco
        from mujoco import rollout

        self.model, self.nthread = model, nthread
        self.datas = [mujoco.MjData(model) for _ in range(max(1, nthread))]
        self.pool = rollout.Rollout(nthread=nthread)
        self.state = init
        self.qpos = 1 + msys.qpos_index  # the full-physics state is (time, qpos, qvel, ...)
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def advance(self, steps: int) -> np.ndarray:
        """Run ``steps`` steps; the coordinates after each, shape (batch, steps, n)."""
        ctrl = np.zeros((self.state.shape[0], steps, self.model.nu))
        wall, cpu = time.perf_counter(), time.process_time()
        hist, _ = self.pool.rollout(self.model, self.datas, self.state, ctrl)
        self.wall_s += time.perf_counter() - wall
        self.cpu_s += time.process_time() - cpu
        self.state = hist[:, -1]
        return hist[:, :, self.qpos]

    def close(self) -> None:
        """Stop the thread pool."""
        self.pool.close()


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
            self.q, self.v, dt=DT_S, steps=steps, control=u, threads=self.threads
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
    from bgcrane.crane.rollout import CraneRollout
    from bgcrane.crane.system import CraneSystem

    from ..engines.probes import engine_wire_law

    # The law the installed MuJoCo applies to the wire (probed), so that like meets like.
    system = CraneSystem(wire_semantics=engine_wire_law("crane").law)
    fast = CraneRollout(system, backend=backend)
    compile_s = fast.compile()
    numpy_path = CraneRollout(system, backend="numpy")
    threads = tuple(threads) if fast.backend == "numba" else (1,)
    q0, v0 = _initial_states(system, batch, seed)
    model, msys = _mujoco_model(payload=True)
    init = _mujoco_states(model, msys, q0, v0)
    for roll in (fast, numpy_path):  # warm up (the constants of this batch size, the pools)
        roll.rollout(q0, v0, dt=DT_S, steps=2, control=np.zeros(3))
    natives = {n: _NativeStepper(fast, q0, v0, n) for n in threads}
    slow = _NativeStepper(numpy_path, q0, v0) if fast.backend != "numpy" else None
    engines = {n: _MujocoStepper(model, msys, init, n) for n in threads}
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
    bmodel, bsys = _mujoco_model(payload=False)
    bq0, bv0 = q0[:bare_batch, :3], v0[:bare_batch, :3]
    b_native = _NativeStepper(bare, bq0, bv0)
    b_mj = _MujocoStepper(bmodel, bsys, _mujoco_states(bmodel, bsys, bq0, bv0), 1)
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


# ---------------------------------------------------------------------------- goal 3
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
    seconds = _median_time(once, repeats)
    return {
        "seconds": seconds,
        "realtime_factor": HYDRAULIC_DURATION_S / seconds,
        "integrator": str(run["integrator"]),
        "steps": int(run["steps"]),
        "rejected": int(run["rejected"]),
        "nfev": int(run["nfev"]),
        "njev": int(run["njev"]),
    }


# ---------------------------------------------------------------------------- all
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
    roll.run(q0, v0, dt=1e-3, duration_s=0.01)  # compile (or load from the kernel cache)
    compile_s = roll.compile_seconds - compile_s
    start = time.perf_counter()
    out = roll.run(q0, v0, dt=1e-3, duration_s=duration_s, stride=1000)
    total = time.perf_counter() - start
    # The compiled path against the reference path on the same tabulated motion, 1 s.
    table = MotionTable(s.vessel, 2.0)
    system.vessel = table
    ref = integrate(system, q0, v0, dt=1e-3, duration_s=1.0, controller=s.controller)
    check = VesselRollout(system, controller=HoldController()).run(q0, v0, dt=1e-3, duration_s=1.0)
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
            max(np.max(np.abs(check["q"] - ref["q"])), np.max(np.abs(check["v"] - ref["v"])))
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
        "from validate.stages.performance import _vessel_child\n"
        f"r = _vessel_child({float(hours) * 3600.0!r}, {int(seed)})\n"
        "r['one_core'] = one\n"
        "print(json.dumps(r))\n"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=root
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

    from ..sweep import batch_size, run_sweep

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

    from ..engines.fmu_export import VARIABLES, export_crane_fmu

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
    out = roll.rollout(q0, v0, dt=1e-3, steps=steps, control=u, record=False, threads=1)
    native_s = time.perf_counter() - start
    # The kernel the FMU's C is traced from (the crane on a vessel, here at rest; no efforts:
    # the per-step cost is the same).
    from bgcrane.offshore.vessel_rollout import VesselRollout

    from ..engines.fmu_export import fmu_system

    vessel = VesselRollout(fmu_system(), controller=None)
    vessel.run(q0, v0, dt=1e-3, duration_s=0.01)  # compile
    start = time.perf_counter()
    vessel.run(q0, v0, dt=1e-3, duration_s=steps * 1e-3, stride=steps)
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
    from ..report.html import Paragraph, Section, Table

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
            "M, C q̇, g of the crane (bgcrane.crane.rollout.crane_static_terms), "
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
