"""Each engine range tests what can differ (issue 36): a test module that can reach an engine,
the CLI, the sweep stack, the FMI tools or the browser carries the ``engines`` marker and runs
in both ranges (the newest releases pyproject.toml allows and the oldest constraints pin); a
module of bgcrane alone (numpy, scipy, yourdfpy, numba) runs once, in the newest range, since
constraints/oldest.txt pins nothing it uses.

"Can reach" is decided from the source, never from a run: the module's imports, followed
through every module of the repository they import (function-level imports included), and
whether it starts the CLI in a subprocess."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: The packages constraints/oldest.txt pins or whose behaviour the engine ranges change: the
#: engines, the sweep stack, the FMI tools, and the browser driver.
ENGINE_PACKAGES = {
    "pinocchio", "mujoco", "dask", "distributed", "xarray", "zarr", "fmpy", "libcosimpy",
    "playwright",
}  # fmt: skip
#: A test that runs the CLI in a subprocess (``python -m validate.cli``, the ``validate``
#: script beside the interpreter, or a repository tool that does), or runs code its imports
#: do not show (``exec`` of the README's examples).
SUBPROCESS_CLI = re.compile(
    r"""["']-m["'],\s*["']validate|with_name\(["']validate["']\)|tools/(test|mutants)\.sh"""
    r"""|\bexec\(compile\("""
)


def _repo_module(name: str) -> Path | None:
    """The file of a repository module (bgcrane, validate, tests' helpers), or None."""
    top = name.split(".")[0]
    if top not in ("bgcrane", "validate", "tests"):
        return None
    base = ROOT.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


@functools.cache
def _imports(path: Path) -> frozenset[str]:
    """Every module a file imports, absolute dotted names (``from X import y`` gives X and
    X.y, which may be a module); each file parsed once per session."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    rel = path.relative_to(ROOT).with_suffix("")
    package = list(rel.parts[:-1])
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return frozenset(out)


def reaches_an_engine(path: Path) -> list[str]:
    """The chain of imports from a test module to an engine package, or [] if none."""
    seen: dict[Path, list[str]] = {path: [path.stem]}
    todo = [path]
    while todo:
        current = todo.pop()
        chain = seen[current]
        for name in sorted(_imports(current)):
            if name.split(".")[0] in ENGINE_PACKAGES:
                return [*chain, name]
            target = _repo_module(name)
            if target is not None and target not in seen:
                seen[target] = [*chain, name]
                todo.append(target)
    return []


def touches_an_engine(path: Path) -> str:
    """Why a test module belongs to both ranges ('' if it does not)."""
    chain = reaches_an_engine(path)
    if chain:
        return " -> ".join(chain)
    if SUBPROCESS_CLI.search(path.read_text(encoding="utf-8")):
        return "starts the CLI in a subprocess, or runs code its imports do not show"
    return ""


def _marked(path: Path) -> bool:
    """Whether the module carries ``pytestmark`` with the ``engines`` marker."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets
        ):
            return "mark.engines" in ast.unparse(node.value)
    return False


TEST_FILES = sorted(ROOT.glob("tests/test_*.py"))


@pytest.mark.parametrize("path", TEST_FILES, ids=lambda p: p.name)
def test_a_module_carries_the_engines_marker_exactly_when_it_can_reach_an_engine(path):
    why = touches_an_engine(path)
    if why:
        assert _marked(path), f"{path.name} reaches an engine ({why}): mark it engines"
    else:
        assert not _marked(path), f"{path.name} reaches no engine: it needs no second range"


def test_the_rule_sees_both_kinds():
    # The classification is not vacuous: the CLI's tests reach an engine (through the harness),
    # the MuJoCo facts directly, the README's examples by exec; the oil's tests do not.
    assert touches_an_engine(ROOT / "tests" / "test_cli.py").split(" -> ")[-1] in ENGINE_PACKAGES
    assert touches_an_engine(ROOT / "tests" / "test_engine_facts.py").endswith("mujoco")
    assert "do not show" in touches_an_engine(ROOT / "tests" / "test_readme.py")
    assert touches_an_engine(ROOT / "tests" / "test_hydraulic_kernel.py") == ""
    assert sum(bool(touches_an_engine(p)) for p in TEST_FILES) < len(TEST_FILES)
