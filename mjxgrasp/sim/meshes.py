"""Mesh objects that collide as themselves: load, check, decompose into convex parts, cache.

MuJoCo (C and MJX) collides a mesh geom as its convex hull: a mug's hull has no inside and no
gap under its handle. A concave mesh is therefore split into convex parts with CoACD
(Wei et al., SIGGRAPH 2022, `pip install coacd`); the original mesh is drawn as a visual-only
geom and the parts collide (`mesh_kind`, following `objects`' conventions).

Choices (none of them is given by the papers, which use no meshes):
- Checks (`check_mesh`): a mesh must be non-empty, watertight (every edge shared by exactly
  two faces) and consistently wound, so that its volume (and mass from a density) is
  defined; an inside-out mesh (negative volume) is turned outward. Anything else is refused
  with what is wrong: CoACD and MuJoCo's inertia both need a closed surface.
- Convex already: a mesh whose volume is at least `CONVEX_RATIO` (99 %) of its hull's is one
  part, its hull (no CoACD call). `max_parts` 1 is the hull of any mesh (how MuJoCo would
  collide the mesh undecomposed: the comparison the tests make).
- CoACD parameters (`Decomposition`): concavity threshold 0.05 (CoACD's default), at most
  `max_parts` hulls (default `MAX_PARTS` = 16; the YAML key `parts`, or an argument),
  `preprocess_mode='off'` (the mesh is already checked manifold; CoACD's own remeshing
  voxelises it at a coarse resolution and took 30-60 s for a 1 200-face mug instead of 4 s),
  and a lighter tree search than CoACD's defaults (resolution 1000, 20 MCTS iterations of 10
  nodes, depth 2; the defaults took 143 s of CPU on the same mug for a decomposition no
  better at keeping its inside and handle gap free). Seeded (`seed` 0): same mesh, same parts.
- Vertices per part: MJX's convex collider cost grows with the vertex count, and
  `objects._MAX_MESH_VERTS` = 32 is the project's cap. A part's hull with more vertices is
  reduced by `reduce_hull`: greedy removal of the hull vertices whose removal loses the
  least hull volume (a quarter of the excess per round, never two neighbours in one round),
  so the reduced part is a subset of the original hull's vertices and lies inside it (a
  finger is never blocked by more than the exact part). The volume kept is reported
  (`Decomposition.volume_kept`; `mjxgrasp scenes --check` prints it).
- Cache: parts are stored on disk as `.npz` under `cache_dir()` (`$MJXGRASP_CACHE/coacd`,
  default `~/.cache/mjxgrasp/coacd`), keyed by the SHA-256 of the mesh as decomposed (its
  float64 vertices and int faces, after scale and rotation) and every decomposition
  parameter, so a second build of the same scene runs no CoACD. Files are written under a
  temporary name and renamed (two processes at once both write the same file).
- Mass: `mass`, or density times the mesh's exact volume; spread over the parts by their
  hull volume (parts overlap a little, so the inertia MuJoCo computes from the parts is an
  approximation; the mass is exact).

`mug`, `bowl` and `lathe` make the test and example meshes (`examples/scenes/make_meshes.py`):
closed, consistently wound surfaces built face by face (no boolean operations).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import time
from pathlib import Path

import numpy as np
import scipy.spatial

from mjxgrasp import npzfile
from mjxgrasp.sim import objects

MAX_PARTS = 16  # default cap of convex parts per object
CONVEX_RATIO = 0.99  # mesh volume / hull volume at or above which a mesh is one part
MAX_SIZE = 1.5  # m, largest extent of an object (bigger: a mesh in millimetres?)
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
_CACHE_VERSION = 1  # bump when the cached layout or the reduction changes
_CACHE_KEYS = ("n_parts", "convex", "volume_kept")  # 0-d arrays of a file from before its header


def cache_dir() -> Path:
    """Folder of cached decompositions: `$MJXGRASP_CACHE/coacd`, else `~/.cache/mjxgrasp/coacd`."""
    root = os.environ.get("MJXGRASP_CACHE")
    return Path(root if root else Path.home() / ".cache" / "mjxgrasp") / "coacd"


# ---------------------------------------------------------------- loading and checks


def load_mesh(path, where: str = ""):
    """A trimesh.Trimesh from a mesh file (OBJ, STL, PLY, GLB/glTF, OFF); a file holding a
    scene (GLB) is flattened into one mesh with its node transforms. ValueError naming
    `where` (e.g. 'scene.yaml: objects[2].mesh') and the file on anything unreadable."""
    import trimesh

    where = f"{where}: " if where else ""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{where}{path}: no such file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"{where}{path}: unknown mesh type {path.suffix!r}; use one of "
                         f"{', '.join(MESH_SUFFIXES)}")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as e:  # trimesh raises many kinds for a broken file
        raise ValueError(f"{where}{path}: cannot read the mesh ({type(e).__name__}: {e})") from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(f"{where}{path}: no triangle mesh in the file")
    rgba = file_color(mesh)
    if not mesh.is_watertight:
        # a textured file (a scan's OBJ, a GLB) repeats its vertices along the UV and normal
        # seams: one surface to the eye, open along every seam to trimesh. Only the geometry
        # collides, so the seams are joined (files closed as loaded are left as they are: their
        # vertex order, and so their cached decompositions, stay)
        joined = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        joined.merge_vertices(merge_tex=True, merge_norm=True)
        joined.metadata.update(mesh.metadata)
        mesh = joined
    mesh.metadata["file_rgba"] = rgba
    return mesh


def file_color(mesh):
    """The mesh file's own colour as RGBA in 0..1 (the most common of its vertex colours, a
    texture sampled at the vertices' UVs, or its face colours), None where it has none."""
    kind = getattr(mesh.visual, "kind", None)
    if kind not in ("vertex", "face", "texture"):
        return None
    try:
        visual = mesh.visual.to_color() if kind == "texture" else mesh.visual
        c = np.asarray(visual.main_color, float)[:4] / 255.0
    except Exception:  # a texture trimesh cannot sample (no image, no UVs): no colour
        return None
    return (*c[:3], 1.0) if c.size >= 3 else None


def check_mesh(mesh, where: str):
    """`mesh` if it is a closed, consistently wound, non-empty surface (turned outward if it
    was inside out); ValueError saying what is wrong otherwise."""
    if mesh.is_empty or len(mesh.faces) == 0:
        raise ValueError(f"{where}: the mesh is empty (no faces)")
    if not mesh.is_winding_consistent:
        raise ValueError(f"{where}: the mesh is not manifold: its faces are not consistently "
                         "wound (a non-manifold edge or flipped faces)")
    if not mesh.is_watertight:
        import trimesh

        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise ValueError(f"{where}: the mesh is not watertight ({open_edges} edges belong to one "
                         "face only: holes); give the object `repair: true` (MeshFix closes "
                         "it) or close it yourself, e.g. in Blender")
    if mesh.volume < 0:
        mesh = mesh.copy()
        mesh.invert()
    if not mesh.volume > 0:
        raise ValueError(f"{where}: the mesh encloses no volume")
    return mesh


def repair_mesh(mesh, where: str):
    """(mesh, note): a mesh that is not a closed, consistently wound surface (a scan with
    holes, a model with flipped or non-manifold faces) closed by MeshFix (`pymeshfix`, Attene's
    MeshFix: holes filled, non-manifold and self-intersecting faces removed and re-filled; its
    largest connected component kept); `note` says what was done ('' where the mesh was
    closed already and is returned as it is). The repaired surface is MeshFix's guess at the
    missing one: its volume (and so a mass from a density) is the note's to check."""
    import trimesh

    if mesh.is_empty or len(mesh.faces) == 0:
        raise ValueError(f"{where}: the mesh is empty (no faces)")
    if mesh.is_watertight and mesh.is_winding_consistent:
        return mesh, ""
    try:
        import pymeshfix
    except ImportError:
        raise ValueError(f"{where}: `repair: true` needs MeshFix: pip install pymeshfix") from None
    open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
    mf = pymeshfix.MeshFix(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32))
    mf.repair()
    out = trimesh.Trimesh(np.asarray(mf.points, float), np.asarray(mf.faces, np.int64),
                          process=True)
    if out.is_empty or len(out.faces) == 0:
        raise ValueError(f"{where}: MeshFix could not close the mesh (nothing was left)")
    parts = len(mesh.split(only_watertight=False)) if len(mesh.faces) < 200_000 else 1
    note = (f"repaired by MeshFix: {open_edges} open edges, {len(mesh.faces)} -> "
            f"{len(out.faces)} faces" + (f", {parts - 1} smaller components dropped"
                                          if parts > 1 else ""))
    return out, note


def check_size(extent: np.ndarray, where: str, scale: float) -> None:
    """Refuse an object larger than `MAX_SIZE` (most often a mesh in millimetres)."""
    big = float(np.max(extent))
    if big > MAX_SIZE:
        hint = (f"; a mesh in millimetres needs scale: {0.001 * scale:g}" if big > 10 * MAX_SIZE
                else "")
        raise ValueError(f"{where}: the object is {big:.3g} m across (scale {scale:g}), larger "
                         f"than {MAX_SIZE} m{hint}")


# ---------------------------------------------------------------- convex parts


@dataclasses.dataclass(frozen=True)
class Decomposition:
    """Convex parts of one mesh.

    Fields:
      parts: tuple of (n_i, 3) float64 vertex arrays, n_i <= max_vertices, each the vertices
        of a convex part (MuJoCo takes the hull of a mesh given by vertices only), in the
        mesh's frame, metres.
      convex: True when the mesh was convex already (one part, no CoACD).
      from_cache: True when the parts were read from the cache.
      seconds: process CPU time of this call [s] (CoACD is multi-threaded: see the benchmark).
      volume_kept: sum of the reduced parts' hull volumes / sum of CoACD's hull volumes.
    """

    parts: tuple
    convex: bool
    from_cache: bool
    seconds: float
    volume_kept: float

    @property
    def n_parts(self) -> int:
        return len(self.parts)


@dataclasses.dataclass(frozen=True)
class DecompositionParams:
    """CoACD settings and the part caps (module docstring: why these values)."""

    max_parts: int = MAX_PARTS
    max_vertices: int = objects._MAX_MESH_VERTS
    threshold: float = 0.05
    resolution: int = 1000
    mcts_iterations: int = 20
    mcts_nodes: int = 10
    mcts_max_depth: int = 2
    seed: int = 0

    def __post_init__(self):
        if not (isinstance(self.max_parts, int) and self.max_parts >= 1):
            raise ValueError(f"max_parts must be an int >= 1, got {self.max_parts!r}")
        if not (isinstance(self.max_vertices, int) and 4 <= self.max_vertices):
            raise ValueError(f"max_vertices must be an int >= 4, got {self.max_vertices!r}")


def _volume(points: np.ndarray) -> float:
    return float(scipy.spatial.ConvexHull(points).volume)


def reduce_hull(points: np.ndarray, max_vertices: int) -> np.ndarray:
    """The vertices (k, 3), k <= max_vertices, of a convex part inside the hull of `points`:
    the hull's vertices, less those whose removal loses the least volume (module docstring)."""
    pts = np.asarray(points, float)
    v = pts[scipy.spatial.ConvexHull(pts).vertices]
    while len(v) > max_vertices:
        hull = scipy.spatial.ConvexHull(v)
        vol = hull.volume
        loss = np.array([vol - _volume(np.delete(v, i, axis=0)) for i in range(len(v))])
        neighbours = [set() for _ in range(len(v))]
        for a, b, c in hull.simplices:
            neighbours[a] |= {b, c}
            neighbours[b] |= {a, c}
            neighbours[c] |= {a, b}
        budget = max(1, min(len(v) - max_vertices, len(v) // 4))
        drop, blocked = [], set()
        for i in np.argsort(loss, kind="stable"):
            if i in blocked:
                continue
            drop.append(i)
            blocked |= neighbours[i] | {i}
            if len(drop) == budget:
                break
        v = np.delete(v, drop, axis=0)
        v = v[scipy.spatial.ConvexHull(v).vertices]
    return v


def mesh_digest(mesh, params: DecompositionParams) -> str:
    """SHA-256 (hex) of the mesh geometry and every decomposition parameter: the cache key."""
    h = hashlib.sha256()
    h.update(f"v{_CACHE_VERSION};{dataclasses.astuple(params)}".encode())
    h.update(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
    return h.hexdigest()


def _run_coacd(mesh, params: DecompositionParams) -> list[np.ndarray]:
    """CoACD's convex parts of `mesh`: a list of (n, 3) vertex arrays (one call, uncached)."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)),
        threshold=params.threshold, max_convex_hull=params.max_parts, preprocess_mode="off",
        resolution=params.resolution, mcts_iterations=params.mcts_iterations,
        mcts_nodes=params.mcts_nodes, mcts_max_depth=params.mcts_max_depth,
        seed=params.seed)
    return [np.asarray(v, float) for v, _ in parts]


def is_convex(mesh) -> bool:
    """True when the mesh holds at least `CONVEX_RATIO` of its convex hull's volume."""
    return bool(mesh.volume >= CONVEX_RATIO * mesh.convex_hull.volume)


def decompose(mesh, params: DecompositionParams | None = None, *, cache: bool = True
              ) -> Decomposition:
    """Convex parts of a checked mesh (`check_mesh`): one part if it is convex, else CoACD's
    parts, each reduced to `params.max_vertices` (module docstring), read from and written to
    the cache (`cache_dir()`) unless `cache` is False."""
    params = params or DecompositionParams()
    t0 = time.process_time()
    path = cache_dir() / f"{mesh_digest(mesh, params)}.npz"
    if cache and path.is_file():
        try:
            z, head = npzfile.read(path, "a decomposition", legacy=_CACHE_KEYS)
            parts = tuple(z[f"part{i}"] for i in range(int(head["n_parts"])))
            return Decomposition(parts, bool(head["convex"]), True, time.process_time() - t0,
                                 float(head["volume_kept"]))
        except (KeyError, ValueError):
            pass  # a damaged file: decompose again and overwrite it
    convex = is_convex(mesh)
    # max_parts 1 is the mesh's hull, as MuJoCo would collide it undecomposed
    raw = ([np.asarray(mesh.vertices, float)] if convex or params.max_parts == 1
           else _run_coacd(mesh, params))
    parts = tuple(reduce_hull(p, params.max_vertices) for p in raw)
    kept = sum(_volume(p) for p in parts) / sum(_volume(p) for p in raw)
    if cache:
        npzfile.write(path, {f"part{i}": p for i, p in enumerate(parts)},
                      {"format": "mjxgrasp.sim.meshes.decomposition", "version": 1,
                       "n_parts": len(parts), "convex": bool(convex),
                       "volume_kept": float(kept)}, compress=False)
    return Decomposition(parts, convex, False, time.process_time() - t0, float(kept))


# ---------------------------------------------------------------- MjSpec objects


def footprint_offset(lo, hi) -> np.ndarray:
    """(3,) the translation that puts a shape with bounds lo, hi (3,) on its footprint: the
    centre of its xy bounding box at the origin, its lowest point at z = 0."""
    return np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])


def frame_mesh(mesh, scale: float = 1.0, rpy_deg=(0.0, 0.0, 0.0)):
    """A copy of `mesh` scaled, rotated by R = Rz(yaw) Ry(pitch) Rx(roll) (degrees), and moved
    so that the centre of its xy bounding box is at the origin and its lowest point at z = 0:
    the object frame of `objects` (body origin at the footprint centre on the table)."""
    from mjxgrasp.frames import rpy_to_matrix

    m = mesh.copy()
    m.apply_scale(float(scale))
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(np.radians(np.asarray(rpy_deg, float)))
    m.apply_transform(T)
    c = footprint_offset(*m.bounds)
    m.apply_translation(c)
    T[:3, 3] = c
    m.metadata["body_from_file"] = T  # the file's frame (scaled: metres) in the object frame
    return m


@dataclasses.dataclass(frozen=True, eq=False)
class MeshShape:
    """One rigid piece of an object: a visual surface and its collision parts.

    Fields:
      vertices, faces: (V, 3) float m and (F, 3) int of the drawn surface (object frame);
        None draws the collision parts themselves (a primitive or a convex mesh).
      parts: tuple of collision parts, each ('mesh', (n, 3) vertices) or a primitive
        ('box', half (3,), pos (3,), quat (4,)), ('sphere', radius, pos), ('capsule', radius,
        p0 (3,), p1 (3,)).
      hidden: the parts are not drawn even without a surface (an object file whose visual
        geoms are other shapes).
    """

    vertices: np.ndarray | None
    faces: np.ndarray | None
    parts: tuple
    hidden: bool = False


def _part_volume(part) -> float:
    kind = part[0]
    if kind == "mesh":
        return _volume(part[1])
    if kind == "box":
        return 8.0 * float(np.prod(part[1]))
    if kind == "sphere":
        return 4.0 / 3.0 * math.pi * part[1] ** 3
    if kind == "capsule":
        r, length = part[1], float(np.linalg.norm(np.subtract(part[3], part[2])))
        return math.pi * r * r * length + 4.0 / 3.0 * math.pi * r ** 3
    raise ValueError(f"unknown part kind {kind!r}")


def _part_points(part) -> np.ndarray:
    """Points whose bounding box bounds the part (object frame)."""
    kind = part[0]
    if kind == "mesh":
        return np.asarray(part[1], float)
    if kind == "box":
        half, pos, quat = (np.asarray(x, float) for x in part[1:])
        R = np.zeros(9)
        import mujoco

        mujoco.mju_quat2Mat(R, quat)
        s = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])
        return pos + (s * half) @ R.reshape(3, 3).T
    if kind == "sphere":
        r, pos = part[1], np.asarray(part[2], float)
        return pos + r * np.vstack([np.eye(3), -np.eye(3)])
    r, p0, p1 = part[1], np.asarray(part[2], float), np.asarray(part[3], float)
    return np.vstack([p + r * s for p in (p0, p1) for s in np.vstack([np.eye(3), -np.eye(3)])])


def shape_extent(shapes) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)) bounding box of the shapes' drawn surfaces and parts, m."""
    pts = [np.asarray(s.vertices, float) for s in shapes if s.vertices is not None]
    pts += [_part_points(p) for s in shapes for p in s.parts]
    pts = np.vstack(pts)
    return pts.min(0), pts.max(0)


def mesh_kind(name: str, shapes, *, mass: float, friction, rgba=None, material=None,
              description: str = "") -> objects.ObjectKind:
    """An `objects.ObjectKind` of rigid `shapes` (MeshShape) in the object frame (origin at
    the footprint centre, z = 0 the table), accepted wherever a kind name is.

    Each shape's surface is a visual-only mesh in `GROUP_OBJECT` (contype = conaffinity = 0,
    no mass); its parts collide in `GROUP_COLLISION` with the object's friction, condim 3,
    margin 0, the collision bits of `objects` and `mass` spread over them by volume. A shape
    without a surface is drawn by its parts (`GROUP_OBJECT`)."""
    lo, hi = shape_extent(shapes)
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    info = objects.ObjectInfo(name, float(mass), float(hi[2]),
                              float(np.linalg.norm(corners, axis=1).max()),
                              tuple(float(f) for f in friction), description or name)
    rgba = None if rgba is None else tuple(float(c) for c in rgba)

    def build(b) -> None:
        k = 0
        for si, s in enumerate(shapes):
            drawn = s.vertices is not None
            if drawn:
                b.surface(f"visual{si}", s.vertices, s.faces, rgba=rgba, material=material)
            for p in s.parts:
                kw = dict(rgba=rgba, material=None if drawn else material,
                          base=bool(_part_points(p)[:, 2].min() < 1e-3), volume=_part_volume(p))
                if p[0] == "mesh":
                    g = b.hull(f"part{k:02d}", p[1], **kw)
                elif p[0] == "box":
                    g = b.box(f"part{k:02d}", p[1], p[2], rgba=rgba, material=kw["material"],
                              base=kw["base"])
                    g.quat = np.asarray(p[3], float)
                elif p[0] == "sphere":
                    g = b.sphere(f"part{k:02d}", p[1], p[2], rgba=rgba,
                                 material=kw["material"], base=kw["base"])
                else:
                    g = b.capsule(f"part{k:02d}", p[2], p[3], p[1], rgba=rgba,
                                  material=kw["material"], base=kw["base"])
                if drawn or s.hidden:
                    g.group = objects.GROUP_COLLISION
                k += 1

    return objects.ObjectKind(info, build)


# ---------------------------------------------------------------- test and example meshes


def lathe(profile, n: int = 32):
    """(vertices (V, 3), faces (F, 3)) of a closed surface of revolution about z.

    `profile`: a list of (r, z) visited in order, starting and ending on the axis (r = 0, a
    single vertex there); the surface is outward when the profile runs from the bottom
    centre outward and up (counter-clockwise in the (r, z) half plane seen from +y... the
    winding is fixed by `_closed` anyway). n: segments around the axis; vertex i of a ring is
    at angle 2 pi (i + 1/2) / n (a segment is centred on angle 0, where `mug` fits its
    handle)."""
    verts, rings = [], []
    ang = 2 * np.pi * (np.arange(n) + 0.5) / n
    for r, z in profile:
        if r == 0:
            rings.append([len(verts)])
            verts.append([0.0, 0.0, z])
        else:
            rings.append(list(range(len(verts), len(verts) + n)))
            verts += [[r * math.cos(t), r * math.sin(t), z] for t in ang]
    return np.array(verts, float), rings


def _ring_faces(rings, n, skip=frozenset()):
    faces = []
    for k in range(len(rings) - 1):
        a, b = rings[k], rings[k + 1]
        if len(a) == 1:
            faces += [[a[0], b[(i + 1) % n], b[i]] for i in range(n)]
        elif len(b) == 1:
            faces += [[a[i], a[(i + 1) % n], b[0]] for i in range(n)]
        else:
            for i in range(n):
                if (k, i) not in skip:
                    j = (i + 1) % n
                    faces += [[a[i], a[j], b[j]], [a[i], b[j], b[i]]]
    return faces


def _closed(verts, faces):
    import trimesh

    m = trimesh.Trimesh(np.asarray(verts, float), np.asarray(faces, np.int64), process=True)
    trimesh.repair.fix_normals(m)
    return m


def mug(radius: float = 0.04, wall: float = 0.004, height: float = 0.095, floor: float = 0.006,
        handle=(0.025, 0.080), reach: float = 0.030, bar: float = 0.005, n: int = 32,
        arc: int = 12):
    """A mug (trimesh.Trimesh, metres): a cylindrical cup of outer `radius`, `wall` thick,
    `height` high with a `floor`, and a D-shaped handle along +x whose bar (square section,
    one wall segment wide, 2 `bar` high) leaves the wall at heights handle[1] (top) and
    handle[0] (bottom) and reaches `reach` past the wall. One closed genus-1 surface: the
    handle's ends are the wall's own quads at angle 0."""
    za, zb = handle
    if not (floor < za - bar and za + bar < zb - bar and zb + bar < height):
        raise ValueError("mug: the handle must fit between the floor and the rim")
    keep = {za - bar, za + bar, zb - bar, zb + bar}
    levels = sorted(keep | {float(z) for z in np.linspace(0, height, 9)})
    lv = [0.0]
    for z in levels[1:]:
        if z - lv[-1] < 0.002:  # merge near levels, keeping the handle's and the rim
            if lv[-1] in keep or lv[-1] == 0.0:
                continue
            lv[-1] = z
        else:
            lv.append(z)
    if lv[-1] != height:
        lv[-1] = height
    profile = [(0, 0.0)] + [(radius, z) for z in lv] + [(radius - wall, height),
                                                        (radius - wall, floor), (0, floor)]
    verts, rings = lathe(profile, n)
    ka, kb = lv.index(za - bar) + 1, lv.index(zb - bar) + 1  # ring index of the lower edge
    faces = _ring_faces(rings, n, skip={(ka, n - 1), (kb, n - 1)})
    verts = [list(v) for v in verts]

    def quad(k):  # the wall quad at angle 0: (lower y-, lower y+, upper y-, upper y+)
        return rings[k][n - 1], rings[k][0], rings[k + 1][n - 1], rings[k + 1][0]

    qa, qb = quad(ka), quad(kb)
    x0, w = radius * math.cos(math.pi / n), radius * math.sin(math.pi / n)
    zc, rr = (za + zb) / 2, (zb - za) / 2
    c = reach - rr
    path = [((x0 + c * i / 3, zb), (0.0, 1.0)) for i in range(1, 4)]
    path += [((x0 + c + rr * math.cos(a), zc + rr * math.sin(a)), (math.cos(a), math.sin(a)))
             for a in np.linspace(math.pi / 2, -math.pi / 2, arc)[1:-1]]
    path += [((x0 + c * i / 3, za), (0.0, -1.0)) for i in range(3, 0, -1)]
    tube = [[qb[2], qb[3], qb[1], qb[0]]]  # outer y-, outer y+, inner y+, inner y-
    for (x, z), (nx, nz) in path:
        base = len(verts)
        verts += [[x + bar * nx, -w, z + bar * nz], [x + bar * nx, w, z + bar * nz],
                  [x - bar * nx, w, z - bar * nz], [x - bar * nx, -w, z - bar * nz]]
        tube.append([base, base + 1, base + 2, base + 3])
    tube.append([qa[0], qa[1], qa[3], qa[2]])
    for a, b in zip(tube, tube[1:]):
        for i in range(4):
            j = (i + 1) % 4
            faces += [[a[i], b[i], b[j]], [a[i], b[j], a[j]]]
    return _closed(verts, faces)


def bowl(radius: float = 0.07, height: float = 0.05, wall: float = 0.004, foot: float = 0.035,
         n: int = 32, k: int = 8):
    """A bowl (trimesh.Trimesh, metres): a flat foot of radius `foot` and a wall `wall` thick
    curving up to the rim of outer `radius` at `height` (a quarter ellipse)."""
    outer = [(foot + (radius - foot) * math.sin(t), height * (1 - math.cos(t)))
             for t in np.linspace(0, math.pi / 2, k)]
    inner = [(max(foot - wall, 1e-3) + (radius - wall - max(foot - wall, 1e-3)) * math.sin(t),
              wall + (height - wall) * (1 - math.cos(t)))
             for t in np.linspace(math.pi / 2, 0, k)]
    profile = [(0, 0.0)] + outer + inner + [(0, wall)]
    verts, rings = lathe(profile, n)
    return _closed(verts, _ring_faces(rings, n))


def cylinder_points(radius: float, height: float, n: int = 16) -> np.ndarray:
    """(2 n, 3) vertices of an n-gon prism circumscribing a cylinder standing on z = 0 (MJX has
    no cylinder-box collider, SPEC section 9: a cylinder collides as this convex mesh)."""
    ring = objects.ngon(radius, n)
    return np.vstack([np.column_stack([ring, np.full(n, z)]) for z in (0.0, height)])
