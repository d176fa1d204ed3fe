"""The two-port elements: transformers (:class:`MTF`, :class:`TF`) and gyrators
(:class:`MGY`, :class:`GY`), with a constant or modulated modulus."""

from __future__ import annotations

from typing import Any

import numpy as np

from bgcrane.bondgraph.core import Element, Env, as_values
from bgcrane.errors import InputError

__all__ = ["GY", "MGY", "MTF", "TF"]


class _TwoPort(Element):
    """A two-port with a modulus (a constant matrix or a function of the env): the common
    part of :class:`MTF` and :class:`MGY`.

    Args:
        name: element name.
        modulus: a (dim_b, dim_a) matrix (or scalar), or a modulating function of the env.
        dims: (dim_a, dim_b).
        invertible: whether the causality that needs the modulus's inverse is allowed; by
            default True only for a constant, square, non-singular modulus.
    """

    def __init__(
        self,
        name: str,
        modulus: Any,
        *,
        dims: tuple[int, int] = (1, 1),
        invertible: bool | None = None,
    ):
        super().__init__(name)
        da, db = (int(d) for d in dims)
        if da < 1 or db < 1:
            raise InputError("dims", "two positive integers", dims)
        self.ports = {"a": da, "b": db}
        self.modulus = modulus
        if invertible is None:
            invertible = (
                not callable(modulus) and da == db and abs(np.linalg.det(self.matrix(None))) > 0
            )
        if invertible and da != db:
            raise InputError("invertible", "False for a non-square modulus", invertible)
        self.invertible = bool(invertible)

    def matrix(self, env: Env | None) -> np.ndarray:
        """The modulus (dim_b, dim_a), computed once per evaluation of the graph."""
        if env is not None and callable(self.modulus):
            return env.memo((self.kind, self.name), lambda: self._matrix(env))
        return self._matrix(env)

    def _matrix(self, env: Env | None) -> np.ndarray:
        t = as_values(self.modulus(env) if callable(self.modulus) else self.modulus)
        da, db = self.ports["a"], self.ports["b"]
        if t.size == 1 and da == db:
            return t.reshape(()) * np.eye(da)
        if t.shape != (db, da):
            raise InputError(f"modulus of {self.name}", f"shape ({db}, {da})", t.shape)
        return t


class MTF(_TwoPort):
    """(Modulated, multiport) transformer between port 'a' (dim_a,) and port 'b' (dim_b,).

    Flow relation f_b = T f_a with T of shape (dim_b, dim_a); the effort relation follows from
    power conservation: e_a = ±Tᵀ e_b (+ when power passes through, one bond in and one out).

    Args:
        name: element name.
        modulus: a (dim_b, dim_a) matrix (or scalar), or a modulating function of the env.
        dims: (dim_a, dim_b).
        invertible: whether the inverse causality (flow into b, effort into a) is allowed; by
            default True only for a constant, square, non-singular modulus.
    """

    kind = "MTF"


class TF(MTF):
    """Constant scalar transformer: f_b = n f_a, e_a = ±n e_b."""

    kind = "TF"

    def __init__(self, name: str, ratio: float):
        super().__init__(name, float(ratio), dims=(1, 1))


class MGY(_TwoPort):
    """(Modulated, multiport) gyrator between port 'a' and port 'b' (both (dim,)): an effort
    at one port is proportional to the flow at the other, e_b = G f_a and e_a = ±Gᵀ f_b (+ when
    power passes through, one bond in and one out), so e_a·f_a = e_b·f_b: power conserving.
    A DC motor (voltage and current against torque and speed, G = the motor constant), a
    gyroscope, a hydraulic pump seen from its shaft as a pressure-to-torque relation.

    Causality: both ports receive flow (the impedance form above) or, when G is invertible,
    both receive effort (the admittance form, f_a = G⁻¹ e_b and f_b = ±G⁻ᵀ e_a).

    Args:
        name: element name.
        modulus: a (dim, dim) matrix (or scalar), or a modulating function of the env.
        dim: the ports' dimension.
        invertible: whether the admittance causality is allowed; by default True only for a
            constant non-singular modulus.
    """

    kind = "MGY"

    def __init__(self, name: str, modulus: Any, *, dim: int = 1, invertible: bool | None = None):
        super().__init__(name, modulus, dims=(dim, dim), invertible=invertible)


class GY(MGY):
    """Constant scalar gyrator: e_b = r f_a, e_a = ±r f_b (r [effort per flow across
    domains, e.g. N m/A = V s/rad for a DC motor])."""

    kind = "GY"

    def __init__(self, name: str, ratio: float):
        super().__init__(name, float(ratio), dim=1)
