"""Images -> 3D spatial primitives, for a user's stereo pair or a rendered scene (ERG sec. IV).

`extract_3d(left, right, rig)` runs 2D extraction on both images, stereo matching and
reconstruction, and returns a `Primitives3D` whose 2D fields (xy, theta) are the LEFT 2D
primitive, whose phase and colours are the left primitive's, and whose neighbours are the left
2D collinear neighbours remapped to indices of the 3D set (-1 where the neighbour found no
match). Positions are in the rig's world frame: the left camera frame (OpenCV: x right, y down,
z forward; viewpoint zeros) for a rig read from a calibration file, the MuJoCo world (viewpoint
= left camera centre) for a rendered scene.

`scene_primitives(name)` renders a scene of `mjxgrasp.scene.catalogue` (no gripper; 4x multisample
anti-aliasing by default, as a real camera integrates light over each pixel: without it the
jagged edges cost ~3 deg of median direction error on the cup) and adds
`object_id` from the segmentation: for each primitive, among the left-image pixels within 2 px
of its position, the one whose depth is closest to the primitive's depth gives the object
(an edge pixel borders two surfaces; the reconstructed depth says which one it lies on).

`ground_truth_errors` compares primitives with the rendered depth (the simulator's
ground truth), per primitive:
- `position`: distance to the reference point, the left viewing ray through the primitive's
  pixel at the nearest depth within its 3x3 pixel neighbourhood (at an occluding contour the
  edge belongs to the nearer, occluding surface);
- `surface`: distance to the nearest point of the left depth map's point cloud (all pixels);
- `direction`: angle (rad, sign-free) to the reference edge direction, the chord between the
  reference points of the 2D primitives `span` (default 2, ~10 px) samples before and after it
  on the same left contour, which does not use the primitive's own orientation (a symmetric
  chord is parallel to the tangent of a circular arc at its middle); NaN where a side has no
  sample or the chord's reference depths differ by more than 2 cm (a depth discontinuity).
"""

from __future__ import annotations

import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.io import make_primitives
from mjxgrasp.types import Primitives2D, Primitives3D
from mjxgrasp.vision.primitives import PrimitiveParams, as_rgb_float, extract_primitives
from mjxgrasp.rig import StereoRig
from mjxgrasp.vision.stereo import StereoMatches, StereoParams, match, reconstruct

# The scenes' rig looks at the table from 0.6-0.8 m: every visible surface is within 0.2-2 m.
# Searching that range instead of the generic 0.1-5 m removes mismatches of edges whose partner
# is occluded (on the cup: inner rim edges matched ~3 m away, 1 m below the table).
SCENE_STEREO = StereoParams(min_depth=0.2, max_depth=2.0)


def _check_pair(left, right, rig: StereoRig):
    a = as_rgb_float(left, "left image")
    b = as_rgb_float(right, "right image")
    if a.shape != b.shape:
        raise InputError(f"left and right images differ in size: {a.shape[1]}x{a.shape[0]} vs {b.shape[1]}x{b.shape[0]}")
    if (a.shape[1], a.shape[0]) != tuple(rig.image_size):
        raise InputError(
            f"images are {a.shape[1]}x{a.shape[0]} but the calibration is for "
            f"{rig.image_size[0]}x{rig.image_size[1]}"
        )
    return a, b


def assemble(left2d: Primitives2D, matches: StereoMatches, rig: StereoRig) -> Primitives3D:
    """Primitives3D (world frame of the rig) from matched left primitives (an empty set, zero
    rows, where nothing matched: an empty table is a view too)."""
    if len(matches.left) == 0:
        z = np.zeros((0, 3))
        return make_primitives(z, z, np.zeros(0), np.zeros((0, 3, 3)), np.zeros((0, 2)),
                               np.zeros(0), viewpoint=rig.left_centre_world)
    pos_cam, dir_cam = reconstruct(matches, rig)
    idx = matches.left
    remap = np.full(len(left2d.xy), -1, dtype=np.int64)
    remap[idx] = np.arange(len(idx))
    nb = np.asarray(left2d.neighbors)[idx]
    nb3 = np.where(nb >= 0, remap[np.maximum(nb, 0)], -1).astype(np.int64)
    return Primitives3D(
        position=rig.left_to_world(pos_cam),
        direction=rig.rotate_to_world(dir_cam),
        phase=np.asarray(left2d.phase, dtype=np.float64)[idx],
        color=np.asarray(left2d.color, dtype=np.float64)[idx],
        xy=np.asarray(left2d.xy, dtype=np.float64)[idx],
        theta=np.asarray(left2d.theta, dtype=np.float64)[idx],
        neighbors=nb3.reshape(len(idx), -1),
        object_id=np.full(len(idx), -1, dtype=np.int64),
        viewpoint=rig.left_centre_world,
    )


def extract_3d(left, right, rig: StereoRig, *, params: PrimitiveParams | None = None,
               stereo: StereoParams | None = None, next_left=None, next_right=None,
               return_details: bool = False):
    """Stereo images -> Primitives3D.

    Args:
      left, right: (H, W, 3) RGB images (uint8 or float in [0, 1]) of the calibrated pair,
        rectified or not; their size must be the calibration's `image_size`.
      rig: the StereoRig.
      params, stereo: extraction and matching parameters (defaults if None).
      next_left, next_right: optional next frames for the optical flow of the 2D primitives.
      return_details: also return a dict with the 2D sets (`left2d`, `right2d`) and `matches`.
    """
    a, b = _check_pair(left, right, rig)
    l2 = extract_primitives(a, params, next_left)
    r2 = extract_primitives(b, params, next_right)
    m = match(l2, r2, rig, stereo)
    p3 = assemble(l2, m, rig)
    if return_details:
        return p3, {"left2d": l2, "right2d": r2, "matches": m}
    return p3


def _window(img: np.ndarray, xy: np.ndarray, r: int):
    """(N, (2r+1)^2) values of img around the rounded pixel positions (clamped at borders)."""
    h, w = img.shape[:2]
    o = np.arange(-r, r + 1)
    ox, oy = np.meshgrid(o, o)
    x = np.clip(np.rint(xy[:, 0]).astype(np.intp)[:, None] + ox.ravel(), 0, w - 1)
    y = np.clip(np.rint(xy[:, 1]).astype(np.intp)[:, None] + oy.ravel(), 0, h - 1)
    return img[y, x]


def object_ids_from_segmentation(prims: Primitives3D, rig: StereoRig, depth: np.ndarray, seg: np.ndarray,
                                 radius: int = 2) -> np.ndarray:
    """(N,) object index per primitive (see module docstring), -1 for background."""
    if prims.n == 0:
        return np.zeros(0, dtype=np.int64)
    z = rig.world_to_left(prims.position)[:, 2]
    dw = _window(depth, prims.xy, radius)
    sw = _window(seg, prims.xy, radius)
    k = np.argmin(np.abs(dw - z[:, None]), axis=1)
    return sw[np.arange(prims.n), k].astype(np.int64)


def reference_points(rig: StereoRig, depth: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(N, 3) left-camera-frame points on the left rays through xy at the 3x3 nearest depth."""
    z = _window(depth, xy, 1).min(axis=1)
    return rig.backproject(xy, z)


def ground_truth_errors(prims: Primitives3D, rig: StereoRig, depth_left: np.ndarray, left2d: Primitives2D,
                        left_index: np.ndarray, span: int = 2) -> dict:
    """Per-primitive errors against the rendered left depth map (see module docstring).

    Args:
      prims: the 3D primitives (world frame of `rig`).
      rig, depth_left: the rig and the left z-depth map (metres) it was rendered with.
      left2d, left_index: the full left 2D set and, per 3D primitive, its index there
        (`matches.left`), for the contour neighbours that define the reference direction.

    Returns dict of (N,) arrays: position (m), surface (m), direction (rad, NaN where undefined).
    """
    from scipy.spatial import cKDTree

    pos = rig.world_to_left(prims.position)
    xy = np.asarray(prims.xy, dtype=np.float64)
    ref = reference_points(rig, depth_left, xy)
    h, w = depth_left.shape
    yy, xx = np.mgrid[0:h, 0:w]
    cloud = rig.backproject(np.stack([xx.ravel(), yy.ravel()], 1), depth_left.ravel())
    surf, _ = cKDTree(cloud).query(pos)
    # reference direction: chord between the reference points of the contour neighbours
    idx = np.asarray(left_index, dtype=np.intp)
    n2 = len(left2d.xy)
    cid = np.asarray(left2d.contour_id)
    xy2 = np.asarray(left2d.xy, dtype=np.float64)
    pa, pb = xy.copy(), xy.copy()
    got_a, got_b = np.zeros(len(idx), bool), np.zeros(len(idx), bool)
    for k in range(1, span + 1):  # the farthest same-contour sample within `span` on each side
        ka, kb = np.maximum(idx - k, 0), np.minimum(idx + k, n2 - 1)
        ok_a = (idx - k >= 0) & (cid[ka] == cid[idx]) & (np.hypot(*(xy2[ka] - xy).T) <= 6.0 * k)
        ok_b = (idx + k < n2) & (cid[kb] == cid[idx]) & (np.hypot(*(xy2[kb] - xy).T) <= 6.0 * k)
        pa = np.where(ok_a[:, None], xy2[ka], pa)
        pb = np.where(ok_b[:, None], xy2[kb], pb)
        got_a |= ok_a
        got_b |= ok_b
    a, b = reference_points(rig, depth_left, pa), reference_points(rig, depth_left, pb)
    g = b - a
    valid = got_a & got_b & (np.abs(b[:, 2] - a[:, 2]) <= 0.02)
    g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
    d = rig.world_to_left(prims.position + prims.direction) - pos  # direction in the camera frame
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    ang = np.arccos(np.clip(np.abs(np.sum(d * g, axis=1)), 0.0, 1.0))
    return {
        "position": np.linalg.norm(pos - ref, axis=1),
        "surface": surf,
        "direction": np.where(valid, ang, np.nan),
    }


SEED_NOISE = 2.0  # image noise std [grey levels of 255] of a scene rendered with seed > 0


def add_image_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """uint8 image + N(0, sigma^2) per pixel and channel, rounded and clipped (sensor noise)."""
    if sigma <= 0:
        return image
    noisy = image.astype(np.float32) + rng.normal(0.0, sigma, image.shape).astype(np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def perceive_frame(frame, rig: StereoRig, *, noise: float = 0.0, rng: np.random.Generator | None = None,
                   params: PrimitiveParams | None = None, stereo: StereoParams | None = None):
    """The one perception of a rendered view: a `render.StereoFrame` -> 3D primitives.

    Gaussian image noise of std `noise` grey levels (from `rng`, left image first; none at 0),
    `extract_3d` on the pair (`stereo` defaults to SCENE_STEREO, the scenes' depth range), then
    each primitive's object from the left segmentation (`object_ids_from_segmentation`).
    `scene_primitives` (a scene by name) and the reactive loop's live state both see through it.

    Returns:
      (Primitives3D with object_id, details) where details holds `frame` (the images as
      perceived, noise included), `left2d`, `right2d` and `matches`.
    """
    if noise > 0:
        import dataclasses

        if rng is None:
            raise ValueError("perceive_frame: noise > 0 needs an rng (a seeded numpy Generator)")
        frame = dataclasses.replace(frame, left=add_image_noise(frame.left, noise, rng),
                                    right=add_image_noise(frame.right, noise, rng))
    p3, det = extract_3d(frame.left, frame.right, rig, params=params,
                         stereo=SCENE_STEREO if stereo is None else stereo, return_details=True)
    oid = object_ids_from_segmentation(p3, rig, frame.depth_left, frame.seg_left)
    p3 = Primitives3D(**{**{k: getattr(p3, k) for k in p3.__dataclass_fields__}, "object_id": oid})
    return p3, {"frame": frame, **det}


def scene_primitives(scene, seed: int = 0, *, width: int = 640, height: int = 480,
                     params: PrimitiveParams | None = None, stereo: StereoParams | None = None,
                     multisamples: int = 4, noise: float | None = None):
    """Render a scene (no gripper) and extract its 3D primitives in the world frame.

    `scene`: its `MjSpec`, name or scene file (`render.render_scene`); `seed` also seeds the
    image noise.

    `stereo` defaults to SCENE_STEREO (depths 0.2-2 m, the scenes' working range). `noise`:
    std of Gaussian image noise in grey levels, drawn from a Generator seeded by `seed`
    (default: none at seed 0, the canonical scene; `SEED_NOISE` for seed > 0, which with the
    scenes' pose jitter makes the variation between vision seeds).

    Returns:
      (Primitives3D with object_id from segmentation, extras) where extras holds `frame`
      (render.StereoFrame), `rig`, `left2d`, `right2d`, `matches` and `model`.
    """
    from mjxgrasp.vision.render import render_scene

    frame, rig, model, _ = render_scene(scene, seed, width, height, multisamples)
    sigma = (SEED_NOISE if seed > 0 else 0.0) if noise is None else float(noise)
    p3, det = perceive_frame(frame, rig, noise=sigma, rng=np.random.default_rng([seed, 7]),
                             params=params, stereo=stereo)
    return p3, {"rig": rig, "model": model, **det}
