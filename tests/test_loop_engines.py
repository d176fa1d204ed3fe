"""The loop-closure adapters (issue 39): Pinocchio's rigid solution, MuJoCo's soft one, on a
planar four-bar written here (one root body, hinges about y, gravity along −z, assembled at
qpos = 0), closed by a connect and by a weld."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bgcrane.errors import ModelFileError
from validate.engines.mujoco_loops import MJ_MAXIMP, MujocoLoops
from validate.engines.pinocchio_loops import PinocchioLoops

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

# Ground pivots A = (0, 0, 0), D = (1.2, 0, 0); B = (0, 0, 1), C = (1, 0, 1.3): a generic
# (non-parallelogram) four-bar; l4 is a short link hinged at D for the weld version.
FOURBAR = """<mujoco model="fourbar">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="{gravity}" timestep="0.001"><flag contact="disable"/></option>
  <worldbody>
    <body name="ground" pos="0 0 0">
      <inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
      <site name="gD" pos="1.2 0 0"/>
      <body name="l1" pos="0 0 0">
        <joint name="jA" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.5" mass="1.0" diaginertia="0.09 0.09 0.01"/>
        <site name="l1mid" pos="0 0 0.5"/>
        <body name="l2" pos="0 0 1">
          <joint name="jB" type="hinge" axis="0 1 0"/>
          <inertial pos="0.5 0 0.15" mass="0.8" diaginertia="0.01 0.08 0.07"/>
          <body name="l3" pos="1 0 0.3">
            <joint name="jC" type="hinge" axis="0 1 0"/>
            <inertial pos="0.1 0 -0.65" mass="1.2" diaginertia="0.17 0.17 0.01"/>
            <site name="l3end" pos="0.2 0 -1.3"/>
            {l4}
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>{equality}</equality>
  {tendon}
</mujoco>
"""
L4 = """<body name="l4" pos="0.2 0 -1.3" quat="0.9238795325112867 0 0.3826834323650898 0">
              <joint name="jD" type="hinge" axis="0 1 0"/>
              <inertial pos="0.05 0 0" mass="0.3" diaginertia="0.001 0.002 0.002"/>
              <site name="l4s" pos="0 0 0" quat="0.9238795325112867 0 -0.3826834323650898 0"/>
            </body>"""
CONNECT = '<connect name="close" body1="l3" body2="ground" anchor="0.2 0 -1.3"/>'
CONNECT_SITES = '<connect name="close" site1="gD" site2="l3end"/>'
WELD_AT_D = '<weld name="close" body1="l4" body2="ground" anchor="1.2 0 0"/>'
WELD_AT_ORIGIN = '<weld name="close" body1="l4" body2="ground"/>'
WELD_SITES = '<weld name="close" site1="l4s" site2="gD"/>'


def write(tmp_path, equality, *, l4=False, gravity="0 0 -9.81", tendon="", name="loop.xml"):
    path = tmp_path / name
    path.write_text(
        FOURBAR.format(equality=equality, l4=L4 if l4 else "", gravity=gravity, tendon=tendon)
    )
    return path


@pytest.fixture(params=["connect", "weld"])
def loop(request, tmp_path):
    if request.param == "connect":
        return write(tmp_path, CONNECT)
    return write(tmp_path, WELD_AT_D, l4=True)


def consistent_states(pl: PinocchioLoops, rng, count):
    """(q, v, tau) with residual 0 (Newton from a random guess) and J v = 0."""
    out = []
    while len(out) < count:
        q = 0.4 * rng.standard_normal(pl.n)
        for _ in range(50):
            r = pl.constraint_residual(q)
            if np.max(np.abs(r)) < 1e-14:
                break
            q = q - np.linalg.lstsq(pl.constraint_jacobian(q), r, rcond=None)[0]
        if np.max(np.abs(pl.constraint_residual(q))) > 1e-13:
            continue
        jac = pl.constraint_jacobian(q)
        rank = np.linalg.matrix_rank(jac)
        null = np.linalg.svd(jac)[2][rank:].T
        if null.shape[1] != pl.n - rank or np.linalg.svd(jac, compute_uv=False)[rank - 1] < 0.1:
            continue  # near a singular (folded) configuration of the four-bar
        v = null @ rng.standard_normal(null.shape[1])
        out.append((q, v, rng.standard_normal(pl.n)))
    return out


def kkt(pl: PinocchioLoops, q, v, tau):
    """Min-norm solution of M q̈ + h = τ + Jᵀλ, J q̈ = γ, built here with numpy (SVD) from
    Pinocchio's crba, nonLinearEffects, constraint Jacobian and the anchors' classical
    accelerations at q̈ = 0 (γ = −J̇v at J v = 0), not from its constraint solver."""
    model, data = pl.model, pl.data
    assert np.array_equal(pl._idx, np.arange(pl.n))  # file order = Pinocchio's here
    mass, h = pl.mass_matrix(q), pl.nonlinear_effects(q, v)
    jac = pl.constraint_jacobian(q)
    pin.forwardKinematics(model, data, q, v, np.zeros(pl.n))
    gamma = []
    for c in pl.constraints:
        acc, ang = [], []
        for joint, placement in (
            (c.joint1_id, c.joint1_placement),
            (c.joint2_id, c.joint2_placement),
        ):
            if joint == 0:
                acc.append(np.zeros(3))
                ang.append(np.zeros(3))
                continue
            a, w, p = data.a[joint], data.v[joint], placement.translation
            local = (
                a.linear
                + np.cross(a.angular, p)
                + np.cross(w.angular, w.linear + np.cross(w.angular, p))
            )
            rot = data.oMi[joint].rotation
            acc.append(rot @ local)
            ang.append(rot @ a.angular)
        rot1 = (data.oMi[c.joint1_id] * c.joint1_placement).rotation
        g = [-rot1.T @ (acc[0] - acc[1])]
        if c.type == pin.ContactType.CONTACT_6D:
            g.append(-rot1.T @ (ang[0] - ang[1]))
        gamma.append(np.concatenate(g))
    gamma = np.concatenate(gamma)
    m = jac.shape[0]
    system = np.block([[mass, -jac.T], [jac, np.zeros((m, m))]])
    x = np.linalg.lstsq(system, np.concatenate([tau - h, gamma]), rcond=None)[0]
    qdd = x[: pl.n]
    lam = np.linalg.pinv(jac.T) @ (mass @ qdd + h - tau)
    return qdd, jac.T @ lam, lam


def test_both_engines_read_the_same_loop(loop):
    """Pinocchio and MuJoCo load the same joints, masses and constraint anchors, and the loop is
    closed at qpos = 0 in both (residual and efc_pos exactly 0 in this file)."""
    pl, mj = PinocchioLoops(loop), MujocoLoops(loop)
    a, b = pl.loaded(), mj.loaded()
    assert [j.name for j in a.joints] == [j.name for j in b.joints]
    for ja, jb in zip(a.joints, b.joints, strict=True):
        # measured: equal to 1.7e-18 (inertia) and 3.7e-17 (frames); 1e-12 leaves room
        for x, y in (
            (ja.axis_world, jb.axis_world),
            (ja.anchor_world_m, jb.anchor_world_m),
            (ja.com_world_m, jb.com_world_m),
            (ja.inertia_world_kg_m2, jb.inertia_world_kg_m2),
        ):
            np.testing.assert_allclose(x, y, atol=1e-12)
        assert ja.mass_kg == pytest.approx(jb.mass_kg, abs=1e-12)
    for ca, cb in zip(a.constraints, b.constraints, strict=True):
        assert (ca.kind, ca.joint1, ca.joint2) == (cb.kind, cb.joint1, cb.joint2)
        np.testing.assert_allclose(ca.frame1_world, cb.frame1_world, atol=1e-12)
        np.testing.assert_allclose(ca.frame2_world, cb.frame2_world, atol=1e-12)
        np.testing.assert_allclose(ca.anchor1_world_m, ca.anchor2_world_m, atol=1e-12)
    assert np.max(np.abs(pl.constraint_residual(np.zeros(pl.n)))) < 1e-15
    assert (
        np.max(np.abs(mj.softness(np.zeros(pl.n), np.zeros(pl.n), np.zeros(pl.n)).efc_pos)) < 1e-15
    )


def test_pinocchio_ignores_option_gravity_and_the_adapter_sets_it(tmp_path):
    path = write(tmp_path, CONNECT, gravity="0 0 -3")
    raw = pin.buildModelAndConstraintsFromMJCF(str(path))[0]
    np.testing.assert_array_equal(raw.gravity.linear, [0, 0, -9.81])  # the parser's default
    np.testing.assert_array_equal(PinocchioLoops(path).loaded().gravity_m_s2, [0, 0, -3])
    np.testing.assert_array_equal(MujocoLoops(path).loaded().gravity_m_s2, [0, 0, -3])


@pytest.mark.parametrize(
    ("bodies", "sites", "l4"), [(CONNECT, CONNECT_SITES, False), (WELD_AT_D, WELD_SITES, True)]
)
def test_site_equalities_are_given_to_pinocchio_as_bodies(tmp_path, bodies, sites, l4):
    """A site equality whose site is on the world body is misread by Pinocchio's parser (a
    placement from unset memory); the adapter gives it the body form: same dynamics, a note."""
    a = PinocchioLoops(write(tmp_path, bodies, l4=l4, name="bodies.xml"))
    b = PinocchioLoops(write(tmp_path, sites, l4=l4, name="sites.xml"))
    assert not a.loaded().notes and len(b.loaded().notes) == 1
    rng = np.random.default_rng(1)
    for q, v, tau in consistent_states(a, rng, 5):
        da, db = a.dynamics(q, v, tau), b.dynamics(q, v, tau)
        # measured: Jᵀλ equal to 7.1e-15 N m
        np.testing.assert_allclose(db.qdd, da.qdd, atol=1e-10)
        np.testing.assert_allclose(db.generalized_force, da.generalized_force, atol=1e-9)
    # MuJoCo takes the sites as written; the same loop
    ma, mb = MujocoLoops(a.path), MujocoLoops(b.path)
    q, v, tau = consistent_states(a, rng, 1)[0]
    np.testing.assert_allclose(
        mb.softness(q, v, tau).qfrc_constraint, ma.softness(q, v, tau).qfrc_constraint, atol=1e-9
    )


def test_dynamics_equal_an_independent_kkt(loop):
    """Pinocchio's constraintDynamics (PROX_MU, PROX_MAX_ITER) against the SVD min-norm KKT, on
    a redundant planar loop (rank 2 of 3 rows for the connect, 3 of 6 for the weld).

    Measured (200 states each): q̈ within 2.3e-13 (connect) and 2.6e-13 (weld) of the KKT's,
    relative to max |q̈|; Jᵀλ within 4.0e-15 and 4.3e-15 relative to max |Jᵀλ|; 3 iterations
    always. The bound 1e-11 is 40 times the larger."""
    pl = PinocchioLoops(loop)
    rng = np.random.default_rng(0)
    worst_a = worst_f = 0.0
    for q, v, tau in consistent_states(pl, rng, 60):
        got = pl.dynamics(q, v, tau)
        qdd, force, _ = kkt(pl, q, v, tau)
        assert got.rank == (2 if pl.m == 3 else 3)
        assert got.iterations <= 5
        worst_a = max(worst_a, np.max(np.abs(got.qdd - qdd)) / np.max(np.abs(qdd)))
        worst_f = max(
            worst_f, np.max(np.abs(got.generalized_force - force)) / np.max(np.abs(force))
        )
    assert worst_a < 1e-11 and worst_f < 1e-11, (worst_a, worst_f)


def test_default_proximal_settings_give_nan_on_a_redundant_loop(tmp_path):
    pl = PinocchioLoops(write(tmp_path, CONNECT))
    z = np.zeros(pl.n)
    a = pin.constraintDynamics(
        pl.model, pl.data, z, z, z, pl.constraints, pl.cdatas, pin.ProximalSettings()
    )
    assert np.all(np.isnan(a))
    assert np.all(np.isfinite(pl.dynamics(z, z, z).qdd))


def _soft_error(pl, mj_by_d, states):
    """max over states of |qfrc_constraint − Jᵀλ| / max |Jᵀλ| for each d."""
    out = {}
    for d, mj in mj_by_d.items():
        worst = 0.0
        for q, v, tau in states:
            rigid = pl.dynamics(q, v, tau).generalized_force
            soft = mj.softness(q, v, tau).qfrc_constraint
            worst = max(worst, np.max(np.abs(soft - rigid)) / np.max(np.abs(rigid)))
        out[d] = worst
    return out


def test_mujoco_approaches_the_rigid_solution_as_1_minus_d(loop):
    """At consistent states MuJoCo's constraint force falls short of the rigid one by a relative
    c (1 − d)/d (first order in the softness). Measured, max over 20 states, c at d = 0.9, 0.99,
    0.999, 0.9999 = mjMAXIMP: 0.658, 0.704, 0.709, 0.709 (connect); 1.94, 2.33, 2.37, 2.38 (weld
    at D): the error itself 7.1e-5 and 2.4e-4 of max |Jᵀλ| at mjMAXIMP. Bounds: c equal to 2 %
    between the last two, 10 % from 0.99, and c < 5."""
    pl = PinocchioLoops(loop)
    states = consistent_states(pl, np.random.default_rng(2), 20)
    ds = (0.99, 0.999, MJ_MAXIMP)
    err = _soft_error(pl, {d: MujocoLoops(loop, solimp_d=d) for d in ds}, states)
    rate = {d: err[d] / ((1 - d) / d) for d in ds}
    assert rate[MJ_MAXIMP] == pytest.approx(rate[0.999], rel=0.02), rate
    assert rate[0.999] == pytest.approx(rate[0.99], rel=0.1), rate
    assert err[MJ_MAXIMP] < 5 * (1 - MJ_MAXIMP) / MJ_MAXIMP, err
    # the file's own solimp (0.9, 0.95, ...): at zero violation only dmin = 0.9 acts
    file_err = _soft_error(pl, {0.9: MujocoLoops(loop)}, states)[0.9]
    forced = _soft_error(pl, {0.9: MujocoLoops(loop, solimp_d=0.9)}, states)[0.9]
    assert file_err == pytest.approx(forced, rel=1e-9)


def test_a_weld_measured_far_from_the_loop_is_much_softer(tmp_path):
    """The same weld with its position rows at body2's origin (MuJoCo's default anchor, 1.2 m
    from the closing joint) instead of at D: measured 13.7 % of max |Jᵀλ| at d = mjMAXIMP against
    0.024 % (ill-conditioned rows under MuJoCo's diagonal regulariser); bound: 100 times."""
    far = write(tmp_path, WELD_AT_ORIGIN, l4=True, name="far.xml")
    near = write(tmp_path, WELD_AT_D, l4=True, name="near.xml")
    pl = PinocchioLoops(near)
    states = consistent_states(pl, np.random.default_rng(3), 5)
    e_far = _soft_error(pl, {MJ_MAXIMP: MujocoLoops(far, solimp_d=MJ_MAXIMP)}, states)[MJ_MAXIMP]
    e_near = _soft_error(pl, {MJ_MAXIMP: MujocoLoops(near, solimp_d=MJ_MAXIMP)}, states)[MJ_MAXIMP]
    assert e_far > 100 * e_near, (e_far, e_near)
    # Pinocchio's rigid solution does not depend on where the rows are measured
    pf = PinocchioLoops(far)
    for q, v, tau in states:
        np.testing.assert_allclose(
            pf.dynamics(q, v, tau).generalized_force,
            pl.dynamics(q, v, tau).generalized_force,
            atol=1e-9,
        )


def test_rollout_keeps_the_loop_closed_and_the_energy(loop):
    """2 s of the undamped loop under gravity from a consistent state, RK4, dt 1e-3, solimp d =
    mjMAXIMP. Measured: max |efc_pos| 3.7e-6 m (connect) / 8.4e-6 (weld), |E − E0| / (m g 1 m)
    3.4e-5 / 3.2e-4 (the soft constraint's spring-damper, solref 0.02 s, works on the drift it
    corrects). With the file's solimp (0.9, 0.95): 2.0e-3 m / 4.2e-3 and 1.7e-2 / 0.15.
    Bounds: 3 times the d = mjMAXIMP values."""
    pl = PinocchioLoops(loop)
    q, v, _ = consistent_states(pl, np.random.default_rng(4), 1)[0]
    mj = MujocoLoops(loop, solimp_d=MJ_MAXIMP)
    run = mj.rollout(q, v, 2.0, record_every=10)
    assert run.t_s[-1] == pytest.approx(2.0)
    assert run.qpos.shape == (201, pl.n)
    assert run.violation[0] < 1e-12
    scale = 9.81 * 3.3  # total moving mass x g x 1 m [J]
    drift = np.max(np.abs(run.energy_j - run.energy_j[0])) / scale
    assert np.max(run.violation) < 3e-5, np.max(run.violation)
    assert drift < 1e-3, drift
    assert mj.energy(q, v) == pytest.approx(run.energy_j[0], abs=1e-12)


def test_spring_torque_equals_mujocos_tendon(tmp_path):
    tendon = (
        '<tendon><spatial stiffness="50" springlength="0.8" damping="2">'
        '<site site="l1mid"/><site site="l3end"/></spatial></tendon>'
    )
    path = write(tmp_path, CONNECT, tendon=tendon)
    pl, mj = PinocchioLoops(path), MujocoLoops(path)
    rng = np.random.default_rng(5)
    for q, v, _ in consistent_states(pl, rng, 5):
        got = pl.spring_torque(q, v, "l1mid", "l3end", 50.0, 0.8, 2.0)
        mj.softness(q, v, np.zeros(pl.n))
        # measured: 2.5e-14 N m (efforts of order 10 N m)
        np.testing.assert_allclose(got, mj.data.qfrc_passive, atol=1e-12)


SECOND_ROOT = '<body name="x"><inertial mass="1" diaginertia="1 1 1"/></body>'


@pytest.mark.parametrize(
    ("old", "new", "element"),
    [
        ('<joint name="jB" type="hinge"', '<joint name="jB" type="ball"', "jB"),
        ('<joint name="jB" type="hinge" axis="0 1 0"/>', "<joint/>", "joint"),
        ("</worldbody>", f"{SECOND_ROOT}</worldbody>", "worldbody"),
        (CONNECT, '<joint joint1="jA" joint2="jB"/>', "joint"),
    ],
)  # fmt: skip
def test_what_the_adapters_refuse(tmp_path, old, new, element):
    text = write(tmp_path, CONNECT).read_text()
    path = tmp_path / "bad.xml"
    path.write_text(text.replace(old, new))
    for adapter in (PinocchioLoops, MujocoLoops):
        with pytest.raises(ModelFileError) as err:
            adapter(path)
        assert "bad.xml" in str(err.value) and element in str(err.value)
