"""MuJoCo from the URDF alone: without --mjcf, validate compiles the URDF with MuJoCo's own
URDF import (validate/engines/urdf_mujoco.py) and compares geometry and free motion as with an
MJCF."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bgcrane.errors import ModelFileError
from validate.cli import main

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROBOTS = Path(__file__).parent / "data" / "robots"
MENAGERIE = Path(__file__).parent / "data" / "menagerie"


def _run(tmp_path, *args):
    out = tmp_path / "r.json"
    code = main([*args, "--no-audit", "--samples", "30", "--duration", "1", "--quiet", "--out",
                 str(tmp_path / "rep"), "--json", str(out)])  # fmt: skip
    (run,) = json.loads(out.read_text())["models"]
    return code, run


def test_panda_without_mjcf_is_compared_with_mujocos_import_of_its_urdf(tmp_path):
    """A tree with prismatic fingers, one a mimic: MuJoCo's import, with its mimic equality,
    limits and damping dropped, has the URDF's bodies and joints (geometry to round-off) and
    falls as the native model does while round-off alone cannot separate two runs."""
    code, run = _run(tmp_path, "--urdf", str(ROBOTS / "panda.urdf"))
    assert code == 0
    info = run["mjcf_derived"]
    text = " ".join(info["changes"])
    assert "<mimic> of 1 joints dropped ('panda_finger_joint2')" in text
    assert "position limits of 9 joints dropped" in text and "damping" in text
    checks = {c["name"].split("/", 1)[1]: c for c in run["checks"]}
    for name in ("MJCF = URDF: mass matrix (mj_fullM)",
                 "MJCF = URDF: joint anchor in the world [m]",
                 "free_motion: joints native vs MuJoCo [rad]"):  # fmt: skip
        assert checks[name]["passed"], checks[name]
    (scenario,) = run["scenarios"]
    assert 0.0 < scenario["judged_s"] <= scenario["duration_s"]
    assert (tmp_path / "rep" / "panda.mujoco.urdf").is_file()
    assert "derived from the URDF" in (tmp_path / "rep" / "index.html").read_text()


def test_a_urdf_mujoco_refuses_leaves_the_static_checks(tmp_path):
    """finger_edu's lower link has an inertia MuJoCo's import rejects (an eigenvalue not
    positive): the run keeps the static checks, exits 0, and says why MuJoCo is missing."""
    code, run = _run(tmp_path, "--urdf", str(ROBOTS / "finger_edu.urdf"))
    assert code == 0
    assert "finger_lower_link" in run["mjcf_derived"]["error"]
    assert run["mjcf"] is None
    assert not any("MJCF = URDF" in c["name"] for c in run["checks"])


def test_a_model_difference_is_not_hidden_by_the_chaos_horizon(tmp_path):
    """The derived copy with one link 1 % heavier, given as --mjcf: the geometry check and the
    free motion (judged only while round-off cannot separate two runs) both fail."""
    from validate.engines.urdf_mujoco import derive

    copy = tmp_path / "so100.mujoco.urdf"
    derive(ROBOTS / "so100.urdf", copy)
    text = copy.read_text()
    old = '<mass value="0.119226"/>'
    assert text.count(old) == 1
    copy.write_text(text.replace(old, '<mass value="0.12041826"/>'))
    code, run = _run(tmp_path, "--urdf", str(ROBOTS / "so100.urdf"), "--mjcf", str(copy))
    assert code == 1
    failed = {c["name"].split("/", 1)[1] for c in run["checks"] if not c["passed"]}
    assert "MJCF = URDF: body mass [kg]" in failed
    assert "free_motion: joints native vs MuJoCo [rad]" in failed


def test_a_urdf_naming_files_is_not_given_to_mujoco(tmp_path):
    from validate.engines.mujoco_backend import load_model

    with pytest.raises(ModelFileError, match="must name no file"):
        load_model(ROBOTS / "panda.urdf")  # its meshes: MuJoCo would read them


def test_two_files_of_the_same_robot_are_compared_element_by_element(tmp_path):
    """example-robot-data's panda URDF against MuJoCo Menagerie's panda MJCF (written by other
    people, other names): joints paired in order, and a table of every difference with its
    effect on M, exit 1, no crash. Measured: the masses agree exactly; the centres of mass and
    axes below the hand by ~3e-8 (Menagerie's 7-digit quaternion of the hand), effect on M
    ~1e-9; Menagerie adds 0.1 armature to every joint (a few per cent of M), damping 1, the
    fingers' equality, a tendon and 8 actuators."""
    code, run = _run(
        tmp_path, "--urdf", str(ROBOTS / "panda.urdf"), "--mjcf", str(MENAGERIE / "panda.xml")
    )
    assert code == 1
    assert run["failures"] == []
    assert run["joint_pairing"][0] == ["panda_joint1", "joint1"]
    rows = run["mjcf_differences"]
    armature = [r for r in rows if r["quantity"].startswith("armature")]
    assert len(armature) == 9 and all(r["mjcf"] == 0.1 for r in armature)
    assert all(0.01 < r["effect_on_m"] < 0.1 for r in armature)  # 0.1 against |M| of a few
    assert not [r for r in rows if r["quantity"] == "mass [kg]"]
    com = [r for r in rows if r["quantity"] == "centre of mass [m]"]
    assert com and all(r["difference"] < 1e-7 and r["effect_on_m"] < 1e-8 for r in com)
    only = {r["quantity"]: r["mjcf"] for r in rows if r["element"] == "MJCF only"}
    assert only == {"equality constraints": 1, "actuators": 8, "tendons": 1}
    checks = {c["name"].split("/", 1)[1]: c for c in run["checks"]}
    assert checks["MJCF = URDF: body mass [kg]"]["passed"]
    assert not checks["MJCF = URDF: mass matrix (mj_fullM)"]["passed"]


def test_files_whose_joints_differ_in_number_get_a_table_not_a_crash(tmp_path):
    """Menagerie's panda with its second finger welded (the joint, its tendon, equality and
    actuator removed) against the URDF's nine joints: no pairing in order is possible, so the
    joints only one file has are listed by name, the check fails (exit 1), nothing crashes."""
    from lxml import etree

    root = etree.parse(str(MENAGERIE / "panda.xml")).getroot()
    for xpath in ('.//joint[@name="finger_joint2"]', ".//tendon", ".//equality",
                  './/general[@tendon="split"]', ".//keyframe"):  # fmt: skip
        for el in root.findall(xpath):
            el.getparent().remove(el)
    mjcf = tmp_path / "panda_one_finger.xml"
    mjcf.write_bytes(etree.tostring(root))
    code, run = _run(tmp_path, "--urdf", str(ROBOTS / "panda.urdf"), "--mjcf", str(mjcf))
    assert code == 1
    assert run["failures"] == []
    rows = run["mjcf_differences"]
    assert rows[0]["urdf"] == 9 and rows[0]["mjcf"] == 8
    only_urdf = {r["element"] for r in rows if r["quantity"] == "only in the URDF"}
    only_mjcf = {r["element"] for r in rows if r["quantity"] == "only in the MJCF"}
    # Every URDF joint is named panda_*, every Menagerie joint otherwise: none match by name.
    assert "joint 'panda_finger_joint2'" in only_urdf and len(only_urdf) == 9
    assert "joint 'finger_joint1'" in only_mjcf and len(only_mjcf) == 8
    (check,) = [c for c in run["checks"] if c["group"] == "geometry"]
    assert not check["passed"] and check["error"] == 17
