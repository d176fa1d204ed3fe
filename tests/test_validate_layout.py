"""No import circle in ``validate/`` (issue 42): every module of the harness, ``cli.py``,
``runner.py`` and ``sweep.py`` included, imports only modules that do not import it back,
not even through an import inside a function. Two circles had slipped through
``tests/test_layout.py``, which checks the parts' order but not ``cli`` and ``sweep``:
cli → runner → stages/performance → sweep → cli (the sweep's parser took ``cli._positive_int``)
and engines/mujoco_backend ↔ engines/probes (``check_cables``).

The graph and the cycle finder are ``tests/test_layout.py``'s; this file adds the edges of
``from package import module`` (which ``_imports`` records as the package only), and shows on
a planted import that the check fails. It also checks that ``validate/engines/`` holds the only
modules of the harness that import an engine or a co-simulation tool (mujoco, pinocchio, fmpy,
libcosimpy), at any level, again with planted imports in a copy."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

from . import test_layout as layout


def _modules(package: str) -> dict[str, Path]:
    """Dotted name → file, as ``layout._module_graph`` names them (a package by its folder)."""
    files = {}
    for path in (layout.ROOT / package).rglob("*.py"):
        rel = path.relative_to(layout.ROOT).with_suffix("")
        files[".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)] = path
    return files


def _submodule_imports(path: Path, modules: set[str]) -> set[str]:
    """The modules a file imports as ``from package import module`` (under ``if
    TYPE_CHECKING:`` left out, as in ``layout._imports``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    rel = path.relative_to(layout.ROOT).with_suffix("")
    package = list(rel.parts[:-1])
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and id(node) not in typing_only:
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.update(f"{name}.{a.name}" for a in node.names if f"{name}.{a.name}" in modules)
    return out


def validate_graph() -> dict[str, set[str]]:
    """Module of ``validate/`` → the modules of it it imports (at the top or in a function)."""
    graph = layout._module_graph("validate")
    files = _modules("validate")
    for name, path in files.items():
        init = path.name == "__init__.py"
        graph[name] |= {
            t
            for t in _submodule_imports(path, set(files))
            if t != name and not (init and t.startswith(name))
        }
    return graph


def test_every_module_of_the_harness_is_in_the_graph():
    """The graph holds every file (the commands too) and reads every kind of import: one in a
    function, ``from package import module``, and none under ``if TYPE_CHECKING:``."""
    graph = validate_graph()
    assert set(graph) == set(_modules("validate"))
    for top in ("validate.cli", "validate.runner", "validate.sweep", "validate.options"):
        assert top in graph
    # runner._performance imports the stage inside the function
    assert "validate.stages.performance" in graph["validate.runner"]
    # cli.main imports the sweep's command inside the function
    assert "validate.sweep" in graph["validate.cli"]
    # `from ..engines import mujoco_backend as mb`, inside a function
    assert "validate.engines.mujoco_backend" in graph["validate.stages.geometry"]
    # `if TYPE_CHECKING: from ..report.html import Section`: for the type checker only
    assert "validate.report.html" not in graph["validate.results.model_run"]


def test_validate_has_no_import_cycle():
    assert layout._cycles(validate_graph()) == []


def test_the_cycle_finder_finds_a_planted_circle():
    """On a small graph, and on the real one with one upward edge added (an engine importing
    the CLI, which imports the runner, the stages and so the engine)."""
    small = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert layout._cycles(small) == [["a", "b", "c"]]
    graph = validate_graph()
    graph["validate.engines.mujoco_backend"].add("validate.cli")
    (cycle,) = layout._cycles(graph)
    assert {"validate.engines.mujoco_backend", "validate.cli", "validate.runner"} <= set(cycle)


def test_a_planted_upward_import_in_a_copy_fails(tmp_path, monkeypatch):
    """A copy of ``validate/`` with one import inside a function of an engine module, up to the
    runner, has a circle; the same import only for the type checker has none."""
    shutil.copytree(
        layout.ROOT / "validate", tmp_path / "validate", ignore=shutil.ignore_patterns("*.pyc")
    )
    monkeypatch.setattr(layout, "ROOT", tmp_path)
    assert layout._cycles(validate_graph()) == []
    probes = tmp_path / "validate" / "engines" / "probes.py"
    text = probes.read_text(encoding="utf-8")
    probes.write_text(text + "\n\nif TYPE_CHECKING:\n    from .. import runner\n", encoding="utf-8")
    assert layout._cycles(validate_graph()) == []
    probes.write_text(
        text + "\n\ndef _planted():\n    from .. import runner\n\n    return runner\n",
        encoding="utf-8",
    )
    (cycle,) = layout._cycles(validate_graph())
    assert {"validate.engines.probes", "validate.runner"} <= set(cycle)


#: The engines and co-simulation tools only ``validate/engines/`` imports.
ENGINES = ("mujoco", "pinocchio", "fmpy", "libcosimpy")


def engine_imports() -> list[str]:
    """Each import of an engine by a module of ``validate/`` outside ``validate/engines/``, at
    any level (top, function, class; ``layout._imports`` walks the whole tree), as
    ``file:line imports name``."""
    bad = []
    root = layout.ROOT / "validate"
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] == "engines":
            continue
        for name, line in layout._imports(path):
            if name.split(".")[0] in ENGINES:
                bad.append(f"{path.relative_to(layout.ROOT)}:{line} imports {name}")
    return bad


def test_only_the_engines_import_an_engine():
    """``validate/engines/`` holds the only modules that import an engine (its docstring,
    ARCHITECTURE.md): a stage, the audit, the report or the runner asks an engines function."""
    assert engine_imports() == []


def test_a_planted_engine_import_in_a_copy_fails(tmp_path, monkeypatch):
    """In a copy of ``validate/``, an engine imported by a stage at the top, inside a function
    or in a class body is each caught; the same import in an engines module is not."""
    shutil.copytree(
        layout.ROOT / "validate", tmp_path / "validate", ignore=shutil.ignore_patterns("*.pyc")
    )
    monkeypatch.setattr(layout, "ROOT", tmp_path)
    assert engine_imports() == []
    stage = tmp_path / "validate" / "stages" / "geometry.py"
    text = stage.read_text(encoding="utf-8")
    for planted, name in (
        ("import mujoco\n", "mujoco"),
        ("def _planted():\n    import pinocchio as pin\n\n    return pin\n", "pinocchio"),
        ("class _Planted:\n    from fmpy.fmi2 import FMU2Slave\n", "fmpy.fmi2"),
        ("def _planted():\n    from libcosimpy.CosimExecution import CosimExecution\n",
         "libcosimpy.CosimExecution"),
    ):  # fmt: skip
        stage.write_text(text + "\n\n" + planted, encoding="utf-8")
        (found,) = engine_imports()
        assert found.startswith("validate/stages/geometry.py:") and found.endswith(name)
    stage.write_text(text, encoding="utf-8")
    probes = tmp_path / "validate" / "engines" / "probes.py"
    probes.write_text(
        probes.read_text(encoding="utf-8") + "\n\ndef _planted():\n    import fmpy\n",
        encoding="utf-8",
    )
    assert engine_imports() == []
