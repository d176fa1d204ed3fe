"""The crane's winch: the wire's unstretched length paid out and hauled in by a drum.

The winch is a drive with an ideal rate: the paid-out length L₀ (the wire's unstretched
length from the sheave, [m]) and its rate L̇₀ are states of the crane, and the drive's
command is the payout acceleration L̈₀ [m/s²], held over each step like the other efforts
(:class:`bgcrane.crane.system.CraneSystem` with ``winch=``). The drive keeps within its
limits by what it commands (:meth:`Winch.limit`): acceleration, speed and power, the power
being that of the wire on the drum, F L̇₀ (F the tension). Its energy is accounted: the
winch delivers −F L̇₀ to the crane, wire and payload (hauling in against the tension puts
energy in). In bond-graph terms the drum is a TF of ratio r (drum radius) from the drum's
torque and speed to the wire's force and payout speed, L̇₀ = r ω.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bgcrane.errors import InputError
from bgcrane.laws.wire import FLOAT_OPS

__all__ = ["Winch"]


@dataclass(frozen=True)
class Winch:
    """The winch's drum and drive limits (defaults: an offshore crane's heave-compensating
    winch of the 20 t class, 2.5 m/s and 3 m/s² at up to 1 MW).

    Attributes:
        drum_radius_m: r [m] (L̇₀ = r ω, the drum torque T = r F).
        max_speed_m_s: the largest payout or haul-in speed |L̇₀| [m/s].
        max_accel_m_s2: the largest |L̈₀| [m/s²].
        max_power_w: the largest |F L̇₀| [W].
        capacity_m: the wire on the drum: L₀ must stay within [min_length_m, capacity_m] [m].
        min_length_m: the shortest paid-out length [m] (the hook at the sheave).

    Raises:
        InputError: a limit that is not a positive finite number, or capacity ≤ min length.
    """

    drum_radius_m: float = 0.6
    max_speed_m_s: float = 2.5
    max_accel_m_s2: float = 3.0
    max_power_w: float = 1e6
    capacity_m: float = 200.0
    min_length_m: float = 1.0

    def __post_init__(self):
        for name in (
            "drum_radius_m",
            "max_speed_m_s",
            "max_accel_m_s2",
            "max_power_w",
            "capacity_m",
            "min_length_m",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"Winch.{name}", "a positive number", value)
            if not (math.isfinite(value) and value > 0.0):
                raise InputError(f"Winch.{name}", "a positive finite number", value)
            object.__setattr__(self, name, float(value))
        if self.capacity_m <= self.min_length_m:
            raise InputError(
                "Winch.capacity_m", f"more than min_length_m = {self.min_length_m:g} m",
                self.capacity_m,
            )  # fmt: skip

    def limit(self, accel, speed, tension, dt: float, ops=None, limits=None):
        """The command the drive can follow over a step of dt [s]: ``accel`` [m/s²] clipped
        so that the speed at the step's end |L̇₀ + dt L̈₀| ≤ the speed limit (the smaller of
        max_speed and max_power / F), then to |L̈₀| ≤ max_accel (which wins when both
        cannot hold: the drive brakes no harder than that). Elementwise (floats, or the code
        generator's tracers with its ``ops``).

        Args:
            accel: the commanded L̈₀ [m/s²]. speed: L̇₀ now [m/s]. tension: F now [N].
            dt: the step [s] (the command is held over it).
            ops: math hooks with ``minimum`` and ``maximum`` (default: Python floats').
            limits: (max speed, max acceleration, max power) to use instead of the
                attributes (a compiled kernel's inputs).

        Returns:
            (the command to apply, whether it was limited) with floats; with other ``ops``
            the command only.
        """

        o = FLOAT_OPS if ops is None else ops
        vmax, amax, pmax = (
            (self.max_speed_m_s, self.max_accel_m_s2, self.max_power_w)
            if limits is None
            else limits
        )
        # max_power / max(F, max_power / max_speed): the power's speed limit, never above
        # max_speed (and no division by a slack wire's zero).
        cap = pmax / o.maximum(tension, pmax / vmax)
        inv_dt = 1.0 / dt
        a = o.minimum(o.maximum(accel, (-cap - speed) * inv_dt), (cap - speed) * inv_dt)
        a = o.minimum(o.maximum(a, -amax), amax)
        if ops is None:
            return a, a != accel
        return a
