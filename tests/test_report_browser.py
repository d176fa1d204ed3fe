"""The HTML report renders in a real headless browser with no console error, every image
loaded (Chromium from the Debian packages, driven by Playwright)."""

from __future__ import annotations

import pytest

from validate.cli import main

pytestmark = pytest.mark.engines  # reaches an engine: both ranges (tests/test_ranges.py)


@pytest.mark.browser
def test_report_renders_in_chromium(tmp_path, browser_page):
    """Every image of index.html loads, the page logs no console error and fails no request."""
    out = tmp_path / "report"
    rc = main(["--model", "pendulum", "--out", str(out), "--samples", "50", "--quiet"])
    assert rc == 0
    with browser_page(out / "index.html") as b:
        page = b.page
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
    assert not b.errors, b.errors
    assert not b.failed, b.failed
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
