"""Operability studies: the crane's limits over a grid of sea states and lift set-ups.

An operability study asks, for each sea state (Hs, Tp, heading) and each set-up of the lift
(payload mass, paid-out wire, crane pose, heave compensation on or off), whether the crane and
its payload stay within stated limits for the duration of the lift. This module is the model
side of it, free of any scheduler:

* :func:`load_spec` reads a study from TOML (:class:`SweepSpec`: the axes, the duration and
  step, the criteria), refusing a bad one with the file, the key and the value;
* :meth:`SweepSpec.cases` lists the cases in one fixed order (the C-order product of the
  axes), each with a seed derived from its sea state's coordinates;
* :func:`run_case` runs one case on the compiled path (:class:`bgcrane.offshore.vessel_rollout.
  VesselRollout`, RK4 at the spec's step, the crane with a winch on the MSS supply vessel,
  :func:`bgcrane.offshore.heave.ahc_case`) and reduces it to :data:`QUANTITIES`, then to each
  criterion's margin (:func:`evaluate`).

Distribution over a cluster, the store and the report are ``validate.sweep``'s.

Determinism: a case's numbers depend on its coordinates and the spec only. The sea's random
phases come from :func:`case_seed` (the spec's seed and the case's Hs, Tp and heading), so that
cases differing only in the lift set-up see the same sea (a like-for-like comparison of, say,
compensation on and off), and a case computes the same bits wherever and whenever it runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bgcrane.crane.system import WIRE_SEMANTICS, tip_terms
from bgcrane.crane.winch import Winch
from bgcrane.errors import InputError, ModelFileError
from bgcrane.io.tomlfile import finite_number, read_toml
from bgcrane.offshore.heave import ahc_case
from bgcrane.offshore.vessel_rollout import VesselRollout
from bgcrane.scenarios import VESSEL_MOUNT_M
from bgcrane.sea.vessel import IrregularSea, Mount, motion_states
from bgcrane.sea.waves import load_rao_csv

__all__ = [
    "AXES",
    "QUANTITIES",
    "SEA_AXES",
    "Criterion",
    "SweepSpec",
    "case_seed",
    "check_cases",
    "evaluate",
    "load_spec",
    "run_case",
]

#: The axes a study may sweep: name -> (what it is, unit). Axes a spec leaves out take one
#: value (:data:`AXIS_DEFAULTS`); every axis is a dimension of the results.
AXES = {
    "hs_m": ("significant wave height Hs (JONSWAP)", "m"),
    "tp_s": ("peak period Tp", "s"),
    "heading_deg": ("wave heading relative to the vessel (180 head seas, 90 beam)", "deg"),
    "payload_kg": ("payload mass", "kg"),
    "wire_m": ("paid-out wire length below the sheave", "m"),
    "pose": ("crane pose (slew, luff, knuckle)", "rad"),
    "ahc": ("active heave compensation on (true) or the winch holding (false)", ""),
}
#: Most values of one axis, listed or a range's: more than any study needs (the issue's full
#: study has 20), few enough that reading and checking a spec stays well under a second.
MAX_AXIS_VALUES = 1000
#: The sea state's axes: a case's seed is derived from these (:func:`case_seed`).
SEA_AXES = ("hs_m", "tp_s", "heading_deg")
#: Values of the axes a spec leaves out: the shipped 20 t ball on 5 m of wire, the lift's
#: start pose, compensation on (the ``ahc_hold`` set-up of the report).
AXIS_DEFAULTS = {
    "payload_kg": (20000.0,),
    "wire_m": (5.0,),
    "pose": ((0.0, 0.5, -0.6),),
    "ahc": (True,),
}

#: What a case reduces to: name -> (description, unit), each after the spec's ``settle_s``
#: (the start-up, from the payload at rest relative to the deck, left out). The wire's, the
#: efforts' and the winch's figures over every step, in the kernel; the residual heave and
#: the tip's excursion over the states kept every ``stride`` steps.
QUANTITIES = {
    "tension_mean_n": ("wire tension, mean", "N"),
    "tension_max_n": ("wire tension, largest", "N"),
    "tension_min_n": ("wire tension, smallest", "N"),
    "tension_std_n": ("wire tension, standard deviation", "N"),
    "static_tension_n": ("static tension m g", "N"),
    "daf": ("dynamic amplification factor, largest tension / m g", ""),
    "slack_intervals": ("slack-wire intervals", "count"),
    "snaps": ("snap loads (slack to taut)", "count"),
    "sway_max_deg": ("largest sway angle of the wire from the vertical", "deg"),
    "tip_excursion_m": ("largest distance of the sheave from its mean world position", "m"),
    "residual_heave_std_m": ("payload's heave about its target height, standard deviation", "m"),
    "residual_heave_max_m": ("payload's heave about its target height, largest", "m"),
    "slew_torque_max_n_m": ("slew motor torque, largest", "N m"),
    "boom_cylinder_force_max_n": ("boom cylinder force, largest", "N"),
    "jib_cylinder_force_max_n": ("jib cylinder force, largest", "N"),
    "cylinder_force_ratio": ("largest cylinder force / its rating (max_force_n)", ""),
    "winch_speed_max_m_s": ("winch payout speed, largest", "m/s"),
    "winch_accel_max_m_s2": ("winch payout acceleration, largest", "m/s²"),
    "winch_power_max_w": ("winch power |F L̇₀|, largest", "W"),
    "winch_limited_fraction": ("fraction of steps the winch drive limited the command", ""),
}


@dataclass(frozen=True)
class Criterion:
    """A limit on one quantity: ``max`` (the quantity must be ≤ it) or ``min`` (≥ it).

    Attributes:
        quantity: a key of :data:`QUANTITIES`. limit: the bound (the quantity's unit).
        kind: ``"max"`` or ``"min"``. label: a short name for the report.
    """

    quantity: str
    limit: float
    kind: str
    label: str

    def margin(self, value: float) -> float:
        """limit − value (max) or value − limit (min), in the quantity's unit: ≥ 0 passes."""
        return self.limit - value if self.kind == "max" else value - self.limit

    def normalised(self, value: float) -> float:
        """The margin over |limit|: 1 nothing of the allowance used, 0 at the limit, < 0
        beyond it. A limit of 0 (``slack_intervals = { max = 0 }``: a count that must stay
        0) has no allowance to divide: 1 when met, else the margin itself (−k for k
        events)."""
        m = self.margin(value)
        if self.limit != 0.0:
            return m / abs(self.limit)
        return 1.0 if m >= 0.0 else m


@dataclass(frozen=True)
class SweepSpec:
    """A study read from TOML (:func:`load_spec`).

    Attributes:
        name: the study's name. path: its file (None if built in code).
        axes: name -> tuple of values, for every name of :data:`AXES`, in that order.
        duration_s: simulated time of each case [s]. dt_s: the RK4 step [s].
        settle_s: the start-up time left out of every quantity [s].
        stride: keep every ``stride``-th state for the kept-state quantities.
        seed: the study's base seed (:func:`case_seed`). wire_law: the wire's law
            (:data:`bgcrane.crane.system.WIRE_SEMANTICS`).
        criteria: the limits, in the file's order.
        batch_cases: cases per task if the file fixes it, else None (sized by the runner).
    """

    name: str
    axes: dict
    duration_s: float
    dt_s: float
    settle_s: float
    stride: int
    seed: int
    wire_law: str
    criteria: tuple[Criterion, ...]
    batch_cases: int | None = None
    path: str | None = field(default=None, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape, one length per axis of :data:`AXES`."""
        return tuple(len(self.axes[a]) for a in AXES)

    @property
    def size(self) -> int:
        """The number of cases."""
        return math.prod(self.shape)

    @property
    def steps(self) -> int:
        """RK4 steps of one case."""
        return round(self.duration_s / self.dt_s)

    def case(self, index: int) -> dict:
        """The coordinates of case ``index`` (C order over :data:`AXES`): axis -> value."""
        if not 0 <= index < self.size:
            raise IndexError(index)
        out = {}
        for axis, i in zip(AXES, np.unravel_index(index, self.shape), strict=True):
            out[axis] = self.axes[axis][int(i)]
        return out

    def cases(self) -> list[dict]:
        """Every case's coordinates, in index order."""
        return [self.case(i) for i in range(self.size)]

    def canonical(self) -> dict:
        """The spec as plain JSON values (what :meth:`digest` hashes; the name and path
        aside)."""
        return {
            "axes": {
                a: [list(v) if isinstance(v, tuple) else v for v in vals]
                for a, vals in self.axes.items()
            },
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "settle_s": self.settle_s,
            "stride": self.stride,
            "seed": self.seed,
            "wire_law": self.wire_law,
            "criteria": [[c.quantity, c.kind, c.limit] for c in self.criteria],
        }

    def digest(self) -> str:
        """SHA-256 of :meth:`canonical`: two specs with one digest compute the same cases."""
        text = json.dumps(self.canonical(), sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


def case_seed(base_seed: int, hs_m: float, tp_s: float, heading_deg: float) -> int:
    """The sea's seed of a case: the first 53 bits of SHA-256 over the base seed and the
    sea state's exact values (``repr`` of each float), as an int < 2⁵³ (exact in the store's
    float64). The same sea state gets the same seed in any study with that base seed,
    whatever else the grid holds."""
    text = f"bgcrane-sea|{int(base_seed)}|{float(hs_m)!r}|{float(tp_s)!r}|{float(heading_deg)!r}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 11


# ---------------------------------------------------------------------------- reading
def _number(path, key: str, raw, *, positive=False, minimum=None) -> float:

    if not finite_number(raw):
        raise ModelFileError(path, "expected a finite number", element=key, value=raw)
    if positive and not raw > 0:
        raise ModelFileError(path, "expected a positive number", element=key, value=raw)
    if minimum is not None and raw < minimum:
        raise ModelFileError(path, f"expected at least {minimum:g}", element=key, value=raw)
    return float(raw)


def _axis_values(path, axis: str, raw) -> tuple:
    key = f"axes.{axis}"
    if isinstance(raw, dict):  # {start, stop, num} (linspace, both ends) or {start, stop, step}
        allowed = {"start", "stop", "num", "step"}
        extra = sorted(set(raw) - allowed)
        if extra:
            raise ModelFileError(
                path,
                "unknown key in a range (start, stop and num or step)",
                element=f"{key}.{extra[0]}",
                value=raw[extra[0]],
            )
        if axis in ("pose", "ahc"):
            raise ModelFileError(
                path, "this axis takes a list, not a range", element=key, value=raw
            )
        if "start" not in raw or "stop" not in raw or ("num" in raw) == ("step" in raw):
            raise ModelFileError(
                path, "a range needs start, stop and one of num or step", element=key, value=raw
            )
        lo = _number(path, f"{key}.start", raw["start"])
        hi = _number(path, f"{key}.stop", raw["stop"])
        if "num" in raw:
            num = raw["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise ModelFileError(
                    path,
                    "empty range: num must be a whole number ≥ 1",
                    element=f"{key}.num",
                    value=num,
                )
            if num > MAX_AXIS_VALUES:
                raise ModelFileError(
                    path, f"at most {MAX_AXIS_VALUES} values", element=f"{key}.num", value=num
                )
            vals = np.linspace(lo, hi, num) if num > 1 else np.array([lo])
        else:
            step = _number(path, f"{key}.step", raw["step"], positive=True)
            if hi < lo:
                raise ModelFileError(path, "empty range: stop < start", element=key, value=raw)
            count = (hi - lo) / step * (1 + 1e-12)  # inf when stop - start overflows
            if not count < MAX_AXIS_VALUES:
                raise ModelFileError(
                    path,
                    f"at most {MAX_AXIS_VALUES} values (stop - start over step)",
                    element=f"{key}.step",
                    value=step,
                )
            vals = lo + step * np.arange(math.floor(count) + 1)
        values = [float(v) for v in vals]
    elif isinstance(raw, list):
        values = raw
    else:
        raise ModelFileError(
            path, "expected a list of values or a range table", element=key, value=raw
        )
    if not values:
        raise ModelFileError(path, "empty axis: give at least one value", element=key, value=raw)
    if len(values) > MAX_AXIS_VALUES:
        raise ModelFileError(
            path, f"at most {MAX_AXIS_VALUES} values", element=key, value=len(values)
        )
    out: list = []
    for i, v in enumerate(values):
        el = f"{key}[{i}]"
        if axis == "ahc":
            if not isinstance(v, bool):
                raise ModelFileError(path, "expected true or false", element=el, value=v)
            out.append(bool(v))
        elif axis == "pose":
            if not (isinstance(v, list) and len(v) == 3):
                raise ModelFileError(
                    path, "expected [slew, luff, knuckle] in rad", element=el, value=v
                )
            out.append(tuple(_number(path, el, x) for x in v))
        else:
            positive = axis != "heading_deg"
            out.append(_number(path, el, v, positive=positive))
    if len(set(out)) != len(out):
        raise ModelFileError(path, "an axis value is repeated", element=key, value=raw)
    return tuple(out)


def load_spec(path: str | Path) -> SweepSpec:
    """Read a study's TOML file (README, "Operability sweeps"; ``examples/operability.toml``).

    Raises:
        ModelFileError: the file is missing or not TOML, an unknown table or key, an unknown
            axis, an empty axis or range, a value of the wrong kind, a criterion on an
            unknown quantity or without its bound, a step that does not divide the
            duration; each naming the file, the key and the value.
    """

    path = Path(path)
    doc = read_toml(path, "sweep spec")
    for key in doc:
        if key not in ("sweep", "axes", "criteria"):
            raise ModelFileError(
                path,
                "unknown table (sweep, axes, criteria)",
                element=key,
                value=doc[key] if not isinstance(doc[key], dict) else None,
            )
    sweep = doc.get("sweep", {})
    if not isinstance(sweep, dict):
        raise ModelFileError(path, "expected a table", element="sweep", value=sweep)
    known = {
        "name",
        "model",
        "duration_s",
        "dt_s",
        "settle_s",
        "stride",
        "seed",
        "wire_law",
        "batch_cases",
    }
    for key in sweep:
        if key not in known:
            raise ModelFileError(
                path,
                f"unknown key (known: {', '.join(sorted(known))})",
                element=f"sweep.{key}",
                value=sweep[key],
            )
    model = sweep.get("model", "crane")
    if model != "crane":
        raise ModelFileError(
            path,
            "unknown model (a sweep runs the crane on the vessel)",
            element="sweep.model",
            value=model,
        )
    name = sweep.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        raise ModelFileError(path, "expected a non-empty name", element="sweep.name", value=name)
    if "duration_s" not in sweep:
        raise ModelFileError(
            path, "missing: the simulated time of a case [s]", element="sweep.duration_s"
        )
    duration = _number(path, "sweep.duration_s", sweep["duration_s"], positive=True)
    dt = _number(path, "sweep.dt_s", sweep.get("dt_s", 1e-3), positive=True)
    steps = round(duration / dt) if math.isfinite(duration / dt) else 0
    if steps < 1 or abs(steps * dt - duration) > 1e-9 * duration:
        raise ModelFileError(
            path,
            "sweep.duration_s must be a whole number of steps dt_s",
            element="sweep.dt_s",
            value=dt,
        )
    settle = _number(
        path, "sweep.settle_s", sweep.get("settle_s", min(30.0, duration / 4)), minimum=0.0
    )
    if settle >= duration:
        raise ModelFileError(
            path, "settle_s must be shorter than duration_s", element="sweep.settle_s", value=settle
        )
    stride = sweep.get("stride", 10)
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ModelFileError(
            path, "expected a whole number ≥ 1", element="sweep.stride", value=stride
        )
    seed = sweep.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ModelFileError(path, "expected a whole number ≥ 0", element="sweep.seed", value=seed)
    law = sweep.get("wire_law", "smooth_cable")
    if law not in WIRE_SEMANTICS:
        raise ModelFileError(
            path,
            f"unknown wire law (one of {', '.join(WIRE_SEMANTICS)})",
            element="sweep.wire_law",
            value=law,
        )
    batch = sweep.get("batch_cases")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ModelFileError(
            path, "expected a whole number ≥ 1", element="sweep.batch_cases", value=batch
        )

    raw_axes = doc.get("axes")
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise ModelFileError(
            path, "missing: the [axes] table (hs_m, tp_s, heading_deg, ...)", element="axes"
        )
    for axis in raw_axes:
        if axis not in AXES:
            raise ModelFileError(
                path,
                f"unknown axis (known: {', '.join(AXES)})",
                element=f"axes.{axis}",
                value=raw_axes[axis],
            )
    axes = {}
    for axis in AXES:
        if axis in raw_axes:
            axes[axis] = _axis_values(path, axis, raw_axes[axis])
        elif axis in AXIS_DEFAULTS:
            axes[axis] = AXIS_DEFAULTS[axis]
        else:
            raise ModelFileError(path, "missing: a sea-state axis", element=f"axes.{axis}")

    raw_crit = doc.get("criteria")
    if not isinstance(raw_crit, dict) or not raw_crit:
        raise ModelFileError(
            path,
            "missing: the [criteria] table (e.g. sway_max_deg = { max = 5.0 })",
            element="criteria",
        )
    criteria = []
    for qty, body in raw_crit.items():
        key = f"criteria.{qty}"
        if qty not in QUANTITIES:
            raise ModelFileError(
                path,
                f"a criterion on an unknown quantity (known: {', '.join(QUANTITIES)})",
                element=key,
                value=qty,
            )
        if not isinstance(body, dict):
            raise ModelFileError(
                path, "expected a table { max = ... } or { min = ... }", element=key, value=body
            )
        extra = sorted(set(body) - {"max", "min", "label"})
        if extra:
            raise ModelFileError(
                path,
                "unknown key (max, min, label)",
                element=f"{key}.{extra[0]}",
                value=body[extra[0]],
            )
        kinds = [k for k in ("max", "min") if k in body]
        if len(kinds) != 1:
            raise ModelFileError(path, "give exactly one of max or min", element=key, value=body)
        kind = kinds[0]
        limit = _number(path, f"{key}.{kind}", body[kind])
        label = body.get("label", f"{qty} {'≤' if kind == 'max' else '≥'} {limit:g}")
        if not isinstance(label, str):
            raise ModelFileError(path, "expected text", element=f"{key}.label", value=label)
        criteria.append(Criterion(qty, limit, kind, label))
    return SweepSpec(
        name=name.strip(),
        axes=axes,
        duration_s=duration,
        dt_s=dt,
        settle_s=settle,
        stride=stride,
        seed=seed,
        wire_law=law,
        criteria=tuple(criteria),
        batch_cases=batch,
        path=str(path),
    )


def check_cases(spec: SweepSpec) -> None:
    """Refuse, before any case runs, what every case of an axis value would fail on: a peak
    period whose spectrum the RAO table does not cover (:class:`bgcrane.sea.vessel.IrregularSea`'s
    check; headings are periodic), a wire length outside the winch's drum.

    Raises:
        ModelFileError: naming the spec's file, the axis value (``axes.tp_s[3]``) and why.
    """

    where = spec.path or "sweep spec"
    heading = spec.axes["heading_deg"][0]
    rao = load_rao_csv()  # the shipped table the cases use, read once
    mount = Mount(np.array(VESSEL_MOUNT_M))
    for i, tp in enumerate(spec.axes["tp_s"]):
        try:
            IrregularSea(1.0, tp, heading, components=10, rao=rao, mount=mount)
        except InputError as exc:
            raise ModelFileError(
                where,
                f"the vessel's RAO table cannot carry this sea: expected {exc.expected}",
                element=f"axes.tp_s[{i}]",
                value=tp,
            ) from None
    w = Winch()
    for i, length in enumerate(spec.axes["wire_m"]):
        if not w.min_length_m <= length <= w.capacity_m:
            raise ModelFileError(
                where,
                f"outside the winch's drum [{w.min_length_m:g}, {w.capacity_m:g}] m",
                element=f"axes.wire_m[{i}]",
                value=length,
            )


# ---------------------------------------------------------------------------- one case
def _rollout_for(spec: SweepSpec, case: dict, *, backend: str = "auto"):
    """(the :class:`bgcrane.offshore.heave.AhcCase`, its :class:`VesselRollout`, the controller)."""

    seed = case_seed(spec.seed, case["hs_m"], case["tp_s"], case["heading_deg"])
    c = ahc_case(
        case["hs_m"],
        case["tp_s"],
        heading_deg=case["heading_deg"],
        duration_s=spec.duration_s,
        payout_m=case["wire_m"],
        seed=seed,
        wire_semantics=spec.wire_law,
        payload_kg=case["payload_kg"],
        pose_rad=case["pose"],
    )
    ctrl = c.controller(bool(case["ahc"]))
    return c, VesselRollout(c.system, controller=ctrl, backend=backend), ctrl


def run_case(spec: SweepSpec, case: dict, *, backend: str = "auto") -> dict[str, float]:
    """Run one case and reduce it (:data:`QUANTITIES`, then :func:`evaluate`).

    Args:
        spec: the study. case: a case's coordinates (:meth:`SweepSpec.case`).
        backend: :class:`bgcrane.offshore.vessel_rollout.VesselRollout`'s.

    Returns:
        dict: every key of :data:`QUANTITIES` (floats), ``margin_<quantity>`` per criterion,
        ``workable`` (1.0 or 0.0), ``governing`` (the index of the criterion with the least
        normalised margin), ``seed``; and ``wall_s``, ``compile_s`` (this process's clock:
        the only values that differ between runs).

    Raises:
        InputError, NumericalError: a case the model cannot carry (a sea state beyond the RAO
            table, a diverging rollout: reported with the case's coordinates by the caller).
    """

    start = time.perf_counter()
    c, roll, _ = _rollout_for(spec, case, backend=backend)
    out = roll.run(
        c.q0,
        c.v0,
        dt_s=spec.dt_s,
        duration_s=spec.duration_s,
        stride=spec.stride,
        stats_from_s=spec.settle_s,
    )
    st = out["statistics"]
    res = {k: float(st[k]) for k in QUANTITIES if k in st}
    eq = c.system.equipment
    ratings = [cyl.max_force_n for cyl in eq.cylinders.values()]
    res["cylinder_force_ratio"] = max(
        st["boom_cylinder_force_max_n"] / ratings[0], st["jib_cylinder_force_max_n"] / ratings[1]
    )
    res["winch_limited_fraction"] = st["winch_limited_steps"] / out["counted_steps"]
    keep = out["t"] >= spec.settle_s
    t, q = out["t"][keep], out["q"][keep]
    dz = q[:, 5] - c.z_ref_m
    res["residual_heave_std_m"] = float(np.std(dz))
    res["residual_heave_max_m"] = float(np.max(np.abs(dz)))
    base = motion_states(c.system.vessel, t)
    tip = _sheave_root(c.system, q[:, :3])  # (m, 3) in the root frame
    world = base.position + np.einsum("tij,tj->ti", base.rotation, tip)
    res["tip_excursion_m"] = float(np.max(np.linalg.norm(world - world.mean(axis=0), axis=1)))
    for k in QUANTITIES:
        if k not in res:  # pragma: no cover - every quantity is computed above
            raise KeyError(k)
    res.update(evaluate(spec, res))
    res["seed"] = float(case_seed(spec.seed, case["hs_m"], case["tp_s"], case["heading_deg"]))
    res["wall_s"] = time.perf_counter() - start
    res["compile_s"] = float(roll.compile_seconds)
    return res


def _sheave_root(system, theta) -> np.ndarray:
    """The sheave in the crane's root frame [m], shape (m, 3), at joint angles (m, 3)."""

    h, l1, l2 = system._tip
    c, s = np.cos(theta), np.sin(theta)
    t23 = theta[:, 1] + theta[:, 2]
    pos, _ = tip_terms(h, l1, l2, c[:, 0], s[:, 0], c[:, 1], s[:, 1], np.cos(t23), np.sin(t23))
    return np.stack([np.broadcast_to(np.asarray(p, float), theta[:, 0].shape) for p in pos], 1)


def evaluate(spec: SweepSpec, values: dict) -> dict[str, float]:
    """Each criterion's margin (``margin_<quantity>``, in the quantity's unit, ≥ 0 passes),
    ``workable`` (1.0 when every criterion passes) and ``governing`` (the index of the
    criterion with the least :meth:`Criterion.normalised` margin: the one furthest beyond
    its limit or, in a workable case, the nearest to it; the first such in the spec's
    order)."""
    out: dict[str, float] = {}
    worst, governing = math.inf, 0
    for i, crit in enumerate(spec.criteria):
        value = float(values[crit.quantity])
        out[f"margin_{crit.quantity}"] = crit.margin(value)
        norm = crit.normalised(value)
        if norm < worst:
            worst, governing = norm, i
    out["workable"] = 1.0 if all(out[f"margin_{c.quantity}"] >= 0.0 for c in spec.criteria) else 0.0
    out["governing"] = float(governing)
    return out
