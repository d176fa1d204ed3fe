"""The compiled path's values: a model's terms on tracers (:class:`TracedDynamics`) and the
:class:`~bgcrane.bondgraph.core.Env` of a trace (:class:`TracedEnv`), on which
:class:`~bgcrane.bondgraph.compiled.CompiledEquations` evaluates the state equations once."""

from __future__ import annotations

from typing import Any

import numpy as np

from bgcrane.bondgraph.arithmetic import DUAL_OPS, Dual, ops_of, unit_duals
from bgcrane.bondgraph.core import Env, _InputGuard
from bgcrane.errors import InputError
from bgcrane.numerics.codegen import Var as _Tracer
from bgcrane.rigid.joint_space import mass_matrix
from bgcrane.rigid.kernels import _snapped
from bgcrane.rigid.kinematics import frame_of
from bgcrane.rigid.newton_euler import bias, link_constants, link_frames

__all__ = ["TracedDynamics", "TracedEnv"]


def _vec_add(a, b):
    return tuple(x + y for x, y in zip(a, b, strict=True))


def _mat_vec(m, x):
    return tuple(_sum_terms(m[i][j] * x[j] for j in range(3)) for i in range(3))


def _mat_mat(a, b):
    return tuple(
        tuple(_sum_terms(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3)
    )


def _sum_terms(terms):
    """Σ of ``terms`` in order (from 0.0, which the tracer folds away)."""
    total = 0.0
    for t in terms:
        total = total + t
    return total


class TracedDynamics:
    """A fixed-base :class:`bgcrane.Model`'s terms at traced joint values, from the scalar
    source of its compiled kernels: M by the composite-rigid-body algorithm and g by
    Newton-Euler (:mod:`bgcrane.rigid.newton_euler`), the body poses by composing its link frames,
    and every derivative (∂M/∂θ, point Jacobians, cylinder moment arms dL/dθ) by forward-mode
    dual numbers over them (exact to round-off). The methods take and return numpy object
    arrays with the shapes of the model's own methods (one state).

    Args:
        model: a :class:`bgcrane.Model` (fixed base).

    Raises:
        InputError: not a fixed-base model.
    """

    def __init__(self, model: Any):

        chain = getattr(model, "chain", None)
        if chain is None or getattr(model, "floating", False):
            raise InputError("system", "a fixed-base bgcrane.Model to trace", type(model).__name__)
        self.model = model
        self.chain = chain
        self.links = tuple(_snapped(link) for link in link_constants(chain))
        self.parents = tuple(chain.parents)
        self.n = len(self.links)
        self.accel0 = tuple(-float(x) for x in np.asarray(model.gravity_m_s2, dtype=float))
        self._memo: dict = {}

    # -- helpers -----------------------------------------------------------------------------
    def _q(self, q) -> list:
        q = list(np.asarray(q, dtype=object).reshape(-1))
        if len(q) != self.n:
            raise InputError("q", f"{self.n} joint values", len(q))
        if any(isinstance(x, Dual) for x in q):
            raise InputError("q", "joint values without derivatives (no nested duals)", q)
        return q

    def _key(self, what: str, q: list, *extra) -> tuple:
        return (what, tuple(x.name if isinstance(x, _Tracer) else float(x) for x in q), *extra)

    def _cached(self, key, compute):
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def _joints(self, q: list) -> list:
        out = []
        for x, link in zip(q, self.links, strict=True):
            ops = ops_of(x)
            out.append((ops.cos(x), ops.sin(x)) if link.revolute else x)
        return out

    def _poses(self, joints) -> list:
        """Each body's (R, p) in the world (the root's frame)."""

        frames = link_frames(self.links, joints)
        identity = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        poses: list = []
        for i, (rot, p) in enumerate(frames):
            parent = self.parents[i]
            prot, ppos = (identity, (0.0, 0.0, 0.0)) if parent < 0 else poses[parent]
            poses.append((_mat_mat(prot, rot), _vec_add(ppos, _mat_vec(prot, p))))
        return poses

    def _point(self, joints, link: str, point_m) -> tuple:

        fr = frame_of(self.chain, link)
        pl = np.asarray(fr.placement, dtype=float)
        local = pl[:3, :3] @ np.asarray(point_m, dtype=float) + pl[:3, 3]
        local = tuple(float(x) for x in local)
        if fr.body < 0:
            return local
        rot, pos = self._poses(joints)[fr.body]
        return _vec_add(pos, _mat_vec(rot, local))

    def _ad(self, q: list) -> list:
        return self._joints(unit_duals(q))

    @staticmethod
    def _parts(x, n: int) -> tuple:
        if isinstance(x, Dual):
            return x.value, x.der
        return x, (0.0,) * n

    # -- the model's terms -------------------------------------------------------------------
    def _mass_terms(self, q: list):

        def compute():
            n = self.n
            m = mass_matrix(self.links, self._ad(q), self.parents)
            value = np.empty((n, n), dtype=object)
            der = np.empty((n, n, n), dtype=object)
            for i in range(n):
                for j in range(n):
                    v, d = self._parts(m[i][j], n)
                    value[i, j] = v
                    der[:, i, j] = d
            return value, der

        return self._cached(self._key("M", q), compute)

    def mass_matrix(self, q) -> np.ndarray:
        """M(θ) (n, n) [kg m², kg m, kg]."""
        return self._mass_terms(self._q(q))[0]

    def mass_matrix_derivative(self, q) -> np.ndarray:
        """∂M/∂θ (n, n, n), [k, i, j] = ∂M_ij/∂θ_k."""
        return self._mass_terms(self._q(q))[1]

    def gravity_torque(self, q) -> np.ndarray:
        """g(θ) = ∂V/∂θ (n,) [N m or N] (Newton-Euler at rest with the root accelerating
        against gravity)."""

        q = self._q(q)
        zero3 = (0.0, 0.0, 0.0)

        def compute():
            g = bias(
                self.links, self._joints(q), [0.0] * self.n, zero3, zero3, self.accel0, None,
                self.parents,
            )  # fmt: skip
            return np.array(list(g), dtype=object)

        return self._cached(self._key("g", q), compute)

    def point_position(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position (3,) [m] of a point fixed in ``link`` (a link or fixed frame)."""
        q = self._q(q)
        key = self._key("p", q, link, tuple(float(x) for x in point_m))
        return self._cached(
            key, lambda: np.array(list(self._point(self._joints(q), link, point_m)), dtype=object)
        )

    def _point_terms(self, q: list, link: str, point_m):
        def compute():
            n = self.n
            p = self._point(self._ad(q), link, point_m)
            value = np.empty(3, dtype=object)
            jac = np.empty((3, n), dtype=object)
            for r in range(3):
                v, d = self._parts(p[r], n)
                value[r] = v
                jac[r, :] = d
            return value, jac

        return self._cached(self._key("J", q, link, tuple(float(x) for x in point_m)), compute)

    def point_jacobian(self, q, link: str, point_m=(0.0, 0.0, 0.0)) -> np.ndarray:
        """∂p/∂θ (3, n) of a point fixed in ``link``: its world velocity is J θ̇."""
        return self._point_terms(self._q(q), link, point_m)[1]

    def cylinder_moment_arms(self, cylinder: Any, q) -> np.ndarray:
        """dL/dθ (n,) [m/rad] of a cylinder, L = |p_rod − p_base| its length [m]
        (:func:`bgcrane.crane.cylinders.cylinder_moment_arms` on the reference path)."""
        q = self._q(q)

        def compute():
            n = self.n
            joints = self._ad(q)
            rod = self._point(joints, cylinder.rod_link, cylinder.rod_point_m)
            base = self._point(joints, cylinder.base_link, cylinder.base_point_m)
            d = [a - b for a, b in zip(rod, base, strict=True)]
            length = DUAL_OPS.sqrt(_sum_terms(x * x for x in d))
            return np.array(list(self._parts(length, n)[1]), dtype=object)

        return self._cached(self._key("arm", q, cylinder.name), compute)

    def transformer_matrix(self, equipment: Any, q) -> np.ndarray:
        """The seed's T(θ) (n, 1 + ncyl): column 0 the slew motor's unit vector, column 1 + c
        cylinder c's dL/dθ (:func:`bgcrane.crane.cylinders.transformer_matrix`, method 'general',
        on the reference path)."""
        cyls = list(equipment.cylinders.values())
        out = np.full((self.n, 1 + len(cyls)), 0.0, dtype=object)
        out[self.chain.joint_names.index(equipment.slew_motor.joint), 0] = 1.0
        for c, cyl in enumerate(cyls):
            out[:, 1 + c] = self.cylinder_moment_arms(cyl, q)
        return out


class TracedEnv(Env):
    """The :class:`~bgcrane.bondgraph.core.Env` of a trace: states, inputs and time are
    tracers (or dual numbers), and :meth:`dynamics` gives a model's
    :class:`TracedDynamics` (one per model and trace, so that its
    terms are computed once)."""

    traced = True

    def __init__(self, *args: Any, cache: dict | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self._cache = {} if cache is None else cache

    def dynamics(self, system: Any) -> TracedDynamics:
        """The traced terms of ``system`` (a fixed-base :class:`bgcrane.Model`)."""
        entry = self._cache.get(id(system))
        if entry is None:
            entry = self._cache[id(system)] = (system, TracedDynamics(system))
        return entry[1]

    def derived(self, states: dict, inputs: dict, t: Any) -> TracedEnv:
        """An Env of other values in the same trace (sharing the traced model terms)."""
        return TracedEnv(states, inputs, t, self._elements, cache=self._cache)

    def guard(self, *args: Any, graph: str, dependent: list[str]) -> TracedEnv:
        """The Env of the eliminated elements' inputs (reading an input signal is refused)."""
        return _TracedGuard(*args, graph=graph, dependent=dependent, cache=self._cache)


class _TracedGuard(TracedEnv, _InputGuard):
    """:class:`TracedEnv` with the input guard of the elimination."""
