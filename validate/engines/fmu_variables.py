"""The crane FMU's interface (:mod:`validate.engines.fmu_export`): its model identifier and
its variables, each (name, causality, variability, unit, description) with its index as the
value reference: the efforts in, the state, tension, sheave and flows out, the wire's and
payload's parameters, the initial state, and the vessel's motion in (NED, zyx Euler)."""

from __future__ import annotations

__all__ = ["FMU_MODEL", "VARIABLES", "VESSEL_DOFS"]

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
