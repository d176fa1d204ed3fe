"""Cross-check someone else's FMU against the engines (``validate --fmu FILE --map MAP.toml``).

The map (TOML, README "Checking someone else's FMU") says which of the FMU's variables are each
joint's angle, rate and effort, which inputs to drive and how, which parameters to set, and,
where the FMU exposes them, its mass matrix, Coriolis terms and IC-field effort. The robot file
(URDF, and MJCF for MuJoCo) is the same machine, written independently.

What is compared:

* **Dynamics at the FMU's own states** (every recorded state): its mass matrix against
  Pinocchio's ``crba``, its Coriolis term against ``computeCoriolisMatrix`` in the FMU's form
  (``momentum``: ṗ = C q̇ − G + τ, the 20-sim IC-field's, so C q̇ = ∂T/∂q = C_pinᵀ q̇;
  ``velocity``: M q̈ + C q̇ + g = τ, Pinocchio's own), and its IC-field effort ∂L/∂q against
  C_pinᵀ q̇ − g. Round-off, like the static checks.
* **Trajectories**: Pinocchio (ABA, RK4) and MuJoCo (RK4) are driven open loop with the joint
  efforts the FMU applied (read at each communication point, the mean of a step's two ends
  held over the step) from the FMU's initial state. The FMU's internals (its integrator, when
  it samples its inputs) are unknown, so the tolerance is not a guess: the whole comparison
  runs at the communication step h and at h/2, and the error must shrink as a sampling error
  does: ``e(h/2) ≤ 2 |e(h) − e(h/2)|`` (twice Richardson's estimate of e(h/2) for a first-order
  error). A model difference (a wrong inertia, a wrong axis) does not shrink and fails.
* **Energy**: T + V from Pinocchio at the FMU's states against the work of the joint efforts
  (actuators and the FMU's own joint friction and springs), with the same convergence test.
* **Port power**: a power bond's e·f at the FMU's ports against the power its actuator efforts
  deliver to the joints, instant by instant: equal to round-off for a power-conserving
  transmission.

An FMU is code: it runs in a child process (:mod:`validate.engines.fmu_sandbox`) with a time
limit, so that a crash, a hang or a NaN fails this stage with a message and the rest of the run
survives.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import bgcrane
from bgcrane.errors import ModelFileError, NumericalError
from bgcrane.io.tomlfile import finite_number, read_toml
from bgcrane.numerics.integrators import rk4_step

from ..engines.mujoco_backend import load_model
from ..engines.pinocchio_backend import PinocchioModel
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section
from ..results.tolerances import tolerance
from .static_check import CheckResult, check_table

__all__ = [
    "FMU_TIMEOUT_S",
    "FmuMap",
    "fmu_stage",
    "load_map",
    "replay_mujoco",
    "replay_pinocchio",
    "run_sandboxed",
]

#: Default time limit of an imported FMU's child process [s] (``--fmu-timeout``).
FMU_TIMEOUT_S = 120.0
#: Round-off floor of a replay's angle error [rad]: N ≤ 1e5 steps × ε × |q| ≲ 1e-10, ×10.
REPLAY_FLOOR_RAD = 1e-9
#: Round-off floor of the energy balance, relative: the same N ε argument.
ENERGY_FLOOR = 1e-9
#: Instantaneous port power against the joints' actuator power, relative to the largest:
#: both are sums of n products of the same state's numbers, ~n ε ≈ 1e-15; ×1000.
PORT_POWER_TOL = 1e-12

_UNITS = {
    "revolute": {"angle": "rad", "rate": "rad/s", "effort": "N.m"},
    "prismatic": {"angle": "m", "rate": "m/s", "effort": "N"},
}
_SAME_UNIT = {"N.m": {"N.m", "Nm", "N·m", "N*m"}, "rad/s": {"rad/s", "rad.s-1"}}
_READABLE = ("output", "local")
_KEYS = {
    "fmu": {"file", "step_s", "duration_s", "timeout_s"},
    "robot": {"urdf", "mjcf", "gravity_m_s2"},
    "joint": {"name", "angle", "rate", "effort", "passive", "scale", "offset"},
    "port": {"effort", "flow"},
    "input": {
        *("variable", "value", "amplitude", "period_s", "measure", "target"),
        *("gain", "rate", "rate_gain"),
    },
    "dynamics": {"mass", "coriolis", "coriolis_form", "ic_effort"},
}


@dataclass
class JointMap:
    """One robot joint's FMU variables: ``q = scale · angle + offset``, ``q̇ = scale · rate``,
    ``τ = (Σ effort) / scale`` (power-conserving), each effort a (sign, variable) pair."""

    name: str
    angle: str
    rate: str
    effort: list[tuple[float, str]]
    passive: list[tuple[float, str]]
    scale: float = 1.0
    offset: float = 0.0


@dataclass
class FmuMap:
    """A parsed and checked map (:func:`load_map`).

    Attributes:
        path: the map file; fmu: the FMU file; urdf, mjcf: the robot files (mjcf may be None).
        gravity_m_s2: the FMU's gravitational acceleration [m/s²] (20-sim: g_n = 9.80665).
        step_s: communication step h [s] (the comparison also runs at h/2).
        duration_s: simulated time [s]; timeout_s: the child's wall-time limit [s].
        joints: in the robot's joint order; ports: (effort, flow) variable pairs.
        inputs: the ``[[input]]`` specs (:func:`validate.engines.fmu_sandbox.input_value`).
        parameters: variable → value set before initialisation.
        mass, coriolis: n² variables row-major, or None; ic_effort: n variables, or None.
        coriolis_form: ``'momentum'`` or ``'velocity'``.
        joint_kinds: 'revolute' or 'prismatic' per joint.
    """

    path: Path
    fmu: Path
    urdf: Path
    mjcf: Path | None
    gravity_m_s2: float
    step_s: float
    duration_s: float
    timeout_s: float
    joints: list[JointMap]
    ports: list[tuple[str, str]]
    inputs: list[dict]
    parameters: dict[str, float]
    mass: list[str] | None = None
    coriolis: list[str] | None = None
    coriolis_form: str = "momentum"
    ic_effort: list[str] | None = None
    joint_kinds: list[str] = field(default_factory=list)

    def read_list(self) -> list[str]:
        """Every variable the child records, each once, in a fixed order."""
        names: list[str] = []
        for j in self.joints:
            names += [j.angle, j.rate, *(v for _, v in j.effort), *(v for _, v in j.passive)]
        for e, f in self.ports:
            names += [e, f]
        for block in (self.mass, self.coriolis, self.ic_effort):
            names += block or []
        return list(dict.fromkeys(names))


def _number(path, where, raw, *, positive=False) -> float:

    if not finite_number(raw):
        raise ModelFileError(path, "expected a finite number", element=where, value=raw)
    if positive and not raw > 0:
        raise ModelFileError(path, "expected a positive number", element=where, value=raw)
    return float(raw)


def _file(path: Path, where: str, raw, given=None) -> Path:
    if given is not None:
        out = Path(given).resolve()
    elif isinstance(raw, str) and raw:
        out = (path.parent / raw).resolve()
    else:
        raise ModelFileError(path, "expected a file name", element=where, value=raw)
    if not out.is_file():
        raise ModelFileError(path, "file not found", element=where, value=str(out))
    return out


def load_map(
    path: str | os.PathLike,
    *,
    fmu: str | os.PathLike | None = None,
    urdf: str | os.PathLike | None = None,
    mjcf: str | os.PathLike | None = None,
) -> FmuMap:
    """Read a map and check it against the FMU's ``modelDescription.xml`` and the robot file.

    The FMU is not executed here (fmpy reads the XML only). Files given as arguments win over
    the map's own ``[fmu] file``, ``[robot] urdf`` and ``mjcf`` (relative to the map).

    Raises:
        ModelFileError: one line naming the map, the entry and the value: an unknown key, a
            variable the FMU does not have, a variable of the wrong causality (an angle that is
            an input, an input that is an output, a parameter that is not one), a unit that
            differs from the joint's (rad, rad/s, N.m; m, m/s, N), a robot joint the map
            leaves out, a bad number.
    """

    path = Path(path)
    raw = read_toml(path, "map file")
    for key, value in raw.items():
        if key == "parameters":
            if not isinstance(value, dict):
                raise ModelFileError(path, "expected a table", element="[parameters]", value=value)
            continue
        if key not in _KEYS:
            raise ModelFileError(path, "unknown table", element=key)
        many = key in ("joint", "port", "input")
        if isinstance(value, list) != many:
            raise ModelFileError(
                path,
                f"expected {'an array of tables [[' if many else 'a table ['}{key}"
                f"{']]' if many else ']'}",
                element=key,
            )
        for entry in value if many else [value]:
            if not isinstance(entry, dict):
                raise ModelFileError(path, "expected a table", element=key, value=entry)
            unknown = sorted(set(entry) - _KEYS[key])
            if unknown:
                raise ModelFileError(
                    path, f"unknown key (known: {', '.join(sorted(_KEYS[key]))})",
                    element=f"[{key}] {unknown[0]}",
                )  # fmt: skip
    head = raw.get("fmu", {})
    robot = raw.get("robot", {})
    fmu_path = _file(path, "[fmu] file", head.get("file"), fmu)
    urdf_path = _file(path, "[robot] urdf", robot.get("urdf"), urdf)
    mjcf_path = (
        _file(path, "[robot] mjcf", robot.get("mjcf"), mjcf)
        if (mjcf is not None or robot.get("mjcf"))
        else None
    )
    variables = _fmu_variables(fmu_path)
    model = bgcrane.load(urdf_path)
    names = list(model.joint_names)
    kinds = ["prismatic" if j.type == "prismatic" else "revolute" for j in model.chain.joints]

    def var(where: str, name, causalities, unit=None, scale=1.0) -> str:
        if not isinstance(name, str) or not name:
            raise ModelFileError(path, "expected a variable name", element=where, value=name)
        if name not in variables:
            raise ModelFileError(
                path, f"not a variable of {fmu_path.name}", element=where, value=name
            )
        causality, vtype, vunit = variables[name]
        if vtype != "Real":
            raise ModelFileError(
                path, f"a {vtype} variable, expected Real", element=where, value=name
            )
        if causality not in causalities:
            raise ModelFileError(
                path,
                f"causality '{causality}', expected {' or '.join(causalities)}",
                element=where,
                value=name,
            )
        if unit and vunit and scale == 1.0 and vunit not in _SAME_UNIT.get(unit, {unit}):
            raise ModelFileError(
                path, f"unit '{vunit}' where '{unit}' is needed", element=where, value=name
            )
        return name

    def terms(where, raw_terms, unit, scale):
        if isinstance(raw_terms, str):
            raw_terms = [raw_terms]
        if not isinstance(raw_terms, list):
            raise ModelFileError(
                path, "expected a list of variables", element=where, value=raw_terms
            )
        out = []
        for t in raw_terms:
            sign = -1.0 if isinstance(t, str) and t.startswith("-") else 1.0
            name = t.lstrip("+-") if isinstance(t, str) else t
            out.append((sign, var(where, name, (*_READABLE, "input"), unit, scale)))
        return out

    by_name = {}
    for i, j in enumerate(raw.get("joint", [])):
        where = f"[[joint]] {j.get('name', i + 1)!s}"
        name = j.get("name")
        if name not in names:
            raise ModelFileError(
                path, f"not a joint of {urdf_path.name} ({', '.join(names)})", element=where,
                value=name,
            )  # fmt: skip
        if name in by_name:
            raise ModelFileError(path, "joint mapped twice", element=where, value=name)
        kind = kinds[names.index(name)]
        units = _UNITS.get(kind, _UNITS["revolute"])
        scale = _number(path, f"{where} scale", j.get("scale", 1.0))
        if scale == 0:
            raise ModelFileError(path, "scale must not be 0", element=f"{where} scale", value=0)
        by_name[name] = JointMap(
            name=name,
            angle=var(f"{where} angle", j.get("angle"), _READABLE, units["angle"], scale),
            rate=var(f"{where} rate", j.get("rate"), _READABLE, units["rate"], scale),
            effort=terms(f"{where} effort", j.get("effort", []), units["effort"], scale),
            passive=terms(f"{where} passive", j.get("passive", []), units["effort"], scale),
            scale=scale,
            offset=_number(path, f"{where} offset", j.get("offset", 0.0)),
        )
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ModelFileError(
            path, f"no [[joint]] for {', '.join(missing)} of {urdf_path.name}", element="joint"
        )
    ports = []
    for i, p in enumerate(raw.get("port", [])):
        where = f"[[port]] {i + 1}"
        ports.append(
            (var(f"{where} effort", p.get("effort"), (*_READABLE, "input")),
             var(f"{where} flow", p.get("flow"), _READABLE))
        )  # fmt: skip
    inputs = []
    for i, spec in enumerate(raw.get("input", [])):
        where = f"[[input]] {spec.get('variable', i + 1)}"
        one = {"variable": var(f"{where} variable", spec.get("variable"), ("input",))}
        for key, default in (("value", 0.0), ("amplitude", 0.0), ("target", 0.0), ("gain", 0.0),
                             ("rate_gain", 0.0)):  # fmt: skip
            one[key] = _number(path, f"{where} {key}", spec.get(key, default))
        one["period_s"] = _number(
            path, f"{where} period_s", spec.get("period_s", 1.0), positive=True
        )
        for key in ("measure", "rate"):
            if key in spec:
                one[key] = var(f"{where} {key}", spec[key], _READABLE)
        inputs.append(one)
    parameters = {}
    for name, value in raw.get("parameters", {}).items():
        where = f"[parameters] {name}"
        var(where, name, ("parameter",))
        parameters[name] = _number(path, where, value)
    dyn = raw.get("dynamics", {})
    n = len(names)

    def block(key, size):
        if key not in dyn:
            return None
        value = dyn[key]
        if isinstance(value, list):
            listed = value
        else:
            listed = [f"{value}[{k}]" for k in range(1, size + 1)]
        if len(listed) != size:
            raise ModelFileError(
                path, f"expected {size} variables", element=f"[dynamics] {key}", value=len(listed)
            )
        return [var(f"[dynamics] {key}", v, _READABLE) for v in listed]

    form = dyn.get("coriolis_form", "momentum")
    if form not in ("momentum", "velocity"):
        raise ModelFileError(
            path, "expected 'momentum' or 'velocity'", element="[dynamics] coriolis_form",
            value=form,
        )  # fmt: skip
    return FmuMap(
        path=path,
        fmu=fmu_path,
        urdf=urdf_path,
        mjcf=mjcf_path,
        gravity_m_s2=_number(
            path, "[robot] gravity_m_s2", robot.get("gravity_m_s2", 9.81), positive=True
        ),
        step_s=_number(path, "[fmu] step_s", head.get("step_s", 1e-3), positive=True),
        duration_s=_number(path, "[fmu] duration_s", head.get("duration_s", 5.0), positive=True),
        timeout_s=_number(
            path, "[fmu] timeout_s", head.get("timeout_s", FMU_TIMEOUT_S), positive=True
        ),
        joints=[by_name[nm] for nm in names],
        ports=ports,
        inputs=inputs,
        parameters=parameters,
        mass=block("mass", n * n),
        coriolis=block("coriolis", n * n),
        coriolis_form=form,
        ic_effort=block("ic_effort", n),
        joint_kinds=kinds,
    )


def _fmu_variables(fmu_path: Path) -> dict[str, tuple[str, str, str | None]]:
    """name → (causality, type, unit or None) from the FMU's modelDescription.xml."""
    from fmpy import read_model_description

    try:
        md = read_model_description(str(fmu_path), validate=False)
    except Exception as exc:  # not a zip, no modelDescription.xml, bad XML
        raise ModelFileError(fmu_path, f"not a readable FMU: {exc}") from None
    if md.coSimulation is None:
        raise ModelFileError(fmu_path, "no co-simulation interface (model exchange only)")
    out = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        out[v.name] = (v.causality, v.type, unit)
    return out


# ---------------------------------------------------------------------------- the child
@dataclass
class SandboxRun:
    """What the child recorded at one communication step.

    Attributes:
        step_s: h [s]; status: 'ok', 'nan', 'error', 'crash' or 'timeout'; message: why not ok;
        time_s: (N+1,) [s]; values: (N+1, len(read)); inputs: (N, n_in);
        fault_time_s: simulated time of the fault [s] or None.
    """

    step_s: float
    status: str
    message: str
    time_s: np.ndarray
    values: np.ndarray
    inputs: np.ndarray
    fault_time_s: float | None = None


def run_sandboxed(fmap: FmuMap, steps_s: list[float]) -> list[SandboxRun]:
    """Run the FMU in a child process at each communication step of ``steps_s``.

    Returns one :class:`SandboxRun` per step size that started; the last one says how it
    ended. A child killed by a signal ('crash') or by the time limit ('timeout') keeps the
    time it last reported.
    """
    read = fmap.read_list()
    spec = {
        "fmu": str(fmap.fmu),
        "read": read,
        "inputs": fmap.inputs,
        "parameters": fmap.parameters,
        "duration_s": fmap.duration_s,
        "steps_s": list(steps_s),
    }
    with tempfile.TemporaryDirectory(prefix="bgcrane-fmu-") as tmp:
        spec_path, out = Path(tmp) / "spec.json", Path(tmp) / "run"
        spec_path.write_text(json.dumps(spec), encoding="utf-8")
        # The child imports this package from where the parent did, whatever its cwd.
        paths = [str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in paths if p))
        cmd = [sys.executable, "-m", "validate.engines.fmu_sandbox", str(spec_path), str(out)]
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=tmp,
            start_new_session=True,
        )  # fmt: skip
        ended = "ok"
        try:
            _, err = proc.communicate(timeout=fmap.timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
            ended = "timeout"
        err = err.decode("utf-8", "replace")
        if ended == "ok" and proc.returncode != 0:
            ended = "crash" if proc.returncode < 0 else "error"
        statuses = []
        if (Path(f"{out}.json")).is_file():
            statuses = json.loads(Path(f"{out}.json").read_text(encoding="utf-8"))
        runs = []
        for i, st in enumerate(statuses):
            data = np.load(f"{out}.{i}.npz")
            runs.append(
                SandboxRun(
                    steps_s[i], st["status"], st["message"], data["time_s"], data["values"],
                    data["inputs"], st["time_s"],
                )
            )  # fmt: skip
        if ended != "ok":
            last = [ln for ln in err.splitlines() if ln.startswith("t ")]
            t_last = float(last[-1].split()[1]) if last else None
            if ended == "timeout":
                why = f"did not finish within its time limit of {fmap.timeout_s:g} s (wall)"
            elif proc.returncode < 0:
                why = f"its process died of {signal.Signals(-proc.returncode).name}"
            else:
                tail = err.strip().splitlines()[-1:] or ["no message"]
                why = f"its process exited with status {proc.returncode}: {tail[0]}"
            empty = np.zeros((0, len(read)))
            runs.append(
                SandboxRun(steps_s[len(runs)] if len(runs) < len(steps_s) else steps_s[-1],
                           ended, why, np.zeros(0), empty, np.zeros((0, len(fmap.inputs))),
                           t_last)
            )  # fmt: skip
    return runs


# ---------------------------------------------------------------------------- replays
@dataclass
class Recorded:
    """The FMU's trajectory in the robot's coordinates: q, v (N+1, n) [rad, rad/s or m, m/s];
    tau_act, tau_passive (N+1, n) [N.m or N]; port_power (N+1,) [W]; and the dynamics
    blocks (N+1, n, n) / (N+1, n) or None."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau_act: np.ndarray
    tau_passive: np.ndarray
    port_power: np.ndarray | None
    mass: np.ndarray | None
    coriolis: np.ndarray | None
    ic_effort: np.ndarray | None


def recorded(fmap: FmuMap, run: SandboxRun) -> Recorded:
    """The child's columns turned into the robot's coordinates (:class:`JointMap`)."""
    col = {name: run.values[:, i] for i, name in enumerate(fmap.read_list())}
    n = len(fmap.joints)
    q = np.column_stack([j.scale * col[j.angle] + j.offset for j in fmap.joints])
    v = np.column_stack([j.scale * col[j.rate] for j in fmap.joints])

    def effort(which):
        return np.column_stack(
            [sum((s * col[nm] for s, nm in getattr(j, which)), np.zeros_like(q[:, 0])) / j.scale
             for j in fmap.joints]
        )  # fmt: skip

    def mat(names, shape):
        if names is None:
            return None
        return np.stack([col[nm] for nm in names], axis=1).reshape(len(run.time_s), *shape)

    port = None
    if fmap.ports:
        port = sum(col[e] * col[f] for e, f in fmap.ports)
    return Recorded(
        run.time_s, q, v, effort("effort"), effort("passive"), port,
        mat(fmap.mass, (n, n)), mat(fmap.coriolis, (n, n)), mat(fmap.ic_effort, (n,)),
    )  # fmt: skip


def _held(tau: np.ndarray) -> np.ndarray:
    """The effort held over each step: the mean of its two ends, (N, n)."""
    return 0.5 * (tau[:-1] + tau[1:])


def replay_pinocchio(pm, rec: Recorded, h: float) -> np.ndarray:
    """Pinocchio's ABA under RK4 from the FMU's initial state with its efforts, q (N+1, n)."""

    class Driven:  # the integrators' System: Pinocchio's ABA with the efforts as u
        n = nu = len(rec.q[0])

        @staticmethod
        def acceleration(q, v, u, *, implicit_dt=0.0):
            return pm.forward_dynamics(q, v, u)

    tau = _held(rec.tau_act + rec.tau_passive)
    q, v = rec.q[0].copy(), rec.v[0].copy()
    out = np.empty_like(rec.q)
    out[0] = q
    for k in range(len(tau)):
        q, v = rk4_step(Driven, q, v, tau[k], h)
        out[k + 1] = q
    return out


def replay_mujoco(mjcf: Path, joint_names, rec: Recorded, h: float, gravity: float) -> np.ndarray:
    """MuJoCo (RK4, step h, the map's gravity) from the FMU's initial state, q (N+1, n)."""
    import mujoco

    m = load_model(mjcf)
    m.opt.timestep = h
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.gravity[:] = (0.0, 0.0, -gravity)
    d = mujoco.MjData(m)
    try:
        qadr = [m.joint(nm).qposadr[0] for nm in joint_names]
        dadr = [m.joint(nm).dofadr[0] for nm in joint_names]
    except KeyError as exc:
        raise ModelFileError(mjcf, f"no joint {exc} of the URDF") from None
    if m.nv != len(joint_names):
        raise ModelFileError(mjcf, f"{m.nv} degrees of freedom, the URDF has {len(joint_names)}")
    d.qpos[qadr], d.qvel[dadr] = rec.q[0], rec.v[0]
    mujoco.mj_forward(m, d)
    tau = _held(rec.tau_act + rec.tau_passive)
    out = np.empty_like(rec.q)
    out[0] = rec.q[0]
    for k in range(len(tau)):
        d.qfrc_applied[dadr] = tau[k]
        mujoco.mj_step(m, d)
        out[k + 1] = d.qpos[qadr]
    return out


def _cumtrapz(p: np.ndarray, h: float) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * h * (p[1:] + p[:-1]))])


def energy_balance(pm, rec: Recorded, h: float) -> tuple[float, np.ndarray, np.ndarray]:
    """(relative error, ΔE (N+1,) [J], work (N+1,) [J]): T + V from Pinocchio at the FMU's
    states against the trapezoidal work of every joint effort."""
    energy = pm.kinetic_energy(rec.q, rec.v) + pm.potential_energy(rec.q)
    work = _cumtrapz(np.sum((rec.tau_act + rec.tau_passive) * rec.v, axis=1), h)
    de = energy - energy[0]
    scale = max(np.abs(de).max(), np.abs(work).max(), 1e-300)
    return float(np.abs(de - work).max() / scale), de, work


def _converged(e_h: float, e_h2: float, floor: float) -> float:
    """The tolerance of a comparison whose error must shrink with the step."""
    return max(2.0 * abs(e_h - e_h2), floor)


def _dynamics_checks(pm, fmap: FmuMap, rec: Recorded, label: str, CheckResult, reason):

    tol = tolerance("static").value
    checks, stride = [], max(1, len(rec.t) // 200)
    q, v = rec.q[::stride], rec.v[::stride]
    pin_m = pm.mass_matrix(q)
    pin_c = pm.coriolis_matrix(q, v)
    grav = pm.gravity_torque(q)
    cv = np.einsum("bji,bj->bi", pin_c, v)  # C_pinᵀ q̇ = ∂T/∂q (momentum form)
    if fmap.coriolis_form == "velocity":
        cv = np.einsum("bij,bj->bi", pin_c, v)
    rows = []
    if rec.mass is not None:
        err = np.abs(rec.mass[::stride] - pin_m).max() / np.abs(pin_m).max()
        rows.append(("M vs pinocchio crba", err, "the FMU's mass matrix at its own states"))
    if rec.coriolis is not None:
        fmu_cv = np.einsum("bij,bj->bi", rec.coriolis[::stride], v)
        scale = max(np.abs(cv).max(), 1e-300)
        err = np.abs(fmu_cv - cv).max() / scale
        what = "C_pinᵀ q̇ = ∂T/∂q" if fmap.coriolis_form == "momentum" else "C_pin q̇"
        rows.append((f"C q̇ vs pinocchio ({fmap.coriolis_form} form)", err, f"against {what}"))
    if rec.ic_effort is not None:
        ref = np.einsum("bji,bj->bi", pin_c, v) - grav
        err = np.abs(rec.ic_effort[::stride] - ref).max() / max(np.abs(ref).max(), 1e-300)
        rows.append(("IC-field effort vs pinocchio", err, "∂L/∂q against C_pinᵀ q̇ − g"))
    for name, err, note in rows:
        checks.append(
            CheckResult(f"{label}/{name}", "fmu", float(err), tol, reason, bool(err <= tol),
                        note=f"{note}, relative to the largest entry, {len(q)} states")
        )  # fmt: skip
    return checks


def fmu_stage(run, model, opts, fig_dir: Path | None) -> None:
    """The ``fmu`` stage: run the FMU (sandboxed), replay it in the engines, check, report."""

    fmap = opts.fmu_map
    h = fmap.step_s
    runs = run_sandboxed(fmap, [h, h / 2.0])
    label = f"{run.name}/fmu"
    digest = hashlib.sha256(fmap.fmu.read_bytes()).hexdigest()
    data = {
        "fmu": str(fmap.fmu),
        "map": str(fmap.path),
        "sha256": digest,
        "step_s": h,
        "duration_s": fmap.duration_s,
        "runs": [
            {"step_s": r.step_s, "status": r.status, "message": r.message,
             "fault_time_s": r.fault_time_s, "steps": max(len(r.time_s) - 1, 0)}
            for r in runs
        ],
    }  # fmt: skip
    run.data["fmu"] = data
    bad = [r for r in runs if r.status != "ok"]
    if bad or len(runs) < 2:
        r = bad[0] if bad else runs[-1]
        kind = {
            "nan": "returned a non-finite value",
            "error": "failed",
            "crash": "crashed",
            "timeout": "hung",
        }[r.status]
        raise NumericalError(
            f"{fmap.fmu.name} (h = {r.step_s:g} s) {kind} in its child process (the rest of the "
            f"run is unaffected): {r.message}",
            time_s=r.fault_time_s,
        )
    pm = PinocchioModel(fmap.urdf, tuple(j.name for j in fmap.joints))
    pm.model.gravity.linear = np.array([0.0, 0.0, -fmap.gravity_m_s2])
    recs = [recorded(fmap, r) for r in runs]
    steps = [h, h / 2.0]
    reason_dyn = tolerance("static").reason
    checks = _dynamics_checks(pm, fmap, recs[1], label, CheckResult, reason_dyn)

    traj: dict[str, list] = {}
    engines = [("pinocchio", lambda rec, hh: replay_pinocchio(pm, rec, hh))]
    if fmap.mjcf is not None:
        names = [j.name for j in fmap.joints]
        engines.append(
            ("mujoco", lambda rec, hh: replay_mujoco(fmap.mjcf, names, rec, hh, fmap.gravity_m_s2))
        )
    for engine, replay in engines:
        qs = [replay(rec, hh) for rec, hh in zip(recs, steps, strict=True)]
        errs = [np.abs(qe - rec.q).max(axis=1) for qe, rec in zip(qs, recs, strict=True)]
        e1, e2 = float(errs[0].max()), float(errs[1].max())
        traj[engine] = [e1, e2, qs[1], errs]
        tol = _converged(e1, e2, REPLAY_FLOOR_RAD)
        checks.append(
            CheckResult(
                f"{label}/trajectory vs {engine} [rad]", "fmu", e2, tol,
                "The engine is driven open loop with the efforts the FMU applied, sampled at "
                "the communication points; that sampling errs to first order in the step, so "
                "the error must shrink with it: tolerance = 2 |e(h) − e(h/2)| (twice "
                f"Richardson's estimate of e(h/2)), at least {REPLAY_FLOOR_RAD:g} rad of "
                "round-off. A model difference does not shrink and fails.",
                bool(e2 <= tol),
                note=f"largest joint error over {fmap.duration_s:g} s: {e1:.3g} rad at "
                f"h = {h:g} s, {e2:.3g} rad at h/2",
            )
        )  # fmt: skip
    bal = [energy_balance(pm, rec, hh) for rec, hh in zip(recs, steps, strict=True)]
    tol = _converged(bal[0][0], bal[1][0], ENERGY_FLOOR)
    checks.append(
        CheckResult(
            f"{label}/energy balance", "fmu", bal[1][0], tol,
            "T + V of the robot file (Pinocchio) at the FMU's states against the work of the "
            "joint efforts (trapezoid on the communication grid), relative to the larger of "
            "the two; the same convergence test as the trajectories.",
            bool(bal[1][0] <= tol),
            note=f"{bal[0][0]:.3g} at h = {h:g} s, {bal[1][0]:.3g} at h/2",
        )
    )  # fmt: skip
    ratio = None
    rec = recs[1]
    if rec.port_power is not None:
        joint_power = np.sum(rec.tau_act * rec.v, axis=1)
        scale = max(np.abs(joint_power).max(), 1e-300)
        err = float(np.abs(rec.port_power - joint_power).max() / scale)
        big = np.abs(joint_power) > 0.01 * scale
        ratio = float(np.median(rec.port_power[big] / joint_power[big])) if big.any() else None
        checks.append(
            CheckResult(
                f"{label}/port power vs joint power", "fmu", err, PORT_POWER_TOL,
                "A power bond: Σ e·f at the FMU's ports must equal the power its actuator "
                "efforts deliver to the joints, instant by instant (both sums of n products of "
                "the same state's numbers: round-off ~n ε, ×1000).",
                bool(err <= PORT_POWER_TOL),
                note=("median port power / joint power = "
                      + (f"{ratio:.6g}" if ratio is not None else "n/a")),
            )
        )  # fmt: skip
    run.checks.extend(checks)
    data.update(
        trajectory_error_rad={k: [v[0], v[1]] for k, v in traj.items()},
        energy_error=[bal[0][0], bal[1][0]],
        port_power_ratio=ratio,
        states_checked=len(recs[1].t[:: max(1, len(recs[1].t) // 200)]),
    )
    blocks = [
        Paragraph(
            f"{fmap.fmu.name} (sha256 {digest[:12]}…) against {fmap.urdf.name}"
            + (f" and {fmap.mjcf.name}" if fmap.mjcf else "")
            + f", map {fmap.path.name}: {fmap.duration_s:g} s at communication steps h = {h:g} s"
            " and h/2, run in a child process. The engines replay the FMU's joint efforts "
            "open loop from its initial state; its mass matrix and Coriolis terms are compared "
            "with Pinocchio's at the FMU's own states."
        ),
        check_table(checks),
    ]
    if ratio is not None and abs(ratio - 1.0) > 1e-6:
        blocks.append(
            Paragraph(
                f"Finding: the ports deliver {1 / ratio:.6g} × the power they declare (e·f at "
                f"the ports is {ratio:.6g} × the actuators' power at the joints).", "warn"
            )
        )  # fmt: skip
    if fig_dir is not None:
        blocks += _figures(fig_dir, run.name, fmap, recs, traj, bal, steps)
    run.sections.append(Section(f"{run.name}-fmu", f"{run.name}: {fmap.fmu.name}", blocks))


def _figures(fig_dir: Path, name: str, fmap, recs, traj, bal, steps):

    pyplot = plt()
    rec = recs[1]
    n = len(fmap.joints)
    fig, axes = pyplot.subplots(n + 1, 1, figsize=(8, 1.9 * (n + 1)), sharex=True)
    for i, j in enumerate(fmap.joints):
        ax = axes[i]
        ax.plot(rec.t, rec.q[:, i], "k-", lw=2.2, label="FMU")
        for engine, (_, _, q, _) in traj.items():
            ax.plot(rec.t, q[:, i], "--", lw=1.2, label=engine)
        ax.set_ylabel(f"{j.name} [rad]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    ax = axes[-1]
    for engine, (_, _, _, errs) in traj.items():
        for r, e, hh in zip(recs, errs, steps, strict=True):
            ax.semilogy(r.t[1:], np.maximum(e[1:], 1e-17), label=f"{engine}, h = {hh:g} s")
    ax.set_ylabel("|q − q_FMU| [rad]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{fmap.fmu.name}: the FMU and the engines driven with its efforts")
    p1 = save(fig, fig_dir / f"{slug(name)}_fmu_trajectory.png")
    fig, ax = pyplot.subplots(figsize=(8, 3.2))
    _, de, work = bal[1]
    ax.plot(rec.t, de / 1e3, "k-", lw=2, label="ΔE = Δ(T + V), Pinocchio at the FMU's states")
    ax.plot(rec.t, work / 1e3, "--", label="∫ τ·q̇ dt (actuators + friction + springs)")
    if rec.port_power is not None:
        port_work = _cumtrapz(rec.port_power, steps[1])
        ax.plot(rec.t, port_work / 1e3, ":", lw=2, label="∫ e·f dt at the FMU's ports")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[kJ]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle("Energy: the robot file's energy against the work done on the FMU")
    p2 = save(fig, fig_dir / f"{slug(name)}_fmu_energy.png")
    return [
        Figure(p1.name, "Joint angles of the FMU and of the engines replaying its efforts; "
               "below, the error at both communication steps (it halves with the step)."),
        Figure(p2.name, "Energy of the robot file at the FMU's states against the work of the "
               "joint efforts and against the work declared at the FMU's ports."),
    ]  # fmt: skip
