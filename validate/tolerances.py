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
}


def tolerance(name: str) -> Tolerance:
    """The tolerance called ``name`` (a key of :data:`TOLERANCES`)."""
    return TOLERANCES[name]
