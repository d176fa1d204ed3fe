"""The layout is the pipeline (ARCHITECTURE.md): each layer imports only the layers before it,
and the flat layout's module paths still name the modules they named."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import validate

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parent.parent

#: What each part of the harness may import of the harness (besides itself). ``engines`` comes
#: first and imports none of it; a report never imports a stage; the audit and the sweep are
#: pipelines of their own on engines, results and report.
MAY_IMPORT = {
    "engines": set(),
    "results": set(),
    "stages": {"engines", "results", "report", "sweep"},
    "report": {"results", "audit"},
    "audit": {"engines", "results", "report", "validate"},
}


def _imports(path: Path) -> list[tuple[str, int]]:
    """The harness modules a file imports (absolute dotted names), with their line; imports
    only for type checkers (under ``if TYPE_CHECKING:``) left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    rel = path.relative_to(ROOT).with_suffix("")
    package = list(rel.parts[:-1])  # a module's package, or an __init__'s own
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((name, node.lineno))
        elif isinstance(node, ast.Import):
            out.extend((a.name, node.lineno) for a in node.names)
    return out


def _part(dotted: str) -> str | None:
    parts = dotted.split(".")
    if parts[0] != "validate":
        return None
    return parts[1] if len(parts) > 1 else "validate"


@pytest.mark.parametrize("part", sorted(MAY_IMPORT))
def test_each_part_imports_only_the_parts_before_it(part):
    bad = []
    for path in sorted((ROOT / "validate" / part).rglob("*.py")):
        for name, line in _imports(path):
            other = _part(name)
            if other is not None and other != part and other not in MAY_IMPORT[part]:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not bad, "\n".join(bad)


def test_bgcrane_never_imports_the_harness_or_an_engine():
    bad = []
    for path in sorted((ROOT / "bgcrane").rglob("*.py")):
        for name, line in _imports(path):
            top = name.split(".")[0]
            if top in {"validate", "pinocchio", "mujoco", "fmpy", "libcosimpy", "dask"}:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not bad, "\n".join(bad)


def _module_graph(package: str) -> dict[str, set[str]]:
    """Module → the package's modules it imports (function-level imports included; a package's
    ``__init__`` re-exporting its own modules left out)."""
    files = {}
    for path in (ROOT / package).rglob("*.py"):
        rel = path.relative_to(ROOT).with_suffix("")
        files[".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)] = path
    graph = {}
    for name, path in files.items():
        targets = set()
        for imported, _ in _imports(path):
            targets.add(imported)
        init = path.name == "__init__.py"
        graph[name] = {
            t for t in targets if t in files and t != name and not (init and t.startswith(name))
        }
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected parts of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while part[-1:] != [v]:
                part.append(stack.pop())
            if len(part) > 1:
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_bgcrane_has_no_import_cycle():
    """No import of bgcrane runs back up, not even one inside a function (the bond graph's
    causality and equations, the kernels and the floating base imported each other)."""
    graph = _module_graph("bgcrane")
    assert "bgcrane.bondgraph.core" in graph["bgcrane.bondgraph.equations"]  # the graph is read
    assert _cycles(graph) == []


def _documented_order() -> list[list[list[str]]]:
    """ARCHITECTURE.md's order of bgcrane's modules: per chain (the package, bondgraph/), its
    groups in order."""
    text = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")
    block = text.split("```text\n", 1)[1].split("```", 1)[0]
    main, bond = block.split("validate/", 1)[0].replace("bgcrane/", "", 1).split("bondgraph/:")

    def groups(chain: str, prefix: str) -> list[list[str]]:
        chain = re.sub(r"\([^)]*\)", "", chain)
        return [[prefix + n.strip() for n in g.split(",") if n.strip()] for g in chain.split("→")]

    return [groups(main, "bgcrane."), groups(bond, "bgcrane.bondgraph.")]


def test_architecture_md_gives_bgcranes_import_order():
    """Every bgcrane module is in ARCHITECTURE.md's order, and imports only modules of earlier
    groups of its chain."""
    graph = _module_graph("bgcrane")
    chains = _documented_order()
    rank = {m: (c, i) for c, chain in enumerate(chains) for i, g in enumerate(chain) for m in g}
    modules = {m for m in graph if not (ROOT / m.replace(".", "/")).is_dir()}
    assert modules == set(rank), (modules - set(rank), set(rank) - modules)
    bad = [
        f"{m} imports {d}"
        for m in modules
        for d in graph[m]
        if d in rank and rank[d][0] == rank[m][0] and rank[d][1] >= rank[m][1]
    ]
    assert not bad, bad


def test_causality_comes_before_the_equations():
    """graph → causality → equations: the causality assignment never imports the equations
    (it finds algebraic loops on the signal-flow graph the strokes define)."""
    names = [n for n, _ in _imports(ROOT / "bgcrane" / "bondgraph" / "causality.py")]
    assert "bgcrane.bondgraph.equations" not in names
    eq = [n for n, _ in _imports(ROOT / "bgcrane" / "bondgraph" / "equations.py")]
    assert "bgcrane.bondgraph.causality" in eq


def test_the_flat_layouts_paths_name_the_same_modules():
    """``validate.mujoco_backend`` is ``validate.engines.mujoco_backend`` (the object itself,
    so that a monkeypatch through the old path reaches the code that runs), keeping its own
    name and spec; no module file is left at an old path."""
    assert len(validate.MOVED) == len(set(validate.MOVED.values()))
    for old, new in validate.MOVED.items():
        module = importlib.import_module(old)
        assert module is importlib.import_module(new)
        assert module.__name__ == new and module.__spec__.name == new
        assert not (ROOT / (old.replace(".", "/") + ".py")).exists(), old
    flat = sorted(p.name for p in (ROOT / "validate").glob("*.py"))
    assert flat == ["__init__.py", "cli.py", "runner.py", "sweep.py"]


def test_an_old_path_runs_as_a_script():
    """``python -m validate.fmu_sandbox`` still runs the sandbox (here: its usage error)."""
    proc = subprocess.run(
        [sys.executable, "-m", "validate.fmu_sandbox"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    new = subprocess.run(
        [sys.executable, "-m", "validate.engines.fmu_sandbox"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == new.returncode != 0
    assert "No module named" not in proc.stderr
    assert proc.stderr.splitlines()[-1:] == new.stderr.splitlines()[-1:]


def test_the_command_line_starts_without_numpy():
    """``validate --help`` stays fast: importing the CLI imports neither numpy nor an engine
    (the move to packages had it importing numpy through validate.results: 89 ms against 22)."""
    code = (
        "import sys, validate.cli; "
        "print(sorted(m for m in ('numpy', 'mujoco', 'pinocchio') if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
