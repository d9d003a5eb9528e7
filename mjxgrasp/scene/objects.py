"""Object library: household objects of the two papers, built in code as MjSpec bodies.

Every object is one body `obj_<name>` with one freejoint, its origin at the centre of its
footprint on the table (z = 0 of the body is the table contact plane when it rests upright),
and geoms named `obj_<name>/<part>`. Sizes are real sizes in metres, masses in kg.

Choices made where the papers are silent (they give no object models):
- MJX (JAX backend) has no cylinder-box collider, and the gripper's fingers and pads are boxes
  and capsules, so no object uses a cylinder. Round things are rings of thin boxes (hollow cup,
  tape roll, plate rim), small convex polygonal prisms built as meshes (<= 32 vertices: cup
  bottom, bottle, tea canister), capsules (cup handle, bottle neck) and boxes.
- The cup is hollow: a 16-tile wall 4 mm thick on a 16-gon floor 6 mm thick, so that a pinch
  on the rim (EGA1/3) and an opening inside the cup (EGA2) can both work. The wall starts
  1 mm above the table: the bottom alone carries the cup at rest (fewer live contacts).
- Plates (`PlateDesign`) are a flat 16-gon floor that alone rests on the table and a rim of
  16 flat tiles sloping up and out from it, with air under the rim. ERG's plate is `plate`,
  an 8 cm saucer (`PLATE`, the reason is written there); the 25 cm `dinner_plate` is kept to
  show the gripper's limit. A design outside the catalog (a candidate plate) is an
  `ObjectKind` (`plate_kind`), accepted wherever a kind name is.
- Masses are set exactly: each part gets `mass = M * rho_i V_i / sum(rho_j V_j)` with the
  volumes computed here analytically and `rho_i` a relative material density (steel blade vs
  plastic handle, liquid-filled bottle body vs empty neck); MuJoCo then computes the inertia
  from the geoms.
- Friction is per object (sliding, torsional, rolling); condim 3 and margin 0 on every geom.
  Contact softness (solref/solimp) is left to the assembly code that adds the gripper.
- Collision bits (`contype`/`conaffinity`): the table is `CT_TABLE`, objects are `CT_OBJECT`,
  the gripper is expected to be `CT_GRIPPER` with conaffinity `CT_OBJECT` (plus `CT_TABLE` if
  it should hit the table). With `table_contacts="base"` only the parts that touch the table
  when the object rests upright collide with it (cheaper; a toppled object may sink partly
  into the table); the default `"all"` lets every part collide with the table. With
  `object_contacts=False` objects do not collide with each other (in clutter, two hollow
  16-tile objects alone give 256 box-box pairs: the main MJX cost of cluttered scenes).
- Geom groups: object geoms that collide and render are in `GROUP_OBJECT` (1); where a shape
  is drawn by a visual-only mesh (contype = conaffinity = 0, no mass, also `GROUP_OBJECT`),
  the boxes that collide in its place are in `GROUP_COLLISION` (3), which MuJoCo does not
  render by default. Renders, depth and segmentation therefore show every object fully and
  every rendered geom belongs to its object's body. This keeps the number of distinct
  meshes that collide small: the cup, plate, knife, box, puncher, tape and magnifier have
  none; the bottle and the canister have one each (MJX compiles a convex collider per
  distinct mesh and geom type pair).
- Objects of scene files (your own meshes and primitives) are built by `meshes.mesh_kind`
  with the same conventions: the mesh as given is a visual-only geom, its convex parts
  (CoACD) collide in `GROUP_COLLISION`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import mujoco
import numpy as np
import scipy.spatial

CT_TABLE = 1  # contype bit of the table plane
CT_OBJECT = 2  # contype bit of every object geom
CT_GRIPPER = 4  # reserved for the gripper (execution stage)

GROUP_TABLE = 0  # geom group of the table plane
GROUP_OBJECT = 1  # geom group of object geoms (collision and visual)
GROUP_VISUAL = 2  # geom group of visual-only scene helpers (contype = conaffinity = 0)
GROUP_COLLISION = 3  # collision-only helpers under a visual-only mesh (not rendered by default)

_MAX_MESH_VERTS = 32  # MJX convex colliders cost grows with vertex count

OBJECT_PREFIX = "obj_"  # every object body is named OBJECT_PREFIX + its name


def body_name(name: str) -> str:
    """The body name of object `name` ('cup' -> 'obj_cup')."""
    return OBJECT_PREFIX + name


def object_label(body: str) -> str | None:
    """The object name of a body name ('obj_cup' -> 'cup'), None for a body that is no object."""
    return body[len(OBJECT_PREFIX):] if body.startswith(OBJECT_PREFIX) else None


def object_bodies(model: mujoco.MjModel) -> tuple[list[int], list[str]]:
    """Body ids and object names of the objects (bodies `obj_<name>`), in body order."""
    ids, names = [], []
    for i in range(model.nbody):
        label = object_label(model.body(i).name)
        if label:
            ids.append(i)
            names.append(label)
    return ids, names


@dataclasses.dataclass(frozen=True)
class ObjectInfo:
    """What a scene needs to know about one object kind.

    Fields:
      kind: catalog key ('cup', 'plate', ...).
      mass: total mass in kg.
      height: m, top of the object above the table when resting upright.
      footprint: m, radius of the object's bounding circle on the table (about the body
        origin), used for non-overlapping placement.
      friction: (3,) sliding, torsional, rolling friction of every geom of the object.
      description: one line.
    """

    kind: str
    mass: float
    height: float
    footprint: float
    friction: tuple[float, float, float]
    description: str


@dataclasses.dataclass
class _Part:
    geom: object  # mujoco.MjsGeom
    volume: float  # m^3
    rho: float  # relative density


class _Builder:
    """Adds parts to one object body and assigns masses at the end."""

    def __init__(self, spec: mujoco.MjSpec, body, name: str, friction, table_contacts: str,
                 object_contacts: bool):
        if table_contacts not in ("all", "base"):
            raise ValueError(f"table_contacts must be 'all' or 'base', got {table_contacts!r}")
        self.object_contacts = bool(object_contacts)
        self.spec, self.body, self.name = spec, body, name
        self.friction = tuple(float(f) for f in friction)
        self.table_contacts = table_contacts
        self.parts: list[_Part] = []

    def _geom(self, part: str, gtype, rgba, material, base: bool, rho: float, volume: float, **kw):
        g = self.body.add_geom()
        g.name = f"{self.name}/{part}"
        g.type = gtype
        for k, v in kw.items():
            setattr(g, k, v)
        g.friction = self.friction
        g.condim = 3
        g.margin = 0.0
        g.group = GROUP_OBJECT
        g.contype = CT_OBJECT
        touches_table = base or self.table_contacts == "all"
        g.conaffinity = (CT_GRIPPER | (CT_TABLE if touches_table else 0)
                         | (CT_OBJECT if self.object_contacts else 0))
        if rgba is not None:
            g.rgba = rgba
        if material is not None:
            g.material = material
        self.parts.append(_Part(g, volume, rho))
        return g

    def box(self, part, half, pos, yaw=0.0, pitch=0.0, rgba=None, material=None, base=False, rho=1.0):
        """A box of half sizes `half` (3,), centre `pos` (3,), rotated Rz(yaw) @ Ry(pitch)."""
        half = np.asarray(half, float)
        return self._geom(
            part, mujoco.mjtGeom.mjGEOM_BOX, rgba, material, base, rho, 8.0 * float(np.prod(half)),
            size=half, pos=np.asarray(pos, float), quat=_quat_zy(yaw, pitch),
        )

    def capsule(self, part, p0, p1, radius, rgba=None, material=None, base=False, rho=1.0):
        """A capsule of `radius` between the segment ends `p0`, `p1` (3,)."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        length = float(np.linalg.norm(p1 - p0))
        vol = math.pi * radius**2 * length + 4.0 / 3.0 * math.pi * radius**3
        return self._geom(
            part, mujoco.mjtGeom.mjGEOM_CAPSULE, rgba, material, base, rho, vol,
            fromto=np.concatenate([p0, p1]), size=[radius, 0, 0],
        )

    def mesh(self, part, rings, rgba=None, material=None, base=False, rho=1.0, visual=False):
        """A convex mesh through horizontal polygon `rings`: a list of ((n_i, 2) convex outline
        in the body xy plane, z). `visual=True`: rendered only (no collision, no mass)."""
        pts = np.concatenate([np.column_stack([np.asarray(o, float), np.full(len(o), z)])
                              for o, z in rings])
        if len(pts) > _MAX_MESH_VERTS and not visual:
            raise ValueError(f"{self.name}/{part}: {len(pts)} mesh vertices > {_MAX_MESH_VERTS}")
        mesh = self.spec.add_mesh()
        mesh.name = f"{self.name}/{part}"
        mesh.uservert = pts.ravel().tolist()
        g = self._geom(
            part, mujoco.mjtGeom.mjGEOM_MESH, rgba, material, base, 0.0 if visual else rho,
            float(scipy.spatial.ConvexHull(pts).volume), meshname=mesh.name,
        )
        if visual:
            g.contype = g.conaffinity = 0
        return g

    def sphere(self, part, radius, pos, rgba=None, material=None, base=False, rho=1.0):
        """A sphere of `radius` centred at `pos` (3,)."""
        return self._geom(
            part, mujoco.mjtGeom.mjGEOM_SPHERE, rgba, material, base, rho,
            4.0 / 3.0 * math.pi * radius**3, size=[radius, 0, 0], pos=np.asarray(pos, float),
        )

    def hull(self, part, points, rgba=None, material=None, base=False, rho=1.0, volume=None):
        """A convex mesh: the hull of `points` (n, 3), n <= `_MAX_MESH_VERTS` (a convex part
        of a decomposed mesh object, `meshes.mesh_kind`)."""
        pts = np.asarray(points, float)
        if len(pts) > _MAX_MESH_VERTS:
            raise ValueError(f"{self.name}/{part}: {len(pts)} mesh vertices > {_MAX_MESH_VERTS}")
        mesh = self.spec.add_mesh()
        mesh.name = f"{self.name}/{part}"
        mesh.uservert = pts.ravel().tolist()
        vol = float(scipy.spatial.ConvexHull(pts).volume) if volume is None else float(volume)
        return self._geom(part, mujoco.mjtGeom.mjGEOM_MESH, rgba, material, base, rho, vol,
                          meshname=mesh.name)

    def surface(self, part, vertices, faces, rgba=None, material=None):
        """A visual-only triangle mesh (any shape, any vertex count; no collision, no mass):
        what the cameras see of a mesh object whose convex parts collide."""
        mesh = self.spec.add_mesh()
        mesh.name = f"{self.name}/{part}"
        mesh.uservert = np.asarray(vertices, float).ravel().tolist()
        mesh.userface = np.asarray(faces, np.int32).ravel().tolist()
        g = self._geom(part, mujoco.mjtGeom.mjGEOM_MESH, rgba, material, False, 0.0, 0.0,
                       meshname=mesh.name)
        g.contype = g.conaffinity = 0
        return g

    def prism(self, part, outline, z0, z1, scale_top=1.0, **kw):
        """A convex prism (or frustum) mesh: `outline` (n, 2) extruded from z0 to z1, the top
        outline scaled by `scale_top` about the origin."""
        outline = np.asarray(outline, float)
        return self.mesh(part, [(outline, z0), (outline * scale_top, z1)], **kw)

    def finish(self, mass: float):
        """Distribute `mass` over the parts by rho * volume."""
        w = np.array([p.rho * p.volume for p in self.parts])
        if not w.sum() > 0:
            raise ValueError(f"{self.name}: no part with volume to carry the mass")
        for p, wi in zip(self.parts, w):
            p.geom.mass = float(mass * wi / w.sum())  # 0 for visual-only parts


def _quat_zy(yaw: float, pitch: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of Rz(yaw) @ Ry(pitch)."""
    qz = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    qy = np.array([math.cos(pitch / 2), 0, math.sin(pitch / 2), 0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qy)
    return out


def ngon(apothem: float, n: int = 16, phase: float = 0.5) -> np.ndarray:
    """(n, 2) regular polygon whose edges are at distance `apothem` from the origin; with
    phase=0.5 its edge midpoints lie at angles 2 pi k / n (matching a ring of n tiles)."""
    r = apothem / math.cos(math.pi / n)
    ang = 2 * math.pi * (np.arange(n) + phase) / n
    return r * np.column_stack([np.cos(ang), np.sin(ang)])


def _ring(b: _Builder, prefix: str, n: int, r_out: float, thick: float, z0: float, z1: float, **kw):
    """n thin box tiles forming a closed ring: outer faces at distance r_out (their outer edges
    meet), radial thickness `thick`, from height z0 to z1."""
    half_w = r_out * math.tan(math.pi / n)
    r_mid = r_out - thick / 2
    for k in range(n):
        a = 2 * math.pi * k / n
        b.box(
            f"{prefix}{k:02d}", [thick / 2, half_w, (z1 - z0) / 2],
            [r_mid * math.cos(a), r_mid * math.sin(a), (z0 + z1) / 2], yaw=a, **kw,
        )


# ---------------------------------------------------------------- materials and colours

# RGBA colours (realistic, distinct from the wooden table and from each other).
TABLE_RGBA = (0.62, 0.47, 0.32, 1.0)
_WHITE_CERAMIC = (0.86, 0.86, 0.83, 1.0)
_CUP_BLUE = (0.16, 0.36, 0.72, 1.0)
_STEEL = (0.80, 0.81, 0.84, 1.0)
_BLACK_PLASTIC = (0.08, 0.08, 0.09, 1.0)
_BOX_RED = (0.80, 0.12, 0.10, 1.0)
_BOTTLE_GREEN = (0.12, 0.55, 0.28, 1.0)
_CAP_WHITE = (0.95, 0.95, 0.95, 1.0)
_PUNCHER_GREY = (0.55, 0.57, 0.60, 1.0)
_PUNCHER_LEVER = (0.20, 0.30, 0.55, 1.0)
_TAPE_SILVER = (0.70, 0.72, 0.75, 1.0)
_LID_GOLD = (0.85, 0.68, 0.20, 1.0)
_MAGNIFIER_CYAN = (0.30, 0.70, 0.85, 1.0)


_TEA_TIN_SEED = 7  # fixed: the pattern is part of the object, not of the scene's randomness
_TEA_TIN_PX = 128  # px, side of one cube-texture face


def tea_tin_texture(px: int = _TEA_TIN_PX, seed: int = _TEA_TIN_SEED) -> np.ndarray:
    """(6 px, px, 3) uint8 cube-texture faces: dark red tin with gold bands and many small gold,
    black, cream and green marks (a strongly textured surface for edge and contour cues)."""
    rng = np.random.default_rng(seed)
    img = np.empty((6 * px, px, 3), np.uint8)
    img[:] = (170, 28, 34)
    palette = np.array([(236, 196, 74), (22, 20, 20), (240, 236, 220), (34, 96, 62)], np.uint8)
    for _ in range(6 * px * px // 180):
        y, x = int(rng.integers(0, 6 * px)), int(rng.integers(0, px))
        hy, hx = int(rng.integers(1, 6)), int(rng.integers(1, 6))
        img[max(0, y - hy) : y + hy, max(0, x - hx) : x + hx] = palette[rng.integers(0, len(palette))]
    for f in range(6):  # two gold bands across every face
        for row in (px // 8, 7 * px // 8):
            img[f * px + row - 2 : f * px + row + 2] = palette[0]
    return img


def ensure_materials(spec: mujoco.MjSpec) -> None:
    """Add the textured materials used by objects (idempotent).

    The tea canister uses a cube texture: MuJoCo maps cube textures by direction in the geom
    frame, so a mesh needs no texture coordinates (a 2D texture on a mesh without them
    renders as one flat colour)."""
    if any(m.name == "tea_tin" for m in spec.materials):
        return
    add_cube_material(spec, "tea_tin", tea_tin_texture())


def add_cube_material(spec: mujoco.MjSpec, name: str, img: np.ndarray) -> str:
    """A cube texture made of the faces `img` (6 px, px, 3) uint8 and a material `name` that
    shows it (mapped by direction in the geom frame: meshes need no texture coordinates).
    Returns the material's name."""
    tex = spec.add_texture()
    tex.name = name
    tex.type = mujoco.mjtTexture.mjTEXTURE_CUBE
    tex.builtin = mujoco.mjtBuiltin.mjBUILTIN_NONE
    tex.width, tex.height = img.shape[1], img.shape[0]
    tex.nchannel = 3
    tex.data = img.tobytes()
    mat = spec.add_material()
    mat.name = name
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    mat.specular = 0.3
    return name


# ---------------------------------------------------------------- the objects


def _floor(b: _Builder, part: str, apothem: float, z1: float, rgba):
    """A flat 16-gon floor from z = 0 to z1: a visual-only 16-gon mesh over two collision boxes
    (squares at 0 and 45 deg whose corners reach `apothem`), which keeps MJX free of a mesh
    collider for it (each distinct mesh is its own collision group)."""
    b.prism(part, ngon(apothem, 16), 0.0, z1, rgba=rgba, visual=True)
    a = apothem / math.sqrt(2.0)
    for k in range(2):
        g = b.box(f"{part}_c{k}", [a, a, z1 / 2], [0, 0, z1 / 2], yaw=k * math.pi / 4,
                  rgba=rgba, base=True)
        g.group = GROUP_COLLISION


def _ceil_mm(x: float) -> float:
    return math.ceil(x * 1000.0 - 1e-9) / 1000.0


_CERAMIC_DENSITY = 2400.0  # kg/m^3, glazed porcelain / stoneware (2.3-2.5 g/cm^3)
_RIM_SINK = 0.0015  # m, the rim's inner end sits this far into the floor (no gap, no ledge)
_FLOOR_REACH = 0.003  # m, the floor reaches this far under the rim's inner end
_PLATE_SIDES = 16  # rim tiles, sides of the floor (the floor is `_floor`'s 16-gon)


@dataclasses.dataclass(frozen=True)
class PlateDesign:
    """A plate or saucer: a flat 16-gon floor on the table and a rim of 16 flat tiles sloping
    up and out from the floor's edge, with air under the rim, as on a real plate.

    Fields (m, kg):
      diameter: outer diameter of the rim (across the flats of its 16-gon).
      rim_width: radial extent of the rim; the floor's flat part ends at diameter/2 - rim_width.
      height: top of the rim above the table.
      floor: thickness of the flat floor (it alone rests on the table).
      wall: ceramic thickness of the rim tiles.
      mass: total mass; None = ceramic density (2.4 g/cm^3) times the volume.
    """

    diameter: float
    rim_width: float
    height: float
    floor: float = 0.005
    wall: float = 0.004
    mass: float | None = None

    def __post_init__(self):
        if not 0 < self.rim_width < self.diameter / 2:
            raise ValueError(f"plate: rim_width {self.rim_width} must be in (0, diameter/2)")
        if not self.floor < self.height - self.wall:
            raise ValueError(f"plate: height {self.height} leaves no rim above the floor")

    def _tile(self):
        """(pitch rad, length m, centre radius m, centre height m, half width m) of a rim tile."""
        r_out = self.diameter / 2
        r_in = r_out - self.rim_width
        z_in, z_out = self.floor - _RIM_SINK, self.height - self.wall / 2  # tile mid-plane ends
        pitch = math.atan2(z_out - z_in, r_out - r_in)
        length = math.hypot(r_out - r_in, z_out - z_in)
        return (pitch, length, (r_in + r_out) / 2, (z_in + z_out) / 2,
                r_out * math.tan(math.pi / _PLATE_SIDES))

    @property
    def slope(self) -> float:
        """deg, the rim's slope above the table plane."""
        return math.degrees(self._tile()[0])

    def _floor_apothem(self) -> float:
        return self.diameter / 2 - self.rim_width + _FLOOR_REACH

    def volume(self) -> float:
        """m^3 of ceramic (floor prism plus rim tiles; the tiles' small overlaps counted twice)."""
        _, length, _, _, half_w = self._tile()
        a = self._floor_apothem()
        floor = _PLATE_SIDES * a * a * math.tan(math.pi / _PLATE_SIDES) * self.floor
        return floor + _PLATE_SIDES * length * 2 * half_w * self.wall

    def total_mass(self) -> float:
        return self.mass if self.mass is not None else _CERAMIC_DENSITY * self.volume()

    def extent(self) -> tuple[float, float]:
        """(footprint radius, top height) in m, rounded up to the mm, from a tile's corners."""
        pitch, length, r_c, z_c, half_w = self._tile()
        c, s = math.cos(pitch), math.sin(pitch)
        # a tile point (x along its length, z across its thickness) after Ry(-pitch)
        corners = [(r_c + x * c - z * s, z_c + x * s + z * c)
                   for x in (-length / 2, length / 2) for z in (-self.wall / 2, self.wall / 2)]
        radius = max(math.hypot(r, half_w) for r, _ in corners)
        top = max(z for _, z in corners)
        return _ceil_mm(radius), _ceil_mm(top)

    def build(self, b: _Builder) -> None:
        _floor(b, "base", self._floor_apothem(), self.floor, _WHITE_CERAMIC)
        pitch, length, r_c, z_c, half_w = self._tile()
        for k in range(_PLATE_SIDES):
            a = 2 * math.pi * k / _PLATE_SIDES
            # pitch about the tile's local y: -pitch raises the outer (+x) end
            b.box(f"rim{k:02d}", [length / 2, half_w, self.wall / 2],
                  [r_c * math.cos(a), r_c * math.sin(a), z_c], yaw=a, pitch=-pitch,
                  rgba=_WHITE_CERAMIC)


def _cup(b: _Builder):
    n, r, t, h = 16, 0.040, 0.004, 0.095
    _floor(b, "bottom", r, 0.006, _CUP_BLUE)
    _ring(b, "wall", n, r, t, 0.001, h, rgba=_CUP_BLUE)
    # The stubs start just outside the wall so that their end caps stay inside the wall
    # (r - t < r + 0.0015 - hr): nothing pokes into the cup's inside.
    hr, xo, x0 = 0.005, r + 0.022, r + 0.0015
    b.capsule("handle_top", [x0, 0, 0.078], [xo, 0, 0.078], hr, rgba=_CUP_BLUE)
    b.capsule("handle_side", [xo, 0, 0.078], [xo, 0, 0.030], hr, rgba=_CUP_BLUE)
    b.capsule("handle_bottom", [xo, 0, 0.030], [x0, 0, 0.030], hr, rgba=_CUP_BLUE)


def _knife(b: _Builder):
    # Lying flat: handle (10 x 2 x 1.4 cm) and a 2 mm blade (12 cm): a box collides, a tapered
    # visual-only prism is what the cameras see.
    b.box("handle", [0.05, 0.010, 0.007], [-0.06, 0, 0.007], rgba=_BLACK_PLASTIC, base=True, rho=1.0)
    g = b.box("blade_c", [0.060, 0.011, 0.001], [0.05, 0, 0.001], rgba=_STEEL, base=True, rho=7.0)
    g.group = GROUP_COLLISION
    blade = np.array([[-0.010, -0.011], [0.08, -0.011], [0.11, -0.006], [0.12, 0.004],
                      [0.10, 0.011], [-0.010, 0.011]])
    b.prism("blade", blade, 0.0, 0.002, rgba=_STEEL, visual=True)


def _cereal_box(b: _Builder):
    # 6 cm deep (graspable across), 15 cm wide, 21 cm high.
    b.box("box", [0.030, 0.075, 0.105], [0, 0, 0.105], rgba=_BOX_RED, base=True)


def _bottle(b: _Builder):
    # One convex mesh (12-gon body to 15 cm, shoulder up to an 8-gon at 19 cm: 32 vertices)
    # and a capsule neck with its cap.
    body = ngon(0.035, 12)
    b.mesh("body", [(body, 0.0), (body, 0.150), (ngon(0.014, 8), 0.190)],
           rgba=_BOTTLE_GREEN, base=True, rho=1.0)
    b.capsule("neck", [0, 0, 0.192], [0, 0, 0.212], 0.013, rgba=_CAP_WHITE, rho=0.3)


def _puncher(b: _Builder):
    # Two-hole puncher, 14 cm wide: base plate, mechanism block at the back, sloping lever.
    b.box("base", [0.070, 0.045, 0.004], [0, 0, 0.004], rgba=_BLACK_PLASTIC, base=True, rho=3.0)
    b.box("body", [0.065, 0.022, 0.026], [0, 0.018, 0.034], rgba=_PUNCHER_GREY, rho=2.0)
    pitch = math.atan2(0.025, 0.080)
    # yaw pi/2 puts the lever's local +x towards the back (+y); -pitch raises that end.
    b.box("lever", [0.042, 0.055, 0.005], [0, -0.010, 0.056], yaw=math.pi / 2, pitch=-pitch,
          rgba=_PUNCHER_LEVER, rho=1.0)


def _tape(b: _Builder):
    # Tape roll lying flat: 10 cm outer, 7.6 cm inner diameter, 5 cm wide.
    _ring(b, "ring", 16, 0.050, 0.012, 0.0, 0.050, rgba=_TAPE_SILVER, base=True)


def _canister(b: _Builder):
    # Tea canister, 8 cm diameter, 12 cm body and a 2.5 cm lid, strongly textured.
    ensure_materials(b.spec)
    # One collision mesh to the top (1 mm under the lid's top: no z-fighting); the lid,
    # 1.5 mm wider, is visual only.
    b.prism("body", ngon(0.040, 16), 0.0, 0.144, material="tea_tin", rgba=(1, 1, 1, 1), base=True)
    b.prism("lid", ngon(0.0415, 16), 0.118, 0.145, rgba=_LID_GOLD, visual=True)


def _magnifier(b: _Builder):
    # Magnifier in its cardboard box: 12 x 7 x 3 cm.
    b.box("box", [0.060, 0.035, 0.015], [0, 0, 0.015], rgba=_MAGNIFIER_CYAN, base=True)


@dataclasses.dataclass(frozen=True)
class ObjectKind:
    """An object design: its ObjectInfo and the function that adds its parts to a body.

    The catalog holds the designs of the scenes; a design outside it (a candidate plate, see
    `plate_kind`) can be placed by passing the ObjectKind itself wherever a kind name goes."""

    info: ObjectInfo
    build: Callable[[_Builder], None]


_FRICTION_CERAMIC = (0.6, 0.005, 0.0001)
_FRICTION_PLASTIC = (0.5, 0.005, 0.0001)
_FRICTION_METAL = (0.45, 0.005, 0.0001)
_FRICTION_CARDBOARD = (0.7, 0.005, 0.0001)
_FRICTION_TAPE = (0.8, 0.005, 0.0001)


def saucer(diameter: float, rim_width: float = 0.016) -> PlateDesign:
    """A small ceramic plate or saucer of outer `diameter` (m): 1.8 cm high, a rim `rim_width`
    wide rising from a flat floor 5 mm thick, 4 mm porcelain, mass from its volume. The
    default rim (fixed before any grasp was measured) rises 38 deg, between a saucer's
    shallow rim (~20 deg) and a sauce dish's steep wall (~45 deg), whatever the diameter; an
    8 cm one has a 4.8 cm floor and weighs 78 g."""
    return PlateDesign(diameter=diameter, rim_width=rim_width, height=0.018)


def plate_kind(kind: str, design: PlateDesign, description: str = "") -> ObjectKind:
    """The ObjectKind of a plate `design` (ceramic friction, info from the geometry)."""
    radius, top = design.extent()
    desc = description or (f"ceramic plate, {100 * design.diameter:.0f} cm diameter, "
                           f"{100 * design.height:.1f} cm high, sloping rim")
    return ObjectKind(ObjectInfo(kind, design.total_mass(), top, radius,
                                 _FRICTION_CERAMIC, desc), design.build)


DINNER_PLATE = PlateDesign(diameter=0.25, rim_width=0.042, height=0.022, floor=0.006,
                           wall=0.004, mass=0.40)
"""The 25 cm dinner plate (the `plate` of the first version, kept identical as `dinner_plate`):
this gripper's 10 cm opening cannot span it, and no `gr` hypothesis on it succeeds."""

PLATE = saucer(0.08)
"""ERG's plate ('Plane'): an 8 cm saucer, 1.8 cm high with a 38 deg rim, 78 g of porcelain (a
small saucer or sauce dish). The paper's plate fitted its gripper: its Fig. 9 shows a
successful EGA5, the fully open gripper closing on two edges of the outer contour. Chosen
from `experiments/plate_design.py` (`results/erg/plate_design.csv`: the `plate` scene with
each candidate, seeds 0-2 = three placements by hand, `gr` hypotheses, C backend; primitives
per placement, the rest summed over the three):

    candidate      prims  gr pairs  R_g pairs   held pairs  R_g/hyp  held/hyp  EGA5 R_g/held
    7 cm, 38 deg     122       222  57 (26 %)   44 (20 %)    7.8 %     5.5 %     55 / 23
    8 cm, 38 deg     139       247  75 (30 %)   52 (21 %)    9.0 %     5.6 %     74 / 22
    9 cm, 38 deg     161       288  59 (20 %)   42 (15 %)    5.9 %     3.6 %     57 / 18
    10 cm, 38 deg    176       303  62 (20 %)   52 (17 %)    6.5 %     4.1 %      32 / 0
    8 cm, 46 deg     138       260  81 (31 %)   70 (27 %)    9.9 %     6.9 %     75 / 42
    8 cm, 28 deg     117       117  26 (22 %)   4 (3 %)      3.5 %     0.4 %      26 / 4
    25 cm (dinner)   273       136  0           0                0         0       0 / 0

The diameter: 8 cm gives the most R_g and EGA5 successes and, with 7 cm, the largest held
share; its rim, 8.25-8.4 cm across (flats to corners), leaves 8-9 mm a side inside the 10 cm
open pads for the stereo error and a hand's placement; 10 cm leaves none (no EGA5 holds)
and 9 cm loses a quarter of the held grasps. Primitives grow with the diameter; the paper's
108 was not a target. Seed to seed a candidate's R_g pairs vary by up to 9 (7 cm: 22, 22, 13).
The rim: the slope decides more than the diameter. A shallow 28 deg saucer rim squeezes out
of the parallel jaws (3 % of pairs held), a 46 deg dish wall holds best (27 %); 38 deg was
fixed before any grasp was run and is kept, not tuned to the gripper."""

CATALOG: dict[str, ObjectKind] = {
    k.info.kind: k
    for k in [
        plate_kind("plate", PLATE),
        plate_kind("dinner_plate", DINNER_PLATE,
                   "ceramic dinner plate, 25 cm diameter, 2.2 cm high, sloping rim"),
        ObjectKind(ObjectInfo("cup", 0.25, 0.095, 0.068, _FRICTION_CERAMIC,
                              "hollow cup, 8 cm diameter, 9.5 cm high, 4 mm wall, handle"), _cup),
        ObjectKind(ObjectInfo("knife", 0.07, 0.014, 0.122, _FRICTION_METAL,
                              "table knife, 22 cm, lying flat"), _knife),
        ObjectKind(ObjectInfo("cereal_box", 0.30, 0.210, 0.084, _FRICTION_CARDBOARD,
                              "cereal box, 6 x 15 x 21 cm"), _cereal_box),
        ObjectKind(ObjectInfo("bottle", 0.50, 0.225, 0.037, _FRICTION_PLASTIC,
                              "plastic bottle, 7 cm diameter, 22.5 cm high"), _bottle),
        ObjectKind(ObjectInfo("puncher", 0.40, 0.074, 0.084, _FRICTION_METAL,
                              "two-hole puncher, 14 x 9 x 7.4 cm"), _puncher),
        ObjectKind(ObjectInfo("tape", 0.15, 0.050, 0.051, _FRICTION_TAPE,
                              "tape roll lying flat, 10 cm outer diameter, 5 cm wide"), _tape),
        ObjectKind(ObjectInfo("canister", 0.25, 0.145, 0.043, _FRICTION_METAL,
                              "textured tea canister with lid, 8 cm diameter, 14.5 cm high"),
                   _canister),
        ObjectKind(ObjectInfo("magnifier", 0.10, 0.030, 0.070, _FRICTION_CARDBOARD,
                              "magnifier box, 12 x 7 x 3 cm"), _magnifier),
    ]
}


def kinds() -> list[str]:
    """Names of the object kinds in the catalog."""
    return list(CATALOG)


def resolve(kind: str | ObjectKind) -> ObjectKind:
    """The ObjectKind of a catalog key (or `kind` itself); ValueError naming the known kinds."""
    if isinstance(kind, ObjectKind):
        return kind
    if kind not in CATALOG:
        raise ValueError(f"unknown object kind {kind!r}; known: {', '.join(CATALOG)}")
    return CATALOG[kind]


def info(kind: str | ObjectKind) -> ObjectInfo:
    """The ObjectInfo of `kind` (a catalog key or an ObjectKind)."""
    return resolve(kind).info


@functools.cache
def footprint_rect(kind: str | ObjectKind) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) in m: the object's extent on the table in its body frame
    (yaw 0), from the compiled geometry (every geom's bounding box), for dense placement."""
    spec = mujoco.MjSpec()
    add_object(spec, kind, drop=0.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pts = []
    for g in range(m.ngeom):
        c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        pts.append(d.geom_xpos[g] + (c + signs * h) @ d.geom_xmat[g].reshape(3, 3).T)
    pts = np.concatenate(pts)
    return (float(pts[:, 0].min()), float(pts[:, 0].max()),
            float(pts[:, 1].min()), float(pts[:, 1].max()))


def add_object(
    spec: mujoco.MjSpec,
    kind: str | ObjectKind,
    *,
    xy: tuple[float, float] = (0.0, 0.0),
    yaw: float = 0.0,
    name: str | None = None,
    drop: float = 0.001,
    table_contacts: str = "all",
    object_contacts: bool = True,
    pose=None,
) -> ObjectInfo:
    """Add object `kind` to the worldbody of `spec` as body `obj_<name>` with a freejoint.

    Args:
      spec: the scene being built.
      kind: a catalog key (see `kinds()`) or an ObjectKind (a design outside the catalog).
      xy: (2,) m, position of the footprint centre on the table.
      yaw: rad, rotation about the world z axis.
      name: body name suffix (default: `kind`); must be unique in the scene.
      drop: m, initial clearance above the table (the object settles onto it).
      table_contacts: 'all' or 'base' (see the module docstring).
      object_contacts: whether this object collides with other objects (its conaffinity has
        `CT_OBJECT`); the gripper and the table are not affected.
      pose: (7,) body pose (x, y, z, qw, qx, qy, qz), e.g. where the object came to rest after
        a drop (`scenefile`); replaces xy, yaw and drop.

    Returns:
      The kind's ObjectInfo.
    """
    obj = resolve(kind)
    inf = obj.info
    name = name or inf.kind
    xy = np.asarray(xy, float)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not math.isfinite(yaw):
        raise ValueError(f"object {name}: xy must be 2 finite numbers and yaw finite, got {xy}, {yaw}")
    body = spec.worldbody.add_body()
    body.name = body_name(name)
    body.pos = [xy[0], xy[1], drop]
    body.quat = _quat_zy(yaw, 0.0)
    if pose is not None:
        pose = np.asarray(pose, float)
        if pose.shape != (7,) or not np.all(np.isfinite(pose)) or np.linalg.norm(pose[3:]) < 0.5:
            raise ValueError(f"object {name}: pose must be (x, y, z, qw, qx, qy, qz), got {pose}")
        body.pos, body.quat = pose[:3], pose[3:] / np.linalg.norm(pose[3:])
    fj = body.add_freejoint()
    fj.name = f"{body.name}/free"
    b = _Builder(spec, body, body.name, inf.friction, table_contacts, object_contacts)
    obj.build(b)
    b.finish(inf.mass)
    return inf
