"""Shape context of contour samples, accumulated per image patch (IVC sec. 5, Fig. 3).

Input: 2D contour polylines in pixels (x right, y down), whatever produced them (Canny and
`cv2.findContours`, DTW-matched contours, a projected wireframe), either as a list of (n_i, 2)
arrays or as a padded (C, L, 2) array with per-contour lengths. Output: the descriptor of
each of N samples (`ShapeContexts`) and a grid of patch features (`PatchFeatures`).

Pipeline (both stages jitted; the host only validates and flattens the polylines):
1. Sampling. The contours are one set: N samples are spaced uniformly in arc length over
   all of them together, at arc positions (k + 1/2) L / N, k = 0..N-1, L the total length
   (deterministic: no random sampling, so the same contours give the same features). A
   polyline is open unless `closed` marks it (or it repeats its first point at the end).
2. Tangent at each sample: the chord between the contour points `tangent_px` arc-length
   pixels before and after it (clamped to the contour's ends), which smooths the 45-degree
   steps of pixel chains. An edge has no direction, so the sign is fixed by the shape itself:
   the tangent is turned so that the mean of all samples lies on its left
   (`cross(t, mean - x) >= 0`). This keeps the descriptor invariant to rotation and to the
   direction in which a contour was traversed.
3. Histogram of sample i (Belongie et al. 2002): the vectors to the other N - 1 samples in
   log-polar bins. Angles are measured from the tangent of sample i (the paper calls the
   descriptor rotation invariant and draws the tangents in Fig. 3a), 12 bins of 30 degrees
   counter-clockwise in image coordinates (x right, y down), bin k centred on k x 30 degrees
   from the tangent (bin 0 covers [-15, 15) degrees): samples on the same straight edge lie
   exactly along the tangent, and would flip between bins if a bin edge were there. Radii are
   divided by the mean distance over all sample pairs (scale invariance), 5 bins with
   log-spaced edges from `r_inner` = 1/8 to `r_outer` = 2 (Belongie's values); samples
   nearer than 1/8 fall in the first bin, samples at `r_outer` or beyond are not counted.
   Each bin holds the fraction of the N - 1 other samples that fall in it (a sample's
   histogram sums to at most 1, so it does not depend on N). The samples and the radius
   unit are shared by all contours given together: pass one segmented object's contours,
   as the paper does (contours of several objects would describe them as one shape).
4. Patch features: the image is cut into `patch_px` = 10 px square patches (row p covers
   y in [10 p, 10 p + 10)); the last row/column of patches may stick out of the image. The
   histograms of the samples inside a patch are summed; then for each scale s in (1, 3, 5)
   the s x s patches centred at the patch are summed (zeros outside the grid), and the sum is
   divided by the number of samples in that window: each 60-value block is the mean
   histogram of the samples in its window (zeros where the window has none; the counts are
   kept in `PatchFeatures.count`). Blocks are concatenated smallest scale first, each block
   angle-major (`hist.reshape(-1)` of an (12, 5) histogram): F = 3 x 60 = 180 values.
   Samples outside the image belong to no patch but still shape the other histograms.
   Only the per-sample histograms are rotation and scale invariant; the patch grid is fixed
   in pixels, so patch features are invariant to translations by whole patches.

Shapes are static: N is `ShapeContextConfig.n_samples`; the flattened polyline points are
padded to a power of two (at least 4096, more than the contours of one object's view have)
with `seg_valid` False, so frames with different contour counts and lengths reuse one
compiled program. Computation is float32 by default,
float64 under `jax.enable_x64`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.types import Array, _pytree, static

_MIN_POINTS = 4096  # smallest padded polyline buffer (points): one program for most frames


@dataclasses.dataclass(frozen=True)
class ShapeContextConfig:
    """Constants of the descriptor (hashable: a static argument of the jitted stages).

    Fields (units in brackets):
      n_samples: [samples] N, samples taken over all contours together.
      n_angle: [bins] angle bins over the circle, bin 0 centred on the sample's tangent.
      n_radius: [bins] log-radius bins.
      r_inner: [mean pair distance] upper edge of the first radius bin is the first log-spaced
        edge above r_inner; nearer samples also go to the first bin.
      r_outer: [mean pair distance] samples at this distance or farther are not counted.
      tangent_px: [px] half arc-length window of the tangent chord.
      patch_px: [px] side of a square image patch.
      scales: [patches] odd window sides at which patch histograms are accumulated.
    """

    n_samples: int = 400
    n_angle: int = 12
    n_radius: int = 5
    r_inner: float = 0.125
    r_outer: float = 2.0
    tangent_px: float = 3.0
    patch_px: int = 10
    scales: tuple[int, ...] = (1, 3, 5)

    def __post_init__(self):
        for name in ("n_samples", "n_angle", "n_radius", "patch_px"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        if self.n_samples < 2:
            raise ValueError(f"n_samples must be >= 2, got {self.n_samples}")
        if not 0.0 < self.r_inner < self.r_outer:
            raise ValueError(f"need 0 < r_inner < r_outer, got {self.r_inner}, {self.r_outer}")
        if not self.tangent_px > 0.0:
            raise ValueError(f"tangent_px must be > 0, got {self.tangent_px}")
        scales = tuple(self.scales)
        if not scales or any((not isinstance(s, (int, np.integer))) or s < 1 or s % 2 == 0
                             for s in scales):
            raise ValueError(f"scales must be odd positive ints, got {self.scales!r}")
        object.__setattr__(self, "scales", tuple(int(s) for s in scales))

    @property
    def n_bins(self) -> int:
        """Values in one histogram (n_angle * n_radius)."""
        return self.n_angle * self.n_radius

    @property
    def n_features(self) -> int:
        """F, values in one patch feature (n_bins * len(scales))."""
        return self.n_bins * len(self.scales)

    def radius_edges(self) -> np.ndarray:
        """(n_radius + 1,) bin edges in units of the mean pair distance."""
        return np.geomspace(self.r_inner, self.r_outer, self.n_radius + 1)

    def to_dict(self) -> dict:
        """Plain dict (JSON-able) of the fields."""
        d = dataclasses.asdict(self)
        d["scales"] = list(self.scales)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ShapeContextConfig:
        """Inverse of `to_dict`; unknown keys are a ValueError naming them."""
        known = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(d) - known)
        if bad:
            raise ValueError(f"unknown ShapeContextConfig fields: {', '.join(bad)}")
        d = dict(d)
        if "scales" in d:
            d["scales"] = tuple(d["scales"])
        return cls(**d)


DEFAULT_CONFIG = ShapeContextConfig()


@_pytree
class ShapeContexts:
    """The N contour samples of one image and their log-polar histograms.

    Fields:
      xy: (N, 2) float, sample position, px (x right, y down).
      tangent: (N, 2) float, unit tangent, turned so that the samples' mean lies on its left.
      hist: (N, n_angle, n_radius) float, fraction of the other N - 1 samples in each bin.
      mean_dist: () float, px, mean distance over all sample pairs (the radius unit).
    """

    xy: Array
    tangent: Array
    hist: Array
    mean_dist: Array


@_pytree
class PatchFeatures:
    """Shape-context features of the image patches.

    Fields:
      features: (Hp, Wp, F) float, per scale the mean histogram of the samples in the s x s
        patches centred here, scales concatenated (see the module docstring).
      count: (Hp, Wp, S) int, samples in the window of each of the S scales.
      has_samples: (Hp, Wp) bool, the patch itself holds at least one sample (the patches a
        classifier should be asked about).
      patch_px: static int, side of a patch in px; patch (r, c) covers
        x in [c p, c p + p), y in [r p, r p + p).
    """

    features: Array
    count: Array
    has_samples: Array
    patch_px: int = static(10)


# ---------------------------------------------------------------- host-side input handling


def flatten_contours(contours, lengths=None, closed=None) -> tuple[np.ndarray, np.ndarray]:
    """Validate contour polylines and flatten them into one padded point buffer.

    Args:
      contours: a sequence of (n_i, 2) arrays of px positions (n_i >= 2), or a padded
        (C, L, 2) array together with `lengths` (rows of length 0 are skipped).
      lengths: (C,) int, valid points of each row of a padded array (None for a sequence, or
        for a (C, L, 2) array whose rows are all full).
      closed: (C,) bool, contours whose last point connects to their first (the closing
        segment is added); None: all open.

    Returns:
      points: (P, 2) float64, all contour points one after the other, padded by repeating the
        last point up to P = the next power of two >= max(4096, total points).
      seg_valid: (P,) bool, True where the segment from point k to point k + 1 belongs to a
        contour (False at each contour's last point and in the padding).

    Raises:
      ValueError: no contour, a contour with fewer than 2 points, a wrong shape, non-finite
        coordinates, or zero total length (the offending contour is named).
    """
    if isinstance(contours, np.ndarray) or hasattr(contours, "shape"):
        arr = np.asarray(contours, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[-1] != 2:
            raise ValueError(f"padded contours must be (C, L, 2), got shape {arr.shape}")
        if lengths is None:
            lengths = np.full(arr.shape[0], arr.shape[1])
        lengths = np.asarray(lengths)
        if lengths.shape != (arr.shape[0],) or not np.issubdtype(lengths.dtype, np.integer):
            raise ValueError(f"lengths must be ({arr.shape[0]},) ints, got {lengths.shape} "
                             f"{lengths.dtype}")
        if np.any((lengths < 0) | (lengths > arr.shape[1])):
            raise ValueError(f"lengths must be in [0, {arr.shape[1]}], got {lengths}")
        polys = [arr[i, : int(n)] for i, n in enumerate(lengths)]  # rows of length 0: padding
    else:
        if lengths is not None:
            raise ValueError("lengths is only for a padded (C, L, 2) array")
        polys = []
        for i, c in enumerate(contours):
            c = np.asarray(c, dtype=np.float64)
            if c.ndim == 3 and c.shape[1] == 1:  # cv2.findContours layout (n, 1, 2)
                c = c[:, 0]
            if c.ndim != 2 or c.shape[1] != 2:
                raise ValueError(f"contour {i}: expected (n, 2) points, got shape {c.shape}")
            polys.append(c)
    if closed is not None:
        closed = np.asarray(closed)
        if closed.shape != (len(polys),):
            raise ValueError(f"closed must be ({len(polys)},) bools, got shape {closed.shape}")
        polys = [np.vstack([c, c[:1]]) if cl and len(c) else c for c, cl in zip(polys, closed)]
    if lengths is not None:
        polys = [c for c in polys if len(c)]
    if not polys:
        raise ValueError("no contours given")
    for i, c in enumerate(polys):
        if len(c) < 2:
            raise ValueError(f"contour {i}: needs at least 2 points, got {len(c)}")
        if not np.all(np.isfinite(c)):
            raise ValueError(f"contour {i}: non-finite coordinates")
    pts = np.concatenate(polys)
    valid = np.concatenate([np.r_[np.ones(len(c) - 1, bool), False] for c in polys])
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1) * valid[:-1]
    if not seg_len.sum() > 0.0:
        raise ValueError("contours have zero total length")
    p = max(_MIN_POINTS, 1 << (len(pts) - 1).bit_length())
    pad = p - len(pts)
    pts = np.concatenate([pts, np.repeat(pts[-1:], pad, axis=0)])
    valid = np.concatenate([valid, np.zeros(pad, bool)])
    return pts, valid


def _check_image_size(image_size) -> tuple[int, int]:
    try:
        h, w = (int(v) for v in image_size)
    except (TypeError, ValueError):
        raise ValueError(f"image_size must be (height, width), got {image_size!r}") from None
    if h < 1 or w < 1 or (h, w) != tuple(image_size):
        raise ValueError(f"image_size must be two positive ints (height, width), got {image_size!r}")
    return h, w


def grid_shape(image_size, patch_px: int = DEFAULT_CONFIG.patch_px) -> tuple[int, int]:
    """(Hp, Wp): patches covering an image of `image_size` = (height, width) px."""
    h, w = _check_image_size(image_size)
    return -(-h // patch_px), -(-w // patch_px)


# ---------------------------------------------------------------- jitted stages


def _interp(points, cum, s, j_lo=0, j_hi=None):
    """Positions at arc lengths `s` (M,) along the flattened polylines, on segments
    j_lo..j_hi (M,) (a contour's own segments: at a contour's end the arc length equals
    that of the next contour's start)."""
    p = points.shape[0]
    j = jnp.clip(jnp.searchsorted(cum, s, side="right") - 1, 0, p - 2)
    j = jnp.clip(j, j_lo, p - 2 if j_hi is None else j_hi)
    seg = points[j + 1] - points[j]
    length = cum[j + 1] - cum[j]
    t = jnp.where(length > 0, (s - cum[j]) / jnp.where(length > 0, length, 1.0), 0.0)
    return points[j] + t[:, None] * seg, j


@functools.partial(jax.jit, static_argnames=("config",))
def _describe(points, seg_valid, config: ShapeContextConfig) -> ShapeContexts:
    n = config.n_samples
    dtype = points.dtype
    seg_len = jnp.linalg.norm(points[1:] - points[:-1], axis=1) * seg_valid[:-1]
    cum = jnp.concatenate([jnp.zeros(1, dtype), jnp.cumsum(seg_len)])
    total = cum[-1]
    s = (jnp.arange(n, dtype=dtype) + 0.5) * (total / n)
    xy, j = _interp(points, cum, s)  # s is inside an arc: j is a segment of positive length
    # First and last point of each point's contour: a contour starts at point 0 or after a
    # point whose segment is invalid, and ends at the first point with an invalid segment.
    idx = jnp.arange(points.shape[0])
    is_start = jnp.concatenate([jnp.ones(1, bool), ~seg_valid[:-1]])
    first = jax.lax.cummax(jnp.where(is_start, idx, 0))
    last = jax.lax.cummin(jnp.where(~seg_valid, idx, points.shape[0] - 1), reverse=True)
    f, l = first[j], last[j]
    h = config.tangent_px
    a, _ = _interp(points, cum, jnp.clip(s - h, cum[f], cum[l]), f, l - 1)
    b, _ = _interp(points, cum, jnp.clip(s + h, cum[f], cum[l]), f, l - 1)
    chord = b - a
    norm = jnp.linalg.norm(chord, axis=1, keepdims=True)
    tangent = jnp.where(norm > 0, chord / jnp.where(norm > 0, norm, 1.0), jnp.array([1.0, 0.0], dtype))
    to_mean = xy.mean(0) - xy
    cross = tangent[:, 0] * to_mean[:, 1] - tangent[:, 1] * to_mean[:, 0]
    tangent = jnp.where((cross < 0)[:, None], -tangent, tangent)

    d = xy[None, :, :] - xy[:, None, :]  # (N, N, 2): from sample i to sample j
    r = jnp.linalg.norm(d, axis=2)
    off_diag = ~jnp.eye(n, dtype=bool)
    mean_dist = jnp.sum(jnp.where(off_diag, r, 0.0)) / (n * (n - 1))
    rn = r / jnp.where(mean_dist > 0, mean_dist, 1.0)
    edges = jnp.asarray(config.radius_edges(), dtype)
    r_bin = jnp.sum(rn[..., None] >= edges[1:-1], axis=-1)
    ang = jnp.arctan2(d[..., 1], d[..., 0]) - jnp.arctan2(tangent[:, 1], tangent[:, 0])[:, None]
    # half a bin of offset: bin 0 is centred on the tangent, so neighbours on the same
    # straight edge (exactly at 0 or pi) sit mid-bin instead of on a bin edge
    ang = jnp.mod(ang + math.pi / config.n_angle, 2 * math.pi)
    a_bin = jnp.clip(jnp.floor(ang * (config.n_angle / (2 * math.pi))).astype(jnp.int32),
                     0, config.n_angle - 1)
    counted = off_diag & (rn < config.r_outer)
    w = counted.astype(dtype) / (n - 1)
    # one flat bin per (sample, angle, radius): a segment sum is ~7x faster on CPU than a
    # one-hot contraction
    flat = (jnp.arange(n)[:, None] * config.n_angle + a_bin) * config.n_radius + r_bin
    hist = jax.ops.segment_sum(w.reshape(-1), flat.reshape(-1), num_segments=n * config.n_bins)
    hist = hist.reshape(n, config.n_angle, config.n_radius)
    return ShapeContexts(xy=xy, tangent=tangent, hist=hist, mean_dist=mean_dist)


def _box_sum(x, s: int):
    """Sum over the s x s window centred at each cell of (Hp, Wp, K) `x`, zeros outside
    (separable shifted sums: several times faster on CPU than lax.reduce_window here)."""
    hp, wp = x.shape[:2]
    k = s // 2
    xp = jnp.pad(x, ((k, k), (k, k), (0, 0)))
    rows = sum(xp[i:i + hp] for i in range(s))
    return sum(rows[:, j:j + wp] for j in range(s))


@functools.partial(jax.jit, static_argnames=("grid", "config"))
def _patches(xy, hist, grid: tuple[int, int], config: ShapeContextConfig) -> PatchFeatures:
    hp, wp = grid
    p = config.patch_px
    cell = jnp.floor(xy / p).astype(jnp.int32)
    inside = (cell[:, 0] >= 0) & (cell[:, 0] < wp) & (cell[:, 1] >= 0) & (cell[:, 1] < hp)
    flat = jnp.where(inside, cell[:, 1] * wp + cell[:, 0], hp * wp)  # dump row for outsiders
    h = hist.reshape(hist.shape[0], -1)
    sums = jax.ops.segment_sum(h, flat, num_segments=hp * wp + 1)[:-1].reshape(hp, wp, -1)
    counts = jax.ops.segment_sum(jnp.ones(flat.shape, hist.dtype), flat,
                                 num_segments=hp * wp + 1)[:-1].reshape(hp, wp)
    both = jnp.concatenate([sums, counts[..., None]], -1)
    blocks, cnts = [], []
    for s in config.scales:
        win = _box_sum(both, s)
        hs, cs = win[..., :-1], win[..., -1]
        blocks.append(hs / jnp.maximum(cs, 1.0)[..., None])
        cnts.append(cs)
    count = jnp.rint(jnp.stack(cnts, -1)).astype(jnp.int32)
    return PatchFeatures(features=jnp.concatenate(blocks, -1), count=count,
                         has_samples=counts > 0, patch_px=p)


# ---------------------------------------------------------------- public API


def shape_contexts(contours, *, lengths=None, closed=None,
                   config: ShapeContextConfig = DEFAULT_CONFIG) -> ShapeContexts:
    """Shape contexts of `config.n_samples` uniform samples of the contours.

    Args:
      contours: polylines in px, see `flatten_contours`.
      lengths: (C,) valid points per row when `contours` is a padded (C, L, 2) array.
      closed: (C,) bool, closed contours (e.g. `Contours.closed` of the contour stage).
      config: descriptor constants.

    Returns:
      ShapeContexts of jax arrays (N = config.n_samples).

    Example:
      >>> sc = shape_contexts([np.array([[0., 0.], [50., 0.], [50., 30.]])])
      >>> sc.hist.shape
      (400, 12, 5)
    """
    points, seg_valid = flatten_contours(contours, lengths, closed)
    dtype = jnp.float64 if jax.config.jax_enable_x64 else jnp.float32
    return _describe(jnp.asarray(points, dtype), jnp.asarray(seg_valid), config)


def patch_features(sc: ShapeContexts, image_size, *, config: ShapeContextConfig = DEFAULT_CONFIG
                   ) -> PatchFeatures:
    """Accumulate the sample histograms per patch at the configured scales.

    Args:
      sc: the samples and histograms (from `shape_contexts`).
      image_size: (height, width) px of the image the contours come from.
      config: must be the config `sc` was computed with (n_angle, n_radius) plus the patch
        size and scales.

    Returns:
      PatchFeatures with (Hp, Wp) = `grid_shape(image_size, config.patch_px)`.
    """
    grid = grid_shape(image_size, config.patch_px)
    if tuple(sc.hist.shape[1:]) != (config.n_angle, config.n_radius):
        raise ValueError(f"histograms are {tuple(sc.hist.shape[1:])} bins, config says "
                         f"({config.n_angle}, {config.n_radius})")
    return _patches(sc.xy, sc.hist, grid, config)


def contour_features(contours, image_size, *, lengths=None, closed=None,
                     config: ShapeContextConfig = DEFAULT_CONFIG
                     ) -> tuple[ShapeContexts, PatchFeatures]:
    """`shape_contexts` then `patch_features`: contours in px -> (samples, patch grid).

    A padded contour bundle of the contour stage goes in as
    `contour_features(c.xy, size, lengths=c.length, closed=c.closed)`.
    """
    grid_shape(image_size, config.patch_px)  # validate before the work
    sc = shape_contexts(contours, lengths=lengths, closed=closed, config=config)
    return sc, patch_features(sc, image_size, config=config)


def sample_points(contours: Sequence, n: int) -> np.ndarray:
    """(n, 2) float64 host-side uniform arc-length samples (same rule as the jitted stage);
    for callers who need the sample positions without the descriptor."""
    points, seg_valid = flatten_contours(contours)
    seg_len = np.linalg.norm(np.diff(points, axis=0), axis=1) * seg_valid[:-1]
    cum = np.r_[0.0, np.cumsum(seg_len)]
    s = (np.arange(n) + 0.5) * cum[-1] / n
    j = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(points) - 2)
    length = cum[j + 1] - cum[j]
    t = np.where(length > 0, (s - cum[j]) / np.where(length > 0, length, 1.0), 0.0)
    return points[j] + t[:, None] * (points[j + 1] - points[j])
