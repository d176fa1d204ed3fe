"""The report's 3-D replay draws in a real headless browser from file://, its slider moves
the scene, and the native and MuJoCo bodies are drawn where the data puts them."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from validate.engines.mujoco_backend import load_model
from validate.engines.mujoco_scene import body_poses, scene_model
from validate.report.html import Section, render_html
from validate.report.view3d import (
    LICENSE_FILE,
    MAX_ERROR_M,
    ViewTrack,
    display_frames,
    license_text,
    marker_points,
    view_block,
)

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: The payload's index among the crane MJCF's bodies (world, pedestal, column, boom, jib).
PAYLOAD = 5
#: view3d.js's background colour (0xf4f6f8).
BACKGROUND = np.array([244, 246, 248])
#: Between the channel spread (max - min) of the solid purple payload as lit (seen 47-62)
#: and of its ghost over the background (seen about 20).
SOLID_SPREAD = 35
#: Slew offset of the "MuJoCo" track [rad]: the ghost stands visibly apart from the solid.
OFFSET_RAD = 0.3


def _tracks():
    """A crane slewing 1.5 rad in 4 s, the payload under the tip, and a copy slewed ahead."""
    m = load_model("crane")
    t = np.linspace(0.0, 4.0, 4001)
    s = 1.5 * t / 4.0
    tracks = []
    for name, offset in (("native", 0.0), ("MuJoCo", OFFSET_RAD)):
        qpos = np.zeros((len(t), m.nq))
        qpos[:, 0], qpos[:, 1], qpos[:, 2] = s + offset, 0.6, -0.6
        r = 19.904  # the payload's radius from the slew axis at home [m]
        qpos[:, 3], qpos[:, 4], qpos[:, 5] = r * np.cos(s + offset), r * np.sin(s + offset), -1.27
        qpos[:, 6] = 1.0
        tracks.append(ViewTrack(name, *body_poses(m, qpos)))
    return m, t, tracks


def test_decimation_meets_its_bound():
    """The kept frames, interpolated as the viewer does, stay within the stated error."""
    m, t, tracks = _tracks()
    idx, err = display_frames(t, tracks, marker_points(scene_model(m)))
    assert err <= MAX_ERROR_M
    assert 2 < len(idx) < len(t) / 10
    assert idx[0] == 0 and idx[-1] == len(t) - 1


@pytest.mark.browser
def test_view_draws_and_moves_in_chromium(tmp_path, viewer_page):
    """From file://: the canvas draws, moving the slider changes its pixels, and at two
    instants each track's payload is drawn, in its own colour, where the data puts it."""
    m, t, tracks = _tracks()
    block, info = view_block("view-test", scene_model(m), t, tracks)
    page_html = render_html(title="3-D view", passed=True, subtitle="", sections=[
        Section("view", "3-D", [block])])  # fmt: skip
    (tmp_path / "index.html").write_text(page_html, encoding="utf-8")
    (tmp_path / LICENSE_FILE).write_text(license_text(), encoding="utf-8")
    shots = {}
    with viewer_page(tmp_path / "index.html", viewport={"width": 1100, "height": 900}) as b:
        page = b.page
        page.wait_for_selector('.view3d[data-ready="1"]', timeout=30_000)
        canvas = page.locator(".view3d canvas")
        for label, value in (("start", "0"), ("late", "900")):
            page.locator(".v3d-time").fill(value)  # an 'input' event, as a drag gives
            path = tmp_path / f"view_{label}.png"  # kept: the test's artefacts
            canvas.screenshot(path=str(path))
            where = page.evaluate(
                "[0, 1].map(k => document.querySelector('.view3d')"
                f".bgcraneView.project(k, {PAYLOAD}))"
            )
            shots[label] = (np.asarray(Image.open(path).convert("RGB"), dtype=float), where)
    assert not b.errors, b.errors
    assert not b.failed, b.failed
    before, after = shots["start"][0], shots["late"][0]
    changed = np.mean(np.abs(before - after).sum(axis=-1) > 30)
    assert changed > 0.005, f"only {changed:.2%} of the pixels changed"
    for label, (img, where) in shots.items():
        for k, (x, y) in enumerate(where):  # CSS pixels = the screenshot's (device ratio 1)
            px = img[round(y), round(x)]
            spread = px.max() - px.min()  # saturation: the ghost is paler
            assert px[2] == px.max() and px[0] > px[1], (label, k, px)  # purple, shaded
            assert np.abs(px - BACKGROUND).sum() > 30, (label, k, px)
            if k == 0:  # the solid payload
                assert spread > SOLID_SPREAD, (label, k, px)
            else:  # the ghost (opacity 0.3) over the background
                assert spread < SOLID_SPREAD, (label, k, px)
    assert info["frames_kept"] < len(t)
