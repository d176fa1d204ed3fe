"""Dynamics on a moving base (a vessel deck): native Newton-Euler in the root frame against
Pinocchio's free-flyer root with the root's motion prescribed, and physics it must obey."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bgcrane
from bgcrane.errors import InputError
from validate.engines.pinocchio_backend import FloatingPinocchioModel
from validate.results.tolerances import tolerance

from .chains import random_chain_urdf
from .conftest import SHIPPED

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: The shipped bound of the moving-base comparison (validate/results/tolerances.py, "moving_base").
BOUND = tolerance("moving_base").shipped


def _bases(rng, n: int) -> bgcrane.BaseState:
    """Random root motions: any orientation, metres-per-second velocities, rad/s rates and
    accelerations of a ship in a storm or worse (so every term is exercised)."""
    return bgcrane.BaseState(
        rng.normal(size=(n, 3)) * 10.0,
        Rotation.random(n, random_state=int(rng.integers(1 << 31))).as_matrix(),
        rng.normal(size=(n, 3)),
        rng.normal(size=(n, 3)) * 0.3,
        rng.normal(size=(n, 3)) * 2.0,
        rng.normal(size=(n, 3)) * 0.5,
    )


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _compare(model, rng, n=60):
    ref = FloatingPinocchioModel(model.urdf_path, model.joint_names)
    q, v, tau = model.random_state(rng, n)
    a = rng.normal(size=q.shape)
    base = _bases(rng, n)
    inv = _rel(model.inverse_dynamics(q, v, a, base=base), ref.inverse_dynamics(q, v, a, base))
    fwd = _rel(model.forward_dynamics(q, v, tau, base=base), ref.forward_dynamics(q, v, tau, base))
    return inv, fwd


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_models_on_a_moving_base_match_pinocchio(native_models, name):
    """Inverse and forward dynamics of each shipped model with its root moving (position,
    any rotation, linear and angular velocity and acceleration), at 60 random joint and base
    states, equal Pinocchio's free-flyer rnea / crba with the root's motion prescribed,
    within the shipped bound (100 x the measured 2.6e-15)."""
    inv, fwd = _compare(native_models[name], np.random.default_rng(7))
    assert inv <= BOUND and fwd <= BOUND, (inv, fwd)


@pytest.mark.parametrize("dof", range(1, 8))
def test_random_chains_on_a_moving_base_match_pinocchio(tmp_path, dof):
    """The same on random chains (every joint type, fixed links, full inertias), 1-7 DOF;
    general bound (a user's chain)."""
    rng = np.random.default_rng(500 + dof)
    text, tip = random_chain_urdf(rng, dof)
    path = tmp_path / "chain.urdf"
    path.write_text(text)
    inv, fwd = _compare(bgcrane.load(path, tip_frame=tip), rng, n=20)
    assert inv <= tolerance("moving_base").value and fwd <= tolerance("moving_base").value


def test_base_at_rest_is_the_fixed_base(native_models, rng):
    """BaseState.fixed() gives today's fixed-base dynamics (Newton-Euler against the
    Lagrange form M q̈ + C q̇ + g: two different algorithms, round-off apart)."""
    for m in native_models.values():
        q, v, tau = m.random_state(rng, 50)
        a = rng.normal(size=q.shape)
        fixed = bgcrane.BaseState.fixed()
        assert _rel(m.inverse_dynamics(q, v, a, base=fixed), m.inverse_dynamics(q, v, a)) < BOUND
        assert (
            _rel(m.forward_dynamics(q, v, tau, base=fixed), m.forward_dynamics(q, v, tau)) < BOUND
        )


def test_uniform_motion_changes_nothing_and_acceleration_is_gravity(native_models, rng):
    """Galileo: a root in uniform translation (any velocity, no rotation) has the fixed-base
    dynamics. Einstein: a root accelerating by a (no rotation) is the fixed base with gravity
    g − a, which the Lagrange form computes with the model's gravity replaced."""
    m = native_models["crane"]
    q, v, tau = m.random_state(rng, 40)
    z = np.zeros(3)
    moving = bgcrane.BaseState(z + 5.0, np.eye(3), np.array([3.0, -2.0, 1.0]), z, z, z)
    assert _rel(m.forward_dynamics(q, v, tau, base=moving), m.forward_dynamics(q, v, tau)) < BOUND
    a = np.array([0.5, -1.0, 2.0])
    heaving = bgcrane.BaseState(z, np.eye(3), z, z, a, z)
    shifted = bgcrane.load("crane")
    shifted.gravity_m_s2 = m.gravity_m_s2 - a
    got = m.forward_dynamics(q, v, tau, base=heaving)
    assert _rel(got, shifted.forward_dynamics(q, v, tau)) < BOUND
    assert _rel(got, m.forward_dynamics(q, v, tau)) > 1e-3  # and it did change the motion


def test_a_rolling_deck_adds_the_moving_frames_terms(native_models, rng):
    """A rolling root (ω about x, and ω̇) is not a gravity offset: the bias differs from the
    fixed base with gravity rotated into the root frame by O(ω²) and O(ω̇) terms."""
    m = native_models["crane"]
    q, v, _ = m.random_state(rng, 20)
    rot = Rotation.from_rotvec([0.1, 0.0, 0.0]).as_matrix()
    z = np.zeros(3)
    still = bgcrane.BaseState(z, rot, z, z, z, z)
    rolling = bgcrane.BaseState(z, rot, z, np.array([0.2, 0.0, 0.0]), z, np.array([0.3, 0, 0]))
    b_still, b_roll = m.base_bias(q, v, still), m.base_bias(q, v, rolling)
    assert _rel(b_roll, b_still) > 1e-3


@pytest.mark.parametrize(
    "field,value",
    [
        ("rotation", np.diag([1.0, 1.0, -1.0])),  # a reflection
        ("rotation", np.eye(3) * 1.01),
        ("position", [0.0, np.nan, 0.0]),
        ("angular_velocity", [1.0, 2.0]),
    ],
)
def test_bad_base_state_is_named(field, value):
    """A BaseState that is not one is an InputError naming the field."""
    z = np.zeros(3)
    kw = dict(
        position=z,
        rotation=np.eye(3),
        linear_velocity=z,
        angular_velocity=z,
        linear_acceleration=z,
        angular_acceleration=z,
    )
    kw[field] = np.asarray(value)
    with pytest.raises(InputError, match=f"BaseState.{field}"):
        bgcrane.BaseState(**kw)


def test_single_state_path_equals_the_batch(native_models, rng):
    """One state goes through a float path of the same Newton-Euler recursion (for the
    rollouts' per-stage cost); it equals the batched path to round-off on every model."""
    for m in native_models.values():
        q, v, _ = m.random_state(rng, 8)
        bases = _bases(rng, 8)
        batch = m.base_bias(q, v, bases)
        for k in range(8):
            one = bgcrane.BaseState(
                bases.position[k],
                bases.rotation[k],
                bases.linear_velocity[k],
                bases.angular_velocity[k],
                bases.linear_acceleration[k],
                bases.angular_acceleration[k],
            )
            assert _rel(m.base_bias(q[k], v[k], one), batch[k]) < BOUND
