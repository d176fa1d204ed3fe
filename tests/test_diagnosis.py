"""A failed trajectory check names the step and the force where native and engine part."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bgcrane.numerics.integrators import integrate
from bgcrane.rigid.chain_system import ChainSystem
from bgcrane.scenarios import get_scenario
from validate.engines.mujoco_backend import prepare_system
from validate.stages import scenario_runs
from validate.stages.diagnosis import describe, diagnose, first_departure

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: The law that is *not* the engine's, for a deliberately mismatched pair.
OTHER = {"smooth_cable": "slack_damped", "slack_damped": "smooth_cable"}


def _tension(law: str, spring: float, damper: float) -> float:
    """The two laws written out here (MuJoCo's computation chapter, "Cables")."""
    if law == "slack_damped":
        return spring + damper
    if damper <= 0.0:
        return spring * (1.0 + damper / math.hypot(spring, damper))
    return spring * (1.0 + 2.0 * damper / math.sqrt(4.0 * spring**2 + damper**2))


@pytest.fixture(scope="module")
def mismatched(engine_wire_law):
    """The slack-wire run (1 s) with the native wire law that the engine does not apply."""
    s = dataclasses.replace(get_scenario("crane_slack"), duration_s=1.0)
    law = OTHER[engine_wire_law]
    res = scenario_runs.compare(s, wire_semantics=law)
    return s, law, res, scenario_runs.diagnose_run(res, s, method="rk4", dt=1e-3)


def test_mismatched_wire_is_named_at_the_first_step(mismatched, engine_wire_law):
    """Native slack-damped against a cable engine (or the reverse): the trajectories fail the
    check, and the diagnosis puts the departure at the first step (the ball is thrown up at
    6 m/s from the hanging pose: D = -c 6 m/s is ~4 S, where the laws differ by ~660 kN) and
    names the wire, with each side's payload force equal to its law's tension T (the wire
    hangs vertically: the force on the ball is +T along z)."""
    s, law, res, diag = mismatched
    assert max(res["errors"].joint_max_rad) > 1e-6  # the check would fail
    assert diag["first_step"] == 1 and diag["from_step"] == 0
    assert diag["part"] == "wire"
    system = s.native_system(wire_semantics=law)
    q0, v0 = np.array(s.q0), np.array(s.v0)
    w = system.wire_state(q0, v0)
    spring, damper = system.stiffness_n_m * w.stretch_m, system.damping_n_s_m * w.rate_m_s
    assert damper < -3.0 * spring  # the state where the laws differ by O(S)
    wire = diag["parts"]["wire"]
    for side, side_law in (("native", law), ("engine", engine_wire_law)):
        expected = _tension(side_law, spring, damper)
        assert wire[side][5] == pytest.approx(expected, rel=1e-9, abs=1e-6 * spring), side
    # The other parts agree at that state: the mismatch is the wire alone.
    for name in ("actuators", "gravity", "bias", "damping", "constraints"):
        assert diag["parts"][name]["times_roundoff"] <= 1.0, name
    text = describe(diag, coordinate_names=res["native"].coordinate_names)
    assert "step 1 " in text and "wire" in text


def test_a_small_mismatch_is_found_where_it_starts(engine_wire_law):
    """In the lift the wire is taut and |D| ≪ S, where the two laws differ only by their
    cubic term (< 0.1 N of ~2e5 N): the runs agree to round-off until the luff move starts at
    t = 1 s, and the diagnosis places the departure within 0.1 s after that and names the
    wire, not the integrator."""
    s = dataclasses.replace(get_scenario("crane_lift"), duration_s=1.5)
    res = scenario_runs.compare(s, wire_semantics=OTHER[engine_wire_law])
    diag = scenario_runs.diagnose_run(res, s, method="rk4", dt=1e-3)
    assert 1000 <= diag["first_step"] <= 1100
    assert diag["part"] == "wire"
    assert diag["parts"]["wire"]["difference"] < 1.0  # [N m or N]: tiny, and still found


def test_matched_runs_have_no_departure(engine_wire_law):
    """With the probed law the slack-wire run never departs beyond round-off (1 s)."""
    s = dataclasses.replace(get_scenario("crane_slack"), duration_s=1.0)
    res = scenario_runs.compare(s)
    assert res["wire_law"] == engine_wire_law
    assert first_departure(res["native"], res["mujoco"]) is None
    assert scenario_runs.diagnose_run(res, s, method="rk4", dt=1e-3) is None


def test_a_damping_mismatch_is_named_as_damping():
    """A native pendulum with twice MuJoCo's joint damping departs at the first step and the
    diagnosis names the damping part (native −2 d v, engine −d v)."""
    s = dataclasses.replace(get_scenario("pendulum_damped"), duration_s=0.2, v0=(1.0,))
    d = np.asarray(s.damping_n_m_s)
    native_system = ChainSystem(s.native_system().model, damping_n_m_s=2.0 * d)
    native = integrate(
        native_system, np.array(s.q0), np.array(s.v0), dt_s=1e-3, duration_s=s.duration_s
    )
    engine = scenario_runs.run_mujoco(s)
    sys = prepare_system(s.model, dt=1e-3, damping_n_m_s=s.damping_n_m_s)
    diag = diagnose(s, native_system, sys, native, engine)
    assert diag["first_step"] == 1 and diag["part"] == "damping"
    part = diag["parts"]["damping"]
    assert part["native"][0] == pytest.approx(-2.0 * d[0] * s.v0[0], rel=1e-12)
    assert part["engine"][0] == pytest.approx(-d[0] * s.v0[0], rel=1e-12)
