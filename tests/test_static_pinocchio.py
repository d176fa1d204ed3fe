"""Native dynamics against Pinocchio on the shipped models (the core issue's cross-check)."""

from __future__ import annotations

import numpy as np
import pytest

from validate.results.tolerances import TOLERANCES
from validate.stages.static_check import closed_form_for

from .conftest import SHIPPED, STATIC_SAMPLES

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

QUANTITIES = (
    "M (crba)",
    "C (computeCoriolisMatrix)",
    "C q̇",
    "g (computeGeneralizedGravity)",
    "C q̇ + g (nonLinearEffects)",
    "q̈ (aba)",
    "τ (rnea)",
    "kinetic energy",
    "potential energy",
    "tip Jacobian",
)
CLOSED = ("M", "C", "g", "V")
PROPERTIES = ("M positive definite", "Ṁ − 2C skew-symmetric", "pinocchio rnea(native aba(τ)) = τ")
#: What vanishes identically for a model whose M does not depend on q (the pendulum).
ZERO_FOR = {"pendulum": {"C (computeCoriolisMatrix)", "C q̇", "closed-form C", "Ṁ − 2C skew"}}


def _find(results, fragment):
    hits = [r for r in results if fragment in r.name + " "]
    assert len(hits) == 1, [r.name for r in results]
    return hits[0]


def _skip_if_left_out(results, model_name, label) -> None:
    """Skip (after asserting that no check of it was made) when ``label`` vanishes
    identically for the model: it is left out of the report, and reported here as not
    checked, never as passed."""
    if label not in ZERO_FOR.get(model_name, ()):
        return
    names = [r.name.split("/", 1)[1] for r in results]
    assert not any(n.startswith((f"{label} vs", f"{label}-")) for n in names), label
    pytest.skip(f"{label} vanishes identically for the {model_name} (M does not depend on q)")


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_quantity_matches_pinocchio(static_results, model_name, quantity):
    """Each native quantity equals Pinocchio's over 1000 states, within the shipped bound
    derived from the measured round-off (validate/results/tolerances.py: 100 x 1.04e-14)."""
    _skip_if_left_out(static_results[model_name], model_name, quantity)
    r = _find(
        static_results[model_name],
        f"/{quantity} v" if quantity != "tip Jacobian" else f"/{quantity} (",
    )
    assert len(r.samples) == STATIC_SAMPLES
    bound = TOLERANCES["static"].shipped
    assert r.tolerance == bound <= 1.1e-12
    assert r.error <= bound, f"{r.name}: {r.error:.3e}"


@pytest.mark.parametrize("quantity", CLOSED)
def test_closed_form_matches_generic(static_results, model_name, quantity):
    """The hand-derived closed form of each seed system equals the generic builder within
    the shipped bound (100 x the measured 2.8e-15)."""
    _skip_if_left_out(static_results[model_name], model_name, f"closed-form {quantity}")
    r = _find(static_results[model_name], f"closed-form {quantity} ")
    assert len(r.samples) == STATIC_SAMPLES
    assert r.error <= TOLERANCES["closed_form"].shipped, f"{r.name}: {r.error:.3e}"


@pytest.mark.parametrize("prop", PROPERTIES)
def test_property_holds(static_results, model_name, prop):
    """M is positive definite, Ṁ − 2C is skew, and Pinocchio's rnea inverts the native aba,
    each within its shipped bound."""
    label = "Ṁ − 2C skew" if prop.startswith("Ṁ") else prop
    _skip_if_left_out(static_results[model_name], model_name, label)
    r = _find(static_results[model_name], f"/{prop}")
    assert len(r.samples) == STATIC_SAMPLES  # a check made on every state, not on none
    assert r.passed and r.error <= r.tolerance, f"{r.name}: {r.error:.3e} > {r.tolerance:.0e}"


def test_identically_zero_quantities_are_not_checks(static_results, native_models):
    """A quantity that is zero by the model's structure (C for the pendulum, whose M does not
    depend on q) is left out rather than reported as a pass; the arm and crane keep all."""
    for name, results in static_results.items():
        names = {r.name.split("/", 1)[1] for r in results}
        has_c = any(n.startswith("C (computeCoriolisMatrix)") for n in names)
        assert has_c == (name != "pendulum"), name
        assert not any("M symmetric" in n for n in names)  # symmetric by construction


def test_round_trip_through_pinocchio_catches_a_transposed_c(native_models, rng):
    """Pinocchio's rnea of the native aba gives τ back; with C replaced by Cᵀ in the native
    forward dynamics it does not (while a native rnea∘aba would still close: same C both
    ways)."""
    from validate.engines.pinocchio_backend import PinocchioModel

    m = native_models["arm"]
    ref = PinocchioModel(m.urdf_path, m.joint_names)
    q, v, tau = m.random_state(rng, 50)
    mm, c, g = m.mass_matrix(q), m.coriolis_matrix(q, v), m.gravity_torque(q)
    wrong = np.linalg.solve(mm, (tau - np.einsum("bji,bj->bi", c, v) - g)[..., None])[..., 0]
    right = m.forward_dynamics(q, v, tau)
    scale = np.abs(tau).max()
    assert np.abs(ref.inverse_dynamics(q, v, right) - tau).max() <= 1e-12 * scale
    assert np.abs(ref.inverse_dynamics(q, v, wrong) - tau).max() > 1e-6 * scale
    # ... and the native round trip of the wrong one would hide it:
    back = np.einsum("bij,bj->bi", mm, wrong) + np.einsum("bji,bj->bi", c, v) + g
    assert np.abs(back - tau).max() <= 1e-12 * scale


def test_every_shipped_model_has_a_closed_form(native_models):
    """The seed's three systems are recognised by their closed forms (none silently missing)."""
    for name in SHIPPED:
        assert closed_form_for(native_models[name]) is not None, name


def test_batch_equals_single_calls(native_models, rng):
    """Batched calls return exactly the numbers of the single calls, for every function."""
    for m in native_models.values():
        q, v, tau = m.random_state(rng, 7)
        fns = {
            "mass_matrix": lambda q, v, t, m=m: m.mass_matrix(q),
            "mass_matrix_derivative": lambda q, v, t, m=m: m.mass_matrix_derivative(q),
            "coriolis_matrix": lambda q, v, t, m=m: m.coriolis_matrix(q, v),
            "gravity_torque": lambda q, v, t, m=m: m.gravity_torque(q),
            "kinetic_energy": lambda q, v, t, m=m: m.kinetic_energy(q, v),
            "potential_energy": lambda q, v, t, m=m: m.potential_energy(q),
            "forward_dynamics": lambda q, v, t, m=m: m.forward_dynamics(q, v, t),
            "inverse_dynamics": lambda q, v, t, m=m: m.inverse_dynamics(q, v, t),
            "frame_jacobian": lambda q, v, t, m=m: m.frame_jacobian(q),
            "ic_field_rhs": lambda q, v, t, m=m: np.concatenate(m.ic_field_rhs(q, v, t), -1),
        }
        for name, fn in fns.items():
            batch = fn(q, v, tau)
            for i in range(len(q)):
                single = fn(q[i], v[i], tau[i])
                np.testing.assert_array_equal(batch[i], single, err_msg=f"{m.name}.{name}")


def test_reused_kinematics_never_go_stale(native_models, rng):
    """The model reuses the kinematics of the last batch of configurations: any other q, the
    same q again, and an array changed in place after a call must all give the numbers of a
    model that never saw an earlier call."""
    import bgcrane

    for name, m in native_models.items():
        fresh = lambda name=name: bgcrane.load(name)  # noqa: E731
        q1, v1, _ = m.random_state(rng, 3)
        q2, _, _ = m.random_state(rng, 3)
        for q in (q1, q2, q1, q1[:2], q1):
            np.testing.assert_array_equal(m.mass_matrix(q), fresh().mass_matrix(q))
            np.testing.assert_array_equal(m.gravity_torque(q), fresh().gravity_torque(q))
        q = q1.copy()
        m.coriolis_matrix(q, v1)
        q[0, 0] += 0.3  # same object, new values
        np.testing.assert_array_equal(m.coriolis_matrix(q, v1), fresh().coriolis_matrix(q, v1))


def test_mass_matrix_derivative_matches_finite_differences(native_models, rng):
    """The analytic ∂M/∂q equals a central difference (step 1e-6: error ~1e-11 relative)."""
    for m in native_models.values():
        q, _, _ = m.random_state(rng, 20)
        dm = m.mass_matrix_derivative(q)
        h = 1e-6
        for k in range(m.dof):
            e = np.zeros(m.dof)
            e[k] = h
            fd = (m.mass_matrix(q + e) - m.mass_matrix(q - e)) / (2 * h)
            scale = np.abs(m.mass_matrix(q)).max()
            assert np.abs(dm[:, k] - fd).max() / scale < 1e-8, (m.name, k)


def test_ic_field_equals_lagrange_form(native_models, rng):
    """The IC-field state form (θ, p) gives the same motion as M q̈ + C q̇ + g = τ."""
    for m in native_models.values():
        q, v, tau = m.random_state(rng, 50)
        p = m.momentum(q, v)
        qdot, pdot = m.ic_field_rhs(q, p, tau)
        np.testing.assert_allclose(qdot, v, rtol=0, atol=1e-12 * np.abs(v).max())
        # ṗ = d(M q̇)/dt = Ṁ q̇ + M q̈
        qdd = m.forward_dynamics(q, v, tau)
        mdot = np.einsum("bkij,bk->bij", m.mass_matrix_derivative(q), v)
        expected = np.einsum("bij,bj->bi", mdot, v) + np.einsum("bij,bj->bi", m.mass_matrix(q), qdd)
        scale = np.abs(expected).max()
        assert np.abs(pdot - expected).max() / scale < 1e-12


def test_pendulum_closed_form_is_the_textbook_equation(native_models):
    """The uniform rod: (m l²/3) θ̈ + (m g l/2) sin θ = 0, with m = 2 kg, l = 1 m (seed 2.2)."""
    m = native_models["pendulum"]
    theta = np.array([0.7])
    qdd = m.forward_dynamics(theta, np.zeros(1), np.zeros(1))
    mass, length = 2.0, 1.0
    expected = -(mass * 9.81 * length / 2 * np.sin(0.7)) / (mass * length**2 / 3)
    # The URDF adds nothing else about the hinge axis; 1e-12 relative is round-off.
    assert abs(qdd[0] - expected) <= 1e-12 * abs(expected)


def test_tip_and_com_jacobians_are_velocity_maps(native_models, rng):
    """tip_jacobian is the linear block of frame_jacobian, and each COM Jacobian (the seed's
    Jᵢ(θ) of section 4) maps q̇ to the COM velocity of a central difference (step 1e-6:
    error ~1e-10 relative); M equals Σ Jᵢᵀ mᵢ Jᵢ plus the rotational terms, so a wrong Jᵢ
    would also break the Pinocchio comparison."""
    for m in native_models.values():
        q, v, _ = m.random_state(rng, 10)
        np.testing.assert_array_equal(m.tip_jacobian(q), m.frame_jacobian(q)[:, :3])
        h = 1e-6
        com = lambda x, m=m: m.kinematics(x).com  # noqa: E731
        fd = (com(q + h * v) - com(q - h * v)) / (2 * h)
        jv = np.einsum("bkij,bj->bki", m.com_jacobians(q), v)
        assert np.abs(jv - fd).max() <= 1e-8 * max(np.abs(fd).max(), 1.0), m.name


def test_a_badly_conditioned_mass_matrix_gets_the_solves_round_off(tmp_path):
    """A 1 kg link carrying a 1 mg one: cond(M) ~1e9, so aba's round-off (4 n ε cond(M)) is
    above the general 1e-10; the bound says so, and the checks still pass against Pinocchio.
    A well-conditioned M keeps the general bound."""
    import bgcrane
    from validate.stages.static_check import conditioned, run_static_check

    def link(name, mass, inertia):
        i = f'ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"'
        return (f'<link name="{name}"><inertial><origin xyz="0.5 0 0"/><mass value="{mass}"/>'
                f"<inertia {i}/></inertial></link>")  # fmt: skip

    def joint(name, parent, child, x):
        return (
            f'<joint name="{name}" type="continuous"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{x} 0 0"/><axis xyz="0 1 0"/></joint>'
        )

    text = ('<robot name="stiff"><link name="base"/>' + link("a", 1.0, 0.1)
            + link("b", 1e-6, 1e-9) + joint("j1", "base", "a", 0) + joint("j2", "a", "b", 1)
            + "</robot>")  # fmt: skip
    path = tmp_path / "stiff.urdf"
    path.write_text(text)
    model = bgcrane.load(path)
    q = np.random.default_rng(0).uniform(-3, 3, (50, 2))
    bound, why = conditioned(1e-10, model.mass_matrix(q), "general.")
    assert bound > 1e-10 and "cond(M) reaches" in why
    assert conditioned(1e-10, np.eye(2)[None], "general.") == (1e-10, "general.")
    checks = {c.name.split("/", 1)[1]: c for c in run_static_check(model, samples=50)}
    aba = checks["q̈ (aba) vs pinocchio"]
    assert aba.passed and aba.tolerance == pytest.approx(bound, rel=0.5)


def test_relative_errors_are_the_largest_difference_over_the_largest_reference():
    """The harness's error measure by hand: max |native − ref| over the largest |ref| (a
    harness that compares wrongly is as bad as a model that is wrong)."""
    from validate.stages.static_check import relative_errors

    ref = np.array([[1.0, -4.0], [2.0, 0.5]])
    nat = ref + np.array([[0.0, 0.02], [-0.01, 0.0]])
    err, per = relative_errors(nat, ref)
    assert err == pytest.approx(0.02 / 4.0, rel=1e-15)
    np.testing.assert_allclose(per, [0.02 / 4.0, 0.01 / 4.0], rtol=1e-15)
    # a reference zero up to round-off is judged against the physical scale given
    err, _ = relative_errors(np.array([[1e-9]]), np.array([[1e-17]]), fallback_scale=2.0)
    assert err == pytest.approx((1e-9 - 1e-17) / 2.0, rel=1e-12)
