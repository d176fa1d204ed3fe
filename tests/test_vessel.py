"""Regular vessel motion: its analytic velocities and accelerations are the derivatives of its
pose (checked by central differences), at the ship's reference point and at a crane mount."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.errors import InputError
from bgcrane.numerics.spatial import skew
from bgcrane.sea.vessel import Mount, QuadraticMotion, RegularMotion, euler_zyx

#: Central differences with step h = 1e-5 s of motions with |ξ⃛| ~ 1 (periods of seconds):
#: truncation h² |ξ⃛| / 6 ~ 2e-11 and round-off ε |ξ| / h ~ 1e-10 for |ξ| ~ 10 m; 1e-8 with
#: two orders of margin, while a wrong term is O(ω² A) ~ 0.1.
FD_STEP_S = 1e-5
FD_TOL = 1e-8

MOTION = RegularMotion(
    amplitude=(0.8, 0.5, 1.5, 0.08, 0.05, 0.03),
    period_s=(11.0, 9.0, 8.0, 7.5, 6.5, 13.0),
    phase_rad=(0.1, 0.7, 1.3, 2.1, 0.4, 2.9),
    mount=Mount(np.array([-20.0, 6.0, 4.5]), euler_zyx(0.0, 0.0, 0.5)),
)


def _vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


@pytest.mark.parametrize("frame", ["ship", "at"])
@pytest.mark.parametrize("t", [0.0, 1.7, 12.3])
def test_velocities_and_accelerations_are_the_derivatives(frame, t):
    """ṗ and p̈ by central differences of p; ω from Ṙ Rᵀ and ω̇ from differences of ω; both at
    the ship's reference point and at the mount (whose offset adds ω × r and ω × (ω × r))."""
    f = getattr(MOTION, frame)
    h = FD_STEP_S
    s0, sp, sm = f(t), f(t + h), f(t - h)
    np.testing.assert_allclose(
        s0.linear_velocity, (sp.position - sm.position) / (2 * h), atol=FD_TOL
    )
    np.testing.assert_allclose(
        s0.linear_acceleration,
        (sp.position - 2 * s0.position + sm.position) / h**2,
        atol=1e-4,  # the second difference: round-off ε |p| / h² ~ 2e-5
    )
    np.testing.assert_allclose(
        s0.linear_acceleration,
        (sp.linear_velocity - sm.linear_velocity) / (2 * h),
        atol=FD_TOL,
    )
    rdot = (sp.rotation - sm.rotation) / (2 * h)
    np.testing.assert_allclose(s0.angular_velocity, _vee(rdot @ s0.rotation.T), atol=FD_TOL)
    np.testing.assert_allclose(
        skew(s0.angular_velocity), rdot @ s0.rotation.T, atol=FD_TOL
    )  # and Ṙ Rᵀ is skew
    np.testing.assert_allclose(
        s0.angular_acceleration,
        (sp.angular_velocity - sm.angular_velocity) / (2 * h),
        atol=FD_TOL,
    )


def test_heave_alone_is_a_sine():
    """Heave only: the root moves vertically, ξ = A sin(2π t / T + φ), ξ̈ = −(2π/T)² ξ."""
    m = RegularMotion((0, 0, 2.0, 0, 0, 0), (0, 0, 8.0, 0, 0, 0), (0, 0, 0.3, 0, 0, 0))
    s = m.at(1.0)
    w = 2 * np.pi / 8.0
    assert s.position[2] == pytest.approx(2.0 * np.sin(w + 0.3), rel=1e-15)
    assert s.linear_acceleration[2] == pytest.approx(-(w**2) * s.position[2], rel=1e-14)
    np.testing.assert_array_equal(s.angular_velocity, 0.0)


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(amplitude=(1.0,) * 5, period_s=(1.0,) * 6), "amplitude"),
        (dict(amplitude=(0, 0, 1.0, 0, 0, 0), period_s=(0.0,) * 6), r"period_s\[heave\]"),
        (dict(amplitude=(0, 0, np.nan, 0, 0, 0), period_s=(1.0,) * 6), "amplitude"),
    ],
)
def test_bad_motion_is_named(kw, field):
    """A wrong length, a NaN, or a period ≤ 0 where the amplitude is not zero: an
    InputError naming the field."""
    with pytest.raises(InputError, match=field):
        RegularMotion(**kw)


def test_a_quadratic_motion_is_its_polynomial():
    """ξ = ξ0 + ξ̇0 t + ½ ξ̈0 t², its derivative and the held acceleration, written out here."""
    x0, v0, a0 = np.arange(6.0), np.linspace(-1, 1, 6), np.linspace(2, -3, 6)
    motion = QuadraticMotion(x0, v0, a0)
    t = 1.7
    x, xd, xdd = motion.dofs(t)
    np.testing.assert_allclose(x, x0 + v0 * t + a0 * t * t / 2, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(xd, v0 + a0 * t, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(xdd, a0)
    many = motion.dofs_grid(0.5, 5)
    assert [m.shape for m in many] == [(5, 6)] * 3
    np.testing.assert_allclose(many[0][3], motion.dofs(1.5)[0], rtol=1e-15)
    with pytest.raises(InputError, match=r"QuadraticMotion\.rate"):
        QuadraticMotion(rate=[0.0] * 5)
