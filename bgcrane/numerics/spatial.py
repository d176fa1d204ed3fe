"""Batched rigid-body helpers: skew matrices, rotations, unit quaternions, spatial cross
products (v, ω order)."""

from __future__ import annotations

import numpy as np

from bgcrane.errors import InputError

__all__ = [
    "QUATERNION_TOLERANCE",
    "axis_rotation",
    "check_root_quaternions",
    "crf",
    "crm",
    "skew",
    "spatial_inertia_world",
]


def skew(w: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrices.

    Args:
        w: vectors, shape (..., 3).

    Returns:
        Matrices ``[w]x`` with ``[w]x @ u == cross(w, u)``, shape (..., 3, 3).
    """
    w = np.asarray(w, dtype=float)
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def axis_rotation(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rotation matrices about a fixed unit axis (Rodrigues' formula).

    Args:
        axis: unit axis, shape (3,).
        angle_rad: angles [rad], shape (...).

    Returns:
        Rotation matrices, shape (..., 3, 3).
    """
    angle_rad = np.asarray(angle_rad, dtype=float)
    k = skew(np.asarray(axis, dtype=float))
    s = np.sin(angle_rad)[..., None, None]
    c = np.cos(angle_rad)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def crm(s: np.ndarray) -> np.ndarray:
    """Spatial motion cross-product operator ``s x`` for motion vectors ordered (v, ω).

    Args:
        s: motion vectors (v, ω), shape (..., 6).

    Returns:
        Operators, shape (..., 6, 6), with ``crm(s) @ m`` the derivative of motion ``m``
        carried by a frame moving with ``s``.
    """
    s = np.asarray(s, dtype=float)
    out = np.zeros((*s.shape[:-1], 6, 6))
    wx = skew(s[..., 3:])
    out[..., :3, :3] = wx
    out[..., :3, 3:] = skew(s[..., :3])
    out[..., 3:, 3:] = wx
    return out


def crf(s: np.ndarray) -> np.ndarray:
    """Spatial force cross-product operator ``s x*`` = ``-crm(s)ᵀ``, shape (..., 6, 6)."""
    return -np.swapaxes(crm(s), -1, -2)


def spatial_inertia_world(
    mass_kg: float, com_world_m: np.ndarray, inertia_com_world: np.ndarray
) -> np.ndarray:
    """Spatial inertia about the world origin, world axes, (v, ω) order.

    Args:
        mass_kg: body mass [kg].
        com_world_m: centre of mass in world coordinates [m], shape (..., 3).
        inertia_com_world: rotational inertia about the COM in world axes [kg m^2],
            shape (..., 3, 3).

    Returns:
        Spatial inertia, shape (..., 6, 6): kinetic energy is ``½ Vᵀ I V`` for the spatial
        velocity ``V = (v_O, ω)`` with ``v_O`` the velocity of the body point at the origin.
    """
    cx = skew(com_world_m)
    out = np.zeros((*cx.shape[:-2], 6, 6))
    out[..., :3, :3] = mass_kg * np.eye(3)
    out[..., :3, 3:] = -mass_kg * cx
    out[..., 3:, :3] = mass_kg * cx
    out[..., 3:, 3:] = inertia_com_world - mass_kg * (cx @ cx)
    return out


#: A quaternion whose norm differs from 1 by more than this is refused (Pinocchio assumes
#: unit quaternions and does not check them in release builds).
QUATERNION_TOLERANCE = 1e-9


def check_root_quaternions(q: np.ndarray) -> None:
    """Refuse configurations (batch, nq) whose root quaternion q[:, 3:7] is not of unit norm
    within :data:`QUATERNION_TOLERANCE`.

    Raises:
        InputError: naming the first such norm.
    """
    quat = q[:, 3:7]
    norm = np.sqrt(np.einsum("ij,ij->i", quat, quat))  # a third of linalg.norm's time
    bad = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
    if np.any(bad):
        raise InputError(
            "q[3:7]",
            f"a unit quaternion (x, y, z, w), norm within {QUATERNION_TOLERANCE:g} of 1",
            f"norm {norm[bad][0]:.17g}",
        )
