"""The motion of a model's root frame (a vessel deck, a moving platform), in world coordinates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bgcrane.errors import InputError

__all__ = ["BaseState", "cross3"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis (3,), as numpy's cross without its axis bookkeeping."""
    if a.ndim == 1 and b.ndim == 1:  # one state: in floats (the rollouts' per-stage path)
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _vec(name: str, x, batch: int | None) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape[-1:] != (3,) or a.ndim not in (1, 2):
        raise InputError(f"BaseState.{name}", "shape (3,) or (batch, 3)", f"shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"BaseState.{name}", "finite numbers", a)
    return a


@dataclass(frozen=True)
class BaseState:
    """The root frame's pose and motion, all in world coordinates; batchable like the states.

    Attributes:
        position: origin of the root frame [m], shape (3,) or (batch, 3).
        rotation: orientation, root axes in world coordinates, shape (3, 3) or (batch, 3, 3).
        linear_velocity: velocity of the root frame's origin [m/s], shape (3,) or (batch, 3).
        angular_velocity: [rad/s], shape (3,) or (batch, 3).
        linear_acceleration: acceleration of the root frame's origin [m/s²].
        angular_acceleration: [rad/s²].

    Raises:
        InputError: a wrong shape, a non-finite number, or a rotation that is not one
            (RᵀR = I and det R = 1 to 1e-9).
    """

    position: np.ndarray
    rotation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    angular_acceleration: np.ndarray

    def __post_init__(self):
        for name in (
            "position",
            "linear_velocity",
            "angular_velocity",
            "linear_acceleration",
            "angular_acceleration",
        ):
            object.__setattr__(self, name, _vec(name, getattr(self, name), None))
        r = np.asarray(self.rotation, dtype=float)
        if r.shape[-2:] != (3, 3) or r.ndim not in (2, 3) or not np.all(np.isfinite(r)):
            raise InputError("BaseState.rotation", "finite, shape (3, 3) or (batch, 3, 3)", r)
        err = np.abs(np.swapaxes(r, -1, -2) @ r - np.eye(3)).max()
        if err > 1e-9 or np.any(np.linalg.det(r) < 0.0):
            raise InputError("BaseState.rotation", "a rotation matrix (RᵀR = I, det 1)", r)
        object.__setattr__(self, "rotation", r)

    @classmethod
    def trusted(cls, position, rotation, linear_velocity, angular_velocity, lin_acc, ang_acc):
        """A BaseState from arrays known to be valid (a vessel motion's own output): no
        checks, for the per-stage path of a rollout. Arguments as the fields."""
        out = object.__new__(cls)
        for name, value in zip(
            (
                "position",
                "rotation",
                "linear_velocity",
                "angular_velocity",
                "linear_acceleration",
                "angular_acceleration",
            ),
            (position, rotation, linear_velocity, angular_velocity, lin_acc, ang_acc),
            strict=True,
        ):
            object.__setattr__(out, name, value)
        return out

    @classmethod
    def fixed(cls) -> BaseState:
        """The root at rest at the world origin (today's fixed base)."""
        z = np.zeros(3)
        return cls(z, np.eye(3), z, z, z, z)

    def in_root_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The root frame's twist V₀ = (v, ω) and its derivative V̇₀, both in root axes at the
        root origin (spatial, (v, ω) order), and Rᵀ [batch dims as given].

        With v_B = Rᵀ ṗ and ω_B = Rᵀ ω: V̇₀ = (Rᵀ p̈ − ω_B × v_B, Rᵀ ω̇), the derivative of the
        root's body twist, which is also its spatial acceleration in root coordinates.

        Returns:
            (V₀ (..., 6), V̇₀ (..., 6), Rᵀ (..., 3, 3)).
        """
        rt = np.swapaxes(self.rotation, -1, -2)
        v_b = (rt @ self.linear_velocity[..., None])[..., 0]
        w_b = (rt @ self.angular_velocity[..., None])[..., 0]
        a_b = (rt @ self.linear_acceleration[..., None])[..., 0] - cross3(w_b, v_b)
        al_b = (rt @ self.angular_acceleration[..., None])[..., 0]
        return np.concatenate([v_b, w_b], -1), np.concatenate([a_b, al_b], -1), rt
