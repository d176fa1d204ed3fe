"""The counterbalance (over-centre) valves of models/crane_hydraulics.toml, by hand: out of the
piston-side chamber A only when p_A + ψ p_B exceeds the cracking pressure (ψ = 5, the pilot
ratio: the rod side's pressure, which the pump raises to lower the load, opens it), fully open
a band higher; into A through its check valve. Then the valve's purpose: it holds the 20 t
payload at full outreach with the lines drained to the tank."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.plants import HydraulicCrane

H = load_hydraulics()
MPA = 1e6


def test_the_shipped_valves_are_the_ones_worked_out_here():
    for name, crack in (("boom_cylinder", 24.0 * MPA), ("jib_cylinder", 27.0 * MPA)):
        v = H.counterbalance[name]
        assert (v.cracking_pressure_pa, v.full_open_band_pa, v.pilot_ratio) == (crack, 2 * MPA, 5.0)
        assert v.max_area_m2 == v.check_area_m2 == 4e-4
        assert v.check_cracking_pressure_pa == 0.2 * MPA


#: (drop line → A, p_A, p_B) [MPa] and the open area [m²] of the boom's valve, by hand
#: (p_crack 24 MPa, band 2 MPa, ψ 5; the check valve 0.2 MPa, fully open at 0.4 MPa).
CASES = (
    # holding: p_A + 5 p_B = 15.9 < 24: closed, whatever the drop out of A
    (-15.9, 15.9, 0.0, 0.0),
    # lowering: the pump raises p_B; p_A + 5 p_B = 15 + 9 = 24 is just the cracking pressure
    (-15.0, 15.0, 1.8, 0.0),
    # 15 + 10 = 25: half the band, half open
    (-15.0, 15.0, 2.0, 2e-4),
    # 15 + 12 = 27: past the band, fully open
    (-15.0, 15.0, 2.4, 4e-4),
    # a high load pressure alone opens it (thermal relief of a trapped chamber): 25 MPa is
    # half the band above the cracking pressure
    (-25.0, 25.0, 0.0, 2e-4),
    # oil pushed into A: the check valve, 0.3 MPa = 1.5 × its cracking drop, half open ...
    (0.3, 15.9, 0.0, 2e-4),
    # ... closed below its cracking drop, fully open at twice it (the pilot plays no part)
    (0.1, 15.0, 2.4, 0.0),
    (0.5, 0.0, 0.0, 4e-4),
)


@pytest.mark.parametrize(("drop", "p_a", "p_b", "area"), CASES)
def test_the_opening_by_hand(drop, p_a, p_b, area):
    v = H.counterbalance["boom_cylinder"]
    # Measured: exact (0) on these cases; 1e-18 m² leaves room for a last digit of 2e-4.
    assert v.area(drop * MPA, p_a * MPA, p_b * MPA) == pytest.approx(area, abs=1e-18)


def test_the_valves_hold_the_payload_at_full_outreach():
    """The crane at rest at full outreach with the 20 t ball, the directional valves centred
    and the lines between them and the counterbalance valves at the tank's pressure (as after
    a burst hose): the piston sides hold 15.9 and 20.2 MPa and no oil passes either valve."""
    crane = HydraulicCrane()
    x = crane.holding_state([0.0, 0.0, 0.0])
    s, _ = crane.pistons(x[:6], x[6:12])
    p = crane.circuit.pressures(x[12:], s)
    for name in ("boom_cylinder", "jib_cylinder"):
        assert p[f"{name}.line"] == 0.0 and p[f"{name}.A"] > 15 * MPA
    _, _, _, w = crane.circuit.evaluate(x[12:], s, np.zeros_like(s), 0.0, np.zeros(3), parts=True)
    assert w["counterbalance"] == 0.0
