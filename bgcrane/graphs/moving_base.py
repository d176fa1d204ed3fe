"""Bond graphs of a model whose root frame moves with a prescribed motion (a vessel's deck),
built of the source :class:`~bgcrane.bondgraph.BaseMotionSource` and the IC-field
:class:`~bgcrane.bondgraph.MovingBaseICField` (:mod:`bgcrane.bondgraph.moving_base_field`,
their Lagrangian and causality).

Gravity is the seed's Se 'g' (|g|) on a 0-junction '0_g' feeding two MTFs: 'T_g' onto the
joint junction (effort −∂V/∂θ, as the seed's) and 'T_g_base' onto the base junction '1_V0'
(effort W_g), so that the Se's power is −dV/dt. The field's effort on port 'b' is the rate
of the crane's spatial momentum (inertial, in root axes at the root origin),
w = Σ_l (I_l A_l + V_l ×* I_l V_l) with A_l the bodies' spatial accelerations; at '1_V0' the
MSf's effort is then w − W_g: the wrench the base exerts on the crane (the wrench of
:meth:`bgcrane.Model.moving_base_energy`, ``total_force_n_nm``), and its power V₀ᵀ (w − W_g) is the
power the deck delivers. So d/dt (T + V) = P_base + P_joint − P_dissipated, exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bgcrane.bondgraph.core import MSE, Env, OneJunction, R, Se, ZeroJunction
from bgcrane.bondgraph.graph import BondGraph
from bgcrane.bondgraph.moving_base_field import (
    BaseMotionSource,
    MovingBaseICField,
    _check_model,
    _vector,
    gravity_terms,
    potential_energy,
)
from bgcrane.bondgraph.two_ports import MTF
from bgcrane.errors import InputError
from bgcrane.rigid.shipped import load

__all__ = [
    "BASE_GRAPHS_BY_MODEL",
    "add_base_gravity",
    "add_moving_base_field",
    "arm_on_base",
    "crane_on_base",
    "pendulum_on_base",
    "stored_energy",
]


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
