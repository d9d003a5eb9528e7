"""Where the head looks: the table plane from the stereo pair, and the most salient region above it.

IVC sec. 3: "figure-ground segmentation by means of fixation on salient points in the visible
scene [9]". The paper's head (ARMAR-III) fixates with its peripheral cameras and segments in
the foveal view; ref. [9] (Bjoerkman & Kragic) finds the table as the dominant plane in
disparity and what stands above it. The paper gives no numbers and no saliency measure. Here,
from the two images alone (the simulator's object poses are never read; its scene convention
gives only the direction of gravity, as a robot's head kinematics would):

1. Table plane (`table_plane`). With the direction `up` known (the rig's world frame; the
   scenes' world is z up): the table's normal is `up` and only its height is measured, from
   sparse edge stereo over the whole image, the vision stage's 3D primitives
   (`mjxgrasp.vision.extract.extract_3d`, sub-pixel edges matched along the epipolar lines).
   Dense block matching cannot do it on the scenes' untextured table: `cv2.StereoSGBM` puts
   the table pixels next to an object at the object's disparity, and only 2-25 % of the
   table pixels it trusts are within 3 mm of the rendered depth (measured on the IVC scenes
   and four clutter seeds, 2 grey levels of noise). The edges where objects stand on the
   table lie on it; every other edge is above it, and mismatches scatter both ways. The table
   is the lowest height with support: of the edge points' heights along `up`, sorted, the
   first whose window of +-`table_tol` holds at least max(`min_table_points`,
   `min_table_frac` * N) points, moved to the densest such window within 2 `table_tol` above
   it, and refined to the median of that window (a 1-D RANSAC: the candidate heights are the
   points themselves, the score their window count, the lowest supported one wins, so that
   object tops with more edges than the table's contact lines do not). On the IVC scenes and
   clutter seeds 1-8 this lands 1.0-3.2 mm above the true table (the edge of an object's
   contact line is seen a pixel above it). A 3D RANSAC of the plane (score: inliers minus
   points below it) found objects' sides on the dense disparities when its normal was free,
   and on these edge points, with the normal held within 20 deg of up, it missed the table
   by 6-24 mm on four of those eight scenes (single objects' contact lines are nearly one
   curve, which leaves the tilt about it free): that is why `up` is used when known.
   Without `up` (a user's own pair, world = left camera), the plane is fitted by seeded 3D
   RANSAC to the trusted dense disparities of the colour background (`segment`), which needs
   a textured table; with too few such pixels there is no plane and no height cue.
2. Regions (`attend`). The foreground components of `segment` (colour, minus pixels on the
   table plane) of at least `min_area_px` pixels. A region *stands above the table* when at
   least `min_above_points` of its 3D evidence points, and at least `min_above_frac` of them,
   are more than `min_height` above the table. Evidence: the edge points whose left pixel lies
   in the region (dilated by `edge_px`: an object's outline is its boundary), or, with fewer
   than `min_above_points` of those, the trusted dense disparities inside it. Shadows and the
   table's own texture have their edges on the plane: they never stand above it. Without a
   table plane every region is a candidate (colour alone).
3. Saliency (`region_saliency`), of each region standing above the table: colour contrast x
   size x compactness, the three cues of a region-based saliency map, each in [0, 1]:
   contrast = mean CIELAB distance (OpenCV 8-bit Lab, /100, clipped to 1) of the region's
   pixels to the table's colour (the mean of the border ring); size = sqrt(area / image
   area); compactness = 4 pi area / perimeter^2 (1 for a disc; OpenCV's contour perimeter of
   the outer boundary), which favours one object over a sprawl of touching ones. Not tuned on
   the evaluation scenes: it was written down before it was run on them.
4. Fixation: the most salient region's innermost pixel (the maximum of its distance
   transform, ties: the first in row-major order), where a head would look at a blob. A
   user's `--fixation` replaces steps 3-4: the region that contains the pixel, else the
   nearest one.

Units: metres, pixels (centre of the top-left pixel at (0, 0)), OpenCV 8-bit Lab.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class AttentionParams:
    """Parameters of the table plane and the attention (metres, pixels).

    Fields:
      table_tol: [m] half width of the height window of the table (step 1).
      min_table_points: [points] fewest edge points at the table's height.
      min_table_frac: [1] ... and at least this share of all edge points.
      min_height: [m] an evidence point this far above the table counts as above it.
      min_above_points: [points] a region needs this many evidence points above the table ...
      min_above_frac: [1] ... and this share of its evidence points above it.
      edge_px: [px] edge points within this of a region belong to its evidence.
    """

    table_tol: float = 0.004
    min_table_points: int = 10
    min_table_frac: float = 0.05
    min_height: float = 0.01
    min_above_points: int = 5
    min_above_frac: float = 0.25
    edge_px: int = 2

    def __post_init__(self):
        for name in ("table_tol", "min_height"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"AttentionParams.{name} must be > 0 m, got {v}")
        for name in ("min_table_frac", "min_above_frac"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"AttentionParams.{name} must be in [0, 1], got {v}")
        for name in ("min_table_points", "min_above_points", "edge_px"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 0):
                raise ValueError(f"AttentionParams.{name} must be an int >= 0, got {v!r}")


def lowest_supported_height(h, tol: float, min_points: int, min_frac: float) -> float:
    """The table's height from point heights along `up` (module docstring, step 1).

    Args:
      h: (N,) heights, metres (NaN ignored).
      tol: window half width, metres.
      min_points, min_frac: a window needs max(min_points, min_frac * N) points.
    Returns:
      The height (median of the chosen window), NaN when no window has the support.
    """
    h = np.sort(np.asarray(h, np.float64)[np.isfinite(h)])
    if h.size == 0:
        return float("nan")
    count = np.searchsorted(h, h + tol, side="right") - np.searchsorted(h, h - tol)
    need = max(int(min_points), math.ceil(min_frac * h.size), 1)
    ok = np.flatnonzero(count >= need)
    if ok.size == 0:
        return float("nan")
    i = int(ok[0])
    j = i + int(np.argmax(count[i:np.searchsorted(h, h[i] + 2 * tol, side="right")]))
    return float(np.median(h[np.abs(h - h[j]) <= tol]))


def edge_points(left, right, rig, min_depth: float, max_depth: float):
    """Sparse 3D edge points of the pair (the vision stage's primitives over the whole image).

    Returns:
      (xy (N, 2) left pixels, X (N, 3) points in the rig's world frame, metres).
    """
    from mjxgrasp.vision.extract import extract_3d
    from mjxgrasp.vision.stereo import StereoParams

    p3 = extract_3d(left, right, rig, stereo=StereoParams(min_depth=min_depth, max_depth=max_depth))
    return np.asarray(p3.xy, np.float64), np.asarray(p3.position, np.float64)


def table_plane(X_world, up, rig, params: AttentionParams | None = None):
    """The table plane from edge points and the up direction (module docstring, step 1).

    Args:
      X_world: (N, 3) edge points in the rig's world frame, metres.
      up: (3,) direction away from the table in the same frame.
      rig: the StereoRig (its world <-> left camera transform).
    Returns:
      (plane (4,) (n, d) of n . X + d = 0 in the LEFT CAMERA frame, n unit, d > 0 (the camera
      on the positive side), NaN if none; table height along up in the world frame, NaN if
      none; (N,) heights of the points above the table, NaN if none).
    """
    p = params or AttentionParams()
    u = np.asarray(up, np.float64).reshape(3)
    u = u / np.linalg.norm(u)
    X = np.asarray(X_world, np.float64).reshape(-1, 3)
    h = X @ u
    h0 = lowest_supported_height(h, p.table_tol, p.min_table_points, p.min_table_frac)
    if not math.isfinite(h0):
        return np.full(4, np.nan), float("nan"), np.full(len(X), np.nan)
    n = rig.T_world_left[:3, :3].T @ u  # world -> left camera
    d = float(u @ rig.T_world_left[:3, 3] - h0)  # the camera's height above the table
    plane = np.r_[n, d] if d > 0 else np.full(4, np.nan)  # a table above the camera: none
    return plane, h0, h - h0


def region_saliency(lab_img, labels, ids, table_lab, image_area: int):
    """Saliency of the regions `ids` of a label image (module docstring, step 3).

    Args:
      lab_img: (H, W, 3) uint8 OpenCV Lab image. labels: (H, W) int region labels.
      ids: (K,) labels to score. table_lab: (3,) the table's Lab colour.
      image_area: pixels of the image.
    Returns:
      (K, 4) float: saliency, contrast, size, compactness.
    """
    import cv2

    out = np.zeros((len(ids), 4))
    lab = lab_img.astype(np.float64)
    for r, k in enumerate(ids):
        m = labels == k
        area = int(m.sum())
        contrast = min(float(np.mean(np.linalg.norm(lab[m] - table_lab, axis=1))) / 100.0, 1.0)
        cs, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        per = max(sum(cv2.arcLength(c, True) for c in cs), 1.0)
        compact = min(4.0 * math.pi * area / per ** 2, 1.0)
        size = math.sqrt(area / image_area)
        out[r] = (contrast * size * compact, contrast, size, compact)
    return out


def innermost_pixel(mask) -> np.ndarray:
    """(2,) float (x, y): the pixel of `mask` farthest from its boundary (ties: row-major first)."""
    import cv2

    m = np.pad(mask.astype(np.uint8), 1)  # the image border is a boundary too
    dist = cv2.distanceTransform(m, cv2.DIST_L2, 5)[1:-1, 1:-1]
    y, x = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return np.array([float(x), float(y)])


def stands_above(labels, ids, edge_xy, edge_h, dense_h, params: AttentionParams | None = None):
    """(K,) bool, (K,) int, (K,) float: whether each region stands above the table, how many
    evidence points it has, and their share above `min_height` (module docstring, step 2).

    Args:
      labels: (H, W) int region labels. ids: (K,) labels.
      edge_xy: (N, 2) left pixels of the edge points; edge_h: (N,) their heights above the
        table (NaN: unknown).
      dense_h: (H, W) heights of the trusted dense disparities (NaN elsewhere).
    """
    import cv2

    p = params or AttentionParams()
    h, w = labels.shape
    px = np.round(np.asarray(edge_xy, np.float64)).astype(np.int64).reshape(-1, 2)
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    px, eh = px[inside], np.asarray(edge_h, np.float64)[inside]
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * p.edge_px + 1, 2 * p.edge_px + 1))
    ok = np.zeros(len(ids), bool)
    n_ev = np.zeros(len(ids), np.int64)
    frac = np.zeros(len(ids))
    for r, k in enumerate(ids):
        m = cv2.dilate((labels == k).astype(np.uint8), kernel).astype(bool)
        ev = eh[m[px[:, 1], px[:, 0]]] if len(px) else np.zeros(0)
        ev = ev[np.isfinite(ev)]
        if ev.size < p.min_above_points:
            ev = dense_h[(labels == k) & np.isfinite(dense_h)]
        above = int(np.sum(ev > p.min_height))
        n_ev[r], frac[r] = ev.size, above / ev.size if ev.size else 0.0
        ok[r] = above >= p.min_above_points and frac[r] >= p.min_above_frac
    return ok, n_ev, frac
