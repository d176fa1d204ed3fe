"""``validate sweep SPEC --view CASE``: one case's 3-D replay in the sweep's report, a bad
CASE refused in one line naming it (exit 2, nothing written)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

ROOT = Path(__file__).resolve().parents[1]

#: Two short cases: the sweep and the view's rerun take a few seconds.
TINY = """
[sweep]
name = "tiny"
duration_s = 20.0
dt_s = 0.001
settle_s = 5.0
stride = 10
seed = 3

[axes]
hs_m = [1.5, 3.0]
tp_s = [8.0]
heading_deg = [180.0]

[criteria]
sway_max_deg = { max = 5.0 }
"""


def _validate(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "validate.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


@pytest.mark.parametrize("case", ["x", "2", "-1", "1.5"])
def test_a_bad_case_is_one_line_exit_2_and_nothing_written(tmp_path, case):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY, encoding="utf-8")
    out = tmp_path / "out"
    proc = _validate("sweep", str(spec), "--out", str(out), "--scheduler", "inline", "--view", case)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "--view" in lines[0] and repr(case) in lines[0] and "0 to 1" in lines[0]
    assert not out.exists()


def test_the_view_of_a_case_is_in_the_report(tmp_path):
    from validate.report.view3d import MAX_ERROR_M, library
    from validate.sweep import run_sweep

    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY, encoding="utf-8")
    out = tmp_path / "out"
    run_sweep(spec, out=out, scheduler="inline", progress=False, view="1")
    page = (out / "report.html").read_text(encoding="utf-8")
    manifest = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert manifest["view"]["case"] == 1
    assert 'id="case-1-3d"' in page
    if library() is None:  # said in the section, not dropped
        assert "was not built" in page and "tools/build_viewer.sh" in page
        assert manifest["view"]["built"] is False
        return
    v = manifest["view"]
    assert 'class="view3d" id="case-1-view"' in page
    assert "no MuJoCo track" in page
    assert v["frames_full"] == 2001 and 2 < v["frames_kept"] < v["frames_full"]
    assert v["display_error_m"] <= MAX_ERROR_M
    assert page.count("BGCRANE_THREE") >= 1 and (out / "three.js-LICENSE.txt").is_file()
