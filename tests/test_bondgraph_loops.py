"""Bond graphs of kinematic loops (issue 39, item 4): the planar four-bar as a plain graph
(the seed's Fig. 10 style), refused with its loop closed rigidly, simulated with the closing
pin as a Lagrange-multiplier source (bgcrane.bondgraph.loops).

The references are written here, independent of the graph: the four-bar's closed-form
kinematics (circle intersection) for consistent states; the constrained Lagrange equations
in maximal coordinates (each bar's (x, y, φ), the four pins as eight constraints, a KKT
solve) for q̈ and the pin force; the same equations in the bars' absolute angles (the
open chain O–A–B with pin D as two constraints) integrated by RK4 for the rollouts.
"""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.bondgraph import assemble, assign_causality
from bgcrane.bondgraph.loops import ConstrainedEquations, assemble_constrained, four_bar
from bgcrane.errors import CausalityError

LENGTHS = (0.3, 1.0, 0.8, 1.0)  # crank, coupler, rocker, ground [m]: a Grashof crank-rocker
MASSES = (1.0, 2.0, 1.5)  # [kg]
G = 9.81  # [m/s²]
NAMES = ("crank", "coupler", "rocker")
JROT = np.array([[0.0, -1.0], [1.0, 0.0]])


def _rot(p):
    c, s = np.cos(p), np.sin(p)
    return np.array([[c, -s], [s, c]])


def _bars():
    """(m, J about the centre, start point, end point) of each uniform bar, body axes."""
    return [
        (m, m * ell**2 / 12.0, np.array([-ell / 2, 0.0]), np.array([ell / 2, 0.0]))
        for m, ell in zip(MASSES, LENGTHS[:3], strict=True)
    ]


def closed_form(theta, omega):
    """Absolute bar angles (3,) and rates (3,) at crank angle θ [rad] and rate ω [rad/s]:
    B the intersection (above the line A-D) of the circles of radius l₂ about A and l₃
    about D; the rates from the velocity of B computed along both sides."""
    l1, l2, l3, d = LENGTHS
    a_pt = l1 * np.array([np.cos(theta), np.sin(theta)])
    d_pt = np.array([d, 0.0])
    delta = d_pt - a_pt
    r = np.linalg.norm(delta)
    along = (l2**2 - l3**2 + r**2) / (2.0 * r)
    b_pt = a_pt + (along * delta + np.sqrt(l2**2 - along**2) * (JROT @ delta)) / r
    p2 = np.arctan2(*(b_pt - a_pt)[::-1])
    p3 = np.arctan2(*(b_pt - d_pt)[::-1])

    def perp(p):
        return np.array([-np.sin(p), np.cos(p)])

    w23 = np.linalg.solve(
        np.column_stack([l2 * perp(p2), -l3 * perp(p3)]), -l1 * omega * perp(theta)
    )
    return np.array([theta, p2, p3]), np.array([omega, *w23])


def maximal_kkt(phi, w):
    """The constrained Lagrange equations in maximal coordinates: M q̈ = F + Cᵀμ, C q̈ = γ,
    q = (x, y, φ) of each bar. Returns (φ̈ (3,), μ (4, 2)): per pin O, A, B, D the force on
    its first body (the crank, crank, coupler, rocker) from the second or the ground."""
    bars = _bars()
    mass = np.diag([v for m, j, _, _ in bars for v in (m, m, j)])
    force = np.array([v for m, _, _, _ in bars for v in (0.0, -m * G, 0.0)])
    # pins: (body, point) joined to (body, point) or to the ground (None)
    pins = [((0, 2), None), ((0, 3), (1, 2)), ((1, 3), (2, 3)), ((2, 2), None)]
    rows, gamma = [], []
    for pa, pb in pins:
        row = np.zeros((2, 9))
        acc = np.zeros(2)
        for sign, end in ((1.0, pa), (-1.0, pb)):
            if end is None:
                continue
            k, which = end
            r = _rot(phi[k]) @ bars[k][which]
            row[:, 3 * k : 3 * k + 2] += sign * np.eye(2)
            row[:, 3 * k + 2] += sign * (JROT @ r)
            acc += sign * w[k] ** 2 * r  # −C̈q̇ part: −(−ω² R r)
        rows.append(row)
        gamma.append(acc)
    c = np.vstack(rows)
    kkt = np.block([[mass, -c.T], [c, np.zeros((8, 8))]])
    sol = np.linalg.solve(kkt, np.r_[force, np.concatenate(gamma)])
    return sol[[2, 5, 8]], sol[9:].reshape(4, 2)


def _tree_point(terms, phi, w):
    """Position, Jacobian (2, 3) and ω²-term of a point Σ R(φ_k) v_k of the open chain."""
    pos, jac, quad = np.zeros(2), np.zeros((2, 3)), np.zeros(2)
    for k, v in terms:
        rv = _rot(phi[k]) @ v
        pos += rv
        jac[:, k] += JROT @ rv
        quad -= w[k] ** 2 * rv
    return pos, jac, quad


def _tree():
    (_, _, s1, e1), (_, _, s2, e2), (_, _, s3, e3) = _bars()
    a = [(0, e1 - s1)]
    coms = [[(0, -s1)], [*a, (1, -s2)], [*a, (1, e2 - s2), (2, -e3)]]
    return coms, [*a, (1, e2 - s2), (2, s3 - e3)]


def tree_kkt(phi, w, gap, alpha):
    """The constrained Lagrange equations in the bars' absolute angles (pin D the constraint,
    Baumgarte rate α on the gap ``gap`` = ∫ v_D dt): (φ̈ (3,), v_D (2,))."""
    coms, d_end = _tree()
    mass = np.diag([j for _, j, _, _ in _bars()])
    rhs = np.zeros(3)
    for (m, _, _, _), terms in zip(_bars(), coms, strict=True):
        _, jac, quad = _tree_point(terms, phi, w)
        mass = mass + m * jac.T @ jac
        rhs += jac.T @ (m * np.array([0.0, -G]) - m * quad)
    _, gm, quad = _tree_point(d_end, phi, w)
    vd = gm @ w
    kkt = np.block([[mass, -gm.T], [gm, np.zeros((2, 2))]])
    sol = np.linalg.solve(kkt, np.r_[rhs, -quad - 2 * alpha * vd - alpha**2 * gap])
    return sol[:3], vd


def geometric_gap(phi):
    """Where the rocker's start is, less D [m]: the loop's true closure error."""
    return _tree_point(_tree()[1], phi, np.zeros(3))[0] - np.array([LENGTHS[3], 0.0])


def tree_rk4(phi, w, t_final, h, alpha):
    """RK4 of the absolute-angle equations on (φ, ω, gap) (8,), states (steps + 1, 8)."""

    def f(y):
        acc, vd = tree_kkt(y[:3], y[3:6], y[6:], alpha)
        return np.r_[y[3:6], acc, vd]

    y = np.r_[phi, w, 0.0, 0.0]
    out = [y]
    for _ in range(round(t_final / h)):
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y)
    return np.array(out)


def graph_state(eq, phi, w, closing="D"):
    """The graph's state: (J ω, φ) per bar and the gap (0, 0)."""
    parts = {f"lambda_{closing}": [0.0, 0.0]}
    for k, (n, (_, j, _, _)) in enumerate(zip(NAMES, _bars(), strict=True)):
        parts[f"I_J_{n}"] = [j * w[k]]
        parts[f"phi_{n}"] = [phi[k]]
    return eq.pack(parts)


def graph_angles(xs):
    return xs[..., [1, 3, 5]]


@pytest.fixture(scope="module")
def eq():
    return assemble_constrained(four_bar(LENGTHS, MASSES, gravity_m_s2=G))


# ----------------------------------------------------------------------------- the refusal


def test_the_rigidly_closed_four_bar_is_refused_by_scap():
    """The seed's style with pin D a zero flow source, as the ground pin O: SCAP finds no
    causality for the bond from pin B to the rocker's velocity junction, whose flow both
    pins would impose (the index-3 loop). This is the refusal the multiplier lifts."""
    g = four_bar(LENGTHS, MASSES, closure="rigid")
    with pytest.raises(CausalityError, match=r"no causality fits bond b25: B -> v_rocker"):
        assign_causality(g)


# ------------------------------------------------------------------- the multiplier graph


def test_the_multiplier_graph_is_causal_and_reports_its_formulation(eq):
    """Pin D a ConstraintSource: SCAP gives the rotational inertias integral causality and
    the translational ones derivative causality (as the seed's Fig. 10 arm), no algebraic
    loop; the state is (J ω, φ) per bar and the gap Φ_D (2,); the report names the
    multipliers and the stabilisation."""
    rep = eq.report()
    assert eq.analysis.integral == ["I_J_crank", "I_J_coupler", "I_J_rocker"]
    assert eq.analysis.derivative == ["I_m_crank", "I_m_coupler", "I_m_rocker"]
    assert rep["eliminated"] == ["I_m_crank", "I_m_coupler", "I_m_rocker"]
    assert rep["constraints"] == [{"element": "lambda_D", "dim": 2}]
    assert rep["algebraic_loops"] == []
    assert "Lagrange multipliers" in rep["formulation"]
    assert rep["stabilisation"].startswith("none")
    assert eq.n_states == 8 and eq.layout["lambda_D"] == slice(6, 8)
    stab = assemble_constrained(four_bar(LENGTHS, MASSES), baumgarte_rate_1_s=20.0)
    assert (
        stab.report()["stabilisation"].startswith("Baumgarte")
        and "α = 20" in (stab.report()["stabilisation"])
    )


# The graph's accelerations against the maximal-coordinate KKT solve at 20 random consistent
# states: measured at most 2.7e-13 relative (the crank's small J = 7.5e-3 kg m² divides its
# momentum rate), the pin force 2.5e-14 relative. Bounds about 20× those.
RTOL_ACC = 5e-12
RTOL_FORCE = 5e-13


def test_accelerations_and_pin_force_equal_the_constrained_lagrange_equations(eq):
    rng = np.random.default_rng(39)
    worst_acc = worst_force = 0.0
    for _ in range(20):
        phi, w = closed_form(rng.uniform(-np.pi, np.pi), rng.uniform(-4.0, 4.0))
        x = graph_state(eq, phi, w)
        assert np.max(np.abs(geometric_gap(phi))) < 1e-15  # assembled
        xd = eq.rhs(x)
        acc = xd[[0, 2, 4]] / np.array([j for _, j, _, _ in _bars()])
        ref_acc, mu = maximal_kkt(phi, w)
        force_on_rocker = mu[3]
        # the multiplier is the force on the joint, −(the force on the rocker)
        lam = eq.multipliers(x)["lambda_D"]
        worst_acc = max(worst_acc, np.max(np.abs(acc - ref_acc)) / np.max(np.abs(ref_acc)))
        worst_force = max(
            worst_force, np.max(np.abs(lam + force_on_rocker)) / np.max(np.abs(force_on_rocker))
        )
        np.testing.assert_allclose(xd[[1, 3, 5]], w, rtol=0, atol=1e-15)  # φ̇ = ω
        assert np.max(np.abs(xd[6:])) <= 1e-15 * np.max(np.abs(w))  # the pin does not move
    assert worst_acc <= RTOL_ACC
    assert worst_force <= RTOL_FORCE


def test_a_loop_closed_between_two_bars():
    """Pin B (coupler-rocker) as the closing pin instead, the rocker hanging from D: the same
    accelerations (the same mechanism), and λ_B is the force of the coupler on the rocker,
    −μ_B of the maximal-coordinate solve (μ_B acts on the coupler). Measured 2.1e-13 and
    1.7e-14 relative; bounds as above."""
    eq_b = assemble_constrained(four_bar(LENGTHS, MASSES, gravity_m_s2=G, closing_pin="B"))
    assert eq_b.report()["constraints"] == [{"element": "lambda_B", "dim": 2}]
    rng = np.random.default_rng(40)
    for _ in range(10):
        phi, w = closed_form(rng.uniform(-np.pi, np.pi), rng.uniform(-4.0, 4.0))
        x = graph_state(eq_b, phi, w, closing="B")
        xd = eq_b.rhs(x)
        acc = xd[[0, 2, 4]] / np.array([j for _, j, _, _ in _bars()])
        ref_acc, mu = maximal_kkt(phi, w)
        assert np.max(np.abs(acc - ref_acc)) <= RTOL_ACC * np.max(np.abs(ref_acc))
        lam = eq_b.multipliers(x)["lambda_B"]
        assert np.max(np.abs(lam + mu[2])) <= RTOL_FORCE * np.max(np.abs(mu[2]))


def _rollout(eq, alpha, t_final, h, backend=None):
    phi, w = closed_form(0.4, 2.0)
    x0 = graph_state(eq, phi, w)
    run = eq if backend is None else eq.compiled(backend=backend)
    _, xs = run.simulate(x0, duration_s=t_final, dt_s=h)
    return xs, tree_rk4(phi, w, t_final, h, alpha)


def test_rollout_equals_the_lagrange_equations_under_rk4(eq):
    """Released at θ = 0.4 rad, ω = 2 rad/s, 0.3 s under RK4 at 2 ms (the reference path):
    the graph's state is a constant linear map of the angles and rates of the absolute-angle
    Lagrange equations, with which RK4 commutes, so the paths agree to round-off (measured
    1.4e-13 rad over 2 s at 2 ms); bound 1e-12. The gap state equals the reference's ∫ v_D
    likewise."""
    xs, ref = _rollout(eq, 0.0, 0.3, 2e-3)
    assert np.max(np.abs(graph_angles(xs[-1]) - graph_angles(xs[0]))) > 0.1  # it moved
    assert np.max(np.abs(graph_angles(xs) - ref[:, :3])) <= 1e-12
    assert np.max(np.abs(eq.gaps(xs)["lambda_D"] - ref[:, 6:])) <= 1e-12


def test_drift_is_rk4_truncation_and_baumgarte_reduces_it():
    """2 s (the crank swings through 4.4 rad) on the compiled kernel (python backend; equal
    to the reference path to round-off: checked on its first 50 steps). Without
    stabilisation the loop opens by RK4's truncation: max |Φ(φ)| (the geometric gap, from the
    closed form) measured 6.8e-8 m at 2 ms and 4.3e-9 m at 1 ms (order 4); the gap state
    ∫ flow dt follows it to 1.1e-9 m (its own RK4 error). Baumgarte with α = 20 1/s
    (α h = 0.04) holds the gap state near zero and the geometric gap to 4.4e-9 m at 2 ms.
    Both against the absolute-angle equations with the same α: round-off."""
    gaps = {}
    for alpha in (0.0, 20.0):
        eq = assemble_constrained(four_bar(LENGTHS, MASSES), baumgarte_rate_1_s=alpha)
        reference_path, _ = _rollout(eq, alpha, 0.1, 2e-3)
        for h in (2e-3, 1e-3):
            xs, ref = _rollout(eq, alpha, 2.0, h, backend="python")
            if h == 2e-3:
                assert np.max(np.abs(xs[: len(reference_path)] - reference_path)) <= 1e-13
            assert np.max(np.abs(graph_angles(xs) - ref[:, :3])) <= 1e-12
            geo = np.array([geometric_gap(p) for p in graph_angles(xs)])
            gaps[alpha, h] = float(np.max(np.abs(geo)))
            # the gap state against the geometric gap: measured 1.1e-9 m at 2 ms, ∝ h⁴; 20×
            assert np.max(np.abs(eq.gaps(xs)["lambda_D"] - geo)) <= 20 * 1.1e-9 * (h / 2e-3) ** 4
    assert gaps[0.0, 2e-3] <= 1e-6  # measured 6.8e-8
    assert 2**3.5 <= gaps[0.0, 2e-3] / gaps[0.0, 1e-3] <= 2**4.5  # fourth order: truncation
    assert gaps[20.0, 2e-3] <= gaps[0.0, 2e-3] / 5  # measured 15.6× smaller


def test_compiled_kernel_equals_the_reference_path(eq):
    """The traced equations (multipliers solved by dual numbers and Gaussian elimination in
    scalar arithmetic) against the reference path at 10 states each, with and without
    Baumgarte (the gap set open by up to 1 mm): measured 8.8e-14 relative to the momentum
    rates; bound 2e-12."""
    stab = assemble_constrained(four_bar(LENGTHS, MASSES), baumgarte_rate_1_s=20.0)
    rng = np.random.default_rng(4)
    for e in (eq, stab):
        kernel = e.compiled(backend="python")
        for _ in range(10):
            phi, w = closed_form(rng.uniform(-np.pi, np.pi), rng.uniform(-4.0, 4.0))
            x = graph_state(e, phi, w)
            x[6:] = rng.uniform(-1e-3, 1e-3, 2)  # an open gap: the Baumgarte term acts
            ref = e.rhs(x)
            assert np.max(np.abs(kernel.rhs(x) - ref)) <= 2e-12 * np.max(np.abs(ref))


def test_constrained_equations_need_a_constraint_and_a_rate_of_zero_or_more():
    from bgcrane.errors import InputError
    from bgcrane.graphs.seed import arm_plain

    g = arm_plain()
    with pytest.raises(InputError, match="ConstraintSource"):
        ConstrainedEquations(g, assign_causality(g))
    with pytest.raises(InputError, match="baumgarte"):
        assemble_constrained(four_bar(), baumgarte_rate_1_s=-1.0)
    # plain StateEquations cannot give λ: evaluating it says who can
    with pytest.raises(CausalityError, match="solved by ConstrainedEquations"):
        assemble(four_bar()).rhs(np.zeros(8))
