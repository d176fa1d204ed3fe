"""The fast closed-form paths used by rollouts equal the generic builder (one source, checked)."""

from __future__ import annotations

import numpy as np

from bgcrane.crane.system import ScalarCraneTerms
from bgcrane.laws.wire import WIRE_LAWS
from bgcrane.rigid.chain_system import ChainSystem


def test_scalar_crane_terms_equal_generic_model(native_models, rng):
    """The float-only crane path (math.cos) gives M, C q̇ + g and V of the generic Model to
    1e-13 relative (round-off of sums of ~1e6-sized terms)."""
    m = native_models["crane"]
    terms = ScalarCraneTerms(m)
    q, v, _ = m.random_state(rng, 200)
    scale_m = np.abs(m.mass_matrix(q)).max()
    scale_f = np.abs(m.nonlinear_effects(q, v)).max()
    scale_v = np.abs(m.potential_energy(q)).max()
    for i in range(len(q)):
        mm, cvg, pot = terms.terms(q[i], v[i])
        assert np.abs(mm - m.mass_matrix(q[i])).max() <= 1e-13 * scale_m
        assert np.abs(cvg - m.nonlinear_effects(q[i], v[i])).max() <= 1e-13 * scale_f
        assert abs(pot - m.potential_energy(q[i])) <= 1e-13 * scale_v


def test_chain_systems_closed_form_equal_model(native_models, rng):
    """Pendulum and arm rollouts' closed-form dynamics equal the generic Model's accelerations."""
    for name in ("pendulum", "arm"):
        m = native_models[name]
        fast = ChainSystem(m, dynamics="closed_form")
        slow = ChainSystem(m, dynamics="model")
        q, v, _ = m.random_state(rng, 50)
        u = np.zeros((0,))
        for i in range(len(q)):
            a = fast.acceleration(q[i], v[i], u)
            b = slow.acceleration(q[i], v[i], u)
            assert np.abs(a - b).max() <= 1e-12 * max(np.abs(b).max(), 1.0), name


def test_small_solver_equals_lapack():
    """solve_small (the adjugate for n <= 3, used by the rollouts) equals numpy.linalg.solve to
    1e-13 relative on 3000 random SPD matrices with condition numbers up to ~1e3."""
    from bgcrane.rigid.chain_system import solve_small

    rng = np.random.default_rng(7)
    for n in (1, 2, 3):
        for _ in range(1000):
            a = rng.normal(size=(n, n))
            m = a @ a.T + 0.05 * np.eye(n)
            f = rng.normal(size=n)
            ref = np.linalg.solve(m, f)
            assert np.abs(solve_small(m, f) - ref).max() <= 1e-13 * max(np.abs(ref).max(), 1.0)


def test_crane_system_float_path_equals_generic_model(native_models, rng):
    """CraneSystem's float-only acceleration (closed-form crane and tip) equals the array
    path on the generic Model (point Jacobian of the sheave, WireState of wire_state, T(θ) as a
    matrix, LAPACK-free solve), with either wire semantics, efforts, joint damping and the
    implicit-damping form of the Euler step: 1e-12 of the largest entry (round-off of the
    ~1e5-sized forces)."""
    from bgcrane.crane.system import CraneSystem

    m = native_models["crane"]
    for semantics in WIRE_LAWS:
        kw = dict(wire_semantics=semantics, damping_n_m_s=[2.0e5, 4.0e5, 1.0e5])
        fast = CraneSystem(m, dynamics="closed_form", **kw)
        slow = CraneSystem(m, dynamics="model", **kw)
        assert fast._tip is not None and slow._tip is None
        for _ in range(100):
            q, _ = fast.hanging_state(rng.uniform(-2.0, 2.0, 3))
            q[3:] += rng.normal(0.0, 0.5, 3)  # taut or slack
            v = rng.normal(0.0, 0.5, 6)
            u = rng.normal(0.0, 2.0e5, 3)
            for h in (0.0, 1e-3):
                a = fast.acceleration(q, v, u, implicit_dt=h)
                b = slow.acceleration(q, v, u, implicit_dt=h)
                assert np.abs(a - b).max() <= 1e-12 * max(np.abs(b).max(), 1.0), (semantics, h)


def test_crane_dissipation_and_lengths_float_and_batch_paths(native_models, rng):
    """dissipation_power (float wire geometry of the closed-form tip) equals the generic
    wire_state path to 1e-12 relative, and both it and actuator_lengths give on a batch
    exactly the numbers of the single-state calls (lengths to the last bit of numpy's cos on
    arrays against scalars: 1e-15 m)."""
    from bgcrane.crane.system import CraneSystem

    m = native_models["crane"]
    for semantics in WIRE_LAWS:
        kw = dict(wire_semantics=semantics, damping_n_m_s=[2.0e5, 4.0e5, 1.0e5])
        fast = CraneSystem(m, dynamics="closed_form", **kw)
        slow = CraneSystem(m, dynamics="model", **kw)
        qs, vs = [], []
        for _ in range(40):
            q, _ = fast.hanging_state(rng.uniform(-2.0, 2.0, 3))
            q[3:] += rng.normal(0.0, 0.5, 3)
            qs.append(q)
            vs.append(rng.normal(0.0, 0.5, 6))
        q, v = np.array(qs), np.array(vs)
        single = np.array([fast.dissipation_power(a, b) for a, b in zip(q, v, strict=True)])
        generic = np.array([slow.dissipation_power(a, b) for a, b in zip(q, v, strict=True)])
        assert np.abs(single - generic).max() <= 1e-12 * np.abs(generic).max()
        np.testing.assert_array_equal(fast.dissipation_power(q, v), single)
        lengths = np.array([fast.actuator_lengths(a) for a in q])
        assert lengths.shape == (40, 3)
        assert np.abs(fast.actuator_lengths(q) - lengths).max() <= 1e-15 * 10.0


def test_chain_system_float_path_with_motors_damping_and_implicit_step(native_models, rng):
    """The float path of ChainSystem.acceleration (closed form, n <= 3) equals the array path
    of the generic Model with motors on every joint, joint damping and the implicit-damping
    form of the Euler step: 1e-12 of the largest entry."""
    for name in ("pendulum", "arm", "crane"):
        m = native_models[name]
        kw = dict(damping_n_m_s=rng.uniform(0.5, 5.0, m.dof), actuated_joints=m.joint_names)
        fast = ChainSystem(m, dynamics="closed_form", **kw)
        slow = ChainSystem(m, dynamics="model", **kw)
        q, v, tau = m.random_state(rng, 30)
        for i in range(len(q)):
            for h in (0.0, 1e-2):
                a = fast.acceleration(q[i], v[i], tau[i], implicit_dt=h)
                b = slow.acceleration(q[i], v[i], tau[i], implicit_dt=h)
                assert np.abs(a - b).max() <= 1e-12 * max(np.abs(b).max(), 1.0), (name, h)
