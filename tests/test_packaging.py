"""What a wheel carries (issue 37): every package of the repository and every shipped file of
models/ are named by pyproject.toml, and bgcrane finds its files through one function. The
wheel itself is built, installed into a fresh environment and run from another directory by
tools/wheel.sh, a step of CI (.ci/run)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import bgcrane
from bgcrane.paths import data_dir, data_path

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]


def _tracked(folder: str) -> set[str]:
    out = subprocess.run(
        ["git", "ls-files", "-z", "--", folder], cwd=ROOT, capture_output=True, check=True
    ).stdout.decode()
    return {p for p in out.split("\0") if p}


def test_every_package_is_listed():
    """Each folder of bgcrane/ and validate/ with an __init__.py is in ``packages`` (a new
    subpackage left out would be missing from the wheel only), and bgcrane.data is models/."""
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("bgcrane", "validate")
        for p in (ROOT / top).rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found | {"bgcrane.data"} == set(SETUPTOOLS["packages"])
    assert SETUPTOOLS["package-dir"] == {"bgcrane.data": "models"}
    assert (ROOT / "models" / "__init__.py").is_file()


def test_package_data_covers_every_shipped_file():
    """The package-data patterns of bgcrane.data match every file git tracks in models/
    (but its __init__.py, a module), so the wheel holds what the repository ships."""
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["bgcrane.data"]
    models = ROOT / "models"
    matched = {
        f.relative_to(ROOT).as_posix() for pat in patterns for f in models.glob(pat) if f.is_file()
    }
    shipped = _tracked("models") - {"models/__init__.py"}
    assert shipped, "git lists no file in models/"
    assert shipped <= matched, sorted(shipped - matched)
    assert "validate/results.schema.json" in _tracked("validate")
    assert PYPROJECT["tool"]["setuptools"]["package-data"]["validate"] == ["results.schema.json"]


def test_the_viewer_is_package_data():
    """The 3-D viewer's script and, when built, the three.js bundle beside it are package data
    of validate.report: a wheel built after tools/build_viewer.sh holds the view (tools/wheel.sh
    builds it first and checks the installed wheel finds it)."""
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["validate.report"]
    report = ROOT / "validate" / "report"
    matched = {f.relative_to(report).as_posix() for pat in patterns for f in report.glob(pat)}
    assert "viewer/view3d.js" in matched
    assert "validate/report/viewer/view3d.js" in _tracked("validate/report/viewer")
    dist = report / "viewer" / "dist"
    for name in ("three.bundle.min.js", "LICENSE", "VERSION"):
        if (dist / name).is_file():
            assert f"viewer/dist/{name}" in matched


def test_the_data_is_found_through_one_function():
    """bgcrane.paths.data_dir is the shipped folder (models/ here, an editable install), and each
    reader of a shipped file asks it: no module computes the folder from its own path."""
    assert data_dir() == bgcrane.MODELS_DIR == ROOT / "models"
    assert data_path("urdf", "crane.urdf") == bgcrane.model_path("crane")
    offenders = [
        str(p.relative_to(ROOT))
        for top in ("bgcrane", "validate")
        for p in (ROOT / top).rglob("*.py")
        if '/ "models"' in p.read_text(encoding="utf-8")
        and p.relative_to(ROOT).as_posix() != "bgcrane/paths.py"
    ]
    assert offenders == []


def test_a_checkout_on_the_path_finds_its_models(tmp_path):
    """Without an install (the repository on PYTHONPATH, as the mutation check runs a copy),
    the same function finds models/ beside bgcrane/."""
    code = (
        "import sys; sys.meta_path[:] = [f for f in sys.meta_path "
        "if 'editable' not in type(f).__module__]; "
        "from bgcrane.paths import data_dir; print(data_dir())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert Path(out) == ROOT / "models"
