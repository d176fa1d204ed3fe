"""The MJCF files describe the same machines as the URDF files and the equipment TOML."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import yourdfpy

import bgcrane
from bgcrane.io.equipment import load_equipment
from validate.engines import mujoco_backend as mb

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

MODELS = ("pendulum", "arm", "crane")
#: Relative tolerance of the geometry comparisons: both files hold the same doubles and MuJoCo
#: only composes a few rotations, so the error is a few ulps of the largest entry (1e-16 x a few);
#: 1e-12 is the issue's bound and leaves room for the ~10 products of a 3-joint chain.
REL_TOL = 1e-12
SEED = 20261203


def _urdf(name):
    return yourdfpy.URDF.load(
        str(bgcrane.model_path(name)),
        build_scene_graph=True,
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )


def _random_q(name, rng, count=5):
    chain = bgcrane.load(name).chain
    lo = np.array([-math.pi if j.lower is None else j.lower for j in chain.joints])
    hi = np.array([math.pi if j.upper is None else j.upper for j in chain.joints])
    return chain.joint_names, rng.uniform(lo, hi, size=(count, chain.dof))


@pytest.fixture(scope="module", params=MODELS)
def pair(request):
    name = request.param
    model = mb.load_model(name)
    return name, model, mujoco.MjData(model), _urdf(name)


def test_masses_equal(pair):
    """Every URDF link with an inertial has an MJCF body of the same name and mass [kg]."""
    name, model, _, urdf = pair
    for link in urdf.robot.links:
        if link.inertial is None:
            continue
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link.name)
        assert b >= 0, f"{name}: MJCF lacks body {link.name}"
        assert model.body_mass[b] == pytest.approx(link.inertial.mass, rel=REL_TOL, abs=0)


def test_world_inertias_and_joints_equal(pair):
    """At random configurations, each body's world COM [m] and world inertia about its COM
    [kg m^2], and each joint's world axis and anchor [m], are the same in MuJoCo as in the URDF
    (yourdfpy's forward kinematics, independent of bgcrane's)."""
    name, model, data, urdf = pair
    joint_names, qs = _random_q(name, np.random.default_rng(SEED))
    for q in qs:
        urdf.update_cfg(dict(zip(joint_names, q, strict=True)))
        data.qpos[:] = model.qpos0
        for jn, val in zip(joint_names, q, strict=True):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jn)
            data.qpos[model.jnt_qposadr[j]] = val
        mujoco.mj_kinematics(model, data)
        for link in urdf.robot.links:
            if link.inertial is None:
                continue
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link.name)
            pose = urdf.get_transform(link.name, urdf.base_link) @ link.inertial.origin
            rot = pose[:3, :3]
            i_urdf = rot @ link.inertial.inertia @ rot.T
            ximat = data.ximat[b].reshape(3, 3)
            i_mj = ximat @ np.diag(model.body_inertia[b]) @ ximat.T
            scale = np.abs(i_urdf).max()
            np.testing.assert_allclose(data.xipos[b], pose[:3, 3], rtol=0, atol=REL_TOL * 30)
            np.testing.assert_allclose(i_mj, i_urdf, rtol=0, atol=REL_TOL * scale)
        for jn in joint_names:
            joint = urdf.joint_map[jn]
            pose = urdf.get_transform(joint.child, urdf.base_link)
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jn)
            np.testing.assert_allclose(
                data.xaxis[j], pose[:3, :3] @ joint.axis, rtol=0, atol=REL_TOL
            )
            np.testing.assert_allclose(data.xanchor[j], pose[:3, 3], rtol=0, atol=REL_TOL * 30)


def test_mass_matrix_equals_native(pair):
    """mj_fullM on the joint coordinates equals bgcrane's M(q) at random configurations, to
    1e-12 of the largest entry; for the crane the payload block is m I and is decoupled."""
    name, model, _, _ = pair
    native = bgcrane.load(name)
    sys = mb.MujocoSystem.from_model(model)
    _, qs = _random_q(name, np.random.default_rng(SEED + 1))
    n = native.dof
    for q in qs:
        x = np.concatenate([q, [3.0, -2.0, 1.0]]) if sys.n > n else q
        mj = sys.mass_matrix(x)
        m_native = native.mass_matrix(q)
        np.testing.assert_allclose(
            mj[:n, :n], m_native, rtol=0, atol=REL_TOL * np.abs(m_native).max()
        )
        if sys.n > n:
            mass = load_equipment().payload.mass_kg
            np.testing.assert_array_equal(mj[n:, n:], mass * np.eye(3))
            np.testing.assert_array_equal(mj[:n, n:], 0.0)


def test_crane_equipment_mirrors_toml():
    """The crane MJCF's wire (k = EA/l, c_d = 0.25·2√(mk), dead band 0..l), payload (mass,
    solid-sphere inertia, radius), cylinder mounts and actuator limits equal the TOML's."""
    model = mb.load_model("crane")
    eq = load_equipment()

    def idx(kind, name):
        i = mujoco.mj_name2id(model, kind, name)
        assert i >= 0, name
        return i

    w = idx(mujoco.mjtObj.mjOBJ_TENDON, "wire")
    assert model.tendon_stiffness[w] == pytest.approx(eq.wire.stiffness_n_m, rel=REL_TOL)
    assert model.tendon_damping[w] == pytest.approx(eq.wire_damping_n_s_m, rel=REL_TOL)
    np.testing.assert_array_equal(model.tendon_lengthspring[w], [0.0, eq.wire.unstretched_length_m])
    p = idx(mujoco.mjtObj.mjOBJ_BODY, "payload")
    assert model.body_mass[p] == eq.payload.mass_kg
    np.testing.assert_allclose(model.body_inertia[p], eq.payload.inertia_kg_m2, rtol=REL_TOL)
    g = idx(mujoco.mjtObj.mjOBJ_GEOM, "payload")
    assert model.geom_size[g][0] == eq.payload.radius_m
    for cyl in eq.cylinders.values():
        for site, point in (
            (f"{cyl.name}_base", cyl.base_point_m),
            (f"{cyl.name}_rod", cyl.rod_point_m),
        ):
            np.testing.assert_array_equal(
                model.site_pos[idx(mujoco.mjtObj.mjOBJ_SITE, site)], point
            )
        a = idx(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{cyl.name}_force")
        np.testing.assert_array_equal(
            model.actuator_ctrlrange[a], [-cyl.max_force_n, cyl.max_force_n]
        )
    a = idx(mujoco.mjtObj.mjOBJ_ACTUATOR, "slew_motor")
    lim = eq.slew_motor.max_torque_n_m
    np.testing.assert_array_equal(model.actuator_ctrlrange[a], [-lim, lim])
    tip = idx(mujoco.mjtObj.mjOBJ_SITE, "jib_tip")
    np.testing.assert_array_equal(model.site_pos[tip], [10.0, 0.0, 0.0])


@pytest.mark.parametrize("name", MODELS)
def test_compiles_and_simulates_home_without_warning(name):
    """Each MJCF has a ``home`` keyframe, compiles with contacts off and zero joint damping,
    armature and friction loss, and simulates 1 s from home (RK4 and Euler) with no warning.
    The crane's home leaves the payload at rest: the wire tension equals its weight (rel 1e-9,
    the rounding of the keyframe's payload height times k)."""
    model = mb.load_model(name)
    assert model.nkey == 1 and mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, 0) == "home"
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    np.testing.assert_array_equal(model.dof_damping, 0.0)
    np.testing.assert_array_equal(model.dof_armature, 0.0)
    np.testing.assert_array_equal(model.dof_frictionloss, 0.0)
    for integrator in (mujoco.mjtIntegrator.mjINT_RK4, mujoco.mjtIntegrator.mjINT_EULER):
        model.opt.integrator = integrator
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)
        if name == "crane":
            w = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "wire")
            eq = load_equipment()
            tension = data.qfrc_passive[model.jnt_dofadr[-1] + 2]  # upward on the ball
            assert tension == pytest.approx(eq.payload.mass_kg * 9.81, rel=1e-9)
            assert data.ten_length[w] > eq.wire.unstretched_length_m
        for _ in range(1000):
            mujoco.mj_step(model, data)
        assert mb.warning_counts(data) == {}
        assert np.all(np.isfinite(data.qpos))
