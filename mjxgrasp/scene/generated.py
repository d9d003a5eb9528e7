"""Generated held-out scenes for IVC (issue 27): one box, cylinder or prism on a table, with
distractors, drawn from a seed; split by seed into a design set and an evaluation set.

Every choice about the IVC pipeline is made on `DESIGN_SEEDS`; `EVAL_SEEDS` is only reported
(never looked at while tuning). The split is fixed here, once: the two ranges never overlap,
and the generator is the same for both (a scene is a function of its seed alone).

`scene_spec(seed)` draws a `GeneratedScene` from `numpy.random.default_rng([seed, 27])`:
- the target (body `obj_target`), kind cycled by seed (`KINDS[seed % 3]`, so every split
  holds the three kinds in equal shares):
  box       full sizes x, y, z each uniform in 3-15 cm;
  cylinder  radius 1.5-7.5 cm (diameter 3-15 cm), height 3-15 cm (a 16-gon prism mesh, as a
            scene file's cylinder: `scenefile`);
  prism     a triangular prism lying on one rectangular side: base width 4-15 cm, apex
            height 3-12 cm, apex offset within the base, length 4-15 cm (an OBJ mesh);
  centred within +-3 cm of the origin, yaw uniform in [0, 180) deg;
- its look: a colour at least `MIN_CONTRAST` (RGB distance) from the table's, or (half the
  scenes) a cube texture of stripes, checks or blobs in two colours (a PNG written beside the
  scene file);
- the table: one of `TABLE_COLOURS`;
- 0-2 distractors (spheres radius 1.5-3 cm, upright capsules radius 1-2 cm, height 4-9 cm:
  no planar face), 12-22 cm from the target, footprints >= 3 cm apart;
- the rig: the built-in design at distance 0.50-0.80 m, elevation 40-60 deg, azimuth
  75-105 deg (moved back as every scene's rig is, `layout.rig_poses`);
- the lighting: the directional light's direction (azimuth 0-360 deg, 35-75 deg below the
  horizontal), its diffuse grey 0.35-0.75 and the headlight's ambient 0.15-0.35
  (`apply_lighting`, on the compiled model: scene files have no lighting key; no shadows, as
  every scene here).

`write_scene(seed, folder)` writes `heldout_<seed>.yaml` (+ its mesh and texture) once and
returns its path: a scene file as any other (`scenefile`), rendered by
`vision.render.render_scene`'s machinery. `target_faces(model, data)` gives the ground
truth planar faces of the compiled target (evaluation only, never given to the pipeline).
"""

from __future__ import annotations

import dataclasses
import math
import struct
import zlib
from pathlib import Path

import numpy as np

KINDS = ("box", "cylinder", "prism")
DESIGN_SEEDS = tuple(range(0, 60))  # every choice is made here
EVAL_SEEDS = tuple(range(1000, 1090))  # reported only
SPLITS = {"design": DESIGN_SEEDS, "evaluation": EVAL_SEEDS}
TARGET = "target"
TABLE_COLOURS = ((0.62, 0.47, 0.32), (0.55, 0.55, 0.55), (0.30, 0.42, 0.30), (0.82, 0.80, 0.74),
                 (0.25, 0.25, 0.30))
MIN_CONTRAST = 0.35
_TEXTURE_PX = 128
_FACE_ANGLE = math.radians(1.0)  # hull facets this parallel ...
_FACE_GAP = 1e-3  # ... and this close (m) form one face


@dataclasses.dataclass(frozen=True)
class GeneratedScene:
    """One drawn scene (module docstring). Lengths in m, angles in degrees."""

    seed: int
    kind: str
    dims: dict
    xy: tuple
    yaw: float
    colour: tuple
    texture: dict | None
    table: tuple
    distractors: tuple  # ({'shape', 'radius', 'height', 'xy', 'colour'}, ...)
    rig: dict
    light: dict

    @property
    def name(self) -> str:
        return f"heldout_{self.seed}"


def split_of(seed: int) -> str:
    for name, seeds in SPLITS.items():
        if seed in seeds:
            return name
    return "other"


def _colour(rng, away_from) -> tuple:
    for _ in range(100):
        c = rng.uniform(0.05, 0.95, 3)
        if np.linalg.norm(c - np.asarray(away_from)) >= MIN_CONTRAST:
            return tuple(round(float(v), 3) for v in c)
    return tuple(round(float(1 - v), 3) for v in away_from)


def scene_spec(seed: int) -> GeneratedScene:
    """The scene of `seed` (module docstring)."""
    seed = int(seed)
    rng = np.random.default_rng([seed, 27])
    kind = KINDS[seed % len(KINDS)]
    if kind == "box":
        dims = {"size": [round(float(v), 4) for v in rng.uniform(0.03, 0.15, 3)]}
        foot = 0.5 * math.hypot(dims["size"][0], dims["size"][1])
    elif kind == "cylinder":
        dims = {"radius": round(float(rng.uniform(0.015, 0.075)), 4),
                "height": round(float(rng.uniform(0.03, 0.15)), 4)}
        foot = dims["radius"]
    else:
        w = float(rng.uniform(0.04, 0.15))
        dims = {"width": round(w, 4), "apex_height": round(float(rng.uniform(0.03, 0.12)), 4),
                "apex_offset": round(float(rng.uniform(-0.3, 0.3)) * w, 4),
                "length": round(float(rng.uniform(0.04, 0.15)), 4)}
        foot = 0.5 * math.hypot(w, dims["length"])
    xy = tuple(round(float(v), 4) for v in rng.uniform(-0.03, 0.03, 2))
    yaw = round(float(rng.uniform(0.0, 180.0)), 2)
    table = TABLE_COLOURS[int(rng.integers(len(TABLE_COLOURS)))]
    colour = _colour(rng, table)
    texture = None
    if rng.random() < 0.5:
        texture = {"pattern": str(rng.choice(["stripes", "checks", "blobs"])),
                   "period": int(rng.integers(12, 40)), "colour2": _colour(rng, colour),
                   "seed": seed}
    distractors = []
    for _ in range(int(rng.integers(0, 3))):
        shape = str(rng.choice(["sphere", "capsule"]))
        r = float(rng.uniform(0.015, 0.03) if shape == "sphere" else rng.uniform(0.01, 0.02))
        h = float(rng.uniform(0.04, 0.09)) if shape == "capsule" else 2 * r
        for _ in range(100):
            ang, dist = rng.uniform(0, 2 * math.pi), rng.uniform(0.12, 0.22) + foot * 0.5
            p = np.asarray(xy) + dist * np.array([math.cos(ang), math.sin(ang)])
            if all(np.linalg.norm(p - np.asarray(d["xy"])) > d["radius"] + r + 0.03
                   for d in distractors):
                distractors.append({"shape": shape, "radius": round(r, 4),
                                    "height": round(h, 4),
                                    "xy": tuple(round(float(v), 4) for v in p),
                                    "colour": _colour(rng, table)})
                break
    rig = {"distance": round(float(rng.uniform(0.50, 0.80)), 3),
           "elevation": round(float(rng.uniform(40.0, 60.0)), 1),
           "azimuth": round(float(rng.uniform(75.0, 105.0)), 1)}
    light = {"azimuth": round(float(rng.uniform(0.0, 360.0)), 1),
             "elevation": round(float(rng.uniform(35.0, 75.0)), 1),
             "diffuse": round(float(rng.uniform(0.35, 0.75)), 3),
             "ambient": round(float(rng.uniform(0.15, 0.35)), 3)}
    return GeneratedScene(seed, kind, dims, xy, yaw, colour, texture, table,
                          tuple(distractors), rig, light)


# ---------------------------------------------------------------- files


def _png(path: Path, img: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image as PNG (no imaging library needed)."""
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def texture_image(spec: GeneratedScene) -> np.ndarray:
    """(px, px, 3) uint8 texture of `spec` (stripes, checks or blobs in two colours)."""
    t = spec.texture
    n, p = _TEXTURE_PX, t["period"]
    v, u = np.mgrid[0:n, 0:n]
    if t["pattern"] == "stripes":
        m = ((u + v) // p) % 2 == 0
    elif t["pattern"] == "checks":
        m = ((u // p) + (v // p)) % 2 == 0
    else:
        rng = np.random.default_rng([t["seed"], 28])
        m = np.zeros((n, n), bool)
        for _ in range(max(3, (n // p) ** 2 // 2)):
            cx, cy, r = rng.uniform(0, n), rng.uniform(0, n), rng.uniform(0.3, 0.6) * p
            m |= (u - cx) ** 2 + (v - cy) ** 2 < r * r
    a = np.asarray(spec.colour) * 255
    b = np.asarray(t["colour2"]) * 255
    return np.where(m[..., None], a, b).astype(np.uint8)


def prism_obj(dims: dict) -> str:
    """OBJ text of the triangular prism: cross-section in x-z (base on z = 0), length along y,
    faces wound outward."""
    w, h, o, L = dims["width"], dims["apex_height"], dims["apex_offset"], dims["length"]
    tri = [(-w / 2, 0.0), (w / 2, 0.0), (o, h)]
    verts = [(x, -L / 2, z) for x, z in tri] + [(x, L / 2, z) for x, z in tri]
    faces = [(1, 3, 2), (4, 5, 6),  # y = -L/2 end (normal -y), y = +L/2 end (normal +y)
             (1, 2, 5), (1, 5, 4),  # bottom (normal -z)
             (2, 3, 6), (2, 6, 5),  # right slant
             (3, 1, 4), (3, 4, 6)]  # left slant
    out = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    verts_a = np.asarray(verts)
    centre = verts_a.mean(0)
    fixed = []
    for f in faces:  # make sure each triangle winds outward
        a, b, c = (verts_a[i - 1] for i in f)
        if np.cross(b - a, c - a) @ (a - centre) < 0:
            f = (f[0], f[2], f[1])
        fixed.append(f)
    out += [f"f {a} {b} {c}" for a, b, c in fixed]
    return "\n".join(out) + "\n"


def _fmt(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


def scene_yaml(spec: GeneratedScene) -> str:
    """The scene file text of `spec` (its mesh and texture files named beside it)."""
    lines = [f"# Generated by mjxgrasp.scene.generated (seed {spec.seed}, split "
             f"{split_of(spec.seed)}); do not edit.",
             f'description: "held-out {spec.kind} (seed {spec.seed})"',
             "table:", f"  color: {_fmt(spec.table)}", "objects:", f"  - name: {TARGET}"]
    if spec.kind == "box":
        lines.append(f"    box: {_fmt(spec.dims['size'])}")
    elif spec.kind == "cylinder":
        lines.append(f"    cylinder: {{radius: {spec.dims['radius']:g}, "
                     f"height: {spec.dims['height']:g}}}")
    else:
        lines.append(f"    mesh: {spec.name}_prism.obj")
    lines += ["    density: 400", "    friction: 0.7"]
    lines.append(f"    texture: {spec.name}_texture.png" if spec.texture
                 else f"    color: {_fmt(spec.colour)}")
    lines.append(f"    pose: [{spec.xy[0]:g}, {spec.xy[1]:g}, {spec.yaw:g}]")
    for i, d in enumerate(spec.distractors):
        lines.append(f"  - name: distractor_{i}")
        if d["shape"] == "sphere":
            lines.append(f"    sphere: {{radius: {d['radius']:g}}}")
        else:
            lines.append(f"    capsule: {{radius: {d['radius']:g}, height: {d['height']:g}}}")
        lines += [f"    color: {_fmt(d['colour'])}", "    density: 400",
                  f"    pose: [{d['xy'][0]:g}, {d['xy'][1]:g}, 0]"]
    r = spec.rig
    lines += ["rig:", f"  design: {{distance: {r['distance']:g}, elevation: {r['elevation']:g}, "
                      f"azimuth: {r['azimuth']:g}}}"]
    return "\n".join(lines) + "\n"


def write_scene(seed: int, folder) -> Path:
    """Write the scene file of `seed` (and its mesh / texture) into `folder`; its path. A file
    already there with the same text is left as it is (the scene-file caches stay valid)."""
    spec = scene_spec(seed)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if spec.kind == "prism":
        _write_if_changed(folder / f"{spec.name}_prism.obj", prism_obj(spec.dims))
    if spec.texture:
        p = folder / f"{spec.name}_texture.png"
        if not p.exists():
            _png(p, texture_image(spec))
    path = folder / f"{spec.name}.yaml"
    _write_if_changed(path, scene_yaml(spec))
    return path


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def apply_lighting(model, spec: GeneratedScene) -> None:
    """Set the scene's lighting on a compiled MjModel (module docstring), in place."""
    az, el = math.radians(spec.light["azimuth"]), math.radians(spec.light["elevation"])
    d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])
    if model.nlight:
        model.light_dir[0] = d
        model.light_diffuse[0] = spec.light["diffuse"]
    model.vis.headlight.ambient[:] = spec.light["ambient"]


# ---------------------------------------------------------------- ground truth


@dataclasses.dataclass(frozen=True)
class Face:
    """A planar face of the target in the world: unit outward `normal`, `offset` d with
    normal . X = d on the face, its `polygon` (K, 3) corners (convex, in order), `area` m^2."""

    normal: np.ndarray
    offset: float
    polygon: np.ndarray
    area: float


def _body_points(model, data, body: int) -> np.ndarray:
    import mujoco

    pts = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != body:
            continue
        R, t = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            s = model.geom_size[g]
            loc = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * s
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            m = model.geom_dataid[g]
            a, n = model.mesh_vertadr[m], model.mesh_vertnum[m]
            loc = np.asarray(model.mesh_vert[a:a + n], float)
        else:
            continue
        pts.append(loc @ R.T + t)
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def target_faces(model, data, kind: str, min_area: float = 4e-4,
                 bottom: bool = False) -> list[Face]:
    """The target's planar faces (ground truth, evaluation only): the facets of the convex
    hull of its compiled geoms, merged where parallel and coplanar, without the one on the
    table (normal down) unless `bottom`; for a cylinder only its top (the 16 narrow side
    facets approximate a curved surface: no face to grasp by a plane). Faces under `min_area`
    (4 cm^2) dropped."""
    import mujoco
    from scipy.spatial import ConvexHull

    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obj_" + TARGET)
    pts = _body_points(model, data, body)
    hull = ConvexHull(pts)
    groups: list[list[int]] = []
    for i, eq in enumerate(hull.equations):
        for gr in groups:
            e0 = hull.equations[gr[0]]
            if e0[:3] @ eq[:3] > math.cos(_FACE_ANGLE) and abs(e0[3] - eq[3]) < _FACE_GAP:
                gr.append(i)
                break
        else:
            groups.append([i])
    faces = []
    for gr in groups:
        n = hull.equations[gr[0], :3]
        if n[2] < -0.9 and not bottom:  # the bottom, on the table
            continue
        if kind == "cylinder" and abs(n[2]) < 0.99:
            continue
        idx = np.unique(hull.simplices[gr].ravel())
        P = pts[idx]
        c = P.mean(0)
        e1, e2 = face_basis(n)
        uv = np.stack([(P - c) @ e1, (P - c) @ e2], 1)
        try:
            h2 = ConvexHull(uv)
        except Exception:  # noqa: BLE001  (degenerate sliver)
            continue
        if h2.volume < min_area:
            continue
        faces.append(Face(n.copy(), float(-hull.equations[gr[0], 3]), P[h2.vertices],
                          float(h2.volume)))
    return faces


def face_basis(n) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2): unit vectors spanning the plane of unit normal `n` (a face's 2D frame)."""
    e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)
