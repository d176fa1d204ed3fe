"""Active heave compensation: the controller, its compiled form, the closed loop against the
linear model, saturation and instability reported."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.control.ahc import AhcController
from bgcrane.control.lift import LIFT_START
from bgcrane.crane.system import CraneSystem
from bgcrane.crane.winch import Winch
from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics.integrators import integrate
from bgcrane.offshore.heave import ahc_case, heave_reduction
from bgcrane.offshore.vessel_rollout import VesselRollout
from bgcrane.scenarios import VESSEL_MOUNT_M, on_vessel
from bgcrane.sea.vessel import MotionTable, Mount, RegularMotion

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

DT = 1e-3
# The compiled rollout against integrate(CraneSystem) with the same controller and table,
# 2 s: measured 8.7e-15 (q) and 3.9e-14 (v), absolute.
ROLLOUT_BOUND = 1e-12
# The efforts a compiled run records against AhcController on floats at the same states,
# relative to each one's largest magnitude: measured 6.9e-16 (the hold controller's) and
# 1.1e-13 (the winch's L̈₀: K_v K_z times the estimate's round-off on a 20 m height).
EFFORT_BOUND = (7e-15, 7e-15, 7e-15, 1.1e-12)


def _heave_case(omega, *, law="physical", winch=None, amplitude=1.0, payout=5.0):
    """The crane on a deck heaving only (1 m at omega), the ball on ``payout`` of wire."""
    period = 2.0 * np.pi / omega
    motion = RegularMotion(
        (0, 0, amplitude, 0, 0, 0), (0, 0, period, 0, 0, 0), mount=Mount(np.array(VESSEL_MOUNT_M))
    )
    table = MotionTable(motion, 25.0 * period)
    system = CraneSystem(wire_semantics=law, vessel=table, winch=winch or Winch())
    system.rest_length_m = payout
    q0, v0 = on_vessel(table, *system.hanging_state(LIFT_START))
    return system, np.array([*q0, payout]), np.array([*v0, 0.0]), period


def _controller(system, q0, **kw):
    return AhcController(system, z_ref_m=float(q0[5]), dt_s=DT, **kw).start(q0[6])


@pytest.mark.parametrize("on", [True, False])
def test_the_compiled_loop_is_the_reference_loop(on):
    """The kernel traces AhcController.winch_demand, the drive's limits and the hold
    controller; run against integrate(CraneSystem, AhcController) in a sea (the drive hits
    its acceleration limit in the start-up transient: limits included)."""
    case = ahc_case(duration_s=2.0)
    c = case.controller(on)
    ref = integrate(case.system, case.q0, case.v0, dt_s=DT, duration_s=2.0, controller=c)
    out = VesselRollout(case.system, controller=c).run(case.q0, case.v0, dt_s=DT, duration_s=2.0)
    assert np.max(np.abs(out["q"] - ref.q)) < ROLLOUT_BOUND
    assert np.max(np.abs(out["v"] - ref.v)) < ROLLOUT_BOUND
    st = out["statistics"]
    assert st["winch_speed_max_m_s"] == pytest.approx(np.abs(ref.v[:, 6]).max(), rel=1e-12)
    if not on:
        assert st["winch_speed_max_m_s"] == 0.0 and np.all(out["q"][:, 6] == case.q0[6])
    mine = np.array([c(t, q, v) for t, q, v in zip(out["t"], out["q"], out["v"], strict=True)])
    scale = np.maximum(np.abs(mine).max(axis=0), 1e-300)
    assert np.all(np.abs(out["u"] - mine).max(axis=0) <= np.array(EFFORT_BOUND) * scale)


def test_one_kernel_runs_the_compensation_on_and_off():
    """Whether the winch compensates is a run-time input of the kernel (the ``where`` hook
    takes one of the two laws, both traced), so one kernel serves on, off and lowering; on
    floats the law with ``on`` given is the branch on ``AhcController.on``, exactly."""
    case = ahc_case(duration_s=1.0)
    sources = {
        VesselRollout(case.system, controller=case.controller(on, **kw)).kernel_source(0.05)
        for on, kw in ((True, {}), (False, {}), (True, {"lowering_m_s": 0.2}))
    }
    assert len(sources) == 1
    rng = np.random.default_rng(3)
    for on in (True, False):
        c = case.controller(on)
        for _ in range(10):
            args = (rng.uniform(0, 5), *rng.normal(size=3), 5.0 + rng.normal(), rng.normal())
            tension = 2e5 * rng.uniform(0.5, 1.5)
            assert c.winch_demand(*args, tension, on=1.0 if on else 0.0) == c.winch_demand(
                *args, tension
            )


def test_the_spectrum_is_welchs():
    """The figure's spectrum (numpy, not to import scipy.signal) is scipy.signal.welch with
    its defaults, to round-off (measured 2e-15 of the peak)."""
    from scipy.signal import welch

    from validate.stages.ahc import _welch

    x = np.random.default_rng(0).normal(size=12001)
    for nperseg in (2400, 999, 12001):
        f, p = welch(x, fs=20.0, nperseg=nperseg)
        mine_f, mine_p = _welch(x, 20.0, nperseg)
        assert np.array_equal(f, mine_f)
        assert np.max(np.abs(mine_p - p)) <= 2e-14 * p.max()


def test_pure_heave_is_compensated():
    """A deck heaving 1 m at 8 s: the payload's heave falls by more than 99 % (measured
    99.8 %: the rest is the crane's own compliance under the hold controller)."""
    system, q0, v0, period = _heave_case(2.0 * np.pi / 8.0)
    dur = 8.0 * period
    z = {}
    for on in (False, True):
        out = VesselRollout(system, controller=_controller(system, q0, on=on)).run(
            q0, v0, dt_s=DT, duration_s=dur, stride=10
        )
        z[on] = out["q"][out["t"] > 2.0 * period, 5]
    assert heave_reduction(z[False], z[True]) > 0.99


def _fit(t, y, omega):
    a = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t), t])
    c = np.linalg.lstsq(a, y, rcond=None)[0]
    return c[1] - 1j * c[2]


def _linear_transfer(system, c, omega) -> complex:
    """Z_payload / Z_sheave of the vertical loop, linearized: m s² Z_p = (k + c s) S with
    S = Z_t − Z_p − L; s² L = K_v (s Z_t + K_z E − s L), E = Z_p − (c/k) s S (the estimate
    from the measured tension); the velocity feed-forward only."""
    m, k, cd = system.mass_kg, system.stiffness_n_m, system.damping_n_s_m
    s, kv, kz = 1j * omega, c.kv, c.kz
    a = np.array(
        [
            [m * s * s + k + cd * s, k + cd * s],
            [-kv * kz * (1.0 + (cd / k) * s), s * s + kv * s - kv * kz * (cd / k) * s],
        ]
    )
    rhs = np.array([k + cd * s, kv * s - kv * kz * (cd / k) * s])
    return complex(np.linalg.solve(a, rhs)[0])


def test_the_closed_loop_follows_the_linear_model():
    """The compensated transfer from the sheave's heave to the payload's, fitted over the
    last half of 20 periods at three frequencies, against the linear vertical model (the
    physical wire: linear while taut; velocity feed-forward, K_v = 3/s so that the loop's lag
    shows): measured within 2.7e-4, 4.8e-4 and 1.9e-3 of it (the crane's compliance and the
    geometry the model leaves out); a 10 % error in a gain moves it by several percent."""
    for omega, bound in ((0.5, 2e-3), (0.8, 3e-3), (1.2, 1e-2)):
        system, q0, v0, period = _heave_case(omega)
        c = _controller(system, q0, accel_feedforward=False, gain_speed_1_s=3.0)
        dur = round(20.0 * period / DT) * DT  # a whole number of steps
        out = VesselRollout(system, controller=c).run(q0, v0, dt_s=DT, duration_s=dur, stride=10)
        t, keep = out["t"], out["t"] > dur / 2.0
        tip = np.array(
            [
                system.vessel.at(float(tt)).position[2]
                + (system.vessel.at(float(tt)).rotation @ system.tip(q[:3])[0])[2]
                for tt, q in zip(t[keep], out["q"][keep], strict=True)
            ]
        )
        h_sim = _fit(t[keep], out["q"][keep, 5], omega) / _fit(t[keep], tip, omega)
        h_lin = _linear_transfer(system, c, omega)
        assert 0.05 < abs(h_lin) < 0.6  # the loop's lag leaves something to compare
        assert abs(h_sim - h_lin) / abs(h_lin) < bound, (omega, h_sim, h_lin)


def test_a_saturating_winch_is_reported():
    """A winch too slow for the deck (0.3 m/s against a 0.8 m/s heave): the statistics say how
    often the drive limited its command, and the compensation falls short."""
    system, q0, v0, period = _heave_case(0.8, winch=Winch(max_speed_m_s=0.3))
    dur = round(6.0 * period / DT) * DT  # a whole number of steps
    z = {}
    stats = None
    for on in (False, True):
        out = VesselRollout(system, controller=_controller(system, q0, on=on)).run(
            q0, v0, dt_s=DT, duration_s=dur, stride=10
        )
        z[on] = out["q"][out["t"] > period, 5]
        stats = out["statistics"]
    assert stats["winch_limited_steps"] > 1000
    assert stats["winch_speed_max_m_s"] == pytest.approx(0.3, abs=1e-9)
    assert heave_reduction(z[False], z[True]) < 0.9


def test_an_unstable_gain_is_a_numerical_fault_with_its_time():
    """K_v dt > 2 makes the held-per-step speed loop unstable; with limits too wide to stop it
    the run diverges, and both paths say so with the time."""
    system, q0, v0, _ = _heave_case(
        0.8, winch=Winch(max_speed_m_s=1e9, max_accel_m_s2=1e12, max_power_w=1e18)
    )
    c = _controller(system, q0, gain_speed_1_s=2500.0)
    # the oscillating payout leaves the drum's range or the state diverges: either is said
    with pytest.raises(NumericalError, match=r"diverges|drum") as info:
        VesselRollout(system, controller=c).run(q0, v0, dt_s=DT, duration_s=5.0)
    assert 0.0 < info.value.time_s < 5.0
    with pytest.raises(NumericalError) as ref:
        integrate(system, q0, v0, dt_s=DT, duration_s=5.0, controller=c)
    assert 0.0 < ref.value.time_s < 5.0


def test_bad_controller_input_is_named():
    case = ahc_case(duration_s=1.0)
    for kw, name in (
        (dict(gain_position_1_s=0.0), "gain_position_1_s"),
        (dict(gain_speed_1_s=float("nan")), "gain_speed_1_s"),
        (dict(lowering_m_s=float("inf")), "lowering_m_s"),
    ):
        with pytest.raises(InputError, match=name):
            case.controller(True, **kw)
    with pytest.raises(InputError, match="system"):
        AhcController(CraneSystem(), z_ref_m=0.0, dt_s=DT)
    with pytest.raises(InputError, match="payout_m"):
        ahc_case(duration_s=1.0, payout_m=500.0)
