"""Sparse multi-modal 2D primitives along image contours (ERG sec. IV, Fig. 1c-f).

The original system (Krueger et al., refs [4], [20], [21] of ERG) samples primitives at points
of high local amplitude of a quadrature filter and codes orientation, phase, colour and flow.
Choices made here, where the papers give no numbers:

- Filters. One scale: each RGB channel blurred with a Gaussian of width `sigma` (default
  1.5 px), then central differences for the first and second derivatives. Odd response `o = sqrt(2) * sigma * dI/dn`, even response
  `e = -sigma^2 * d2I/dn2` (n = image normal). The local energy is summed over the channels as
  the boundary tensor `B = sum_c 2 sigma^2 g g^T + sigma^4 H H` (g gradient, H Hessian;
  Koethe 2003). With the factor 2 on the odd part, a step edge and a thin line both give a
  single energy maximum across the contour (a plain g g^T + H H gives side lobes beside lines).
  Amplitude `A = sqrt(trace(B) / 3)` is in intensity units: a step of contrast c has A ~ 0.56 c.
- Orientation theta in [0, pi): the principal axis of the sub-pixel edge points within
  `fit_halfwidth` (default 8) traced pixels on both sides along the contour (more accurate than
  the filter's own orientation on aliased rendered edges; the stereo direction needs it); the
  minor eigenvector of B (smoothed with `tensor_sigma`) where fewer than 3 points are there.
- Points of interest: non-maximum suppression of A along the normal (compared with the
  samples 1 and 2 px away on both sides), hysteresis thresholds `low`/`high` on A, sub-pixel
  position by a parabola through A at -1, 0, +1 px along the normal.
- Phase (types.py convention), from the grey image (mean of R, G, B) at the sub-pixel position,
  with the left normal `nl = (-sin theta, cos theta)`: `phase = atan2(o, e)` where
  `o = sqrt(2) sigma dI/dnl` and `e = -sigma^2 d2I/dnl2`. So: 0 = bright line, pi = dark line,
  +pi/2 = step edge brighter on the left side (the side of nl), -pi/2 = brighter on the right.
- Contours: the edge pixels are traced with cv2.findContours; each pixel belongs to the first
  trace that reaches it; traces are cut where they jump. Primitives are taken every
  `spacing` px of arc length (default 5), centred on each contour piece; pieces shorter than
  `min_length` px are dropped. `contour_id` numbers the pieces; the primitives of one piece
  are consecutive rows, in order along it (stereo matching and the ground-truth directions use
  this order).
- Colour: RGB in [0, 1] of the image smoothed with `sigma`, bilinear at `color_offset` px
  (default 3) on the left (+nl) and right (-nl) side and at the primitive itself (middle).
- Neighbours: the previous and next primitive on the same contour piece (K = 2) when their
  collinearity `1 - |sin((|a_i| + |a_j|) / 2)|` (docs/readings.md sec. 2) is at least `col_min`
  (default 0.85, about 8.6 deg mean angle to the joining line); -1 otherwise.
- Flow: cv2.calcOpticalFlowPyrLK from this image to `next_image` (px/frame); zeros without a
  second frame or where tracking fails (LK's status 0: often on straight edges far from
  corners, where only the normal component of the motion is defined, the aperture problem).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.types import Primitives2D

_SQRT2 = np.sqrt(2.0)


@dataclasses.dataclass(frozen=True)
class PrimitiveParams:
    """Parameters of the 2D extraction (units: pixels, intensities in [0, 1])."""

    sigma: float = 1.5  # px, scale of the Gaussian-derivative quadrature filters
    tensor_sigma: float = 1.5  # px, smoothing of the boundary tensor for the orientation
    low: float = 0.02  # amplitude, hysteresis low threshold (step contrast ~0.036)
    high: float = 0.045  # amplitude, hysteresis high threshold (step contrast ~0.08)
    spacing: float = 5.0  # px of arc length between primitives
    min_length: float = 8.0  # px, shortest contour piece kept
    color_offset: float = 3.0  # px from the contour where the side colours are read
    col_min: float = 0.85  # collinearity needed for a neighbour link
    flow_window: int = 15  # px, Lucas-Kanade window
    fit_halfwidth: int = 8  # traced pixels on each side used to fit the orientation


def as_rgb_float(image, name: str = "image") -> np.ndarray:
    """Validate an RGB image and return it as float32 (H, W, 3) in [0, 1]."""
    a = np.asarray(image)
    if a.size == 0 or a.ndim < 2 or min(a.shape[:2]) == 0:
        raise ValueError(f"{name} is empty (shape {a.shape})")
    if a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 1):
        raise ValueError(f"{name} is grayscale {a.shape}: a colour image (H, W, 3) is needed for the colour modality")
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"{name} must be an (H, W, 3) RGB image, got shape {a.shape}")
    a = a[..., :3]
    if min(a.shape[:2]) < 16:
        raise ValueError(f"{name} is too small ({a.shape[1]}x{a.shape[0]} px); at least 16x16 is needed")
    if a.dtype == np.uint8:
        return a.astype(np.float32) / 255.0
    if a.dtype == np.uint16:
        return a.astype(np.float32) / 65535.0
    if np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or inf")
        return np.clip(a, 0.0, 1.0).astype(np.float32)
    raise ValueError(f"{name} has unsupported dtype {a.dtype} (uint8, uint16 or float in [0, 1])")


_DX = np.array([[-0.5, 0.0, 0.5]], np.float32)
_DXX = np.array([[1.0, -2.0, 1.0]], np.float32)
_DXY = np.array([[0.25, 0.0, -0.25], [0.0, 0.0, 0.0], [-0.25, 0.0, 0.25]], np.float32)


def _derivatives(img: np.ndarray, sigma: float):
    """Ix, Iy, Ixx, Ixy, Iyy of a float32 image (any channels) at scale sigma.

    Gaussian blur, then central differences (exact on ramps and parabolas; half the time of
    five separable Gaussian-derivative filters)."""
    import cv2

    g = cv2.GaussianBlur(img, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
    f = lambda k: cv2.filter2D(g, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
    return (f(_DX), f(_DX.T), f(_DXX), f(_DXY), f(_DXX.T)), g


def _remap(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Fast bilinear samples (cv2.remap, 1/32 px weights) of a 2D float32 image."""
    import cv2

    if x.size == 0:
        return np.zeros(0, np.float32)
    n = x.size
    cols = 1024  # remap maps must stay below 32767 columns
    rows = -(-n // cols)
    mx = np.zeros(rows * cols, np.float32)
    my = np.zeros(rows * cols, np.float32)
    mx[:n], my[:n] = x, y
    out = cv2.remap(img, mx.reshape(rows, cols), my.reshape(rows, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.ravel()[:n]


def _bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of an (H, W) or (H, W, C) array at float coordinates (clamped)."""
    h, w = img.shape[:2]
    x = np.clip(x, 0, w - 1.001)
    y = np.clip(y, 0, h - 1.001)
    x0 = np.floor(x).astype(np.intp)
    y0 = np.floor(y).astype(np.intp)
    fx, fy = x - x0, y - y0
    if img.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    a = img[y0, x0] * (1 - fx) + img[y0, x0 + 1] * fx
    b = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x0 + 1] * fx
    return a * (1 - fy) + b * fy


def _edge_mask(rgb: np.ndarray, p: PrimitiveParams):
    """Thin edge mask, amplitude map, smoothed tensor (Bxx, Bxy, Byy) and the derivatives."""
    import cv2

    s = p.sigma
    ders, blurred = _derivatives(rgb, s)
    ix, iy, ixx, ixy, iyy = ders
    third = np.full((1, 3), 1.0 / 3.0, np.float32)
    csum = lambda u, v: cv2.transform(cv2.multiply(u, v), third)  # mean over channels of u * v
    a, b = 2 * s * s, s**4
    hxy = csum(ixy, ixy)
    bxx = a * csum(ix, ix) + b * (csum(ixx, ixx) + hxy)
    byy = a * csum(iy, iy) + b * (csum(iyy, iyy) + hxy)
    bxy = a * csum(ix, iy) + b * csum(ixy, cv2.add(ixx, iyy))
    amp = np.sqrt(np.maximum(bxx + byy, 0.0))
    if p.tensor_sigma > 0:
        k = int(np.ceil(3 * p.tensor_sigma)) * 2 + 1
        bxx, bxy, byy = (cv2.GaussianBlur(t, (k, k), p.tensor_sigma) for t in (bxx, bxy, byy))
    h, w = amp.shape
    border = int(np.ceil(2 * s)) + 2
    cand = amp > p.low
    cand[:border] = cand[-border:] = False
    cand[:, :border] = cand[:, -border:] = False
    ys, xs = np.nonzero(cand)
    phi = 0.5 * np.arctan2(2 * bxy[ys, xs], bxx[ys, xs] - byy[ys, xs])  # normal direction
    nx, ny = np.cos(phi), np.sin(phi)
    a0 = amp[ys, xs]
    keep = np.ones(a0.shape, bool)
    for k in (1.0, 2.0):
        ap = _remap(amp, xs + k * nx, ys + k * ny)
        am = _remap(amp, xs - k * nx, ys - k * ny)
        keep &= (a0 >= ap) & (a0 > am) if k == 1.0 else (a0 >= ap) & (a0 >= am)
    mask_low = np.zeros((h, w), np.uint8)
    mask_low[ys[keep], xs[keep]] = 1
    n, labels = cv2.connectedComponents(mask_low, connectivity=8)
    strong = labels[ys[keep], xs[keep]][a0[keep] > p.high]
    good = np.zeros(n, bool)
    good[strong] = True
    good[0] = False
    mask = good[labels]
    return mask, amp, (bxx, bxy, byy), ders, blurred


def _trace(mask: np.ndarray, p: PrimitiveParams):
    """Trace a thin edge mask into chains and sample them every `spacing` px.

    Returns (pts (P, 2) int traced pixels in chain order, chain (P,) chain id, samples (N,)
    indices into pts, piece (N,) contour-piece id of each sample)."""
    empty = (np.zeros((0, 2), np.intp), np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0, np.intp))
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return empty
    pts = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(np.intp)
    cid = np.repeat(np.arange(len(contours)), [len(c) for c in contours])
    lin = pts[:, 1] * mask.shape[1] + pts[:, 0]
    _, first = np.unique(lin, return_index=True)
    first.sort()  # each pixel kept once, by the first trace reaching it, in trace order
    pts, cid = pts[first], cid[first]
    step = np.zeros(len(pts))
    step[1:] = np.hypot(*(pts[1:] - pts[:-1]).T)
    brk = np.ones(len(pts), bool)
    brk[1:] = (cid[1:] != cid[:-1]) | (step[1:] > 1.5)
    step[brk] = 0.0
    chain = np.cumsum(brk) - 1
    s_cum = np.cumsum(step)
    start = np.flatnonzero(brk)
    s = s_cum - s_cum[start][chain]  # arc length within the chain
    length = np.maximum.reduceat(s, start)
    n_samp = np.floor(length / p.spacing).astype(np.intp) + 1
    margin = (length - (n_samp - 1) * p.spacing) / 2
    rel = s - margin[chain]
    ok = (rel >= -1e-9) & (length[chain] >= p.min_length)
    bucket = np.floor(rel / p.spacing + 1e-9).astype(np.intp)
    key = chain.astype(np.int64) * (1 << 31) + bucket
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return empty
    kk = key[idx]
    firsts = idx[np.r_[True, kk[1:] != kk[:-1]]]
    chain_s = chain[firsts]
    _, piece = np.unique(chain_s, return_inverse=True)
    return pts, chain, firsts, piece.astype(np.intp)


def _collinearity(xy_i, th_i, xy_j, th_j):
    """docs/readings.md sec. 2: 1 - |sin((|a_i| + |a_j|) / 2)|, a = angle to the joining line."""
    d = xy_j - xy_i
    ang = np.arctan2(d[:, 1], d[:, 0])

    def alpha(th):
        a = np.mod(th - ang, np.pi)
        return np.minimum(a, np.pi - a)

    return 1.0 - np.abs(np.sin((alpha(th_i) + alpha(th_j)) / 2))


def extract_primitives(image, params: PrimitiveParams | None = None, next_image=None) -> Primitives2D:
    """Extract sparse 2D primitives from one RGB image.

    Args:
      image: (H, W, 3) RGB, uint8 or float in [0, 1].
      params: PrimitiveParams (defaults if None).
      next_image: optional next frame (same size) for optical flow.

    Returns:
      Primitives2D with numpy arrays (see mjxgrasp.types), N primitives, K = 2 neighbours.
    """
    import cv2

    p = params or PrimitiveParams()
    rgb = as_rgb_float(image)
    if next_image is not None:
        nxt = as_rgb_float(next_image, "next_image")
        if nxt.shape != rgb.shape:
            raise ValueError(f"next_image has size {nxt.shape[1]}x{nxt.shape[0]}, image {rgb.shape[1]}x{rgb.shape[0]}")
    mask, amp, (bxx, bxy, byy), ders, smooth = _edge_mask(rgb, p)
    pts, chain, samp, piece = _trace(mask, p)
    n = len(samp)
    # sub-pixel position of every traced pixel: parabola through A at -1, 0, +1 px along the normal
    x0, y0 = pts[:, 0].astype(np.float64), pts[:, 1].astype(np.float64)
    phi = 0.5 * np.arctan2(2 * bxy[pts[:, 1], pts[:, 0]], bxx[pts[:, 1], pts[:, 0]] - byy[pts[:, 1], pts[:, 0]])
    nx, ny = np.cos(phi), np.sin(phi)
    am, a0, ap = (_bilinear(amp, x0 + k * nx, y0 + k * ny) for k in (-1.0, 0.0, 1.0))
    den = am - 2 * a0 + ap
    delta = np.where(den < -1e-12, 0.5 * (am - ap) / np.where(den < -1e-12, den, -1.0), 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    sx, sy = x0 + delta * nx, y0 + delta * ny
    x, y = sx[samp], sy[samp]
    # orientation: principal axis of the sub-pixel points within +-fit_halfwidth traced pixels
    # of the same chain (fallback: the boundary tensor where fewer than 3 points)
    off = np.arange(-p.fit_halfwidth, p.fit_halfwidth + 1)
    win = samp[:, None] + off
    inside = (win >= 0) & (win < len(pts))
    win = np.clip(win, 0, max(len(pts) - 1, 0))
    wmask = inside & (chain[win] == chain[samp][:, None]) if n else inside
    cnt = wmask.sum(axis=1)
    wx, wy = np.where(wmask, sx[win], 0.0), np.where(wmask, sy[win], 0.0)
    mx, my = wx.sum(1) / np.maximum(cnt, 1), wy.sum(1) / np.maximum(cnt, 1)
    dx, dy = np.where(wmask, sx[win] - mx[:, None], 0.0), np.where(wmask, sy[win] - my[:, None], 0.0)
    cxx, cyy, cxy = (dx * dx).sum(1), (dy * dy).sum(1), (dx * dy).sum(1)
    th_fit = 0.5 * np.arctan2(2 * cxy, cxx - cyy)
    txx, txy, tyy = (_bilinear(t, x, y) for t in (bxx, bxy, byy))
    th_tensor = 0.5 * np.arctan2(2 * txy, txx - tyy) + np.pi / 2
    theta = np.mod(np.where(cnt >= 3, th_fit, th_tensor), np.pi)
    theta = np.where(theta >= np.pi, 0.0, theta)
    lx, ly = -np.sin(theta), np.cos(theta)  # left normal
    # phase from the grey image (mean of the channels: its derivatives are the channel means)
    s = p.sigma
    gx, gy, gxx, gxy, gyy = (_bilinear(d, x, y).mean(axis=1) for d in ders)
    odd = _SQRT2 * s * (gx * lx + gy * ly)
    even = -(s**2) * (gxx * lx * lx + 2 * gxy * lx * ly + gyy * ly * ly)
    phase = np.arctan2(odd, even)
    # colours
    d = p.color_offset
    color = np.stack(
        [_bilinear(smooth, x + d * lx, y + d * ly), _bilinear(smooth, x, y), _bilinear(smooth, x - d * lx, y - d * ly)],
        axis=1,
    ).clip(0.0, 1.0)
    xy = np.stack([x, y], axis=1)
    # neighbours: previous / next sample of the same piece, if collinear enough
    nb = np.full((n, 2), -1, dtype=np.int64)
    if n > 1:
        same = piece[1:] == piece[:-1]
        i, j = np.arange(n - 1), np.arange(1, n)
        col = _collinearity(xy[i], theta[i], xy[j], theta[j])
        dist = np.hypot(*(xy[j] - xy[i]).T)
        link = same & (col >= p.col_min) & (dist <= 2.5 * p.spacing)
        nb[j[link], 0] = i[link]
        nb[i[link], 1] = j[link]
    flow = np.zeros((n, 2))
    if next_image is not None and n:
        g0 = (rgb.mean(axis=2) * 255).astype(np.uint8)
        g1 = (nxt.mean(axis=2) * 255).astype(np.uint8)
        p0 = xy.astype(np.float32).reshape(-1, 1, 2)
        p1, st, _ = cv2.calcOpticalFlowPyrLK(g0, g1, p0, None, winSize=(p.flow_window, p.flow_window), maxLevel=3)
        ok = st.ravel() == 1
        flow[ok] = (p1 - p0).reshape(-1, 2)[ok]
    return Primitives2D(
        xy=xy, theta=theta, phase=phase, color=color.astype(np.float64), flow=flow,
        neighbors=nb, contour_id=piece.astype(np.int64),
    )
