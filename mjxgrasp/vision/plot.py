"""Fig. 1 style plots: 2D primitives over the left image and the 3D primitives beside it.

Each 2D primitive is drawn as a short bar along its orientation in its middle colour, with
two dots on its left and right side in the side colours (Fig. 1f). Each 3D primitive is a short
3D segment along its direction in its middle colour; gross outliers (farther from the median
than 5 times the 95th percentile distance, per axis) are left out of the 3D panel only, so that
they do not squash it. Matplotlib with the Agg backend.
"""

from __future__ import annotations

import numpy as np

from mjxgrasp.types import Primitives2D, Primitives3D


def _bars(xy, theta, half):
    t = np.stack([np.cos(theta), np.sin(theta)], axis=1) * half
    return np.stack([xy - t, xy + t], axis=1)


def draw_primitives_2d(ax, image, prims: Primitives2D | Primitives3D, length: float = 4.0, sides: bool = True,
                       title: str | None = None):
    """Draw 2D primitives (or the left 2D parents of 3D primitives) over an RGB image."""
    from matplotlib.collections import LineCollection

    ax.imshow(image)
    xy = np.asarray(prims.xy, dtype=float)
    th = np.asarray(prims.theta, dtype=float)
    col = np.asarray(prims.color, dtype=float)
    if len(xy):
        lc = LineCollection(_bars(xy, th, length / 2), colors="yellow", linewidths=2.2)
        ax.add_collection(lc)
        lc2 = LineCollection(_bars(xy, th, length / 2), colors=col[:, 1], linewidths=1.0)
        ax.add_collection(lc2)
        if sides:
            nl = np.stack([-np.sin(th), np.cos(th)], axis=1) * 2.5
            ax.scatter(*(xy + nl).T, s=2, c=col[:, 0], linewidths=0)
            ax.scatter(*(xy - nl).T, s=2, c=col[:, 2], linewidths=0)
    ax.set_xlim(0, image.shape[1])
    ax.set_ylim(image.shape[0], 0)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)


def draw_primitives_3d(ax, prims: Primitives3D, length: float = 0.006, title: str | None = None,
                       color_by: str = "middle", camera_frame: bool = False):
    """Draw 3D primitives as short segments (metres) on a matplotlib 3D axis.

    camera_frame: positions are in the OpenCV camera frame (y down); they are drawn as
    (x, z, -y) so that the plot's vertical axis is "up" in the image."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    p = np.asarray(prims.position, dtype=float)
    d = np.asarray(prims.direction, dtype=float)
    labels = ("x (m)", "y (m)", "z (m)")
    if camera_frame:
        swap = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
        p, d = p @ swap.T, d @ swap.T
        labels = ("x (m)", "z, depth (m)", "-y, up (m)")
    c = np.asarray(prims.color, dtype=float)[:, 1] if color_by == "middle" else color_by
    if len(p):
        inside = np.all(np.abs(p - np.median(p, axis=0)) < 5 * np.percentile(np.abs(p - np.median(p, axis=0)), 95, axis=0) + 1e-6, axis=1)
        p, d = p[inside], d[inside]  # gross outliers would squash the plot (they stay in the data)
        c = c[inside] if not isinstance(c, str) else c
        segs = np.stack([p - d * length / 2, p + d * length / 2], axis=1)
        ax.add_collection3d(Line3DCollection(segs, colors=c, linewidths=1.5))
        lo, hi = np.percentile(p, 5, axis=0), np.percentile(p, 95, axis=0)  # robust to outliers
        mid, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2 * 1.25, 1e-3)
        ax.set_xlim(mid[0] - r, mid[0] + r)
        ax.set_ylim(mid[1] - r, mid[1] + r)
        ax.set_zlim(mid[2] - r, mid[2] + r)
    ax.set_xlabel(labels[0], fontsize=7)
    ax.set_ylabel(labels[1], fontsize=7)
    ax.set_zlabel(labels[2], fontsize=7)
    ax.tick_params(labelsize=6)
    if title:
        ax.set_title(title, fontsize=9)


def figure_1(path, left_image, prims3d: Primitives3D, prims2d: Primitives2D | None = None, right_image=None,
             prims2d_right: Primitives2D | None = None, camera_frame: bool = False, title: str = "",
             fmt: str | None = None):
    """Write a Fig. 1 style PNG: 2D primitives over the image(s) and the 3D primitives.

    Args:
      path: output PNG path.
      left_image: (H, W, 3) RGB of the left camera.
      prims3d: the reconstructed primitives (their left 2D parents are drawn if prims2d is None).
      prims2d, prims2d_right: optional full 2D sets of the left / right image.
      right_image: optional right image (a third panel with prims2d_right).
      camera_frame: positions are in the OpenCV camera frame (view from behind the camera).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 3 if right_image is not None else 2
    fig = plt.figure(figsize=(5.2 * panels, 4.4))
    ax = fig.add_subplot(1, panels, 1)
    src = prims2d if prims2d is not None else prims3d
    draw_primitives_2d(ax, left_image, src, title=f"left: {len(src.xy)} 2D primitives")
    if right_image is not None:
        axr = fig.add_subplot(1, panels, 2)
        if prims2d_right is not None:
            draw_primitives_2d(axr, right_image, prims2d_right, title=f"right: {len(prims2d_right.xy)} 2D primitives")
        else:
            axr.imshow(right_image)
            axr.set_axis_off()
    ax3 = fig.add_subplot(1, panels, panels, projection="3d")
    draw_primitives_3d(ax3, prims3d, title=f"{prims3d.n} 3D primitives", camera_frame=camera_frame)
    ax3.view_init(elev=20, azim=-60) if camera_frame else ax3.view_init(elev=35, azim=-70)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format={"jpg": "jpeg"}.get(fmt, fmt))
    plt.close(fig)
