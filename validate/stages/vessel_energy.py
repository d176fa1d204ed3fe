"""The energy budget of the crane on a moving vessel, with the deck's and the winch's work
(:func:`vessel_budget`, a :class:`VesselBudget`): what closes a native vessel run (the vessel
stage, heave compensation).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import cumulative_simpson

from bgcrane.numerics.integrators import Trajectory

__all__ = ["VesselBudget", "vessel_budget"]


@dataclasses.dataclass(frozen=True)
class VesselBudget:
    """The energy budget of a native run on the vessel (:func:`vessel_budget`).

    Attributes:
        residual_j: E(t) − E(0) − W_act − W_base − W_winch + W_diss, shape (T,) [J].
        work_base_j: the deck's work on the crane W_base(t), (T,) [J].
        work_winch_j: the winch's work W_winch(t), (T,) [J] (zeros without a winch).
        scale_j: the largest of the kinetic energy, |W_base|, |W_act|, |W_winch| [J].
        budget_rel: max |residual| / ``scale_j`` [-].
    """

    residual_j: np.ndarray
    work_base_j: np.ndarray
    work_winch_j: np.ndarray
    scale_j: float
    budget_rel: float


def vessel_budget(system, traj: Trajectory) -> VesselBudget:
    """The energy budget of a native run on the vessel, with the deck's work on the crane
    (``traj``'s ``t_s``, ``q``, ``v`` and the controls ``u`` held over each step).

    E(t) − E(0) − W_act − W_base − W_winch + W_diss = 0 for the exact solution of the
    held-control system: W_act = Σ u_k · Δ(lengths) exactly; W_base = Σ ½ dt (P(t_k) +
    P(t_{k+1})), both ends with the control u_k held over the step (the power is discontinuous
    where the control steps, so a rule across steps would be first order), and W_winch the same
    way; W_diss by Simpson's rule. So the residual is RK4's error plus the trapezoid's O(dt²).
    The energies come batched (:meth:`bgcrane.crane.system.CraneSystem.vessel_energies`).

    Returns:
        :class:`VesselBudget`: the residual (T,) [J], the deck's and the winch's work (T,) [J],
        ``scale_j`` and ``budget_rel`` (max |residual| over the largest of the kinetic energy,
        |W_base|, |W_act|, |W_winch|).
    """

    t, q, v, u = traj.t_s, traj.q, traj.v, traj.u
    n = len(u)
    u = np.asarray(u, float)
    # Every state with the control of the step it starts (and the last with the last
    # control), and every step's end with the control held over that step.
    left = system.vessel_energies(q, v, np.concatenate([u, u[-1:]]), t)
    right = system.vessel_energies(q[1:], v[1:], u, t[1:])
    total = left["total"]
    p_left, p_right = left["base_power"][:n], right["base_power"]
    w_base = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (p_left + p_right))])
    # The winch's work, likewise (its power −F L̇₀ is continuous within a held step).
    pw_left, pw_right = left["winch_power"][:n], right["winch_power"]
    w_winch = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (pw_left + pw_right))])
    lengths = system.actuator_lengths(q)
    w_act = np.concatenate([[0.0], np.cumsum(np.sum(u * np.diff(lengths, axis=0), axis=1))])
    w_diss = cumulative_simpson(left["dissipation"], x=t, initial=0.0)
    residual = total - total[0] - w_act - w_base - w_winch + w_diss
    kinetic = float(np.max(left["kinetic"]))
    scale = max(
        kinetic,
        float(np.max(np.abs(w_base))),
        float(np.max(np.abs(w_act))),
        float(np.max(np.abs(w_winch))),
    )
    return VesselBudget(
        residual_j=residual,
        work_base_j=w_base,
        work_winch_j=w_winch,
        scale_j=scale,
        budget_rel=float(np.max(np.abs(residual)) / scale),
    )
