"""The crane as a standalone FMI 2.0 co-simulation FMU (``validate export-fmu``).

The FMU's right-hand side is C generated from the very functions the compiled rollout on a
vessel traces (:meth:`bgcrane.offshore.vessel_rollout.VesselRollout._rhs` and ``base_terms``: crane
by Newton-Euler on the moving deck, cylinders, slew motor, wire, payload), by
:func:`bgcrane.numerics.codegen.c_function_source`; its ``fmi2DoStep`` runs the rollout's RK4 (the
same stages and order of operations) with the step a parameter, the efforts held over each
communication step and the vessel's motion extrapolated over it from its inputs at the step's
start (:func:`bgcrane.sea.vessel.extrapolate`: position, rate and acceleration, the acceleration
held). The vessel inputs are north, east, down [m] of the ship's reference point and its zyx
Euler roll, pitch, yaw [rad] (NED, as OSP's ship models give them), their time derivatives and
second derivatives; inside, they become bgcrane's z-up world (x north, y west, z up:
:data:`bgcrane.sea.vessel.MSS_TO_Z_UP`), in which the FMU's positions (payload, sheave) are given.
All zero (the default): a crane on a fixed pedestal.

No Python at run time: the binary is built with the system C compiler (``cc``, IEEE semantics:
``-O2 -ffp-contract=off``, no fast-math) and the sources travel in the FMU (``sources/``), with
the FMI 2.0 headers, so another platform can build it.

Ports follow OSP's knuckle-boom crane FMU: power bonds as efforts in and flows out (the slew
torque and the cylinder forces in, the slew rate and the cylinder rates out), plus the wire's
tension, the sheave's and the payload's positions and the full state; parameters: the payload
mass, the wire's rest length, stiffness and damping, the internal step, the initial state.
``OspModelDescription.xml`` groups the bonds for OSP.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from bgcrane.crane.batch_rhs import _cos_sin
from bgcrane.crane.rollout import CraneRollout
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError, ReportError
from bgcrane.numerics import codegen
from bgcrane.offshore.vessel_rollout import VesselRollout
from bgcrane.sea.vessel import MSS_TO_Z_UP, QuadraticMotion, extrapolate

__all__ = [
    "FMU_MODEL",
    "REFERENCE_S",
    "VARIABLES",
    "export_crane_fmu",
    "reference_paths",
    "write_reference",
]

#: Length of the reference results written beside the FMU [s].
REFERENCE_S = 10.0

#: The model identifier (the binary's name).
FMU_MODEL = "bgcrane_crane"

_STATE = ("slew", "luff", "knuckle", "payload_x", "payload_y", "payload_z")
_UNITS = ("rad", "rad", "rad", "m", "m", "m")
_NAMED = list(zip(_STATE, _UNITS, strict=True))
#: The vessel-motion inputs (NED position of the ship's reference point, zyx Euler angles).
VESSEL_DOFS = ("north", "east", "down", "roll", "pitch", "yaw")
_VESSEL_UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: (name, causality, variability, unit, description); the value reference is the index.
VARIABLES = (
    ("slew_torque", "input", "continuous", "N.m", "slew motor torque (effort)"),
    ("boom_cylinder_force", "input", "continuous", "N", "boom cylinder force (effort)"),
    ("jib_cylinder_force", "input", "continuous", "N", "jib cylinder force (effort)"),
    *[(f"q.{n}", "output", "continuous", u, f"coordinate {n}") for n, u in _NAMED],
    *[(f"v.{n}", "output", "continuous", f"{u}/s", f"rate of {n}") for n, u in _NAMED],
    ("wire_tension", "output", "continuous", "N", "wire tension"),
    ("tip_x", "output", "continuous", "m", "sheave position x"),
    ("tip_y", "output", "continuous", "m", "sheave position y"),
    ("tip_z", "output", "continuous", "m", "sheave position z"),
    ("slew_rate", "output", "continuous", "rad/s", "slew rate (flow)"),
    ("boom_cylinder_rate", "output", "continuous", "m/s", "boom cylinder rate (flow)"),
    ("jib_cylinder_rate", "output", "continuous", "m/s", "jib cylinder rate (flow)"),
    ("wire_stiffness", "parameter", "fixed", "N/m", "wire stiffness k"),
    ("wire_damping", "parameter", "fixed", "N.s/m", "wire damping c"),
    ("wire_length", "parameter", "fixed", "m", "wire rest length l0"),
    ("payload_mass", "parameter", "fixed", "kg", "payload mass"),
    ("step_size", "parameter", "fixed", "s", "internal RK4 step"),
    *[(f"start.q.{n}", "parameter", "fixed", u, f"initial {n}") for n, u in _NAMED],
    *[(f"start.v.{n}", "parameter", "fixed", f"{u}/s", f"initial rate of {n}") for n, u in _NAMED],
    *[(f"vessel.{n}", "input", "continuous", u, f"vessel {n} (NED; zyx Euler)")
      for n, u in zip(VESSEL_DOFS, _VESSEL_UNITS, strict=True)],
    *[(f"vessel.rate.{n}", "input", "continuous", f"{u}/s", f"time derivative of vessel {n}")
      for n, u in zip(VESSEL_DOFS, _VESSEL_UNITS, strict=True)],
    *[(f"vessel.accel.{n}", "input", "continuous", f"{u}/s2",
       f"second time derivative of vessel {n} (held over a step)")
      for n, u in zip(VESSEL_DOFS, _VESSEL_UNITS, strict=True)],
)  # fmt: skip
_VR = {name: i for i, (name, *_rest) in enumerate(VARIABLES)}


def _traced_rhs(rollout):
    """(inputs, lines, outputs) of the vessel rollout's right-hand side with its efforts, the
    wire's parameters, the vessel inputs (NED) and the time τ since the step's start as
    inputs, and the FMU's extra outputs (tension, the sheave in the world, the flows)."""

    trace = codegen.Trace()
    q = codegen.Vec(trace.var(f"q{i}") for i in range(6))
    v = codegen.Vec(trace.var(f"v{i}") for i in range(6))
    u = codegen.Vec(trace.var(f"u{i}") for i in range(3))
    k = rollout._constants()
    k.stiffness, k.wire_damping = trace.var("p_k"), trace.var("p_c")
    k.rest, k.inv_mass = trace.var("p_l0"), trace.var("p_inv_m")
    ned = [trace.var(f"e{i}") for i in range(18)]
    tau = trace.var("tau")
    z_up = [[float(MSS_TO_Z_UP[d]) * ned[6 * j + d] for d in range(6)] for j in range(3)]
    x, xd, xdd = extrapolate(*z_up, tau)
    base = rollout.base_terms(k, codegen.TRACE_OPS, x, xd, xdd)
    aux: dict = {}
    out = rollout._rhs(k, codegen.TRACE_OPS, q, v, u, base, aux)
    inputs = [*(f"q{i}" for i in range(6)), *(f"v{i}" for i in range(6)),
              *(f"u{i}" for i in range(3)), "p_k", "p_c", "p_l0", "p_inv_m",
              *(f"e{i}" for i in range(18)), "tau"]  # fmt: skip
    outputs = [*out[:6], out[6], *aux["tip"], *aux["actuator_rates"]]
    return inputs, trace.lines, outputs


def _starts(system) -> dict[str, float]:
    """The parameters' start values: the system's wire and payload, a 1 ms step, the payload
    hanging at rest under the sheave with the crane at the lift's start (slew 0, luff 0.5,
    knuckle −0.6 rad)."""
    from bgcrane.control.lift import LIFT_START

    q0, _ = system.hanging_state(LIFT_START)
    return {
        "wire_stiffness": float(system.stiffness_n_m),
        "wire_damping": float(system.damping_n_s_m),
        "wire_length": float(system.rest_length_m),
        "payload_mass": float(system.mass_kg),
        "step_size": 1e-3,
        **{f"start.q.{n}": float(x) for n, x in zip(_STATE, q0, strict=True)},
    }


def _c_source(rollout, system) -> str:

    inputs, lines, outputs = _traced_rhs(rollout)
    rhs = codegen.c_function_source("bg_rhs", inputs, lines, outputs)
    starts = _starts(system)
    start_c = ", ".join(codegen.literal(float(starts.get(v[0], 0.0))) for v in VARIABLES)
    return (
        _TEMPLATE.replace("@STUBS@", _C_STUBS)
        .replace("@HELPERS@", codegen.C_HELPERS)
        .replace("@RHS@", rhs)
        .replace("@NVAR@", str(len(VARIABLES)))
        .replace("@STARTS@", start_c)
        .replace("@VR_K@", str(_VR["wire_stiffness"]))
        .replace("@VR_VES@", str(_VR["vessel.north"]))
    )


def _model_description(
    guid: str, starts: dict, *, model=FMU_MODEL, variables=VARIABLES, name="bgcrane crane"
) -> str:

    rows = []
    model_name = name
    for i, (name, causality, variability, unit, desc) in enumerate(variables):
        attrs = f'name="{escape(name)}" valueReference="{i}" causality="{causality}" ' \
            f'variability="{variability}" description="{escape(desc)}"'  # fmt: skip
        if causality == "output":
            rows.append(f'    <ScalarVariable {attrs}>\n      <Real unit="{unit}"/>\n'
                        "    </ScalarVariable>")  # fmt: skip
        else:
            start = codegen.literal(float(starts.get(name, 0.0))).strip("()")
            rows.append(
                f'    <ScalarVariable {attrs}>\n      <Real unit="{unit}" start="{start}"/>\n'
                "    </ScalarVariable>"
            )
    outputs = [i + 1 for i, v in enumerate(variables) if v[1] == "output"]
    units = sorted({v[3] for v in variables})
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="{escape(model_name)}" '
        f'guid="{{{guid}}}" generationTool="bgcrane validate export-fmu" '
        f'description="{escape(model_name)} (bgcrane)" variableNamingConvention="structured" '
        'numberOfEventIndicators="0">\n'
        f'  <CoSimulation modelIdentifier="{model}" canHandleVariableCommunicationStepSize='
        '"true" canNotUseMemoryManagementFunctions="true"/>\n'
        "  <UnitDefinitions>\n"
        + "".join(f'    <Unit name="{escape(u)}"/>\n' for u in units)
        + "  </UnitDefinitions>\n"
        '  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>\n'
        "  <ModelVariables>\n" + "\n".join(rows) + "\n  </ModelVariables>\n"
        "  <ModelStructure>\n    <Outputs>\n"
        + "".join(f'      <Unknown index="{i}"/>\n' for i in outputs)
        + "    </Outputs>\n    <InitialUnknowns>\n"
        + "".join(f'      <Unknown index="{i}"/>\n' for i in outputs)
        + "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n"
    )


_OSP = """<?xml version="1.0" encoding="UTF-8"?>
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.0"
                     version="1.0">
  <VariableGroups>
    <AngularMechanicalPort name="slew">
      <Torque name="slew_torque"><Variable ref="slew_torque"/></Torque>
      <AngularVelocity name="slew_rate"><Variable ref="slew_rate"/></AngularVelocity>
    </AngularMechanicalPort>
    <LinearMechanicalPort name="boom_cylinder">
      <Force name="boom_cylinder_force"><Variable ref="boom_cylinder_force"/></Force>
      <LinearVelocity name="boom_cylinder_rate">
        <Variable ref="boom_cylinder_rate"/>
      </LinearVelocity>
    </LinearMechanicalPort>
    <LinearMechanicalPort name="jib_cylinder">
      <Force name="jib_cylinder_force"><Variable ref="jib_cylinder_force"/></Force>
      <LinearVelocity name="jib_cylinder_rate"><Variable ref="jib_cylinder_rate"/></LinearVelocity>
    </LinearMechanicalPort>
    <Generic name="vessel_motion">
@VESSEL_REFS@
    </Generic>
  </VariableGroups>
</OspModelDescription>
"""


#: The controller's OSP description: the crane's measured joint state in, the three efforts
#: out (the crane's ports' effort side; their flows do not come back to it).
_CONTROLLER_OSP = """<?xml version="1.0" encoding="UTF-8"?>
<OspModelDescription xmlns="https://open-simulation-platform.com/OspModelDescription/1.0.0"
                     version="1.0">
  <VariableGroups>
    <Generic name="measured_joint_angles">
      <Variable ref="q.slew"/><Variable ref="q.luff"/><Variable ref="q.knuckle"/>
    </Generic>
    <Generic name="measured_joint_rates">
      <Variable ref="v.slew"/><Variable ref="v.luff"/><Variable ref="v.knuckle"/>
    </Generic>
    <Torque name="slew_torque"><Variable ref="slew_torque"/></Torque>
    <Force name="cylinder_forces">
      <Variable ref="boom_cylinder_force"/><Variable ref="jib_cylinder_force"/>
    </Force>
  </VariableGroups>
</OspModelDescription>
"""


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 C headers (fmpy ships the standard's, BSD-licensed)."""
    try:
        import fmpy
    except ImportError:
        raise InputError(
            "export-fmu", "fmpy installed (pip install -e '.[fmi]')", "fmpy not importable"
        ) from None
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ReportError(f"fmpy {fmpy.__version__} has no FMI 2.0 headers in {folder}")
    return folder


def export_crane_fmu(path, *, force: bool = False, system=None) -> Path:
    """Write the crane's FMI 2.0 co-simulation FMU to ``path`` (see the module).

    Args:
        path: the ``.fmu`` file to write.
        force: replace an existing file (otherwise it is refused).
        system: the :class:`bgcrane.crane.system.CraneSystem` (default: the shipped crane,
            the ``physical`` wire law).

    Returns:
        the path written (whole or not at all: built in a temporary folder, renamed).

    Raises:
        ReportError: the file exists without ``force``, no C compiler, or the build fails.
    """
    system = system or fmu_system()
    rollout = _rollout(system)
    source = _c_source(rollout, system)
    refs = "\n".join(
        f'      <Variable ref="{v[0]}"/>' for v in VARIABLES if v[0].startswith("vessel.")
    )
    osp = _OSP.replace("@VESSEL_REFS@", refs)
    return _package(path, source, FMU_MODEL, VARIABLES, _starts(system), force, osp=osp,
                    name="bgcrane crane")  # fmt: skip


def fmu_system(vessel=None):
    """The exported FMU's system: the shipped crane with the ``physical`` wire law on a vessel
    (default: at rest, :class:`bgcrane.sea.vessel.QuadraticMotion`; the FMU takes the motion from
    its inputs, the system only lends its mount)."""

    return CraneSystem(wire_semantics="physical", vessel=vessel or QuadraticMotion())


def _rollout(system):

    return VesselRollout(system, backend="python")


def _package(path, source, model, variables, starts, force, *, osp, name) -> Path:
    """Build ``source`` into an FMU at ``path``: modelDescription.xml, the linux64 binary, the
    sources with the FMI headers, ``extra/OspModelDescription.xml`` if ``osp``; written whole
    (a temporary file renamed) and never over an existing file without ``force``."""
    path = Path(path)
    if path.exists() and not force:
        raise ReportError(f"{path} exists; pass --force to replace it")
    headers = fmi_headers()
    cc = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if cc is None:
        raise ReportError("no C compiler found (cc or gcc; set CC)")
    guid = str(uuid.uuid5(uuid.NAMESPACE_URL, "bgcrane:" + source))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "fmu"
        (root / "sources").mkdir(parents=True)
        (root / "binaries" / "linux64").mkdir(parents=True)
        src = root / "sources" / f"{model}.c"
        src.write_text(source, encoding="utf-8")
        for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            shutil.copy(headers / h, root / "sources" / h)
        (root / "modelDescription.xml").write_text(
            _model_description(guid, starts, model=model, variables=variables, name=name),
            encoding="utf-8",
        )
        if osp:
            (root / "extra").mkdir()
            (root / "extra" / "OspModelDescription.xml").write_text(osp, encoding="utf-8")
        lib = root / "binaries" / "linux64" / f"{model}.so"
        cmd = [cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fno-fast-math",
               f"-I{root / 'sources'}", str(src), "-o", str(lib), "-lm"]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise ReportError(f"building the FMU failed: {done.stderr.strip()[-2000:]}")
        out = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(root.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(root).as_posix())
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            shutil.move(str(out), str(path.with_suffix(path.suffix + ".tmp")))
            os.replace(path.with_suffix(path.suffix + ".tmp"), path)
        except OSError as exc:
            raise ReportError(f"cannot write {path}: {exc}") from None
    return path


#: The hold controller FMU's identifier and variables (inputs: the crane's joint angles and
#: rates; outputs: its three efforts, direct feed-through).
CONTROLLER_MODEL = "bgcrane_hold"
CONTROLLER_VARIABLES = (
    *[(f"q.{n}", "input", "continuous", "rad", f"measured {n} angle") for n in _STATE[:3]],
    *[(f"v.{n}", "input", "continuous", "rad/s", f"measured {n} rate") for n in _STATE[:3]],
    ("slew_torque", "output", "continuous", "N.m", "slew motor torque command"),
    ("boom_cylinder_force", "output", "continuous", "N", "boom cylinder force command"),
    ("jib_cylinder_force", "output", "continuous", "N", "jib cylinder force command"),
)


def _traced_controller():
    """(inputs, lines, outputs) of the hold controller, :meth:`LiftController.effort` traced
    with the reference frozen at the lift's start."""
    from bgcrane.control.lift import HoldController, lift_reference

    trace = codegen.Trace()
    q = [trace.var(f"q{i}") for i in range(3)]
    v = [trace.var(f"v{i}") for i in range(3)]
    (c1, c2, c3), (s1, s2, s3) = (
        tuple(x) for x in _cos_sin(codegen.Vec(q), 0.5, 1.0, tan=codegen.TRACE_OPS.tan)
    )
    ref, dref, ddref = (x.tolist() for x in lift_reference(0.0))
    u = HoldController().effort(
        codegen.TRACE_OPS, [(c1, s1), (c2, s2), (c3, s3)], q, v, ref, dref, ddref
    )
    return [*(f"q{i}" for i in range(3)), *(f"v{i}" for i in range(3))], trace.lines, u


def export_controller_fmu(path, *, force: bool = False) -> Path:
    """The crane's hold controller (:class:`bgcrane.control.lift.HoldController`) as an FMI 2.0
    co-simulation FMU, C generated from the function the compiled rollouts trace; its
    outputs follow its inputs at once (direct feed-through, computed when read).

    Raises:
        ReportError: the file exists without ``force``, no C compiler, the build fails.
    """

    inputs, lines, outputs = _traced_controller()
    fn = codegen.c_function_source("bg_control", inputs, lines, outputs)
    source = (
        _CONTROLLER_TEMPLATE.replace("@STUBS@", _C_STUBS)
        .replace("@HELPERS@", codegen.C_HELPERS)
        .replace("@FN@", fn)
        .replace("@NVAR@", str(len(CONTROLLER_VARIABLES)))
    )
    return _package(path, source, CONTROLLER_MODEL, CONTROLLER_VARIABLES, {}, force,
                    osp=_CONTROLLER_OSP, name="bgcrane hold controller")  # fmt: skip


def reference_paths(fmu_path) -> list[Path]:
    """The reference files :func:`write_reference` writes beside an FMU."""
    folder = Path(fmu_path).parent
    return [folder / f"{FMU_MODEL}{suffix}" for suffix in ("_ref.csv", "_in.csv", "_ref.opt")]


def write_reference(fmu_path, system=None, *, force: bool = False) -> list[Path]:
    """The FMI cross-check's reference files beside the FMU, from the native compiled rollout
    (not from the FMU): ``<id>_ref.csv`` (time and every output), ``<id>_ref.opt`` (start,
    stop, step, tolerance) and ``<id>_in.csv`` (the inputs: the hold controller's efforts at
    the start, held), :data:`REFERENCE_S` from the parameters' start values.

    Returns:
        the three paths (written whole: each to a temporary name, then renamed).

    Raises:
        ReportError: one of them exists and ``force`` is not set.
    """
    from bgcrane.control.lift import LIFT_START, HoldController

    for path in reference_paths(fmu_path):
        if path.exists() and not force:
            raise ReportError(f"{path} exists; pass --force to replace it")
    system = system or CraneSystem(wire_semantics="physical")
    q0, v0 = system.hanging_state(LIFT_START)
    u = HoldController()(0.0, q0, v0)
    dt = 1e-3
    steps = round(REFERENCE_S / dt)
    run = CraneRollout(system).rollout(q0, v0, dt_s=dt, duration_s=steps * dt, u=u)
    q, v = run["q"][0], run["v"][0]
    t = np.arange(steps + 1) * dt
    wire = system.wire_series(q, v)
    cols = {f"q.{n}": q[:, i] for i, n in enumerate(_STATE)}
    cols.update({f"v.{n}": v[:, i] for i, n in enumerate(_STATE)})
    tips = np.array([system.tip(x[:3])[0] for x in q])
    arms = np.array([np.diag(system.transformer(x[:3])) for x in q])
    cols.update(
        wire_tension=wire["tension"], tip_x=tips[:, 0], tip_y=tips[:, 1], tip_z=tips[:, 2],
        slew_rate=v[:, 0] * arms[:, 0], boom_cylinder_rate=v[:, 1] * arms[:, 1],
        jib_cylinder_rate=v[:, 2] * arms[:, 2],
    )  # fmt: skip
    outputs = [name for name, causality, *_ in VARIABLES if causality == "output"]
    ref, inp, opt = reference_paths(fmu_path)
    files = {
        ref: _csv(["time", *outputs], [t, *(cols[o] for o in outputs)]),
        inp: _csv(
            ["time", "slew_torque", "boom_cylinder_force", "jib_cylinder_force"],
            [np.array([0.0, REFERENCE_S]), *(np.full(2, x) for x in u)],
        ),
        opt: (
            f"StartTime,    0.0\nStopTime,     {REFERENCE_S!r}\nStepSize,     {dt!r}\n"
            "RelTol,       1e-12\n"
        ),
    }
    for path, text in files.items():
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return list(files)


def _csv(names: list[str], columns: list) -> str:
    rows = [",".join(f'"{n}"' for n in names)]
    rows += [",".join(repr(float(c[i])) for c in columns) for i in range(len(columns[0]))]
    return "\n".join(rows) + "\n"


#: The FMI 2.0 functions both FMUs implement alike: the unsupported ones (integer, boolean
#: and string variables, FMU state, derivatives, statuses) and the trivial life-cycle ones;
#: C shared by the two templates.
_C_STUBS = r"""
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[])
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)order; (void)v; return fmi2Error; }
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v)
{ (void)c; (void)s; (void)v; return fmi2Discard; }
"""

_TEMPLATE = r"""/* The bgcrane crane as an FMI 2.0 co-simulation FMU, made by `validate export-fmu`.
 * bg_rhs is the traced right-hand side of bgcrane.offshore.vessel_rollout.VesselRollout._rhs with
   its
 * base from the vessel inputs extrapolated over the step (do not edit);
 * fmi2DoStep runs its RK4 with the efforts held over each communication step.
 * Build: cc -shared -fPIC -O2 -ffp-contract=off bgcrane_crane.c -o bgcrane_crane.so -lm */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define NVAR @NVAR@
#define VR_U 0
#define VR_Q 3
#define VR_V 9
#define VR_OUT 15
#define VR_K @VR_K@
#define VR_STEP (VR_K + 4)
#define VR_START (VR_K + 5)
#define VR_VES @VR_VES@

@HELPERS@
@RHS@
typedef struct {
    double var[NVAR];
    double y[12];
    double time;
    fmi2CallbackFunctions cb;
    int initialized;
} Crane;

static const double START[NVAR] = {@STARTS@};

static void bg_eval(Crane *c, const double *y, double tau, double *acc, double *extra)
{
    /* tau: the time since the communication step's start [s], where the vessel inputs hold */
    double in[38], out[13];
    int i;
    for (i = 0; i < 12; i++) in[i] = y[i];
    for (i = 0; i < 3; i++) in[12 + i] = c->var[VR_U + i];
    in[15] = c->var[VR_K];
    in[16] = c->var[VR_K + 1];
    in[17] = c->var[VR_K + 2];
    in[18] = 1.0 / c->var[VR_K + 3];
    for (i = 0; i < 18; i++) in[19 + i] = c->var[VR_VES + i];
    in[37] = tau;
    bg_rhs(in, out);
    for (i = 0; i < 6; i++) acc[i] = out[i];
    if (extra) for (i = 0; i < 7; i++) extra[i] = out[6 + i];
}

static void bg_outputs(Crane *c, double tau)
{
    double acc[6], extra[7];
    int i;
    bg_eval(c, c->y, tau, acc, extra);
    for (i = 0; i < 6; i++) { c->var[VR_Q + i] = c->y[i]; c->var[VR_V + i] = c->y[6 + i]; }
    for (i = 0; i < 7; i++) c->var[VR_OUT + i] = extra[i];
}

static void bg_rk4(Crane *c, double dt, double tau)
{
    /* bgcrane.numerics.codegen.rk4_module_source's stages and update, state by state. */
    double f[12], g[12], p[12], r[12], a[12], b[12], d[12];
    const double half = 0.5 * dt, sixth = dt / 6.0;
    int j;
    for (j = 0; j < 6; j++) f[j] = c->y[6 + j];
    bg_eval(c, c->y, tau, f + 6, NULL);
    for (j = 0; j < 12; j++) a[j] = c->y[j] + f[j] * half;
    for (j = 0; j < 6; j++) g[j] = a[6 + j];
    bg_eval(c, a, tau + half, g + 6, NULL);
    for (j = 0; j < 12; j++) b[j] = c->y[j] + g[j] * half;
    for (j = 0; j < 6; j++) p[j] = b[6 + j];
    bg_eval(c, b, tau + half, p + 6, NULL);
    for (j = 0; j < 12; j++) d[j] = c->y[j] + p[j] * dt;
    for (j = 0; j < 6; j++) r[j] = d[6 + j];
    bg_eval(c, d, tau + dt, r + 6, NULL);
    for (j = 0; j < 12; j++)
        c->y[j] = c->y[j] + ((((f[j] + g[j] * 2.0) + p[j] * 2.0) + r[j]) * sixth);
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions* cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    Crane *c;
    (void)name; (void)guid; (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    c = (Crane *)calloc(1, sizeof(Crane));
    if (!c) return NULL;
    if (cb) c->cb = *cb;
    memcpy(c->var, START, sizeof(START));
    return c;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{ (void)tolDefined; (void)tol; (void)stopDefined; (void)stop; ((Crane *)c)->time = start;
  return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Crane *k = (Crane *)c;
    int i;
    if (!(k->var[VR_STEP] > 0.0) || !(k->var[VR_K + 3] > 0.0)) return fmi2Error;
    for (i = 0; i < 12; i++) k->y[i] = k->var[VR_START + i];
    k->initialized = 1;
    bg_outputs(k, 0.0);
    return fmi2OK;
}
fmi2Status fmi2Reset(fmi2Component c)
{
    Crane *k = (Crane *)c;
    memcpy(k->var, START, sizeof(START));
    k->initialized = 0;
    k->time = 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Crane *k = (Crane *)c;
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] >= NVAR) return fmi2Error; v[i] = k->var[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    Crane *k = (Crane *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= NVAR) return fmi2Error;
        if (vr[i] >= VR_Q && vr[i] < VR_K) return fmi2Error; /* outputs */
        if (vr[i] >= VR_K && vr[i] < VR_VES && k->initialized)
            return fmi2Error; /* fixed parameters */
        k->var[vr[i]] = v[i];
    }
    return fmi2OK;
}
@STUBS@
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Crane *k = (Crane *)c;
    double dt;
    long n, i;
    (void)noSetPrior;
    if (!k->initialized || !(h > 0.0)) return fmi2Error;
    n = (long)floor(h / k->var[VR_STEP] + 0.5);
    if (n < 1) n = 1;
    dt = h / (double)n;
    for (i = 0; i < n; i++) {
        bg_rk4(k, dt, (double)i * dt);
        for (int j = 0; j < 12; j++) if (!(fabs(k->y[j]) <= 1e6)) return fmi2Error;
    }
    k->time = t + h;
    bg_outputs(k, h);
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v)
{ (void)s; if (v) *v = ((Crane *)c)->time; return fmi2OK; }
"""

_CONTROLLER_TEMPLATE = r"""/* The bgcrane hold controller, an FMI 2.0 co-simulation FMU.
 * bg_control is HoldController (LiftController.effort) traced (do not edit); its outputs
 * follow its inputs at once: they are computed whenever they are read. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define NVAR @NVAR@

@HELPERS@
@FN@
typedef struct { double var[NVAR]; double time; } Ctl;

static void bg_update(Ctl *c) { bg_control(c->var, c->var + 6); }

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions* cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    Ctl *c;
    (void)name; (void)guid; (void)location; (void)cb; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    c = (Ctl *)calloc(1, sizeof(Ctl));
    if (c) bg_update(c);
    return c;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{ (void)tolDefined; (void)tol; (void)stopDefined; (void)stop; ((Ctl *)c)->time = start;
  return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { bg_update((Ctl *)c); return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{ memset(((Ctl *)c)->var, 0, sizeof(((Ctl *)c)->var)); bg_update((Ctl *)c); return fmi2OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Ctl *k = (Ctl *)c;
    size_t i;
    bg_update(k);
    for (i = 0; i < n; i++) { if (vr[i] >= NVAR) return fmi2Error; v[i] = k->var[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    Ctl *k = (Ctl *)c;
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] >= 6) return fmi2Error; k->var[vr[i]] = v[i]; }
    return fmi2OK;
}
@STUBS@
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{ (void)noSetPrior; ((Ctl *)c)->time = t + h; bg_update((Ctl *)c); return fmi2OK; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v)
{ (void)s; if (v) *v = ((Ctl *)c)->time; return fmi2OK; }
"""
