"""Mesh objects that collide as themselves: load, check, decompose into convex parts, cache.

MuJoCo (C and MJX) collides a mesh geom as its convex hull: a mug's hull has no inside and no
gap under its handle. A concave mesh is therefore split into convex parts with CoACD
(Wei et al., SIGGRAPH 2022, `pip install coacd`); the original mesh is drawn as a visual-only
geom and the parts collide (`mesh_kind`, following `objects`' conventions).

Choices (none of them is given by the papers, which use no meshes):
- Checks (`check_mesh`, `diagnose`): a mesh must be non-empty, closed (every edge shared by
  exactly two faces) and consistently wound, so that its volume (and mass from a density) is
  defined: CoACD and MuJoCo's inertia both need a closed surface. Anything else is refused
  with what is wrong and how much: holes (open edges, of one face only, and the loops they
  make), non-manifold edges (shared by more than two faces), faces wound against their
  neighbours (the smaller side of each component), and the number of components (pieces
  connected through edges). A mesh wholly inside out (negative volume: every face wound
  inward, as a mirrored export is) is turned outward and `scenes --check` says so: its
  surface is unambiguous, only its winding is reversed. A closed component inside out among
  outward ones is a cavity where it lies inside another component (kept), an error elsewhere.
  Several closed components are one rigid body (said so); overlapping components count
  their overlap twice in the volume.
- Repairs (`repair_mesh`, `repair: true`): MeshFix keeps only the largest connected piece of
  what it is given, so each component that is not closed is repaired on its own and the
  closed ones are kept as they are (a mug's separate handle survives). A repair is judged
  against the component before it: its bounding box must stay within `REPAIR_BOX` (5 %) of
  the component's size on every side, the volume of its convex hull within `REPAIR_HULL`
  (10 %; an open surface encloses no volume, its hull's is defined) and at least
  `REPAIR_FACES` (half) of its distinct faces must remain (hole filling adds faces, MeshFix
  discarding a surface removes them). A component MeshFix empties or changes beyond these is
  refused, naming it, its size and the numbers before and after: a 956-face can MeshFix made
  4 faces is an error, not a 0 g object.
- Time limits (`tools`): CoACD and MeshFix run in a child process that is killed after
  `COACD_SECONDS` + `COACD_SECONDS_PER_FACE` x faces (60 s + 3 ms a face: 2.5 x the slowest
  measured run, 101 s for 65 792 faces) and `MESHFIX_SECONDS` + 1 ms a face;
  `$MJXGRASP_COACD_TIMEOUT` / `$MJXGRASP_MESHFIX_TIMEOUT` (seconds) override them. CoACD that
  does not finish (or crashes) is run once more on the mesh perturbed by at most `JITTER`
  (1e-6) of its size (0.1 um on 10 cm: degenerate exact alignments, as of a low-poly mesh
  turned by exactly 90 deg, become generic) with seed + 1; if that fails too the object
  collides as its convex hull (as MuJoCo would collide it undecomposed), `scenes --check`
  says so, and the failure is cached like a result, so the next build does not wait again
  (a timed-out one is retried only under a longer limit). MeshFix has no fallback: a repair
  that does not finish is an error.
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
- Vertices per flat face: MJX merges a hull's coplanar triangles into polygons of at most
  `MAX_FACE_VERTICES` (20, its `_MAX_HULL_FACE_VERTICES`) vertices; a longer one is warned
  of ("a coplanar face with more than 20 vertices") and cut to every k-th vertex, so MJX and
  C would collide different shapes. Every mesh part of `mesh_kind` (CoACD's, a convex mesh's
  hull, a scene file's cylinder, an object file's mesh) goes through `cap_face_vertices`:
  where a face is over the cap, its vertex whose removal loses the least hull volume goes,
  one a face a round, until none is (a 24-gon cone keeps 98.9 % of its volume); the mass stays
  the object's, spread by the parts' volumes after the cap. A part with no such face is
  passed on as it is (none of `examples/` has one: their models are unchanged), so the cap
  lives outside the cached decomposition (`volume_kept` does not count it).
- Thin parts: a convex part narrower than `MIN_PART_WIDTH` (2 mm; the built-in cup's wall is
  4 mm) in some direction is a contact a fingertip can cross within a few steps, and a flat
  part (zero width: a bent plate's facet, a card) has no volume to give it mass or inertia.
  `thicken_part` stretches such a part about its mid-plane along its thinnest direction (the
  exact width of a convex polytope: over its facet normals and the directions across every
  pair of its edges) until it is `MIN_PART_WIDTH` wide; a flat part is extruded by +-1 mm
  along its plane's normal (its outline, at most 16 vertices, else refused: a part of more
  would exceed the vertex cap). The drawn surface is not changed; `scenes --check` says how
  many parts were thickened. The mass stays the object's; only its spread over the parts moves.
- Cache: parts are stored on disk as `.npz` under `cache_dir()` (`$MJXGRASP_CACHE/coacd`,
  default `~/.cache/mjxgrasp/coacd`), keyed by the SHA-256 of the mesh as decomposed (its
  float64 vertices and int faces, after scale and rotation) and every decomposition
  parameter, so a second build of the same scene runs no CoACD. Files are written under a
  temporary name and renamed (two processes at once both write the same file).
- Sizes (`check_size`): an object must be `MIN_SIZE` (5 mm) to `MAX_SIZE` (1.5 m) across;
  outside, the error gives the scale that makes it a plausible object (1 to 50 cm) if its
  file is in millimetres, centimetres or inches read as metres (or 1000 x too small: a file
  in metres given `scale: 0.001`), else the power of ten nearest 10 cm.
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
from mjxgrasp.scene import objects

MAX_PARTS = 16  # default cap of convex parts per object
MESH_SCENE = "mjxgrasp_mesh_objects"  # numeric of a spec holding a mesh object (`mesh_kind`)
MAX_FACE_VERTICES = 20  # vertices of one flat face of a part (MJX's _MAX_HULL_FACE_VERTICES)
MIN_PART_WIDTH = 0.002  # m, the thinnest collision part (thinner ones are thickened)
CONVEX_RATIO = 0.99  # mesh volume / hull volume at or above which a mesh is one part
MAX_SIZE = 1.5  # m, largest extent of an object (bigger: a mesh in millimetres?)
MIN_SIZE = 0.005  # m, smallest largest extent (smaller: a scale given twice?)
HINT_SIZES = (0.01, 0.5)  # m, a scale hint makes the object this size across
REPAIR_BOX = 0.05  # a repaired component's bounding box moves by at most this of its size
REPAIR_HULL = 0.10  # ... its hull volume by at most this fraction
REPAIR_FACES = 0.5  # ... and it keeps at least this fraction of its distinct faces
COACD_SECONDS, COACD_SECONDS_PER_FACE = 60.0, 0.003  # CoACD's time limit
MESHFIX_SECONDS, MESHFIX_SECONDS_PER_FACE = 60.0, 0.001  # MeshFix's
JITTER = 1e-6  # of the size: the perturbation of CoACD's retry
_COACD = ("mjxgrasp.scene.tools", "coacd_parts")  # (module, function) run under the time limit
_MESHFIX = ("mjxgrasp.scene.tools", "meshfix")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
_CACHE_VERSION = 1  # bump when the cached layout or the reduction changes
_CACHE_KEYS = ("n_parts", "convex", "volume_kept")  # 0-d arrays of a file from before its header


def cache_dir() -> Path:
    """Folder of cached decompositions: `$MJXGRASP_CACHE/coacd`, else `~/.cache/mjxgrasp/coacd`."""
    root = os.environ.get("MJXGRASP_CACHE")
    return Path(root if root else Path.home() / ".cache" / "mjxgrasp") / "coacd"


# ---------------------------------------------------------------- loading and checks


def load_mesh(path, where: str = "", notes: list | None = None):
    """A trimesh.Trimesh from a mesh file (OBJ, STL, PLY, GLB/glTF, OFF); a file holding a
    scene (GLB) is flattened into one mesh with its node transforms (appended to `notes`
    when it held several meshes). ValueError naming `where` (e.g. 'scene.yaml:
    objects[2].mesh') and the file on anything unreadable."""
    import trimesh

    where = f"{where}: " if where else ""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{where}{path}: is a folder, not a mesh file")
    if not path.is_file():
        raise FileNotFoundError(f"{where}{path}: no such file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"{where}{path}: unknown mesh type {path.suffix!r}; use one of "
                         f"{', '.join(MESH_SUFFIXES)}")
    try:
        # as trimesh.load(force="mesh"), keeping the count of the meshes it joins
        pieces = [g for g in trimesh.load_scene(str(path), process=True).dump()
                  if isinstance(g, trimesh.Trimesh)]
        mesh = trimesh.util.concatenate(pieces)
    except Exception as e:  # trimesh raises many kinds for a broken file
        raise ValueError(f"{where}{path}: cannot read the mesh ({type(e).__name__}: {e})") from None
    if not isinstance(mesh, trimesh.Trimesh) or not pieces:
        raise ValueError(f"{where}{path}: no triangle mesh in the file")
    if len(pieces) > 1 and notes is not None:
        names = sorted(str(g.metadata.get("name", "?")) for g in pieces)
        shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
        notes.append(f"the file holds {len(pieces)} meshes ({shown}): joined into one rigid "
                     "body")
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


@dataclasses.dataclass(frozen=True)
class Diagnosis:
    """What is wrong with a mesh's surface (`diagnose`).

    Fields:
      faces: triangles; open_edges: edges of one face only; holes: the loops the open edges
      make; nonmanifold_edges: edges shared by more than two faces; misoriented_edges: edges
      of two faces that run along them the same way; flipped_faces: faces wound against
      their neighbours (per component, the smaller of the two orientations); components:
      pieces connected through edges; labels: (F,) each face's component.
    """

    faces: int
    open_edges: int
    holes: int
    nonmanifold_edges: int
    misoriented_edges: int
    flipped_faces: int
    components: int
    labels: np.ndarray = dataclasses.field(repr=False, compare=False)

    @property
    def closed(self) -> bool:
        """A closed, consistently wound surface."""
        return not (self.open_edges or self.nonmanifold_edges or self.misoriented_edges)

    def problems(self) -> str:
        """The problems in words with their counts ('' where it is closed)."""
        out = []
        if self.open_edges:
            out.append(f"{_n(self.holes, 'hole')} ({_n(self.open_edges, 'open edge')}, of "
                       "one face only)")
        if self.nonmanifold_edges:
            out.append(f"{_n(self.nonmanifold_edges, 'non-manifold edge')} (each shared by "
                       "more than two faces)")
        if self.misoriented_edges:
            out.append(f"{_n(self.flipped_faces, 'flipped face')} (wound against their "
                       f"neighbours: {_n(self.misoriented_edges, 'edge')})")
        if out and self.components > 1:
            out.append(f"in {self.components} components")
        return ", ".join(out)


def _n(k: int, what: str) -> str:
    return f"{k} {what}{'s' * (k != 1)}"


def _edge_groups(faces: np.ndarray):
    """(directed edges (3F, 2), the group of each (its undirected edge), group sizes)."""
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inv, counts = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True,
                               return_counts=True)
    return e, inv.ravel(), counts


def diagnose(mesh) -> Diagnosis:
    """Holes, non-manifold edges, flipped faces and components of `mesh` (`Diagnosis`)."""
    import scipy.sparse
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    faces = np.asarray(mesh.faces, np.int64)
    nf = len(faces)
    if nf == 0:
        return Diagnosis(0, 0, 0, 0, 0, 0, 0, np.zeros(0, np.int64))
    e, inv, counts = _edge_groups(faces)
    ng = len(counts)
    face_of = np.repeat(np.arange(nf), 3)
    # components: faces joined through any shared edge (manifold or not)
    g = scipy.sparse.coo_matrix((np.ones(3 * nf), (face_of, nf + inv)), shape=(nf + ng,) * 2)
    _, lab = connected_components(g, directed=False)
    labels = np.unique(lab[:nf], return_inverse=True)[1].ravel()
    n_comp = int(labels.max()) + 1
    # holes: loops of the open edges (connected sets of them)
    open_rows = np.flatnonzero(counts[inv] == 1)
    holes = 0
    if len(open_rows):
        oe = e[open_rows]
        verts, idx = np.unique(oe, return_inverse=True)
        idx = idx.reshape(-1, 2)
        hg = scipy.sparse.coo_matrix((np.ones(len(idx)), (idx[:, 0], idx[:, 1])),
                                     shape=(len(verts),) * 2)
        holes = int(connected_components(hg, directed=False)[0])
    # manifold edges: its two directed edges run opposite ways when the faces agree
    order = np.argsort(inv, kind="stable")
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pair = np.flatnonzero(counts == 2)
    a, b = order[start[pair]], order[start[pair] + 1]
    same = e[a, 0] == e[b, 0]
    flipped = 0
    if same.any():
        # 2-colour each component by orientation: across an edge the faces agree (0) or not
        fa, fb = face_of[a], face_of[b]
        par = scipy.sparse.coo_matrix((same.astype(np.int8) + 1, (fa, fb)), shape=(nf, nf))
        par = (par + par.T).tocsr()  # 1: the faces agree, 2: they do not
        parity = np.full(nf, -1, np.int8)
        # patch by patch (faces joined through manifold edges)
        while (parity < 0).any():
            seed = int(np.argmax(parity < 0))
            bfs, pred = breadth_first_order(par, seed, directed=False)
            w = np.clip(np.asarray(par[pred[bfs[1:]], bfs[1:]]).ravel() - 1, 0, 1)
            parity[seed] = 0
            for node, p, flip in zip(bfs[1:].tolist(), pred[bfs[1:]].tolist(), w.tolist()):
                parity[node] = parity[p] ^ flip
            side = parity[bfs]
            flipped += int(min((side == 1).sum(), (side == 0).sum()))
    return Diagnosis(nf, len(open_rows), holes, int((counts > 2).sum()), int(same.sum()),
                     flipped, n_comp, labels)


def _signed_volumes(mesh, labels: np.ndarray, n: int) -> np.ndarray:
    """(n,) the signed volume each component encloses (closed components)."""
    t = np.asarray(mesh.vertices, float)[np.asarray(mesh.faces)]
    v = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])) / 6.0
    return np.bincount(labels, weights=v, minlength=n)


def _winding_number(point, triangles: np.ndarray) -> float:
    """The winding number of the closed surface `triangles` (F, 3, 3) about `point`
    (van Oosterom and Strackee's solid angles): 1 inside an outward surface, 0 outside."""
    r = np.asarray(triangles, float) - np.asarray(point, float)
    a, b, c = r[:, 0], r[:, 1], r[:, 2]
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
           + np.einsum("ij,ij->i", c, a) * lb)
    return float(np.sum(2.0 * np.arctan2(num, den)) / (4.0 * np.pi))


def _cm(extent) -> str:
    return " x ".join(f"{100 * v:.1f}" for v in extent) + " cm"


def _component_name(sub, i: int, n: int) -> str:
    return f"component {i + 1} of {n} ({_n(len(sub.faces), 'face')}, {_cm(sub.extents)})"


def check_mesh(mesh, where: str, notes: list | None = None):
    """`mesh` if it is a closed, consistently wound, non-empty surface (turned outward if it
    was wholly inside out, which is appended to `notes`, as several components are);
    ValueError saying what is wrong, with counts, otherwise (module docstring)."""
    if mesh.is_empty or len(mesh.faces) == 0:
        raise ValueError(f"{where}: the mesh is empty (no faces)")
    d = diagnose(mesh)
    if not d.closed:
        raise ValueError(f"{where}: the mesh is not a closed, consistently wound surface: "
                         f"{d.problems()}; give the object `repair: true` (MeshFix closes "
                         "it) or fix it yourself, e.g. in Blender")
    vols = _signed_volumes(mesh, d.labels, d.components)
    if np.all(vols < 0):
        mesh = mesh.copy()
        mesh.invert()
        vols = -vols
        if notes is not None:
            notes.append("turned outward: every face was wound inward (an inside-out file)")
    elif np.any(vols < 0):
        tris = np.asarray(mesh.triangles)
        for c in np.flatnonzero(vols < 0):
            first = np.asarray(mesh.faces)[d.labels == c][0, 0]
            others = tris[(d.labels != c) & (vols[d.labels] > 0)]
            if _winding_number(mesh.vertices[first], others) < 0.5:  # not a cavity
                sub = mesh.submesh([np.flatnonzero(d.labels == c)], append=True)
                raise ValueError(f"{where}: {_component_name(sub, c, d.components)} is inside "
                                 "out (wound inward, and no cavity of another component); give "
                                 "the object `repair: true` or fix it, e.g. in Blender")
    if not mesh.volume > 0:
        raise ValueError(f"{where}: the mesh encloses no volume")
    if d.components > 1 and notes is not None:
        notes.append(f"{d.components} separate closed components: one rigid body")
    return mesh


def time_limit(tool: str, faces: int) -> float:
    """Seconds `tool` ('coacd' or 'meshfix') may take on a mesh of `faces` triangles
    (module docstring); `$MJXGRASP_COACD_TIMEOUT` / `$MJXGRASP_MESHFIX_TIMEOUT` override."""
    var = f"MJXGRASP_{tool.upper()}_TIMEOUT"
    if os.environ.get(var):
        try:
            v = float(os.environ[var])
        except ValueError:
            v = float("nan")
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"${var} must be a number of seconds > 0, got "
                             f"{os.environ[var]!r}")
        return v
    base, per = {"coacd": (COACD_SECONDS, COACD_SECONDS_PER_FACE),
                 "meshfix": (MESHFIX_SECONDS, MESHFIX_SECONDS_PER_FACE)}[tool]
    return base + per * faces


def _hull_volume(points) -> float:
    try:
        return _volume(np.asarray(points, float))
    except (scipy.spatial.QhullError, ValueError):  # flat or too few points
        return 0.0


def _distinct_faces(mesh) -> int:
    return len(np.unique(np.sort(np.asarray(mesh.faces), axis=1), axis=0))


def judge_repair(before, after, what: str = "it") -> str:
    """'' where `after` (MeshFix's result) is a closed surface that keeps `before`'s bounding
    box, hull volume and faces within the tolerances (module docstring); else what moved,
    with the numbers before and after (`what`: how to name the mesh)."""
    if after is None or len(after.faces) == 0:
        return f"MeshFix left nothing of {what}"
    d = diagnose(after)
    if not d.closed:
        return f"MeshFix left {what} open ({d.problems()})"
    size = float(np.max(before.extents))
    box = np.abs(after.bounds - before.bounds).max() / size if size > 0 else 0.0
    h0, h1 = _hull_volume(before.vertices), _hull_volume(after.vertices)
    f0, f1 = _distinct_faces(before), _distinct_faces(after)
    bad = (box > REPAIR_BOX or f1 < REPAIR_FACES * f0
           or not (h0 > 0 and abs(h1 / h0 - 1) <= REPAIR_HULL))
    if not bad:
        return ""
    return (f"MeshFix changed {what} beyond the tolerances (bounding box within "
            f"{100 * REPAIR_BOX:g} % of its size, hull volume within {100 * REPAIR_HULL:g} %, "
            f"at least {100 * REPAIR_FACES:g} % of the faces): bounding box "
            f"{_cm(before.extents)} -> {_cm(after.extents)}, faces {f0} -> {f1}, hull volume "
            f"{1e6 * h0:.1f} -> {1e6 * h1:.1f} cm3")


def repair_mesh(mesh, where: str):
    """(mesh, note): a mesh that is not a closed, consistently wound surface (a scan with
    holes, a model with flipped or non-manifold faces) closed by MeshFix (`pymeshfix`,
    Attene's MeshFix: holes filled, non-manifold and self-intersecting faces removed and
    re-filled), each component on its own, the closed components kept as they are; each
    repair judged (`judge_repair`; module docstring). `note` says what was done ('' where
    the mesh was closed already and is returned as it is). ValueError naming every component
    that would be lost or changed beyond the tolerances, and on MeshFix's time limit."""
    import importlib.util

    import trimesh

    from mjxgrasp.scene import tools

    if mesh.is_empty or len(mesh.faces) == 0:
        raise ValueError(f"{where}: the mesh is empty (no faces)")
    d = diagnose(mesh)
    if d.closed:
        return mesh, ""
    if importlib.util.find_spec("pymeshfix") is None:
        raise ValueError(f"{where}: `repair: true` needs MeshFix: pip install pymeshfix")
    n = d.components
    if n == 1:
        subs = [mesh]
    else:
        subs = mesh.submesh([np.flatnonzero(d.labels == c) for c in range(n)], append=False,
                            only_watertight=False)
    open_ = [i for i, s in enumerate(subs) if not diagnose(s).closed]
    limit = time_limit("meshfix", len(mesh.faces))
    try:
        fixed = tools.run(*_MESHFIX, ([(np.asarray(subs[i].vertices, float),
                                        np.asarray(subs[i].faces, np.int64)) for i in open_],),
                          limit, "MeshFix")
    except tools.TimeLimit:
        raise ValueError(f"{where}: MeshFix did not finish in {limit:g} s "
                         "($MJXGRASP_MESHFIX_TIMEOUT); fix the mesh yourself, e.g. in "
                         "Blender") from None
    except tools.ToolError as e:
        raise ValueError(f"{where}: {e}; fix the mesh yourself, e.g. in Blender") from None
    out, refused = list(subs), []
    for i, (v, f) in zip(open_, fixed):
        rep = trimesh.Trimesh(v, f, process=True) if len(f) else None
        if n == 1:
            why = judge_repair(subs[i], rep, "the mesh")
        else:
            why = judge_repair(subs[i], rep)
            why = f"{_component_name(subs[i], i, n)}: {why}" if why else ""
        if why:
            refused.append(why)
        out[i] = rep
    if refused:
        shown = "; ".join(refused[:3]) + (f"; and {len(refused) - 3} more components"
                                          if len(refused) > 3 else "")
        lost = (f" ({len(refused)} of its {n} components would be lost or changed)"
                if n > 1 else "")
        soup = (" (its faces share no edges: an unwelded triangle soup? merge its vertices "
                "first, e.g. Blender's Merge by Distance)"
                if n > 1 and np.median([len(x.faces) for x in subs]) <= 2 else "")
        raise ValueError(f"{where}: `repair: true` refused{lost}{soup}: {shown}; fix the "
                         "mesh yourself, e.g. in Blender")
    # flipped, open or inside-out pieces are oriented by MeshFix; a closed piece inside out
    # is turned by `check_mesh` (where all are) or refused there
    result = out[0] if n == 1 else trimesh.util.concatenate(out)
    note = (f"repaired by MeshFix: {d.problems()}; {len(mesh.faces)} -> {len(result.faces)} "
            "faces")
    if n > 1:
        note += (f"; each of the {n} components on its own ({len(open_)} repaired, "
                 f"{n - len(open_)} closed already and kept)")
    return result, note


_UNITS = ((1e-3, "a file in millimetres? "), (1e-2, "a file in centimetres? "),
          (0.0254, "a file in inches? "), (1e3, "1000 x too small? "))


def _factor(f: float) -> str:
    return f"{1 / f:.4g} x too large? " if f < 1 else f"{f:.4g} x too small? "


def _metres(x: float) -> str:
    t = f"{x:.3g}"
    return f"{x:.0f}" if "e+" in t else t


def check_size(extent: np.ndarray, where: str, scale: float) -> None:
    """Refuse an object smaller than `MIN_SIZE` or larger than `MAX_SIZE` across, with the
    scales that would make it a plausible object (module docstring)."""
    big = float(np.max(extent))
    if MIN_SIZE <= big <= MAX_SIZE:
        return
    lo, hi = HINT_SIZES
    units = [(f, name) for f, name in _UNITS if lo <= big * f <= hi]
    if not units and big > 0:
        units = [(10.0 ** round(math.log10(0.1 / big)), "")]
    # the unit's name where the file's numbers are taken as they are (scale 1), else the factor
    hints = [f"{name if scale == 1 or not name else _factor(f)}scale: {scale * f:g} makes it "
             f"{100 * big * f:.3g} cm across" for f, name in units]
    what = f"larger than {MAX_SIZE:g} m" if big > MAX_SIZE else f"smaller than {MIN_SIZE:g} m"
    raise ValueError(f"{where}: the object is {_metres(big)} m across (scale {scale:g}), "
                     f"{what}" + "".join(f"; {h}" for h in hints))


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
      seconds: CPU time of this call and its CoACD process [s] (CoACD is multi-threaded:
        see the benchmark).
      volume_kept: sum of the reduced parts' hull volumes / sum of CoACD's hull volumes.
      note: '' where CoACD finished (or was not needed), else what its time limit or crash
        made of the parts (module docstring: time limits).
    """

    parts: tuple
    convex: bool
    from_cache: bool
    seconds: float
    volume_kept: float
    note: str = ""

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


def hull_face_sizes(points: np.ndarray) -> np.ndarray:
    """(F,) the number of vertices of each flat face of the convex hull of `points` (n, 3):
    coplanar triangles merged into one face as MJX merges them (trimesh's facets of the
    hull), a face that no neighbour shares a plane with counting 3."""
    import trimesh

    tm = trimesh.Trimesh(vertices=np.asarray(points, float),
                         faces=scipy.spatial.ConvexHull(points).simplices)
    tm.fix_normals()
    merged = set(np.concatenate(tm.facets)) if len(tm.facets) else set()
    sizes = [len(np.unique(tm.faces[f])) for f in tm.facets]
    return np.array(sizes + [3] * (len(tm.faces) - len(merged)), int)


def cap_face_vertices(points: np.ndarray, max_face: int = MAX_FACE_VERTICES) -> np.ndarray:
    """`points` (n, 3) as they are where no flat face of their hull has more than `max_face`
    vertices; else the hull's vertices less, one a round from each face over the cap, the
    face's vertex whose removal loses the least hull volume, until none is over (module
    docstring: MJX's `_MAX_HULL_FACE_VERTICES`). The result lies inside the hull. A flat set
    (no hull: `thicken_part` extrudes it) is returned as it is."""
    import trimesh

    pts = np.asarray(points, float)
    if _flatness(pts)[0] or hull_face_sizes(pts).max(initial=0) <= max_face:
        return pts
    v = pts[scipy.spatial.ConvexHull(pts).vertices]
    while True:
        tm = trimesh.Trimesh(vertices=v, faces=scipy.spatial.ConvexHull(v).simplices)
        tm.fix_normals()
        over = [np.unique(tm.faces[f]) for f in tm.facets
                if len(np.unique(tm.faces[f])) > max_face]
        if not over:
            return v
        vol = tm.volume
        drop = set()
        for face in over:
            loss = [vol - _volume(np.delete(v, i, axis=0)) for i in face]
            drop.add(int(face[int(np.argmin(loss))]))
        v = np.delete(v, sorted(drop), axis=0)
        v = v[scipy.spatial.ConvexHull(v).vertices]


def _flatness(pts: np.ndarray) -> tuple[bool, np.ndarray]:
    """(whether `pts` (n, 3) span no volume (rank < 3), their least principal axis)."""
    _, sv, vt = np.linalg.svd(pts - pts.mean(0), full_matrices=False)
    return bool(len(pts) < 4 or sv[-1] <= 1e-9 * max(sv[0], 1e-300)), vt[-1]


def part_width(points: np.ndarray) -> tuple[float, np.ndarray]:
    """(width [m], unit direction (3,)): the minimum width of the convex hull of `points`
    (n, 3) and the direction it is measured along. Exact for a polytope: the minimum over its
    facet normals (facet against vertex) and the directions normal to every pair of its
    edges (edge against edge). A flat or degenerate set (rank < 3) has width 0 along its
    least principal axis."""
    pts = np.asarray(points, float)
    flat, normal = _flatness(pts)
    if flat:
        return 0.0, normal
    hull = scipy.spatial.ConvexHull(pts)
    dirs = [hull.equations[:, :3]]
    tri = hull.simplices
    edges = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), 1), axis=0)
    e = pts[edges[:, 1]] - pts[edges[:, 0]]
    cross = np.cross(e[:, None, :], e[None, :, :]).reshape(-1, 3)
    norm = np.linalg.norm(cross, axis=1)
    keep = norm > 1e-12 * max(float(norm.max(initial=0.0)), 1e-300)
    dirs.append(cross[keep] / norm[keep, None])
    dirs = np.vstack(dirs)
    proj = pts[hull.vertices] @ dirs.T
    widths = proj.max(0) - proj.min(0)
    i = int(np.argmin(widths))
    return float(widths[i]), dirs[i]


def thicken_part(points: np.ndarray, min_width: float = MIN_PART_WIDTH, where: str = "a part"):
    """`points` (n, 3) as they are where their hull is at least `min_width` wide; else
    stretched about the mid-plane of the thinnest direction until it is (a flat part: its
    outline extruded by +-min_width / 2). Module docstring, "Thin parts"."""
    pts = np.asarray(points, float)
    width, n = part_width(pts)
    if width >= min_width:
        return pts
    if width <= 0.0:
        c = pts.mean(0)
        basis = np.linalg.svd(pts - c, full_matrices=False)[2]
        uv = (pts - c) @ basis[:2].T
        outline = pts[scipy.spatial.ConvexHull(uv).vertices]
        if 2 * len(outline) > objects._MAX_MESH_VERTS:
            raise ValueError(f"{where} is flat (zero thickness) with an outline of {len(outline)} "
                             f"vertices: more than {objects._MAX_MESH_VERTS // 2} cannot be "
                             f"extruded to {1000 * min_width:g} mm within the vertex cap")
        return np.vstack([outline - 0.5 * min_width * n, outline + 0.5 * min_width * n])
    for _ in range(4):  # stretching one direction can leave another just under the limit
        proj = pts @ n
        mid = 0.5 * (proj.max() + proj.min())
        pts = pts + ((proj - mid) * (min_width / width * (1 + 1e-9) - 1.0))[:, None] * n
        width, n = part_width(pts)
        if width >= min_width * (1 - 1e-9):
            break
    return pts


def thin_parts(shapes, min_width: float = MIN_PART_WIDTH) -> int:
    """How many mesh parts of `shapes` `mesh_kind` thickens (narrower than `min_width`)."""
    return sum(1 for s in shapes for p in s.parts
               if p[0] == "mesh" and part_width(p[1])[0] < min_width)


def mesh_digest(mesh, params: DecompositionParams) -> str:
    """SHA-256 (hex) of the mesh geometry and every decomposition parameter: the cache key."""
    h = hashlib.sha256()
    h.update(f"v{_CACHE_VERSION};{dataclasses.astuple(params)}".encode())
    h.update(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
    return h.hexdigest()


def _coacd_kw(params: DecompositionParams) -> dict:
    return dict(threshold=params.threshold, max_convex_hull=params.max_parts,
                preprocess_mode="off", resolution=params.resolution,
                mcts_iterations=params.mcts_iterations, mcts_nodes=params.mcts_nodes,
                mcts_max_depth=params.mcts_max_depth, seed=params.seed)


def _run_coacd(mesh, params: DecompositionParams, seconds: float):
    """(parts, note, failed) of CoACD on `mesh` under the time limit `seconds`, with the
    fallbacks (module docstring): parts a list of (n, 3) vertex arrays; note '' where the
    first run finished, else what happened; failed '' or 'timeout' / 'error' where the parts
    are the mesh's hull."""
    import importlib.util

    from mjxgrasp.scene import tools

    if _COACD[0] == "mjxgrasp.scene.tools" and importlib.util.find_spec("coacd") is None:
        raise ValueError("a concave mesh is decomposed with CoACD: pip install coacd")
    v = np.asarray(mesh.vertices, float)
    f = np.asarray(mesh.faces, np.int64)
    jitter = (np.random.default_rng(0).uniform(-1, 1, v.shape)
              * JITTER * float(np.max(np.ptp(v, axis=0))))
    tries = ((v, params), (v + jitter, dataclasses.replace(params, seed=params.seed + 1)))
    why, timed_out = [], False
    for verts, p in tries:
        try:
            parts = tools.run(*_COACD, (verts, f, _coacd_kw(p)), seconds, "CoACD")
            if parts:
                return ([np.asarray(x, float) for x in parts],
                        "" if not why else f"CoACD {why[0]}; its retry on the mesh perturbed "
                        f"by {JITTER:g} of its size finished", "")
            why.append("gave no parts")
        except tools.TimeLimit:
            why.append(f"did not finish in {seconds:g} s")
            timed_out = True
        except tools.ToolError as e:
            why.append(str(e).removeprefix("CoACD "))
    retry = (f"; a longer limit ($MJXGRASP_COACD_TIMEOUT > {seconds:g}) tries again"
             if timed_out else "")
    return ([v], f"CoACD {why[0]}, nor on the mesh perturbed ({why[1]}): collides as its "
            f"convex hull (remembered in the cache{retry})", "timeout" if timed_out else "error")


def _children_cpu() -> float:
    """CPU seconds of this process's finished child processes (the tools')."""
    try:
        import resource
    except ImportError:  # not on a POSIX system
        return 0.0
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def is_convex(mesh) -> bool:
    """True when the mesh holds at least `CONVEX_RATIO` of its convex hull's volume."""
    return bool(mesh.volume >= CONVEX_RATIO * mesh.convex_hull.volume)


def decompose(mesh, params: DecompositionParams | None = None, *, cache: bool = True,
              timeout: float | None = None) -> Decomposition:
    """Convex parts of a checked mesh (`check_mesh`): one part if it is convex, else CoACD's
    parts, each reduced to `params.max_vertices` (module docstring), read from and written to
    the cache (`cache_dir()`) unless `cache` is False. `timeout`: CoACD's time limit in
    seconds (default `time_limit('coacd', faces)`); a run past it falls back (module
    docstring) and the fallback is cached as well."""
    params = params or DecompositionParams()
    limit = float(timeout) if timeout is not None else time_limit("coacd", len(mesh.faces))
    t0, c0 = time.process_time(), _children_cpu()

    def cpu() -> float:
        return time.process_time() - t0 + _children_cpu() - c0

    path = cache_dir() / f"{mesh_digest(mesh, params)}.npz"
    if cache and path.is_file():
        try:
            z, head = npzfile.read(path, "a decomposition", legacy=_CACHE_KEYS)
            # a CoACD run that timed out is tried again only under a longer limit
            if not (head.get("failed") == "timeout" and limit > float(head["limit"])):
                parts = tuple(z[f"part{i}"] for i in range(int(head["n_parts"])))
                return Decomposition(parts, bool(head["convex"]), True, cpu(),
                                     float(head["volume_kept"]), str(head.get("note", "")))
        except (KeyError, ValueError):
            pass  # a damaged file: decompose again and overwrite it
    convex = is_convex(mesh)
    note, failed = "", ""
    # max_parts 1 is the mesh's hull, as MuJoCo would collide it undecomposed
    if convex or params.max_parts == 1:
        raw = [np.asarray(mesh.vertices, float)]
    else:
        raw, note, failed = _run_coacd(mesh, params, limit)
    parts = tuple(reduce_hull(p, params.max_vertices) for p in raw)
    kept = sum(_volume(p) for p in parts) / sum(_volume(p) for p in raw)
    if cache:
        npzfile.write(path, {f"part{i}": p for i, p in enumerate(parts)},
                      {"format": "mjxgrasp.sim.meshes.decomposition", "version": 1,
                       "n_parts": len(parts), "convex": bool(convex),
                       "volume_kept": float(kept), "note": note, "failed": failed,
                       "limit": limit}, compress=False)
    return Decomposition(parts, convex, False, cpu(), float(kept), note)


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
    without a surface is drawn by its parts (`GROUP_OBJECT`). Mesh parts are capped at
    `MAX_FACE_VERTICES` a flat face (`cap_face_vertices`) and at least `MIN_PART_WIDTH`
    wide (`thicken_part`). The scene is marked
    (`mark_mesh_scene`): it gets `SimConfig.mesh_ls_iterations` line-search steps (every
    object of a scene file is made here: a mesh, an object file, a primitive)."""
    lo, hi = shape_extent(shapes)
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    info = objects.ObjectInfo(name, float(mass), float(hi[2]),
                              float(np.linalg.norm(corners, axis=1).max()),
                              tuple(float(f) for f in friction), description or name)
    rgba = None if rgba is None else tuple(float(c) for c in rgba)

    def build(b) -> None:
        mark_mesh_scene(b.spec)
        k = 0
        for si, s in enumerate(shapes):
            drawn = s.vertices is not None
            if drawn:
                b.surface(f"visual{si}", s.vertices, s.faces, rgba=rgba, material=material)
            for p in s.parts:
                if p[0] == "mesh":  # no flat face over MJX's vertex cap, none too thin
                    p = ("mesh", thicken_part(cap_face_vertices(p[1]),
                                              where=f"{name}: collision part {k}"))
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


def mark_mesh_scene(spec) -> None:
    """Mark `spec` as holding a mesh object: the numeric `MESH_SCENE` (its data: how many),
    which `model.configure` reads to give the scene `SimConfig.mesh_ls_iterations`."""
    n = spec.numeric(MESH_SCENE)
    if n is None:
        spec.add_numeric(name=MESH_SCENE, data=[1.0])
    else:
        n.data = [float(n.data[0]) + 1.0]


def is_mesh_scene(spec) -> bool:
    """True when `spec` holds an object made by `mesh_kind` (`mark_mesh_scene`)."""
    return spec.numeric(MESH_SCENE) is not None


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
    no cylinder-box collider, docs/readings.md sec. 9: a cylinder collides as this convex mesh)."""
    ring = objects.ngon(radius, n)
    return np.vstack([np.column_stack([ring, np.full(n, z)]) for z in (0.0, height)])
