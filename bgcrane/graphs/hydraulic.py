"""Bond graphs of the hydraulic drive: the circuit of :class:`bgcrane.hydraulics.circuit.Circuit`
(pump, relief, valves, counterbalance valves, chambers, cylinders, slew motor) on a test
bench (a cylinder lifting a mass) or on the crane of seed Figure 14.

Every oil node is a 0-junction with its :class:`~bgcrane.hydraulics.chamber.Chamber`; every
orifice, leak or relief valve a 1-junction between two nodes with a conductance R (effort in:
the work-pressure drop; flow out); a cylinder's piston a 1-junction (rate ṡ) with the TFs of
its areas onto the chambers' walls, its friction R, its end stops (a modulated C and its
damper R); the slew motor a TF (displacement/2π) from a 1-junction between its two lines to
its shaft. The spools are mass-spring-damper 1-junctions driven by the command (an MSe);
their positions modulate the orifices' areas (signals, no flow force). The laws are those of
:mod:`bgcrane.hydraulics` and :mod:`bgcrane.laws.oil`: one source.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    C,
    Df,
    I,
    ModulatedC,
    OneJunction,
    R,
    Se,
    ZeroJunction,
    scalar,
)
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.two_ports import MTF, TF
from bgcrane.crane.cylinders import planar_triangle
from bgcrane.graphs.seed import crane_with_wire
from bgcrane.hydraulics.chamber import Chamber
from bgcrane.hydraulics.parameters import check_valve_area

__all__ = ["add_circuit", "crane_hydraulic", "cylinder_bench"]


def _r(name: str, law) -> R:
    # scalar(): a float on the reference path, the tracer itself on the compiled path
    return R(name, flow_fn=lambda e, env: np.array([law(scalar(e[0]), env)]))


def add_circuit(g: BondGraph, circuit: Any, positions: dict[str, Any]) -> dict[str, OneJunction]:
    """Add ``circuit`` (a :class:`bgcrane.hydraulics.circuit.Circuit`) to ``g``.

    Args:
        g: the graph.
        circuit: the circuit.
        positions: cylinder name -> s(env), its piston position [m] as a function of the env.

    Returns:
        The 1-junctions the caller drives with the mechanical side: '1_s_<cylinder>' (flow ṡ
        [m/s]) per cylinder and, with the slew motor, '1_motor' (motor shaft rate [rad/s]).
    """
    h = circuit.h
    o = h.oil
    beta = o.bulk_modulus_pa
    nodes: dict[str, ZeroJunction] = {}
    chambers: dict[str, Chamber] = {}
    # Drawing positions: the supply at the origin (pump line above the tank), each actuator
    # a block of rows above it (valve edges, its oil volumes, its piston or shaft, its spool).

    def node(name: str, volume: Any, at: tuple[float, float], side: float = 2.4) -> None:
        nodes[name] = g.add(ZeroJunction(f"0_{name}"), at=at)
        chambers[name] = g.add(Chamber(f"C_{name}", beta, volume), at=(at[0] + side, at[1]))
        g.connect(nodes[name], (chambers[name], "oil"), name=f"oil_{name}")

    def pressure(name: str, env) -> float:
        ch = chambers[name]
        return ch.pressure(scalar(env.state(ch.name)[0]), ch.volume_m3(env))

    tank = g.add(ZeroJunction("0_tank"), at=(0.0, -5.0))
    g.connect(g.add(Se("p_tank", o.work(h.tank_pressure_pa)), at=(-2.4, -5.0)), tank, name="tank")

    def edge(
        up: str | None,
        down: str | None,
        name: str,
        law,
        at: tuple[float, float],
        r_at: tuple[float, float] | None = None,
    ) -> None:
        j = g.add(OneJunction(f"1_{name}"), at=at)
        g.connect(tank if up is None else nodes[up], j, name=f"{name}_in")
        g.connect(j, tank if down is None else nodes[down], name=f"{name}_out")
        r_at = (at[0], at[1] - 1.1) if r_at is None else r_at
        g.connect(j, g.add(_r(f"R_{name}", law), at=r_at), name=f"{name}_R")

    node("pump", h.pump.line_volume_m3, (0.0, 0.0), side=-2.4)
    pump = h.pump
    jp = g.add(OneJunction("1_pump"), at=(-1.2, -2.5))
    g.connect(tank, jp, name="pump_suction")
    g.connect(jp, nodes["pump"], name="pump_outlet")
    g.connect(
        g.add(
            MSF(
                "pump",
                lambda env: (
                    pump.displacement_ratio(pressure("pump", env) - h.tank_pressure_pa)
                    * pump.displacement_flow_m3_s
                ),
            ),
            at=(-3.4, -2.5),
        ),
        jp,
        name="pump_flow",
    )
    edge(
        "pump", None, "relief", lambda e, env: h.relief.flow(o, e, h.tank_pressure_pa), (1.5, -2.5)
    )
    edge("pump", None, "pump_leak", lambda e, env: pump.leakage_m3_s_pa * e, (4.5, -2.5))

    def spool(valve: Any, y: float) -> C:
        j = g.add(OneJunction(f"1_spool_{valve.name}"), at=(-5.0, y))
        drive = valve.spring_n_m * valve.spool_stroke_m
        g.connect(
            g.add(
                MSE(f"u_{valve.name}", lambda env: drive * env.input(valve.name)),
                at=(-7.4, y),
            ),
            j,
            name=f"drive_{valve.name}",
        )
        g.connect(j, g.add(I(f"I_spool_{valve.name}", valve.spool_mass_kg), at=(-5.0, y + 1.6)))
        c = g.add(C(f"C_spool_{valve.name}", 1.0 / valve.spring_n_m), at=(-5.0, y - 1.6))
        g.connect(j, c)
        g.connect(j, g.add(R(f"R_spool_{valve.name}", valve.damper_n_s_m), at=(-2.6, y)))
        return c

    def valve_edges(valve: Any, a: str, b: str, y: float) -> None:
        c = spool(valve, y + 3.0)

        def opening(k: int):
            def law(e: float, env) -> float:
                return o.orifice(valve.areas(scalar(env.state(c.name)[0]))[k], e)

            return law

        vn = valve.name
        edge("pump", a, f"{vn}_PA", opening(0), (5.0, y), (5.0, y + 1.1))
        edge(a, None, f"{vn}_AT", opening(3), (7.5, y - 1.2), (7.5, y - 2.3))
        edge("pump", b, f"{vn}_PB", opening(2), (5.0, y + 6.0), (5.0, y + 7.1))
        edge(b, None, f"{vn}_BT", opening(1), (7.5, y + 4.8), (6.0, y + 4.0))

    out: dict[str, OneJunction] = {}
    y = 3.0
    for cyl in circuit.cylinders:
        cn = cyl.name
        s_of = positions[cn]
        cbv = h.counterbalance.get(cn)
        if cbv is not None:
            node(f"{cn}.line", cbv.line_volume_m3, (11.0, y))
        node(
            f"{cn}.A",
            lambda env, s_of=s_of, cyl=cyl: cyl.volumes(s_of(env))[0],
            (11.0, y + 3.0 if cbv is not None else y),
        )
        node(
            f"{cn}.B",
            lambda env, s_of=s_of, cyl=cyl: cyl.volumes(s_of(env))[1],
            (11.0, y + 6.0),
        )
        valve_edges(h.valves[cyl.valve], f"{cn}.line" if cbv else f"{cn}.A", f"{cn}.B", y)
        if cbv is not None:

            def cb_law(e: float, env, cbv=cbv, cn=cn) -> float:
                area = cbv.area(e, pressure(f"{cn}.A", env), pressure(f"{cn}.B", env))
                return o.orifice(area, e)

            edge(
                f"{cn}.line", f"{cn}.A", f"{cn}_counterbalance", cb_law, (9.5, y + 1.5),
                (13.2, y + 1.5),
            )  # fmt: skip
        edge(
            f"{cn}.A",
            f"{cn}.B",
            f"{cn}_leak",
            lambda e, env, cyl=cyl: cyl.leakage_m3_s_pa * e,
            (9.5, y + 4.5),
            (9.2, y + 3.6),
        )
        ya = y + 3.0 if cbv is not None else y
        js = g.add(OneJunction(f"1_s_{cn}"), at=(19.0, y + 4.5))
        ta = g.add(TF(f"A_{cn}", -cyl.area_a_m2), at=(16.6, ya))
        tb = g.add(TF(f"B_{cn}", cyl.area_b_m2), at=(16.6, y + 6.0))
        g.connect(js, (ta, "a"), name=f"{cn}_piston_A")
        g.connect((ta, "b"), (chambers[f"{cn}.A"], "wall"), name=f"{cn}_wall_A")
        g.connect(js, (tb, "a"), name=f"{cn}_piston_B")
        g.connect((tb, "b"), (chambers[f"{cn}.B"], "wall"), name=f"{cn}_wall_B")
        g.connect(
            js,
            g.add(
                R(
                    f"R_friction_{cn}",
                    effort_fn=lambda f, env, cyl=cyl: cyl.viscous_friction_n_s_m * f,
                ),
                at=(21.6, y + 3.2),
            ),
        )
        g.connect(
            js,
            g.add(
                ModulatedC(
                    f"stop_{cn}",
                    lambda env, s_of=s_of: s_of(env),
                    cyl.stop_force,
                    cyl.stop_energy,
                ),
                at=(21.6, y + 4.5),
            ),
        )
        g.connect(
            js,
            g.add(
                R(
                    f"R_stop_{cn}",
                    effort_fn=lambda f, env, cyl=cyl, s_of=s_of: f * cyl.stop_damping(s_of(env)),
                ),
                at=(21.6, y + 5.8),
            ),
        )
        out[f"1_s_{cn}"] = js
        y += 11.0
    if circuit.motor is not None:
        m = circuit.motor
        node("slew.A", m.line_volume_m3, (11.0, y))
        node("slew.B", m.line_volume_m3, (11.0, y + 6.0))
        valve_edges(h.valves[m.valve], "slew.A", "slew.B", y)
        edge(
            "slew.A", "slew.B", "slew_leak", lambda e, env: m.leakage_m3_s_pa * e, (9.5, y + 3.0),
            (7.6, y + 3.0),
        )  # fmt: skip
        cr = m.cross_relief
        edge(
            "slew.A", "slew.B", "slew_relief_AB", lambda e, env: cr.flow(o, e, 0.0),
            (9.5, y + 1.5), (7.6, y + 1.5),
        )  # fmt: skip
        edge(
            "slew.B", "slew.A", "slew_relief_BA", lambda e, env: cr.flow(o, e, 0.0),
            (9.5, y + 4.5), (7.6, y + 4.5),
        )  # fmt: skip
        jq = g.add(OneJunction("1_motor_q"), at=(13.4, y + 3.0))
        g.connect(nodes["slew.A"], jq, name="motor_in")
        g.connect(jq, nodes["slew.B"], name="motor_out")
        td = g.add(TF("D_motor", 1.0 / m.flow_per_rad_m3), at=(16.6, y + 3.0))
        g.connect(jq, (td, "a"), name="motor_q")
        jm = g.add(OneJunction("1_motor"), at=(19.0, y + 3.0))
        g.connect((td, "b"), jm, name="motor_shaft")
        g.connect(
            jm,
            g.add(
                R("R_motor", effort_fn=lambda f, env: m.viscous_friction_n_m_s * f),
                at=(21.6, y + 3.0),
            ),
        )
        out["1_motor"] = jm
    ac = h.anti_cavitation
    for k, name in enumerate(circuit.make_up):
        edge(
            None,
            name,
            f"make_up_{name}",
            # closed (zero area, zero flow) up to its cracking drop: no branch on the sign
            lambda e, env: o.orifice(
                check_valve_area(e, ac.check_area_m2, ac.cracking_pressure_pa), e
            ),
            (2.5, 9.0 + 11.0 * k - 1.5),
            (2.5, 9.0 + 11.0 * k - 0.4),
        )
    return out


def cylinder_bench(circuit: Any, mass_kg: float, *, gravity_m_s2: float = 9.81) -> BondGraph:
    """A test bench: ``circuit`` (one cylinder, no slew motor) lifting a mass [kg] straight up
    against gravity [m/s²]. The piston's 1-junction carries the mass 'I_load', its weight
    'weight' (Se, −m g) and the Df 'position' whose state is s [m]."""
    (cyl,) = circuit.cylinders
    g = BondGraph("cylinder_bench", description="a cylinder and its circuit lifting a mass")
    js = add_circuit(g, circuit, {cyl.name: lambda env: env.state("position")[0]})[
        f"1_s_{cyl.name}"
    ]
    g.connect(js, g.add(I("I_load", float(mass_kg)), at=(19.0, 9.6)), name="load_I")
    g.connect(g.add(Se("weight", -float(mass_kg) * gravity_m_s2), at=(16.4, 9.6)), js)
    g.connect(js, g.add(Df("position"), at=(19.0, 5.4)), name="position")
    return g


def crane_hydraulic(circuit: Any, system: Any) -> BondGraph:
    """Seed Figure 14 with its actuators made of oil: the crane's IC-field, gravity, wire and
    payload (:func:`bgcrane.graphs.crane_with_wire`'s mechanical side), each cylinder's
    piston junction fed by the MTF 'T_<cylinder>' (modulus: the row of dL/dθ, (1, 3)) and
    the motor shaft by the MTF 'G_slew' (the slewing gear i on the slew joint's rate).

    Args:
        circuit: the :class:`bgcrane.hydraulics.circuit.Circuit` (all cylinders, slew motor).
        system: the :class:`bgcrane.crane.system.CraneSystem` (model, equipment, wire law).
    """

    model, eq = system.model, system.equipment
    n = model.dof
    tris = {c.name: planar_triangle(model.chain, eq.cylinders[c.name]) for c in circuit.cylinders}

    def drive(g: BondGraph, j: OneJunction) -> None:
        positions = {
            c.name: (
                lambda env, c=c: (
                    scalar(tris[c.name].length(env.displacement("IC")[tris[c.name].joint_index]))
                    - c.retracted_length_m
                )
            )
            for c in circuit.cylinders
        }
        ends = add_circuit(g, circuit, positions)
        for c in circuit.cylinders:
            tri = tris[c.name]

            def arm(env, tri=tri) -> np.ndarray:
                rate = tri.transmission(env.displacement("IC")[tri.joint_index])
                return np.array([[rate if k == tri.joint_index else 0.0 for k in range(n)]])

            t = g.add(MTF(f"T_{c.name}", arm, dims=(n, 1)), at=(10.0, 2.0))
            g.connect(j, (t, "a"), name=f"qd_{c.name}")
            g.connect((t, "b"), ends[f"1_s_{c.name}"], name=f"{c.name}_rate")
        if circuit.motor is not None:
            row = np.zeros((1, n))
            row[0, model.joint_names.index(circuit.motor.joint)] = circuit.motor.gear_ratio
            gear = g.add(MTF("G_slew", row, dims=(n, 1)), at=(10.0, 0.0))
            g.connect(j, (gear, "a"), name="qd_slew")
            g.connect((gear, "b"), ends["1_motor"], name="slew_rate")

    g = crane_with_wire(model, eq, wire_semantics=system.wire_semantics, drive=drive)
    g.name = "crane_hydraulic"
    g.description = "seed Fig. 14 with the hydraulic drive: pump, valves, cylinders, slew motor"
    return g
