"""The crane's hydraulic drive: pump, relief valve, 4/3 valves, cylinders with counterbalance
valves, slew motor. Parameters (``models/crane_hydraulics.toml``), the laws of each component,
and the circuit's state equations written directly, node by node (the bond graph of
:mod:`bgcrane.graphs.hydraulic` is held to them).

Conventions: gauge pressures against the tank; flows are standard-volume flows ṁ/ρ₀ [m³/s]
and a chamber's state is its oil volume at tank pressure x [m³] (:mod:`bgcrane.laws.oil`); the
effort that does work on a flow is the work pressure p̃ = β(1 − e^{−p/β}), so that orifice
losses, pump power and leakage are p̃ differences times flows, and the balance closes exactly.
A cylinder's piston position is s = L(θ) − L_retracted [m] (0 … stroke), its force F [N]
pushes (extends) for F > 0, as the actuator forces of :class:`bgcrane.crane.system.CraneSystem`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from bgcrane.crane.cylinders import planar_triangle
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError, ModelFileError, NumericalError
from bgcrane.io.equipment import Equipment, _Table, load_equipment
from bgcrane.io.tomlfile import read_toml
from bgcrane.laws import oil
from bgcrane.numerics.codegen import Var, ops_for
from bgcrane.paths import data_path

__all__ = [
    "LOSSES",
    "PUMP_KINDS",
    "AntiCavitation",
    "Circuit",
    "Counterbalance",
    "CylinderBench",
    "HydraulicCrane",
    "HydraulicCylinder",
    "HydraulicMotor",
    "Hydraulics",
    "Oil",
    "Pump",
    "Relief",
    "Valve",
    "absolute_tolerances",
    "check_valve_area",
    "hydraulics_path",
    "load_hydraulics",
    "simulate",
]

PUMP_KINDS = ("fixed", "pressure_compensated")


def hydraulics_path() -> Path:
    """The shipped hydraulics file, ``models/crane_hydraulics.toml``."""
    return data_path("crane_hydraulics.toml")


@dataclass(frozen=True)
class Oil:
    """β [Pa], ρ₀ [kg/m³], the orifices' discharge coefficient C_q, and the pressure drop
    p_l [Pa] below which an orifice's flow is laminar
    (:func:`bgcrane.laws.oil.orifice_flow_m3_s`)."""

    bulk_modulus_pa: float
    density_kg_m3: float
    discharge_coefficient: float
    laminar_pressure_pa: float

    def orifice(self, area_m2: float, drop_pa: float) -> float:
        """Flow [m³/s] through an orifice of area A [m²] at the work-pressure drop [Pa]."""
        return oil.orifice_flow_m3_s(
            area_m2,
            drop_pa,
            discharge_coefficient=self.discharge_coefficient,
            density_kg_m3=self.density_kg_m3,
            laminar_pressure_pa=self.laminar_pressure_pa,
        )

    def work(self, p_pa: float) -> float:
        """p̃ [Pa] at p [Pa]."""
        return oil.work_pressure_pa(p_pa, self.bulk_modulus_pa)


@dataclass(frozen=True)
class Pump:
    """A constant-speed pump, fixed or pressure-compensated displacement, with leakage.

    Flow q = ε(p) D ω/2π − C_l p̃ [m³/s]; ε = 1 for a fixed pump; for a compensated one
    ε = clip((p_c + Δp_c − p)/Δp_c, 0, 1): full displacement below the compensator pressure
    p_c, none Δp_c above it.
    """

    kind: str
    displacement_m3_rev: float
    speed_rad_s: float
    leakage_m3_s_pa: float
    compensator_pressure_pa: float
    compensator_band_pa: float
    line_volume_m3: float

    @property
    def displacement_flow_m3_s(self) -> float:
        """D ω / 2π [m³/s]."""
        return self.displacement_m3_rev * self.speed_rad_s / (2.0 * math.pi)

    def displacement_ratio(self, p_pa: float) -> float:
        """ε(p) ∈ [0, 1] at the outlet pressure p [Pa]."""
        if self.kind == "fixed":
            return 1.0
        ops = ops_for(p_pa)
        e = self.compensator_pressure_pa + self.compensator_band_pa - p_pa
        return ops.minimum(ops.maximum(e / self.compensator_band_pa, 0.0), 1.0)


@dataclass(frozen=True)
class Relief:
    """Pressure relief valve to the tank: closed below p_crack, then flow rising linearly with
    the work pressure to ``full_flow_m3_s`` at ``full_flow_pressure_pa``."""

    cracking_pressure_pa: float
    full_flow_pressure_pa: float
    full_flow_m3_s: float

    def flow(self, oil_: Oil, drop_pa: float, tank_pa: float) -> float:
        """Flow [m³/s] at the work-pressure drop pump line → tank [Pa]."""
        crack = oil_.work(self.cracking_pressure_pa) - oil_.work(tank_pa)
        full = oil_.work(self.full_flow_pressure_pa) - oil_.work(tank_pa)
        opening = ops_for(drop_pa).maximum(drop_pa - crack, 0.0)
        return self.full_flow_m3_s * opening / (full - crack)


@dataclass(frozen=True)
class Valve:
    """A proportional 4/3 valve: spool x_v following u·stroke through a second-order filter
    (ω_v, ζ_v), four edges P→A, B→T, P→B, A→T opening by max(±x_v − overlap, 0) × gradient."""

    name: str
    spool_stroke_m: float
    area_gradient_m2_m: float
    overlap_m: float
    natural_frequency_hz: float
    damping_ratio: float
    spool_mass_kg: float

    @property
    def omega_rad_s(self) -> float:
        """ω_v = 2π f_v [rad/s]."""
        return 2.0 * math.pi * self.natural_frequency_hz

    @property
    def spring_n_m(self) -> float:
        """The filter as a spool of mass m on a spring k = m ω_v² [N/m]."""
        return self.spool_mass_kg * self.omega_rad_s**2

    @property
    def damper_n_s_m(self) -> float:
        """... and a damper c = 2 ζ_v m ω_v [N s/m]."""
        return 2.0 * self.damping_ratio * self.spool_mass_kg * self.omega_rad_s

    def areas(self, x_v_m: float) -> tuple[float, float, float, float]:
        """Opening areas (P→A, B→T, P→B, A→T) [m²] at spool position x_v [m] (clipped at the
        stroke: the spool's mechanical stop)."""
        ops = ops_for(x_v_m)
        x = ops.minimum(ops.maximum(x_v_m, -self.spool_stroke_m), self.spool_stroke_m)
        pos = ops.maximum(x - self.overlap_m, 0.0) * self.area_gradient_m2_m
        neg = ops.maximum(-x - self.overlap_m, 0.0) * self.area_gradient_m2_m
        return pos, pos, neg, neg


@dataclass(frozen=True)
class HydraulicCylinder:
    """A double-acting single-rod cylinder: piston side A (area A_A), rod side B (A_B)."""

    name: str
    valve: str
    piston_diameter_m: float
    rod_diameter_m: float
    retracted_length_m: float
    stroke_m: float
    dead_volume_a_m3: float
    dead_volume_b_m3: float
    viscous_friction_n_s_m: float
    leakage_m3_s_pa: float
    end_stop_stiffness_n_m: float
    end_stop_damping_n_s_m: float

    @property
    def area_a_m2(self) -> float:
        """A_A = π D²/4 [m²]."""
        return math.pi * self.piston_diameter_m**2 / 4.0

    @property
    def area_b_m2(self) -> float:
        """A_B = π (D² − d²)/4 [m²]."""
        return math.pi * (self.piston_diameter_m**2 - self.rod_diameter_m**2) / 4.0

    def volumes(self, s_m: float) -> tuple[float, float]:
        """(V_A, V_B) [m³] at piston position s [m]."""
        return (
            self.dead_volume_a_m3 + self.area_a_m2 * s_m,
            self.dead_volume_b_m3 + self.area_b_m2 * (self.stroke_m - s_m),
        )

    def penetration(self, s_m: float) -> float:
        """How far s [m] lies beyond an end stop (negative below 0, positive above the stroke)."""
        ops = ops_for(s_m)
        return ops.minimum(s_m, 0.0) + ops.maximum(s_m - self.stroke_m, 0.0)

    def stop_energy(self, s_m: float) -> float:
        """U = ½ k δ² [J] of the end stops at penetration δ."""
        d = self.penetration(s_m)
        return 0.5 * self.end_stop_stiffness_n_m * d * d

    def stop_force(self, s_m: float) -> float:
        """U'(s) = k δ [N]: the force the stops push back with (against δ)."""
        return self.end_stop_stiffness_n_m * self.penetration(s_m)

    def stop_damping(self, s_m: float) -> float:
        """The stops' damping [N s/m]: c while penetrating, else 0."""
        d = self.penetration(s_m)
        ops = ops_for(d)
        c = self.end_stop_damping_n_s_m
        return ops.where(d > 0.0, c, ops.where(d < 0.0, c, 0.0))


def check_valve_area(drop_pa: float, area_m2: float, cracking_pa: float) -> float:
    """Opening [m²] of a spring-loaded check valve at the work-pressure drop [Pa] across it:
    0 up to the cracking drop, growing linearly to ``area_m2`` at twice it (flow and slope
    continuous, so that a sealed line sitting at zero drop does not stall a stiff
    integrator)."""
    ops = ops_for(drop_pa)
    return area_m2 * ops.minimum(ops.maximum(drop_pa / cracking_pa - 1.0, 0.0), 1.0)


@dataclass(frozen=True)
class AntiCavitation:
    """Make-up check valves from the tank into the actuators' lines (the cylinders' rod sides
    and both slew lines): a line sucked below the tank by more than the cracking pressure
    is refilled (without them the model's oil would reach pressures no liquid can)."""

    check_area_m2: float
    cracking_pressure_pa: float


@dataclass(frozen=True)
class Counterbalance:
    """A counterbalance valve before a cylinder's piston-side chamber: a check valve into it
    whose opening grows from 0 to ``check_area_m2`` as the drop across it rises from its
    spring's cracking pressure p_ck to 2 p_ck, and, out of the chamber, an opening that grows
    from 0 to ``max_area_m2`` as p_A + ψ p_B rises from p_crack to p_crack + band (ψ the pilot
    ratio). Both openings start at zero area, so the flow and its slope are continuous (a
    check valve without a spring would switch its area at zero drop, where a sealed line
    sits, and stall a stiff integrator there)."""

    cylinder: str
    cracking_pressure_pa: float
    full_open_band_pa: float
    pilot_ratio: float
    max_area_m2: float
    check_area_m2: float
    check_cracking_pressure_pa: float
    line_volume_m3: float

    def area(self, drop_pa: float, p_a_pa: float, p_b_pa: float) -> float:
        """Open area [m²] for the work-pressure drop line → chamber [Pa] and the chamber's
        pressures [Pa]: the check valve's when the drop pushes oil in, else the pilot's."""
        ops = ops_for(drop_pa, p_a_pa, p_b_pa)
        check = check_valve_area(drop_pa, self.check_area_m2, self.check_cracking_pressure_pa)
        pilot = p_a_pa + self.pilot_ratio * p_b_pa - self.cracking_pressure_pa
        opening = ops.minimum(ops.maximum(pilot / self.full_open_band_pa, 0.0), 1.0)
        return ops.where(drop_pa >= 0.0, check, self.max_area_m2 * opening)


@dataclass(frozen=True)
class HydraulicMotor:
    """The slew motor: displacement D [m³/rev], gear i (motor turns per slew turn), the line
    volume on each side [m³], leakage across it [m³/(s Pa)], shaft friction [N m s/rad], and
    its cross-port relief valves."""

    joint: str
    valve: str
    displacement_m3_rev: float
    gear_ratio: float
    line_volume_m3: float
    leakage_m3_s_pa: float
    viscous_friction_n_m_s: float
    #: The cross-port (shock) relief valves between the two lines, one each way: they open
    #: at a work-pressure difference of the setting's work pressure (the slew's inertia,
    #: stopped by a closed valve, would otherwise pump the sealed line far above any relief).
    cross_relief: Relief | None = None

    @property
    def flow_per_rad_m3(self) -> float:
        """D/2π [m³/rad]: flow per motor shaft rate, torque per work-pressure difference."""
        return self.displacement_m3_rev / (2.0 * math.pi)


@dataclass(frozen=True)
class Hydraulics:
    """The typed contents of a hydraulics file."""

    path: str
    oil: Oil
    tank_pressure_pa: float
    pump: Pump
    relief: Relief
    valves: dict[str, Valve]
    cylinders: dict[str, HydraulicCylinder]
    counterbalance: dict[str, Counterbalance]
    slew_motor: HydraulicMotor | None = None
    anti_cavitation: AntiCavitation | None = None
    equipment: Equipment | None = field(default=None, compare=False)

    def with_bulk_modulus(self, beta_pa: float) -> Hydraulics:
        """The same circuit with another bulk modulus [Pa] (the stiff-oil limit)."""

        if not (math.isfinite(beta_pa) and beta_pa > 0):
            raise InputError("beta_pa", "a positive bulk modulus [Pa]", beta_pa)
        return replace(self, oil=replace(self.oil, bulk_modulus_pa=float(beta_pa)))


def _record(tab: _Table, cls, *, nonnegative=(), at_most=None, **given):
    """An instance of the dataclass ``cls``: the fields in ``given`` as given, every other one
    a number read from ``tab`` under its own name (positive, or ≥ 0 for ``nonnegative``;
    at most ``at_most[name]`` where given)."""

    limits = at_most or {}
    values = {
        f.name: tab.number(f.name, positive=f.name not in nonnegative, at_most=limits.get(f.name))
        for f in fields(cls)
        if f.name not in given
    }
    return cls(**given, **values)


def load_hydraulics(
    path: str | os.PathLike | None = None, equipment: Equipment | None = None
) -> Hydraulics:
    """Read and check a hydraulics file against the crane's equipment.

    Args:
        path: the TOML file; None reads ``models/crane_hydraulics.toml``.
        equipment: the crane's equipment (default :func:`bgcrane.io.equipment.load_equipment`):
            every cylinder of the file must be one of its cylinders.

    Raises:
        ModelFileError: missing file or key, a non-positive volume, area, diameter or
            stroke, a rod not thinner than its piston, an unknown pump kind or valve, a
            compensator or counterbalance setting above the relief setting; the message names
            the file, the key and the value.
    """
    path = hydraulics_path() if path is None else Path(path)
    eq = load_equipment() if equipment is None else equipment
    raw = read_toml(path, "hydraulics file")
    top = _Table(str(path), "", raw)

    def bad(element: str, message: str, value: object) -> ModelFileError:
        return ModelFileError(path, message, element=element, value=value)

    o = top.sub("oil")
    oil_ = _record(o, Oil, at_most={"discharge_coefficient": 1.0})
    tank = top.sub("tank").number("pressure_pa", positive=False)
    if tank < 0:
        raise bad("tank.pressure_pa", "expected a number >= 0 [Pa]", tank)
    p = top.sub("pump")
    kind = p.string("kind")
    if kind not in PUMP_KINDS:
        raise bad("pump.kind", f"expected one of {list(PUMP_KINDS)}", kind)
    pump = _record(p, Pump, nonnegative=("leakage_m3_s_pa",), kind=kind)
    relief = _record(top.sub("relief"), Relief)
    if relief.full_flow_pressure_pa <= relief.cracking_pressure_pa:
        raise bad(
            "relief.full_flow_pressure_pa",
            f"expected a pressure above the cracking pressure {relief.cracking_pressure_pa} Pa",
            relief.full_flow_pressure_pa,
        )
    if kind == "pressure_compensated" and (
        pump.compensator_pressure_pa + pump.compensator_band_pa > relief.cracking_pressure_pa
    ):
        raise bad(
            "pump.compensator_pressure_pa",
            "the compensator plus its band must stay at or below the relief's cracking pressure "
            f"{relief.cracking_pressure_pa} Pa",
            pump.compensator_pressure_pa,
        )
    vt = top.sub("valves")
    valves = {}
    for name in vt.table:
        v = vt.sub(name)
        valves[name] = _record(v, Valve, nonnegative=("overlap_m",), name=name)
        if abs(valves[name].overlap_m) >= valves[name].spool_stroke_m:
            raise bad(
                f"valves.{name}.overlap_m",
                f"expected |overlap| below the spool stroke {valves[name].spool_stroke_m} m",
                valves[name].overlap_m,
            )

    def valve_of(where: str, tab: _Table) -> str:
        name = tab.string("valve")
        if name not in valves:
            raise bad(f"{where}.valve", f"expected one of the valves {sorted(valves)}", name)
        return name

    ct = top.sub("cylinders")
    cylinders = {}
    for name in ct.table:
        where = f"cylinders.{name}"
        if name not in eq.cylinders:
            raise bad(where, f"expected a cylinder of {eq.path}: {sorted(eq.cylinders)}", name)
        c = ct.sub(name)
        cyl = _record(
            c,
            HydraulicCylinder,
            nonnegative=("viscous_friction_n_s_m", "leakage_m3_s_pa", "end_stop_damping_n_s_m"),
            name=name,
            valve=valve_of(where, c),
        )
        if cyl.rod_diameter_m >= cyl.piston_diameter_m:
            raise bad(
                f"{where}.rod_diameter_m",
                f"expected a rod thinner than the piston ({cyl.piston_diameter_m} m)",
                cyl.rod_diameter_m,
            )
        force = relief.cracking_pressure_pa * cyl.area_a_m2
        if force > eq.cylinders[name].max_force_n:
            raise bad(
                f"{where}.piston_diameter_m",
                f"the relief setting on this piston pushes {force:.4g} N, above the cylinder's "
                f"max_force_n {eq.cylinders[name].max_force_n} N in {eq.path}",
                cyl.piston_diameter_m,
            )
        cylinders[name] = cyl
    missing = sorted(set(eq.cylinders) - set(cylinders))
    if missing:
        raise bad("cylinders", f"expected a table for each cylinder of {eq.path}", missing)
    counter = {}
    if "counterbalance" in top.table:
        cb = top.sub("counterbalance")
        for name in cb.table:
            where = f"counterbalance.{name}"
            if name not in cylinders:
                raise bad(where, f"expected one of the cylinders {sorted(cylinders)}", name)
            t = cb.sub(name)
            cbv = _record(t, Counterbalance, nonnegative=("pilot_ratio",), cylinder=name)
            if cbv.cracking_pressure_pa > relief.cracking_pressure_pa:
                raise bad(
                    f"{where}.cracking_pressure_pa",
                    "a load-holding valve set above the relief setting "
                    f"({relief.cracking_pressure_pa} Pa) could never be opened by the pump",
                    cbv.cracking_pressure_pa,
                )
            counter[name] = cbv
    motor = None
    if "slew_motor" in top.table:
        m = top.sub("slew_motor")
        motor = _record(
            m,
            HydraulicMotor,
            nonnegative=("leakage_m3_s_pa", "viscous_friction_n_m_s"),
            joint=eq.slew_motor.joint,
            valve=valve_of("slew_motor", m),
            cross_relief=Relief(
                cracking_pressure_pa=m.number("cross_relief_cracking_pressure_pa"),
                full_flow_pressure_pa=m.number("cross_relief_full_flow_pressure_pa"),
                full_flow_m3_s=m.number("cross_relief_full_flow_m3_s"),
            ),
        )
        cr = motor.cross_relief
        if not cr.cracking_pressure_pa < cr.full_flow_pressure_pa <= relief.full_flow_pressure_pa:
            raise bad(
                "slew_motor.cross_relief_full_flow_pressure_pa",
                "expected a pressure above the cross relief's cracking pressure "
                f"{cr.cracking_pressure_pa} Pa and at most the main relief's full-flow "
                f"pressure {relief.full_flow_pressure_pa} Pa",
                cr.full_flow_pressure_pa,
            )
        torque = relief.cracking_pressure_pa * motor.flow_per_rad_m3 * motor.gear_ratio
        if torque > eq.slew_motor.max_torque_n_m:
            raise bad(
                "slew_motor.displacement_m3_rev",
                f"the relief setting on this motor turns the slew with {torque:.4g} N m, above "
                f"the slew drive's max_torque_n_m {eq.slew_motor.max_torque_n_m} in {eq.path}",
                motor.displacement_m3_rev,
            )
    anti = None
    if "anti_cavitation" in top.table:
        a = top.sub("anti_cavitation")
        anti = _record(a, AntiCavitation)
    used = [c.valve for c in cylinders.values()] + ([motor.valve] if motor else [])
    for name in valves:
        if used.count(name) != 1:
            raise bad(f"valves.{name}", "expected a valve that drives exactly one actuator", used)
    return Hydraulics(
        path=str(path),
        oil=oil_,
        tank_pressure_pa=tank,
        pump=pump,
        relief=relief,
        valves=valves,
        cylinders=cylinders,
        counterbalance=counter,
        slew_motor=motor,
        anti_cavitation=anti,
        equipment=eq,
    )


class Circuit:
    """The hydraulic circuit's state equations, node by node, and its power flows.

    State (``names``, in this order): the pump line's oil 'pump' [m³]; per cylinder c the
    counterbalance line 'c.line' (if it has a counterbalance valve), the chambers 'c.A' and
    'c.B' [m³]; the slew motor's lines 'slew.A', 'slew.B' [m³]; per valve v the spool's
    position 'v.spool' [m] and rate 'v.spool_rate' [m/s].

    Args:
        hydraulics: the parameters.
        cylinders: the cylinders to include (default all, in the file's order).
        slew: include the slew motor.
    """

    def __init__(self, hydraulics: Hydraulics, cylinders=None, *, slew: bool = True):
        self.h = hydraulics
        names = list(hydraulics.cylinders) if cylinders is None else list(cylinders)
        for c in names:
            if c not in hydraulics.cylinders:
                raise InputError("cylinders", f"names among {sorted(hydraulics.cylinders)}", c)
        self.cylinders = [hydraulics.cylinders[c] for c in names]
        self.motor = hydraulics.slew_motor if slew else None
        self.valves = [hydraulics.valves[c.valve] for c in self.cylinders]
        if self.motor is not None:
            self.valves.append(hydraulics.valves[self.motor.valve])
        self.valve_names = [v.name for v in self.valves]
        st = ["pump"]
        for c in self.cylinders:
            if c.name in hydraulics.counterbalance:
                st.append(f"{c.name}.line")
            st += [f"{c.name}.A", f"{c.name}.B"]
        if self.motor is not None:
            st += ["slew.A", "slew.B"]
        for v in self.valves:
            st += [f"{v.name}.spool", f"{v.name}.spool_rate"]
        self.names = st
        self.index = {n: i for i, n in enumerate(st)}
        self.n = len(st)
        #: The lines the make-up (anti-cavitation) valves refill from the tank.
        self.make_up = []
        if hydraulics.anti_cavitation is not None:
            self.make_up = [f"{c.name}.B" for c in self.cylinders]
            if self.motor is not None:
                self.make_up += ["slew.A", "slew.B"]

    # ------------------------------------------------------------------ volumes and pressures
    def volumes(self, s) -> dict[str, float]:
        """Volume [m³] of every oil node at piston positions s [m] (one per cylinder)."""
        h = self.h
        out = {"pump": h.pump.line_volume_m3}
        for c, si in zip(self.cylinders, s, strict=True):
            if c.name in h.counterbalance:
                out[f"{c.name}.line"] = h.counterbalance[c.name].line_volume_m3
            out[f"{c.name}.A"], out[f"{c.name}.B"] = c.volumes(si)
        if self.motor is not None:
            out["slew.A"] = out["slew.B"] = self.motor.line_volume_m3
        return out

    def pressures(self, xh, s) -> dict[str, float]:
        """Pressure p [Pa] of every oil node at the state xh (n,) and piston positions s
        (floats; or xh (n, k) and s arrays (k,) for k samples at once)."""
        beta = self.h.oil.bulk_modulus_pa
        return {k: oil.pressure_pa(xh[self.index[k]], v, beta) for k, v in self.volumes(s).items()}

    def oil_state(self, pressures: dict[str, float], s) -> np.ndarray:
        """The oil part of a state with the given node pressures [Pa] at piston positions s;
        spools at rest in the centre. Raises InputError for a pressure above the relief
        setting or a node not named."""
        h = self.h
        xh = np.zeros(self.n)
        vols = self.volumes(s)
        for k, vol in vols.items():
            if k not in pressures:
                raise InputError("pressures", f"a pressure for each node {sorted(vols)}", k)
            p = float(pressures[k])
            if not math.isfinite(p) or p > h.relief.full_flow_pressure_pa:
                raise InputError(
                    f"pressures[{k!r}]",
                    f"a pressure at most the relief's full-flow pressure "
                    f"{h.relief.full_flow_pressure_pa} Pa",
                    p,
                )
            xh[self.index[k]] = vol * math.exp(p / h.oil.bulk_modulus_pa)
        return xh

    def commands(self, u) -> list[float]:
        """The valve commands as floats in ``valve_names`` order, each in [-1, 1]."""
        if isinstance(u, dict):
            unknown = sorted(set(u) - set(self.valve_names))
            if unknown:
                raise InputError("valve commands", f"valves among {self.valve_names}", unknown)
            u = [u.get(n, 0.0) for n in self.valve_names]
        u = [float(x) for x in np.asarray(u, dtype=float).reshape(-1)]
        if len(u) != len(self.valves):
            raise InputError("valve commands", f"{len(self.valves)} values", len(u))
        for name, x in zip(self.valve_names, u, strict=True):
            if not (abs(x) <= 1.0):
                raise InputError(
                    f"command of valve {name!r}",
                    "a value in [-1, 1] (the spool's stroke)",
                    x,
                )
        return u

    def check_spools(self, xh) -> None:
        """Raise InputError if a spool lies beyond its stroke."""
        for v in self.valves:
            x = float(xh[self.index[f"{v.name}.spool"]])
            if abs(x) > v.spool_stroke_m * (1.0 + 1e-9):
                raise InputError(
                    f"spool position of valve {v.name!r}",
                    f"|x| at most the stroke {v.spool_stroke_m} m",
                    x,
                )

    # ------------------------------------------------------------------ the equations
    def evaluate(self, xh, s, sdot, omega, u, *, parts: bool = False):
        """The circuit at one instant.

        Args:
            xh: the circuit's state (n,).
            s: piston positions [m], one per cylinder; sdot their rates [m/s].
            omega: the slew joint's rate [rad/s] (ignored without the motor).
            u: valve commands (``valve_names`` order or a dict), each in [-1, 1].
            parts: also return the power flows.

        Returns:
            (ẋh (n,), cylinder forces [N] (one per cylinder, pushing > 0), slew torque on the
            joint [N m], powers or None). Powers [W]: ``pump`` (delivered), the losses
            ``relief``, ``cross_relief`` (the slew motor's), ``pump_leakage``, ``valves``,
            ``counterbalance``, ``anti_cavitation`` (make-up valves), ``leakage``
            (cylinders and motor), ``friction`` (cylinders, motor), ``end_stop_damping``;
            ``oil`` (d/dt of the oil's energy), ``end_stops`` (d/dt of their energy),
            ``tank`` (work into the tank), ``mechanics`` (into the crane); and the spools'
            own ``spool_drive``, ``spool_damping``, ``spool`` (d/dt of their energy); and
            the flows [m³/s] ``flow.pump`` (delivered), ``flow.relief``,
            ``flow.cross_relief`` (the slew's, either way), ``flow.<valve>.supply`` (from
            the pump line into each valve).
        """
        cmd = self.commands(u)
        xh = [float(x) for x in np.asarray(xh, dtype=float).reshape(-1)]
        s = [float(x) for x in s]
        sdot = [float(x) for x in sdot]
        dx, forces, torque, w = self.equations(xh, s, sdot, float(omega), cmd, parts=parts)
        return np.array(dx), np.array(forces), torque, w

    def equations(self, xh, s, sdot, omega, cmd, *, parts: bool = False):
        """:meth:`evaluate` on unchecked values: the circuit's one source, elementwise.

        The arguments are sequences of floats, or of the code generator's tracers (the
        compiled path traces this very function, :func:`bgcrane.numerics.codegen.ops_for` picking
        the math hooks), so it branches on the circuit's structure only, never on a state.

        Args:
            xh: the state (n values). s, sdot: piston positions [m] and rates [m/s].
            omega: the slew joint's rate [rad/s]. cmd: valve commands, ``valve_names`` order.
            parts: also return the power flows.

        Returns:
            (ẋh (list of n), cylinder forces [N] (list), slew torque [N m], powers or None),
            as :meth:`evaluate`.
        """
        h, o = self.h, self.h.oil
        beta = o.bulk_modulus_pa
        vols = self.volumes(s)
        ix = self.index
        ops = ops_for(*xh, *s, *sdot, omega, *cmd)
        p = {k: oil.pressure_pa(xh[ix[k]], v, beta) for k, v in vols.items()}
        pt = {k: oil.work_pressure_pa(v, beta) for k, v in p.items()}
        tank = h.tank_pressure_pa
        pt_t = o.work(tank)
        dx = [0.0] * self.n
        w = dict.fromkeys(
            (
                "pump", "relief", "cross_relief", "pump_leakage", "valves", "counterbalance",
                "anti_cavitation", "leakage", "friction", "end_stop_damping", "end_stops",
                "mechanics", "tank",
            ),
            0.0,
        )  # fmt: skip
        to_tank = 0.0
        pump = h.pump
        q_pump = pump.displacement_ratio(p["pump"] - tank) * pump.displacement_flow_m3_s
        drop_p = pt["pump"] - pt_t
        q_leak = pump.leakage_m3_s_pa * drop_p
        q_rel = h.relief.flow(o, drop_p, tank)
        dx[ix["pump"]] = q_pump - q_leak - q_rel
        flows = {"pump": q_pump, "relief": q_rel, "cross_relief": 0.0}
        w["pump"] = drop_p * q_pump
        w["pump_leakage"] = drop_p * q_leak
        w["relief"] = drop_p * q_rel
        to_tank += q_leak + q_rel - q_pump

        def valve_edges(valve: Valve, a_port: str, b_port: str, command) -> None:
            nonlocal to_tank
            x_v = xh[ix[f"{valve.name}.spool"]]
            a_pa, a_bt, a_pb, a_at = valve.areas(x_v)
            edges = (
                ("pump", a_port, a_pa),
                (b_port, None, a_bt),
                ("pump", b_port, a_pb),
                (a_port, None, a_at),
            )
            for k_, (up, down, area) in enumerate(edges):
                drop = pt[up] - (pt_t if down is None else pt[down])
                q = o.orifice(area, drop)
                dx[ix[up]] -= q
                if down is None:
                    to_tank += q
                else:
                    dx[ix[down]] += q
                w["valves"] += drop * q
                if k_ in (0, 2):
                    flows[f"{valve.name}.supply"] = flows.get(f"{valve.name}.supply", 0.0) + q
            sp, rate = ix[f"{valve.name}.spool"], ix[f"{valve.name}.spool_rate"]
            om = valve.omega_rad_s
            dx[sp] = xh[rate]
            dx[rate] = om * om * (command * valve.spool_stroke_m - xh[sp]) - (
                2.0 * valve.damping_ratio * om * xh[rate]
            )

        forces = []
        k = 0
        for c, si, vi in zip(self.cylinders, s, sdot, strict=True):
            a, b = f"{c.name}.A", f"{c.name}.B"
            cbv = h.counterbalance.get(c.name)
            valve_edges(h.valves[c.valve], f"{c.name}.line" if cbv else a, b, cmd[k])
            k += 1
            if cbv is not None:
                line = f"{c.name}.line"
                drop = pt[line] - pt[a]
                q = o.orifice(cbv.area(drop, p[a], p[b]), drop)
                dx[ix[line]] -= q
                dx[ix[a]] += q
                w["counterbalance"] += drop * q
            drop = pt[a] - pt[b]
            q = c.leakage_m3_s_pa * drop
            dx[ix[a]] -= q
            dx[ix[b]] += q
            w["leakage"] += drop * q
            f_fric = c.viscous_friction_n_s_m * vi
            f_stop = c.stop_force(si)
            f_damp = c.stop_damping(si) * vi
            f = p[a] * c.area_a_m2 - p[b] * c.area_b_m2 - f_fric - f_stop - f_damp
            forces.append(f)
            w["friction"] += f_fric * vi
            w["end_stop_damping"] += f_damp * vi
            w["end_stops"] += f_stop * vi
            w["mechanics"] += f * vi
        torque = 0.0
        if self.motor is not None:
            m = self.motor
            valve_edges(h.valves[m.valve], "slew.A", "slew.B", cmd[k])
            om_m = m.gear_ratio * omega
            q = m.flow_per_rad_m3 * om_m
            drop = pt["slew.A"] - pt["slew.B"]
            q_l = m.leakage_m3_s_pa * drop
            q_r = m.cross_relief.flow(o, drop, 0.0) - m.cross_relief.flow(o, -drop, 0.0)
            dx[ix["slew.A"]] -= q + q_l + q_r
            dx[ix["slew.B"]] += q + q_l + q_r
            t_fric = m.viscous_friction_n_m_s * om_m
            torque = m.gear_ratio * (m.flow_per_rad_m3 * drop - t_fric)
            w["leakage"] += drop * q_l
            w["cross_relief"] += drop * q_r
            flows["cross_relief"] = ops.maximum(q_r, -q_r)  # |q_r|
            w["friction"] += t_fric * om_m
            w["mechanics"] += torque * omega
        ac = h.anti_cavitation
        for node in self.make_up:
            # Closed (zero area, zero flow) up to its cracking drop, so no branch on the sign.
            drop = pt_t - pt[node]
            q = o.orifice(check_valve_area(drop, ac.check_area_m2, ac.cracking_pressure_pa), drop)
            dx[ix[node]] += q
            to_tank -= q
            w["anti_cavitation"] += drop * q
        if not parts:
            return dx, forces, torque, None
        w["tank"] = pt_t * to_tank
        # d/dt of the oil's energy: p̃ ẋ on every node, −p dV/dt on the chambers' walls.
        oil_rate = 0.0
        for k_ in vols:
            oil_rate += pt[k_] * dx[ix[k_]]
        for c, vi in zip(self.cylinders, sdot, strict=True):
            oil_rate -= (p[f"{c.name}.A"] * c.area_a_m2 - p[f"{c.name}.B"] * c.area_b_m2) * vi
        w["oil"] = oil_rate
        sd = sl = se = 0.0
        for v, command in zip(self.valves, cmd, strict=True):
            x_v, r = xh[ix[f"{v.name}.spool"]], xh[ix[f"{v.name}.spool_rate"]]
            sd += v.spring_n_m * command * v.spool_stroke_m * r
            sl += v.damper_n_s_m * r * r
            se += v.spool_mass_kg * r * dx[ix[f"{v.name}.spool_rate"]] + v.spring_n_m * x_v * r
        w["spool_drive"], w["spool_damping"], w["spool"] = sd, sl, se
        for key, value in flows.items():
            w[f"flow.{key}"] = value
        return dx, forces, torque, w

    def energy(self, xh, s) -> dict[str, float]:
        """Stored energies [J]: ``oil`` (all nodes), ``end_stops``, ``spools``, at the state
        xh (n,) and piston positions s (floats; or xh (n, k), s arrays (k,): k samples)."""
        beta = self.h.oil.bulk_modulus_pa
        e_oil = sum(
            oil.chamber_energy_j(xh[self.index[k]], v, beta) for k, v in self.volumes(s).items()
        )
        e_stop = sum(c.stop_energy(si) for c, si in zip(self.cylinders, s, strict=True))
        e_sp = 0.0
        for v in self.valves:
            x_v = xh[self.index[f"{v.name}.spool"]]
            r = xh[self.index[f"{v.name}.spool_rate"]]
            e_sp += 0.5 * v.spool_mass_kg * r * r + 0.5 * v.spring_n_m * x_v * x_v
        return {"oil": e_oil, "end_stops": e_stop, "spools": e_sp}


#: Power flows [W] that leave the circuit as heat.
LOSSES = (
    "relief", "cross_relief", "pump_leakage", "valves", "counterbalance", "anti_cavitation",
    "leakage", "friction", "end_stop_damping",
)  # fmt: skip


class CylinderBench:
    """One cylinder and its circuit (no slew motor) lifting a mass m [kg] straight up:
    m s̈ = F − m g. State (s [m], ṡ [m/s], circuit state); the bond graph is
    :func:`bgcrane.graphs.cylinder_bench`.

    Args:
        hydraulics: the parameters.
        cylinder: the cylinder's name.
        mass_kg: the load [kg] (> 0).
        gravity_m_s2: g [m/s²] (≥ 0).
    """

    def __init__(self, hydraulics: Hydraulics, cylinder: str, mass_kg: float, *, gravity_m_s2=9.81):
        if not (math.isfinite(mass_kg) and mass_kg > 0):
            raise InputError("mass_kg", "a positive mass [kg]", mass_kg)
        self.circuit = Circuit(hydraulics, [cylinder], slew=False)
        self.cylinder = self.circuit.cylinders[0]
        self.mass_kg = float(mass_kg)
        self.gravity_m_s2 = float(gravity_m_s2)
        self.n = 2 + self.circuit.n

    def rates(self, t: float, x, u, *, parts: bool = False):
        """(ẋ (n,), the cylinder's force [N] (1,), the circuit's powers or None) at state x
        (n,) with valve commands u."""
        dxh, f, _, w = self.circuit.evaluate(x[2:], x[:1], x[1:2], 0.0, u, parts=parts)
        out = np.empty(self.n)
        out[0] = x[1]
        out[1] = f[0] / self.mass_kg - self.gravity_m_s2
        out[2:] = dxh
        return out, f, w

    def rhs(self, t: float, x, u) -> np.ndarray:
        """ẋ (n,) at state x (n,) with valve commands u."""
        return self.rates(t, x, u)[0]

    def holding_state(self, s_m: float, *, supply_pa: float | None = None) -> np.ndarray:
        """At rest at s [m]: the piston side holding m g, the rod side and the lines at tank
        pressure, the pump line at ``supply_pa`` (default the tank's)."""
        c = self.cylinder
        h = self.circuit.h
        tank = h.tank_pressure_pa
        p_a = (self.mass_kg * self.gravity_m_s2 + tank * c.area_b_m2) / c.area_a_m2
        pressures = dict.fromkeys(self.circuit.volumes([s_m]), tank)
        pressures[f"{c.name}.A"] = p_a
        if f"{c.name}.line" in pressures:
            pressures[f"{c.name}.line"] = p_a
        if supply_pa is not None:
            pressures["pump"] = supply_pa
        return np.concatenate([[s_m, 0.0], self.circuit.oil_state(pressures, [s_m])])

    def piston_positions(self, x) -> list[float]:
        """[s] [m] at state x."""
        return [float(x[0])]

    def energy(self, x) -> dict[str, float]:
        """Stored energies [J]: the mass's ``kinetic`` and ``gravity`` (m g s), the circuit's
        ``oil`` and ``end_stops``, and their ``total`` (the spools, signals, left out)."""
        e = self.circuit.energy(x[2:], x[:1])
        out = {
            "kinetic": 0.5 * self.mass_kg * float(x[1]) ** 2,
            "gravity": self.mass_kg * self.gravity_m_s2 * float(x[0]),
            "oil": e["oil"],
            "end_stops": e["end_stops"],
        }
        out["total"] = sum(out.values())
        return out


class HydraulicCrane:
    """The crane of :class:`bgcrane.crane.system.CraneSystem` driven by its circuit: the
    actuator efforts u = (slew torque, cylinder forces) come from the oil.

    State X = (q (6), v (6), circuit state (n_c)): q, v the crane system's (joints, payload),
    piston positions s = L(θ) − L_retracted and rates ṡ = dL/dθ θ̇ from the seed's
    triangles (:mod:`bgcrane.crane.cylinders`). The bond graph is
    :func:`bgcrane.graphs.crane_hydraulic`.

    Args:
        system: the crane system (default ``CraneSystem()``, fixed base, no winch).
        hydraulics: the parameters (default :func:`load_hydraulics`).
    """

    def __init__(self, system=None, hydraulics: Hydraulics | None = None):

        self.system = CraneSystem() if system is None else system
        if self.system.vessel is not None or self.system.winch is not None:
            raise InputError("system", "a crane on fixed ground without a winch", "vessel/winch")
        self.hydraulics = (
            load_hydraulics(equipment=self.system.equipment) if hydraulics is None else hydraulics
        )
        self.circuit = Circuit(self.hydraulics)
        eq = self.system.equipment
        order = list(eq.cylinders)
        if [c.name for c in self.circuit.cylinders] != order:
            raise InputError("hydraulics", f"cylinders in the equipment's order {order}", None)
        self.triangles = [planar_triangle(self.system.model.chain, eq.cylinders[c]) for c in order]
        self.motor_joint = self.system.model.joint_names.index(eq.slew_motor.joint)
        self.n = 12 + self.circuit.n

    def piston_positions(self, x) -> list[float]:
        """Piston positions s [m] at state X."""
        return self.pistons(x[:6], x[6:12])[0]

    def pistons(self, q, v) -> tuple[list[float], list[float]]:
        """Piston positions s [m] and rates ṡ [m/s] at joint state q, v (floats, or the code
        generator's tracers for a kernel)."""
        s, sd = [], []
        for c, tri in zip(self.circuit.cylinders, self.triangles, strict=True):
            th, rate = q[tri.joint_index], v[tri.joint_index]
            length, arm = tri.length(th), tri.transmission(th)
            if not isinstance(th, Var):
                length, arm, rate = float(length), float(arm), float(rate)
            s.append(length - c.retracted_length_m)
            sd.append(arm * rate)
        return s, sd

    def efforts(self, x, u, *, parts: bool = False):
        """(u_act (3,) = (slew torque [N m], cylinder forces [N]), ẋ of the circuit, powers)."""
        q, v = x[:6], x[6:12]
        s, sd = self.pistons(q, v)
        dxh, f, torque, w = self.circuit.evaluate(
            x[12:], s, sd, float(v[self.motor_joint]), u, parts=parts
        )
        return np.concatenate([[torque], f]), dxh, w

    def rates(self, t: float, x, u, *, parts: bool = False):
        """(Ẋ (n,), the efforts u_act (3,), the circuit's powers or None) at state X (n,) with
        valve commands u."""
        act, dxh, w = self.efforts(x, u, parts=parts)
        out = np.empty(self.n)
        out[:6] = x[6:12]
        out[6:12] = self.system.acceleration(x[:6], x[6:12], act)
        out[12:] = dxh
        return out, act, w

    def rhs(self, t: float, x, u) -> np.ndarray:
        """Ẋ (n,) at state X (n,) with valve commands u."""
        return self.rates(t, x, u)[0]

    def holding_state(self, theta, *, supply_pa: float | None = None) -> np.ndarray:
        """At rest at joint angles θ (3,) with the payload hanging still: each cylinder's piston
        side at the pressure that holds the crane (rod side and lines at tank pressure), the
        slew lines at tank pressure, the pump line at ``supply_pa`` (default the tank's).

        Raises:
            InputError: if holding the crane there takes a pressure above the relief setting
                (or a pull on a cylinder), naming the cylinder.
        """
        sysm = self.system
        q, v = sysm.hanging_state(theta)
        a0 = sysm.acceleration(q, v, np.zeros(3))
        m = sysm.model.mass_matrix(q[:3])
        need = -m @ a0[:3]  # T u = −M q̈(u = 0)
        h = self.hydraulics
        tank = h.tank_pressure_pa
        s, _ = self.pistons(q, v)
        pressures = dict.fromkeys(self.circuit.volumes(s), tank)
        for c, tri in zip(self.circuit.cylinders, self.triangles, strict=True):
            force = float(need[tri.joint_index]) / float(tri.transmission(q[tri.joint_index]))
            p_a = (force + tank * c.area_b_m2) / c.area_a_m2
            if not (tank <= p_a <= h.relief.cracking_pressure_pa):
                raise InputError(
                    f"theta (holding with {c.name})",
                    f"a pose the cylinder holds between the tank pressure and the relief "
                    f"setting {h.relief.cracking_pressure_pa} Pa",
                    p_a,
                )
            pressures[f"{c.name}.A"] = p_a
            if f"{c.name}.line" in pressures:
                pressures[f"{c.name}.line"] = tank
        if supply_pa is not None:
            pressures["pump"] = supply_pa
        return np.concatenate([q, v, self.circuit.oil_state(pressures, s)])

    def energy(self, x) -> dict[str, float]:
        """Stored energies [J]: the crane system's (kinetic, gravity, wire), the circuit's
        (oil, end stops), and ``total`` (without the spools, which are signals)."""
        out = dict(self.system.energies(x[:6], x[6:12]))
        s, _ = self.pistons(x[:6], x[6:12])
        e = self.circuit.energy(x[12:], s)
        out["oil"], out["end_stops"] = e["oil"], e["end_stops"]
        out["total"] = out["total"] + e["oil"] + e["end_stops"]
        return out


def _losses(w: dict) -> float:
    return sum(w[k] for k in LOSSES)


def _sparsity(rhs, y0: np.ndarray, n: int, off: int, circ: Circuit) -> np.ndarray:
    """The (n + 3, n + 3) pattern of ∂ẏ/∂y (see :func:`simulate`), without the work rows."""
    rng = np.random.default_rng(0)
    pattern = np.zeros((y0.size, y0.size), dtype=bool)
    for _ in range(3):
        y = y0.copy()
        y[off : off + circ.n] *= 1.0 + 1e-3 * rng.standard_normal(circ.n)
        y[: off // 2] += 1e-3 * rng.standard_normal(off // 2)
        y[off // 2 : off] += 1e-2 * rng.standard_normal(off // 2)
        for v in circ.valves:
            i = off + circ.index[f"{v.name}.spool"]
            y[i] = v.spool_stroke_m * rng.choice([-0.6, 0.6])
        for j in range(n):
            h = 1e-6 * max(abs(y[j]), 1e-3)
            e = np.zeros(y.size)
            e[j] = h
            pattern[:, j] |= rhs(0.0, y + e) != rhs(0.0, y - e)
    pattern[n:, :] = False
    pattern[np.arange(y0.size), np.arange(y0.size)] = True
    return pattern


def absolute_tolerances(plant) -> np.ndarray:
    """The integrators' absolute tolerances of a plant's state with its three work states,
    shape (plant.n + 3,): 1e-9 for the mechanics and the spools [m, rad, m/s], 1e-13 m³ for
    the oil volumes, 1e-6 J for the works."""
    circ = plant.circuit
    off = plant.n - circ.n
    atol = np.full(plant.n + 3, 1e-9)
    atol[off : off + circ.n] = [
        1e-9 if k.endswith(("spool", "spool_rate")) else 1e-13 for k in circ.names
    ]
    atol[-3:] = 1e-6
    return atol


def simulate(
    plant,
    x0,
    commands,
    t_final_s: float,
    *,
    samples: int = 401,
    method: str = "Radau",
    rtol: float = 1e-9,
) -> dict[str, np.ndarray]:
    """Integrate a :class:`HydraulicCrane` or :class:`CylinderBench` with a stiff (implicit,
    adaptive) scipy integrator, with the work of the pump and of every loss as extra states
    so that the energy balance can be closed over the run.

    Args:
        plant: the plant.
        x0: initial state (plant.n,).
        commands: function t [s] -> valve commands (dict valve -> [-1, 1]).
        t_final_s: duration [s].
        samples: output times (evenly spaced, both ends included).
        method: 'Radau', 'BDF' or 'LSODA' (scipy.integrate.solve_ivp).
        rtol: relative tolerance.

    Returns:
        ``t`` (k,), ``x`` (k, n), ``efforts`` (k, n_act: the crane's (slew torque, cylinder
        forces), the bench's force), ``energy`` (k,) stored [J], ``pump_work``,
        ``loss_work`` (circuit and, on the crane, the wire's damper), ``tank_work`` (k,) [J],
        the powers of :meth:`Circuit.evaluate` (k,) each, ``pressure.<node>`` (k,) [Pa],
        ``nfev`` and ``njev``.

    Raises:
        NumericalError: if the integrator fails.
    """
    from scipy.integrate import solve_ivp

    if method not in ("Radau", "BDF", "LSODA"):
        raise InputError("method", "'Radau', 'BDF' or 'LSODA'", method)
    crane = isinstance(plant, HydraulicCrane)
    circ = plant.circuit
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (plant.n,):
        raise InputError("x0", f"shape ({plant.n},)", x0.shape)
    off = 12 if crane else 2
    circ.check_spools(x0[off:])

    def parts(t: float, x: np.ndarray):
        xdot, act, w = plant.rates(t, x, commands(t), parts=True)
        mech = float(plant.system.dissipation_power(x[:6], x[6:12])) if crane else 0.0
        return act, xdot, w, mech

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        _, xdot, w, mech = parts(t, y[: plant.n])
        return np.concatenate([xdot, [w["pump"], _losses(w) + mech, w["tank"]]])

    atol = absolute_tolerances(plant)
    t_eval = np.linspace(0.0, float(t_final_s), int(samples))
    y0 = np.concatenate([x0, np.zeros(3)])
    extra = {}
    if method != "LSODA":
        # Which states each rate depends on, from central differences at a few states with
        # every valve part open (so that no orifice hides a dependence), the work states
        # left out (nothing depends on them; their rows only integrate): the finite-
        # difference Jacobian then needs a handful of column groups instead of n.
        extra["jac_sparsity"] = _sparsity(rhs, y0, plant.n, off, circ)
    # Nothing depends on the work states, so scipy's finite-difference Jacobian keeps growing
    # its step for their (empty) columns until it overflows: harmless (those columns are
    # never used), silenced here only.
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(
            rhs,
            (0.0, float(t_final_s)),
            y0,
            method=method,
            t_eval=t_eval,
            rtol=rtol,
            atol=atol,
            **extra,
        )
    if not sol.success:
        raise NumericalError(f"{method} failed: {sol.message}", time_s=float(sol.t[-1]))
    out: dict[str, np.ndarray] = {"t": sol.t, "x": sol.y[: plant.n].T}
    out["pump_work"], out["loss_work"], out["tank_work"] = sol.y[-3], sol.y[-2], sol.y[-1]
    rows = [parts(t, x) for t, x in zip(sol.t, out["x"], strict=True)]
    out["efforts"] = np.array([r[0] for r in rows])
    for key in rows[0][2]:
        out[key] = np.array([r[2][key] for r in rows])
    out["mechanical_losses"] = np.array([r[3] for r in rows])
    names = list(circ.volumes([0.0] * len(circ.cylinders)))
    for k in names:
        out[f"pressure.{k}"] = np.empty(len(sol.t))
    energy = np.empty(len(sol.t))
    for i, x in enumerate(out["x"]):
        energy[i] = plant.energy(x)["total"]
        for k, p in circ.pressures(x[off:], plant.piston_positions(x)).items():
            out[f"pressure.{k}"][i] = p
    out["energy"] = energy
    out["nfev"], out["njev"] = np.array(sol.nfev), np.array(sol.njev)
    return out
