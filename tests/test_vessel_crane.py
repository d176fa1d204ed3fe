"""The crane with wire and payload on a moving vessel: native against MuJoCo on the deck."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bgcrane.numerics.integrators import integrate
from bgcrane.scenarios import get_scenario
from bgcrane.sea.vessel import MotionTable, RegularMotion
from validate.engines.vessel_backend import VesselRig
from validate.results.tolerances import tolerance
from validate.stages.vessel_runs import vessel_compare, wire_statistics

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


@pytest.fixture(scope="module")
def regular():
    """vessel_regular (3 s, RK4 at 1 ms) on both sides, with the native energy budget."""
    return vessel_compare("vessel_regular", dt=1e-3)


def test_crane_on_a_rolling_heaving_deck_agrees_with_mujoco(regular):
    """Native Newton-Euler in the moving root frame and MuJoCo's own mass matrix and forces
    on the prescribed vessel motion, the same RK4 stages: joints and payload agree within
    the shipped bounds (100 x the measured 6.7e-16 rad and 1.1e-14 m), while the deck heaved
    the payload by more than a metre."""
    err = regular["errors"]
    assert max(err.joint_max_rad) <= tolerance("vessel_trajectory").shipped
    assert err.payload_max_m <= tolerance("vessel_payload").shipped
    z = regular["native"].q[:, 5]
    assert z.max() - z.min() > 1.0


def test_energy_budget_counts_the_decks_work(regular):
    """E − E₀ − W_act − W_base + W_diss stays within the shipped bound (10 x the measured
    9.2e-8, second order in dt), while the deck's work is the largest energy that moves
    (~5e5 J, ten times the actuators')."""
    b = regular["budget"]
    assert b.budget_rel <= tolerance("vessel_budget").shipped
    assert np.abs(b.work_base_j).max() > 1e5


def test_the_sea_loads_the_wire(regular):
    """The deck's heave accelerates the payload through the wire: the crane's root heaves
    with A ω² = 1.5 m (2π / 8 s)² = 0.93 m/s² (9 % of g) at its peak, a quarter period in,
    so the tension dips below 95 % of the static m g (it starts there: DAF ≥ 1); the wire
    stays taut, and the ball swings."""
    st = regular["statistics"]
    assert st["daf"] >= 1.0 and st["tension_min_n"] < 0.95 * st["static_tension_n"]
    assert st["slack_intervals"] == 0 and st["snaps"] == 0
    assert np.max(regular["series"]["sway_deg"]) > 1.0


def test_payload_does_not_spin_on_the_rig():
    """The wire acts through the ball's centre, so MuJoCo's payload rotation stays at rest:
    its angular acceleration is zero to round-off at a moving-deck state."""
    s = get_scenario("vessel_regular")
    rig = VesselRig(s.vessel, actuators=s.actuators)
    u = s.controller(0.0, np.array(s.q0), np.array(s.v0))
    assert rig.payload_spin(np.array(s.q0), np.array(s.v0), u, 0.7) < 1e-9


def test_a_vessel_at_rest_is_fixed_ground():
    """A vessel with zero motion (root at the origin, level) gives the fixed-base crane: the
    generic Newton-Euler path equals the closed-form path over 1 s to round-off, on the
    native side and on the MuJoCo rig against MuJoCo's own fixed-base step."""
    still = RegularMotion((0.0,) * 6, (0.0,) * 6)
    s = dataclasses.replace(get_scenario("crane_lift"), duration_s=1.0)
    kw = dict(dt_s=1e-3, duration_s=1.0, controller=s.controller)
    q0, v0 = np.array(s.q0), np.array(s.v0)
    on_deck = integrate(s.native_system(), q0, v0, **kw)
    still_s = dataclasses.replace(s, vessel=still)
    moving_path = integrate(still_s.native_system(), q0, v0, **kw)
    assert np.abs(on_deck.q - moving_path.q).max() < 1e-11
    rig = integrate(VesselRig(still, actuators=s.actuators), q0, v0, **kw)
    assert np.abs(rig.q - on_deck.q).max() < 1e-11


def test_wire_statistics_count_slack_and_snaps():
    """Slack intervals and snaps are counted from the stretch (a made-up series: taut,
    slack, taut, slack, taut: 2 slack intervals, 2 snaps), DAF = max / static."""
    stretch = np.array([0.1, 0.1, 0.0, 0.0, 0.1, 0.0, 0.1])
    tension = np.array([1.0, 2.0, 0.0, 0.0, 3.0, 0.0, 1.5])
    st = wire_statistics(np.arange(7.0), {"stretch": stretch, "tension": tension}, 2.0)
    assert (st["slack_intervals"], st["snaps"]) == (2, 2)
    assert st["daf"] == 1.5 and st["tension_max_n"] == 3.0


def test_sea_option_runs_the_crane_in_an_irregular_sea(tmp_path):
    """validate --model crane --sea 2.5 8 --heading 90: the crane on the vessel in a JONSWAP
    sea through the supply vessel's RAOs, native vs MuJoCo at round-off (general bounds:
    this sea state is not where the shipped bounds were measured), with its statistics in
    results.json."""
    import json

    from validate.cli import main

    js = tmp_path / "sea.json"
    rc = main(
        [
            *("--model", "crane", "--sea", "2.5", "8", "--heading", "90", "--duration", "1"),
            *("--no-report", "--samples", "20", "--quiet", "--json", str(js)),
            *("--stages", "vessel"),  # what --sea changes; the others have tests of their own
        ]
    )
    assert rc == 0
    model = json.loads(js.read_text())["models"][0]
    runs = {r["name"]: r for r in model["vessel_scenarios"]}
    sea = runs["vessel_irregular"]
    assert "Hs 2.5 m, Tp 8 s, heading 90" in sea["description"]
    assert max(sea["joint_max_error_rad"]) < 1e-13 and sea["payload_max_error_m"] < 1e-12
    assert sea["statistics"]["tension_max_n"] > sea["statistics"]["static_tension_n"] * 0.9


@pytest.mark.parametrize(
    "args,field",
    [
        (["--sea", "2", "1.5"], "tp_s"),
        (["--sea", "-2", "8"], "--sea"),
        (["--model", "arm", "--sea", "2", "8"], "--sea"),
    ],
)
def test_bad_sea_state_is_a_usage_error(args, field, capsys):
    """A Tp the RAO table cannot carry, a negative Hs, or --sea on another model: exit 2, one
    line naming the field."""
    from validate.cli import main

    try:
        rc = main([*args, "--no-report", "--quiet"])
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert field in err[-1] and "Traceback" not in "\n".join(err)


def test_euler_run_says_the_vessel_was_not_run():
    """With --integrator euler the vessel scenarios do not run, and the report says so (a
    warning section) instead of leaving them out silently; no check is counted."""
    import bgcrane
    from validate.runner import ModelRun, RunOptions
    from validate.stages.vessel import vessel_stage

    model = bgcrane.load("crane")
    mjcf = str(bgcrane.model_path("crane", "mjcf"))
    run = ModelRun("crane", str(model.urdf_path), mjcf, shipped=True)
    vessel_stage(run, model, RunOptions(integrator="euler"), None)
    assert run.checks == [] and "vessel_scenarios" not in run.data
    assert [s.title for s in run.sections] == ["crane: the vessel scenarios were not run"]


def test_fixed_base_quantities_are_refused_on_a_vessel():
    """A crane on a vessel does not answer fixed-ground questions (its wire state, energies,
    dissipation and force parts would silently ignore the deck): an InputError names the
    method and what to ask instead."""
    from bgcrane.errors import InputError

    s = get_scenario("vessel_regular")
    system = s.native_system()
    q, v = np.array(s.q0), np.array(s.v0)
    for method in ("wire_state", "energies", "dissipation_power"):
        with pytest.raises(InputError, match=f"CraneSystem.{method}.*wire_on_vessel"):
            getattr(system, method)(q, v)
    assert system.vessel_energy(q, v, np.zeros(3), 0.0)["total"] != 0.0


def test_a_long_run_is_compiled_and_checked_on_its_first_seconds(monkeypatch):
    """A vessel run longer than the check window: the whole run on the compiled path, its
    first seconds against MuJoCo on the same motion table, the table against the sea's sum,
    the statistics over every step (here 2 s with a 0.5 s window)."""
    import bgcrane
    import validate.stages.vessel as vs
    import validate.stages.vessel_runs as runs
    from validate.runner import ModelRun, RunOptions

    for module in (vs, runs):  # the stage's and the runs' binding of the window
        monkeypatch.setattr(module, "VESSEL_CHECK_S", 0.5)
    monkeypatch.setattr(runs, "VESSEL_BUDGET_S", 0.3)
    model = bgcrane.load("crane")
    mjcf = str(bgcrane.model_path("crane", "mjcf"))
    run = ModelRun("crane", str(model.urdf_path), mjcf, shipped=True)
    vs.vessel_stage(
        run, model, RunOptions(duration_s=2.0, dt_s=1e-3), None, scenarios=["vessel_irregular"]
    )
    (entry,) = run.data["vessel_scenarios"]
    assert entry["checked_s"] == 0.5 and entry["budget_s"] == pytest.approx(0.3)
    assert entry["native_path"] == "compiled" and entry["statistics_over_s"] == pytest.approx(2.0)
    assert max(entry["joint_max_error_rad"]) < 1e-13 and entry["payload_max_error_m"] < 1e-12
    assert entry["table_error"]["acceleration"] < 1e-5
    names = [c.name for c in run.checks]
    assert any("tabulated deck motion" in n for n in names)
    assert all(c.passed for c in run.checks), [(c.name, c.error, c.tolerance) for c in run.checks]
    assert "sway_max_deg" in entry["statistics"]


def test_rao_option_takes_the_users_table(tmp_path, capsys):
    """--rao FILE: the vessel's RAOs from a CSV (here the shipped table with every amplitude
    halved: the response halves); a malformed file is exit 2 naming the file and the row."""
    import csv
    import json

    from bgcrane.sea.waves import default_rao_path
    from validate.cli import main

    lines = default_rao_path().read_text().splitlines()
    rows = [ln for ln in lines if not ln.startswith("#")]
    header, body = rows[0], list(csv.reader(rows[1:]))
    col = header.split(",").index("amplitude")
    for r in body:
        r[col] = repr(float(r[col]) / 2.0)
    half = tmp_path / "half.csv"
    half.write_text("\n".join([header, *(",".join(r) for r in body)]) + "\n")
    from bgcrane.scenarios import vessel_irregular

    mine = vessel_irregular(2.5, 8.0, duration_s=1.0, rao=half).vessel.dofs(3.0)[0]
    ship = vessel_irregular(2.5, 8.0, duration_s=1.0).vessel.dofs(3.0)[0]
    np.testing.assert_allclose(mine, 0.5 * ship, rtol=1e-12, atol=1e-15)
    js = tmp_path / "rao.json"
    args = ("--model", "crane", "--duration", "1", "--no-report", "--no-audit", "--quiet")
    assert main([*args, "--samples", "20", "--rao", str(half), "--json", str(js)]) == 0
    runs = {r["name"]: r for r in json.loads(js.read_text())["models"][0]["vessel_scenarios"]}
    assert max(runs["vessel_irregular"]["joint_max_error_rad"]) < 1e-13
    bad = tmp_path / "bad.csv"
    body[3][col] = "nan"
    bad.write_text("\n".join([header, *(",".join(r) for r in body)]) + "\n")
    assert main([*args, "--rao", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "bad.csv" in err and "row" in err and "Traceback" not in err


class _NoMotion:
    """A vessel motion that must not be asked: every stage time was tabulated."""

    def at(self, t):
        raise AssertionError(f"the rig evaluated the motion at t = {t!r}")


@pytest.mark.parametrize("winch", [False, True])
def test_a_prepared_rig_takes_the_same_stages(winch):
    """VesselRig.prepare tabulates the root's state at every RK4 stage time of a run
    (batched, with the math library's trig), and the run takes the very stages it took
    evaluating the motion at each: the same bits, on and off the winch's slide; the hold
    controller as the vessel stage runs it in MuJoCo's loop (compiled) changes no bit."""
    from bgcrane.crane.system import ACTUATORS
    from bgcrane.offshore.heave import ahc_case
    from validate.stages.scenario_runs import mujoco_controller

    if winch:
        case = ahc_case(duration_s=1.0)
        table, q0, v0 = case.system.vessel, case.q0, case.v0
        controller, actuators = case.controller(True), ACTUATORS
        fast = controller
    else:
        s = get_scenario("vessel_irregular")
        table = MotionTable(s.vessel, 1.0)
        q0, v0, controller, actuators = np.array(s.q0), np.array(s.v0), s.controller, s.actuators
        fast = mujoco_controller(s, 1e-3, 200)
    kw = dict(dt_s=1e-3, duration_s=0.2)
    rig = VesselRig(table, actuators=actuators, winch=winch)
    plain = integrate(rig, q0, v0, controller=controller, **kw)
    rig = VesselRig(table, actuators=actuators, winch=winch)
    assert rig.prepare(1e-3, 0.2) > 200
    rig.vessel = _NoMotion()
    prepared = integrate(rig, q0, v0, controller=fast, **kw)
    assert np.array_equal(plain.q, prepared.q) and np.array_equal(plain.v, prepared.v)


def test_a_short_scenario_runs_on_the_compiled_path_with_its_checks():
    """vessel_regular (here 1 s) runs natively on the compiled kernel, the motion tabulated
    for both sides: its three checks keep their names (the whole run against MuJoCo and in
    the budget) and agree at round-off; the statistics cover every step."""
    import bgcrane
    from validate.runner import ModelRun, RunOptions
    from validate.stages.vessel import vessel_stage
    from validate.stages.vessel_runs import compiled_path_available

    model = bgcrane.load("crane")
    mjcf = str(bgcrane.model_path("crane", "mjcf"))
    run = ModelRun("crane", str(model.urdf_path), mjcf, shipped=True)
    vessel_stage(run, model, RunOptions(duration_s=1.0), None, scenarios=["vessel_regular"])
    assert [c.name for c in run.checks] == [
        "crane/vessel_regular: joints native vs MuJoCo [rad]",
        "crane/vessel_regular: payload native vs MuJoCo [m]",
        "crane/vessel_regular: energy budget with the deck's work (RK4, native)",
    ]
    assert all(c.passed for c in run.checks), [(c.name, c.error, c.tolerance) for c in run.checks]
    (entry,) = run.data["vessel_scenarios"]
    assert max(entry["joint_max_error_rad"]) < 1e-13 and entry["payload_max_error_m"] < 1e-12
    if compiled_path_available():
        assert "compiled path" in str(run.sections[-1].blocks[0].text)
        assert "sway_max_deg" in entry["statistics"]  # the kernel's statistics


def test_the_vessel_kernel_is_built_once_before_the_workers(monkeypatch):
    """The two vessel scenario jobs run one compiled rollout kernel: the runner builds it
    in its own process before the workers fork (shared_work), so neither worker compiles
    it."""
    import bgcrane
    from bgcrane.numerics import numba_jit
    from bgcrane.sea.vessel import TABLE_KNOT_S
    from validate import runner
    from validate.runner import RunOptions
    from validate.stages.scenario_runs import engine_law
    from validate.stages.vessel_runs import _kernel_rollout, compiled_path_available

    if not compiled_path_available():
        pytest.skip("numba is not installed: no kernel to share")
    s = get_scenario("vessel_regular")
    source = _kernel_rollout(s, engine_law(s), s.vessel)[1].kernel_source(TABLE_KNOT_S)
    monkeypatch.delitem(numba_jit._MODULES, source, raising=False)

    def reader(run, m, o, f, scenarios=None):
        module = numba_jit._MODULES.get(source)
        run.data.setdefault("built", []).append(module is not None and "rollout" in module._funcs)

    monkeypatch.setattr(runner, "_vessel", reader)
    jobs_list = [(0, "vessel", "vessel_regular", 4.3), (0, "vessel", "vessel_irregular", 5.5)]
    monkeypatch.setattr(runner, "_jobs_for", lambda targets, opts: list(jobs_list))
    model = bgcrane.load("crane")
    targets = [(model, str(bgcrane.model_path("crane", "mjcf")), True)]
    opts = RunOptions(quiet=True, jobs=2, figures=False)
    runs, _, _ = runner.run_all(targets, opts, None, audit=False)
    assert runs[0].data["built"] == [True, True]
    assert "shared: vessel kernels" in runs[0].timings_s
