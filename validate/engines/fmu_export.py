"""The crane as a standalone FMI 2.0 co-simulation FMU (``validate export-fmu``).

The FMU's right-hand side is C generated from the very functions the compiled rollout on a
vessel traces (:meth:`bgcrane.offshore.vessel_rollout.VesselRollout._rhs` and ``base_terms``: crane
by Newton-Euler on the moving deck, cylinders, slew motor, wire, payload), by
:func:`bgcrane.numerics.emit.c_function_source`; its ``fmi2DoStep`` runs the rollout's RK4 (the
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

This module is the crane's FMU: its right-hand side traced, its C template and its OSP
description. Its interface (the variables) is :mod:`validate.engines.fmu_variables`'; the
build (description, headers, compiler, zip) :mod:`validate.engines.fmu_build`'s; the hold
controller's FMU :mod:`validate.engines.fmu_controller`'s; the reference files beside it
:mod:`validate.engines.fmu_reference`'s.
"""

from __future__ import annotations

from pathlib import Path

from bgcrane.control.lift import LIFT_START
from bgcrane.crane.system import CraneSystem
from bgcrane.numerics import codegen, emit
from bgcrane.offshore.vessel_rollout import VesselRollout
from bgcrane.sea.vessel import MSS_TO_Z_UP, QuadraticMotion, extrapolate

from .fmu_build import _C_STUBS, _package
from .fmu_variables import _STATE, _VR, FMU_MODEL, VARIABLES

__all__ = ["export_crane_fmu", "fmu_system"]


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
    rhs = emit.c_function_source("bg_rhs", inputs, lines, outputs)
    starts = _starts(system)
    start_c = ", ".join(codegen.literal(float(starts.get(v[0], 0.0))) for v in VARIABLES)
    return (
        _TEMPLATE.replace("@STUBS@", _C_STUBS)
        .replace("@HELPERS@", emit.C_HELPERS)
        .replace("@RHS@", rhs)
        .replace("@NVAR@", str(len(VARIABLES)))
        .replace("@STARTS@", start_c)
        .replace("@VR_K@", str(_VR["wire_stiffness"]))
        .replace("@VR_VES@", str(_VR["vessel.north"]))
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
    /* bgcrane.numerics.emit.rk4_module_source's stages and update, state by state. */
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
