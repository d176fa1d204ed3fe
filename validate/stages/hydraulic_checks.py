"""The physics references of the hydraulic drive (no engine simulates oil): each function
measures one thing about :mod:`bgcrane.hydraulics` against an independent statement of the
physics, and returns the number. The tests assert them; the report's hydraulics section shows
them (:mod:`validate.stages.hydraulics`).

- :func:`graph_error`: the bond graph's state equations against the node-by-node ones.
- :func:`instant_power_error`: the power balance at single instants, and the oil's energy
  rate against central differences of its energy function.
- :func:`natural_frequency_error`: ω_h = √((β/m)(A_A²/V_A + A_B²/V_B)) against the
  eigenvalues of the linearised locked-valve bench.
- :func:`steady_state`: the fully open valve's speed and pressures from the orifice law,
  the areas, the pump's flow and the force balance, solved here, against a run.
- :func:`stiff_limit`: the piston's path as β grows.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
from scipy.optimize import fsolve

from bgcrane.bondgraph import assemble
from bgcrane.graphs.hydraulic import crane_hydraulic, cylinder_bench
from bgcrane.hydraulics.kernel import simulate
from bgcrane.hydraulics.plants import LOSSES, CylinderBench
from bgcrane.numerics.codegen import ops_for

__all__ = [
    "BENCH_MASS_KG",
    "SteadyState",
    "graph_error",
    "instant_power_error",
    "jacobian",
    "lift_commands",
    "locked",
    "natural_frequency_error",
    "steady_state",
    "stiff_limit",
]

#: The test bench's load [kg]: 7.8 MPa on the boom cylinder's piston.
BENCH_MASS_KG = 1.0e5


def lift_commands(t: float) -> dict[str, float]:
    """The bench's luff valve opened fully over 0.2 s (t a float or a traced value)."""
    return {"luff": ops_for(t).minimum(t / 0.2, 1.0)}


def _graph_state(se, circuit, xh, extra):
    """The graph's state from the circuit's: chambers 'C_<node>', spools' C (position) and
    I (momentum m ẋ_v)."""
    h = circuit.h
    parts = dict(extra)
    for name in circuit.names:
        i = circuit.index[name]
        valve = name.split(".")[0]
        if name.endswith("spool_rate"):
            parts[f"I_spool_{valve}"] = [h.valves[valve].spool_mass_kg * xh[i]]
        elif name.endswith("spool"):
            parts[f"C_spool_{valve}"] = [xh[i]]
        else:
            parts[f"C_{name}"] = [xh[i]]
    return se.pack(parts)


def _circuit_rates(circuit, dg):
    h = circuit.h
    out = np.empty(circuit.n)
    for name in circuit.names:
        i = circuit.index[name]
        valve = name.split(".")[0]
        if name.endswith("spool_rate"):
            out[i] = dg[f"I_spool_{valve}"][0] / h.valves[valve].spool_mass_kg
        elif name.endswith("spool"):
            out[i] = dg[f"C_spool_{valve}"][0]
        else:
            out[i] = dg[f"C_{name}"][0]
    return out


def _perturbed(circuit, xh, rng):
    """A state off equilibrium: oil ±0.1 %, spools anywhere in their stroke and moving, and
    random commands."""
    xh = xh * (1.0 + 1e-3 * rng.standard_normal(xh.size))
    for v in circuit.valves:
        xh[circuit.index[f"{v.name}.spool"]] = v.spool_stroke_m * rng.uniform(-1, 1)
        xh[circuit.index[f"{v.name}.spool_rate"]] = 0.1 * rng.standard_normal()
    return xh, {v: float(rng.uniform(-1, 1)) for v in circuit.valve_names}


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def graph_error(plant, *, states: int = 8, seed: int = 0) -> dict[str, float]:
    """Largest differences between the bond graph's state equations and the plant's at random
    states: ``oil`` (the circuit's rates, relative), ``mechanics`` (bench: the load's
    acceleration, relative; crane: the graph's ṗ against M q̈ + Ṁ θ̇ of the plant, relative to
    the larger of the two terms, and the payload's acceleration).

    Args:
        plant: a :class:`bgcrane.hydraulics.plants.CylinderBench` or ``HydraulicCrane``.
    """

    rng = np.random.default_rng(seed)
    circ = plant.circuit
    bench = isinstance(plant, CylinderBench)
    if bench:
        se = assemble(cylinder_bench(circ, plant.mass_kg, gravity_m_s2=plant.gravity_m_s2))
    else:
        se = assemble(crane_hydraulic(circ, plant.system))
    worst = {"oil": 0.0, "mechanics": 0.0}
    for _ in range(states):
        if bench:
            c = plant.cylinder
            x = plant.holding_state(rng.uniform(0.05, 0.95) * c.stroke_m, supply_pa=2e7)
            x[2:], u = _perturbed(circ, x[2:], rng)
            x[1] = rng.uniform(-0.2, 0.2)
            extra = {"I_load": [plant.mass_kg * x[1]], "position": [x[0]]}
            off = 2
        else:
            x = plant.holding_state(
                [rng.uniform(-1, 1), rng.uniform(0.0, 0.8), rng.uniform(-1.2, -0.2)],
                supply_pa=rng.uniform(5e6, 27e6),
            )
            x[12:], u = _perturbed(circ, x[12:], rng)
            x[6:9] = 0.05 * rng.standard_normal(3)
            x[9:12] += 0.1 * rng.standard_normal(3)
            sysm = plant.system
            q, v = x[:3], x[6:9]
            m = sysm.model.mass_matrix(q)
            tip, _ = sysm.tip(q)
            extra = {
                "IC": np.concatenate([q, m @ v]),
                "C_wire": x[3:6] - tip,
                "I_load": sysm.mass_kg * x[9:12],
            }
            off = 12
        d = plant.rhs(0.0, x, u)
        dg = se.unpack(se.rhs(_graph_state(se, circ, x[off:], extra), u))
        worst["oil"] = max(worst["oil"], _rel(_circuit_rates(circ, dg), d[off:]))
        if bench:
            mech = _rel(dg["I_load"][0] / plant.mass_kg, d[1])
        else:
            mdot = np.einsum("kij,k->ij", sysm.model.mass_matrix_derivative(q), v)
            inertial, bias = m @ d[6:9], mdot @ v
            scale = max(np.max(np.abs(inertial)), np.max(np.abs(bias)))
            mech = max(
                float(np.max(np.abs(dg["IC"][3:] - inertial - bias)) / scale),
                _rel(dg["I_load"] / sysm.mass_kg, d[9:12]),
            )
        worst["mechanics"] = max(worst["mechanics"], mech)
    return worst


def instant_power_error(plant, *, states: int = 10, seed: int = 2) -> dict[str, float]:
    """At random states of a ``HydraulicCrane``: ``balance``, the largest |pump − (losses +
    d/dt oil + d/dt end stops + tank + into the crane)| over the largest term; ``oil_rate``,
    the oil's energy rate of :meth:`Circuit.evaluate` against central differences (step 1e-6
    s) of :meth:`Circuit.energy` along the motion, over the largest term; ``mechanics_rate``,
    the power into the crane less its wire's damping against central differences of the
    crane system's energy (kinetic, gravity, wire) along the motion, over the same scale."""

    rng = np.random.default_rng(seed)
    circ = plant.circuit
    out = {"balance": 0.0, "oil_rate": 0.0, "mechanics_rate": 0.0}
    for _ in range(states):
        x = plant.holding_state(
            [0.0, rng.uniform(0.0, 0.8), rng.uniform(-1.2, -0.2)], supply_pa=2e7
        )
        x[12:], u = _perturbed(circ, x[12:], rng)
        x[6:9] = 0.05 * rng.standard_normal(3)
        _, dxh, w = plant.efforts(x, u, parts=True)
        spent = sum(w[k] for k in LOSSES) + w["oil"] + w["end_stops"] + w["tank"]
        spent += w["mechanics"]
        scale = max(abs(w["pump"]), abs(w["oil"]), abs(w["mechanics"]))
        out["balance"] = max(out["balance"], abs(w["pump"] - spent) / scale)
        s, sd = plant.pistons(x[:6], x[6:12])
        h = 1e-6
        e = [
            circ.energy(x[12:] + k * h * dxh, np.array(s) + k * h * np.array(sd))["oil"]
            for k in (-1, 1)
        ]
        out["oil_rate"] = max(out["oil_rate"], abs((e[1] - e[0]) / (2 * h) - w["oil"]) / scale)
        xdot = plant.rhs(0.0, x, u)
        em = [
            plant.system.energies(*np.split(x[:12] + k * h * xdot[:12], 2))["total"]
            for k in (-1, 1)
        ]
        into = w["mechanics"] - float(plant.system.dissipation_power(x[:6], x[6:12]))
        out["mechanics_rate"] = max(
            out["mechanics_rate"], abs((em[1] - em[0]) / (2 * h) - into) / scale
        )
    return out


def jacobian(rhs, x: np.ndarray, *, step: float = 1e-7) -> np.ndarray:
    """∂rhs/∂x by central differences, each state moved by ``step`` times its own scale
    (|x|, at least 1e-3)."""
    n = x.size
    scale = np.maximum(np.abs(x), 1e-3)
    jac = np.empty((n, n))
    for i in range(n):
        dx = np.zeros(n)
        dx[i] = step * scale[i]
        jac[:, i] = (rhs(x + dx) - rhs(x - dx)) / (2 * dx[i])
    return jac


def locked(hydraulics):
    """The circuit without cylinder friction, leakage or counterbalance valves: the ideal
    locked cylinder of the ω_h formula."""
    cyl = {
        k: dataclasses.replace(c, viscous_friction_n_s_m=0.0, leakage_m3_s_pa=0.0)
        for k, c in hydraulics.cylinders.items()
    }
    return dataclasses.replace(hydraulics, cylinders=cyl, counterbalance={})


def natural_frequency_error(hydraulics, cylinder: str, fractions=(0.1, 0.35, 0.6, 0.9)):
    """ω_h of a locked cylinder on the bench (mass :data:`BENCH_MASS_KG`) at piston positions
    ``fractions`` of its stroke, against the linearised bench's eigenvalues (spool centred,
    inside its overlap: all four edges closed; central differences, steps 1e-7 of each
    state's scale).

    Returns:
        (largest relative error of |Im λ| and of |Re λ| against ω_h, [(s [m], ω_h [rad/s])]).
    """

    h = locked(hydraulics)
    c = h.cylinders[cylinder]
    bench = CylinderBench(h, cylinder, BENCH_MASS_KG)
    worst, rows = 0.0, []
    for frac in fractions:
        s = frac * c.stroke_m
        x0 = bench.holding_state(s, supply_pa=1.5e7)
        lam = np.linalg.eigvals(jacobian(lambda x: bench.rhs(0.0, x, {}), x0))
        pairs = lam[np.abs(lam.imag) > 1.0]
        v_a, v_b = c.volumes(s)
        beta = h.oil.bulk_modulus_pa
        omega = math.sqrt(beta / BENCH_MASS_KG * (c.area_a_m2**2 / v_a + c.area_b_m2**2 / v_b))
        # the spools (25 Hz) are the other complex pairs
        near = pairs[np.argmin(np.abs(np.abs(pairs.imag) - omega))]
        worst = max(worst, abs(abs(near.imag) - omega) / omega, abs(near.real) / omega)
        rows.append((s, omega))
    return worst, rows


def _work_pressure(p: float, beta: float) -> float:
    return beta * (1.0 - math.exp(-p / beta))


@dataclasses.dataclass(frozen=True)
class SteadyState:
    """The open-valve steady state, solved and simulated (:func:`steady_state`).

    Attributes:
        solved, simulated: (v [m/s], p_P, p_line, p_A, p_B [MPa]), shape (5,).
        error: the largest relative difference of the two [-].
        residual: the largest of the solved equations' scaled residuals (flows [L/s], the
            piston's force balance [MN]).
    """

    solved: np.ndarray
    simulated: np.ndarray
    error: float
    residual: float


def steady_state(hydraulics, *, duration_s: float = 7.0) -> SteadyState:
    """The bench's boom cylinder lifting :data:`BENCH_MASS_KG` with its valve fully open.

    Solved here: q = C_q A √(2/ρ) Δp̃ / (Δp̃² + p_l²)^¼ on each open edge (Δp̃ the
    work-pressure drop, p̃ = β(1 − e^{−p/β})), the pump's flow less its leakage into P→A,
    the counterbalance valve's check valve (open beyond twice its cracking drop) in series,
    ẋ_A = A_A v e^{p_A/β} and ẋ_B = −A_B v e^{p_B/β} at constant pressures (with the leak
    across the piston), and p_A A_A − p_B A_B − B v = m g. Against the run after
    ``duration_s``.

    Returns:
        :class:`SteadyState`: ``solved`` and ``simulated``: (v [m/s], p_P, p_line, p_A, p_B
        [MPa]); ``error``: largest relative difference; ``residual``: of the solved equations.
    """

    h = hydraulics
    bench = CylinderBench(h, "boom_cylinder", BENCH_MASS_KG)
    c, o, valve = h.cylinders["boom_cylinder"], h.oil, h.valves["luff"]
    cb = h.counterbalance["boom_cylinder"]
    beta = o.bulk_modulus_pa
    area = (valve.spool_stroke_m - valve.overlap_m) * valve.area_gradient_m2_m

    def q(a: float, drop: float) -> float:
        root = (drop * drop + o.laminar_pressure_pa**2) ** 0.25
        return o.discharge_coefficient * a * math.sqrt(2 / o.density_kg_m3) * drop / root

    pump_flow = h.pump.displacement_m3_rev * h.pump.speed_rad_s / (2 * math.pi)

    def equations(z):
        v, p_p, p_l, p_a, p_b = z[0], *(z[1:] * 1e6)
        wp, wl, wa, wb = (_work_pressure(p, beta) for p in (p_p, p_l, p_a, p_b))
        leak_ab = c.leakage_m3_s_pa * (wa - wb)
        q_pa = q(area, wp - wl)
        return [
            (pump_flow - h.pump.leakage_m3_s_pa * wp - q_pa) * 1e3,
            (q_pa - q(cb.check_area_m2, wl - wa)) * 1e3,
            (q_pa - leak_ab - c.area_a_m2 * v * math.exp(p_a / beta)) * 1e3,
            (q(area, wb) - leak_ab - c.area_b_m2 * v * math.exp(p_b / beta)) * 1e3,
            (p_a * c.area_a_m2 - p_b * c.area_b_m2 - c.viscous_friction_n_s_m * v
             - BENCH_MASS_KG * 9.81) * 1e-6,
        ]  # fmt: skip

    z = fsolve(equations, [0.1, 12.0, 10.0, 8.0, 0.5], xtol=1e-14)
    r = simulate(
        bench, bench.holding_state(0.3, supply_pa=1e7), lift_commands, duration_s, samples=8
    )
    nodes = ("pump", "boom_cylinder.line", "boom_cylinder.A", "boom_cylinder.B")
    sim = np.array([r["x"][-1][1], *(r[f"pressure.{k}"][-1] / 1e6 for k in nodes)])
    return SteadyState(
        solved=z,
        simulated=sim,
        error=float(np.max(np.abs(sim - z) / np.abs(z))),
        residual=float(np.max(np.abs(equations(z)))),
    )


def stiff_limit(hydraulics, betas=(1.2e9, 1.2e10, 1.2e11, 1.2e12), duration_s: float = 1.0):
    """The bench's piston path s(t) [m] under :func:`lift_commands` at each bulk modulus
    [Pa]; returns the largest difference between successive paths [m] (one fewer than
    ``betas``)."""

    paths = []
    for beta in betas:
        bench = CylinderBench(hydraulics.with_bulk_modulus(beta), "boom_cylinder", BENCH_MASS_KG)
        r = simulate(
            bench,
            bench.holding_state(1.0, supply_pa=1e7),
            lift_commands,
            duration_s,
            samples=101,
            rtol=1e-8,
        )
        paths.append(r["x"][:, 0])
    return [float(np.max(np.abs(a - b))) for a, b in itertools.pairwise(paths)]
