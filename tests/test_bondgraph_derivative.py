"""Bond graphs with derivative causality, simulated: the storage elements SCAP cannot give
integral causality are eliminated through the junction structure (as 20-sim does), checked
against hand-derived ODEs, the IC-field form and MuJoCo.

Each expected value is derived here by hand from the physics, not taken from the code. The
rigidly geared pair of inertias is in tests/test_bondgraph_textbook.py (its drivetrain without
the shaft compliance).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import bgcrane
from bgcrane.bondgraph import (
    MSF,
    TF,
    BondGraph,
    C,
    CausalAnalysis,
    I,
    OneJunction,
    R,
    Se,
    Sf,
    StateEquations,
    ZeroJunction,
    assemble,
    assign_causality,
)
from bgcrane.errors import CausalityError, DifferentialIndexError
from bgcrane.graphs import arm_ic, arm_plain

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

# The eliminated graph performs other float operations than the hand-derived ODE (a 1×1 to
# 4×4 solve of 1 − K J B, complex-step products): measured 1e-16 … 1e-14 relative on these
# graphs; 100× that.
RTOL = 1e-12
# The algebraic loop is solved by MINPACK's hybrid Newton to tol 1e-14 (as in the textbook
# loop test): its accuracy is 1e-12.
RTOL_LOOP = 1e-12


@pytest.fixture(scope="module")
def arm():
    return bgcrane.load("arm")


def _inertias(arm):
    return tuple(float(b.inertia_com[1, 1]) for b in arm.chain.bodies)


def _plain_state(arm, q, v):
    """Fig. 10's state (p_J1, φ1, p_J2, φ2) of the joint state (θ, θ̇): φ1 = θ1, φ2 = θ1 + θ2
    (both joints about −y, θ2 relative), p_Ji = J_i ω_i about each body's centre of mass."""
    j1, j2 = _inertias(arm)
    return np.array([j1 * v[0], q[0], j2 * (v[0] + v[1]), q[0] + q[1]])


def _joint_accel(arm, xd):
    j1, j2 = _inertias(arm)
    return np.array([xd[0] / j1, xd[2] / j2 - xd[0] / j1])


# ------------------------------------------------------------------- the seed's Fig. 10 arm


def test_fig10_arm_is_simulated_with_its_translational_inertias_eliminated(arm):
    """SCAP gives I_m1 and I_m2 derivative causality; assembly eliminates them: 4 states (two
    angular momenta, two body angles), differentiated by complex steps, no loop."""
    eq = assemble(arm_plain(arm))
    rep = eq.report()
    assert rep["eliminated"] == ["I_m1", "I_m2"]
    assert rep["state_names"] == ["I_J1[0]", "phi1[0]", "I_J2[0]", "phi2[0]"]
    assert eq.n_states == 4 and eq.n_eliminated == 4
    eq.rhs(_plain_state(arm, np.array([0.3, -0.5]), np.array([1.0, 0.4])))
    assert eq.report()["derivative_method"] == "complex step"
    assert rep["algebraic_loops"] == [] and rep["loop_solver"] is None


def test_fig10_arm_equals_the_ic_field_and_the_model_at_every_state(arm):
    """At 20 random states (with the joint friction (2, 1) N m s/rad of arm_damped) the
    eliminated Fig. 10 graph gives the joint accelerations of M q̈ = −C q̇ − g − b q̇ (the
    model, seed section 2.3) and the IC-field graph's ṗ = M q̈ + Ṁ q̇ (Fig. 11)."""
    b = np.array([2.0, 1.0])
    plain = assemble(arm_plain(arm, joint_damping_n_m_s=b))
    ic = assemble(arm_ic(arm, joint_damping_n_m_s=b))
    rng = np.random.default_rng(20)
    for _ in range(20):
        q, v = rng.uniform(-3.0, 3.0, 2), rng.uniform(-3.0, 3.0, 2)
        xd = plain.rhs(_plain_state(arm, q, v))
        qdd = _joint_accel(arm, xd)
        ref = arm.forward_dynamics(q[None], v[None], -(b * v)[None])[0]
        assert np.max(np.abs(qdd - ref)) <= RTOL * np.max(np.abs(ref))
        assert np.allclose(xd[[1, 3]], [v[0], v[0] + v[1]], rtol=0, atol=1e-15)
        m = arm.mass_matrix(q[None])[0]
        mdot = np.einsum("kij,k->ij", arm.mass_matrix_derivative(q[None])[0], v)
        pd = ic.rhs(np.r_[q, m @ v], {"tau": np.zeros(2)})[2:]
        assert np.max(np.abs(m @ qdd + mdot @ v - pd)) <= RTOL * np.max(np.abs(pd))


def _plain_rollout(arm, scenario, dt):
    eq = assemble(arm_plain(arm, joint_damping_n_m_s=scenario.damping_n_m_s))
    x0 = _plain_state(arm, np.array(scenario.q0), np.array(scenario.v0))
    _, xs = eq.simulate(x0, duration_s=scenario.duration_s, dt_s=dt)
    return np.c_[xs[:, 1], xs[:, 3] - xs[:, 1]]


def test_fig10_arm_rollout_equals_mujoco_and_converges_to_the_ic_field(arm):
    """arm_damped's first 0.5 s (released horizontal, it falls 1 rad): the eliminated Fig. 10
    graph under RK4 at 1 ms equals MuJoCo's RK4 at 1 ms to round-off (its state is a constant
    linear map of MuJoCo's (qpos, qvel), and RK4 commutes with those; measured 8e-16 rad).
    The IC-field graph's state (θ, p = M(θ) θ̇) is not a linear map of it, so the two RK4
    paths differ by RK4's truncation: measured 2.0e-12 rad at 1 ms and 1.2e-13 at 0.5 ms,
    order 4."""
    from bgcrane.scenarios import get_scenario
    from validate.stages.scenario_runs import run_mujoco

    sc = dataclasses.replace(get_scenario("arm_damped"), duration_s=0.5)
    q = _plain_rollout(arm, sc, 1e-3)
    mj = run_mujoco(sc, dt=1e-3).q
    assert q.shape == mj.shape
    assert np.max(np.abs(q[-1] - q[0])) > 0.5  # it did fall
    assert np.max(np.abs(q - mj)) <= 1e-13  # 100× the measured round-off

    gaps = []
    for dt in (1e-3, 5e-4):
        ic = assemble(arm_ic(arm, joint_damping_n_m_s=sc.damping_n_m_s))
        x0 = np.r_[sc.q0, arm.mass_matrix(np.array(sc.q0)[None])[0] @ np.array(sc.v0)]
        _, xi = ic.simulate(x0, duration_s=sc.duration_s, dt_s=dt, u={"tau": np.zeros(2)})
        gaps.append(np.max(np.abs(_plain_rollout(arm, sc, dt) - xi[:, :2])))
    assert gaps[0] <= 2e-10  # 100× the measured truncation gap
    assert 2**3.5 <= gaps[0] / gaps[1] <= 2**4.5  # RK4's fourth order: the gap is truncation


# ------------------------------------------------------------------------ textbook graphs


def lever(a=0.6, b=1.4, j=0.8, ma=5.0, mb=2.0, ka=400.0, kb=900.0, tau=3.0):
    """A rigid lever (inertia j about its pivot) with a mass and a spring at each end, at
    distances a and b on opposite sides: v_a = a ω, v_b = −b ω."""
    g = BondGraph("lever")
    w = g.add(OneJunction("1_w"))
    g.connect(g.add(Se("tau", tau)), w)
    g.connect(w, g.add(I("J", j)))
    for name, arm_m, m, k in (("a", a, ma, ka), ("b", -b, mb, kb)):
        tf = g.add(TF(f"arm_{name}", arm_m))
        g.connect(w, (tf, "a"))
        end = g.add(OneJunction(f"1_{name}"))
        g.connect((tf, "b"), end)
        g.connect(end, g.add(I(f"m_{name}", m)))
        g.connect(end, g.add(C(f"k_{name}", 1.0 / k)))
    return g


def test_rigid_lever_between_two_masses():
    """Both end masses eliminated; states (p_J, x_a, x_b) with ẋ_a = a ω, ẋ_b = −b ω and
    (J + m_a a² + m_b b²) ω̇ = τ − a k_a x_a + b k_b x_b."""
    eq = assemble(lever())
    assert eq.report()["eliminated"] == ["m_a", "m_b"]
    assert eq.state_names == ["J[0]", "k_a[0]", "k_b[0]"]
    a, b, j, ma, mb, ka, kb, tau = 0.6, 1.4, 0.8, 5.0, 2.0, 400.0, 900.0, 3.0
    rng = np.random.default_rng(3)
    for _ in range(5):
        pj, xa, xb = rng.uniform(-1.0, 1.0, 3)
        w = pj / j
        wd = (tau - a * ka * xa + b * kb * xb) / (j + ma * a**2 + mb * b**2)
        ref = np.array([j * wd, a * w, -b * w])
        np.testing.assert_allclose(eq.rhs(np.array([pj, xa, xb])), ref, rtol=RTOL)


def series_dampers(m1=2.0, m2=3.0, f=7.0, b1=4.0, b2=12.0):
    """Two rigidly joined masses pushed by a force, held back by two dampers in series (the
    massless point between them makes the two R's a loop of junction variables)."""
    g = BondGraph("series_dampers")
    v = g.add(OneJunction("1_v"))
    g.connect(g.add(Se("F", f)), v)
    g.connect(v, g.add(I("m1", m1)))
    g.connect(v, g.add(I("m2", m2)))
    s = g.add(ZeroJunction("0_series"))  # one force through both, their rates add up to v
    g.connect(v, s)
    g.connect(s, g.add(R("b1", b1)))
    g.connect(s, g.add(R("b2", b2)))
    return g


def test_algebraic_loop_and_derivative_causality_together():
    """m2 eliminated and the R-R loop solved per evaluation, which the report says;
    (m1 + m2) v̇ = F − b1 b2 / (b1 + b2) v."""
    eq = assemble(series_dampers())
    rep = eq.report()
    assert rep["eliminated"] == ["m2"]
    assert rep["algebraic_loops"] and set(eq.analysis.algebraic_loops) == {"b1", "b2"}
    assert "each evaluation" in rep["loop_solver"]
    for p1 in (0.0, 1.5, -4.0):
        v = p1 / 2.0
        ref = 2.0 * (7.0 - 4.0 * 12.0 / 16.0 * v) / 5.0
        np.testing.assert_allclose(eq.rhs(np.array([p1])), [ref], rtol=RTOL_LOOP, atol=1e-14)


def driven_mass(velocity, m=2.0, k=50.0):
    """A mass moved at a prescribed velocity v(t), with a spring from it to the ground."""
    g = BondGraph("driven_mass")
    j = g.add(OneJunction("1"))
    g.connect(g.add(MSF("v", velocity)), j, name="b_src")
    g.connect(j, g.add(I("m", m)))
    g.connect(j, g.add(C("k", 1.0 / k)))
    return g


def _source_force(eq, x, t):
    b = eq.graph.bonds[0]
    return float(eq.evaluate(x, None, t)[(b.index, "e")][0])


def test_prescribed_velocity_differentiates_the_source_in_time():
    """v(t) = V sin ωt on the mass: one state (the spring's x, ẋ = v), the mass eliminated;
    the force the source supplies is m V ω cos ωt + k x: the time derivative comes from a
    complex step in t."""
    eq = assemble(driven_mass(lambda env: 0.4 * np.sin(3.0 * env.t)))
    for t, x in ((0.1, 0.02), (1.3, -0.05), (2.0, 0.0)):
        ref = 2.0 * 0.4 * 3.0 * math.cos(3.0 * t) + 50.0 * x
        assert _source_force(eq, np.array([x]), t) == pytest.approx(ref, rel=RTOL, abs=1e-13)
        np.testing.assert_allclose(eq.rhs(np.array([x]), None, t), [0.4 * math.sin(3 * t)])
    assert eq.report()["derivative_method"] == "complex step"


def test_a_source_that_is_not_complex_safe_falls_back_to_central_differences():
    """math.sin refuses a complex time: central differences take over and the report says so;
    their error, ~ε^(2/3) relative (measured 5.9e-11), stays below 1e-8."""
    eq = assemble(driven_mass(lambda env: 0.4 * math.sin(3.0 * env.t)))
    t, x = 0.7, 0.01
    ref = 2.0 * 0.4 * 3.0 * math.cos(3.0 * t) + 50.0 * x
    assert _source_force(eq, np.array([x]), t) == pytest.approx(ref, rel=1e-8)
    rep = eq.report()
    assert rep["derivative_method"] == "central differences"
    assert "TypeError" in rep["derivative_note"]


def test_a_source_that_is_not_analytic_is_caught_by_the_check_against_central_differences():
    """np.abs of a complex number is its modulus: the complex step would see no derivative.
    The first evaluation compares it with central differences and switches."""
    eq = assemble(driven_mass(lambda env: 0.4 * np.abs(np.sin(3.0 * env.t))))
    t, x = 0.3, 0.0
    ref = 2.0 * 0.4 * 3.0 * math.cos(3.0 * t)
    assert _source_force(eq, np.array([x]), t) == pytest.approx(ref, rel=1e-8)
    assert "not analytic" in eq.report()["derivative_note"]


def test_a_derivative_of_an_input_signal_is_refused():
    """The velocity given as an input signal (held per step): its derivative is not known,
    so the mass cannot be eliminated; DifferentialIndexError names the input and the mass."""
    eq = assemble(driven_mass(lambda env: env.input("v_cmd")))
    why = r"input of m \(derivative causality\) reads the input signal 'v_cmd'"
    with pytest.raises(DifferentialIndexError, match=why):
        eq.rhs(np.array([0.0]), {"v_cmd": 1.0})


def test_a_second_derivative_is_refused():
    """With the causality set by hand so that the mass gives the 0-junction its effort and
    the spring receives it (both derivative), the spring's input is the mass's output: the
    elimination would need a second derivative; refused, naming both."""
    g = BondGraph("index2")
    z = g.add(ZeroJunction("0"))
    src = g.connect(g.add(Sf("v", 1.0)), z)
    bi = g.connect(z, g.add(I("m", 1.0)))
    bc = g.connect(z, g.add(C("k", 1.0)))
    # stroke at the element receiving the effort: Sf and the 0-junction (from m) and C
    strokes = {src.index: "tail", bi.index: "tail", bc.index: "head"}
    analysis = CausalAnalysis(graph=g, strokes=strokes, derivative=["m", "k"])
    why = r"(m|k) is in derivative.*output of (k|m), also"
    with pytest.raises(DifferentialIndexError, match=why):
        StateEquations(g, analysis)


def test_storage_that_cannot_be_inverted_is_refused_by_name():
    """A nonlinear C (only e(q) given) on an effort source: derivative causality, and its law
    cannot be inverted for q(e): CausalityError names it."""
    g = BondGraph("stiff")
    z = g.add(ZeroJunction("0"))
    g.connect(g.add(Se("E", 1.0)), z)
    g.connect(z, g.add(C("spring", effort_fn=lambda q: q**3, energy_fn=lambda q: q[0] ** 4 / 4)))
    g.connect(z, g.add(R("leak", 2.0)))
    assert assign_causality(g).derivative == ["spring"]
    with pytest.raises(CausalityError, match="spring is in derivative causality"):
        assemble(g)


def _exact(a_mat, b_vec, x0, t):
    """x(t) of ẋ = A x + b from x0, by the exponential of the augmented matrix [[A, b], [0, 0]]
    (A may be singular)."""
    from scipy.linalg import expm

    n = len(x0)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = a_mat, b_vec
    return (expm(aug * t) @ np.r_[x0, 1.0])[:n]


def test_lever_and_series_dampers_rollouts_follow_the_exact_solutions():
    """Simulated, not only evaluated: the lever (undamped, ω ≈ 17 rad/s) and the series
    dampers under RK4 at 1 ms over 2 s against the matrix exponential of their hand-derived
    linear ODEs, relative to the state's size: the lever's gap is RK4's truncation (measured
    2.5e-9, and 1.6e-10 at 0.5 ms: order 4), bounded at 10×; the dampers' slow decay (0.6 /s)
    leaves only round-off and the loop's solves (measured 1.8e-15), bounded at 100×."""
    a, b, j, ma, mb, ka, kb, tau = 0.6, 1.4, 0.8, 5.0, 2.0, 400.0, 900.0, 3.0
    jeff = j + ma * a**2 + mb * b**2
    a_mat = np.array(
        [[0.0, -j * a * ka / jeff, j * b * kb / jeff], [a / j, 0.0, 0.0], [-b / j, 0.0, 0.0]]
    )
    x0 = np.array([0.5, 0.01, -0.02])
    _, xs = assemble(lever()).simulate(x0, duration_s=2.0, dt_s=1e-3)
    ref = _exact(a_mat, np.array([j * tau / jeff, 0.0, 0.0]), x0, 2.0)
    assert np.max(np.abs(xs[-1] - ref)) <= 2.5e-8 * np.max(np.abs(ref))

    m1, m2, f, beff = 2.0, 3.0, 7.0, 4.0 * 12.0 / 16.0
    x0 = np.array([-1.0])
    _, xs = assemble(series_dampers()).simulate(x0, duration_s=2.0, dt_s=1e-3)
    ref = _exact(np.array([[-beff / (m1 + m2)]]), np.array([m1 * f / (m1 + m2)]), x0, 2.0)
    assert np.max(np.abs(xs[-1] - ref)) <= 1.8e-13 * np.max(np.abs(ref))
