"""bgcrane.io.mjcf and bgcrane.rigid.loops: a tree with loop closures, read natively, and its rigid
constrained dynamics. The engines' side (Pinocchio's constraintDynamics, MuJoCo's soft
equalities) is in tests/test_loop_engines.py and the loops stage; here only what holds by
construction: the reader's geometry, G and γ against finite differences of Φ, the KKT
equations, drift and energy of the rollouts."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.errors import ModelFileError, ModelStructureError, NumericalError
from bgcrane.io.mjcf import load_mjcf
from bgcrane.rigid.loops import LoopModel
from tests.loop_models import four_bar_points, four_bar_xml


@pytest.fixture(scope="module")
def four_bar(tmp_path_factory):
    path = tmp_path_factory.mktemp("loops") / "four_bar.xml"
    path.write_text(four_bar_xml(), encoding="utf-8")
    return LoopModel.from_mjcf(path)


@pytest.fixture(scope="module")
def states(four_bar):
    return four_bar.random_consistent_states(np.random.default_rng(39), 6)


def test_reader_places_the_bodies_where_the_file_writes_them(four_bar):
    """The tree at q = 0 puts the joints at O, A, C and the closure's two anchors both at B
    (computed here from the four-bar's lengths, not from the file)."""
    o, a_pt, b_pt, c_pt = four_bar_points()
    chain = four_bar.model.chain
    assert chain.joint_names == ("j1", "j2", "j3")
    assert chain.parents == (-1, 0, -1)
    q0 = np.zeros(3)
    for body, point in zip(("crank", "coupler", "rocker"), (o, a_pt, c_pt), strict=True):
        assert np.allclose(four_bar.model.frame_position(q0, body), point, atol=1e-14)
    (close,) = four_bar.closures
    assert close.kind == "point" and (close.body1, close.body2) == (1, 2)
    assert np.allclose(four_bar.model.point_position(q0, "coupler", close.anchor1[:3, 3]), b_pt)
    assert np.allclose(four_bar.model.point_position(q0, "rocker", close.anchor2[:3, 3]), b_pt)
    assert np.max(np.abs(four_bar.residual(q0))) < 1e-14
    masses = [b.mass_kg for b in chain.bodies]
    assert masses == [1.0, 2.0, 1.5]


def test_a_planar_loop_has_one_redundant_equation(four_bar, states):
    """Three equations, two independent (the out-of-plane one is redundant): rank 2, one
    degree of freedom."""
    for q in states[0]:
        assert four_bar.rank(q) == 2


def test_jacobian_and_gamma_against_finite_differences(four_bar, states):
    """G = ∂Φ/∂q and γ = −Ġ q̇ by central differences (step 1e-6: truncation ~1e-12, round-off
    ~1e-16/1e-6 = 1e-10 of Φ's scale of metres; measured at most 2e-10 and 8e-11)."""
    h = 1e-6
    for q, v in zip(*states, strict=True):
        g = four_bar.jacobian(q)
        fd = np.array(
            [(four_bar.residual(q + h * e) - four_bar.residual(q - h * e)) / (2 * h)
             for e in np.eye(3)]
        ).T  # fmt: skip
        assert np.max(np.abs(g - fd)) < 2e-9
        d = four_bar.dynamics(q, v)

        def gv(t, q=q, v=v, d=d):
            return four_bar.jacobian(q + v * t + 0.5 * d.qdd * t * t) @ (v + d.qdd * t)

        # d/dt (G q̇) along the motion is G q̈ − γ + γ... = G q̈ + Ġ q̇ = 0 when G q̈ = γ.
        assert np.max(np.abs((gv(h) - gv(-h)) / (2 * h))) < 2e-9


def test_dynamics_solve_the_constrained_lagrange_equations(four_bar, states):
    """M q̈ + h = τ + Gᵀλ and G q̈ = γ to round-off, and λ is the force on the rocker at B:
    with the loop closed, the same q̈ follows from the reduced (one-coordinate) equations
    Tᵀ M T ẍ = Tᵀ (τ − h − M (q̈_p)) with T spanning G's null space."""
    rng = np.random.default_rng(1)
    model = four_bar.model
    for q, v in zip(*states, strict=True):
        tau = rng.uniform(-20, 20, 3)
        d = four_bar.dynamics(q, v, tau)
        m = model.mass_matrix(q)
        h = model.nonlinear_effects(q, v)
        g = four_bar.jacobian(q)
        scale = np.max(np.abs(m @ d.qdd)) + np.max(np.abs(h)) + np.max(np.abs(tau))
        assert np.max(np.abs(m @ d.qdd + h - tau - g.T @ d.lam)) < 1e-13 * scale
        assert np.max(np.abs(g @ d.qdd - four_bar.gamma(q, v))) < 1e-13 * (1 + np.abs(d.qdd).max())
        # Coordinate partitioning, an independent solve: q̈ = q̈_p + T s.
        vt = np.linalg.svd(g)[2]
        t = vt[2:].T  # the null space (rank 2)
        qdd_p = np.linalg.lstsq(g, four_bar.gamma(q, v), rcond=None)[0]
        s = np.linalg.solve(t.T @ m @ t, t.T @ (tau - h - m @ qdd_p))
        assert np.allclose(d.qdd, qdd_p + t @ s, rtol=0, atol=1e-12 * (1 + np.abs(d.qdd).max()))
        assert np.allclose(d.generalized_force, g.T @ d.lam)


def test_a_weld_makes_a_structure(tmp_path):
    """Welding the coupler to the rocker locks the four-bar: rank 3 = n, q̈ = 0 at rest under
    any effort, and the weld carries it: Gᵀλ = h − τ."""
    path = tmp_path / "welded.xml"
    path.write_text(four_bar_xml(weld=True), encoding="utf-8")
    lm = LoopModel.from_mjcf(path)
    assert lm.m == 6 and lm.closures[0].kind == "frame"
    q = np.zeros(3)
    assert np.max(np.abs(lm.residual(q))) < 1e-14
    assert lm.rank(q) == 3
    tau = np.array([3.0, -2.0, 5.0])
    d = lm.dynamics(q, np.zeros(3), tau)
    assert np.max(np.abs(d.qdd)) < 1e-12
    h = lm.model.nonlinear_effects(q, np.zeros(3))
    assert np.allclose(d.generalized_force, h - tau, atol=1e-12)


def test_rollouts_report_drift_and_conserve_energy(four_bar, states):
    """1 s at 1 ms under gravity: without stabilisation Φ drifts (RK4's error, measured 5e-11
    m over 2 s), projection holds it at round-off (measured 1e-13); the energy moves by RK4's
    error (measured 3e-9 J of ~30 J over 2 s) plus what the Euclidean projection takes."""
    q0, v0 = states[0][0], states[1][0]
    raw = four_bar.simulate(
        q0, v0, dt_s=1e-3, duration_s=1.0, stabilisation="none", record_every=10
    )
    proj = four_bar.simulate(
        q0, v0, dt_s=1e-3, duration_s=1.0, stabilisation="projection", record_every=10
    )
    assert raw.stabilisation == "none" and proj.stabilisation == "projection"
    assert 0 < raw.residual_m.max() < 1e-9
    assert proj.residual_m.max() < 1e-12
    assert proj.velocity_residual.max() < 1e-12
    for tr in (raw, proj):
        assert np.ptp(tr.energy_j - tr.work_j) < 1e-7
    assert np.allclose(raw.q[-1], proj.q[-1], atol=1e-8)


def test_a_motor_and_a_spring_do_work(tmp_path):
    """A motor's constant torque on the crank: energy − work stays constant (work counted
    from the motor's power); a spring's potential enters the energy."""
    extra = (
        '<tendon><spatial name="s" stiffness="50" springlength="1.5">'
        '<site site="s_top"/><site site="s_end"/></spatial></tendon>'
        '<actuator><motor name="m" joint="j1" gear="2"/></actuator>'
    )
    xml = four_bar_xml(extra=extra).replace(
        '<body name="ground">', '<body name="ground"><site name="s_top" pos="1 0 3"/>'
    )
    j3 = '<joint name="j3" type="hinge" axis="0 1 0"/>'
    xml = xml.replace(j3, j3 + '<site name="s_end" pos="2 0 0"/>')
    path = tmp_path / "driven.xml"
    path.write_text(xml, encoding="utf-8")
    lm = LoopModel.from_mjcf(path)
    assert [m.joint for m in lm.motors] == [0] and lm.springs[0].stiffness_n_m == 50
    q0 = np.zeros(3)
    tr = lm.simulate(q0, np.zeros(3), dt_s=1e-3, duration_s=0.5, ctrl=[1.5], record_every=50)
    assert tr.work_j[-1] != 0
    assert np.ptp(tr.energy_j - tr.work_j) < 1e-6 * max(1.0, np.ptp(tr.energy_j))


def test_assembly_closes_a_guess_or_says_it_cannot(four_bar, monkeypatch):
    q = four_bar.assemble([0.2, -0.1, 0.15])
    assert np.max(np.abs(four_bar.residual(q))) < 1e-13
    monkeypatch.setattr("bgcrane.rigid.loops.ASSEMBLY_ITERATIONS", 1)
    with pytest.raises(NumericalError, match="do not close"):
        four_bar.assemble([0.5, -0.4, 0.6])


@pytest.mark.parametrize(
    ("old", "new", "error", "words"),
    [
        ('quat="', 'euler="0 0 0" quat="', ModelFileError, "quat"),
        ('<joint name="j1" type="hinge"', '<joint name="j1" damping="2" type="hinge"',
         ModelFileError, "damping"),
        ('<joint name="j2" type="hinge"', '<joint name="j2" type="ball"', ModelStructureError,
         "ball"),
        ('body2="rocker"', 'body2="nobody"', ModelStructureError, "no body"),
        ('<equality>', '<equality><joint joint1="j1"/>', ModelFileError, "connect"),
        ('<body name="crank"', '<body childclass="arm" name="crank"', ModelFileError, "class"),
    ],
)  # fmt: skip
def test_what_the_reader_does_not_read_is_refused_by_name(tmp_path, old, new, error, words):
    path = tmp_path / "bad.xml"
    path.write_text(four_bar_xml().replace(old, new, 1), encoding="utf-8")
    with pytest.raises(error, match=words) as info:
        load_mjcf(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_moving_body_needs_its_inertial(tmp_path):
    xml = four_bar_xml()
    start = xml.index("<inertial", xml.index('name="rocker"'))
    xml = xml[:start] + xml[xml.index("/>", start) + 2 :]
    path = tmp_path / "no_inertial.xml"
    path.write_text(xml, encoding="utf-8")
    with pytest.raises(ModelFileError, match="explicit <inertial>"):
        load_mjcf(path)


@pytest.mark.parametrize(
    "name", ["models/mjcf/crane_cylinders.xml", "models/benchmarks/andrews_squeezer.xml"]
)
def test_gamma_alone_equals_the_dynamics_gamma(name):
    """``gamma(q, v)`` (the closures' bias on its own, compiled when a C compiler works) is the
    γ the dynamics satisfy: G q̈ = γ at random consistent states, to round-off (it once read
    past its input buffer and returned 1e164)."""
    lm = LoopModel.from_mjcf(name)
    qs, vs = lm.random_consistent_states(np.random.default_rng(3), 3, spread_rad=0.05)
    for q, v in zip(qs, vs, strict=True):
        d = lm.dynamics(q, v)
        gamma = lm.gamma(q, v)
        scale = 1.0 + np.max(np.abs(gamma))
        assert np.max(np.abs(lm.jacobian(q) @ d.qdd - gamma)) < 1e-10 * scale


def test_tree_terms_are_the_tree_models(four_bar, states):
    """``tree_terms`` (the loop kernel's M and h) equal the tree Model's reference path."""
    for q, v in zip(*states, strict=True):
        m, h = four_bar.tree_terms(q, v)
        assert np.allclose(m, four_bar.model.mass_matrix(q), rtol=0, atol=1e-13)
        assert np.allclose(h, four_bar.model.nonlinear_effects(q, v), rtol=0, atol=1e-12)


def test_a_redundant_set_is_solved_at_its_rank():
    """Bricard's mechanism: 6 closure rows of rank 4 at every consistent state (genuinely
    redundant, not vanishing rows): the solve must see the redundancy (K's condition estimate
    is round-off, ~1e-16, never below) and give the rank and the min-norm λ, orthogonal to
    G's left null space."""
    lm = LoopModel.from_mjcf("models/benchmarks/bricard.xml")
    qs, vs = lm.random_consistent_states(np.random.default_rng(11), 8, spread_rad=0.3)
    for q, v in zip(qs, vs, strict=True):
        d = lm.dynamics(q, v)
        assert d.rank == 4
        u, sv, _ = np.linalg.svd(lm.jacobian(q))
        left_null = u[:, sv < 1e-9 * sv[0]] if sv.size == 6 else u[:, 4:]
        assert np.max(np.abs(left_null.T @ d.lam)) < 1e-9 * (1 + np.max(np.abs(d.lam)))
