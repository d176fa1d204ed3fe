"""The report's interactive 3-D replay: a model's geoms posed by recorded trajectories.

The page gets the scene as JSON and two inlined classic scripts: three.js (bundled by
``tools/build_viewer.sh`` from the npm registry into ``viewer/dist/``) and ``viewer/view3d.js``.
Nothing is fetched: a page opened from ``file://`` may run inline scripts but no module
import. The trajectories are decimated for display: the view interpolates between the kept
frames (positions linearly, orientations by normalized linear interpolation), and every point
of every geom stays within :data:`MAX_ERROR_M` of where the full data puts it (measured on the
rounded numbers the page holds, and stated under the view). The report's checks use the full
data.
"""

from __future__ import annotations

import html
import json
import time
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .html import Figure, Markup, Paragraph

__all__ = [
    "LICENSE_FILE",
    "MAX_ERROR_M",
    "ViewTrack",
    "display_frames",
    "library",
    "license_text",
    "marker_points",
    "not_built",
    "view_block",
]

#: The largest distance [m] between a point of a geom as drawn and as the full data puts it.
MAX_ERROR_M = 5e-3
#: three.js's licence, written beside index.html by the stage that adds a view.
LICENSE_FILE = "three.js-LICENSE.txt"
#: Decimals kept in the page: positions [m] and quaternion components.
POS_DECIMALS, QUAT_DECIMALS = 4, 5


@dataclass(frozen=True)
class ViewTrack:
    """One recorded trajectory of every body.

    Attributes:
        name: the legend's name ("native", "MuJoCo").
        pos: body positions [m], shape (T, nbody, 3).
        quat: body orientations (w, x, y, z), shape (T, nbody, 4).
    """

    name: str
    pos: np.ndarray
    quat: np.ndarray


def library() -> tuple[str, str] | None:
    """three.js's bundle and the viewer script, or None when ``tools/build_viewer.sh`` has
    not run (no npm): the report then shows its GIF only."""
    root = resources.files("validate.report") / "viewer"
    bundle = root / "dist" / "three.bundle.min.js"
    if not bundle.is_file():
        return None
    return bundle.read_text(encoding="utf-8"), (root / "view3d.js").read_text(encoding="utf-8")


def license_text() -> str:
    """three.js's MIT licence, as the npm package ships it."""
    return (resources.files("validate.report") / "viewer" / "dist" / "LICENSE").read_text(
        encoding="utf-8"
    )


def three_version() -> str:
    """The bundled three.js release."""
    path = resources.files("validate.report") / "viewer" / "dist" / "VERSION"
    return path.read_text(encoding="utf-8").strip()


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions (w, x, y, z), shape (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def marker_points(scene) -> tuple[np.ndarray, np.ndarray]:
    """Points that span every geom and tendon end, in their bodies' frames: each geom's centre
    and its extent along its three axes both ways (a mesh: its bounding box's corners).

    Args:
        scene: a :class:`validate.engines.mujoco_scene.SceneModel`.

    Returns:
        body indices, shape (P,), and positions in those bodies' frames [m], shape (P, 3).
    """
    bodies, points = [], []
    for g in scene.geoms:
        if g.kind in ("plane", "hfield"):
            continue
        if g.kind == "mesh":
            lo, hi = g.vertices.min(axis=0), g.vertices.max(axis=0)
            local = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                              for c in (lo[2], hi[2])])  # fmt: skip
        else:
            s = g.size
            ext = {
                "box": s,
                "sphere": np.full(3, s[0]),
                "ellipsoid": s,
                "cylinder": np.array([s[0], s[0], s[1]]),
                "capsule": np.array([s[0], s[0], s[1] + s[0]]),
            }[g.kind]
            local = np.vstack([np.zeros(3), np.diag(ext), -np.diag(ext)])
        pts = g.pos + local @ _quat_matrix(g.quat).T
        bodies.extend([g.body] * len(pts))
        points.extend(pts)
    for td in scene.tendons:
        for b, p in td.points:
            bodies.append(b)
            points.append(p)
    return np.array(bodies, dtype=int), np.array(points, dtype=float).reshape(-1, 3)


def _world(pos, quat, bodies, local) -> np.ndarray:
    """World positions of the marker points, shape (T, P, 3): body by body, each body's
    rotation applied to its markers at once (a (T, P, 3, 3) stack of matrices is ~4x slower)."""
    out = np.empty((pos.shape[0], len(bodies), 3))
    for b in np.unique(bodies):
        sel = np.flatnonzero(bodies == b)
        rot = _quat_matrix(quat[:, b])  # (T, 3, 3)
        pts = local[sel]  # (Pb, 3): R p = R[:, 0] p_x + R[:, 1] p_y + R[:, 2] p_z
        acc = pos[:, b, None, :] + rot[:, None, :, 0] * pts[None, :, 0, None]
        acc += rot[:, None, :, 1] * pts[None, :, 1, None]
        acc += rot[:, None, :, 2] * pts[None, :, 2, None]
        out[:, sel] = acc
    return out


def _interpolated(t_keep, pos_k, quat_k, t) -> tuple[np.ndarray, np.ndarray]:
    """What view3d.js draws at times t from the kept frames: the same interpolation."""
    hi = np.clip(np.searchsorted(t_keep, t, side="right"), 1, len(t_keep) - 1)
    lo = hi - 1
    a = np.clip((t - t_keep[lo]) / (t_keep[hi] - t_keep[lo]), 0.0, 1.0)[:, None, None]
    pos = pos_k[lo] + a * (pos_k[hi] - pos_k[lo])
    q0, q1 = quat_k[lo], quat_k[hi]
    sign = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    q = q0 + a * (sign * q1 - q0)
    return pos, q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rounded(pos, quat):
    return np.round(pos, POS_DECIMALS), np.round(quat, QUAT_DECIMALS)


def _error(t, tracks, markers, keep, exact, at=None) -> float:
    """The largest distance between a marker as drawn from the kept frames and as the full
    data puts it, at the indices ``at`` into t (all of them by default; ``exact`` is then the
    full data's markers at those indices)."""
    bodies, local = markers
    ts = t if at is None else t[at]
    worst = 0.0
    for tr, full in zip(tracks, exact, strict=True):
        pos_k, quat_k = _rounded(tr.pos[keep], tr.quat[keep])
        pos, quat = _interpolated(t[keep], pos_k, quat_k, ts)
        drawn = _world(pos, quat, bodies, local)
        worst = max(worst, float(np.linalg.norm(drawn - full, axis=-1).max()))
    return worst


#: The bisection evaluates the display error at about this many of the full data's times;
#: the count it finds is then checked on every time (and raised until it passes).
SUBSAMPLE = 1500


def display_frames(
    t: np.ndarray,
    tracks: list[ViewTrack],
    markers,
    *,
    max_error_m: float = MAX_ERROR_M,
    exact: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, float]:
    """The fewest evenly spaced frames (first and last kept) whose drawing errs by at most
    ``max_error_m`` at every time of the full data.

    The number is found by bisection with the error evaluated at about :data:`SUBSAMPLE`
    evenly spaced times (the error is nearly monotonic in the number), then checked at every
    time; while that full check fails (a peak between the sampled times), the number grows
    by 5 % and is checked again. The returned error is always the full check's.

    Args:
        t: times [s], shape (T,).
        tracks: the trajectories, each over t.
        markers: :func:`marker_points`.
        max_error_m: the display error allowed [m].
        exact: the markers' world positions per track over t, if the caller has them.

    Returns:
        the kept indices into t, shape (K,), and the largest error they give [m].

    Raises:
        ValueError: rounding the numbers for the page alone errs by more than max_error_m.
    """
    n_t = len(t)

    def keep(n: int) -> np.ndarray:
        return np.unique(np.linspace(0, n_t - 1, n).round().astype(int))

    stride = max(1, n_t // SUBSAMPLE)
    at = np.unique(np.r_[np.arange(0, n_t, stride), n_t - 1])
    sampled = [_world(tr.pos[at], tr.quat[at], *markers) for tr in tracks]
    lo, hi = 2, n_t
    if _error(t, tracks, markers, keep(hi), sampled, at) > max_error_m:
        raise ValueError(f"rounding alone errs by more than max_error_m = {max_error_m:g} m")
    while hi - lo > 1:  # error(lo) > bound >= error(hi), nearly monotonic in n
        mid = (lo + hi) // 2
        if _error(t, tracks, markers, keep(mid), sampled, at) <= max_error_m:
            hi = mid
        else:
            lo = mid
    if exact is None:
        exact = [_world(tr.pos, tr.quat, *markers) for tr in tracks]
    n = hi
    while True:
        idx = keep(n)
        err = _error(t, tracks, markers, idx, exact)
        if err <= max_error_m or n >= n_t:
            return idx, err
        n = min(n_t, int(np.ceil(n * 1.05)) + 1)


def _r(x, decimals: int) -> list:
    return np.round(x, decimals).tolist()


def _geom_json(g) -> dict:
    out = {
        "b": g.body,
        "k": g.kind,
        "s": np.round(g.size, 5).tolist(),
        "p": np.round(g.pos, 5).tolist(),
        "q": np.round(g.quat, 6).tolist(),
    }
    if g.rgba[3] < 1.0:  # a see-through geom (the vessel's deck) keeps its own colour
        out["c"] = np.round(g.rgba, 3).tolist()
    if g.kind == "mesh":
        out["v"] = np.round(g.vertices, 5).ravel().tolist()
        out["f"] = g.faces.ravel().tolist()
    return out


#: What a section says, visibly, where its view would be when the library is not built.
NOT_BUILT = (
    "The interactive 3-D view of {what} was not built: the viewer library (three.js, from the "
    "npm registry) is missing from validate/report/viewer/dist/. Run `bash "
    "tools/build_viewer.sh` (it needs npm) and validate again; the figure below stands in."
)


def not_built(what: str) -> Paragraph:
    """The warning a section shows instead of its view when the library is not built."""
    return Paragraph(NOT_BUILT.format(what=what), "warn")


def view_block(
    view_id: str,
    scene,
    t: np.ndarray,
    tracks: list[ViewTrack],
    *,
    fallback: Figure | None = None,
    max_error_m: float = MAX_ERROR_M,
    sea_z: float | None = None,
    missing: str | None = None,
    frame_bodies: tuple[int, ...] | None = None,
) -> tuple[Markup, dict] | None:
    """The 3-D view as a report block, and what it measured (frames, error, bytes).

    Args:
        view_id: the element's id, unique in the page (letters, digits, '-').
        scene: :class:`validate.engines.mujoco_scene.SceneModel` of the model drawn.
        t: times [s], shape (T,).
        tracks: the trajectories over t; the first is drawn solid, the others ghosted.
        fallback: the figure shown when scripts are off (inside ``<noscript>``) or when the
            browser gives no WebGL context (the script puts it in the view's place).
        max_error_m: the display error allowed [m].
        sea_z: the sea surface's height [m] in the world, drawn as a still plane in place of
            the grid, or None (no sea).
        missing: said in the legend when a track is missing (e.g. "no MuJoCo track: ...").
        frame_bodies: the bodies the camera frames at first (default: all).

    Returns:
        None when the viewer library is not built (``tools/build_viewer.sh``): the caller
        shows :func:`not_built` and its figure.
    """
    lib = library()
    if lib is None:
        return None
    start = time.perf_counter()
    bundle, viewer = lib
    markers = marker_points(scene)
    exact = [_world(tr.pos, tr.quat, *markers) for tr in tracks]
    idx, err = display_frames(t, tracks, markers, max_error_m=max_error_m, exact=exact)
    framed = markers
    if frame_bodies is not None:
        keep = np.isin(markers[0], frame_bodies)
        framed = (markers[0][keep], markers[1][keep])
    ends = [0, len(t) // 2, len(t) - 1]
    everything = np.concatenate(
        [_world(tr.pos[::10], tr.quat[::10], *framed).reshape(-1, 3) for tr in tracks]
        + [_world(tr.pos[ends], tr.quat[ends], *framed).reshape(-1, 3) for tr in tracks]
    )
    worst, gap = 0, None
    if len(tracks) > 1:
        gaps = np.linalg.norm(exact[0] - exact[-1], axis=-1).max(axis=1)
        worst = int(np.argmax(gaps))
        gap = float(gaps[worst])
    data = {
        "bodies": list(scene.body_names),
        "geoms": [_geom_json(g) for g in scene.geoms],
        "tendons": [
            {"n": td.name, "w": td.width, "pts": [[b, _r(p, 5)] for b, p in td.points]}
            for td in scene.tendons
        ],
        "t": np.round(t[idx], 6).tolist(),
        "tracks": [],
        "bounds": [everything.min(axis=0).tolist(), everything.max(axis=0).tolist()],
        "worst_t": float(t[worst]),
    }
    if sea_z is not None:
        data["sea"] = {"z": float(sea_z)}
    for tr in tracks:
        pos, quat = _rounded(tr.pos[idx], tr.quat[idx])
        data["tracks"].append(
            {"name": tr.name, "pos": pos.ravel().tolist(), "quat": quat.ravel().tolist()}
        )
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    e = html.escape
    boxes = "".join(
        f'<label><input type="checkbox" class="v3d-track" data-track="{i}" checked> '
        f"{e(tr.name)} ({'solid' if i == 0 else 'ghosted'})</label> "
        for i, tr in enumerate(tracks)
    )
    if missing:
        boxes += f'<span class="v3d-missing">{e(missing)}</span>'
    noscript, fb = "", ""
    if fallback is not None:
        noscript = (
            f'<noscript><figure><img src="{e(fallback.filename)}" '
            f'alt="{e(fallback.alt or fallback.caption)}"><figcaption>{e(fallback.caption)}'
            "</figcaption></figure></noscript>"
        )
        fb = (
            f' data-fallback-src="{e(fallback.filename)}" '
            f'data-fallback-caption="{e(fallback.caption)}"'
        )
    shown = e(tracks[0].name) + " solid"
    if len(tracks) > 1:
        shown += ", " + ", ".join(e(tr.name) for tr in tracks[1:]) + " ghosted"
    caption = (
        f"Drag to orbit, right-drag to pan, scroll to zoom. {shown}"
        + (f" ({e(missing)})" if missing else "")
        + f". {len(idx)} of {len(t)} frames kept for display, interpolated between: "
        f"every point of every body within {err * 1e3:.2g} mm of the full data (the checks "
        "use the full data). "
        + (
            f"Largest gap between {e(tracks[0].name)} and {e(tracks[-1].name)}: {gap:.3g} m "
            f"at t = {t[worst]:.3g} s. "
            if gap is not None
            else ""
        )
        + f"three.js {e(three_version())} (MIT, {LICENSE_FILE})."
    )
    worst_button = (
        f'<button type="button" class="v3d-worst">largest gap (t = {t[worst]:.3g} s)</button> '
        if gap is not None
        else ""
    )
    markup = (
        f'<div class="view3d" id="{e(view_id)}" data-scene="{e(view_id)}-data" '
        f'data-ready="0"{fb}>'
        '<div class="v3d-canvas"></div><div class="v3d-controls">'
        '<button type="button" class="v3d-play">play</button> '
        '<input type="range" class="v3d-time" min="0" max="1000" value="0" '
        'aria-label="time"> <span class="v3d-label"></span> '
        '<select class="v3d-speed" aria-label="speed"><option value="0.25">0.25×</option>'
        '<option value="0.5">0.5×</option><option value="1" selected>1×</option>'
        '<option value="2">2×</option><option value="4">4×</option></select> '
        f'{worst_button}{boxes}</div><p class="note">{caption}</p>{noscript}</div>'
        f'<script type="application/json" id="{e(view_id)}-data">{text}</script>'
    )
    scripts = (_inline(bundle), _inline(viewer))
    info = {
        "id": view_id,
        "tracks": [tr.name for tr in tracks],
        "frames_full": len(t),
        "frames_kept": len(idx),
        "display_error_m": err,
        "scene_json_bytes": len(text.encode()),
        "library_bytes": len(bundle.encode()) + len(viewer.encode()),
        "build_s": time.perf_counter() - start,
    }
    return Markup(markup, scripts=scripts), info


def _inline(js: str) -> str:
    """A script's text safe inside <script>...</script>."""
    return js.replace("</script", "<\\/script")
