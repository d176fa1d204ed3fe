"""The fast paths of bgcrane.crane.rollout equal the reference paths they stand in for, and MuJoCo.

The rollout tests run both backends of CraneRollout (numpy, and the numba kernel generated
from the same source); tests/test_jit.py holds the compiled kernel to the numpy path.
"""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from bgcrane.crane import batch_rhs, static_terms
from bgcrane.crane import rollout as fast
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import InputError, NumericalError
from bgcrane.laws.wire import WIRE_LAWS
from bgcrane.numerics.integrators import integrate
from bgcrane.rigid import closed_form as cf
from validate.results.tolerances import tolerance

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Tolerances, each with its reason.
TOL = {
    # The same closed form rearranged (s² = 1 − c², cos/sin from tan(θ/2), angle-sum products):
    # each entry is a sum of a few products, so the two differ by a few ulps of the largest
    # term (seen: 9e-16); 1e-13 of the largest entry leaves two decades, while any wrong
    # coefficient shows at 1e-4 or more.
    "closed_form_rel": 1e-13,
    # Against the generic spatial-algebra builder, which sums ~100 products of 6x6 inertias
    # (seen: 9e-16 relative); 1e-12 of the largest entry.
    "generic_rel": 1e-12,
    # The fused right-hand side against CraneSystem.acceleration: a 3x3 solve and the wire's
    # force (k Δl with k = 4e6 N/m, Δl ~ 1 m, the sum of terms up to 1e7 N) in another order
    # (seen: 4e-15 of each component's largest value); the MuJoCo issue asks 1e-12.
    "rhs_rel": 1e-12,
    # 200 RK4 steps of both implementations: per-step round-off (~1e-15 relative of the state)
    # could accumulate to ~1e-13 (seen: 1e-16); 1e-11 of the state's size [rad, m].
    "rollout_vs_integrate": 1e-11,
    # Native RK4 against MuJoCo's RK4 at 1 ms over 10 s: the harness's open-loop bounds
    # (validate/results/tolerances.py "trajectory" and "payload", 1e-8 rad and 1e-8 m, the MuJoCo
    # issue's), read below. The same equations, stages and held controls, so round-off only,
    # grown by the swinging payload whose wire goes slack and snaps taut (seen: 1e-11 rad and
    # 1.2e-11 m here, 1e-9 over 256 such states; 3e-12 rad for the bare crane).
}


@pytest.fixture(scope="module")
def crane() -> bgcrane.Model:
    """The shipped crane."""
    return bgcrane.load("crane")


@pytest.fixture(scope="module")
def params(crane) -> cf.CraneParams:
    """Its closed-form parameters."""
    return cf.crane_params(crane.chain)


#: The backends of CraneRollout under test (numba is in the test extra: imported outright).
BACKENDS = ["numpy", "numba"]


@pytest.fixture(scope="module")
def systems() -> dict[str, CraneSystem]:
    """The crane system with each wire law, damped joints."""
    return {
        sem: CraneSystem(wire_semantics=sem, damping_n_m_s=[2.0e5, 4.0e5, 1.0e5])
        for sem in WIRE_LAWS
    }


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _states(rng, system, n, *, slack_share=0.3):
    """Crane poses in the joint ranges, rates up to 0.5 rad/s; the payload displaced from its
    hanging equilibrium by up to 1.5 m (some slack: pulled 0.5-2 m above it)."""
    theta = np.column_stack(
        [rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.1, 1.2, n), rng.uniform(-2.3, 0.2, n)]
    )
    q = np.array([system.hanging_state(t)[0] for t in theta])
    q[:, 3:] += rng.uniform(-1.5, 1.5, (n, 3))
    slack = rng.random(n) < slack_share
    q[slack, 5] += rng.uniform(0.5, 2.0, int(slack.sum())) + 1.5
    v = np.concatenate([rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-2.0, 2.0, (n, 3))], axis=1)
    u = rng.uniform(-1.0, 1.0, (n, 3)) * np.array([2.0e6, 8.0e6, 6.0e6])
    return q, v, u


# ---------------------------------------------------------------------------- trigonometry
def test_half_angle_cos_sin_equal_numpy():
    """cos and sin from tan(θ/2) are within 3e-16 of numpy's over |θ| ≤ 100 rad, at 0, ±π/2,
    ±π and the doubles next to π (where tan(θ/2) is ~1e16)."""
    rng = np.random.default_rng(1)
    theta = np.concatenate(
        [
            rng.uniform(-100.0, 100.0, 200_000),
            [0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi, np.nextafter(np.pi, 0.0)],
            [np.nextafter(np.pi, 4.0), 1e-300, -1e-12],
        ]
    )
    c, s = batch_rhs._cos_sin(theta, 0.5, 1.0)
    # Both are rounded results of exact values in [-1, 1]: a few ulps of 1 is 3e-16.
    assert np.max(np.abs(c - np.cos(theta))) <= 3e-16
    assert np.max(np.abs(s - np.sin(theta))) <= 3e-16


# ---------------------------------------------------------------------------- static terms
def test_static_terms_equal_closed_form(params):
    """M, C q̇ and g of the fast path equal closed_form.crane_dynamics's M, C @ q̇ and g to
    1e-13 of their largest entry over 5000 random states, across chunk boundaries."""
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (5000, 3))
    v = rng.uniform(-2.0, 2.0, (5000, 3))
    ref = cf.crane_dynamics(params, q, v)
    for chunk in (None, 777):
        got = static_terms.crane_static_terms(params, q, v, chunk=chunk)
        assert got.M.shape == (5000, 3, 3) and got.Cv.shape == got.g.shape == (5000, 3)
        assert _rel(got.M, ref.M) <= TOL["closed_form_rel"]
        assert _rel(got.Cv, np.einsum("bij,bj->bi", ref.C, v)) <= TOL["closed_form_rel"]
        assert _rel(got.g, ref.g) <= TOL["closed_form_rel"]
        # The structural zeros are exact, and M is exactly symmetric.
        assert np.all(got.M[:, 0, 1:] == 0.0) and np.all(got.M[:, 1:, 0] == 0.0)
        assert np.all(got.g[:, 0] == 0.0)
        np.testing.assert_array_equal(got.M, np.swapaxes(got.M, 1, 2))


def test_static_terms_equal_generic_model(crane, params):
    """The fast path equals the generic builder (M, C(q, q̇) q̇, g) to 1e-12 on 300 states."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (300, 3))
    v = rng.uniform(-2.0, 2.0, (300, 3))
    got = static_terms.crane_static_terms(params, q, v)
    assert _rel(got.M, crane.mass_matrix(q)) <= TOL["generic_rel"]
    cv = np.einsum("bij,bj->bi", crane.coriolis_matrix(q, v), v)
    assert _rel(got.Cv, cv) <= TOL["generic_rel"]
    assert _rel(got.g, crane.gravity_torque(q)) <= TOL["generic_rel"]


def test_static_terms_single_state_and_bad_input(params):
    """One state of shape (3,) gives a batch of one equal to the batched row; wrong shapes and
    a non-positive chunk raise InputError naming the argument."""
    rng = np.random.default_rng(4)
    q = rng.uniform(-np.pi, np.pi, (5, 3))
    v = rng.uniform(-1.0, 1.0, (5, 3))
    batch = static_terms.crane_static_terms(params, q, v)
    one = static_terms.crane_static_terms(params, q[2], v[2])
    assert one.M.shape == (1, 3, 3)
    np.testing.assert_array_equal(one.M[0], batch.M[2])
    np.testing.assert_array_equal(one.Cv[0], batch.Cv[2])
    with pytest.raises(InputError, match="q"):
        static_terms.crane_static_terms(params, np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match="v"):
        static_terms.crane_static_terms(params, np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(InputError, match="chunk"):
        static_terms.crane_static_terms(params, q, v, chunk=0)


# ---------------------------------------------------------------------------- right-hand side
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("semantics", WIRE_LAWS)
def test_rhs_equals_crane_system(systems, semantics, backend):
    """The batched right-hand side equals CraneSystem.acceleration (damped joints, efforts on
    all three actuators, taut and slack wires) to 1e-12 of each component's largest value,
    at 400 random states."""
    system = systems[semantics]
    roll = fast.CraneRollout(system, backend=backend)
    assert roll.backend == backend
    q, v, u = _states(np.random.default_rng(5), system, 400)
    ref = np.array([system.acceleration(q[i], v[i], u[i]) for i in range(len(q))])
    got = roll.acceleration(q, v, u)
    scale = np.max(np.abs(ref), axis=0)
    assert np.max(np.abs(got - ref) / scale) <= TOL["rhs_rel"]
    # Without efforts, the same as efforts of zero.
    np.testing.assert_allclose(
        roll.acceleration(q, v), roll.acceleration(q, v, 0 * u), rtol=0, atol=1e-12 * scale.max()
    )
    # A single state is a batch of one.
    np.testing.assert_array_equal(roll.acceleration(q[7], v[7], u[7]), got[7])


def test_slack_states_were_drawn(systems):
    """The states of the right-hand-side test include slack wires (no spring force), so the
    laws' slack branches are exercised."""
    system = systems["physical"]
    q, v, _ = _states(np.random.default_rng(5), system, 400)
    stretch = [system.wire_state(q[i], v[i]).stretch_m for i in range(len(q))]
    assert 50 <= sum(s == 0.0 for s in stretch) <= 350


@pytest.mark.parametrize("backend", BACKENDS)
def test_bare_rhs_equals_generic_forward_dynamics(crane, systems, backend):
    """Without the payload the right-hand side is the bare crane's M⁻¹(T u − C q̇ − g − D q̇),
    equal to the generic model's forward dynamics to 1e-12."""
    system = systems["smooth_cable"]
    roll = fast.CraneRollout(system, payload=False, backend=backend)
    q, v, u = _states(np.random.default_rng(6), system, 200)
    q, v = q[:, :3], v[:, :3]
    tau = np.array([system.transformer(q[i]) @ u[i] for i in range(len(q))])
    tau -= system.damping_n_m_s * v
    ref = crane.forward_dynamics(q, v, tau)
    got = roll.acceleration(q, v, u)
    assert np.max(np.abs(got - ref) / np.max(np.abs(ref), axis=0)) <= TOL["rhs_rel"]


# ---------------------------------------------------------------------------- rollouts
@pytest.mark.parametrize("backend", BACKENDS)
def test_rollout_equals_integrate(systems, backend):
    """A batched rollout equals integrators.integrate (RK4, efforts held) state by state to
    1e-11 of the state's size over 200 steps, for each of three initial states."""
    system = systems["physical"]
    roll = fast.CraneRollout(system, backend=backend)
    q0, v0, u = _states(np.random.default_rng(7), system, 3)
    out = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.2, u=u)
    assert out["q"].shape == out["v"].shape == (3, 201, 6)
    for i in range(3):
        ref = integrate(
            system, q0[i], v0[i], dt_s=1e-3, duration_s=0.2, controller=lambda t, q, v, i=i: u[i]
        )
        scale = np.max(np.abs(ref.q)) + np.max(np.abs(ref.v))
        assert np.max(np.abs(out["q"][i] - ref.q)) <= TOL["rollout_vs_integrate"] * scale
        assert np.max(np.abs(out["v"][i] - ref.v)) <= TOL["rollout_vs_integrate"] * scale


@pytest.mark.parametrize("backend", BACKENDS)
def test_rollout_controls_and_record(systems, backend):
    """Per-step efforts equal to held ones give the same run; record=False returns the last
    recorded state; bad shapes and steps raise InputError; a NaN state raises NumericalError."""
    system = systems["smooth_cable"]
    roll = fast.CraneRollout(system, backend=backend)
    q0, v0, u = _states(np.random.default_rng(8), system, 4)
    held = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, u=u)
    per_step = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, u=np.repeat(u[:, None], 20, 1))
    np.testing.assert_array_equal(held["q"], per_step["q"])
    last = roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, u=u, record=False)
    np.testing.assert_array_equal(last["q"], held["q"][:, -1])
    np.testing.assert_array_equal(last["v"], held["v"][:, -1])
    with pytest.raises(InputError, match=r"^u: "):
        roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.02, u=np.zeros((4, 19, 3)))
    with pytest.raises(InputError, match="v0"):
        roll.rollout(q0, v0[:3], dt_s=1e-3, duration_s=0.02)
    with pytest.raises(InputError, match="dt_s"):
        roll.rollout(q0, v0, dt_s=0.0, duration_s=0.02)
    with pytest.raises(InputError, match=r"duration_s.*whole number of steps"):
        roll.rollout(q0, v0, dt_s=1e-3, duration_s=0.0025)
    bad = q0.copy()
    bad[1, 0] = np.nan
    with pytest.raises(NumericalError):
        roll.rollout(bad, v0, dt_s=1e-3, duration_s=0.005)


def _mujoco_rollout(q0, v0, steps, *, payload):
    """MuJoCo's RK4 at 1 ms from the same states (joint limits off, as natively), the
    coordinates after each step, shape (batch, steps, n)."""
    import mujoco
    from mujoco import rollout

    from validate.engines.mujoco_backend import MujocoSystem, load_model

    model = load_model("crane", without_payload=not payload)
    model.opt.timestep = 1e-3
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    msys = MujocoSystem.from_model(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    init = np.empty((len(q0), mujoco.mj_stateSize(model, spec)))
    for i in range(len(q0)):
        msys.set_state(q0[i], v0[i])
        mujoco.mj_getState(model, msys.data, init[i], spec)
    state, _ = rollout.rollout(model, mujoco.MjData(model), init, nstep=steps)
    return state[:, :, 1 + msys.qpos_index]


@pytest.fixture(scope="module")
def mujoco_runs(engine_wire_law):
    """MuJoCo's runs of test_rollout_matches_mujoco, computed once for both backends; the
    native system has the wire law the installed MuJoCo applies (probed)."""
    system = CraneSystem(wire_semantics=engine_wire_law)
    q0, v0, _ = _states(np.random.default_rng(9), system, 4, slack_share=0.5)
    steps = 10_000
    return {
        "system": system,
        "q0": q0,
        "v0": v0,
        "steps": steps,
        "payload": _mujoco_rollout(q0, v0, steps, payload=True),
        "bare": _mujoco_rollout(q0[:, :3], v0[:, :3], steps, payload=False),
    }


@pytest.mark.parametrize("backend", BACKENDS)
def test_rollout_matches_mujoco(mujoco_runs, backend):
    """Over 10 s at 1 ms, RK4, open loop: with the wire and payload (the engine's wire law)
    the joints and the payload centre agree with MuJoCo within the shipped bounds of random
    rollouts (1.1e-9 rad, 1.4e-9 m: 100 x the measured); the bare crane's joints within the
    scenarios' trajectory bound; four initial states each."""
    runs = mujoco_runs
    system, q0, v0, steps = runs["system"], runs["q0"], runs["v0"], runs["steps"]
    roll = fast.CraneRollout(system, backend=backend)
    native = roll.rollout(q0, v0, dt_s=1e-3, duration_s=steps * 1e-3)["q"][:, 1:]
    ref = runs["payload"]
    joint_rad = tolerance("trajectory_random").shipped
    centre_m = tolerance("payload_random").shipped
    assert np.max(np.abs(native[:, :, :3] - ref[:, :, :3])) <= joint_rad
    assert np.max(np.abs(native[:, :, 3:] - ref[:, :, 3:])) <= centre_m
    # The run moved: the payload swung by metres, so agreement is not trivial.
    assert np.max(np.abs(ref[:, :, 3:] - ref[:, :1, 3:])) > 1.0
    bare = fast.CraneRollout(system, payload=False, backend=backend)
    native = bare.rollout(q0[:, :3], v0[:, :3], dt_s=1e-3, duration_s=steps * 1e-3)["q"][:, 1:]
    ref = runs["bare"]
    assert np.max(np.abs(native - ref)) <= tolerance("trajectory").shipped
    assert np.max(np.abs(ref - ref[:, :1])) > 0.5
