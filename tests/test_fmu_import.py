"""``validate --fmu FILE --map MAP.toml``: someone else's FMU against the robot file.

The first FMU no one here wrote is OSP's knuckle-boom crane (tests/data/osp_crane, 20-sim
4.7.1, MPL-2.0); its URDF and MJCF were written from its parameters and C sources. Faulty FMUs
(a crash, a hang) are built here from the crane FMU ``validate export-fmu`` writes, its C
source changed, with the system C compiler.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from validate.cli import main
from validate.stages.fmu_map import load_map

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

DATA = Path(__file__).parent / "data" / "osp_crane"
FMU = DATA / "KnuckleBoomCrane.fmu"
MAP = DATA / "knuckle_boom.map.toml"
ROOT = Path(__file__).resolve().parents[1]

# Pinocchio against the FMU's IC-field at its own states, relative: measured ≤ 1.4e-15 (201
# states); both are sums of ~n² products in double precision, so 100 × that is round-off.
DYNAMICS_BOUND = 2e-13


def _checks(doc):
    (run,) = doc["models"]
    return {c["name"].split("/fmu/")[1]: c for c in run["checks"] if "/fmu/" in c["name"]}, run


@pytest.fixture(scope="module")
def osp_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("osp")
    code = main(
        ["--fmu", str(FMU), "--map", str(MAP), "--no-audit", "--samples", "50", "--quiet",
         "--out", str(out / "report"), "--json", str(out / "r.json")]
    )  # fmt: skip
    return code, json.loads((out / "r.json").read_text()), out / "report"


def test_the_osp_crane_is_the_machine_of_its_urdf(osp_result):
    """Its mass matrix, Coriolis term and IC-field effort equal Pinocchio's on the URDF written
    from its sources, at the FMU's own states, to round-off."""
    _, doc, _ = osp_result
    checks, _ = _checks(doc)
    for name in ("M vs pinocchio crba", "C q̇ vs pinocchio (momentum form)",
                 "IC-field effort vs pinocchio"):  # fmt: skip
        assert checks[name]["passed"], checks[name]
        assert checks[name]["error"] < DYNAMICS_BOUND, checks[name]


def test_the_engines_follow_the_osp_crane_to_first_order_in_the_step(osp_result):
    """Driven with the FMU's efforts, both engines' error halves with the communication step
    (the FMU's RK4 takes its first stage from the previous inputs: first order), and the
    energy balance does too."""
    _, doc, _ = osp_result
    checks, run = _checks(doc)
    for engine in ("pinocchio", "mujoco"):
        assert checks[f"trajectory vs {engine} [rad]"]["passed"]
        e_h, e_h2 = run["fmu"]["trajectory_error_rad"][engine]
        assert 1.8 < e_h / e_h2 < 2.2, (e_h, e_h2)
        assert e_h2 < 1e-4  # 6.3e-5 rad measured over 5 s; a 1 % heavier boom gives 0.47 rad
    assert checks["energy balance"]["passed"]
    e_h, e_h2 = run["fmu"]["energy_error"]
    assert 1.8 < e_h / e_h2 < 2.2, (e_h, e_h2)


def test_the_osp_crane_ports_declare_half_the_power(osp_result):
    """The finding: 20-sim's MTF_Actuator gives the joints 2·J·e while its ports' flows are
    J·q̇, so e·f at the ports is half the power delivered. The check fails, the run exits 1.
    The only other failure is the inertia check's (issue 38): the FMU's boom and jib have
    their inertias' long axis across them (Iy, Iz exchanged), which no cross-check against
    a file written from the FMU's own parameters can see, and the MJCF's boxes drawn along
    them cannot hold."""
    code, doc, report = osp_result
    checks, run = _checks(doc)
    assert code == 1
    assert not checks["port power vs joint power"]["passed"]
    assert abs(run["fmu"]["port_power_ratio"] - 0.5) < 1e-9
    failed = [c for c in run["checks"] if not c["passed"]]
    assert [c["name"] for c in failed] == [
        "osp_knuckle_boom/inertia (MJCF): mass within each body's geometry (3 bodies)",
        "osp_knuckle_boom/fmu/port power vs joint power",
    ]
    assert failed[0]["note"].startswith("boom: mass spreads") and "jib: " in failed[0]["note"]
    assert run["failures"] == []
    html = (report / "index.html").read_text()
    assert "KnuckleBoomCrane.fmu" in html and "Finding: the ports deliver 2" in html
    assert (report / "osp_knuckle_boom_fmu_trajectory.png").is_file()


def test_a_urdf_that_differs_from_the_fmu_fails(tmp_path):
    """The boom 1 % heavier in the URDF: the matrices differ by ~3e-3 and the replay's error
    stays (0.47 rad at h and at h/2: it does not shrink with the step), so every check fails."""
    urdf = tmp_path / "heavier.urdf"
    text = (DATA / "knuckle_boom.urdf").read_text()
    assert text.count('<mass value="2236.0"/>') == 1
    urdf.write_text(text.replace('<mass value="2236.0"/>', '<mass value="2258.36"/>'))
    path = _write_map(tmp_path, MAP.read_text().replace('mjcf = "knuckle_boom.xml"\n', ""))
    code = main(["--fmu", str(FMU), "--map", str(path), "--urdf", str(urdf), "--no-audit",
                 "--samples", "20", "--quiet", "--no-report",
                 "--json", str(tmp_path / "r.json")])  # fmt: skip
    assert code == 1
    checks, _ = _checks(json.loads((tmp_path / "r.json").read_text()))
    assert "trajectory vs mujoco [rad]" not in checks
    for name in ("M vs pinocchio crba", "C q̇ vs pinocchio (momentum form)",
                 "IC-field effort vs pinocchio", "trajectory vs pinocchio [rad]",
                 "energy balance"):  # fmt: skip
        assert not checks[name]["passed"], checks[name]
    assert checks["M vs pinocchio crba"]["error"] > 1e-3


def test_the_json_follows_the_schema(osp_result):
    import jsonschema

    _, doc, _ = osp_result
    schema = json.loads((ROOT / "validate" / "results.schema.json").read_text())
    jsonschema.validate(doc, schema)


# ---------------------------------------------------------------------------- bad maps
def _map_text(**replace) -> str:
    text = MAP.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return text


def _write_map(tmp_path, text) -> Path:
    for name in ("KnuckleBoomCrane.fmu", "knuckle_boom.urdf", "knuckle_boom.xml"):
        target = tmp_path / name
        if not target.exists():
            target.symlink_to(DATA / name)
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("old", "new", "says"),
    [
        ('angle = "Inertia_Crane.theta[2]"', 'angle = "Inertia_Crane.thetaX[2]"',
         "[[joint]] luff angle: not a variable of KnuckleBoomCrane.fmu"),
        ('angle = "Inertia_Crane.theta[2]"', 'angle = "p_Crane.e[2]"',
         "[[joint]] luff angle: causality 'input', expected output or local"),
        ('variable = "p_Crane.e[1]"', 'variable = "p_Crane.f[1]"',
         "[[input]] p_Crane.f[1] variable: causality 'output', expected input"),
        ('name = "knuckle"', 'name = "elbow"', "not a joint of knuckle_boom.urdf"),
        ('coriolis_form = "momentum"', 'coriolis_form = "christoffel"',
         "[dynamics] coriolis_form: expected 'momentum' or 'velocity'"),
        ("gain = 400000.0", "gian = 400000.0", "[input] gian: unknown key"),
        ("[dynamics]", "[[dynamics]]", "dynamics: expected a table [dynamics]"),
        ('mass = "Inertia_Crane.I"', 'mass = ["Inertia_Crane.I[1]"]',
         "[dynamics] mass: expected 9 variables"),
    ],
)  # fmt: skip
def test_a_bad_map_is_one_line_naming_the_entry(tmp_path, capsys, old, new, says):
    path = _write_map(tmp_path, _map_text(**{old: new}))
    assert main(["--fmu", str(tmp_path / "KnuckleBoomCrane.fmu"), "--map", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err, err


def test_a_robot_joint_the_map_leaves_out_is_refused(tmp_path):
    text = MAP.read_text()
    start = text.index('[[joint]]\nname = "knuckle"')
    end = text.index("# The crane's power port")
    path = _write_map(tmp_path, text[:start] + text[end:])
    with pytest.raises(Exception, match="no \\[\\[joint\\]\\] for knuckle"):
        load_map(path)


def _fmu_with_units(path: Path) -> Path:
    """An FMU holding only a modelDescription.xml with units (load_map reads no binary)."""
    rows = [
        ("q1", 0, "output", "rad"), ("w1", 1, "output", "rad/s"), ("tau1", 2, "input", "N.m"),
        ("force", 3, "output", "N"),
    ]  # fmt: skip
    variables = "".join(
        f'<ScalarVariable name="{n}" valueReference="{vr}" causality="{c}" '
        f'variability="continuous"><Real unit="{u}"'
        + (' start="0"' if c == "input" else "")
        + "/></ScalarVariable>"
        for n, vr, c, u in rows
    )
    units = "".join(f'<Unit name="{u}"/>' for u in ("rad", "rad/s", "N.m", "N"))
    xml = (
        '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="u" '
        'guid="{00000000-0000-0000-0000-000000000000}"><CoSimulation modelIdentifier="u"/>'
        f"<UnitDefinitions>{units}</UnitDefinitions><ModelVariables>{variables}"
        "</ModelVariables><ModelStructure><Outputs>"
        '<Unknown index="1"/><Unknown index="2"/><Unknown index="4"/>'
        "</Outputs></ModelStructure></fmiModelDescription>"
    )
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    return path


def test_a_unit_mismatch_is_refused(tmp_path):
    fmu = _fmu_with_units(tmp_path / "u.fmu")
    urdf = ROOT / "models" / "urdf" / "pendulum.urdf"
    import bgcrane

    (joint,) = bgcrane.load(urdf).joint_names
    good = f'[[joint]]\nname = "{joint}"\nangle = "q1"\nrate = "w1"\neffort = ["tau1"]\n'
    path = tmp_path / "m.toml"
    path.write_text(good)
    assert load_map(path, fmu=fmu, urdf=urdf).joints[0].effort == [(1.0, "tau1")]
    path.write_text(good.replace('angle = "q1"', 'angle = "force"'))
    with pytest.raises(Exception, match="unit 'N' where 'rad' is needed"):
        load_map(path, fmu=fmu, urdf=urdf)


# ---------------------------------------------------------------------------- faults
def test_a_nan_inside_the_fmu_fails_the_stage_and_the_run_goes_on(tmp_path):
    """OSP's crane with no inputs falls out of its cylinders' range and returns NaN."""
    text = MAP.read_text()
    text = text[: text.index("# Inputs, evaluated")] + text[text.index("# The IC-field's") :]
    path = _write_map(tmp_path, text.replace("duration_s = 5.0", "duration_s = 3.0"))
    code = main(["--fmu", str(tmp_path / "KnuckleBoomCrane.fmu"), "--map", str(path),
                 "--no-audit", "--samples", "20", "--quiet", "--no-report",
                 "--json", str(tmp_path / "r.json")])  # fmt: skip
    assert code == 1
    doc = json.loads((tmp_path / "r.json").read_text())
    (run,) = doc["models"]
    (failure,) = run["failures"]
    assert failure["stage"] == "fmu"
    assert "returned a non-finite value" in failure["message"]
    assert 0.0 < failure["time_s"] < 3.0
    assert run["fmu"]["runs"][0]["status"] == "nan"
    assert any(c["name"].endswith("M (crba) vs pinocchio") and c["passed"] for c in run["checks"])


def _faulty_crane_fmu(tmp_path: Path, good: Path, fault: str) -> Path:
    """The exported crane FMU ``good`` with ``fault`` (C) run at the top of fmi2DoStep from
    t = 0.05 s, written in tmp_path."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (the FMU tests build FMUs)"
    root = tmp_path / "unzipped"
    with zipfile.ZipFile(good) as z:
        z.extractall(root)
    src = root / "sources" / "bgcrane_crane.c"
    text = src.read_text()
    head = "fmi2Boolean noSetPrior)\n{\n    Crane *k = (Crane *)c;\n"
    assert text.count(head) == 1  # fmi2DoStep's
    src.write_text(
        "#include <signal.h>\n" + text.replace(head, head + f"    if (t >= 0.05) {{ {fault} }}\n")
    )
    lib = root / "binaries" / "linux64" / "bgcrane_crane.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O1", f"-I{root / 'sources'}", str(src), "-o",
                    str(lib), "-lm"], check=True)  # fmt: skip
    bad = tmp_path / "faulty.fmu"
    with zipfile.ZipFile(bad, "w") as z:
        for f in sorted(root.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(root).as_posix())
    return bad


def _crane_map(tmp_path: Path, timeout_s: float) -> Path:
    urdf = ROOT / "models" / "urdf" / "crane.urdf"
    joints = "".join(
        f'[[joint]]\nname = "{n}"\nangle = "q.{n}"\nrate = "v.{n}"\n'
        for n in ("slew", "luff", "knuckle")
    )
    path = tmp_path / "crane.map.toml"
    path.write_text(
        f"[fmu]\nstep_s = 0.01\nduration_s = 1.0\ntimeout_s = {timeout_s}\n"
        f'[robot]\nurdf = "{urdf.as_posix()}"\n' + joints
    )
    return path


@pytest.mark.parametrize(
    ("fault", "timeout_s", "says"),
    [
        ("raise(SIGSEGV);", 60.0, ("crashed in its child process", "died of SIGSEGV")),
        ("volatile int spin = 1; while (spin) {}", 1.5,
         ("hung in its child process", "did not finish within its time limit of 1.5 s")),
    ],
)  # fmt: skip
def test_a_crash_or_a_hang_inside_the_fmu_fails_the_stage_only(
    tmp_path, crane_fmu, fault, timeout_s, says
):
    fmu = _faulty_crane_fmu(tmp_path, crane_fmu, fault)
    code = main(["--fmu", str(fmu), "--map", str(_crane_map(tmp_path, timeout_s)),
                 "--no-audit", "--samples", "20", "--quiet", "--out", str(tmp_path / "rep"),
                 "--json", str(tmp_path / "r.json")])  # fmt: skip
    assert code == 1
    (run,) = json.loads((tmp_path / "r.json").read_text())["models"]
    (failure,) = run["failures"]
    assert failure["stage"] == "fmu", failure
    assert all(part in failure["message"] for part in says), failure
    # The child reported its progress every 100 steps (1 s): the fault came before that.
    assert run["fmu"]["runs"][-1]["status"] in ("crash", "timeout")
    assert any(c["passed"] for c in run["checks"])  # the static stage still ran
    assert "faulty.fmu" in (tmp_path / "rep" / "index.html").read_text()
