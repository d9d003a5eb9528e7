"""Scene files: your own objects, table and stereo rig in one YAML file.

Wherever a scene name is taken (`catalogue.layout`, `catalogue.build_scene`, `model.build_model`,
`vision.render.render_scene`, every command's `--scene`), a path `FILE.yaml` works too. The
scene's name in results is the file's stem; `Scene.digest` is the SHA-256 of the file's text.
`mjxgrasp scenes --check FILE.yaml` validates a file, lists its objects and renders a preview.

Schema (every key is optional unless marked; unknown keys are refused; lengths in metres,
masses in kg, angles in degrees; relative paths are relative to the YAML file):

    description: text                  # one line, shown by `mjxgrasp scenes`
    max_parts: 16                      # cap of convex parts per object (default 16)
    table:
      size: [2.0, 2.0]                 # x, y extent of the drawn table top (it collides as an
                                       # infinite plane at z = 0)
      height: 0.0                      # the table top's height in the world of a calibrated
                                       # rig (rig.calibration): the simulator keeps the top at
                                       # z = 0 and moves the cameras down by `height`
      color: [0.62, 0.47, 0.32]        # RGB or RGBA in 0..1; or
      texture: wood.png                # an image stretched over the table top
    objects:                           # required, at least one
      - name: mug                      # body obj_<name>; default: the file stem or shape and
                                       # index; letters, digits, _ and -, unique
        mesh: meshes/mug.obj           # exactly one shape: mesh (OBJ, STL, PLY, GLB, glTF,
                                       # OFF: a closed manifold surface), urdf, mjcf (one rigid
                                       # body; its geoms; a URDF's package:// mesh URIs are
                                       # looked up beside it, in its parent folders and in
                                       # $ROS_PACKAGE_PATH), box: [x, y, z] (full sizes),
                                       # cylinder: {radius, height}, sphere: {radius},
                                       # capsule: {radius, height} (height: end to end)
        scale: 1.0                     # > 0; a mesh in millimetres needs 0.001
        rotate: [0, 0, 0]              # roll, pitch, yaw applied to the shape first (a Y-up
                                       # file: [90, 0, 0]); the object then rests on its
                                       # lowest point, its footprint centred on the body origin
        mass: 0.3                      # or density: 2400 (kg/m^3; default density 1000, or
                                       # the file's own mass for urdf/mjcf)
        friction: 0.6                  # sliding, or [sliding, torsional, rolling]
                                       # (default [0.5, 0.005, 0.0001])
        color: [0.2, 0.4, 0.8]         # or texture: image.png (mapped by direction, a cube
                                       # texture: no texture coordinates needed); default:
                                       # a mesh file's own colour (vertex colours, texture),
                                       # else one of a palette
        pose: [0.05, -0.02, 30]        # x, y, yaw; or {x:, y:, yaw:}; or drop (the default)
        max_parts: 16                  # this object's cap of convex parts
        repair: false                  # mesh only: true closes an open or non-manifold mesh
                                       # (a scan with holes) with MeshFix first, each
                                       # component on its own, and refuses a repair that
                                       # changes the mesh (`meshes.repair_mesh`);
                                       # `scenes --check` says what was done
    placement:                         # for the objects with pose: drop
      seed: 0                          # clutter seed (with the command's --seed)
      region: [0.4, 0.3]               # x, y size of the area they are dropped on
      centre: [0.0, 0.0]
      height: 0.02                     # their lowest point starts this high above the table
    rig:                               # one of (default: the built-in design):
      design: {baseline: 0.11, fovy: 30, distance: 0.7, elevation: 50, azimuth: 90}
      calibration: rig.yaml            # OpenCV YAML (mjxgrasp.rig.StereoRig.from_yaml's
                                       # layout) with T_world_left

Choices made here:
- Concave objects collide as themselves: a mesh (or a urdf/mjcf collision mesh) that is not
  convex is decomposed into at most `max_parts` convex parts with CoACD, cached on disk
  (`meshes`); the mesh as given is drawn (visual-only geom), its parts collide. A cylinder
  becomes a 16-gon prism mesh (MJX has no cylinder-box collider, docs/readings.md sec. 9); boxes,
  spheres and capsules stay primitives.
- Explicit poses put an object upright (after `rotate`) on the table, 1 mm above it as in the
  built-in scenes; its footprint (xy bounding box at its yaw) must lie on the drawn table
  top (`table.size`), else it is an error (the table collides as an infinite plane: an
  object beside it would stand in the air). Two objects whose collision parts intersect
  there are an error (MuJoCo C's collision at the initial state: concave objects may
  interleave, as a spoon in a handle).
- `drop`: objects are put at random (x, y, yaw) in `placement.region`, their footprint
  rectangles 1 cm apart and clear of the placed objects (rejection sampling as
  `scenes.clutter`, 100 candidates an object, largest first), `placement.height` above the
  table, and the scene is simulated in MuJoCo C (the execution stage's physics options) until
  every object is at rest (all speeds < 5 mm/s and 0.05 rad/s, at most 5 s); the poses they
  rest in are the scene's. Same file, same seed: same poses (numpy PCG64 seeded by
  [placement.seed, --seed], single-threaded MuJoCo). An object that does not come to rest,
  or leaves the table, is an error.
- `--seed` > 0 moves the explicitly placed objects as the built-in scenes' seeds do
  (`scenes.jitter`: +-5 mm, +-3 deg) and re-draws where the dropped ones fall.
- A calibrated rig: the images are rendered undistorted with square pixels and the principal
  point at the image centre (MuJoCo's pinhole camera), so the calibration must have zero
  distortion, fx = fy (0.1 %) and its principal point within 2 px of the centre; each
  camera's fovy is 2 atan(h / 2 fy). Renders use the command's image size (640 x 480 by
  default): render at the calibration's size where it differs (`primitives --width/--height`).
- Numbers may be written as text: YAML 1.1 (PyYAML) reads `1e-9` (an exponent without a dot)
  as a string, which is taken as the number it spells.
- `scenes --check` prints what was done to make each object beyond the file's words (a
  repair, meshes of one file joined, an inside-out mesh turned outward, several components,
  a decomposition that fell back to the hull: `ObjectReport.notes`).
- Mass: `mass`, or density times the shape's exact volume (a mesh's enclosed volume, a
  primitive's formula), spread over the collision parts by their volume.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import os
import re
from pathlib import Path

import mujoco
import numpy as np

from mjxgrasp.scene import layout as scenes
from mjxgrasp.scene import meshes, objects

_DEFAULT_FRICTION = (0.5, 0.005, 0.0001)
_DEFAULT_DENSITY = 1000.0  # kg/m^3
_PALETTE = ((0.16, 0.36, 0.72), (0.80, 0.12, 0.10), (0.12, 0.55, 0.28), (0.85, 0.68, 0.20),
            (0.55, 0.30, 0.65), (0.30, 0.70, 0.85), (0.86, 0.86, 0.83), (0.08, 0.08, 0.09))
_SHAPES = ("mesh", "urdf", "mjcf", "box", "cylinder", "sphere", "capsule")
_OBJECT_KEYS = (*_SHAPES, "name", "scale", "rotate", "mass", "density", "friction", "color",
                "colour", "texture", "pose", "max_parts", "repair")
_TOP_KEYS = ("description", "max_parts", "table", "objects", "placement", "rig")
_OVERLAP = 1e-4  # m, penetration of two objects' parts at their explicit poses that is an error
_REST_LIN, _REST_ANG = 0.005, 0.05  # m/s, rad/s: at rest below these
_SETTLE_MAX = 5.0  # s
_TABLE_MARGIN = 0.0  # a dropped object must rest with its origin over the drawn table
_CYLINDER_SIDES = 16


class _Where:
    """Error messages naming the file and the key: 'scene.yaml: objects[2].scale: ...'."""

    def __init__(self, file: str, path: str = ""):
        self.file, self.path = file, path

    def __call__(self, key) -> "_Where":
        sub = f"[{key}]" if isinstance(key, int) else (f".{key}" if self.path else str(key))
        return _Where(self.file, self.path + sub)

    def __str__(self) -> str:
        return f"{self.file}: {self.path}" if self.path else self.file

    def error(self, message: str) -> ValueError:
        return ValueError(f"{self}: {message}")


def _mapping(value, where: _Where, keys) -> dict:
    if not isinstance(value, dict):
        raise where.error(f"must be a mapping of {', '.join(keys)}")
    for k in value:
        if k not in keys:
            raise where(str(k)).error(f"unknown key; known: {', '.join(keys)}")
    return value


_NUMERIC = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*")


def _number(value, where: _Where, *, positive=False, minimum=None) -> float:
    if isinstance(value, str) and _NUMERIC.fullmatch(value):
        value = float(value)  # YAML 1.1 reads 1e-9 (no dot) as text
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise where.error(f"must be a number, got {value!r}")
    if positive and not value > 0:
        raise where.error(f"must be > 0, got {value!r}")
    if minimum is not None and value < minimum:
        raise where.error(f"must be >= {minimum}, got {value!r}")
    return float(value)


def _numbers(value, where: _Where, n, *, positive=False) -> tuple:
    sizes = (n,) if isinstance(n, int) else n
    if not isinstance(value, (list, tuple)) or len(value) not in sizes:
        want = n if isinstance(n, int) else " or ".join(map(str, n))
        raise where.error(f"must be a list of {want} numbers, got {value!r}")
    return tuple(_number(v, where, positive=positive) for v in value)


def _integer(value, where: _Where, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise where.error(f"must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _file(value, where: _Where, base: Path, suffixes=None) -> Path:
    if not isinstance(value, str) or not value:
        raise where.error(f"must be a file name, got {value!r}")
    p = Path(value)
    p = p if p.is_absolute() else base / p
    if p.is_dir():
        raise where.error(f"{value}: is a folder, not a file ({p})")
    if not p.is_file():
        raise FileNotFoundError(f"{where}: {value}: no such file (looked for {p})")
    if suffixes and p.suffix.lower() not in suffixes:
        raise where.error(f"{value}: the file type must be one of {', '.join(suffixes)}")
    return p


def _color(value, where: _Where) -> tuple:
    c = _numbers(value, where, (3, 4))
    if not all(0.0 <= x <= 1.0 for x in c):
        raise where.error(f"components must be in 0..1, got {list(value)}")
    return c if len(c) == 4 else (*c, 1.0)


_IMAGE_SUFFIXES = (".png",)


# ---------------------------------------------------------------- shapes of one object


def _rpy_matrix(rpy_deg) -> np.ndarray:
    from mjxgrasp.frames import rpy_to_matrix

    return rpy_to_matrix(np.radians(np.asarray(rpy_deg, float)))


def _transform_part(part, R: np.ndarray, s: float, t: np.ndarray):
    """A collision part (`meshes.MeshShape.parts`) mapped by x -> s R x + t."""
    kind = part[0]
    if kind == "mesh":
        return ("mesh", s * np.asarray(part[1], float) @ R.T + t)
    if kind == "sphere":
        return ("sphere", s * part[1], s * R @ np.asarray(part[2], float) + t)
    if kind == "capsule":
        return ("capsule", s * part[1], s * R @ np.asarray(part[2], float) + t,
                s * R @ np.asarray(part[3], float) + t)
    qr = np.zeros(4)
    mujoco.mju_mat2Quat(qr, R.ravel())
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, qr, np.asarray(part[3], float))
    return ("box", s * np.asarray(part[1], float), s * R @ np.asarray(part[2], float) + t, q)


def _pose(R, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _transform_shape(shape: meshes.MeshShape, R, s, t) -> meshes.MeshShape:
    verts = None if shape.vertices is None else s * np.asarray(shape.vertices) @ R.T + t
    return dataclasses.replace(shape, vertices=verts,
                               parts=tuple(_transform_part(p, R, s, t) for p in shape.parts))


def _primitive(kind: str, value, where: _Where):
    """(MeshShape, volume) of a primitive standing on z = 0, centred on the z axis."""
    if kind == "box":
        size = _numbers(value, where, 3, positive=True)
        half = np.array(size) / 2
        return (meshes.MeshShape(None, None, (("box", half, np.array([0, 0, half[2]]),
                                               np.array([1.0, 0, 0, 0])),)),
                float(np.prod(size)))
    keys = {"cylinder": ("radius", "height"), "sphere": ("radius",),
            "capsule": ("radius", "height")}[kind]
    if kind == "sphere" and not isinstance(value, dict):
        value = {"radius": value}
    d = _mapping(value, where, keys)
    for k in keys:
        if k not in d:
            raise where(k).error("missing")
    r = _number(d["radius"], where("radius"), positive=True)
    if kind == "sphere":
        return (meshes.MeshShape(None, None, (("sphere", r, np.array([0, 0, r])),)),
                4 / 3 * math.pi * r ** 3)
    h = _number(d["height"], where("height"), positive=True)
    if kind == "cylinder":
        pts = meshes.cylinder_points(r, h, _CYLINDER_SIDES)
        import scipy.spatial

        return meshes.MeshShape(None, None, (("mesh", pts),)), float(
            scipy.spatial.ConvexHull(pts).volume)
    if h < 2 * r:
        raise where("height").error(f"a capsule's height (end to end) must be >= 2 radius "
                                    f"= {2 * r:g}, got {h:g}")
    return (meshes.MeshShape(None, None, (("capsule", r, np.array([0, 0, r]),
                                           np.array([0, 0, h - r])),)),
            math.pi * r * r * (h - 2 * r) + 4 / 3 * math.pi * r ** 3)


def _mesh_shape(mesh, where: str, params: meshes.DecompositionParams):
    """(MeshShape, Decomposition) of a checked mesh in its final frame."""
    dec = meshes.decompose(mesh, params)
    shape = meshes.MeshShape(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64),
                             tuple(("mesh", p) for p in dec.parts))
    return shape, dec


def _resolve_uris(text: str, path: Path, where: _Where) -> str:
    """The URDF `text` with its `package://PKG/REST` and `file://` mesh URIs made file paths
    (MuJoCo reads neither): REST is looked up beside the URDF and in its parent folders (a
    package's urdf/ and meshes/ folders), then in `$ROS_PACKAGE_PATH`'s PKG folders; a URI
    found nowhere is an error naming it and where it was looked for."""
    def resolve(m):
        uri = m.group(2)
        if uri.startswith("file://"):
            return f'{m.group(1)}"{uri[len("file://"):]}"'
        pkg, _, rest = uri[len("package://"):].partition("/")
        roots = [path.parent.resolve(), *path.parent.resolve().parents[:3]]
        roots += [Path(p) / pkg for p in os.environ.get("ROS_PACKAGE_PATH", "").split(":") if p]
        for root in roots:
            if (root / rest).is_file():
                return f'{m.group(1)}"{(root / rest).resolve()}"'
        raise where.error(f"{path.name}: {uri}: no {rest} beside the file, in its parent "
                          "folders or in $ROS_PACKAGE_PATH")

    return re.sub(r'(filename\s*=\s*)"((?:package|file)://[^"]*)"', resolve, text)


def _model_file_shapes(path: Path, where: _Where):
    """Geometry of a URDF / MJCF file holding one rigid object: a list of (kind, data) with
    kind 'mesh' (a trimesh, collision), 'visual' (a trimesh drawn only) or a collision
    primitive part, every item in the file's body frame at its rest pose; and its mass (kg)."""
    import trimesh

    urdf_text = (_resolve_uris(path.read_text(), path, where) if path.suffix.lower() == ".urdf"
                 else None)
    try:
        if urdf_text is not None:
            # MuJoCo's URDF defaults drop the visual geoms and fuse a jointless root link
            # into the world: keep both, and find meshes beside the file
            folder = str(path.parent.resolve()).replace('"', "&quot;")
            text = re.sub(r"(<robot\b[^>]*>)", r'\1<mujoco><compiler discardvisual="false" '
                          rf'fusestatic="false" meshdir="{folder}"/></mujoco>',
                          urdf_text, count=1)
            spec = mujoco.MjSpec.from_string(text)
        else:
            spec = mujoco.MjSpec.from_file(str(path))
        model = spec.compile()
    except Exception as e:  # MuJoCo's own parse and compile errors
        raise where.error(f"{path.name}: MuJoCo cannot load it: {str(e).splitlines()[0]}") from None
    if model.nbody < 2:
        raise where.error(f"{path.name}: no body (an object file must hold one body)")
    jt = [int(t) for t in model.jnt_type]
    if any(t != mujoco.mjtJoint.mjJNT_FREE for t in jt) or len(jt) > 1:
        raise where.error(f"{path.name}: an articulated object ({model.njnt} joints); only one "
                          "rigid body (no joint or one free joint) is supported")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    items = []
    collide = (model.geom_contype | model.geom_conaffinity) != 0
    root_pos, root_mat = data.xpos[1].copy(), data.xmat[1].reshape(3, 3).copy()
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0:
            continue
        # the object's frame: its root body's
        pos = root_mat.T @ (data.geom_xpos[g] - root_pos)
        mat = root_mat.T @ data.geom_xmat[g].reshape(3, 3)
        t = int(model.geom_type[g])
        size = model.geom_size[g]
        gw = where(f"geom {model.geom(g).name or g}")
        T = _pose(mat, pos)
        if t == mujoco.mjtGeom.mjGEOM_MESH:
            mid = model.geom_dataid[g]
            v0, nv = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            f0, nf = model.mesh_faceadr[mid], model.mesh_facenum[mid]
            v = model.mesh_vert[v0:v0 + nv] @ mat.T + pos
            m = trimesh.Trimesh(v, model.mesh_face[f0:f0 + nf], process=True)
            items.append(("mesh" if collide[g] else "visual", m))
        elif not collide[g]:  # a drawn primitive: its surface
            make = {mujoco.mjtGeom.mjGEOM_BOX: lambda: trimesh.creation.box(2 * size),
                    mujoco.mjtGeom.mjGEOM_SPHERE: lambda: trimesh.creation.icosphere(
                        2, radius=size[0]),
                    mujoco.mjtGeom.mjGEOM_CAPSULE: lambda: trimesh.creation.capsule(
                        2 * size[1], size[0]),
                    mujoco.mjtGeom.mjGEOM_CYLINDER: lambda: trimesh.creation.cylinder(
                        size[0], 2 * size[1])}.get(t)
            if make is None:
                raise gw.error(f"{path.name}: geom type {mujoco.mjtGeom(t).name} is not "
                               "supported (mesh, box, sphere, capsule, cylinder)")
            m = make()
            m.apply_transform(T)
            items.append(("visual", m))
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, mat.ravel())
            items.append(("collide", ("box", size.copy(), pos, q)))
        elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
            items.append(("collide", ("sphere", float(size[0]), pos)))
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            ax = mat[:, 2] * size[1]
            items.append(("collide", ("capsule", float(size[0]), pos - ax, pos + ax)))
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            pts = meshes.cylinder_points(float(size[0]), 2 * float(size[1]), _CYLINDER_SIDES)
            pts[:, 2] -= size[1]
            items.append(("collide", ("mesh", pts @ mat.T + pos)))
        else:
            raise gw.error(f"{path.name}: geom type {mujoco.mjtGeom(t).name} is not supported "
                           "(mesh, box, sphere, capsule, cylinder)")
    if not any(k != "visual" for k, _ in items):
        raise where.error(f"{path.name}: no geom that collides")
    return items, float(model.body_subtreemass[1])


@dataclasses.dataclass(frozen=True)
class ObjectReport:
    """What `mjxgrasp scenes --check` prints about one object.

    Fields: name; source (file or primitive); size (3,) m (bounding box); mass kg; volume m^3;
    parts (collision parts); convex (True: no decomposition needed); cached (parts read from
    the cache); volume_kept (hull volume kept by the vertex cap, 1.0 where none was cut);
    placement ('drop' or 'x, y, yaw'); faces: triangles of its meshes (0 for a primitive);
    decompose_cpu_s: process CPU time of its decompositions [s] (CoACD is multi-threaded);
    repaired: what `repair: true` did to the mesh ('' nothing); body_from_file: (4, 4) the
    pose of the object's own frame in its body frame (`object_frame`), as nested tuples;
    notes: what else was done to make it (meshes joined, turned outward, components, a
    decomposition's fallback), one line each."""

    name: str
    source: str
    size: tuple
    mass: float
    volume: float
    parts: int
    convex: bool
    cached: bool
    volume_kept: float
    placement: str
    faces: int = 0
    decompose_cpu_s: float = 0.0
    repaired: str = ""
    body_from_file: tuple = ((1.0, 0, 0, 0), (0, 1.0, 0, 0), (0, 0, 1.0, 0), (0, 0, 0, 1.0))
    notes: tuple = ()


@dataclasses.dataclass(frozen=True)
class _Object:
    kind: objects.ObjectKind
    pose: tuple | None  # (x, y, yaw rad) or None: drop
    report: ObjectReport


def _object(d, where: _Where, base: Path, index: int, max_parts: int,
            table_half=scenes.TABLE_HALF) -> _Object:
    d = _mapping(d, where, _OBJECT_KEYS)
    shapes = [k for k in _SHAPES if k in d]
    if len(shapes) != 1:
        raise where.error(f"needs exactly one shape key of {', '.join(_SHAPES)}"
                          + (f", got {', '.join(shapes)}" if shapes else ""))
    shape_key = shapes[0]
    if "name" in d:
        name = d["name"]
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_-]+", name):
            raise where("name").error(f"must be letters, digits, _ or -, got {name!r}")
    elif shape_key in ("mesh", "urdf", "mjcf") and isinstance(d[shape_key], str):
        name = re.sub(r"[^A-Za-z0-9_-]", "_", Path(d[shape_key]).stem)
    else:
        name = f"{shape_key}{index}"
    scale = _number(d.get("scale", 1.0), where("scale"), positive=True)
    rpy = _numbers(d.get("rotate", [0, 0, 0]), where("rotate"), 3)
    if "mass" in d and "density" in d:
        raise where.error("give mass or density, not both")
    mass = _number(d["mass"], where("mass"), positive=True) if "mass" in d else None
    density = (_number(d["density"], where("density"), positive=True) if "density" in d
               else None)
    fr = d.get("friction", list(_DEFAULT_FRICTION))
    friction = ((_number(fr, where("friction"), positive=True), *_DEFAULT_FRICTION[1:])
                if not isinstance(fr, (list, tuple))
                else _numbers(fr, where("friction"), 3, positive=True))
    if "color" in d and "colour" in d:
        raise where.error("give color or colour, not both")
    ckey = "color" if "color" in d else "colour"
    if ckey in d and "texture" in d:
        raise where.error(f"give {ckey} or texture, not both")
    rgba = (_color(d[ckey], where(ckey)) if ckey in d
            else (*_PALETTE[index % len(_PALETTE)], 1.0))
    texture = (_file(d["texture"], where("texture"), base, _IMAGE_SUFFIXES)
               if "texture" in d else None)
    parts_cap = _integer(d.get("max_parts", max_parts), where("max_parts"), 1)
    params = meshes.DecompositionParams(max_parts=parts_cap)
    sw = where(shape_key)

    repair = d.get("repair", False)
    if not isinstance(repair, bool):
        raise where("repair").error(f"must be true or false, got {repair!r}")
    if repair and shape_key != "mesh":
        raise where("repair").error(f"repairs a mesh file, not a {shape_key}")
    decs, file_mass, repaired, notes = [], None, "", []
    if shape_key == "mesh":
        path = _file(d["mesh"], sw, base)
        mesh = meshes.load_mesh(path, str(sw), notes)
        if ckey not in d and "texture" not in d and mesh.metadata.get("file_rgba"):
            rgba = tuple(mesh.metadata["file_rgba"])
        if repair:
            mesh, repaired = meshes.repair_mesh(mesh, f"{sw}: {d['mesh']}")
        mesh = meshes.check_mesh(mesh, f"{sw}: {d['mesh']}", notes)
        meshes.check_size(mesh.extents * scale, str(where), scale)
        mesh = meshes.frame_mesh(mesh, scale, rpy)
        body_from_file = mesh.metadata["body_from_file"]
        shape, dec = _mesh_shape(mesh, str(sw), params)
        shape_list, volume, decs = [shape], float(mesh.volume), [dec]
        source = d["mesh"]
    elif shape_key in ("urdf", "mjcf"):
        suffixes = (".urdf",) if shape_key == "urdf" else (".xml", ".mjcf")
        path = _file(d[shape_key], sw, base, suffixes)
        items, file_mass = _model_file_shapes(path, sw)
        R = _rpy_matrix(rpy)
        shape_list, volume = [], 0.0
        visuals = [item for kind, item in items if kind == "visual"]
        prim_parts = []
        for kind, item in items:
            if kind == "mesh":
                m = meshes.check_mesh(item, f"{sw}: {d[shape_key]}: a collision mesh", notes)
                m = m.copy()
                m.apply_scale(scale)
                m.apply_transform(_pose(R, np.zeros(3)))
                volume += float(m.volume)
                # visual: the file's visual geoms if it has any, else this mesh
                sh, dec = _mesh_shape(m, str(sw), params)
                decs.append(dec)
                shape_list.append(sh if not visuals else meshes.MeshShape(None, None, sh.parts))
            elif kind == "collide":
                p = _transform_part(item, R, scale, np.zeros(3))
                prim_parts.append(p)
                volume += meshes._part_volume(p)
        if prim_parts:
            shape_list.append(meshes.MeshShape(None, None, tuple(prim_parts)))
        for v in visuals:
            v = v.copy()
            v.apply_scale(scale)
            v.apply_transform(_pose(R, np.zeros(3)))
            shape_list.append(meshes.MeshShape(np.asarray(v.vertices), np.asarray(v.faces), ()))
        if visuals:  # the collision shapes of a file with visual geoms are not drawn
            shape_list = [s if s.vertices is not None else
                          dataclasses.replace(s, hidden=True) for s in shape_list]
        lo, hi = meshes.shape_extent(shape_list)
        meshes.check_size(hi - lo, str(where), scale)
        t = meshes.footprint_offset(lo, hi)
        shape_list = [_transform_shape(s, np.eye(3), 1.0, t) for s in shape_list]
        body_from_file = _pose(R, t)
        source = d[shape_key]
    else:
        shape, volume = _primitive(shape_key, d[shape_key], sw)
        R = _rpy_matrix(rpy)
        shape = _transform_shape(shape, R, scale, np.zeros(3))
        volume *= scale ** 3
        lo, hi = meshes.shape_extent([shape])
        meshes.check_size(hi - lo, str(where), scale)
        t = meshes.footprint_offset(lo, hi)
        shape = _transform_shape(shape, np.eye(3), 1.0, t)
        body_from_file = _pose(R, t)
        shape_list = [shape]
        source = f"{shape_key} {d[shape_key]}"

    if mass is None:
        mass = (density * volume if density is not None
                else file_mass if file_mass is not None and file_mass > 0
                else _DEFAULT_DENSITY * volume)
    material = None
    if texture is not None:
        material = f"tex_{name}"
        rgba = (1.0, 1.0, 1.0, 1.0)
    kind = meshes.mesh_kind(name, shape_list, mass=mass, friction=friction, rgba=rgba,
                            material=material, description=f"{name} ({source})")
    if texture is not None:
        kind = _textured(kind, material, texture)
    lo, hi = meshes.shape_extent(shape_list)
    n_parts = sum(len(s.parts) for s in shape_list)
    kept = min((dec.volume_kept for dec in decs), default=1.0)
    thin = meshes.thin_parts(shape_list)
    if thin:
        notes.append(f"{thin} collision part{'s' if thin > 1 else ''} thinner than "
                     f"{1000 * meshes.MIN_PART_WIDTH:g} mm thickened to it (the drawn mesh is "
                     f"unchanged)")
    pose_val = d.get("pose", "drop")
    if pose_val == "drop":
        pose, ptxt = None, "drop"
    else:
        pw = where("pose")
        if isinstance(pose_val, dict):
            pd = _mapping(pose_val, pw, ("x", "y", "yaw"))
            for k in ("x", "y"):
                if k not in pd:
                    raise pw(k).error("missing")
            vals = (pd["x"], pd["y"], pd.get("yaw", 0.0))
            pose = tuple(_number(v, pw(k)) for v, k in zip(vals, ("x", "y", "yaw")))
        elif isinstance(pose_val, (list, tuple)):
            pose = _numbers(pose_val, pw, (2, 3))
            pose = pose if len(pose) == 3 else (*pose, 0.0)
        else:
            raise pw.error(f"must be [x, y, yaw], {{x, y, yaw}} or drop, got {pose_val!r}")
        ptxt = f"x {pose[0]:+.3f} y {pose[1]:+.3f} yaw {pose[2]:+.0f} deg"
        pose = (pose[0], pose[1], math.radians(pose[2]))
        _on_table(pose, lo, hi, table_half, pw)
    report = ObjectReport(name, str(source), tuple(float(x) for x in hi - lo), float(mass),
                          float(volume), n_parts, all(dec.convex for dec in decs),
                          bool(decs) and all(dec.from_cache for dec in decs), float(kept), ptxt,
                          faces=sum(len(sh.faces) for sh in shape_list if sh.faces is not None),
                          decompose_cpu_s=sum(dec.seconds for dec in decs), repaired=repaired,
                          body_from_file=tuple(map(tuple, np.asarray(body_from_file, float))),
                          notes=tuple(notes) + tuple(dict.fromkeys(dec.note for dec in decs
                                                                   if dec.note)))
    return _Object(kind, pose, report)


def _on_table(pose, lo, hi, table_half, where: _Where) -> None:
    """Refuse an explicit pose whose footprint (the object's xy bounding box turned by its
    yaw) is not wholly on the drawn table top (the table collides as an infinite plane, so
    nothing else would stop an object standing beside it in the air)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[a, b] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])])
    xy = corners @ np.array([[c, s], [-s, c]]) + [x, y]
    reach = np.abs(xy).max(0)
    if np.any(reach > np.asarray(table_half) + 1e-9):
        raise where.error(f"x {x:g}, y {y:g}: the object ({100 * (hi[0] - lo[0]):.1f} x "
                          f"{100 * (hi[1] - lo[1]):.1f} cm) reaches |x| {reach[0]:.3g}, |y| "
                          f"{reach[1]:.3g} m, off the table top ({2 * table_half[0]:g} x "
                          f"{2 * table_half[1]:g} m, centred on the origin: |x| <= "
                          f"{table_half[0]:g}, |y| <= {table_half[1]:g}; `table.size` "
                          "makes it larger)")


def _textured(kind: objects.ObjectKind, material: str, image: Path) -> objects.ObjectKind:
    """`kind` whose build first adds the cube-texture material `material` from `image`."""
    build = kind.build

    def with_texture(b) -> None:
        if not any(m.name == material for m in b.spec.materials):
            tex = b.spec.add_texture()
            tex.name = material
            tex.type = mujoco.mjtTexture.mjTEXTURE_CUBE
            tex.file = os.fspath(image.resolve())
            mat = b.spec.add_material()
            mat.name = material
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = material
        build(b)

    return objects.ObjectKind(kind.info, with_texture)


# ---------------------------------------------------------------- the rig


def _opencv_yaml(path: Path, where: _Where) -> dict:
    """An OpenCV FileStorage YAML file as a dict of numpy arrays and numbers, without cv2 (the
    simulator must not import OpenCV)."""
    import yaml

    text = path.read_text()
    text = re.sub(r"^%YAML[: ]1\.\d+\s*\n", "", text)

    class Loader(yaml.SafeLoader):
        pass

    def matrix(loader, node):
        m = loader.construct_mapping(node, deep=True)
        return np.asarray(m["data"], float).reshape(int(m["rows"]), int(m["cols"]))

    Loader.add_constructor("tag:yaml.org,2002:opencv-matrix", matrix)
    Loader.add_constructor("!opencv-matrix", matrix)
    try:
        d = yaml.load(text, Loader=Loader)
    except (yaml.YAMLError, KeyError, ValueError, TypeError) as e:
        raise where.error(f"{path.name}: not an OpenCV YAML calibration ({e})") from None
    if not isinstance(d, dict):
        raise where.error(f"{path.name}: not an OpenCV YAML calibration")
    return d


def _calibrated_cameras(path: Path, where: _Where, table_height: float) -> dict:
    """{'left': (pos, quat, fovy), 'right': ...} of a calibrated rig (module docstring)."""
    from mjxgrasp.rig import StereoRig

    d = _opencv_yaml(path, where)
    get = lambda *names: next((d[n] for n in names if n in d), None)  # noqa: E731
    missing = [n for n, v in (("K1", get("K1", "M1")), ("K2", get("K2", "M2")), ("R", get("R")),
                              ("T", get("T")), ("T_world_left", get("T_world_left")))
               if v is None]
    if missing:
        raise where.error(f"{path.name}: missing {', '.join(missing)}"
                          + (" (the left camera's pose in the world, 4x4)"
                             if "T_world_left" in missing else ""))
    try:
        w, h = int(d.get("image_width", 0)), int(d.get("image_height", 0))
        if not (w and h) and "image_size" in d:
            w, h = (int(v) for v in np.ravel(d["image_size"])[:2])
        rig = StereoRig(K1=get("K1", "M1"), D1=get("D1") if get("D1") is not None else [],
                        K2=get("K2", "M2"), D2=get("D2") if get("D2") is not None else [],
                        R=get("R"), T=np.ravel(get("T")), image_size=(w, h),
                        T_world_left=get("T_world_left"))
    except ValueError as e:
        raise where.error(f"{path.name}: {e}") from None
    for name, D in (("D1", rig.D1), ("D2", rig.D2)):
        if np.any(np.abs(D) > 1e-9):
            raise where.error(f"{path.name}: {name} is not zero: the simulator renders "
                              "undistorted images (give the calibration of rectified or "
                              "undistorted images)")
    fovy = []
    for name, K in (("K1", rig.K1), ("K2", rig.K2)):
        if abs(K[0, 0] - K[1, 1]) > 1e-3 * K[1, 1] or abs(K[0, 1]) > 1e-9:
            raise where.error(f"{path.name}: {name} has fx != fy (or skew): MuJoCo's cameras "
                              "have square pixels")
        c = np.array([(w - 1) / 2, (h - 1) / 2])
        if np.max(np.abs(K[:2, 2] - c)) > 2.0:
            raise where.error(f"{path.name}: {name}'s principal point {K[:2, 2].round(1)} is more "
                              f"than 2 px from the image centre {c}: MuJoCo's cameras are "
                              "centred")
        fovy.append(math.degrees(2 * math.atan(0.5 * h / K[1, 1])))
    Twl = rig.T_world_left
    Rwl = Twl[:3, :3]
    if not np.allclose(Rwl @ Rwl.T, np.eye(3), atol=1e-5) or np.linalg.det(Rwl) < 0:
        raise where.error(f"{path.name}: T_world_left's rotation is not a rotation matrix")
    flip = np.diag([1.0, -1.0, -1.0])  # OpenCV camera frame -> MuJoCo camera frame
    down = np.array([0.0, 0.0, table_height])
    poses = {}
    for cam, Rw, tw, fy in (("left", Rwl, Twl[:3, 3], fovy[0]),
                            ("right", Rwl @ rig.R.T, Twl[:3, 3] - Rwl @ rig.R.T @ rig.T,
                             fovy[1])):
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, (Rw @ flip).ravel())
        poses[cam] = (tuple(tw - down), tuple(q), fy)
    return poses


def _rig(d, where: _Where, base: Path, table_height: float):
    """(RigDesign, cameras or None) of the `rig` key."""
    if d is None:
        return scenes.STEREO, None
    d = _mapping(d, where, ("design", "calibration"))
    if len(d) != 1:
        raise where.error("give one of design or calibration")
    if "calibration" in d:
        path = _file(d["calibration"], where("calibration"), base, (".yaml", ".yml", ".xml"))
        return scenes.STEREO, _calibrated_cameras(path, where("calibration"), table_height)
    fields = ("baseline", "fovy", "distance", "elevation", "azimuth")
    dd = _mapping(d["design"] or {}, where("design"), fields)
    kw = {}
    for k, v in dd.items():
        kw[k] = _number(v, where("design")(k), positive=k in ("baseline", "fovy", "distance"))
    if "fovy" in kw and not kw["fovy"] < 180:
        raise where("design")("fovy").error("must be < 180 deg")
    return dataclasses.replace(scenes.STEREO, **kw), None


# ---------------------------------------------------------------- the file


@dataclasses.dataclass(frozen=True, eq=False)
class SceneFile:
    """A validated scene file.

    Fields:
      path: the file; name: its stem (the scene's name in results); digest: SHA-256 of its
      text; description; objects: (kind, pose or None for drop) per object, in file order;
      reports: one `ObjectReport` per object; table: `scenes.TableStyle`; rig: the design
      (`scenes.RigDesign`); cameras: fixed camera poses of a calibrated rig, or None;
      drop: (seed, region (2,), centre (2,), height) of the dropped objects.
    """

    path: str
    name: str
    digest: str
    description: str
    objects: tuple
    reports: tuple
    table: scenes.TableStyle
    rig: scenes.RigDesign
    cameras: dict | None
    drop: tuple


def load(path, *, max_parts: int | None = None) -> SceneFile:
    """Read and validate a scene file (module docstring: the schema); decompose its concave
    meshes (cached). `max_parts` overrides the file's cap of convex parts per object.

    Raises:
      ValueError / FileNotFoundError: one line naming the file, the key and the problem.
    """
    p = Path(path)
    label = os.fspath(path)
    if not p.is_file():
        raise FileNotFoundError(f"{label}: no such scene file")
    text = p.read_bytes()
    return _load(str(p.resolve()), label, hashlib.sha256(text).hexdigest(), max_parts)


@functools.lru_cache(maxsize=16)
def _load(resolved: str, label: str, digest: str, max_parts: int | None) -> SceneFile:
    import yaml

    p = Path(resolved)
    where = _Where(label)
    try:
        d = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise where.error(f"not valid YAML{at}: {getattr(e, 'problem', None) or e}") from None
    if d is None:
        raise where.error("the file is empty")
    d = _mapping(d, where, _TOP_KEYS)
    base = p.parent
    if max_parts is not None:
        cap = _integer(max_parts, _Where(label, "max_parts (argument)"), 1)
    else:
        cap = _integer(d.get("max_parts", meshes.MAX_PARTS), where("max_parts"), 1)
    description = d.get("description", f"scene file {p.name}")
    if not isinstance(description, str):
        raise where("description").error("must be text")

    tw = where("table")
    t = _mapping(d.get("table") or {}, tw, ("size", "height", "color", "colour", "texture"))
    size = _numbers(t.get("size", [2 * h for h in scenes.TABLE_HALF]), tw("size"), 2,
                    positive=True)
    height = _number(t.get("height", 0.0), tw("height"))
    if len([k for k in ("color", "colour", "texture") if k in t]) > 1:
        raise tw.error("give one of color or texture")
    ck = "color" if "color" in t else "colour"
    table = scenes.TableStyle(
        half=(size[0] / 2, size[1] / 2),
        rgba=_color(t[ck], tw(ck)) if ck in t else objects.TABLE_RGBA,
        texture=os.fspath(_file(t["texture"], tw("texture"), base, _IMAGE_SUFFIXES))
        if "texture" in t else "",
        height=height)

    pw = where("placement")
    pl = _mapping(d.get("placement") or {}, pw, ("seed", "region", "centre", "height"))
    drop = (_integer(pl.get("seed", 0), pw("seed"), 0),
            _numbers(pl.get("region", [0.4, 0.3]), pw("region"), 2, positive=True),
            _numbers(pl.get("centre", [0.0, 0.0]), pw("centre"), 2),
            _number(pl.get("height", 0.02), pw("height"), minimum=0.0))
    rig, cameras = _rig(d.get("rig"), where("rig"), base, height)

    ow = where("objects")
    objs = d.get("objects")
    if not isinstance(objs, list) or not objs:
        raise ow.error("missing: a list of at least one object")
    built = [_object(o, ow(i), base, i, cap, table.half) for i, o in enumerate(objs)]
    seen = {}
    for i, b in enumerate(built):
        n = b.report.name
        if n in seen:
            raise ow(i)("name").error(f"{n!r} is also the name of objects[{seen[n]}]")
        seen[n] = i
    return SceneFile(path=label, name=p.stem, digest=digest, description=description,
                     objects=tuple((b.kind, b.pose) for b in built),
                     reports=tuple(b.report for b in built), table=table, rig=rig,
                     cameras=cameras, drop=drop)


def layout(path, *, seed: int = 0, max_parts: int | None = None) -> scenes.Scene:
    """The `scenes.Scene` of a scene file at `seed` (module docstring: placement)."""
    sf = load(path, max_parts=max_parts)
    return _layout(sf, int(seed))


@functools.lru_cache(maxsize=32)
def _layout(sf: SceneFile, seed: int) -> scenes.Scene:
    where = _Where(sf.path)
    placed = [scenes.Placement(k, k.info.kind, (pose[0], pose[1]), pose[2])
              for k, pose in sf.objects if pose is not None]
    base = scenes.Scene(sf.name, tuple(placed), sf.rig.distance, sf.description,
                        table=sf.table, rig=sf.rig, cameras=sf.cameras, source=sf.path,
                        digest=sf.digest)
    _check_overlap(base, where, "at their poses")
    moved = scenes.jitter(base, seed)
    if seed:
        _check_overlap(moved, where, f"at seed {seed} (re-placed by +-5 mm)")
    by_name = {p.name: p for p in moved.placements}
    dropped = [k for k, pose in sf.objects if pose is None]
    if dropped:
        by_name.update({p.name: p for p in _drop(sf, dropped, list(moved.placements), seed,
                                                 where)})
    order = tuple(by_name[k.info.kind] for k, _ in sf.objects)
    # the cameras stay aimed at the seed-0 scene (as `scenes.jitter`'s)
    aim = _layout(sf, 0).placements if seed else ()
    return dataclasses.replace(base, placements=order, aim=aim)


def _compiled(scene: scenes.Scene) -> mujoco.MjModel:
    return scenes.build_layout(scene).compile()


def _check_overlap(scene: scenes.Scene, where: _Where, when: str) -> None:
    if len(scene.placements) < 2:
        return
    m = _compiled(scene)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ids, names = objects.object_bodies(m)
    body = {b: n for b, n in zip(ids, names)}
    for c in d.contact[: d.ncon]:
        b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
        if b1 in body and b2 in body and b1 != b2 and c.dist < -_OVERLAP:
            raise where.error(f"objects {body[b1]!r} and {body[b2]!r} overlap {when} "
                              f"({-1000 * c.dist:.1f} mm deep): move them apart")


# The drop of a scene file settles under these MuJoCo options: the physics' defaults
# (`mjxgrasp.sim.model.configure(spec, SimConfig())`, tests/scene/test_scenefile.py holds them
# equal), written here so that the world description imports no simulator.
_SETTLE_DT = 0.004  # s
_SETTLE_ITERATIONS = 6
_SETTLE_IMPRATIO = 1.0
_SETTLE_MAX_CONTACT_POINTS = 48


def _settle_options(spec: mujoco.MjSpec) -> None:
    """The physics options of the drop simulation on `spec` (in place)."""
    o = spec.option
    o.timestep = _SETTLE_DT
    o.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    o.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    o.impratio = _SETTLE_IMPRATIO
    o.solver = mujoco.mjtSolver.mjSOL_NEWTON
    o.iterations = _SETTLE_ITERATIONS
    o.ls_iterations = _SETTLE_ITERATIONS
    for g in spec.geoms:
        g.solref = [2 * _SETTLE_DT, 1.0]
    for j in spec.joints:
        j.solref_limit = [2 * _SETTLE_DT, 1.0]
    spec.add_numeric(name="max_contact_points", data=[float(_SETTLE_MAX_CONTACT_POINTS)])


def _drop(sf: SceneFile, kinds, placed, seed: int, where: _Where) -> list:
    """Placements of the dropped `kinds` at rest (module docstring)."""
    dseed, region, centre, height = sf.drop
    rng = np.random.default_rng([dseed, seed])
    half, centre = np.array(region) / 2, np.array(centre)
    obstacles = [scenes._rects(p.kind, np.array([p.xy]), np.array([p.yaw])) for p in placed]
    obstacles = [(c[0], a[0], h) for c, a, h in obstacles]
    order = sorted(range(len(kinds)), key=lambda i: -kinds[i].info.footprint)
    spots = {}
    for i in order:
        k = kinds[i]
        r = k.info.footprint
        if np.any(r > half):
            raise where("placement")("region").error(
                f"{k.info.kind!r} ({2 * r:.3f} m across) does not fit in the drop region "
                f"{region[0]:g} x {region[1]:g} m")
        xy = centre + rng.uniform(-(half - r), half - r, size=(scenes._CLUTTER_TRIES, 2))
        yaw = rng.uniform(-math.pi, math.pi, size=scenes._CLUTTER_TRIES)
        rect = scenes._rects(k, xy, yaw)
        ok = np.ones(len(xy), bool)
        for c2, a2, h2 in obstacles:
            ok &= scenes._separated(*rect, np.broadcast_to(c2, rect[0].shape),
                                    np.broadcast_to(a2, rect[1].shape), h2)
        if not ok.any():
            raise where("placement")("region").error(
                f"no room for {k.info.kind!r} in the drop region {region[0]:g} x {region[1]:g} m "
                "(enlarge it or place some objects explicitly)")
        j = int(np.argmax(ok))
        spots[i] = (xy[j], yaw[j])
        obstacles.append((rect[0][j], rect[1][j], rect[2]))
    falling = []
    for i, k in enumerate(kinds):
        (x, y), yaw = spots[i]
        q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        falling.append(scenes.Placement(k, k.info.kind, (float(x), float(y)), float(yaw),
                                        pose=(float(x), float(y), height + 0.001, *q)))
    scene = scenes.Scene(sf.name, tuple(placed) + tuple(falling), sf.rig.distance, "",
                         table=sf.table)
    spec = scenes.build_layout(scene)
    _settle_options(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ids, names = objects.object_bodies(m)
    dof = np.concatenate([np.arange(m.jnt_dofadr[m.body_jntadr[b]],
                                    m.jnt_dofadr[m.body_jntadr[b]] + 6) for b in ids])
    check = max(1, int(round(0.05 / m.opt.timestep)))
    rest = False
    for step in range(int(round(_SETTLE_MAX / m.opt.timestep))):
        mujoco.mj_step(m, d)
        if step % check == check - 1 and step * m.opt.timestep > 0.2:
            v = d.qvel[dof].reshape(-1, 6)
            if np.abs(v[:, :3]).max() < _REST_LIN and np.abs(v[:, 3:]).max() < _REST_ANG:
                rest = True
                break
    if not np.all(np.isfinite(d.qpos)):
        raise where("placement").error("the drop simulation diverged")
    out = []
    for k in kinds:
        b = ids[names.index(k.info.kind)]
        pos, quat = d.xpos[b].copy(), d.xquat[b].copy()
        if not rest or pos[2] < -0.01 or np.any(np.abs(pos[:2]) > np.array(sf.table.half)):
            what = ("did not come to rest within %g s" % _SETTLE_MAX if not rest
                    else "fell off the table")
            raise where.error(f"dropped object {k.info.kind!r} {what} (give it an explicit "
                              "pose, or make it stable)")
        yaw = math.atan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]),
                         1 - 2 * (quat[2] ** 2 + quat[3] ** 2))
        out.append(scenes.Placement(k, k.info.kind, (float(pos[0]), float(pos[1])), yaw,
                                    pose=(*map(float, pos), *map(float, quat))))
    return out
