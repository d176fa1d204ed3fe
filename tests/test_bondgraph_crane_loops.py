"""The luffing crane with its cylinders as barrel and rod bodies as a plain bond graph
(bgcrane.graphs.crane_loops, issue 39 item 4), against the native constrained dynamics of
the same mechanism, models/mjcf/crane_cylinders.xml read by bgcrane.rigid.loops.LoopModel (its own
tree coordinates and <connect> closures, a KKT solve: no code of the graph).

States: slew 0 and at rest (the graph is planar: its module doc), luff and knuckle drawn in
their ranges, the barrels' tilts and the rods' strokes closing the loops
(CylinderTree.qpos), the rates in the null space of LoopModel's closure Jacobian; cylinder
forces drawn within the equipment's limits.
"""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from bgcrane.bondgraph import assign_causality
from bgcrane.bondgraph.loops import assemble_constrained
from bgcrane.crane.cylinder_bodies import CylinderTree, crane_cylinders_path
from bgcrane.errors import CausalityError, InputError
from bgcrane.graphs.crane_loops import crane_with_cylinders
from bgcrane.io.equipment import load_equipment
from bgcrane.rigid.loops import LoopModel

CYLINDERS = ("boom_cylinder", "jib_cylinder")


@pytest.fixture(scope="module")
def model():
    lm = LoopModel.from_mjcf(crane_cylinders_path())
    gravity = np.asarray(lm.description.gravity_m_s2, dtype=float)
    assert gravity[0] == gravity[1] == 0.0  # along −z: the graph's −y
    cl = crane_with_cylinders(gravity_m_s2=-float(gravity[2]))
    return cl, assemble_constrained(cl.graph), lm, CylinderTree()


def consistent_state(lm: LoopModel, tree: CylinderTree, q_crane, v_crane):
    """(qpos, qvel) of the MJCF: the loops closed at the crane's q, the cylinders' rates
    solving G v = 0 for the crane's rates (G's columns of the tilts and strokes)."""
    q = tree.qpos(np.asarray(q_crane, dtype=float))
    v = np.zeros(lm.n)
    v[tree.crane_index] = v_crane
    g = lm.jacobian(q)
    cyl = np.setdiff1d(np.arange(lm.n), tree.crane_index)
    v[cyl] = -np.linalg.lstsq(g[:, cyl], g[:, tree.crane_index] @ v_crane, rcond=None)[0]
    return q, v


def random_planar_states(lm, tree, rng, count):
    """(qpos, qvel, forces (2,) [N], τ (n,)) with the slew 0 and at rest."""
    eqp = load_equipment()
    limits = np.array([eqp.cylinders[c].max_force_n for c in CYLINDERS])
    out = []
    for _ in range(count):
        q_c = np.array([0.0, rng.uniform(-0.1, 1.2), rng.uniform(-2.3, 0.2)])  # the ranges
        v_c = np.array([0.0, *rng.uniform(-0.5, 0.5, 2)])  # [rad/s]
        q, v = consistent_state(lm, tree, q_c, v_c)
        forces = rng.uniform(-0.2, 0.2, 2) * limits
        tau = np.zeros(lm.n)
        tau[tree.stroke_index] = forces
        out.append((q, v, forces, tau))
    return out


def inputs(forces):
    return {f"{c}_force": [f] for c, f in zip(CYLINDERS, forces, strict=True)}


# --------------------------------------------------------------------------- the graph


def test_the_graph_is_plain_and_its_numbers_are_the_files(model):
    """Six planar bodies with crane.urdf's and the equipment's masses and inertias (J about
    the hinge axis y: the boom's and jib's I_yy, the barrels' and rods' transverse inertia);
    SCAP gives the rotational inertias integral causality and the translational ones
    derivative causality (the seed's Fig. 10 arm), each slider two 1-D multipliers, no
    algebraic loop; the state is (J ω, φ) per body, the two strokes and four gaps."""
    cl, eq, _, _ = model
    chain = bgcrane.load("crane").chain
    eqp = load_equipment()
    bodies = {b.name: b for b in cl.bodies}
    for name in ("boom", "jib"):
        body = chain.bodies[[b.name for b in chain.bodies].index(name)]
        assert bodies[name].mass_kg == body.mass_kg
        assert bodies[name].inertia_kg_m2 == body.inertia_com[1, 1]
    for c in CYLINDERS:
        cyl = eqp.cylinders[c]
        assert bodies[f"{c}_barrel"].mass_kg == cyl.barrel_mass_kg
        assert bodies[f"{c}_barrel"].inertia_kg_m2 == cyl.barrel_inertia_kg_m2[1]
        assert bodies[f"{c}_rod"].mass_kg == cyl.rod_mass_kg
        assert bodies[f"{c}_rod"].inertia_kg_m2 == cyl.rod_inertia_kg_m2[1]
    names = [b.name for b in cl.bodies]
    assert eq.analysis.integral == [f"I_J_{n}" for n in names]
    assert eq.analysis.derivative == [f"I_m_{n}" for n in names]
    rep = eq.report()
    assert rep["constraints"] == [
        {"element": f"lambda_{c}_{k}", "dim": 1} for c in CYLINDERS for k in ("n", "w")
    ]
    assert rep["algebraic_loops"] == []
    assert eq.n_states == 2 * 6 + 2 + 4
    assert cl.joint_names == tuple(LoopModel.from_mjcf(crane_cylinders_path()).joint_names)


def test_the_sliders_closed_rigidly_are_refused():
    """Without multipliers the slider's sideways slip is a zero flow source behind the MTF
    that projects the relative velocity on the slide's normal, which only the inverse of that
    (1, 2) modulus could feed: SCAP refuses, as it refuses the rigidly closed four-bar."""
    cl = crane_with_cylinders(closure="rigid")
    with pytest.raises(
        CausalityError, match="T_boom_cylinder_normal: this causality needs the inverse"
    ):
        assign_causality(cl.graph)


def test_the_slew_must_be_at_rest(model):
    cl, eq, lm, tree = model
    q, v = consistent_state(lm, tree, [0.0, 0.6, -0.6], [0.0, 0.1, 0.0])
    v[0] = 0.01
    with pytest.raises(InputError, match="slew locked"):
        cl.state(eq, q, v)


# ------------------------------------------------------- accelerations and closure forces

# Measured over the 30 states below (the cylinder forces up to 20 % of their limits, so that
# internal forces of ~1e6 N balance to net accelerations of a few rad/s²): the hinge
# accelerations 7.6e-14 relative to the largest, the rods' ω̇ less their barrels' 7.6e-14
# on the same scale, the stroke rates 2.0e-15 relative to the largest rate, the gaps' rates
# 1.8e-15 (m/s, rad/s), the rod pins' forces 7.5e-16 relative to the largest. Bounds 13-25×
# those. The slew's acceleration in the spatial model is exactly 0 at these states (every
# term of its row is a product with a zero y-coordinate or the zero slew rate).
RTOL_ACC = 1e-12
RTOL_FORCE = 2e-14
RTOL_RATE = 5e-14
ATOL_GAP_RATE = 5e-14


def test_accelerations_and_closure_forces_equal_the_native_loop_model(model):
    """q̈ of luff, knuckle and the tilts (from the bodies' ω̇), the rods' ω̇ equal to their
    barrels' (the slider's angle constraint at acceleration level), the stroke rates ṡ, the
    gaps' rates 0, and each rod pin's force on the rod (the pin's 0-junction effort) against
    LoopModel's q̈ and λ of the connect (body2 the rod; its y-component 0); the slew's q̈
    there is 0."""
    cl, eq, lm, tree = model
    rng = np.random.default_rng(39)
    names = ("luff", "knuckle", *(f"{c}_tilt" for c in CYLINDERS))
    hinge = [cl.joint_names.index(n) for n in names]
    worst_acc = worst_force = 0.0
    for q, v, forces, tau in random_planar_states(lm, tree, rng, 30):
        assert np.max(np.abs(lm.residual(q))) < 1e-13
        x = cl.state(eq, q, v)
        u = inputs(forces)
        xd = eq.rhs(x, u)
        ref = lm.dynamics(q, v, tau)
        assert ref.qdd[0] == 0.0  # the slew stays at rest: the planar motion is exact
        acc = cl.joint_accelerations(eq, xd)
        scale = np.max(np.abs(ref.qdd[hinge]))
        worst_acc = max(worst_acc, np.max(np.abs(acc[hinge] - ref.qdd[hinge])) / scale)
        omega_dot = cl.angular_accelerations(eq, xd)
        for c in CYLINDERS:
            assert abs(omega_dot[f"{c}_rod"] - omega_dot[f"{c}_barrel"]) <= RTOL_ACC * scale
            rate = xd[eq.layout[f"s_{c}"]][0]
            assert abs(rate - v[cl.strokes[c]]) <= RTOL_RATE * np.max(np.abs(v))
            for k in ("n", "w"):
                assert np.max(np.abs(xd[eq.layout[f"lambda_{c}_{k}"]])) <= ATOL_GAP_RATE
        lam = ref.lam.reshape(-1, 3)  # per connect, in the file's order (boom, jib)
        assert np.all(lam[:, 1] == 0.0)
        f_scale = np.max(np.abs(lam))
        for row, c in zip(lam, ("boom_cylinder", "jib_cylinder"), strict=True):
            f = cl.pin_force(eq, x, u, f"{c}_rod")
            worst_force = max(worst_force, np.max(np.abs(f - row[[0, 2]])) / f_scale)
    assert worst_acc <= RTOL_ACC
    assert worst_force <= RTOL_FORCE


def test_stroke_accelerations_by_central_differences(model):
    """s̈ is no state's rate (the graph integrates ṡ): d/dt ṡ(x) by a central difference
    along ẋ (step 1e-6 s) against LoopModel's stroke q̈. The difference's error is
    ~h² d³ṡ/dt³ plus round-off ε|ṡ|/h: measured 5.0e-10 m/s² at most; bound 1e-8."""
    cl, eq, lm, tree = model
    rng = np.random.default_rng(7)
    h = 1e-6
    for q, v, forces, tau in random_planar_states(lm, tree, rng, 5):
        x, u = cl.state(eq, q, v), inputs(forces)
        xd = eq.rhs(x, u)
        ref = lm.dynamics(q, v, tau).qdd
        diff = (eq.rhs(x + h * xd, u) - eq.rhs(x - h * xd, u)) / (2 * h)
        for c in CYLINDERS:
            assert abs(diff[eq.layout[f"s_{c}"]][0] - ref[cl.strokes[c]]) <= 1e-8


def test_the_compiled_kernel_equals_the_reference_path(model):
    """The traced equations (python backend) at 5 states: measured 3.8e-15 relative to the
    largest rate; bound 1e-13."""
    cl, eq, lm, tree = model
    kernel = eq.compiled(backend="python")
    for q, v, forces, _ in random_planar_states(lm, tree, np.random.default_rng(3), 5):
        x, u = cl.state(eq, q, v), inputs(forces)
        ref = eq.rhs(x, u)
        assert np.max(np.abs(kernel.rhs(x, u) - ref)) <= 1e-13 * np.max(np.abs(ref))


# ----------------------------------------------------------------------------- a lift


def holding_forces(lm: LoopModel, tree: CylinderTree, q: np.ndarray) -> np.ndarray:
    """The cylinder forces [N] (2,) that hold the crane at rest at q (LoopModel's q̈ of luff
    and knuckle zero: linear in the forces)."""
    v = np.zeros(lm.n)
    crane = tree.crane_index[1:]

    def acc(f):
        tau = np.zeros(lm.n)
        tau[tree.stroke_index] = f
        return lm.dynamics(q, v, tau).qdd[crane]

    a0 = acc(np.zeros(2))
    b = np.column_stack([acc(e) - a0 for e in np.eye(2)])
    return np.linalg.solve(b, -a0)


def test_a_lift_follows_the_native_loop_model(model):
    """From crane.xml's home at rest, both cylinders pushing 1.5× their holding forces, 1 s
    of RK4 at 2 ms: the graph's compiled kernel against LoopModel.simulate (no
    stabilisation). The boom rises 0.18 rad. The two are the same ODE on the constraint
    manifold, not off it (body angles with the slider's constraints vs tree coordinates with
    the connects), where RK4's stages lie: their paths differ by the truncation of that
    difference, measured 4.3e-14 rad at 4 ms and at 2 ms below it, 1.7e-15 rad (round-off);
    bound 1e-13 rad. The graph's gaps (∫ of the constraint flows) stay at 3.2e-14; bound
    1e-12."""
    cl, eq, lm, tree = model
    q0, v0 = consistent_state(lm, tree, [0.0, 0.6, -0.6], [0.0, 0.0, 0.0])
    forces = 1.5 * holding_forces(lm, tree, q0)
    tau = np.zeros(lm.n)
    tau[tree.stroke_index] = forces
    dt = 2e-3
    kernel = eq.compiled(backend="python")
    _, xs = kernel.simulate(cl.state(eq, q0, v0), duration_s=1.0, dt_s=dt, u=inputs(forces))
    ref = lm.simulate(q0, v0, dt_s=dt, duration_s=1.0, u=tau, stabilisation="none")
    phi = np.array([[x[eq.layout[f"phi_{b.name}"]][0] for b in cl.bodies] for x in xs])
    # the bodies' angles are angle0 + angle_map q (full column rank on the hinges)
    q_graph = np.linalg.lstsq(cl.angle_map, (phi - cl.angle0_rad).T, rcond=None)[0].T
    hinge = [
        cl.joint_names.index(n) for n in ("luff", "knuckle", *(f"{c}_tilt" for c in CYLINDERS))
    ]
    assert q_graph[-1, hinge[0]] - q_graph[0, hinge[0]] > 0.15  # it lifted
    assert np.max(np.abs(q_graph[:, hinge] - ref.q[:, hinge])) <= 1e-13
    strokes = np.array([[x[eq.layout[f"s_{c}"]][0] for c in CYLINDERS] for x in xs])
    ref_strokes = ref.q[:, [cl.strokes[c] for c in CYLINDERS]]
    assert np.max(np.abs(strokes - ref_strokes)) <= 1e-13
    assert max(float(np.max(np.abs(a))) for a in eq.gaps(xs).values()) <= 1e-12
