"""The report's 3-D views of the three scenarios that have one (the crane lift, the hydraulic
lift, the crane on the vessel), in one page from file:// in headless Chromium: the library is
inlined once, each view draws, its slider changes the pixels, and at two instants each track's
payload is drawn where the full data puts it. Without WebGL a view shows its figure and one
line why; without the library the section says so. Screenshots are kept in the test's
temporary folder."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest
from PIL import Image

from validate.report.html import Figure, render_html
from validate.report.view3d import MAX_ERROR_M, library

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

#: The payload's index among the crane MJCF's bodies (world, pedestal, column, boom, jib).
PAYLOAD = 5
#: A channel sum difference that a drawn body makes and anti-aliasing or lighting noise not.
VISIBLE = 30
#: The slider's two instants (of 1000).
INSTANTS = ("0", "700")


def _views(tmp_path):
    """The three views' sections, as the stages make them, and each view's full-data poses."""
    from bgcrane.scenarios import get_scenario
    from validate.engines.mujoco_backend import load_model
    from validate.engines.mujoco_scene import body_poses
    from validate.stages.scenario_runs import compare
    from validate.stages.trajectories import scenario_view
    from validate.stages.vessel import vessel_poses, vessel_view
    from validate.stages.vessel_runs import vessel_compare

    Image.new("RGB", (40, 30), (200, 0, 0)).save(tmp_path / "fallback.png")
    fallback = Figure("fallback.png", "the stand-in figure")
    run = types.SimpleNamespace(name="crane", mjcf="crane", data={}, sections=[])
    m = load_model("crane")
    sections, poses = [], {}
    for name in ("crane_lift", "crane_hydraulic_lift"):
        res = compare(get_scenario(name), method="rk4", dt=1e-3)
        sections.append(scenario_view(run, name, res, fallback, tmp_path))
        q = {k: np.hstack([res[k].q, np.tile([1.0, 0, 0, 0], (len(res[k].q), 1))])
             for k in ("native", "mujoco")}  # fmt: skip
        poses[name] = (res["native"].t_s, [body_poses(m, q[k])[0] for k in q])
    s = dataclasses.replace(get_scenario("vessel_regular"), duration_s=2.0)
    res = vessel_compare(s, dt=1e-3)
    sections.append(vessel_view(run, s, res, fallback, tmp_path))
    t = res["native"].t_s
    poses["vessel_regular"] = (
        t,
        [vessel_poses(m, s.vessel, t, res[k].q)[0] for k in ("native", "mujoco")],
    )
    return run, sections, poses


def _pixel(img, xy):
    x, y = xy
    return img[round(y), round(x)]


@pytest.mark.browser
def test_three_views_draw_move_and_put_the_bodies_where_the_data_does(tmp_path, viewer_page):
    run, sections, poses = _views(tmp_path)
    page_html = render_html(title="views", passed=True, subtitle="", sections=sections)
    bundle = library()[0]
    assert page_html.count(bundle[:2000]) == 1  # the library once for the three views
    assert [v["scenario"] for v in run.data["views"]] == list(poses)
    for v in run.data["views"]:
        assert v["display_error_m"] <= MAX_ERROR_M and v["frames_kept"] < v["frames_full"]
    (tmp_path / "index.html").write_text(page_html, encoding="utf-8")
    with viewer_page(tmp_path / "index.html", viewport={"width": 1100, "height": 900}) as b:
        page = b.page
        page.wait_for_function(
            "[...document.querySelectorAll('.view3d')].every(v => v.dataset.ready === '1')",
            timeout=60_000,
        )
        roots = page.locator(".view3d")
        assert roots.count() == 3
        for i, name in enumerate(poses):
            root = roots.nth(i)
            canvas = root.locator("canvas")
            root.scroll_into_view_if_needed()
            t, full = poses[name]
            boxes = root.locator(".v3d-track")
            shots = []
            for instant in INSTANTS:
                for k in range(boxes.count()):
                    boxes.nth(k).check()
                root.locator(".v3d-time").fill(instant)
                path = tmp_path / f"{name}_{instant}.png"  # kept: the test's artefacts
                canvas.screenshot(path=str(path))
                shots.append(np.asarray(Image.open(path).convert("RGB"), dtype=float))
                view = f"document.querySelectorAll('.view3d')[{i}].bgcraneView"
                now = page.evaluate(f"{view}.time()")
                j = int(np.argmin(np.abs(t - now)))
                for k in range(boxes.count()):
                    # where the page poses the payload, against the full data at that time
                    drawn = np.array(page.evaluate(f"{view}.position({k}, {PAYLOAD})"))
                    step = np.linalg.norm(full[k][min(j + 1, len(t) - 1), PAYLOAD]
                                          - full[k][j, PAYLOAD])  # fmt: skip
                    gap = np.linalg.norm(drawn - full[k][j, PAYLOAD])
                    assert gap <= MAX_ERROR_M + step + 1e-4, (name, instant, k, gap)
                # and on the screen: each track alone against none, at its payload
                for k in range(boxes.count()):
                    boxes.nth(k).uncheck()
                canvas.screenshot(path=str(tmp_path / f"{name}_{instant}_none.png"))
                empty = np.asarray(
                    Image.open(tmp_path / f"{name}_{instant}_none.png").convert("RGB"), float
                )
                for k in range(boxes.count()):
                    for other in range(boxes.count()):
                        boxes.nth(other).set_checked(other == k)
                    alone = tmp_path / f"{name}_{instant}_track{k}.png"
                    canvas.screenshot(path=str(alone))
                    img = np.asarray(Image.open(alone).convert("RGB"), dtype=float)
                    at = page.evaluate(f"{view}.project({k}, {PAYLOAD})")
                    diff = np.abs(_pixel(img, at) - _pixel(empty, at)).sum()
                    assert diff > VISIBLE, (name, instant, k, at, diff)
                    if name != "vessel_regular":  # (the deck goes with the solid track)
                        beside = page.evaluate(f"{view}.project({k}, {PAYLOAD}, 4.0)")
                        off = np.abs(_pixel(img, beside) - _pixel(empty, beside)).sum()
                        assert off < VISIBLE, (name, instant, k, beside, off)
            changed = np.mean(np.abs(shots[0] - shots[1]).sum(axis=-1) > VISIBLE)
            assert changed > 0.005, (name, f"only {changed:.2%} of the pixels changed")
    assert not b.errors, b.errors
    assert not b.failed, b.failed


@pytest.mark.browser
def test_without_webgl_a_view_shows_its_figure_and_says_why(tmp_path, viewer_page):
    from tests.test_view3d import _tracks
    from validate.engines.mujoco_scene import scene_model
    from validate.report.html import Section
    from validate.report.view3d import view_block

    Image.new("RGB", (40, 30), (200, 0, 0)).save(tmp_path / "fallback.png")
    m, t, tracks = _tracks()
    block, _ = view_block(
        "v", scene_model(m), t, tracks, fallback=Figure("fallback.png", "the stand-in")
    )
    page_html = render_html(title="v", passed=True, subtitle="", sections=[
        Section("v", "v", [block])])  # fmt: skip
    (tmp_path / "index.html").write_text(page_html, encoding="utf-8")
    with viewer_page(tmp_path / "index.html", flags=["--disable-3d-apis"]) as b:
        page = b.page
        page.wait_for_selector('.view3d[data-ready="fallback"]', timeout=30_000)
        message = page.locator(".v3d-nogl").inner_text()
        loaded = page.evaluate(
            "[...document.querySelectorAll('.view3d img')].map(i => [i.src, i.naturalWidth])"
        )
        controls = page.locator(".v3d-controls").count()
        page.screenshot(path=str(tmp_path / "no_webgl.png"))
    assert not b.page_errors, b.page_errors
    assert "WebGL" in message and "\n" not in message.strip()
    assert len(loaded) == 1 and loaded[0][0].endswith("fallback.png") and loaded[0][1] == 40
    assert controls == 0


def test_without_the_library_the_section_says_so(tmp_path, monkeypatch):
    """No bundle (tools/build_viewer.sh not run): the section warns, names the build step,
    and keeps the figure; the results record no view."""
    import validate.report.view3d as view3d
    from validate.report.html import Paragraph

    monkeypatch.setattr(view3d, "library", lambda: None)
    from bgcrane.scenarios import get_scenario
    from validate.stages.scenario_runs import compare
    from validate.stages.trajectories import scenario_view

    s = dataclasses.replace(get_scenario("crane_lift"), duration_s=0.5)
    res = compare(s, method="rk4", dt=1e-3)
    run = types.SimpleNamespace(name="crane", mjcf="crane", data={}, sections=[])
    gif = Figure("lift.gif", "the GIF")
    sec = scenario_view(run, "crane_lift", res, gif, tmp_path)
    warn = [b for b in sec.blocks if isinstance(b, Paragraph)]
    assert warn and warn[0].css == "warn" and "tools/build_viewer.sh" in warn[0].text
    assert "was not built" in warn[0].text and gif in sec.blocks
    assert "views" not in run.data
