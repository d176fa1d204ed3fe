"""The plants the circuit drives: :class:`CylinderBench` (one cylinder on a mass) and
:class:`HydraulicCrane` (the crane moved by oil), and the losses they account."""

from __future__ import annotations

import math

import numpy as np

from bgcrane.crane.cylinders import planar_triangle
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError
from bgcrane.hydraulics.circuit import Circuit
from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.parameters import Hydraulics
from bgcrane.numerics.codegen import Var

__all__ = [
    "LOSSES",
    "CylinderBench",
    "HydraulicCrane",
]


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
