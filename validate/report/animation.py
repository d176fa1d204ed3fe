"""A headless 3D animation of the crane lift with its swinging payload (the seed's Figure 15)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import plt

__all__ = ["crane_lift_animation"]


def crane_lift_animation(
    model,
    equipment,
    t: np.ndarray,
    q: np.ndarray,
    payload_m: np.ndarray,
    path: Path,
    *,
    frames: int = 48,
    fps: int = 6,
) -> Path:
    """Draw the crane (pedestal, column, boom, jib, cylinders), wire and ball into a GIF.

    Args:
        model: the native crane :class:`bgcrane.Model`.
        equipment: :class:`bgcrane.io.equipment.Equipment` (cylinder mounts, wire, payload).
        t: times [s], shape (T,).
        q: crane joint angles [rad], shape (T, 3).
        payload_m: payload centre positions [m], shape (T, 3).
        path: the GIF to write.
        frames: number of frames drawn (evenly spaced over t).
        fps: frames per second of the GIF.
    """
    from PIL import Image

    pyplot = plt()
    idx = np.linspace(0, len(t) - 1, frames).round().astype(int)
    qs = q[idx]
    chain_pts = np.stack(
        [
            np.zeros((len(idx), 3)),
            model.point_position(qs, "column"),
            model.point_position(qs, "boom"),
            model.point_position(qs, "jib"),
            model.point_position(qs, "jib_tip"),
        ],
        axis=1,
    )  # (frames, 5, 3): deck, slew bearing, luff hinge, knuckle, tip
    cyl = [
        np.stack(
            [
                model.point_position(qs, c.base_link, c.base_point_m),
                model.point_position(qs, c.rod_link, c.rod_point_m),
            ],
            axis=1,
        )
        for c in equipment.cylinders.values()
    ]
    pay = payload_m[idx]
    allp = np.concatenate([chain_pts.reshape(-1, 3), pay], axis=0)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 1.0

    fig = pyplot.figure(figsize=(5.6, 4.9))
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(0.0, 2 * half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.plot(*payload_m[:: max(1, len(t) // 400)].T, color="tab:purple", lw=0.5, alpha=0.4)
    # The artists are made once and updated per frame (drawing a 3D axes from scratch per
    # frame, as FuncAnimation.save does twice, costs ~10x more).
    lines = {
        "pedestal": ax.plot([], [], [], color="0.35", lw=6)[0],
        "column": ax.plot([], [], [], color="tab:blue", lw=5)[0],
        "boom": ax.plot([], [], [], color="tab:orange", lw=4)[0],
        "jib": ax.plot([], [], [], color="tab:green", lw=3)[0],
        "wire": ax.plot([], [], [], color="k", lw=0.8)[0],
        "ball": ax.plot([], [], [], "o", color="tab:purple", ms=9)[0],
    }
    cyl_lines = [ax.plot([], [], [], color="tab:red", lw=2)[0] for _ in cyl]
    stamp = ax.text2D(0.02, 0.97, "", transform=ax.transAxes, ha="left", va="top")
    moving = [*lines.values(), *cyl_lines, stamp]
    for artist in moving:
        artist.set_animated(True)
    ax.set_title("crane lift")
    # Blitting: the axes, panes, ticks and the payload path are drawn once (that draw also
    # fixes the projection the moving artists use: the view never changes); each frame
    # restores that background and draws only the crane, wire, ball and time stamp on it.
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(len(idx)):
        p = chain_pts[k]
        for key, seg in (
            ("pedestal", p[:2]),
            ("column", p[1:3]),
            ("boom", p[2:4]),
            ("jib", p[3:5]),
            ("wire", np.stack([p[4], pay[k]])),
            ("ball", pay[k][None]),
        ):
            lines[key].set_data_3d(*seg.T)
        for line, c in zip(cyl_lines, cyl, strict=True):
            line.set_data_3d(*c[k].T)
        stamp.set_text(f"t = {t[idx[k]]:5.2f} s")
        fig.canvas.restore_region(background)
        for artist in moving:
            ax.draw_artist(artist)
        rgba = np.asarray(fig.canvas.buffer_rgba())
        frame = Image.fromarray(rgba[..., :3].copy())
        images.append(frame.quantize(colors=256, method=Image.Quantize.FASTOCTREE))
    pyplot.close(fig)
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=False,
    )
    return path
