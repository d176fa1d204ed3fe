"""bgcrane and MuJoCo run the same scenarios to the same trajectories and energy budgets."""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from bgcrane.scenarios import SCENARIOS, get_scenario
from validate.results.tolerances import round_up, tolerance
from validate.stages import scenario_runs
from validate.stages.trajectories import budget_key

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Tolerances: the harness's own (validate/results/tolerances.py, each with its reason there), so
#: that the suite and the report judge by one table; plus one that only the tests use.
TOL = {
    # The shipped bounds: measured errors times a stated margin (validate/results/tolerances.py).
    "joint_rad": tolerance("trajectory").shipped,
    "lift_joint_rad": tolerance("trajectory_lift").shipped,
    "lift_payload_m": tolerance("payload").shipped,
    "rk4_drift_rel": tolerance("energy_drift").shipped,
    "reference_drift_rel": tolerance("reference_drift").shipped,
    # Native and MuJoCo energy functions on the same state: round-off of ~10 terms of up to
    # 2e6 J; measured ≤ 1.2e-15 of the total's size (crane_hydraulic_lift; the constant offset
    # to mjData.energy varies by ≤ 1.1e-15), so 100 x that, rounded up (the table's round-off
    # margin).
    "energy_cross_rel": round_up(100 * 1.19e-15),
}


class _Compared(dict):
    """Scenario name -> its comparison on both sides (RK4, 1 ms), computed on first use, so a
    test run that selects a few tests (``-k``, the mutation check) pays only for theirs."""

    def __missing__(self, name: str) -> dict:
        self[name] = scenario_runs.compare(name)
        return self[name]


@pytest.fixture(scope="module")
def runs():
    """Every scenario on both sides, RK4 at 1 ms, each computed once, when first needed."""
    return _Compared()


@pytest.fixture(scope="module")
def euler_runs():
    """The damped chains with semi-implicit Euler at 1 ms on both sides."""
    return {
        name: scenario_runs.compare(name, method="euler")
        for name in ("pendulum_damped", "arm_damped")
    }


@pytest.fixture(scope="module")
def references():
    """DOP853 references (rtol = atol = 1e-12) of the conservative scenarios."""
    return {
        name: scenario_runs.run_reference(name)
        for name in SCENARIOS
        if get_scenario(name).conservative
    }


CHAINS = ("pendulum_free", "pendulum_damped", "pendulum_torque", "arm_damped", "crane_free")


@pytest.mark.parametrize("name", CHAINS)
def test_rk4_trajectories_agree(runs, name):
    """Pendulum, arm and free crane: native RK4 and MuJoCo RK4 at 1 ms agree on every joint
    over the whole run (at least 10 s) within the shipped 'trajectory' bound (100 x the
    measured round-off)."""
    r = runs[name]
    assert r["native"].t_s[-1] >= 10.0
    assert max(r["errors"].joint_max_rad) < TOL["joint_rad"]


@pytest.mark.parametrize("name", ["crane_lift", "crane_hydraulic_lift", "crane_slack"])
def test_payload_trajectories_agree(runs, name):
    """Crane with wire and ball (lift, the oil's recorded efforts, slack wire): joints and the
    payload centre agree within the shipped 'trajectory_lift' and 'payload' bounds (100 x the
    measured round-off), MuJoCo's wire semantics on both sides."""
    e = runs[name]["errors"]
    assert max(e.joint_max_rad) < TOL["lift_joint_rad"]
    assert e.payload_max_m < TOL["lift_payload_m"]


@pytest.mark.parametrize("name", [n for n in SCENARIOS if get_scenario(n).conservative])
def test_energy_drift_conservative(runs, references, name):
    """Undamped, unactuated runs: native RK4 drift over 10 s at 1 ms is within the shipped
    'energy_drift' bound (of the largest kinetic energy) and within 10x MuJoCo's RK4 drift
    (plus 1e-13, so that two runs both at round-off level compare); DOP853's drift within the
    shipped 'reference_drift' bound."""
    native, mj = runs[name]["energy_native"], runs[name]["energy_mujoco"]
    assert native["drift_rel"] < TOL["rk4_drift_rel"]
    assert native["drift_rel"] <= 10.0 * mj["drift_rel"] + 1e-13
    ref = scenario_runs.energy_metrics(references[name])
    assert ref["drift_rel"] < TOL["reference_drift_rel"]


@pytest.mark.parametrize("name", [n for n in SCENARIOS if get_scenario(n).conservative])
def test_reference_close_to_rk4(runs, references, name):
    """The DOP853 reference and native RK4 agree to RK4's global error, O(dt⁴) (measured
    4.4e-11 rad on the pendulum, 3.5e-11 on the crane, over 10 s at 1 ms), bound 4e-10 rad:
    the reference is a reference for the same dynamics."""
    err = scenario_runs.trajectory_errors(
        runs[name]["native"], references[name], joints=len(get_scenario(name).q0)
    )
    assert max(err.joint_max_rad) < 4e-10


@pytest.mark.parametrize("name", [n for n in SCENARIOS if not get_scenario(n).conservative])
def test_energy_budget_closes(runs, name):
    """Damped and actuated runs: E(t) − E(0) − W_act(t) + W_diss(t) stays within the
    scenario's own shipped bound (10 x its measured residual: 9e-11 for the damped pendulum,
    2.1e-7 for the lift; 7e-4 for the slack wire's kink; 2.9e-5 for the hydraulic lift's
    recorded efforts), on both sides."""
    tol = tolerance(budget_key(name)).bound(True, name)
    for side in ("energy_native", "energy_mujoco"):
        assert runs[name][side]["budget_rel"] < tol, side


@pytest.mark.parametrize("name", SCENARIOS)
def test_energy_functions_agree(runs, name):
    """bgcrane's E = T + V_gravity + V_wire evaluated on MuJoCo's states equals MuJoCo's
    (computed after mj_forward) to round-off (energy_cross_rel of |E|); MuJoCo's own
    mjData.energy differs from it by a constant only (the welded pedestal's potential, which
    Pinocchio's zero leaves out)."""
    r = runs[name]
    e = r["mujoco"].energy
    size = np.max(np.abs(e["total"])) + np.max(e["kinetic"])
    assert r["energy_cross_j"] < TOL["energy_cross_rel"] * size
    offset = e["mujoco_total"] - e["total"]
    np.testing.assert_allclose(offset, offset[0], rtol=0, atol=TOL["energy_cross_rel"] * size)


@pytest.mark.parametrize("name", SCENARIOS)
def test_no_mujoco_warnings(runs, name):
    """Every scenario simulates with no MuJoCo warning and, where limits are kept, never
    touches a joint limit (so MuJoCo and bgcrane integrate the same unconstrained ODE)."""
    r = runs[name]["mujoco"]
    assert r.warnings == {}
    assert not r.limit_active


@pytest.mark.parametrize("name", ["pendulum_damped", "arm_damped"])
def test_euler_trajectories_agree(euler_runs, name):
    """Semi-implicit Euler with implicit joint damping: native and MuJoCo agree within the
    shipped 'trajectory' bound."""
    assert max(euler_runs[name]["errors"].joint_max_rad) < TOL["joint_rad"]


def test_lift_tracks_and_swings(runs):
    """The lift does what it says: the joints end within 0.1 rad of the reference's end (the
    swinging ball, which the static gravity compensation ignores, pulls them off by up to
    0.06 rad), the payload moves (more than 5 m) and swings (wire off vertical by > 0.1 rad)."""
    from bgcrane.control.lift import lift_reference

    nat = runs["crane_lift"]["native"]
    ref_end, _, _ = lift_reference(nat.t_s[-1])
    assert np.abs(nat.q[-1, :3] - ref_end).max() < 0.1
    assert np.linalg.norm(nat.q[-1, 3:] - nat.q[0, 3:]) > 5.0
    system = get_scenario("crane_lift").native_system()
    angles = [
        np.arccos(-system.wire_state(q, v).direction[2])
        for q, v in zip(nat.q[::100], nat.v[::100], strict=True)
    ]
    assert max(angles) > 0.1


@pytest.fixture(scope="module")
def law_runs(runs):
    """The slack-wire run natively with each wire law (RK4, 1 ms)."""
    from validate.stages.wire_laws import wire_law_runs

    res = runs["crane_slack"]
    return wire_law_runs(
        "crane_slack", method="rk4", dt=1e-3, known={res["wire_law"]: res["native"]}
    )


def _ballistic_error(traj, t0: float, t1: float) -> float:
    """Largest distance [m] between the payload and a free flight under gravity from its
    state at t0, over [t0, t1]: zero (RK4 integrates x'' = g exactly) if no force acts."""
    t, q, v = traj.t_s, traj.q, traj.v
    window = (t >= t0) & (t <= t1)
    k = int(np.flatnonzero(window)[0])
    dt = t[window] - t[k]
    g = np.array([0.0, 0.0, -bgcrane.STANDARD_GRAVITY_M_S2])
    flight = q[k, 3:] + np.outer(dt, v[k, 3:]) + 0.5 * np.outer(dt**2, g)
    return float(np.max(np.linalg.norm(q[window, 3:] - flight, axis=1)))


#: The slack ball's largest distance [m] from the free-flight parabola (895 steps of 1 ms), a law
#: that pulls nothing when slack: round-off, so 100 x the error measured (the margin
#: validate/results/tolerances.py gives round-off), rounded up. Measured 3.1e-14 m with the
#: physical law and 1.27e-12 m with the cable: the latter grows linearly with time, the same
#: rounding of the ball's near-constant horizontal step at |q| ≈ 20 m each step (at most
#: 895 ulp(20 m) = 3.2e-12 m), so it is round-off, not a force.
OFF_PARABOLA_M = {"physical": round_up(100 * 3.1e-14), "smooth_cable": round_up(100 * 1.27e-12)}


def test_slack_wire_laws(runs, law_runs):
    """The thrown ball slackens the wire (l < l0) on both sides. A slack wire that carries no
    force leaves the ball in free flight: with the physical and the smooth-cable laws the
    payload follows the parabola from where the wire went slack until it is taut again to
    round-off (OFF_PARABOLA_M: 100 x the measured), and their tension is never negative; the
    slack-damped law (MuJoCo < 4.1's tendon) drags the slack ball off the parabola by more
    than 1 cm (seen: 0.49 m) and pushes it at the throw (seen: -660 kN). The cable's tension
    stays within 3 S (MuJoCo's bound), so it snaps taut softer than the physical wire (seen:
    378 vs 508 kN)."""
    s = get_scenario("crane_slack")
    rest = s.native_system().rest_length_m
    assert runs["crane_slack"]["native"].wire_length.min() < rest
    assert runs["crane_slack"]["mujoco"].tendon_length[:, 0].min() < rest
    system = s.native_system()
    for law, (traj, _, m) in law_runs.items():
        assert m["slack_time_s"] > 0.5, law
        # the first slack interval, one step inside at each end (the kink is stepped across)
        t0, t1 = m["first_slack_s"] + 1e-3, m["retaut_s"] - 2e-3
        off_parabola = _ballistic_error(traj, t0, t1)
        if law == "slack_damped":
            assert off_parabola > 1e-2
            assert m["min_tension_n"] < -1e5
        else:
            assert off_parabola < OFF_PARABOLA_M[law], law
            assert m["min_tension_n"] >= 0.0
    series = law_runs["smooth_cable"][1]
    spring = system.stiffness_n_m * series["stretch"]
    assert np.all(series["tension"] <= 3.0 * spring * (1 + 1e-12))
    assert np.max(series["tension"] / np.maximum(spring, 1e-300)) > 1.5  # the cap mattered
    assert law_runs["physical"][2]["snap_tension_n"] > law_runs["smooth_cable"][2]["snap_tension_n"]


@pytest.fixture(scope="module")
def physical_lift():
    """The lift natively with the physical wire (RK4, 1 ms)."""
    return scenario_runs.run_native("crane_lift", wire_semantics="physical")


def test_physical_wire_energy_budget(law_runs, physical_lift):
    """The physical wire (no engine has it) closes its own energy budget: in the lift, where
    it never goes slack, within the lift's shipped bound (10 x the measured 2.0e-8); in the
    slack-wire run within one step's dissipation jump at the snap, c l̇² dt over the energy
    scale, computed here from the run itself (the tension jumps from 0 to c l̇ when the wire
    goes taut while lengthening; seen 1.6e-3 against ~1e-2)."""
    lift = scenario_runs.energy_metrics(physical_lift)
    assert lift["budget_rel"] <= tolerance("budget").bound(True, "crane_lift")
    traj, series, _ = law_runs["physical"]
    slack = scenario_runs.energy_metrics(traj)
    system = get_scenario("crane_slack").native_system(wire_semantics="physical")
    taut = series["stretch"] > 0.0
    snaps = np.flatnonzero(taut[1:] & ~taut[:-1]) + 1  # slack at k-1, taut at k
    assert len(snaps) >= 1
    rate = np.max(np.abs(series["rate"][snaps]))
    jump_bound = len(snaps) * system.damping_n_s_m * rate**2 * 1e-3 / slack["scale_j"]
    assert 1e-4 < slack["budget_rel"] <= jump_bound
    assert jump_bound <= tolerance("budget_physical").value


def test_the_comparison_uses_the_probed_law(runs, engine_wire_law):
    """Every payload scenario compared with MuJoCo ran the native wire law the probe found."""
    for name in SCENARIOS:
        if get_scenario(name).payload:
            res = runs[name]
            assert res["wire_law"] == engine_wire_law
            assert res["engine_probe"]["law"] == engine_wire_law


@pytest.mark.parametrize(
    "name,integrator",
    [("pendulum_damped", "rk4"), ("arm_damped", "euler"), ("crane_free", "implicitfast")],
)
def test_uncontrolled_mujoco_runs_equal_the_step_by_step_loop(monkeypatch, name, integrator):
    """Runs without a controller step inside mujoco.rollout; every stored array (states,
    energies, lengths, dissipation) equals the Python step-by-step loop's bit for bit."""
    import dataclasses

    from validate.engines import mujoco_backend

    s = dataclasses.replace(get_scenario(name), duration_s=1.0)
    used = []
    in_c = mujoco_backend._rollout_in_c
    monkeypatch.setattr(
        mujoco_backend, "_rollout_in_c", lambda *a: used.append(in_c(*a)) or used[-1]
    )
    fast = scenario_runs.run_mujoco(s, integrator=integrator)
    assert used == [True]  # the run did go through mujoco.rollout
    monkeypatch.setattr(mujoco_backend, "_rollout_in_c", lambda *a: False)
    slow = scenario_runs.run_mujoco(s, integrator=integrator)
    for key in ("t_s", "q", "v", "lengths", "tendon_length", "tendon_velocity", "dissipation_w"):
        np.testing.assert_array_equal(getattr(fast, key), getattr(slow, key), err_msg=key)
    for key in slow.energy:
        np.testing.assert_array_equal(fast.energy[key], slow.energy[key], err_msg=key)
