"""bgcrane.hydraulics.cylinder_study: the loop model of crane_cylinders.xml reduced to the crane's
joints is the MTF at zero cylinder mass, agrees with bgcrane.rigid.loops' own dynamics and rollouts
at full mass, and departs from the MTF at first order in the mass scale s."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.crane import cylinder_bodies as cc
from bgcrane.hydraulics import cylinder_study as cs
from bgcrane.rigid.loops import LoopModel

SEED = 20261224
LO = np.array([-np.pi, -0.1, -2.3])
HI = np.array([np.pi, 1.2, 0.2])


@pytest.fixture(scope="module")
def parts():
    mtf = cs.MtfCrane()
    loop = LoopModel.from_mjcf(cc.crane_cylinders_path())
    tree = cc.CylinderTree(equipment=mtf.equipment)
    return mtf, loop, tree


@pytest.fixture(scope="module")
def study():
    # A 0.5 s lift at dt 0.01 s keeps the test at a few seconds; the README's numbers are the
    # default 2 s at 5 ms.
    return cs.cylinder_mass_study(duration_s=0.5, dt_s=0.01)


def _states(count):
    rng = np.random.default_rng(SEED)
    return rng.uniform(LO, HI, (count, 3)), rng.uniform(-0.2, 0.2, (count, 3))


def test_null_space_is_the_closures_derivative(parts):
    """T = ∂x/∂q and b = d(T q̇)/dt at q̈ = 0, from bgcrane.rigid.loops' G and γ, equal central
    differences of the closed tree's qpos (CylinderTree.qpos): h = 1e-6 gives a truncation
    error ~h² |x'''| ~ 1e-12 and a round-off ~1e-16 |x| / h ~ 1e-9 (measured 8.4e-10 for T,
    2.6e-10 for b), hence 1e-8 (T) and 1e-7 (b, one more difference)."""
    mtf, loop, tree = parts
    lc = cs.LoopCrane(1.0, loop=loop, mtf=mtf, tree=tree)
    h = 1e-6
    for q, v in zip(*_states(5), strict=True):
        x, _, t, b = lc.tree_state(q, v)
        np.testing.assert_array_equal(x, tree.qpos(q))
        fd = np.column_stack(
            [(tree.qpos(q + h * e) - tree.qpos(q - h * e)) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(t, fd, atol=1e-8)
        tp = lc.tree_state(q + h * v, v)[2]
        tm = lc.tree_state(q - h * v, v)[2]
        np.testing.assert_allclose(b, (tp - tm) @ v / (2 * h), atol=1e-7)


def test_massless_loop_model_is_the_mtf(parts):
    """At s = 0 the reduced loop model is the MTF: Tᵀ M T = M and Tᵀ(M b + h) = h exactly (the
    crane's bodies do not move with the cylinder joints), and Tᵀ S, the slides' forces seen
    through the loops' null space, is transformer_matrix (the cylinders' dL/dq): a
    least-squares solve of the well-conditioned 6x4 G_y, ~1e-15 m/rad measured, bound 1e-12."""
    mtf, loop, tree = parts
    lc = cs.LoopCrane(0.0, loop=loop, mtf=mtf, tree=tree)
    for q, v in zip(*_states(8), strict=True):
        m, h, b = lc.reduced(q, v)
        m0, h0, b0 = mtf.reduced(q, v)
        np.testing.assert_array_equal(m, m0)
        np.testing.assert_array_equal(h, h0)
        np.testing.assert_allclose(b, b0, atol=1e-12)


def test_mass_scaling_is_the_scaled_file(parts, tmp_path):
    """The tree's M and h at s = 0.1 by linearity in s equal those of bgcrane.rigid.loops reading
    the file written with mass_scale = 0.1; the subtraction M₁ − M₀ loses ~1e-16 of |M| ~ 1e6,
    hence a bound of 1e-12 relative to the largest entry."""
    mtf, loop, tree = parts
    lc = cs.LoopCrane(0.1, loop=loop, mtf=mtf, tree=tree)
    scaled = LoopModel.from_mjcf(cc.write_mjcf(tmp_path / "tenth.xml", mass_scale=0.1))
    for q, v in zip(*_states(4), strict=True):
        x, xdot, _, _ = lc.tree_state(q, v)
        m, h = lc.tree_terms(x, xdot, q, v)
        m_ref = scaled.model.mass_matrix(x)
        h_ref = scaled.model.nonlinear_effects(x, xdot)
        np.testing.assert_allclose(m, m_ref, rtol=0, atol=1e-12 * np.abs(m_ref).max())
        np.testing.assert_allclose(h, h_ref, rtol=0, atol=1e-12 * np.abs(h_ref).max())


def test_reduced_dynamics_is_bgcrane_loops_kkt(parts):
    """At full mass the reduced forward dynamics gives bgcrane.rigid.loops' KKT accelerations of the
    crane joints (the tree's own solve, min-norm λ): two solves of the same equations, measured
    7.8e-15 relative to the largest acceleration, bound 1e-9."""
    mtf, loop, tree = parts
    lc = cs.LoopCrane(1.0, loop=loop, mtf=mtf, tree=tree)
    rng = np.random.default_rng(SEED + 1)
    for q, v in zip(*_states(5), strict=True):
        u = rng.uniform(-1, 1, 3) * np.array([2e5, 8e5, 4e5])
        qdd = cs.forward_dynamics(lc, q, v, u)
        x, xdot, _, _ = lc.tree_state(q, v)
        ref = loop.dynamics(x, xdot, ctrl=u).qdd[tree.crane_index]
        np.testing.assert_allclose(qdd, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_lift_is_bgcrane_loops_rollout(parts, study):
    """The loop model's lift at s = 1 (RK4 on the reduced coordinates) equals
    LoopModel.simulate on the tree (RK4 with projection) at the same step: both fourth order
    with the same forces, so they differ by their truncation errors, measured 2.4e-11 rad;
    bound 1e-7 rad (the lift moves 0.087 rad)."""
    _, loop, tree = parts
    full = study.rows[0]
    assert full.mass_scale == 1.0
    traj = loop.simulate(
        tree.qpos(study.home_rad), np.zeros(loop.n), dt_s=0.01, duration_s=0.5, ctrl=study.lift_u
    )
    np.testing.assert_allclose(traj.q[:, tree.crane_index], full.lift_q, rtol=0, atol=1e-7)


def test_study_error_is_first_order_in_the_mass(study):
    """The loop model's difference from the MTF vanishes at s = 0 (round-off: 1e-12 relative,
    1e-12 rad, 1e-12 m) and is first order in s: the efforts' difference is exactly linear
    (ratio e(s)/s constant to 1e-9), the frequencies' and the lift's to within 1 % between
    s = 0.01 and 0.001 (their s² terms, measured 0.3 % at those scales)."""
    errors = study.errors()
    scales = np.array([r.mass_scale for r in study.rows])
    assert list(scales) == list(cs.DEFAULT_SCALES)
    zero = scales == 0
    for key in ("holding", "moving", "frequency"):
        assert errors[key][zero][0] < 1e-12, key
    assert errors["lift_rad"][zero][0] < 1e-12
    assert errors["lift_tip_m"][zero][0] < 1e-12
    pos = scales > 0
    for key in ("holding", "moving"):
        per_s = errors[key][pos] / scales[pos]
        np.testing.assert_allclose(per_s, per_s[-1], rtol=1e-9)
    for key, order in study.orders().items():
        assert order == pytest.approx(1.0, abs=0.01), key
    # The cylinders add weight the MTF does not carry: the holding forces grow with s.
    boom = [r.holding_u[1] for r in study.rows]
    assert boom == sorted(boom, reverse=True)
    assert boom[-1] == pytest.approx(study.mtf.holding_u[1], rel=1e-12)


def test_holding_force_from_the_cylinders_potential(parts, study):
    """At s = 1 the extra holding forces ΔF are the cylinders' weight through the loops, by
    virtual work B ΔF = ∂V_cyl/∂q with V_cyl(q) the tree's potential energy less the crane's,
    differentiated by central differences of bgcrane's potential_energy (h = 1e-5: measured
    2e-10 relative, bound 1e-8), a route independent of the h(q, v) the study uses."""
    mtf, loop, tree = parts
    home = study.home_rad
    h = 1e-5

    def v_cyl(q):
        return float(loop.model.potential_energy(tree.qpos(q)) - mtf.crane.potential_energy(q))

    grad = np.array([(v_cyl(home + h * e) - v_cyl(home - h * e)) / (2 * h) for e in np.eye(3)])
    b = mtf.reduced(home, np.zeros(3))[2]
    extra = np.linalg.solve(b, grad)
    got = study.rows[0].holding_u - study.mtf.holding_u
    np.testing.assert_allclose(got[1:], extra[1:], rtol=1e-8)
