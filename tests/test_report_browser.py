"""The HTML report renders in a real headless browser with no console error, every image
loaded (Chromium from the Debian packages, driven by Playwright)."""

from __future__ import annotations

import os
import shutil

import pytest

from validate.cli import main

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.mark.browser
def test_report_renders_in_chromium(tmp_path):
    """Every image of index.html loads, the page logs no console error and fails no request."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("BGCRANE_REQUIRE_BROWSER", "") == "1":
            pytest.fail(
                "BGCRANE_REQUIRE_BROWSER=1 but no chromium on PATH (tools/test.sh installs it)"
            )
        pytest.skip("no chromium on PATH; tools/test.sh installs it when it can")
    from playwright.sync_api import sync_playwright

    out = tmp_path / "report"
    rc = main(["--model", "pendulum", "--out", str(out), "--samples", "50", "--quiet"])
    assert rc == 0
    page_url = (out / "index.html").resolve().as_uri()
    errors, failed = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("requestfailed", lambda r: failed.append(r.url))
            page.goto(page_url, wait_until="load")
            images = page.evaluate(
                "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete,"
                " i.naturalWidth])"
            )
            audit = page.evaluate(
                "Array.from(document.querySelectorAll('#audit img'))"
                ".map(i => [i.getAttribute('src'),"
                " i.complete, i.naturalWidth, i.getBoundingClientRect().width,"
                " i.getBoundingClientRect().height])"
            )
            audit_headings = page.evaluate(
                "Array.from(document.querySelectorAll('#audit h3')).map(h => h.textContent)"
            )
            sections = page.evaluate(
                "Array.from(document.querySelectorAll('h2')).map(h => h.textContent)"
            )
        finally:
            browser.close()
    assert not errors, errors
    assert not failed, failed
    assert images, "the report has no image"
    broken = [src for src, complete, width in images if not (complete and width > 0)]
    assert not broken, broken
    assert "Summary" in sections and "Provenance" in sections
    # the seed audit draws: every formula image loads and is drawn with a size (issue 41)
    assert "Seed-formula audit" in sections and audit_headings, audit_headings
    drawn = [a for a in audit if a[0].endswith(".svg")]
    assert len(drawn) >= 81, len(drawn)  # each row's printed formula, and the corrections
    empty = [
        src
        for src, complete, natural, w, h in audit
        if not (complete and natural > 0 and w > 0 and h > 0)
    ]
    assert not empty, empty
