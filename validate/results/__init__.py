"""What a run produces and what it is judged against.

:mod:`.model_run` (a check's row, :class:`CheckResult`; everything one model measured,
:class:`ModelRun`; the run's options, :class:`RunOptions`), :mod:`.tolerances` (every bound,
with its derivation), :mod:`.document` (the JSON results, ``validate/results.schema.json``),
:mod:`.provenance` (versions, revision, command line), :mod:`.atomic` (a report folder or file
written whole or not at all, never over an earlier one unasked).
"""

from __future__ import annotations

import importlib

__all__ = ["CheckResult", "ModelRun", "RunOptions"]


def __getattr__(name: str):
    # on first use: ``validate --help`` reads results.document, and model_run imports numpy
    if name in __all__:
        return getattr(importlib.import_module(f"{__name__}.model_run"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
