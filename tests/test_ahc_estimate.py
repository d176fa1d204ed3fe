"""The heave compensation's payload estimate from what it measures (bgcrane.control.ahc): a plumb
line, z_est = z_t − L₀ − F / k, the sheave's height less the paid-out wire and its elastic
stretch read from the load cell. For a payload hanging at rest under the sheave the estimate
is its true height, whatever its mass and the wire's length (the stretch m g / k changes with
both), so the winch is asked for nothing."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.control.ahc import AhcController
from bgcrane.control.lift import LIFT_START
from bgcrane.crane.system import CraneSystem
from bgcrane.crane.winch import Winch
from bgcrane.scenarios import VESSEL_MOUNT_M, on_vessel
from bgcrane.sea.vessel import MotionTable, Mount, RegularMotion


def _hanging(mass_kg: float, payout_m: float):
    """The crane on a deck at rest (at the shipped mount, 4.5 m above the ship's reference
    point), the payload hanging at rest on ``payout_m`` of wire."""
    still = RegularMotion((0.0,) * 6, (1.0,) * 6, mount=Mount(np.array(VESSEL_MOUNT_M)))
    system = CraneSystem(wire_semantics="physical", vessel=MotionTable(still, 5.0), winch=Winch())
    system.mass_kg = mass_kg
    system.rest_length_m = payout_m
    q0, v0 = on_vessel(system.vessel, *system.hanging_state(LIFT_START))
    return system, np.array([*q0, payout_m]), np.array([*v0, 0.0])


@pytest.mark.parametrize(("mass_kg", "payout_m"), [(20000.0, 5.0), (5000.0, 12.0)])
def test_the_estimate_of_a_hanging_payload_is_its_height(mass_kg, payout_m):
    system, q, v = _hanging(mass_kg, payout_m)
    c = AhcController(system, z_ref_m=float(q[5]), dt_s=1e-3).start(q[6])
    tip_z, tip_vz, tip_az, tension = c.measure(0.0, q, v)
    # What the instruments read: the sheave at rest, the load cell the payload's weight.
    assert tip_vz == 0.0 and tip_az == 0.0
    # (measured 7.9e-14 relative: the wire's length from the crane's geometry, 1e-12 bounds it)
    assert tension == pytest.approx(mass_kg * 9.81, rel=1e-12)
    stretch = tension / system.stiffness_n_m
    assert stretch > 1e-3  # the stretch the estimate must take off: 48 mm and 12 mm here
    # At rest (L̇₀ = 0, ż_t = a_t = 0) the demand is K_v K_z (z_est − z_ref).
    demand = c.winch_demand(0.0, tip_z, tip_vz, tip_az, q[6], 0.0, tension)
    z_est = c.z_ref_m + demand / (c.kv * c.kz)
    # Measured: 0 here (exact); 1e-12 m bounds the round-off of a height of metres, far below
    # the stretch a wrong estimate would miss (mm).
    assert abs(z_est - q[5]) <= 1e-12
    # the same estimate with the wire's stretch 1 mm more: a payload 1 mm lower
    lower = c.winch_demand(0.0, tip_z, 0.0, 0.0, q[6], 0.0, tension + 1e-3 * system.stiffness_n_m)
    # (measured 5.5e-13 relative: 1 mm out of a height of metres; 1e-9 bounds it)
    assert (c.z_ref_m + lower / (c.kv * c.kz)) - q[5] == pytest.approx(-1e-3, rel=1e-9)
