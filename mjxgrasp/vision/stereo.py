"""Stereo correspondence of 2D primitives and reconstruction of 3D primitives (ERG sec. IV, Fig. 1g).

Choices made here, where the papers give no numbers:

- Epipolar geometry. Primitive positions and orientations (not the images) are mapped into the
  rectified frames of `cv2.stereoRectify` (zero disparity at infinity), where epipolar lines are
  image rows. Images may be rectified already or not, with distortion or without.
- Sub-pixel correspondence. Primitives are sparse (one every ~5 px) in both images, so a left
  primitive's row generally passes between two right samples. Its correspondence is the
  intersection of the row with the right primitive's local line (position + orientation), valid
  while that point lies within `reach` px of the right primitive along its line. The same is
  done from the right (right row -> left lines) for the left-right check.
- Edges near-parallel to the epipolar lines (rectified orientation within `min_epipolar_deg`,
  default 12 deg, of the rows) are rejected: their correspondence along the row is undefined.
- Similarity. A candidate pair must have: disparity within the range of depths
  [`min_depth`, `max_depth`]; orientation difference <= `max_dtheta_deg`; phase difference
  <= `max_dphase`; colour distance (Euclidean RGB) of the better-matching side <= `max_dcolor`
  (0.3) and of the other side <= `max_dcolor_other` (0.35): one side of an occluding contour
  may show a different background in each view, but where the object side changes as well
  (an edge of a face seen only in one view matched to another edge of the object) the pair is
  wrong. The limit on the other side cut the outliers (> 1 cm off any surface) of the clutter
  scene from 6.7 % to 1.5 % and those of the real pair too. Orientation vectors that point opposite ways (theta near 0 vs near pi)
  swap the right primitive's sides first: its phase changes sign and its left/right colours
  swap. Cost: `(dtheta / 10 deg)^2 + (dphase / 0.5 rad)^2 + (dcolor / 0.1)^2`.
- Uniqueness. Ratio test: the best candidate's cost + 1 must be below `ratio` times the cost + 1
  of the best candidate at a disparity more than `distinct_px` away (candidates from the same
  right contour give the same disparity and are not rivals); otherwise the match is rejected as
  ambiguous. Left-right consistency: the right primitive's own best left match (searched
  from its row) must lie on the same left contour as the left primitive and within
  `lr_radius_px` (12 px) of it; the two are generally different samples of one contour, as
  the samples of the two images are not the same points.
- Figural continuity (`support`, on by default): a match is kept only if a left contour
  neighbour (up to 2 samples away on the same piece) is matched at a disparity within
  `support_px` (2 px). Isolated matches are mostly wrong: on the scenes this halves the
  outliers (> 1 cm off any surface) at a cost of ~2 % of the primitives; on the real pair the
  share of depth errors > 5 % went from 7.3 % to 4.1 %.
- Reconstruction. Position by linear triangulation (DLT, float64) of the left point and its
  sub-pixel correspondence in the rectified frames; direction as the intersection line of the
  two viewing planes, each spanned by a camera centre and its 2D line. Both are returned in the
  (unrectified) left camera frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.types import Primitives2D
from mjxgrasp.rig import StereoRig


@dataclasses.dataclass(frozen=True)
class StereoParams:
    """Parameters of matching (pixels, radians unless named _deg, metres)."""

    min_depth: float = 0.1  # m, nearest depth searched
    max_depth: float = 5.0  # m, farthest depth searched
    band_px: float = 4.0  # px, largest row distance between a primitive and the other's row
    reach_px: float = 4.0  # px, how far along its line a primitive stands for its contour
    min_epipolar_deg: float = 12.0  # deg, edges closer to the epipolar direction are rejected
    max_dtheta_deg: float = 30.0  # deg
    max_dphase: float = 1.2  # rad
    max_dcolor: float = 0.3  # RGB distance in [0, sqrt(3)], the better-matching side
    max_dcolor_other: float = 0.35  # RGB distance, the other side
    ratio: float = 0.8  # ratio test on (cost + 1)
    distinct_px: float = 2.0  # px, candidates farther apart in disparity are rivals
    lr_radius_px: float = 12.0  # px, left-right check: back-match on the same contour, this near
    support: bool = True  # figural continuity: drop matches no contour neighbour agrees with
    support_px: float = 2.0  # px, disparity agreement of a supporting neighbour

    def __post_init__(self):
        if not 0 < self.min_depth < self.max_depth:
            raise ValueError(f"need 0 < min_depth < max_depth, got min_depth {self.min_depth} m, "
                             f"max_depth {self.max_depth} m")


@dataclasses.dataclass(frozen=True)
class StereoMatches:
    """Accepted correspondences and the reasons for rejections.

    Fields:
      left, right: (M,) int, indices into the left / right Primitives2D.
      disparity: (M,) float, rectified disparity in px (u_left - u_right).
      left_rect: (M, 2) float, rectified left position, px.
      right_rect: (M, 2) float, rectified sub-pixel correspondence in the right image, px.
      theta_left_rect, theta_right_rect: (M,) float, rectified orientations, rad.
      cost: (M,) float, matching cost of the accepted pair.
      rejected: counts of left primitives per reason: near_epipolar, no_candidate, ambiguous,
        lr_inconsistent, unsupported.
    """

    left: np.ndarray
    right: np.ndarray
    disparity: np.ndarray
    left_rect: np.ndarray
    right_rect: np.ndarray
    theta_left_rect: np.ndarray
    theta_right_rect: np.ndarray
    cost: np.ndarray
    rejected: dict

    @property
    def m(self) -> int:
        return int(self.left.shape[0])


def _rectify_prims(prims: Primitives2D, rig: StereoRig, camera: str):
    xy = np.asarray(prims.xy, dtype=np.float64)
    th = np.asarray(prims.theta, dtype=np.float64)
    if len(xy) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    t = np.stack([np.cos(th), np.sin(th)], axis=1)
    both = rig.rectify_points(np.concatenate([xy - t, xy + t]), camera)
    a, b = both[: len(xy)], both[len(xy):]
    pos = rig.rectify_points(xy, camera)
    d = b - a
    th_r = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    # keep the direction sense of the original orientation (rectification is close to identity)
    return pos, np.where(th_r >= np.pi, 0.0, th_r)


def _pairs_in_band(v_a: np.ndarray, v_b: np.ndarray, band: float):
    """All (i, j) with |v_a[i] - v_b[j]| <= band, vectorised with a sort of v_b."""
    order = np.argsort(v_b, kind="stable")
    vs = v_b[order]
    lo = np.searchsorted(vs, v_a - band, side="left")
    hi = np.searchsorted(vs, v_a + band, side="right")
    cnt = hi - lo
    i = np.repeat(np.arange(len(v_a)), cnt)
    offs = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    j = order[np.repeat(lo, cnt) + offs]
    return i, j


def _wrap(a):
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def _best_per(owner: np.ndarray, cost: np.ndarray, disp: np.ndarray, n: int, distinct: float):
    """Best candidate per owner and the cost of its best rival (disparity > distinct away)."""
    best = np.full(n, -1, dtype=np.intp)
    rival = np.full(n, np.inf)
    if owner.size == 0:
        return best, rival
    order = np.lexsort((cost, owner))
    o, c, d = owner[order], cost[order], disp[order]
    first = np.r_[True, o[1:] != o[:-1]]
    start = np.flatnonzero(first)
    best[o[start]] = order[start]
    d_best = d[np.repeat(start, np.diff(np.r_[start, len(o)]))]
    is_rival = np.abs(d - d_best) > distinct
    cr = np.where(is_rival, c, np.inf)
    rival[o[start]] = np.minimum.reduceat(cr, start)
    return best, rival


def match(left: Primitives2D, right: Primitives2D, rig: StereoRig, params: StereoParams | None = None) -> StereoMatches:
    """Find left-right correspondences of 2D primitives (see module docstring)."""
    p = params or StereoParams()
    nl, nr = len(left.xy), len(right.xy)
    pl, thl = _rectify_prims(left, rig, "left")
    pr, thr = _rectify_prims(right, rig, "right")
    rect = rig.rectification
    fb = -rect["P2"][0, 3]  # f * baseline, px * m
    if fb <= 0:
        raise ValueError("the right camera must be to the right of the left one (T[0] < 0 in OpenCV's convention)")
    dmin, dmax = fb / p.max_depth, fb / p.min_depth
    sin_min = np.sin(np.deg2rad(p.min_epipolar_deg))
    ok_l = np.abs(np.sin(thl)) >= sin_min
    ok_r = np.abs(np.sin(thr)) >= sin_min

    i, j = _pairs_in_band(pl[:, 1], pr[:, 1], p.band_px)
    keep = ok_l[i] & ok_r[j]
    i, j = i[keep], j[keep]
    dv = pl[i, 1] - pr[j, 1]  # left row relative to the right primitive
    # left row through the right line, and right row through the left line
    u_r = pr[j, 0] + dv * np.cos(thr[j]) / np.sin(thr[j])
    u_l = pl[i, 0] - dv * np.cos(thl[i]) / np.sin(thl[i])
    reach_r = np.abs(dv / np.sin(thr[j])) <= p.reach_px
    reach_l = np.abs(dv / np.sin(thl[i])) <= p.reach_px
    d_lr = pl[i, 0] - u_r  # disparity seen from the left primitive
    d_rl = u_l - pr[j, 0]  # disparity seen from the right primitive
    # appearance
    flip = np.cos(thl[i] - thr[j]) < 0
    dth = np.abs(_wrap(2 * (thl[i] - thr[j]))) / 2
    ph_l = np.asarray(left.phase, dtype=np.float64)[i]
    ph_r = np.asarray(right.phase, dtype=np.float64)[j]
    dph = np.abs(_wrap(ph_l - np.where(flip, -ph_r, ph_r)))
    cl = np.asarray(left.color, dtype=np.float64)[i]
    cr = np.asarray(right.color, dtype=np.float64)[j]
    cr = np.where(flip[:, None, None], cr[:, ::-1], cr)
    dc_side = np.linalg.norm(cl - cr, axis=2)  # (P, 3): left, middle, right
    dcol = np.minimum(dc_side[:, 0], dc_side[:, 2])
    dfar = np.maximum(dc_side[:, 0], dc_side[:, 2])
    app_ok = (dth <= np.deg2rad(p.max_dtheta_deg)) & (dph <= p.max_dphase) & (dcol <= p.max_dcolor)
    app_ok &= dfar <= p.max_dcolor_other
    cost = (dth / np.deg2rad(10.0)) ** 2 + (dph / 0.5) ** 2 + (dcol / 0.1) ** 2
    # left -> right
    ok_a = app_ok & reach_r & (d_lr >= dmin) & (d_lr <= dmax)
    best_l, rival_l = _best_per(i[ok_a], cost[ok_a], d_lr[ok_a], nl, p.distinct_px)
    # right -> left
    ok_b = app_ok & reach_l & (d_rl >= dmin) & (d_rl <= dmax)
    best_r, _ = _best_per(j[ok_b], cost[ok_b], d_rl[ok_b], nr, p.distinct_px)
    idx_a = np.flatnonzero(ok_a)
    idx_b = np.flatnonzero(ok_b)
    has = best_l >= 0
    cand = np.flatnonzero(has)
    k = idx_a[best_l[cand]]  # pair index of each left primitive's best
    unambiguous = cost[k] + 1.0 < p.ratio * (rival_l[cand] + 1.0)
    jr = j[k]
    kb = np.where(best_r[jr] >= 0, idx_b[np.maximum(best_r[jr], 0)], -1)
    i_back = i[np.maximum(kb, 0)]  # the right primitive's own best left match
    cid_l = np.asarray(left.contour_id)
    lr_ok = (
        (kb >= 0)
        & (cid_l[i_back] == cid_l[i[k]])
        & (np.hypot(*(np.asarray(left.xy)[i_back] - np.asarray(left.xy)[i[k]]).T) <= p.lr_radius_px)
    )
    acc = unambiguous & lr_ok
    ka = k[acc]
    rejected = {
        "near_epipolar": int((~ok_l).sum()),
        "no_candidate": int((ok_l & ~has).sum()),
        "ambiguous": int((~unambiguous).sum()),
        "lr_inconsistent": int((unambiguous & ~lr_ok).sum()),
    }
    li, rj = i[ka], j[ka]
    u_star, th_star = _refine_on_contour(pl[li, 1], rj, u_r[ka], pr, thr, right, p)
    rejected["unsupported"] = 0
    if p.support:
        keep = _supported(li, pl[li, 0] - u_star, left, nl, p)
        rejected["unsupported"] = int((~keep).sum())
        li, rj, ka, u_star, th_star = li[keep], rj[keep], ka[keep], u_star[keep], th_star[keep]
    return StereoMatches(
        left=li.astype(np.int64), right=rj.astype(np.int64), disparity=pl[li, 0] - u_star,
        left_rect=pl[li], right_rect=np.stack([u_star, pl[li, 1]], axis=1),
        theta_left_rect=thl[li], theta_right_rect=th_star, cost=cost[ka], rejected=rejected,
    )


def _supported(li, disp, left: Primitives2D, nl: int, p: StereoParams):
    """Figural continuity: a match is kept if a contour neighbour (within 2 samples on the same
    left contour piece) is matched too, at a disparity within `support_px`."""
    d_of = np.full(nl, np.nan)
    d_of[li] = disp
    cid = np.asarray(left.contour_id)
    ok = np.zeros(len(li), bool)
    for step in (-2, -1, 1, 2):
        k = li + step
        inside = (k >= 0) & (k < nl)
        k = np.clip(k, 0, nl - 1)
        ok |= inside & (cid[k] == cid[li]) & (np.abs(d_of[k] - disp) <= p.support_px)
    return ok


def _refine_on_contour(v, j, u_line, pr, thr, right: Primitives2D, p: StereoParams):
    """Sub-pixel correspondence on the right contour polyline.

    The row `v` is intersected with the segment from right primitive j to its contour neighbour
    (j - 1 or j + 1, same contour piece) on the other side of the row, and the orientation is
    interpolated there; where there is no such neighbour, the line through j is used
    (`u_line`, theta of j). Cuts the error of curved contours (cup rims)."""
    n = len(pr)
    cid = np.asarray(right.contour_id)
    u_out, th_out = u_line.copy(), thr[j].copy()
    side = pr[j, 1] - v
    for step in (-1, 1):
        k = j + step
        valid = (k >= 0) & (k < n)
        k = np.clip(k, 0, n - 1)
        valid &= cid[k] == cid[j]
        valid &= np.hypot(*(pr[k] - pr[j]).T) <= 3.0 * p.reach_px
        valid &= (pr[k, 1] - v) * side <= 0
        dvk = pr[k, 1] - pr[j, 1]
        valid &= np.abs(dvk) > 0.25
        valid &= np.abs(_wrap(2 * (thr[k] - thr[j]))) / 2 <= np.deg2rad(20.0)
        t = np.where(valid, (v - pr[j, 1]) / np.where(valid, dvk, 1.0), 0.0)
        t = np.clip(t, 0.0, 1.0)
        u_seg = pr[j, 0] + t * (pr[k, 0] - pr[j, 0])
        c2 = (1 - t) * np.cos(2 * thr[j]) + t * np.cos(2 * thr[k])
        s2 = (1 - t) * np.sin(2 * thr[j]) + t * np.sin(2 * thr[k])
        th_seg = np.mod(0.5 * np.arctan2(s2, c2), np.pi)
        u_out = np.where(valid, u_seg, u_out)
        th_out = np.where(valid, th_seg, th_out)
    return u_out, th_out


def triangulate(P1: np.ndarray, P2: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Linear (DLT) triangulation, float64.

    Args:
      P1, P2: (3, 4) projection matrices.
      x1, x2: (N, 2) pixel positions in the two images.
    Returns:
      (N, 3) points in the frame of P1/P2.
    """
    x1 = np.asarray(x1, dtype=np.float64).reshape(-1, 2)
    x2 = np.asarray(x2, dtype=np.float64).reshape(-1, 2)
    if x1.shape != x2.shape:
        raise ValueError(f"x1 and x2 must have the same shape, got {x1.shape} and {x2.shape}")
    P1 = np.asarray(P1, dtype=np.float64)
    P2 = np.asarray(P2, dtype=np.float64)
    A = np.stack(
        [
            x1[:, :1] * P1[2] - P1[0],
            x1[:, 1:] * P1[2] - P1[1],
            x2[:, :1] * P2[2] - P2[0],
            x2[:, 1:] * P2[2] - P2[1],
        ],
        axis=1,
    )  # (N, 4, 4), rows as in cv2.triangulatePoints (same least-squares solution)
    _, _, vt = np.linalg.svd(A)
    X = vt[:, -1, :]
    return X[:, :3] / X[:, 3:4]


def _plane_normals(K: np.ndarray, uv: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Normals of the planes through a camera centre and 2D lines (camera frame)."""
    Kinv = np.linalg.inv(K[:3, :3])
    a = np.c_[uv, np.ones(len(uv))] @ Kinv.T
    b = np.c_[uv + np.stack([np.cos(theta), np.sin(theta)], axis=1), np.ones(len(uv))] @ Kinv.T
    n = np.cross(a, b)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def reconstruct(matches: StereoMatches, rig: StereoRig):
    """3D positions and unit directions (left camera frame) of matched primitives.

    Returns:
      position: (M, 3) metres; direction: (M, 3) unit, sign arbitrary (points away from the
      camera-facing side is not defined; we make its largest component positive).
    """
    rect = rig.rectification
    P1, P2, R1 = rect["P1"], rect["P2"], rect["R1"]
    X = triangulate(P1, P2, matches.left_rect, matches.right_rect)
    n1 = _plane_normals(P1, matches.left_rect, matches.theta_left_rect)
    n2 = _plane_normals(P2, matches.right_rect, matches.theta_right_rect)
    d = np.cross(n1, n2)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    pos = X @ R1  # R1^T applied to row vectors: rectified-left frame -> left camera frame
    dirs = d @ R1
    big = np.take_along_axis(dirs, np.abs(dirs).argmax(axis=1)[:, None], axis=1)
    dirs = dirs * np.where(big < 0, -1.0, 1.0)
    return pos, dirs
