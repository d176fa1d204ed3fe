"""Active heave compensation at sea: the cases of a sea state and what the compensation gains.

:func:`ahc_case` puts the crane with a winch on the supply vessel in an irregular sea (the
payload hanging at rest under the sheave at t = 0), ready for the
:class:`bgcrane.control.ahc.AhcController`; :func:`heave_reduction` is the compensation's KPI.
"""

from __future__ import annotations

import math

import numpy as np

from bgcrane.control.ahc import AhcController
from bgcrane.control.lift import LIFT_START, HoldController
from bgcrane.crane.system import CraneSystem
from bgcrane.crane.winch import Winch
from bgcrane.errors import InputError
from bgcrane.scenarios import VESSEL_MOUNT_M, on_vessel
from bgcrane.sea.vessel import IrregularSea, MotionTable, Mount

__all__ = ["AHC_HOLD", "AhcCase", "ahc_case", "heave_reduction"]


#: The ``ahc_hold`` case: JONSWAP Hs 2.5 m, Tp 8 s in head seas (180°, the heading a vessel
#: keeps for a lift: least roll), 10 minutes, the 20 t ball hanging 5 m of wire below the
#: sheave (a pendulum of 4.5 s, off the waves' peak: with 15 m, 7.8 s, it swings at the
#: peak and its sway's vertical motion, which a plumb-line estimate cannot see, dominates).
AHC_HOLD = {"hs_m": 2.5, "tp_s": 8.0, "heading_deg": 180.0, "duration_s": 600.0, "payout_m": 5.0}


class AhcCase:
    """A crane with a winch on the supply vessel in an irregular sea, the payload hanging at
    rest under the sheave at t = 0 (relative to the deck), ready for :class:`AhcController`.

    Attributes:
        system: the :class:`bgcrane.crane.system.CraneSystem` (vessel: the sea's
            :class:`bgcrane.sea.vessel.MotionTable`, winch), q0, v0 (7,), z_ref_m (the payload's
            initial world height), sea (the :class:`bgcrane.sea.vessel.IrregularSea`),
            duration_s.
    """

    def __init__(self, system, q0, v0, sea, duration_s, hold=None):
        self.system, self.q0, self.v0, self.sea = system, q0, v0, sea
        self.duration_s = float(duration_s)
        self.z_ref_m = float(q0[5])
        self.hold = hold

    def controller(self, on: bool = True, **gains) -> AhcController:
        """The heave compensation on or off (the winch holding its length), for this case."""
        c = AhcController(
            self.system, z_ref_m=self.z_ref_m, dt_s=1e-3, on=on, hold=self.hold, **gains
        )
        return c.start(self.q0[6])


def ahc_case(
    hs_m: float = AHC_HOLD["hs_m"],
    tp_s: float = AHC_HOLD["tp_s"],
    *,
    heading_deg: float = AHC_HOLD["heading_deg"],
    duration_s: float = AHC_HOLD["duration_s"],
    payout_m: float = AHC_HOLD["payout_m"],
    seed: int = 0,
    winch=None,
    wire_semantics: str = "smooth_cable",
    rao=None,
    payload_kg: float | None = None,
    pose_rad=None,
) -> AhcCase:
    """The :class:`AhcCase` of a sea state (defaults: :data:`AHC_HOLD`).

    Args:
        payload_kg: the payload's mass [kg] (default: the equipment's, 20 t); the hold
            controller compensates its static weight.
        pose_rad: the crane's held (slew, luff, knuckle) [rad] (default: the lift's start,
            :data:`bgcrane.control.lift.LIFT_START`).

    Raises:
        InputError: a sea state the RAO table cannot carry, a payout outside the winch's
            range, a payload mass that is not positive, a pose that is not 3 angles.
    """
    winch = Winch() if winch is None else winch
    if not (winch.min_length_m <= payout_m <= winch.capacity_m):
        raise InputError("payout_m", "a length within the winch's range", payout_m)
    sea = IrregularSea(
        hs_m, tp_s, heading_deg, seed=seed, rao=rao, mount=Mount(np.array(VESSEL_MOUNT_M))
    )
    table = MotionTable(sea, duration_s + 1.0)
    system = CraneSystem(wire_semantics=wire_semantics, vessel=table, winch=winch)
    system.rest_length_m = float(payout_m)  # the hanging state's wire (q[6] from then on)
    hold = None
    if payload_kg is not None or pose_rad is not None:
        if payload_kg is not None:
            if not (isinstance(payload_kg, int | float) and math.isfinite(payload_kg)
                    and payload_kg > 0):  # fmt: skip
                raise InputError("payload_kg", "a positive mass [kg]", payload_kg)
            system.mass_kg = float(payload_kg)
        hold = HoldController(system, LIFT_START if pose_rad is None else pose_rad)
    pose = LIFT_START if hold is None else hold.pose_rad
    q0, v0 = on_vessel(table, *system.hanging_state(pose))
    return AhcCase(
        system, np.array([*q0, payout_m]), np.array([*v0, 0.0]), sea, duration_s, hold=hold
    )


def heave_reduction(z_off, z_on) -> float:
    """1 − σ(z_on) / σ(z_off): the KPI of heave compensation (payload heights [m])."""
    return float(1.0 - np.std(z_on) / np.std(z_off))
