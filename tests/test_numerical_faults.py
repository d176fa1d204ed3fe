"""Numerical faults in a rollout are caught at once and reported with the time and state; the
validate run keeps every other result, shows the failure and exits 1."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from bgcrane.errors import NumericalError
from bgcrane.numerics.integrators import DIVERGENCE_LIMIT, integrate
from bgcrane.scenarios import get_scenario
from validate.cli import main
from validate.stages.scenario_runs import run_native

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


class _Stub:
    """A 1-DOF oscillator whose mass matrix turns singular (LinAlgError) once q > 0.5 rad."""

    n, nu = 1, 0

    def acceleration(self, q, v, u, *, implicit_dt=0.0):
        if q[0] > 0.5:
            np.linalg.solve(np.zeros((1, 1)), np.ones(1))  # raises LinAlgError
        return -q


def test_too_large_a_step_is_caught_when_it_diverges():
    """The crane lift at dt = 0.2 s (the wire makes it stiff) diverges; the error comes at
    the first step past the divergence bound, with its time and the state. (At 0.1 s it is
    marginal: the wire goes slack between snaps and RK4 survived 5 s or diverged at 3.4 s
    depending on the last bits of the arithmetic; at 0.2 s it diverges by 1.4 s.)"""
    s = dataclasses.replace(get_scenario("crane_lift"), duration_s=5.0)
    with pytest.raises(NumericalError, match="diverges") as info:
        run_native(s, dt=0.2)
    err = info.value
    assert 0.0 < err.time_s < 5.0
    assert len(err.state) == 12  # (q, v) of crane + payload
    assert np.max(np.abs(err.state)) > DIVERGENCE_LIMIT


def test_nan_from_the_controller_is_reported_at_its_time():
    """A controller that returns NaN from t = 0.25 s stops the rollout there, at once."""
    s = get_scenario("pendulum_torque")
    system = s.native_system()

    def controller(t, q, v):
        return np.array([np.nan if t >= 0.25 else 1.0])

    with pytest.raises(NumericalError, match="non-finite input") as info:
        integrate(
            system, np.zeros(1), np.zeros(1), dt_s=1e-3, duration_s=1.0, controller=controller
        )
    assert info.value.time_s == pytest.approx(0.25)


def test_singular_mass_matrix_mid_rollout_is_reported_with_time_and_state():
    """A mass matrix that turns singular mid-run: NumericalError naming when and where."""
    with pytest.raises(NumericalError, match="step failed") as info:
        integrate(_Stub(), np.zeros(1), np.ones(1), dt_s=1e-2, duration_s=5.0)
    assert 0.4 < info.value.time_s < 0.7
    assert info.value.state[0] == pytest.approx(0.5, abs=0.02)


def test_validate_keeps_other_results_and_exits_1(tmp_path):
    """validate --model crane with too large a step: the slack-wire run diverges and fails
    with time and state in the JSON and the report; the lift either diverges too (with the
    slack-damped law of MuJoCo < 4.1) or, its cable tension bounded by 3 S (MuJoCo >= 4.1),
    runs to the end and fails its checks with a diagnosis; every other check of the stages
    run (--stages: those the test reads) still runs,
    exit status 1."""
    js, out = tmp_path / "r.json", tmp_path / "rep"
    rc = main(
        [
            "--model",
            "crane",
            "--dt",
            "0.1",
            "--duration",
            "3",
            "--samples",
            "40",
            "--json",
            str(js),
            "--out",
            str(out),
            "--quiet",
            # the stages whose checks the test reads, and the rollouts that fail
            "--stages",
            "static,geometry,cylinders,rollouts,bond_graphs",
        ]
    )
    assert rc == 1
    model = json.loads(js.read_text())["models"][0]
    failed = {f["stage"]: f for f in model["failures"]}
    assert "rollouts/crane_slack" in failed
    for f in failed.values():
        assert f["time_s"] > 0 and f["state"]
    page = (out / "index.html").read_text()
    assert "crane_slack FAILED" in page and "diverges" in page
    if "rollouts/crane_lift" not in failed:
        lift = next(e for e in model["scenarios"] if e["name"] == "crane_lift")
        assert lift["diagnosis"]["first_step"] >= 1
        assert any(not c["passed"] for c in model["checks"] if "crane_lift" in c["name"])
    groups = {c["group"] for c in model["checks"]}
    assert {"static", "geometry", "cylinders", "bond_graph"} <= groups


def test_mujoco_warning_in_an_uncontrolled_run_is_reported_at_its_step():
    """An uncontrolled MuJoCo run steps in mujoco.rollout; when the history shows a warning the
    run is redone step by step, so the error still names the step where MuJoCo warned
    (arm at dt = 0.8 s with 1000x its velocities: BADQACC at the first step)."""
    from validate.engines.mujoco_backend import simulate

    s = get_scenario("arm_damped")
    with pytest.raises(NumericalError, match="MuJoCo warning") as info:
        simulate(
            s.model,
            np.array(s.q0),
            np.array(s.v0) * 1e3,
            duration_s=20.0,
            dt_s=0.8,
            integrator="rk4",
        )
    assert info.value.time_s == pytest.approx(0.8)
