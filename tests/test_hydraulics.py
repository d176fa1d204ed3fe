"""The hydraulic drive (issue 19): graph = ODE, causality, power balance, hydraulic natural
frequency, steady state, stiff-oil limit, bad parameters. No engine simulates hydraulics: the
references are the physics (validate.stages.hydraulic_checks, written independently of
bgcrane.hydraulics)."""

from __future__ import annotations

import numpy as np
import pytest

from bgcrane.bondgraph import assign_causality
from bgcrane.errors import InputError, ModelFileError
from bgcrane.graphs.hydraulic import crane_hydraulic
from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.parameters import hydraulics_path
from bgcrane.hydraulics.plants import CylinderBench, HydraulicCrane
from bgcrane.hydraulics.solve import simulate
from validate.stages import hydraulic_checks as hc

H = load_hydraulics()


@pytest.fixture(scope="module")
def crane():
    return HydraulicCrane()


def test_bench_graph_equals_the_node_equations():
    # Measured: 2.6e-15 (oil), 4.8e-16 (the load), largest relative over 20 states.
    err = hc.graph_error(CylinderBench(H, "boom_cylinder", hc.BENCH_MASS_KG), states=20)
    assert err["oil"] <= 3e-13 and err["mechanics"] <= 5e-14


def test_crane_graph_equals_the_node_equations(crane):
    # The circuit's rates, relative: measured 1.3e-15. The joints in the graph's own terms
    # (ṗ against M q̈ + Ṁ θ̇, relative to the larger term) and the payload: measured 3.9e-15.
    err = hc.graph_error(crane, states=8, seed=1)
    assert err["oil"] <= 1.3e-13 and err["mechanics"] <= 4e-13


def test_areas_and_holding_at_full_outreach(crane):
    # The bores of models/crane_hydraulics.toml: holding the 20 t ball at full outreach (luff
    # 0, knuckle 0) takes 2.00 MN on the boom cylinder and 3.96 MN on the jib's (the crane's
    # statics, models/README.md), i.e. 15.9 and 20.2 MPa on the pistons, below the relief.
    boom, jib = H.cylinders["boom_cylinder"], H.cylinders["jib_cylinder"]
    assert boom.area_a_m2 == pytest.approx(np.pi * 0.40**2 / 4, rel=1e-15)
    assert boom.area_b_m2 == pytest.approx(np.pi * (0.40**2 - 0.25**2) / 4, rel=1e-15)
    assert jib.area_b_m2 == pytest.approx(np.pi * (0.50**2 - 0.30**2) / 4, rel=1e-15)
    x = crane.holding_state([0.0, 0.0, 0.0])
    p = crane.circuit.pressures(x[12:], crane.pistons(x[:6], x[6:12])[0])
    assert p["boom_cylinder.A"] / 1e6 == pytest.approx(15.9, abs=0.05)
    assert p["jib_cylinder.A"] / 1e6 == pytest.approx(20.2, abs=0.05)
    assert max(p.values()) < H.relief.cracking_pressure_pa
    # at rest there: the circuit holds the crane (no joint accelerates)
    assert np.max(np.abs(crane.rhs(0.0, x, {})[6:9])) < 1e-9


def test_crane_causality_is_integral_without_loops(crane):
    a = assign_causality(crane_hydraulic(crane.circuit, crane.system))
    assert a.derivative == [] and a.loops == [] and a.arbitrary == []
    # IC (6), wire (3), payload (3); 9 oil nodes; 3 spools × (position, momentum).
    assert a.states == 6 + 3 + 3 + 9 + 6
    chambers = [p for p in a.integral if p.startswith("C_") and p.endswith(".oil")]
    assert len(chambers) == 9


def test_power_balance_closes_at_every_instant(crane):
    # pump = losses + d/dt(oil) + d/dt(end stops) + work into the tank + work on the crane:
    # measured 4.3e-16 of the largest term. d/dt(oil) from the node rates and the walls is the
    # rate of the oil's energy function: central differences along the motion agree to
    # 7.7e-8 of the largest term (their truncation); the power into the crane less its
    # wire's damping is the rate of the crane's energy to 2.9e-10.
    err = hc.instant_power_error(crane)
    assert err["balance"] <= 5e-14
    assert err["oil_rate"] <= 1e-6
    assert err["mechanics_rate"] <= 3e-9


def test_energy_balance_closes_over_a_run():
    # Radau at rtol 1e-9: |ΔE − (W_pump − W_loss − W_tank)| / W_pump measured 1.1e-11.
    bench = CylinderBench(H, "boom_cylinder", hc.BENCH_MASS_KG)
    x0 = bench.holding_state(1.0, supply_pa=2e7)
    r = simulate(bench, x0, hc.lift_commands, 3.0, samples=31)
    balance = r["pump_work"] - r["loss_work"] - r["tank_work"]
    closure = np.max(np.abs(r["energy"] - r["energy"][0] - balance)) / r["pump_work"][-1]
    assert closure <= 1e-9
    assert r["pump_work"][-1] > 1e5  # it did lift: 0.5 MJ


@pytest.mark.parametrize("cylinder", ["boom_cylinder", "jib_cylinder"])
def test_hydraulic_natural_frequency(cylinder):
    # ω_h against the linearised locked bench at four positions: measured 5.6e-10 (6-14 Hz).
    worst, rows = hc.natural_frequency_error(H, cylinder)
    assert len(rows) == 4 and worst <= 6e-8


def test_steady_state_of_a_fully_open_valve():
    # Measured: 1.6e-8 after 7 s (the start's oscillation, decayed; 7e-5 after 4 s).
    r = hc.steady_state(H)
    assert r.residual < 1e-9
    assert r.error <= 1.6e-6
    v, p_pump = r.solved[:2]
    assert 0.05 < v < 0.2 and p_pump < H.pump.compensator_pressure_pa / 1e6  # full flow


def test_stiff_oil_limit():
    # The same valve commands with stiffer and stiffer oil: the piston's path converges to the
    # incompressible one, the differences shrinking about tenfold per tenfold β (the
    # compressibility's share of the flow, ∝ 1/β). Measured 2.2e-3, 2.4e-4, 2.3e-5 m.
    diffs = hc.stiff_limit(H)
    assert diffs[1] < diffs[0] / 5 and diffs[2] < diffs[1] / 5


def test_end_stop_holds_the_piston():
    # The bench's boom cylinder driven into its top stop with the valve open: the pump's
    # compensator then holds the line at about 27.5 MPa, so the stop carries
    # F = p_A A_A − p_B A_B − m g and the piston sits F / k beyond the stroke (k = 1e9 N/m:
    # 2.4 mm); the energy balance, the stop's energy included, still closes.
    bench = CylinderBench(H, "boom_cylinder", hc.BENCH_MASS_KG)
    c = bench.cylinder
    r = simulate(bench, bench.holding_state(2.7, supply_pa=2e7), hc.lift_commands, 6.0, samples=61)
    s_end = r["x"][-1, 0]
    force = (
        r["pressure.boom_cylinder.A"][-1] * c.area_a_m2
        - r["pressure.boom_cylinder.B"][-1] * c.area_b_m2
        - hc.BENCH_MASS_KG * 9.81
    )
    assert 1e-3 < s_end - c.stroke_m < 4e-3
    # Measured: δ = F/k to 2.9e-13, at rest to 1.9e-15 m/s, the balance to 3.8e-11.
    assert s_end - c.stroke_m == pytest.approx(force / c.end_stop_stiffness_n_m, rel=3e-11)
    assert abs(r["x"][-1, 1]) < 1e-12
    balance = r["pump_work"] - r["loss_work"] - r["tank_work"]
    closure = np.max(np.abs(r["energy"] - r["energy"][0] - balance)) / r["pump_work"][-1]
    assert closure <= 4e-10


def test_bad_parameters_are_named(tmp_path):
    text = hydraulics_path().read_text()

    def broken(old, new):
        p = tmp_path / "h.toml"
        assert old in text
        p.write_text(text.replace(old, new, 1))
        with pytest.raises(ModelFileError) as exc:
            load_hydraulics(p)
        return str(exc.value)

    assert "dead_volume_a_m3" in broken("dead_volume_a_m3 = 8.0e-3", "dead_volume_a_m3 = -1e-3")
    assert "area_gradient_m2_m" in broken("area_gradient_m2_m = 0.04", "area_gradient_m2_m = 0.0")
    assert "rod_diameter_m" in broken("rod_diameter_m = 0.25", "rod_diameter_m = 0.45")
    assert "compensator_pressure_pa" in broken(
        "compensator_pressure_pa = 27.0e6", "compensator_pressure_pa = 31.0e6"
    )
    assert "counterbalance.boom_cylinder.cracking_pressure_pa" in broken(
        "cracking_pressure_pa = 24.0e6", "cracking_pressure_pa = 34.0e6"
    )
    assert "max_force_n" in broken("piston_diameter_m = 0.50", "piston_diameter_m = 0.60")
    assert "valve" in broken('valve = "slew"', 'valve = "winch"')
    assert "kind" in broken('kind = "pressure_compensated"', 'kind = "gear"')
    bench = CylinderBench(H, "boom_cylinder", hc.BENCH_MASS_KG)
    x = bench.holding_state(1.0)
    with pytest.raises(InputError, match="valve 'luff'"):
        bench.rhs(0.0, x, {"luff": 1.5})
    x[2 + bench.circuit.index["luff.spool"]] = 0.02
    with pytest.raises(InputError, match="spool position of valve 'luff'"):
        simulate(bench, x, hc.lift_commands, 0.1)
    with pytest.raises(InputError, match="relief"):
        bench.holding_state(1.0, supply_pa=40e6)
    with pytest.raises(InputError, match="jib_cylinder"):
        HydraulicCrane().holding_state([0.0, -0.1, 0.2])  # 40 MPa to hold the jib there
