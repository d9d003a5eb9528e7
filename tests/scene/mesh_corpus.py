"""Meshes as they are found in public asset collections, made here (nothing downloaded).

Each maker returns a trimesh object (or writes a file) with one of the traits the issue
"No surprises: meshes as people find them" met in the wild: Y-up, millimetres, inches, holes,
non-manifold edges, flipped or inside-out faces, several components, thin walls, an unwelded
triangle soup, a low-poly solid turned by exactly 90 deg, a textured GLB of two meshes.
tests/scene/test_mesh_corpus.py gives each its expected outcome.

Imports of trimesh are inside the makers: `hang` and `degenerate_meshfix` run in the child
process of `mjxgrasp.scene.tools`, which imports this module and should start quickly.
"""

import os
import time

import numpy as np


def _trimesh():
    import trimesh

    return trimesh


def cup(radius=0.04, height=0.09, wall=0.004, floor=0.006, n=24):
    """A closed cup (a lathe of the wall profile), without a handle."""
    from mjxgrasp.scene import meshes

    profile = [(0, 0.0), (radius, 0.0), (radius, height), (radius - wall, height),
               (radius - wall, floor), (0, floor)]
    verts, rings = meshes.lathe(profile, n)
    return meshes._closed(verts, meshes._ring_faces(rings, n))


def cut(mesh, keep):
    """`mesh` without the faces where `keep` (a function of the face centres) is False."""
    return _trimesh().Trimesh(mesh.vertices, mesh.faces[keep(mesh.triangles_center)],
                              process=False)


def y_up_mug():
    """The test mug as a Y-up file stores it: its axis along +y (glTF's and many tools' up)."""
    from mjxgrasp.scene import meshes

    m = meshes.mug()
    m.apply_transform(_trimesh().transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    return m


def millimetre_box():
    """A 50 x 80 x 95 mm box whose file is in millimetres."""
    return _trimesh().creation.box((50.0, 80.0, 95.0))


def inch_can():
    """A 2.6 x 4.8 inch can whose file is in inches."""
    return _trimesh().creation.cylinder(radius=1.3, height=4.8, sections=24)


def holed_box():
    """A 6 x 5 x 4 cm box with one side's two triangles missing (one hole, 4 open edges)."""
    box = _trimesh().creation.box((0.06, 0.05, 0.04))
    return cut(box, lambda c: c[:, 0] < 0.029)


def non_manifold_boxes():
    """Three 4 cm cubes in a diagonal row, each sharing a vertical edge with the next: 2
    edges shared by four faces each (a model glued along edges)."""
    trimesh = _trimesh()
    boxes = [trimesh.creation.box((0.04, 0.04, 0.04)) for _ in range(3)]
    for i, b in enumerate(boxes):
        b.apply_translation((0.04 * i, 0.04 * i, 0.0))
    m = trimesh.util.concatenate(boxes)
    m.merge_vertices()
    return m


def flipped_box():
    """A box with two of its faces (triangles) wound the wrong way."""
    trimesh = _trimesh()
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    f = box.faces.copy()
    f[[0, 7]] = f[[0, 7]][:, ::-1]
    return trimesh.Trimesh(box.vertices, f, process=False)


def inside_out_box():
    """A 5 x 4 x 3 cm box with every face wound inward (a mirrored export)."""
    box = _trimesh().creation.box((0.05, 0.04, 0.03))
    box.invert()
    return box


HANDLE = (0.012, 0.01, 0.05)  # m, the handle bar of `cup_with_handle`
HANDLE_AT = (0.046, 0.0, 0.045)  # its centre: 1 cm past the cup's wall (radius 4 cm)


def cup_with_handle(floor_hole=False):
    """A mug-like mesh of two components: the cup and, beside it, its handle, a separate
    closed bar (as asset files model handles). `floor_hole`: the cup's outer bottom cut
    away (a scan's missing underside)."""
    trimesh = _trimesh()
    body = cup()
    if floor_hole:
        body = cut(body, lambda c: c[:, 2] > 1e-4)
    handle = trimesh.creation.box(HANDLE)
    handle.apply_translation(HANDLE_AT)
    return trimesh.util.concatenate([body, handle])


def thin_cup(holed=False):
    """A cup with a 0.6 mm wall (a drinking glass, a can), with its bottom cut away."""
    c = cup(radius=0.033, height=0.12, wall=0.0006, floor=0.0006, n=32)
    return cut(c, lambda x: x[:, 2] > 1e-4) if holed else c


def soup(mesh, noise=2e-5, seed=0):
    """`mesh` as an unwelded triangle soup: every face its own three vertices, each moved by
    up to `noise` m (an STL written in float32 by a tool that does not weld)."""
    rng = np.random.default_rng(seed)
    v = mesh.triangles.reshape(-1, 3) + rng.uniform(-noise, noise, (3 * len(mesh.faces), 3))
    return _trimesh().Trimesh(v, np.arange(len(v)).reshape(-1, 3), process=False)


L_SIZE = (0.08, 0.03, 0.06)  # m: x, y (depth) and z of the L bracket
L_BAR = 0.015  # m, its bars' thickness


def low_poly_bracket():
    """An L bracket as a low-poly CAD export: an extruded L (12 vertices, 20 faces), a foot
    along x and an upright, both `L_BAR` thick. Y-up as exported: the L in xy (the upright
    along +y), the depth along z (`rotate: [90, 0, 0]` stands it up)."""
    from mjxgrasp.scene import meshes

    x, depth, z = L_SIZE
    t = L_BAR
    poly = [(0, 0), (x, 0), (x, t), (t, t), (t, z), (0, z)]  # counter-clockwise
    k = len(poly)
    verts = [(a, b, 0.0) for a, b in poly] + [(a, b, depth) for a, b in poly]
    faces = [(0, j + 1, j) for j in range(1, k - 1)]  # the bottom: a fan from the corner
    faces += [(k, k + j, k + j + 1) for j in range(1, k - 1)]
    for i in range(k):
        j = (i + 1) % k
        faces += [(i, j, k + j), (i, k + j, k + i)]
    return meshes._closed(verts, faces)


def textured_two_mesh_glb(path, rgb=(200, 30, 30)):
    """A GLB scene of two textured meshes (a 5 x 4 x 3 cm box and a 2 cm cube on it, as a
    model of a lid on a box is exported), both in an `rgb` texture. Returns the summed volume."""
    from PIL import Image

    trimesh = _trimesh()
    a = trimesh.creation.box((0.05, 0.04, 0.03))
    b = trimesh.creation.box((0.02, 0.02, 0.02))
    b.apply_translation((0.0, 0.0, 0.03))  # 5 mm above the box's top
    scene = trimesh.Scene()
    for name, m in (("base", a), ("lid", b)):
        uv = np.random.default_rng(0).random((len(m.vertices), 2))
        m.visual = trimesh.visual.TextureVisuals(uv=uv, image=Image.new("RGB", (8, 8), rgb))
        scene.add_geometry(m, geom_name=name)
    scene.export(str(path))
    return float(a.volume + b.volume)


# ---------------------------------------------------------------- tools run in a child


def hang(*args):
    """Stand-in for CoACD that never finishes (writes its pid to $MESH_CORPUS_PIDS first)."""
    with open(os.environ["MESH_CORPUS_PIDS"], "a") as f:
        f.write(f"{os.getpid()}\n")
    time.sleep(3600)


def degenerate_meshfix(pieces):
    """Stand-in for MeshFix that returns what it made of a 956-face can in the wild: a closed
    sliver of 4 faces (a tetrahedron 2 mm by 1 mm) where each piece was."""
    out = []
    for v, _ in pieces:
        p = np.asarray(v, float).min(0)
        tet = p + np.array([[0, 0, 0], [0.002, 0, 0], [0, 0.001, 0], [0, 0, 0.001]])
        out.append((tet, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])))
    return out
