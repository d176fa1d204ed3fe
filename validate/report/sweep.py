"""The operability report of a sweep: a diagram per heading, the margins, the slowest cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bgcrane.offshore.operability import AXES, QUANTITIES, SEA_AXES

from .figures import plt, save
from .html import Figure, Paragraph, Section, Table, render_html

__all__ = ["write_report"]

#: Slowest cases listed.
SLOWEST = 10


def _others(ds) -> list[dict]:
    """Every combination of the lift set-up's axes (all but the sea's), as isel indexers."""

    rest = [a for a in AXES if a not in SEA_AXES]
    combos = [{}]
    for a in rest:
        combos = [{**c, a: i} for c in combos for i in range(ds.sizes[a])]
    return combos


def _combo_label(ds, combo: dict) -> str:
    parts = []
    for a, i in combo.items():
        v = ds[a].values[i]
        if a == "ahc":
            parts.append("AHC on" if bool(v) else "AHC off")
        elif a == "payload_kg":
            parts.append(f"{float(v) / 1e3:g} t")
        elif a == "wire_m":
            parts.append(f"wire {float(v):g} m")
        else:
            parts.append(f"pose {v} rad")
    return ", ".join(parts)


def _norm_margin(ds, spec, sel: dict) -> np.ndarray:
    """The least normalised margin over the criteria (:meth:`Criterion.normalised`), (hs, tp)."""
    parts = [
        np.vectorize(c.normalised, otypes=[float])(ds[c.quantity].isel(sel).values)
        for c in spec.criteria
    ]
    return np.min(np.stack(parts), axis=0)


def _diagram(ds, spec, heading_index: int, path: Path) -> Path:
    """Hs (rows) × Tp (columns) for one heading: workable cells green, the others red, each
    marked with its governing criterion's number and the least normalised margin."""
    pyplot = plt()
    combos = _others(ds)
    ncol = min(len(combos), 3)
    nrow = -(-len(combos) // ncol)
    hs, tp = ds["hs_m"].values, ds["tp_s"].values
    fig, axes = pyplot.subplots(
        nrow, ncol, figsize=(4.2 * ncol, 0.5 + 0.45 * len(hs) * nrow + 1), squeeze=False
    )
    for k, combo in enumerate(combos):
        ax = axes[k // ncol][k % ncol]
        sel = {"heading_deg": heading_index, **combo}
        ok = ds["workable"].isel(sel).values.astype(float)
        gov = ds["governing"].isel(sel).values
        failed = ds["failed"].isel(sel).values
        norm = _norm_margin(ds, spec, sel)
        ax.imshow(ok, origin="lower", cmap="RdYlGn", vmin=-0.3, vmax=1.3, aspect="auto")
        for i in range(len(hs)):
            for j in range(len(tp)):
                text = "failed" if failed[i, j] else f"{int(gov[i, j]) + 1}\n{norm[i, j]:+.2f}"
                ax.text(j, i, text, ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(tp)), [f"{x:g}" for x in tp])
        ax.set_yticks(range(len(hs)), [f"{x:g}" for x in hs])
        ax.set_xlabel("Tp [s]")
        ax.set_ylabel("Hs [m]")
        ax.set_title(_combo_label(ds, combo), fontsize=9)
    for k in range(len(combos), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    heading = float(ds["heading_deg"].values[heading_index])
    legend = "\n".join(f"{i + 1}: {c.label}" for i, c in enumerate(spec.criteria))
    fig.suptitle(
        f"Operability at heading {heading:g} deg: green workable, red not; each cell "
        "the governing criterion and its normalised margin",
        fontsize=9,
    )
    fig.tight_layout()
    fig.text(0.01, 0.0, legend, fontsize=8, va="top", ha="left")
    return save(fig, path)


def write_report(out: Path, spec, ds, timing: dict, *, extra=()) -> Path:
    """``OUT/report.html`` and one PNG per heading (``operability_heading_<deg>.png``);
    ``extra`` sections go after the others (``validate sweep --view CASE``'s 3-D view)."""

    out = Path(out)
    workable = ds["workable"].values
    total = workable.size
    blocks: list[object] = [
        Paragraph(
            f"{spec.name}: {int(workable.sum())} of {total} cases workable, each "
            f"{spec.duration_s:g} s of the crane, its winch and payload on the MSS supply "
            f"vessel (RK4, dt {spec.dt_s * 1e3:g} ms, wire law {spec.wire_law}, a JONSWAP sea "
            f"per case seeded from its Hs, Tp and heading, base seed {spec.seed})."
        ),
        Paragraph(
            "A case is workable when every criterion's margin is ≥ 0; the governing criterion "
            "is the one with the least normalised margin (the margin over |limit|: 1 nothing "
            "of the allowance used, 0 at the limit, below 0 beyond it; a count limited to 0 "
            "scores 1 when met): the first to fail, or the nearest to failing. Cells show its "
            "number and that normalised margin.",
            css="note",
        ),
    ]
    figs = []
    for h in range(ds.sizes["heading_deg"]):
        deg = float(ds["heading_deg"].values[h])
        name = f"operability_heading_{deg:g}.png".replace("-", "m")
        _diagram(ds, spec, h, out / name)
        figs.append(Figure(name, f"Hs × Tp at heading {deg:g} deg, one panel per lift set-up."))
    # margins per criterion: how many pass, the worst case
    rows, status = [], []
    flat_index = np.arange(total).reshape(workable.shape)
    for i, c in enumerate(spec.criteria):
        m = ds[f"margin_{c.quantity}"].values
        passing = int(np.sum(m >= 0))
        worst = int(np.nanargmin(m)) if np.isfinite(m).any() else 0
        coords = spec.case(worst)
        gov = int(np.sum(ds["governing"].values == i))
        rows.append(
            [
                f"{i + 1}",
                c.label,
                c.quantity,
                f"{c.kind} {c.limit:g}",
                f"{passing}/{total}",
                f"{gov}",
                float(m.ravel()[worst]),
                _coords_text(coords),
            ]
        )
        status.append("pass" if passing == total else "fail")
    margins = Table(
        [
            "#",
            "criterion",
            "quantity",
            "limit",
            "cases within",
            "governs",
            "worst margin",
            "worst case",
        ],
        rows,
        status=status,
        caption="Margins (the quantity's unit; ≥ 0 passes) and the case where each is least.",
    )
    # the slowest cases
    wall = np.asarray(timing["wall_s"], float)
    order = np.argsort(-np.nan_to_num(wall, nan=-1.0), kind="stable")[:SLOWEST]
    slow = Table(
        ["case", "coordinates", "wall [s]", "of it compiling [s]"],
        [
            [int(i), _coords_text(spec.case(int(i))), float(wall[i]), float(timing["compile_s"][i])]
            for i in order
        ],
        caption="The slowest cases (this machine's clock; the first case of a kernel on a "
        "worker compiles it, or loads it from the cache).",
    )
    failed = ds["failed"].values.ravel()
    fail_block = []
    if failed.any():
        which = ", ".join(str(int(i)) for i in flat_index.ravel()[failed])
        fail_block.append(
            Paragraph(
                f"{int(failed.sum())} case(s) failed (the rollout diverged or the model refused "
                f"the sea state): cases {which}; see sweep.json.",
                css="warn",
            )
        )

    def span(values):  # (smallest, largest) of the cases that ran; NaN if none did
        ok = values[np.isfinite(values)]
        return (float(ok.min()), float(ok.max())) if ok.size else (np.nan, np.nan)

    qty = Table(
        ["quantity", "what", "unit", "smallest", "largest"],
        [[k, d, u, *span(ds[k].values)] for k, (d, u) in QUANTITIES.items()],
        caption="Every quantity a case reduces to, over the whole grid.",
    )
    axes = Table(
        ["axis", "what", "unit", "values"],
        [[a, AXES[a][0], AXES[a][1], ", ".join(str(v) for v in ds[a].values)] for a in AXES],
    )
    sections = [
        Section("operability", "Operability", [*blocks, *fail_block, *figs]),
        Section("margins", "Margins", [margins]),
        Section("grid", "The grid", [axes, qty]),
        Section("slowest", "Slowest cases", [slow]),
        *extra,
    ]
    html = render_html(
        title=f"Operability study: {spec.name}",
        passed=not failed.any(),
        subtitle=f"{int(workable.sum())} of {total} cases workable (spec digest "
        f"{spec.digest()[:12]}; results in results.zarr)",
        sections=sections,
        verdict=("EVERY CASE RAN", "SOME CASES FAILED"),
    )
    path = out / "report.html"
    path.write_text(html, encoding="utf-8")
    return path


def _coords_text(coords: dict) -> str:
    parts = []
    for a, v in coords.items():
        if a == "pose":
            parts.append("pose " + ",".join(f"{x:g}" for x in v))
        elif a == "ahc":
            parts.append("AHC on" if v else "AHC off")
        else:
            parts.append(f"{a} {v:g}")
    return ", ".join(parts)
