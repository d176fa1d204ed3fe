"""Hydraulic cylinder kinematics: length L(θ) and the transformer τ = T(θ) F of seed section 6."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bgcrane.errors import InputError, ModelStructureError
from bgcrane.io.chain import Chain
from bgcrane.io.equipment import Cylinder, Equipment
from bgcrane.numerics.codegen import TRACE_OPS, Var

__all__ = [
    "PLANAR_TOL_M",
    "PlanarTriangle",
    "cylinder_length",
    "cylinder_moment_arms",
    "planar_triangle",
    "transformer_matrix",
    "triangle_arm",
]

#: Largest distance of a mount from the driven joint's plane for the triangle form [m].
PLANAR_TOL_M = 1e-12


def cylinder_length(model, cylinder: Cylinder, q) -> np.ndarray:
    """Distance between a cylinder's two mounts, from the model's 3D kinematics.

    Args:
        model: a :class:`bgcrane.Model` holding both mount links.
        cylinder: the cylinder.
        q: configuration [rad], shape (n,) or (batch, n).

    Returns:
        L [m], shape () or (batch,).
    """
    d = model.point_position(q, cylinder.rod_link, cylinder.rod_point_m) - model.point_position(
        q, cylinder.base_link, cylinder.base_point_m
    )
    return np.linalg.norm(d, axis=-1)


def cylinder_moment_arms(model, cylinder: Cylinder, q) -> np.ndarray:
    """dL/dq of a cylinder: the column of T(θ) that maps its force F [N] to joint torques.

    L = |p_rod − p_base|, so dL/dq = eᵀ (J_rod − J_base) with e the unit vector from the base
    mount to the rod mount and J the world point Jacobians of the mounts. A pushing force F > 0
    does the virtual work F dL, hence τ = (dL/dq)ᵀ F.

    Args:
        model: a :class:`bgcrane.Model`.
        cylinder: the cylinder.
        q: configuration [rad], shape (n,) or (batch, n).

    Returns:
        dL/dq [m/rad], shape (n,) or (batch, n).
    """
    p_rod = model.point_position(q, cylinder.rod_link, cylinder.rod_point_m)
    p_base = model.point_position(q, cylinder.base_link, cylinder.base_point_m)
    j_rod = model.point_jacobian(q, cylinder.rod_link, cylinder.rod_point_m)
    j_base = model.point_jacobian(q, cylinder.base_link, cylinder.base_point_m)
    d = p_rod - p_base
    e = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return np.einsum("...i,...ij->...j", e, j_rod - j_base)


@dataclass(frozen=True)
class PlanarTriangle:
    """The seed's triangle (Figure 13) of a cylinder whose mounts lie in its joint's plane.

    The hinge and the two mounts form a triangle with sides a' (hinge to base mount), b' (hinge
    to rod mount) and L, and the angle θ' at the hinge, so that

        L = √(a'² + b'² − 2 a' b' cos θ'),   T = dL/dθ = a' b' sin θ' / L,

    with θ' = θ + θ'₀ the signed angle, about the joint axis, from the hinge-to-base vector to
    the hinge-to-rod vector (so dθ'/dθ = 1).

    Attributes:
        joint_index: index of the driven joint in the chain.
        a_m: a' [m].
        b_m: b' [m].
        offset_rad: θ'₀, the value of θ' at θ = 0 [rad].
    """

    joint_index: int
    a_m: float
    b_m: float
    offset_rad: float

    def angle(self, theta_rad) -> np.ndarray:
        """θ' [rad] at joint angle θ [rad]; any shape, or a traced value
        (:class:`bgcrane.numerics.codegen.Var`, for a kernel)."""
        if isinstance(theta_rad, Var):
            return theta_rad + self.offset_rad
        return np.asarray(theta_rad, dtype=float) + self.offset_rad

    def length(self, theta_rad) -> np.ndarray:
        """L [m] at joint angle θ [rad]; any shape, or a traced value."""
        ops = TRACE_OPS if isinstance(theta_rad, Var) else np
        c = ops.cos(self.angle(theta_rad))
        return ops.sqrt(self.a_m**2 + self.b_m**2 - 2.0 * self.a_m * self.b_m * c)

    def transmission(self, theta_rad) -> np.ndarray:
        """T = dL/dθ = a' b' sin θ' / L [m/rad] at joint angle θ [rad]; any shape, or a
        traced value."""
        ops = TRACE_OPS if isinstance(theta_rad, Var) else np
        return self.a_m * self.b_m * ops.sin(self.angle(theta_rad)) / self.length(theta_rad)


def triangle_arm(tri: PlanarTriangle, c, s, sqrt):
    """The moment arm T = dL/dθ = a' b' sin θ' / L of a :class:`PlanarTriangle` from the
    joint angle's c = cos θ and s = sin θ, elementwise (floats, arrays, the code generator's
    tracers): θ' = θ + θ'₀ by the angle sum, L = √(a'² + b'² − 2 a' b' cos θ') [m].

    Args:
        tri: the triangle. c, s: cos θ, sin θ. sqrt: the square root to use.
    """
    c_off, s_off = math.cos(tri.offset_rad), math.sin(tri.offset_rad)
    cos_t = c * c_off - s * s_off
    sin_t = s * c_off + c * s_off
    ab = tri.a_m * tri.b_m
    return ab * sin_t / sqrt(tri.a_m**2 + tri.b_m**2 - 2.0 * ab * cos_t)


def _frame_in_body(chain: Chain, link: str, body: int, what: str) -> np.ndarray:
    """Placement (4, 4) of a link frame in body ``body``'s frame (-1: the fixed base)."""
    try:
        fr = chain.frames[link]
    except KeyError:
        raise InputError(what, f"a link of {chain.name} ({sorted(chain.frames)})", link) from None
    if fr.body != body:
        raise ModelStructureError(
            chain.path,
            f"{what} '{link}' is not fixed to the body on that side of the driven joint",
            element=what,
            value=link,
        )
    return fr.placement


def planar_triangle(chain: Chain, cylinder: Cylinder) -> PlanarTriangle:
    """The triangle of a cylinder that spans one revolute joint with both mounts in its plane.

    Args:
        chain: the crane's chain.
        cylinder: the cylinder (base on the joint's parent body, rod on its child body).

    Returns:
        The triangle.

    Raises:
        InputError: the joint or a link is not in the chain.
        ModelStructureError: the mounts are not on the two sides of the joint, or not in the
            plane through the hinge normal to its axis (within :data:`PLANAR_TOL_M`).
    """
    names = chain.joint_names
    if cylinder.joint not in names:
        raise InputError("cylinder.joint", f"a joint of {chain.name} {names}", cylinder.joint)
    j = names.index(cylinder.joint)
    joint = chain.joints[j]
    if not joint.is_revolute:
        raise ModelStructureError(
            chain.path,
            "a cylinder triangle needs a revolute joint",
            element=f"joint '{joint.name}'",
            value=joint.type,
        )
    base = _frame_in_body(chain, cylinder.base_link, j - 1, "base_link")
    rod = _frame_in_body(chain, cylinder.rod_link, j, "rod_link")
    # Everything in the parent body's frame; the child frame is the joint frame at θ = 0.
    hinge = joint.origin[:3, 3]
    rot0 = joint.origin[:3, :3]
    axis = rot0 @ joint.axis
    u = base[:3, :3] @ cylinder.base_point_m + base[:3, 3] - hinge
    w = rot0 @ (rod[:3, :3] @ cylinder.rod_point_m + rod[:3, 3])
    for name, vec in (("base", u), ("rod", w)):
        off = float(vec @ axis)
        if abs(off) > PLANAR_TOL_M:
            raise ModelStructureError(
                chain.path,
                f"the {name} mount of '{cylinder.name}' is {off:.3g} m off the plane "
                f"of joint '{joint.name}'; use the 3D cylinder_moment_arms",
                element=f"cylinders.{cylinder.name}",
                value=off,
            )
    a, b = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    offset = math.atan2(float(axis @ np.cross(u, w)), float(u @ w))
    return PlanarTriangle(joint_index=j, a_m=a, b_m=b, offset_rad=offset)


def transformer_matrix(chain_or_model, equipment: Equipment, q, *, method: str = "triangle"):
    """The seed's T(θ) mapping actuator efforts (slew torque, cylinder forces) to joint torques.

    Column 0 is the slew motor (a unit vector on its joint), column 1 + c the moment arms dL/dθ
    of cylinder c in file order, so τ = T(θ) F with F = (torque [N m], forces [N]...). With the
    shipped crane T is diagonal, as in the seed.

    Args:
        chain_or_model: a :class:`bgcrane.Chain` (method ``'triangle'``) or a
            :class:`bgcrane.Model` (either method).
        equipment: the crane's equipment.
        q: configuration [rad], shape (n,) or (batch, n).
        method: ``'triangle'`` (closed form, planar mounts) or ``'general'`` (3D kinematics).

    Returns:
        T [1 or m], shape (n, 1 + ncyl) or (batch, n, 1 + ncyl).
    """
    chain = getattr(chain_or_model, "chain", chain_or_model)
    q = np.asarray(q, dtype=float)
    single = q.ndim == 1
    qb = np.atleast_2d(q)
    if qb.shape[-1] != chain.dof:
        raise InputError("q", f"shape ({chain.dof},) or (batch, {chain.dof})", q.shape)
    cyls = list(equipment.cylinders.values())
    out = np.zeros((qb.shape[0], chain.dof, 1 + len(cyls)))
    out[:, chain.joint_names.index(equipment.slew_motor.joint), 0] = 1.0
    for c, cyl in enumerate(cyls):
        if method == "triangle":
            tri = planar_triangle(chain, cyl)
            out[:, tri.joint_index, 1 + c] = tri.transmission(qb[:, tri.joint_index])
        elif method == "general":
            if chain_or_model is chain:
                raise InputError("chain_or_model", "a Model for method 'general'", "a Chain")
            out[:, :, 1 + c] = cylinder_moment_arms(chain_or_model, cyl, qb)
        else:
            raise InputError("method", "'triangle' or 'general'", method)
    return out[0] if single else out
