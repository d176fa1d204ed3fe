"""The inertia check on real robot files (issue 38): the seven robots of example-robot-data that
bgcrane refused before now produce a report naming their failing links, and every robot file
of tests/data and models goes through it.

The robots come from the ``example-robot-data`` package (test extra, with its meshes): their
licences (Tiago's CC-BY-NC-ND among them) let them be installed, not copied here.
"""

from __future__ import annotations

import importlib.metadata
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bgcrane.rigid.plausibility import FLOOR_M
from bgcrane.rigid.urdf_links import check_urdf

pytestmark = pytest.mark.engines  # validate runs Pinocchio

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = Path(
    importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots"
    )
)

#: The seven robots refused before issue 38, with the links the refusal named (README of
#: that time: ANYmal C's front depth camera, Allegro's link_3.0, Romeo's RShoulderYawLink
#: breaking the triangle inequality; Tiago's base_antenna_left_link and Go1's base not
#: positive semi-definite; Bolt's feet with inertia and no mass; iCub's l_ankle_2, whose
#: tensor is round-off of zero: see test_icub_round_off_is_a_point_mass).
REFUSED = {
    "anymal_c": ("anymal_c_simple_description/urdf/anymal.urdf", "depth_camera_front_camera"),
    "allegro": ("allegro_hand_description/urdf/allegro_right_hand.urdf", "link_3.0"),
    "romeo": ("romeo_description/urdf/romeo_small.urdf", "RShoulderYawLink"),
    "tiago": ("tiago_description/robots/tiago.urdf", "base_antenna_left_link"),
    "go1": ("go1_description/urdf/go1.urdf", "base"),
    "bolt": ("bolt_description/robots/bolt.urdf", "FL_FOOT"),
    "icub": ("icub_description/robots/icub.urdf", None),
}


def _raw_tensor(path: Path, link: str) -> tuple[float, np.ndarray]:
    """The mass and tensor a URDF writes for a link, read here with a regular expression
    (independently of bgcrane's reader)."""
    text = path.read_text(encoding="utf-8")
    block = re.search(rf'<link name="{re.escape(link)}"\s*>(.*?)</link>', text, re.S).group(1)
    mass = float(re.search(r'<mass value="([^"]+)"', block).group(1))
    g = {k: float(re.search(rf'{k}="([^"]+)"', block).group(1)) for k in
         ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}  # fmt: skip
    t = np.array(
        [[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
         [g["ixz"], g["iyz"], g["izz"]]]
    )  # fmt: skip
    return mass, t


@pytest.mark.parametrize("robot", sorted(REFUSED))
def test_formerly_refused_robot_gets_a_report_naming_its_failing_links(robot, tmp_path, capsys):
    """Each runs through `validate --urdf` (the inertia check and Pinocchio's static checks)
    into a report: exit 1 where a link is unrealizable, the link named in the check's row, the
    JSON and the report's table; the static checks ran on the file as written."""
    from validate.cli import main

    rel, link = REFUSED[robot]
    urdf = ROBOTS / rel
    out = tmp_path / "report"
    code = main(["--urdf", str(urdf), "--stages", "inertia,static", "--samples", "20",
                 "--out", str(out), "--quiet"])  # fmt: skip
    stdout = capsys.readouterr().out
    doc = json.loads((out / "results.json").read_text())
    (model,) = doc["models"]
    assert model["failures"] == [], model["failures"]
    checks = {c["name"]: c for c in model["checks"]}
    assert any(c["group"] == "static" for c in model["checks"]), "Pinocchio's checks ran"
    html = (out / "index.html").read_text(encoding="utf-8")
    rows = {r["link"]: r for r in model["inertia"]["links"]}
    if link is None:
        return
    # The link is named as unrealizable: its row, the JSON and the report.
    name = f"{model['name']}/inertia: link '{link}' realizable"
    assert name in checks and not checks[name]["passed"]
    assert "principal moments" in checks[name]["note"]
    assert rows[link]["verdict"] == "unrealizable"
    assert link in html
    assert code == 1, stdout[-2000:]
    # What the file writes, read independently, breaks the condition the row names.
    mass, tensor = _raw_tensor(urdf, link)
    moments = np.linalg.eigvalsh(tensor)
    if "semi-definite" in checks[name]["note"]:
        assert moments[0] < 0
    elif "triangle" in checks[name]["note"]:
        assert moments[0] + moments[1] < moments[2]
    else:
        assert mass == 0 and moments[2] > 0


def test_icub_round_off_is_a_point_mass():
    """iCub's l_ankle_2, refused before as not positive semi-definite, writes a tensor whose
    principal moments are ±1.4e-20 kg m^2 on a link of about a kilogram: round-off of zero, far
    below m (1 µm)^2. It now counts as a point mass (realizable), and the plausibility check
    judges it (a point mass cannot reach the link's joints)."""
    urdf = ROBOTS / REFUSED["icub"][0]
    mass, tensor = _raw_tensor(urdf, "l_ankle_2")
    moments = np.linalg.eigvalsh(tensor)
    assert moments[0] < 0 < mass
    assert np.max(np.abs(moments)) < mass * FLOOR_M**2
    (v,) = [v for v in check_urdf(urdf) if v.mass.name == "l_ankle_2"]
    assert v.realizability.passed
    assert v.plausibility.verdict in ("implausible", "impossible")


@pytest.mark.parametrize(
    "urdf",
    sorted(str(p.relative_to(ROOT)) for p in [*ROOT.glob("models/urdf/*.urdf"),
                                              *ROOT.glob("tests/data/*/*.urdf")]),
)  # fmt: skip
def test_every_robot_file_here_goes_through_the_check(urdf):
    """Every robot file of models/ and tests/data/ is judged link by link: each link with an
    <inertial> has a verdict, the shipped models' links are all realizable and plausible."""
    verdicts = check_urdf(ROOT / urdf)
    # one verdict per <inertial> the file writes, counted here without bgcrane's reader
    text = (ROOT / urdf).read_text(encoding="utf-8")
    assert len(verdicts) == len(re.findall(r"<inertial\b", text)) > 0
    for v in verdicts:
        assert v.plausibility.verdict in ("plausible", "implausible", "impossible", "not judged")
    if urdf.startswith("models/"):
        assert all(v.realizability.passed for v in verdicts)
        assert all(v.plausibility.verdict == "plausible" for v in verdicts), [
            (v.mass.name, v.plausibility.reasons) for v in verdicts
        ]


def test_formula_audit_says_when_the_robot_is_impossible(tmp_path):
    """Formulas that agree with the engines on a robot no body could be: the double
    pendulum's link1 given izz = 1e-5 kg m^2 (ixx = 4.08e-4 > iyy + izz = 3.98e-4), which its
    x-axis joint never feels. Every formula still agrees (the engines read the same numbers);
    the audit names the link and exits 1."""
    data = ROOT / "tests" / "data"
    (tmp_path / "robots").mkdir()
    (tmp_path / "formulas").mkdir()
    urdf = (data / "robots" / "double_pendulum.urdf").read_text(encoding="utf-8")
    assert urdf.count('izz="3.6421E-05"') == 1
    (tmp_path / "robots" / "double_pendulum.urdf").write_text(
        urdf.replace('izz="3.6421E-05"', 'izz="1E-05"'), encoding="utf-8"
    )
    formulas = tmp_path / "formulas" / "double_pendulum.toml"
    formulas.write_text(
        (data / "formulas" / "double_pendulum.toml").read_text(encoding="utf-8"),
        encoding="utf-8",
    )
    done = subprocess.run(
        [sys.executable, "-m", "validate.cli", "audit", "--formulas", str(formulas),
         "--samples", "4", "--json", str(tmp_path / "rows.json")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert "Traceback" not in done.stderr, done.stderr
    rows = json.loads((tmp_path / "rows.json").read_text())
    assert rows and all(r["verdict"] == "agrees" for r in rows)
    assert "link1 (unrealizable)" in done.stdout
    assert done.returncode == 1


def test_an_mjcf_mujoco_refuses_for_its_inertia_is_a_finding(tmp_path):
    """--mjcf with a diaginertia breaking the triangle inequality (0.5 > 0.1 + 0.1): MuJoCo
    refuses to compile it (measured, not assumed: the run asks MuJoCo), which used to be bad
    input (exit 2). Now the inertia check names the body in the URDF and in the MJCF, the static
    checks run without MuJoCo, and the run exits 1."""
    import mujoco

    body = '<inertial pos="0 0 -0.5" mass="1" diaginertia="0.5 0.1 0.1"/>'
    mjcf = tmp_path / "r.xml"
    mjcf.write_text(
        '<mujoco model="r"><compiler angle="radian" inertiafromgeom="false"/><worldbody>'
        f'<body name="a"><joint name="j1" type="hinge" axis="0 1 0" range="-1 1"/>{body}'
        "</body></worldbody></mujoco>"
    )
    with pytest.raises(ValueError, match="A \\+ B >= C"):
        mujoco.MjModel.from_xml_path(str(mjcf))
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="r"><link name="base"/><joint name="j1" '
        'type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/><limit '
        'lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="a"><inertial>'
        '<origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0.5" ixy="0" ixz="0" '
        'iyy="0.1" iyz="0" izz="0.1"/></inertial></link></robot>'
    )
    done = subprocess.run(
        [sys.executable, "-m", "validate.cli", "--urdf", str(urdf), "--mjcf", str(mjcf),
         "--samples", "20", "--no-audit", "--no-report", "--json", str(tmp_path / "r.json")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert "Traceback" not in done.stderr, done.stderr
    assert done.returncode == 1, done.stdout + done.stderr
    (model,) = json.loads((tmp_path / "r.json").read_text())["models"]
    failed = sorted(c["name"] for c in model["checks"] if not c["passed"])
    assert failed == [
        "r/inertia (MJCF): every body realizable (1 bodies)",
        "r/inertia: every link realizable (1 links)",
        "r/inertia: link 'a' realizable",
    ]
    assert any(c["group"] == "static" and c["passed"] for c in model["checks"])
    assert model["mjcf"] is None and "refused" in model["inertia"]["engines"][-1]
    assert "MuJoCo refused --mjcf" in done.stdout


@pytest.mark.parametrize(
    "tensor",
    ['ixx="0.5" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"',
     'ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"'],
    ids=["triangle", "not_psd"],
)  # fmt: skip
def test_pinocchio_loads_an_unrealizable_inertia_as_written(tmp_path, tensor):
    """What the report says of Pinocchio, probed: it builds the model and keeps the tensor the
    file writes, whether it breaks the triangle inequality or is not positive semi-definite."""
    import pinocchio as pin

    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="r"><link name="base"/><joint name="j1" '
        'type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/><limit '
        'lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="a"><inertial>'
        f'<mass value="1"/><inertia {tensor}/></inertial></link></robot>'
    )
    model = pin.buildModelFromUrdf(str(urdf))
    g = dict(re.findall(r'(i[xyz]{2})="([^"]+)"', tensor))
    want = np.array(
        [[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
         [g["ixz"], g["iyz"], g["izz"]]], dtype=float
    )  # fmt: skip
    assert np.array_equal(model.inertias[1].inertia, want)


def test_a_huge_or_special_mesh_is_not_read(tmp_path):
    """A URDF naming a mesh beyond bgcrane.rigid.urdf_links.MAX_MESH_BYTES (a sparse file here) or
    a device (/dev/zero through file://) cannot hang the check: the mesh is not read, the report
    says why, and the link is judged on its span."""
    from bgcrane.rigid.urdf_links import MAX_MESH_BYTES

    big = tmp_path / "big.stl"
    with open(big, "wb") as f:
        f.truncate(MAX_MESH_BYTES + 1)
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="r"><link name="base"/><joint name="j1" '
        'type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/><limit '
        'lower="-1" upper="1" effort="1" velocity="1"/></joint><link name="a"><visual>'
        '<geometry><mesh filename="big.stl"/></geometry></visual><collision><geometry>'
        '<mesh filename="file:///dev/zero"/></geometry></collision><inertial><origin '
        'xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" '
        'iyz="0" izz="0.01"/></inertial></link></robot>'
    )
    (v,) = check_urdf(urdf)
    notes = " ".join(v.shape.notes)
    assert f"more than {MAX_MESH_BYTES}" in notes
    assert "'file:///dev/zero' not found" in notes
    assert v.plausibility.against == "span"
