"""The compiled vessel rollout and its sources: scalar Newton-Euler on a moving base, the
tabulated vessel motion, the traced controller, and the kernel against the reference path."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bgcrane
from bgcrane.control.lift import LIFT_START, HoldController
from bgcrane.errors import InputError
from bgcrane.laws.wire import FLOAT_OPS
from bgcrane.numerics.integrators import integrate
from bgcrane.offshore.vessel_rollout import VesselRollout
from bgcrane.rigid.newton_euler import bias, link_constants
from bgcrane.rigid.root_motion import BaseState
from bgcrane.scenarios import get_scenario, vessel_irregular
from bgcrane.sea.vessel import MotionTable
from tests.chains import random_chain_urdf

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

# Newton-Euler in link frames against Model.inverse_dynamics(base=) (the batched Newton-Euler,
# itself held to Pinocchio's free flyer): measured 8.7e-15 of max(1, |τ|) over the shipped
# models and random 5-dof chains with prismatic joints.
NE_BOUND = 2e-13
# The compiled (and the uncompiled generated) rollout against integrate(CraneSystem) on the
# same motion table, 2 s at 1 ms: measured 2.4e-15 (q) and 8.9e-15 (v), absolute, with q up
# to 30 m; the last stage at (k + 1) h instead of t + h moves it by less.
ROLLOUT_BOUND = 1e-12
# The efforts a run records against the controller evaluated on floats at the same states,
# relative to each effort's largest magnitude: measured 6.9e-16 (hold controller).
EFFORT_BOUND = 7e-15


def _random_base(rng) -> BaseState:
    rot = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    p, v, w, a, al = rng.normal(size=(5, 3))
    return BaseState(p, rot, v, w, a, al)


def _joints(model, q):
    return [
        (math.cos(x), math.sin(x)) if j.is_revolute else float(x)
        for x, j in zip(q, model.chain.joints, strict=True)
    ]


def _models(tmp_path):
    rng = np.random.default_rng(7)
    models = [bgcrane.load(n) for n in ("pendulum", "arm", "crane")]
    for i in range(3):
        text, _ = random_chain_urdf(rng, 5)
        path = tmp_path / f"chain{i}.urdf"
        path.write_text(text)
        models.append(bgcrane.load_model(path))
    return models


def test_newton_euler_matches_the_batched_recursion_on_a_moving_base(tmp_path):
    rng = np.random.default_rng(0)
    kinds = set()
    for model in _models(tmp_path):
        links = link_constants(model.chain)
        kinds |= {j.type for j in model.chain.joints}
        for _ in range(10):
            q, v, a = (x[0] for x in model.random_state(rng, 1))
            base = _random_base(rng)
            ref = model.inverse_dynamics(q, v, a, base=base)
            rt = base.rotation.T
            mine = bias(
                links,
                _joints(model, q),
                v.tolist(),
                rt @ base.angular_velocity,
                rt @ base.angular_acceleration,
                rt @ (base.linear_acceleration - model.gravity_m_s2),
                a.tolist(),
            )
            err = np.max(np.abs(np.array(mine) - ref)) / max(1.0, np.max(np.abs(ref)))
            assert err < NE_BOUND, (model.name, err)
            # At rest (the fixed base): C q̇ + g + M q̈, the fixed-base dynamics.
            fixed = bias(links, _joints(model, q), v, (0, 0, 0), (0, 0, 0), -model.gravity_m_s2, a)
            ref0 = model.inverse_dynamics(q, v, a)
            assert np.max(np.abs(np.array(fixed) - ref0)) < NE_BOUND * max(1, np.abs(ref0).max())
    assert {"prismatic", "revolute"} <= kinds


def test_newton_euler_does_not_see_the_roots_velocity():
    """Galilean invariance, which lets the kernels start from zero linear velocity: two bases
    that differ only in the origin's velocity give one bias (through the batched recursion,
    which does take the velocity)."""
    model = bgcrane.load("crane")
    rng = np.random.default_rng(3)
    q, v, _ = (x[0] for x in model.random_state(rng, 1))
    base = _random_base(rng)
    moved = BaseState(
        base.position,
        base.rotation,
        base.linear_velocity + np.array([3.0, -2.0, 5.0]),
        base.angular_velocity,
        base.linear_acceleration,
        base.angular_acceleration,
    )
    a, b = model.base_bias(q, v, base), model.base_bias(q, v, moved)
    assert np.max(np.abs(a - b)) < NE_BOUND * np.abs(a).max()


def test_the_motion_table_is_exact_at_its_knots_and_close_between(tmp_path):
    sea = vessel_irregular(2.5, 8.0, duration_s=60.0).vessel
    table = MotionTable(sea, 60.0)
    for k in (0, 7, 1199):
        t = k * table.knot_s
        for mine, ref in zip(table.dofs(t), sea.dofs(t), strict=True):
            assert np.max(np.abs(mine - ref)) < 1e-12 * (1.0 + np.abs(ref).max())
    # Between knots, relative to the largest degree of freedom: measured 1.6e-11 (positions),
    # 5.8e-10 (velocities), 1.2e-7 (accelerations) over 10 min; bounds ~30x.
    bounds = (5e-10, 2e-8, 4e-6)
    rng = np.random.default_rng(1)
    worst = np.zeros(3)
    for t in rng.uniform(0.0, 59.9, 200):
        for i, (mine, ref) in enumerate(zip(table.dofs(t), sea.dofs(t), strict=True)):
            worst[i] = max(worst[i], np.max(np.abs(mine - ref)) / np.abs(ref).max())
    assert np.all(worst < bounds), worst
    # The grid evaluation equals the component sum (its phases factored per chunk).
    x, xd, xdd = sea.dofs_grid(0.5, 3000)
    for k in (0, 1, 2047, 2048, 2999):
        for mine, ref in zip((x[k], xd[k], xdd[k]), sea.dofs(0.5 * k), strict=True):
            assert np.max(np.abs(mine - ref)) < 1e-12 * np.abs(ref).max()


def test_the_traced_controller_is_the_controllers_source():
    """HoldController calls LiftController.effort on floats; the kernel traces the same
    function: the generated `control` run by Python gives HoldController's efforts."""
    s = get_scenario("vessel_regular")
    roll = VesselRollout(s.native_system(), controller=HoldController(), backend="python")
    ns = {"np": np}
    exec(roll.kernel_source(0.05), ns)
    n_cp = sum(p.startswith("cp") for p in inspect.signature(ns["control"]).parameters)
    rng = np.random.default_rng(2)
    ctrl = HoldController()
    for _ in range(20):
        q = np.concatenate([rng.uniform(-1, 1, 3), rng.normal(size=3)])
        v = rng.normal(size=6)
        ref = ctrl(0.0, q, v)
        base = [0.0] * 33  # the hold controller reads no base quantity
        mine = np.array(ns["control"](0.0, *([0.0] * n_cp), *q, *v, *base))
        assert np.max(np.abs(mine - ref)) <= 1e-12 * np.abs(ref).max()
    # and the floats path is the same function with the math module's trig
    theta = [0.1, 0.6, -0.7]
    trig = [(math.cos(x), math.sin(x)) for x in theta]
    ref = list(LIFT_START)
    mine = ctrl.effort(FLOAT_OPS, trig, theta, [0.0] * 3, ref, [0.0] * 3, [0.0] * 3)
    assert mine == list(ctrl(0.0, np.array([*theta, 0, 0, 0]), np.zeros(6)))


def _reference_case(duration_s, *, throw_up=0.0):
    s = vessel_irregular(2.5, 8.0, duration_s=duration_s)
    system = s.native_system(wire_semantics="smooth_cable")
    system.vessel = MotionTable(s.vessel, duration_s + 1.0)
    q0, v0 = np.array(s.q0, float), np.array(s.v0, float)
    v0[5] += throw_up
    ref = integrate(system, q0, v0, dt_s=1e-3, duration_s=duration_s, controller=s.controller)
    return system, q0, v0, ref


@pytest.mark.parametrize("backend", ["numba", "python"])
def test_the_kernel_follows_the_reference_path(backend):
    """2 s in a sea with the ball thrown up (the wire goes slack and snaps taut): states,
    statistics and kept states against integrate(CraneSystem) on the same motion."""
    from validate.stages.vessel_runs import wire_statistics

    system, q0, v0, ref = _reference_case(2.0, throw_up=6.0)
    roll = VesselRollout(system, controller=HoldController(), backend=backend)
    assert roll.backend == backend
    out = roll.run(q0, v0, dt_s=1e-3, duration_s=2.0)
    assert np.max(np.abs(out["q"] - ref.q)) < ROLLOUT_BOUND
    assert np.max(np.abs(out["v"] - ref.v)) < ROLLOUT_BOUND
    cols = {k: [] for k in ("length", "stretch", "tension", "rate")}
    for t, q, v in zip(ref.t_s, ref.q, ref.v, strict=True):
        w = system.wire_on_vessel(q, v, system.vessel.at(float(t)))
        for key, value in zip(
            cols, (w.length_m, w.stretch_m, w.tension_n, w.rate_m_s), strict=True
        ):
            cols[key].append(value)
    series = {k: np.array(x) for k, x in cols.items()}
    st = wire_statistics(ref.t_s, series, out["statistics"]["static_tension_n"])
    assert st["snaps"] >= 1 and st["slack_intervals"] >= 1  # the case has both
    for key, value in st.items():
        got = out["statistics"][key]
        assert got == value if isinstance(value, int) else abs(got - value) <= 1e-9 * abs(value)
    np.testing.assert_allclose(out["tension_n"], series["tension"], rtol=1e-9, atol=1e-3)
    # The efforts recorded with the kept states are the controller's at those states (the
    # traced HoldController: measured 6.9e-16 of each effort's largest magnitude).
    ctrl = HoldController()
    mine = np.array([ctrl(t, q, v) for t, q, v in zip(out["t"], out["q"], out["v"], strict=True)])
    scale = np.abs(mine).max(axis=0)
    assert np.all(np.abs(out["u"] - mine).max(axis=0) <= EFFORT_BOUND * scale)


def test_a_prepared_kernel_serves_every_rollout_with_its_source():
    """VesselRollout.prepare builds the kernel before any run; another rollout of a system
    with the same constants on another motion (the vessel scenarios: regular and irregular
    seas) runs it without compiling, and records the held efforts with the states."""
    reg, irr = get_scenario("vessel_regular"), get_scenario("vessel_irregular")
    first = VesselRollout(reg.native_system(), controller=HoldController())
    first.prepare()
    system = irr.native_system()
    system.vessel = MotionTable(irr.vessel, 0.2)
    other = VesselRollout(system, controller=HoldController())
    assert other.kernel_source(0.05) == first.kernel_source(0.05)
    out = other.run(np.array(irr.q0), np.array(irr.v0), dt_s=1e-3, duration_s=0.1, stride=10)
    assert other.compile_seconds == 0.0
    assert out["u"].shape == (11, 3) and np.all(np.isfinite(out["u"]))


def test_strides_and_chunks_do_not_change_the_run():
    system, q0, v0, _ = _reference_case(0.5)
    roll = VesselRollout(system, controller=HoldController())
    full = roll.run(q0, v0, dt_s=1e-3, duration_s=0.5)
    kept = roll.run(q0, v0, dt_s=1e-3, duration_s=0.5, stride=7, chunk_steps=33)
    idx = np.append(np.arange(0, 501, 7), 500)
    assert np.array_equal(kept["t"], idx * 1e-3)
    assert np.array_equal(kept["q"], full["q"][idx])
    assert kept["statistics"] == full["statistics"]


def test_bad_input_is_named():
    with pytest.raises(InputError, match="system"):
        VesselRollout(bgcrane.crane.system.CraneSystem())
    s = get_scenario("vessel_regular")
    with pytest.raises(InputError, match="controller"):
        VesselRollout(s.native_system(), controller=s.controller.__call__)
    with pytest.raises(InputError, match="backend"):
        VesselRollout(s.native_system(), backend="cuda")
    roll = VesselRollout(s.native_system(), backend="python")
    for kw, name in (
        (dict(dt_s=0.0, duration_s=1.0), "dt_s"),
        (dict(dt_s=1e-3, duration_s=-1.0), "duration_s"),
        (dict(dt_s=1e-3, duration_s=1.0, stride=0), "stride"),
    ):
        with pytest.raises(InputError, match=name):
            roll.run(s.q0, s.v0, **kw)
    with pytest.raises(InputError, match="q0"):
        roll.run(np.zeros(5), np.zeros(6), dt_s=1e-3, duration_s=0.01)
    with pytest.raises(InputError, match=r"MotionTable\.knot_s"):
        MotionTable(s.vessel, 1.0, knot_s=0.0)
    with pytest.raises(InputError, match=r"MotionTable\.motion"):
        MotionTable(object(), 1.0)


def test_root_terms_match_the_batched_recursion(tmp_path):
    """moving_base_energy (link-frame Newton-Euler on floats) against the batched spatial
    recursion in root coordinates, Model._newton_euler: kinetic energy and the root wrench
    (measured 1e-15 relative)."""
    rng = np.random.default_rng(11)
    for model in _models(tmp_path):
        for _ in range(5):
            q, v, a = (x[0] for x in model.random_state(rng, 1))
            base = _random_base(rng)
            got = model.moving_base_energy(q, v, a, base)
            kin = model._kinematics(q[None])
            vel, forces, v0 = model._newton_euler(kin, v[None], a[None], base)
            iv = (kin.inertia[0] @ vel[0][..., None])[..., 0]
            kinetic = 0.5 * float(np.sum(vel[0] * iv))
            wrench = forces[0].sum(axis=0)
            assert abs(got.kinetic_j - kinetic) <= NE_BOUND * max(1.0, kinetic)
            scale = max(1.0, np.abs(wrench).max())
            assert np.max(np.abs(got.total_force_n_nm - wrench)) <= NE_BOUND * scale
            assert np.array_equal(got.root_twist_m_s_rad_s, v0)
