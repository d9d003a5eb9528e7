"""A figure like IVC Fig. 4 for one frame, and the false matches it marks.

`figure_4(path, left, result)`: three panels on the left image: (1) the matched contours (the
wireframe's left pixels, one colour per contour; with ground truth, the false matches circled
in black as in the paper), (2) the grasp-point probability of each 10 x 10 px patch, (3) the
inliers of the five best planes in red, green, blue, cyan, magenta (best first).

`false_matches(wireframe, rig, depth_left)`: a wireframe point is a false match when it lies
more than `tol` (1 cm) from the surface the left camera sees (the point cloud of the rendered
depth map, all pixels): a correct match on a curved silhouette triangulates up to ~1 cm in front
of its own pixel's depth (the two cameras see different rims) but stays on the surface.
"""

from __future__ import annotations

import numpy as np

PLANE_COLOURS = ("red", "green", "blue", "cyan", "magenta")


def false_matches(wireframe, rig, depth_left: np.ndarray, tol: float = 0.01) -> np.ndarray:
    """(P,) bool, wireframe points farther than `tol` [m] from the left depth map's surface."""
    from scipy.spatial import cKDTree

    h, w = depth_left.shape
    v, u = np.mgrid[0:h, 0:w]
    xy = np.stack([u.ravel(), v.ravel()], 1).astype(np.float64)
    d = depth_left.ravel().astype(np.float64)
    ok = np.isfinite(d) & (d > 0)
    cloud = rig.left_to_world(rig.backproject(xy[ok], d[ok]))
    if wireframe.n == 0:
        return np.zeros(0, bool)
    dist, _ = cKDTree(cloud).query(np.asarray(wireframe.points, float))
    return dist > tol


def figure_4(path, left: np.ndarray, result, false_match: np.ndarray | None = None,
             title: str = "") -> None:
    """Write the three-panel figure (module docstring) to `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    wf, pl = result.wireframe, result.planes
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for ax in axes:
        ax.imshow(left)
        ax.set_axis_off()
    cmap = plt.get_cmap("tab20")
    for k, c in enumerate(np.unique(wf.contour)):
        sel = wf.contour == c
        axes[0].plot(wf.xy[sel, 0], wf.xy[sel, 1], ".", ms=2, color=cmap(k % 20))
    n_false = 0
    if false_match is not None and false_match.any():
        n_false = int(false_match.sum())
        axes[0].scatter(wf.xy[false_match, 0], wf.xy[false_match, 1], s=40, facecolors="none",
                        edgecolors="black", linewidths=0.8)
    axes[0].set_title(f"matched contours: {wf.n} points"
                      + (f", {n_false} false matches circled" if false_match is not None else ""),
                      fontsize=9)
    h, w = left.shape[:2]
    prob = np.asarray(result.prob_map)
    axes[1].imshow(prob, extent=(0, prob.shape[1] * (w / prob.shape[1]),
                                 prob.shape[0] * (h / prob.shape[0]), 0),
                   cmap="inferno", alpha=0.6, vmin=0, vmax=1, interpolation="nearest")
    axes[1].set_title("grasp-point probability per 10 x 10 px patch", fontsize=9)
    for k in range(min(len(PLANE_COLOURS), pl.normal.shape[0])):
        sel = np.asarray(pl.inlier[k], bool)
        axes[2].plot(wf.xy[sel, 0], wf.xy[sel, 1], ".", ms=3, color=PLANE_COLOURS[k],
                     label=f"#{k + 1} support {float(pl.support[k]):.3g}")
    if pl.normal.shape[0]:
        axes[2].legend(fontsize=7, loc="lower right")
    axes[2].set_title("the five best planes (red, green, blue, cyan, magenta)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
