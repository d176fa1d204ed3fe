"""The equipment reader returns typed values and names file, key and value on errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bgcrane.equipment import equipment_path, load_equipment
from bgcrane.errors import ModelFileError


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
