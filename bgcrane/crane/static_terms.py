"""The crane's static terms over a batch of states: M, C q̇, g by the generated kernels.

* :func:`crane_static_terms`: M (batch, 3, 3), C q̇ (batch, 3), g (batch, 3) for a batch of
  states: the generated kernels (:class:`bgcrane.rigid.kernels.ModelKernels`) of the crane's chain
  (:func:`bgcrane.rigid.closed_form.crane_chain` of its parameters).

The arm's dynamics come from the generic source every model's kernels use,
:mod:`bgcrane.rigid.newton_euler`, not from a re-expression of the crane's closed form; the
closed form (:func:`bgcrane.rigid.closed_form.crane_dynamics`) is what the tests
(``tests/test_fast_paths.py``) hold them to, and the generic :class:`bgcrane.Model`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from bgcrane.errors import InputError
from bgcrane.rigid import closed_form as cf
from bgcrane.rigid.kernels import ModelKernels
from bgcrane.rigid.model import Model

__all__ = ["StaticTerms", "crane_static_terms"]


@dataclass(frozen=True)
class StaticTerms:
    """The crane's static terms at a batch of states.

    Attributes:
        M: mass matrix [kg m²], shape (batch, 3, 3).
        Cv: Coriolis and centrifugal torques C(q, q̇) q̇ [N m], shape (batch, 3).
        g: generalized gravity [N m], shape (batch, 3).
    """

    M: np.ndarray
    Cv: np.ndarray
    g: np.ndarray


def _states(name: str, x, n: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != n:
        raise InputError(name, f"shape ({n},) or (batch, {n})", f"shape {arr.shape}")
    return np.atleast_2d(arr)


def crane_static_terms(params: cf.CraneParams, q, v, *, chunk: int | None = None) -> StaticTerms:
    """M, C q̇ and g of the crane at a batch of states, fast: the generated kernels of the
    general path (:class:`bgcrane.rigid.kernels.ModelKernels` of
    :func:`bgcrane.rigid.closed_form.crane_chain`, ``static_terms``), so that every robot and the
    crane share one source, :mod:`bgcrane.rigid.newton_euler`.

    Equal to the seed's closed form ``closed_form.crane_dynamics(params, q, v)``'s ``M``,
    ``C @ v`` and ``g`` up to round-off (the tests bound the difference by 1e-13 of the
    largest entry), and to ``bgcrane.load("crane")``'s reference path alike.

    Args:
        params: from :func:`bgcrane.rigid.closed_form.crane_params`.
        q: joint angles (slew, luff, knuckle) [rad], shape (batch, 3) or (3,).
        v: joint rates [rad/s], same shape.
        chunk: states per kernel call (None: the whole batch in one call, split over the
            threads).

    Returns:
        :class:`StaticTerms` with a leading batch dimension (1 for a single state).

    Raises:
        InputError: bad shapes or chunk.
    """
    qb, vb = _states("q", q, 3), _states("v", v, 3)
    if qb.shape != vb.shape:
        raise InputError("v", f"shape {qb.shape} like q", f"shape {vb.shape}")
    if chunk is not None and int(chunk) < 1:
        raise InputError("chunk", "a positive number of states, or None", chunk)
    kern = _crane_kernels(params)
    n = qb.shape[0]
    if chunk is None or int(chunk) >= n:
        return StaticTerms(*kern.static_terms(qb, vb))
    parts = [kern.static_terms(qb[lo : lo + int(chunk)], vb[lo : lo + int(chunk)])
             for lo in range(0, n, int(chunk))]  # fmt: skip
    return StaticTerms(*(np.concatenate(p) for p in zip(*parts, strict=True)))


@functools.lru_cache(maxsize=8)
def _crane_kernels(params: cf.CraneParams):
    """The generated kernels of the crane of ``params`` (built once per parameters)."""

    return ModelKernels(Model(cf.crane_chain(params)))
