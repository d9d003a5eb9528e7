"""Scene layouts and their MjSpec: the parts of a scene below its name.

`Scene` (object placements, table, rig design), `Placement`, `TableStyle`, `RigDesign`, the
re-placement `jitter`, the stereo rig's poses (`rig_poses`) and `build_layout` (table +
objects + lights + cameras, no gripper), `save_xml`. The named scenes and the resolution of a
name (built-in or scene file) are `mjxgrasp.scene.catalogue`, which re-exports all of these;
scene files (`mjxgrasp.scene.scenefile`) build on this module, so neither imports the other
in a circle.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import zlib

import mujoco
import numpy as np

from mjxgrasp.scene import objects
from mjxgrasp.scene.objects import CT_TABLE, GROUP_TABLE, GROUP_VISUAL


TIMESTEP = 0.002  # s
TABLE_HALF = (1.0, 1.0)  # m, rendered half extents of the table plane (it collides infinitely)
_TABLE_FRICTION = (0.5, 0.005, 0.0001)
_CLUTTER_REGION = (0.20, 0.15)  # m, half extents of the clutter placement region
_CLUTTER_GAP = 0.01  # m, minimum gap between footprint circles
_CLUTTER_TRIES = 100
_CLUTTER_RESTARTS = 100
JITTER_XY = 0.005  # m, half range of the uniform x and y jitter of a re-placed object
JITTER_YAW = math.radians(3.0)  # rad, half range of its uniform yaw jitter


@dataclasses.dataclass(frozen=True)
class RigDesign:
    """The design of the scenes' stereo pair (the calibrated result is
    `mjxgrasp.rig.StereoRig`, read off the compiled cameras).

    Fields:
      baseline: m, right camera centre = left centre + baseline * left camera x axis.
      fovy: deg, vertical field of view of both cameras.
      width, height: px, image size the rig is designed for.
      distance: m, default distance from the rig centre to the target point (scenes may
        override it, see `Scene.distance`).
      elevation: deg, angle of the optical axes below the horizontal.
      azimuth: deg, direction of the optical axes in the table plane (90 = world +y).
    """

    baseline: float = 0.11
    fovy: float = 30.0
    width: int = 640
    height: int = 480
    distance: float = 0.7
    elevation: float = 50.0
    azimuth: float = 90.0

    def focal_px(self) -> float:
        """Focal length in pixels (square pixels, MuJoCo's pinhole model)."""
        return 0.5 * self.height / math.tan(math.radians(self.fovy) / 2)


STEREO = RigDesign()


@dataclasses.dataclass(frozen=True)
class Placement:
    """One object of a scene: kind (a catalog key, or an `objects.ObjectKind` for a design
    outside the catalog), body-name suffix, footprint centre (x, y) in m, yaw in rad; `pose`
    (x, y, z, qw, qx, qy, qz), where set, is the exact body pose (an object that came to rest
    after a drop, `scenefile`), and xy, yaw are then its projection on the table."""

    kind: str | objects.ObjectKind
    name: str
    xy: tuple[float, float]
    yaw: float
    pose: tuple | None = None


@dataclasses.dataclass(frozen=True)
class TableStyle:
    """The table of a scene (a scene file may set it; the built-in scenes use the default).

    Fields:
      half: m, half extents (x, y) of the drawn table top (it collides as an infinite plane).
      rgba: colour.
      texture: an image file drawn on the table top ('' = the plain colour).
      height: m, height of the table top in the world of a calibrated rig (`scenefile`); the
        simulator keeps the table top at z = 0, so the calibrated cameras are moved down by it.
    """

    half: tuple[float, float] = TABLE_HALF
    rgba: tuple = objects.TABLE_RGBA
    texture: str = ""
    height: float = 0.0


@dataclasses.dataclass(frozen=True)
class Scene:
    """A scene layout.

    Fields:
      name: scene name.
      placements: the objects.
      distance: m, rig distance (see `rig_poses`).
      description: one line.
      aim: the placements the stereo rig is aimed at; empty = `placements`. A jittered scene
        keeps its unjittered placements here: the cameras stay where they were when the
        objects are put back by hand.
      table: the table's look (`TableStyle`).
      rig: the stereo design aimed by `rig_poses`.
      cameras: fixed camera poses instead, {'left': (pos (3,), quat (4,), fovy deg),
        'right': ...} (a scene file's calibrated rig); None = aimed by `rig_poses`.
      source: the scene file ('' for a built-in scene); digest: SHA-256 of its text.
    """

    name: str
    placements: tuple[Placement, ...]
    distance: float
    description: str
    aim: tuple[Placement, ...] = ()
    table: TableStyle = TableStyle()
    rig: RigDesign = STEREO
    cameras: dict | None = None
    source: str = ""
    digest: str = ""


def _rects(kind: str, xy: np.ndarray, yaw: np.ndarray):
    """Oriented footprint rectangles of `kind` at T poses: centres (T, 2), axes (T, 2, 2)
    (rows: the rectangle's x and y axis in the world), half extents (2,) grown by half the gap."""
    x0, x1, y0, y1 = objects.footprint_rect(kind)
    c, s = np.cos(yaw), np.sin(yaw)
    axes = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], 1)
    off = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    centres = xy + off[0] * axes[:, 0] + off[1] * axes[:, 1]
    half = np.array([(x1 - x0) / 2, (y1 - y0) / 2]) + _CLUTTER_GAP / 2
    return centres, axes, half


def _separated(c1, a1, h1, c2, a2, h2) -> np.ndarray:
    """(T,) bool: 2D separating-axis test of T rectangle pairs (shapes as from `_rects`)."""
    sep = np.zeros(len(c1), bool)
    d = c2 - c1
    for axes in (a1, a2):
        for k in range(2):
            ax = axes[:, k]
            r1 = sum(h1[j] * np.abs(np.einsum("ti,ti->t", a1[:, j], ax)) for j in range(2))
            r2 = sum(h2[j] * np.abs(np.einsum("ti,ti->t", a2[:, j], ax)) for j in range(2))
            sep |= np.abs(np.einsum("ti,ti->t", d, ax)) > r1 + r2
    return sep


def jitter(scene: Scene, seed: int) -> Scene:
    """`scene` with every object re-placed as by hand: uniform offsets of up to `JITTER_XY`
    in x and y and `JITTER_YAW` in yaw, drawn from a Generator seeded by (seed, scene name).
    The rig stays aimed at the original placements (`Scene.aim`). seed 0: `scene` itself.
    A placement with an exact `pose` (a dropped object) is not moved."""
    if seed == 0:
        return scene
    rng = np.random.default_rng([seed, zlib.crc32(scene.name.encode())])
    u = rng.uniform(-1.0, 1.0, size=(len(scene.placements), 3))
    moved = tuple(
        p if p.pose is not None else
        dataclasses.replace(p, xy=(p.xy[0] + JITTER_XY * du[0], p.xy[1] + JITTER_XY * du[1]),
                            yaw=p.yaw + JITTER_YAW * du[2])
        for p, du in zip(scene.placements, u))
    return dataclasses.replace(scene, placements=moved, aim=scene.aim or scene.placements,
                               description=f"{scene.description} (re-placed, seed {seed})")


def _look_at_quat(forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera quaternion looking along `forward`, image x horizontal; returns (quat, x_axis)."""
    f = forward / np.linalg.norm(forward)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    z = -f  # MuJoCo cameras look along their -z axis
    y = np.cross(z, x)
    mat = np.column_stack([x, y, z])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.ravel())
    return q, x


def _bounding_points(scene: Scene) -> np.ndarray:
    """(8 n_objects, 3) corners of the objects' footprint rectangles, at the table and the top."""
    pts = []
    for p in scene.placements:
        c, ax, h = _rects(p.kind, np.array([p.xy]), np.array([p.yaw]))
        h = h - _CLUTTER_GAP / 2
        for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            xy = c[0] + sx * h[0] * ax[0, 0] + sy * h[1] * ax[0, 1]
            pts += [[xy[0], xy[1], 0.0], [xy[0], xy[1], objects.info(p.kind).height]]
    return np.array(pts)


def rig_poses(scene: Scene, rig: RigDesign | None = None) -> dict:
    """{'left': (pos (3,), quat (4,)), 'right': (pos, quat), 'target': (3,), 'distance': m}
    of the two cameras for `scene` (rig: default `scene.rig`).

    The rig looks at the centre of the objects' footprints (at half the tallest height) from
    `scene.distance`, moved back in 2.5 cm steps (up to 1 m) until the objects' footprint
    boxes project inside both images with a 16 px margin (matters for random clutter). The
    objects are those of `scene.aim` where it is set (a jittered scene: the rig does not move).
    A scene with fixed `cameras` (a calibrated rig) gets those; 'target' is then the point of
    the left optical axis nearest the objects' centre, 'distance' its distance."""
    rig = rig or scene.rig
    aim = scene.aim or scene.placements
    if scene.cameras is not None:
        return _fixed_camera_poses(scene, aim)
    xy = np.array([p.xy for p in aim])
    rad = np.array([objects.info(p.kind).footprint for p in aim])
    lo, hi = (xy - rad[:, None]).min(0), (xy + rad[:, None]).max(0)
    top = max(objects.info(p.kind).height for p in aim)
    target = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, top / 2])
    el, az = math.radians(rig.elevation), math.radians(rig.azimuth)
    fwd = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])
    quat, x = _look_at_quat(fwd)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    mat = mat.reshape(3, 3)
    half = 0.5 * rig.baseline * x
    pts, f, margin = _bounding_points(dataclasses.replace(scene, placements=aim)), rig.focal_px(), 16.0
    dist = scene.distance
    while dist < 1.0:
        centre = target - dist * fwd
        ok = True
        for c in (centre - half, centre + half):
            pc = (pts - c) @ mat  # camera frame, looking along -z
            u = rig.width / 2 + f * pc[:, 0] / -pc[:, 2]
            v = rig.height / 2 - f * pc[:, 1] / -pc[:, 2]
            ok &= bool(np.all((u > margin) & (u < rig.width - margin)
                              & (v > margin) & (v < rig.height - margin)))
        if ok:
            break
        dist += 0.025
    centre = target - dist * fwd
    return {"left": (centre - half, quat), "right": (centre + half, quat), "target": target,
            "distance": dist}


def _fixed_camera_poses(scene: Scene, aim) -> dict:
    (pl, ql, _), (pr, qr, _) = scene.cameras["left"], scene.cameras["right"]
    centre = np.array([[*p.xy, objects.info(p.kind).height / 2] for p in aim]).mean(0)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(ql, float))
    fwd = -mat.reshape(3, 3)[:, 2]  # MuJoCo cameras look along their -z axis
    dist = float(max(np.dot(centre - np.asarray(pl, float), fwd), 0.0))
    return {"left": (np.asarray(pl, float), np.asarray(ql, float)),
            "right": (np.asarray(pr, float), np.asarray(qr, float)),
            "target": np.asarray(pl, float) + dist * fwd, "distance": dist}


def _add_table(spec: mujoco.MjSpec, style: TableStyle | None = None) -> None:
    style = style or TableStyle()
    hx, hy = style.half
    g = spec.worldbody.add_geom()
    g.name = "table"
    g.type = mujoco.mjtGeom.mjGEOM_PLANE
    g.size = [hx, hy, 0.01]
    g.rgba = style.rgba
    if style.texture:
        tex = spec.add_texture()
        tex.name = "table_texture"
        tex.type = mujoco.mjtTexture.mjTEXTURE_2D
        tex.file = os.fspath(pathlib.Path(style.texture).resolve())
        mat = spec.add_material()
        mat.name = "table_texture"
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "table_texture"
        mat.texrepeat = [1.0, 1.0]  # the image once over the whole table top
        g.material = "table_texture"
        g.rgba = (1.0, 1.0, 1.0, 1.0)
    g.friction = _TABLE_FRICTION
    g.condim = 3
    g.margin = 0.0
    g.contype, g.conaffinity = CT_TABLE, 0
    g.group = GROUP_TABLE
    v = spec.worldbody.add_geom()
    v.name = "table_visual"
    v.type = mujoco.mjtGeom.mjGEOM_BOX
    v.size = [hx, hy, 0.02]
    v.pos = [0, 0, -0.023]  # top 3 mm under the plane: no z-fighting, edges visible
    v.rgba = [c * 0.8 for c in style.rgba[:3]] + [1.0]
    v.contype = v.conaffinity = 0
    v.group = GROUP_VISUAL


def _add_lights_and_visual(spec: mujoco.MjSpec) -> None:
    light = spec.worldbody.add_light()
    light.name = "sun"
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.pos = [0.0, -0.4, 1.5]
    light.dir = [0.25, 0.45, -1.0]
    light.diffuse = [0.55, 0.55, 0.55]
    light.specular = [0.25, 0.25, 0.25]
    light.ambient = [0.0, 0.0, 0.0]
    light.castshadow = False
    hl = spec.visual.headlight
    hl.ambient = [0.25, 0.25, 0.25]
    hl.diffuse = [0.30, 0.30, 0.30]
    hl.specular = [0.10, 0.10, 0.10]
    spec.visual.global_.offwidth = 2 * STEREO.width
    spec.visual.global_.offheight = 2 * STEREO.height
    spec.visual.map.znear = 0.01  # x extent (1 m): near plane at 1 cm
    spec.stat.extent = 1.0
    spec.stat.center = [0.0, 0.0, 0.1]


def build_layout(
    scene: Scene, *, table_contacts: str = "all", object_contacts: bool = True
) -> mujoco.MjSpec:
    """The MjSpec of any Scene layout (`build_scene` for the registered ones; a layout of
    one's own, e.g. with a candidate object design, otherwise). Arguments as `build_scene`."""
    spec = mujoco.MjSpec()
    spec.modelname = f"mjxgrasp_{scene.name}"
    spec.option.timestep = TIMESTEP
    _add_table(spec, scene.table)
    _add_lights_and_visual(spec)
    for p in scene.placements:
        objects.add_object(spec, p.kind, xy=p.xy, yaw=p.yaw, name=p.name, pose=p.pose,
                           table_contacts=table_contacts, object_contacts=object_contacts)
    poses = rig_poses(scene)
    for cam_name in ("left", "right"):
        pos, quat = poses[cam_name]
        cam = spec.worldbody.add_camera()
        cam.name = cam_name
        cam.pos = pos
        cam.quat = quat
        cam.fovy = scene.cameras[cam_name][2] if scene.cameras else scene.rig.fovy
    return spec


def save_xml(spec: mujoco.MjSpec, path) -> list[str]:
    """Write `spec` as MJCF to `path`; in-memory textures (the tea tin) go to PNG files beside
    it (`<stem>_<texture>.png`, cube faces stacked as MuJoCo's "RLUDFB" grid), which MJCF
    cannot hold inline. Returns the paths written. `spec` itself is not changed."""
    import pathlib

    import matplotlib.image

    path = pathlib.Path(path)
    out = spec.copy()
    written, names = [], {}
    for t in out.textures:
        if len(t.data) == 0:
            continue
        if t.type != mujoco.mjtTexture.mjTEXTURE_CUBE:
            raise ValueError(f"texture {t.name!r}: only cube buffer textures can be saved")
        img = np.frombuffer(bytes(t.data), np.uint8).reshape(t.height, t.width, t.nchannel)
        png = path.with_name(f"{path.stem}_{t.name}.png").resolve()
        matplotlib.image.imsave(png, np.ascontiguousarray(img))
        t.data = b""
        t.file = str(png)
        t.gridsize = [6, 1]
        t.gridlayout = "RLUDFB"
        t.width = t.height = 0
        names[str(png)] = png.name
        written.append(str(png))
    xml = out.to_xml()
    for full, name in names.items():
        xml = xml.replace(f'file="{full}"', f'file="{name}"')
    path.write_text(xml)
    return [str(path), *written]
