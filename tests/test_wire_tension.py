"""The wire's tension laws (bgcrane.laws.wire.tension) at states worked out by hand from the laws as
published: MuJoCo's computation chapter ("Cables") for the smooth cable,
T = S (1 + D / √(S² + D²)) for D ≤ 0 and T = S (1 + 2D / √(4S² + D²)) for D > 0, zero when
slack; a real wire's T = max(0, S + D) taut, zero slack. S = k x, D = c l̇. The numbers are
chosen so that the roots are whole (3-4-5 and 6-8-10 triangles)."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.laws.wire import FLOAT_OPS, damper_force, tension

K, C = 1000.0, 100.0  # S = 3 N at x = 3 mm; D = 8 N at 0.08 m/s, −4 N at −0.04 m/s

#: (stretch [m], rate [m/s], T smooth cable, T physical) [N], by hand.
CASES = (
    # lengthening: √(4·3² + 8²) = 10, T = 3 (1 + 16/10) = 7.8; the real wire S + D = 11
    (0.003, 0.08, 7.8, 11.0),
    # shortening: √(3² + 4²) = 5, T = 3 (1 − 4/5) = 0.6; the real wire S + D = −1 → 0
    (0.003, -0.04, 0.6, 0.0),
    # shortening slower: √(3² + 2.25²) = 3.75, T = 3 (1 − 2.25/3.75) = 1.2; S + D = 0.75
    (0.003, -0.0225, 1.2, 0.75),
    # at rest: T = S for both
    (0.003, 0.0, 3.0, 3.0),
    # slack: nothing pulls, whatever the rate
    (0.0, 0.08, 0.0, 0.0),
    (0.0, -0.04, 0.0, 0.0),
)


@pytest.mark.parametrize(("stretch", "rate", "cable", "real"), CASES)
def test_the_laws_by_hand(stretch, rate, cable, real):
    # Measured: 1.9e-16 relative at most (a rounding of the last digit); 1e-15 bounds it.
    for ops, x, r in ((FLOAT_OPS, stretch, rate), (np, np.array([stretch]), np.array([rate]))):
        got = tension(x, r, K, C, "smooth_cable", ops)
        assert float(np.squeeze(got)) == pytest.approx(cable, rel=1e-15, abs=1e-15)
        got = tension(x, r, K, C, "physical", ops)
        assert float(np.squeeze(got)) == pytest.approx(real, rel=1e-15, abs=1e-15)
        # the wire's R element is the rest of the tension
        got = damper_force(x, r, K, C, "smooth_cable", ops)
        assert float(np.squeeze(got)) == pytest.approx(cable - K * stretch, rel=1e-14, abs=1e-14)


def test_the_cable_is_pull_only_at_most_three_springs_and_s_plus_d_for_small_d():
    """The published cable law's properties over a grid of states: 0 ≤ T ≤ 3 S, T rises with
    D (a damper, never a negative one), and T = S + D for small D, the error of third order:
    −D³/(2S²) shortening, −D³/(8S²) lengthening (the binomial series of the roots; measured
    within 1.1e-6 of it at |D| = 1e-3 S, the next term's D²/S²)."""
    s = 3.0
    d = np.concatenate([-np.logspace(3, -6, 400), [0.0], np.logspace(-6, 3, 400)])
    t = tension(np.full_like(d, s / K), d / C, K, C, "smooth_cable", np)
    assert np.all(t >= 0.0) and np.all(t <= 3.0 * s)
    assert np.all(np.diff(t) > 0.0)
    for dd, third in ((-1e-3 * s, -1.0 / (2.0 * s * s)), (1e-3 * s, -1.0 / (8.0 * s * s))):
        t1 = float(tension(s / K, dd / C, K, C, "smooth_cable"))
        assert (t1 - (s + dd)) / dd**3 == pytest.approx(third, rel=1e-4)
