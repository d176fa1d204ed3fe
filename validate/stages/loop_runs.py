"""The engines' runs of a loop case for the loops stage: bgcrane's rollouts (RK4 with
projection, at dt and dt/2, and without stabilisation), MuJoCo's at two impedances and at dt/2,
Pinocchio's q̈ under the harness's RK4 and projection (with the springs and motors the harness
reads from the file itself, which Pinocchio does not), and the error estimates the comparisons
are judged by (step halving, softness by Richardson in (1 − d)/d, the work of the efforts)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import linalg

from bgcrane.errors import NumericalError
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.numerics.integrators import rk4_stages, step_count
from bgcrane.rigid.loops import LoopModel

from ..engines.mujoco_loops import MJ_MAXIMP, MujocoLoops
from ..engines.pinocchio_loops import PinocchioLoops
from .loop_cases import LoopTarget, _initial_state

#: The two impedances of the softness measurement: d₁ (c measured) and d₂ = MuJoCo's largest.
SOFT_D1 = 0.999
SOFT_D2 = MJ_MAXIMP
#: Safety factor on the estimated errors of the trajectory and benchmark comparisons.
ESTIMATE_FACTOR = 3.0
#: Seconds of the rollout comparison for a file that is not a benchmark (``--duration``
#: overrides).
LOOP_DURATION_S = 1.0
#: Seconds of the crane's lift with cylinder bodies (the rollout comparison and the
#: cylinder-mass study's lift, RK4 at 10 ms there): the main job's share (~5 s of it).
CRANE_DURATION_S = 0.5


# ---------------------------------------------------------------------------- the file's extras


@dataclass(frozen=True)
class _Extras:
    """What the harness reads of the file itself for Pinocchio (which reads no tendon and no
    actuator): the springs by site name, the motors by joint name."""

    springs: tuple[tuple[str, str, float, float, float], ...]  # site1, site2, k, l0, c
    motors: tuple[tuple[str, float], ...]  # joint, gear


def _extras(path: Path) -> _Extras:
    root, _ = parse_xml_safely(path, kind="MJCF")
    springs, motors = [], []
    for sp in root.iter("spatial"):
        sites = [s.get("site") for s in sp if isinstance(s.tag, str) and s.tag == "site"]
        k, c = float(sp.get("stiffness", "0")), float(sp.get("damping", "0"))
        if len(sites) == 2 and (k or c):
            springs.append((sites[0], sites[1], k, float(sp.get("springlength").split()[0]), c))
    for act in root.iter("actuator"):
        for el in act:
            if isinstance(el.tag, str) and el.tag == "motor":
                motors.append((el.get("joint"), float((el.get("gear") or "1").split()[0])))
    return _Extras(tuple(springs), tuple(motors))


# ---------------------------------------------------------------------------- rollouts


def _efforts(lm: LoopModel, extras: _Extras, ctrl: np.ndarray) -> np.ndarray:
    """The joint efforts of constant motor controls, from the file's actuators as the harness
    reads them (for Pinocchio, which reads none) [N m or N], shape (n,)."""
    tau = np.zeros(lm.n)
    index = {name: i for i, name in enumerate(lm.joint_names)}
    for (joint, gear), u in zip(extras.motors, ctrl, strict=False):
        tau[index[joint]] += gear * u
    return tau


def _pinocchio_force(pl: PinocchioLoops, extras: _Extras, q, v) -> np.ndarray:
    tau = np.zeros(pl.n)
    for s1, s2, k, l0, c in extras.springs:
        tau += pl.spring_torque(q, v, s1, s2, k, l0, c)
    return tau


def _min_norm(g: np.ndarray, r: np.ndarray) -> np.ndarray:
    """G⁺ r on Pinocchio's Jacobian: Gₗᵀ (Gₗ Gₗᵀ)⁻¹ rₗ on its rows that do not vanish when
    that is well conditioned (LAPACK's estimate), else numpy's least squares (a redundant set,
    a singular position)."""
    norms = np.max(np.abs(g), axis=1)
    live = norms > 1e-9 * max(float(norms.max()), 1e-300)
    gl = g[live]
    a = gl @ gl.T
    try:
        low = np.linalg.cholesky(a)
        rcond = linalg.lapack.dpocon(low, float(np.abs(a).sum(axis=0).max()), uplo="L")[0]
        if rcond > 1e-12:  # bgcrane.rigid.loops.KKT_RCOND_MIN's reasoning
            return gl.T @ np.linalg.solve(low.T, np.linalg.solve(low, r[live]))
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(g, r, rcond=None)[0]


def _pinocchio_rollout(pl, extras, q0, v0, tau, duration_s, dt_s, record_every):
    """Pinocchio's rigid dynamics under the harness's RK4 with the same projection as
    bgcrane's (Newton on Pinocchio's own constraint residual and Jacobian): Pinocchio has no
    integrator of constrained motion; this is its q̈ integrated. Returns (q, v) per record."""

    def acc(q, v, _t_s):
        return pl.dynamics(q, v, tau + _pinocchio_force(pl, extras, q, v)).qdd

    def project(q, v):
        if pl.m == 0:
            return q, v
        for _ in range(30):
            phi = pl.constraint_residual(q)
            if np.max(np.abs(phi)) < 1e-13:
                break
            q = q - _min_norm(pl.constraint_jacobian(q), phi)
        g = pl.constraint_jacobian(q)
        return q, v - _min_norm(g, g @ v)

    steps = step_count(duration_s, dt_s)
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    qs, vs = [q.copy()], [v.copy()]
    for k in range(1, steps + 1):
        q, v = project(*rk4_stages(acc, q, v, dt_s))
        if k % record_every == 0 or k == steps:
            qs.append(q.copy())
            vs.append(v.copy())
    return np.array(qs), np.array(vs)


def _rollouts(target: LoopTarget, opts, extras: _Extras) -> dict:
    """bgcrane at dt and dt/2, MuJoCo at d₁ and d₂ (dt), Pinocchio (benchmarks) at dt and
    dt/2, recorded at the same times."""
    lm = target.loop
    bench = target.benchmark
    default = CRANE_DURATION_S if target.ctrl is not None else LOOP_DURATION_S
    duration = opts.duration_s or (bench.duration_s if bench else default)
    dt = bench.timestep_s if bench else lm.description.timestep_s
    steps = round(duration / dt)
    records = 200 if steps >= 200 else steps
    every = max(1, steps // max(records, 1))
    q0, v0, ctrl = _initial_state(target)
    # bgcrane drives its motors as it read them; Pinocchio (which reads no actuator) and the
    # work of MuJoCo's run take the efforts the harness reads from the file itself.
    tau = _efforts(lm, extras, ctrl) if ctrl.size else np.zeros(lm.n)
    drive = ctrl if ctrl.size else None
    native = lm.simulate(q0, v0, dt_s=dt, duration_s=duration, ctrl=drive, record_every=every)
    half = lm.simulate(q0, v0, dt_s=dt / 2, duration_s=duration, ctrl=drive, record_every=2 * every)
    try:  # the raw index-1 equations, for their drift: they may blow up at a singular position
        raw = lm.simulate(q0, v0, dt_s=dt, duration_s=duration, ctrl=drive, stabilisation="none",
                          record_every=every)  # fmt: skip
    except NumericalError as exc:
        raw = exc
    mj: dict = {}
    for d in (SOFT_D1, SOFT_D2):
        mj[d] = MujocoLoops(target.mjcf, solimp_d=d).rollout(
            q0,
            v0,
            duration,
            timestep_s=dt,
            ctrl=ctrl if ctrl.size else None,
            record_every=every,
        )
    # MuJoCo's own step error: its equalities are springs with a time constant of a few steps
    # (solref), stiff for RK4 at the file's step, so its error is estimated by halving it too.
    mj["half"] = MujocoLoops(target.mjcf, solimp_d=SOFT_D2).rollout(
        q0,
        v0,
        duration,
        timestep_s=dt / 2,
        ctrl=ctrl if ctrl.size else None,
        record_every=2 * every,
    )
    out = {
        "duration_s": duration,
        "dt_s": dt,
        "native": native,
        "half": half,
        "raw": raw,
        "mujoco": mj,
        "tau": tau,
        "q0": q0,
        "v0": v0,
    }
    if bench is not None:
        pl = PinocchioLoops(target.mjcf)
        # One run: under the same RK4 and projection as bgcrane's, Pinocchio's step error is
        # bgcrane's (their q̈ agree to round-off at every state compared), so bgcrane's halving
        # estimates both; a Pinocchio that differed would land outside it.
        out["pinocchio"] = _pinocchio_rollout(pl, extras, q0, v0, tau, duration, dt, every)
    return out


def _work(t_s: np.ndarray, qvel: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The work of constant joint efforts along a recorded run [J] (trapezoidal), shape (k,)."""
    power = qvel @ tau
    steps = 0.5 * (power[1:] + power[:-1]) * np.diff(t_s)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _softness_estimate(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """The softness error left at d₂, by Richardson in s = (1 − d)/d: the error is c s, so
    x(d₂) − x(rigid) ≈ (x(d₁) − x(d₂)) s₂ / (s₁ − s₂)."""
    s1, s2 = (1 - SOFT_D1) / SOFT_D1, (1 - SOFT_D2) / SOFT_D2
    return np.abs(x1 - x2) * s2 / (s1 - s2)
