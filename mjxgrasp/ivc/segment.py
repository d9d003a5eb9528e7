"""Figure-ground segmentation of the fixated object from a stereo pair (IVC sec. 3, Fig. 1d).

The paper segments the fixated object with the method of its ref. [9] (fixation on a salient
point; disparity and colour cues, the table as a dominant plane) and gives no numbers. This
module does the same with two cues, from the two images alone (a simulator's segmentation or
object poses are never an input); where the head looks is `ivc.attention`'s:

1. Colour. A background colour model is learnt from a ring of `border_px` pixels along the
   image border (the objects are assumed not to touch the border): a CIELAB histogram
   (`colour_bins` bins a channel, OpenCV's 8-bit Lab) of the ring, spread by one bin in every
   direction (so that shades within about one bin of a table colour count as table). A pixel
   whose colour has a spread frequency below `min_background_freq` is colour foreground. On a
   textured table the ring samples the texture's colours too.
2. Disparity and the table plane. Both images are rectified (`StereoRig.rectification`;
   skipped when it is the identity, as for a rendered rig) and matched densely with
   `cv2.StereoSGBM` at 1/`sgbm_scale` resolution over the disparities of
   `min_depth`..`max_depth`. A disparity is *trusted* only where the left image has texture
   (mean Sobel magnitude over the block > `min_texture`): SGBM fills untextured regions by
   smoothness, and there its values are guesses. The table plane: with the up direction known
   (`up`, the rig's world frame), its height is measured from sparse edge stereo
   (`ivc.attention.table_plane`: dense disparities are not good enough for it on an
   untextured table); without it, the plane is fitted by seeded RANSAC (`ransac_iters`
   triples, inliers within `plane_tol` m, least-squares refit on the inliers) to the
   back-projected trusted pixels that are colour background and at least `plane_margin_px`
   from any colour-foreground pixel (pixels next to an object get its disparity from SGBM's
   block); with fewer than `min_plane_points` such pixels (an untextured table) no plane is
   fitted and `Segmentation.plane` is NaN.
3. Combination, per pixel of the left image: foreground = colour foreground and not trusted-
   on-the-plane (|height| <= plane_tol; the table's texture and shadows on it drop out), or
   trusted-above-the-plane (height > `min_height` m, on the camera's side) where no table
   height came from edges (with `up`, the dense heights next to an object are the object's,
   SGBM's block, and would grow every object by a halo). Then a morphological opening
   (`open_px`) and closing (`close_px`) with elliptic kernels; holes are kept (a tape roll's
   hole shows the table).
4. The candidate regions are the 8-connected foreground components of at least `min_area_px`
   pixels. Without a `fixation`, `ivc.attention` keeps those standing above the table and
   fixates the most salient one; with one (a user's pick, in the left image), the object is
   the component that contains it, else the one nearest to it. Components are not split by
   depth: objects that touch in the image form one component (a known limit; in clutter the
   fixated region can hold several objects).

`right_mask` is where the object can appear in the right image: the left mask swept along the
rectified rows over the object's disparity interval (the 2nd-98th percentile of the trusted
disparities inside the mask, widened by `disparity_margin_px`; the whole searched range when
fewer than 20 are trusted), then dilated by 2 px. It is a superset (a band), meant to restrict
the right image's edges, not as a segmentation.

Units: pixels (the centre of the top-left pixel is (0, 0)), metres, the left camera frame of
`StereoRig` (OpenCV: x right, y down, z forward).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.types import _pytree
from mjxgrasp.rig import StereoRig


@dataclasses.dataclass(frozen=True)
class SegmentParams:
    """Parameters of `segment` (pixels at full resolution, metres, Lab units of OpenCV 8-bit).

    Fields:
      min_depth, max_depth: m, depth range searched by SGBM (disparity = f * b / depth).
      sgbm_scale: int, images are downscaled by this factor for SGBM (2: ~4x faster).
      sgbm_block: int, odd SGBM block size at the downscaled resolution.
      min_texture: mean Sobel gradient magnitude (grey levels / px) a block needs for its
        disparity to be trusted.
      border_px: px, width of the border ring that gives the background colour model.
      colour_bins: histogram bins per Lab channel (256 / colour_bins levels a bin).
      min_background_freq: a colour is background if this fraction of the ring's pixels has a
        colour within one bin of it.
      ransac_iters: RANSAC triples for the table plane.
      plane_tol: m, inlier distance of the table plane (and |height| counted as on the plane).
      min_height: m, a trusted pixel this far above the plane (towards the camera) is
        foreground.
      min_plane_points: fewest trusted table pixels for a plane to be fitted at all.
      plane_margin_px: px, table pixels closer than this to colour foreground are not used.
      max_plane_points: RANSAC scores on at most this many points (a seeded subsample).
      open_px, close_px: px, radii of the morphological opening and closing.
      min_area_px: px, smallest component that can be the object.
      disparity_margin_px: px, widening of the object's disparity interval (right_mask).
      seed: seed of the RANSAC sampling.
    """

    min_depth: float = 0.25
    max_depth: float = 1.5
    sgbm_scale: int = 2
    sgbm_block: int = 5
    min_texture: float = 3.0
    border_px: int = 12
    colour_bins: int = 32
    min_background_freq: float = 1e-3
    ransac_iters: int = 200
    plane_tol: float = 0.004
    min_height: float = 0.008
    min_plane_points: int = 300
    plane_margin_px: int = 12
    max_plane_points: int = 4000
    open_px: int = 2
    close_px: int = 3
    min_area_px: int = 150
    disparity_margin_px: float = 4.0
    seed: int = 0

    def __post_init__(self):
        if not 0.0 < self.min_depth < self.max_depth:
            raise ValueError(f"need 0 < min_depth < max_depth, got {self.min_depth}, {self.max_depth}")
        if self.sgbm_scale < 1 or self.sgbm_block < 1 or self.sgbm_block % 2 == 0:
            raise ValueError("sgbm_scale must be >= 1 and sgbm_block a positive odd number")
        if self.colour_bins < 2 or 256 % self.colour_bins:
            raise ValueError(f"colour_bins must divide 256, got {self.colour_bins}")
        if not 0.0 < self.min_background_freq < 1.0:
            raise ValueError(f"min_background_freq must be in (0, 1), got {self.min_background_freq}")
        for name in ("border_px", "ransac_iters", "min_plane_points", "max_plane_points"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("plane_tol", "min_height"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0 m, got {getattr(self, name)}")
        for name in ("min_texture", "open_px", "close_px", "min_area_px", "plane_margin_px",
                     "disparity_margin_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@_pytree
class Segmentation:
    """The fixated object and the diagnostics of its segmentation (numpy arrays).

    Fields:
      mask: (H, W) bool, the fixated object in the left image.
      right_mask: (H, W) bool, where the object can appear in the right image (a band, see
        the module docstring).
      foreground: (H, W) bool, all foreground of the left image (every component).
      colour_foreground: (H, W) bool, the colour cue alone.
      disparity: (H, W) float32, px, SGBM disparity on the rectified left grid (the left image's
        grid when rectification is the identity), NaN where invalid.
      trusted: (H, W) bool, disparities on textured blocks (the ones the plane and the height
        use).
      plane: (4,) float, (n, d) of the table plane n . X + d = 0 in the left camera frame
        (n unit, d > 0: the camera is on the positive side), metres; NaN when none was fitted.
      plane_inliers: () int, points the plane was measured on: edge points within
        `AttentionParams.table_tol` of the table's height (with `up`), or trusted table pixels
        within plane_tol of the plane (without); 0 if none.
      fixation: (2,) float, px, the fixation pixel used (left image).
      disparity_range: (2,) float, px, the object's disparity interval (rectified).
      regions: (H, W) int32, the candidate regions (foreground components of >= min_area_px
        pixels) numbered 1..K in label order, 0 elsewhere.
      region_stands: (K,) bool, region k + 1 stands above the table (all True without a plane).
      region_saliency: (K,) float, its saliency (0 where it does not stand above the table).
      fixated: () int, the region (1..K) that is the object.
      attended: () bool, the fixation came from the attention (False: given by the caller).
    """

    mask: np.ndarray
    right_mask: np.ndarray
    foreground: np.ndarray
    colour_foreground: np.ndarray
    disparity: np.ndarray
    trusted: np.ndarray
    plane: np.ndarray
    plane_inliers: np.ndarray
    fixation: np.ndarray
    disparity_range: np.ndarray
    regions: np.ndarray
    region_stands: np.ndarray
    region_saliency: np.ndarray
    fixated: np.ndarray
    attended: np.ndarray


# ---------------------------------------------------------------- rectification of images
def _is_identity_rectification(rig: StereoRig) -> bool:
    rect = rig.rectification
    same_k = all(np.allclose(rect[p][:, :3], k, atol=1e-6) for p, k in (("P1", rig.K1), ("P2", rig.K2)))
    return (same_k and np.allclose(rect["R1"], np.eye(3), atol=1e-9) and np.allclose(rect["R2"], np.eye(3), atol=1e-9)
            and not np.any(rig.D1) and not np.any(rig.D2))


def rectify_image(img: np.ndarray, rig: StereoRig, camera: str) -> np.ndarray:
    """An image of `camera` ('left' or 'right') resampled on the rectified grid (bilinear).

    Returns `img` itself when the rectification is the identity (rendered rigs)."""
    import cv2

    if _is_identity_rectification(rig):
        return img
    rect = rig.rectification
    K, D, R, P = ((rig.K1, rig.D1, rect["R1"], rect["P1"]) if camera == "left"
                  else (rig.K2, rig.D2, rect["R2"], rect["P2"]))
    m1, m2 = cv2.initUndistortRectifyMap(K, D, R, P, rig.image_size, cv2.CV_32FC1)
    return cv2.remap(img, m1, m2, cv2.INTER_LINEAR)


def unrectify_image(img_rect: np.ndarray, rig: StereoRig, camera: str, nearest: bool = True) -> np.ndarray:
    """A map on the rectified grid of `camera` resampled back on the camera's own pixel grid."""
    import cv2

    if _is_identity_rectification(rig):
        return img_rect
    w, h = rig.image_size
    yy, xx = np.mgrid[0:h, 0:w]
    r = rig.rectify_points(np.stack([xx.ravel(), yy.ravel()], 1), camera).astype(np.float32)
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    return cv2.remap(img_rect, r[:, 0].reshape(h, w), r[:, 1].reshape(h, w), interp)


def _check_image(img, name: str, size: tuple[int, int]) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"{name} must be an (H, W, 3) RGB image, got shape {a.shape}")
    if a.dtype != np.uint8:
        if np.issubdtype(a.dtype, np.floating) and a.size and np.nanmin(a) >= 0.0 and np.nanmax(a) <= 1.0:
            a = np.round(a * 255.0).astype(np.uint8)
        else:
            raise ValueError(f"{name} must be uint8 or float in [0, 1], got {a.dtype}")
    if (a.shape[1], a.shape[0]) != tuple(size):
        raise InputError(f"{name} is {a.shape[1]}x{a.shape[0]} but the calibration is for {size[0]}x{size[1]}")
    return a


# ---------------------------------------------------------------- cues
def colour_foreground(rgb: np.ndarray, p: SegmentParams) -> np.ndarray:
    """(H, W) bool: pixels whose Lab colour is rare in the image's border ring (see module docstring)."""
    import cv2
    from scipy.ndimage import uniform_filter

    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB)
    q = (lab // (256 // p.colour_bins)).astype(np.int32)
    nb = p.colour_bins
    code = (q[..., 0] * nb + q[..., 1]) * nb + q[..., 2]
    b = p.border_px
    ring = np.ones(code.shape, bool)
    ring[b:-b, b:-b] = False
    hist = np.bincount(code[ring], minlength=nb ** 3).reshape(nb, nb, nb).astype(np.float64)
    hist /= max(ring.sum(), 1)
    # spread by one bin: 3x3x3 box sum (uniform_filter is the mean)
    spread = uniform_filter(hist, size=3, mode="constant") * 27.0
    return spread.ravel()[code] < p.min_background_freq


def _disparity(left_rect_grey, right_rect_grey, fb: float, p: SegmentParams):
    """SGBM disparity (full-resolution px, NaN invalid) and the searched interval."""
    import cv2

    s = p.sgbm_scale
    h, w = left_rect_grey.shape
    if s > 1:
        ls = cv2.resize(left_rect_grey, (w // s, h // s), interpolation=cv2.INTER_AREA)
        rs = cv2.resize(right_rect_grey, (w // s, h // s), interpolation=cv2.INTER_AREA)
    else:
        ls, rs = left_rect_grey, right_rect_grey
    dmin = int(np.floor(fb / p.max_depth / s))
    num = int(np.ceil(max(fb / p.min_depth / s - dmin, 16) / 16.0)) * 16
    blk = p.sgbm_block
    sgbm = cv2.StereoSGBM_create(
        minDisparity=dmin, numDisparities=num, blockSize=blk, P1=8 * blk * blk, P2=32 * blk * blk,
        disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=50, speckleRange=2,
        mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    )
    d = sgbm.compute(ls, rs).astype(np.float32) / 16.0
    d[d < dmin] = np.nan
    d *= s
    if s > 1:
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_NEAREST)
    return d, (dmin * s, (dmin + num) * s)


def _texture(grey: np.ndarray, p: SegmentParams) -> np.ndarray:
    import cv2

    g = grey.astype(np.float32)
    mag = np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)) / 8.0
    k = p.sgbm_block * p.sgbm_scale
    return cv2.blur(mag, (k, k)) > p.min_texture


def fit_plane(X: np.ndarray, tol: float, iters: int, rng: np.random.Generator, max_points: int):
    """Seeded RANSAC plane with a least-squares refit.

    Args:
      X: (N, 3) points, metres.
      tol: inlier distance, metres.
      iters: number of random triples.
      rng: numpy Generator (the only source of randomness).
      max_points: the triples are scored on a subsample of at most this many points.
    Returns:
      (plane (4,) with n . X + d = 0 and unit n, inlier mask (N,)); plane NaN if degenerate.
    """
    n = len(X)
    if n < 3:
        return np.full(4, np.nan), np.zeros(n, bool)
    sub = X if n <= max_points else X[rng.choice(n, max_points, replace=False)]
    tri = X[rng.integers(0, n, size=(iters, 3))]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    ln = np.linalg.norm(nrm, axis=1)
    ok = ln > 1e-9
    nrm = nrm[ok] / ln[ok, None]
    if len(nrm) == 0:
        return np.full(4, np.nan), np.zeros(n, bool)
    d = -np.sum(nrm * tri[ok, 0], axis=1)
    score = (np.abs(sub @ nrm.T + d) <= tol).sum(axis=0)
    k = int(np.argmax(score))
    pl = np.r_[nrm[k], d[k]]
    inl = np.abs(X @ pl[:3] + pl[3]) <= tol
    for _ in range(2):  # least-squares refit on the inliers, then re-select them
        if inl.sum() < 3:
            break
        c = X[inl].mean(axis=0)
        nv = np.linalg.svd(X[inl] - c, full_matrices=False)[2][-1]
        pl = np.r_[nv, -float(nv @ c)]
        inl = np.abs(X @ pl[:3] + pl[3]) <= tol
    return pl, inl


def _disk(r: int):
    import cv2

    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


# ---------------------------------------------------------------- the stage
def check_fixation(fixation, size: tuple[int, int], name: str = "fixation") -> np.ndarray:
    """(2,) float64 of a fixation pixel (x, y) inside an image of `size` (w, h); ValueError
    naming `name` otherwise (plain numbers, e.g. "--fixation 5000 5000: outside the 640x480
    left image")."""
    fix = np.asarray(fixation, dtype=np.float64).reshape(-1)
    if fix.shape != (2,) or not np.all(np.isfinite(fix)):
        raise InputError(f"{name} must be a finite pixel X Y, got {fixation!r}")
    w, h = size
    if not (0 <= fix[0] <= w - 1 and 0 <= fix[1] <= h - 1):
        raise InputError(f"{name} {float(fix[0]):g} {float(fix[1]):g}: outside the {w}x{h} "
                         "left image")
    return fix


def segment(left, right, rig: StereoRig, fixation=None, params: SegmentParams | None = None,
            *, up=None, attention=None) -> Segmentation:
    """Segment the fixated object of a stereo pair (see the module docstring).

    Args:
      left, right: (H, W, 3) RGB images (uint8, or float in [0, 1]) of the calibrated pair,
        rectified or not; their size must be `rig.image_size`.
      rig: the StereoRig.
      fixation: (x, y) left-image pixel on (or near) the object; None = the attention picks
        the most salient region standing above the table (`ivc.attention`).
      params: SegmentParams (defaults if None).
      up: (3,) direction away from the table in the rig's world frame, if known (the table's
        height is then measured from edge stereo, `ivc.attention.table_plane`).
      attention: `ivc.attention.AttentionParams` (defaults if None).

    Returns:
      Segmentation (numpy arrays).

    Raises:
      ValueError: bad images or fixation, or "segmentation found no object above the table plane"
        when no foreground component of at least `min_area_px` pixels remains (or, with a
        table plane and no fixation, none stands above it).

    Example:
      >>> seg = segment(frame.left, frame.right, rig, up=(0, 0, 1))   # doctest: +SKIP
      >>> seg.mask.sum(), seg.fixation                                 # doctest: +SKIP
    """
    import cv2
    from scipy import ndimage

    from mjxgrasp.ivc import attention as att

    p = params or SegmentParams()
    ap = attention or att.AttentionParams()
    a = _check_image(left, "left image", rig.image_size)
    b = _check_image(right, "right image", rig.image_size)
    w, h = rig.image_size
    fix = None if fixation is None else check_fixation(fixation, (w, h))
    if min(w, h) <= 2 * p.border_px + 2:
        raise InputError(f"image {w}x{h} is too small for border_px={p.border_px}")

    rect = rig.rectification
    fb = -rect["P2"][0, 3]
    if fb <= 0:
        raise InputError("the right camera must be to the right of the left one (T[0] < 0 in OpenCV's convention)")
    identity = _is_identity_rectification(rig)

    # cue 1: colour (left image, own grid)
    col = colour_foreground(a, p)

    # cue 2: disparity (rectified grid)
    gl = cv2.cvtColor(rectify_image(a, rig, "left"), cv2.COLOR_RGB2GRAY)
    gr = cv2.cvtColor(rectify_image(b, rig, "right"), cv2.COLOR_RGB2GRAY)
    disp, searched = _disparity(gl, gr, fb, p)
    trusted = np.isfinite(disp) & _texture(gl, p)
    f, cx, cy = rect["P1"][0, 0], rect["P1"][0, 2], rect["P1"][1, 2]
    yy, xx = np.mgrid[0:h, 0:w]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = fb / disp
    Xr = np.stack([(xx - cx) * z / f, (yy - cy) * z / f, z], axis=-1)  # rectified-left frame
    X1 = Xr @ rect["R1"]  # rectified-left -> left camera frame (R1^T on row vectors)

    # the table plane
    plane = np.full(4, np.nan)
    n_inl = 0
    edge_xy, edge_h = np.zeros((0, 2)), np.zeros(0)
    if up is not None:
        edge_xy, edge_X = att.edge_points(a, b, rig, p.min_depth, p.max_depth)
        plane, _, edge_h = att.table_plane(edge_X, up, rig, ap)
        if np.all(np.isfinite(plane)):
            n_inl = int(np.sum(np.abs(edge_h) <= ap.table_tol))
    else:
        if not identity:  # colour cue on the rectified grid, for the plane's table pixels
            col_rect = rectify_image(col.astype(np.uint8), rig, "left").astype(bool)
        else:
            col_rect = col
        far_from_fg = cv2.dilate(col_rect.astype(np.uint8), _disk(p.plane_margin_px)) == 0
        table_px = trusted & far_from_fg
        if table_px.sum() >= p.min_plane_points:
            rng = np.random.default_rng(p.seed)
            pl, inl = fit_plane(X1[table_px], p.plane_tol, p.ransac_iters, rng, p.max_plane_points)
            if np.all(np.isfinite(pl)):
                plane, n_inl = (-pl if pl[3] < 0 else pl), int(inl.sum())
    height_rect = np.full((h, w), np.nan, np.float32)
    if np.all(np.isfinite(plane)):
        with np.errstate(invalid="ignore"):
            height_rect = np.where(trusted, X1 @ plane[:3] + plane[3], np.nan).astype(np.float32)
    height = height_rect if identity else unrectify_image(height_rect, rig, "left")
    with np.errstate(invalid="ignore"):
        on_plane = np.abs(height) <= p.plane_tol
        above = (height > p.min_height) if up is None else np.zeros((h, w), bool)
    fg = (col & ~on_plane) | above
    fg = cv2.morphologyEx(fg.astype(np.uint8), cv2.MORPH_OPEN, _disk(p.open_px)) if p.open_px else fg.astype(np.uint8)
    if p.close_px:
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, _disk(p.close_px))
    fg = fg.astype(bool)

    # the candidate regions, and the fixated one
    n_lab, lab, stats, _ = cv2.connectedComponentsWithStats(fg.astype(np.uint8), connectivity=8)
    big = [k for k in range(1, n_lab) if stats[k, cv2.CC_STAT_AREA] >= p.min_area_px]
    if not big:
        raise InputError("segmentation found no object above the table plane "
                         f"(no foreground component of >= {p.min_area_px} px)")
    regions = np.zeros((h, w), np.int32)
    for r, k in enumerate(big, 1):
        regions[lab == k] = r
    ids = np.arange(1, len(big) + 1)
    if np.all(np.isfinite(plane)):
        stands, _, _ = att.stands_above(regions, ids, edge_xy, edge_h, height, ap)
    else:
        stands = np.ones(len(ids), bool)
    b_ = p.border_px
    ring = np.ones((h, w), bool)
    ring[b_:-b_, b_:-b_] = False
    lab_img = cv2.cvtColor(a, cv2.COLOR_RGB2LAB)
    table_lab = lab_img[ring].astype(np.float64).mean(axis=0)
    sal = np.zeros(len(ids))
    if stands.any():
        sal[stands] = att.region_saliency(lab_img, regions, ids[stands], table_lab, w * h)[:, 0]
    if fix is None:
        if not stands.any():
            raise InputError("segmentation found no object above the table plane (no foreground "
                             f"region of >= {p.min_area_px} px stands {ap.min_height * 1e3:g} mm "
                             "above it)")
        k_fix = int(ids[np.flatnonzero(stands)[np.argmax(sal[stands])]])
        fix = att.innermost_pixel(regions == k_fix)
        attended = True
    else:
        k_fix = int(regions[round(float(fix[1])), round(float(fix[0]))])
        if k_fix == 0:
            d2 = (xx - fix[0]) ** 2 + (yy - fix[1]) ** 2
            k_fix = int(ids[int(np.argmin(ndimage.minimum(d2, regions, ids)))])
        attended = False
    mask = regions == k_fix

    # the object's disparity interval, and where it can appear in the right image
    mask_rect = mask if identity else rectify_image(mask.astype(np.uint8), rig, "left").astype(bool)
    dv = disp[mask_rect & trusted]
    if dv.size >= 20:
        lo, hi = np.percentile(dv, [2, 98])
        lo, hi = lo - p.disparity_margin_px, hi + p.disparity_margin_px
    else:
        lo, hi = float(searched[0]), float(searched[1])
    lo, hi = max(lo, fb / p.max_depth), min(hi, fb / p.min_depth)
    if lo > hi:  # the measured disparities lie outside the depth range: search all of it
        lo, hi = fb / p.max_depth, fb / p.min_depth
    rmask = _sweep(mask_rect, lo, hi)
    rmask = cv2.dilate(rmask.astype(np.uint8), _disk(2)).astype(bool)
    if not identity:
        rmask = unrectify_image(rmask.astype(np.uint8), rig, "right").astype(bool)
    return Segmentation(
        mask=mask, right_mask=rmask, foreground=fg, colour_foreground=col,
        disparity=disp, trusted=trusted, plane=plane, plane_inliers=np.asarray(n_inl),
        fixation=fix, disparity_range=np.array([lo, hi]), regions=regions,
        region_stands=stands, region_saliency=sal, fixated=np.asarray(k_fix),
        attended=np.asarray(attended),
    )


def _sweep(mask: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Union of the mask shifted left by every disparity in [lo, hi] (x_right = x_left - d)."""
    import cv2

    lo_i, hi_i = int(np.floor(lo)), int(np.ceil(hi))
    width = hi_i - lo_i + 1
    # grown(x) = max of mask over [x - width + 1, x]; right(x) = grown(x + hi), padded so that
    # x + hi may lie beyond the image
    h, wd = mask.shape
    pad = max(hi_i, 0)
    m = np.zeros((h, wd + pad), np.uint8)
    m[:, :wd] = mask
    grown = cv2.dilate(m, np.ones((1, width), np.uint8), anchor=(width - 1, 0),
                       borderType=cv2.BORDER_CONSTANT, borderValue=0)
    if hi_i >= 0:
        return grown[:, hi_i: hi_i + wd].astype(bool)
    out = np.zeros((h, wd), bool)
    out[:, -hi_i:] = grown[:, : wd + hi_i]
    return out
