"""Offscreen stereo rendering of a MuJoCo scene: RGB, depth and object segmentation.

Choices where the papers are silent:
- Shadows, reflections and multisampling are switched off (docs/readings.md sec. 9: ~14 ms a 640x480
  frame instead of ~100 ms); object boundaries then are the image contours, not shadow edges.
- Only geom groups 0, 1 and 2 are drawn by default (MuJoCo's default visible groups). A gripper
  must not appear in the images: put its geoms in group 3 or higher, or render the scene spec
  before the gripper is attached (what `vision.extract.scene_primitives` does).
- Depth is MuJoCo's linear depth: distance along the camera's optical axis (z-depth), metres.
- Segmentation maps each pixel to an object index: the index, in body order, of the nearest
  ancestor body named `obj_<name>` of the geom seen there; -1 for the table, the world and
  anything else (`object_names` lists the objects in index order).
- Rendering needs an OpenGL backend: set MUJOCO_GL=egl (or osmesa) before importing mujoco;
  the `mjxgrasp` package sets `egl` when MUJOCO_GL is unset.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.scene.objects import object_bodies
from mjxgrasp.rig import StereoRig


@dataclasses.dataclass(frozen=True, eq=False)
class StereoFrame:
    """One rendered stereo frame.

    Fields:
      left, right: (H, W, 3) uint8 RGB images.
      depth_left, depth_right: (H, W) float32 z-depth, metres.
      seg_left, seg_right: (H, W) int32 object index, -1 for background.
      object_names: names of the objects (without the `obj_` prefix) in index order.
    """

    left: np.ndarray
    right: np.ndarray
    depth_left: np.ndarray
    depth_right: np.ndarray
    seg_left: np.ndarray
    seg_right: np.ndarray
    object_names: tuple[str, ...]


def geom_object_index(model) -> np.ndarray:
    """(ngeom,) int: object index of every geom (nearest `obj_*` ancestor body), -1 if none."""
    ids, _ = object_bodies(model)
    body_obj = np.full(model.nbody, -1, dtype=np.int32)
    index = {b: i for i, b in enumerate(ids)}
    for b in range(model.nbody):  # parents come before children in MuJoCo's body order
        if b in index:
            body_obj[b] = index[b]
        elif b > 0:
            body_obj[b] = body_obj[model.body_parentid[b]]
    return body_obj[model.geom_bodyid]


class StereoRenderer:
    """Renders the two cameras of a rig offscreen.

    Args:
      model: mujoco.MjModel with cameras `left` and `right`.
      width, height: image size in pixels (default 640 x 480).
      left, right: camera names.
      geomgroup: 6 flags, which geom groups are drawn (default groups 0-2).
      multisamples: MSAA samples per pixel (0 = off, the fast default).
    """

    def __init__(self, model, width: int = 640, height: int = 480, left: str = "left",
                 right: str = "right", geomgroup=(1, 1, 1, 0, 0, 0), multisamples: int = 0):
        import mujoco

        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        self.model = model
        self.width, self.height = int(width), int(height)
        self.cameras = (left, right)
        for name in self.cameras:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) < 0:
                raise ValueError(f"model has no camera named {name!r}")
        # The offscreen buffer must hold the image; multisampling off (restored after).
        old = (model.vis.global_.offwidth, model.vis.global_.offheight, model.vis.quality.offsamples)
        model.vis.global_.offwidth = max(old[0], self.width)
        model.vis.global_.offheight = max(old[1], self.height)
        model.vis.quality.offsamples = int(multisamples)
        try:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
        finally:
            model.vis.global_.offwidth, model.vis.global_.offheight, model.vis.quality.offsamples = old
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[:] = np.asarray(geomgroup, dtype=np.uint8)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self._geom_obj = geom_object_index(model)
        self.object_names = tuple(object_bodies(model)[1])

    def rig(self, data) -> StereoRig:
        return StereoRig.from_mujoco(self.model, data, *self.cameras, width=self.width, height=self.height)

    def _render_camera(self, data, camera: str):
        import mujoco

        r = self._renderer
        r.update_scene(data, camera=camera, scene_option=self._opt)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        objid, objtype = seg[..., 0], seg[..., 1]
        is_geom = (objtype == int(mujoco.mjtObj.mjOBJ_GEOM)) & (objid >= 0)
        ids = np.full(objid.shape, -1, dtype=np.int32)
        ids[is_geom] = self._geom_obj[objid[is_geom]]
        return rgb, depth, ids

    def render(self, data) -> StereoFrame:
        """Render both cameras at the state in `data` (call mj_forward before)."""
        l_rgb, l_d, l_s = self._render_camera(data, self.cameras[0])
        r_rgb, r_d, r_s = self._render_camera(data, self.cameras[1])
        return StereoFrame(l_rgb, r_rgb, l_d, r_d, l_s, r_s, self.object_names)

    def render_rgb(self, data, camera: str) -> np.ndarray:
        r = self._renderer
        r.update_scene(data, camera=camera, scene_option=self._opt)
        return r.render().copy()

    def close(self):
        self._renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render_scene(scene, seed: int = 0, width: int = 640, height: int = 480,
                 multisamples: int = 4):
    """Render a scene (no gripper) at rest from its stereo rig.

    Args:
      scene: a scene's `mujoco.MjSpec` (`mjxgrasp.scene.catalogue.build_scene`; a copy is
        compiled, the spec is left as it was), or its name or scene file (built here, with
        `seed`).

    Returns:
      (StereoFrame, StereoRig, MjModel, MjData) of the compiled scene.
    """
    import os

    import mujoco

    if isinstance(scene, (str, os.PathLike)):
        from mjxgrasp.scene.catalogue import build_scene

        model = build_scene(scene, seed=seed).compile()
    else:
        model = scene.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, width, height, multisamples=multisamples) as r:
        frame = r.render(data)
        rig = r.rig(data)
    return frame, rig, model, data

