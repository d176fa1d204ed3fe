"""Native integrators: MuJoCo's step semantics, RK4 order, held controls, the DOP853 reference."""

from __future__ import annotations

import math
import pickle

import mujoco
import numpy as np
import pytest

from bgcrane.errors import InputError, NumericalError
from bgcrane.numerics.integrators import (
    Trajectory,
    euler_step,
    integrate,
    rk4_step,
    solve_reference,
    step_count,
)
from bgcrane.scenarios import get_scenario
from validate.engines import mujoco_backend as mb

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

SEED = 20261205
#: One step from the same state by the same formulas differs only by the order of floating
#: point operations: a few ulps of the largest rate (|v| < 10 here), so 1e-13.
ONE_STEP_TOL = 1e-13


def _mujoco_step(name, q, v, u, dt, integrator, *, damping=None, without_payload=False):
    model = mb.load_model(name, without_payload=without_payload)
    model.opt.timestep = dt
    model.opt.integrator = int(getattr(mujoco.mjtIntegrator, mb.INTEGRATORS[integrator]))
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    sys = mb.MujocoSystem.from_model(model)
    if damping is not None:
        model.dof_damping[sys.dof_index[: len(damping)]] = damping
    sys.set_state(q, v)
    sys.data.ctrl[: len(u)] = u
    mujoco.mj_step(model, sys.data)
    return sys.get_state()


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("name", ["pendulum_damped", "arm_damped", "crane_free", "crane_slack"])
def test_one_step_equals_mujoco(name, integrator, engine_wire_law):
    """From random states, one native step (RK4, or semi-implicit Euler with implicit joint
    damping) equals one mj_step of the same integrator with the same held ctrl; for the crane
    with payload this includes the wire (the law the engine applies, probed), whose damper
    MuJoCo's Euler keeps explicit."""
    s = get_scenario(name)
    system = s.native_system(wire_semantics=engine_wire_law)
    rng = np.random.default_rng(SEED)
    step = rk4_step if integrator == "rk4" else euler_step
    for _ in range(3):
        q = np.array(s.q0) + rng.normal(0, 0.05, system.n)
        v = np.array(s.v0) + rng.normal(0, 0.3, system.n)
        u = s.controller(0.0, q, v) if s.controller else np.zeros(system.nu)
        qm, vm = _mujoco_step(
            s.model,
            q,
            v,
            u,
            1e-3,
            integrator,
            damping=s.damping_n_m_s,
            without_payload=(s.model == "crane" and not s.payload),
        )
        qn, vn = step(system, q, v, u, 1e-3)
        np.testing.assert_allclose(qn, qm, rtol=0, atol=ONE_STEP_TOL * 10)
        np.testing.assert_allclose(vn, vm, rtol=0, atol=ONE_STEP_TOL * 100)


def test_rk4_is_fourth_order():
    """RK4's largest error over 2 s against DOP853 (rtol 1e-13, far below RK4's 1e-6..1e-9)
    falls by 2⁴ = 16 (accepted: 15-17) each time the step halves, for the pendulum from 60°."""
    s = get_scenario("pendulum_free")
    system = s.native_system()
    q0, v0 = np.array(s.q0), np.array(s.v0)
    grid = np.arange(51) * 0.04
    ref = solve_reference(system, q0, v0, duration_s=2.0, t_eval=grid, rtol=1e-13, atol=1e-13)
    errs = []
    for dt in (0.02, 0.01, 0.005):
        tr = integrate(system, q0, v0, dt_s=dt, duration_s=2.0)
        errs.append(np.abs(tr.q[:: round(0.04 / dt), 0] - ref.q[:, 0]).max())
    assert 15.0 < errs[0] / errs[1] < 17.0
    assert 15.0 < errs[1] / errs[2] < 17.0


def test_euler_is_semi_implicit():
    """Euler updates v first, then q with the new v: on q̈ = 0 from v₀ one step gives
    q = q₀ + h v₀, and with damping d the velocity is v₀ (M)/(M + h d) (implicit damper)."""
    s = get_scenario("pendulum_damped")
    system = s.native_system()
    # At the bottom (θ = 0) gravity's torque is zero, so only the damper acts.
    q, v = euler_step(system, np.array([0.0]), np.array([1.0]), np.zeros(0), 0.1)
    inertia = 2.0 * 1.0**2 / 3.0  # m l² / 3 about the hinge
    v_expected = 1.0 - 0.1 * 0.5 * 1.0 / (inertia + 0.1 * 0.5)
    assert v[0] == pytest.approx(v_expected, rel=1e-14)
    assert q[0] == pytest.approx(0.1 * v[0], rel=1e-14)


def test_controls_are_held_over_each_step():
    """The controller is called once per step, at the step start, with that step's state."""
    s = get_scenario("pendulum_free")
    system = s.native_system(dynamics="closed_form")
    calls = []

    class Probe:
        n, nu = system.n, 1

        def acceleration(self, q, v, u, *, implicit_dt=0.0):
            calls.append(("a", float(u[0])))
            return system.acceleration(q, v, np.zeros(0))

    def ctrl(t, q, v):
        calls.append(("c", t))
        return np.array([t])

    tr = integrate(
        Probe(), np.array([1.0]), np.array([0.0]), dt_s=0.1, duration_s=0.3, controller=ctrl
    )
    kinds = [c[0] for c in calls]
    assert kinds == ["c", "a", "a", "a", "a"] * 3
    assert [c[1] for c in calls if c[0] == "a"] == pytest.approx([0.0] * 4 + [0.1] * 4 + [0.2] * 4)
    np.testing.assert_allclose(tr.u[:, 0], [0.0, 0.1, 0.2])


def test_bad_arguments_and_divergence():
    """A bad method or step raises InputError; a state that blows up raises NumericalError."""
    s = get_scenario("pendulum_free")
    system = s.native_system()
    with pytest.raises(InputError):
        integrate(system, [0.0], [0.0], dt_s=1e-3, duration_s=1.0, method="leapfrog")
    with pytest.raises(InputError):
        integrate(system, [0.0], [0.0], dt_s=-1.0, duration_s=1.0)

    class Blowup:
        n, nu = 1, 0

        def acceleration(self, q, v, u, *, implicit_dt=0.0):
            return np.array([math.inf])

    with pytest.raises(NumericalError):
        integrate(Blowup(), [0.0], [0.0], dt_s=1e-3, duration_s=1.0)


def test_step_count_is_a_whole_number_of_steps_or_an_error():
    """Every rollout turns (duration_s, dt_s) into steps by one rule: 0.3 s of 0.1 s is 3
    steps (0.3 / 0.1 = 2.9999999999999996 in floats), and a duration that is not a whole
    number of steps is refused instead of ending the run early or late."""
    assert step_count(0.3, 0.1) == 3
    assert step_count(10.0, 1e-3) == 10_000
    assert step_count(0.0, 0.01) == 0
    for duration, dt in ((2.0, 0.003), (1.0, 0.0), (1.0, -0.1), (float("nan"), 0.1)):
        with pytest.raises(InputError):
            step_count(duration, dt)


def test_a_trajectory_pickles_and_its_mappings_stay_read_only():
    """A run crosses process boundaries (the runner's workers, Dask): its energies survive a
    pickle, and no consumer can change a run's energies in place."""
    s = get_scenario("pendulum_free")
    run = integrate(s.native_system(), np.array(s.q0), np.array(s.v0), dt_s=1e-3, duration_s=0.01)
    run = Trajectory(**{**vars(run), "energy": {"total": np.arange(run.t_s.size, dtype=float)}})
    back = pickle.loads(pickle.dumps(run))
    assert np.array_equal(back.q, run.q)
    assert np.array_equal(back.energy["total"], run.energy["total"])
    with pytest.raises(TypeError):
        run.energy["total"] = np.zeros(1)
