"""Plane hypotheses on a stereo wireframe, ranked by their grasp-point support (IVC sec. 6, eq. 1).

Input (the contract of the wireframe and grasp-point stages):
  points (P, 3) m, world frame (z up, table at z = 0); contour (P,) int, the points of one
  contour consecutive and ordered along it; prob (P,) in [0, 1], the grasp-point probability
  P(p_j); is_local_max (P,) bool, the point lies in a patch that is a local maximum of the
  probability map. The wireframe's left-image pixels are not needed by this stage.

3D corners (issue 27): before the search, each contour is cut where its 3D course turns by at
least `corner_deg` (35 deg; the largest turn of each run of such points), measured between
the points `corner_points` places before and after along it, both 3-30 mm away; and where two
consecutive points are more than `region_radius` apart (a jump of false matches). The pieces
are the contours of everything below (regions, p3 "on the remaining contours", the contour
rule of step 8). Reading: the paper's contours are image contours, cut at image corners
(`ivc.contours`); but an image contour can be straight where the edge it shows bends in space
(a box's top edge running away from the camera continued by a vertical edge below it), and a
contour over two faces' edges hands p1, p2 and p3 to a plane across them. Cutting where the
wireframe bends keeps each contour on one edge. `corner_deg = 180` keeps the contours whole.
Measured on the design split of `scene.generated` only.

Contour region of a point: the points of its own contour up to `region_half` places before
and after it along the contour and within `region_radius` of it (the radius cuts the jumps
that false matches make along a contour). Only p1 and p3 with at least `min_region` points in
their region are used: a lone point (e.g. a scattered false match) is no contour region.

The search (`search_planes`, one routine for every seeding strategy, which only supplies the
order in which p1 is tried):
  1. p1: the next point of the seed order that is not yet an inlier of an accepted plane.
  2. p2: on p1's contour, the point farthest from p1 with `p2_min <= |p2 - p1| <= p2_max`
     (nearby, but not so close that the line p1 p2 is ill-defined); none: next seed.
  3. The line through p1 along the least-squares direction of the regions of p1 and p2. For
     noise-free points this is the line p1 p2; with depth noise the exact line p1 p2 tilts by
     noise / |p2 - p1| (~3 deg at 1 mm and 2 cm), which twists the three-point planes of one
     face apart by more than the pick separation of step 5 and hands all picks of a p1 to the
     same face. The candidate plane of (p1, p2, p3) is the plane through this line and p3.
  4. p3: every `p3_stride`-th point of the other contours at least `min_tri_height` from the
     line (a point on it defines no plane). All candidates are scored at once: the fraction of
     each of the three regions within `screen_factor * tau` of the candidate plane; the score
     is the smallest of the three fractions, and candidates scoring >= `accept_frac` go on.
  5. Several planes per p1 (p1 on an edge lies on two faces): from the best score down (ties:
     lower index) a candidate is picked and every candidate whose p3 lies on the picked plane
     (within the screening tolerance) or whose normal is within `pick_sep_deg` of it is
     dropped, up to `max_planes_per_seed` picks. All candidate planes contain the line, so
     they differ only by their rotation about it, which the angle measures.
  6. RANSAC over the regions of p1, p2 and p3, all picks at once: `ransac_iters` planes, each
     through one random point of each region (three points of the union would mostly fall on
     the straight stretch through p1 and p2), scored by the number of region points within
     `tau`; the best is refitted (least squares) to its region inliers.
  7. Accepted when at least `accept_frac` of each of the three regions lies within `tau` of
     the optimised plane (the paper's "enough contour points neighbouring p1, p2 and p3").
  8. Least-squares regression on all points within `tau` of it, `refit_iters` times (each fit
     on the inliers of the previous plane). Regression is orthogonal (total least squares =
     PCA: the normal is the smallest eigenvector of the inliers' covariance), as the planes
     have any orientation and `z = ax + by + c` fails on vertical faces. An inlier is a point
     within `tau` on a contour of which at least `min_contour_inliers` points are within
     `tau`: the paper fits "contour points", and a lone point where a contour crosses the
     plane (or a scattered false match) would tilt the PCA axes, the wrist and the extent;
     whole false-match contours near the plane still count, as the paper intends.
  9. PCA of the inliers: eigenvalues lambda1 >= lambda2 >= lambda3 of the (1/n) covariance, in
     m^2. Degenerate planes are dropped before they can claim points: fewer than `min_inliers`
     inliers, or lambda2 / lambda1 < `min_ratio` (a single straight edge, extent in one
     direction only), or sqrt(lambda2) < `min_width_sd` (6 mm; issue 27: the paper filters
     "degenerate planes that have a small extension in one direction", an absolute size; a
     plane of two short stretches a few mm apart is as compact as it is useless, and eq.
     (1), divided by lambda1 + lambda2, ranks it first; the outline of the smallest face
     of 3 cm has sqrt(lambda2) >= 12 mm; chosen on the design split of `scene.generated`).
     So is a plane that coincides with the support plane (the table, given as `support`; docs/readings.md sec. 8: the table is the support, never a graspable face): its normal
     within `support_angle_deg` of the table's and its centre within `support_dist` of it, or
     at least `support_frac` of its inliers within `support_dist` of the table (a plane
     through an object's contact line, tilted about it, is made of table points all the
     same). 10 deg and 6 mm: the table's height is measured 1-3 mm above the true one
     (`ivc.attention`) and the wireframe's depth noise is a few mm; the lowest graspable
     faces of the scenes (the magnifier box's top, 3 cm) are far from both bounds.
     The points within `support_dist` of the support plane are the table's from the start:
     unavailable as p1, as if assigned to it (a seed on a contact line would only find planes
     through it tilted into the objects), still usable as p2, p3 and inliers.
     Seen through (issue 27; only with a `viewpoint`, the left camera's centre): a face
     the camera sees hides what lies behind it and is not itself hidden, so every
     wireframe point whose viewing ray crosses the plane inside the face (the convex hull
     of the inliers in the plane, shrunk by `visibility_margin`) must lie on it. A plane
     with at least max(`min_seen_through`, `max_seen_through_frac` * inliers) points whose
     ray crosses it there but which lie more than `visibility_tol` off it (in front: an
     edge that would occlude it, as the shared edge of a plane spanning a box's corner or
     an object standing on the table plane; behind: a contour seen through it) is dropped
     too. Reading: the paper ranks by eq. (1) only; its planes are meant to be the
     object's visible faces (sec. 6, Fig. 4), which this makes explicit. Measured on the
     design split of `scene.generated` only.
     Otherwise the plane is kept and its inliers become unavailable as p1 (they may still
     serve as p2 or p3: the paper restricts only p1).
  10. After the last seed: normals are oriented away from the mean of all wireframe points
     (all P of them, outliers included, as written), the support of eq. (1) is computed,
     planes are sorted by support (best first, stable) and near-duplicates removed.

Seeding strategies (`seed_order`), the comparison of IVC sec. 7:
  proposed: the points with `is_local_max`, highest probability first (ties: lower index);
    all of them are considered, as in the paper.
  random: a permutation of all points from the given Generator.
  longest_first: the points of the longest contour (most points: points are sampled evenly in
    the image, so this is the image length) in order along it, then the next longest, ...
  Budget: the search stops after `budget` seeds have been tried (available seeds; skipped
  ones do not count). For proposed it is the number of local maxima; random and longest_first
  get the same number (the paper compares the strategies for speed and reliability, so each
  gets as many tries as the proposed one), or all P points when there are no local maxima.
  `seed_budget > 0` caps all three.

Support, eq. (1): support = sum_j w(p_j) P(p_j) / (lambda1 + lambda2), the sum over ALL P
points (as written, not the inliers), d the orthogonal point-plane distance.
  The printed weight w = 1 - 2 / (1 + exp(-d)) is 0 at d = 0 and falls to -1 as d grows: it
  would make every point, the close ones most weakly, count against the plane, and the text
  says the opposite ("support from points that are close"). With d in metres it is also nearly
  constant (d ~ 1e-3 gives w ~ -5e-4). The reading taken: the logistic decay
  w(d) = 2 - 2 / (1 + exp(-d / s)) = 1 - tanh(d / 2s), i.e. the printed expression plus one
  with the distance measured in units of a scale s: w(0) = 1, w(s) = 0.54, w(3 s) = 0.095,
  w -> 0 far away; in (0, 1] for d >= 0. s = `weight_scale`, 5 mm by default (the inlier
  distance tau: a point at tau still counts half).
  lambda1 + lambda2 in m^2 (the (1/n) covariance), so support is in m^-2. It is not divided by
  P: supports compare planes of one wireframe.

Near-duplicates: planes q and r (q of higher support) are duplicates when their normals are
within `dup_angle_deg` (|n_q . n_r| >= cos, sign-free) and their inlier sets overlap by at
least `dup_overlap` of the smaller set (|I_q & I_r| / min(|I_q|, |I_r|)); r is removed.
`dup_angle_deg = 0` disables the removal. Removing assigned points already avoids most
duplicates; what is left is typically a face found again from a seed on its other edge.

Everything is NumPy (float64): the per-seed candidate scoring (all p3 at once, (C, K) region
distances), the RANSAC (picks x iterations x region points) and the refits ((P,) distances)
are vectorised; only the loop over seeds is Python. The number of planes is data-dependent,
so the bundle is not padded (it is not meant to cross jit).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mjxgrasp.types import _pytree

Array = Any

STRATEGIES = ("proposed", "random", "longest_first")


@_pytree
class Planes:
    """Plane hypotheses pi_i = (n_i, mu_i) of one wireframe, sorted by support, best first.

    Fields (Q planes, P wireframe points):
      normal: (Q, 3) float, unit normal, oriented away from the mean of all wireframe points.
      centre: (Q, 3) float, mu_i, mean of the inliers (on the plane), metres.
      support: (Q,) float, eq. (1), m^-2 (see module docstring).
      eigenvalues: (Q, 3) float, lambda1 >= lambda2 >= lambda3 of the inliers' covariance, m^2.
      eigenvectors: (Q, 3, 3) float, columns e1, e2, e3 for lambda1..3; e3 == normal and
        e1 x e2 = e3 (right-handed). e1 is the major in-plane axis, e2 the minor one.
      extent: (Q, 2) float, range of the inliers along e1 and e2, metres.
      n_inliers: (Q,) int, number of inliers.
      inlier: (Q, P) bool, the points the final plane was fitted to: within tau of the
        previous refit iterate, on contours with >= `min_contour_inliers` such points.
      seed: (Q,) int, index of the p1 that produced the plane.
      seeds_tried: int (static), number of seeds tried by the search (skipped ones excluded).
    """

    normal: Array
    centre: Array
    support: Array
    eigenvalues: Array
    eigenvectors: Array
    extent: Array
    n_inliers: Array
    inlier: Array
    seed: Array
    seeds_tried: int = dataclasses.field(default=0, metadata={"static": True})

    @property
    def q(self) -> int:
        return int(self.support.shape[0])


@dataclasses.dataclass(frozen=True)
class PlaneConfig:
    """Every threshold of the plane search (units in brackets).

    Fields:
      tau: [m] inlier distance (RANSAC, acceptance, regression, assignment).
      screen_factor: [1] the (p1, p2, p3) plane screens candidates at `screen_factor * tau`
        (the three-point plane is tilted by the depth noise of its points; RANSAC fixes it).
      p2_min, p2_max: [m] distance of p2 from p1 on p1's contour.
      region_half: [points] a contour region is up to this many points each side of its centre
        along the contour ...
      region_radius: [m] ... and within this distance of it (cuts false-match jumps).
      min_tri_height: [m] smallest distance of p3 from the line p1 p2.
      min_region: [points] p1 and p3 need at least this many points in their contour region
        (an isolated point, e.g. a scattered false match, is no contour region).
      max_planes_per_seed: [planes] picks per p1 (step 5).
      pick_sep_deg: [deg] picks of one p1 differ by at least this angle (step 5).
      ransac_iters: [1] RANSAC samples per pick.
      accept_frac: [1] fraction of each region within tau for acceptance (and screening).
      refit_iters: [1] least-squares refits on all points within tau (>= 1).
      min_inliers: [points] fewer inliers -> degenerate, dropped.
      min_ratio: [1] lambda2 / lambda1 below this -> degenerate (one straight edge), dropped.
      weight_scale: [m] s of the support weight w(d) = 1 - tanh(d / 2s).
      dup_angle_deg: [deg] normals within this angle may be duplicates (0 disables).
      dup_overlap: [1] inlier overlap (of the smaller set) for duplicates.
      p3_stride: [points] p3 candidates are every `p3_stride`-th point of the other contours
        (neighbouring p3 give nearly the same plane, and RANSAC over the region refines it).
      seed_budget: [seeds] if > 0, at most this many seeds are tried (every strategy).
      min_contour_inliers: [points] a point within tau is an inlier only if at least this many
        points of its contour are within tau (see module docstring, step 8).
      support_angle_deg: [deg] a plane this parallel to the support plane ...
      support_dist: [m] ... and with its centre this close to it coincides with it; so does
        one with `support_frac` of its inliers this close (step 9).
      support_frac: [1] see support_dist.
      corner_deg: [deg] a contour is cut where its 3D course turns by this much (180: never).
      corner_points: [points] the turn is measured between this many places before and after.
      min_width_sd: [m] sqrt(lambda2) below this -> degenerate, dropped (step 9).
      max_tangent_deg: [deg] an inlier's contour runs at most this steeply through the plane
        (step 8; 90, the default: no limit). Tried at 30 deg (issue 27): no gain in faces on
        the design split, and on the IVC scenes the first grasp's R_g fell (canister 1 of 6
        runs against 6 of 6 without it, clutter:1 0 against 4): off.
      visibility_tol: [m] a point this far off a plane, whose viewing ray crosses the plane
        inside its face, contradicts it (step 9, seen through; only with a viewpoint).
      visibility_margin: [m] the face (the inliers' hull) is shrunk by this for that test.
      max_seen_through_frac, min_seen_through: [1], [points] a plane with at least
        max(min_seen_through, max_seen_through_frac * inliers) contradicting points is
        dropped.
    """

    tau: float = 0.005
    screen_factor: float = 2.0
    p2_min: float = 0.01
    p2_max: float = 0.03
    region_half: int = 8
    region_radius: float = 0.04
    min_tri_height: float = 0.01
    min_region: int = 5
    max_planes_per_seed: int = 4
    pick_sep_deg: float = 10.0
    ransac_iters: int = 64
    accept_frac: float = 0.6
    refit_iters: int = 2
    min_inliers: int = 15
    min_ratio: float = 0.02
    weight_scale: float = 0.005
    dup_angle_deg: float = 10.0
    dup_overlap: float = 0.5
    p3_stride: int = 2
    seed_budget: int = 0
    min_contour_inliers: int = 5
    support_angle_deg: float = 10.0
    support_dist: float = 0.006
    support_frac: float = 0.8
    corner_deg: float = 35.0
    corner_points: int = 5
    max_tangent_deg: float = 90.0
    min_width_sd: float = 0.006
    visibility_tol: float = 0.01
    visibility_margin: float = 0.005
    max_seen_through_frac: float = 0.2
    min_seen_through: int = 6

    def __post_init__(self):
        for name in ("tau", "p2_max", "region_radius", "weight_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"PlaneConfig.{name} must be a finite number > 0 [m], got {v}")
        for name in ("p2_min", "min_tri_height", "min_ratio"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PlaneConfig.{name} must be finite and >= 0, got {v}")
        if self.p2_min > self.p2_max:
            raise ValueError(f"PlaneConfig.p2_min ({self.p2_min}) exceeds p2_max ({self.p2_max})")
        if not (math.isfinite(self.screen_factor) and self.screen_factor >= 1):
            raise ValueError(f"PlaneConfig.screen_factor must be >= 1, got {self.screen_factor}")
        if not 0.0 <= self.support_angle_deg < 90.0:
            raise ValueError(f"PlaneConfig.support_angle_deg must be in [0, 90), got "
                             f"{self.support_angle_deg}")
        if not (math.isfinite(self.support_dist) and self.support_dist >= 0):
            raise ValueError(f"PlaneConfig.support_dist must be finite and >= 0 [m], got "
                             f"{self.support_dist}")
        for name in ("visibility_tol", "visibility_margin", "min_width_sd"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PlaneConfig.{name} must be finite and >= 0 [m], got {v}")
        for name in ("accept_frac", "dup_overlap", "support_frac", "max_seen_through_frac"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"PlaneConfig.{name} must be in [0, 1], got {v}")
        if not 0.0 < self.max_tangent_deg <= 90.0:
            raise ValueError(f"PlaneConfig.max_tangent_deg must be in (0, 90], got "
                             f"{self.max_tangent_deg}")
        if not 0.0 < self.corner_deg <= 180.0:
            raise ValueError(f"PlaneConfig.corner_deg must be in (0, 180], got {self.corner_deg}")
        if not 0.0 < self.pick_sep_deg < 90.0:
            raise ValueError(f"PlaneConfig.pick_sep_deg must be in (0, 90), got "
                             f"{self.pick_sep_deg}")
        if not 0.0 <= self.dup_angle_deg < 90.0:
            raise ValueError(f"PlaneConfig.dup_angle_deg must be in [0, 90), got "
                             f"{self.dup_angle_deg}")
        for name, lo in (("region_half", 1), ("max_planes_per_seed", 1), ("ransac_iters", 1),
                         ("refit_iters", 1), ("min_inliers", 3), ("min_region", 1),
                         ("seed_budget", 0), ("p3_stride", 1),
                         ("min_contour_inliers", 1), ("min_seen_through", 0),
                         ("corner_points", 1)):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= lo):
                raise ValueError(f"PlaneConfig.{name} must be an int >= {lo}, got {v!r}")

    def replace(self, **overrides: Any) -> PlaneConfig:
        """A validated copy with some fields changed; unknown names are a ValueError."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown PlaneConfig field(s) {unknown}; valid: {sorted(names)}")
        return dataclasses.replace(self, **overrides)


def default_config() -> PlaneConfig:
    """The locked defaults."""
    return PlaneConfig()


# ---------------------------------------------------------------------------- small pieces

def _cross(a, b):
    """np.cross for (..., 3) arrays, without its axis bookkeeping (hot in the search loop)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def support_weight(d, scale: float):
    """w(d) = 2 - 2 / (1 + exp(-|d| / scale)) = 1 - tanh(|d| / (2 scale)): 1 at 0, -> 0 far.

    Args:
      d: (...) point-plane distances, metres (the sign is ignored).
      scale: s, metres.
    Returns:
      (...) weights in (0, 1].
    """
    return 1.0 - np.tanh(np.abs(np.asarray(d, dtype=np.float64)) / (2.0 * scale))


def plane_support(points, prob, normal, centre, eigenvalues, scale: float) -> np.ndarray:
    """Eq. (1) for Q planes: sum over all P points of w(d) P(p) / (lambda1 + lambda2).

    Args:
      points: (P, 3) m. prob: (P,) grasp-point probabilities.
      normal: (Q, 3) unit. centre: (Q, 3) m, a point of each plane.
      eigenvalues: (Q, 3) m^2, descending. scale: weight scale s, m.
    Returns:
      (Q,) support, m^-2.
    """
    points = np.asarray(points, np.float64)
    normal = np.asarray(normal, np.float64).reshape(-1, 3)
    centre = np.asarray(centre, np.float64).reshape(-1, 3)
    eigenvalues = np.asarray(eigenvalues, np.float64).reshape(-1, 3)
    d = points @ normal.T - np.sum(normal * centre, axis=1)  # (P, Q)
    num = np.asarray(prob, np.float64) @ support_weight(d, scale)
    return num / np.maximum(eigenvalues[:, 0] + eigenvalues[:, 1], 1e-300)


def _pca_moments(n, s1, s2):
    """Batched PCA planes from moments: n (k,) counts, s1 (k, 3) sums, s2 (k, 9) sums of x x^T.

    Returns normal (k, 3), centre (k, 3), eigenvalues (k, 3) descending, eigenvectors
    (k, 3, 3) columns e1, e2, e3 (right-handed, e3 = normal). Rows with n < 3 come back NaN.
    """
    n = np.asarray(n, np.float64)
    bad = n < 3
    nn = np.where(bad, 1.0, n)[:, None]
    c = s1 / nn
    cov = (s2 / nn).reshape(-1, 3, 3) - c[:, :, None] * c[:, None, :]
    cov = np.where(bad[:, None, None], np.eye(3), 0.5 * (cov + cov.transpose(0, 2, 1)))
    lam, vec = np.linalg.eigh(cov)
    lam, vec = lam[:, ::-1], vec[:, :, ::-1].copy()
    vec[:, :, 1] = _cross(vec[:, :, 2], vec[:, :, 0])
    out = [vec[:, :, 2].copy(), c, np.maximum(lam, 0.0), vec]
    for a in out:
        a[bad] = np.nan
    return tuple(out)


def fit_plane(points) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Orthogonal least-squares plane (PCA) of (M >= 3, 3) points.

    Returns:
      normal (3,) unit (= e3), centre (3,) the mean, eigenvalues (3,) descending of the (1/M)
      covariance in m^2, eigenvectors (3, 3) columns e1, e2, e3, right-handed.
    """
    x = np.asarray(points, np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 3:
        raise ValueError(f"fit_plane needs (M >= 3, 3) points, got shape {x.shape}")
    c = x.mean(axis=0)
    lam, vec = np.linalg.eigh((x - c).T @ (x - c) / x.shape[0])
    lam, vec = lam[::-1], vec[:, ::-1].copy()
    vec[:, 1] = _cross(vec[:, 2], vec[:, 0])
    return vec[:, 2].copy(), c, np.maximum(lam, 0.0), vec


def _validate(points, contour, prob, is_local_max):
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (P, 3), got {points.shape}")
    p = points.shape[0]
    if p == 0:
        raise ValueError("empty wireframe: points has no rows (P = 0)")
    points = points.astype(np.float64)
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise ValueError(f"points contain NaN or inf at rows {np.flatnonzero(bad)[:10].tolist()}")
    arrays = {"contour": np.asarray(contour), "prob": np.asarray(prob),
              "is_local_max": np.asarray(is_local_max)}
    for name, a in arrays.items():
        if a.shape != (p,):
            raise ValueError(f"{name} must have shape (P,) = ({p},) like points, got {a.shape}")
    contour = arrays["contour"]
    if not np.issubdtype(contour.dtype, np.integer):
        raise ValueError(f"contour must be integer ids, got dtype {contour.dtype}")
    prob = arrays["prob"].astype(np.float64)
    bad = ~(np.isfinite(prob) & (prob >= 0) & (prob <= 1))
    if bad.any():
        raise ValueError(f"prob must be in [0, 1]; bad at rows {np.flatnonzero(bad)[:10].tolist()}")
    if arrays["is_local_max"].dtype != bool:
        raise ValueError(f"is_local_max must be bool, got dtype {arrays['is_local_max'].dtype}")
    starts = np.concatenate(([0], np.flatnonzero(np.diff(contour) != 0) + 1))
    ids = contour[starts]
    if np.unique(ids).size != ids.size:
        uniq, counts = np.unique(ids, return_counts=True)
        dup = uniq[counts > 1].tolist()
        raise ValueError(f"points of one contour must be consecutive; contour ids {dup[:10]} "
                         "occur in several runs")
    return points, contour.astype(np.int64), prob, arrays["is_local_max"]


def seed_order(strategy: str, contour, prob, is_local_max, rng: np.random.Generator,
               cfg: PlaneConfig | None = None) -> tuple[np.ndarray, int]:
    """The order in which p1 is tried and the number of seeds the search may try.

    Args:
      strategy: one of `STRATEGIES` (see module docstring).
      contour: (P,) int. prob: (P,) float. is_local_max: (P,) bool.
      rng: numpy Generator (used by "random" only).
      cfg: PlaneConfig (its `seed_budget`).
    Returns:
      (order (S,) int point indices, budget int).
    """
    cfg = cfg or default_config()
    contour, prob, is_local_max = np.asarray(contour), np.asarray(prob), np.asarray(is_local_max)
    p = contour.shape[0]
    n_max = int(is_local_max.sum())
    budget = n_max if n_max > 0 else p
    if strategy == "proposed":
        idx = np.flatnonzero(is_local_max)
        order = idx[np.lexsort((idx, -prob[idx]))]
        budget = order.size
    elif strategy == "random":
        order = rng.permutation(p)
    elif strategy == "longest_first":
        starts = np.concatenate(([0], np.flatnonzero(np.diff(contour) != 0) + 1))
        lengths = np.diff(np.concatenate((starts, [p])))
        runs = np.lexsort((starts, -lengths))  # longest first, ties: earlier contour
        order = np.concatenate([np.arange(starts[r], starts[r] + lengths[r]) for r in runs])
    else:
        raise ValueError(f"unknown seeding strategy {strategy!r}; expected one of {STRATEGIES}")
    if cfg.seed_budget > 0:
        budget = min(budget, cfg.seed_budget)
    return order.astype(np.int64), int(budget)


def _regions(points, block, cfg):
    """(P, K) neighbourhood table along each contour: indices (self-filled) and validity mask."""
    p = points.shape[0]
    off = np.arange(-cfg.region_half, cfg.region_half + 1)
    idx = np.arange(p)[:, None] + off[None, :]
    inside = (idx >= 0) & (idx < p)
    idx = np.where(inside, idx, np.arange(p)[:, None])
    ok = inside & (block[idx] == block[:, None])
    ok &= np.linalg.norm(points[idx] - points[:, None, :], axis=2) <= cfg.region_radius
    idx = np.where(ok, idx, np.arange(p)[:, None])
    return idx, ok


def _empty(p: int, tried: int) -> Planes:
    return Planes(normal=np.zeros((0, 3)), centre=np.zeros((0, 3)), support=np.zeros(0),
                  eigenvalues=np.zeros((0, 3)), eigenvectors=np.zeros((0, 3, 3)),
                  extent=np.zeros((0, 2)), n_inliers=np.zeros(0, np.int64),
                  inlier=np.zeros((0, p), bool), seed=np.zeros(0, np.int64), seeds_tried=tried)


def _ransac(points, r1, r2, g3, m3, rng, cfg):
    """RANSAC over the regions of (p1, p2, p3_k) for k picks at once.

    r1, r2: (n1,), (n2,) indices; g3, m3: (k, K) region indices and mask of each p3.
    Returns (k, 3) unit normals and (k,) offsets of the refined planes (NaN where none).
    """
    k, it = g3.shape[0], cfg.ransac_iters
    n3 = m3.sum(axis=1)
    g3c = np.take_along_axis(g3, np.argsort(~m3, axis=1, kind="stable"), axis=1)
    ia = r1[rng.integers(r1.size, size=(k, it))]
    ib = r2[rng.integers(r2.size, size=(k, it))]
    ic = np.take_along_axis(g3c, (rng.random((k, it)) * n3[:, None]).astype(np.int64), axis=1)
    pa = points[ia]
    nrm = _cross(points[ib] - pa, points[ic] - pa)
    ln = np.linalg.norm(nrm, axis=2)
    nrm = nrm / np.maximum(ln, 1e-300)[..., None]
    off = np.sum(nrm * pa, axis=2)
    r12 = np.unique(np.concatenate((r1, r2)))
    s_idx = np.concatenate((np.broadcast_to(r12, (k, r12.size)), g3), axis=1)  # (k, S)
    s_ok = np.concatenate((np.ones((k, r12.size), bool), m3), axis=1)
    xs = points[s_idx]  # (k, S, 3)
    d = np.abs(np.einsum("ksx,kix->kis", xs, nrm) - off[..., None])  # (k, it, S)
    count = np.sum((d <= cfg.tau) & s_ok[:, None, :], axis=2)
    count = np.where(ln > 1e-12, count, -1)
    best = np.argmax(count, axis=1)
    inl = (d[np.arange(k), best] <= cfg.tau) & s_ok & (count[np.arange(k), best] >= 0)[:, None]
    w = inl.astype(np.float64)
    s2 = np.einsum("ks,ksi,ksj->kij", w, xs, xs).reshape(k, 9)
    normals, centres, _, _ = _pca_moments(w.sum(axis=1), np.einsum("ks,ksi->ki", w, xs), s2)
    return normals, np.sum(normals * centres, axis=1)


def split_at_corners(points, contour, cfg: PlaneConfig | None = None) -> np.ndarray:
    """(P,) int contour ids after cutting at 3D corners and jumps (module docstring).

    The pieces keep the order of the points; ids are 0, 1, ... in that order.
    """
    cfg = cfg or default_config()
    points = np.asarray(points, np.float64)
    contour = np.asarray(contour)
    p = points.shape[0]
    if p == 0:
        return contour.astype(np.int64)
    new = np.diff(contour) != 0  # (P - 1,): a new piece starts at i + 1
    new |= np.linalg.norm(np.diff(points, axis=0), axis=1) > cfg.region_radius
    if cfg.corner_deg < 180.0:
        k = cfg.corner_points
        i = np.arange(p)
        lo, hi = i - k, i + k
        ok = (lo >= 0) & (hi < p)
        lo, hi = np.clip(lo, 0, p - 1), np.clip(hi, 0, p - 1)
        ok &= (contour[lo] == contour) & (contour[hi] == contour)
        d1, d2 = points - points[lo], points[hi] - points
        n1, n2 = np.linalg.norm(d1, axis=1), np.linalg.norm(d2, axis=1)
        ok &= (n1 >= 0.003) & (n2 >= 0.003) & (n1 <= 0.03) & (n2 <= 0.03)
        cos = np.sum(d1 * d2, axis=1) / np.maximum(n1 * n2, 1e-12)
        hot = ok & (cos <= math.cos(math.radians(cfg.corner_deg)))
        turn = np.where(hot, -cos, -np.inf)
        q = 0
        while q < p:
            if not hot[q]:
                q += 1
                continue
            r = q
            while r + 1 < p and hot[r + 1] and contour[r + 1] == contour[q]:
                r += 1
            c = q + int(np.argmax(turn[q:r + 1]))
            if 0 < c:
                new[c - 1] = True  # the corner point starts the next piece
            q = r + 1
    return np.concatenate(([0], np.cumsum(new))).astype(np.int64)


def _tangents(pts, starts, ends, block, half: int = 2, min_len: float = 0.002):
    """(P, 3) unit 3D tangents along the contours (the chord from `half` places before to
    `half` after, clipped to the contour) and (P,) whether the chord is at least `min_len`."""
    i = np.arange(pts.shape[0])
    lo = np.maximum(i - half, starts[block])
    hi = np.minimum(i + half, ends[block] - 1)
    d = pts[hi] - pts[lo]
    ln = np.linalg.norm(d, axis=1)
    ok = ln >= min_len
    return d / np.maximum(ln, 1e-12)[:, None], ok


def seen_through(pts, normal, offset, inlier, vec, centre, viewpoint, cfg) -> np.ndarray:
    """(k,) int: per plane, the points that contradict it as a visible face (step 9).

    pts (P, 3); normal (k, 3), offset (k,) (normal . X = offset); inlier (k, P) bool; vec
    (k, 3, 3) in-plane axes e1, e2 in columns 0, 1; centre (k, 3); viewpoint (3,) in the
    points' frame.
    """
    from scipy.spatial import ConvexHull, QhullError

    out = np.zeros(normal.shape[0], np.int64)
    ray = pts - viewpoint  # (P, 3)
    for q in range(normal.shape[0]):
        n, o = normal[q], offset[q]
        den = ray @ n
        good = np.abs(den) > 1e-9
        t = np.where(good, (o - viewpoint @ n) / np.where(good, den, 1.0), -1.0)
        hit = good & (t > 0)
        Y = viewpoint + t[:, None] * ray
        axes = vec[q][:, :2]
        uv = (Y - centre[q]) @ axes
        own = (pts[inlier[q]] - centre[q]) @ axes
        try:
            hull = ConvexHull(own)
        except (QhullError, ValueError):
            continue
        eq = hull.equations  # A uv + b <= 0 inside
        inside = np.all(uv @ eq[:, :2].T + eq[:, 2] <= -cfg.visibility_margin, axis=1)
        off = np.abs(pts @ n - o) > cfg.visibility_tol
        out[q] = int(np.sum(hit & inside & off))
    return out


def search_planes(points, contour, prob, order, budget: int, rng: np.random.Generator,
                  cfg: PlaneConfig | None = None, support=None, viewpoint=None) -> Planes:
    """The plane search of IVC sec. 6 for a given seed order (steps 1-10, module docstring).

    Args:
      points: (P, 3) m. contour: (P,) int, consecutive per contour. prob: (P,) in [0, 1].
      order: (S,) int, the seed points in the order they are tried.
      budget: the search stops after this many seeds have been tried.
      rng: numpy Generator for RANSAC.
      cfg: PlaneConfig.
      support: (4,) (n, d) of the support plane n . X + d = 0 (n unit, the points' frame), or
        None: planes that coincide with it are dropped (module docstring, step 9).
      viewpoint: (3,) the camera centre in the points' frame, or None: planes the camera
        would see through are dropped (module docstring, step 9).
    Returns:
      Planes, sorted by support, near-duplicates removed. Inputs are assumed valid (see
      `find_planes`, which validates them).
    """
    cfg = cfg or default_config()
    points = np.asarray(points, np.float64)
    contour = split_at_corners(points, contour, cfg)
    p = points.shape[0]
    starts = np.concatenate(([0], np.flatnonzero(np.diff(contour) != 0) + 1))
    ends = np.concatenate((starts[1:], [p]))
    block = np.repeat(np.arange(starts.size), ends - starts)
    origin = points.mean(axis=0)
    pts = points - origin  # centred: the moment sums of the refits stay well conditioned
    if support is not None:
        sup_n = np.asarray(support, np.float64)[:3]
        sup_d = float(np.asarray(support, np.float64)[3] + sup_n @ origin)  # centred frame
        on_support = np.abs(pts @ sup_n + sup_d) <= cfg.support_dist  # (P,)
        cos_support = math.cos(math.radians(cfg.support_angle_deg))
    view = None if viewpoint is None else np.asarray(viewpoint, np.float64) - origin
    tangent, tan_ok = _tangents(pts, starts, ends, block)
    sin_tangent = math.sin(math.radians(cfg.max_tangent_deg))
    outer = (pts[:, :, None] * pts[:, None, :]).reshape(p, 9)
    nbr, nbr_ok = _regions(pts, block, cfg)
    n_region = nbr_ok.sum(axis=1)
    px, py, pz = (np.ascontiguousarray(pts[:, k]) for k in range(3))
    tol = cfg.screen_factor * cfg.tau
    cos_sep = math.cos(math.radians(cfg.pick_sep_deg))
    assigned = np.zeros(p, bool) if support is None else on_support.copy()
    found = []  # (normal, centre, eigenvalues, eigenvectors, inlier mask, seed)
    tried = 0
    for i in np.asarray(order, np.int64):
        if tried >= budget:
            break
        if assigned[i]:
            continue
        tried += 1
        if n_region[i] < cfg.min_region:
            continue
        b = block[i]
        s, e = starts[b], ends[b]
        d12 = np.linalg.norm(pts[s:e] - pts[i], axis=1)
        ok = (d12 >= cfg.p2_min) & (d12 <= cfg.p2_max)
        if not ok.any():
            continue
        j = s + int(np.argmax(np.where(ok, d12, -np.inf)))
        r1, r2 = nbr[i][nbr_ok[i]], nbr[j][nbr_ok[j]]
        r12 = np.unique(np.concatenate((r1, r2)))
        x12 = pts[r12] - pts[r12].mean(axis=0)
        u = np.linalg.eigh(x12.T @ x12)[1][:, 2]  # least-squares direction of the p1-p2 stretch
        cand = np.concatenate((np.arange(0, s), np.arange(e, p)))[::cfg.p3_stride]
        nrm = _cross(u, pts[cand] - pts[i])
        h = np.linalg.norm(nrm, axis=1)
        keep = (h >= max(cfg.min_tri_height, 1e-12)) & (n_region[cand] >= cfg.min_region)
        cand, nrm = cand[keep], nrm[keep] / h[keep, None]
        if cand.size == 0:
            continue
        off = nrm @ pts[i]
        f1 = np.mean(np.abs(pts[r1] @ nrm.T - off) <= tol, axis=0)
        f2 = np.mean(np.abs(pts[r2] @ nrm.T - off) <= tol, axis=0)
        g3, m3 = nbr[cand], nbr_ok[cand]
        d3 = np.abs(px[g3] * nrm[:, 0:1] + py[g3] * nrm[:, 1:2] + pz[g3] * nrm[:, 2:3]
                    - off[:, None])
        f3 = np.sum((d3 <= tol) & m3, axis=1) / n_region[cand]
        score = np.minimum(np.minimum(f1, f2), f3)
        passing = np.flatnonzero(score >= cfg.accept_frac)
        if passing.size == 0:
            continue
        passing = passing[np.argsort(-score[passing], kind="stable")]
        p3, n3 = pts[cand[passing]], nrm[passing]
        alive = np.ones(passing.size, bool)
        picks = []
        while alive.any() and len(picks) < cfg.max_planes_per_seed:
            t = int(np.argmax(alive))
            c = passing[t]
            picks.append(c)
            alive &= (np.abs(p3 @ nrm[c] - off[c]) > tol) & (np.abs(n3 @ nrm[c]) < cos_sep)
        picks = np.asarray(picks)
        normals, offsets = _ransac(pts, r1, r2, g3[picks], m3[picks], rng, cfg)
        ok = np.isfinite(offsets)
        normals, offsets, picks = normals[ok], offsets[ok], picks[ok]
        frac = [np.mean(np.abs(pts[r] @ normals.T - offsets) <= cfg.tau, axis=0) for r in (r1, r2)]
        d3 = np.abs(np.sum(pts[g3[picks]] * normals[:, None, :], axis=2) - offsets[:, None])
        frac.append(np.sum((d3 <= cfg.tau) & m3[picks], axis=1) / n_region[cand[picks]])
        ok = np.min(frac, axis=0) >= cfg.accept_frac
        if not ok.any():
            continue
        n, o = normals[ok], offsets[ok]
        for _ in range(cfg.refit_iters):
            inl = np.abs(pts @ n.T - o).T <= cfg.tau  # (k, P)
            on_contour = np.add.reduceat(inl.astype(np.int64), starts, axis=1)  # (k, runs)
            inl &= on_contour[:, block] >= cfg.min_contour_inliers
            if cfg.max_tangent_deg < 90.0:
                inl &= ~tan_ok[None, :] | (np.abs(n @ tangent.T) <= sin_tangent)
            w = inl.astype(np.float64)
            n, c, lam, vec = _pca_moments(w.sum(axis=1), w @ pts, w @ outer)
            o = np.sum(n * c, axis=1)
            if not np.isfinite(o).all():  # a refit left fewer than 3 inliers
                good = np.isfinite(o)
                n, o, c, lam, vec, inl = n[good], o[good], c[good], lam[good], vec[good], inl[good]
        count = inl.sum(axis=1)
        ok = (count >= cfg.min_inliers) & (lam[:, 1] >= cfg.min_ratio * lam[:, 0])
        ok &= lam[:, 1] >= cfg.min_width_sd ** 2
        if support is not None:
            parallel = (np.abs(n @ sup_n) >= cos_support) & \
                (np.abs(c @ sup_n + sup_d) <= cfg.support_dist)
            made_of = (inl & on_support).sum(axis=1) >= cfg.support_frac * np.maximum(count, 1)
            ok &= ~(parallel | made_of)
        if view is not None and ok.any():
            sel = np.flatnonzero(ok)
            bad = seen_through(pts, n[sel], o[sel], inl[sel], vec[sel], c[sel], view, cfg)
            ok[sel] &= bad < np.maximum(cfg.min_seen_through,
                                        cfg.max_seen_through_frac * count[sel])
        for q in np.flatnonzero(ok):
            found.append((n[q], c[q] + origin, lam[q], vec[q], inl[q], int(i)))
            assigned |= inl[q]
    if not found:
        return _empty(p, tried)
    normal = np.stack([f[0] for f in found])
    centre = np.stack([f[1] for f in found])
    lam = np.stack([f[2] for f in found])
    vec = np.stack([f[3] for f in found])
    inlier = np.stack([f[4] for f in found])
    seed = np.asarray([f[5] for f in found], np.int64)
    sign = np.where(np.sum(normal * (centre - points.mean(axis=0)), axis=1) < 0, -1.0, 1.0)
    normal = normal * sign[:, None]
    vec[:, :, 2] = normal
    vec[:, :, 1] = _cross(vec[:, :, 2], vec[:, :, 0])
    support = plane_support(points, prob, normal, centre, lam, cfg.weight_scale)
    rank = np.argsort(-support, kind="stable")
    keep = _dedupe(normal[rank], inlier[rank], cfg)
    sel = rank[keep]
    proj = np.matmul(points[None] - centre[sel][:, None], vec[sel][:, :, :2])  # (Q, P, 2)
    inl = inlier[sel]
    hi = np.where(inl[..., None], proj, -np.inf).max(axis=1)
    lo = np.where(inl[..., None], proj, np.inf).min(axis=1)
    return Planes(normal=normal[sel], centre=centre[sel], support=support[sel],
                  eigenvalues=lam[sel], eigenvectors=vec[sel], extent=hi - lo,
                  n_inliers=inl.sum(axis=1).astype(np.int64), inlier=inl, seed=seed[sel],
                  seeds_tried=tried)


def _dedupe(normal, inlier, cfg) -> np.ndarray:
    """Indices (into the support-sorted planes) kept after removing near-duplicates."""
    if cfg.dup_angle_deg <= 0:
        return np.arange(normal.shape[0])
    cos = math.cos(math.radians(cfg.dup_angle_deg))
    counts = inlier.sum(axis=1)
    f = inlier.astype(np.float32)  # exact: counts < 2^24
    inter = f @ f.T
    overlap = inter / np.maximum(np.minimum(counts[:, None], counts[None, :]), 1)
    dup = (np.abs(normal @ normal.T) >= cos) & (overlap >= cfg.dup_overlap)
    kept = []
    for q in range(normal.shape[0]):
        if not any(dup[q, r] for r in kept):
            kept.append(q)
    return np.asarray(kept, np.int64)


def find_planes(points, contour, prob, is_local_max, rng: np.random.Generator | int,
                strategy: str = "proposed", cfg: PlaneConfig | None = None,
                support=None, viewpoint=None) -> Planes:
    """Plane hypotheses of a wireframe, ranked by eq. (1) (IVC sec. 6).

    Args:
      points: (P, 3) wireframe points, metres, world frame.
      contour: (P,) int contour ids; the points of one contour consecutive, in order.
      prob: (P,) grasp-point probability in [0, 1].
      is_local_max: (P,) bool, the point lies in a local maximum of the probability map.
      rng: numpy Generator (or an int seed for one) for the random order and RANSAC.
      strategy: "proposed", "random" or "longest_first" (see module docstring).
      cfg: PlaneConfig; `default_config()` if None.
      support: (4,) the support plane (n, d), n . X + d = 0 in the points' frame (the table),
        or None (NaN counts as None): planes coinciding with it are dropped (step 9).
      viewpoint: (3,) the (left) camera centre in the points' frame, or None: planes the
        camera would see through are dropped (step 9, seen through).
    Returns:
      Planes, best first.
    Raises:
      ValueError: empty wireframe, wrong shapes, NaN/inf points, prob outside [0, 1], a contour
        split into several runs, an unknown strategy, or a support plane whose normal is
        not a unit vector.

    Example:
      >>> planes = find_planes(pts, contour, prob, is_max, rng=np.random.default_rng(0))
      >>> planes.normal[0], planes.support[0]
    """
    cfg = cfg or default_config()
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown seeding strategy {strategy!r}; expected one of {STRATEGIES}")
    points, contour, prob, is_local_max = _validate(points, contour, prob, is_local_max)
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    rng_order, rng_ransac = rng.spawn(2)
    order, budget = seed_order(strategy, contour, prob, is_local_max, rng_order, cfg)
    if support is not None:
        support = np.asarray(support, np.float64).reshape(-1)
        if support.shape != (4,):
            raise ValueError(f"support must be a (4,) plane (n, d), got shape {support.shape}")
        if not np.all(np.isfinite(support)):
            support = None
        elif abs(np.linalg.norm(support[:3]) - 1.0) > 1e-6:
            raise ValueError(f"support's normal must be a unit vector, got {support[:3]}")
    if viewpoint is not None:
        viewpoint = np.asarray(viewpoint, np.float64).reshape(-1)
        if viewpoint.shape != (3,) or not np.all(np.isfinite(viewpoint)):
            raise ValueError(f"viewpoint must be a finite (3,) point, got {viewpoint}")
    return search_planes(points, contour, prob, order, budget, rng_ransac, cfg, support,
                         viewpoint)
