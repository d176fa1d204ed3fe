"""The report's figures (matplotlib, Agg backend, PNG/GIF written to a given folder)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plt", "save", "slug", "static_error_figure"]


def slug(name: str) -> str:
    """A file-name-safe form of a model or check name (letters, digits, '-', '_' only)."""
    import re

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
    box = fig.get_tightbbox(canvas.get_renderer()).padded(PAD_IN)
    height_in = fig.get_size_inches()[1]
    rgba = np.asarray(canvas.buffer_rgba())
    rows, cols = rgba.shape[:2]
    x0, x1 = round(box.x0 * DPI), round(box.x1 * DPI)
    y0, y1 = round((height_in - box.y1) * DPI), round((height_in - box.y0) * DPI)
    if x0 < 0 or y0 < 0 or x1 > cols or y1 > rows:
        fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    else:
        Image.fromarray(rgba[y0:y1, x0:x1]).save(path, format="PNG")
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
