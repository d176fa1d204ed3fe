"""The compiled bond-graph equations (StateEquations.compiled) against the Python assembly.

Each graph's :class:`StateEquations` is traced once into straight-line code
(:meth:`StateEquations.compiled`) and compiled; its rates must equal the reference
:meth:`StateEquations.rhs` at random states to round-off, for every seed graph of
bgcrane.graphs.seed (Figures 6, 8, 10, 11, 14 and the winch) and the hydraulic
graphs (the cylinder bench and the crane with its circuit), and its RK4 rollout the
reference :meth:`StateEquations.simulate`. The reference is the Python assembly of the same
element equations, not values copied from the compiled code; the two differ in round-off
only (another linear solver: elimination in scalar arithmetic against LAPACK's LU; M and
∂M/∂θ from the composite-rigid-body algorithm and dual numbers against the model's spatial
algebra; the eliminated inputs' rates by dual numbers against complex steps). The
tolerances below are derived from the measured gaps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import bgcrane
from bgcrane.bondgraph import (
    MSE,
    BondGraph,
    C,
    CompiledEquations,
    I,
    NotTraceable,
    OneJunction,
    R,
    assemble,
    ops_of,
)
from bgcrane.errors import DifferentialIndexError, InputError, NumericalError
from bgcrane.graphs import (
    arm_ic,
    arm_on_base,
    arm_plain,
    crane_ic,
    crane_with_winch,
    crane_with_wire,
    pendulum_actuated,
    pendulum_ic,
)
from bgcrane.graphs.hydraulic import crane_hydraulic, cylinder_bench
from bgcrane.hydraulics.loader import load_hydraulics
from bgcrane.hydraulics.plants import CylinderBench, HydraulicCrane

from .test_bondgraph_derivative import driven_mass, lever
from .test_bondgraph_textbook import resistive_loop

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

pytest.importorskip("numba")

#: Rates, compiled against Python (:func:`_port_gap`): measured 1.5e-14 over 60 random states
#: per graph (arm_ic's IC.q, the joint rates M⁻¹p by two solvers, κ(M) ε; 4.6e-15 on the six
#: states below; the cylinder bench's circuit is the same float operations in the same
#: order, 0), round-off; 100× the largest.
RTOL_RHS = 1.5e-12
#: RK4 paths over 20 steps, compiled against Python, the motion from x0 (:func:`_port_gap`):
#: measured 1.5e-15 (pendulum_actuated), the rates' round-off accumulated; 100×.
RTOL_PATH = 1.5e-13
#: Random states per graph.
N_STATES = 6


@pytest.fixture(scope="module")
def models():
    return {name: bgcrane.load(name) for name in ("pendulum", "arm", "crane")}


@pytest.fixture(scope="module")
def hydraulics():
    h = load_hydraulics()
    return {"bench": CylinderBench(h, "boom_cylinder", 1.0e5), "crane": HydraulicCrane()}


def _port_gap(eq, got: np.ndarray, ref: np.ndarray) -> float:
    """The largest |got − ref| of each port's values (the states of one name: IC.p[0..n], one
    unit) relative to that port's largest |ref| over all rows (the scale of its rates over
    the random states, or of its motion along a path); the worst port. Per port, not per
    variable: a rate that is zero by structure (the slew joint's ṗ on a level base) is an
    exact 0 in the kernel and round-off in Python; over all rows, not per row: a port whose
    rates nearly cancel at one state (a payload at rest on its wire) has only round-off
    left there, in both paths."""
    got, ref = np.atleast_2d(got), np.atleast_2d(ref)
    ports = [name.split("[")[0] for name in eq.state_names]
    worst = 0.0
    for port in dict.fromkeys(ports):
        cols = [i for i, p in enumerate(ports) if p == port]
        scale = float(np.max(np.abs(ref[:, cols])))
        gap = float(np.max(np.abs(got[:, cols] - ref[:, cols])))
        worst = max(worst, gap / scale if scale > 0 else gap)
    return worst


# ---------------------------------------------------------------------------- states


def _ic(model, rng, count):
    """IC-field states (θ, p = M(θ) θ̇): θ anywhere, θ̇ in ±2 rad/s."""
    q, v, _ = model.random_state(rng, count)
    return [np.r_[qi, model.mass_matrix(qi) @ vi] for qi, vi in zip(q, v, strict=True)]


def _plain(model, rng, count):
    """Fig. 10 states (p_J1, φ1, p_J2, φ2) of random joint states (the stage's map)."""
    from validate.stages.bond_graphs import plain_arm_state

    q, v, _ = model.random_state(rng, count)
    return [plain_arm_state(model, qi, vi) for qi, vi in zip(q, v, strict=True)]


def _wire(model, equipment, rng, count, *, winch=False):
    """Fig. 14 states (θ, p, r[, L₀], P): the wire mostly taut (stretch up to 0.2 m), every
    third one slack; θ in the crane's working range."""
    mass = equipment.payload.mass_kg
    out = []
    for i in range(count):
        th = rng.uniform([-np.pi, 0.1, -2.0], [np.pi, 1.2, -0.2])
        p = model.mass_matrix(th) @ rng.uniform(-0.3, 0.3, 3)
        direction = np.array([*rng.uniform(-0.2, 0.2, 2), -1.0])
        rest = rng.uniform(5.0, 40.0) if winch else equipment.wire.unstretched_length_m
        ell = rest + (rng.uniform(-0.3, -0.01) if i % 3 == 2 else rng.uniform(0.01, 0.2))
        r = ell * direction / np.linalg.norm(direction)
        pl = mass * rng.uniform(-1.0, 1.0, 3)
        out.append(np.r_[th, p, r, rest, pl] if winch else np.r_[th, p, r, pl])
    return out


def _circuit_parts(circuit, xh, rng):
    """The graph's parts of a circuit state, off equilibrium: the oil ±0.1 %, the spools
    anywhere in their stroke and moving; and random valve commands."""
    h = circuit.h
    parts, u = {}, {}
    for name in circuit.names:
        i = circuit.index[name]
        valve = name.split(".")[0]
        if name.endswith("spool_rate"):
            parts[f"I_spool_{valve}"] = [
                h.valves[valve].spool_mass_kg * 0.1 * rng.standard_normal()
            ]
        elif name.endswith("spool"):
            parts[f"C_spool_{valve}"] = [h.valves[valve].spool_stroke_m * rng.uniform(-1, 1)]
        else:
            parts[f"C_{name}"] = [xh[i] * (1.0 + 1e-3 * rng.standard_normal())]
    for v in circuit.valve_names:
        u[v] = float(rng.uniform(-1, 1))
    return parts, u


def _bench_states(plant, eq, rng, count):
    out = []
    for _ in range(count):
        s = rng.uniform(0.05, 0.95) * plant.cylinder.stroke_m
        x = plant.holding_state(s, supply_pa=2e7)
        parts, u = _circuit_parts(plant.circuit, x[2:], rng)
        parts.update({"I_load": [plant.mass_kg * rng.uniform(-0.2, 0.2)], "position": [s]})
        out.append((eq.pack(parts), u))
    return out


def _crane_states(plant, eq, rng, count):
    out = []
    sysm = plant.system
    for _ in range(count):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.0, 0.8), rng.uniform(-1.2, -0.2)])
        x = plant.holding_state(q, supply_pa=rng.uniform(5e6, 27e6))
        parts, u = _circuit_parts(plant.circuit, x[12:], rng)
        tip, _ = sysm.tip(q)
        parts.update(
            {
                "IC": np.r_[q, sysm.model.mass_matrix(q) @ (0.05 * rng.standard_normal(3))],
                "C_wire": x[3:6] - tip + 0.01 * rng.standard_normal(3),
                "I_load": sysm.mass_kg * (x[9:12] + 0.1 * rng.standard_normal(3)),
            }
        )
        out.append((eq.pack(parts), u))
    return out


def _cases(models, hydraulics, name: str):
    """(equations, [(x, u), ...]) of a graph at random states."""
    from bgcrane.io.equipment import load_equipment

    rng = np.random.default_rng(sum(map(ord, name)))
    pen, arm, crane = models["pendulum"], models["arm"], models["crane"]
    n = N_STATES
    if name == "pendulum_ic":
        eq = assemble(pendulum_ic(pen))
        return eq, [(x, None) for x in _ic(pen, rng, n)]
    if name == "pendulum_actuated":
        eq = assemble(pendulum_actuated(pen))
        return eq, [
            (x, {"tau": rng.uniform(-5, 5, 1), "F_tip": rng.uniform(-5, 5, 3)})
            for x in _ic(pen, rng, n)
        ]
    if name == "arm_plain":
        eq = assemble(arm_plain(arm, joint_damping_n_m_s=[0.3, 0.2]))
        return eq, [(x, None) for x in _plain(arm, rng, n)]
    if name == "arm_plain_undamped":
        eq = assemble(arm_plain(arm))
        return eq, [(x, None) for x in _plain(arm, rng, n)]
    if name == "arm_ic":
        eq = assemble(arm_ic(arm))
        return eq, [(x, {"tau": rng.uniform(-20, 20, 2)}) for x in _ic(arm, rng, n)]
    if name == "crane_ic":
        eq = assemble(crane_ic(crane))
        return eq, [(x, {"tau": rng.uniform(-1e5, 1e5, 3)}) for x in _ic(crane, rng, n)]
    equipment = load_equipment()
    forces = np.array([2e5, 3e6, 2e6])
    if name.startswith("crane_with_wire"):
        law = name.removeprefix("crane_with_wire").strip("_") or "physical"
        eq = assemble(crane_with_wire(crane, equipment, wire_semantics=law))
        return eq, [
            (x, {"F_act": forces * rng.uniform(-1, 1, 3)}) for x in _wire(crane, equipment, rng, n)
        ]
    if name == "crane_with_winch":
        eq = assemble(crane_with_winch(crane, equipment, wire_semantics="smooth_cable"))
        return eq, [
            (x, {"F_act": forces * rng.uniform(-1, 1, 3), "omega_drum": rng.uniform(-4, 4, 1)})
            for x in _wire(crane, equipment, rng, n, winch=True)
        ]
    if name == "cylinder_bench":
        plant = hydraulics["bench"]
        eq = assemble(cylinder_bench(plant.circuit, plant.mass_kg, gravity_m_s2=plant.gravity_m_s2))
        return eq, _bench_states(plant, eq, rng, n)
    if name == "crane_hydraulic":
        plant = hydraulics["crane"]
        eq = assemble(crane_hydraulic(plant.circuit, plant.system))
        return eq, _crane_states(plant, eq, rng, n)
    raise KeyError(name)


#: Every seed graph (with the arm's damped variant the validate run simulates, and each wire
#: law of Figure 14) and the hydraulic graphs.
GRAPHS = [
    "pendulum_ic",
    "pendulum_actuated",
    "arm_plain",
    "arm_plain_undamped",
    "arm_ic",
    "crane_ic",
    "crane_with_wire",
    "crane_with_wire_smooth_cable",
    "crane_with_wire_slack_damped",
    "crane_with_winch",
    "cylinder_bench",
    "crane_hydraulic",
]


# ---------------------------------------------------------------------------- the rates


@pytest.mark.parametrize("name", GRAPHS)
def test_compiled_rates_equal_the_python_assembly(models, hydraulics, name):
    """ẋ of the kernel at random states, one at a time and as one batch, equals
    StateEquations.rhs to round-off (RTOL_RHS per port)."""
    eq, cases = _cases(models, hydraulics, name)
    ce = eq.compiled()
    assert isinstance(ce, CompiledEquations) and ce.backend == "numba"
    ref = np.array([eq.rhs(x, u) for x, u in cases])
    got = np.array([ce.rhs(x, u) for x, u in cases])
    assert _port_gap(eq, got, ref) <= RTOL_RHS
    if all(u is None for _, u in cases):
        batch = ce.rhs(np.array([x for x, _ in cases]))
        np.testing.assert_array_equal(batch, got)  # the same kernel, row by row


def test_the_kernel_is_straight_line_code_with_the_constants_folded(models):
    """The traced rhs has no loop, no call but the math hooks, and the pendulum's IC-field
    graph is a handful of lines (M is 1×1: θ̇ = p / M, ṗ = −m g l sin θ − b θ̇ + τ)."""
    eq = assemble(pendulum_ic(models["pendulum"]))
    lines, outs, sig = eq.compiled().trace()
    assert sig == [] and len(outs) == 2
    assert len(lines) <= 16
    source = eq.compiled().source()
    body = source.split("def rhs(")[1].split("def rhs_batch")[0]
    assert "for " not in body and "while " not in body
    calls = {c for line in lines for c in ("np.sin", "np.cos", "np.linalg", "einsum") if c in line}
    assert calls <= {"np.sin", "np.cos"}


# ---------------------------------------------------------------------------- rollouts


@pytest.mark.parametrize(
    "name, dt",
    [
        ("pendulum_actuated", 1e-3),
        ("arm_plain", 1e-3),
        ("crane_ic", 1e-3),
        ("crane_with_wire", 1e-3),
        ("cylinder_bench", 1e-5),
        ("crane_hydraulic", 1e-5),
    ],
)
def test_compiled_rollout_equals_python_simulate(models, hydraulics, name, dt):
    """The kernel's RK4 from one random state equals StateEquations.simulate over 20 steps
    (RTOL_PATH per port), with the same times."""
    eq, cases = _cases(models, hydraulics, name)
    x0, u = cases[0]
    t_ref, x_ref = eq.simulate(x0, duration_s=20 * dt, dt_s=dt, u=u)
    t_got, x_got = eq.compiled().simulate(x0, duration_s=20 * dt, dt_s=dt, u=u)
    np.testing.assert_array_equal(t_got, t_ref)
    assert x_got.shape == x_ref.shape == (21, eq.n_states)
    # the motion from x0 (a state's own magnitude would hide the gaps of its increments)
    assert _port_gap(eq, x_got - x0, x_ref - x0) <= RTOL_PATH


def test_rollout_with_inputs_of_time_and_state_and_a_batch(models):
    """Inputs given as u(t, x) are called at each stage as the reference does; a batch of
    initial states rolls out each as alone."""
    eq = assemble(pendulum_actuated(models["pendulum"]))
    ce = eq.compiled()

    def u(t, x):
        return {"tau": [2.0 * math.sin(5.0 * t) - 0.1 * x[1]], "F_tip": [0.0, 0.0, math.cos(t)]}

    x0 = np.array([0.4, -0.2])
    t_ref, x_ref = eq.simulate(x0, duration_s=0.03, dt_s=1e-3, u=u)
    t_got, x_got = ce.simulate(x0, duration_s=0.03, dt_s=1e-3, u=u)
    np.testing.assert_array_equal(t_got, t_ref)
    assert _port_gap(eq, x_got - x0, x_ref - x0) <= RTOL_PATH
    starts = np.array([[0.4, -0.2], [-1.0, 0.3], [2.5, 0.0]])
    const = {"tau": [0.5], "F_tip": [1.0, 0.0, -2.0]}
    _, batch = ce.simulate(starts, duration_s=0.02, dt_s=1e-3, u=const)
    assert batch.shape == (3, 21, 2)
    for b in range(3):
        _, alone = ce.simulate(starts[b], duration_s=0.02, dt_s=1e-3, u=const)
        np.testing.assert_array_equal(batch[b], alone)


# ---------------------------------------------------------------------------- elimination


def test_eliminated_storage_with_a_moving_source_equals_the_python_assembly():
    """Derivative causality on textbook graphs: the lever (two masses eliminated) and a mass
    driven at v(t) = V sin ωt (its input's explicit time derivative ∂u/∂t, here by a dual
    number in t). The source's law is written with ops_of, so that it traces."""
    for eq, xs, ts in (
        (assemble(lever()), np.random.default_rng(3).uniform(-1, 1, (5, 3)), [0.0] * 5),
        (
            assemble(driven_mass(lambda env: 0.4 * ops_of(env.t).sin(3.0 * env.t))),
            np.array([[0.02], [-0.05], [0.0]]),
            [0.1, 1.3, 2.0],
        ),
    ):
        ce = eq.compiled()
        ref = np.array([eq.rhs(x, None, t) for x, t in zip(xs, ts, strict=True)])
        got = np.array([ce.rhs(x, None, t) for x, t in zip(xs, ts, strict=True)])
        assert _port_gap(eq, got, ref) <= RTOL_RHS
        assert ce.report()["derivative_method"] == "dual numbers"


def test_a_derivative_of_an_input_signal_is_refused_on_the_compiled_path_too():
    eq = assemble(driven_mass(lambda env: env.input("v_cmd")))
    with pytest.raises(DifferentialIndexError, match="reads the input signal 'v_cmd'"):
        eq.compiled().rhs(np.array([0.0]), {"v_cmd": 1.0})


# ---------------------------------------------------------------------------- what does not trace


def test_an_algebraic_loop_is_not_traced_and_says_so():
    """No shipped graph has an algebraic loop (validate checks each seed graph's, the
    hydraulic test the circuit's); one is solved by a root finder in Python only."""
    eq = assemble(resistive_loop())
    with pytest.raises(NotTraceable, match=r"algebraic loop through \[.*'R1', 'R2', 'R3'\]"):
        eq.compiled().rhs(np.array([0.5]))
    assert eq.rhs(np.array([0.5])).shape == (1,)  # the reference path still solves it


def test_a_law_that_casts_to_float_names_its_element():
    g = BondGraph("cast")
    j = g.add(OneJunction("1"))
    g.connect(g.add(MSE("push", lambda env: float(env.state("m")[0]) ** 2)), j)
    g.connect(j, g.add(I("m", 2.0)))
    g.connect(j, g.add(R("b", 0.5)))
    eq = assemble(g)
    with pytest.raises(NotTraceable, match="the law of push"):
        eq.compiled().rhs(np.array([1.0]))
    with pytest.raises(InputError, match="the input 'tau'"):
        assemble(arm_ic(bgcrane.load("arm"))).compiled().rhs(np.zeros(4))


def test_the_moving_base_field_is_not_traced(models):
    from bgcrane.scenarios import vessel_regular_motion

    eq = assemble(arm_on_base(vessel_regular_motion(), models["arm"]))
    # the deck's motion (a function of time in numpy) is the first law met
    with pytest.raises(NotTraceable, match="the law of MSf_base"):
        eq.compiled().rhs(np.zeros(4), {"tau": np.zeros(2)})


def test_a_state_that_is_not_finite_is_a_numerical_error(models, hydraulics):
    """A chamber emptied of oil: the kernel, which cannot branch on a value as the
    reference's checks do, raises when ẋ, or the rollout's state, is not finite."""
    eq, cases = _cases(models, hydraulics, "cylinder_bench")
    x, u = cases[0]
    x = x.copy()
    x[eq.layout["C_pump"].start] = -1e-6
    with pytest.raises(NumericalError, match="not finite"):
        eq.compiled().rhs(x, u)
    with pytest.raises(NumericalError, match="step from t = 0 s gives a state that is not") as info:
        eq.compiled().simulate(x, duration_s=1e-4, dt_s=1e-5, u=u)
    assert info.value.time_s == 0.0


def test_the_python_backend_runs_the_same_module():
    """Without numba the generated module runs in Python: the same straight-line code."""
    eq = assemble(lever())
    x = np.array([0.3, -0.1, 0.2])
    np.testing.assert_allclose(
        eq.compiled(backend="python").rhs(x), eq.compiled(backend="numba").rhs(x), rtol=1e-15
    )
    with pytest.raises(InputError, match="backend"):
        eq.compiled(backend="fortran")


def test_a_linear_c_law_stays_on_the_reference_numbers():
    """The reference path is unchanged by the tracing hooks: a complex step still passes the
    lever's TFs (derivative_method 'complex step'), and a C's law keeps floats."""
    eq = assemble(lever())
    eq.rhs(np.array([0.3, -0.1, 0.2]))
    assert eq.report()["derivative_method"] == "complex step"
    assert C("k", 0.5).effort(np.array([1.0])).dtype == float
