"""DTW stereo matching of contours into a 3D wireframe (IVC sec. 4, Fig. 1e and Fig. 2 right).

The paper uses DTW "both for solving the correspondence problem, i.e. which contour belongs to
which, and the matching problem, i.e. which point in the left contour corresponds to which point
in the right contour. The latter is performed by calculating dissimilarities between the two
contours based on the epipolar geometry [...]. The former is performed by integrating the
dissimilarity measure with gradient and curvature cues", with open and partial contours. No
formulas or numbers are given; the choices here:

- Frame. Contour samples of both images are mapped into the rectified frames of
  `StereoRig.rectification` (epipolar lines = rows). Tangents are recomputed there from the
  rectified samples; gradient directions are turned by the same angle as the tangent;
  curvature is kept (rectification is nearly a rotation).
- Local dissimilarities of left sample i and right sample j (each in [0, 1]):
  epipolar e = min((dv / `sigma_row_px`)^2, 1), dv the row difference; gradient
  g = (1 - cos(grad_i - grad_j)) / 2 (polarity included); curvature
  k = min(((kappa_i - kappa_j) / `sigma_curvature`)^2, 1). A disparity u_i - u_j outside the
  depth range [`min_depth`, `max_depth`] costs 1.
- Correspondence (which matches which): every left-right pair that can pass the test below (at
  least `min_matched_points` left samples have a right sample within the rows and disparities
  that a matched cost allows; a lossless prefilter, `_candidates`) is aligned in one batched,
  jitted DTW with the combined cost w_e e + w_g g + w_k k (weights sum to 1). The
  alignment is asymmetric (each left sample gets one right partner) with open begin and end on
  the right contour (partial contours), cyclic when the right contour is closed (`dtw`'s
  doubling). The pair's score is the DTW cost normalised by the left length: left samples
  without a counterpart (broken or occluded edges) add up to 1 each, so a right contour that
  explains more of the left one scores lower. A left sample is matched when its cell cost is
  below `point_cost`. A left contour takes the best-scoring right contour among those with at
  least `min_matched_points` matched samples and a matched fraction of at least
  `min_matched_fraction`; then, best score first, right samples are claimed: a left sample whose
  partner is already claimed by a better pair is dropped, and a left contour left with fewer
  than `min_matched_points` samples is unmatched. Several left pieces may share one right
  contour on different samples (broken edges); one left contour matches one right contour.
- Point-to-point matching: the chosen pairs are aligned again (one batched call) by the
  epipolar dissimilarity alone, same DTW variant. A left sample gives a 3D point when it is
  matched in both alignments, its epipolar cost is below `align_cost`, its rectified tangent is
  at least `min_epipolar_deg` from the rows (along a row the epipolar cost does not locate the
  partner), the row crosses the right polyline within two samples of its partner (the
  crossing gives the sub-pixel disparity), and that disparity lies in the depth range.
- 3D: `mjxgrasp.vision.stereo.triangulate` of the rectified pair, rotated back to the left
  camera frame and to the world with `rig.left_to_world`. False matches are kept.
- Batching: pairs whose right contour is open and those whose right contour is closed (doubled
  reference, twice the work) go in two batches, each padded to 8 pairs times one of 1, 2, 3, 4,
  6, 8, 12, ... and run as `lax.map` over vmapped chunks of 8 pairs (a chunk's cost matrices
  stay in cache: 4x faster than one vmap over all pairs). The contours keep their padded L from
  `contours.py`. Each new shape compiles once: 2-5 s a program on 2 busy CPU cores, a scene's
  first call (2-4 programs) 6-15 s; later frames of the same shapes ~20-180 ms.
- Ground truth (measured on the IVC scenes, not used here): at the silhouette of a curved
  object the two views see different rims, so a correct match triangulates up to ~1 cm in
  front of the surface point that the left pixel's depth gives (canister: 7.8 % of the points
  > 1 cm along the left ray, none > 1 cm from the surface seen by both cameras).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.ivc.contours import Contours
from mjxgrasp.ivc.dtw import cyclic_index, dtw
from mjxgrasp.types import _pytree
from mjxgrasp.rig import StereoRig
from mjxgrasp.vision.stereo import triangulate


@dataclasses.dataclass(frozen=True)
class WireframeParams:
    """Parameters of contour stereo matching (pixels, metres, degrees where named _deg).

    Fields:
      min_depth, max_depth: m, depth range; disparities outside it cost 1 and give no point.
      sigma_row_px: px, row difference at which the epipolar dissimilarity saturates.
      sigma_curvature: 1/px, curvature difference at which the curvature cue saturates.
      w_epipolar, w_gradient, w_curvature: weights of the correspondence cost (sum 1).
      point_cost: a left sample is matched (correspondence) below this combined cost.
      min_matched_points: fewest matched samples for a contour match.
      min_matched_fraction: fewest matched samples as a fraction of the left contour.
      align_cost: largest epipolar cost of a point (0.5: |dv| < 0.71 sigma_row_px).
      min_epipolar_deg: deg, rectified tangents closer to the rows give no point.
    """

    min_depth: float = 0.25
    max_depth: float = 1.5
    sigma_row_px: float = 1.5
    sigma_curvature: float = 0.05
    w_epipolar: float = 0.5
    w_gradient: float = 0.3
    w_curvature: float = 0.2
    point_cost: float = 0.25
    min_matched_points: int = 8
    min_matched_fraction: float = 0.3
    align_cost: float = 0.5
    min_epipolar_deg: float = 15.0

    def __post_init__(self):
        if not 0.0 < self.min_depth < self.max_depth:
            raise ValueError(f"need 0 < min_depth < max_depth, got {self.min_depth}, {self.max_depth}")
        if self.sigma_row_px <= 0 or self.sigma_curvature <= 0:
            raise ValueError("sigma_row_px and sigma_curvature must be > 0")
        w = (self.w_epipolar, self.w_gradient, self.w_curvature)
        if min(w) < 0 or abs(sum(w) - 1.0) > 1e-6:
            raise ValueError(f"the cue weights must be >= 0 and sum to 1, got {w}")
        if not 0.0 < self.point_cost <= 1.0 or not 0.0 < self.align_cost <= 1.0:
            raise ValueError("point_cost and align_cost must be in (0, 1]")
        if self.min_matched_points < 1 or not 0.0 <= self.min_matched_fraction <= 1.0:
            raise ValueError("min_matched_points must be >= 1 and min_matched_fraction in [0, 1]")
        if not 0.0 <= self.min_epipolar_deg < 90.0:
            raise ValueError(f"min_epipolar_deg must be in [0, 90), got {self.min_epipolar_deg}")


@_pytree
class ContourFeatures:
    """Contour samples in a rectified frame, the inputs of the DTW costs (numpy or jax arrays).

    Fields:
      u, v: (C, L) float32, rectified pixel coordinates (v: the epipolar row).
      tangent: (C, L) float32, rad, rectified direction of travel.
      gradient: (C, L) float32, rad, rectified image-gradient direction.
      curvature: (C, L) float32, 1/px.
      mask: (C, L) bool, valid samples.
      closed: (C,) bool.
    """

    u: np.ndarray
    v: np.ndarray
    tangent: np.ndarray
    gradient: np.ndarray
    curvature: np.ndarray
    mask: np.ndarray
    closed: np.ndarray


@_pytree
class PairMatches:
    """Batched DTW of contour pairs (leading axis: pairs).

    Fields:
      score: (P,) float, DTW cost normalised by the left length.
      partner: (P, L1) int32, right sample aligned with each left sample, -1 padding.
      point_cost: (P, L1) float, local cost at (i, partner[i]), +inf on padding.
    """

    score: jax.Array
    partner: jax.Array
    point_cost: jax.Array


@_pytree
class Wireframe:
    """The sparse 3D contour model (numpy arrays); P points, C left contours.

    Fields:
      points: (P, 3) float64, m, world frame of the rig.
      xy: (P, 2) float64, px, the points' left-image pixels (original image).
      xy_right: (P, 2) float64, px, the sub-pixel correspondences in the right image (original).
      disparity: (P,) float64, px, rectified disparity.
      contour: (P,) int64, left contour index.
      sample: (P,) int64, sample index on the left contour.
      right_contour: (P,) int64, the matched right contour.
      cost: (P,) float64, epipolar alignment cost of the point, in [0, 1].
      contour_match: (C,) int64, right contour matched to each left contour, -1 none.
      contour_cost: (C,) float64, its correspondence score (normalised DTW cost), inf if no
        right contour was a candidate.
      contour_points: (C,) int64, points per left contour.
    """

    points: np.ndarray
    xy: np.ndarray
    xy_right: np.ndarray
    disparity: np.ndarray
    contour: np.ndarray
    sample: np.ndarray
    right_contour: np.ndarray
    cost: np.ndarray
    contour_match: np.ndarray
    contour_cost: np.ndarray
    contour_points: np.ndarray

    @property
    def n(self) -> int:
        return int(self.points.shape[0])


# ---------------------------------------------------------------- rectified features
def _tangents(xy: np.ndarray, n: int, closed: bool) -> np.ndarray:
    p = xy[:n]
    if n < 2:
        return np.zeros(n)
    d = (np.roll(p, -1, 0) - np.roll(p, 1, 0)) if closed and n > 2 else np.gradient(p, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def contour_features(contours: Contours, rig: StereoRig, camera: str) -> ContourFeatures:
    """Rectified samples, tangents and gradients of `contours` seen by `camera` ('left'/'right')."""
    C, L = contours.tangent.shape
    valid = contours.valid
    xy = np.asarray(contours.xy, np.float64)
    rect = np.zeros((C, L, 2))
    rect[valid] = rig.rectify_points(xy[valid], camera)
    tang = np.zeros((C, L))
    for c in range(C):
        n = int(contours.length[c])
        tang[c, :n] = _tangents(rect[c], n, bool(contours.closed[c]))
    turn = np.where(valid, tang - np.asarray(contours.tangent, np.float64), 0.0)
    grad = np.where(valid, np.asarray(contours.gradient, np.float64) + turn, 0.0)
    f32 = lambda a: np.asarray(a, np.float32)
    return ContourFeatures(u=f32(rect[..., 0]), v=f32(rect[..., 1]), tangent=f32(tang),
                           gradient=f32(np.angle(np.exp(1j * grad))),
                           curvature=f32(np.where(valid, contours.curvature, 0.0)),
                           mask=valid, closed=np.asarray(contours.closed, bool))


def _rows(f: ContourFeatures, k):
    return jax.tree_util.tree_map(lambda a: a[k], f)


def pair_cost(fl: ContourFeatures, fr: ContourFeatures, disp_range, p: WireframeParams, cues: bool):
    """(L1, L2) local cost of one left contour against one right contour (rows of features).

    Args:
      fl, fr: ContourFeatures of ONE contour each (fields (L,), closed ()).
      disp_range: (2,) rectified disparity interval of the depth range, px.
      p: WireframeParams. cues: True: combined correspondence cost; False: epipolar only.
    """
    e = jnp.minimum(((fl.v[:, None] - fr.v[None, :]) / p.sigma_row_px) ** 2, 1.0)
    if cues:
        # cos(a - b) = cos a cos b + sin a sin b: no transcendental per cell
        cos_d = (jnp.cos(fl.gradient)[:, None] * jnp.cos(fr.gradient)[None, :]
                 + jnp.sin(fl.gradient)[:, None] * jnp.sin(fr.gradient)[None, :])
        g = 0.5 * (1.0 - cos_d)
        k = jnp.minimum(((fl.curvature[:, None] - fr.curvature[None, :]) / p.sigma_curvature) ** 2, 1.0)
        c = p.w_epipolar * e + p.w_gradient * g + p.w_curvature * k
    else:
        c = e
    d = fl.u[:, None] - fr.u[None, :]
    return jnp.where((d >= disp_range[0]) & (d <= disp_range[1]), c, 1.0).astype(jnp.float32)


def _one_pair(fl, fr, disp_range, p, cues, cyclic):
    """Normalised cost, partner (L1,) and per-sample cost of one pair (asymmetric DTW with
    open ends; the right contour doubled when `cyclic`, static)."""
    if cyclic:
        n2 = jnp.maximum(jnp.sum(fr.mask), 1).astype(jnp.int32)
        src, valid = cyclic_index(fr.mask, fr.closed)
        fr = jax.tree_util.tree_map(lambda a: a[src] if a.ndim else a, fr)
        fr = dataclasses.replace(fr, mask=valid)
    c = pair_cost(fl, fr, disp_range, p, cues)
    r = dtw(c, fl.mask, fr.mask, step="asymmetric", open_begin=True, open_end=True)
    i = jnp.arange(c.shape[0])
    pc = jnp.where(fl.mask, c[i, jnp.maximum(r.partner, 0)], jnp.inf)
    partner = jnp.where(r.partner >= 0, r.partner % n2, -1) if cyclic else r.partner
    return r.normalized, partner, pc


CHUNK = 8  # pairs per vmapped chunk: keeps each chunk's cost matrices in cache (4x faster)


@functools.partial(jax.jit, static_argnames=("p", "cues", "cyclic"))
def match_pairs(fl: ContourFeatures, fr: ContourFeatures, pairs, disp_range, p: WireframeParams,
                cues: bool, cyclic: bool = False) -> PairMatches:
    """Batched DTW of contour pairs (module docstring), jitted.

    Args:
      fl, fr: ContourFeatures of the left (C1, L1) and right (C2, L2) contours.
      pairs: (P, 2) int, (left index, right index) per pair; P a multiple of CHUNK.
      disp_range: (2,) float, rectified disparity interval, px.
      p: WireframeParams (static). cues: combined cost (True) or epipolar only (False).
      cyclic: static; True doubles the right contours (closed ones cyclic, `dtw.cyclic_index`).
    Returns:
      PairMatches.
    """
    if pairs.shape[0] % CHUNK:
        raise ValueError(f"the number of pairs must be a multiple of {CHUNK}, got {pairs.shape[0]}")

    def chunk(pc):
        fla, frb = _rows(fl, pc[:, 0]), _rows(fr, pc[:, 1])
        return jax.vmap(lambda a, b: _one_pair(a, b, disp_range, p, cues, cyclic))(fla, frb)

    out = jax.lax.map(chunk, pairs.reshape(-1, CHUNK, 2))
    score, partner, pc = jax.tree_util.tree_map(lambda a: a.reshape((-1,) + a.shape[2:]), out)
    return PairMatches(score=score, partner=partner, point_cost=pc)


# ---------------------------------------------------------------- the stage
_SIZES = tuple(CHUNK * k for k in (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128))


def _bucket(pairs: np.ndarray) -> np.ndarray:
    """Pairs padded (with pair (0, 0)) to one of a few sizes (steps of ~1.5x): few jit shapes."""
    n = len(pairs)
    size = next((m for m in _SIZES if m >= n), int(np.ceil(n / _SIZES[-1])) * _SIZES[-1])
    out = np.zeros((size, 2), np.int32)
    out[:n] = pairs
    return out


def _run_pairs(fl, fr, pairs, closed_right, disp_range, p, cues) -> PairMatches:
    """match_pairs on `pairs`, the ones with a closed right contour in a doubled batch."""
    P, L1 = len(pairs), fl.u.shape[1]
    score = np.zeros(P, np.float32)
    partner = np.zeros((P, L1), np.int32)
    pcost = np.zeros((P, L1), np.float32)
    for cyc in (False, True):
        sel = np.flatnonzero(closed_right[pairs[:, 1]] == cyc)
        if len(sel) == 0:
            continue
        m = jax.device_get(match_pairs(fl, fr, jnp.asarray(_bucket(pairs[sel])), jnp.asarray(disp_range),
                                       p, cues, cyc))
        score[sel], partner[sel], pcost[sel] = m.score[: len(sel)], m.partner[: len(sel)], m.point_cost[: len(sel)]
    return PairMatches(score=score, partner=partner, point_cost=pcost)


def _candidates(fl: ContourFeatures, fr: ContourFeatures, disp_range, p: WireframeParams) -> np.ndarray:
    """(K, 2) left-right pairs that can pass the correspondence test at all.

    A left sample can only be matched (combined cost < point_cost) by a right sample within
    |dv| < sigma_row_px sqrt(point_cost / w_epipolar) rows and in the disparity range; a pair
    is a candidate when at least min_matched_points (and min_matched_fraction) of the left
    samples have such a sample on the right contour. Lossless: it only skips pairs the DTW test
    would reject, and it is far cheaper than their DTW."""
    dv_max = p.sigma_row_px * np.sqrt(min(p.point_cost / max(p.w_epipolar, 1e-12), 1.0))
    li, lk = np.nonzero(fl.mask)
    ri, rk = np.nonzero(fr.mask)
    ul, vl = np.asarray(fl.u)[li, lk], np.asarray(fl.v)[li, lk]
    ur, vr = np.asarray(fr.u)[ri, rk], np.asarray(fr.v)[ri, rk]
    C1, C2 = fl.u.shape[0], fr.u.shape[0]
    counts = np.zeros((C1, C2), np.int64)
    onehot = np.zeros((len(ri), C2), bool)
    onehot[np.arange(len(ri)), ri] = True
    onehot_f = onehot.astype(np.float32)
    for a in range(0, len(li), 512):  # blocks of left samples: bounded memory
        sl = slice(a, a + 512)
        d = ul[sl, None] - ur[None, :]
        ok = (np.abs(vl[sl, None] - vr[None, :]) < dv_max) & (d >= disp_range[0]) & (d <= disp_range[1])
        has = (ok.astype(np.float32) @ onehot_f) > 0  # (block, C2): some partner there
        np.add.at(counts, li[sl], has.astype(np.int64))
    n1 = fl.mask.sum(1)[:, None]
    ok = (counts >= p.min_matched_points) & (counts >= p.min_matched_fraction * n1)
    return np.argwhere(ok).astype(np.int32)


def _subpixel(u_r, v_r, n, closed, j, v):
    """u where row v crosses the right polyline near sample j (segments j-2..j+2), NaN if none."""
    best, best_d = np.nan, np.inf
    for a in range(j - 2, j + 2):
        b = a + 1
        if closed:
            a, b = a % n, b % n
        elif a < 0 or b >= n:
            continue
        va, vb = v_r[a], v_r[b]
        if (va - v) * (vb - v) > 0 or va == vb:
            continue
        t = (v - va) / (vb - va)
        dist = abs(a + t - j) if not closed else min(abs(a + t - j), n - abs(a + t - j))
        if dist < best_d:
            best, best_d = u_r[a] + t * (u_r[b] - u_r[a]), dist
    return best


def _unrectify(xy_rect: np.ndarray, rig: StereoRig, camera: str) -> np.ndarray:
    import cv2

    rect = rig.rectification
    K, D, R, P = ((rig.K1, rig.D1, rect["R1"], rect["P1"]) if camera == "left"
                  else (rig.K2, rig.D2, rect["R2"], rect["P2"]))
    if len(xy_rect) == 0:
        return np.zeros((0, 2))
    rays = np.c_[xy_rect, np.ones(len(xy_rect))] @ np.linalg.inv(P[:, :3]).T  # rectified camera frame
    px, _ = cv2.projectPoints(rays @ R, np.zeros(3), np.zeros(3), K, D)  # R^T on row vectors
    return px.reshape(-1, 2)


def match_contours(left: Contours, right: Contours, rig: StereoRig,
                   params: WireframeParams | None = None, disparity_range=None) -> Wireframe:
    """Match left and right contours with DTW and triangulate the aligned samples.

    Args:
      left, right: Contours of the left and right image (`extract_contours`).
      rig: the StereoRig of the pair.
      params: WireframeParams (defaults if None).
      disparity_range: optional (lo, hi) rectified disparity interval in px, intersected with the
        depth range (e.g. `Segmentation.disparity_range`, the object's): fewer candidate pairs,
        fewer false matches.
    Returns:
      Wireframe (world frame of the rig).
    Raises:
      ValueError: "no contour matches" when no pair is accepted or no point survives.

    Example:
      >>> wf = match_contours(extract_contours(L, seg.mask), extract_contours(R, seg.right_mask), rig)  # doctest: +SKIP
    """
    p = params or WireframeParams()
    rect = rig.rectification
    fb = -rect["P2"][0, 3]
    if fb <= 0:
        raise InputError("the right camera must be to the right of the left one (T[0] < 0 in OpenCV's convention)")
    if left.n == 0 or right.n == 0:
        raise InputError("no contour matches: one image has no contours")
    disp_range = np.array([fb / p.max_depth, fb / p.min_depth], np.float32)
    if disparity_range is not None:
        lo, hi = (float(x) for x in np.asarray(disparity_range, np.float64).reshape(2))
        if not lo <= hi:
            raise ValueError(f"disparity_range must be (lo, hi) with lo <= hi, got {(lo, hi)}")
        disp_range = np.array([max(lo, disp_range[0]), min(hi, disp_range[1])], np.float32)
        if disp_range[0] > disp_range[1]:
            raise InputError("no contour matches: disparity_range lies outside the depth range")
    fl = contour_features(left, rig, "left")
    fr = contour_features(right, rig, "right")
    C1 = left.n
    contour_match = np.full(C1, -1, np.int64)
    contour_cost = np.full(C1, np.inf)
    cand = _candidates(fl, fr, disp_range, p)
    if len(cand) == 0:
        raise InputError("no contour matches: no left-right pair has enough samples on common rows "
                         "within the depth range")
    closed_r = np.asarray(right.closed, bool)
    m = _run_pairs(fl, fr, cand, closed_r, disp_range, p, True)
    P = len(cand)
    score, pcost, partner = m.score, m.point_cost, m.partner
    n_left = np.asarray(left.length)[cand[:, 0]]
    matched = pcost < p.point_cost
    n_m = matched.sum(1)
    ok = (n_m >= p.min_matched_points) & (n_m >= p.min_matched_fraction * n_left)
    for a in range(C1):  # the best-scoring candidate per left contour
        rows = np.flatnonzero(cand[:, 0] == a)
        if len(rows):
            contour_cost[a] = float(np.min(score[rows]))
    best = {}
    for k in np.flatnonzero(ok):
        a = int(cand[k, 0])
        if a not in best or score[k] < score[best[a]]:
            best[a] = k
    # right-side exclusivity, best score first
    claimed = [np.zeros(int(right.length[b]), bool) for b in range(right.n)]
    chosen = []
    for k in sorted(best.values(), key=lambda k: (score[k], k)):
        a, b = int(cand[k, 0]), int(cand[k, 1])
        keep = matched[k].copy()
        idx = np.flatnonzero(keep)
        keep[idx[claimed[b][partner[k, idx]]]] = False
        if keep.sum() < p.min_matched_points:
            continue
        claimed[b][partner[k, keep]] = True
        chosen.append((a, b, keep, float(score[k])))
    if not chosen:
        raise InputError(f"no contour matches: none of {P} candidate pairs passed the "
                         f"correspondence test (>= {p.min_matched_points} samples below cost {p.point_cost})")
    # point-to-point alignment by the epipolar dissimilarity
    pairs2 = np.array([(a, b) for a, b, _, _ in chosen], np.int32)
    m2 = _run_pairs(fl, fr, pairs2, closed_r, disp_range, p, False)
    sin_min = np.sin(np.deg2rad(p.min_epipolar_deg))
    out = {k: [] for k in ("xl", "xr", "c", "s", "b", "cost")}
    for q, (a, b, keep, sc) in enumerate(chosen):
        contour_match[a] = b
        contour_cost[a] = sc
        n = int(left.length[a])
        nr = int(right.length[b])
        ur, vr = np.asarray(fr.u[b, :nr], np.float64), np.asarray(fr.v[b, :nr], np.float64)
        for i in range(n):
            j = int(m2.partner[q, i])
            ci = float(m2.point_cost[q, i])
            if not keep[i] or j < 0 or ci >= p.align_cost or abs(np.sin(fl.tangent[a, i])) < sin_min:
                continue
            vi = float(fl.v[a, i])
            u_sub = _subpixel(ur, vr, nr, bool(right.closed[b]), j, vi)
            if not np.isfinite(u_sub):
                continue
            d = float(fl.u[a, i]) - u_sub
            if not disp_range[0] <= d <= disp_range[1]:
                continue
            out["xl"].append((float(fl.u[a, i]), vi))
            out["xr"].append((u_sub, vi))
            out["c"].append(a)
            out["s"].append(i)
            out["b"].append(b)
            out["cost"].append(ci)
    if not out["c"]:
        raise InputError("no contour matches: the matched contours gave no point off the epipolar direction "
                         "within the depth range")
    xl = np.array(out["xl"])
    xr = np.array(out["xr"])
    Xr = triangulate(rect["P1"], rect["P2"], xl, xr)
    X1 = Xr @ rect["R1"]  # rectified-left -> left camera frame (R1^T on row vectors)
    contour = np.array(out["c"], np.int64)
    sample = np.array(out["s"], np.int64)
    contour_points = np.bincount(contour, minlength=C1).astype(np.int64)
    return Wireframe(
        points=rig.left_to_world(X1),
        xy=np.asarray(left.xy, np.float64)[contour, sample],
        xy_right=_unrectify(xr, rig, "right"),
        disparity=xl[:, 0] - xr[:, 0],
        contour=contour, sample=sample, right_contour=np.array(out["b"], np.int64),
        cost=np.array(out["cost"], np.float64),
        contour_match=contour_match, contour_cost=contour_cost, contour_points=contour_points,
    )
