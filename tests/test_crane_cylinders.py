"""models/mjcf/crane_cylinders.xml: the crane with its cylinders as bodies is the crane of
crane.urdf, its mounts are the equipment's, it is assembled at qpos = 0 and at home, and its
cylinders have the MTF's lengths (bgcrane.crane.cylinders) at every crane state."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import yourdfpy

import bgcrane
from bgcrane.crane import cylinder_bodies as cc
from bgcrane.crane.cylinders import cylinder_length
from bgcrane.io.equipment import load_equipment
from bgcrane.rigid.loops import LoopModel
from validate.engines.pinocchio_loops import PinocchioLoops

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: Positions [m]: the file and the URDF hold the same doubles, MuJoCo composes at most four
#: rotations of a ~20 m crane, so its round-off is a few ulps of 20 m (~1e-14); measured
#: residuals at qpos0 and home are <= 3.6e-15 m. 1e-12 is the project's geometry bound.
POS_TOL_M = 1e-12
#: Masses and inertias are copied as shortest round-trip doubles: equal to the last ulp.
REL_TOL = 1e-15
SEED = 20261224
CRANE_BODIES = ("column", "boom", "jib")


@pytest.fixture(scope="module")
def mj():
    model = mujoco.MjModel.from_xml_path(str(cc.crane_cylinders_path()))
    return model, mujoco.MjData(model)


@pytest.fixture(scope="module")
def urdf():
    return yourdfpy.URDF.load(
        str(bgcrane.model_path("crane")),
        build_scene_graph=True,
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )


def _site(model, data, name):
    return data.site(name).xpos.copy()


def test_committed_file_is_what_the_generator_writes(tmp_path):
    """The shipped file is the generator's output byte for byte (regenerate it with
    ``python -m bgcrane.crane.cylinder_bodies`` after editing crane.urdf, crane.xml or the
    equipment), so its numbers cannot drift from their one source."""
    assert cc.crane_cylinders_path().read_text(encoding="utf-8") == cc.mjcf_text()
    out = cc.write_mjcf(tmp_path / "x.xml")
    assert out.read_text(encoding="utf-8") == cc.mjcf_text()
    assert cc.main([str(tmp_path / "y.xml")]) == 0
    assert (tmp_path / "y.xml").read_text(encoding="utf-8") == cc.mjcf_text()


def test_crane_bodies_are_crane_urdfs(mj, urdf):
    """Each crane body has crane.urdf's mass, COM, inertia, joint axis and origin (read by
    yourdfpy, not by bgcrane's reader that the generator used), as MuJoCo compiled them."""
    model, _ = mj
    for name in CRANE_BODIES:
        link = urdf.link_map[name]
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        assert b >= 0
        assert model.body_mass[b] == pytest.approx(link.inertial.mass, rel=REL_TOL)
        np.testing.assert_allclose(model.body_ipos[b], link.inertial.origin[:3, 3], atol=1e-15)
        np.testing.assert_allclose(
            model.body_inertia[b], np.diag(link.inertial.inertia), rtol=REL_TOL
        )
        joint = next(j for j in urdf.robot.joints if j.child == name)
        jid = model.body_jntadr[b]
        assert model.joint(jid).name == joint.name
        np.testing.assert_allclose(model.jnt_axis[jid], joint.axis, atol=1e-15)
        np.testing.assert_allclose(model.body_pos[b], joint.origin[:3, 3], atol=1e-15)
        np.testing.assert_allclose(model.body_quat[b], [1, 0, 0, 0], atol=1e-15)
        if joint.limit is not None and joint.limit.lower is not None:
            np.testing.assert_array_equal(
                model.jnt_range[jid], [joint.limit.lower, joint.limit.upper]
            )


def test_mounts_and_cylinder_bodies_are_the_equipments(mj):
    """The mount sites, each connect's anchor and the barrel's and rod's masses, COMs and
    inertias are those of crane_equipment.toml; each motor drives its cylinder's slide with
    the equipment's force limit."""
    model, _ = mj
    eq = load_equipment()
    for cyl in eq.cylinders.values():
        for suffix, link, point in (
            ("base", cyl.base_link, cyl.base_point_m),
            ("rod", cyl.rod_link, cyl.rod_point_m),
        ):
            s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{cyl.name}_{suffix}")
            assert model.body(model.site_bodyid[s]).name == link
            np.testing.assert_array_equal(model.site_pos[s], point)
        e = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"{cyl.name}_pin")
        assert model.body(model.eq_obj1id[e]).name == cyl.rod_link
        assert model.body(model.eq_obj2id[e]).name == f"{cyl.name}_piston_rod"
        np.testing.assert_array_equal(model.eq_data[e, :3], cyl.rod_point_m)
        barrel = model.body(f"{cyl.name}_barrel")
        rod = model.body(f"{cyl.name}_piston_rod")
        assert model.body(barrel.parentid[0]).name == cyl.base_link
        np.testing.assert_array_equal(barrel.pos, cyl.base_point_m)
        assert barrel.mass[0] == cyl.barrel_mass_kg and rod.mass[0] == cyl.rod_mass_kg
        np.testing.assert_array_equal(barrel.ipos, [cyl.barrel_com_from_base_m, 0, 0])
        np.testing.assert_array_equal(rod.ipos, [-cyl.rod_com_from_rod_end_m, 0, 0])
        np.testing.assert_array_equal(barrel.inertia, cyl.barrel_inertia_kg_m2[[0, 1, 1]])
        np.testing.assert_array_equal(rod.inertia, cyl.rod_inertia_kg_m2[[0, 1, 1]])
        act = model.actuator(f"{cyl.name}_force")
        assert model.joint(act.trnid[0]).name == f"{cyl.name}_stroke"
        assert act.gear[0] == 1.0
        np.testing.assert_array_equal(act.ctrlrange, [-cyl.max_force_n, cyl.max_force_n])
    assert model.joint(model.actuator("slew_motor").trnid[0]).name == eq.slew_motor.joint


def test_joint_order_and_home(mj):
    """qpos order is the generator's joint_names (crane joints first, as in crane.urdf); the
    home key holds crane.xml's home crane pose (luff 0.6, knuckle -0.6 rad)."""
    model, _ = mj
    names = [model.joint(i).name for i in range(model.njnt)]
    assert names == cc.joint_names()
    assert names[:3] == list(bgcrane.load("crane").joint_names)
    np.testing.assert_array_equal(model.key("home").qpos[:3], [0.0, 0.6, -0.6])
    crane_home = mujoco.MjModel.from_xml_path(str(bgcrane.model_path("crane", "mjcf")))
    np.testing.assert_array_equal(model.key("home").qpos[:3], crane_home.key("home").qpos[:3])


@pytest.mark.parametrize("where", ["qpos0", "home"])
def test_loops_closed_in_mujoco_and_in_bgcrane(mj, where):
    """MuJoCo's equality violation (efc_pos of the connect rows) and bgcrane.rigid.loops' residual
    Φ(q) are ~0 at qpos = 0 (the file as written) and at the home keyframe."""
    model, data = mj
    qpos = np.zeros(model.nq) if where == "qpos0" else model.key("home").qpos
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    eq_rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq_rows.sum() == 3 * len(load_equipment().cylinders)
    assert np.abs(data.efc_pos[: data.nefc][eq_rows]).max() < POS_TOL_M
    lm = LoopModel.from_mjcf(cc.crane_cylinders_path())
    assert lm.joint_names == tuple(cc.joint_names())
    assert np.abs(lm.residual(qpos)).max() < POS_TOL_M


def test_home_closure_by_hand():
    """The home key's tilt and stroke of the boom cylinder from the triangle by hand: the base
    mount b = (1.2, 0.4) and the rod mount r(θ) = (0, 3) + R(θ)(3.8, -0.7) in the column's
    x-z plane (a rotation about -y raises x towards +z); tilt = angle(r(0.6) - b) -
    angle(r(0) - b), stroke = |r(0.6) - b| - |r(0) - b|."""

    def rod(theta):
        c, s = math.cos(theta), math.sin(theta)
        return np.array([3.8 * c + 0.7 * s, 3.0 + 3.8 * s - 0.7 * c])

    b = np.array([1.2, 0.4])
    d0, d1 = rod(0.0) - b, rod(0.6) - b
    tilt = math.atan2(d1[1], d1[0]) - math.atan2(d0[1], d0[0])
    stroke = np.linalg.norm(d1) - np.linalg.norm(d0)
    qpos = cc.tree_qpos([0.0, 0.6, -0.6])
    names = cc.joint_names()
    # atan2 and hypot of O(1) numbers: a few ulps (1e-15); 1e-12 the brief's bound.
    assert qpos[names.index("boom_cylinder_tilt")] == pytest.approx(tilt, abs=1e-12)
    assert qpos[names.index("boom_cylinder_stroke")] == pytest.approx(stroke, abs=1e-12)


def test_cylinder_lengths_are_the_mtfs(mj):
    """At random crane states (slew, luff, knuckle in their ranges) with the loops closed by
    tree_qpos, MuJoCo's barrel-pin-to-rod-pin distance equals bgcrane.crane.cylinders'
    cylinder_length of crane.urdf (the massless transformer's geometry), and each rod pin lies
    on its mount: the same mechanism."""
    model, data = mj
    crane = bgcrane.load("crane")
    eq = load_equipment()
    rng = np.random.default_rng(SEED)
    lo = np.array([-math.pi, -0.1, -2.3])
    hi = np.array([math.pi, 1.2, 0.2])
    for q in rng.uniform(lo, hi, size=(25, 3)):
        data.qpos[:] = cc.tree_qpos(q)
        mujoco.mj_kinematics(model, data)
        for cyl in eq.cylinders.values():
            pin = _site(model, data, f"{cyl.name}_rod_pin")
            length = np.linalg.norm(pin - _site(model, data, f"{cyl.name}_barrel_pin"))
            assert length == pytest.approx(float(cylinder_length(crane, cyl, q)), abs=POS_TOL_M)
            mount = _site(model, data, f"{cyl.name}_rod")
            assert np.abs(pin - mount).max() < POS_TOL_M


def test_mass_scale(tmp_path):
    """mass_scale multiplies every barrel's and rod's mass and inertia and nothing else; 0
    writes massless cylinders (MuJoCo refuses massless moving bodies, so that variant is for
    bgcrane's own models); a negative scale is refused."""
    path = cc.write_mjcf(tmp_path / "tenth.xml", mass_scale=0.1)
    model = mujoco.MjModel.from_xml_path(str(path))
    full = mujoco.MjModel.from_xml_path(str(cc.crane_cylinders_path()))
    for b in range(full.nbody):
        scale = 0.1 if "cylinder" in full.body(b).name else 1.0
        assert model.body_mass[b] == pytest.approx(scale * full.body_mass[b], rel=1e-15)
        np.testing.assert_allclose(model.body_inertia[b], scale * full.body_inertia[b], 1e-15)
    np.testing.assert_array_equal(model.key("home").qpos, full.key("home").qpos)
    assert 'mass="0"' in cc.mjcf_text(mass_scale=0.0)
    with pytest.raises(bgcrane.errors.InputError):
        cc.mjcf_text(mass_scale=-1.0)


def test_pinocchio_reads_the_same_loop_model():
    """Pinocchio's own MJCF parser (validate.engines.pinocchio_loops) reads the file into the
    tree and closures of bgcrane.rigid.loops: at random closed states M and h agree to 5e-16 and
    4e-16 relative (measured; bound 1e-12), Pinocchio's closure residual is ~0 (3.7e-15 m
    measured, POS_TOL_M) and its constraint Jacobian annihilates the null space of bgcrane's G
    (2.6e-14 m/rad measured against entries ~10; bound 1e-11)."""
    pin = PinocchioLoops(cc.crane_cylinders_path())
    lm = LoopModel.from_mjcf(cc.crane_cylinders_path())
    tree = cc.CylinderTree()
    assert pin.loaded().notes == ()
    rng = np.random.default_rng(SEED + 2)
    lo, hi = np.array([-math.pi, -0.1, -2.3]), np.array([math.pi, 1.2, 0.2])
    for q in rng.uniform(lo, hi, size=(6, 3)):
        x = tree.qpos(q)
        v = rng.uniform(-0.3, 0.3, lm.n)
        m = lm.model.mass_matrix(x)
        h = lm.model.nonlinear_effects(x, v)
        np.testing.assert_allclose(pin.mass_matrix(x), m, rtol=0, atol=1e-12 * np.abs(m).max())
        np.testing.assert_allclose(
            pin.nonlinear_effects(x, v), h, rtol=0, atol=1e-12 * np.abs(h).max()
        )
        assert np.abs(pin.constraint_residual(x)).max() < POS_TOL_M
        g = lm.jacobian(x)
        rank = np.linalg.matrix_rank(g)
        assert rank == 4  # 2 loops x 2 in-plane rows: the out-of-plane rows are redundant
        null = np.linalg.svd(g)[2][rank:].T
        assert np.abs(pin.constraint_jacobian(x) @ null).max() < 1e-11
