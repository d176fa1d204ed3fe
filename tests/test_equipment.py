"""The equipment reader returns typed values and names file, key and value on errors."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from bgcrane.errors import ModelFileError
from bgcrane.io.equipment import equipment_path, load_equipment


def test_shipped_values():
    """The shipped file reads into the seed's quantities: A = 0.6·π·d²/4, k = EA/l,
    c_d = 0.25·2√(mk), computed here by hand from the file's numbers."""
    eq = load_equipment()
    area = 0.6 * math.pi * 0.036**2 / 4
    k = 1.0e11 * area / 15.0
    assert eq.wire.stiffness_n_m == pytest.approx(k, rel=1e-15)
    assert eq.wire_damping_n_s_m == pytest.approx(0.25 * 2 * math.sqrt(20000.0 * k), rel=1e-15)
    assert list(eq.cylinders) == ["boom_cylinder", "jib_cylinder"]
    np.testing.assert_array_equal(eq.cylinders["jib_cylinder"].rod_point_m, [1.4, 0.0, -0.5])
    assert eq.slew_motor.joint == "slew"
    assert eq.payload.inertia_kg_m2 == pytest.approx(0.4 * 20000 * 0.8**2, rel=1e-15)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("diameter_m = 0.036", "diameter_m = -0.036", "wire.diameter_m"),
        ("mass_kg = 20000.0", 'mass_kg = "heavy"', "payload.mass_kg"),
        (
            "rod_point_m = [3.8, 0.0, -0.7]",
            "rod_point_m = [3.8, 0.0]",
            "cylinders.boom_cylinder.rod_point_m",
        ),
        ("unstretched_length_m = 15.0\n", "", "wire.unstretched_length_m"),
    ],
)
def test_bad_values_name_file_key_value(tmp_path, old, new, key):
    """A bad or missing value raises ModelFileError naming the file and the key."""
    text = equipment_path().read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ModelFileError) as info:
        load_equipment(bad)
    assert info.value.path == str(bad)
    assert info.value.element == key


def test_missing_and_malformed_files(tmp_path):
    """A missing file and a file that is not TOML raise ModelFileError."""
    with pytest.raises(ModelFileError, match="not found"):
        load_equipment(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[wire\n")
    with pytest.raises(ModelFileError, match="TOML"):
        load_equipment(bad)


#: Steel cylinders as models/README.md ("Cylinder masses") states them: density [kg/m^3], and
#: the proportions of the bore D that size the wall, the base end cap, the piston and the gland.
STEEL_KG_M3 = 7850.0
WALL, CAP, PISTON, GLAND = 0.1, 0.25, 0.5, 0.5


def _solid(outer_m, inner_m, x0_m, x1_m):
    """Mass, COM and (axial, transverse) inertia about the COM of a steel tube (inner 0: a
    solid cylinder) from x0 to x1 on its axis."""
    h = x1_m - x0_m
    m = STEEL_KG_M3 * math.pi * (outer_m**2 - inner_m**2) * h
    r2 = outer_m**2 + inner_m**2
    return m, (x0_m + x1_m) / 2, m * r2 / 2, m * (3 * r2 + h**2) / 12


def _assembly(parts):
    m = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / m
    axial = sum(p[2] for p in parts)
    transverse = sum(p[3] + p[0] * (p[1] - com) ** 2 for p in parts)
    return m, com, axial, transverse


@pytest.mark.parametrize("name", ["boom_cylinder", "jib_cylinder"])
def test_cylinder_masses_are_the_stated_steel_geometry(name):
    """The barrel's and rod's masses, COMs and inertias in the file are those of the steel parts
    the README states (bore, rod and stroke from crane_hydraulics.toml), recomputed here with
    the parallel-axis theorem; the file prints 6 significant digits, so each agrees to half a
    unit of the 6th: 5e-6 relative."""
    hyd = tomllib.loads((equipment_path().parent / "crane_hydraulics.toml").read_text())
    h = hyd["cylinders"][name]
    bore, rod, stroke = h["piston_diameter_m"], h["rod_diameter_m"], h["stroke_m"]
    r_out, r_in, r_rod = bore / 2 * (1 + 2 * WALL), bore / 2, rod / 2
    cap, piston, gland = CAP * bore, PISTON * bore, GLAND * bore
    tube = stroke + piston + gland  # the piston reaches the gland at full stroke
    barrel = _assembly(
        [
            _solid(r_out, 0.0, 0.0, cap),  # base end cap, the base pin on its outer face
            _solid(r_out, r_in, cap, cap + tube),
            _solid(r_in, r_rod, cap + tube - gland, cap + tube),
        ]
    )
    bar = stroke + gland  # the rod end at the gland when retracted
    rod_body = _assembly([_solid(r_rod, 0.0, 0.0, bar), _solid(r_in, 0.0, bar, bar + piston)])
    c = load_equipment().cylinders[name]
    assert c.has_mass
    got_barrel = (c.barrel_mass_kg, c.barrel_com_from_base_m, *c.barrel_inertia_kg_m2)
    got_rod = (c.rod_mass_kg, c.rod_com_from_rod_end_m, *c.rod_inertia_kg_m2)
    np.testing.assert_allclose(got_barrel, barrel, rtol=5e-6, atol=0)
    np.testing.assert_allclose(got_rod, rod_body, rtol=5e-6, atol=0)


def test_cylinder_without_mass_keys_is_massless(tmp_path):
    """A cylinder table without the mass keys reads as before: every mass field None."""
    text = equipment_path().read_text()
    head, jib = text.split("[cylinders.jib_cylinder]")
    jib_lines = [
        ln
        for ln in jib.split("\n")
        if not ln.startswith(("barrel_", "rod_mass", "rod_com", "rod_inertia"))
    ]
    path = tmp_path / "massless.toml"
    path.write_text(head + "[cylinders.jib_cylinder]" + "\n".join(jib_lines))
    eq = load_equipment(path)
    jib_cyl = eq.cylinders["jib_cylinder"]
    assert not jib_cyl.has_mass
    assert jib_cyl.rod_mass_kg is None and jib_cyl.barrel_inertia_kg_m2 is None
    np.testing.assert_array_equal(jib_cyl.rod_point_m, [1.4, 0.0, -0.5])
    assert eq.cylinders["boom_cylinder"].has_mass


@pytest.mark.parametrize(
    ("old", "new", "key", "match"),
    [
        ("rod_mass_kg = 1468.90\n", "", "rod_mass_kg", "missing key"),
        ("rod_mass_kg = 1468.90", "rod_mass_kg = -1.0", "rod_mass_kg", "positive"),
        (
            "barrel_inertia_kg_m2 = [81.5692, 2377.81]",
            "barrel_inertia_kg_m2 = [5000.0, 2377.81]",
            "barrel_inertia_kg_m2",
            "axial <= 2",
        ),
        (
            "rod_inertia_kg_m2 = [13.8803, 1684.64]",
            "rod_inertia_kg_m2 = [13.8803]",
            "rod_inertia_kg_m2",
            "axial, transverse",
        ),
    ],
)
def test_bad_cylinder_masses_name_the_key(tmp_path, old, new, key, match):
    """A partial set of mass keys or a bad value names the cylinder's key."""
    text = equipment_path().read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ModelFileError, match=match) as info:
        load_equipment(bad)
    assert info.value.element == f"cylinders.boom_cylinder.{key}"
