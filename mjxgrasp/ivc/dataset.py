"""A labelled grasp-point database rendered here, and the training of the grasp-point SVM.

The paper trains on the synthetic database of Saxena et al., which is not public. This module
makes one (SPEC section 8): one object at a time on the table, in many resting poses and
camera views, rendered by MuJoCo; contours from the image; the shape-context patch features
of `shape_context`; per patch two label sources: the fraction of its object pixels that show
a part tagged as graspable, and the outcome of a pinch executed at it in MuJoCo C.
`build_dataset(seed, ...)` makes the set, `outcome_labels(dataset, ...)` the grasp labels,
`train(dataset, ...)` the model, `make_default_model()` the shipped
`mjxgrasp/ivc/data/grasp_svm.npz` (`mjxgrasp ivc-train` wires them together).

Choices where the paper is silent:
- Objects: the nine catalog kinds of `mjxgrasp.sim.objects` and procedural ones built with
  the same `_Builder` parts: mugs (scaled cups, with or without a handle), boxes of random
  sizes, bottles of other radii and necks, rods (pens, handles), bowls and open rings, and
  knife-like utensils; sizes are drawn from a seeded numpy Generator (see `_FAMILIES`).
  Each gets one random colour (a second one for handles and necks half of the time).
- Split by object: the four IVC test objects (puncher, tape, canister, magnifier) and every
  fifth procedural object are held out (never seen in training): `TrainingObject.held_out`,
  `PatchDataset.held_out_rows`. Platt scaling is calibrated on training objects held out
  by object too (`svm`).
- Poses: each view draws a resting pose allowed for the family (upright, on its side, upside
  down, on another face for boxes), a uniform yaw and a position in a 10 cm square. The
  object is placed kinematically on the table (lowest point of its geoms' bounding boxes at
  z = 0; rounded parts may float a few mm) instead of being dropped: no physics is needed
  for the images.
- Cameras: one camera with the stereo rig's intrinsics (fovy 30 deg, 640 x 480) at a
  uniform azimuth, elevation 25-75 deg, distance 0.45-0.9 m (the scenes use 0.55-0.8 m),
  looking at the object's centre moved by up to 2 cm. Lights as in `sim.scenes`.
- Contours: the pipeline's own contour stage, `ivc.contours.extract_contours` with its
  default `ContourParams` (Canny, thinning, linking split at junctions, the length and
  curvature-energy filters, 2 px resampling), inside the ground-truth object mask (dilated
  by the stage), so that training and inference features come from one extraction. The
  padded contours go to the shape context with their lengths and closed flags. What still
  differs at inference: the pipeline's mask comes from its segmentation, and only the
  samples of stereo-matched contours vote (`ivc.pipeline`); there is no stereo here.
- Graspable parts (`PartTag`), by geom part names of the object bodies, plus a region where
  a part is only partly graspable; body-frame heights and radii, box faces in the geom frame:
  rims: the top 12 mm of cup, mug, bowl, ring and tape walls; the outer 15 mm of a plate's
  rim; the canister's lid. Handles: cup and mug handles, knife and utensil handles.
  Thin elongated parts: rods (all of them), bottle necks and shoulders (above the body).
  Narrow box sides: a box face is graspable when one of its two sides is at most 8 cm (the
  gripper opens 10 cm; computed from the geom's sizes): the cereal box's 6 cm sides and top,
  every face of the magnifier box, the puncher's body and the rim faces of its base; the
  puncher's lever (a 1 cm thin plate) all over.
- Tag label per patch: `graspable_fraction` = tagged pixels / object pixels in the 10 x 10 px
  patch; `tag_labels` calls a patch positive when it is >= 0.5 with at least 10 object
  pixels. Only patches that hold contour samples are rows of the set. The label source is
  pluggable: `train` takes any (M,) bool array and a mask of the rows that have one.
- Where a patch is (for other label sources): its anchor, the shape-context sample in the
  patch nearest the patch centre, with its image tangent; and its surface point, of the
  object pixels within 4 px of the anchor the one nearest the camera, back-projected
  through the rendered depth (an edge sample sits on the boundary, so its own pixel may
  show the table; the nearest pixel is the occluding, visible side of the edge).
- Outcome label per patch (`outcome_labels`, ground truth allowed): "a simple pinch at the
  point seen in this patch holds the object". Per row two grasps, ERG's EGA1 (pinch: start
  4 cm open, close; its codes, so a pinch halted wider than 2 cm is R_ft), the gripper
  centre at the surface point (the fingertips reach 1 cm beyond), the fingers closing
  across the contour: the finger-plane normal is the tangent's world direction (camera
  rotation applied to the image tangent) made orthogonal to the approach. Approaches: from
  above (world -z, how a pinch of an object on a table is made, and ERG's EGA1 on a
  horizontal face) and along the camera's viewing ray (reaches parts seen from the side,
  e.g. the rim of a cup lying down). The row is positive when one of them is `held` (R_g,
  lifted and still held after the hold; SPEC sec. 6). A pilot on ten objects: from above
  alone 28 % positives, the ray alone 10 %, both 29 %; placing the centre 5 mm short of or
  10 mm past the point changed little or lost grasps. Rows without a surface point have no
  label; a pinch undefined at a row (tangent along the approach) counts as failed.
- Executing them: one `sim.model.build_model` per object (`object_spec` + gripper, SimConfig
  defaults), the C engine with early exit. The views place objects kinematically, so each
  view's object is first simulated alone for 0.4 s from its rendered pose (gripper parked
  1 m up); the view's grasps are carried along by that rigid motion and start from the
  settled pose (a `types.WorldState`, `sim.state`); a view whose grasp points move more than 1 cm (the object rolled
  or tipped: not what was rendered) gets no outcome labels. On the shipped set (912 views)
  the largest motion was 1.5 mm, 99 % of the views moved less than 0.12 mm. `OutcomeConfig.per_view` draws a seeded subset of each view's
  rows (numpy Generator of (seed, 2, view)), to keep it to minutes.
- Metrics: precision / recall / F1 of the margin sign (and the ROC AUC of the probability)
  on the held-out objects' rows.
- The shipped model (`make_default_model`, or `mjxgrasp ivc-train --force`): seed 0, 48
  procedural objects, 16 views each, tag labels, `default_svm()` (RFF) on at most 60 000
  training rows; its training report is in the file's metadata (`load_default_model().meta`).
  Why tags and not outcomes (results/ivc/grasp_points*.csv): the outcome-trained RFF
  predicts its own labels far better (held-out AUC 0.93 against 0.73 for the tag model on
  tags) but those labels describe 4 cm pinches, while the pipeline executes EGA5 plane
  grasps and seeds its plane search at probabilities >= 0.5: with the outcome models no
  top-5 plane grasp of the four IVC scenes was held over 10 RANSAC seeds, and the
  magnifier got no seed at all, where the tag model holds 52 % of the canister's and 20 %
  of the tape's. Tag OR outcome ('either') sits between them on both counts.
  The shipped file was trained (commit 98c4702) when the catalog had 9 kinds and `plate`
  was the 25 cm plate now called `dinner_plate`; the catalog now also has the 8 cm
  saucer (`plate`, its outer rim band tagged). Both plates are training objects, not held
  out, so the held-out scores in its metadata are those of the same held-out objects;
  `ivc-train --force` now builds 10 catalog kinds (58 objects) and would give another file.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable, Sequence

import jax
import mujoco
import numpy as np

from mjxgrasp.ivc import contours as contours_mod
from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc import svm as svmm
from mjxgrasp.sim import objects, scenes
from mjxgrasp.types import Array, _pytree, concat, static

IMAGE_SIZE = (480, 640)  # (height, width) px, the stereo rig's images
_FOVY = scenes.STEREO.fovy  # deg
_SPAN = 0.08  # m, a box face is graspable across a side up to this (gripper opens 0.10 m)
_RIM_BAND = 0.012  # m, top band of an open wall that counts as rim
_PLATE_RIM_BAND = 0.015  # m, outer band of a plate rim
_DISTANCE = (0.45, 0.90)  # m, camera distance
_ELEVATION = (25.0, 75.0)  # deg, camera elevation
_TARGET_JITTER = 0.02  # m, camera target offset from the object centre (per axis)
_PLACE_HALF = 0.05  # m, object footprint centre uniform in a square of this half side
_SURFACE_RADIUS_PX = 4  # px, an edge sample's surface point is sought this close to it
POSITIVE_FRACTION = 0.5  # share of a patch's object pixels that must be tagged graspable
MIN_OBJECT_PX = 10  # a positive patch shows at least this many object pixels
HELD_OUT_KINDS = ("puncher", "tape", "canister", "magnifier")
_HOLDOUT_EVERY = 5  # every fifth procedural object is held out
_GROUP_VISIBLE = (1, 1, 1, 0, 0, 0)  # geom groups drawn (as vision.render)

# ---------------------------------------------------------------- graspable-part tags


@dataclasses.dataclass(frozen=True)
class PartTag:
    """A graspable region of an object, by geom part name.

    Fields:
      part: prefix of the part name (`obj_<name>/<part>`), e.g. 'handle', 'wall'.
      coord: 'all' (the whole part), 'z' (body-frame height, m), 'r' (body-frame distance
        from the z axis, m), or 'narrow_faces' (pixels on the faces of a box geom that have a
        side of at most 8 cm, see `narrow_faces`; lo/hi unused).
      lo, hi: the region lo <= coord <= hi for 'z' and 'r'.
    """

    part: str
    coord: str = "all"
    lo: float = -math.inf
    hi: float = math.inf

    def __post_init__(self):
        if self.coord not in ("all", "z", "r", "narrow_faces"):
            raise ValueError(f"PartTag coord {self.coord!r} is not all/z/r/narrow_faces")


def narrow_faces(half_sizes) -> np.ndarray:
    """(..., 3) bool: the box faces normal to geom axis k (sizes from the geom's half sizes
    (..., 3)) whose smaller side is at most _SPAN, i.e. that the gripper can close across."""
    full = 2.0 * np.asarray(half_sizes, np.float64)
    other = np.stack([np.minimum(full[..., 1], full[..., 2]), np.minimum(full[..., 0], full[..., 2]),
                      np.minimum(full[..., 0], full[..., 1])], -1)
    return other <= _SPAN


@dataclasses.dataclass(frozen=True)
class TrainingObject:
    """One object instance of the database.

    Fields:
      name: unique name (the body is `obj_<name>`).
      family: catalog kind or procedural family.
      params: ((name, value), ...) sizes in m of a procedural object (empty for catalog kinds).
      rgba: ((r, g, b, a), (r, g, b, a)) main and second colour (procedural only).
      tags: the graspable parts.
      rests: resting poses a view may draw from ('up', 'side', 'flip', 'face_y').
      held_out: never used for training.
    """

    name: str
    family: str
    params: tuple[tuple[str, float], ...]
    rgba: tuple[tuple[float, ...], tuple[float, ...]]
    tags: tuple[PartTag, ...]
    rests: tuple[str, ...]
    held_out: bool

    def param(self, key: str) -> float:
        return dict(self.params)[key]


def _rim(part: str, top: float) -> PartTag:
    return PartTag(part, "z", top - _RIM_BAND)


_NARROW = "narrow_faces"
_BOTTLE_BODY_TOP = 0.150  # m, where the catalog bottle's shoulder starts (objects._bottle)


def _plate_rim(design: objects.PlateDesign) -> PartTag:
    """The outer band of a plate's rim (`_PLATE_RIM_BAND`, at most half the rim's width)."""
    return PartTag("rim", "r", design.diameter / 2 - min(_PLATE_RIM_BAND, design.rim_width / 2))


# (tags, rests) of the catalog kinds; rests are repeated to weight them
_CATALOG_TAGS: dict[str, tuple[tuple[PartTag, ...], tuple[str, ...]]] = {
    "cup": ((PartTag("handle"), _rim("wall", objects.info("cup").height)),
            ("up", "up", "up", "side", "flip")),
    "plate": ((_plate_rim(objects.PLATE),), ("up",)),
    "dinner_plate": ((_plate_rim(objects.DINNER_PLATE),), ("up",)),
    "knife": ((PartTag("handle"),), ("up",)),
    "cereal_box": ((PartTag("box", _NARROW),), ("up", "up", "side", "face_y")),
    "bottle": ((PartTag("neck"), PartTag("body", "z", _BOTTLE_BODY_TOP)), ("up", "up", "side")),
    "puncher": ((PartTag("base", _NARROW), PartTag("body", _NARROW), PartTag("lever")),
                ("up",)),
    "tape": ((_rim("ring", objects.info("tape").height),), ("up", "up", "side")),
    "canister": ((PartTag("lid"),), ("up", "up", "side")),
    "magnifier": ((PartTag("box", _NARROW),), ("up", "up", "side", "face_y")),
}


# ---------------------------------------------------------------- procedural families


def _u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def _logu(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _draw_mug(rng, handle: bool):
    p = {"r": _u(rng, 0.030, 0.055), "h": _u(rng, 0.060, 0.130), "t": _u(rng, 0.003, 0.006),
         "handle": float(handle)}
    tags = (_rim("wall", p["h"]),) + ((PartTag("handle"),) if handle else ())
    return p, tags, ("up", "up", "up", "side", "flip")


def _draw_box(rng):
    full = sorted(_logu(rng, 0.02, 0.25) for _ in range(3))
    rng.shuffle(full)
    p = {"x": full[0], "y": full[1], "z": full[2]}
    return p, (PartTag("box", _NARROW),), ("up", "side", "face_y")


def _draw_bottle(rng):
    p = {"r": _u(rng, 0.022, 0.045), "hb": _u(rng, 0.09, 0.22), "hs": _u(rng, 0.02, 0.05),
         "rn": _u(rng, 0.008, 0.018), "ln": _u(rng, 0.015, 0.05)}
    p["rn"] = min(p["rn"], 0.6 * p["r"])
    return p, (PartTag("neck"), PartTag("body", "z", p["hb"])), ("up", "up", "side")


def _draw_rod(rng):
    p = {"l": _u(rng, 0.10, 0.25), "r": _u(rng, 0.004, 0.015), "square": float(rng.random() < 0.4)}
    return p, (PartTag("rod"),), ("up",)


def _draw_bowl(rng, floor: bool):
    p = {"r": _u(rng, 0.04, 0.09), "h": _u(rng, 0.02, 0.08), "t": _u(rng, 0.004, 0.015),
         "floor": float(floor)}
    return p, (_rim("wall", p["h"]),), ("up", "up", "side") if not floor else ("up",)


def _draw_utensil(rng):
    p = {"lh": _u(rng, 0.07, 0.12), "wh": _u(rng, 0.012, 0.025), "th": _u(rng, 0.008, 0.016),
         "lb": _u(rng, 0.06, 0.15), "wb": _u(rng, 0.012, 0.035)}
    return p, (PartTag("handle"),), ("up",)


_FAMILIES: dict[str, Callable] = {
    "mug": lambda rng: _draw_mug(rng, True),
    "mug_nohandle": lambda rng: _draw_mug(rng, False),
    "box": _draw_box,
    "bottle_var": _draw_bottle,
    "rod": _draw_rod,
    "bowl": lambda rng: _draw_bowl(rng, True),
    "ring": lambda rng: _draw_bowl(rng, False),
    "utensil": _draw_utensil,
}


def training_objects(seed: int = 0, n_procedural: int = 48) -> tuple[TrainingObject, ...]:
    """The catalog kinds and `n_procedural` procedural objects (families in turn), seeded.

    Every fifth procedural object and the kinds in `HELD_OUT_KINDS` are held out.
    """
    if n_procedural < 0:
        raise ValueError(f"n_procedural must be >= 0, got {n_procedural}")
    rng = np.random.default_rng(seed)
    out = []
    for kind in objects.kinds():
        if kind not in _CATALOG_TAGS:
            raise KeyError(f"catalog kind {kind!r} has no part tags (ivc.dataset._CATALOG_TAGS)")
        tags, rests = _CATALOG_TAGS[kind]
        out.append(TrainingObject(kind, kind, (), ((1, 1, 1, 1), (1, 1, 1, 1)), tags, rests,
                                  kind in HELD_OUT_KINDS))
    fams = list(_FAMILIES)
    for i in range(n_procedural):
        fam = fams[i % len(fams)]
        params, tags, rests = _FAMILIES[fam](rng)
        c1 = tuple(float(v) for v in rng.uniform(0.08, 0.95, 3)) + (1.0,)
        c2 = tuple(float(v) for v in rng.uniform(0.08, 0.95, 3)) + (1.0,) if rng.random() < 0.5 else c1
        out.append(TrainingObject(f"{fam}_{i:03d}", fam, tuple(sorted(params.items())), (c1, c2),
                                  tags, rests, i % _HOLDOUT_EVERY == _HOLDOUT_EVERY - 1))
    return tuple(out)


# ---------------------------------------------------------------- building the objects


def _procedural_body(spec: mujoco.MjSpec, obj: TrainingObject) -> None:
    p = dict(obj.params)
    c1, c2 = obj.rgba
    body = spec.worldbody.add_body()
    body.name = f"obj_{obj.name}"
    fj = body.add_freejoint()
    fj.name = f"obj_{obj.name}/free"
    b = objects._Builder(spec, body, body.name, (0.6, 0.005, 0.0001), "all", True)
    fam = obj.family
    if fam in ("mug", "mug_nohandle"):
        r, h, t = p["r"], p["h"], p["t"]
        objects._floor(b, "bottom", r, 0.006, c1)
        objects._ring(b, "wall", 16, r, t, 0.001, h, rgba=c1)
        if p["handle"]:
            hr, xo, x0 = 0.005 * h / 0.095 + 0.001, r + 0.022 * h / 0.095, r + 0.0015
            zt, zb = 0.82 * h, 0.32 * h
            b.capsule("handle_top", [x0, 0, zt], [xo, 0, zt], hr, rgba=c2)
            b.capsule("handle_side", [xo, 0, zt], [xo, 0, zb], hr, rgba=c2)
            b.capsule("handle_bottom", [xo, 0, zb], [x0, 0, zb], hr, rgba=c2)
    elif fam == "box":
        half = [p["x"] / 2, p["y"] / 2, p["z"] / 2]
        b.box("box", half, [0, 0, half[2]], rgba=c1, base=True)
    elif fam == "bottle_var":
        body_ring = objects.ngon(p["r"], 12)
        top = p["hb"] + p["hs"]
        b.mesh("body", [(body_ring, 0.0), (body_ring, p["hb"]), (objects.ngon(p["rn"] + 0.001, 8), top)],
               rgba=c1, base=True)
        b.capsule("neck", [0, 0, top], [0, 0, top + p["ln"]], p["rn"], rgba=c2)
    elif fam == "rod":
        r, half_l = p["r"], p["l"] / 2
        if p["square"]:
            b.box("rod", [half_l, r, r], [0, 0, r], rgba=c1, base=True)
        else:
            b.capsule("rod", [-half_l, 0, r], [half_l, 0, r], r, rgba=c1, base=True)
    elif fam in ("bowl", "ring"):
        if p["floor"]:
            objects._floor(b, "bottom", p["r"], 0.005, c1)
        objects._ring(b, "wall", 16, p["r"], p["t"], 0.0, p["h"], rgba=c1, base=True)
    elif fam == "utensil":
        b.box("handle", [p["lh"] / 2, p["wh"] / 2, p["th"] / 2], [-p["lh"] / 2, 0, p["th"] / 2],
              rgba=c2, base=True)
        b.box("blade", [p["lb"] / 2, p["wb"] / 2, 0.001], [p["lb"] / 2, 0, 0.001], rgba=c1,
              base=True)
    else:  # pragma: no cover - _FAMILIES and this switch are kept together
        raise ValueError(f"unknown family {fam!r}")
    b.finish(0.2)


def object_spec(obj: TrainingObject) -> mujoco.MjSpec:
    """Table, lights, one camera `view` and the object (a free body at the origin)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"ivc_db_{obj.name}"
    scenes._add_table(spec)
    scenes._add_lights_and_visual(spec)
    if obj.family in objects.CATALOG:
        objects.add_object(spec, obj.family, name=obj.name, drop=0.0)
    else:
        _procedural_body(spec, obj)
    cam = spec.worldbody.add_camera()
    cam.name = "view"
    cam.fovy = _FOVY
    cam.pos = [0.0, -0.6, 0.5]
    return spec


_RESTS = {
    "up": np.eye(3),
    "side": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),  # Rx(90): body z -> world y
    "flip": np.diag([1.0, -1.0, -1.0]),  # Rx(180)
    "face_y": np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),  # Ry(90): body z -> world x
}


def _quat(mat: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat).ravel())
    return q


def _geom_corners(m, d) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pts = []
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == 0:
            continue
        c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        pts.append(d.geom_xpos[g] + (c + signs * h) @ d.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(pts)


@_pytree
class Views:
    """Where each rendered view put the object and the camera (to join other label sources).

    Fields:
      object_index: (V,) int, index into `PatchDataset.objects`.
      obj_pos: (V, 3) float, m, object body position (world).
      obj_quat: (V, 4) float, object body orientation (w, x, y, z).
      cam_pos: (V, 3) float, m, camera position (world).
      cam_quat: (V, 4) float, MuJoCo camera orientation (looks along its -z, y up).
      n_patches: (V,) int, rows of the dataset from this view.
    """

    object_index: Array
    obj_pos: Array
    obj_quat: Array
    cam_pos: Array
    cam_quat: Array
    n_patches: Array


@_pytree
class PatchDataset:
    """Rows = image patches holding contour samples, over all views.

    Fields:
      features: (M, F) float32, shape-context patch features.
      graspable_fraction: (M,) float32, tagged pixels / object pixels in the patch (0 if none).
      object_px: (M,) int32, object pixels in the 10 x 10 px patch.
      view: (M,) int32, index into `views`.
      rc: (M, 2) int32, patch (row, col) in its image.
      anchor_xy: (M, 2) float32, px, the patch's shape-context sample nearest its centre.
      anchor_tangent: (M,) float32, rad, image tangent angle of that sample (x right, y down).
      surface: (M, 3) float32, m, world point seen at the anchor (`surface_points`; NaN if
        no object pixel is near it): where a grasp of this patch goes.
      views: Views of the V rendered views.
      objects: static tuple of object names (index = `Views.object_index`).
      held_out: static tuple of bools, per object: never used for training.
      config: static ShapeContextConfig of the features.
      contours: static ContourParams of the contour stage the features were made from.
      source: static ((name, value), ...): build_dataset's seed, n_procedural and
        views_per_object (empty when it was given its own objects).
    """

    features: Array
    graspable_fraction: Array
    object_px: Array
    view: Array
    rc: Array
    anchor_xy: Array
    anchor_tangent: Array
    surface: Array
    views: Views
    objects: tuple = static(())
    held_out: tuple = static(())
    config: scm.ShapeContextConfig = static(scm.DEFAULT_CONFIG)
    contours: contours_mod.ContourParams = static(contours_mod.ContourParams())
    source: tuple = static(())

    @property
    def object_of_row(self) -> np.ndarray:
        """(M,) int object index of every row."""
        return np.asarray(self.views.object_index)[np.asarray(self.view)]

    @property
    def held_out_rows(self) -> np.ndarray:
        """(M,) bool, the row belongs to a held-out object."""
        return np.asarray(self.held_out, bool)[self.object_of_row]


def tag_labels(ds: PatchDataset, min_fraction: float = POSITIVE_FRACTION,
               min_object_px: int = MIN_OBJECT_PX) -> np.ndarray:
    """(M,) bool labels from the tagged parts (see the module docstring)."""
    return (np.asarray(ds.graspable_fraction) >= min_fraction) & (np.asarray(ds.object_px) >= min_object_px)


class _Scene:
    """One object's compiled model, renderer and the ids needed per view."""

    def __init__(self, obj: TrainingObject):
        self.obj = obj
        self.model = m = object_spec(obj).compile()
        self.data = mujoco.MjData(m)
        h, w = IMAGE_SIZE
        m.vis.quality.offsamples = 0  # no multisampling (as vision.render): fast
        self.renderer = mujoco.Renderer(m, h, w)
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self.opt = mujoco.MjvOption()
        self.opt.geomgroup[:] = np.asarray(_GROUP_VISIBLE, np.uint8)
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"obj_{obj.name}")
        self.cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "view")
        prefix = f"obj_{obj.name}/"
        self.part = [(m.geom(g).name[len(prefix):] if m.geom(g).name.startswith(prefix) else None)
                     for g in range(m.ngeom)]
        self.on_object = np.array([m.geom_bodyid[g] == self.body for g in range(m.ngeom)])
        # (n_tags, ngeom): which geoms each tag's part prefix selects
        self.tag_geoms = np.array([[p is not None and p.startswith(t.part) for p in self.part]
                                   for t in obj.tags], bool).reshape(len(obj.tags), m.ngeom)

    def close(self):
        self.renderer.close()

    def place(self, rng: np.random.Generator) -> None:
        """A random resting pose; sets qpos and runs kinematics."""
        m, d = self.model, self.data
        rest = _RESTS[self.obj.rests[int(rng.integers(len(self.obj.rests)))]]
        yaw = rng.uniform(-math.pi, math.pi)
        rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        adr = m.jnt_qposadr[m.body_jntadr[self.body]]
        d.qpos[adr:adr + 3] = 0.0
        d.qpos[adr + 3:adr + 7] = _quat(rz @ rest)
        mujoco.mj_kinematics(m, d)
        low = _geom_corners(m, d)[:, 2].min()
        d.qpos[adr:adr + 2] = rng.uniform(-_PLACE_HALF, _PLACE_HALF, 2)
        d.qpos[adr + 2] = -low
        mujoco.mj_kinematics(m, d)

    def aim(self, rng: np.random.Generator) -> None:
        """A random camera pose looking at the object."""
        m, d = self.model, self.data
        pts = _geom_corners(m, d)
        target = 0.5 * (pts.min(0) + pts.max(0)) + rng.uniform(-_TARGET_JITTER, _TARGET_JITTER, 3)
        el = math.radians(rng.uniform(*_ELEVATION))
        az = rng.uniform(-math.pi, math.pi)
        fwd = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])
        quat, _ = scenes._look_at_quat(fwd)
        m.cam_pos[self.cam] = target - rng.uniform(*_DISTANCE) * fwd
        m.cam_quat[self.cam] = quat
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)

    def render(self):
        """(rgb (H, W, 3) uint8, geom id (H, W) int, -1 off geoms, depth (H, W) float m)."""
        r = self.renderer
        r.update_scene(self.data, camera=self.cam, scene_option=self.opt)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        depth = r.render().copy()
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render().copy()
        r.disable_segmentation_rendering()
        gid = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return rgb, gid.astype(np.int32), depth

    def world_points(self, depth: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(K, 3) world points seen at pixel (row, col) with z-depth `depth` (pixel centres at
        integer coordinates, principal point at ((W - 1) / 2, (H - 1) / 2): `vision.rig`)."""
        h, w = IMAGE_SIZE
        f = 0.5 * h / math.tan(math.radians(_FOVY) / 2)
        z = depth[rows, cols]
        pc = np.column_stack([(cols - (w - 1) / 2) / f * z, -(rows - (h - 1) / 2) / f * z, -z])
        rot = self.data.cam_xmat[self.cam].reshape(3, 3)
        return self.data.cam_xpos[self.cam] + pc @ rot.T


def graspable_mask(scene: _Scene, gid: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(object mask, graspable mask), both (H, W) bool, from the tags of `scene.obj`."""
    m, d = scene.model, scene.data
    obj_mask = (gid >= 0) & scene.on_object[np.maximum(gid, 0)]
    grasp = np.zeros_like(obj_mask)
    rows, cols = np.nonzero(obj_mask)
    if len(rows) == 0:
        return obj_mask, grasp
    g = gid[rows, cols]
    pw = scene.world_points(depth, rows, cols)
    rb = d.xmat[scene.body].reshape(3, 3)
    pb = (pw - d.xpos[scene.body]) @ rb
    rg = d.geom_xmat[g].reshape(-1, 3, 3)
    pg = np.einsum("kji,kj->ki", rg, pw - d.geom_xpos[g])
    hit = np.zeros(len(g), bool)
    for tag, geoms in zip(scene.obj.tags, scene.tag_geoms):
        sel = geoms[g]
        if tag.coord == "all":
            ok = sel
        elif tag.coord == "z":
            ok = sel & (pb[:, 2] >= tag.lo) & (pb[:, 2] <= tag.hi)
        elif tag.coord == "r":
            r = np.hypot(pb[:, 0], pb[:, 1])
            ok = sel & (r >= tag.lo) & (r <= tag.hi)
        else:  # narrow faces of a box geom: which face from the geom-frame point
            size = m.geom_size[g]
            face = np.argmax(np.abs(pg) / np.maximum(size, 1e-9), axis=1)
            ok = sel & (m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX) & \
                np.take_along_axis(narrow_faces(size), face[:, None], 1)[:, 0]
        hit |= ok
    grasp[rows, cols] = hit
    return obj_mask, grasp


def image_contours(rgb: np.ndarray, obj_mask: np.ndarray,
                   params: contours_mod.ContourParams | None = None) -> contours_mod.Contours | None:
    """The pipeline's contour stage (`ivc.contours.extract_contours`, its length and
    curvature-energy filters included) inside the object mask; None when no contour passes."""
    try:
        return contours_mod.extract_contours(rgb, obj_mask, params)
    except ValueError as e:
        if str(e).startswith("no contours"):
            return None
        raise


def patch_anchors(sc: scm.ShapeContexts, rc: np.ndarray, patch_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Per patch (row, col) of `rc` (K, 2), the shape-context sample nearest its centre.

    Returns:
      xy: (K, 2) float px of that sample; tangent: (K,) float rad, its image tangent angle
      (x right, y down; an edge's sign is arbitrary). Every patch of `rc` must hold a sample.
    """
    xy = np.asarray(sc.xy, np.float64)
    tan = np.asarray(sc.tangent, np.float64)
    cell = np.floor(xy / patch_px).astype(np.int64)  # (N, 2) (col, row)
    centre = (cell + 0.5) * patch_px
    d2 = np.sum((xy - centre) ** 2, axis=1)
    order = np.lexsort((d2, cell[:, 0], cell[:, 1]))  # by row, col, then distance
    first = np.ones(len(order), bool)
    first[1:] = np.any(np.diff(cell[order], axis=0) != 0, axis=1)
    best = order[first]
    key = {(int(r), int(c)): i for (c, r), i in zip(cell[best], best)}
    try:
        pick = np.array([key[(int(r), int(c))] for r, c in rc], np.int64).reshape(-1)
    except KeyError as e:
        raise ValueError(f"patch {e.args[0]} holds no shape-context sample") from None
    return xy[pick], np.arctan2(tan[pick, 1], tan[pick, 0])


def surface_points(scene: _Scene, depth: np.ndarray, obj_mask: np.ndarray, xy: np.ndarray,
                   radius_px: int = _SURFACE_RADIUS_PX) -> np.ndarray:
    """(K, 3) world point seen at each image position `xy` (K, 2) px: of the object pixels
    within `radius_px` of it, the one nearest the camera (an edge sample sits on the object's
    boundary, so the pixel itself may show the background); NaN where there is none."""
    h, w = obj_mask.shape
    r = int(radius_px)
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    disk = (dx * dx + dy * dy) <= r * r
    dx, dy = dx[disk], dy[disk]  # (W,)
    px = np.round(np.asarray(xy, np.float64)).astype(np.int64)
    cols, rows = px[:, :1] + dx[None], px[:, 1:] + dy[None]  # (K, W)
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    cc, rr = np.clip(cols, 0, w - 1), np.clip(rows, 0, h - 1)
    z = np.where(inside & obj_mask[rr, cc], depth[rr, cc], np.inf)
    k = np.argmin(z, axis=1)
    idx = np.arange(len(px))
    out = np.full((len(px), 3), np.nan)
    ok = np.isfinite(z[idx, k])
    if ok.any():
        out[ok] = scene.world_points(depth, rr[idx, k][ok], cc[idx, k][ok])
    return out


def _patch_sums(mask: np.ndarray, p: int) -> np.ndarray:
    h, w = mask.shape
    hp, wp = -(-h // p), -(-w // p)
    full = np.zeros((hp * p, wp * p), np.int32)
    full[:h, :w] = mask
    return full.reshape(hp, p, wp, p).sum((1, 3))


def build_dataset(seed: int = 0, *, n_procedural: int = 48, views_per_object: int = 16,
                  config: scm.ShapeContextConfig = scm.DEFAULT_CONFIG,
                  contour_params: contours_mod.ContourParams | None = None,
                  objects_list: Sequence[TrainingObject] | None = None,
                  log: Callable[[str], None] | None = None) -> PatchDataset:
    """Render the objects and make the labelled patch set.

    Args:
      seed: seeds the procedural objects (unless `objects_list` is given), poses and cameras.
      n_procedural: procedural objects besides the 9 catalog kinds.
      views_per_object: rendered views of each object (views without contours are skipped).
      config: shape-context settings of the features.
      contour_params: settings of the contour stage (default: the pipeline's,
        `ivc.contours.ContourParams()`).
      objects_list: use these objects instead of `training_objects(seed, n_procedural)`.
      log: called with one progress line per object.

    Returns:
      PatchDataset (numpy arrays).
    """
    if views_per_object < 1:
        raise ValueError(f"views_per_object must be >= 1, got {views_per_object}")
    cparams = contour_params or contours_mod.ContourParams()
    objs = tuple(objects_list) if objects_list is not None else training_objects(seed, n_procedural)
    if not objs:
        raise ValueError("no objects to render")
    rng = np.random.default_rng([seed, 1])
    cols = {k: [] for k in ("features", "graspable_fraction", "object_px", "view", "rc",
                            "anchor_xy", "anchor_tangent", "surface")}
    vrec = {k: [] for k in ("object_index", "obj_pos", "obj_quat", "cam_pos", "cam_quat", "n_patches")}
    p = config.patch_px
    for oi, obj in enumerate(objs):
        t0 = time.perf_counter()
        scene = _Scene(obj)
        try:
            for _ in range(views_per_object):
                scene.place(rng)
                scene.aim(rng)
                rgb, gid, depth = scene.render()
                obj_mask, grasp = graspable_mask(scene, gid, depth)
                c = image_contours(rgb, obj_mask, cparams)
                if c is None:
                    continue
                sc, pf = scm.contour_features(c.xy, IMAGE_SIZE, lengths=c.length, closed=c.closed,
                                              config=config)
                has = np.asarray(pf.has_samples)
                rc = np.argwhere(has)
                n_obj = _patch_sums(obj_mask, p)[has]
                n_gr = _patch_sums(grasp, p)[has]
                axy, atan = patch_anchors(sc, rc, p)
                v = len(vrec["object_index"])
                cols["features"].append(np.asarray(pf.features)[has].astype(np.float32))
                cols["graspable_fraction"].append(
                    np.where(n_obj > 0, n_gr / np.maximum(n_obj, 1), 0.0).astype(np.float32))
                cols["object_px"].append(n_obj.astype(np.int32))
                cols["view"].append(np.full(len(rc), v, np.int32))
                cols["rc"].append(rc.astype(np.int32))
                cols["anchor_xy"].append(axy.astype(np.float32))
                cols["anchor_tangent"].append(atan.astype(np.float32))
                cols["surface"].append(surface_points(scene, depth, obj_mask, axy).astype(np.float32))
                vrec["object_index"].append(oi)
                vrec["obj_pos"].append(scene.data.xpos[scene.body].copy())
                vrec["obj_quat"].append(scene.data.xquat[scene.body].copy())
                vrec["cam_pos"].append(scene.model.cam_pos[scene.cam].copy())
                vrec["cam_quat"].append(scene.model.cam_quat[scene.cam].copy())
                vrec["n_patches"].append(len(rc))
        finally:
            scene.close()
        if log is not None:
            log(f"{obj.name}: {time.perf_counter() - t0:.1f} s")
    if not cols["features"]:
        raise ValueError("no view produced contours")
    views = Views(**{k: np.asarray(v) for k, v in vrec.items()})
    return PatchDataset(**{k: np.concatenate(v) for k, v in cols.items()}, views=views,
                        objects=tuple(o.name for o in objs),
                        held_out=tuple(bool(o.held_out) for o in objs), config=config,
                        contours=cparams, source=() if objects_list is not None else (
                            ("seed", int(seed)), ("n_procedural", int(n_procedural)),
                            ("views_per_object", int(views_per_object))))


# ---------------------------------------------------------------- grasp-outcome labels


APPROACHES = ("down", "ray")


@dataclasses.dataclass(frozen=True)
class OutcomeConfig:
    """How each patch's grasp is made and executed (units in brackets; module docstring).

    Fields:
      opening: [m] initial opening of the EGA1 pinch (ERG's `delta_pinch`).
      depth: [m] the gripper centre sits this far beyond the surface point along the
        approach (0: at the point, as ERG's EGA1 sits at the edge point; the fingertips reach
        `gripper.TIP_EXT` = 1 cm further; negative: it stops short of the point).
      approaches: the pinches tried at each patch, each 'down' (vertically, world -z) or
        'ray' (along the camera's viewing ray); the patch is positive if any is held.
      per_view: [rows] at most this many rows of each view get a grasp (a subset seeded per
        view); 0 = every row.
      settle_s: [s] the object alone is simulated this long from its rendered pose first.
      settle_tol: [m] a view whose grasp points move more than this while the object settles
        gets no outcome labels (the object rolled or tipped: not the view that was rendered).
    """

    opening: float = 0.04
    depth: float = 0.0
    approaches: tuple[str, ...] = ("down", "ray")
    per_view: int = 0
    settle_s: float = 0.4
    settle_tol: float = 0.01

    def __post_init__(self):
        from mjxgrasp.sim.gripper import MAX_OPENING

        if not 0 < self.opening <= MAX_OPENING:
            raise ValueError(f"opening must be in (0, {MAX_OPENING}] m, got {self.opening}")
        for name in ("settle_s", "settle_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.depth) and abs(self.depth) <= 0.05):
            raise ValueError(f"depth must be in [-0.05, 0.05] m, got {self.depth}")
        aps = tuple(self.approaches)
        if not aps or any(a not in APPROACHES for a in aps) or len(set(aps)) != len(aps):
            raise ValueError(f"approaches must be distinct names of {APPROACHES}, got {self.approaches!r}")
        object.__setattr__(self, "approaches", aps)
        if not (isinstance(self.per_view, (int, np.integer)) and self.per_view >= 0):
            raise ValueError(f"per_view must be an int >= 0, got {self.per_view!r}")


@_pytree
class OutcomeLabels:
    """Executed-grasp labels of the rows of a PatchDataset (M rows, V views).

    Fields (A = len(OutcomeConfig.approaches)):
      held: (M,) bool, one of the row's grasps was `held` (R_g, lifted and still held).
      held_by: (M, A) bool, per approach.
      labelled: (M,) bool, the row has an outcome label: it was sampled, its view settled
        and it has a surface point (a pinch undefined there, tangent along the approach,
        is not executed and counts as a failure); `held` is meaningful only there.
      code: (M, A) int, reinforcement codes (`mjxgrasp.types.CODE_NAMES`), -1 if not run.
      lifted: (M,) bool, one grasp ended with the object lifted between the fingers,
        whatever its code.
      settle_motion: (V,) float, m, largest displacement of a view's grasp points while its
        object settled (NaN for a view without grasp points).
    """

    held: Array
    held_by: Array
    labelled: Array
    code: Array
    lifted: Array
    settle_motion: Array


def _quat_mat(q) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, np.float64))
    return out.reshape(3, 3)


def patch_grasps(surface, tangent, cam_pos, cam_quat, approach: str = "down",
                 config: OutcomeConfig | None = None):
    """One EGA1 pinch per patch, from what the camera saw (module docstring).

    Args:
      surface: (K, 3) world points to grasp [m] (NaN rows give invalid grasps).
      tangent: (K,) image tangent angles of the contour there [rad] (x right, y down).
      cam_pos: (3,) camera position [m]; cam_quat: (4,) MuJoCo camera orientation (looks
        along its -z, image x along its +x, image y along its -y).
      approach: 'down' (n = world -z) or 'ray' (n along the viewing ray, camera -> point).
      config: OutcomeConfig (opening, depth).
    Returns:
      NumPy `Grasps` (K rows): approach n, fingers closing across the tangent (a = the tangent's world direction made orthogonal to n),
      position = point + depth n, ega 1, delta = opening; valid False where the point is not
      finite or the tangent is parallel to n.
    """
    from mjxgrasp.frames import make_grasps
    from mjxgrasp.types import EGA1

    cfg = config or OutcomeConfig()
    p = np.asarray(surface, np.float64).reshape(-1, 3)
    th = np.asarray(tangent, np.float64).reshape(-1)
    if th.shape[0] != p.shape[0]:
        raise ValueError(f"surface has {p.shape[0]} rows, tangent {th.shape[0]}")
    ok = np.all(np.isfinite(p), axis=1) & np.isfinite(th)
    p = np.where(ok[:, None], p, 0.0)
    th = np.where(ok, th, 0.0)
    ray = p - np.asarray(cam_pos, np.float64)
    dist = np.linalg.norm(ray, axis=1, keepdims=True)
    ok &= dist[:, 0] > 1e-6
    if approach not in APPROACHES:
        raise ValueError(f"approach must be one of {APPROACHES}, got {approach!r}")
    if approach == "ray":
        n = np.where(ok[:, None], ray / np.maximum(dist, 1e-12), [0.0, 0.0, -1.0])
    else:
        n = np.broadcast_to(np.array([0.0, 0.0, -1.0]), p.shape).copy()
    rot = _quat_mat(cam_quat)
    t_world = np.stack([np.cos(th), -np.sin(th), np.zeros_like(th)], axis=1) @ rot.T
    a = t_world - np.sum(t_world * n, axis=1, keepdims=True) * n
    na = np.linalg.norm(a, axis=1, keepdims=True)
    ok &= na[:, 0] > 1e-6
    a = np.where(ok[:, None], a / np.maximum(na, 1e-12), [0.0, 1.0, 0.0])
    return make_grasps(p + cfg.depth * n, n, a, EGA1, cfg.opening, valid=ok)


_PARK = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # gripper base joints while an object settles


def settle(sim, pos, quat, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Simulate the object of `sim` (a `SimModel` of one object) from pose (pos (3,), quat
    (4,)) for `seconds`, the gripper parked 1 m up; returns its final (pos, quat)."""
    m = sim.mj_model
    d = mujoco.MjData(m)
    adr = m.jnt_qposadr[m.body_jntadr[sim.object_body[0]]]
    d.qpos[adr:adr + 3] = pos
    d.qpos[adr + 3:adr + 7] = quat
    d.qpos[sim.base_qadr] = _PARK
    d.ctrl[:6] = _PARK
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=sim.cfg.steps(seconds))
    q = d.qpos[adr + 3:adr + 7].copy()
    return d.qpos[adr:adr + 3].copy(), q / np.linalg.norm(q)


def outcome_sim(obj: TrainingObject, cfg=None):
    """The `SimModel` (object + gripper, `mjxgrasp.sim.model.build_model`) of one object."""
    from mjxgrasp.sim.model import build_model

    return build_model(object_spec(obj), cfg)


def outcome_labels(ds: PatchDataset, objects_list: Sequence[TrainingObject], *, seed: int = 0,
                   config: OutcomeConfig | None = None, nthread: int | None = None,
                   log: Callable[[str], None] | None = None) -> OutcomeLabels:
    """Execute one grasp per (sampled) row in MuJoCo C and label it by its outcome.

    Args:
      ds: the patch dataset (its views say where the object and the camera were).
      objects_list: the dataset's objects, in the order of `ds.objects` (e.g.
        `training_objects(seed, n_procedural)`).
      seed: seeds the per-view row subsets (with `config.per_view`).
      config: OutcomeConfig.
      nthread: C engine threads (default: all cores).
      log: called with one progress line per object.
    Returns:
      OutcomeLabels (numpy).
    """
    from mjxgrasp import execute
    from mjxgrasp.sim import state as world_state

    cfg = config or OutcomeConfig()
    objs = tuple(objects_list)
    if tuple(o.name for o in objs) != tuple(ds.objects):
        raise ValueError(f"objects_list names {[o.name for o in objs][:5]}... differ from the "
                         f"dataset's objects {list(ds.objects)[:5]}...")
    m = len(ds.view)
    n_ap = len(cfg.approaches)
    out = {"held_by": np.zeros((m, n_ap), bool), "labelled": np.zeros(m, bool),
           "code": np.full((m, n_ap), -1, np.int64), "lifted": np.zeros(m, bool)}
    n_views = len(ds.views.object_index)
    motion = np.full(n_views, np.nan)
    view_rows = np.split(np.argsort(ds.view, kind="stable"),
                         np.cumsum(np.bincount(ds.view, minlength=n_views))[:-1])
    for oi, obj in enumerate(objs):
        views = np.flatnonzero(np.asarray(ds.views.object_index) == oi)
        if not len(views):
            continue
        t0 = time.perf_counter()
        sim = outcome_sim(obj)
        runner = execute.make_runner(sim, "c", nthread=nthread, early_exit=True)
        placed = world_state.initial(sim)
        n_done = 0
        for v in views:
            rows = view_rows[v]
            if cfg.per_view and len(rows) > cfg.per_view:
                pick = np.random.default_rng([seed, 2, int(v)]).choice(len(rows), cfg.per_view,
                                                                       replace=False)
                rows = np.sort(rows[pick])
            gs, pose, motion[v] = view_grasps(sim, ds, int(v), rows, cfg)
            if gs is None:
                continue
            # all approaches of the view in one call (fuller chunks), from the settled pose
            o = execute.evaluate(runner, concat(gs), state=world_state.with_pose(placed, 0, *pose))
            k = len(rows)
            ran = np.asarray(o.executed, bool).reshape(n_ap, k).T
            # a row with a surface point is labelled; an undefined pinch there is a failure
            out["labelled"][rows] = np.all(np.isfinite(np.asarray(ds.surface)[rows]), axis=1)
            out["held_by"][rows] = np.asarray(o.held, bool).reshape(n_ap, k).T & ran
            out["lifted"][rows] = np.any(np.asarray(o.lifted, bool).reshape(n_ap, k).T & ran, axis=1)
            out["code"][rows] = np.asarray(o.code).reshape(n_ap, k).T
            n_done += int(ran.sum())
        if log is not None:
            log(f"{obj.name}: {n_done} grasps, {time.perf_counter() - t0:.1f} s")
    return OutcomeLabels(held=out["held_by"].any(axis=1), **out, settle_motion=motion)


def view_grasps(sim, ds: PatchDataset, v: int, rows, config: OutcomeConfig | None = None):
    """The grasps of rows `rows` of view `v`, after the view's object has settled in `sim`.

    Returns:
      (grasps, (pos (3,), quat (4,)) the settled object pose, motion m): a list, per
      approach of `config.approaches`, of the rows' `patch_grasps`, carried along with the
      object by its settling motion (the largest displacement of the rows' surface points);
      grasps is None when no row has a surface point or the motion exceeds `settle_tol`
      (motion NaN in the first case).
    """
    cfg = config or OutcomeConfig()
    pts = np.asarray(ds.surface, np.float64)[rows]
    fin = np.all(np.isfinite(pts), axis=1)
    if not fin.any():
        return None, None, float("nan")
    x_r, q_r = ds.views.obj_pos[v], ds.views.obj_quat[v]
    x_s, q_s = settle(sim, x_r, q_r, cfg.settle_s)
    rel = _quat_mat(q_s) @ _quat_mat(q_r).T
    moved = (pts - x_r) @ rel.T + x_s
    motion = float(np.max(np.linalg.norm(moved[fin] - pts[fin], axis=1)))
    if motion > cfg.settle_tol:
        return None, (x_s, q_s), motion
    # the view carried along by the few mm the object settled (points and camera)
    cam_pos = (ds.views.cam_pos[v] - x_r) @ rel.T + x_s
    cam_quat = _quat(rel @ _quat_mat(ds.views.cam_quat[v]))
    gs = [patch_grasps(moved, ds.anchor_tangent[rows], cam_pos, cam_quat, a, cfg)
          for a in cfg.approaches]
    return gs, (x_s, q_s), motion


LABEL_SOURCES = ("tags", "outcomes", "both", "either")
SHIPPED_LABELS = "tags"  # label source of the shipped model (module docstring: why)
SHIPPED_PER_VIEW = 32  # outcome-labelled rows per view of the shipped set


def combine_labels(source: str, tags, outcomes: OutcomeLabels | None) -> tuple[np.ndarray, np.ndarray]:
    """(labels (M,) bool, rows (M,) bool: where the labels are known) of a label source:
    'tags' (every row), 'outcomes' (held; rows with an executed grasp), 'both' (tag AND
    held) or 'either' (tag OR held), these two on the rows with an executed grasp."""
    if source not in LABEL_SOURCES:
        raise ValueError(f"unknown label source {source!r}; valid: {', '.join(LABEL_SOURCES)}")
    tags = np.asarray(tags, bool)
    if source == "tags":
        return tags, np.ones(len(tags), bool)
    if outcomes is None:
        raise ValueError(f"label source {source!r} needs outcome labels")
    held, rows = np.asarray(outcomes.held, bool), np.asarray(outcomes.labelled, bool)
    if held.shape != tags.shape:
        raise ValueError(f"outcome labels have {held.shape[0]} rows, tags {tags.shape[0]}")
    lab = {"outcomes": held, "both": tags & held, "either": tags | held}[source]
    return lab & rows, rows


def agreement(a, b) -> dict:
    """Agreement of two bool label arrays: share equal, Cohen's kappa, and the 2 x 2 counts
    (n_tt: both positive, n_tf: a only, n_ft: b only, n_ff: neither)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    n = len(a)
    counts = {"n_tt": int(np.sum(a & b)), "n_tf": int(np.sum(a & ~b)),
              "n_ft": int(np.sum(~a & b)), "n_ff": int(np.sum(~a & ~b))}
    if n == 0:
        return {"n": 0, "agree": float("nan"), "kappa": float("nan"), **counts}
    po = float(np.mean(a == b))
    pe = float(a.mean() * b.mean() + (1 - a.mean()) * (1 - b.mean()))
    kappa = (po - pe) / (1 - pe) if pe < 1 else float("nan")
    return {"n": n, "agree": po, "kappa": kappa, **counts}


# ---------------------------------------------------------------- files

_DS_FORMAT = "mjxgrasp.ivc.dataset"
_DS_VERSION = 2  # 2: contours of the contour stage, per-row anchors and surface points
_ROW_ARRAYS = ("features", "graspable_fraction", "object_px", "view", "rc", "anchor_xy",
               "anchor_tangent", "surface")


def save_dataset(path, ds: PatchDataset) -> pathlib.Path:
    """Write the dataset as one compressed `.npz`."""
    import json

    path = pathlib.Path(path)
    header = {"format": _DS_FORMAT, "version": _DS_VERSION, "objects": list(ds.objects),
              "held_out": list(ds.held_out), "shape_context": ds.config.to_dict(),
              "contours": dataclasses.asdict(ds.contours), "source": [list(kv) for kv in ds.source]}
    arrays = {k: np.asarray(getattr(ds, k)) for k in _ROW_ARRAYS}
    arrays.update({f"views_{f.name}": np.asarray(getattr(ds.views, f.name))
                   for f in dataclasses.fields(Views)})
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=np.array(json.dumps(header)), **arrays)
    return path


def load_dataset(path) -> PatchDataset:
    """Read a file of `save_dataset`; ValueError naming the file if it is not one (files of
    version 1, made from cv2 contours without anchors, are refused: rebuild them)."""
    import json

    path = pathlib.Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = dict(z)
        header = json.loads(str(files["header"]))
        if header.get("format") != _DS_FORMAT or header.get("version") != _DS_VERSION:
            raise ValueError(f"format {header.get('format')!r} version {header.get('version')!r}, "
                             f"this code reads version {_DS_VERSION}")
        views = Views(**{f.name: files[f"views_{f.name}"] for f in dataclasses.fields(Views)})
        return PatchDataset(**{k: files[k] for k in _ROW_ARRAYS},
                            views=views, objects=tuple(header["objects"]),
                            held_out=tuple(header["held_out"]),
                            config=scm.ShapeContextConfig.from_dict(header["shape_context"]),
                            contours=contours_mod.ContourParams(**header["contours"]),
                            source=tuple(tuple(kv) for kv in header.get("source", ())))
    except (OSError, KeyError, ValueError, TypeError, EOFError) as e:
        raise ValueError(f"{path}: not a grasp-point dataset file ({e})") from None


_OL_FORMAT = "mjxgrasp.ivc.outcome_labels"


def _outcome_header(config: OutcomeConfig, seed: int, ds: PatchDataset) -> dict:
    cfg = dataclasses.asdict(config)
    cfg["approaches"] = list(config.approaches)
    return {"format": _OL_FORMAT, "version": 1, "seed": int(seed), "config": cfg,
            "rows": len(ds.view), "views": len(ds.views.object_index),
            "objects": list(ds.objects)}


def save_outcomes(path, labels: OutcomeLabels, ds: PatchDataset, config: OutcomeConfig,
                  seed: int) -> pathlib.Path:
    """Write outcome labels (and what they were made with: config, seed, the dataset's size
    and objects) as one compressed `.npz`."""
    import json

    path = pathlib.Path(path)
    arrays = {f.name: np.asarray(getattr(labels, f.name)) for f in dataclasses.fields(OutcomeLabels)}
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=np.array(json.dumps(_outcome_header(config, seed, ds))),
                            **arrays)
    return path


def load_outcomes(path, ds: PatchDataset, config: OutcomeConfig, seed: int) -> OutcomeLabels:
    """Read a file of `save_outcomes`; ValueError naming the file if it is not one, or was
    made for another dataset, config or seed."""
    import json

    path = pathlib.Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = dict(z)
        header = json.loads(str(files["header"]))
        labels = OutcomeLabels(**{f.name: files[f.name] for f in dataclasses.fields(OutcomeLabels)})
    except (OSError, KeyError, ValueError, TypeError, EOFError) as e:
        raise ValueError(f"{path}: not an outcome-label file ({e})") from None
    want = _outcome_header(config, seed, ds)
    diff = sorted(k for k in want if header.get(k) != want[k])
    if diff:
        raise ValueError(f"{path}: outcome labels of another dataset or setting (differs in "
                         f"{', '.join(diff)})")
    return labels


# ---------------------------------------------------------------- training and metrics


def scores(pred, labels, prob=None) -> dict:
    """Precision, recall, F1, accuracy, counts (and ROC AUC of `prob` if given) of bool
    predictions against bool labels."""
    pred, labels = np.asarray(pred, bool), np.asarray(labels, bool)
    tp = int(np.sum(pred & labels))
    fp = int(np.sum(pred & ~labels))
    fn = int(np.sum(~pred & labels))
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    out = {"precision": precision, "recall": recall, "f1": f1,
           "accuracy": float(np.mean(pred == labels)) if len(labels) else 0.0,
           "n": len(labels), "positives": float(np.mean(labels)) if len(labels) else 0.0}
    if prob is not None:
        out["auc"] = roc_auc(prob, labels)
    return out


def roc_auc(prob, labels) -> float:
    """Area under the ROC curve (Mann-Whitney U with tied ranks averaged); nan if one class."""
    import scipy.stats

    labels = np.asarray(labels, bool)
    n1 = int(labels.sum())
    n0 = len(labels) - n1
    if n1 == 0 or n0 == 0:
        return float("nan")
    r = scipy.stats.rankdata(np.asarray(prob, np.float64))
    return float((r[labels].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def default_svm() -> svmm.SVM:
    """The recipe of the shipped model: RBF by 1024 random Fourier features, gamma 0.5 / F
    (F = 180), C = 1 (best held-out AUC of the few settings tried; see the report)."""
    return svmm.make_rff_svm(C=1.0, n_components=1024, gamma=0.5 / scm.DEFAULT_CONFIG.n_features)


def _check_rows(ds: PatchDataset, labels, rows) -> tuple[np.ndarray, np.ndarray]:
    m = len(ds.view)
    labels = tag_labels(ds) if labels is None else np.asarray(labels)
    if labels.shape != (m,) or not np.all((labels == 0) | (labels == 1)):
        raise ValueError(f"labels must be ({m},) bool, got shape {labels.shape}")
    rows = np.ones(m, bool) if rows is None else np.asarray(rows)
    if rows.shape != (m,) or rows.dtype != bool:
        raise ValueError(f"rows must be a ({m},) bool mask, got {rows.dtype} {rows.shape}")
    return labels.astype(bool), rows


def held_out_scores(model: svmm.GraspPointModel, ds: PatchDataset, labels=None,
                    rows=None) -> dict:
    """`scores` (with AUC) of `model` on the held-out objects' rows (those of `rows`, default
    all) against `labels` (default `tag_labels(ds)`): e.g. a model trained on one label
    source scored against another."""
    labels, rows = _check_rows(ds, labels, rows)
    sel = ds.held_out_rows & rows
    x = np.asarray(ds.features)[sel]
    return scores(np.asarray(svmm.predict(model.svm, x)), labels[sel],
                  np.asarray(svmm.predict_proba(model.svm, x)))


def train(ds: PatchDataset, *, svm: svmm.SVM | None = None, key=None, labels=None, rows=None,
          max_train_rows: int = 60000) -> tuple[svmm.GraspPointModel, dict]:
    """Fit a grasp-point SVM on the training objects' rows and score it on the held-out ones.

    Args:
      ds: the patch dataset.
      svm: the recipe (default `svm.make_linear_svm(C=0.1)`; the shipped model uses
        `default_svm()`).
      key: jax.random key (default key 0): row subsampling, calibration split, RFF draws.
      labels: (M,) bool per-patch labels (default `tag_labels(ds)`): any label source.
      rows: (M,) bool, the rows whose labels are known (default all, e.g.
        `OutcomeLabels.labelled`): training and scores use only these.
      max_train_rows: training rows are subsampled to at most this many.

    Returns:
      (model, report): report has 'train' and 'held_out' scores (see `scores`), per-object
      held-out F1 'per_object', 'train_seconds' and the sizes.
    """
    svm = svm if svm is not None else svmm.make_linear_svm(C=0.1)
    key = key if key is not None else jax.random.key(0)
    labels, known = _check_rows(ds, labels, rows)
    held = ds.held_out_rows & known
    train_rows = np.flatnonzero(~ds.held_out_rows & known)
    if len(train_rows) == 0 or not held.any():
        raise ValueError("need rows of both training and held-out objects")
    key_sub, key_fit = jax.random.split(key)
    if len(train_rows) > max_train_rows:
        pick = np.asarray(jax.random.choice(key_sub, len(train_rows), (max_train_rows,), replace=False))
        train_rows = np.sort(train_rows[pick])
    x = np.asarray(ds.features)
    groups = ds.object_of_row
    t0 = time.perf_counter()
    fitted = svm.fit(key_fit, x[train_rows], labels[train_rows], groups=groups[train_rows])
    jax.block_until_ready(fitted.w)
    seconds = time.perf_counter() - t0
    model = svmm.GraspPointModel(fitted, ds.config)
    prob = np.asarray(svmm.predict_proba(fitted, x))
    pred = np.asarray(svmm.predict(fitted, x))
    per_object = {}
    for oi, name in enumerate(ds.objects):
        if ds.held_out[oi]:
            sel = (groups == oi) & known
            per_object[name] = scores(pred[sel], labels[sel])["f1"]
    report = {"train": scores(pred[train_rows], labels[train_rows], prob[train_rows]),
              "held_out": scores(pred[held], labels[held], prob[held]), "per_object": per_object,
              "train_seconds": seconds, "rows": int(known.sum()), "train_rows": len(train_rows),
              "views": len(ds.views.object_index), "objects": len(ds.objects),
              "svm": fitted.config.to_dict()}
    model = dataclasses.replace(model, meta={"report": report})
    return model, report


def training_set(seed: int = 0, *, n_procedural: int = 48, views_per_object: int = 16,
                 outcomes: OutcomeConfig | None = None, dataset_path=None, outcomes_path=None,
                 nthread: int | None = None, log: Callable[[str], None] | None = None
                 ) -> tuple[PatchDataset, OutcomeLabels | None, dict]:
    """The patch set of `build_dataset(seed, ...)` and, with `outcomes`, its outcome labels.

    `dataset_path` / `outcomes_path`: files to reuse if they exist (checked against the
    arguments: a file made with others is a ValueError) and to write otherwise.

    Returns:
      (dataset, outcome labels or None, seconds {'dataset', 'outcomes'}: 0 when reused).
    """
    say = log or (lambda _m: None)
    want = (("seed", int(seed)), ("n_procedural", int(n_procedural)),
            ("views_per_object", int(views_per_object)))
    seconds = {"dataset": 0.0, "outcomes": 0.0}
    if dataset_path is not None and pathlib.Path(dataset_path).exists():
        ds = load_dataset(dataset_path)
        if ds.source != want:
            raise ValueError(f"{dataset_path}: a dataset of {dict(ds.source) or 'other objects'}, "
                             f"not of {dict(want)}; remove it or choose another file")
        say(f"read {dataset_path}: {len(ds.view)} rows")
    else:
        t0 = time.perf_counter()
        ds = build_dataset(seed, n_procedural=n_procedural, views_per_object=views_per_object,
                           log=log)
        seconds["dataset"] = time.perf_counter() - t0
        say(f"dataset: {len(ds.view)} rows of {len(ds.views.object_index)} views, "
            f"{seconds['dataset']:.0f} s")
        if dataset_path is not None:
            save_dataset(dataset_path, ds)
    if outcomes is None:
        return ds, None, seconds
    if outcomes_path is not None and pathlib.Path(outcomes_path).exists():
        ol = load_outcomes(outcomes_path, ds, outcomes, seed)
        say(f"read {outcomes_path}: {int(ol.labelled.sum())} labelled rows")
    else:
        t0 = time.perf_counter()
        ol = outcome_labels(ds, training_objects(seed, n_procedural), seed=seed, config=outcomes,
                            nthread=nthread, log=log)
        seconds["outcomes"] = time.perf_counter() - t0
        say(f"outcomes: {int(ol.labelled.sum())} labelled rows, {seconds['outcomes']:.0f} s")
        if outcomes_path is not None:
            save_outcomes(outcomes_path, ol, ds, outcomes, seed)
    return ds, ol, seconds


def fit_grasp_model(ds: PatchDataset, outcomes: OutcomeLabels | None = None,
                    source: str = "tags", *, svm: svmm.SVM | None = None, seed: int = 0,
                    max_train_rows: int = 60000, outcome_config: OutcomeConfig | None = None
                    ) -> tuple[svmm.GraspPointModel, dict]:
    """`train` on a label source (`combine_labels`) with key `seed`; with outcome labels the
    model is also scored against the other source on the same rows, and the agreement of the
    two sources is reported. The model's metadata records all of it.

    Returns:
      (model, report): `train`'s report plus 'held_out_vs' {source: held-out scores} (the
      training source first) and, with outcomes, 'agreement_tags_outcomes'.
    """
    tags = tag_labels(ds)
    labels, rows = combine_labels(source, tags, outcomes)
    model, report = train(ds, svm=svm or default_svm(), key=jax.random.key(seed), labels=labels,
                          rows=rows, max_train_rows=max_train_rows)
    scored = {source: report["held_out"]}
    if outcomes is not None:
        for other in ("tags", "outcomes"):
            if other != source:
                scored[other] = held_out_scores(model, ds, combine_labels(other, tags, outcomes)[0],
                                                rows)
        report["agreement_tags_outcomes"] = agreement(tags[rows], np.asarray(outcomes.held)[rows])
    report["held_out_vs"] = scored
    ocfg = None
    if outcome_config is not None:
        ocfg = {**dataclasses.asdict(outcome_config), "approaches": list(outcome_config.approaches)}
    meta = {"report": report, "labels": source,
            "dataset": {**dict(ds.source), "positives": float(labels[rows].mean())},
            "outcomes": ocfg}
    return dataclasses.replace(model, meta=meta), report


def make_default_model(path=svmm.DEFAULT_MODEL_PATH, *, seed: int = 0, n_procedural: int = 48,
                       views_per_object: int = 16, labels: str = SHIPPED_LABELS,
                       outcomes: OutcomeConfig | None = None, svm: svmm.SVM | None = None,
                       dataset_path=None, outcomes_path=None, max_train_rows: int = 60000,
                       log: Callable[[str], None] | None = None) -> tuple[svmm.GraspPointModel, dict]:
    """Build (or reuse, see `training_set`) the database, label it with `labels` (outcomes of
    `outcomes`, default `OutcomeConfig(per_view=SHIPPED_PER_VIEW)`), train `svm` (default
    `default_svm()`) with key `seed` (`fit_grasp_model`) and write the model to `path` (the
    shipped model by default; `mjxgrasp ivc-train --force` does the same).

    Returns:
      (model, report) as `fit_grasp_model`.
    """
    ocfg = None if labels == "tags" else (outcomes or OutcomeConfig(per_view=SHIPPED_PER_VIEW))
    ds, ol, _ = training_set(seed, n_procedural=n_procedural, views_per_object=views_per_object,
                             outcomes=ocfg, dataset_path=dataset_path,
                             outcomes_path=outcomes_path, log=log)
    model, report = fit_grasp_model(ds, ol, labels, svm=svm, seed=seed,
                                    max_train_rows=max_train_rows, outcome_config=ocfg)
    svmm.save_grasp_model(path, model)
    return model, report
