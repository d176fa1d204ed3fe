"""Closed kinematic loops, three ways: bgcrane's rigid constrained dynamics
(:mod:`bgcrane.rigid.loops`, read by :mod:`bgcrane.io.mjcf`) against Pinocchio's
``constraintDynamics`` and MuJoCo's soft equalities, on the same MJCF; and the IFToMM benchmark
problems against their references.

What each check can see:

* **readings**: the three readings of the file (bgcrane's, Pinocchio's parser's, MuJoCo's
  compiler's) at qpos = 0: joints, the mass each carries, the closures' anchors. An engine that
  drops a body, a site or a constraint, or places one elsewhere, shows here before any dynamics.
* **q̈ and Gᵀλ against Pinocchio** at random consistent states: the constrained equations, the
  exact γ = −Ġq̇ and the min-norm multipliers; Pinocchio shares only the file with bgcrane.
  They cannot see an error in the file itself (both read the same numbers).
* **MuJoCo's softness**: MuJoCo's equalities are springs; at a consistent state its
  acceleration differs from the rigid one by c (1 − d)/d with d its impedance (solimp). The
  check measures c at d = 0.999 and requires the error at d = 0.9999 (MuJoCo's largest) to have
  shrunk at that rate: the limit MuJoCo approaches is bgcrane's rigid solution.
* **trajectories against MuJoCo**: the bound is the softness extrapolated from two impedances
  (Richardson in s = (1 − d)/d) plus the integration error estimated by halving the step.
* **benchmarks**: each computation (bgcrane, Pinocchio's dynamics under the same RK4 and
  projection, MuJoCo) against the published reference value, within three times its own
  estimated error (step halving; MuJoCo also its softness), and that estimate within the
  precision the problem states. Where no reference is public the closed form or the three
  computations' agreement is what there is, and the report says so.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import linalg

from bgcrane.crane.cylinder_bodies import crane_cylinders_path
from bgcrane.errors import ModelFileError, NumericalError
from bgcrane.hydraulics.cylinder_study import cylinder_mass_study
from bgcrane.io.xmlfile import parse_xml_safely
from bgcrane.paths import data_dir
from bgcrane.rigid.loops import LoopModel

from ..engines.mujoco_loops import MJ_MAXIMP, MujocoLoops
from ..engines.pinocchio_loops import PinocchioLoops
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..results.model_run import CheckResult
from ..results.tolerances import tolerance

__all__ = [
    "BENCHMARKS_DIR",
    "Benchmark",
    "LoopTarget",
    "benchmark_names",
    "load_benchmark",
    "loop_target",
    "loops_stage",
]

#: The benchmark problems shipped in ``models/benchmarks`` (``validate --benchmark NAME``).
BENCHMARKS_DIR = data_dir() / "benchmarks"
#: The two impedances of the softness measurement: d₁ (c measured) and d₂ = MuJoCo's largest.
SOFT_D1 = 0.999
SOFT_D2 = MJ_MAXIMP
#: Random consistent states of the static comparison (at most; fewer with --samples).
LOOP_STATES = 24
#: A difference of the readings worth naming in the report (the check's bound is
#: validate.results.tolerances' ``loop_reading``).
READING_NOTE = 1e-12
#: The softness law: the error at d₂ may exceed c (1 − d₂)/d₂ (c measured at d₁) by this factor
#: (measured ratios 1.00-1.08 on a connect and a weld: c at d = 0.999 and 0.9999 differ by
#: 0.3 %, tests/test_loop_engines.py); a MuJoCo converging elsewhere gives ~10.
SOFTNESS_FACTOR = 2.0
#: Safety factor on the estimated errors of the trajectory and benchmark comparisons.
ESTIMATE_FACTOR = 3.0
#: Why the trajectory comparison's bound has its size (the report's reason).
TRAJECTORY_REASON = (
    "bgcrane (RK4, projection) against MuJoCo (RK4, solimp d = mjMAXIMP), largest joint "
    "difference [rad or m]. The bound at each instant is 3 × (MuJoCo's softness there, "
    "extrapolated from its runs at d = 0.999 and 0.9999 in s = (1 − d)/d, + MuJoCo's step "
    "error, twice its change when the step is halved (its equalities' springs are stiff for "
    "RK4: first order assumed), + bgcrane's RK4 error, from halving the step): what the two "
    "computations are expected to differ by."
)
#: Seconds of the rollout comparison for a file that is not a benchmark (``--duration``
#: overrides).
LOOP_DURATION_S = 1.0
#: Seconds of the crane's lift with cylinder bodies (the rollout comparison and the
#: cylinder-mass study's lift, RK4 at 10 ms there): the main job's share (~5 s of it).
CRANE_DURATION_S = 0.5


@dataclass(frozen=True)
class Benchmark:
    """A benchmark problem: the MJCF and its metadata (``models/benchmarks/NAME.toml``).

    Attributes:
        name: the file stem. path: the MJCF. title, source: what and whose.
        duration_s, timestep_s: the run. initial: the keyframe of the initial state.
        ctrl: constant motor controls. engine: MuJoCo's settings (solref, solimp) as written.
        references: the reference values (dicts of the TOML's ``[[reference]]``).
        meta: the whole TOML.
    """

    name: str
    path: Path
    title: str
    source: str
    duration_s: float
    timestep_s: float
    initial: str
    ctrl: np.ndarray
    references: tuple[dict, ...]
    meta: dict = field(default_factory=dict)


def benchmark_names() -> tuple[str, ...]:
    """The shipped benchmark problems, by name."""
    return tuple(sorted(p.stem for p in BENCHMARKS_DIR.glob("*.toml")))


def load_benchmark(name_or_path: str | Path) -> Benchmark:
    """A shipped benchmark by name, or a ``.toml`` beside its MJCF.

    Raises:
        ModelFileError: no such benchmark, or a TOML without the keys the stage reads.
    """
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = BENCHMARKS_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        raise ModelFileError(
            path, f"no such benchmark; the shipped ones: {', '.join(benchmark_names())}"
        )
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(path, f"not TOML: {exc}") from None
    for key in ("title", "source", "duration_s", "timestep_s"):
        if key not in meta:
            raise ModelFileError(path, "a benchmark needs this key", element=key)
    xml = path.with_suffix(".xml")
    engine = meta.get("engine", {})
    return Benchmark(
        name=path.stem,
        path=xml,
        title=str(meta["title"]),
        source=str(meta["source"]),
        duration_s=float(meta["duration_s"]),
        timestep_s=float(meta["timestep_s"]),
        initial=str(meta.get("initial", "")),
        ctrl=np.asarray(engine.get("ctrl", []), dtype=float),
        references=tuple(meta.get("reference", [])),
        meta=meta,
    )


@dataclass
class LoopTarget:
    """What the runner runs for an MJCF with loops (``validate --mjcf FILE`` alone, or
    ``--benchmark NAME``): a model without a URDF.

    Attributes:
        name: the report's name (the benchmark's, or the file's stem).
        mjcf: the file. loop: bgcrane's model of it. benchmark: its metadata, or None.
    """

    name: str
    mjcf: Path
    loop: LoopModel
    benchmark: Benchmark | None = None
    #: Constant motor controls of the rollouts instead of the keyframe's (the crane's lift).
    ctrl: np.ndarray | None = None
    #: No URDF: :class:`validate.results.model_run.ModelRun` records None.
    urdf_path: None = None
    #: The runner's marker: only the stages of an MJCF with loops apply.
    loops: bool = True
    floating: bool = False


def loop_target(mjcf: str | Path, benchmark: Benchmark | None = None) -> LoopTarget:
    """Read an MJCF (bgcrane's reader: bad input is a one-line ModelFileError) as a target."""
    path = Path(mjcf)
    return LoopTarget(
        name=benchmark.name if benchmark else path.stem,
        mjcf=path,
        loop=LoopModel.from_mjcf(path),
        benchmark=benchmark,
    )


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


# ---------------------------------------------------------------------------- readings


def _native_reading(lm: LoopModel) -> dict:
    """bgcrane's reading at qpos = 0 in the shape of the engines' (world axes)."""
    q0 = np.zeros(lm.n)
    kin = lm.model.kinematics(q0)
    joints = []
    for i, (jt, body) in enumerate(zip(lm.model.chain.joints, lm.model.chain.bodies, strict=True)):
        rot, pos = kin.rotation[0, i], kin.position[0, i]
        joints.append(
            {
                "name": jt.name,
                "axis": rot @ jt.axis,
                "anchor": pos,
                "mass": body.mass_kg,
                "com": pos + rot @ body.com_m,
                "inertia": rot @ body.inertia_com @ rot.T,
            }
        )

    def world(body, anchor):
        if body < 0:
            return anchor[:3, 3]
        return kin.position[0, body] + kin.rotation[0, body] @ anchor[:3, 3]

    closures = [
        {
            "kind": "connect" if c.kind == "point" else "weld",
            "anchor1": world(c.body1, c.anchor1),
            "anchor2": world(c.body2, c.anchor2),
        }
        for c in lm.closures
    ]
    return {"gravity": lm.model.gravity_m_s2, "joints": joints, "closures": closures}


def _compare_readings(native: dict, engines: list) -> tuple[float, list[str]]:
    """The largest difference between bgcrane's reading and each engine's, and what differs."""
    worst, notes = 0.0, []
    for reading in engines:
        eng = reading.engine

        def note(what, a, b, scale=1.0, _eng=eng):
            nonlocal worst
            d = float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))
            d /= max(scale, 1e-300)
            worst = max(worst, d)
            if d > READING_NOTE:
                notes.append(f"{_eng}: {what} differs by {d:.3g}")

        names = [j.name for j in reading.joints]
        if names != [j["name"] for j in native["joints"]]:
            notes.append(
                f"{eng}: joints {names} (bgcrane: {[j['name'] for j in native['joints']]})"
            )
            worst = 1.0  # a structural difference: all of it
            continue
        note("gravity", reading.gravity_m_s2, native["gravity"], 9.81)
        mass_scale = max(j["mass"] for j in native["joints"]) or 1.0
        for j, r in zip(native["joints"], reading.joints, strict=True):
            note(f"joint {j['name']} axis", r.axis_world, j["axis"])
            note(f"joint {j['name']} anchor", r.anchor_world_m, j["anchor"])
            note(f"joint {j['name']} mass", r.mass_kg, j["mass"], mass_scale)
            if j["mass"] > 0:
                note(f"joint {j['name']} centre of mass", r.com_world_m, j["com"])
                scale = float(np.max(np.abs(j["inertia"])))
                note(f"joint {j['name']} inertia", r.inertia_world_kg_m2, j["inertia"], scale)
        if len(reading.constraints) != len(native["closures"]):
            notes.append(
                f"{eng}: {len(reading.constraints)} constraints "
                f"(bgcrane: {len(native['closures'])})"
            )
            worst = 1.0  # a structural difference: all of it
            continue
        for k, (c, r) in enumerate(zip(native["closures"], reading.constraints, strict=True)):
            if c["kind"] != r.kind:
                notes.append(f"{eng}: constraint {k} is a {r.kind} (bgcrane: {c['kind']})")
                worst = 1.0  # a structural difference: all of it
            note(f"constraint {k} anchor 1", r.anchor1_world_m, c["anchor1"])
            note(f"constraint {k} anchor 2", r.anchor2_world_m, c["anchor2"])
    return worst, notes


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

    def acc(q, v):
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

    steps = round(duration_s / dt_s)
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    qs, vs = [q.copy()], [v.copy()]
    for k in range(1, steps + 1):
        k1q, k1v = v, acc(q, v)
        k2q, k2v = v + 0.5 * dt_s * k1v, acc(q + 0.5 * dt_s * k1q, v + 0.5 * dt_s * k1v)
        k3q, k3v = v + 0.5 * dt_s * k2v, acc(q + 0.5 * dt_s * k2q, v + 0.5 * dt_s * k2v)
        k4q, k4v = v + dt_s * k3v, acc(q + dt_s * k3q, v + dt_s * k3v)
        q = q + dt_s / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt_s / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        q, v = project(q, v)
        if k % record_every == 0 or k == steps:
            qs.append(q.copy())
            vs.append(v.copy())
    return np.array(qs), np.array(vs)


def _initial_state(target: LoopTarget):
    lm = target.loop
    keys = lm.description.keyframes
    name = target.benchmark.initial if target.benchmark else ""
    if name in keys:
        q0, v0, ctrl = keys[name]
    elif keys:
        q0, v0, ctrl = next(iter(keys.values()))
    else:
        q0, v0, ctrl = np.zeros(lm.n), np.zeros(lm.n), np.zeros(len(lm.motors))
    if target.benchmark is not None and target.benchmark.ctrl.size:
        ctrl = target.benchmark.ctrl
    if target.ctrl is not None:
        ctrl = target.ctrl
    return np.asarray(q0, float), np.asarray(v0, float), np.asarray(ctrl, float)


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
    native = lm.simulate(q0, v0, duration, dt, ctrl=drive, record_every=every)
    half = lm.simulate(q0, v0, duration, dt / 2, ctrl=drive, record_every=2 * every)
    try:  # the raw index-1 equations, for their drift: they may blow up at a singular position
        raw = lm.simulate(q0, v0, duration, dt, ctrl=drive, stabilisation="none",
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


# ---------------------------------------------------------------------------- the stage


def loops_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The loop checks of an MJCF with closures; on the shipped crane, of its variant with the
    cylinders as bodies (``models/mjcf/crane_cylinders.xml``), with the cylinder-mass study."""
    if getattr(model, "loops", False):
        target = model
    elif run.shipped and model.name == "crane":
        target = loop_target(crane_cylinders_path())
        target.name = "crane with cylinder bodies"
    else:
        return
    label = run.name if getattr(model, "loops", False) else f"{run.name}/cylinder bodies"
    lm = target.loop
    extras = _extras(target.mjcf)
    pl = PinocchioLoops(target.mjcf)
    mj = {d: MujocoLoops(target.mjcf, solimp_d=d) for d in (SOFT_D1, SOFT_D2)}
    data: dict = {
        "file": target.mjcf.name,
        "joints": list(lm.joint_names),
        "closures": [{"name": c.name, "kind": c.kind} for c in lm.closures],
        "constraint_rows": lm.m,
    }

    # 1. what each engine loaded
    reading_bound = tolerance("loop_reading").bound(run.shipped)
    dynamics_bound = tolerance("loop_dynamics").bound(run.shipped)
    worst, notes = _compare_readings(_native_reading(lm), [pl.loaded(), mj[SOFT_D2].loaded()])
    run.checks.append(
        CheckResult(
            f"{label}: engines read the same mechanism ({lm.n} joints, {len(lm.closures)} "
            "closures)",
            "loops",
            float(worst),
            reading_bound,
            tolerance("loop_reading").why,
            worst <= reading_bound,
            note="; ".join(notes[:3]),
        )
    )
    data["readings"] = {
        "worst": float(worst),
        "notes": notes,
        "engine_notes": list(pl.loaded().notes),
    }

    # 2. q̈ and Gᵀλ against Pinocchio, MuJoCo's softness, at random consistent states
    rng = np.random.default_rng(opts.seed)
    count = max(2, min(LOOP_STATES, opts.samples))
    around, _, _ = _initial_state(target)
    qs, vs = lm.random_consistent_states(rng, count, spread_rad=0.2, around=around)
    scale_tau = float(np.max(np.abs(lm.model.gravity_torque(qs[0])))) or 1.0
    err_a, err_f, err_soft = [], [], {SOFT_D1: [], SOFT_D2: []}
    ranks = set()
    for q, v in zip(qs, vs, strict=True):
        tau = rng.uniform(-scale_tau, scale_tau, lm.n)
        nd = lm.dynamics(q, v, tau)
        pd = pl.dynamics(q, v, tau + _pinocchio_force(pl, extras, q, v))
        ranks.add(nd.rank)
        a_scale = max(float(np.max(np.abs(pd.qdd))), 1e-300)
        f_scale = max(float(np.max(np.abs(pd.generalized_force))), scale_tau)
        err_a.append(float(np.max(np.abs(nd.qdd - pd.qdd))) / a_scale)
        err_f.append(float(np.max(np.abs(nd.generalized_force - pd.generalized_force))) / f_scale)
        for d in (SOFT_D1, SOFT_D2):
            qacc = mj[d].constraint_force(q, v, tau)[1]
            err_soft[d].append(float(np.max(np.abs(qacc - nd.qdd))) / a_scale)
    for what, errs, reason in (
        ("q̈", err_a, "relative to max |q̈|"),
        ("closure forces Gᵀλ", err_f, "relative to max |Gᵀλ| (or the gravity torque)"),
    ):
        run.checks.append(
            CheckResult(
                f"{label}: {what} vs Pinocchio ({count} consistent states)",
                "loops",
                max(errs),
                dynamics_bound,
                "bgcrane.rigid.loops (Cholesky/SVD of the index-1 KKT, exact γ, min-norm λ) "
                "against "
                "Pinocchio's constraintDynamics (proximal, μ = 1e-10) at states assembled by "
                f"Newton, random efforts, {reason}. " + tolerance("loop_dynamics").why,
                max(errs) <= dynamics_bound,
                samples=np.array(errs),
            )
        )
    s1, s2 = (1 - SOFT_D1) / SOFT_D1, (1 - SOFT_D2) / SOFT_D2
    c1 = max(err_soft[SOFT_D1]) / s1
    e2 = max(err_soft[SOFT_D2])
    bound = SOFTNESS_FACTOR * c1 * s2
    if lm.m == 0:  # a tree: no equality, nothing soft; MuJoCo's qacc is the same dynamics
        run.checks.append(
            CheckResult(
                f"{label}: q̈ vs MuJoCo (no closures, {count} states)",
                "loops",
                e2,
                dynamics_bound,
                "A benchmark without loops: MuJoCo's qacc against bgcrane's q̈ at random "
                "states, relative. " + tolerance("loop_dynamics").why,
                e2 <= dynamics_bound,
            )
        )
    else:
        run.checks.append(
            CheckResult(
                f"{label}: MuJoCo reaches the rigid q̈ as its equalities stiffen",
                "loops",
                e2,
                bound,
                f"MuJoCo's equalities are soft: at a consistent state its qacc differs from the "
                f"rigid one by c (1 − d)/d. Measured c = {c1:.3g} at d = {SOFT_D1} (error "
                f"{max(err_soft[SOFT_D1]):.3g}); at d = {SOFT_D2} (mjMAXIMP) the error must be "
                f"at most {SOFTNESS_FACTOR:g} c (1 − d)/d: MuJoCo then converges to bgcrane's "
                "rigid solution at the rate of its softness (a different mechanism would not).",
                e2 <= bound,
            )
        )
    data["states"] = {
        "count": count,
        "ranks": sorted(ranks),
        "qdd_vs_pinocchio": max(err_a),
        "force_vs_pinocchio": max(err_f),
        "mujoco_qacc": {str(d): max(e) for d, e in err_soft.items()},
        "softness_c": c1,
    }

    # 3. rollouts (the crane: first its cylinder-mass study, whose lift efforts it replays)
    if not getattr(model, "loops", False):
        data["cylinder_study"], target.ctrl = _cylinder_study(run, label)
    ro = _rollouts(target, opts, extras)
    native, half, raw = ro["native"], ro["half"], ro["raw"]
    if isinstance(raw, NumericalError):
        raw_text = f"the raw index-1 equations fail: {raw}"
        drift_none = None
    else:
        drift_none = float(np.max(raw.residual_m))
        raw_text = f"without stabilisation the same run drifts to {drift_none:.3g} (RK4's error)"
    m1, m2, mh = ro["mujoco"][SOFT_D1], ro["mujoco"][SOFT_D2], ro["mujoco"]["half"]
    k = min(len(native.q), len(half.q), len(m1.qpos), len(m2.qpos), len(mh.qpos))
    integ = np.max(np.abs(native.q[:k] - half.q[:k]), axis=1) * 16 / 15
    soft = np.max(_softness_estimate(m1.qpos[:k], m2.qpos[:k]), axis=1)
    mj_step = 2 * np.max(np.abs(m2.qpos[:k] - mh.qpos[:k]), axis=1)
    diff = np.max(np.abs(native.q[:k] - m2.qpos[:k]), axis=1)
    bound_t = ESTIMATE_FACTOR * (soft + mj_step + integ) + 1e-12
    ro["compared"] = (native.t_s[:k], diff, bound_t)
    ok = bool(np.all(diff <= bound_t))
    worst_i = int(np.argmax(diff / bound_t))
    singular = target.benchmark.meta.get("singular_positions") if target.benchmark else None
    if singular:  # reported, not judged: the report says why
        data["trajectory_not_judged"] = (
            f"The trajectories differ by up to {np.max(diff):.3g} (the estimates' bound "
            f"{bound_t[worst_i]:.3g} at t = {native.t_s[worst_i]:.3g} s), not judged: {singular}; "
            "there the constrained accelerations are ill-conditioned, and the difference "
            "between two computations is not bounded by their step or softness estimates."
        )
    else:
        run.checks.append(
            CheckResult(
                f"{label}: trajectory vs MuJoCo ({ro['duration_s']:g} s at {ro['dt_s']:g} s)",
                "loops",
                float(np.max(diff)),
                float(bound_t[worst_i]) if not ok else float(np.max(bound_t)),
                TRAJECTORY_REASON,
                ok,
                note=f"worst at t = {native.t_s[worst_i]:.3g} s" if not ok else "",
            )
        )
    run.checks.append(
        CheckResult(
            f"{label}: closures held by the projection ({ro['duration_s']:g} s)",
            "loops",
            float(np.max(native.residual_m)),
            1e-10,
            "max |Φ| of bgcrane's rollout with projection (Newton to 1e-13 after each step) "
            "[m or rad]; bound 1e-10, round-off of the assembly on metre-sized mechanisms. "
            f"{raw_text[0].upper() + raw_text[1:]}; MuJoCo's equalities (d = {SOFT_D2}) open by "
            f"{np.max(m2.violation):.3g}.",
            bool(np.max(native.residual_m) <= 1e-10),
        )
    )
    e_native = native.energy_j - native.work_j
    data["rollout"] = {
        "duration_s": ro["duration_s"],
        "dt_s": ro["dt_s"],
        "max_difference": float(np.max(diff)),
        "bound": float(np.max(bound_t)),
        "softness_estimate": float(np.max(soft)),
        "integration_estimate": float(np.max(integ)),
        "mujoco_step_estimate": float(np.max(mj_step)),
        "drift_projection": float(np.max(native.residual_m)),
        "drift_none": drift_none,
        "drift_none_note": "" if drift_none is not None else raw_text,
        "mujoco_violation": {
            str(SOFT_D1): float(np.max(m1.violation)),
            str(SOFT_D2): float(np.max(m2.violation)),
        },
        "energy_change_native_j": float(np.ptp(e_native)),
        "energy_change_mujoco_j": float(np.ptp(m2.energy_j - _work(m2.t_s, m2.qvel, ro["tau"]))),
    }
    if target.benchmark is not None:
        data["benchmark"] = _benchmark_checks(run, label, target, ro)
    run.data["loops"] = data
    run.sections.append(_section(run, label, target, data, ro, fig_dir, opts))


def _value(lm: LoopModel, ref: dict, t_index: int, q: np.ndarray, v: np.ndarray) -> float:
    """A reference's quantity from a recorded state: a joint's position (plus the file's
    offset) or rate, or a site's position or velocity component. Sites are placed by bgcrane's
    kinematics for every engine's q (the readings check holds the three geometries equal)."""
    of = ref["of"]
    i = int(ref.get("index", 0))
    if of == "qpos":
        return float(q[t_index, i] + float(ref.get("offset", 0.0)))
    if of == "qvel":
        return float(v[t_index, i])
    if of in ("site_pos", "site_vel"):
        site, c = str(ref["site"]), int(ref["component"])
        if of == "site_pos":
            return float(lm.model.frame_position(q[t_index], site)[c])
        return float((lm.model.point_jacobian(q[t_index], site) @ v[t_index])[c])
    raise ModelFileError(
        "benchmark", "a reference's 'of' must be qpos, qvel, site_pos or site_vel", value=of
    )


def _kind_scale(bench: Benchmark, ref: dict) -> float:
    """The largest |value| among the references of the same kind (``of``) at the same time:
    the scale of the reference's own error (the Bari test set's mixed error measure)."""
    return max(
        abs(float(r["value"]))
        for r in bench.references
        if r.get("of") == ref.get("of") and r["time_s"] == ref["time_s"]
    )


def _benchmark_checks(run, label: str, target: LoopTarget, ro: dict) -> dict:
    """Each reference value against bgcrane, Pinocchio and MuJoCo at its time."""
    bench = target.benchmark
    lm = target.loop
    native, half = ro["native"], ro["half"]
    pq, pv = ro["pinocchio"]
    m1, m2, mh = ro["mujoco"][SOFT_D1], ro["mujoco"][SOFT_D2], ro["mujoco"]["half"]
    rows = []
    for ref in bench.references:
        if "of" not in ref:
            continue
        t = float(ref["time_s"])
        j = int(np.argmin(np.abs(native.t_s - t)))
        if abs(native.t_s[j] - t) > 0.5 * ro["dt_s"]:
            continue  # not reached in this run (a --duration shorter than the benchmark's)
        value = float(ref["value"])
        computed = {
            "bgcrane": (_value(lm, ref, j, native.q, native.v), _value(lm, ref, j, half.q, half.v)),
            "Pinocchio": (_value(lm, ref, j, pq, pv), None),
        }
        mj2, mj1 = _value(lm, ref, j, m2.qpos, m2.qvel), _value(lm, ref, j, m1.qpos, m1.qvel)
        mjh = _value(lm, ref, j, mh.qpos, mh.qvel)
        s1, s2 = (1 - SOFT_D1) / SOFT_D1, (1 - SOFT_D2) / SOFT_D2
        mj_est = abs(mj1 - mj2) * s2 / (s1 - s2) + 2 * abs(mj2 - mjh)
        precision = ref.get("precision_abs")  # the problem's stated precision, or None
        floor = (
            4 * math.ulp(value)
            + float(ref.get("reference_error_abs", 0.0))
            + float(bench.meta.get("reference_rel", 0.0)) * _kind_scale(bench, ref)
        )
        row = {
            "quantity": ref.get("quantity", ref["of"]),
            "time_s": t,
            "reference": value,
            "published": bool(ref.get("published", True)),
            "precision_abs": precision,
            "computed": {},
        }
        native_est = abs(computed["bgcrane"][0] - computed["bgcrane"][1]) * 16 / 15
        for engine, (x, _) in [*computed.items(), ("MuJoCo", (mj2, None))]:
            est = mj_est if engine == "MuJoCo" else native_est
            err = abs(x - value)
            row["computed"][engine] = {"value": x, "error": err, "estimate": est}
            if not ref.get("checked", True):
                continue  # shown beside the others, not judged (the TOML says why)
            if precision is not None:  # the problem's own criterion
                bound = float(precision) + floor
                reason = (
                    f"|computed − reference| within the precision the problem states "
                    f"({precision:g}: {ref.get('precision', '')[:160]}); the computation's own "
                    f"estimated error, {est:.2g}, is reported beside it."
                )
            else:  # no stated precision: the computation's own estimated error
                bound = ESTIMATE_FACTOR * est + floor
                reason = (
                    f"|computed − reference| within {ESTIMATE_FACTOR:g} × the computation's "
                    "own estimated error (bgcrane's step halving, which is Pinocchio's too "
                    "under the same RK4; MuJoCo: its own halving and its softness, extrapolated "
                    "in (1 − d)/d) plus the reference's own error (the TOML's reference_rel of "
                    "the largest value of its kind, with its reason)."
                )
            run.checks.append(
                CheckResult(
                    f"{label}: {engine} {row['quantity'].split(' =')[0]} at t = {t:g} s vs "
                    f"{'reference' if row['published'] else 'closed form'}",
                    "benchmark",
                    err,
                    bound,
                    reason + f" Reference: {ref.get('source', bench.source)[:120]}",
                    err <= bound,
                )
            )
        rows.append(row)
    return {"name": bench.name, "title": bench.title, "source": bench.source, "rows": rows}


def _cylinder_study(run, label: str) -> tuple[dict, np.ndarray]:
    """The seed's massless cylinders (MTF) as the limit of the cylinder bodies, measured;
    returns its JSON and the lift's efforts (slew torque, cylinder forces: the file's motors'
    order) for the rollout comparison."""
    study = cylinder_mass_study(duration_s=CRANE_DURATION_S, dt_s=1e-2)
    errors = study.errors()
    orders = study.orders()
    scales = [r.mass_scale for r in study.rows]
    zero = scales.index(0.0) if 0.0 in scales else None
    worst_zero = max(float(e[zero]) for e in errors.values()) if zero is not None else math.nan
    run.checks.append(
        CheckResult(
            f"{label}: massless cylinders give the seed's MTF model",
            "loops",
            worst_zero,
            1e-9,
            "The loop model with the barrels' and rods' masses × 0 against the crane with "
            "massless cylinders as modulated transformers (τ = Tᵀ F, seed section 6): holding "
            "and moving forces, frequencies, a 0.5 s lift (relative, rad, m). The same "
            "mechanism by two routes: round-off (bound 1e-9).",
            worst_zero <= 1e-9,
        )
    )
    order_min = min(orders.values())
    run.checks.append(
        CheckResult(
            f"{label}: the MTF limit is reached at first order in the mass",
            "loops",
            abs(order_min - 1.0),
            0.1,
            "The observed order p of every difference (error ∝ s^p between the two smallest "
            "mass scales) must be 1 ± 0.1: the cylinders' inertia enters the equations "
            "linearly, so the reduction's error is O(s).",
            abs(order_min - 1.0) <= 0.1,
            note=", ".join(f"{k} {v:.3f}" for k, v in orders.items()),
        )
    )
    real = scales.index(1.0) if 1.0 in scales else 0
    r1, m = study.rows[real], study.mtf
    return {
        "scales": scales,
        "errors": {k: [float(x) for x in v] for k, v in errors.items()},
        "orders": orders,
        "holding_force_n": {
            "mtf": [float(x) for x in m.holding_u[1:]],
            "bodies": [float(x) for x in r1.holding_u[1:]],
        },
        "moving_force_n": {
            "mtf": [float(x) for x in m.moving_u[1:]],
            "bodies": [float(x) for x in r1.moving_u[1:]],
        },
        "frequencies_hz": {
            "mtf": [float(x) for x in m.frequencies_hz],
            "bodies": [float(x) for x in r1.frequencies_hz],
        },
        "lift_duration_s": float(study.t_s[-1]),
    }, np.asarray(study.lift_u, dtype=float)


# ---------------------------------------------------------------------------- the report


def _section(run, label, target, data, ro, fig_dir, opts) -> Section:
    lm = target.loop
    st = data["states"]
    rl = data["rollout"]
    blocks: list = [
        Paragraph(
            f"{target.mjcf.name}: a tree of {lm.n} joints closed by {len(lm.closures)} "
            f"closures ({lm.m} equations, rank {', '.join(map(str, st['ranks']))}: "
            f"{lm.m - max(st['ranks'])} redundant, e.g. a planar loop's out-of-plane rows). "
            "bgcrane solves the constrained Lagrange equations at index 1 (M q̈ + h = τ + Gᵀλ, "
            "G q̈ = −Ġq̇, minimum-norm λ) and integrates them by RK4 with a projection after "
            "each step (Newton on Φ, then q̇ onto G q̇ = 0). Pinocchio solves the same rigid "
            "equations (constraintDynamics); MuJoCo's equalities are soft (solref, solimp), "
            "so its error against a rigid solution is measured, not assumed away."
        ),
        Paragraph(
            "What these checks cannot see: an error in the file's own numbers (all three read "
            "the same file: the inertia check judges those), nor a mechanism that is wrong but "
            "consistent (a benchmark's reference or closed form is the independent evidence)."
        ),
    ]
    if target.ctrl is not None:
        blocks.append(
            Paragraph(
                "The rollout compared: from home at rest, no slew torque, each cylinder pushing "
                "1.02 × the force that holds the seed's massless-cylinder crane ("
                + ", ".join(f"{u / 1e3:.1f} kN" for u in target.ctrl[1:])
                + "): the forces that lift the seed's model, applied to the crane with "
                "cylinder bodies."
            )
        )
    for note_ in data["readings"]["engine_notes"]:
        blocks.append(Paragraph(f"Pinocchio adapter: {note_}", "note"))
    blocks.append(
        Table(
            ["comparison", "largest difference", "what it shows"],
            [
                [
                    "readings (3 engines)",
                    f"{data['readings']['worst']:.2e}",
                    "joints, masses, closures' anchors at qpos = 0",
                ],
                [
                    f"q̈ vs Pinocchio ({st['count']} states)",
                    f"{st['qdd_vs_pinocchio']:.2e}",
                    "relative; the same rigid equations",
                ],
                [
                    "Gᵀλ vs Pinocchio",
                    f"{st['force_vs_pinocchio']:.2e}",
                    "closure forces in joint space (frame- and redundancy-free)",
                ],
                *[
                    [f"MuJoCo qacc, solimp d = {d}", f"{e:.2e}", "relative; its softness"]
                    for d, e in st["mujoco_qacc"].items()
                ],
                ["softness constant c", f"{st['softness_c']:.3g}", "error ≈ c (1 − d)/d"],
                [
                    f"trajectory vs MuJoCo ({rl['duration_s']:g} s)",
                    f"{rl['max_difference']:.2e}",
                    f"bound {rl['bound']:.2e} (softness {rl['softness_estimate']:.1e}, RK4 "
                    f"{rl['integration_estimate']:.1e})",
                ],
                ["drift |Φ|, projection", f"{rl['drift_projection']:.2e}", "bgcrane, held"],
                [
                    "drift |Φ|, no stabilisation",
                    "failed" if rl["drift_none"] is None else f"{rl['drift_none']:.2e}",
                    rl["drift_none_note"] or "bgcrane, the raw index-1 equations",
                ],
                *[
                    [f"MuJoCo |efc_pos|, d = {d}", f"{e:.2e}", "its equalities opening"]
                    for d, e in rl["mujoco_violation"].items()
                ],
                [
                    "energy − work change",
                    f"{rl['energy_change_native_j']:.2e} J",
                    f"bgcrane; MuJoCo {rl['energy_change_mujoco_j']:.2e} J",
                ],
            ],
        )
    )
    if "trajectory_not_judged" in data:
        blocks.append(Paragraph(data["trajectory_not_judged"], "warn"))
    bench = data.get("benchmark")
    if bench is not None:
        blocks.append(Paragraph(f"{bench['title']}. Source: {bench['source']}"))
        rows = []
        for r in bench["rows"]:
            cells = [
                r["quantity"],
                f"{r['time_s']:g}",
                f"{r['reference']:.16g}" + ("" if r["published"] else " (closed form)"),
            ]
            for eng in ("bgcrane", "Pinocchio", "MuJoCo"):
                c = r["computed"][eng]
                cells.append(f"{c['value']:.12g} (err {c['error']:.1e}, est {c['estimate']:.1e})")
            rows.append(cells)
        blocks.append(
            Table(
                [
                    "quantity",
                    "t [s]",
                    "reference",
                    "bgcrane",
                    "Pinocchio (harness RK4)",
                    "MuJoCo (d = 0.9999)",
                ],
                rows,
                caption="Each computation's value, its error against the reference and its own "
                "estimated error (step halving; MuJoCo also its softness).",
            )
        )
        if not any(r["published"] for r in bench["rows"]):
            blocks.append(
                Paragraph(
                    "No published reference time history of this problem is public here: the "
                    "values above are the exact closed form of the motion (where one exists) or "
                    "only the three computations' agreement.",
                    "warn",
                )
            )
    study = data.get("cylinder_study")
    if study is not None:
        err = study["errors"]
        rows = [
            [f"{s:g}"] + [f"{err[k][i]:.2e}" for k in err] for i, s in enumerate(study["scales"])
        ]
        blocks.append(
            Paragraph(
                "The seed models the cylinders as massless modulated transformers (section 6). "
                "Here they are barrel and rod bodies (models/crane_equipment.toml: steel "
                "sized on the bores and strokes), pinned at both ends: the error of the seed's "
                "reduction is the difference below, with the cylinders' masses × s."
            )
        )
        blocks.append(
            Table(
                ["mass scale s", *err.keys()],
                rows,
                caption="Relative differences against the MTF model (lift: rad, m).",
            )
        )
        h, mv, fr = study["holding_force_n"], study["moving_force_n"], study["frequencies_hz"]
        blocks.append(
            Table(
                ["quantity", "massless (seed)", "steel cylinders"],
                [
                    [
                        "holding forces [kN]",
                        " / ".join(f"{x / 1e3:.1f}" for x in h["mtf"]),
                        " / ".join(f"{x / 1e3:.1f}" for x in h["bodies"]),
                    ],
                    [
                        "moving forces [kN]",
                        " / ".join(f"{x / 1e3:.1f}" for x in mv["mtf"]),
                        " / ".join(f"{x / 1e3:.1f}" for x in mv["bodies"]),
                    ],
                    [
                        "natural frequencies [Hz]",
                        " / ".join(f"{x:.3f}" for x in fr["mtf"]),
                        " / ".join(f"{x:.3f}" for x in fr["bodies"]),
                    ],
                ],
                caption="What the cylinders' real masses change (boom / jib cylinder; "
                "luff / knuckle modes on the shut oil columns).",
            )
        )
    if fig_dir is not None and opts.figures:
        name = _figure(run, label, target, ro, fig_dir)
        blocks.append(
            Figure(
                name,
                "Top: joints, bgcrane (lines) and MuJoCo at d = 0.9999 (dots). Middle: their "
                "largest difference against the bound (softness + integration). Bottom: the "
                "closures' violation: bgcrane with projection and without stabilisation, MuJoCo.",
                alt=f"{label}: loop rollouts",
            )
        )
    return Section(f"{run.name}-loops", f"{label}: closed loops", blocks)


def _figure(run, label, target, ro, fig_dir: Path) -> str:

    pyplot = plt()
    native, raw, m2 = ro["native"], ro["raw"], ro["mujoco"][SOFT_D2]
    half = ro["half"]
    k = min(len(native.q), len(m2.qpos), len(half.q))
    t = native.t_s[:k]
    fig, axs = pyplot.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i in range(min(3, target.loop.n)):
        (line,) = axs[0].plot(t, native.q[:k, i], label=target.loop.joint_names[i])
        axs[0].plot(t, m2.qpos[:k, i], ".", color=line.get_color(), ms=3)
    axs[0].set_ylabel("q [rad or m]")
    axs[0].legend(fontsize=8)
    tc, diff, bound = ro["compared"]
    axs[1].semilogy(tc, np.maximum(diff, 1e-17), label="|bgcrane − MuJoCo|")
    axs[1].semilogy(tc, bound, "--", label="bound")
    axs[1].set_ylabel("largest joint difference")
    axs[1].legend(fontsize=8)
    axs[2].semilogy(t, np.maximum(native.residual_m[:k], 1e-17), label="bgcrane, projection")
    if not isinstance(raw, NumericalError):
        kr = min(k, len(raw.residual_m))
        axs[2].semilogy(t[:kr], np.maximum(raw.residual_m[:kr], 1e-17), label="bgcrane, none")
    axs[2].semilogy(t, np.maximum(m2.violation[:k], 1e-17), label="MuJoCo d = 0.9999")
    axs[2].set_ylabel("max |Φ| [m or rad]")
    axs[2].set_xlabel("t [s]")
    axs[2].legend(fontsize=8)
    fig.suptitle(label)
    name = f"loops_{slug(label)}.png"
    save(fig, fig_dir / name)
    return name
