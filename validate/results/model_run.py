"""A model's results: each check's row, the run's options, and everything one model measured."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..report.html import Section

__all__ = ["CheckResult", "ModelRun", "RunOptions"]


@dataclass
class CheckResult:
    """One check: a measured error against a tolerance.

    Attributes:
        name: short identifier, e.g. ``'crane/M vs pinocchio'``.
        group: the report section (``'static'``, ``'closed_form'``, ``'property'``, ...).
        error: the measured error (relative unless ``unit`` says otherwise).
        tolerance: the bound.
        reason: why the bound has that size.
        passed: ``error <= tolerance`` (and the check ran).
        samples: per-sample errors, for the report's distributions, shape (samples,).
        note: a line of context (e.g. what failed).
    """

    name: str
    group: str
    error: float
    tolerance: float
    reason: str
    passed: bool
    samples: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    note: str = ""

    def as_dict(self) -> dict:
        """JSON-ready summary (no per-sample arrays)."""
        return {
            "name": self.name,
            "group": self.group,
            "error": float(self.error),
            "tolerance": float(self.tolerance),
            "passed": bool(self.passed),
            "reason": self.reason,
            "note": self.note,
        }


@dataclass
class RunOptions:
    """Options of one ``validate`` run.

    Attributes:
        samples: random states of the static cross-check.
        seed: seed of every random draw.
        duration_s: simulated time of each scenario [s] (None: each scenario's own, >= 10 s).
        dt_s: time step of the fixed-step comparisons [s].
        integrator: integrator of the native-vs-MuJoCo comparison ('rk4', 'euler').
        quiet: no progress on stderr.
        figures: draw figures (False for JSON-only runs).
        debug: let a stage's exception propagate instead of recording it.
        jobs: worker processes for the independent pieces (scenarios, audit); 1 runs all
            in this process. Results do not depend on it.
        sea: (Hs [m], Tp [s]) of an irregular sea for the crane's ``vessel_irregular``
            scenario, or None (the regular sea only).
        heading_deg: the irregular sea's heading relative to the ship [deg] (90: beam).
        rao: a CSV file of the vessel's RAOs for ``vessel_irregular``, or None (the MSS
            supply vessel's).
        stages: the stages to run (``--stages``), or None for every one.
        fmu_map: a checked :class:`validate.stages.fmu_map.FmuMap` (``--fmu``/``--map``): the
            ``fmu`` stage cross-checks that FMU; None: no such stage.
        derived_mjcf: URDF path → :func:`validate.engines.urdf_mujoco.derive`'s record (or ``from``
            and ``error`` when MuJoCo's import refused it), for the models without ``--mjcf``.
        derived_files: the derived files, copied into the report.
        refused_mjcf: URDF path → ``file`` and ``error``: the ``--mjcf`` MuJoCo refused for an
            inertia no body has (the inertia stage judges it; MuJoCo's stages do not run).
    """

    samples: int = 1000
    seed: int = 0
    duration_s: float | None = None
    dt_s: float = 1e-3
    integrator: str = "rk4"
    quiet: bool = False
    figures: bool = True
    debug: bool = False
    jobs: int = 1
    sea: tuple[float, float] | None = None
    heading_deg: float = 90.0
    rao: str | None = None
    #: The stages to run (names of :data:`validate.runner.STAGES`), or None: all of them.
    stages: tuple[str, ...] | None = None
    fmu_map: object | None = None
    derived_mjcf: dict = field(default_factory=dict)
    derived_files: list = field(default_factory=list)
    refused_mjcf: dict = field(default_factory=dict)


@dataclass
class ModelRun:
    """Everything measured on one model.

    Attributes:
        name: model name.
        urdf: the URDF file; mjcf: the MJCF file or None.
        checks: every check with its error and tolerance.
        sections: report sections (their figures are in the report folder).
        data: JSON-ready results per stage (``scenarios``, ``bond_graphs``, ...).
        failures: stages that could not finish: ``stage``, ``message``, and ``time_s``,
            ``state`` for numerical faults.
        timings_s: wall time of each stage [s] (kept apart from the deterministic results).
        shipped: a shipped model loaded by name (its scenarios, bond graphs and equipment
            apply); False for a user's own URDF, whatever its robot name.
    """

    name: str
    urdf: str
    mjcf: str | None
    shipped: bool = False
    checks: list[CheckResult] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    data: dict[str, object] = field(default_factory=dict)
    failures: list[dict] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Every check passed and every stage finished."""
        return not self.failures and all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        """The deterministic, JSON-ready results (no timings)."""
        out = {
            "name": self.name,
            "shipped": self.shipped,
            "urdf": self.urdf,
            "mjcf": self.mjcf,
            "passed": self.passed,
            "checks": [c.as_dict() for c in self.checks],
            "failures": self.failures,
        }
        out.update(self.data)
        return out
