"""Typed reader of models/crane_equipment.toml: cylinders, lifting wire, payload, slew motor."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.io.tomlfile import finite_number, read_toml
from bgcrane.paths import data_path

__all__ = [
    "Cylinder",
    "Equipment",
    "Payload",
    "SlewMotor",
    "Wire",
    "equipment_path",
    "load_equipment",
]


def equipment_path() -> Path:
    """The shipped equipment file, ``models/crane_equipment.toml``."""
    return data_path("crane_equipment.toml")


@dataclass(frozen=True)
class SlewMotor:
    """The slew drive: a torque on one joint.

    Attributes:
        joint: the driven joint.
        max_torque_n_m: torque limit [N m].
    """

    joint: str
    max_torque_n_m: float


@dataclass(frozen=True)
class Cylinder:
    """A hydraulic cylinder pushing between a mount on one link and a mount on another.

    Attributes:
        name: the table name (``boom_cylinder``).
        joint: the joint it drives.
        base_link: link of the barrel's mount.
        base_point_m: the mount in the base link's frame [m], shape (3,).
        rod_link: link of the rod's mount.
        rod_point_m: the mount in the rod link's frame [m], shape (3,).
        max_force_n: force limit [N] (positive pushes).
        barrel_mass_kg: mass of the barrel [kg], hinged at the base mount; None (the default,
            with every field below): a massless cylinder, a length between its mounts.
        barrel_com_from_base_m: the barrel's centre of mass on the cylinder axis, from the
            base mount towards the rod mount [m].
        barrel_inertia_kg_m2: the barrel's inertia about its centre of mass, (axial,
            transverse) [kg m^2], shape (2,).
        rod_mass_kg: mass of the rod with its piston [kg], pinned at the rod mount.
        rod_com_from_rod_end_m: the rod's centre of mass on the cylinder axis, from the rod
            mount towards the base mount [m].
        rod_inertia_kg_m2: the rod's inertia about its centre of mass, (axial, transverse)
            [kg m^2], shape (2,).
    """

    name: str
    joint: str
    base_link: str
    base_point_m: np.ndarray
    rod_link: str
    rod_point_m: np.ndarray
    max_force_n: float
    barrel_mass_kg: float | None = None
    barrel_com_from_base_m: float | None = None
    barrel_inertia_kg_m2: np.ndarray | None = None
    rod_mass_kg: float | None = None
    rod_com_from_rod_end_m: float | None = None
    rod_inertia_kg_m2: np.ndarray | None = None

    @property
    def has_mass(self) -> bool:
        """True when the file gives the barrel and the rod as bodies (all six mass keys)."""
        return self.barrel_mass_kg is not None


@dataclass(frozen=True)
class Wire:
    """The lifting wire, a lumped spring-damper (seed section 5).

    Attributes:
        link: link of the wire's upper end (the sheave).
        point_m: the upper end in that link's frame [m], shape (3,).
        diameter_m: nominal diameter d [m].
        e_modulus_pa: Young's modulus E [Pa].
        metallic_area_ratio: metallic share of the circle of diameter d (DNV: 0.6).
        unstretched_length_m: rest length l [m].
        damping_ratio: ratio ζ of critical damping.
    """

    link: str
    point_m: np.ndarray
    diameter_m: float
    e_modulus_pa: float
    metallic_area_ratio: float
    unstretched_length_m: float
    damping_ratio: float

    @property
    def area_m2(self) -> float:
        """Metallic cross section A = ratio · π d² / 4 [m²]."""
        return self.metallic_area_ratio * math.pi * self.diameter_m**2 / 4.0

    @property
    def stiffness_n_m(self) -> float:
        """Axial stiffness k = E A / l [N/m]."""
        return self.e_modulus_pa * self.area_m2 / self.unstretched_length_m

    def damping_n_s_m(self, mass_kg: float) -> float:
        """Damping c_d = ζ · 2 √(m k) [N s/m] for a payload of mass m [kg]."""
        return self.damping_ratio * 2.0 * math.sqrt(mass_kg * self.stiffness_n_m)


@dataclass(frozen=True)
class Payload:
    """The ball payload: a uniform solid sphere.

    Attributes:
        mass_kg: mass [kg].
        radius_m: radius [m].
    """

    mass_kg: float
    radius_m: float

    @property
    def inertia_kg_m2(self) -> float:
        """Moment of inertia of a solid sphere about its centre, 2/5 m r² [kg m²]."""
        return 0.4 * self.mass_kg * self.radius_m**2


@dataclass(frozen=True)
class Equipment:
    """Everything of the crane that URDF cannot hold.

    Attributes:
        path: the file read.
        slew_motor: the slew drive.
        cylinders: the cylinders by name, in file order.
        wire: the lifting wire.
        payload: the payload.
    """

    path: str
    slew_motor: SlewMotor
    cylinders: dict[str, Cylinder]
    wire: Wire
    payload: Payload

    @property
    def wire_damping_n_s_m(self) -> float:
        """The wire's damping c_d with the file's payload mass [N s/m]."""
        return self.wire.damping_n_s_m(self.payload.mass_kg)


#: Largest magnitude of a number in an equipment or hydraulics file: far beyond any physical
#: value of either (the largest, Young's modulus, is ~1e11 Pa), small enough that a square of
#: one (a piston's area) does not overflow (float ** raises OverflowError there).
MAX_MAGNITUDE = 1e100


class _Table:
    """A TOML table with typed getters whose errors name file, key and value."""

    def __init__(self, path: str, where: str, table: object):
        if not isinstance(table, dict):
            raise ModelFileError(path, "expected a table", element=where, value=table)
        self.path, self.where, self.table = path, where, table

    def _get(self, key: str):
        if key not in self.table:
            raise ModelFileError(self.path, "missing key", element=f"{self.where}.{key}")
        return self.table[key]

    def sub(self, key: str) -> _Table:
        return _Table(self.path, f"{self.where}.{key}" if self.where else key, self._get(key))

    def string(self, key: str) -> str:
        value = self._get(key)
        if not isinstance(value, str) or not value:
            raise ModelFileError(
                self.path, "expected a non-empty string", element=f"{self.where}.{key}", value=value
            )
        return value

    def number(self, key: str, *, positive: bool = True, at_most: float | None = None) -> float:
        value = self._get(key)
        where = f"{self.where}.{key}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ModelFileError(self.path, "expected a number", element=where, value=value)
        if not finite_number(value):  # NaN, inf, or an int beyond the float range
            raise ModelFileError(self.path, "expected a finite number", element=where, value=value)
        value = float(value)
        if abs(value) > MAX_MAGNITUDE:
            raise ModelFileError(
                self.path, f"expected a magnitude of at most {MAX_MAGNITUDE:g}", element=where,
                value=value,
            )  # fmt: skip
        if positive and value <= 0.0:
            raise ModelFileError(
                self.path, "expected a positive number", element=where, value=value
            )
        if at_most is not None and value > at_most:
            raise ModelFileError(
                self.path, f"expected at most {at_most}", element=where, value=value
            )
        return value

    def axisymmetric_inertia(self, key: str) -> np.ndarray:
        """(axial, transverse) inertia [kg m^2] of a body symmetric about its axis: both
        positive and axial <= 2 transverse (the triangle inequality I_x <= I_y + I_z)."""
        value = self._get(key)
        where = f"{self.where}.{key}"
        ok = isinstance(value, list) and len(value) == 2 and all(map(finite_number, value))
        ok = ok and all(0.0 < float(x) <= MAX_MAGNITUDE for x in value)
        if not ok:
            raise ModelFileError(
                self.path,
                "expected [axial, transverse], 2 positive finite numbers [kg m^2]",
                element=where,
                value=value,
            )
        axial, transverse = (float(x) for x in value)
        if axial > 2.0 * transverse:
            raise ModelFileError(
                self.path,
                "expected axial <= 2 x transverse (no body has a larger axial inertia)",
                element=where,
                value=value,
            )
        return np.array([axial, transverse])

    def vector(self, key: str) -> np.ndarray:
        value = self._get(key)
        where = f"{self.where}.{key}"
        ok = isinstance(value, list) and len(value) == 3 and all(map(finite_number, value))
        ok = ok and all(abs(float(x)) <= MAX_MAGNITUDE for x in value)
        if not ok:
            raise ModelFileError(
                self.path, "expected a list of 3 finite numbers [m]", element=where, value=value
            )
        return np.array([float(x) for x in value])


#: The optional keys of a cylinder that make it two bodies: all of them or none.
CYLINDER_MASS_KEYS = (
    "barrel_mass_kg",
    "barrel_com_from_base_m",
    "barrel_inertia_kg_m2",
    "rod_mass_kg",
    "rod_com_from_rod_end_m",
    "rod_inertia_kg_m2",
)


def _cylinder_masses(c: _Table) -> dict:
    """The barrel's and the rod's mass keys of a cylinder table: {} when none is given."""
    given = [k for k in CYLINDER_MASS_KEYS if k in c.table]
    if not given:
        return {}
    for key in CYLINDER_MASS_KEYS:
        if key not in c.table:  # one key without the others: a typo or a half-edited file
            raise ModelFileError(
                c.path,
                f"missing key (a cylinder with mass needs all of {', '.join(CYLINDER_MASS_KEYS)})",
                element=f"{c.where}.{key}",
            )
    return {
        key: c.axisymmetric_inertia(key) if key.endswith("inertia_kg_m2") else c.number(key)
        for key in CYLINDER_MASS_KEYS
    }


def load_equipment(path: str | os.PathLike | None = None) -> Equipment:
    """Read the crane's equipment file.

    Args:
        path: the TOML file; None reads the shipped ``models/crane_equipment.toml``.

    Returns:
        The typed equipment.

    Raises:
        ModelFileError: the file is missing, not TOML, or a key is missing or has a bad value
            (the message names the file, the key and the value).
    """
    path = equipment_path() if path is None else Path(path)
    raw = read_toml(path, "equipment file")
    top = _Table(str(path), "", raw)
    motor = top.sub("slew_motor")
    slew = SlewMotor(joint=motor.string("joint"), max_torque_n_m=motor.number("max_torque_n_m"))
    cyl_table = top.sub("cylinders")
    cylinders = {}
    for name in cyl_table.table:
        c = cyl_table.sub(name)
        cylinders[name] = Cylinder(
            name=name,
            joint=c.string("joint"),
            base_link=c.string("base_link"),
            base_point_m=c.vector("base_point_m"),
            rod_link=c.string("rod_link"),
            rod_point_m=c.vector("rod_point_m"),
            max_force_n=c.number("max_force_n"),
            **_cylinder_masses(c),
        )
    w = top.sub("wire")
    wire = Wire(
        link=w.string("link"),
        point_m=w.vector("point_m"),
        diameter_m=w.number("diameter_m"),
        e_modulus_pa=w.number("e_modulus_pa"),
        metallic_area_ratio=w.number("metallic_area_ratio", at_most=1.0),
        unstretched_length_m=w.number("unstretched_length_m"),
        damping_ratio=w.number("damping_ratio", positive=False),
    )
    if wire.damping_ratio < 0.0:
        raise ModelFileError(
            path, "expected a number >= 0", element="wire.damping_ratio", value=wire.damping_ratio
        )
    p = top.sub("payload")
    payload = Payload(mass_kg=p.number("mass_kg"), radius_m=p.number("radius_m"))
    return Equipment(
        path=str(path), slew_motor=slew, cylinders=cylinders, wire=wire, payload=payload
    )
