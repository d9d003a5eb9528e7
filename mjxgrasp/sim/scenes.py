"""Scenes of the two papers: a table, objects from `objects.CATALOG`, lights and a stereo rig.

`build_scene(name)` returns a `mujoco.MjSpec` with no gripper; the execution stage attaches
its gripper and sets solver, cone and contact softness itself. Only `timestep = 0.002` is set
here. Wherever a scene name is taken (`layout`, `build_scene`, `describe`, and through them
`model.build_model`, `vision.render.render_scene` and every `--scene`), a path to a scene
file `FILE.yaml` (`mjxgrasp.sim.scenefile`: your own objects, meshes, table and rig) is
accepted too; its scene name in results is the file's stem (`scene_label`).

Conventions: world z up; the table top is the plane z = 0 (a `plane` geom named "table", with
a visual-only box under it); objects rest on it, each a body `obj_<name>` with one freejoint.
Two cameras "left" and "right" form a calibrated stereo rig: same fovy, parallel optical axes,
`right = left + baseline * x_left` (x_left the left camera's x axis, pointing to the image
right). Both look at the scene's target point from `distance` metres, `elevation` degrees
below the horizontal, along world +y (azimuth 90 deg): the camera's image x is world +x.

Choices where the papers are silent:
- ERG shows its four scenes from a stereo pair above a table; distances and angles are not
  given. The rig here: baseline 0.11 m, fovy 30 deg, 640 x 480, elevation 50 deg, distance
  0.55-0.8 m per scene (so the objects fill a good part of the image), moved back where
  needed to keep every object inside both images (random clutter: up to 1 m). The target point is the
  centre of the objects' footprints, at half the tallest object's height.
- ERG's 'Plane' is `plate`, a small 8 cm saucer that the open gripper spans (the paper's
  Fig. 9 shows a successful EGA5 on its plate; the design and its measurements are in
  `objects.PLATE`), seen from 0.55 m like the 10 cm tape, so that it fills a similar part of
  the image. `dinner_plate` (25 cm) is an extra scene: this gripper cannot grasp it.
- Seeds of the fixed scenes: seed 0 is the scene as designed (every committed result uses
  it); seed > 0 re-places every object as a person putting it back on its spot would, a
  uniform jitter of up to +-5 mm in x and y and +-3 deg in yaw (`jitter`, drawn from
  (seed, scene name)), with the cameras left where they are (`Scene.aim`). A hand puts an
  object back on a marked spot within a few mm, and by eye to a few degrees: 5 mm and 3 deg
  move the primitives by a few px, the size of their own stereo errors, and keep the fixed
  scenes. objects apart (their gaps are >= 3.4 cm).
- `clutter` draws 3 to 5 distinct kinds (no plate) from a seeded numpy Generator, with
  uniform yaw and positions in a 0.40 x 0.30 m table region (footprint circles inside it),
  rejection-sampled (largest first, 100 candidates an object) so that the oriented footprint
  rectangles (from the compiled geometry, `objects.footprint_rect`) keep a 1 cm gap; a
  layout where some object found no place is redrawn (up to 100 times, then the fullest one
  is kept: in 300 seeds, 2 have one object fewer than drawn).
- Lighting: one directional light from above and behind the cameras plus the headlight,
  no shadows (fast offscreen rendering; edges come from shading and colour).

Collision pairs that MJX (JAX backend) evaluates each step, by scene, with the defaults
(`table_contacts="all"`, `object_contacts=True`); P = plane (the table), B = box,
C = capsule, M = convex mesh; `B-B 36` = 36 geom pairs of those types. Pairs inside one body
are never collided; visual-only geoms (contype = conaffinity = 0) are in no pair. MJX emits
up to 4 contacts for P-B, P-M, B-B, B-M, M-M, 2 for P-C and C-B/C-M, 1 for C-C.

| scene             | object-table           | object-object                               |
|-------------------|------------------------|---------------------------------------------|
| plate             | P-B 18                 | -                                           |
| cup               | P-B 18, P-C 3          | -                                           |
| cup_knife         | P-B 20, P-C 3          | B-B 36, C-B 6                               |
| box_cup_bottle    | P-B 19, P-C 4, P-M 1   | B-B 18, C-B 22, B-M 19, C-M 3, C-C 3        |
| dinner_plate      | P-B 18                 | -                                           |
| puncher           | P-B 3                  | -                                           |
| tape              | P-B 16                 | -                                           |
| canister          | P-M 1                  | -                                           |
| magnifier_clutter | P-B 35, P-C 4, P-M 2   | B-B 322, C-B 86, B-M 70, C-M 7, C-C 3, M-M 1 |
| clutter           | depends on the seed    | depends on the seed                         |

A gripper adds its own pairs with every object geom (and the table, if its conaffinity has
`CT_TABLE`). In `magnifier_clutter` the cup-tape pairs alone are 256 B-B: pass
`object_contacts=False` where objects are not expected to push each other.
`collision_pairs(model)` counts them for any compiled model (the test checks the table
above against it). No cylinder is used anywhere, so MJX's missing cylinder-box collider is
never needed; `mujoco.mjx.put_model` accepts every scene.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import os
import pathlib
import zlib

import mujoco
import numpy as np

from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.sim import objects
from mjxgrasp.sim.objects import CT_TABLE, GROUP_TABLE, GROUP_VISUAL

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
    `mjxgrasp.vision.rig.StereoRig`, read off the compiled cameras).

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


def _p(kind, x, y, yaw_deg=0.0, name=None):
    return Placement(kind, name or kind, (float(x), float(y)), math.radians(yaw_deg))


_FIXED: dict[str, Scene] = {
    s.name: s
    for s in [
        Scene("plate", (_p("plate", 0.0, 0.0),), 0.55,
              "ERG 'Plane': a small ceramic plate (saucer) that the open gripper spans"),
        Scene("cup", (_p("cup", 0.0, 0.0, -30.0),), 0.60, "ERG 'Cup': a hollow cup with a handle"),
        Scene("cup_knife", (_p("cup", -0.07, 0.04, -40.0), _p("knife", 0.06, -0.06, 20.0)), 0.65,
              "ERG 'Cup + knife': a cup and a table knife"),
        Scene("box_cup_bottle",
              (_p("cereal_box", -0.13, 0.05, 15.0), _p("cup", 0.0, -0.05, -30.0),
               _p("bottle", 0.12, 0.05)), 0.75,
              "ERG 'Box + cup + bottle': a cereal box, a cup and a bottle"),
        Scene("dinner_plate", (_p("dinner_plate", 0.0, 0.0),), 0.70,
              "a 25 cm dinner plate: wider than the gripper opens (this gripper's limit)"),
        Scene("puncher", (_p("puncher", 0.0, 0.0, 15.0),), 0.60, "IVC: a two-hole puncher"),
        Scene("tape", (_p("tape", 0.0, 0.0),), 0.55, "IVC: a tape roll lying flat"),
        Scene("canister", (_p("canister", 0.0, 0.0),), 0.60,
              "IVC: a strongly textured tea canister with a lid"),
        Scene("magnifier_clutter",
              (_p("magnifier", 0.0, -0.06, 20.0), _p("cup", -0.16, 0.03, 200.0),
               _p("tape", 0.15, -0.05), _p("bottle", 0.10, 0.10), _p("canister", -0.05, 0.10)),
              0.80, "IVC: a magnifier box in clutter (cup, tape, bottle, canister)"),
    ]
}
_SCENE_NAMES = (*_FIXED, "clutter")


SCENE_FILE_SUFFIXES = (".yaml", ".yml")


def list_scenes() -> list[str]:
    """Names of all built-in scenes, in a fixed order."""
    return list(_SCENE_NAMES)


def is_scene_file(name) -> bool:
    """True for a path to a scene file (a PathLike, or a str ending in .yaml or .yml)."""
    if isinstance(name, os.PathLike):
        return True
    return isinstance(name, str) and name.lower().endswith(SCENE_FILE_SUFFIXES)


def scene_label(name) -> str:
    """The scene's name in results: a built-in name itself, a scene file's stem."""
    return pathlib.Path(name).stem if is_scene_file(name) else str(name)


def check_scene(name) -> None:
    """ValueError / FileNotFoundError unless `name` is a built-in scene or an existing scene
    file (only the file's existence is checked here; `layout` validates its content)."""
    if is_scene_file(name):
        p = pathlib.Path(name)
        if not p.exists():
            raise MissingInput(f"scene file {os.fspath(name)!r}: no such file")
        if p.is_dir():
            raise InputError(f"scene file {os.fspath(name)!r} is a directory")
        return
    _check_name(name)


def find_scene(name, folders=()):
    """`name` itself if it is a built-in scene or a scene file; for the stem of a scene file
    (a scene's name in results), the file `<folder>/<name>.yaml` (or .yml) in `folders`,
    then in the folders of $MJXGRASP_SCENES (separated by os.pathsep). ValueError if none."""
    if is_scene_file(name) or name in _SCENE_NAMES:
        return name
    env = [f for f in os.environ.get("MJXGRASP_SCENES", "").split(os.pathsep) if f]
    for folder in (*folders, *env):
        for suffix in SCENE_FILE_SUFFIXES:
            p = pathlib.Path(folder) / f"{name}{suffix}"
            if p.is_file():
                return str(p)
    where = ", ".join(map(str, (*folders, *env))) or "no folder"
    raise InputError(f"unknown scene {name!r}: not built in, and no {name}.yaml in {where} "
                     "(a scene file's folder can be put on MJXGRASP_SCENES)")


def _check_name(name: str) -> None:
    if name not in _SCENE_NAMES:
        raise InputError(f"unknown scene {name!r}; known scenes: {', '.join(_SCENE_NAMES)} "
                         "(or a scene file FILE.yaml)")


def clutter_layout(seed: int) -> Scene:
    """The seeded random clutter: same seed, same scene (numpy Generator PCG64)."""
    rng = np.random.default_rng(seed)
    pool = [k for k in objects.kinds() if k not in ("plate", "dinner_plate")]
    k = int(rng.integers(3, 6))
    chosen = [str(c) for c in rng.choice(pool, size=k, replace=False)]
    chosen.sort(key=lambda c: -objects.info(c).footprint)  # big ones first: fewer dropped
    best: list[Placement] = []
    for _ in range(_CLUTTER_RESTARTS):
        placed = _place(rng, chosen)
        if len(placed) > len(best):
            best = placed
        if len(best) == len(chosen):
            break
    placed = best
    kinds = ", ".join(p.kind for p in placed)
    return Scene("clutter", tuple(placed), 0.80,
                 f"random clutter (seed {seed}): {kinds}")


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


def _place(rng: np.random.Generator, chosen: list[str]) -> list[Placement]:
    """One sequential rejection-sampling pass; returns the placements that fitted."""
    placed: list[tuple[Placement, tuple]] = []
    region = np.array(_CLUTTER_REGION)
    for kind in chosen:
        r = objects.info(kind).footprint
        xy = rng.uniform(-(region - r), region - r, size=(_CLUTTER_TRIES, 2))
        yaw = rng.uniform(-math.pi, math.pi, size=_CLUTTER_TRIES)
        rect = _rects(kind, xy, yaw)
        ok = np.ones(_CLUTTER_TRIES, bool)
        for _, (c2, a2, h2) in placed:
            ok &= _separated(*rect, np.broadcast_to(c2, rect[0].shape),
                             np.broadcast_to(a2, rect[1].shape), h2)
        if ok.any():
            i = int(np.argmax(ok))  # the first free candidate
            p = Placement(kind, kind, (float(xy[i, 0]), float(xy[i, 1])), float(yaw[i]))
            placed.append((p, (rect[0][i], rect[1][i], rect[2])))
    return [p for p, _ in placed]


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


def layout(name, *, seed: int = 0) -> Scene:
    """The Scene (object placements, rig distance) of `name` (a built-in name, or a path to a
    scene file: `scenefile.layout`).

    `seed` (an int >= 0): for 'clutter', which objects and where; for the fixed scenes, seed 0
    is the scene as designed and seed > 0 the same objects re-placed by hand (`jitter`); for a
    scene file, where its dropped objects fall (and the jitter of its placed ones)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"scene seed must be an int >= 0, got {seed!r}")
    if is_scene_file(name):
        from mjxgrasp.errors import user_input
        from mjxgrasp.sim import scenefile

        with user_input():  # what is wrong in a scene file is the user's to fix
            return scenefile.layout(name, seed=int(seed))
    _check_name(name)
    return clutter_layout(seed) if name == "clutter" else jitter(_FIXED[name], int(seed))


def describe(name) -> str:
    """One line for `mjxgrasp scenes`."""
    s = layout(name)
    if is_scene_file(name):
        objs = ", ".join(p.name for p in s.placements)
        return f"{s.name}: {s.description} [{objs}] ({os.fspath(name)})"
    if name == "clutter":
        return "clutter: seeded random clutter of 3-5 objects (--seed picks which and where)"
    objs = ", ".join(p.kind for p in s.placements)
    return f"{name}: {s.description} [{objs}]"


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


def build_scene(
    name, *, seed: int = 0, table_contacts: str = "all", object_contacts: bool = True
) -> mujoco.MjSpec:
    """Table + objects + lights + stereo cameras (no gripper).

    Args:
      name: one of `list_scenes()`, or a path to a scene file (`scenefile`).
      seed: 'clutter': which objects and where; the fixed scenes: 0 as designed, > 0 the
        objects re-placed by a small seeded jitter (see `layout`, `jitter`).
      table_contacts: 'all' (every object geom collides with the table) or 'base' (only the
        parts touching it at rest; cheaper in MJX, see `objects`).
      object_contacts: whether objects collide with each other (False: cheaper in clutter).

    Returns:
      An uncompiled MjSpec; `spec.compile()` gives the MjModel.
    """
    return build_layout(layout(name, seed=seed), table_contacts=table_contacts,
                        object_contacts=object_contacts)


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


_TYPE_LETTER = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "P",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "S",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "C",
    int(mujoco.mjtGeom.mjGEOM_BOX): "B",
    int(mujoco.mjtGeom.mjGEOM_MESH): "M",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "Y",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "E",
}


def collision_pairs(model: mujoco.MjModel) -> collections.Counter:
    """Counter {'P-B': n, ...} of the geom pairs MJX's collision driver evaluates each step."""
    from mjxgrasp.sim import import_mjx

    import_mjx()  # quietly, before its submodule
    from mujoco.mjx._src import collision_driver

    out: collections.Counter = collections.Counter()
    for g1, g2, _ in collision_driver.geom_pairs(model):
        a, b = sorted((_TYPE_LETTER[int(model.geom_type[g1])], _TYPE_LETTER[int(model.geom_type[g2])]),
                      key="PSCEYBM".index)
        out[f"{a}-{b}"] += 1
    return out
