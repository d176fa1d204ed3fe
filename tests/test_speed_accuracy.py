"""The speed-accuracy sweep: every integrator at every step, errors that behave as the
methods' orders say, and native RK4/Euler equal to MuJoCo's."""

from __future__ import annotations

import pytest

from validate.stages.speed_accuracy import DTS_S, METHODS, sweep

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


@pytest.fixture(scope="module")
def arm_sweep():
    """The undamped arm (a double pendulum) over 1 s, once."""
    return sweep("arm", duration_s=1.0)


def _err(result, engine, method, dt):
    (row,) = [
        r
        for r in result["runs"]
        if (r["engine"], r["integrator"], r["dt_s"]) == (engine, method, dt)
    ]
    return row


def test_every_integrator_and_step_is_run(arm_sweep):
    """5 (engine, integrator) pairs x every step of DTS_S."""
    got = {(r["engine"], r["integrator"], r["dt_s"]) for r in arm_sweep["runs"]}
    assert got == {(e, m, dt) for e, m in METHODS for dt in DTS_S}


def test_rk4_is_fourth_order_and_euler_first_order(arm_sweep):
    """Halving dt divides RK4's error by ~16 and Euler's by ~2 (bounds 8-32 and 1.5-3)."""
    for engine in ("native", "mujoco"):
        rk = (
            _err(arm_sweep, engine, "rk4", 2e-3)["error_rad"]
            / _err(arm_sweep, engine, "rk4", 1e-3)["error_rad"]
        )
        eu = (
            _err(arm_sweep, engine, "euler", 2e-3)["error_rad"]
            / _err(arm_sweep, engine, "euler", 1e-3)["error_rad"]
        )
        assert 8 < rk < 32, (engine, rk)
        assert 1.5 < eu < 3, (engine, eu)


def test_native_integrators_match_mujoco(arm_sweep):
    """Same method, same step: native and MuJoCo errors against the reference agree to 1e-9
    relative plus 1e-12 rad (they take the same stages, round-off apart)."""
    for method in ("rk4", "euler"):
        for dt in DTS_S:
            a = _err(arm_sweep, "native", method, dt)["error_rad"]
            b = _err(arm_sweep, "mujoco", method, dt)["error_rad"]
            assert abs(a - b) <= 1e-9 * b + 1e-12, (method, dt, a, b)
