"""Floating base (issue 17): bgcrane's free-flyer model against Pinocchio's JointModelFreeFlyer
and MuJoCo's free joint, the conventions each side uses, and free flight."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import bgcrane
from bgcrane.rigid.floating import FloatingModel, quaternion_to_rotation
from validate.cli import main
from validate.results.tolerances import tolerance
from validate.stages.static_check import run_static_check

from .chains import random_chain_urdf

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROBOTS = Path(__file__).parent / "data" / "robots"
#: Every corpus robot on a free flyer: legged robots, a humanoid, arms, a two-armed robot.
FLOATING = tuple(sorted(p.stem for p in ROBOTS.glob("*.urdf")))


@pytest.mark.parametrize("name", FLOATING)
def test_static_checks_against_pinocchio_free_flyer(name):
    model = bgcrane.load(ROBOTS / f"{name}.urdf", floating=True)
    assert isinstance(model, FloatingModel)
    assert (model.nq, model.nv) == (model.chain.dof + 7, model.chain.dof + 6)
    checks = run_static_check(model, samples=40, seed=1)
    failed = [(c.name, c.error, c.tolerance) for c in checks if not c.passed]
    assert not failed
    names = {c.name.split("/", 1)[1] for c in checks}
    # Every quantity is compared, C included (a free flyer is never "M constant").
    assert "C (computeCoriolisMatrix) vs pinocchio" in names
    assert "Ṁ − 2C skew-symmetric" in names
    static = [c for c in checks if c.group == "static"]
    assert max(c.error for c in static) < 1e-10


BASE_INERTIAL = (
    '<link name="base"><inertial><origin xyz="0.01 -0.02 0.03"/><mass value="3.0"/>'
    '<inertia ixx="0.2" ixy="0.01" ixz="0" iyy="0.3" iyz="0.02" izz="0.25"/></inertial></link>'
)


def test_random_trees_float_like_pinocchio(tmp_path):
    rng = np.random.default_rng(7)
    for k in range(4):
        path = tmp_path / f"tree{k}.urdf"
        text = random_chain_urdf(rng, int(rng.integers(2, 7)), tree=True)[0]
        path.write_text(text.replace('<link name="base"/>', BASE_INERTIAL))
        checks = run_static_check(bgcrane.load(path, floating=True), samples=20, seed=k)
        assert len(checks) >= 10, [c.name for c in checks]  # not vacuous: every quantity
        assert all(c.passed for c in checks), [c.name for c in checks if not c.passed]


def test_integrate_and_conventions_match_pinocchio():
    import pinocchio as pin

    path = ROBOTS / "solo12.urdf"
    model = bgcrane.load(path, floating=True)
    pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    pd = pm.createData()
    q, v, _ = model.random_state(np.random.default_rng(3), 10)
    for k in range(10):
        # integrate is the SE(3) exponential of the local twist, not q + v dt.
        np.testing.assert_allclose(
            model.integrate(q[k], v[k], 0.7), pin.integrate(pm, q[k], 0.7 * v[k]), atol=1e-14
        )
        pin.forwardKinematics(pm, pd, q[k])
        np.testing.assert_allclose(
            quaternion_to_rotation(q[k, 3:7]), pd.oMi[1].rotation, atol=1e-15
        )
    # q + v dt is wrong for the root (a plain Euler step on the quaternion leaves the sphere).
    naive = q[0].copy()
    naive[:3] += 0.7 * v[0, :3]
    assert np.abs(naive[:3] - model.integrate(q[0], v[0], 0.7)[:3]).max() > 1e-2


def test_massless_root_with_a_joint_at_it_is_singular(tmp_path):
    """A massless root whose first joint turns a body about an axis through the root: that
    joint and the root's rotation move the same mass the same way, M is singular (Pinocchio's
    too): refused with the root named, not a NaN later."""
    rng = np.random.default_rng(7)
    path = tmp_path / "massless_root.urdf"
    path.write_text(random_chain_urdf(rng, int(rng.integers(2, 7)), tree=True)[0])
    with pytest.raises(bgcrane.ModelStructureError, match=r"link 'base'.*singular.*massless"):
        bgcrane.load(path, floating=True)


def test_bad_configurations_are_named():
    model = bgcrane.load(ROBOTS / "solo12.urdf", floating=True)
    q = model.neutral()
    q[3:7] = (0.0, 0.0, 0.0, 1.1)
    with pytest.raises(bgcrane.InputError, match=r"q\[3:7\].*unit quaternion"):
        model.mass_matrix(q)
    with pytest.raises(bgcrane.InputError, match="nq = 19"):
        model.mass_matrix(np.zeros(18))
    with pytest.raises(bgcrane.InputError, match="nv = 18"):
        model.coriolis_matrix(model.neutral(), np.zeros(19))


def test_free_body_gravity_and_momentum_by_hand(tmp_path):
    """One rigid body on a 1-joint stub: the root rows of g are the weight in local axes, and
    a free fall accelerates the COM at g, whatever the orientation (no engine involved)."""
    model = bgcrane.load(ROBOTS / "double_pendulum.urdf", floating=True)
    mass = model._masses.sum()
    q, v, _ = model.random_state(np.random.default_rng(5), 8)
    rot = quaternion_to_rotation(q[:, 3:7])
    g = model.gravity_torque(q)
    np.testing.assert_allclose(
        g[:, :3], -mass * np.einsum("bji,j->bi", rot, model.gravity_m_s2), rtol=1e-13
    )
    # COM acceleration of the forward dynamics with no effort: c̈ = J_com a + J̇ v = g, taken
    # by a central difference of the COM velocity along the exact flow (h² truncation).
    a = model.forward_dynamics(q, v, np.zeros_like(v))
    h = 1e-4

    def com_velocity(qq, vv):
        return model.spatial_momentum(qq, vv)[..., :3] / mass

    plus = com_velocity(model.integrate(q, v, h) + 0.0, v + h * a)
    minus = com_velocity(model.integrate(q, v, -h), v - h * a)
    # integrate holds v constant over the step; the O(h²) error of that is below 1e-6 here.
    accel = (plus - minus) / (2 * h)
    np.testing.assert_allclose(accel, np.broadcast_to(model.gravity_m_s2, accel.shape), atol=1e-5)


def test_free_joint_probe_finds_mujocos_conventions():
    from validate.engines.probes import probe_free_joint

    conv = probe_free_joint()
    # The documented MuJoCo convention; the probe measures it, this pins what the code meets.
    assert (conv["quaternion"], conv["linear"], conv["angular"], conv["point"]) == (
        "wxyz", "world", "local", "body origin",
    )  # fmt: skip


@pytest.fixture(scope="module")
def solo_mujoco(tmp_path_factory):
    from validate.engines.urdf_mujoco import derive

    out = tmp_path_factory.mktemp("solo") / "solo12.mujoco.urdf"
    info = derive(ROBOTS / "solo12.urdf", out, floating=True)
    assert any("floating joint 'root_joint'" in c for c in info["changes"])
    return bgcrane.load(ROBOTS / "solo12.urdf", floating=True), str(out)


def test_mujoco_free_joint_geometry(solo_mujoco):
    from validate.stages.floating import floating_geometry_checks

    model, mjcf = solo_mujoco
    checks, _rows, layout = floating_geometry_checks(model, mjcf, samples=10, seed=2)
    assert all(c.passed for c in checks), [(c.name, c.error) for c in checks if not c.passed]
    assert len(checks) == 6
    # Round-off: 8.2e-15 at most measured (the root's inertia), ×100.
    assert max(c.error for c in checks) < 1e-12
    # The round trip of the conversions.
    q, v, _ = model.random_state(np.random.default_rng(0), 3)
    for k in range(3):
        qq, vv = layout.from_mujoco(*layout.to_mujoco(q[k], v[k]))
        np.testing.assert_allclose(qq, q[k], atol=1e-15)
        np.testing.assert_allclose(vv, v[k], atol=1e-14)


def test_without_the_axes_rotation_term_accelerations_differ(solo_mujoco):
    """The trap the report names: MuJoCo's qacc of the free joint is T a + Ṫ v; T a alone is
    off by R (ω × v), far beyond the tolerance."""
    import mujoco

    from validate.engines.mujoco_free_joint import FreeJointLayout

    model, mjcf = solo_mujoco
    m = mujoco.MjModel.from_xml_path(mjcf)
    d = mujoco.MjData(m)
    layout = FreeJointLayout(model, m, mjcf)
    q, v, tau = model.random_state(np.random.default_rng(4), 1)
    d.qpos[:], d.qvel[:] = layout.to_mujoco(q[0], v[0])
    t = layout.transform(quaternion_to_rotation(q[0, 3:7]))
    d.qfrc_applied[layout.dof_index] = t @ tau[0]
    mujoco.mj_forward(m, d)
    a = t @ model.forward_dynamics(q[0], v[0], tau[0])
    mj = d.qacc[layout.dof_index]
    scale = np.abs(mj).max()
    with_term = np.abs(a + layout.tdot_v(q[0], v[0]) - mj).max() / scale
    without = np.abs(a - mj).max() / scale
    assert with_term < tolerance("static").value
    assert without > 1e4 * tolerance("static").value  # the root's rows, off by R (ω × v)
    assert np.abs((mj - a)[3:]).max() / scale < tolerance("static").value  # only there


#: Measured on solo12, 0.25 s at RK4 1e-3 s, seed 0 (both engine ranges): native vs MuJoCo
#: 9.7e-15 (rad and m); momentum drift 7.1e-15 native, 5.1e-15 MuJoCo; COM against the
#: ballistic parabola 4.7e-13 native (RK4's truncation in local-axes velocities, relative to
#: ½ g T² = 0.31 m), 1.3e-15 MuJoCo. Bounds: ×100 of round-off, ×10 of truncation.
FLIGHT_TRAJECTORY, FLIGHT_MOMENTUM = 1e-12, 7.1e-13
FALL_COM = {"native": 4.7e-12, "mujoco": 1.3e-13}


def test_free_flight_conserves_momentum_and_falls_at_g(solo_mujoco):
    from validate.stages.floating import free_flight

    model, mjcf = solo_mujoco
    mass = model._masses.sum()
    flight = free_flight(model, mjcf, gravity=False, duration_s=0.25, dt_s=1e-3, seed=0)
    for side in ("native", "mujoco"):
        h = model.spatial_momentum(flight[side]["q"], flight[side]["v"])
        drift = np.abs(h - h[0]).max() / np.abs(h[0]).max()
        assert drift < FLIGHT_MOMENTUM, side
        assert np.abs(h[0]).max() > 0.1  # something to conserve
    assert np.abs(flight["native"]["q"] - flight["mujoco"]["q"]).max() < FLIGHT_TRAJECTORY
    fall = free_flight(model, mjcf, gravity=True, duration_s=0.25, dt_s=1e-3, seed=0)
    t = fall["t"][:, None]
    for side in ("native", "mujoco"):
        q, v = fall[side]["q"], fall[side]["v"]
        c = model.center_of_mass(q)
        c_dot0 = model.spatial_momentum(q[0], v[0])[:3] / mass
        ballistic = c[0] + c_dot0 * t + 0.5 * model.gravity_m_s2 * t**2
        assert np.abs(c - ballistic).max() / (0.5 * 9.81 * 0.25**2) < FALL_COM[side], side
    # A rollout that forgot gravity would miss the parabola by O(1).
    assert np.abs(flight["native"]["q"][-1, 2] - fall["native"]["q"][-1, 2]) > 0.2


def test_validate_floating_solo12_exits_0(tmp_path, capsys):
    out = tmp_path / "rep.json"
    rc = main(["--urdf", str(ROBOTS / "solo12.urdf"), "--floating", "--duration", "0.2",
               "--no-report", "--no-audit", "--quiet", "--json", str(out)])  # fmt: skip
    assert rc == 0, capsys.readouterr().out
    doc = json.loads(out.read_text())
    entry = doc["models"][0]
    assert entry["free_joint"]["quaternion"] == "wxyz"
    assert [f["name"] for f in entry["free_flights"]] == ["free_flight", "free_fall"]
    assert "floating joint 'root_joint'" in " ".join(entry["mjcf_derived"]["changes"])
    groups = {c["group"] for c in entry["checks"]}
    assert {"static", "geometry", "rollout"} <= groups


def test_floating_needs_a_urdf(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--model", "crane", "--floating"])
    assert exc.value.code == 2
    assert "--floating goes with --urdf" in capsys.readouterr().err


def test_a_root_named_world_flies_under_another_name_in_mujoco(tmp_path):
    """UR5's URDF roots at a link 'world' (fixed to base_link), which MuJoCo's import welds to
    its world body: the derived copy renames it, says so, and the free joint still carries
    the whole robot (geometry to round-off)."""
    from validate.engines.urdf_mujoco import derive
    from validate.stages.floating import floating_geometry_checks

    path = ROBOTS / "ur5_robot.urdf"
    model = bgcrane.load(path, floating=True)
    assert model.chain.base_link == "world"
    out = tmp_path / "ur5.mujoco.urdf"
    info = derive(path, out, floating=True)
    assert any("'world' renamed 'world_root'" in c for c in info["changes"])
    checks, _, _ = floating_geometry_checks(model, str(out), samples=5)
    assert len(checks) == 6  # as on solo12: the same six comparisons, not none
    assert all(c.passed for c in checks), [(c.name, c.error) for c in checks if not c.passed]


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_a_floating_or_planar_joint_inside_the_tree_is_refused_with_floating(
    tmp_path, capsys, jtype
):
    """--floating flies the root; a floating or planar joint below it is still refused, on
    one line naming the joint, exit 2."""
    text = (ROBOTS / "double_pendulum.urdf").read_text()
    path = tmp_path / "bad.urdf"
    path.write_text(text.replace('type="revolute"', f'type="{jtype}"', 1))
    rc = main(["--urdf", str(path), "--floating", "--no-report", "--no-audit", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "joint '" in err and jtype in err and "bad.urdf" in err
