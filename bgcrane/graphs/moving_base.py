"""Bond graphs of a model whose root frame moves with a prescribed motion (a vessel's deck).

The vessel's motion is a modulated flow source, the MSf 'MSf_base', whose flow is the root's
twist V₀(t) = (v, ω) in root axes at the root origin [m/s, rad/s] (spatial, (v, ω) order, as
:meth:`bgcrane.BaseState.in_root_frame`). It drives the third port 'b' of the IC-field
:class:`MovingBaseICField`, whose states stay (θ, p), the joint angles and the joint momenta
p = ∂L/∂θ̇, so the graph stays integral-causal (2 n states, no algebraic loop).

Lagrangian (time dependent through V₀(t) and the root's rotation R(t)):
L(θ, θ̇, t) = T − V with T = ½ Σ_l V_lᵀ I_l V_l, V_l = V₀ + Σ_{i≤l} S_i θ̇_i (S_i the joint
motion subspaces, I_l the bodies' spatial inertias, both about the root origin in root axes),
and V = −Σ_l m_l g·(p₀ + R c_l), gravity g in the world. Hence

- p = ∂T/∂θ̇ = M(θ) θ̇ + M_qb(θ) V₀ with M_qb's row i = (Ic_i S_i)ᵀ, Ic_i = Σ_{l≥i} I_l;
- ∂T/∂θ_k = −S_kᵀ (V_k ×* H_k), H_k = Σ_{l≥k} I_l V_l (the field's effort on port 'q' is
  its negative, S_kᵀ (V_k ×* H_k));
- ∂V/∂θ_a = −S_aᵀ Σ_{l≥a} (m_l g_r, c_l × m_l g_r), g_r = Rᵀ g (gravity in root axes),
  and ∂V/∂t = −W_gᵀ V₀ with W_g = Σ_l (m_l g_r, c_l × m_l g_r) the weight's wrench;
- ṗ = ∂L/∂θ + E, θ̇ = M⁻¹ (p − M_qb V₀).

Gravity is the seed's Se 'g' (|g|) on a 0-junction '0_g' feeding two MTFs: 'T_g' onto the
joint junction (effort −∂V/∂θ, as the seed's) and 'T_g_base' onto the base junction '1_V0'
(effort W_g), so that the Se's power is −dV/dt. The field's effort on port 'b' is the rate
of the crane's spatial momentum (inertial, in root axes at the root origin),
w = Σ_l (I_l A_l + V_l ×* I_l V_l) with A_l the bodies' spatial accelerations; at '1_V0' the
MSf's effort is then w − W_g: the wrench the base exerts on the crane (the wrench of
:meth:`bgcrane.Model.moving_base_energy`, ``total_force_n_nm``), and its power V₀ᵀ (w − W_g) is the
power the deck delivers. So d/dt (T + V) = P_base + P_joint − P_dissipated, exactly.

The base port takes its flow from the source, the causality of any prescribed motion: its
effort needs the source's rate V̇₀, which the source gives analytically (the motion's
accelerations), and ṗ, the effort on port 'p'; neither θ nor p is differentiated, and the
base port is not a state. Only the wrench output needs V̇₀; the state equations do not.
:func:`~bgcrane.bondgraph.assign_causality` lists 'IC.b' with the integral ports (a flow in is
the input the field accepts there); an effort on it instead (a free-floating base, whose
momentum would have to be a state) is reported as derivative causality and assembly refuses.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from bgcrane.bondgraph.core import (
    MSE,
    MSF,
    MTF,
    BondGraph,
    Env,
    ICField,
    OneJunction,
    R,
    Se,
    ZeroJunction,
)
from bgcrane.bondgraph.equations import Equation
from bgcrane.errors import CausalityError, InputError
from bgcrane.numerics.spatial import crf, crm
from bgcrane.rigid.shipped import load

__all__ = [
    "BASE_GRAPHS_BY_MODEL",
    "BaseMotionSource",
    "MovingBaseICField",
    "add_base_gravity",
    "add_moving_base_field",
    "arm_on_base",
    "crane_on_base",
    "gravity_terms",
    "pendulum_on_base",
    "potential_energy",
    "stored_energy",
]


def _check_model(model: Any, argument: str = "model") -> Any:
    if not (hasattr(model, "kinematics") and hasattr(model, "chain") and hasattr(model, "dof")):
        raise InputError(argument, "a bgcrane.Model (e.g. bgcrane.load('crane'))", type(model))
    return model


def _check_motion(motion: Any) -> Any:
    """The motion must have ``.at(t)`` giving one (unbatched) BaseState."""
    if not callable(getattr(motion, "at", None)):
        raise InputError(
            "motion",
            "an object with .at(t [s]) -> bgcrane.BaseState "
            "(e.g. bgcrane.sea.vessel.RegularMotion)",
            type(motion).__name__,
        )
    state = motion.at(0.0)
    rot = np.asarray(getattr(state, "rotation", None), dtype=object)
    if not callable(getattr(state, "in_root_frame", None)) or rot.shape != (3, 3):
        raise InputError(
            "motion.at(t)", "one bgcrane.BaseState (rotation (3, 3), unbatched)", state
        )
    return motion


def _vector(argument: str, x: Any, size: int) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(argument, f"{size} numbers", type(x).__name__) from None
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        raise InputError(argument, f"{size} finite numbers, shape ({size},)", a.shape)
    return a


def _rev_cumsum(a: np.ndarray) -> np.ndarray:
    """``out[k] = Σ_{l ≥ k} a[l]`` along axis 0."""
    return np.cumsum(a[::-1], axis=0)[::-1]


def _kinematics(model: Any, theta: np.ndarray, env: Env | None = None):
    """(S (n, 6), I (n, 6, 6), Ic (n, 6, 6), c (n, 3)) at θ, about the root origin in root
    axes; once per evaluation of the graph when ``env`` is given."""

    def compute():
        kin = model.kinematics(theta)
        return kin.S[0], kin.inertia[0], kin.composite[0], kin.com[0]

    if env is None:
        return compute()
    return env.memo(("kinematics", id(model), theta.tobytes()), compute)


def _masses(model: Any) -> np.ndarray:
    return np.array([b.mass_kg for b in model.chain.bodies])


def gravity_terms(
    model: Any, theta: Any, gravity_root_m_s2: Any, *, env: Env | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Gravity in the root frame: the generalized gravity ∂V/∂θ and the weight's wrench.

    Args:
        model: a bgcrane.Model.
        theta: joint positions (n,) [rad or m].
        gravity_root_m_s2: gravity in root axes, Rᵀ g (3,) [m/s²].
        env: the graph's Env, to share the kinematics within one evaluation (optional).

    Returns:
        (∂V/∂θ (n,) [N m or N], W_g (6,) [N, N m]): W_g = Σ_l (m_l g_r, c_l × m_l g_r), the
        weight's wrench at the root origin in root axes, (force, moment) order.
    """
    theta = _vector("theta", theta, model.dof)
    g_r = _vector("gravity_root_m_s2", gravity_root_m_s2, 3)
    s, _, _, com = _kinematics(model, theta, env)
    f = np.zeros((model.dof, 6))
    f[:, :3] = _masses(model)[:, None] * g_r
    f[:, 3:] = np.cross(com, f[:, :3])
    f_sub = _rev_cumsum(f)
    return -np.einsum("ax,ax->a", s, f_sub), f_sub[0].copy()


def potential_energy(model: Any, theta: Any, base: Any) -> float:
    """Gravity potential in the world, V = −Σ m_l g·(p₀ + R c_l) [J] (Pinocchio's zero).

    Args:
        model: a bgcrane.Model. theta: (n,). base: a bgcrane.BaseState (one).
    """
    theta = _vector("theta", theta, model.dof)
    _, _, _, com = _kinematics(model, theta)
    com_world = base.position + com @ np.asarray(base.rotation).T
    return -float(_masses(model) @ (com_world @ np.asarray(model.gravity_m_s2, dtype=float)))


class BaseMotionSource(MSF):
    """The vessel's motion as a modulated flow source (kind 'MSf') of the root's twist.

    Args:
        name: element name ('MSf_base' in the builders).
        motion: an object with ``.at(t [s]) -> bgcrane.BaseState`` (e.g.
            :class:`bgcrane.sea.vessel.RegularMotion`, :class:`bgcrane.sea.vessel.IrregularSea`).

    Flow: V₀(t) (6,) = (v, ω) in root axes [m/s, rad/s], from the Env's time t [s].

    Raises:
        InputError: ``motion`` has no ``.at``, or its ``.at(0)`` is not one BaseState.
    """

    def __init__(self, name: str, motion: Any):
        self.motion = _check_motion(motion)
        super().__init__(name, lambda env: self.root(env)[0], dim=6)

    def root(self, env: Env) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(V₀ (6,), V̇₀ (6,), Rᵀ (3, 3)) at the Env's time, once per evaluation."""
        return env.memo(("base", self.name), lambda: self.motion.at(env.t).in_root_frame())

    def state(self, env: Env) -> Any:
        """The root's BaseState at the Env's time."""
        return self.motion.at(env.t)

    def rate(self, env: Env) -> np.ndarray:
        """V̇₀ (6,) [m/s², rad/s²], the derivative of the flow (root axes)."""
        return self.root(env)[1]

    def gravity_root(self, env: Env, gravity_m_s2: np.ndarray) -> np.ndarray:
        """Gravity in root axes, Rᵀ g (3,) [m/s²]."""
        return self.root(env)[2] @ gravity_m_s2


class MovingBaseICField(ICField):
    """The IC-field of a chain whose root moves with a prescribed twist: ports 'p', 'q', 'b'.

    Port 'p' (n): inertial, state p = M θ̇ + M_qb V₀, flow out θ̇ = M⁻¹ (p − M_qb V₀) [rad/s].
    Port 'q' (n): capacitive, state θ, effort out −∂T/∂θ = S_kᵀ (V_k ×* H_k) [N m or N].
    Port 'b' (6): the root's twist V₀ in (the flow of a source), effort out the rate of the
    chain's spatial momentum, w = Σ_l (I_l A_l + V_l ×* I_l V_l) [N, N m] (root axes, root
    origin, (force, moment)); computing it needs V̇₀ (``base_rate``) and ṗ (the effort on 'p').

    With V₀ ≡ 0 it is the seed's IC-field (p = M θ̇, effort −½ θ̇ᵀ ∂M/∂θ θ̇).

    Args:
        name: element name.
        model: a bgcrane.Model (its kinematics give S_i and I_l in root coordinates).
        base_rate: ``env -> V̇₀ (6,)`` [m/s², rad/s²], the derivative of port b's flow
            (:meth:`BaseMotionSource.rate`); None if the wrench is never asked for.

    State: (θ, p), shape (2n,).
    """

    def __init__(
        self,
        name: str,
        model: Any,
        *,
        base_rate: Callable[[Env], np.ndarray] | None = None,
    ):
        super().__init__(name, _check_model(model))
        self.model = model
        self.ports = {"p": self.dof, "q": self.dof, "b": 6}
        self.base_rate = base_rate

    # -- the field's constitutive law (explicit arrays) ---------------------------------------
    def _state(self, x: Any) -> tuple[np.ndarray, np.ndarray]:
        x = _vector("x", x, 2 * self.dof)
        return x[: self.dof], x[self.dof :]

    def _twist(self, v0: Any, *, rest: bool = False) -> np.ndarray:
        if v0 is None:
            if rest:
                return np.zeros(6)
            raise InputError("v0", "the root's twist (6,) [m/s, rad/s]", None)
        return _vector("v0", v0, 6)

    def _inertia(self, theta: np.ndarray, env: Env | None = None):
        """S (n, 6), I (n, 6, 6), F (n, 6) with F_i = Ic_i S_i (the rows of M_qb), M (n, n)."""
        s, inertia, ic, _ = _kinematics(self.model, theta, env)
        f = (ic @ s[:, :, None])[..., 0]
        sf = s @ f.T
        return s, inertia, f, np.triu(sf) + np.triu(sf, 1).T  # M_ij = S_i · Ic_max(i,j) S_j

    def _terms(self, theta: np.ndarray, p: np.ndarray, v0: np.ndarray, env: Env | None = None):
        s, inertia, f, m = self._inertia(theta, env)
        qd = np.linalg.solve(m, p - f @ v0)
        vel = v0 + np.cumsum(s * qd[:, None], axis=0)  # V_l
        h = (inertia @ vel[:, :, None])[..., 0]  # I_l V_l
        hc = _rev_cumsum(h)  # H_k
        e_q = np.einsum("kx,kx->k", s, (crf(vel) @ hc[:, :, None])[..., 0])
        return {"S": s, "I": inertia, "F": f, "M": m, "v0": v0, "qd": qd, "V": vel, "h": h}, e_q

    def mass_matrices(self, theta: Any) -> tuple[np.ndarray, np.ndarray]:
        """(M (n, n), M_qb (n, 6)) at θ (n,): p = M θ̇ + M_qb V₀ [kg m², kg m, kg]."""
        _, _, f, m = self._inertia(_vector("theta", theta, self.dof))
        return m, f

    def momentum(self, theta: Any, theta_dot: Any, v0: Any) -> np.ndarray:
        """p = M θ̇ + M_qb V₀ (n,) [N m s or N s] from θ (n,), θ̇ (n,), V₀ (6,)."""
        m, mqb = self.mass_matrices(theta)
        return m @ _vector("theta_dot", theta_dot, self.dof) + mqb @ self._twist(v0)

    def _at(self, x: Any, v0: Any):
        theta, p = self._state(x)
        return self._terms(theta, p, self._twist(v0, rest=True))

    def velocity(self, x: Any, v0: Any = None) -> np.ndarray:
        """θ̇ = M⁻¹ (p − M_qb V₀) (n,) from the state (θ, p) (2n,) and V₀ (6,) (None: the
        root at rest)."""
        return self._at(x, v0)[0]["qd"]

    def effort_q(self, x: Any, v0: Any = None) -> np.ndarray:
        """The effort on port 'q', −∂T/∂θ (n,), at the state (θ, p) and V₀ (6,) (None: at
        rest)."""
        return self._at(x, v0)[1]

    def _rates(self, terms: dict, e_q: np.ndarray, v0_dot: np.ndarray, p_dot: np.ndarray):
        """(θ̈ (n,), the effort on port 'b' (6,)) from V̇₀ and ṗ."""
        s, inertia, vel, qd = terms["S"], terms["I"], terms["V"], terms["qd"]
        v_prev = np.vstack([terms["v0"], vel[:-1]])  # V_{l-1}, with V₀ before the first body
        sv = s * qd[:, None]
        acc = v0_dot + np.cumsum((crm(v_prev) @ sv[:, :, None])[..., 0], axis=0)  # A_l, θ̈ = 0
        hdot0 = (inertia @ acc[:, :, None])[..., 0] + (crf(vel) @ terms["h"][:, :, None])[..., 0]
        # ṗ_i = ∂T/∂θ_i + S_iᵀ Σ_{l≥i} Ḣ_l, and Ḣ_l = Ḣ⁰_l + I_l Σ_{i≤l} S_i θ̈_i:
        c = -e_q + np.einsum("ix,ix->i", s, _rev_cumsum(hdot0))
        qdd = np.linalg.solve(terms["M"], p_dot - c)
        return qdd, hdot0.sum(axis=0) + terms["F"].T @ qdd

    def _rates_at(self, x: Any, v0: Any, v0_dot: Any, p_dot: Any):
        terms, e_q = self._at(x, self._twist(v0))
        return self._rates(
            terms, e_q, _vector("v0_dot", v0_dot, 6), _vector("p_dot", p_dot, self.dof)
        )

    def acceleration(self, x: Any, v0: Any, v0_dot: Any, p_dot: Any) -> np.ndarray:
        """θ̈ (n,) [rad/s²] from the state (θ, p) (2n,), V₀ (6,), V̇₀ (6,) and ṗ (n,), the
        effort on port 'p' (from the graph): θ̈ = M⁻¹ (ṗ − c), c the rest of ṗ's
        Newton-Euler form."""
        return self._rates_at(x, v0, v0_dot, p_dot)[0]

    def base_effort(self, x: Any, v0: Any, v0_dot: Any, p_dot: Any) -> np.ndarray:
        """The effort on port 'b' (6,) [N, N m]: the rate of the chain's spatial momentum,
        inertial, in root axes at the root origin. Arguments as :meth:`acceleration`."""
        return self._rates_at(x, v0, v0_dot, p_dot)[1]

    def base_momentum(self, x: Any, v0: Any = None) -> np.ndarray:
        """P_b = ∂T/∂V₀ = Σ_l I_l V_l (6,) [N s, N m s], the chain's spatial momentum."""
        return self._at(x, v0)[0]["h"].sum(axis=0)

    def energy(self, x: Any, v0: Any = None) -> float:
        """Kinetic energy T = ½ Σ_l V_lᵀ I_l V_l [J] (absolute, world) at the state (θ, p)
        (2n,) and V₀ (6,) (None: the root at rest, the seed's ½ pᵀ M⁻¹ p)."""
        t = self._at(x, v0)[0]
        return 0.5 * float(np.sum(t["V"] * t["h"]))

    # -- in a graph --------------------------------------------------------------------------
    def outputs(self, env: Env, v0: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """(θ̇, −∂T/∂θ) at the field's state in ``env`` and V₀ (6,), once per evaluation."""
        terms, e_q = self._env_terms(env, self._twist(v0))
        return terms["qd"], e_q

    def _env_terms(self, env: Env, v0: np.ndarray) -> tuple[dict, np.ndarray]:
        v0 = np.asarray(v0, dtype=float)

        def compute() -> dict:
            x = env.state(self.name)
            return self._terms(x[: self.dof], x[self.dof :], v0, env)

        return env.memo(("IC-base", self.name, v0.tobytes()), compute)

    def _wrench(self, env: Env, v0: np.ndarray, p_dot: np.ndarray) -> np.ndarray:
        if self.base_rate is None:
            raise CausalityError(
                f"{self.label}: the wrench on port 'b' needs the rate of the base's twist; "
                "give base_rate"
            )
        v0_dot = _vector("base_rate(env)", self.base_rate(env), 6)
        return self._rates(*self._env_terms(env, v0), v0_dot, p_dot)[1]

    def causal_equations(self, graph: BondGraph, analysis: Any) -> tuple[list[Equation], list]:
        """The field's output equations under ``analysis`` (the hook of build_equations).

        Returns:
            (equations, the variables its state derivative is made of: (flow of 'q', effort
            of 'p')).
        """
        bp, bq, bb = (graph.bond_at(self, k) for k in ("p", "q", "b"))
        rec = analysis.receives
        fb = (bb.index, "f")
        flow_in = rec(bb, self) == "f"
        eqs = []
        name = self.name

        def stuck(port: str) -> Callable:
            def fn(v, env):
                raise CausalityError(
                    f"{self.label}: port {port!r} is in derivative causality (the base port "
                    "must receive the twist from a flow source, 'p' an effort, 'q' a flow)"
                )

            return fn

        if rec(bp, self) == "e" and flow_in:
            eqs.append(
                Equation(
                    name, (bp.index, "f"), [fb], lambda v, env: self._env_terms(env, v[0])[0]["qd"]
                )
            )
        else:
            eqs.append(Equation(name, (bp.index, "e"), [], stuck("p"), derivative=True))
        if rec(bq, self) == "f" and flow_in:
            eqs.append(
                Equation(name, (bq.index, "e"), [fb], lambda v, env: self._env_terms(env, v[0])[1])
            )
        else:
            eqs.append(Equation(name, (bq.index, "f"), [], stuck("q"), derivative=True))
        if flow_in:
            eqs.append(
                Equation(
                    name,
                    (bb.index, "e"),
                    [fb, (bp.index, "e")],
                    lambda v, env: self._wrench(env, v[0], v[1]),
                )
            )
        else:
            eqs.append(Equation(name, fb, [], stuck("b"), derivative=True))
        return eqs, [(bq.index, "f"), (bp.index, "e")]


# ---------------------------------------------------------------------------------------------
# Builders
# ---------------------------------------------------------------------------------------------


def _load(model: Any, name: str) -> Any:
    if model is None:
        return load(name)
    return _check_model(model)


def add_moving_base_field(
    g: BondGraph, model: Any, motion: Any, *, at: tuple[float, float] = (0.0, 0.0)
) -> tuple[MovingBaseICField, OneJunction, OneJunction, BaseMotionSource]:
    """Add the moving-base IC-field 'IC', its joint junction '1_qd' (common flow θ̇), the base
    junction '1_V0' (common flow V₀) and the source 'MSf_base' driving it.

    Bonds: '1_qd' → IC.p ('qd_p'), '1_qd' → IC.q ('qd_q'), 'MSf_base' → '1_V0' ('base_V0',
    power the deck delivers), '1_V0' → IC.b ('V0_b').

    Returns:
        (field, joint junction, base junction, source).
    """
    x, y = at
    src = g.add(BaseMotionSource("MSf_base", motion), at=(x - 2.5, y - 5.0))
    ic = g.add(MovingBaseICField("IC", model, base_rate=src.rate), at=(x, y - 2.5))
    j = g.add(OneJunction("1_qd"), at=(x, y))
    jb = g.add(OneJunction("1_V0"), at=(x - 2.5, y - 2.5))
    g.connect(j, (ic, "p"), name="qd_p")
    g.connect(j, (ic, "q"), name="qd_q")
    g.connect(src, jb, name="base_V0")
    g.connect(jb, (ic, "b"), name="V0_b")
    return ic, j, jb, src


def add_base_gravity(
    g: BondGraph,
    model: Any,
    source: BaseMotionSource,
    junction: OneJunction,
    base_junction: OneJunction,
    *,
    at: tuple[float, float] = (-2.5, 0.0),
) -> tuple[MTF, MTF]:
    """Bond gravity, seen from the moving root, onto the joint and the base junctions.

    The Se 'g' holds |g| [m/s²] on the 0-junction '0_g'; the MTF 'T_g' (modulus
    −(∂V/∂θ)ᵀ/|g|, (1, n), gravity Rᵀ g in root axes at the Env's time) puts −∂V/∂θ on the
    joint junction, as the seed's; the MTF 'T_g_base' (modulus W_gᵀ/|g|, (1, 6)) puts the
    weight's wrench W_g on the base junction. The Se's flow is the bodies' downward momentum
    rate Σ m_l (−ḣ_l) in the world [kg m/s], its power −dV/dt. The field must be named 'IC'
    (θ is read as ``env.displacement('IC')``, as in the seed's :func:`add_gravity`).

    Returns:
        (T_g, T_g_base).
    """
    n = model.dof
    gvec = np.asarray(model.gravity_m_s2, dtype=float)
    gmag = float(np.linalg.norm(gvec))
    x, y = at

    def terms(env: Env) -> tuple[np.ndarray, np.ndarray]:
        theta = env.displacement("IC")
        return env.memo(
            ("gravity", theta.tobytes()),
            lambda: gravity_terms(model, theta, source.gravity_root(env, gvec), env=env),
        )

    se = g.add(Se("g", gmag), at=(x - 2.5, y + 2.5))
    zg = g.add(ZeroJunction("0_g"), at=(x - 2.5, y))
    tg = g.add(MTF("T_g", lambda env: -terms(env)[0][None, :] / gmag, dims=(n, 1)), at=(x, y))
    tgb = g.add(
        MTF("T_g_base", lambda env: terms(env)[1][None, :] / gmag, dims=(6, 1)),
        at=(x - 2.5, y - 2.5),
    )
    g.connect(se, zg, name="g_0")
    g.connect(zg, (tg, "b"), name="0_Tg")
    g.connect(zg, (tgb, "b"), name="0_Tgb")
    g.connect((tg, "a"), junction, name="Tg_qd")
    g.connect((tgb, "a"), base_junction, name="Tgb_V0")
    return tg, tgb


def _joint_damping(
    g: BondGraph, junction: OneJunction, n: int, damping: Any, at: tuple[float, float]
) -> None:
    d = np.asarray(damping, dtype=float)
    if d.ndim == 0:
        d = np.full(n, float(d))
    if d.shape != (n,) or not np.all(np.isfinite(d)) or np.any(d < 0):
        raise InputError("joint_damping_n_m_s", f"a damping >= 0, scalar or shape ({n},)", damping)
    if np.any(d > 0):
        g.connect(junction, g.add(R("R_joint", np.diag(d), dim=n), at=at), name="qd_R")


def _on_base(
    name: str,
    description: str,
    model: Any,
    motion: Any,
    damping: Any,
    torque: bool,
) -> BondGraph:
    g = BondGraph(name, description=description)
    _, j, jb, src = add_moving_base_field(g, model, motion)
    add_base_gravity(g, model, src, j, jb)
    _joint_damping(g, j, model.dof, damping, at=(2.5, 0.0))
    if torque:
        tau = g.add(MSE("tau", lambda env: env.input("tau"), dim=model.dof), at=(0.0, 2.5))
        g.connect(tau, j, name="tau_qd")
    return g


def pendulum_on_base(
    motion: Any, model: Any = None, *, joint_damping_n_m_s: Any = 0.1
) -> BondGraph:
    """Seed Figure 6 on a moving base: the pendulum's IC-field driven by the MSf 'MSf_base'.

    State (θ, p) (2,); E = −∂V/∂θ − b θ̇.

    Args:
        motion: the root's motion, ``.at(t [s]) -> bgcrane.BaseState``.
        model: the pendulum Model (default ``bgcrane.load('pendulum')``).
        joint_damping_n_m_s: viscous joint friction b [N m s/rad], scalar or (n,).

    Raises:
        InputError: a motion without ``.at``, a bad model or damping, naming the argument.
    """
    return _on_base(
        "pendulum_on_base",
        "seed Fig. 6 on a moving base (MSf: the root's twist)",
        _load(model, "pendulum"),
        motion,
        joint_damping_n_m_s,
        torque=False,
    )


def arm_on_base(motion: Any, model: Any = None, *, joint_damping_n_m_s: Any = 0.1) -> BondGraph:
    """Seed Figure 11 (section 3.3) on a moving base: the 2-DOF arm with gravity, friction and
    joint torques (input ``tau`` (2,) [N m]). Arguments as :func:`pendulum_on_base`."""
    return _on_base(
        "arm_on_base",
        "seed Fig. 11 arm on a moving base (MSf: the root's twist)",
        _load(model, "arm"),
        motion,
        joint_damping_n_m_s,
        torque=True,
    )


def crane_on_base(motion: Any, model: Any = None, *, joint_damping_n_m_s: Any = 0.0) -> BondGraph:
    """Seed §4 Figure 11 on a vessel: the 3-DOF crane's IC-field with gravity and joint torques
    (input ``tau`` (3,) [N m]); an R 'R_joint' only where ``joint_damping_n_m_s`` > 0 (the
    seed's crane graph has none). Arguments as :func:`pendulum_on_base`."""
    return _on_base(
        "crane_on_base",
        "seed §4 crane on a vessel (MSf: the deck's twist)",
        _load(model, "crane"),
        motion,
        joint_damping_n_m_s,
        torque=True,
    )


#: The moving-base graph of each shipped model.
BASE_GRAPHS_BY_MODEL = {
    "pendulum": pendulum_on_base,
    "arm": arm_on_base,
    "crane": crane_on_base,
}


def stored_energy(graph: BondGraph, x: Any, t: float) -> dict[str, float]:
    """Energies of a moving-base graph at its field's state x (2n,) and time t [s].

    Returns:
        dict [J]: ``kinetic`` T (absolute), ``gravity`` V in the world, ``total`` T + V.

    Raises:
        InputError: the graph has no 'IC' MovingBaseICField or no 'MSf_base' source.
    """
    ic, src = graph.elements.get("IC"), graph.elements.get("MSf_base")
    if not isinstance(ic, MovingBaseICField) or not isinstance(src, BaseMotionSource):
        raise InputError("graph", "a moving-base graph (IC and MSf_base)", graph.name)
    base = src.motion.at(float(t))
    v0 = base.in_root_frame()[0]
    x = _vector("x", x, 2 * ic.dof)
    kinetic = ic.energy(x, v0)
    gravity = potential_energy(ic.model, x[: ic.dof], base)
    return {"kinetic": kinetic, "gravity": gravity, "total": kinetic + gravity}
