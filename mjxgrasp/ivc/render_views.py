"""Rendered views of the database objects, cut into shape-context patches (the patch set).

`build_dataset(seed, ...)` renders every object of `ivc.families` in many resting poses and
camera views and makes one row per 10 x 10 px patch that holds contour samples: its
shape-context features (`shape_context`), how much of it shows a tagged graspable part, and
where it is (for the executed-grasp labels of `ivc.labels`). `save_dataset` / `load_dataset`
keep a set in one `.npz`.

Choices where the paper is silent:
- Poses: each view draws a resting pose allowed for the family (upright, on its side, upside
  down, on another face for boxes), a uniform yaw and a position in a 10 cm square. The
  object is placed kinematically on the table (lowest point of its geoms' bounding boxes at
  z = 0; rounded parts may float a few mm) instead of being dropped: no physics is needed
  for the images.
- Cameras: one camera with the stereo rig's intrinsics (fovy 30 deg, 640 x 480) at a
  uniform azimuth, elevation 25-75 deg, distance 0.45-0.9 m (the scenes use 0.55-0.8 m),
  looking at the object's centre moved by up to 2 cm. Lights as in `scene.catalogue`. Every view
  gets the sensor noise that the pipeline adds to a rendered scene (`noise`, 2 grey levels),
  so that training and inference contours come from images alike.
- Contours: the pipeline's own contour stage, `ivc.contours.extract_contours` with its
  default `ContourParams` (Canny, thinning, linking split at junctions, the length and
  curvature-energy filters, 2 px resampling), inside the ground-truth object mask (dilated
  by the stage), so that training and inference features come from one extraction. The
  padded contours go to the shape context with their lengths and closed flags. What still
  differs at inference: the pipeline's mask comes from its segmentation, and only the
  samples of stereo-matched contours vote (`pipelines.ivc`); there is no stereo here.
- Where a patch is (for other label sources): its anchor, the shape-context sample in the
  patch nearest the patch centre, with its image tangent; and its surface point, of the
  object pixels within 4 px of the anchor the one nearest the camera, back-projected
  through the rendered depth (an edge sample sits on the boundary, so its own pixel may
  show the table; the nearest pixel is the occluding, visible side of the edge).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.ivc import contours as contours_mod
from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc.families import (
    _FOVY,
    FAMILY_NAMES,
    TEXTURED_SHARE,
    TrainingObject,
    narrow_faces,
    object_spec,
    training_objects,
)
from mjxgrasp.scene import catalogue as scenes
from mjxgrasp.types import Array, _pytree, static

IMAGE_SIZE = (480, 640)  # (height, width) px, the stereo rig's images
_DISTANCE = (0.45, 0.90)  # m, camera distance
_ELEVATION = (25.0, 75.0)  # deg, camera elevation
_TARGET_JITTER = 0.02  # m, camera target offset from the object centre (per axis)
_PLACE_HALF = 0.05  # m, object footprint centre uniform in a square of this half side
_SURFACE_RADIUS_PX = 4  # px, an edge sample's surface point is sought this close to it
_GROUP_VISIBLE = (1, 1, 1, 0, 0, 0)  # geom groups drawn (as vision.render)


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
        integer coordinates, principal point at ((W - 1) / 2, (H - 1) / 2): `mjxgrasp.rig`)."""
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
                  noise: float | None = None,
                  log: Callable[[str], None] | None = None) -> PatchDataset:
    """Render the objects and make the labelled patch set.

    Args:
      seed: seeds the procedural objects (unless `objects_list` is given), poses and cameras.
      n_procedural: procedural objects besides the catalog kinds.
      views_per_object: rendered views of each object (views without contours are skipped).
      config: shape-context settings of the features.
      contour_params: settings of the contour stage (default: the pipeline's,
        `ivc.contours.ContourParams()`).
      objects_list: use these objects instead of `training_objects(seed, n_procedural)`.
      noise: image noise std in grey levels added to every view (default
        `vision.extract.SEED_NOISE`, what `pipelines.ivc` adds to a rendered scene), from a
        Generator seeded by (seed, 4, object, view).
      log: called with one progress line per object.

    Returns:
      PatchDataset (numpy arrays).
    """
    from mjxgrasp.vision.extract import SEED_NOISE, add_image_noise

    if views_per_object < 1:
        raise ValueError(f"views_per_object must be >= 1, got {views_per_object}")
    sigma = SEED_NOISE if noise is None else float(noise)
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
            for vi in range(views_per_object):
                scene.place(rng)
                scene.aim(rng)
                rgb, gid, depth = scene.render()
                rgb = add_image_noise(rgb, sigma, np.random.default_rng([seed, 4, oi, vi]))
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
            log(f"object {oi + 1}/{len(objs)} {obj.name}: {time.perf_counter() - t0:.1f} s")
    if not cols["features"]:
        raise ValueError("no view produced contours")
    views = Views(**{k: np.asarray(v) for k, v in vrec.items()})
    return PatchDataset(**{k: np.concatenate(v) for k, v in cols.items()}, views=views,
                        objects=tuple(o.name for o in objs),
                        held_out=tuple(bool(o.held_out) for o in objs), config=config,
                        contours=cparams, source=() if objects_list is not None else (
                            ("seed", int(seed)), ("n_procedural", int(n_procedural)),
                            ("views_per_object", int(views_per_object)),
                            ("textured", round(TEXTURED_SHARE, 6)), ("noise", sigma),
                            ("families", ",".join(FAMILY_NAMES))))


# ---------------------------------------------------------------- files

_DS_FORMAT = "mjxgrasp.ivc.dataset"  # the files' name, from before the module split
_DS_VERSION = 2  # 2: contours of the contour stage, per-row anchors and surface points
_ROW_ARRAYS = ("features", "graspable_fraction", "object_px", "view", "rc", "anchor_xy",
               "anchor_tangent", "surface")


def save_dataset(path, ds: PatchDataset) -> pathlib.Path:
    """Write the dataset as one compressed `.npz` (`mjxgrasp.npzfile`)."""
    from mjxgrasp import npzfile

    header = {"format": _DS_FORMAT, "version": _DS_VERSION, "objects": list(ds.objects),
              "held_out": list(ds.held_out), "shape_context": ds.config.to_dict(),
              "contours": dataclasses.asdict(ds.contours), "source": [list(kv) for kv in ds.source]}
    arrays = {k: np.asarray(getattr(ds, k)) for k in _ROW_ARRAYS}
    arrays.update({f"views_{f.name}": np.asarray(getattr(ds.views, f.name))
                   for f in dataclasses.fields(Views)})
    return npzfile.write(path, arrays, header)


def load_dataset(path) -> PatchDataset:
    """Read a file of `save_dataset`; ValueError naming the file if it is not one (files of
    version 1, made from cv2 contours without anchors, are refused: rebuild them)."""
    from mjxgrasp import npzfile

    path = pathlib.Path(path)
    what = "a grasp-point dataset file"
    files, header = npzfile.read(path, what)
    npzfile.check(path, header, _DS_FORMAT, _DS_VERSION, what)
    try:
        views = Views(**{f.name: files[f"views_{f.name}"] for f in dataclasses.fields(Views)})
        return PatchDataset(**{k: files[k] for k in _ROW_ARRAYS},
                            views=views, objects=tuple(header["objects"]),
                            held_out=tuple(header["held_out"]),
                            config=scm.ShapeContextConfig.from_dict(header["shape_context"]),
                            contours=contours_mod.ContourParams(**header["contours"]),
                            source=tuple(tuple(kv) for kv in header.get("source", ())))
    except (KeyError, ValueError, TypeError) as e:
        raise InputError(f"{path}: not {what} ({e})") from None
