"""The seed's three systems in closed form (sections 2.2, 2.3, 4), derived here, not copied.

Each ``*_params`` function reads the parameters from a loaded chain and checks that the chain
fits the assumptions of the closed form (joint axes, centres of mass on the link axes, principal
axes aligned with the link frames); each ``*_dynamics`` function returns M, C, g and V for a
batch of states. They are checked against the generic builder of :mod:`bgcrane.rigid.model`.

Angle conventions (those of the shipped URDF files):

* pendulum: θ = 0 hangs straight down, hinge axis horizontal (+y);
* arm: θ₁ from the horizontal +x axis, positive upward (axis −y); θ₂ relative to link 1;
* crane: θ₁ slew about +z; θ₂ boom elevation above the horizontal (axis −y); θ₃ jib angle
  relative to the boom (axis −y).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from bgcrane.errors import InputError
from bgcrane.io.chain import Body, Chain, Frame, Joint
from bgcrane.rigid.model import STANDARD_GRAVITY_M_S2

__all__ = [
    "ArmParams",
    "ArmTerms",
    "ClosedForm",
    "CraneParams",
    "CraneTerms",
    "PendulumParams",
    "arm_coriolis_times_v",
    "arm_dynamics",
    "arm_params",
    "arm_terms",
    "crane_chain",
    "crane_coriolis_times_v",
    "crane_dynamics",
    "crane_params",
    "crane_terms",
    "pendulum_dynamics",
    "pendulum_params",
    "pendulum_terms",
]

_G = STANDARD_GRAVITY_M_S2
_TOL = 1e-12


@dataclass(frozen=True)
class ClosedForm:
    """Closed-form dynamics at a batch of states.

    Attributes:
        M: mass matrix, shape (batch, n, n).
        C: Christoffel Coriolis matrix, shape (batch, n, n).
        g: generalized gravity, shape (batch, n).
        V: gravity potential energy [J] with Pinocchio's zero, shape (batch,).
    """

    M: np.ndarray
    C: np.ndarray
    g: np.ndarray
    V: np.ndarray


def _require(cond: bool, chain: Chain, what: str) -> None:
    if not cond:
        raise InputError("chain", f"a chain where {what}", f"{chain.path}")


def _axis_is(joint, axis) -> bool:
    return bool(
        np.allclose(joint.axis, axis, atol=_TOL)
        and np.allclose(joint.origin[:3, :3], np.eye(3), atol=_TOL)
    )


def _diag(body) -> np.ndarray:
    return np.diag(body.inertia_com)


def _is_diag(body) -> bool:
    i = body.inertia_com
    return bool(np.allclose(i - np.diag(np.diag(i)), 0.0, atol=_TOL * max(1.0, np.abs(i).max())))


def _batch(*arrays):
    return [np.atleast_2d(np.asarray(a, dtype=float)) for a in arrays]


# ---------------------------------------------------------------------------- pendulum
@dataclass(frozen=True)
class PendulumParams:
    """Hinged link (seed 2.2): mass m [kg], COM distance from the hinge lc [m], inertia about
    the COM around the hinge axis I [kg m^2], hinge height z0 [m]. The uniform rod of the seed
    has lc = l/2, I = m l²/12."""

    m: float
    lc: float
    I: float
    z0: float


def pendulum_params(chain: Chain) -> PendulumParams:
    """Read :class:`PendulumParams` from a one-joint chain with a horizontal +y hinge and the
    centre of mass straight below the hinge at θ = 0."""
    _require(chain.dof == 1 and chain.joints[0].is_revolute, chain, "one revolute joint")
    j, b = chain.joints[0], chain.bodies[0]
    _require(_axis_is(j, (0, 1, 0)), chain, "the hinge axis is +y")
    _require(
        abs(b.com_m[0]) < _TOL and abs(b.com_m[1]) < _TOL and b.com_m[2] < 0,
        chain,
        "the COM lies on the -z axis of the link",
    )
    return PendulumParams(m=b.mass_kg, lc=-b.com_m[2], I=b.inertia_com[1, 1], z0=j.origin[2, 3])


def pendulum_terms(p: PendulumParams, th, *, cos=np.cos, sin=np.sin):
    """The one source of the pendulum's closed form, for floats or arrays alike.

    Returns:
        (M, g, V): (I + m lc²), m g lc sin θ, m g (z0 − lc cos θ).
    """
    return (
        p.I + p.m * p.lc**2 + 0.0 * th,
        p.m * _G * p.lc * sin(th),
        p.m * _G * (p.z0 - p.lc * cos(th)),
    )


def pendulum_dynamics(p: PendulumParams, q, v) -> ClosedForm:
    """(I + m lc²) θ̈ + m g lc sin θ = τ; V = m g (z0 − lc cos θ).

    Args:
        p: parameters.
        q: angle θ [rad], shape (batch, 1) or (1,).
        v: rate θ̇ [rad/s], same shape.
    """
    q, v = _batch(q, v)
    m, g, V = pendulum_terms(p, q[:, 0])
    b = q.shape[0]
    return ClosedForm(m.reshape(b, 1, 1), np.zeros((b, 1, 1)), g[:, None], V)


# ---------------------------------------------------------------------------- arm
@dataclass(frozen=True)
class ArmParams:
    """Two-link planar arm (seed 2.3): link lengths l1 [m], COM distances r1, r2 [m] from each
    link's joint, masses m1, m2 [kg], inertias about the COMs around the joint axis I1, I2
    [kg m^2], shoulder height z0 [m]."""

    l1: float
    r1: float
    r2: float
    m1: float
    m2: float
    I1: float
    I2: float
    z0: float


def arm_params(chain: Chain) -> ArmParams:
    """Read :class:`ArmParams` from a two-joint planar chain (axes −y, links along +x)."""
    _require(chain.dof == 2, chain, "two joints")
    j1, j2 = chain.joints
    b1, b2 = chain.bodies
    for j in (j1, j2):
        _require(j.is_revolute and _axis_is(j, (0, -1, 0)), chain, "both axes are -y")
    for b in (b1, b2):
        _require(np.allclose(b.com_m[1:], 0.0, atol=_TOL), chain, "COMs lie on the link x axes")
    _require(
        np.allclose(j2.origin[:3, 3][1:], 0.0, atol=_TOL),
        chain,
        "the elbow lies on the x axis of link 1",
    )
    return ArmParams(
        l1=j2.origin[0, 3],
        r1=b1.com_m[0],
        r2=b2.com_m[0],
        m1=b1.mass_kg,
        m2=b2.mass_kg,
        I1=b1.inertia_com[1, 1],
        I2=b2.inertia_com[1, 1],
        z0=j1.origin[2, 3],
    )


class ArmTerms(NamedTuple):
    """The arm's closed-form entries, scalars or arrays alike (see :func:`arm_terms`)."""

    M11: Any
    M12: Any
    M22: Any
    h: Any  # m2 l1 r2 s2 = −∂M12/∂θ2
    g1: Any
    g2: Any
    V: Any


def arm_terms(p: ArmParams, t1, t2, *, cos=np.cos, sin=np.sin) -> ArmTerms:
    """The one source of the arm's closed form, for floats (``math``) or arrays (``numpy``).

    M11 = m1 r1² + I1 + m2 (l1² + r2² + 2 l1 r2 c2) + I2, M12 = m2 (r2² + l1 r2 c2) + I2,
    M22 = m2 r2² + I2; h = m2 l1 r2 s2; g1 = (m1 r1 + m2 l1) g c1 + m2 g r2 c12,
    g2 = m2 g r2 c12; V = g (m1 (z0 + r1 s1) + m2 (z0 + l1 s1 + r2 s12)).
    """
    c1, c2, s1, s2 = cos(t1), cos(t2), sin(t1), sin(t2)
    c12, s12 = cos(t1 + t2), sin(t1 + t2)
    return ArmTerms(
        M11=p.m1 * p.r1**2 + p.I1 + p.m2 * (p.l1**2 + p.r2**2 + 2 * p.l1 * p.r2 * c2) + p.I2,
        M12=p.m2 * (p.r2**2 + p.l1 * p.r2 * c2) + p.I2,
        M22=p.m2 * p.r2**2 + p.I2 + 0.0 * c2,
        h=p.m2 * p.l1 * p.r2 * s2,
        g1=(p.m1 * p.r1 + p.m2 * p.l1) * _G * c1 + p.m2 * _G * p.r2 * c12,
        g2=p.m2 * _G * p.r2 * c12,
        V=_G * (p.m1 * (p.z0 + p.r1 * s1) + p.m2 * (p.z0 + p.l1 * s1 + p.r2 * s12)),
    )


def arm_coriolis_times_v(t: ArmTerms, d1, d2):
    """C(θ, θ̇) θ̇ of the arm: (−h (2 θ̇1 θ̇2 + θ̇2²), h θ̇1²), floats or arrays."""
    return -t.h * (2 * d1 * d2 + d2 * d2), t.h * d1 * d1


def arm_dynamics(p: ArmParams, q, v) -> ClosedForm:
    """The two-link arm, derived from T = ½Σ(mᵢ|vᵢ|² + Iᵢωᵢ²), V = Σ mᵢ g zᵢ.

    M, g and V from :func:`arm_terms`; with h = m2 l1 r2 s2 the Christoffel matrix is
    C = [[−h θ̇2, −h (θ̇1 + θ̇2)], [h θ̇1, 0]].

    Args:
        p: parameters.
        q: (θ1, θ2) [rad], shape (batch, 2) or (2,).
        v: rates [rad/s], same shape.
    """
    q, v = _batch(q, v)
    d1, d2 = v[:, 0], v[:, 1]
    t = arm_terms(p, q[:, 0], q[:, 1])
    b = q.shape[0]
    M = np.empty((b, 2, 2))
    M[:, 0, 0] = t.M11
    M[:, 0, 1] = M[:, 1, 0] = t.M12
    M[:, 1, 1] = t.M22
    C = np.empty((b, 2, 2))
    C[:, 0, 0] = -t.h * d2
    C[:, 0, 1] = -t.h * (d1 + d2)
    C[:, 1, 0] = t.h * d1
    C[:, 1, 1] = 0.0
    g = np.stack([t.g1, t.g2], axis=1)
    return ClosedForm(M, C, g, t.V)


# ---------------------------------------------------------------------------- crane
@dataclass(frozen=True)
class CraneParams:
    """Knuckle-boom crane (seed 4). Lengths [m]: boom l1 (luff to knuckle), COM distances r1
    (boom) and r2 (jib) along the link axes, luff height h above the world origin. Masses
    [kg]: m2 boom, m3 jib (the column's mass does not enter, its COM being on the slew axis).
    Principal inertias about the COMs [kg m^2]: Iz1 of the column about the slew axis; for the
    boom and jib, Ia (axial, along the link), In (about the joint axis), Ip (the third axis).
    The seed writes Iy (axial), Ix (joint axis), Iz (third) for these."""

    l1: float
    r1: float
    r2: float
    h: float
    m2: float
    m3: float
    Iz1: float
    Ia2: float
    In2: float
    Ip2: float
    Ia3: float
    In3: float
    Ip3: float
    z_column_com: float
    m1: float


def crane_params(chain: Chain) -> CraneParams:
    """Read :class:`CraneParams` from a slew + luff + knuckle chain that fits the seed's
    assumptions (luff on the slew axis, COMs on link axes, principal axes = link axes)."""
    _require(chain.dof == 3, chain, "three joints")
    j1, j2, j3 = chain.joints
    b1, b2, b3 = chain.bodies
    _require(
        _axis_is(j1, (0, 0, 1)) and np.allclose(j1.origin[:2, 3], 0, atol=_TOL),
        chain,
        "the slew axis is the world z axis",
    )
    _require(
        _axis_is(j2, (0, -1, 0)) and _axis_is(j3, (0, -1, 0)), chain, "luff and knuckle axes are -y"
    )
    _require(np.allclose(j2.origin[:2, 3], 0, atol=_TOL), chain, "the luff lies on the slew axis")
    _require(
        np.allclose(j3.origin[1:3, 3], 0, atol=_TOL), chain, "the knuckle lies on the boom x axis"
    )
    _require(np.allclose(b1.com_m[:2], 0, atol=_TOL), chain, "the column COM is on the slew axis")
    for b in (b2, b3):
        _require(np.allclose(b.com_m[1:], 0, atol=_TOL), chain, "COMs lie on the link x axes")
    for b in (b1, b2, b3):
        _require(_is_diag(b), chain, "principal axes are the link axes")
    d1, d2, d3 = _diag(b1), _diag(b2), _diag(b3)
    return CraneParams(
        l1=j3.origin[0, 3],
        r1=b2.com_m[0],
        r2=b3.com_m[0],
        h=j1.origin[2, 3] + j2.origin[2, 3],
        m2=b2.mass_kg,
        m3=b3.mass_kg,
        Iz1=d1[2],
        Ia2=d2[0],
        In2=d2[1],
        Ip2=d2[2],
        Ia3=d3[0],
        In3=d3[1],
        Ip3=d3[2],
        z_column_com=j1.origin[2, 3] + b1.com_m[2],
        m1=b1.mass_kg,
    )


def crane_chain(p: CraneParams, *, name: str = "crane (CraneParams)") -> Chain:
    """The slew + luff + knuckle chain of :class:`CraneParams`, the inverse of
    :func:`crane_params` (``crane_params(crane_chain(p)) == p``): the slew joint at the world
    origin about z, the luff h above it and the knuckle l1 out along the boom, both about −y;
    the COMs on the link x axes (the column's at z_column_com on the slew axis), principal
    axes along the link axes.

    The column turns about z only, so of its inertia only Iz1 enters the dynamics; its other
    two principal moments are set to Iz1 as well (a physical inertia, not read back).
    """
    eye = np.eye(4)

    def origin(x: float, z: float) -> np.ndarray:
        out = eye.copy()
        out[0, 3], out[2, 3] = x, z
        return out

    joints = (
        Joint("slew", "continuous", origin(0.0, 0.0), np.array([0.0, 0.0, 1.0])),
        Joint("luff", "continuous", origin(0.0, p.h), np.array([0.0, -1.0, 0.0])),
        Joint("knuckle", "continuous", origin(p.l1, 0.0), np.array([0.0, -1.0, 0.0])),
    )
    bodies = (
        Body("column", p.m1, np.array([0.0, 0.0, p.z_column_com]),
             np.diag([p.Iz1, p.Iz1, p.Iz1]), ("column",)),
        Body("boom", p.m2, np.array([p.r1, 0.0, 0.0]), np.diag([p.Ia2, p.In2, p.Ip2]), ("boom",)),
        Body("jib", p.m3, np.array([p.r2, 0.0, 0.0]), np.diag([p.Ia3, p.In3, p.Ip3]), ("jib",)),
    )  # fmt: skip
    frames = {"world": Frame("world", -1, eye)} | {
        b.name: Frame(b.name, i, eye) for i, b in enumerate(bodies)
    }
    return Chain(name, "", joints, bodies, frames, base_link="world")


class CraneTerms(NamedTuple):
    """The crane's closed-form entries, scalars or arrays alike (see :func:`crane_terms`)."""

    M11: Any
    M22: Any
    M23: Any
    M33: Any
    a: Any  # ½ ∂M11/∂θ2
    b: Any  # ½ ∂M11/∂θ3
    e: Any  # −∂M23/∂θ3 = −½ ∂M22/∂θ3
    g2: Any
    g3: Any
    V: Any


def crane_terms(p: CraneParams, t2, t3, *, cos=np.cos, sin=np.sin) -> CraneTerms:
    """The one source of the crane's closed form: every entry of M, the Christoffel factors,
    g and V, as elementwise expressions of (θ2, θ3).

    They work on floats (``cos=math.cos``: the scalar fast path of rollouts) and on arrays
    (``numpy``: the batched path) alike, so no formula is written twice.

    With the boom angular velocity (θ̇1 s2, θ̇2, θ̇1 c2) in (axial, joint, third) axes, and the
    same for the jib with θ2 + θ3:

    M11 = Iz1 + Ia2 s2² + Ip2 c2² + m2 r1² c2² + Ia3 s23² + Ip3 c23² + m3 (l1 c2 + r2 c23)²,
    M22 = In2 + In3 + m2 r1² + m3 (l1² + r2² + 2 l1 r2 c3),
    M23 = In3 + m3 (r2² + l1 r2 c3), M33 = In3 + m3 r2², M12 = M13 = 0;
    g2 = (m2 r1 + m3 l1) g c2 + m3 g r2 c23, g3 = m3 g r2 c23, g1 = 0.

    Args:
        p: parameters.
        t2, t3: θ2, θ3 [rad], floats or arrays of one shape.
        cos, sin: the functions to use (``math`` or ``numpy``).
    """
    c2, s2, c3, s3 = cos(t2), sin(t2), cos(t3), sin(t3)
    c23, s23 = cos(t2 + t3), sin(t2 + t3)
    x = p.l1 * c2 + p.r2 * c23  # horizontal reach of the jib COM
    return CraneTerms(
        M11=(
            p.Iz1
            + p.Ia2 * s2 * s2
            + p.Ip2 * c2 * c2
            + p.m2 * p.r1**2 * c2 * c2
            + p.Ia3 * s23 * s23
            + p.Ip3 * c23 * c23
            + p.m3 * x * x
        ),
        M22=p.In2 + p.In3 + p.m2 * p.r1**2 + p.m3 * (p.l1**2 + p.r2**2 + 2 * p.l1 * p.r2 * c3),
        M23=p.In3 + p.m3 * (p.r2**2 + p.l1 * p.r2 * c3),
        M33=p.In3 + p.m3 * p.r2**2 + 0.0 * c3,
        a=(
            (p.Ia2 - p.Ip2 - p.m2 * p.r1**2) * s2 * c2
            + (p.Ia3 - p.Ip3) * s23 * c23
            - p.m3 * x * (p.l1 * s2 + p.r2 * s23)
        ),
        b=(p.Ia3 - p.Ip3) * s23 * c23 - p.m3 * x * p.r2 * s23,
        e=p.m3 * p.l1 * p.r2 * s3,
        g2=(p.m2 * p.r1 + p.m3 * p.l1) * _G * c2 + p.m3 * _G * p.r2 * c23,
        g3=p.m3 * _G * p.r2 * c23,
        V=_G
        * (
            p.m1 * p.z_column_com + p.m2 * (p.h + p.r1 * s2) + p.m3 * (p.h + p.l1 * s2 + p.r2 * s23)
        ),
    )


def crane_coriolis_times_v(t: CraneTerms, d1, d2, d3):
    """C(θ, θ̇) θ̇ from the Christoffel factors of :func:`crane_terms` (floats or arrays).

    Returns:
        (C v)₁, (C v)₂, (C v)₃.
    """
    return (
        2 * t.a * d1 * d2 + 2 * t.b * d1 * d3,
        -t.a * d1 * d1 - t.e * d3 * (2 * d2 + d3),
        -t.b * d1 * d1 + t.e * d2 * d2,
    )


def crane_dynamics(p: CraneParams, q, v) -> ClosedForm:
    """The 3-DOF crane, derived from T = ½Σ(mᵢ|vᵢ|² + ωᵢᵀ Iᵢ ωᵢ) in the link frames.

    M, g and V from :func:`crane_terms`; C from the Christoffel symbols of that M:
    C = [[a θ̇2 + b θ̇3, a θ̇1, b θ̇1], [−a θ̇1, −e θ̇3, −e (θ̇2 + θ̇3)], [−b θ̇1, e θ̇2, 0]].

    Args:
        p: parameters.
        q: (θ1, θ2, θ3) [rad], shape (batch, 3) or (3,).
        v: rates [rad/s], same shape.
    """
    q, v = _batch(q, v)
    d1, d2, d3 = v[:, 0], v[:, 1], v[:, 2]
    t = crane_terms(p, q[:, 1], q[:, 2])
    b = q.shape[0]
    M = np.zeros((b, 3, 3))
    M[:, 0, 0] = t.M11
    M[:, 1, 1] = t.M22
    M[:, 1, 2] = M[:, 2, 1] = t.M23
    M[:, 2, 2] = t.M33
    C = np.zeros((b, 3, 3))
    C[:, 0, 0] = t.a * d2 + t.b * d3
    C[:, 0, 1] = t.a * d1
    C[:, 0, 2] = t.b * d1
    C[:, 1, 0] = -t.a * d1
    C[:, 1, 1] = -t.e * d3
    C[:, 1, 2] = -t.e * (d2 + d3)
    C[:, 2, 0] = -t.b * d1
    C[:, 2, 1] = t.e * d2
    g = np.zeros((b, 3))
    g[:, 1] = t.g2
    g[:, 2] = t.g3
    return ClosedForm(M, C, g, np.asarray(t.V, dtype=float))
