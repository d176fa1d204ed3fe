"""The hydraulic drive's parameters, one dataclass per component (oil, pump, relief, 4/3
valves, cylinders, anti-cavitation and counterbalance valves, slew motor) and
:class:`Hydraulics`, all of them; SI units as each field says. Read from
``models/crane_hydraulics.toml`` by :mod:`bgcrane.hydraulics.loader`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from bgcrane.errors import InputError
from bgcrane.io.equipment import Equipment
from bgcrane.laws import oil
from bgcrane.numerics.codegen import ops_for
from bgcrane.paths import data_path

__all__ = [
    "PUMP_KINDS",
    "AntiCavitation",
    "Counterbalance",
    "HydraulicCylinder",
    "HydraulicMotor",
    "Hydraulics",
    "Oil",
    "Pump",
    "Relief",
    "Valve",
    "check_valve_area",
    "hydraulics_path",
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
