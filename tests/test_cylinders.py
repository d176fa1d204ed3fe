"""Cylinder length L(θ) and transformer T(θ) (seed section 6): triangle, 3D, MuJoCo agree."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import quad

import bgcrane
from bgcrane.crane import cylinders as cy
from bgcrane.errors import ModelStructureError
from bgcrane.io.equipment import load_equipment

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

SEED = 20261204
#: Triangle and 3D forms are two exact formulas evaluated in double precision on lengths of a
#: few metres: they differ by round-off, ~1e-15 m; 1e-12 leaves three decades of margin.
FORM_TOL = 1e-12
#: Native T and L against MuJoCo's actuator moment and tendon length: measured 2.0e-15 m/rad
#: and 2.7e-15 m at 20 random poses (round-off of metre-sized lengths); 100 times that (the
#: issue's 1e-10 is a ceiling, not the tolerance).
MUJOCO_TOL = 3e-13


@pytest.fixture(scope="module")
def crane():
    return bgcrane.load("crane")


@pytest.fixture(scope="module")
def eq():
    return load_equipment()


@pytest.fixture(scope="module")
def qs(crane):
    lo = [-np.pi, -0.1, -2.3]
    hi = [np.pi, 1.2, 0.2]
    return np.random.default_rng(SEED).uniform(lo, hi, size=(20, 3))


def test_triangle_equals_3d_length_and_moment_arm(crane, eq, qs):
    """The seed's triangle L = √(a'²+b'²−2a'b'cosθ'), T = a'b' sinθ'/L equals the 3D mount
    kinematics (L = |p_rod − p_base|, dL/dq = eᵀ(J_rod − J_base)) for both cylinders."""
    for cyl in eq.cylinders.values():
        tri = cy.planar_triangle(crane.chain, cyl)
        j = tri.joint_index
        np.testing.assert_allclose(
            tri.length(qs[:, j]), cy.cylinder_length(crane, cyl, qs), rtol=0, atol=FORM_TOL
        )
        arms = cy.cylinder_moment_arms(crane, cyl, qs)
        np.testing.assert_allclose(arms[:, j], tri.transmission(qs[:, j]), rtol=0, atol=FORM_TOL)
        others = np.delete(arms, j, axis=1)
        np.testing.assert_allclose(others, 0.0, rtol=0, atol=FORM_TOL)
    t_tri = cy.transformer_matrix(crane.chain, eq, qs)
    t_3d = cy.transformer_matrix(crane, eq, qs, method="general")
    np.testing.assert_allclose(t_tri, t_3d, rtol=0, atol=FORM_TOL)


def test_transmission_is_dl_dtheta_by_virtual_work(crane, eq, qs):
    """T = dL/dθ: the work of a cylinder force F over a joint motion, ∫ T F dθ, equals F times
    the change of cylinder length (quadrature to 1e-12, a bound that the adaptive Gauss-Kronrod
    rule meets for this smooth integrand), and T matches a central difference of L (step 1e-5
    rad: truncation ~h²·L''' ≈ 1e-10 m, round-off ~ε L / h ≈ 1e-10 m, so 1e-8)."""
    h = 1e-5
    for cyl in eq.cylinders.values():
        tri = cy.planar_triangle(crane.chain, cyl)
        j = tri.joint_index
        for q in qs[:5]:
            qa, qb = q.copy(), q.copy()
            qb[j] += 0.4
            work, _ = quad(
                lambda th, tri=tri: float(tri.transmission(th)),
                qa[j],
                qb[j],
                epsabs=1e-13,
                epsrel=1e-13,
            )
            dl = cy.cylinder_length(crane, cyl, qb) - cy.cylinder_length(crane, cyl, qa)
            assert work == pytest.approx(dl, abs=1e-12)
            qp, qm = q.copy(), q.copy()
            qp[j] += h
            qm[j] -= h
            fd = (cy.cylinder_length(crane, cyl, qp) - cy.cylinder_length(crane, cyl, qm)) / (2 * h)
            assert float(tri.transmission(q[j])) == pytest.approx(fd, abs=1e-8)


def test_transformer_equals_mujoco_actuator_moment(crane, eq, qs):
    """Native T(θ) (triangle) equals MuJoCo's actuator moment (sparse actuator_moment expanded)
    of the slew motor and the two tendon-driven cylinders, to round-off, and the payload dofs get
    no moment; MuJoCo's tendon lengths equal the triangle's L."""
    import mujoco

    from validate.engines import mujoco_backend as mb

    sys = mb.MujocoSystem.from_model(mb.load_model("crane"))
    ids = sys.actuator_ids(["slew_motor", *(f"{c}_force" for c in eq.cylinders)])
    tids = [mujoco.mj_name2id(sys.model, mujoco.mjtObj.mjOBJ_TENDON, c) for c in eq.cylinders]
    for q in qs:
        x = np.concatenate([q, [20.0, 1.0, -2.0]])
        moment = sys.actuator_moments(x)[ids]
        t_native = cy.transformer_matrix(crane.chain, eq, q)
        np.testing.assert_allclose(moment[:, :3].T, t_native, rtol=0, atol=MUJOCO_TOL)
        np.testing.assert_array_equal(moment[:, 3:], 0.0)
        for t, cyl in zip(tids, eq.cylinders.values(), strict=True):
            tri = cy.planar_triangle(crane.chain, cyl)
            assert sys.data.ten_length[t] == pytest.approx(
                float(tri.length(q[tri.joint_index])), abs=MUJOCO_TOL
            )


def test_shipped_signs(crane, eq, qs):
    """Over the joint ranges both cylinders push their link up (T > 0), as the hydraulic
    cylinders of a knuckle-boom crane do, and stay clear of their dead points (|T| > 0.3 m)."""
    t = cy.transformer_matrix(crane.chain, eq, qs)
    assert np.all(t[:, 1, 1] > 0.3)
    assert np.all(t[:, 2, 2] > 0.3)


def test_off_plane_mount_is_rejected(crane, eq):
    """A mount off the joint's plane is refused by the triangle form, with the cylinder named."""
    cyl = dataclasses.replace(eq.cylinders["boom_cylinder"], rod_point_m=np.array([3.8, 0.1, 0]))
    with pytest.raises(ModelStructureError, match="boom_cylinder"):
        cy.planar_triangle(crane.chain, cyl)
    # The 3D form still applies and is dL/dq by a central difference (1e-8 as above).
    q = np.array([0.3, 0.5, -0.4])
    arms = cy.cylinder_moment_arms(crane, cyl, q)
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1e-5
        fd = (cy.cylinder_length(crane, cyl, q + e) - cy.cylinder_length(crane, cyl, q - e)) / 2e-5
        assert arms[j] == pytest.approx(fd, abs=1e-8)
