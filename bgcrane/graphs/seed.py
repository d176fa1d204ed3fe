"""The seed's bond graphs (Figures 6, 8, 10, 11 and 14) built from bgcrane.bondgraph elements."""

from __future__ import annotations

from typing import Any

import numpy as np

from bgcrane.bondgraph.arithmetic import ops_of
from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    C,
    Df,
    Equation,
    I,
    ICField,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
)
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.two_ports import MTF, TF
from bgcrane.crane.cylinders import transformer_matrix
from bgcrane.crane.winch import Winch
from bgcrane.errors import CausalityError, InputError, ModelStructureError
from bgcrane.io.equipment import load_equipment
from bgcrane.laws.wire import WIRE_LAWS, check_law, damper_force
from bgcrane.rigid.shipped import load

#: How the wire behaves, as in bgcrane.crane.system: the laws of :mod:`bgcrane.laws.wire`.
WIRE_SEMANTICS = WIRE_LAWS

__all__ = [
    "GRAPHS_BY_MODEL",
    "WIRE_SEMANTICS",
    "WireCField",
    "add_gravity",
    "add_ic_field",
    "arm_ic",
    "arm_plain",
    "crane_ic",
    "crane_with_winch",
    "crane_with_wire",
    "pendulum_actuated",
    "pendulum_ic",
    "seed_graphs",
]


def _load(model: Any, name: str) -> Any:
    if model is None:
        return load(name)
    return model


def add_ic_field(
    g: BondGraph, model: Any, *, at: tuple[float, float] = (0.0, 0.0)
) -> tuple[ICField, OneJunction]:
    """Add the IC-field 'IC' of ``model`` and its 1-junction '1_qd' (common flow θ̇).

    Returns:
        (the IC-field, the 1-junction) — generalized forces are bonded onto the junction.
    """
    x, y = at
    ic = g.add(ICField("IC", model), at=(x, y - 2.0))
    j = g.add(OneJunction("1_qd"), at=(x, y))
    g.connect(j, (ic, "p"), name="qd_p")
    g.connect(j, (ic, "q"), name="qd_q")
    return ic, j


def add_gravity(
    g: BondGraph, model: Any, junction: OneJunction, *, at: tuple[float, float] = (0.0, 2.0)
) -> MTF:
    """Bond gravity onto the θ̇ junction as the seed's Se/MTF pair.

    The Se 'g' holds |g| [m/s²]; the MTF 'T_g' maps θ̇ to its flow with the (1, n) modulus
    −g(θ)ᵀ/|g| (g(θ) = ∂V/∂θ, the model's gravity_torque), so its effort on the junction is
    −g(θ): its flow is the downward momentum rate of the bodies, Σ mᵢ (−ḣᵢ) [kg m/s].
    """
    n = model.dof
    gmag = float(np.linalg.norm(model.gravity_m_s2))
    x, y = at
    se = g.add(Se("g", gmag), at=(x, y + 2.0))

    def weight(env) -> np.ndarray:
        return -env.dynamics(model).gravity_torque(env.displacement("IC"))[None, :] / gmag

    tg = g.add(MTF("T_g", weight, dims=(n, 1)), at=(x, y))
    g.connect(se, (tg, "b"), name="g_Tg")
    g.connect((tg, "a"), junction, name="Tg_qd")
    return tg


def _joint_damping(
    g: BondGraph, junction: OneJunction, n: int, damping: Any, at: tuple[float, float]
) -> None:
    b = np.asarray(damping, dtype=float).reshape(-1)
    if b.size not in (1, n) or np.any(b < 0) or not np.all(np.isfinite(b)):
        raise InputError("joint_damping_n_m_s", f"one damping or {n}, each >= 0", damping)
    r = g.add(R("R_joint", np.diag(np.broadcast_to(b, (n,))), dim=n), at=at)
    g.connect(junction, r, name="qd_R")


def pendulum_ic(model: Any = None, *, joint_damping_n_m_s: float = 0.1) -> BondGraph:
    """Seed Figure 6: the pendulum link as an IC-field, gravity Se/MTF, joint friction R.

    State (θ, p); E = −g(θ) − b θ̇.

    Args:
        model: the pendulum Model (default ``bgcrane.load('pendulum')``).
        joint_damping_n_m_s: viscous joint friction b [N m s/rad].
    """
    model = _load(model, "pendulum")
    g = BondGraph("pendulum_ic", description="seed Fig. 6: pendulum link with an IC-field")
    _, j = add_ic_field(g, model)
    add_gravity(g, model, j, at=(-2.5, 0.0))
    _joint_damping(g, j, model.dof, joint_damping_n_m_s, at=(2.5, 0.0))
    return g


def pendulum_actuated(model: Any = None, *, joint_damping_n_m_s: float = 0.1) -> BondGraph:
    """Seed Figure 8: the pendulum with a joint torque and a force on the link tip.

    Inputs: ``tau`` (n,) joint torque [N m]; ``F_tip`` (3,) world force at the tip frame [N],
    through the MTF 'J_tip' (modulus: the tip's linear Jacobian (3, n)).
    """
    model = _load(model, "pendulum")
    n = model.dof
    g = BondGraph("pendulum_actuated", description="seed Fig. 8: pendulum with actuators")
    _, j = add_ic_field(g, model)
    add_gravity(g, model, j, at=(-2.5, 0.0))
    _joint_damping(g, j, n, joint_damping_n_m_s, at=(2.5, -1.5))
    tau = g.add(MSE("tau", lambda env: env.input("tau"), dim=n), at=(0.0, 2.5))
    g.connect(tau, j, name="tau_qd")
    f = g.add(MSE("F_tip", lambda env: env.input("F_tip"), dim=3), at=(5.0, 1.5))

    def tip(env) -> np.ndarray:
        return env.dynamics(model).point_jacobian(env.displacement("IC"), model.tip_frame)

    jt = g.add(MTF("J_tip", tip, dims=(n, 3)), at=(2.5, 1.5))
    g.connect(f, (jt, "b"), name="F_J")
    g.connect((jt, "a"), j, name="J_qd")
    return g


def arm_ic(model: Any = None, *, joint_damping_n_m_s: Any = 0.1) -> BondGraph:
    """Seed Figure 11 (section 3.3): the 2-DOF arm as an IC-field with gravity, friction and
    joint torques (input ``tau`` (2,) [N m]); ``joint_damping_n_m_s`` one viscous friction
    for both joints or one per joint [N m s/rad]."""
    model = _load(model, "arm")
    n = model.dof
    g = BondGraph("arm_ic", description="seed Fig. 11: 2-DOF arm with an IC-field")
    _, j = add_ic_field(g, model)
    add_gravity(g, model, j, at=(-2.5, 0.0))
    _joint_damping(g, j, n, joint_damping_n_m_s, at=(2.5, 0.0))
    tau = g.add(MSE("tau", lambda env: env.input("tau"), dim=n), at=(0.0, 2.5))
    g.connect(tau, j, name="tau_qd")
    return g


def _rot2(phi: complex) -> np.ndarray:
    # complex-safe: the elimination of the arm's derivative causality differentiates it (by
    # a complex step, or by dual numbers on the compiled path)
    ops = ops_of(phi)
    c, s = ops.cos(phi), ops.sin(phi)
    return np.array([[c, -s], [s, c]])


def arm_plain(model: Any = None, *, joint_damping_n_m_s: Any = None) -> BondGraph:
    """Seed Figure 10: the 2-DOF arm as a plain graph of rigid bodies with ideal pin joints.

    Each body i has its centre-of-mass velocity (x, z) on a 1-junction 'v_i' with the
    translational inertia 'I_mi' (2-dim, mᵢ·1) and its weight 'Se_gi', and its angular velocity
    on a 1-junction 'w_i' with the rotational inertia 'I_Ji' and a detector 'phi_i' that
    integrates the body angle for the MTFs. A joint is a 0-junction per body adding the
    velocity of the joint point, v_c + ω × r ('T_A1', 'T_B1', 'T_B2', modulated by the body
    angle); the shoulder is held by the flow source 'Sf_A' (zero velocity), the elbow joins the
    two bodies' joint points. With ideal joints the four translational inertias depend on the
    two rotations: SCAP must report derivative causality (seed section 3.3);
    :func:`bgcrane.bondgraph.assemble` eliminates them.

    Args:
        model: the arm Model (default ``bgcrane.load('arm')``).
        joint_damping_n_m_s: None (the seed's figure), or viscous joint friction (b₁, b₂)
            [N m s/rad]: an R 'R_shoulder' on ω₁ and an R 'R_elbow' on the relative rate
            ω₂ − ω₁, taken off a 0-junction 'elbow_rate' between 'w2' and 'w1'.
    """
    model = _load(model, "arm")
    chain = model.chain
    if chain.dof != 2 or any(not np.allclose(j.axis, [0.0, -1.0, 0.0]) for j in chain.joints):
        raise ModelStructureError(
            chain.path, "arm_plain needs a planar 2-joint chain with axes -y (the shipped arm)"
        )
    gz = float(model.gravity_m_s2[2])
    b1, b2 = chain.bodies
    com1 = b1.com_m[[0, 2]]
    com2 = b2.com_m[[0, 2]]
    elbow = chain.joints[1].origin[[0, 2], 3]
    # joint points relative to the COM, in each body frame (x, z)
    r_a1, r_b1, r_b2 = -com1, elbow - com1, -com2
    jrot = np.array([[0.0, -1.0], [1.0, 0.0]])

    def lever(r: np.ndarray, phi_name: str):
        return lambda env: (jrot @ _rot2(env.displacement(phi_name)[0]) @ r)[:, None]

    g = BondGraph("arm_plain", description="seed Fig. 10: 2-DOF arm, rigid bodies, ideal joints")
    for k, (body, x0, side) in enumerate(((b1, 0.0, -1.0), (b2, 10.0, 1.0)), start=1):
        v = g.add(OneJunction(f"v{k}"), at=(x0, 0.0))
        w = g.add(OneJunction(f"w{k}"), at=(x0, -4.0))
        g.connect(v, g.add(I(f"I_m{k}", body.mass_kg, dim=2), at=(x0 + 2.0 * side, 1.0)))
        g.connect(g.add(Se(f"Se_g{k}", [0.0, body.mass_kg * gz]), at=(x0 + 2.0 * side, -1.0)), v)
        g.connect(w, g.add(I(f"I_J{k}", body.inertia_com[1, 1]), at=(x0 + 2.0 * side, -3.3)))
        g.connect(w, g.add(Df(f"phi{k}"), at=(x0 + 2.0 * side, -4.7)))
    v1, v2 = g.elements["v1"], g.elements["v2"]
    w1, w2 = g.elements["w1"], g.elements["w2"]
    za = g.add(ZeroJunction("A1"), at=(1.5, 2.5))
    ta = g.add(MTF("T_A1", lever(r_a1, "phi1"), dims=(1, 2)), at=(1.5, -2.0))
    g.connect(v1, za)
    g.connect(w1, (ta, "a"))
    g.connect((ta, "b"), za)
    g.connect(za, g.add(Sf("Sf_A", [0.0, 0.0]), at=(1.5, 4.5)))
    zb1 = g.add(ZeroJunction("B1"), at=(4.0, 0.0))
    tb1 = g.add(MTF("T_B1", lever(r_b1, "phi1"), dims=(1, 2)), at=(4.0, -2.5))
    g.connect(v1, zb1)
    g.connect(w1, (tb1, "a"))
    g.connect((tb1, "b"), zb1)
    zb2 = g.add(ZeroJunction("B2"), at=(7.0, 0.0))
    tb2 = g.add(MTF("T_B2", lever(r_b2, "phi2"), dims=(1, 2)), at=(7.0, -2.5))
    g.connect(zb1, zb2, name="elbow")
    g.connect(zb2, v2)
    g.connect(zb2, (tb2, "b"))
    g.connect((tb2, "a"), w2)
    if joint_damping_n_m_s is not None:
        b = np.asarray(joint_damping_n_m_s, dtype=float).reshape(-1)
        if b.shape != (2,) or np.any(b < 0) or not np.all(np.isfinite(b)):
            raise InputError("joint_damping_n_m_s", "two dampings >= 0 [N m s/rad]", b)
        g.connect(w1, g.add(R("R_shoulder", b[0]), at=(-2.0, -5.5)))
        rel = g.add(ZeroJunction("elbow_rate"), at=(5.0, -5.5))
        g.connect(w2, rel)  # ω₂ in, ω₁ and the relative rate out: ω_rel = ω₂ − ω₁
        g.connect(rel, w1)
        g.connect(rel, g.add(R("R_elbow", b[1]), at=(5.0, -7.0)))
    return g


def crane_ic(model: Any = None) -> BondGraph:
    """Seed Figure 11 (section 4): the 3-DOF crane as an IC-field with gravity and joint
    torques (input ``tau`` (3,) [N m])."""
    model = _load(model, "crane")
    g = BondGraph("crane_ic", description="seed §4 Fig. 11: 3-DOF crane with an IC-field")
    _, j = add_ic_field(g, model)
    add_gravity(g, model, j, at=(-2.5, 0.0))
    tau = g.add(MSE("tau", lambda env: env.input("tau"), dim=model.dof), at=(2.5, 0.0))
    g.connect(tau, j, name="tau_qd")
    return g


def _fig14_crane(
    g: BondGraph, model: Any, eq: Any, drive: Any = None
) -> tuple[OneJunction, ZeroJunction]:
    """Add Figure 14's crane side to ``g``: the IC-field with gravity, the actuators' MSe
    'F_act' through the MTF 'T_act' (the seed's T(θ)ᵀ) — or, with ``drive``, whatever
    ``drive(g, j)`` bonds onto the θ̇ junction j —, the tip MTF 'J_tip' onto the
    0-junction '0_tip', and the wire's 1-junction '1_wire' on it; returns ('1_wire',
    '0_tip')."""

    n = model.dof
    na = 1 + len(eq.cylinders)
    link, point = eq.wire.link, np.asarray(eq.wire.point_m, dtype=float)
    _, j = add_ic_field(g, model)
    add_gravity(g, model, j, at=(-2.5, 0.0))
    if drive is not None:
        drive(g, j)
    else:
        act = g.add(MSE("F_act", lambda env: env.input("F_act"), dim=na), at=(0.0, 4.5))

        def actuators(env) -> np.ndarray:
            q = env.displacement("IC")
            if env.traced:  # the same T(θ), from the traced kinematics
                return env.dynamics(model).transformer_matrix(eq, q).T
            return transformer_matrix(model, eq, q, method="general").T

        tact = g.add(MTF("T_act", actuators, dims=(n, na)), at=(0.0, 2.5))
        g.connect(act, (tact, "b"), name="F_T")
        g.connect((tact, "a"), j, name="T_qd")
    jt = g.add(
        MTF(
            "J_tip",
            lambda env: env.dynamics(model).point_jacobian(env.displacement("IC"), link, point),
            dims=(n, 3),
        ),
        at=(2.5, 0.0),
    )
    g.connect(j, (jt, "a"), name="qd_J")
    z = g.add(ZeroJunction("0_tip"), at=(5.0, 0.0))
    g.connect((jt, "b"), z, name="J_tip")
    jw = g.add(OneJunction("1_wire"), at=(5.0, -2.5))
    g.connect(jw, z, name="wire_tip")
    return jw, z


def _fig14_payload(g: BondGraph, model: Any, tip: ZeroJunction, mass: float) -> None:
    """Add Figure 14's payload on the 0-junction ``tip``: the 1-junction '1_load' with its
    weight 'Se_load' and its inertia 'I_load' (3-dim, m·1)."""
    jl = g.add(OneJunction("1_load"), at=(7.5, 0.0))
    g.connect(tip, jl, name="tip_load")
    g.connect(
        g.add(Se("Se_load", mass * np.asarray(model.gravity_m_s2)), at=(7.5, 2.0)),
        jl,
        name="weight",
    )
    g.connect(jl, g.add(I("I_load", mass, dim=3), at=(9.5, 0.0)), name="load_I")


def crane_with_wire(
    model: Any = None,
    equipment: Any = None,
    *,
    wire_semantics: str = "physical",
    drive: Any = None,
) -> BondGraph:
    """Seed Figure 14: the crane with its cylinders and slew motor, the wire and the payload.

    Actuators: the MSe 'F_act' (input ``F_act`` (1 + ncyl,): slew torque [N m], cylinder forces
    [N]) through the MTF 'T_act' whose modulus is the seed's T(θ)ᵀ (row 0 the slew joint, then
    dL/dθ of each cylinder). The MTF 'J_tip' maps θ̇ to the velocity of the wire's upper end;
    the 0-junction '0_tip' adds the wire's stretch rate ṙ to it to give the payload velocity
    (junction '1_load': inertia 'I_load' (3-dim, m·1), weight 'Se_load'). The wire is the
    1-junction '1_wire' with the C-field 'C_wire' (state r, the vector from the sheave to the
    payload [m]; tension-only spring k max(0, |r| − l₀) û) and the R 'R_wire' (the damper along
    the wire: the tension of the wire law, ``bgcrane.laws.wire.tension``, less the spring's;
    modulated by r).

    States: θ (3), p (3), r (3), payload momentum P (3) [N s].

    Args:
        model: the crane Model (default ``bgcrane.load('crane')``).
        equipment: the crane's equipment (default ``bgcrane.io.equipment.load_equipment()``).
        wire_semantics: one of :data:`WIRE_SEMANTICS`.
        drive: None for the MSe 'F_act'; else ``drive(g, j)`` bonds the actuators onto the
            θ̇ junction j (the hydraulic drive of :func:`bgcrane.graphs.crane_hydraulic`).
    """

    check_law(wire_semantics)
    model = _load(model, "crane")
    eq = load_equipment() if equipment is None else equipment
    k = eq.wire.stiffness_n_m
    cd = eq.wire_damping_n_s_m
    l0 = eq.wire.unstretched_length_m
    mass = eq.payload.mass_kg

    g = BondGraph(
        "crane_with_wire",
        description="seed Fig. 14: crane, cylinders, slew motor, wire and payload",
    )
    jw, z = _fig14_crane(g, model, eq, drive)

    def spring(r: np.ndarray) -> np.ndarray:
        ops = ops_of(r)
        ell = ops.norm(r)
        return r * (k * ops.maximum(ell - l0, 0.0)) / ell

    def energy(r: np.ndarray) -> float:
        return 0.5 * k * max(float(np.linalg.norm(r)) - l0, 0.0) ** 2

    def damper(f: np.ndarray, env) -> np.ndarray:
        # The wire law's tension less the spring's (bgcrane.laws.wire.damper_force), along û.
        r = env.displacement("C_wire")
        ops = ops_of(r, f)
        ell = ops.norm(r)
        u = r / ell
        rate = u @ f
        return u * damper_force(ops.maximum(ell - l0, 0.0), rate, k, cd, wire_semantics, ops)

    g.connect(
        jw,
        g.add(C("C_wire", effort_fn=spring, energy_fn=energy, dim=3), at=(3.5, -4.5)),
        name="wire_C",
    )
    g.connect(jw, g.add(R("R_wire", effort_fn=damper, dim=3), at=(6.5, -4.5)), name="wire_R")
    _fig14_payload(g, model, z, mass)
    return g


class WireCField(C):
    """The wire paid out by a winch as a two-port C-field: ports 'r' (3) and 'L0' (1).

    State (r, L₀) (4,): r the vector from the sheave to the payload [m], L₀ the paid-out
    (unstretched) length [m]. Energy E = ½ k max(|r| − L₀, 0)²; the efforts out are its
    gradient: on 'r' the spring force F_s û = ∂E/∂r (û = r/|r|, F_s = k max(|r| − L₀, 0)) [N],
    on 'L0' ∂E/∂L₀ = −F_s [N]. Both ports take integral causality (flow in: ṙ and L̇₀), so
    ṙ and L̇₀ are the state's rate; the spring's power is F_s (û·ṙ − L̇₀).

    Args:
        name: element name ('C_wire' in :func:`crane_with_winch`).
        stiffness_n_m: k [N/m] (> 0).
    """

    def __init__(self, name: str, stiffness_n_m: float):
        k = float(stiffness_n_m)
        if not (np.isfinite(k) and k > 0):
            raise InputError("stiffness_n_m", "a positive finite stiffness [N/m]", stiffness_n_m)
        self.stiffness_n_m = k
        super().__init__(name, effort_fn=self.effort, energy_fn=self.energy, dim=4)
        self.ports = {"r": 3, "L0": 1}
        self.state_size = 4

    def spring(self, x: Any) -> tuple[float, np.ndarray]:
        """(F_s [N], û (3,)) at the state (r, L₀) (4,) (numbers or tracers)."""
        x = np.asarray(x)
        if x.dtype != object:
            x = x.astype(float)
        ops = ops_of(x)
        ell = ops.norm(x[:3])
        return self.stiffness_n_m * ops.maximum(ell - x[3], 0.0), x[:3] / ell

    def effort(self, q: np.ndarray) -> np.ndarray:
        """The efforts (F_s û, −F_s) (4,) [N] at the state (r, L₀) (4,): ports 'r' then 'L0'."""
        f, u = self.spring(q)
        return np.append(u * f, -f)

    def energy(self, q: np.ndarray) -> float:
        """E = ½ k max(|r| − L₀, 0)² [J]."""
        f, _ = self.spring(q)
        return 0.5 * f * f / self.stiffness_n_m

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list[Equation], list]:
        """The field's outputs under ``analysis`` (the hook of build_equations): efforts from
        the state when both ports receive their flow; derivative causality otherwise."""
        br, bl = graph.bond_at(self, "r"), graph.bond_at(self, "L0")
        eqs = []
        for b, port, part in ((br, "r", slice(0, 3)), (bl, "L0", slice(3, 4))):
            if analysis.receives(b, self) == "f":
                eqs.append(
                    Equation(
                        self.name,
                        (b.index, "e"),
                        [],
                        lambda v, env, part=part: self.effort(env.state(self.name))[part],
                    )
                )
            else:

                def stuck(v, env, port=port):
                    raise CausalityError(f"{self.label}: port {port!r} is in derivative causality")

                eqs.append(Equation(self.name, (b.index, "f"), [], stuck, derivative=True))
        return eqs, [(br.index, "f"), (bl.index, "f")]


def crane_with_winch(
    model: Any = None,
    equipment: Any = None,
    *,
    wire_semantics: str = "physical",
    winch: Any = None,
) -> BondGraph:
    """Seed Figure 14 with a winch: the wire's unstretched length L₀ is paid out by a drum.

    As :func:`crane_with_wire` (IC-field crane, actuators 'F_act'/'T_act', 'J_tip', '0_tip',
    '1_wire', payload '1_load'/'I_load'/'Se_load'), but the wire is the two-port
    :class:`WireCField` 'C_wire' (state (r, L₀); port 'r' on '1_wire', port 'L0' on the payout
    junction '1_pay', common flow L̇₀) and its damper sits on the scalar stretch rate: the MTF
    'U_wire' (modulus ûᵀ (1, 3), û = r/|r| from C_wire's state) maps ṙ to l̇, the 0-junction
    '0_stretch' splits l̇ into L̇₀ (bond to '1_pay') and the stretch rate l̇ − L̇₀ of the R
    'R_wire' (scalar, effort F_d = ``bgcrane.laws.wire.damper_force`` of the stretch and its rate).
    The drive is the MSf 'MSf_drum' (input ``omega_drum`` (1,), the drum's speed ω [rad/s])
    through the TF 'TF_drum' (ratio r = ``winch.drum_radius_m``: L̇₀ = r ω, drum torque
    = r × the wire port's effort). The winch port receives −F (F = F_s + F_d, the tension),
    so the drum delivers −F L̇₀ and the damper dissipates F_d (û·ṙ − L̇₀).

    States (13): θ (3), p (3) of 'IC'; (r (3), L₀) of 'C_wire'; P (3) of 'I_load'. Every
    storage port is integral, without algebraic loops.

    Args:
        model: the crane Model (default ``bgcrane.load('crane')``).
        equipment: the crane's equipment (default ``bgcrane.io.equipment.load_equipment()``).
        wire_semantics: one of :data:`WIRE_SEMANTICS`.
        winch: a :class:`bgcrane.crane.winch.Winch` (default ``Winch()``).
    """

    check_law(wire_semantics)
    winch = Winch() if winch is None else winch
    if not isinstance(winch, Winch):
        raise InputError("winch", "a bgcrane.crane.winch.Winch", type(winch).__name__)
    model = _load(model, "crane")
    eq = load_equipment() if equipment is None else equipment
    k = eq.wire.stiffness_n_m
    cd = eq.wire_damping_n_s_m
    mass = eq.payload.mass_kg

    g = BondGraph(
        "crane_with_winch",
        description="seed Fig. 14 with a winch: crane, cylinders, slew motor, winch, wire, payload",
    )
    jw, z = _fig14_crane(g, model, eq)

    cw = g.add(WireCField("C_wire", k), at=(3.5, -5.0))
    g.connect(jw, (cw, "r"), name="wire_C")

    def direction(env) -> np.ndarray:
        return cw.spring(env.state("C_wire"))[1][None, :]

    def damper(f: np.ndarray, env) -> np.ndarray:
        # The wire law's tension less the spring's on the stretch rate l̇ − L̇₀.
        x = env.state("C_wire")
        ops = ops_of(x, f)
        stretch = ops.maximum(ops.norm(x[:3]) - x[3], 0.0)
        return np.array([damper_force(stretch, f[0], k, cd, wire_semantics, ops)])

    uw = g.add(MTF("U_wire", direction, dims=(3, 1)), at=(7.5, -3.5))
    g.connect(jw, (uw, "a"), name="wire_U")
    zs = g.add(ZeroJunction("0_stretch"), at=(7.5, -5.5))
    g.connect((uw, "b"), zs, name="U_stretch")
    g.connect(zs, g.add(R("R_wire", effort_fn=damper, dim=1), at=(9.5, -5.5)), name="stretch_R")
    jp = g.add(OneJunction("1_pay"), at=(5.0, -7.5))
    g.connect(zs, jp, name="stretch_pay")
    g.connect(jp, (cw, "L0"), name="pay_C")
    drum = g.add(MSF("MSf_drum", lambda env: env.input("omega_drum"), dim=1), at=(1.0, -7.5))
    tf = g.add(TF("TF_drum", winch.drum_radius_m), at=(3.0, -7.5))
    g.connect(drum, (tf, "a"), name="drum_TF")
    g.connect((tf, "b"), jp, name="TF_pay")

    _fig14_payload(g, model, z, mass)
    return g


#: The seed graphs of each shipped model, in seed order.
GRAPHS_BY_MODEL = {
    "pendulum": (pendulum_ic, pendulum_actuated),
    "arm": (arm_plain, arm_ic),
    "crane": (crane_ic, crane_with_wire),
}


def seed_graphs(model_name: str, model: Any = None) -> list[BondGraph]:
    """Build every seed graph of a shipped model ('pendulum', 'arm', 'crane')."""
    if model_name not in GRAPHS_BY_MODEL:
        raise InputError("model_name", f"one of {sorted(GRAPHS_BY_MODEL)}", model_name)
    model = _load(model, model_name)
    return [build(model) for build in GRAPHS_BY_MODEL[model_name]]
