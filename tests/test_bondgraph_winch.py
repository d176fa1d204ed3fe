"""The seed's Figure 14 with a winch (bgcrane.graphs.crane_with_winch): causality, the state
equations against bgcrane.crane.system.CraneSystem with a Winch, the reduction to
crane_with_wire, and the power balance."""

from __future__ import annotations

import numpy as np
import pytest

import bgcrane
from bgcrane.bondgraph import StateEquations, assign_causality
from bgcrane.crane.winch import Winch
from bgcrane.graphs import WireCField, crane_with_winch, crane_with_wire
from bgcrane.io.equipment import load_equipment
from bgcrane.laws.wire import WIRE_LAWS

# Graph against CraneSystem (closed-form crane, planar cylinder triangles, on a vessel at
# rest: Newton-Euler's base bias): measured worst 8e-13 relative (Ṗ; ṗ 4e-13, ṙ 1e-16, θ̇ and
# L̇₀ exact) over 20 states × 3 laws; 1e-11 leaves a decade above it.
RTOL_SYSTEM = 1e-11
# ω = 0, L₀ = l₀ against crane_with_wire: the same operations but the damper's rate passes
# through the MTF ûᵀ (a (1, 3) product instead of a dot) and its force back through ûᵀ;
# measured worst 2.1e-16 relative (20 states × 3 laws); round-off bound 1e-14 relative.
RTOL_WIRE = 1e-14
# Power sums at a state: sums of products of size P, round-off ~1e-15 Σ|P| (measured
# 3.5e-17 Σ|P|; the drum's and damper's power against CraneSystem 3.1e-14, under RTOL_SYSTEM).
RTOL_POWER = 1e-12
# Central difference of the IC-field's H along ẋ (h = 1e-6 s), as in test_bondgraph_seed.
RTOL_FD_POWER = 1e-7
N_STATES = 20

BLOCKS = {
    "theta": slice(0, 3),
    "p": slice(3, 6),
    "r": slice(6, 9),
    "L0": slice(9, 10),
    "P": slice(10, 13),
}


@pytest.fixture(scope="module")
def crane():
    return bgcrane.load("crane")


@pytest.fixture(scope="module")
def equipment():
    return load_equipment()


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b))) / scale if scale else float(np.max(np.abs(a)))


def _states(m, eq_data, rng, count, *, l0=None):
    """(x, ω_d): x = (θ, p, r, L₀, P), mostly taut (stretch up to 0.2 m), every fourth slack;
    L₀ in [5, 40] m (or ``l0``), ω_d in ±4 rad/s (L̇₀ up to 2.4 m/s)."""
    mass = eq_data.payload.mass_kg
    out = []
    for i in range(count):
        th = rng.uniform([-np.pi, 0.1, -2.0], [np.pi, 1.2, -0.2])
        p = m.mass_matrix(th) @ rng.uniform(-0.3, 0.3, 3)
        direction = np.array([*rng.uniform(-0.2, 0.2, 2), -1.0])
        rest = rng.uniform(5.0, 40.0) if l0 is None else l0
        ell = rest + (rng.uniform(-0.3, -0.01) if i % 4 == 3 else rng.uniform(0.01, 0.2))
        r = ell * direction / np.linalg.norm(direction)
        pl = mass * rng.uniform(-1.0, 1.0, 3)
        out.append((np.r_[th, p, r, rest, pl], float(rng.uniform(-4.0, 4.0))))
    return out


def _efforts(rng):
    return rng.uniform(-1.0, 1.0, 3) * np.array([2e5, 3e6, 2e6])


# ---------------------------------------------------------------- (1) causality


def test_causality_is_integral_with_13_states(crane, equipment):
    """Every storage port integral (IC.p, IC.q, C_wire.r, C_wire.L0, I_load), no derivative
    causality, no algebraic loop, no arbitrary choice; 13 states laid out (θ, p | r, L₀ | P)."""
    g = crane_with_winch(crane, equipment)
    a = assign_causality(g)
    assert a.derivative_causality == [] and a.derivative == []
    assert a.algebraic_loops == [] and a.loops == [] and a.arbitrary == []
    assert a.integral == ["IC.p", "IC.q", "C_wire.r", "C_wire.L0", "I_load"]
    assert a.states == 13
    eq = StateEquations(g, a)
    assert eq.n_states == 13
    assert {k: (s.start, s.stop) for k, s in eq.layout.items()} == {
        "IC": (0, 6),
        "C_wire": (6, 10),
        "I_load": (10, 13),
    }
    assert isinstance(g.elements["C_wire"], WireCField)
    assert g.elements["C_wire"].ports == {"r": 3, "L0": 1}
    assert g.elements["TF_drum"].matrix(None)[0, 0] == Winch().drum_radius_m
    # the drum's speed is the TF's input flow (the source receives the drum torque), its
    # output the payout speed L̇₀ imposed on '1_pay' (the TF receives the wire port's effort)
    strokes = a.stroke_table()
    assert strokes["drum_TF"] == "MSf_drum" and strokes["TF_pay"] == "TF_drum.b"


# ---------------------------------------------------------------- (2) against CraneSystem


@pytest.mark.parametrize("law", WIRE_LAWS)
def test_rhs_equals_crane_system_with_winch(crane, equipment, law):
    """ẋ of the graph against CraneSystem(winch=Winch(), wire_semantics=law) on fixed ground
    (a vessel at rest): q = (θ, sheave + r, L₀), v = (M⁻¹p, P/m, r_d ω_d) and the system's q̈
    give θ̇ = v[:3], ṗ = Ṁ θ̇ + M θ̈, ṙ = ẋ − J θ̇, L̇₀ = v[6], Ṗ = m ẍ; each block to 1e-11
    relative; the winch port's effort is −F, F the system's tension."""
    from bgcrane.crane.system import CraneSystem

    m, winch = crane, Winch(drum_radius_m=0.75)
    cs = CraneSystem(m, equipment, wire_semantics=law, winch=winch)
    g = crane_with_winch(m, equipment, wire_semantics=law, winch=winch)
    eq = StateEquations(g, assign_causality(g))
    mass, wire = equipment.payload.mass_kg, equipment.wire
    pay = g.bonds[[b.name for b in g.bonds].index("TF_pay")].index
    rng = np.random.default_rng(31)
    for x, omega in _states(m, equipment, rng, N_STATES):
        th, p, r, rest, pl = x[:3], x[3:6], x[6:9], x[9], x[10:]
        u = _efforts(rng)
        v = np.linalg.solve(m.mass_matrix(th), p)
        q7 = np.r_[th, m.point_position(th, wire.link, wire.point_m) + r, rest]
        v7 = np.r_[v, pl / mass, winch.drum_radius_m * omega]
        acc = cs.acceleration(q7, v7, np.r_[u, 0.7], t=0.0)
        mdot = np.einsum("kij,k->ij", m.mass_matrix_derivative(th), v)
        jac = m.point_jacobian(th, wire.link, wire.point_m)
        ref = np.r_[
            v, mdot @ v + m.mass_matrix(th) @ acc[:3], v7[3:6] - jac @ v, v7[6], mass * acc[3:6]
        ]
        inputs = {"F_act": u, "omega_drum": [omega]}
        xd = eq.rhs(x, inputs)
        for name, blk in BLOCKS.items():
            assert _rel(xd[blk], ref[blk]) <= RTOL_SYSTEM, (law, name, xd[blk], ref[blk])
        tension = cs.wire_on_vessel(q7, v7, cs.vessel.at(0.0)).tension_n
        e_pay = float(eq.evaluate(x, inputs)[(pay, "e")][0])
        assert abs(e_pay + tension) <= RTOL_SYSTEM * max(abs(tension), 1.0), (law, e_pay)


# ---------------------------------------------------------------- (3) reduces to Figure 14


@pytest.mark.parametrize("law", WIRE_LAWS)
def test_fixed_drum_at_l0_reproduces_crane_with_wire(crane, equipment, law):
    """With ω_d = 0 and L₀ = l₀ the graph's ẋ, less L̇₀ (= 0), is crane_with_wire's, to
    1e-14 relative per block (measured ≤ 2.1e-16)."""
    l0 = equipment.wire.unstretched_length_m
    gw = crane_with_wire(crane, equipment, wire_semantics=law)
    gh = crane_with_winch(crane, equipment, wire_semantics=law)
    ew, eh = StateEquations(gw, assign_causality(gw)), StateEquations(gh, assign_causality(gh))
    rng = np.random.default_rng(32)
    for x, _ in _states(crane, equipment, rng, N_STATES, l0=l0):
        u = _efforts(rng)
        xd = eh.rhs(x, {"F_act": u, "omega_drum": [0.0]})
        ref = ew.rhs(np.r_[x[:9], x[10:]], {"F_act": u})
        assert xd[9] == 0.0
        for blk in (slice(0, 3), slice(3, 6), slice(6, 9)):
            assert _rel(xd[blk], ref[blk]) <= RTOL_WIRE, (law, blk)
        assert _rel(xd[10:], ref[9:]) <= RTOL_WIRE, law


# ---------------------------------------------------------------- (4) power balance


@pytest.mark.parametrize("law", WIRE_LAWS)
def test_power_balance(crane, equipment, law):
    """At each state: the power into the storage ports (IC.p, IC.q, C_wire.r, C_wire.L0,
    I_load) equals the sources' (MSf_drum, F_act, gravity 'g', the payload's weight) less the
    damper's dissipation, to round-off. Each storage's power is its energy's rate (C_wire and
    I_load analytically, the IC-field by a central difference), the drum's power is −F L̇₀
    and the damper's F_d (û·ṙ − L̇₀), as CraneSystem.vessel_energy's winch_power and
    dissipation."""
    from bgcrane.crane.system import CraneSystem

    m, winch = crane, Winch()
    cs = CraneSystem(m, equipment, wire_semantics=law, winch=winch)
    g = crane_with_winch(m, equipment, wire_semantics=law, winch=winch)
    eq = StateEquations(g, assign_causality(g))
    mass, wire = equipment.payload.mass_kg, equipment.wire
    k = wire.stiffness_n_m
    ic, cw = g.elements["IC"], g.elements["C_wire"]
    storage = ("qd_p", "qd_q", "wire_C", "pay_C", "load_I")
    sources = ("drum_TF", "F_T", "g_Tg", "weight")
    rng = np.random.default_rng(33)
    for x, omega in _states(m, equipment, rng, 8):
        u = _efforts(rng)
        inputs = {"F_act": u, "omega_drum": [omega]}
        vals = eq.evaluate(x, inputs)
        pw = eq.power(vals)
        p_store = sum(pw[b] for b in storage)
        p_src = sum(pw[b] for b in sources)
        p_diss = pw["stretch_R"]
        scale = sum(abs(pw[b]) for b in (*storage, *sources, "stretch_R"))
        assert abs(p_store - (p_src - p_diss)) <= RTOL_POWER * scale, (law, pw)

        xd = eq.rhs(x, inputs)
        # C_wire: dE/dt = F_s (û·ṙ − L̇₀) = its two ports' power
        r, rest = x[6:9], x[9]
        ell = np.linalg.norm(r)
        f_s = k * max(ell - rest, 0.0)
        de_c = f_s * (r @ xd[6:9] / ell - xd[9])
        assert abs(de_c - (pw["wire_C"] + pw["pay_C"])) <= RTOL_POWER * max(abs(de_c), 1.0)
        assert cw.energy(x[6:10]) == pytest.approx(0.5 * f_s**2 / k, rel=1e-15, abs=0.0)
        # I_load: d(½|P|²/m)/dt = P·Ṗ/m
        de_i = x[10:] @ xd[10:] / mass
        assert abs(de_i - pw["load_I"]) <= RTOL_POWER * max(abs(de_i), 1.0)
        # IC-field: central difference of H along ẋ
        h = 1e-6
        sl = eq.layout["IC"]
        dh = (ic.energy(x[sl] + h * xd[sl]) - ic.energy(x[sl] - h * xd[sl])) / (2 * h)
        net = pw["qd_p"] + pw["qd_q"]
        assert abs(dh - net) <= RTOL_FD_POWER * max(abs(net), 1e-9 * ic.energy(x[sl]))
        # the drum's and the damper's power, against CraneSystem on the vessel at rest
        th, p, pl = x[:3], x[3:6], x[10:]
        v = np.linalg.solve(m.mass_matrix(th), p)
        q7 = np.r_[th, m.point_position(th, wire.link, wire.point_m) + r, rest]
        v7 = np.r_[v, pl / mass, winch.drum_radius_m * omega]
        ref = cs.vessel_energy(q7, v7, np.r_[u, 0.0], 0.0)
        for ours, theirs in ((pw["drum_TF"], ref["winch_power"]), (p_diss, ref["dissipation"])):
            assert abs(ours - theirs) <= RTOL_SYSTEM * max(abs(theirs), 1.0), (law, ours, theirs)
