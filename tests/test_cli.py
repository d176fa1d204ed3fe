"""The validate CLI end to end: exit codes, reports written whole, never over an earlier one,
deterministic JSON, and names from input files escaped in the HTML."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import validate
from bgcrane.errors import ReportError
from validate.cli import main
from validate.results.atomic import write_dir_atomically

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

FAST = ["--samples", "40", "--quiet", "--no-audit", "--duration", "0.5"]


def test_help_explains_every_option_and_imports_no_engine():
    """--help names each option with its default, and imports neither engine (fast start)."""
    code = (
        "import sys; from validate.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print('ENGINES', [m for m in ('pinocchio', 'mujoco', 'matplotlib') "
        "if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    for opt in (
        "--model",
        "--urdf",
        "--mjcf",
        "--out",
        "--duration",
        "--dt",
        "--integrator",
        "--samples",
        "--seed",
        "--json",
        "--quiet",
        "--force",
        "--debug",
    ):
        assert opt in out.stdout, opt
    assert "default: 1000" in out.stdout and "Exit status" in out.stdout
    assert "ENGINES []" in out.stdout


@pytest.mark.parametrize(
    "args,option",
    [
        (["--dt", "-1"], "--dt"),
        (["--samples", "0"], "--samples"),
        (["--model", "nope"], "--model"),
        (["--duration", "nan"], "--duration"),
        (["--mjcf", "x.xml", "--model", "crane"], "--mjcf"),
        (["--benchmark", "andrews_squeezer", "--mjcf", "x.xml"], "--benchmark"),
    ],
)
def test_usage_errors_exit_2(args, option, capsys):
    """Bad option values are usage errors: exit status 2 and a message naming the option
    and, where there is one, the value given."""
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert option in err, err
    if option not in ("--mjcf", "--benchmark"):
        assert args[1] in err, err


def test_existing_json_is_never_overwritten_unless_forced(tmp_path, capsys):
    """An existing --json file is refused (exit 2, untouched, the message names --force);
    with --force it is replaced by the results."""
    js = tmp_path / "r.json"
    js.write_text("mine")
    rc = main(["--model", "pendulum", "--no-report", "--json", str(js), *FAST])
    assert rc == 2
    assert js.read_text() == "mine"
    assert "--force" in capsys.readouterr().err
    assert main(["--model", "pendulum", "--no-report", "--json", str(js), "--force", *FAST]) == 0
    assert json.loads(js.read_text())["passed"] is True


def test_euler_through_the_cli_judges_budgets_against_mujoco(tmp_path):
    """--integrator euler: the damped and actuated runs' budget residual is judged as a ratio
    to MuJoCo's with the same method (a first-order residual is large by nature), and the
    ratio is 1 to round-off (same method, same step; shipped bound 1 + 7.4e-9, 100 x the
    largest deviation measured, validate/results/tolerances.py 'budget_ratio')."""
    js = tmp_path / "e.json"
    rc = main(
        [
            *("--model", "pendulum", "--integrator", "euler", "--no-report", "--json", str(js)),
            *("--samples", "40", "--quiet", "--no-audit"),
        ]
    )
    assert rc == 0
    doc = json.loads(js.read_text())
    assert doc["options"]["integrator"] == "euler"
    ratios = [c for c in doc["models"][0]["checks"] if "budget residual / MuJoCo's" in c["name"]]
    assert {c["name"].split("/")[1].split(":")[0] for c in ratios} == {
        "pendulum_damped",
        "pendulum_torque",
    }
    for c in ratios:
        assert abs(c["error"] - 1.0) < 7.4e-9 and c["tolerance"] == 1.0 + 7.4e-9 and c["passed"]
    assert not any("(RK4)" in c["name"] for c in doc["models"][0]["checks"])


def test_model_all_runs_every_model_into_one_report(full_run):
    """--model all: the three models in one JSON and one report, each with its checks; the
    summary counts are those of the checks listed."""
    rc, doc, out = full_run
    assert rc == 0
    assert [m["name"] for m in doc["models"]] == ["pendulum", "arm", "crane"]
    checks = [c for m in doc["models"] for c in m["checks"]]
    assert doc["summary"]["checks"] == len(checks)
    assert doc["summary"]["passed"] == sum(c["passed"] for c in checks) == len(checks)
    assert doc["summary"]["failed"] == 0 and doc["passed"] is True
    page = (out / "index.html").read_text()
    for name in ("pendulum", "arm", "crane"):
        assert f"{name}: static cross-check" in page
    # the seed's Fig. 10 arm simulated, its derivative causality eliminated (issue: bond
    # graphs with derivative causality); each agreement is a check that passed above
    graphs = {g["name"]: g for g in doc["models"][1]["bond_graphs"]}
    plain = graphs["arm_plain"]
    assert plain["simulated"] and plain["agreement"]["eliminated"] == ["I_m1", "I_m2"]
    assert {"mujoco_rad", "ic_field_rad", "ic_field_rhs_rel"} <= set(plain["agreement"])
    on_base = graphs["arm_on_base"]
    assert on_base["simulated"] is False and on_base["agreement"] is None
    assert sum("arm_plain simulated" in c["name"] for c in doc["models"][1]["checks"]) == 3
    assert "Simulated from their own equations" in page


def test_missing_urdf_is_an_input_error(tmp_path, capsys):
    """A model file that does not exist: exit 2, one line naming the file, no traceback."""
    rc = main(["--urdf", str(tmp_path / "missing.urdf"), "--no-report", *FAST])
    err = capsys.readouterr().err
    assert rc == 2
    assert "missing.urdf" in err and "not found" in err
    assert "Traceback" not in err


def test_report_is_never_overwritten_unless_forced(tmp_path, capsys):
    """An existing report folder is refused (exit 2, untouched); --force replaces it whole."""
    out = tmp_path / "rep"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    rc = main(["--model", "pendulum", "--out", str(out), *FAST])
    assert rc == 2
    assert (out / "mine.txt").read_text() == "keep me"
    assert "--force" in capsys.readouterr().err
    rc = main(["--model", "pendulum", "--out", str(out), "--force", *FAST])
    assert rc == 0
    assert (out / "index.html").is_file() and not (out / "mine.txt").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "temporary left"


def test_failed_write_leaves_no_half_report(tmp_path):
    """A run that fails midway leaves no folder at --out and no temporary sibling."""
    out = tmp_path / "rep"

    def fill(folder):
        (folder / "index.html").write_text("half")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        write_dir_atomically(out, fill)
    assert list(tmp_path.iterdir()) == []
    out.mkdir()
    (out / "old.html").write_text("old")
    with pytest.raises(ReportError):
        write_dir_atomically(out, fill)
    assert (out / "old.html").read_text() == "old"


def test_same_command_same_seed_gives_identical_json(tmp_path):
    """Determinism: two runs with the same seed (every stage and the audit, two worker
    processes against one) write byte-identical JSON results."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = [
        "--model",
        "arm",
        "--no-report",
        "--seed",
        "7",
        "--samples",
        "40",
        "--quiet",
        "--duration",
        "0.5",
    ]
    assert main([*args, "--json", str(a), "--jobs", "2"]) == 0
    assert main([*args, "--json", str(b), "--jobs", "1"]) == 0
    assert a.read_bytes() == b.read_bytes()
    doc = json.loads(a.read_text())
    assert doc["options"]["seed"] == 7 and doc["passed"] is True
    assert "date_utc" not in doc and "timings_s" not in doc


def test_names_from_input_files_are_escaped(tmp_path):
    """A robot or link named with markup cannot inject it into the report."""
    urdf = tmp_path / "evil.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="&lt;script&gt;alert(1)&lt;/script&gt;">'
        '<link name="base"/><link name="&lt;img src=x onerror=alert(2)&gt;"><inertial>'
        '<mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
        '</inertial></link><joint name="j" type="revolute"><parent link="base"/>'
        '<child link="&lt;img src=x onerror=alert(2)&gt;"/><axis xyz="0 1 0"/>'
        '<origin xyz="0 0 0.3"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
        "</joint></robot>"
    )
    out = tmp_path / "rep"
    assert main(["--urdf", str(urdf), "--out", str(out), *FAST]) == 0
    page = (out / "index.html").read_text()
    assert "<script" not in page and "<img src=x" not in page
    assert "&lt;script&gt;" in page


def test_broken_mjcf_fails_and_the_report_says_where(tmp_path, capsys):
    """An MJCF whose rod is 1 % too heavy: exit 1, and the report and JSON name the failing
    checks (body mass, mass matrix) with their measured error."""
    import bgcrane

    text = bgcrane.model_path("pendulum", "mjcf").read_text()
    assert 'mass="2"' in text
    broken = tmp_path / "broken.xml"
    broken.write_text(text.replace('mass="2"', 'mass="2.02"', 1))
    out, js = tmp_path / "rep", tmp_path / "r.json"
    rc = main(
        [
            "--urdf",
            str(bgcrane.model_path("pendulum")),
            "--mjcf",
            str(broken),
            "--out",
            str(out),
            "--json",
            str(js),
            "--duration",
            "0.2",
            *FAST,
        ]
    )
    assert rc == 1
    doc = json.loads(js.read_text())
    failed = {c["name"]: c for c in doc["models"][0]["checks"] if not c["passed"]}
    mass = failed["pendulum/MJCF = URDF: body mass [kg]"]
    assert mass["error"] == pytest.approx(0.01, rel=1e-9)  # (2.02 − 2) / 2
    assert "rod" in mass["note"]
    assert "pendulum/MJCF = URDF: mass matrix (mj_fullM)" in failed
    checks = doc["models"][0]["checks"]
    assert doc["passed"] is False and doc["models"][0]["passed"] is False
    assert doc["summary"]["checks"] == len(checks)
    assert doc["summary"]["failed"] == len(failed) >= 2
    assert doc["summary"]["passed"] == len(checks) - len(failed)
    page = (out / "index.html").read_text()
    assert "SOME CHECKS FAIL" in page and "body mass" in page and "rod" in page


def test_json_results_follow_the_documented_schema(full_run):
    """The --json output of a full run (every model, all stages and the audit) validates
    against validate/results.schema.json, the schema the README documents."""
    import jsonschema

    schema = json.loads((Path(validate.__file__).parent / "results.schema.json").read_text())
    rc, doc, _ = full_run
    assert rc == 0
    jsonschema.validate(doc, schema)
    model = doc["models"][0]
    assert {s["name"] for s in model["scenarios"]} == {
        "pendulum_free",
        "pendulum_damped",
        "pendulum_torque",
    }
    assert [g["name"] for g in model["bond_graphs"]] == [
        "pendulum_ic",
        "pendulum_actuated",
        "pendulum_on_base",  # the pendulum on the vessel's deck, the deck's twist an MSf
    ]
    assert model["bond_graphs"][-1]["derivative_causality"] == []
    assert doc["audit"] and {r["verdict"] for r in doc["audit"]} <= {
        "agrees",
        "disagrees",
        "incomplete",
    }


def test_crane_report_holds_every_section(full_run):
    """The full run's report (the crane as --model crane runs it, beside the other models):
    exit 0, and index.html holds every section the report promises for the crane (summary,
    static, geometry, cylinders, each scenario, the hydraulic drive, speed-accuracy, bond
    graphs, animation, audit, performance, provenance) with every image present."""
    import html
    import re

    rc, _, out = full_run
    assert rc == 0
    page = (out / "index.html").read_text()
    titles = re.findall(r"<h2>(.*?)</h2>", page)
    for expected in (
        "Summary",
        "crane: static cross-check",
        "crane: MJCF against URDF",
        "crane: hydraulic cylinder transmission",
        "crane: crane_free against MuJoCo",
        "crane: crane_lift against MuJoCo",
        "crane: crane_hydraulic_lift against MuJoCo",
        "crane: crane_slack against MuJoCo",
        "crane: the wire laws in the slack-wire run",
        "crane: vessel_regular on the vessel",
        "crane: the crane moved by oil",
        "crane: speed against accuracy",
        "crane: bond graphs",
        "crane: performance",
        "Seed-formula audit",
        "Provenance",
    ):
        assert expected in titles, (expected, titles)
    images = re.findall(r'<img src="([^"]+)"', page)
    assert "crane_lift_animation.gif" in images
    assert {"crane_hydraulic_lift.png", "crane_hydraulic_graph.png"} <= set(images)
    assert any(i.startswith("audit/") for i in images)
    assert any(i.startswith("bond_graphs/") for i in images)
    for i in images:
        assert (out / i).stat().st_size > 1000, i
    for key in ("git_revision", "command", "date_utc", "versions"):
        assert key in json.loads((out / "provenance.json").read_text())
    # Every check row of the report's table carries the numbers of results.json.
    doc = json.loads((out / "results.json").read_text())
    (crane,) = [m for m in doc["models"] if m["name"] == "crane"]
    table = page[page.index("Every check") :]
    rows = re.findall(r"<tr[^>]*>(.*?)</tr>", table, re.S)
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", r, re.S) for r in rows]
    by_name = {c[0]: c for c in cells if c}
    for c in crane["checks"]:
        html_row = by_name[html.escape(c["name"])]
        assert html_row[1] == f"{c['error']:.3g}", c["name"]
        assert html_row[2] == f"{c['tolerance']:.3g}", c["name"]
        assert html_row[3] == ("pass" if c["passed"] else "FAIL"), c["name"]
    # The wire-law section shows the numbers of results.json's wire_laws.
    for law in crane["wire_laws"]["laws"]:
        assert f"{law['slack_time_s']:.3f}" in page and f"{law['rise_m']:.3f}" in page


def test_the_irregular_seas_default_duration_is_the_scenarios():
    from bgcrane.scenarios import VESSEL_IRREGULAR
    from validate.cli import VESSEL_IRREGULAR_S

    assert VESSEL_IRREGULAR_S == VESSEL_IRREGULAR["duration_s"]


def test_stages_runs_only_the_stages_named(tmp_path, capsys):
    """--stages: only the named stages' checks (and no audit unless named), listed in the
    JSON's options; every stage name is the runner's."""
    from validate import runner
    from validate.cli import STAGE_NAMES

    assert set(STAGE_NAMES) == {n for n, _ in runner.STAGES} | {"audit"}
    js = tmp_path / "r.json"
    rc = main(["--model", "pendulum", "--stages", "static,geometry", "--no-report",
               "--json", str(js), "--samples", "40", "--quiet"])  # fmt: skip
    assert rc == 0
    doc = json.loads(js.read_text())
    assert doc["options"]["stages"] == ["static", "geometry"] and doc["audit"] is None
    groups = {c["group"] for c in doc["models"][0]["checks"]}
    assert groups and groups <= {"static", "closed_form", "property", "geometry"}
    assert "static" in groups and "geometry" in groups
    with pytest.raises(SystemExit) as exc:
        main(["--model", "pendulum", "--stages", "static,nope"])
    assert exc.value.code == 2 and "nope" in capsys.readouterr().err
