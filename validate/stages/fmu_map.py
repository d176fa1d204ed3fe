"""The map of someone else's FMU (``validate --fmu FILE --map MAP.toml``, README "Checking
someone else's FMU"): which of the FMU's variables are each joint's angle, rate and effort, its
ports, inputs, parameters and dynamics blocks, read from the TOML and checked against the FMU's
``modelDescription.xml`` (fmpy reads the XML only; nothing of the FMU runs here) and the robot
file, every bad entry a one-line :class:`bgcrane.errors.ModelFileError`."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import bgcrane
from bgcrane.errors import ModelFileError
from bgcrane.io.tomlfile import finite_number, read_toml

from ..engines.fmu_description import declared_variables

__all__ = ["FMU_TIMEOUT_S", "FmuMap", "JointMap", "load_map"]

#: Default time limit of an imported FMU's child process [s] (``--fmu-timeout``).
FMU_TIMEOUT_S = 120.0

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
    variables = declared_variables(fmu_path)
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
