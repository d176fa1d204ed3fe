"""Every tolerance the harness applies, in one table, each with the reason for its size."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TOLERANCES", "Tolerance", "tolerance"]


@dataclass(frozen=True)
class Tolerance:
    """A tolerance and why it has that size.

    Attributes:
        value: the bound (relative unless the reason says otherwise).
        reason: one sentence a reviewer can check.
    """

    value: float
    reason: str


TOLERANCES: dict[str, Tolerance] = {
    "static": Tolerance(
        1e-10,
        "Relative to the reference's largest norm over the samples. Both sides evaluate the "
        "same sums in double precision (round-off ~1e-15 x the number of terms); 1e-10 leaves "
        "four orders of margin while a wrong digit in any mass, inertia, axis or origin of the "
        "URDF shows at 1e-6 or above.",
    ),
    "closed_form": Tolerance(
        1e-10,
        "Closed form against the generic builder, same reasoning as 'static': both are exact "
        "expressions of the same Lagrangian, differing only by round-off.",
    ),
    "symmetry": Tolerance(
        1e-12,
        "max |M - Mᵀ| / max |M|: the generic builder forms M from one composite inertia per "
        "pair, so asymmetry is pure round-off (~1e-16).",
    ),
    "skew": Tolerance(
        1e-7,
        "|(Ṁ - 2C) + (Ṁ - 2C)ᵀ| / (|M| |q̇|) with Ṁ from an independent central difference "
        "of M along the direction of q̇ (step 1e-5 rad): truncation O(h²) ~ 1e-10 and "
        "round-off O(ε/h) ~ 1e-11 relative; 1e-7 leaves three orders of margin, while a "
        "wrong C term is O(1).",
    ),
    "rnea_aba": Tolerance(
        1e-10,
        "|rnea(q, v, aba(q, v, τ)) - τ| / |τ|: a solve with a well-conditioned M (cond < 1e6 "
        "here) loses at most ~1e-10 relative.",
    ),
    "trajectory": Tolerance(
        1e-8,
        "Max joint-angle difference [rad] between native and MuJoCo over the run, same "
        "integrator and step: both take the same stage evaluations of the same equations, so "
        "they differ by round-off amplified by the motion's sensitivity (measured ~1e-14 rad "
        "over 10 s); 1e-8 rad is the issue's bound and still catches any modelling change.",
    ),
    "trajectory_lift": Tolerance(
        1e-10,
        "Max joint-angle difference [rad] in the closed-loop crane runs (lift, slack wire): the "
        "PD loop contracts differences, so only round-off accumulates (measured ~1e-15 rad); "
        "1e-10 rad leaves four orders of margin.",
    ),
    "payload": Tolerance(
        1e-8,
        "Max distance [m] between the native and MuJoCo payload centres: the payload hangs "
        "~25 m from the pedestal, so 1e-8 m is the joint bound times the lever arm with "
        "margin (measured ~1e-14 m).",
    ),
    "energy_drift": Tolerance(
        1e-6,
        "max |E(t) − E(0)| / max T over 10 s of an undamped, unactuated run with RK4 at "
        "dt = 1e-3 s: RK4's O(dt⁴) energy error for these smooth motions is ~1e-12 (measured "
        "~7e-13); 1e-6 is the issue's bound.",
    ),
    "drift_ratio": Tolerance(
        10.0,
        "Native energy drift divided by MuJoCo's on the same scenario, integrator and step: "
        "the same method should drift alike; a ratio above 10 means the native integrator "
        "is worse than MuJoCo's (the issue's bound).",
    ),
    "budget_ratio": Tolerance(
        10.0,
        "Native energy-budget residual divided by MuJoCo's, same scenario, integrator and step "
        "(used for Euler, whose residual is first order and large by nature): the same "
        "method should leave the same residual; above 10 the native one is worse.",
    ),
    "reference_drift": Tolerance(
        1e-9,
        "Energy drift of the adaptive DOP853 reference (rtol = atol = 1e-12) relative to the "
        "largest kinetic energy: ~1e-11 measured; 1e-9 is the issue's bound.",
    ),
    "budget": Tolerance(
        1e-6,
        "max |E(t) − E(0) − W_act(t) + W_diss(t)| / energy scale with RK4 at 1e-3 s: zero "
        "for the exact solution of the held-control system, so it is integration plus "
        "quadrature error, O(dt⁴) (measured 1e-12 .. 2e-8).",
    ),
    "budget_slack": Tolerance(
        1e-3,
        "The energy budget when the wire goes slack: the wire force has a kink at l = l0 "
        "that RK4 steps across, dropping to first order for those steps (measured 7e-5).",
    ),
}


def tolerance(name: str) -> Tolerance:
    """The tolerance called ``name`` (a key of :data:`TOLERANCES`)."""
    return TOLERANCES[name]
