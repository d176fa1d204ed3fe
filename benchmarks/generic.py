"""Sections 1b and 2b of the benchmark: every model's generated kernels (the crane, UR5, the
7-joint Z1, the panda tree; the solo12 on a free flyer) through the public API, against
Pinocchio's per-call loop and batched C++ (:func:`bench_generic`) and ``mujoco.rollout`` on
MuJoCo's own import of the URDF (:func:`bench_generic_rollout`)."""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

from validate.engines.urdf_mujoco import rollout_model
from validate.stages.performance import DT_S, median_time

from . import REPO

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
    from validate.engines.pinocchio_backend import PinocchioModel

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
                t_ours.append(median_time(lambda ours=ours, a=args[name]: ours(*a), 3))
                t_peer.append(median_time(lambda name=name: peer_loop(name), 1))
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
                t_ours.append(median_time(lambda ours=ours, a=args[name]: ours(*a), 3))
                t_peer.append(
                    median_time(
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
            t_np = median_time(lambda call=call, a=args[name]: call(*a), 1)
            f["numpy_ns_per_config"] = t_np / batch * 1e9
            f["numpy_speedup"] = f["pinocchio_loop_ns_per_config"] / f["numpy_ns_per_config"]
        overhead = median_time(empty_loop, 3) / batch * 1e9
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
    # The goal's models are the (crane, UR5, a 7-joint arm, a tree); the free flyer's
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
        mj = rollout_model(model, DT_S, damping)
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
                return kern.rollout(
                    q0, v0, dt_s=DT_S, duration_s=steps * DT_S, u=tau, damping_n_m_s=damping
                )

            def theirs(datas=datas, mj=mj, states=states, tau=tau):
                return mj_rollout.rollout(
                    mj, datas, states, tau,
                    control_spec=int(mujoco.mjtState.mjSTATE_QFRC_APPLIED),
                )  # fmt: skip

            ours(), theirs()  # warm up (and compile)
            t_o, t_m = [], []
            for _ in range(repeats):
                t_o.append(median_time(ours, 1))
                t_m.append(median_time(theirs, 1))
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
