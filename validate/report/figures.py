"""The report's figures (matplotlib, Agg backend, PNG/GIF written to a given folder)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["plt", "save", "slug", "static_error_figure"]


def slug(name: str) -> str:
    """A file-name-safe form of a model or check name (letters, digits, '-', '_' only)."""

    out = re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-")
    return out[:60] or "model"


def plt():
    """matplotlib.pyplot with the headless Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as pyplot

    return pyplot


#: Resolution of the report's PNG figures [dots per inch] and the margin kept around the
#: drawn content [in] (matplotlib's ``savefig.pad_inches``).
DPI = 110
PAD_IN = 0.1


def save(fig, path: Path) -> Path:
    """Save and close a figure as PNG, cropped to what is drawn plus :data:`PAD_IN`.

    What ``savefig(bbox_inches="tight")`` gives, at half its cost: that draws the figure once
    to measure it and once more to render it; here it is rendered once at :data:`DPI` and the
    pixels are cropped to the tight box. If something is drawn outside the figure (which only
    the two-pass form can include), it falls back to that. PIL writes no time stamp, so files
    repeat byte for byte.
    """
    from PIL import Image

    fig.set_dpi(DPI)
    canvas = fig.canvas
    canvas.draw()
    tight = fig.get_tightbbox(canvas.get_renderer())
    height_in = fig.get_size_inches()[1]
    rgba = np.asarray(canvas.buffer_rgba())
    rows, cols = rgba.shape[:2]

    def pixels(box):  # (left, top, right, bottom) in the canvas's pixels
        x0, x1 = round(box.x0 * DPI), round(box.x1 * DPI)
        return x0, round((height_in - box.y1) * DPI), x1, round((height_in - box.y0) * DPI)

    c0, r0, c1, r1 = pixels(tight)
    if c0 < 0 or r0 < 0 or c1 > cols or r1 > rows:  # drawn outside the figure
        fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    else:
        # The padding may reach past the canvas (savefig adds that margin in the figure's
        # face colour): the image is the padded box, the canvas pasted into it.
        x0, y0, x1, y1 = pixels(tight.padded(PAD_IN))
        face = tuple(round(255 * c) for c in fig.get_facecolor())
        out = Image.new("RGBA", (x1 - x0, y1 - y0), face)
        part = rgba[max(y0, 0) : min(y1, rows), max(x0, 0) : min(x1, cols)]
        out.paste(Image.fromarray(part), (max(-x0, 0), max(-y0, 0)))
        out.save(path, format="PNG")
    plt().close(fig)
    return path


def static_error_figure(checks, path: Path, *, title: str) -> Path:
    """Distributions of the per-sample static errors (M, C q̇, g, ...) against Pinocchio.

    Args:
        checks: CheckResults of group 'static' with per-sample errors.
        path: the PNG to write.
        title: figure title.
    """
    pyplot = plt()
    keep = [c for c in checks if c.group == "static" and len(c.samples)]
    fig, ax = pyplot.subplots(figsize=(8.5, 0.42 * len(keep) + 1.6))
    floor = 1e-18
    data = [np.log10(np.maximum(c.samples, floor)) for c in keep]
    labels = [c.name.split("/", 1)[1].replace(" vs pinocchio", "") for c in keep]
    ax.boxplot(data, orientation="horizontal", whis=(0, 100), widths=0.6)
    ax.set_yticks(range(1, len(keep) + 1), labels)
    tol = keep[0].tolerance if keep else 1e-10
    ax.axvline(np.log10(tol), color="tab:red", ls="--", label=f"tolerance {tol:.0e}")
    ax.axvline(np.log10(np.finfo(float).eps), color="0.5", ls=":", label="machine ε")
    ax.set_xlabel(
        "log10 of the error relative to Pinocchio's norm (one point per state; "
        "whiskers: min and max)"
    )
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.invert_yaxis()
    return save(fig, path)
