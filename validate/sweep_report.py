"""The parts of a sweep's report that run the model again: one case's interactive 3-D replay
(:func:`case_view`, ``validate sweep --view CASE``). The report itself (the operability
diagrams, the margins, the slowest cases) is :func:`validate.report.sweep.write_report`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.offshore.operability import _rollout_for

from .report.html import Section
from .report.view3d import LICENSE_FILE, license_text
from .stages.vessel import vessel_scene_view

__all__ = ["case_view"]


def case_view(spec, index: int, out: Path):
    """The 3-D replay of one case of the study, as a report section: the case run again in
    this process with its kept states (every ``stride``-th), native only (a sweep runs no
    MuJoCo), on the moving deck (:func:`validate.stages.vessel.vessel_scene_view`).

    Returns:
        the section and the view's numbers (frames, display error, bytes; None when the
        viewer library is not built: the section says so).
    """

    case = spec.case(index)
    c, roll, _ = _rollout_for(spec, case)
    run = roll.run(c.q0, c.v0, dt_s=spec.dt_s, duration_s=spec.duration_s, stride=spec.stride)
    where = ", ".join(f"{k} {v}" for k, v in case.items())
    blocks, info = vessel_scene_view(
        "crane",
        c.system.vessel,
        np.asarray(run["t"]),
        {"native": np.asarray(run["q"])},
        f"case-{index}-view",
        what=f"case {index} ({where})",
    )
    if info is not None:
        (out / LICENSE_FILE).write_text(license_text(), encoding="utf-8")
        info = {k: v for k, v in info.items() if k != "id"}
    return Section(f"case-{index}-3d", f"Case {index} in 3-D (interactive)", blocks), info
