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
:mod:`validate.sweep` (operability studies on Dask) are pipelines of their own on the same parts.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys

__all__ = ["MOVED", "__version__"]

__version__ = "0.1.0"

#: The flat layout's module paths (before the packages) and where each module lives now. The
#: old paths keep working and name the very same module object, so that code written against
#: them (an import, a monkeypatch, a pickled function) reaches the code that runs.
MOVED: dict[str, str] = {
    "validate.pinocchio_backend": "validate.engines.pinocchio_backend",
    "validate.mujoco_backend": "validate.engines.mujoco_backend",
    "validate.vessel_backend": "validate.engines.vessel_backend",
    "validate.urdf_mujoco": "validate.engines.urdf_mujoco",
    "validate.engine_probes": "validate.engines.probes",
    "validate.cosim": "validate.engines.cosim",
    "validate.fmu_export": "validate.engines.fmu_export",
    "validate.fmu_sandbox": "validate.engines.fmu_sandbox",
    "validate.static_check": "validate.stages.static_check",
    "validate.geometry_stage": "validate.stages.geometry",
    "validate.rollouts": "validate.stages.rollouts",
    "validate.diagnosis": "validate.stages.diagnosis",
    "validate.rollout_stage": "validate.stages.rollout",
    "validate.wire_laws": "validate.stages.wire_laws",
    "validate.speed_accuracy": "validate.stages.speed_accuracy",
    "validate.bond_graph_runs": "validate.stages.bond_graphs",
    "validate.floating_stage": "validate.stages.floating",
    "validate.vessel_stage": "validate.stages.vessel",
    "validate.ahc_stage": "validate.stages.ahc",
    "validate.hydraulic_checks": "validate.stages.hydraulic_checks",
    "validate.hydraulic_stage": "validate.stages.hydraulics",
    "validate.fmu_import": "validate.stages.fmu_import",
    "validate.performance": "validate.stages.performance",
    "validate.tolerances": "validate.results.tolerances",
    "validate.provenance": "validate.results.provenance",
    "validate.atomic": "validate.results.atomic",
    "validate.report_builder": "validate.report.builder",
    "validate.figures": "validate.report.figures",
    "validate.animation": "validate.report.animation",
    "validate.sweep_report": "validate.report.sweep",
    "validate.audit_section": "validate.audit.section",
    "validate.formula_file": "validate.audit.formula_file",
    "validate.latex_formula": "validate.audit.latex",
}


class _MovedModules:
    """Import a path of :data:`MOVED` as the module it names now (no copy, no second load): a
    meta path finder and its loader (duck-typed: importlib.abc costs ``validate --help`` 18 ms)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec):
        module = importlib.import_module(MOVED[spec.name])
        spec.loader_state = module.__spec__
        return module

    def get_code(self, fullname):
        # ``python -m OLD_PATH`` runs the module's own code as __main__
        import importlib.util

        return importlib.util.find_spec(MOVED[fullname]).loader.get_code(MOVED[fullname])

    def exec_module(self, module):
        # the import system stamped the old path's spec on the module: give it back its own
        module.__spec__ = module.__spec__.loader_state


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())
