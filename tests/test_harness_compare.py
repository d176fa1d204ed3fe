"""The harness's own reads and comparisons, each against a case worked out by hand (issue 36,
item 6: a harness that compares wrongly is as bad as a model that is wrong): the error measure,
the angle → (cos θ, sin θ) conversion for Pinocchio's continuous joints, and the energies read
from MuJoCo (against the rod's textbook energies and MuJoCo's own ``mjData.energy``)."""

from __future__ import annotations

import numpy as np
import pytest

from validate.engines.mujoco_backend import MujocoSystem, load_model
from validate.engines.pinocchio_backend import PinocchioModel
from validate.stages.static_check import relative_errors

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

G = 9.81  # the gravity both engines use (Pinocchio's default; the MJCF files say 9.81)


def test_relative_errors_see_a_sign_flip():
    """A native value of the right size and the wrong sign is an error of twice its size: the
    harness compares the values, not their magnitudes (a Coriolis term, a torque or an
    axis with the wrong sign must fail)."""
    ref = np.array([[1.0, -4.0], [2.0, 0.5]])
    nat = np.array([[1.0, 4.0], [-2.0, 0.5]])
    err, per = relative_errors(nat, ref)
    # by hand: |4 − (−4)| / 4 = 2 and |−2 − 2| / 4 = 1 (exact in binary)
    assert err == 2.0
    np.testing.assert_array_equal(per, [2.0, 1.0])
    err, _ = relative_errors(ref, ref)
    assert err == 0.0


def _rod_urdf(path, joint_type: str) -> None:
    """A uniform rod m = 2 kg, l = 1 m hinged at the origin about +y, hanging down at θ = 0
    (the COM 0.5 m below the hinge, I_yy about the COM m l²/12 = 1/6 kg m²), a tip frame at
    its end."""
    path.write_text(
        '<robot name="rod"><link name="base"/>'
        '<link name="rod"><inertial><origin xyz="0 0 -0.5"/><mass value="2"/>'
        '<inertia ixx="0.16666666666666666" ixy="0" ixz="0" iyy="0.16666666666666666" '
        'iyz="0" izz="0.0001"/></inertial></link><link name="tip"/>'
        f'<joint name="hinge" type="{joint_type}"><parent link="base"/><child link="rod"/>'
        '<axis xyz="0 1 0"/><limit lower="-7" upper="7" effort="1" velocity="1"/></joint>'
        '<joint name="tip_joint" type="fixed"><parent link="rod"/><child link="tip"/>'
        '<origin xyz="0 0 -1"/></joint></robot>'
    )


@pytest.mark.parametrize("joint_type", ["continuous", "revolute"])
def test_pinocchio_sees_the_angle_it_is_given(tmp_path, joint_type):
    """Pinocchio's rod at θ = 0.7 rad (its continuous joint has (cos θ, sin θ) for θ): the
    gravity torque m g (l/2) sin θ, the tip at l (−sin θ, 0, −cos θ) (a rotation by θ about
    +y), the mass matrix m l²/3; the same for a revolute joint (one coordinate, θ itself)."""
    path = tmp_path / "rod.urdf"
    _rod_urdf(path, joint_type)
    ref = PinocchioModel(path, ("hinge",))
    assert ref.model.nq == (2 if joint_type == "continuous" else 1)
    for theta in (0.7, -2.3):
        q = np.array([theta])
        # Measured against these hand values: equal to the last bit here (0); 1e-14 bounds the
        # round-off of other angles.
        assert ref.gravity_torque(q)[0] == pytest.approx(2.0 * G * 0.5 * np.sin(theta), rel=1e-14)
        np.testing.assert_allclose(
            ref.frame_position(q, "tip"), [-np.sin(theta), 0.0, -np.cos(theta)], atol=1e-15
        )
        assert ref.mass_matrix(q)[0, 0] == pytest.approx(2.0 / 3.0, rel=1e-14)
        # and batched: the same conversion per row
        both = ref.gravity_torque(np.array([[theta], [0.0]]))
        np.testing.assert_allclose(both[:, 0], [2.0 * G * 0.5 * np.sin(theta), 0.0], atol=1e-14)


def test_mujoco_energies_of_the_rod_are_the_textbook_ones():
    """The shipped pendulum (the same rod hinged 1.5 m up): T = ½ (m l²/3) θ̇² and
    V = m g (1.5 − (l/2) cos θ) read from MuJoCo, and MuJoCo's own mjData.energy agrees (the
    rod's base is the world: no static body adds a constant)."""
    sys = MujocoSystem.from_model(load_model("pendulum"))
    for theta, rate in ((0.7, 1.3), (-2.3, -0.4), (3.0, 2.0)):
        sys.set_state(np.array([theta]), np.array([rate]))
        e = sys.energies()
        kinetic = 0.5 * (2.0 / 3.0) * rate**2
        potential = 2.0 * G * (1.5 - 0.5 * np.cos(theta))
        # Measured: 4.4e-16 (T) and 2.2e-16 (V) relative, mjData.energy equal; 1e-14 bounds them.
        assert e["kinetic"] == pytest.approx(kinetic, rel=1e-14)
        assert e["gravity"] == pytest.approx(potential, rel=1e-14)
        assert e["tendon"] == 0.0
        assert e["total"] == pytest.approx(kinetic + potential, rel=1e-14)
        assert e["mujoco_total"] == pytest.approx(e["total"], rel=1e-14)


def test_mujoco_energies_of_the_crane_are_mujocos_own():
    """The crane with its payload on the wire, at states with the wire slack and stretched and
    everything moving: the harness's T, V_gravity and V_wire from MuJoCo's quantities equal
    MuJoCo's own mjData.energy (kinetic exactly its energy[1]; the potential up to one
    constant, the welded pedestal's weight, which Pinocchio's fixed base leaves out)."""
    sys = MujocoSystem.from_model(load_model("crane"))
    m = sys.model
    import mujoco

    mujoco.mj_resetDataKeyframe(m, sys.data, 0)
    mujoco.mj_forward(m, sys.data)
    q0, _ = sys.get_state()
    rng = np.random.default_rng(0)
    offsets, stretches, size = [], [], 0.0
    for k in range(8):
        q = q0 + np.concatenate([rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.3, 0.3, 3)])
        v = rng.uniform(-0.5, 0.5, sys.n)
        sys.set_state(q, v)
        e = sys.energies()
        # Measured 2.2e-16 relative (the same ½ vᵀ M v both ways).
        assert e["kinetic"] == pytest.approx(float(sys.data.energy[1]), rel=1e-13), k
        assert e["kinetic"] > 1e3
        offsets.append(e["mujoco_total"] - e["total"])
        stretches.append(e["tendon"])
        size = max(size, abs(e["total"]) + e["kinetic"])
    # Both the slack wire (no spring energy) and the stretched one were seen.
    assert min(stretches) == 0.0 and max(stretches) > 1e3
    # The constant: measured to vary by 2.9e-16 of |E|; 1e-13 bounds it.
    assert np.ptp(offsets) <= 1e-13 * size
    pedestal = [
        b for b in range(1, m.nbody) if m.body_weldid[b] == 0 and m.body_mass[b] > 0.0
    ]  # the welded bodies with mass, whose weight is the constant
    weight = sum(m.body_mass[b] * G * sys.data.xipos[b, 2] for b in pedestal)
    assert offsets[0] == pytest.approx(weight, rel=1e-12)
