"""Why two trajectories part: the first step beyond round-off and the force that differs.

When a trajectory check fails, the harness does not stop at "1e-2 rad apart": it finds the
first stored state at which native and engine differ beyond round-off, puts the state the
step started from into both sides, splits each side's generalized force by origin (wire,
actuators, gravity, bias, damping, constraints) and names the part that differs most.
"""

from __future__ import annotations

import numpy as np

from bgcrane.numerics.integrators import Trajectory

__all__ = ["PARTS", "ROUNDOFF_REL", "describe", "diagnose", "first_departure"]

#: The generalized-force parts both sides report (``force_parts`` of the native systems and
#: of :class:`validate.engines.mujoco_backend.MujocoSystem`).
PARTS = ("wire", "actuators", "gravity", "bias", "damping", "constraints")
#: Two states differ "beyond round-off" when a coordinate differs by more than this times
#: (1 + its magnitude) [rad or m]: agreeing runs stay below 1e-15 rad and 1e-14 m over 16 s
#: (README, "What is checked"), three orders under it.
ROUNDOFF_REL = 1e-12
#: A force part differs beyond round-off when its largest difference exceeds this fraction of
#: its own magnitude plus :data:`FORCE_FLOOR_REL` of the largest force of any part. Measured
#: on agreeing runs (crane lift and slack wire, 16 s): the wire part differs by up to 7e-14 of
#: its magnitude (its stretch l − l₀ is a difference of two ~15 m lengths), the others by
#: less; the smooth cable against the slack-damped law at the lift's first departure: 3e-11.
FORCE_ROUNDOFF_REL = 1e-12
#: The absolute floor, relative to the largest force at the state: a part near zero (MuJoCo's
#: bias is qfrc_bias less gravity, a difference of ~1e6 N m terms) has round-off ~1e-16 of
#: that scale.
FORCE_FLOOR_REL = 1e-14


def first_departure(a: Trajectory, b: Trajectory) -> int | None:
    """Index of the first stored state at which trajectories ``a`` and ``b`` (``q``, ``v``
    (m, n) on the same grid) differ beyond :data:`ROUNDOFF_REL`, or None."""
    qa, qb = np.asarray(a.q), np.asarray(b.q)
    va, vb = np.asarray(a.v), np.asarray(b.v)
    bad = (np.abs(qa - qb) > ROUNDOFF_REL * (1.0 + np.abs(qb))).any(axis=1)
    bad |= (np.abs(va - vb) > ROUNDOFF_REL * (1.0 + np.abs(vb))).any(axis=1)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else None


def _ctrl(engine_system, scenario, u: np.ndarray) -> dict[int, float]:
    ids = engine_system.actuator_ids(scenario.actuators)
    return {int(i): float(x) for i, x in zip(ids, u, strict=True)}


def diagnose(
    scenario, native_system, engine_system, native: Trajectory, engine: Trajectory
) -> dict | None:
    """Locate and explain where a native trajectory departs from the engine's.

    Args:
        scenario: the :class:`bgcrane.scenarios.Scenario` both ran.
        native_system: the bgcrane system that ran it (with ``force_parts``).
        engine_system: a :class:`validate.engines.mujoco_backend.MujocoSystem` set up as the run
            (:func:`validate.engines.mujoco_backend.prepare_system`).
        native, engine: the two :class:`bgcrane.numerics.integrators.Trajectory` runs
            (``t_s``, ``q``, ``v``, ``u``).

    Returns:
        None if they never differ beyond round-off, else a JSON-ready dict: ``first_step``
        (index of the first differing state), ``time_s`` (its time), ``from_step`` (the
        step it came from, whose start state both sides were given), ``part`` (the force part
        that differs most beyond its round-off, or ``'none'`` when none does: then the
        integrators differ), ``difference`` (its largest difference [N m or N]), and
        ``parts``: per part ``native``, ``engine`` (lists, bgcrane's coordinates),
        ``difference`` and ``times_roundoff`` (the difference over the part's round-off
        bound, :data:`FORCE_ROUNDOFF_REL`, :data:`FORCE_FLOOR_REL`).
    """
    k = first_departure(native, engine)
    if k is None:
        return None
    start = max(k - 1, 0)
    q, v = np.asarray(native.q[start]), np.asarray(native.v[start])
    u_all = np.asarray(native.u)
    u = u_all[start] if len(u_all) > start and u_all.shape[1] else np.zeros(0)
    mine = native_system.force_parts(q, v, u)
    theirs = engine_system.force_parts(q, v, _ctrl(engine_system, scenario, u))
    scale = max(
        max(float(np.max(np.abs(p))) for p in mine.values()),
        max(float(np.max(np.abs(p))) for p in theirs.values()),
        1e-300,
    )
    parts, worst, worst_ratio = {}, "none", 1.0
    for name in PARTS:
        a, b = np.asarray(mine[name], float), np.asarray(theirs[name], float)
        diff = float(np.max(np.abs(a - b))) if a.size else 0.0
        size = max(float(np.max(np.abs(a))), float(np.max(np.abs(b)))) if a.size else 0.0
        ratio = diff / (FORCE_ROUNDOFF_REL * size + FORCE_FLOOR_REL * scale)
        parts[name] = {
            "native": a.tolist(),
            "engine": b.tolist(),
            "difference": diff,
            "times_roundoff": ratio,
        }
        if ratio > worst_ratio:
            worst, worst_ratio = name, ratio
    return {
        "first_step": k,
        "time_s": float(native.t_s[k]),
        "from_step": start,
        "part": worst,
        "difference": parts[worst]["difference"] if worst != "none" else 0.0,
        "parts": parts,
    }


def describe(diag: dict, *, coordinate_names) -> str:
    """One paragraph for the report."""
    if diag["part"] == "none":
        return (
            f"The trajectories part at step {diag['first_step']} (t = {diag['time_s']:.6g} s), "
            f"but no generalized-force part differs beyond round-off at the state of step "
            f"{diag['from_step']}: the two integrators differ, not the forces."
        )
    p = diag["parts"][diag["part"]]
    names = list(coordinate_names)
    i = int(np.argmax(np.abs(np.asarray(p["native"]) - np.asarray(p["engine"]))))
    return (
        f"The trajectories first differ beyond round-off at step {diag['first_step']} "
        f"(t = {diag['time_s']:.6g} s). At the state of step {diag['from_step']}, put into "
        f"both sides, the part of the generalized force that differs most is the "
        f"{diag['part']}: on {names[i]} native {p['native'][i]:.6g}, MuJoCo "
        f"{p['engine'][i]:.6g} (largest difference {diag['difference']:.3g} N or N m)."
    )
