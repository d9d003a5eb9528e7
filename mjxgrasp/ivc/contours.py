"""Connected contours of an object's edges, filtered by length and curvature energy (IVC sec. 4).

The paper: "Canny is used to produce an edge image from which connected edge segments
(contours) are extracted. Spurious contours are filtered out by restricting their curvature
energy and minimum length." It gives no numbers and no definitions; the choices here:

- Edges. OpenCV Canny (L2 gradient, 3x3 Sobel, thresholds `canny_low`/`canny_high` on the
  gradient magnitude; with the 1 px blur a sharp step of D grey levels gives ~2.7 D, so the
  defaults 20/50 are steps of ~7/~18 levels: the rendered objects' faces differ by more, the
  flat table has none) of the grey image blurred with a Gaussian of `blur_sigma` px; only edges
  inside the object mask dilated by `mask_dilate_px` are kept (the silhouette's edge pixels lie
  on either side of the mask boundary).
- Thinning and linking. The edge map is thinned (Zhang-Suen, so Canny's occasional 2x2 blobs
  and 4-connected corners become one-pixel curves), then linked as a graph of 8-neighbours in
  which a diagonal link is dropped when the two pixels also share an edge 4-neighbour (a
  staircase is then a path, not a triangle). Pixels with three or more links are junctions:
  they are removed, so contours are split at junctions and end next to them. The remaining
  pixels have at most two links: chains with two ends are open contours, cycles closed ones.
  Open chains start at the end with the smaller (y, x); closed ones at their smallest (y, x)
  pixel, before the orientation rule below.
- Smoothing and resampling. Pixel chains are smoothed with a Gaussian of `smooth_px` px along
  the chain (cyclically for closed ones) and resampled every `step_px` px of arc length. The
  tangent angle is the direction of travel, atan2 of the central difference; curvature is the
  derivative of the tangent angle along the arc, 1/px (one-sided at the ends of open contours).
- Corners (issue 27). A chain is cut at its corners before the filters: a sample is a corner
  when the tangent turns by at least `corner_deg` (40 deg) between `corner_window_px` (6 px)
  before and after it, at the largest turn of each run of such samples; the samples within
  `corner_window_px` of a corner are dropped (Canny and the smoothing round a corner there)
  and each piece between corners is a contour of its own (a closed chain with corners becomes
  open pieces). Reading: the paper's contours are "connected edge segments" that are matched
  and then searched for p3 "on the remaining contours" of p1's; without the cut, an object's
  outline is one closed contour running over every face it bounds (a box's top and sides,
  junctions where the inner edges meet it are often a pixel apart and do not split it), so
  no plane can be built from it and a plane through two of its stretches is refused. Cut, a
  polyhedron's outline is its edges, which is what the plane search reasons with. Measured on
  the design split of `scene.generated` (seeds 0-59) only. `corner_deg = 180` restores the
  uncut chains.
- Curvature energy. E = mean of curvature^2 over the samples (1/px^2): the bending energy per
  unit length; a circle of radius r has E = 1/r^2, a straight edge 0, a rectangle's corners add
  about (pi/2)^2 / (2 sqrt(pi) smooth_px) each to the integral, and the pixel grid adds a noise
  floor of ~2e-4 /px^2 (a digitised circle of r = 50 px gives 6e-4 instead of 4e-4). Contours with E > `max_energy`
  (default 1/(6 px)^2) or arc length < `min_length_px` are dropped.
- Orientation. Each contour is ordered so that the image gradient (towards brighter) points, on
  average, to the +90 deg side of the direction of travel (mean sin(gradient - tangent) >= 0;
  in image coordinates, y down, that is the traveller's right on screen). The two views of an
  edge then run the same way (same contrast polarity), which DTW's monotone alignment needs.
- Padding. The bundle holds the C contours that passed, sorted by decreasing arc length, in
  arrays padded to L samples: L is the longest contour's sample count rounded up to a multiple
  of `pad_multiple` (few distinct shapes under jit). Contours longer than `max_points` samples
  are cut into consecutive open pieces of at most `max_points` samples (pieces of a closed
  contour are marked open). Padded entries are zero.
- Gradient direction: atan2 of the bilinearly interpolated Sobel derivatives of the blurred
  image at each sample, rad; it carries the contrast polarity that the tangent does not.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.types import _pytree


@dataclasses.dataclass(frozen=True)
class ContourParams:
    """Parameters of contour extraction (pixels, radians).

    Fields:
      blur_sigma: px, Gaussian blur before Canny and for the gradient direction (0: none).
      canny_low, canny_high: Canny hysteresis thresholds on the L2 gradient magnitude of the
        3x3 Sobel of the 8-bit grey image.
      mask_dilate_px: px, the object mask is dilated by this before it restricts the edges.
      smooth_px: px, Gaussian smoothing of the pixel chains along their arc (0: none).
      step_px: px, arc length between samples.
      min_length_px: px, shortest arc length kept.
      max_energy: 1/px^2, largest curvature energy kept (mean squared curvature).
      max_points: samples, longest piece; longer contours are cut.
      pad_multiple: samples, L is rounded up to a multiple of this.
      corner_deg: deg, a chain is cut where its tangent turns by this much over
        +-`corner_window_px` (180: never).
      corner_window_px: px, half window of the corner turn, and the stretch dropped each side.
    """

    blur_sigma: float = 1.0
    canny_low: float = 20.0
    canny_high: float = 50.0
    mask_dilate_px: int = 3
    smooth_px: float = 1.5
    step_px: float = 2.0
    min_length_px: float = 20.0
    max_energy: float = 1.0 / 36.0
    max_points: int = 256
    pad_multiple: int = 32
    corner_deg: float = 40.0
    corner_window_px: float = 6.0

    def __post_init__(self):
        if not 0 <= self.canny_low <= self.canny_high:
            raise ValueError(f"need 0 <= canny_low <= canny_high, got {self.canny_low}, {self.canny_high}")
        for name in ("blur_sigma", "smooth_px", "min_length_px", "mask_dilate_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.step_px <= 0 or self.max_energy <= 0:
            raise ValueError("step_px and max_energy must be > 0")
        if self.max_points < 4 or self.pad_multiple < 1:
            raise ValueError("max_points must be >= 4 and pad_multiple >= 1")
        if not 0.0 < self.corner_deg <= 180.0 or self.corner_window_px <= 0:
            raise ValueError(f"need 0 < corner_deg <= 180 and corner_window_px > 0, got "
                             f"{self.corner_deg}, {self.corner_window_px}")


@_pytree
class Contours:
    """Contours of one image, padded to L samples (numpy arrays).

    Fields:
      xy: (C, L, 2) float32, px, sample positions in the image (x right, y down).
      tangent: (C, L) float32, rad in (-pi, pi], direction of travel.
      curvature: (C, L) float32, 1/px, d tangent / d arc (positive: turning towards +90 deg).
      gradient: (C, L) float32, rad in (-pi, pi], direction of the image gradient (to brighter).
      length: (C,) int32, number of valid samples (the first `length` of each row).
      closed: (C,) bool, the contour is a cycle (its last sample connects to its first).
      arc_length: (C,) float32, px, arc length (closed: including the closing segment).
      energy: (C,) float32, 1/px^2, curvature energy (mean squared curvature).
    """

    xy: np.ndarray
    tangent: np.ndarray
    curvature: np.ndarray
    gradient: np.ndarray
    length: np.ndarray
    closed: np.ndarray
    arc_length: np.ndarray
    energy: np.ndarray

    @property
    def n(self) -> int:
        return int(self.length.shape[0])

    @property
    def valid(self) -> np.ndarray:
        """(C, L) bool, the valid samples."""
        return np.arange(self.xy.shape[1])[None, :] < np.asarray(self.length)[:, None]


# ---------------------------------------------------------------- edges
def _grey(image) -> np.ndarray:
    import cv2

    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 3:
        if a.dtype != np.uint8:
            a = np.clip(np.round(a * 255.0), 0, 255).astype(np.uint8)
        return cv2.cvtColor(a, cv2.COLOR_RGB2GRAY)
    if a.ndim == 2:
        if a.dtype != np.uint8:
            a = np.clip(np.round(a * 255.0), 0, 255).astype(np.uint8)
        return a
    raise ValueError(f"image must be (H, W, 3) RGB or (H, W) grey, got shape {a.shape}")


def edge_map(image, mask=None, params: ContourParams | None = None):
    """Canny edges restricted to the dilated mask, and the image gradient.

    Args:
      image: (H, W, 3) RGB or (H, W) grey, uint8 or float in [0, 1].
      mask: (H, W) bool object mask, or None for the whole image.
      params: ContourParams.
    Returns:
      (edges (H, W) bool, gx (H, W) float32, gy (H, W) float32): Sobel derivatives of the
      blurred grey image (grey levels / px, x right, y down).
    """
    import cv2

    p = params or ContourParams()
    g = _grey(image)
    if p.blur_sigma > 0:
        g = cv2.GaussianBlur(g, (0, 0), p.blur_sigma)
    edges = cv2.Canny(g, p.canny_low, p.canny_high, apertureSize=3, L2gradient=True) > 0
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != g.shape:
            raise ValueError(f"mask shape {m.shape} differs from the image's {g.shape}")
        if p.mask_dilate_px:
            r = int(p.mask_dilate_px)
            k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
            m = cv2.dilate(m.astype(np.uint8), k) > 0
        edges &= m
    gf = g.astype(np.float32)
    gx = cv2.Sobel(gf, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(gf, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return edges, gx, gy


def thin(edges: np.ndarray) -> np.ndarray:
    """Zhang-Suen thinning of a bool image (to one-pixel 8-connected curves)."""
    img = np.zeros((edges.shape[0] + 2, edges.shape[1] + 2), np.uint8)
    img[1:-1, 1:-1] = edges
    ys, xs = np.nonzero(img)
    if len(ys) == 0:
        return edges.astype(bool)
    y0, y1, x0, x1 = ys.min() - 1, ys.max() + 2, xs.min() - 1, xs.max() + 2
    a = img[y0:y1, x0:x1].copy()
    while True:
        changed = False
        for first in (True, False):
            p = np.pad(a, 1)
            # neighbours P2..P9 clockwise from north
            n = [p[:-2, 1:-1], p[:-2, 2:], p[1:-1, 2:], p[2:, 2:], p[2:, 1:-1], p[2:, :-2], p[1:-1, :-2], p[:-2, :-2]]
            b = sum(x.astype(np.int32) for x in n)
            trans = sum(((n[k] == 0) & (n[(k + 1) % 8] == 1)).astype(np.int32) for k in range(8))
            if first:
                c1 = (n[0] * n[2] * n[4]) == 0
                c2 = (n[2] * n[4] * n[6]) == 0
            else:
                c1 = (n[0] * n[2] * n[6]) == 0
                c2 = (n[0] * n[4] * n[6]) == 0
            rm = (a == 1) & (b >= 2) & (b <= 6) & (trans == 1) & c1 & c2
            if rm.any():
                a[rm] = 0
                changed = True
        if not changed:
            break
    out = np.zeros_like(img)
    out[y0:y1, x0:x1] = a
    return out[1:-1, 1:-1].astype(bool)


_OFFS = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))  # (dx, dy)


def link_edges(edges: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Ordered pixel chains of a thin edge map, split at junctions.

    Args:
      edges: (H, W) bool, one-pixel-wide edges (see `thin`).
    Returns:
      list of (xy (n, 2) int pixel chain in order, closed bool); single pixels included.
    """
    e = np.asarray(edges, dtype=bool)
    h, w = e.shape
    ys, xs = np.nonzero(e)
    n = len(xs)
    if n == 0:
        return []
    idx = np.full((h + 2, w + 2), -1, np.int64)
    idx[ys + 1, xs + 1] = np.arange(n)
    nb = np.stack([idx[ys + 1 + dy, xs + 1 + dx] for dx, dy in _OFFS], axis=1)  # (n, 8)
    for k, (dx, dy) in enumerate(_OFFS):
        if dx and dy:  # diagonal: drop if a shared 4-neighbour is an edge pixel
            shared = (idx[ys + 1, xs + 1 + dx] >= 0) | (idx[ys + 1 + dy, xs + 1] >= 0)
            nb[shared, k] = -1
    deg = (nb >= 0).sum(axis=1)
    junction = deg >= 3
    nb = np.where((nb >= 0) & ~junction[np.maximum(nb, 0)], nb, -1)
    nb[junction] = -1
    adj = [[int(v) for v in row if v >= 0] for row in nb.tolist()]
    seen = junction.tolist()
    chains = []

    def walk(start):
        path = [start]
        seen[start] = True
        prev, cur = -1, start
        while True:
            nxt = [v for v in adj[cur] if v != prev and not seen[v]]
            if not nxt:
                return path, (len(path) > 2 and start in adj[cur])
            prev, cur = cur, nxt[0]
            seen[cur] = True
            path.append(cur)

    order = np.lexsort((xs, ys))  # deterministic: by (y, x)
    for s in order.tolist():  # open chains from an end
        if not seen[s] and len(adj[s]) <= 1:
            path, _ = walk(s)
            chains.append((np.stack([xs[path], ys[path]], 1), False))
    for s in order.tolist():  # what remains are cycles
        if not seen[s]:
            path, closed = walk(s)
            chains.append((np.stack([xs[path], ys[path]], 1), closed))
    return chains


# ---------------------------------------------------------------- geometry of a chain
def _smooth(xy: np.ndarray, sigma: float, closed: bool) -> np.ndarray:
    from scipy.ndimage import gaussian_filter1d

    if sigma <= 0 or len(xy) < 3:
        return xy
    return gaussian_filter1d(xy, sigma, axis=0, mode="wrap" if closed else "nearest")


def resample(xy: np.ndarray, closed: bool, step: float, smooth: float):
    """Smooth a pixel chain and resample it by arc length.

    Args:
      xy: (n, 2) pixel chain. closed: whether it is a cycle.
      step: px between samples. smooth: px, Gaussian sigma along the chain.
    Returns:
      (samples (m, 2), tangent (m,), curvature (m,), arc length px).
    """
    pts = _smooth(np.asarray(xy, dtype=np.float64), smooth, closed)
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    seg = np.hypot(*np.diff(ring, axis=0).T)
    s = np.r_[0.0, np.cumsum(seg)]
    total = float(s[-1])
    if closed:
        m = max(round(total / step), 3)
        t = np.arange(m) * (total / m)
    else:
        m = max(int(np.floor(total / step)) + 1, 1)
        t = np.arange(m) * step
    out = np.stack([np.interp(t, s, ring[:, 0]), np.interp(t, s, ring[:, 1])], 1)
    if m < 2:
        return out, np.zeros(m), np.zeros(m), total
    if closed:
        d = np.roll(out, -1, axis=0) - np.roll(out, 1, axis=0)
    else:
        d = np.gradient(out, axis=0)
    tang = np.arctan2(d[:, 1], d[:, 0])
    ds = total / m if closed else step
    if closed:
        dt = np.angle(np.exp(1j * (np.roll(tang, -1) - np.roll(tang, 1)))) / 2.0
    else:
        u = np.unwrap(tang)
        dt = np.gradient(u) if m > 1 else np.zeros(m)
    return out, tang, dt / ds, total


def corner_pieces(tang: np.ndarray, closed: bool, step: float, corner_deg: float,
                  window_px: float) -> list[tuple[np.ndarray, bool]]:
    """Index runs of a resampled chain between its corners (module docstring).

    Args:
      tang: (m,) tangent angles of the samples, rad. closed: the chain is a cycle.
      step: px between samples. corner_deg, window_px: see `ContourParams`.
    Returns:
      [(indices (k,) int, closed)], in order along the chain: the whole chain when it has
      no corner; else the open pieces between corners (without `window_px` each side).
    """
    m = len(tang)
    k = max(1, int(round(window_px / step)))
    whole = [(np.arange(m), closed)]
    if corner_deg >= 180.0 or m < 2 * k + 3:
        return whole
    i = np.arange(m)
    if closed:
        turn = np.abs(np.angle(np.exp(1j * (tang[(i + k) % m] - tang[(i - k) % m]))))
        hot = turn >= np.radians(corner_deg)
    else:
        turn = np.abs(np.angle(np.exp(1j * (tang[np.minimum(i + k, m - 1)]
                                            - tang[np.maximum(i - k, 0)]))))
        hot = (turn >= np.radians(corner_deg)) & (i >= k) & (i < m - k)
    if not hot.any() or hot.all():
        return whole
    order = np.roll(i, -int(np.argmin(hot))) if closed else i  # closed: start off a corner
    hot_o, turn_o = hot[order], turn[order]
    corners, run = [], []
    for q in range(m + 1):
        if q < m and hot_o[q]:
            run.append(q)
        elif run:
            corners.append(run[int(np.argmax(turn_o[run]))])
            run = []
    if closed:
        spans = list(zip(corners, corners[1:] + [corners[0] + m]))
    else:
        spans = list(zip([-k - 1] + corners, corners + [m + k]))
    out = []
    for lo, hi in spans:
        pos = np.arange(lo + k + 1, hi - k)
        if not closed:
            pos = pos[(pos >= 0) & (pos < m)]
        if pos.size >= 3:
            out.append((order[pos % m], False))
    return out


def _sample_bilinear(img: np.ndarray, xy: np.ndarray) -> np.ndarray:
    import cv2

    pts = xy.astype(np.float32).reshape(1, -1, 2)
    return cv2.remap(img, pts[..., 0], pts[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()


# ---------------------------------------------------------------- the stage
def extract_contours(image, mask=None, params: ContourParams | None = None) -> Contours:
    """Edges -> connected, filtered, oriented and resampled contours (module docstring).

    Args:
      image: (H, W, 3) RGB or (H, W) grey image, uint8 or float in [0, 1].
      mask: (H, W) bool object mask (e.g. `Segmentation.mask`), or None for the whole image.
      params: ContourParams (defaults if None).
    Returns:
      Contours, C >= 1, sorted by decreasing arc length.
    Raises:
      ValueError: bad image or mask, or "no contours" when none passes the filters.

    Example:
      >>> c = extract_contours(frame.left, seg.mask)      # doctest: +SKIP
      >>> c.xy.shape                                      # doctest: +SKIP
      (24, 160, 2)
    """
    p = params or ContourParams()
    edges, gx, gy = edge_map(image, mask, p)
    return contours_from_edges(edges, gx, gy, p)


def contours_from_edges(edges: np.ndarray, gx: np.ndarray, gy: np.ndarray,
                        params: ContourParams | None = None) -> Contours:
    """Thin, link, filter, orient and resample an edge map (the steps after Canny).

    Args:
      edges: (H, W) bool edge map.
      gx, gy: (H, W) float image derivatives (x right, y down) for the gradient direction.
      params: ContourParams.
    Returns:
      Contours (see `extract_contours`).
    Raises:
      ValueError: "no contours" when no chain passes the filters; shapes that differ.
    """
    p = params or ContourParams()
    edges = np.asarray(edges, dtype=bool)
    if edges.ndim != 2 or np.shape(gx) != edges.shape or np.shape(gy) != edges.shape:
        raise ValueError(f"edges, gx and gy must be (H, W) arrays of one shape, got "
                         f"{edges.shape}, {np.shape(gx)}, {np.shape(gy)}")
    gx = np.asarray(gx, dtype=np.float32)
    gy = np.asarray(gy, dtype=np.float32)
    chains = link_edges(thin(edges))
    kept = []
    for xy, closed in chains:
        if (len(xy) - 1) * np.sqrt(2.0) < p.min_length_px or len(xy) < 3:
            continue  # too short whatever its shape
        pts0, tang0, curv0, _ = resample(xy, closed, p.step_px, p.smooth_px)
        for sel, piece_closed in corner_pieces(tang0, closed, p.step_px, p.corner_deg,
                                               p.corner_window_px):
            pts, tang, curv = pts0[sel], tang0[sel], curv0[sel]
            total = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) + (
                float(np.hypot(*(pts[0] - pts[-1]))) if piece_closed else 0.0)
            piece = _oriented(pts, tang, curv, piece_closed, total, gx, gy, p)
            if piece is not None:
                kept.append(piece)
    if not kept:
        raise InputError(f"no contours: none of {len(chains)} edge chains passed the length "
                         f"(>= {p.min_length_px} px) and curvature energy (<= {p.max_energy:.4g} /px^2) filters")
    return _bundle(kept, p)


def _oriented(pts, tang, curv, closed, total, gx, gy, p):
    """A piece that passes the length and energy filters, oriented (module docstring); or None."""
    if total < p.min_length_px or len(pts) < 3:
        return None
    energy = float(np.mean(curv ** 2))
    if energy > p.max_energy:
        return None
    g = np.arctan2(_sample_bilinear(gy, pts), _sample_bilinear(gx, pts))
    if np.mean(np.sin(g - tang)) < 0:  # orientation rule: gradient on the +90 deg side
        # run the other way: tangent + pi, curvature sign flips
        pts, g = pts[::-1].copy(), g[::-1].copy()
        tang = np.angle(-np.exp(1j * tang[::-1]))
        curv = -curv[::-1]
    return (pts, tang, curv, g, closed, total, energy)


def _bundle(kept, p):
    """The padded bundle of the kept pieces (module docstring: padding)."""
    kept.sort(key=lambda k: (-k[5], k[0][0, 1], k[0][0, 0]))
    pieces = []
    for pts, tang, curv, g, closed, total, energy in kept:
        m = len(pts)
        if m <= p.max_points:
            pieces.append((pts, tang, curv, g, closed, total, energy))
            continue
        for a in range(0, m, p.max_points):
            b = min(a + p.max_points, m)
            if b - a < 3:
                continue
            ln = float(np.sum(np.hypot(*np.diff(pts[a:b], axis=0).T)))
            pieces.append((pts[a:b], tang[a:b], curv[a:b], g[a:b], False, ln, float(np.mean(curv[a:b] ** 2))))
    C = len(pieces)
    longest = max(len(k[0]) for k in pieces)
    L = int(np.ceil(longest / p.pad_multiple) * p.pad_multiple)
    xy = np.zeros((C, L, 2), np.float32)
    tg, cv, gr = (np.zeros((C, L), np.float32) for _ in range(3))
    length = np.zeros(C, np.int32)
    for c, (pts, tang, curv, g, _, _, _) in enumerate(pieces):
        m = len(pts)
        xy[c, :m], tg[c, :m], cv[c, :m], gr[c, :m], length[c] = pts, tang, curv, g, m
    return Contours(
        xy=xy, tangent=tg, curvature=cv, gradient=gr, length=length,
        closed=np.array([k[4] for k in pieces], bool),
        arc_length=np.array([k[5] for k in pieces], np.float32),
        energy=np.array([k[6] for k in pieces], np.float32),
    )

