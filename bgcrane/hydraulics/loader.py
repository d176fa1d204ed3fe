"""``models/crane_hydraulics.toml`` (or your file) read into :class:`Hydraulics`: every key
checked, a bad value a one-line error naming the file, key and value."""

from __future__ import annotations

import os
from dataclasses import fields
from pathlib import Path

from bgcrane.errors import ModelFileError
from bgcrane.hydraulics.parameters import (
    PUMP_KINDS,
    AntiCavitation,
    Counterbalance,
    HydraulicCylinder,
    HydraulicMotor,
    Hydraulics,
    Oil,
    Pump,
    Relief,
    Valve,
    hydraulics_path,
)
from bgcrane.io.equipment import Equipment, _Table, load_equipment
from bgcrane.io.tomlfile import read_toml

__all__ = [
    "load_hydraulics",
]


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
