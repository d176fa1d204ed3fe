"""The layout is the pipeline (ARCHITECTURE.md): each layer imports only the layers before it,
and no module is left importable at a path it left."""

from __future__ import annotations

import ast
import functools
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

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
            for alias in node.names:  # ``from bgcrane.crane import rollout``: the module too
                sub = ROOT.joinpath(*f"{name}.{alias.name}".split("."))
                if sub.with_suffix(".py").is_file() or (sub / "__init__.py").is_file():
                    out.append((f"{name}.{alias.name}", node.lineno))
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


#: bgcrane's floors from the ground up (ARCHITECTURE.md draws them top down): a module may
#: import its own folder and the floors below, never a floor above nor another folder of its
#: own floor.
FLOORS = (
    ("errors",),
    ("paths",),
    ("numerics",),
    ("io", "laws"),
    ("rigid",),
    ("bondgraph",),
    ("sea",),
    ("crane",),
    ("control",),
    ("hydraulics",),
    ("graphs",),
    ("scenarios",),
    ("offshore",),
)


def _room(module: str) -> str | None:
    """The floor's folder (or module) of a bgcrane module: ``bgcrane.crane.system`` → crane."""
    parts = module.split(".")
    return parts[1] if parts[0] == "bgcrane" and len(parts) > 1 else None


def _against_the_floors(edges: dict[str, set[str]]) -> list[str]:
    """Every import of ``edges`` (module → the modules it imports) that goes up a floor, to
    another folder of the same floor, or to the package's root."""
    floor = {room: i for i, rooms in enumerate(FLOORS) for room in rooms}
    bad = []
    for mod, targets in sorted(edges.items()):
        mine = _room(mod)
        for t in sorted(targets):
            if t == "bgcrane":
                bad.append(f"{mod} imports the package's root")
                continue
            theirs = _room(t)
            if theirs is None or theirs == mine:
                continue
            if theirs not in floor or mine not in floor:
                bad.append(f"{mod} -> {t}: {theirs if theirs not in floor else mine} on no floor")
            elif floor[theirs] >= floor[mine]:
                bad.append(f"{mod} imports {t}, on floor {floor[theirs]} (its own: {floor[mine]})")
    return bad


def _bgcrane_edges() -> dict[str, set[str]]:
    out = {}
    for path in sorted((ROOT / "bgcrane").rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        if rel.parts == ("bgcrane", "__init__"):
            continue  # the root re-exports the public names: it stands above every floor
        mod = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        out[mod] = {name for name, _ in _imports(path)}
    return out


def test_each_floor_imports_only_the_floors_below_it():
    """bgcrane's folders are its layers (issue 42): no import goes up, sideways or to the root,
    inside functions included; every folder and top-level module is on a floor."""
    rooms = {p.stem for p in (ROOT / "bgcrane").iterdir() if p.suffix == ".py" or p.is_dir()}
    rooms -= {"__init__", "__pycache__"}
    assert rooms == {r for f in FLOORS for r in f}
    edges = _bgcrane_edges()
    assert "bgcrane.numerics.codegen" in edges["bgcrane.rigid.kernel_source"]  # the graph is read
    assert _against_the_floors(edges) == []


def test_an_upward_or_sideways_import_is_caught():
    """The floor check on planted imports: up (the rigid core importing the crane), sideways
    (I/O importing a law), the root, and a legal one."""
    planted = {
        "bgcrane.rigid.model": {"bgcrane.crane.system"},
        "bgcrane.io.urdf": {"bgcrane.laws.wire"},
        "bgcrane.scenarios": {"bgcrane"},
        "bgcrane.crane.system": {"bgcrane.rigid.model", "bgcrane.crane.winch", "numpy"},
    }
    bad = _against_the_floors(planted)
    assert len(bad) == 3, bad
    assert any("bgcrane.rigid.model imports bgcrane.crane.system" in b for b in bad)
    edges = _bgcrane_edges()
    edges["bgcrane.numerics.spatial"] = {"bgcrane.offshore.operability"}
    assert len(_against_the_floors(edges)) == 1


def test_architecture_md_draws_the_floors():
    """ARCHITECTURE.md's drawing of bgcrane: the floors top down in the order of FLOORS, each
    folder with every module it holds."""
    text = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8")
    block = text.split("```text\nbgcrane/\n", 1)[1].split("validate/", 1)[0]
    rows, current = [], None
    for line in block.splitlines():
        head = line[:15].strip()
        if head:
            current = [r.strip("/") for r in head.split()]
            rows.append((current, line[15:]))
        elif current:
            rows[-1] = (current, rows[-1][1] + " " + line[15:])
    assert [tuple(r) for r, _ in rows] == list(reversed(FLOORS))
    for rooms, words in rows:
        for room in rooms:
            folder = ROOT / "bgcrane" / room
            if folder.is_dir():
                for module in folder.glob("*.py"):
                    if module.stem != "__init__":
                        assert re.search(rf"\b{module.stem}\b", words), (room, module.stem)


def test_causality_comes_before_the_equations():
    """graph → causality → equations: the causality assignment never imports the equations
    (it finds algebraic loops on the signal-flow graph the strokes define)."""
    names = [n for n, _ in _imports(ROOT / "bgcrane" / "bondgraph" / "causality.py")]
    assert "bgcrane.bondgraph.equations" not in names
    eq = [n for n, _ in _imports(ROOT / "bgcrane" / "bondgraph" / "equations.py")]
    assert "bgcrane.bondgraph.causality" in eq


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


#: A dotted path of the two packages as the code, the tests and the documents write it
#: (``validate.engines.probes``, ``bgcrane.Model``, ``python -m validate.cli``).
DOTTED = re.compile(r"(?<![\w./-])(bgcrane|validate)((?:\.[A-Za-z_]\w*)+)")


@functools.cache
def _defined_names(path: Path) -> frozenset[str]:
    """The names a module binds at its top level (defs, classes, assignments, imports); each
    module parsed once per session (the checks below ask about thousands of paths)."""
    names = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name))
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.If | ast.Try):
            names.update(_defined_names_of(node))
    if "__all__" in names:  # a lazy package (``__getattr__``) binds what ``__all__`` lists
        names.update(_all_names(path))
    return frozenset(names)


def _all_names(path: Path) -> set[str]:
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return set(ast.literal_eval(node.value))
    return set()


def _defined_names_of(node: ast.AST) -> set[str]:
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.FunctionDef | ast.ClassDef):
            out.add(n.name)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            out.add(n.id)
        elif isinstance(n, ast.alias):
            out.add((n.asname or n.name).split(".")[0])
    return out


def _resolves(top: str, rest: list[str]) -> bool:
    """``top.rest...`` names a module of the repository, or a name one of them binds."""
    return _resolves_path(top, tuple(rest))


@functools.cache
def _resolves_path(top: str, rest: tuple[str, ...]) -> bool:
    if top == "bgcrane" and rest[:1] == ("data",):
        return True  # the shipped models (package-dir: models/)
    folder = ROOT / top
    for i, part in enumerate(rest):
        if part.startswith("__"):
            return True  # a module's own attribute (``__file__``, ``__version__``)
        if (folder / part / "__init__.py").is_file():
            folder = folder / part
            continue
        if (folder / f"{part}.py").is_file():
            module = folder / f"{part}.py"
            after = rest[i + 1 : i + 2]
            return not after or after[0].startswith("__") or after[0] in _defined_names(module)
        return part in _defined_names(folder / "__init__.py")
    return True


@functools.cache
def _tracked_text_files() -> tuple[Path, ...]:
    listed = subprocess.run(
        ["git", "ls-files", "*.py", "*.md", "*.toml", "*.json", "*.sh", "*.txt", ".ci/*"],
        capture_output=True, text=True, cwd=ROOT, check=True,
    ).stdout.split()  # fmt: skip
    return tuple(ROOT / f for f in listed if (ROOT / f).is_file())


def test_every_dotted_path_names_a_module_or_a_name():
    """A module that moved leaves no shim (issue 42), so every ``bgcrane.…``/``validate.…``
    the code, tests and documents write must name a module or a name it binds: a path left
    behind by a move fails here, not in a user's import."""
    files = _tracked_text_files()
    assert any(p.name == "ARCHITECTURE.md" for p in files)
    bad = []
    for path in files:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for m in DOTTED.finditer(line):
                rest = m.group(2).lstrip(".").split(".")
                if not _resolves(m.group(1), rest):
                    bad.append(f"{path.relative_to(ROOT)}:{n}: {m.group(0)}")
    assert not bad, "\n".join(bad)


def test_a_dotted_path_to_a_moved_module_is_caught():
    """The check above sees a stale path (the flat layout's, gone with its shims)."""
    assert not _resolves("validate", ["mujoco_backend"])
    assert not _resolves("validate", ["engines", "nowhere", "x"])
    assert not _resolves("bgcrane", ["model", "NoSuchName"])
    assert _resolves("validate", ["engines", "probes", "probe_free_joint"])
    assert _resolves("bgcrane", ["Model"])


def test_the_readme_says_where_each_public_name_lives():
    """Every name of ``bgcrane.__all__`` is in the README's Public API table, with the module
    that defines it (issue 42: module paths move, the names stay)."""
    import inspect

    import bgcrane

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    table = text.split("and where each lives:", 1)[1].split("\n\n", 2)[1]
    rows = {}
    for line in table.splitlines()[2:]:
        names, module = line.strip("|").split("|")
        rows.update({n: module.strip(" `") for n in re.findall(r"`(\w+)`", names)})
    public = [n for n in bgcrane.__all__ if n != "__version__"]
    assert sorted(rows) == sorted(public)
    for name in public:
        obj = getattr(bgcrane, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__ == rows[name], name
        else:
            assert name in vars(importlib.import_module(rows[name])), name


def test_every_file_path_written_names_a_file():
    """As the dotted paths: a ``bgcrane/….py`` (or validate, tests, tools, benchmarks) path
    the code and documents write names a file that exists."""
    written = re.compile(r"(?<![\w/.-])((?:bgcrane|validate|tests|tools|benchmarks)/[\w/]+\.py)\b")
    bad = []
    for path in _tracked_text_files():
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for m in written.finditer(line):
                if not (ROOT / m.group(1)).is_file():
                    bad.append(f"{path.relative_to(ROOT)}:{n}: {m.group(1)}")
    assert not bad, "\n".join(bad)


def test_every_from_import_written_names_what_it_imports():
    """``from bgcrane.<module> import <name>`` as the documents and the code's strings write it (a
    child process's ``-c`` program, an example): each name is bound by that module."""
    written = re.compile(r"from ((?:bgcrane|validate)(?:\.\w+)*) import ([\w ,]+)")
    bad = []
    for path in _tracked_text_files():
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for m in written.finditer(line):
                top, *rest = m.group(1).split(".")
                for part in m.group(2).split(","):
                    name = part.split(" as ")[0].strip()
                    if name and name != "as" and not _resolves(top, [*rest, name]):
                        bad.append(f"{path.relative_to(ROOT)}:{n}: {m.group(1)}.{name}")
    assert not bad, "\n".join(bad)


def test_every_mutant_names_text_its_file_holds_once():
    """tools/mutants.py edits one place of one file per mutant: after a move, each mutant's
    file must exist and hold its text exactly once (else CI's mutation step fails late)."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import mutants
    finally:
        sys.path.remove(str(ROOT / "tools"))
    bad = [
        f"{m.id}: {m.path}"
        for m in mutants.MUTANTS
        if not (ROOT / m.path).is_file()
        or (ROOT / m.path).read_text(encoding="utf-8").count(m.old) != 1
    ]
    assert len(mutants.MUTANTS) > 50 and not bad, bad


#: No module of either package is longer than this (issue 42): a module over it has more than
#: one job (the largest left, 600-700 lines, are one algorithm or one report each).
MAX_MODULE_LINES = 700


def _package_modules() -> list[Path]:
    return sorted(p for pkg in ("bgcrane", "validate") for p in (ROOT / pkg).rglob("*.py"))


def test_no_module_is_longer_than_its_one_job():
    long = {
        str(p.relative_to(ROOT)): n
        for p in _package_modules()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert long == {}


#: The only imports allowed inside a function, by the top-level package imported, each with
#: its reason. Everything of bgcrane and validate is imported at the top of a module, except
#: by the command line's lazy start (LAZY_START).
DEFERRED_IMPORTS = {
    # Optional extras (pyproject.toml): a function that needs one imports it when called, so
    # bgcrane and validate import without them.
    "fmpy": "extra 'fmi'",
    "libcosimpy": "extra 'fmi'",
    "dask": "extra 'sweep'",
    "distributed": "extra 'sweep'",
    "xarray": "extra 'sweep'",
    "zarr": "extra 'sweep'",
    "wavespectra": "extra 'waves'",
    "collada": "extra 'meshes'",
    # Required, but slow to import and needed by few functions: kept off `import bgcrane`
    # (numpy only) and off `validate`'s start.
    "scipy": "the solvers and the run digest",
    "numba": "the JIT backend, chosen at run time",
    "matplotlib": "the figures and the bond-graph diagrams",
    "PIL": "the report's GIFs",
    "sympy": "the audit's LaTeX",
    "trimesh": "meshes for the inertia check",
    "yourdfpy": "the URDF reader's cross-check",
    "lxml": "XML schema checks",
    "mujoco": "the engine, for the stages that run it",
    "pinocchio": "the engine, for the stages that run it",
    "tqdm": "the progress line on a terminal",
}

#: Modules whose function-level imports of the harness are its lazy start: `validate --help`
#: and a subcommand import only what that subcommand runs
#: (test_the_command_line_starts_without_numpy).
LAZY_START = {"validate/cli.py", "validate/audit/cli.py"}


def _function_level_imports(path: Path, root: Path) -> list[tuple[str, int]]:
    """(top-level package, line) of every import inside a function of a module; relative
    imports as the package they name (``validate``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Import):
                out.extend((a.name.split(".")[0], node.lineno) for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                top = path.relative_to(root).parts[0] if node.level else node.module.split(".")[0]
                out.append((top, node.lineno))
    return out


def _deferred_against_the_rule(paths: list[Path], root: Path = ROOT) -> list[str]:
    bad = []
    for path in paths:
        rel = path.relative_to(root).as_posix()
        for top, line in _function_level_imports(path, root):
            if top in DEFERRED_IMPORTS:
                continue
            if rel in LAZY_START:
                continue
            bad.append(f"{rel}:{line} imports {top} inside a function")
    return bad


def test_imports_are_at_the_top_but_for_the_listed_ones():
    assert _deferred_against_the_rule(_package_modules()) == []


def test_an_import_inside_a_function_is_caught(tmp_path):
    """Imports planted in a function: of the module's own package (relative and absolute) and
    of numpy are caught; of an optional extra is not; the CLI's lazy start may import all."""
    planted, cli = Path("bgcrane", "crane", "planted.py"), Path("validate", "cli.py")
    for rel in (planted, cli):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(
            "def f():\n    from bgcrane.crane import system\n    from . import x\n"
            "    import numpy\n    import fmpy\n"
        )
    found = _deferred_against_the_rule([tmp_path / planted, tmp_path / cli], tmp_path)
    assert found == [
        f"{planted.as_posix()}:{line} imports {top} inside a function"
        for line, top in ((2, "bgcrane"), (3, "bgcrane"), (4, "numpy"))
    ]
