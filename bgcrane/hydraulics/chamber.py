"""The hydraulic chamber as a bond-graph element: :class:`Chamber`, a volume of oil (the
compressible C-field of a circuit, its laws :mod:`bgcrane.laws.oil`), built into graphs by
:mod:`bgcrane.graphs.hydraulic`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from bgcrane.bondgraph.core import Element, Env, Equation, derivative_output, scalar
from bgcrane.errors import InputError, NumericalError
from bgcrane.laws import oil

if TYPE_CHECKING:
    from bgcrane.bondgraph.graph import BondGraph

__all__ = ["Chamber"]


class Chamber(Element):
    """A volume of oil: the compressible C of a hydraulic circuit, a C-field that conserves
    energy exactly even when a piston changes its volume.

    The oil has a constant bulk modulus β: ρ = ρ₀ e^{p/β}, p the gauge pressure against the
    tank (where ρ = ρ₀). The state x [m³] is the oil's volume at tank pressure (its mass / ρ₀):
    the integral of the flow on port 'oil', a standard-volume flow ṁ/ρ₀ [m³/s]. The chamber's
    volume V [m³] is a constant, or a function of the env (a cylinder chamber, V = V₀ + A s(θ));
    then the port 'wall' carries V's rate, flow −dV/dt [m³/s] (in when the piston compresses
    the oil) and effort p. With

        p = β ln(x/V),   p̃ = β (1 − V/x),   E = β (V ln(V/x) − V + x) ≥ 0,

    ∂E/∂x = p̃ and ∂E/∂V = −p, so dE/dt = p̃ ẋ + p (−dV/dt): the power in at both ports. The
    effort on 'oil' is p̃ = ρ₀∫₀ᵖ dp'/ρ = β(1 − e^{−p/β}) = p − p²/(2β) + …, the work a pressure
    p does on a standard volume of oil (Bernoulli's ∫dp/ρ); with p·Q on the oil port and a
    volume-dependent capacitance V/β instead, the energy balance does not close (it leaks
    V̇ p²/(2β)). The locked-oil stiffness is −∂p/∂V|ₓ = β/V exactly, at any pressure.

    The builder of a graph must make the wall's flow the rate of ``volume_fn``: a cylinder's
    TF of area A on the piston's rate ṡ, with V = V₀ + A s.

    Args:
        name: element name.
        bulk_modulus_pa: β [Pa] (> 0).
        volume: V [m³], a positive constant (then no 'wall' port) or a function of the env.

    State: (x,) [m³].
    """

    kind = "C"
    state_size = 1
    power_in = True

    def __init__(self, name: str, bulk_modulus_pa: float, volume: Any):
        super().__init__(name)
        beta = float(bulk_modulus_pa)
        if not (np.isfinite(beta) and beta > 0):
            raise InputError(f"bulk modulus of {name}", "a positive number [Pa]", bulk_modulus_pa)
        if not callable(volume):
            v = float(volume)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"volume of {name}", "a positive number [m^3]", volume)
        self.bulk_modulus_pa = beta
        self.volume = volume
        self.ports = {"oil": 1, "wall": 1} if callable(volume) else {"oil": 1}
        self.storage_ports = {"oil": "f"}
        self.fixed_ports = {"wall": "f"} if callable(volume) else {}

    def volume_m3(self, env: Env | None) -> float:
        """V [m³] in ``env`` (computed once per evaluation)."""
        if not callable(self.volume):
            return float(self.volume)
        v = env.memo(("V", self.name), lambda: scalar(self.volume(env)))
        if env.traced:  # no branch on a traced value: a volume <= 0 gives NaN (log), checked
            return v  # on the states of the compiled rollout
        if not v > 0:
            raise NumericalError(
                f"chamber {self.name}: volume {v:.6g} m^3 is not positive (a piston beyond its "
                "end stop into the dead volume)",
                time_s=env.t,
            )
        return v

    def pressure(self, x: float, volume_m3: float) -> float:
        """p = β ln(x/V) [Pa] at state x [m³] and volume V [m³] (:mod:`bgcrane.laws.oil`)."""
        return oil.pressure_pa(x, volume_m3, self.bulk_modulus_pa)

    def work_pressure(self, x: float, volume_m3: float) -> float:
        """p̃ = β (1 − e^{−p/β}) [Pa], the effort on 'oil'."""
        return oil.work_pressure_pa(self.pressure(x, volume_m3), self.bulk_modulus_pa)

    def energy(self, x: float, volume_m3: float) -> float:
        """E = β (V ln(V/x) − V + x) [J]."""
        return oil.chamber_energy_j(x, volume_m3, self.bulk_modulus_pa)

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list, list]:
        """The efforts out of both ports from the state and the volume; ẋ is the oil's flow."""
        b_oil = graph.bond_at(self, "oil")
        if analysis.receives(b_oil, self) != "f":
            return [derivative_output(self, b_oil, "f")], None

        def x_of(env: Env) -> float:
            if env.traced:  # as volume_m3: x <= 0 gives NaN
                return env.state(self.name)[0]
            x = float(env.state(self.name)[0])
            if not x > 0:
                raise NumericalError(
                    f"chamber {self.name}: oil content {x:.6g} m^3 is not positive", time_s=env.t
                )
            return x

        eqs = [
            Equation(
                self.name,
                (b_oil.index, "e"),
                [],
                lambda v, env: np.array([self.work_pressure(x_of(env), self.volume_m3(env))]),
            )
        ]
        if "wall" in self.ports:
            b_wall = graph.bond_at(self, "wall")
            eqs.append(
                Equation(
                    self.name,
                    (b_wall.index, "e"),
                    [],
                    lambda v, env: np.array([self.pressure(x_of(env), self.volume_m3(env))]),
                )
            )
        return eqs, [(b_oil.index, "f")]
