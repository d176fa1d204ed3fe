"""The winch: the wire's paid-out length as a state, its drive limits, its energy, and MuJoCo's
wire paid out by a prescribed slide inside the jib agreeing with the native crane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bgcrane.control.lift import HoldController
from bgcrane.crane.system import CraneSystem
from bgcrane.crane.winch import Winch
from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics.integrators import integrate
from bgcrane.scenarios import get_scenario
from validate.results.tolerances import round_up
from validate.stages.vessel_energy import vessel_budget

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

DT = 1e-3


def _case(law="smooth_cable", winch=None):
    s = get_scenario("vessel_regular")
    system = CraneSystem(wire_semantics=law, vessel=s.vessel, winch=winch or Winch())
    q0 = np.array([*s.q0, system.rest_length_m])
    v0 = np.array([*s.v0, 0.0])
    hold = HoldController()

    def payout(t, q, v):  # the drive swings the payout ±0.1 m at 2 rad/s
        return np.array([*hold(t, q[:6], v[:6]), 0.4 * math.sin(2.0 * t)])

    return s, system, q0, v0, payout


@pytest.mark.parametrize(
    "field,value",
    [
        ("drum_radius_m", 0.0),
        ("max_speed_m_s", -1.0),
        ("max_accel_m_s2", float("nan")),
        ("max_power_w", float("inf")),
        ("capacity_m", 0.5),  # below min_length_m
    ],
)
def test_bad_winch_limits_are_named(field, value):
    with pytest.raises(InputError, match=f"Winch.{field}"):
        Winch(**{field: value})


def test_the_drive_limits_its_command():
    w = Winch(max_speed_m_s=1.0, max_accel_m_s2=0.5, max_power_w=100e3)
    assert w.limit(0.3, 0.0, 1e3, DT) == (0.3, False)
    assert w.limit(2.0, 0.0, 1e3, DT) == (0.5, True)  # acceleration
    a, hit = w.limit(0.5, 0.9999, 1e3, DT)  # the speed limit within the step
    assert hit and 0.9999 + DT * a == pytest.approx(1.0, abs=1e-12)
    a, hit = w.limit(0.5, 0.5, 200e3, DT)  # 100 kW at 200 kN: 0.5 m/s at most
    assert hit and 0.5 + DT * a <= 0.5 + 1e-12
    a, _ = w.limit(0.0, 3.0, 1e3, DT)  # far beyond the speed limit: braking at max_accel
    assert a == -0.5


def test_a_locked_winch_is_the_fixed_wire():
    s, system, q0, v0, _ = _case()
    hold = HoldController()
    fixed = s.native_system(wire_semantics="smooth_cable")
    a = integrate(system, q0, v0, dt_s=DT, duration_s=0.5,
                  controller=lambda t, q, v: np.array([*hold(t, q[:6], v[:6]), 0.0]))  # fmt: skip
    b = integrate(fixed, q0[:6], v0[:6], dt_s=DT, duration_s=0.5, controller=hold)
    assert np.array_equal(a.q[:, :6], b.q) and np.all(a.q[:, 6] == q0[6])


def test_the_winch_closes_the_energy_budget():
    """E − E₀ = W_act + W_base + W_winch − W_diss, the winch's work ∫ −F L̇₀ dt: second order
    in the step (the trapezoid within held steps): measured 5.8e-7 at 2 ms, 1.45e-7 at 1 ms."""
    _, system, q0, v0, payout = _case()
    rel = []
    for dt in (2e-3, 1e-3):
        traj = integrate(system, q0, v0, dt_s=dt, duration_s=3.0, controller=payout)
        budget = vessel_budget(system, traj)
        rel.append(budget.budget_rel)
        assert abs(budget.work_winch_j[-1]) > 1e4  # the winch did work worth checking
    assert rel[1] < 1.5e-6
    assert 3.0 < rel[0] / rel[1] < 5.0  # second order: the rule, not luck


def test_mujoco_pays_out_the_same_wire():
    """MuJoCo's wire continued into the jib to a carriage on a prescribed slide (s = l₀ − L₀):
    its own spring, damper or cable law on l − L₀ and l̇ − L̇₀, against the native winch, the
    same RK4 stages: round-off only, so the bounds are 100 × the errors measured (the margin
    validate/results/tolerances.py gives round-off), rounded up: joints 6.1e-16 rad → 6.1e-14
    rad, payload centre 4.9e-15 m → 4.9e-13 m (largest coordinate, over 3 s; measured
    5.6e-16 rad and 4.9e-15 m with mujoco 4.2.0, 6.1e-16 rad before), not the general vessel
    bounds (1e-10 rad, 1e-8 m), 10⁵ to 10⁶ times the error."""
    from validate.engines.vessel_backend import VesselRig
    from validate.stages.scenario_runs import engine_law

    s = get_scenario("vessel_regular")
    _, system, q0, v0, payout = _case(law=engine_law(s))
    rig = VesselRig(s.vessel, damping_n_m_s=s.damping_n_m_s, actuators=s.actuators, winch=True)
    a = integrate(system, q0, v0, dt_s=DT, duration_s=3.0, controller=payout)
    b = integrate(rig, q0, v0, dt_s=DT, duration_s=3.0, controller=payout)
    assert np.max(np.abs(a.q[:, :3] - b.q[:, :3])) < round_up(100 * 6.1e-16)
    assert np.max(np.abs(a.q[:, 3:6] - b.q[:, 3:6])) < round_up(100 * 4.9e-15)
    assert np.array_equal(a.q[:, 6], b.q[:, 6])
    assert np.ptp(a.q[:, 6]) > 0.1  # the wire was paid out and hauled in


def test_paying_out_beyond_the_drum_is_a_numerical_fault_with_its_time():
    _, system, q0, v0, _ = _case(winch=Winch(capacity_m=15.2))
    hold = HoldController()
    with pytest.raises(NumericalError, match="drum") as info:
        integrate(system, q0, v0, dt_s=DT, duration_s=2.0,
                  controller=lambda t, q, v: np.array([*hold(t, q[:6], v[:6]), 1.0]))  # fmt: skip
    assert 0.5 < info.value.time_s < 1.0  # ½ a t² = 0.2 m at t ≈ 0.63 s
