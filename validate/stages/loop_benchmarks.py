"""The loops stage's benchmark comparison: each reference value of a benchmark problem
(``models/benchmarks/NAME.toml``, ``[[reference]]``) against bgcrane, Pinocchio and MuJoCo at
its time, within the problem's stated precision or three times the computation's own estimated
error, plus the reference's own error."""

from __future__ import annotations

import math

import numpy as np

from bgcrane.errors import ModelFileError
from bgcrane.rigid.loops import LoopModel

from ..results.model_run import CheckResult
from .loop_cases import Benchmark, LoopTarget
from .loop_runs import ESTIMATE_FACTOR, SOFT_D1, SOFT_D2


def _value(lm: LoopModel, ref: dict, t_index: int, q: np.ndarray, v: np.ndarray) -> float:
    """A reference's quantity from a recorded state: a joint's position (plus the file's
    offset) or rate, or a site's position or velocity component. Sites are placed by bgcrane's
    kinematics for every engine's q (the readings check holds the three geometries equal)."""
    of = ref["of"]
    i = int(ref.get("index", 0))
    if of == "qpos":
        return float(q[t_index, i] + float(ref.get("offset", 0.0)))
    if of == "qvel":
        return float(v[t_index, i])
    if of in ("site_pos", "site_vel"):
        site, c = str(ref["site"]), int(ref["component"])
        if of == "site_pos":
            return float(lm.model.frame_position(q[t_index], site)[c])
        return float((lm.model.point_jacobian(q[t_index], site) @ v[t_index])[c])
    raise ModelFileError(
        "benchmark", "a reference's 'of' must be qpos, qvel, site_pos or site_vel", value=of
    )


def _kind_scale(bench: Benchmark, ref: dict) -> float:
    """The largest |value| among the references of the same kind (``of``) at the same time:
    the scale of the reference's own error (the Bari test set's mixed error measure)."""
    return max(
        abs(float(r["value"]))
        for r in bench.references
        if r.get("of") == ref.get("of") and r["time_s"] == ref["time_s"]
    )


def _benchmark_checks(run, label: str, target: LoopTarget, ro: dict) -> dict:
    """Each reference value against bgcrane, Pinocchio and MuJoCo at its time."""
    bench = target.benchmark
    lm = target.loop
    native, half = ro["native"], ro["half"]
    pq, pv = ro["pinocchio"]
    m1, m2, mh = ro["mujoco"][SOFT_D1], ro["mujoco"][SOFT_D2], ro["mujoco"]["half"]
    rows = []
    for ref in bench.references:
        if "of" not in ref:
            continue
        t = float(ref["time_s"])
        j = int(np.argmin(np.abs(native.t_s - t)))
        if abs(native.t_s[j] - t) > 0.5 * ro["dt_s"]:
            continue  # not reached in this run (a --duration shorter than the benchmark's)
        value = float(ref["value"])
        computed = {
            "bgcrane": (_value(lm, ref, j, native.q, native.v), _value(lm, ref, j, half.q, half.v)),
            "Pinocchio": (_value(lm, ref, j, pq, pv), None),
        }
        mj2, mj1 = _value(lm, ref, j, m2.qpos, m2.qvel), _value(lm, ref, j, m1.qpos, m1.qvel)
        mjh = _value(lm, ref, j, mh.qpos, mh.qvel)
        s1, s2 = (1 - SOFT_D1) / SOFT_D1, (1 - SOFT_D2) / SOFT_D2
        mj_est = abs(mj1 - mj2) * s2 / (s1 - s2) + 2 * abs(mj2 - mjh)
        precision = ref.get("precision_abs")  # the problem's stated precision, or None
        floor = (
            4 * math.ulp(value)
            + float(ref.get("reference_error_abs", 0.0))
            + float(bench.meta.get("reference_rel", 0.0)) * _kind_scale(bench, ref)
        )
        row = {
            "quantity": ref.get("quantity", ref["of"]),
            "time_s": t,
            "reference": value,
            "published": bool(ref.get("published", True)),
            "precision_abs": precision,
            "computed": {},
        }
        native_est = abs(computed["bgcrane"][0] - computed["bgcrane"][1]) * 16 / 15
        for engine, (x, _) in [*computed.items(), ("MuJoCo", (mj2, None))]:
            est = mj_est if engine == "MuJoCo" else native_est
            err = abs(x - value)
            row["computed"][engine] = {"value": x, "error": err, "estimate": est}
            if not ref.get("checked", True):
                continue  # shown beside the others, not judged (the TOML says why)
            if precision is not None:  # the problem's own criterion
                bound = float(precision) + floor
                reason = (
                    f"|computed − reference| within the precision the problem states "
                    f"({precision:g}: {ref.get('precision', '')[:160]}); the computation's own "
                    f"estimated error, {est:.2g}, is reported beside it."
                )
            else:  # no stated precision: the computation's own estimated error
                bound = ESTIMATE_FACTOR * est + floor
                reason = (
                    f"|computed − reference| within {ESTIMATE_FACTOR:g} × the computation's "
                    "own estimated error (bgcrane's step halving, which is Pinocchio's too "
                    "under the same RK4; MuJoCo: its own halving and its softness, extrapolated "
                    "in (1 − d)/d) plus the reference's own error (the TOML's reference_rel of "
                    "the largest value of its kind, with its reason)."
                )
            run.checks.append(
                CheckResult(
                    f"{label}: {engine} {row['quantity'].split(' =')[0]} at t = {t:g} s vs "
                    f"{'reference' if row['published'] else 'closed form'}",
                    "benchmark",
                    err,
                    bound,
                    reason + f" Reference: {ref.get('source', bench.source)[:120]}",
                    err <= bound,
                )
            )
        rows.append(row)
    return {"name": bench.name, "title": bench.title, "source": bench.source, "rows": rows}
