"""Benchmarks of bgcrane against Pinocchio and MuJoCo (run: python -m benchmarks.run).

:mod:`benchmarks.run` is the command, its table and the goals; :mod:`benchmarks.generic`,
:mod:`benchmarks.jobs` and :mod:`benchmarks.offshore` the measurements beyond the crane's two
that the report shares (:mod:`validate.stages.performance`).
"""

from pathlib import Path

#: The repository's root: the benchmark's robot files (tests/data/robots) and the folder the
#: ``validate`` runs and the vessel's child process start in.
REPO = Path(__file__).resolve().parent.parent
