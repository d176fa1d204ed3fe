"""The loops stage end to end: ``validate --mjcf FILE`` alone and ``validate --benchmark NAME``
(bgcrane, Pinocchio and MuJoCo on one MJCF with closures), its JSON against the schema, the
checks failing where they should, and bad input refused in one line."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import validate
from bgcrane.rigid.loops import LoopModel
from tests.loop_models import four_bar_xml
from validate.cli import main

pytestmark = pytest.mark.engines  # reaches both engines (tests/test_ranges.py)

FAST = ["--samples", "4", "--quiet", "--no-audit", "--duration", "0.3", "--no-report"]


@pytest.fixture(scope="module")
def four_bar_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("loops_stage") / "four_bar.xml"
    path.write_text(four_bar_xml(), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def four_bar_run(four_bar_file, tmp_path_factory):
    js = tmp_path_factory.mktemp("loops_json") / "r.json"
    rc = main(["--mjcf", str(four_bar_file), "--json", str(js), *FAST])
    return rc, json.loads(js.read_text())


def test_an_mjcf_alone_gets_every_check_that_applies(four_bar_run):
    """No URDF: the inertia check of the MJCF's bodies and the loop checks, every one passing,
    the JSON valid against the schema (urdf null)."""
    import jsonschema

    rc, doc = four_bar_run
    assert rc == 0
    schema = json.loads((Path(validate.__file__).parent / "results.schema.json").read_text())
    jsonschema.validate(doc, schema)
    (model,) = doc["models"]
    assert model["urdf"] is None and model["mjcf"].endswith("four_bar.xml")
    groups = {c["group"] for c in model["checks"]}
    assert groups == {"inertia", "loops"}
    names = [c["name"] for c in model["checks"] if c["group"] == "loops"]
    expected = (
        "engines read the same mechanism",
        "q̈ vs Pinocchio",
        "Gᵀλ vs Pinocchio",
        "reaches the rigid q̈",
        "trajectory vs MuJoCo",
        "held by the projection",
    )
    for words in expected:
        assert any(words in n for n in names), (words, names)
    assert all(c["passed"] for c in model["checks"])
    loops = model["loops"]
    assert loops["states"]["ranks"] == [2]  # three equations, the out-of-plane one redundant
    # MuJoCo's error at d = 0.9999 is about a tenth of that at 0.999: (1 − d)/d shrinks 10×.
    qacc = loops["states"]["mujoco_qacc"]
    assert 5 < qacc["0.999"] / qacc["0.9999"] < 20
    # The projection holds the loop at round-off; the raw index-1 equations' drift is reported.
    assert loops["rollout"]["drift_projection"] < 1e-12
    assert loops["rollout"]["drift_none"] >= 0


def test_a_wrong_mass_in_bgcranes_reading_is_caught(four_bar_file, monkeypatch, tmp_path):
    """The checks can fail: bgcrane's reading with the coupler 1 % heavier than the file says
    differs from both engines' readings, its q̈ and Gᵀλ from Pinocchio's, MuJoCo no longer
    converges to it as its equalities stiffen, and the trajectories part; exit 1."""
    import validate.stages.loop_cases as cases  # where cli's --mjcf reads the file

    real = cases.loop_target

    def heavier(mjcf, benchmark=None):
        target = real(mjcf, benchmark)
        desc = target.loop.description
        bodies = list(desc.chain.bodies)
        bodies[1] = replace(bodies[1], mass_kg=bodies[1].mass_kg * 1.01)
        chain = replace(desc.chain, bodies=tuple(bodies))
        target.loop = LoopModel(replace(desc, chain=chain))
        return target

    monkeypatch.setattr(cases, "loop_target", heavier)
    js = tmp_path / "bad.json"
    assert main(["--mjcf", str(four_bar_file), "--json", str(js), "--stages", "loops",
                 *FAST]) == 1  # fmt: skip
    checks = {c["name"]: c for c in json.loads(js.read_text())["models"][0]["checks"]}
    bad = [n for n, c in checks.items() if not c["passed"]]
    expected = ("engines read the same mechanism", "q̈ vs Pinocchio", "Gᵀλ vs Pinocchio",
                "reaches the rigid q̈", "trajectory vs MuJoCo")  # fmt: skip
    for words in expected:
        assert any(words in n for n in bad), (words, bad)


def test_benchmark_list_names_the_problems(capsys):
    assert main(["--benchmark", "list"]) == 0
    out = capsys.readouterr().out
    for name in ("andrews_squeezer", "n_four_bar", "bricard", "four_bar", "simple_pendulum"):
        assert name in out


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--benchmark", "nosuch"], "no such benchmark"),
        (["--mjcf", "MISSING.xml"], "not found"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, words, capsys, tmp_path):
    args = [a if a != "MISSING.xml" else str(tmp_path / "missing.xml") for a in args]
    assert main([*args, *FAST]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err


def test_a_file_bgcrane_cannot_read_is_refused_before_any_engine(tmp_path, capsys):
    path = tmp_path / "euler.xml"
    path.write_text(four_bar_xml().replace('quat="', 'euler="0 0 0" quat="', 1), encoding="utf-8")
    assert main(["--mjcf", str(path), *FAST]) == 2
    err = capsys.readouterr().err.strip()
    assert str(path) in err and "euler" in err and "\n" not in err


def test_andrews_squeezer_matches_the_published_reference(tmp_path):
    """IFToMM A03 / the Bari IVP test set's Andrews' squeezing mechanism: the seven angles and
    rates at t = 0.03 s from bgcrane, Pinocchio (under the harness's RK4) and MuJoCo, each
    within three times its own estimated error of the test set's values (measured: bgcrane
    9.9e-10 rad at dt = 1e-5, MuJoCo 1.5e-6 rad at d = 0.9999)."""
    js = tmp_path / "andrews.json"
    rc = main(["--benchmark", "andrews_squeezer", "--json", str(js), "--quiet", "--no-audit",
               "--no-report", "--samples", "4", "--stages", "loops"])  # fmt: skip
    doc = json.loads(js.read_text())
    (model,) = doc["models"]
    rows = model["loops"]["benchmark"]["rows"]
    assert len(rows) == 14 and all(r["published"] for r in rows)
    angles = [r for r in rows if "/dt" not in r["quantity"]]
    native = max(r["computed"]["bgcrane"]["error"] for r in angles)
    mujoco = max(r["computed"]["MuJoCo"]["error"] for r in angles)
    assert native < 1e-8, native
    assert mujoco < 1e-5, mujoco
    bench = [c for c in model["checks"] if c["group"] == "benchmark"]
    assert len(bench) == 3 * 14
    failed = [c["name"] for c in model["checks"] if not c["passed"]]
    assert rc == 0 and not failed, failed
    assert np.isfinite([r["computed"]["Pinocchio"]["value"] for r in rows]).all()


def test_a_body_without_inertial_is_refused_for_pinocchios_parser(tmp_path, capsys):
    """Pinocchio 4.1's MJCF parser stops on a body without <inertial> (even the root, fixed to
    the world, which MuJoCo accepts): refused before the run, exit 2, naming the body."""
    path = tmp_path / "bare_root.xml"
    xml = four_bar_xml()
    start = xml.index("<inertial", xml.index('name="ground"'))
    path.write_text(xml[:start] + xml[xml.index("/>", start) + 2 :], encoding="utf-8")
    assert main(["--mjcf", str(path), *FAST]) == 2
    err = capsys.readouterr().err.strip()
    assert "ground" in err and "<inertial>" in err and "\n" not in err


def test_a_benchmark_drawn_schematically_is_judged_on_its_span(tmp_path):
    """Andrews' test set gives masses, centres and planar moments, no shapes: its geoms are
    lines between the joints, which no such mass fits (the check said 'impossible', 8.8 × half
    their width), so the benchmark's TOML says so and the inertia check judges the span."""
    js = tmp_path / "a.json"
    rc = main(["--benchmark", "andrews_squeezer", "--stages", "inertia", "--json", str(js),
               "--quiet", "--no-audit", "--no-report"])  # fmt: skip
    inertia = json.loads(js.read_text())["models"][0]["inertia"]
    assert rc == 0
    assert any("span only" in line for line in inertia["engines"])
    assert {link["against"] for link in inertia["links"] if link["link"] != "ground"} == {"span"}


@pytest.mark.parametrize(
    ("name", "rank"),
    [("slider_crank", 2), ("bricard", 4), ("simple_pendulum", 0), ("flyball_governor", 0)],
)
def test_the_benchmarks_agree_three_ways(name, rank, tmp_path):
    """The planar slider-crank (a slide joint in the loop), Bricard's mechanism (6 closure
    rows of rank 4: genuinely redundant, min-norm λ against Pinocchio's proximal solve) and the
    two benchmarks without loops (the pendulum; the flyball governor's springs): every loop
    check passes over 0.3 s, with the rank the mechanism has."""
    js = tmp_path / f"{name}.json"
    rc = main(["--benchmark", name, "--stages", "loops", "--json", str(js), *FAST])
    (model,) = json.loads(js.read_text())["models"]
    failed = [c["name"] for c in model["checks"] if not c["passed"]]
    assert rc == 0 and not failed, failed
    assert model["loops"]["states"]["ranks"] == [rank]
