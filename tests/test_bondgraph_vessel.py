"""Issue 14, the bond-graph part: the IC-field graphs on a moving base (a vessel's deck), the
base's twist a modulated flow source 'MSf_base'. Causality, the state equations against
Model.forward_dynamics(base=...), the base wrench against Model.moving_base_energy, the fixed
base against the seed graphs, Galilean invariance, the energy budget over an RK4 rollout,
the diagram and bad input."""

from __future__ import annotations

import io

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

import bgcrane
from bgcrane.bondgraph import (
    MSE,
    MSF,
    BaseMotionSource,
    BondGraph,
    MovingBaseICField,
    OneJunction,
    R,
    StateEquations,
    assign_causality,
    draw,
)
from bgcrane.errors import CausalityError, InputError
from bgcrane.graphs import (
    arm_ic,
    arm_on_base,
    crane_ic,
    crane_on_base,
    pendulum_ic,
    pendulum_on_base,
    stored_energy,
)
from bgcrane.numerics.integrators import integrate
from bgcrane.numerics.spatial import crf, crm
from bgcrane.rigid.root_motion import BaseState
from bgcrane.sea.vessel import Mount, RegularMotion, euler_zyx

# Measured on the shipped models at 20 random states and times each (heave 1.5 m, roll
# 0.12 rad, a mount 8 m off the ship's reference point and turned): the largest relative
# errors were θ̇ 2.5e-15, θ̈ against forward_dynamics 1.8e-15, ṗ against the Newton-Euler
# momentum rate 1.7e-14, the MSf's effort against moving_base_energy's root wrench 5.3e-15,
# T against its kinetic energy 1.4e-15, p against ∂T/∂θ̇ 4.4e-15, the Galilean check
# 2.2e-14. Round-off only; the bound is ~50x the largest.
RTOL = 1e-12
# The fixed base against the seed graphs (the same formulas in another arrangement: ∂T/∂θ by
# spatial cross products rather than ½ θ̇ᵀ ∂M/∂θ θ̇): measured 8e-16; bound ~60x.
RTOL_SEED = 5e-14
# The graph's RK4 rollout (bgcrane.numerics.integrators, 0.5 s at 5 ms) against the same RK4 on
# Model.forward_dynamics(base=...): measured 3.5e-16 (the stages agree to round-off and the
# rollout is short); bound ~60x.
RTOL_ROLLOUT = 2e-14
# Energy budget E(t) − E(0) − ∫ (P_base + P_joint − P_diss) dt over that rollout, relative to
# the largest of T and |W_base|: RK4's and Simpson's truncation, both O(dt⁴) (measured on
# the arm 2e-8 at 5 ms, 2.3e-7 at 10 ms, 9e-10 at 2.5 ms: the factor 16 per halving; the
# pendulum 1.3e-9, the crane 3e-11); bound 15x the largest.
RTOL_BUDGET = 3e-7
# Net power into the IC-field against dT/dt by a central difference in time along (ẋ, V₀(t)),
# h = 1e-5 s: truncation ~h² |d³T/dt³| and cancellation ~1e-16 T / h; measured 4.6e-10,
# bound ~40x.
RTOL_FD_POWER = 2e-8
# Junction and transformer power sums: sums of products of size P, round-off ~1e-15 P.
RTOL_POWER = 1e-12
N_STATES = 20
DAMPING = 0.1  # joint friction of the pendulum and arm graphs [N m s/rad]

BUILDERS = {"pendulum": pendulum_on_base, "arm": arm_on_base, "crane": crane_on_base}
SEED = {"pendulum": pendulum_ic, "arm": arm_ic, "crane": crane_ic}


@pytest.fixture(scope="module")
def models():
    return {name: bgcrane.load(name) for name in BUILDERS}


@pytest.fixture(scope="module")
def motion():
    """A rolling, pitching, heaving deck; the crane's root 8 m off the reference point."""
    return RegularMotion(
        amplitude=[0.8, 0.6, 1.5, 0.12, 0.08, 0.05],
        period_s=[9.0, 8.0, 7.0, 6.5, 7.5, 11.0],
        phase_rad=[0.1, 0.5, 1.0, 1.5, 2.0, 2.5],
        mount=Mount(position_m=np.array([8.0, -3.0, 2.5]), rotation=euler_zyx(0.1, -0.05, 0.7)),
    )


def _damping(name: str) -> float:
    return 0.0 if name == "crane" else DAMPING


def _graph(name, m, motion):
    g = BUILDERS[name](motion, m)
    return g, StateEquations(g, assign_causality(g))


def _tau(name, m, q, rng):
    if name == "pendulum":
        return {}, np.zeros(m.dof)
    tau = rng.uniform(-1.0, 1.0, m.dof) * float(np.max(np.abs(m.gravity_torque(q))))
    return {"tau": tau}, tau


def _close(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b))) <= rtol * float(np.max(np.abs(b)))


def _bond(g, name):
    return next(b for b in g.bonds if b.name == name)


def _momentum_rate(m, q, v, qdd, base):
    """ṗ along the motion, written apart from the field: p_i = S_iᵀ H_i in root coordinates
    (H_i = Σ_{l≥i} I_l V_l), so ṗ_i = (V_{i−1} × S_i)ᵀ H_i + S_iᵀ Σ_{l≥i} (I_l A_l +
    V_l ×* I_l V_l), the Newton-Euler recursion V_i = V_{i−1} + S_i q̇_i, A_i = A_{i−1} +
    V_{i−1} × S_i q̇_i + S_i q̈_i from the root's V₀ and V̇₀ (gravity is no momentum rate)."""
    kin = m.kinematics(q)
    s, inertia = kin.S[0], kin.inertia[0]
    v0, a0, _ = base.in_root_frame()
    vel, acc = v0.copy(), a0.copy()
    prev, vels, rates = [], [], []
    for i in range(m.dof):
        prev.append(vel)
        acc = acc + crm(vel) @ s[i] * v[i] + s[i] * qdd[i]
        vel = vel + s[i] * v[i]
        vels.append(vel)
        rates.append(inertia[i] @ acc + crf(vel) @ inertia[i] @ vel)
    out = np.zeros(m.dof)
    for i in range(m.dof):
        h = sum(inertia[l] @ vels[l] for l in range(i, m.dof))
        out[i] = (crm(prev[i]) @ s[i]) @ h + s[i] @ sum(rates[i:])
    return out


# ---------------------------------------------------------------- causality


@pytest.mark.parametrize("name", list(BUILDERS))
def test_graphs_on_a_moving_base_are_integral_causal(models, motion, name):
    """The MSf drives the base port; every storage port is integral, no algebraic loop, no
    arbitrary choice, and the states are the 2 n of the seed's IC-field (θ, p)."""
    m = models[name]
    g = BUILDERS[name](motion, m)
    a = assign_causality(g)
    assert a.derivative == [] and a.derivative_causality == []
    assert a.integral == ["IC.p", "IC.q", "IC.b"]
    assert a.algebraic_loops == [] and a.loops == [] and a.arbitrary == []
    assert a.states == 2 * m.dof and a.is_integral
    src = g.elements["MSf_base"]
    assert isinstance(src, BaseMotionSource) and isinstance(src, MSF) and src.kind == "MSf"
    assert isinstance(g.elements["IC"], MovingBaseICField)
    # the source imposes the flow of the base junction and receives its effort (the wrench);
    # the field receives the flow and returns the effort
    assert a.stroke_table()["base_V0"] == "MSf_base" and a.stroke_table()["V0_b"] == "1_V0"
    assert list(StateEquations(g, a).layout) == ["IC"]


# ---------------------------------------------------------------- against the reference


@pytest.mark.parametrize("name", list(BUILDERS))
def test_state_equations_match_forward_dynamics_on_the_moving_base(models, motion, name):
    """At random states and times: with p = M θ̇ + M_qb V₀ the graph's θ̇ is θ̇; its ṗ is the
    Newton-Euler momentum rate along q̈ = Model.forward_dynamics(base=motion.at(t)); the θ̈
    the field recovers from ṗ is that q̈; the MSf's effort is the wrench the base exerts
    (moving_base_energy's total_force_n_nm); the field's T is the absolute kinetic energy."""
    m = models[name]
    g, eq = _graph(name, m, motion)
    ic = g.elements["IC"]
    base_bond, p_bond = _bond(g, "base_V0"), _bond(g, "qd_p")
    rng = np.random.default_rng(14)
    n = m.dof
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, n)
        v = rng.uniform(-2.0, 2.0, n)
        t = float(rng.uniform(0.0, 30.0))
        base = motion.at(t)
        v0, a0, _ = base.in_root_frame()
        u, tau = _tau(name, m, q, rng)
        x = np.r_[q, ic.momentum(q, v, v0)]
        vals = eq.evaluate(x, u, t)
        xd = eq.rhs(x, u, t)
        qdd = m.forward_dynamics(q, v, tau - _damping(name) * v, base=base)
        assert _close(xd[:n], v, RTOL)
        assert _close(xd[n:], _momentum_rate(m, q, v, qdd, base), RTOL)
        assert _close(ic.acceleration(x, v0, a0, vals[(p_bond.index, "e")]), qdd, RTOL)
        ref = m.moving_base_energy(q, v, qdd, base)
        assert _close(vals[(base_bond.index, "f")], v0, 0.0)
        assert _close(vals[(base_bond.index, "e")], ref.total_force_n_nm, RTOL)
        assert abs(ic.energy(x, v0) - ref.kinetic_j) <= RTOL * ref.kinetic_j


@pytest.mark.parametrize("name", list(BUILDERS))
def test_momentum_is_the_gradient_of_the_reference_kinetic_energy(models, motion, name):
    """p = ∂T/∂θ̇ with T moving_base_energy's kinetic energy: a central difference of a
    quadratic is exact (step 1 rad/s), so they agree to round-off (measured 3e-15)."""
    m = models[name]
    ic = BUILDERS[name](motion, m).elements["IC"]
    rng = np.random.default_rng(15)
    n = m.dof
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)
        base = motion.at(float(rng.uniform(0.0, 30.0)))
        zero = np.zeros(n)

        def kinetic(w, q=q, base=base, zero=zero):
            return m.moving_base_energy(q, w, zero, base).kinetic_j

        grad = np.array([(kinetic(v + e) - kinetic(v - e)) / 2.0 for e in np.eye(n)])
        assert _close(ic.momentum(q, v, base.in_root_frame()[0]), grad, RTOL)
        mm, mqb = ic.mass_matrices(q)
        assert _close(mm, m.mass_matrix(q), RTOL) and mqb.shape == (n, 6)


# ---------------------------------------------------------------- limits


@pytest.mark.parametrize("name", list(BUILDERS))
def test_a_fixed_base_gives_the_seed_ic_field_graph(models, name):
    """With zero motion the state equations are the seed's IC-field graph's (p = M θ̇), and
    the deck delivers no power."""
    m = models[name]
    still = RegularMotion(amplitude=np.zeros(6), period_s=np.ones(6))
    g, eq = _graph(name, m, still)
    seed = SEED[name](m)
    eq_seed = StateEquations(seed, assign_causality(seed))
    assert eq.state_names == eq_seed.state_names
    assert {e.name for e in seed.elements.values()} <= set(g.elements)
    rng = np.random.default_rng(16)
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, m.dof)
        x = np.r_[q, m.mass_matrix(q) @ rng.uniform(-2.0, 2.0, m.dof)]
        u, _ = _tau(name, m, q, rng)
        t = float(rng.uniform(0.0, 10.0))
        assert _close(eq.rhs(x, u, t), eq_seed.rhs(x, u), RTOL_SEED)
        assert eq.power(eq.evaluate(x, u, t))["base_V0"] == 0.0
        ic, ic_seed = g.elements["IC"], seed.elements["IC"]
        assert abs(ic.energy(x) - ic_seed.energy(x)) <= RTOL_SEED * ic_seed.energy(x)
        assert _close(ic.velocity(x), ic_seed.velocity(x), RTOL_SEED)


def test_an_effort_on_the_base_port_is_derivative_causality(models):
    """A base port given an effort (a free-floating base) would need the base's momentum as a
    state: SCAP reports IC.b in derivative causality and assembly refuses, naming it."""
    m = models["arm"]
    g = BondGraph("free_base")
    ic = g.add(MovingBaseICField("IC", m))
    j = g.add(OneJunction("1_qd"))
    g.connect(j, (ic, "p"))
    g.connect(j, (ic, "q"))
    g.connect(j, g.add(R("R", np.eye(m.dof), dim=m.dof)))
    g.connect(g.add(MSE("W", lambda env: np.zeros(6), dim=6)), (ic, "b"))
    a = assign_causality(g)
    assert a.derivative == ["IC.b"] and a.integral == ["IC.p", "IC.q"]
    with pytest.raises(CausalityError, match=r"IC\.b"):
        StateEquations(g, a)


class _Uniform:
    """A root drifting at constant velocity, turned by a constant rotation."""

    def __init__(self, velocity, rotation):
        self.velocity, self.rotation = np.asarray(velocity, float), rotation

    def at(self, t):
        z = np.zeros(3)
        return BaseState(self.velocity * t, self.rotation, self.velocity, z, z, z)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_uniform_translation_changes_no_acceleration(models, name):
    """Galilean invariance: a root moving at constant velocity (so p ≠ M θ̇ and its V₀ mixes
    with θ̇ in T) gives the joint accelerations of the fixed base, under gravity Rᵀ g."""
    m = models[name]
    rot = euler_zyx(0.2, -0.1, 0.4)
    g, eq = _graph(name, m, _Uniform([3.0, -2.0, 1.0], rot))
    g_tilted, eq_tilted = _graph(name, m, _Uniform(np.zeros(3), rot))
    ic = g.elements["IC"]
    p_bond = _bond(g, "qd_p")
    rng = np.random.default_rng(17)
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, m.dof), rng.uniform(-2.0, 2.0, m.dof)
        u, _ = _tau(name, m, q, rng)
        t = float(rng.uniform(0.0, 10.0))
        qdd = []
        for gg, e in ((g, eq), (g_tilted, eq_tilted)):
            v0, a0, _ = gg.elements["MSf_base"].motion.at(t).in_root_frame()
            x = np.r_[q, gg.elements["IC"].momentum(q, v, v0)]
            pd = e.evaluate(x, u, t)[(p_bond.index, "e")]
            qdd.append(gg.elements["IC"].acceleration(x, v0, a0, pd))
        assert _close(qdd[0], qdd[1], RTOL)
        assert not _close(ic.momentum(q, v, [3.0, -2.0, 1.0, 0, 0, 0]), m.mass_matrix(q) @ v, 1e-3)


# ---------------------------------------------------------------- rollouts and energy


class _GraphSystem:
    """The graph's equations as a bgcrane.numerics.integrators System in (θ, θ̇): p from θ̇ at the
    stage's time, θ̈ from the graph's ṗ."""

    time_dependent = True

    def __init__(self, g, motion):
        self.g, self.motion = g, motion
        self.eq = StateEquations(g, assign_causality(g))
        self.ic = g.elements["IC"]
        self.n = self.ic.dof
        self.nu = self.n if "tau" in g.elements else 0
        self.p_bond = _bond(g, "qd_p").index

    def state(self, q, v, t):
        return np.r_[q, self.ic.momentum(q, v, self.motion.at(t).in_root_frame()[0])]

    def acceleration(self, q, v, u, *, implicit_dt=0.0, t=0.0):
        assert implicit_dt == 0.0
        v0, a0, _ = self.motion.at(t).in_root_frame()
        x = self.state(q, v, t)
        vals = self.eq.evaluate(x, {"tau": u} if self.nu else {}, t)
        return self.ic.acceleration(x, v0, a0, vals[(self.p_bond, "e")])


class _ReferenceSystem:
    time_dependent = True

    def __init__(self, m, motion, damping, nu):
        self.m, self.motion, self.damping = m, motion, damping
        self.n, self.nu = m.dof, nu

    def acceleration(self, q, v, u, *, implicit_dt=0.0, t=0.0):
        tau = u if self.nu else np.zeros(self.n)
        return self.m.forward_dynamics(q, v, tau - self.damping * v, base=self.motion.at(t))


def _rollout(name, m, motion, dt):
    g = BUILDERS[name](motion, m)
    sysg = _GraphSystem(g, motion)
    rng = np.random.default_rng(18)
    q0 = np.array([0.3, 0.6, -1.0]) if name == "crane" else rng.uniform(-1.0, 1.0, m.dof)
    v0 = rng.uniform(-1.0, 1.0, m.dof)
    tau = 0.3 * m.gravity_torque(q0) if sysg.nu else np.zeros(0)
    ctrl = (lambda t, q, v: tau) if sysg.nu else None
    run = integrate(sysg, q0, v0, dt_s=dt, duration_s=0.5, method="rk4", controller=ctrl)
    return g, sysg, tau, ctrl, q0, v0, run


def _budget(g, sysg, tau, run):
    """max |E(t) − E(0) − ∫ (P_base + P_joint − P_diss)| / max(T, |W_base|), the powers from
    the graph's bonds at the steps, integrated by Simpson's rule."""
    u = {"tau": tau} if sysg.nu else {}
    total, kinetic, p_net, p_base = [], [], [], []
    for t, q, v in zip(run.t_s, run.q, run.v, strict=True):
        x = sysg.state(q, v, float(t))
        e = stored_energy(g, x, float(t))
        total.append(e["total"])
        kinetic.append(e["kinetic"])
        pw = sysg.eq.power(sysg.eq.evaluate(x, u, float(t)))
        p_base.append(pw["base_V0"])
        p_net.append(pw["base_V0"] + pw.get("tau_qd", 0.0) - pw.get("qd_R", 0.0))
    work = cumulative_simpson(np.array(p_net), x=run.t_s, initial=0.0)
    w_base = cumulative_simpson(np.array(p_base), x=run.t_s, initial=0.0)
    residual = np.array(total) - total[0] - work
    return float(np.max(np.abs(residual))) / max(max(kinetic), float(np.max(np.abs(w_base))))


@pytest.mark.parametrize("name", list(BUILDERS))
def test_rollout_and_energy_budget_on_the_vessel(models, motion, name):
    """RK4 (bgcrane.numerics.integrators, 0.5 s at 5 ms) of the graph's equations: the same run as
    RK4 on Model.forward_dynamics(base=...) to round-off, and the energy budget
    d/dt (T + V) = P_base + P_joint − P_diss closes to RK4's and Simpson's truncation."""
    m = models[name]
    g, sysg, tau, ctrl, q0, v0, run = _rollout(name, m, motion, 5e-3)
    ref = integrate(
        _ReferenceSystem(m, motion, _damping(name), sysg.nu),
        q0,
        v0,
        dt_s=5e-3,
        duration_s=0.5,
        controller=ctrl,
    )
    assert _close(run.q, ref.q, RTOL_ROLLOUT) and _close(run.v, ref.v, RTOL_ROLLOUT)
    assert np.max(np.abs(run.q[-1] - q0)) > 1e-2  # it moved
    rel = _budget(g, sysg, tau, run)
    assert rel <= RTOL_BUDGET, rel
    if name == "arm":  # the residual is truncation: fourth order in dt
        g2, sys2, tau2, *_, run2 = _rollout(name, m, motion, 1e-2)
        assert _budget(g2, sys2, tau2, run2) > 10.0 * rel


@pytest.mark.parametrize("name", list(BUILDERS))
def test_power_balance_of_junctions_transformers_and_field(models, motion, name):
    """Powers into each junction and MTF sum to zero; the net power into the IC-field's three
    ports equals dT/dt along (ẋ, V₀(t)) (central difference in time, h = 1e-5 s)."""
    m = models[name]
    g, eq = _graph(name, m, motion)
    ic = g.elements["IC"]
    src = g.elements["MSf_base"]
    rng = np.random.default_rng(19)
    h = 1e-5
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, m.dof)
        t = float(rng.uniform(0.0, 30.0))
        v0 = src.motion.at(t).in_root_frame()[0]
        x = np.r_[q, ic.momentum(q, rng.uniform(-2.0, 2.0, m.dof), v0)]
        u, _ = _tau(name, m, q, rng)
        vals = eq.evaluate(x, u, t)
        powers = {
            el.name: np.array(
                [
                    float(vals[(b.index, "e")] @ vals[(b.index, "f")])
                    * (1.0 if b.head.element is el else -1.0)
                    for b in g.bonds_of(el)
                ]
            )
            for el in g.elements.values()
        }
        for el in g.elements.values():
            if el.kind in ("0", "1", "MTF"):
                pw = powers[el.name]
                assert abs(pw.sum()) <= RTOL_POWER * np.abs(pw).sum() + 1e-300, el.name
        xd = eq.rhs(x, u, t)

        def energy(s, xd=xd, x=x, t=t):
            return ic.energy(x + s * h * xd, src.motion.at(t + s * h).in_root_frame()[0])

        dt_dt = (energy(1.0) - energy(-1.0)) / (2 * h)
        net_in = powers["IC"].sum()
        assert abs(dt_dt - net_in) <= RTOL_FD_POWER * max(abs(net_in), ic.energy(x, v0))
        assert abs(powers["IC"][2]) > 0.0  # the base port does carry power


# ---------------------------------------------------------------- diagram and bad input


def test_the_diagram_draws_the_flow_source(models, motion):
    """draw() renders the crane's graph with its strokes; the MSf is labelled 'MSf:MSf_base'."""
    g = crane_on_base(motion, models["crane"])
    fig = draw(g, assign_causality(g))
    labels = {t.get_text() for t in fig.axes[0].texts}
    assert {"MSf:MSf_base", "IC:IC", "MTF:T_g_base", "Se:g"} <= labels
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=60)
    assert buf.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"


class _Batched:
    def at(self, t):
        z = np.zeros((2, 3))
        return BaseState(z, np.stack([np.eye(3)] * 2), z, z, z, z)


@pytest.mark.parametrize(
    "call,argument",
    [
        (lambda m, mo: crane_on_base(BaseState.fixed(), m), "motion"),
        (lambda m, mo: crane_on_base(None, m), "motion"),
        (lambda m, mo: crane_on_base(_Batched(), m), "motion.at(t)"),
        (lambda m, mo: crane_on_base(mo, "crane"), "model"),
        (lambda m, mo: crane_on_base(mo, m, joint_damping_n_m_s=[1.0, 2.0]), "joint_damping_n_m_s"),
        (lambda m, mo: crane_on_base(mo, m, joint_damping_n_m_s=-1.0), "joint_damping_n_m_s"),
        (
            lambda m, mo: MovingBaseICField("IC", m).momentum(np.zeros(3), np.zeros(3), [0] * 5),
            "v0",
        ),
        (
            lambda m, mo: MovingBaseICField("IC", m).momentum(np.zeros(2), np.zeros(3), [0] * 6),
            "theta",
        ),
        (lambda m, mo: MovingBaseICField("IC", m).velocity(np.zeros(5), np.zeros(6)), "x"),
        (lambda m, mo: MovingBaseICField("IC", m).momentum(np.zeros(3), np.zeros(3), None), "v0"),
        (lambda m, mo: stored_energy(crane_ic(m), np.zeros(6), 0.0), "graph"),
    ],
)
def test_bad_input_names_the_argument(models, motion, call, argument):
    with pytest.raises(InputError) as info:
        call(models["crane"], motion)
    assert info.value.argument == argument
