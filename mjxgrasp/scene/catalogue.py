"""Scenes of the two papers: a table, objects from `objects.CATALOG`, lights and a stereo rig.

`build_scene(name)` returns a `mujoco.MjSpec` with no gripper; the execution stage attaches
its gripper and sets solver, cone and contact softness itself. Only `timestep = 0.002` is set
here. Wherever a scene name is taken (`layout`, `build_scene`, `describe`, and through them
`model.build_model`, `vision.render.render_scene` and every `--scene`), a path to a scene
file `FILE.yaml` (`mjxgrasp.scene.scenefile`: your own objects, meshes, table and rig) is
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
`mjxgrasp.sim.contacts.collision_pairs(model)` counts them for any compiled model (the test checks the table
above against it). No cylinder is used anywhere, so MJX's missing cylinder-box collider is
never needed; `mujoco.mjx.put_model` accepts every scene.
"""

from __future__ import annotations

import math
import os
import pathlib

import mujoco
import numpy as np

from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.scene import objects
from mjxgrasp.scene.layout import (  # noqa: F401  (re-exported: a scene's parts)
    TIMESTEP, TABLE_HALF, _TABLE_FRICTION, _CLUTTER_REGION, _CLUTTER_GAP, _CLUTTER_TRIES,
    _CLUTTER_RESTARTS, JITTER_XY, JITTER_YAW, RigDesign, STEREO, Placement, TableStyle, Scene,
    _rects, _separated, jitter, _look_at_quat, _bounding_points, rig_poses, _fixed_camera_poses,
    _add_table, _add_lights_and_visual, build_layout, save_xml)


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
        from mjxgrasp.scene import scenefile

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
