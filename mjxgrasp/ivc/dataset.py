"""A labelled grasp-point database rendered here, and the training of the grasp-point SVM.

The paper trains on the synthetic database of Saxena et al., which is not public. This module
makes one (SPEC section 8): one object at a time on the table, in many resting poses and
camera views, rendered by MuJoCo; contours from the image; the shape-context patch features
of `shape_context`; per patch the fraction of its object pixels that show a part tagged as
graspable. `build_dataset(seed, ...)` makes the set, `train(dataset, ...)` the model,
`make_default_model()` the shipped `mjxgrasp/ivc/data/grasp_svm.npz`.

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
- Contours (ground truth allowed for training data): Canny (L2 gradient, thresholds 20 / 50,
  after a 1 px Gaussian blur: the edge settings of the contour stage) on the grey image,
  kept inside the object mask dilated by 3 px, traced by `cv2.findContours` (RETR_LIST, no
  approximation; a one-pixel edge is traced there and back, which doubles its samples but
  not its shape) and closed; contours under 20 points are dropped. No curvature-energy
  filter and no stereo matching: that is the job of the contour stage.
- Graspable parts (`PartTag`), by geom part names of the object bodies, plus a region where
  a part is only partly graspable; body-frame heights and radii, box faces in the geom frame:
  rims: the top 12 mm of cup, mug, bowl, ring and tape walls; the outer 15 mm of a plate's
  rim; the canister's lid. Handles: cup and mug handles, knife and utensil handles.
  Thin elongated parts: rods (all of them), bottle necks and shoulders (above the body).
  Narrow box sides: a box face is graspable when one of its two sides is at most 8 cm (the
  gripper opens 10 cm; computed from the geom's sizes): the cereal box's 6 cm sides and top,
  every face of the magnifier box, the puncher's body and the rim faces of its base; the
  puncher's lever (a 1 cm thin plate) all over.
- Label per patch: `graspable_fraction` = tagged pixels / object pixels in the 10 x 10 px
  patch; `tag_labels` calls a patch positive when it is >= 0.5 with at least 10 object
  pixels. Only patches that hold contour samples are rows of the set. The label source is
  pluggable: `train` takes any (M,) bool array (e.g. from executed grasps), and each row
  keeps its view and patch so that other labels can be joined to it.
- Metrics: precision / recall / F1 of the margin sign (and the ROC AUC of the probability)
  on the held-out objects' rows.
- The shipped model (`make_default_model`): seed 0, 48 procedural objects, 16 views each,
  `default_svm()` on at most 60 000 training rows; its training report is in the file's
  metadata (`load_default_model().meta`).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable, Sequence

import cv2
import jax
import mujoco
import numpy as np

from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc import svm as svmm
from mjxgrasp.sim import objects, scenes
from mjxgrasp.types import Array, _pytree, static

IMAGE_SIZE = (480, 640)  # (height, width) px, the stereo rig's images
_FOVY = scenes.STEREO.fovy  # deg
_SPAN = 0.08  # m, a box face is graspable across a side up to this (gripper opens 0.10 m)
_RIM_BAND = 0.012  # m, top band of an open wall that counts as rim
_PLATE_RIM_BAND = 0.015  # m, outer band of a plate rim
_DISTANCE = (0.45, 0.90)  # m, camera distance
_ELEVATION = (25.0, 75.0)  # deg, camera elevation
_TARGET_JITTER = 0.02  # m, camera target offset from the object centre (per axis)
_PLACE_HALF = 0.05  # m, object footprint centre uniform in a square of this half side
_BLUR_SIGMA = 1.0  # px, Gaussian blur before Canny
_CANNY = (20, 50)  # hysteresis thresholds on the L2 gradient of the 8-bit grey image
_MASK_DILATE_PX = 3
_MIN_CONTOUR_POINTS = 20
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
_PLATE_RIM_OUT = 0.125  # m, outer radius of the catalog plate's rim (objects._plate)

# (tags, rests) of the catalog kinds; rests are repeated to weight them
_CATALOG_TAGS: dict[str, tuple[tuple[PartTag, ...], tuple[str, ...]]] = {
    "cup": ((PartTag("handle"), _rim("wall", objects.info("cup").height)),
            ("up", "up", "up", "side", "flip")),
    "plate": ((PartTag("rim", "r", _PLATE_RIM_OUT - _PLATE_RIM_BAND),), ("up",)),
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
      views: Views of the V rendered views.
      objects: static tuple of object names (index = `Views.object_index`).
      held_out: static tuple of bools, per object: never used for training.
      config: static ShapeContextConfig of the features.
    """

    features: Array
    graspable_fraction: Array
    object_px: Array
    view: Array
    rc: Array
    views: Views
    objects: tuple = static(())
    held_out: tuple = static(())
    config: scm.ShapeContextConfig = static(scm.DEFAULT_CONFIG)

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


def image_contours(rgb: np.ndarray, obj_mask: np.ndarray) -> list[np.ndarray]:
    """Closed (n, 2) px polylines of the Canny edges inside the dilated object mask."""
    grey = cv2.GaussianBlur(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), (0, 0), _BLUR_SIGMA)
    edges = cv2.Canny(grey, *_CANNY, L2gradient=True)
    k = 2 * _MASK_DILATE_PX + 1
    near = cv2.dilate(obj_mask.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    edges = np.where(near, edges, 0).astype(np.uint8)
    found, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in found:
        if len(c) >= _MIN_CONTOUR_POINTS:
            c = c[:, 0, :].astype(np.float64)
            out.append(np.vstack([c, c[:1]]))
    return out


def _patch_sums(mask: np.ndarray, p: int) -> np.ndarray:
    h, w = mask.shape
    hp, wp = -(-h // p), -(-w // p)
    full = np.zeros((hp * p, wp * p), np.int32)
    full[:h, :w] = mask
    return full.reshape(hp, p, wp, p).sum((1, 3))


def build_dataset(seed: int = 0, *, n_procedural: int = 48, views_per_object: int = 16,
                  config: scm.ShapeContextConfig = scm.DEFAULT_CONFIG,
                  objects_list: Sequence[TrainingObject] | None = None,
                  log: Callable[[str], None] | None = None) -> PatchDataset:
    """Render the objects and make the labelled patch set.

    Args:
      seed: seeds the procedural objects (unless `objects_list` is given), poses and cameras.
      n_procedural: procedural objects besides the 9 catalog kinds.
      views_per_object: rendered views of each object (views without contours are skipped).
      config: shape-context settings of the features.
      objects_list: use these objects instead of `training_objects(seed, n_procedural)`.
      log: called with one progress line per object.

    Returns:
      PatchDataset (numpy arrays).
    """
    if views_per_object < 1:
        raise ValueError(f"views_per_object must be >= 1, got {views_per_object}")
    objs = tuple(objects_list) if objects_list is not None else training_objects(seed, n_procedural)
    if not objs:
        raise ValueError("no objects to render")
    rng = np.random.default_rng([seed, 1])
    feats, frac, opx, view_of, rcs = [], [], [], [], []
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
                contours = image_contours(rgb, obj_mask)
                if not contours:
                    continue
                _, pf = scm.contour_features(contours, IMAGE_SIZE, config=config)
                has = np.asarray(pf.has_samples)
                rc = np.argwhere(has)
                n_obj = _patch_sums(obj_mask, p)[has]
                n_gr = _patch_sums(grasp, p)[has]
                v = len(vrec["object_index"])
                feats.append(np.asarray(pf.features)[has].astype(np.float32))
                frac.append(np.where(n_obj > 0, n_gr / np.maximum(n_obj, 1), 0.0).astype(np.float32))
                opx.append(n_obj.astype(np.int32))
                view_of.append(np.full(len(rc), v, np.int32))
                rcs.append(rc.astype(np.int32))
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
    if not feats:
        raise ValueError("no view produced contours")
    views = Views(**{k: np.asarray(v) for k, v in vrec.items()})
    return PatchDataset(features=np.concatenate(feats), graspable_fraction=np.concatenate(frac),
                        object_px=np.concatenate(opx), view=np.concatenate(view_of),
                        rc=np.concatenate(rcs), views=views, objects=tuple(o.name for o in objs),
                        held_out=tuple(bool(o.held_out) for o in objs), config=config)


# ---------------------------------------------------------------- files

_DS_FORMAT = "mjxgrasp.ivc.dataset"


def save_dataset(path, ds: PatchDataset) -> pathlib.Path:
    """Write the dataset as one compressed `.npz`."""
    import json

    path = pathlib.Path(path)
    header = {"format": _DS_FORMAT, "version": 1, "objects": list(ds.objects),
              "held_out": list(ds.held_out), "shape_context": ds.config.to_dict()}
    arrays = {k: np.asarray(getattr(ds, k)) for k in ("features", "graspable_fraction", "object_px", "view", "rc")}
    arrays.update({f"views_{f.name}": np.asarray(getattr(ds.views, f.name))
                   for f in dataclasses.fields(Views)})
    with open(path, "wb") as fh:
        np.savez_compressed(fh, header=np.array(json.dumps(header)), **arrays)
    return path


def load_dataset(path) -> PatchDataset:
    """Read a file of `save_dataset`; ValueError naming the file if it is not one."""
    import json

    path = pathlib.Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = dict(z)
        header = json.loads(str(files["header"]))
        if header.get("format") != _DS_FORMAT or header.get("version") != 1:
            raise ValueError(f"format {header.get('format')!r} version {header.get('version')!r}")
        views = Views(**{f.name: files[f"views_{f.name}"] for f in dataclasses.fields(Views)})
        return PatchDataset(**{k: files[k] for k in ("features", "graspable_fraction", "object_px", "view", "rc")},
                            views=views, objects=tuple(header["objects"]),
                            held_out=tuple(header["held_out"]),
                            config=scm.ShapeContextConfig.from_dict(header["shape_context"]))
    except (OSError, KeyError, ValueError, TypeError, EOFError) as e:
        raise ValueError(f"{path}: not a grasp-point dataset file ({e})") from None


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


def train(ds: PatchDataset, *, svm: svmm.SVM | None = None, key=None, labels=None,
          max_train_rows: int = 60000) -> tuple[svmm.GraspPointModel, dict]:
    """Fit a grasp-point SVM on the training objects' rows and score it on the held-out ones.

    Args:
      ds: the patch dataset.
      svm: the recipe (default `svm.make_linear_svm(C=0.1)`; the shipped model uses
        `default_svm()`).
      key: jax.random key (default key 0): row subsampling, calibration split, RFF draws.
      labels: (M,) bool per-patch labels (default `tag_labels(ds)`): any label source.
      max_train_rows: training rows are subsampled to at most this many.

    Returns:
      (model, report): report has 'train' and 'held_out' scores (see `scores`), per-object
      held-out F1 'per_object', 'train_seconds' and the sizes.
    """
    svm = svm if svm is not None else svmm.make_linear_svm(C=0.1)
    key = key if key is not None else jax.random.key(0)
    labels = tag_labels(ds) if labels is None else np.asarray(labels)
    m = len(ds.view)
    if labels.shape != (m,) or not np.all((labels == 0) | (labels == 1)):
        raise ValueError(f"labels must be ({m},) bool, got shape {labels.shape}")
    labels = labels.astype(bool)
    held = ds.held_out_rows
    train_rows = np.flatnonzero(~held)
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
            rows = groups == oi
            per_object[name] = scores(pred[rows], labels[rows])["f1"]
    report = {"train": scores(pred[train_rows], labels[train_rows], prob[train_rows]),
              "held_out": scores(pred[held], labels[held], prob[held]), "per_object": per_object,
              "train_seconds": seconds, "rows": m, "train_rows": len(train_rows),
              "views": len(ds.views.object_index), "objects": len(ds.objects),
              "svm": fitted.config.to_dict()}
    model = dataclasses.replace(model, meta={"report": report})
    return model, report


def make_default_model(path=svmm.DEFAULT_MODEL_PATH, *, seed: int = 0, n_procedural: int = 48,
                       views_per_object: int = 16, svm: svmm.SVM | None = None,
                       dataset: PatchDataset | None = None, max_train_rows: int = 60000,
                       log: Callable[[str], None] | None = None) -> tuple[svmm.GraspPointModel, dict]:
    """Build the dataset (or take `dataset`, which must be `build_dataset(seed, n_procedural=...,
    views_per_object=...)`), train `svm` (default `default_svm()`) with key `seed`, and write
    the model to `path` (the shipped model by default).

    Returns:
      (model, report) as `train`.
    """
    ds = dataset if dataset is not None else build_dataset(
        seed, n_procedural=n_procedural, views_per_object=views_per_object, log=log)
    model, report = train(ds, svm=svm or default_svm(), key=jax.random.key(seed),
                          max_train_rows=max_train_rows)
    meta = {"report": report, "dataset": {"seed": seed, "n_procedural": n_procedural,
                                          "views_per_object": views_per_object,
                                          "positives": float(tag_labels(ds).mean())}}
    model = dataclasses.replace(model, meta=meta)
    svmm.save_grasp_model(path, model)
    return model, report
