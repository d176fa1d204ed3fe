"""The README's Python example runs as written and its shapes are the ones it claims."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_api_example_runs(tmp_path, monkeypatch):
    """Every ```python block of the README executes, and the printed shapes hold. They run
    in a scratch folder (with the repository's examples/ linked in), so that what they write
    (the sweep's reports/op) never lands in the working tree."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "the README has no Python example"
    (tmp_path / "examples").symlink_to(README.parent / "examples")
    monkeypatch.chdir(tmp_path)
    spaces = []
    for code in blocks:
        namespace: dict = {}
        exec(compile(code, "README.md", "exec"), namespace)
        spaces.append(namespace)
    (ns,) = [n for n in spaces if "M" in n and "dM" in n]  # the Public API block
    assert ns["M"].shape == (3, 3) and ns["C"].shape == (3, 3) and ns["g"].shape == (3,)
    assert ns["J"].shape == (6, 3) and ns["dM"].shape == (3, 3, 3)
    assert ns["m"].mass_matrix(ns["Q"]).shape == (1000, 3, 3)
    assert ns["m"].joint_names == ("slew", "luff", "knuckle")
    (sw,) = [n for n in spaces if "open_results" in n]  # the sweep block
    assert sw["ds"]["workable"].shape == (3, 2, 2, 1, 1, 1, 2) and bool(sw["ds"]["done"].all())
    assert (tmp_path / "reports" / "op" / "results.zarr").is_dir()
