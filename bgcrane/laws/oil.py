"""Hydraulic oil of constant bulk modulus: pressure, work pressure and stored energy of a chamber,
and the orifice law. One source for the circuit's state equations and its bond graph.

The oil's density is ρ = ρ₀ e^{p/β} (constant bulk modulus β [Pa]; p the gauge pressure against
the tank, where ρ = ρ₀). A chamber holds oil whose volume at tank pressure is x [m³] (its mass
/ ρ₀) in a volume V [m³]: p = β ln(x/V). Flows are standard-volume flows ṁ/ρ₀ [m³/s], and the
effort that does work on them is p̃ = ρ₀∫₀ᵖ dp'/ρ = β(1 − e^{−p/β}) (the "work pressure"): with
E = β (V ln(V/x) − V + x), ∂E/∂x = p̃ and ∂E/∂V = −p, so a circuit of chambers, orifices and
pistons conserves energy exactly.

Each law takes floats, numpy arrays or the code generator's tracers alike
(:func:`bgcrane.numerics.codegen.ops_for` picks the math hooks from the arguments), so that the
circuit's compiled kernel is traced from these very functions.
"""

from __future__ import annotations

import math

from bgcrane.numerics.codegen import ops_for

__all__ = [
    "chamber_energy_j",
    "orifice_flow_m3_s",
    "pressure_from_work_pa",
    "pressure_pa",
    "work_pressure_pa",
]


def pressure_pa(x_m3: float, volume_m3: float, beta_pa: float) -> float:
    """p = β ln(x/V) [Pa] of oil x [m³] (at tank pressure) held in V [m³]."""
    return beta_pa * ops_for(x_m3, volume_m3).log(x_m3 / volume_m3)


def work_pressure_pa(p_pa: float, beta_pa: float) -> float:
    """p̃ = β (1 − e^{−p/β}) [Pa] at the pressure p [Pa] (= β (1 − V/x) in a chamber)."""
    return -beta_pa * ops_for(p_pa).expm1(-p_pa / beta_pa)


def pressure_from_work_pa(pt_pa: float, beta_pa: float) -> float:
    """p [Pa] from the work pressure p̃ [Pa] (< β): p = −β ln(1 − p̃/β)."""
    return -beta_pa * ops_for(pt_pa).log1p(-pt_pa / beta_pa)


def chamber_energy_j(x_m3: float, volume_m3: float, beta_pa: float) -> float:
    """E = β (V ln(V/x) − V + x) [J] ≥ 0, zero at tank pressure (x = V)."""
    log = ops_for(x_m3, volume_m3).log
    return beta_pa * (volume_m3 * log(volume_m3 / x_m3) - volume_m3 + x_m3)


def orifice_flow_m3_s(
    area_m2: float,
    drop_pa: float,
    *,
    discharge_coefficient: float,
    density_kg_m3: float,
    laminar_pressure_pa: float,
) -> float:
    """Flow [m³/s] through a sharp-edged orifice of area A [m²] at the (work-)pressure drop Δp̃.

    q = C_q A √(2/ρ) Δp̃ / (Δp̃² + p_l²)^{1/4}: for |Δp̃| ≫ p_l the turbulent law
    C_q A √(2|Δp̃|/ρ) sign(Δp̃); near zero linear (laminar), so that the flow has a finite slope
    (Hopsan's signedSquareL). The drop is in work pressure, Bernoulli's ∫dp/ρ for the
    compressible oil; in the incompressible limit it is the pressure drop.
    """
    return (
        discharge_coefficient
        * area_m2
        * math.sqrt(2.0 / density_kg_m3)
        * drop_pa
        / (drop_pa * drop_pa + laminar_pressure_pa * laminar_pressure_pa) ** 0.25
    )
