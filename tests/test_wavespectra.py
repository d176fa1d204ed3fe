"""bgcrane's JONSWAP spectrum cross-checked against wavespectra's (an independent
implementation: ``wavespectra.construct.frequency.jonswap``).

wavespectra's conventions (read from its source, 4.9.0): frequency f [Hz] and peak
frequency fp = 1/Tp [Hz]; E(f) = α g² (2π)⁻⁴ f⁻⁵ exp(−(5/4)(f/fp)⁻⁴) γ^exp(−(f−fp)²/(2σ²fp²))
[m² s] with σ = 0.07 for f ≤ fp, 0.09 above, and g = scipy.constants.g; an xarray
DataArray over ``freq``. Given ``hs`` it ignores α and rescales the spectrum by one factor
so that its own Hs (4 √m0, m0 = Σ E df with df = np.gradient(f), plus an f⁻⁵ tail E(f_N) f_N
/ 4 when f_N > 0.333 Hz) is exactly that Hs. In ω: S(ω) = E(ω/2π)/(2π) = α g² ω⁻⁵ ... — the
same shape as DNV-RP-C205's, whose α = (5/16) Hs² ω_p⁴ / g² · A_γ with the approximate
normalising factor A_γ = 1 − 0.287 ln γ. So the two differ only by a constant factor: 1 for
Pierson-Moskowitz (γ = 1), and DNV's A_γ error otherwise (bgcrane's 4 √m0 is Hs (1 + ε_γ)).

ε_γ is derived here, not measured from bgcrane: in x = ω/ω_p DNV's spectrum is
A_γ (5/16) Hs² ω_p⁴ ω⁻⁵ exp(−(5/4) x⁻⁴) γ^r(x), and the Pierson-Moskowitz part integrates to
exactly Hs²/16 (u = x⁻⁴), so m0 = (Hs²/16) A_γ R(γ) with R(γ) = 5 ∫ x⁻⁵ exp(−(5/4) x⁻⁴) γ^r(x) dx,
a number of γ alone, and ε_γ = √(A_γ R(γ)) − 1 (:func:`_dnv_eps`, scipy's quad).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.constants import g
from scipy.integrate import quad, trapezoid
from wavespectra.construct.frequency import jonswap as ws_jonswap

from bgcrane.sea.waves import jonswap

#: One ω grid [rad/s] for all sea states: 0.05-12 rad/s (f 0.008-1.9 Hz), 20001 points.
#: Refining it to 400001 points moves the Hs below by ≤ 1.7e-9.
OMEGA = np.linspace(0.05, 12.0, 20_001)

#: (Hs [m], Tp [s], γ): Pierson-Moskowitz, the North Sea's 3.3, and up to DNV's upper end 7.
SEA_STATES = [
    (2.5, 8.0, 3.3),
    (4.0, 12.0, 1.0),
    (3.0, 10.0, 5.0),
    (2.0, 9.0, 7.0),
]

#: bgcrane's 4 √m0 on OMEGA (trapezoid plus the ω⁻⁵ tail) against the exact Hs (1 + ε_γ): the
#: grid's truncation, measured ≤ 1.72e-9 (γ 7; 6.1e-10 at 3.3, 1.3e-9 at 5, 5e-12 at 1), so
#: 10 x that, rounded up (deterministic arithmetic: the margin of an integrator's truncation).
GRID_HS_REL = 1.8e-8


def _dnv_eps(gamma: float) -> float:
    """ε_γ = √(A_γ R(γ)) − 1 (module docstring): the exact m0 of DNV's JONSWAP, by adaptive
    quadrature over x = ω/ω_p split at the peak (σ 0.07 below it, 0.09 above), against DNV's
    A_γ = 1 − 0.287 ln γ. Independent of Hs, Tp and of any grid; below x = 0.1 the integrand
    is exp(−12500) = 0."""

    def f(x: float, sigma: float) -> float:
        r = math.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))
        return x**-5 * math.exp(-1.25 * x**-4) * gamma**r

    kw = {"epsabs": 0.0, "epsrel": 1e-13, "limit": 200}
    below = quad(f, 0.1, 1.0, args=(0.07,), **kw)[0]
    above = quad(f, 1.0, 2.0, args=(0.09,), **kw)[0] + quad(f, 2.0, np.inf, args=(0.09,), **kw)[0]
    return math.sqrt((1.0 - 0.287 * math.log(gamma)) * 5.0 * (below + above)) - 1.0


def _wavespectra_omega(tp: float, gamma: float, **kw) -> np.ndarray:
    """wavespectra's JONSWAP at f = ω/2π, converted to S(ω) = E(f)/(2π) [m² s/rad]."""
    return ws_jonswap(OMEGA / (2 * np.pi), 1.0 / tp, gamma=gamma, **kw).values / (2 * np.pi)


def _m0(s: np.ndarray) -> float:
    """∫S dω: trapezoid on OMEGA plus the ω⁻⁵ tail beyond it, S(ω_N) ω_N / 4."""
    return float(trapezoid(s, OMEGA) + 0.25 * s[-1] * OMEGA[-1])


def _significant(s: np.ndarray) -> np.ndarray:
    """Where S > 1e-12 of its peak (both spectra underflow to 0 at the lowest ω)."""
    return s > 1e-12 * s.max()


@pytest.mark.parametrize("hs,tp,gamma", SEA_STATES)
def test_same_form_as_wavespectra_with_dnv_alpha(hs, tp, gamma):
    """Given DNV's α = A_γ (5/16) Hs² ω_p⁴ / g² (and no hs, so no rescaling), wavespectra's
    spectrum is bgcrane's point by point: same ω⁻⁵ and exponential terms, the same peak
    enhancement and σ switch (f ≤ fp ⇔ ω ≤ ω_p). Measured ≤ 2.1e-14 relative over the
    significant part; 1e-12 allowed."""
    wp = 2 * math.pi / tp
    alpha = (1 - 0.287 * math.log(gamma)) * 5 / 16 * hs**2 * wp**4 / g**2
    s_ws = _wavespectra_omega(tp, gamma, alpha=alpha)
    s_bg = jonswap(OMEGA, hs, tp, gamma)
    m = _significant(s_bg)
    assert m.sum() > 0.95 * len(OMEGA)
    np.testing.assert_allclose(s_bg[m], s_ws[m], rtol=1e-12, atol=0)
    np.testing.assert_allclose(s_bg, s_ws, rtol=0, atol=1e-13 * s_bg.max())


@pytest.mark.parametrize("hs,tp,gamma", SEA_STATES)
def test_same_shape_as_wavespectra_normalised_to_hs(hs, tp, gamma):
    """wavespectra normalised to Hs (its ``hs=`` argument) and bgcrane have the same shape:
    S/m0 agree point by point (measured ≤ 4e-14 relative; 1e-12 allowed), peaking at
    ω_p = 2π/Tp."""
    s_ws = _wavespectra_omega(tp, gamma, hs=hs)
    s_bg = jonswap(OMEGA, hs, tp, gamma)
    m = _significant(s_bg)
    np.testing.assert_allclose(s_bg[m] / _m0(s_bg), s_ws[m] / _m0(s_ws), rtol=1e-12, atol=0)
    assert abs(OMEGA[np.argmax(s_ws)] - 2 * math.pi / tp) < OMEGA[1] - OMEGA[0]


@pytest.mark.parametrize("hs,tp,gamma", SEA_STATES)
def test_significant_wave_heights_differ_by_dnv_normalisation(hs, tp, gamma):
    """4 √m0 of each: wavespectra's is Hs (exactly by its own sum, measured ≤ 2.2e-16;
    by the trapezoid here ≤ 7.5e-10 off, its rectangle-rule df counting the end points
    fully; 5e-8 allowed), bgcrane's is Hs (1 + ε_γ) with ε_γ of DNV's A_γ derived by
    quadrature (:func:`_dnv_eps`; GRID_HS_REL allowed for OMEGA's truncation)."""
    sf = ws_jonswap(OMEGA / (2 * np.pi), 1.0 / tp, gamma=gamma, hs=hs)
    assert float(sf.spec.hs()) == pytest.approx(hs, rel=1e-14)
    hs_ws = 4 * math.sqrt(_m0(sf.values / (2 * np.pi)))
    hs_bg = 4 * math.sqrt(_m0(jonswap(OMEGA, hs, tp, gamma)))
    assert abs(hs_ws / hs - 1) < 5e-8
    assert abs(hs_bg / hs - 1 - _dnv_eps(gamma)) < GRID_HS_REL


def test_dnv_normalisation_error_is_small_and_exact_for_pierson_moskowitz():
    """DNV's A_γ is exact for γ = 1 (R(1) = 1: the quadrature gives |ε| ≤ 1e-12) and within
    1 % of Hs over its range 1 ≤ γ ≤ 7, changing sign near γ = 5 (+1.2e-3 at 3.3, +1.4e-6 at
    5, −8.8e-3 at 7): so the check above is not vacuous, bgcrane's Hs differs from the
    nominal one by far more than GRID_HS_REL except near γ = 1 and γ = 5."""
    assert abs(_dnv_eps(1.0)) < 1e-12
    eps = {gamma: _dnv_eps(gamma) for gamma in (2.0, 3.3, 4.0, 5.0, 6.0, 7.0)}
    assert all(abs(e) < 0.01 for e in eps.values())
    assert eps[3.3] > 100 * GRID_HS_REL and eps[7.0] < -100 * GRID_HS_REL
    assert eps[4.0] > 0 > eps[6.0]
