"""Whether each link's inertia is one a body could have, and one that fits its shape: what no
engine cross-check can see (:mod:`bgcrane.rigid.plausibility` judges; this stage reports).

Pinocchio takes any inertia and MuJoCo refuses some (a non-positive principal moment) or
changes them (``balanceinertia``): both then agree perfectly with a file whose inertias no
machine has. Three checks per model, on the robot file as written, link by link (before fixed
links are merged): **realizable** (a failed row per link that is not: exit 1, every other
stage still runs on the file as it is), **within its geometry** (exact bounds for mass inside
the link's collision and visual shapes), and the softer **plausibility** findings (spread and
reach against what real links show), which the report lists without failing the run.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from bgcrane.rigid import plausibility as pl
from bgcrane.rigid.urdf_links import check_urdf

from ..engines.mjcf_links import mjcf_links
from ..report.figures import plt, save, slug
from ..report.html import Figure, Paragraph, Section, Table
from ..results.model_run import CheckResult

__all__ = ["inertia_stage"]

#: Most links drawn in the report's figure (the failing and implausible ones first).
MAX_DRAWN = 12


def _link_row(v: pl.LinkVerdict) -> dict:
    r, p = v.realizability, v.plausibility
    return {
        "link": v.mass.name,
        "mass_kg": float(v.mass.mass_kg),
        "principal_moments_kg_m2": [float(x) for x in r.moments],
        "box_extents_m": [float(x) for x in p.extents_m],
        "against": p.against,
        "geometry": v.shape.source,
        "realizable": r.passed,
        "realizability_failures": list(r.failures),
        "verdict": p.verdict if r.passed else "unrealizable",
        "reasons": list(p.reasons),
        "measures": {k: (float(x) if np.isfinite(x) else None) for k, x in p.measures.items()},
        "notes": list(v.shape.notes),
    }


def _what_engines_did(run, opts) -> list[str]:
    lines = [
        "Pinocchio: loads every inertia as written (it checks none); the static checks compare "
        "it with bgcrane on the file as it is."
    ]
    derived = opts.derived_mjcf.get(run.urdf)
    if derived and "error" in derived:
        lines.append(f"MuJoCo: refused the model derived from the URDF: {derived['error']}")
    elif derived:
        lines.append(
            "MuJoCo: compiled the model derived from the URDF (inertias as written, "
            "inertiafromgeom off, no balanceinertia)."
        )
    elif run.mjcf:
        lines.append(f"MuJoCo: compiled {Path(run.mjcf).name}.")
    return lines


def inertia_stage(run, model, opts, fig_dir: Path | None) -> None:
    """Judge every link's inertia of the model's URDF into checks, JSON and a section (of an
    MJCF with loops and no URDF: its bodies as the file writes them, geoms as MuJoCo compiled
    them)."""
    loops = getattr(model, "loops", False)
    schematic = None
    if loops:
        links = mjcf_links(run.mjcf)
        shapes = links.shapes
        bench = getattr(model, "benchmark", None)
        schematic = bench.meta.get("drawing_note") if bench is not None else None
        if schematic:  # a benchmark's geoms draw its joints' lines, not its bodies
            bare = {"points_m": np.zeros((0, 3)), "uniform_sigma2": None, "centroid_m": None}
            shapes = {k: replace(v, **bare, source="") for k, v in shapes.items()}
        verdicts = pl.check_links(links.masses, shapes)
    else:
        verdicts = check_urdf(model.urdf_path)
    name = model.name
    unreal = [v for v in verdicts if not v.realizability.passed]
    worst = max((v.realizability.violation for v in verdicts), default=0.0)
    realizable_reason = (
        "A body's inertia about its centre of mass is positive semi-definite, its principal "
        "moments meet I1 + I2 >= I3, and a massless link has none (the second moments of a "
        "non-negative mass density form a covariance matrix). Error: the worst violation "
        "relative to the largest moment; bound: the six to eight digits files print "
        f"(bgcrane.rigid.plausibility.REALIZABILITY_TOL = {pl.REALIZABILITY_TOL:g})."
    )
    run.checks.append(
        CheckResult(
            f"{name}/inertia: every link realizable ({len(verdicts)} links)",
            "inertia",
            float(worst),
            pl.REALIZABILITY_TOL,
            realizable_reason,
            not unreal,
            note=", ".join(v.mass.name for v in unreal[:8]) + (" …" if len(unreal) > 8 else ""),
        )
    )
    for v in unreal:
        r = v.realizability
        run.checks.append(
            CheckResult(
                f"{name}/inertia: link '{v.mass.name}' realizable",
                "inertia",
                float(r.violation),
                pl.REALIZABILITY_TOL,
                realizable_reason,
                False,
                note="; ".join(r.failures),
            )
        )
    impossible = [v for v in verdicts if v.plausibility.verdict == "impossible"]
    judged = [v for v in verdicts if v.plausibility.against == "geometry"]
    worst_fit = max(
        (v.plausibility.measures.get("spread_over_half_width", 0.0) for v in judged), default=0.0
    )
    run.checks.append(
        CheckResult(
            f"{name}/inertia: mass within each link's geometry ({len(judged)} links drawn)",
            "inertia",
            float(worst_fit),
            1.0 + pl.HULL_MARGIN,
            "Mass inside a link's collision and visual shapes has its centre of mass inside "
            "their convex hull and spreads at most half their width along any axis "
            "(Popoviciu: σ <= w/2). Error: the largest 2σ/w; bound 1 + "
            f"{pl.HULL_MARGIN:g} (bgcrane.rigid.plausibility.HULL_MARGIN, the shapes' "
            "tessellation). "
            "Links drawn by no shape, or by meshes not found, are judged on their span in the "
            "report, without failing.",
            not impossible,
            note="; ".join(f"{v.mass.name}: {v.plausibility.impossible[0]}" for v in impossible[:3])
            + (f" (and {len(impossible) - 3} more)" if len(impossible) > 3 else ""),
        )
    )
    mjcf = None if loops else _mjcf_checks(run, name, opts)
    soft = [v for v in verdicts if v.plausibility.verdict == "implausible"]
    run.data["inertia"] = {
        "links": [_link_row(v) for v in verdicts],
        "counts": {
            "links": len(verdicts),
            "unrealizable": len(unreal),
            "impossible": len(impossible),
            "implausible": len(soft),
            "plausible": sum(v.plausibility.verdict == "plausible" for v in verdicts),
            "not_judged": sum(
                v.plausibility.verdict == "not judged" and v.realizability.passed for v in verdicts
            ),
        },
        "criteria": {
            "realizability_tol": pl.REALIZABILITY_TOL,
            "floor_m": pl.FLOOR_M,
            "hull_margin": pl.HULL_MARGIN,
            "rho_min": pl.RHO_MIN,
            "spread_ratio_max": pl.SPREAD_RATIO_MAX,
            "reach_min": pl.REACH_MIN,
        },
        "engines": _what_engines_did(run, opts) + ([mjcf["engine"]] if mjcf else []),
    }
    if mjcf:
        run.data["inertia"]["mjcf"] = {k: v for k, v in mjcf.items() if k != "engine"}
    if schematic:
        run.data["inertia"]["engines"].append(
            f"Judged against each body's span only, not its geoms: {schematic}"
        )
    run.sections.append(_section(run, verdicts, fig_dir, opts))


def _mjcf_checks(run, name: str, opts) -> dict | None:
    """The MJCF given with the URDF (or shipped with the model), judged body by body as the
    file writes it (MuJoCo's geom inertia where it computes one): its own rows."""
    refused = opts.refused_mjcf.get(run.urdf)
    mjcf = refused["file"] if refused else run.mjcf
    if mjcf is None or run.urdf in opts.derived_mjcf:
        return None  # no MJCF, or MuJoCo's import of the same URDF: nothing new to judge
    links = mjcf_links(mjcf)
    verdicts = pl.check_links(links.masses, links.shapes)
    unreal = [v for v in verdicts if not v.realizability.passed]
    impossible = [v for v in verdicts if v.plausibility.verdict == "impossible"]
    for label, bad, error, bound, reason in (
        ("every body realizable", unreal,
         max((v.realizability.violation for v in verdicts), default=0.0), pl.REALIZABILITY_TOL,
         "The MJCF's inertias as the file writes them (fullinertia, diaginertia, or MuJoCo's "
         "from the geoms): the same conditions as the URDF's."),
        ("mass within each body's geometry", impossible,
         max((v.plausibility.measures.get("spread_over_half_width", 0.0) for v in verdicts
              if v.plausibility.against == "geometry"), default=0.0), 1.0 + pl.HULL_MARGIN,
         "The MJCF's geoms as MuJoCo compiled them: the same exact bounds as the URDF's."),
    ):  # fmt: skip
        run.checks.append(
            CheckResult(
                f"{name}/inertia (MJCF): {label} ({len(verdicts)} bodies)",
                "inertia",
                float(error),
                bound,
                reason,
                not bad,
                note="; ".join(
                    f"{v.mass.name}: {(v.realizability.failures or v.plausibility.impossible)[0]}"
                    for v in bad[:3]
                ),
            )
        )
    return {
        "file": Path(mjcf).name,
        "engine": f"MJCF {Path(mjcf).name}: {links.engine}",
        "bodies": [_link_row(v) for v in verdicts],
        "notes": list(links.notes),
    }


def _order(v: pl.LinkVerdict) -> int:
    if not v.realizability.passed:
        return 0
    return {"impossible": 1, "implausible": 2, "plausible": 3}.get(v.plausibility.verdict, 4)


def _section(run, verdicts: list[pl.LinkVerdict], fig_dir: Path | None, opts) -> Section:
    counts = run.data["inertia"]["counts"]
    blocks: list[object] = [
        Paragraph(
            "What no engine cross-check can see: whether each link's mass and inertia describe a "
            "body that could exist (realizable), and one that fits the shape the file gives the "
            "link. Each link's equivalent box is the uniform box with its mass and principal "
            "moments (extents √12 σ, σ² the second moments of its mass about its centre). "
            "With geometry: 'impossible' breaks an exact bound for mass inside the link's "
            "shapes (centre of mass outside them, or a spread beyond half their width); "
            f"'implausible' spreads less than {pl.RHO_MIN} of the shape filled uniformly along "
            f"some axis, or its spreads' ratio between two axes exceeds {pl.SPREAD_RATIO_MAX} "
            "(the inertia about other axes). Without geometry: 'implausible' when the "
            f"equivalent box covers less than {pl.REACH_MIN} of the span from the link's joint "
            "to its child joints and its centre of mass. Unrealizable and impossible links fail "
            "the run; implausible ones are findings to look at (README, 'Inertias no body could "
            "have': the criteria, their derivation and the rates measured on links of known "
            "shape)."
        ),
        Paragraph(
            f"{counts['links']} links with an <inertial>: {counts['unrealizable']} unrealizable, "
            f"{counts['impossible']} impossible in their geometry, {counts['implausible']} "
            f"implausible, {counts['plausible']} plausible, {counts['not_judged']} not judged "
            "(no mass, or neither geometry nor span)."
        ),
    ]
    for line in run.data["inertia"]["engines"]:
        blocks.append(Paragraph(line, "note"))
    rows, status = [], []
    for v in sorted(verdicts, key=_order):
        r, p = v.realizability, v.plausibility
        verdict = "unrealizable" if not r.passed else p.verdict
        why = "; ".join(r.failures) if not r.passed else "; ".join(p.reasons)
        rows.append(
            [
                v.mass.name,
                f"{v.mass.mass_kg:.4g}",
                " / ".join(f"{x:.3g}" for x in r.moments),
                " × ".join(f"{x:.3g}" for x in p.extents_m) if p.extents_m.any() else "-",
                p.against if r.passed else "-",
                verdict,
                why or "-",
            ]
        )
        status.append("fail" if verdict in ("unrealizable", "impossible") else "pass")
    blocks.append(
        Table(
            [
                "link",
                "mass [kg]",
                "principal moments [kg m²]",
                "equivalent box [m]",
                "judged against",
                "verdict",
                "why",
            ],
            rows,
            status,
        )
    )
    if fig_dir is not None and opts.figures:
        name = _figure(run, verdicts, fig_dir)
        if name:
            blocks.append(
                Figure(
                    name,
                    "Each drawn link in its own frame, seen along its equivalent box's smallest "
                    "extent: the geometry's outline (grey), the equivalent box (red), the centre "
                    "of mass (dot), the joints and the span (black). Failing and implausible "
                    "links first.",
                    alt=f"{run.name}: equivalent boxes of the links against their geometry",
                )
            )
    return Section(f"{run.name}-inertia", f"{run.name}: inertia of every link", blocks)


def _figure(run, verdicts: list[pl.LinkVerdict], fig_dir: Path) -> str | None:

    drawn = [v for v in sorted(verdicts, key=_order) if v.plausibility.against != "nothing"]
    drawn = drawn[:MAX_DRAWN]
    if not drawn:
        return None
    pyplot = plt()
    cols = min(4, len(drawn))
    rows = -(-len(drawn) // cols)
    fig, axs = pyplot.subplots(rows, cols, figsize=(3.0 * cols, 3.3 * rows), squeeze=False)
    fig.subplots_adjust(hspace=0.55, wspace=0.35)
    for ax in axs.flat[len(drawn) :]:
        ax.axis("off")
    for ax, v in zip(axs.flat, drawn, strict=False):
        p, com = v.plausibility, np.asarray(v.mass.com_m, dtype=float)
        # The view plane: the box's two largest extents.
        order = np.argsort(p.extents_m)[::-1]
        plane = p.axes[:, order[:2]]
        if v.shape.points_m.shape[0] >= 3:
            pts = v.shape.points_m @ plane
            try:
                hull = ConvexHull(pts)
                loop = pts[np.append(hull.vertices, hull.vertices[0])]
                ax.fill(loop[:, 0], loop[:, 1], color="0.85", ec="0.5", lw=0.8)
            except (QhullError, ValueError):
                ax.plot(pts[:, 0], pts[:, 1], ".", color="0.6", ms=1)
        half = p.extents_m / 2.0
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        box = com + (corners * half) @ p.axes.T
        bp = box @ plane
        try:
            hull = ConvexHull(bp)
            loop = bp[np.append(hull.vertices, hull.vertices[0])]
            ax.plot(loop[:, 0], loop[:, 1], color="#cf222e", lw=1.4)
        except (QhullError, ValueError):
            ax.plot(bp[:, 0], bp[:, 1], color="#cf222e", lw=1.4)
        c = com @ plane
        ax.plot(c[0], c[1], "o", color="#cf222e", ms=4)
        span = v.shape.span_m
        if span.shape[0]:
            sp = span @ plane
            start = sp[0]
            for end in sp[1:]:
                ax.plot([start[0], end[0]], [start[1], end[1]], "k--", lw=0.8)
            ax.plot(sp[:, 0], sp[:, 1], "kx", ms=6)
        verdict = "unrealizable" if not v.realizability.passed else p.verdict
        ax.set_title(f"{v.mass.name}\n{verdict}", fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.tick_params(labelsize=6)
        ax.xaxis.set_major_locator(pyplot.MaxNLocator(4))
        ax.yaxis.set_major_locator(pyplot.MaxNLocator(4))
    fig.suptitle(
        f"{run.name}: equivalent boxes against geometry and span [m]", fontsize=10,
        y=1.0 + 0.12 / rows,
    )  # fmt: skip
    name = f"{slug(run.name)}_inertia.png"
    save(fig, fig_dir / name)
    return name
