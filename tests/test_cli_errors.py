"""The validate CLI on bad model files: one line on stderr, no traceback, exit status 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from validate import cli

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

INERTIA = '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
LINK_A = f'<link name="a"><inertial><mass value="{{m}}"/>{INERTIA}</inertial></link>'
JOINT = (
    '<joint name="j1" type="{t}"><parent link="base"/><child link="a"/>'
    '<origin xyz="0 0 0.5"/><axis xyz="{axis}"/></joint>'
)


def robot(mass="1", jtype="revolute", axis="0 1 0", head="", link=None):
    """A one-joint URDF with the given mass, joint type and axis."""
    a = LINK_A.format(m=mass) if link is None else link
    return (
        f'<?xml version="1.0"?>{head}<robot name="r"><link name="base"/>{a}'
        f"{JOINT.format(t=jtype, axis=axis)}</robot>"
    )


#: Bad files and a fragment each one-line message must hold (the file name is checked too).
BAD = {
    "not_xml": ("this is not XML", "not well-formed XML"),
    "truncated": (robot()[:70], "truncated"),
    "bomb": (
        robot(head='<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>'),
        "DOCTYPE",
    ),
    "negative_mass": (robot(mass="-1"), "negative"),
    "nan": (robot(mass="nan"), "finite"),
    "unknown_joint": (robot(jtype="hinge"), "unknown joint type"),
    "zero_axis": (robot(axis="0 0 0"), "zero length"),
    "singular": (robot(link='<link name="a"/>'), "singular"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_exits_2_with_one_line(tmp_path, capsys, case):
    """validate --urdf BAD returns 2 and prints exactly one line on stderr that names the file
    and the fault, with no traceback, and nothing on stdout."""
    text, fragment = BAD[case]
    p = tmp_path / f"{case}.urdf"
    p.write_text(text)
    status = cli.main(["--urdf", str(p), "--samples", "1"])
    out, err = capsys.readouterr()
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("validate: error: ")
    assert p.name in lines[0] and fragment in lines[0]
    assert "Traceback" not in err and out == ""


def test_missing_file_exits_2(tmp_path, capsys):
    """A URDF path that does not exist: exit 2, one line saying 'not found'."""
    status = cli.main(["--urdf", str(tmp_path / "nowhere.urdf")])
    _, err = capsys.readouterr()
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and "not found" in err


def test_debug_shows_the_traceback(tmp_path):
    """With --debug the error propagates (so Python prints its traceback) instead of the line."""
    from bgcrane.errors import ModelFileError

    p = tmp_path / "bad.urdf"
    p.write_text(robot(mass="-1"))
    with pytest.raises(ModelFileError, match="negative"):
        cli.main(["--urdf", str(p), "--debug"])


def test_module_entry_point_in_a_subprocess(tmp_path):
    """``python -m validate.cli --urdf BAD`` as a user runs it: status 2, one stderr line, no
    traceback (checks the real exit status and that nothing else is printed at import)."""
    p = tmp_path / "nan.urdf"
    p.write_text(robot(mass="inf"))
    run = subprocess.run(
        [sys.executable, "-m", "validate.cli", "--urdf", str(p)],
        capture_output=True,
        text=True,
        timeout=60,  # the interpreter's start and imports take ~1 s; a hang is caught
        cwd=Path(cli.__file__).resolve().parents[1],
    )
    assert run.returncode == 2, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "nan.urdf" in run.stderr and "finite" in run.stderr
    assert "Traceback" not in run.stderr and run.stdout == ""
