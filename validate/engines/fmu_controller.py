"""The crane's hold controller as an FMI 2.0 co-simulation FMU
(:func:`export_controller_fmu`), for OSP's co-simulation engine beside the crane's
(:mod:`validate.engines.cosim`): :meth:`bgcrane.control.lift.LiftController.effort` traced to C
with the reference frozen at the lift's start, the crane's measured joint state in, its three
efforts out (direct feed-through, computed when read)."""

from __future__ import annotations

from pathlib import Path

from bgcrane.control.lift import HoldController, lift_reference
from bgcrane.crane.batch_rhs import _cos_sin
from bgcrane.numerics import codegen, emit

from .fmu_build import _C_STUBS, _package
from .fmu_variables import _STATE

__all__ = ["CONTROLLER_MODEL", "CONTROLLER_VARIABLES", "export_controller_fmu"]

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
    fn = emit.c_function_source("bg_control", inputs, lines, outputs)
    source = (
        _CONTROLLER_TEMPLATE.replace("@STUBS@", _C_STUBS)
        .replace("@HELPERS@", emit.C_HELPERS)
        .replace("@FN@", fn)
        .replace("@NVAR@", str(len(CONTROLLER_VARIABLES)))
    )
    return _package(path, source, CONTROLLER_MODEL, CONTROLLER_VARIABLES, {}, force,
                    osp=_CONTROLLER_OSP, name="bgcrane hold controller")  # fmt: skip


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
