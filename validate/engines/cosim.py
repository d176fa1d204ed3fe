"""The exported crane FMU in OSP's co-simulation engine (libcosim) with a controller FMU, and
the same co-simulation run by fmpy, step for step.

``write_system_structure`` writes the ``OspSystemStructure.xml`` that connects the crane's
joint angles and rates to the hold controller's inputs (:func:`validate.engines.fmu_controller.
export_controller_fmu`) and its three efforts back to the crane. ``run_libcosim`` runs it with
``libcosimpy`` (the ``fmi`` extra); ``run_fmpy`` runs the same system with fmpy's FMU2Slave in
libcosim's fixed-step scheme, as measured (docs/engines.md): every slave steps, then every
connection's value is read and set (Jacobi; one transfer after initialization), the steps
from libcosim's nanosecond clock, h_k = t_{k+1} − t_k with t_k = k·h as a double. So each
communication step's efforts are the controller's answer to the previous step's state.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from bgcrane.errors import InputError, ReportError

__all__ = ["CONNECTIONS", "run_fmpy", "run_libcosim", "write_system_structure"]

_JOINTS = ("slew", "luff", "knuckle")
_EFFORTS = ("slew_torque", "boom_cylinder_force", "jib_cylinder_force")
#: (from simulator, variable, to simulator, variable).
CONNECTIONS = (
    *[("crane", f"{k}.{n}", "controller", f"{k}.{n}") for n in _JOINTS for k in ("q", "v")],
    *[("controller", e, "crane", e) for e in _EFFORTS],
)
_STATE = ("slew", "luff", "knuckle", "payload_x", "payload_y", "payload_z")


def write_system_structure(folder, *, crane="crane.fmu", controller="hold.fmu", step_s=1e-3):
    """``folder/OspSystemStructure.xml`` for the crane and the controller FMUs (paths relative
    to the folder), the fixed-step algorithm at ``step_s`` [s]. Returns the path."""
    rows = [
        '<?xml version="1.0" encoding="utf-8"?>',
        '<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure"'
        ' version="0.1">',
        f"  <BaseStepSize>{float(step_s)!r}</BaseStepSize>",
        "  <Algorithm>fixedStep</Algorithm>",
        "  <Simulators>",
        f'    <Simulator name="crane" source="{escape(crane)}"/>',
        f'    <Simulator name="controller" source="{escape(controller)}"/>',
        "  </Simulators>",
        "  <Connections>",
        *(
            f'    <VariableConnection><Variable simulator="{a}" name="{av}"/>'
            f'<Variable simulator="{b}" name="{bv}"/></VariableConnection>'
            for a, av, b, bv in CONNECTIONS
        ),
        "  </Connections>",
        "</OspSystemStructure>",
    ]
    path = Path(folder) / "OspSystemStructure.xml"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def run_libcosim(structure, *, steps: int, start: dict | None = None) -> np.ndarray:
    """The crane's coordinates after each of ``steps`` communication steps in libcosim.

    Args:
        structure: the ``OspSystemStructure.xml``.
        steps: communication steps. start: crane parameters to set (name -> value).

    Returns:
        shape (steps, 6): the crane's q after each step.

    Raises:
        InputError: libcosimpy is not installed. ReportError: libcosim refuses the system.
    """
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        raise InputError(
            "co-simulation", "libcosimpy installed (pip install -e '.[fmi]')", "not importable"
        ) from None
    log_output_level(CosimLogLevel.WARNING)
    try:
        ex = CosimExecution.from_osp_config_file(str(structure))
    except AssertionError as exc:
        raise ReportError(f"libcosim refused {structure}: {exc}") from None
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    crane = ex.slave_index_from_instance_name("crane")
    refs = {_name(v.name): v.reference for v in ex.slave_variables(crane)}
    for name, value in (start or {}).items():
        ex.real_initial_value(crane, refs[name], float(value))
    want = [refs[f"q.{n}"] for n in _STATE]
    out = np.empty((steps, 6))
    for k in range(steps):
        ex.step(1)
        out[k] = obs.last_real_values(crane, want)
    return out


def _name(x) -> str:
    return x.decode() if isinstance(x, bytes) else str(x)


def _slave(path, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def run_fmpy(crane, controller, *, steps: int, step_s: float = 1e-3, start=None) -> np.ndarray:
    """The same co-simulation as :func:`run_libcosim`, with fmpy in libcosim's fixed-step
    scheme (see the module); returns the crane's q after each step, shape (steps, 6)."""
    c, cv = _slave(crane, "crane")
    h, hv = _slave(controller, "controller")
    for name, value in (start or {}).items():
        c.setReal([cv[name]], [float(value)])
    for fmu in (c, h):
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    slaves = {"crane": (c, cv), "controller": (h, hv)}

    def transfer():  # read every connection's source, then set every target
        values = [slaves[a][0].getReal([slaves[a][1][av]])[0] for a, av, _b, _bv in CONNECTIONS]
        for (_a, _av, b, bv), x in zip(CONNECTIONS, values, strict=True):
            slaves[b][0].setReal([slaves[b][1][bv]], [x])

    transfer()
    ns = round(step_s * 1e9)
    out = np.empty((steps, 6))
    want = [cv[f"q.{n}"] for n in _STATE]
    for k in range(steps):
        t = (k * ns) / 1e9
        dt = ((k + 1) * ns) / 1e9 - t
        c.doStep(t, dt)
        h.doStep(t, dt)
        transfer()
        out[k] = c.getReal(want)
    for fmu in (c, h):
        fmu.terminate()
        fmu.freeInstance()
    return out
