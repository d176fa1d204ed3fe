"""The seed's bond graphs (Figures 6, 8, 10, 11, 14): causality, equations against the direct
Lagrange/IC-field right-hand sides, rollouts, power balance, summaries and diagrams."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import bgcrane
from bgcrane.bondgraph import (
    BondGraph,
    ICField,
    OneJunction,
    StateEquations,
    ZeroJunction,
    assign_causality,
)
from bgcrane.bondgraph.two_ports import MTF
from bgcrane.crane.cylinders import transformer_matrix
from bgcrane.graphs import (
    arm_ic,
    arm_plain,
    crane_ic,
    crane_with_wire,
    pendulum_actuated,
    pendulum_ic,
    save_diagrams,
    summaries,
)
from bgcrane.io.equipment import load_equipment

# The graph performs the same operations as the direct IC-field form, in another order:
# agreement to 1e-12 of each block's largest entry is round-off only.
RTOL_RHS = 1e-12
# Through forward_dynamics the momentum rate is rebuilt as Ṁ v + M q̈ (a solve and a
# product), which loses a few digits more on the crane's M (condition ~1e3).
RTOL_FD = 1e-10
# Two RK4 rollouts (same step) of right-hand sides equal to round-off: over the steps the
# round-off grows, but stays far below 1e-9 of the state's size (100 steps here).
RTOL_ROLLOUT = 1e-9
# Central difference of H along ẋ with h = 1e-6 s: truncation ~h² and cancellation
# ~1e-16 H / h; both far below 1e-7 of the power.
RTOL_FD_POWER = 1e-7
# Junction power sums: a sum of products of size P, round-off ~1e-15 P.
RTOL_POWER = 1e-12
N_STATES = 20

DAMPING = 0.1  # joint friction of the seed's pendulum and arm graphs [N m s/rad]


@pytest.fixture(scope="module")
def models():
    return {name: bgcrane.load(name) for name in ("pendulum", "arm", "crane")}


@pytest.fixture(scope="module")
def equipment():
    return load_equipment()


def _direct_E(name, m, q, v, u):
    """External generalized forces E (gravity excluded) of each IC-field seed graph."""
    if name == "pendulum_ic":
        return -DAMPING * v
    if name == "pendulum_actuated":
        return -DAMPING * v + u["tau"] + m.frame_jacobian(q)[:3].T @ u["F_tip"]
    if name == "arm_ic":
        return -DAMPING * v + u["tau"]
    if name == "crane_ic":
        return np.asarray(u["tau"], dtype=float)
    raise KeyError(name)


IC_GRAPHS = {
    "pendulum_ic": ("pendulum", pendulum_ic),
    "pendulum_actuated": ("pendulum", pendulum_actuated),
    "arm_ic": ("arm", arm_ic),
    "crane_ic": ("crane", crane_ic),
}


def _inputs(name, m, rng):
    scale = float(np.max(np.abs(m.gravity_torque(np.full(m.dof, 0.7))))) or 1.0
    u = {"tau": rng.uniform(-scale, scale, m.dof)}
    if name == "pendulum_actuated":
        u["F_tip"] = rng.uniform(-20.0, 20.0, 3)
    return u


def _close(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b))) <= rtol * float(np.max(np.abs(b)))


@pytest.mark.parametrize("name", list(IC_GRAPHS))
def test_ic_graph_rhs_equals_direct_ic_field(models, name):
    """At random states, the ẋ assembled from the graph equals m.ic_field_rhs (θ̇ and ṗ) to
    1e-12 relative, and ṗ equals Ṁ v + M q̈ with q̈ from m.forward_dynamics."""
    model_name, build = IC_GRAPHS[name]
    m = models[model_name]
    eq = StateEquations(g := build(m), assign_causality(g))
    rng = np.random.default_rng(4)
    n = m.dof
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, n)
        v = rng.uniform(-2.0, 2.0, n)
        p = m.mass_matrix(q) @ v
        u = _inputs(name, m, rng)
        xd = eq.rhs(eq.pack({"IC": np.r_[q, p]}), u)
        e = _direct_E(name, m, q, v, u)
        qd_ref, pd_ref = m.ic_field_rhs(q, p, e)
        assert _close(xd[:n], qd_ref, RTOL_RHS)
        assert _close(xd[n:], pd_ref, RTOL_RHS)
        qdd = m.forward_dynamics(q, v, e)
        mdot = np.einsum("kij,k->ij", m.mass_matrix_derivative(q), v)
        assert _close(xd[n:], mdot @ v + m.mass_matrix(q) @ qdd, RTOL_FD)


def _rk4(f, x0, dt, steps):
    x = np.array(x0, dtype=float)
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("name", list(IC_GRAPHS))
def test_ic_graph_rollout_equals_direct(models, name):
    """An RK4 rollout (0.2 s, dt 2e-3) of the graph's equations ends where the same RK4 on the
    direct IC-field right-hand side ends, to 1e-9 relative."""
    model_name, build = IC_GRAPHS[name]
    m = models[model_name]
    eq = StateEquations(g := build(m), assign_causality(g))
    rng = np.random.default_rng(7)
    n = m.dof
    q0 = rng.uniform(-1.0, 1.0, n)
    x0 = np.r_[q0, m.mass_matrix(q0) @ rng.uniform(-1.0, 1.0, n)]
    u = _inputs(name, m, rng)

    def direct(x):
        q, p = x[:n], x[n:]
        v = np.linalg.solve(m.mass_matrix(q), p)
        return np.concatenate(m.ic_field_rhs(q, p, _direct_E(name, m, q, v, u)))

    _, xs = eq.simulate(x0, duration_s=0.2, dt_s=2e-3, u=u)
    assert _close(xs[-1], _rk4(direct, x0, 2e-3, 100), RTOL_ROLLOUT)
    assert np.max(np.abs(xs[-1] - x0)) > 1e-3  # the state did move


# ---------------------------------------------------------------- crane, wire and payload


def _wire_reference(m, eq_data, x, u, semantics):
    """Direct Lagrange form of the crane + wire + payload, written apart from the graph:
    state (θ, p, r, P), r = payload − sheave, P the payload's momentum."""
    n = m.dof
    th, p, r, pl = x[:n], x[n : 2 * n], x[2 * n : 2 * n + 3], x[2 * n + 3 :]
    wire, mass = eq_data.wire, eq_data.payload.mass_kg
    k, cd, l0 = wire.stiffness_n_m, eq_data.wire_damping_n_s_m, wire.unstretched_length_m
    v = np.linalg.solve(m.mass_matrix(th), p)
    jac = m.point_jacobian(th, wire.link, wire.point_m)
    rdot = pl / mass - jac @ v
    ell = np.linalg.norm(r)
    e = r / ell
    rate = e @ rdot
    # The three laws written out here, apart from bgcrane.laws.wire (MuJoCo's computation
    # chapter, "Cables", for the smooth cable).
    spring, damper = k * max(0.0, ell - l0), cd * rate
    if semantics == "slack_damped":
        tension = spring + damper
    elif semantics == "physical":
        tension = max(0.0, spring + damper) if ell > l0 else 0.0
    elif ell <= l0:
        tension = 0.0
    elif damper <= 0.0:
        tension = spring * (1.0 + damper / np.sqrt(spring**2 + damper**2))
    else:
        tension = spring * (1.0 + 2.0 * damper / np.sqrt(4.0 * spring**2 + damper**2))
    big_e = transformer_matrix(m, eq_data, th, method="triangle") @ u + jac.T @ (tension * e)
    thd, pd = m.ic_field_rhs(th, p, big_e)
    return np.concatenate([thd, pd, rdot, mass * m.gravity_m_s2 - tension * e])


def _wire_states(m, eq_data, rng, count):
    n = m.dof
    l0 = eq_data.wire.unstretched_length_m
    mass = eq_data.payload.mass_kg
    out = []
    for i in range(count):
        th = rng.uniform([-np.pi, 0.1, -2.0], [np.pi, 1.2, -0.2])
        p = m.mass_matrix(th) @ rng.uniform(-0.3, 0.3, n)
        direction = np.array([*rng.uniform(-0.2, 0.2, 2), -1.0])
        # mostly taut (stretch up to 0.2 m, tension up to ~8e5 N), every fourth one slack
        ell = l0 + (rng.uniform(-0.3, -0.01) if i % 4 == 3 else rng.uniform(0.01, 0.2))
        r = ell * direction / np.linalg.norm(direction)
        pl = mass * rng.uniform(-1.0, 1.0, 3)
        out.append(np.concatenate([th, p, r, pl]))
    return out


@pytest.mark.parametrize("semantics", ["physical", "smooth_cable", "slack_damped"])
def test_crane_with_wire_rhs_equals_direct(models, equipment, semantics):
    """Figure 14 graph: ẋ equals the direct Lagrange form (IC-field + wire + payload) per
    state block to 1e-12 relative, taut and slack, each wire law."""
    m = models["crane"]
    g = crane_with_wire(m, equipment, wire_semantics=semantics)
    eq = StateEquations(g, assign_causality(g))
    assert list(eq.layout) == ["IC", "C_wire", "I_load"]
    rng = np.random.default_rng(11)
    for x in _wire_states(m, equipment, rng, N_STATES):
        u = rng.uniform(-1.0, 1.0, 3) * np.array([2e5, 3e6, 2e6])
        xd = eq.rhs(x, {"F_act": u})
        ref = _wire_reference(m, equipment, x, u, semantics)
        for blk in (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)):
            assert _close(xd[blk], ref[blk], RTOL_RHS), (blk, xd[blk], ref[blk])


def test_crane_with_wire_rhs_equals_crane_system(models, equipment):
    """Figure 14 graph against bgcrane.crane.system (closed-form crane dynamics, planar
    cylinder triangles): ṗ = Ṁ v + M θ̈, ṙ = ẋ − J θ̇, Ṗ = m ẍ, to 1e-10 relative (the
    closed form and the chain algorithm differ in round-off, and the solve loses digits)."""
    from bgcrane.crane.system import CraneSystem

    m = models["crane"]
    cs = CraneSystem(m, equipment)
    g = crane_with_wire(m, equipment)
    eq = StateEquations(g, assign_causality(g))
    rng = np.random.default_rng(12)
    mass = equipment.payload.mass_kg
    wire = equipment.wire
    for x in _wire_states(m, equipment, rng, N_STATES):
        th, p, r, pl = x[:3], x[3:6], x[6:9], x[9:]
        u = rng.uniform(-1.0, 1.0, 3) * np.array([2e5, 3e6, 2e6])
        v = np.linalg.solve(m.mass_matrix(th), p)
        q6 = np.r_[th, m.point_position(th, wire.link, wire.point_m) + r]
        v6 = np.r_[v, pl / mass]
        acc = cs.acceleration(q6, v6, u)
        mdot = np.einsum("kij,k->ij", m.mass_matrix_derivative(th), v)
        jac = m.point_jacobian(th, wire.link, wire.point_m)
        xd = eq.rhs(x, {"F_act": u})
        assert _close(xd[:3], v, RTOL_FD)
        assert _close(xd[3:6], mdot @ v + m.mass_matrix(th) @ acc[:3], RTOL_FD)
        assert _close(xd[6:9], v6[3:] - jac @ v, RTOL_FD)
        assert _close(xd[9:], mass * acc[3:], RTOL_FD)


def test_crane_with_wire_rollout_equals_direct(models, equipment):
    """An RK4 rollout (0.1 s, dt 2e-3) of the Figure 14 graph from a taut, swinging state ends
    where the same RK4 on the direct form ends, to 1e-9 relative per block."""
    m = models["crane"]
    g = crane_with_wire(m, equipment)
    eq = StateEquations(g, assign_causality(g))
    x0 = _wire_states(m, equipment, np.random.default_rng(13), 1)[0]
    u = np.array([1e5, 2.5e6, 1.5e6])
    _, xs = eq.simulate(x0, duration_s=0.1, dt_s=2e-3, u={"F_act": u})
    ref = _rk4(lambda x: _wire_reference(m, equipment, x, u, "physical"), x0, 2e-3, 50)
    for blk in (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)):
        assert _close(xs[-1][blk], ref[blk], RTOL_ROLLOUT)


# ---------------------------------------------------------------- causality reports


def test_plain_arm_reports_derivative_causality(models):
    """Figure 10, rigid bodies with ideal joints: the body rotations take integral
    causality, the translational inertias I_m1 and I_m2 depend on them (derivative), the
    explicit states are the two angular momenta and two angles; assembly eliminates the two
    (tests/test_bondgraph_derivative.py simulates it)."""
    a = assign_causality(arm_plain(models["arm"]))
    assert a.derivative_causality == ["I_m1", "I_m2"]
    assert a.integral == ["I_J1", "I_J2"]
    assert a.states == 4 and a.algebraic_loops == []
    eq = StateEquations(a.graph, a)
    assert eq.n_states == 4 and [d.element for d in eq.eliminated] == ["I_m1", "I_m2"]


@pytest.mark.parametrize(
    "build,model_name,states",
    [
        (pendulum_ic, "pendulum", 2),
        (pendulum_actuated, "pendulum", 2),
        (arm_ic, "arm", 4),
        (crane_ic, "crane", 6),
        (crane_with_wire, "crane", 12),
    ],
)
def test_ic_and_crane_graphs_are_integral(models, build, model_name, states):
    """The IC-field graphs and both crane graphs: every storage port integral, no loops, and
    2 n states (+ 6 for the wire vector and payload momentum)."""
    a = assign_causality(build(models[model_name]))
    assert a.derivative_causality == [] and a.algebraic_loops == [] and a.arbitrary == []
    assert a.states == states


# ---------------------------------------------------------------- power


def _graphs_with_states(models, equipment):
    rng = np.random.default_rng(21)
    for name, (model_name, build) in IC_GRAPHS.items():
        m = models[model_name]
        g = build(m)
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, m.dof)
            x = np.r_[q, m.mass_matrix(q) @ rng.uniform(-2, 2, m.dof)]
            yield g, x, _inputs(name, m, rng)
    m = models["crane"]
    g = crane_with_wire(m, equipment)
    for x in _wire_states(m, equipment, rng, 5):
        yield g, x, {"F_act": rng.uniform(-1.0, 1.0, 3) * 1e6}


def _signed_powers(g: BondGraph, eq: StateEquations, vals, el):
    out = []
    for b in g.bonds_of(el):
        p = float(vals[(b.index, "e")] @ vals[(b.index, "f")])
        out.append(p if b.head.element is el else -p)
    return np.array(out)


def test_power_balance_at_junctions_transformers_and_ic_field(models, equipment):
    """At random states: the powers into each junction and each MTF sum to zero to round-off,
    and the IC-field's dH/dt (central difference along ẋ) equals the net power into its two
    ports."""
    cache: dict[int, StateEquations] = {}
    for g, x, u in _graphs_with_states(models, equipment):
        eq = cache.setdefault(id(g), StateEquations(g, assign_causality(g)))
        vals = eq.evaluate(x, u)
        for el in g.elements.values():
            if isinstance(el, ZeroJunction | OneJunction | MTF):
                pw = _signed_powers(g, eq, vals, el)
                assert abs(pw.sum()) <= RTOL_POWER * np.abs(pw).sum() + 1e-300, el.name
        ic = g.elements["IC"]
        assert isinstance(ic, ICField)
        sl = eq.layout["IC"]
        xd = eq.rhs(x, u)[sl]
        h = 1e-6
        dh_dt = (ic.energy(x[sl] + h * xd) - ic.energy(x[sl] - h * xd)) / (2 * h)
        net_in = _signed_powers(g, eq, vals, ic).sum()
        assert abs(dh_dt - net_in) <= RTOL_FD_POWER * max(abs(net_in), 1e-9 * ic.energy(x[sl]))


# ---------------------------------------------------------------- summaries, diagrams, imports


def test_summaries_have_the_keys_the_cli_embeds(models):
    """summaries(name) gives one entry per seed graph with name, states,
    derivative_causality and algebraic_loops, matching the causality analysis."""
    expect = {
        "pendulum": [("pendulum_ic", 2, []), ("pendulum_actuated", 2, [])],
        "arm": [("arm_plain", 4, ["I_m1", "I_m2"]), ("arm_ic", 4, [])],
        "crane": [("crane_ic", 6, []), ("crane_with_wire", 12, [])],
    }
    for model_name, rows in expect.items():
        got = summaries(model_name, model=models[model_name])
        assert [(d["name"], d["states"], d["derivative_causality"]) for d in got] == rows
        for d in got:
            assert d["algebraic_loops"] == []
            assert {"name", "states", "derivative_causality", "algebraic_loops"} <= set(d)


def test_diagrams_are_written_as_png(models, tmp_path):
    """save_diagrams writes one PNG per seed graph, and refuses to overwrite by default."""
    from bgcrane.errors import ReportError

    paths = save_diagrams("arm", tmp_path, model=models["arm"])
    assert [p.name for p in paths] == ["arm_plain.png", "arm_ic.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ReportError):
        save_diagrams("arm", tmp_path, model=models["arm"])


def test_bondgraph_imports_no_engine_and_no_matplotlib():
    """Importing bgcrane.bondgraph loads neither an engine, the harness nor matplotlib."""
    code = (
        "import sys, bgcrane.bondgraph; "
        "print(sorted(m for m in ('pinocchio', 'mujoco', 'validate', 'matplotlib') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
