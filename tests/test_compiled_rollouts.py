"""The native rollouts of the shipped scenarios on the compiled kernels
(bgcrane.crane.compiled_runs.integrate_compiled: CraneRollout with the feedback controller
traced into the kernel, the chains on ModelKernels) follow the Python integrator they stand in for
(bgcrane.numerics.integrators.integrate on the scenario's system), and MuJoCo's compiled controller
is the scenario's controller.

The two native paths evaluate the same equations in other arithmetic (Newton-Euler and the
composite-rigid-body algorithm, cos and sin from tan(θ/2), against the closed form), so
their runs part by round-off grown over the run; the bounds below are that growth as
measured on every shipped scenario, with a margin.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bgcrane.control.lift import HoldController, TimeFunction
from bgcrane.crane import compiled_runs, traced_control
from bgcrane.crane import rollout as fast
from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics.integrators import integrate
from bgcrane.scenarios import get_scenario
from validate.stages import scenario_runs

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Tolerances, each with its reason.
TOL = {
    # A whole scenario, compiled against Python, RK4 at 1 ms: the largest difference of q and
    # of v over the run, relative to the largest |q| and |v| of the run. Measured over every
    # shipped scenario (10-16 s): at most 1.4e-14 (pendulum_free, undamped; the crane
    # scenarios 1.0e-14 and below): round-off of the two right-hand sides (~1e-15 of each
    # term) grown over 1e4 steps. A hundred times the largest: 1.5e-12.
    "run_rel": 1.5e-12,
    # The feedback efforts held over each step, relative to the largest: the controller is the
    # same function, its inputs the two runs' states, so the efforts part as the states do
    # times the loop gains (measured 2.5e-14, crane_lift; 1.5e-14, crane_slack); a hundred
    # times: 2.5e-12.
    "effort_rel": 2.5e-12,
    # The compiled controller against the controller on the same state: the same operations
    # in the same order, cos and sin from the same libm, so equal (measured: 0 at every state
    # drawn); four ulps of the largest effort (1e-15 relative) left for a libm whose cos,
    # called from numba, rounds otherwise.
    "controller_rel": 1e-15,
    # The numpy backend's feedback rollout against integrate over 200 steps, per state, as
    # tests/test_fast_paths.py bounds the open-loop rollout (1e-11 of the state's size).
    "numpy_rel": 1e-11,
}

#: Every shipped scenario the compiled path runs, with the backend it runs on.
COMPILED = {
    "pendulum_free": "c",
    "pendulum_damped": "c",
    "pendulum_torque": "c",
    "arm_damped": "c",
    "crane_free": "c",
    "crane_lift": "numba",
    "crane_hydraulic_lift": "numba",
    "crane_slack": "numba",
}


def _both(s, *, law: str = "smooth_cable", dt: float = 1e-3):
    """(compiled run, Python run) of a scenario on the same system."""
    system = s.native_system(wire_semantics=law)
    q0, v0 = np.array(s.q0), np.array(s.v0)
    kw = {"dt_s": dt, "duration_s": s.duration_s, "controller": s.controller}
    return compiled_runs.integrate_compiled(system, q0, v0, **kw), integrate(system, q0, v0, **kw)


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def _assert_follows(mine, ref) -> None:
    assert mine.q.shape == ref.q.shape and mine.u.shape == ref.u.shape
    np.testing.assert_array_equal(mine.t_s, ref.t_s)
    assert _rel(mine.q, ref.q) <= TOL["run_rel"]
    assert _rel(mine.v, ref.v) <= TOL["run_rel"]
    if ref.u.size and np.any(ref.u):
        assert _rel(mine.u, ref.u) <= TOL["effort_rel"]
    else:
        np.testing.assert_array_equal(mine.u, ref.u)


@pytest.mark.parametrize("name", ["crane_lift", "crane_slack"])
def test_feedback_controller_in_the_kernel_follows_integrate(name):
    """The lift (PD tracking with gravity compensation; its first 6 s: the luff and half the
    slew) and the slack-wire hold (the ball thrown up, the wire slack and snapping taut; the
    whole 10 s), their controller traced into the kernel: states and held efforts against
    integrate."""
    s = get_scenario(name)
    if name == "crane_lift":
        s = dataclasses.replace(s, duration_s=6.0)
    mine, ref = _both(s)
    assert mine.backend == "numba"
    _assert_follows(mine, ref)


def test_time_function_on_the_crane_follows_integrate():
    """The hydraulic lift's recorded efforts (a function of time, sampled per step): the
    first 4 s (boom and jib up, the slew starting) against integrate; the sampled efforts are
    the controller's."""
    s = dataclasses.replace(get_scenario("crane_hydraulic_lift"), duration_s=4.0)
    mine, ref = _both(s, law="physical")
    np.testing.assert_array_equal(mine.u, ref.u)
    _assert_follows(mine, ref)


@pytest.mark.parametrize("name", ["pendulum_free", "pendulum_damped", "pendulum_torque",
                                  "arm_damped", "crane_free"])  # fmt: skip
def test_chains_on_model_kernels_follow_integrate(name):
    """The chains (free, damped, driven by a function of time) on ModelKernels' compiled RK4
    against integrate on their ChainSystem, the whole scenario."""
    mine, ref = _both(get_scenario(name))
    assert mine.backend == "c"
    _assert_follows(mine, ref)


def test_run_native_takes_the_compiled_path_where_it_has_one():
    """run_native runs every shipped scenario compiled, says so, and keeps the Python path
    (``backend="python"``, and Euler, which no kernel has)."""
    for name, backend in COMPILED.items():
        s = dataclasses.replace(get_scenario(name), duration_s=0.05)
        assert compiled_runs.compiled_backend(s.native_system(), s.controller) == backend
    s = dataclasses.replace(get_scenario("pendulum_torque"), duration_s=0.2)
    assert scenario_runs.run_native(s).backend == "c"
    assert scenario_runs.run_native(s, backend="python").backend == "python"
    assert scenario_runs.run_native(s, method="euler").backend == "python"
    with pytest.raises(InputError, match="backend"):
        scenario_runs.run_native(s, backend="numba")


def test_systems_without_a_kernel_keep_the_python_path():
    """A controller that is neither traceable nor a function of time, a crane on a vessel,
    and Euler have no compiled path; integrate_compiled says so."""
    lift = get_scenario("crane_lift")
    system = lift.native_system()
    assert compiled_runs.compiled_backend(system, lambda t, q, v: np.zeros(3)) is None
    assert compiled_runs.compiled_backend(system, lift.controller, "euler") is None
    vessel = get_scenario("vessel_regular")
    assert compiled_runs.compiled_backend(vessel.native_system(), vessel.controller) is None
    with pytest.raises(InputError, match="system"):
        compiled_runs.integrate_compiled(
            vessel.native_system(), vessel.q0, vessel.v0, dt_s=1e-3, duration_s=0.01
        )
    with pytest.raises(InputError, match="controller"):
        fast.CraneRollout(system, controller=lambda t, q, v: np.zeros(3))


def test_feedback_loop_steps_as_the_open_loop_kernel():
    """The feedback loop is emit's RK4 loop with each step's efforts computed in it: fed
    the efforts it held, the open-loop kernel repeats its run bit for bit; a batch on two
    threads equals each state run alone; the held reference equals the sampled one for the
    hold controller."""
    s = get_scenario("crane_lift")
    system = s.native_system()
    roll = fast.CraneRollout(system, backend="numba", controller=s.controller)
    q0 = np.array([s.q0, s.q0, s.q0])
    v0 = np.array([s.v0, s.v0, s.v0])
    q0[1, 5] += 0.3
    v0[2, :3] = [0.05, -0.02, 0.04]
    steps = 2000
    out = roll.rollout(q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, threads=2)
    assert out["u"].shape == (3, steps, 3)
    plain = fast.CraneRollout(system, backend="numba")
    again = plain.rollout(q0, v0, dt_s=1e-3, duration_s=steps * 1e-3, u=out["u"])
    np.testing.assert_array_equal(again["q"], out["q"])
    np.testing.assert_array_equal(again["v"], out["v"])
    for i in range(3):
        alone = roll.rollout(q0[i], v0[i], dt_s=1e-3, duration_s=steps * 1e-3)
        np.testing.assert_array_equal(alone["q"][0], out["q"][i])
    hold = fast.CraneRollout(system, backend="numba", controller=HoldController())
    held = hold.rollout(
        q0, v0, dt_s=1e-3, duration_s=0.2, reference=hold.reference_rows(1e-3, 1)[0]
    )
    sampled = hold.rollout(q0, v0, dt_s=1e-3, duration_s=0.2)
    np.testing.assert_array_equal(held["q"], sampled["q"])
    last = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, record=False)
    np.testing.assert_array_equal(last["q"], out["q"][:, 200])
    with pytest.raises(InputError, match=r"^u: "):
        roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, u=np.zeros(3))
    with pytest.raises(InputError, match="reference"):
        roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, reference=np.zeros((19, 9)))
    with pytest.raises(InputError, match="reference"):
        plain.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, reference=np.zeros(9))


def test_numpy_backend_feedback_follows_integrate():
    """Without numba the feedback rollout runs the controller's effort on the batch's arrays:
    200 steps of the lift from two states against integrate, per state."""
    s = get_scenario("crane_lift")
    system = s.native_system()
    roll = fast.CraneRollout(system, backend="numpy", controller=s.controller)
    q0 = np.array([s.q0, s.q0])
    v0 = np.array([s.v0, s.v0])
    q0[1, 1] += 0.05
    out = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.2)
    for i in range(2):
        ref = integrate(system, q0[i], v0[i], dt_s=1e-3, duration_s=0.2, controller=s.controller)
        scale = np.max(np.abs(ref.q)) + np.max(np.abs(ref.v))
        assert np.max(np.abs(out["q"][i] - ref.q)) <= TOL["numpy_rel"] * scale
        assert np.max(np.abs(out["v"][i] - ref.v)) <= TOL["numpy_rel"] * scale
        assert _rel(out["u"][i], ref.u) <= TOL["effort_rel"]


def test_compiled_controller_is_the_controller():
    """CompiledController (MuJoCo's per-step controller) against the LiftController and the
    HoldController at random states, on the sampled grid and off it."""
    rng = np.random.default_rng(3)
    for c in (get_scenario("crane_lift").controller, HoldController()):
        compiled = traced_control.CompiledController(c, dt_s=1e-3, duration_s=16.0)
        for k in rng.integers(0, 16000, 25):
            for t in (float(np.float64(k) * 1e-3), float(k) * 1e-3 + 3.7e-4):
                q = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.normal(size=3)])
                v = rng.normal(size=6) * 0.3
                ref = c(t, q, v)
                assert np.max(np.abs(compiled(t, q, v) - ref)) <= TOL["controller_rel"] * np.max(
                    np.abs(ref)
                )
    with pytest.raises(InputError, match="controller"):
        traced_control.CompiledController(lambda t, q, v: np.zeros(3), dt_s=1e-3, duration_s=0.01)


def test_mujoco_with_the_compiled_controller_is_unchanged():
    """The MuJoCo run with the compiled controller (and with the sampled recorded efforts)
    against the run with the scenario's own controller: 2 s each."""
    for name in ("crane_lift", "crane_hydraulic_lift"):
        s = dataclasses.replace(get_scenario(name), duration_s=2.0)
        mine = scenario_runs.run_mujoco(s)
        ref = scenario_runs.run_mujoco(s, backend="python")
        assert _rel(mine.q, ref.q) <= TOL["run_rel"]
        assert _rel(mine.u, ref.u) <= TOL["effort_rel"]


def _nan_from(t0: float, nu: int):
    def fn(t, q, v):
        return np.full(nu, np.nan if t >= t0 else 1.0)

    return TimeFunction(fn)


@pytest.mark.parametrize("name", ["pendulum_torque", "crane_hydraulic_lift"])
def test_a_compiled_run_that_goes_bad_raises_as_integrate(name):
    """A controller that returns NaN from t = 0.05 s, and a crane lift at dt = 0.2 s (it
    diverges): the compiled run raises integrate's error, with its time and state."""
    s = get_scenario(name)
    system = s.native_system(wire_semantics="physical")
    q0, v0 = np.array(s.q0), np.array(s.v0)
    kw = {"dt_s": 1e-3, "duration_s": 0.1, "controller": _nan_from(0.05, system.nu)}
    with pytest.raises(NumericalError, match="non-finite input") as mine:
        compiled_runs.integrate_compiled(system, q0, v0, **kw)
    with pytest.raises(NumericalError, match="non-finite input") as ref:
        integrate(system, q0, v0, **kw)
    assert mine.value.time_s == ref.value.time_s == pytest.approx(0.05)
    np.testing.assert_allclose(mine.value.state, ref.value.state, rtol=TOL["run_rel"])


def test_a_diverging_compiled_lift_raises_as_integrate():
    """The lift at dt = 0.2 s diverges on both paths: the same message, a time in the run and
    the state past the divergence bound (where exactly depends on the last bits)."""
    s = dataclasses.replace(get_scenario("crane_lift"), duration_s=5.0)
    for backend in ("auto", "python"):
        with pytest.raises(NumericalError, match="diverges") as info:
            scenario_runs.run_native(s, dt=0.2, backend=backend)
        assert 0.0 < info.value.time_s < 5.0 and len(info.value.state) == 12


def test_reference_rows_sample_the_reference():
    """The sampled reference is the controller's at t_k = k dt, computed once and shared."""
    c = get_scenario("crane_lift").controller
    rows = traced_control.reference_rows(c, 1e-3, 16000)
    assert rows.shape == (16000, 9) and not rows.flags.writeable
    assert traced_control.reference_rows(c, 1e-3, 16000) is rows
    for k in (0, 1000, 5501, 15999):
        t = (np.arange(16000) * 1e-3)[k]
        np.testing.assert_array_equal(rows[k], np.concatenate(c.reference(float(t))))
    assert math.isclose(rows[-1, 0], 0.6, abs_tol=1e-12)  # the slew's end
