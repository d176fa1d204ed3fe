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
    ds, out = sw["ds"], tmp_path / "reports" / "op"
    assert ds["workable"].shape == (3, 2, 2, 1, 1, 1, 2) and bool(ds["done"].all())
    assert (out / "results.zarr").is_dir()
    # The block runs the shipped example (examples/operability.toml) on a LocalCluster of 2,
    # the suite's one run of it (tests/test_sweep.py runs its own small specs): its grid...
    assert dict(ds.sizes) == {
        "hs_m": 3,
        "tp_s": 2,
        "heading_deg": 2,
        "payload_kg": 1,
        "wire_m": 1,
        "pose": 1,
        "ahc": 2,
        "joint": 3,
    }
    # ...the compensation is what makes the residual-heave criterion: off it fails
    # everywhere, on it holds the payload within centimetres in the calmest seas...
    off, on = ds["residual_heave_max_m"].sel(ahc=False), ds["residual_heave_max_m"].sel(ahc=True)
    assert float(on.max()) < float(off.min())
    # ...and its report, a polar figure per heading.
    html = (out / "report.html").read_text(encoding="utf-8")
    for deg in ("180", "135"):
        assert f"operability_heading_{deg}.png" in html
        assert (out / f"operability_heading_{deg}.png").exists()
    assert "Slowest cases" in html and "governing" in html
