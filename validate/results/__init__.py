"""What a run produces and what it is judged against.

:mod:`.model_run` (a check's row, :class:`CheckResult`; everything one model measured,
:class:`ModelRun`; the run's options, :class:`RunOptions`), :mod:`.tolerances` (every bound,
with its derivation), :mod:`.document` (the JSON results, ``validate/results.schema.json``),
:mod:`.provenance` (versions, revision, command line), :mod:`.atomic` (a report folder or file
written whole or not at all, never over an earlier one unasked).
"""

from .model_run import CheckResult, ModelRun, RunOptions

__all__ = ["CheckResult", "ModelRun", "RunOptions"]
