"""validate: the harness that checks bgcrane against Pinocchio and MuJoCo and writes reports.

The pipeline of one ``validate --model crane`` run (``ARCHITECTURE.md``):

* :mod:`validate.engines`: what the trusted engines compute (Pinocchio, MuJoCo, and the
  co-simulation tools fmpy and libcosim); the only modules that import them;
* :mod:`validate.stages`: one module per kind of check, each comparing bgcrane with an engine
  (or a physics reference) and returning :class:`~validate.results.CheckResult` rows;
* :mod:`validate.results`: the rows, a model's run, the tolerances, the JSON document and its
  provenance, written whole or not at all;
* :mod:`validate.report`: the figures, the HTML and the report folder;
* :mod:`validate.runner` runs a model's stages; :mod:`validate.cli` is the command.

:mod:`validate.audit` (the seed's printed formulas and your own formula files) and
:mod:`validate.sweep` (operability studies on Dask; its spec's checks :mod:`validate.sweep_spec`,
its store :mod:`validate.sweep_store`, a case's 3-D view :mod:`validate.sweep_report`) are
pipelines of their own on the same parts.
"""

from __future__ import annotations

__all__ = ["__version__"]

__version__ = "0.1.0"
