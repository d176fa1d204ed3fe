"""The FMI cross-check's reference files beside the crane's FMU (``validate export-fmu``):
the native compiled rollout's outputs, the inputs (the hold controller's efforts at the lift's
start, held) and the run's options, each written whole."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from bgcrane.control.lift import LIFT_START, HoldController
from bgcrane.crane.rollout import CraneRollout
from bgcrane.crane.system import CraneSystem
from bgcrane.errors import ReportError

from .fmu_variables import _STATE, FMU_MODEL, VARIABLES

__all__ = ["REFERENCE_S", "reference_paths", "write_reference"]

#: Length of the reference results written beside the FMU [s].
REFERENCE_S = 10.0


def reference_paths(fmu_path) -> list[Path]:
    """The reference files :func:`write_reference` writes beside an FMU."""
    folder = Path(fmu_path).parent
    return [folder / f"{FMU_MODEL}{suffix}" for suffix in ("_ref.csv", "_in.csv", "_ref.opt")]


def write_reference(fmu_path, system=None, *, force: bool = False) -> list[Path]:
    """The FMI cross-check's reference files beside the FMU, from the native compiled rollout
    (not from the FMU): ``<id>_ref.csv`` (time and every output), ``<id>_ref.opt`` (start,
    stop, step, tolerance) and ``<id>_in.csv`` (the inputs: the hold controller's efforts at
    the start, held), :data:`REFERENCE_S` from the parameters' start values.

    Returns:
        the three paths (written whole: each to a temporary name, then renamed).

    Raises:
        ReportError: one of them exists and ``force`` is not set.
    """
    for path in reference_paths(fmu_path):
        if path.exists() and not force:
            raise ReportError(f"{path} exists; pass --force to replace it")
    system = system or CraneSystem(wire_semantics="physical")
    q0, v0 = system.hanging_state(LIFT_START)
    u = HoldController()(0.0, q0, v0)
    dt = 1e-3
    steps = round(REFERENCE_S / dt)
    run = CraneRollout(system).rollout(q0, v0, dt_s=dt, duration_s=steps * dt, u=u)
    q, v = run["q"][0], run["v"][0]
    t = np.arange(steps + 1) * dt
    wire = system.wire_series(q, v)
    cols = {f"q.{n}": q[:, i] for i, n in enumerate(_STATE)}
    cols.update({f"v.{n}": v[:, i] for i, n in enumerate(_STATE)})
    tips = np.array([system.tip(x[:3])[0] for x in q])
    arms = np.array([np.diag(system.transformer(x[:3])) for x in q])
    cols.update(
        wire_tension=wire["tension"], tip_x=tips[:, 0], tip_y=tips[:, 1], tip_z=tips[:, 2],
        slew_rate=v[:, 0] * arms[:, 0], boom_cylinder_rate=v[:, 1] * arms[:, 1],
        jib_cylinder_rate=v[:, 2] * arms[:, 2],
    )  # fmt: skip
    outputs = [name for name, causality, *_ in VARIABLES if causality == "output"]
    ref, inp, opt = reference_paths(fmu_path)
    files = {
        ref: _csv(["time", *outputs], [t, *(cols[o] for o in outputs)]),
        inp: _csv(
            ["time", "slew_torque", "boom_cylinder_force", "jib_cylinder_force"],
            [np.array([0.0, REFERENCE_S]), *(np.full(2, x) for x in u)],
        ),
        opt: (
            f"StartTime,    0.0\nStopTime,     {REFERENCE_S!r}\nStepSize,     {dt!r}\n"
            "RelTol,       1e-12\n"
        ),
    }
    for path, text in files.items():
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    return list(files)


def _csv(names: list[str], columns: list) -> str:
    rows = [",".join(f'"{n}"' for n in names)]
    rows += [",".join(repr(float(c[i])) for c in columns) for i in range(len(columns[0]))]
    return "\n".join(rows) + "\n"
