"""Engine behaviours the harness relies on that no other test pins down (docs/engines.md).

Each test states one fact of the installed engine. If a new release changes it, the test
fails here, with the fact in its name, before any comparison quietly means something else.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import bgcrane
from validate.engines import mujoco_backend

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


def test_mujoco_energy_after_mj_step_belongs_to_an_earlier_stage():
    """mjData.energy after mj_step is not the energy of the new state: mj_forward on the new
    state changes it (the pendulum swinging, RK4, one step of 1 ms). The harness therefore
    computes every energy after mj_forward (validate.engines.mujoco_backend.simulate)."""
    import mujoco

    model = mujoco_backend.load_model("pendulum")
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    data = mujoco.MjData(model)
    data.qpos[0], data.qvel[0] = 1.0, 0.5
    mujoco.mj_forward(model, data)
    mujoco.mj_step(model, data)
    after_step = data.energy.copy()
    mujoco.mj_forward(model, data)
    # Off by far more than round-off (~1e-15 of the ~24 J): seen 2.8e-9 J.
    assert np.max(np.abs(data.energy - after_step)) > 1e-12 * np.sum(np.abs(data.energy))


def test_pinocchio_crba_is_fully_symmetric():
    """pin.crba fills the whole mass matrix (Pinocchio >= 4; older releases filled the upper
    triangle only), so the harness compares it without symmetrising it first."""
    model = pin.buildModelFromUrdf(str(bgcrane.model_path("arm")))
    data = model.createData()
    assert model.nq == model.nv == 2
    m = pin.crba(model, data, np.array([0.5, -1.0]))
    assert np.max(np.abs(m - m.T)) == 0.0
    assert abs(m[1, 0]) > 1e-3  # the lower triangle is filled, not zero


def test_pinocchio_continuous_joint_has_cos_sin_coordinates(tmp_path):
    """A URDF continuous joint is nq = 2 (cos θ, sin θ), nv = 1 in Pinocchio: the harness
    builds that pair from bgcrane's angle (validate.engines.pinocchio_backend)."""
    urdf = tmp_path / "c.urdf"
    inertial = (
        '<inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'
    )
    urdf.write_text(
        '<robot name="c"><link name="a"/>'
        f'<link name="b">{inertial}</link>'
        '<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/></joint></robot>'
    )
    model = pin.buildModelFromUrdf(str(urdf))
    assert (model.nq, model.nv) == (2, 1)
    q = pin.integrate(model, pin.neutral(model), np.array([0.7]))
    np.testing.assert_allclose(q, [np.cos(0.7), np.sin(0.7)], rtol=0, atol=1e-15)


def test_pinocchio_aba_takes_q_v_tau():
    """pin.aba(model, data, q, v, τ) inverts pin.rnea(model, data, q, v, a)."""
    model = pin.buildModelFromUrdf(str(bgcrane.model_path("arm")))
    data = model.createData()
    q, v, tau = np.array([0.5, -1.0]), np.array([-0.2, 0.3]), np.array([3.0, -1.0])
    a = pin.aba(model, data, q, v, tau).copy()
    np.testing.assert_allclose(pin.rnea(model, data, q, v, a), tau, rtol=1e-12)


def test_mujoco_actuator_moment_is_sparse():
    """data.actuator_moment holds only the non-zeros (moment_rownnz, moment_rowadr,
    moment_colind): read through validate.engines.mujoco_backend.actuator_moment_dense, the boom
    cylinder acts on the luff joint alone."""
    import mujoco

    model = mujoco_backend.load_model("crane")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    dense = mujoco_backend.actuator_moment_dense(model, data)
    assert dense.shape == (model.nu, model.nv)
    assert int(data.moment_rownnz.sum()) < model.nu * model.nv
    boom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "boom_cylinder_force")
    luff = int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "luff")])
    assert np.flatnonzero(dense[boom]).tolist() == [luff]


@pytest.mark.parametrize("passive", ["spring", "damper"])
def test_mujoco_splits_the_cable_force_into_spring_and_damper(passive):
    """MuJoCo reports a tendon's spring part in qfrc_spring and the rest in qfrc_damper, with
    qfrc_passive their sum: the harness's dissipation power is −qfrc_damperᵀ qvel."""
    import mujoco

    model = mujoco_backend.load_model("crane")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qvel[-4] = 0.3  # the payload moving down: the wire lengthens
    mujoco.mj_forward(model, data)
    total = data.qfrc_spring + data.qfrc_damper
    np.testing.assert_allclose(data.qfrc_passive, total, rtol=0, atol=1e-9)
    assert np.max(np.abs(getattr(data, f"qfrc_{passive}"))) > 1e3
