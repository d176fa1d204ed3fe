"""Causality assignment and equations of textbook bond graphs (Karnopp, Margolis & Rosenberg).

A stroke table maps each bond to the element at its causal stroke, the one that receives the
effort and returns the flow.
"""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.bondgraph import (
    TF,
    BondGraph,
    C,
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
from bgcrane.errors import CausalityError, InputError

# Hand-derived right-hand sides use the same few float operations as the graph; 1e-13
# relative leaves room for a different summation order only.
RTOL = 1e-13


def rlc(v=2.0, r=3.0, c=0.5, ell=4.0):
    """Series RLC driven by a voltage source."""
    g = BondGraph("rlc")
    j = g.add(OneJunction("1"))
    g.connect(g.add(Se("V", v)), j, name="bV")
    g.connect(j, g.add(R("R", r)), name="bR")
    g.connect(j, g.add(C("C", c)), name="bC")
    g.connect(j, g.add(I("L", ell)), name="bL")
    return g


def test_rlc_strokes_states_and_equations():
    """Series RLC: I takes the strong bond of the 1-junction, C and R receive the common flow;
    2 states; ẋ = (p/L, V − R p/L − q/C)."""
    a = assign_causality(rlc())
    assert a.stroke_table() == {"bV": "1", "bR": "1", "bC": "1", "bL": "L"}
    assert a.states == 2 and a.derivative_causality == [] and a.algebraic_loops == []
    eq = StateEquations(a.graph, a)
    q, p = 0.7, -1.3
    ref = np.array([p / 4.0, 2.0 - 3.0 * p / 4.0 - q / 0.5])
    np.testing.assert_allclose(eq.rhs(eq.pack({"C": q, "L": p})), ref, rtol=RTOL)


def msd():
    """Mass on a spring-damper whose other end is a base moving at a given velocity."""
    g = BondGraph("msd")
    jb = g.add(OneJunction("1_base"))
    jm = g.add(OneJunction("1_mass"))
    jr = g.add(OneJunction("1_rel"))
    z = g.add(ZeroJunction("0"))
    g.connect(g.add(Sf("v_base", 0.3)), jb, name="bSf")
    g.connect(jb, z, name="b_in")
    g.connect(z, jm, name="b_mass")
    g.connect(z, jr, name="b_rel")
    g.connect(jr, g.add(C("spring", 1.0 / 40.0)), name="bC")
    g.connect(jr, g.add(R("damper", 2.5)), name="bR")
    g.connect(g.add(Se("F", 1.5)), jm, name="bF")
    g.connect(jm, g.add(I("mass", 2.0)), name="bI")
    return g


def test_mass_spring_damper_strokes_states_and_equations():
    """Base-excited mass-spring-damper: the 0-junction's effort comes from the spring/damper
    junction; spring and damper receive the relative velocity; 2 states;
    ẋ = (v_b − p/m, k x + b (v_b − p/m) + F)."""
    a = assign_causality(msd())
    assert a.stroke_table() == {
        "bSf": "v_base",
        "b_in": "1_base",
        "b_mass": "1_mass",
        "b_rel": "0",
        "bC": "1_rel",
        "bR": "1_rel",
        "bF": "1_mass",
        "bI": "mass",
    }
    assert a.states == 2 and not a.derivative and not a.loops
    eq = StateEquations(a.graph, a)
    x, p = 0.05, 0.4
    vrel = 0.3 - p / 2.0
    ref = np.array([vrel, 40.0 * x + 2.5 * vrel + 1.5])
    np.testing.assert_allclose(eq.rhs(eq.pack({"spring": x, "mass": p})), ref, rtol=RTOL)


def drivetrain(*, compliant=True):
    """Motor inertia and bearing friction, a gear TF (ratio n), a compliant shaft, a load."""
    g = BondGraph("drivetrain")
    j1 = g.add(OneJunction("1_motor"))
    g.connect(g.add(Se("tau", 5.0)), j1, name="b_tau")
    g.connect(j1, g.add(I("J1", 0.2)), name="b_J1")
    g.connect(j1, g.add(R("b1", 0.05)), name="b_b1")
    tf = g.add(TF("gear", 0.25))
    g.connect(j1, (tf, "a"), name="b_ga")
    j3 = g.add(OneJunction("1_load"))
    if compliant:
        z = g.add(ZeroJunction("0_shaft"))
        g.connect((tf, "b"), z, name="b_gb")
        g.connect(z, g.add(C("shaft", 1.0 / 800.0)), name="b_C")
        g.connect(z, j3, name="b_s3")
    else:
        g.connect((tf, "b"), j3, name="b_gb")
    g.connect(j3, g.add(I("J2", 3.0)), name="b_J2")
    g.connect(j3, g.add(R("b2", 0.4)), name="b_b2")
    return g


def test_drivetrain_with_tf_strokes_states_and_equations():
    """Two-mass drivetrain: both inertias and the shaft integral, 3 states, the TF passes the
    motor speed through; ṗ1 = τ − b1 ω1 − n k θ, θ̇ = n ω1 − ω2, ṗ2 = k θ − b2 ω2."""
    a = assign_causality(drivetrain())
    assert a.stroke_table() == {
        "b_tau": "1_motor",
        "b_J1": "J1",
        "b_b1": "1_motor",
        "b_ga": "1_motor",
        "b_gb": "gear.b",
        "b_C": "0_shaft",
        "b_s3": "1_load",
        "b_J2": "J2",
        "b_b2": "1_load",
    }
    assert a.states == 3 and not a.derivative and not a.loops
    eq = StateEquations(a.graph, a)
    p1, th, p2 = 0.3, 0.01, -0.9
    w1, w2, n, k = p1 / 0.2, p2 / 3.0, 0.25, 800.0
    ref = np.array([5.0 - 0.05 * w1 - n * k * th, n * w1 - w2, k * th - 0.4 * w2])
    x = eq.pack({"J1": p1, "shaft": th, "J2": p2})
    np.testing.assert_allclose(eq.rhs(x), ref, rtol=RTOL)


def test_rigid_drivetrain_reports_derivative_causality():
    """Without the shaft compliance the load inertia is tied to the motor's by the TF: SCAP
    gives J1 integral and J2 derivative causality, one state; assembly eliminates J2:
    (J1 + n² J2) ω̇1 = τ − (b1 + n² b2) ω1 (the reflected inertia and friction)."""
    a = assign_causality(drivetrain(compliant=False))
    assert a.derivative_causality == ["J2"] and a.integral == ["J1"]
    assert a.states == 1
    eq = StateEquations(a.graph, a)
    p1, n = 0.3, 0.25
    ref = 0.2 * (5.0 - (0.05 + n**2 * 0.4) * p1 / 0.2) / (0.2 + n**2 * 3.0)
    np.testing.assert_allclose(eq.rhs(np.array([p1])), [ref], rtol=RTOL)


def resistive_loop():
    """Source, series R1, then R2 in parallel with R3 + C: a resistive network with a loop."""
    g = BondGraph("loop")
    j1 = g.add(OneJunction("1a"))
    j0 = g.add(ZeroJunction("0"))
    j2 = g.add(OneJunction("1b"))
    g.connect(g.add(Se("V", 1.0)), j1)
    g.connect(j1, g.add(R("R1", 1.0)))
    g.connect(j1, j0)
    g.connect(j0, g.add(R("R2", 2.0)))
    g.connect(j0, j2)
    g.connect(j2, g.add(R("R3", 3.0)))
    g.connect(j2, g.add(C("C", 1.0)))
    return g


def test_algebraic_loop_is_reported_and_solved():
    """R1-R2-R3 around the node: SCAP must choose R1's causality freely, the loop names the
    three resistors, 1 state; the solved loop gives the node voltage of the hand-solved
    divider e0 = (V/R1 + e_C/R3) / (1/R1 + 1/R2 + 1/R3), q̇ = (e0 − e_C)/R3."""
    a = assign_causality(resistive_loop())
    assert a.arbitrary == ["R1"]
    assert a.algebraic_loops == ["R1", "R2", "R3"]
    assert a.states == 1 and not a.derivative
    eq = StateEquations(a.graph, a)
    ec = 0.5
    e0 = (1.0 / 1.0 + ec / 3.0) / (1.0 + 0.5 + 1.0 / 3.0)
    # the loop is solved by a Newton-type root finder to tol 1e-14: 1e-12 is its accuracy
    np.testing.assert_allclose(eq.rhs(np.array([ec])), [(e0 - ec) / 3.0], rtol=1e-12)


def test_conflicting_sources_raise_naming_the_junction():
    """Two flow sources on one 1-junction admit no causality: CausalityError names it."""
    g = BondGraph("bad")
    j = g.add(OneJunction("1_common"))
    g.connect(g.add(Sf("s1", 1.0)), j)
    g.connect(g.add(Sf("s2", 2.0)), j)
    g.connect(j, g.add(R("R", 1.0)))
    with pytest.raises(CausalityError, match="1_common"):
        assign_causality(g)


def test_rlc_rollout_matches_closed_form():
    """The RK4 rollout of the RLC graph follows the exact solution of the linear ODE
    (matrix exponential) to RK4's truncation error (dt 1e-3, ω ≈ 0.7: below 1e-10)."""
    from scipy.linalg import expm

    eq = assemble(rlc())
    x0 = np.array([0.2, -0.1])
    t, xs = eq.simulate(x0, duration_s=2.0, dt_s=1e-3)
    a_mat = np.array([[0.0, 1.0 / 4.0], [-1.0 / 0.5, -3.0 / 4.0]])
    b_vec = np.array([0.0, 2.0])
    xeq = -np.linalg.solve(a_mat, b_vec)
    exact = xeq + expm(a_mat * t[-1]) @ (x0 - xeq)
    np.testing.assert_allclose(xs[-1], exact, rtol=0, atol=1e-10)


def test_a_rollout_steps_dt_s_over_a_whole_number_of_steps():
    """Both rollouts take the steps of numerics.integrators.step_count: dt_s itself, k of them,
    the times k dt_s; a duration that is not a whole number of steps is refused, not
    shortened."""
    eq = assemble(rlc())
    x0 = np.array([0.2, -0.1])
    for run in (eq, eq.compiled(backend="python")):
        t, xs = run.simulate(x0, dt_s=1e-3, duration_s=0.01)
        assert xs.shape == (11, 2)
        np.testing.assert_array_equal(t, np.arange(11) * 1e-3)
        with pytest.raises(InputError, match="whole number of steps"):
            run.simulate(x0, dt_s=1e-3, duration_s=0.0105)


def dc_motor(*, inductance=True):
    """A DC motor: voltage source, armature resistance (and inductance), the gyrator k
    (torque per current = back-EMF per speed), rotor inertia and bearing friction."""
    from bgcrane.bondgraph import GY

    g = BondGraph("dc_motor")
    je = g.add(OneJunction("1_elec"))
    g.connect(g.add(Se("V", 24.0)), je, name="b_V")
    g.connect(je, g.add(R("Ra", 0.8)), name="b_Ra")
    if inductance:
        g.connect(je, g.add(I("La", 0.003)), name="b_La")
    gy = g.add(GY("k", 0.12))
    g.connect(je, (gy, "a"), name="b_ga")
    jm = g.add(OneJunction("1_mech"))
    g.connect((gy, "b"), jm, name="b_gb")
    g.connect(jm, g.add(I("J", 2e-4)), name="b_J")
    g.connect(jm, g.add(R("b", 1e-4)), name="b_b")
    return g


def test_dc_motor_with_a_gyrator_strokes_states_and_equations():
    """Both inertias integral: the gyrator takes the two flows (current and speed) and returns
    the two efforts (back-EMF k ω and torque k i); λ̇ = V − Ra i − k ω, ṗ = k i − b ω. The
    power k i ω leaves the electrical side exactly as it enters the mechanical one."""
    a = assign_causality(dc_motor())
    # The gyrator returns an effort on both bonds: the strokes are at both junctions.
    assert a.stroke_table()["b_ga"] == "1_elec" and a.stroke_table()["b_gb"] == "1_mech"
    assert a.states == 2 and not a.derivative and not a.loops
    eq = StateEquations(a.graph, a)
    lam, p = 0.0021, 0.031
    i, w = lam / 0.003, p / 2e-4
    ref = np.array([24.0 - 0.8 * i - 0.12 * w, 0.12 * i - 1e-4 * w])
    np.testing.assert_allclose(eq.rhs(eq.pack({"La": lam, "J": p})), ref, rtol=RTOL)


def test_gyrator_without_inductance_gives_the_rotor_derivative_causality():
    """Without La the current is algebraic, i = (V − k ω)/Ra through the resistor, and the rotor
    is the only state: ṗ = k (V − k ω)/Ra − b ω (the textbook first-order motor)."""
    a = assign_causality(dc_motor(inductance=False))
    assert a.states == 1 and not a.derivative
    eq = StateEquations(a.graph, a)
    p = 0.031
    w = p / 2e-4
    # i = (V − k ω)/Ra, ṗ = k i − b ω
    ref = np.array([0.12 * (24.0 - 0.12 * w) / 0.8 - 1e-4 * w])
    np.testing.assert_allclose(eq.rhs(eq.pack({"J": p})), ref, rtol=RTOL)


def test_gyrator_admittance_causality():
    """An ideal voltage source straight on the gyrator: effort into port a, so the gyrator
    returns the flow ω = V/k at port b (admittance form, needs k ≠ 0) and the shaft spring
    integrates it: θ̇ = V/k."""
    from bgcrane.bondgraph import GY

    g = BondGraph("stiff_drive")
    gy = g.add(GY("k", 0.12))
    g.connect(g.add(Se("V", 24.0)), (gy, "a"), name="b_V")
    z = g.add(ZeroJunction("0"))
    g.connect((gy, "b"), z, name="b_gb")
    g.connect(z, g.add(C("shaft", 1.0 / 50.0)), name="b_C")
    g.connect(z, g.add(R("load", 3.0)), name="b_R")
    a = assign_causality(g)
    assert a.states == 1 and not a.derivative
    eq = StateEquations(a.graph, a)
    th = 0.2
    # ω = V/k into the 0-junction; the spring's flow is ω minus the load's e/R = 50 θ / 3.
    ref = np.array([24.0 / 0.12 - 50.0 * th / 3.0])
    np.testing.assert_allclose(eq.rhs(eq.pack({"shaft": th})), ref, rtol=RTOL)
    with pytest.raises(CausalityError, match="inverse"):
        g2 = BondGraph("singular")
        gy2 = g2.add(GY("k0", 0.0))
        g2.connect(g2.add(Se("V", 1.0)), (gy2, "a"), name="b_V")
        g2.connect((gy2, "b"), g2.add(C("s", 1.0)), name="b_C")
        assign_causality(g2)
