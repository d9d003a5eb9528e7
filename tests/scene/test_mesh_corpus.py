"""Meshes as people find them (`mesh_corpus`: made here, with the traits of files from public
asset collections), each with its expected outcome in a scene file: it builds, with the size
and volume its geometry has (trimesh's or the box's own) and the notes `scenes --check`
prints, or `scenes --check` exits 2 with one line naming the problem, writing nothing.

Most objects say `max_parts: 1` (their hull: no CoACD call; the decomposition is not what
they test); the low-poly bracket is decomposed by CoACD."""

import os

import numpy as np
import pytest
import scipy.spatial
import trimesh
from tests.helpers import cli_fails

from tests.scene import mesh_corpus as mc
from mjxgrasp.scene import meshes, scenefile, catalogue as scenes


class Refused:
    def __init__(self, *fragments):
        self.fragments = fragments


class Builds:
    """size: (3,) m; volume: m^3; notes: fragments of the report's notes; repaired: a
    fragment of its repair note; more: a function of the report for anything else."""

    def __init__(self, size=None, volume=None, notes=(), repaired=None, more=None):
        self.size, self.volume, self.notes, self.repaired, self.more = (size, volume, notes,
                                                                        repaired, more)


def _box_volume(e):
    return float(np.prod(e))


MUG = meshes.mug()
CUP_HANDLE = mc.cup_with_handle()
THIN = mc.thin_cup()
CAN_IN = (2.6 * 0.0254, 2.6 * 0.0254, 4.8 * 0.0254)


def _bracket_is_decomposed(r):
    assert r.parts >= 2 and not r.convex and r.notes == ()


CASES = [
    # Y-up: lies on its side as stored; `rotate: [90, 0, 0]` stands it up (docs/scenes.md)
    ("y_up_mug.obj", mc.y_up_mug, "max_parts: 1",
     Builds(size=MUG.extents[[0, 2, 1]], volume=MUG.volume)),
    ("y_up_mug.obj", mc.y_up_mug, "max_parts: 1, rotate: [90, 0, 0]",
     Builds(size=MUG.extents, volume=MUG.volume)),
    # units
    ("mm_box.ply", mc.millimetre_box, "",
     Refused("95 m across", "a file in millimetres? scale: 0.001 makes it 9.5 cm across")),
    ("mm_box.ply", mc.millimetre_box, "scale: 0.001",
     Builds(size=(0.05, 0.08, 0.095), volume=0.05 * 0.08 * 0.095)),
    ("inch_can.stl", mc.inch_can, "",
     Refused("4.8 m across", "a file in inches? scale: 0.0254 makes it 12.2 cm across",
             "a file in centimetres? scale: 0.01 makes it 4.8 cm across")),
    ("inch_can.stl", mc.inch_can, "scale: 0.0254", Builds(size=CAN_IN)),
    # surfaces
    ("holed_box.stl", mc.holed_box, "",
     Refused("holed_box.stl: the mesh is not a closed", "1 hole (4 open edges", "repair: true")),
    ("holed_box.stl", mc.holed_box, "repair: true",
     Builds(size=(0.06, 0.05, 0.04), volume=0.06 * 0.05 * 0.04, repaired="1 hole")),
    ("glued.obj", mc.non_manifold_boxes, "",
     Refused("2 non-manifold edges (each shared by more than two faces)")),
    # MeshFix keeps one of the three cubes: refused, with the numbers
    ("glued.obj", mc.non_manifold_boxes, "repair: true",
     Refused("`repair: true` refused", "bounding box 12.0 x 12.0 x 4.0 cm -> 4.0 x 4.0 x 4.0 cm",
             "faces 36 -> 12", "hull volume 320.0 -> 64.0 cm3")),
    ("flipped.obj", mc.flipped_box, "",
     Refused("2 flipped faces (wound against their neighbours: 6 edges)")),
    ("flipped.obj", mc.flipped_box, "repair: true",
     Builds(volume=0.05 ** 3, repaired="2 flipped faces")),
    ("inside_out.obj", mc.inside_out_box, "",
     Builds(size=(0.05, 0.04, 0.03), volume=0.05 * 0.04 * 0.03, notes=("turned outward",))),
    # components: a cup and its separate handle are one body, and a repair keeps the handle
    ("cup_handle.obj", mc.cup_with_handle, "max_parts: 1",
     Builds(size=CUP_HANDLE.extents, volume=CUP_HANDLE.volume,
            notes=("2 separate closed components",))),
    ("cup_handle.obj", lambda: mc.cup_with_handle(floor_hole=True), "max_parts: 1, repair: true",
     Builds(size=CUP_HANDLE.extents, volume=CUP_HANDLE.volume,
            repaired="each of the 2 components on its own (1 repaired, 1 closed already")),
    # thin walls: a 0.6 mm glass without its bottom is closed to the intact glass
    ("thin.stl", lambda: mc.thin_cup(holed=True), "max_parts: 1, repair: true",
     Builds(size=THIN.extents, volume=THIN.volume, repaired="1 hole (32 open edges")),
    # an unwelded triangle soup: every face its own component
    ("soup.stl", lambda: mc.soup(mc.cup()), "", Refused("192 holes", "in 192 components")),
    ("soup.stl", lambda: mc.soup(mc.cup()), "repair: true",
     Refused("192 of its 192 components would be lost", "unwelded triangle soup",
             "component 1 of 192 (1 face,")),
    # low-poly, Y-up, turned by exactly 90 deg: CoACD decomposes it (under its time limit)
    ("bracket.obj", mc.low_poly_bracket, "rotate: [90, 0, 0]",
     Builds(size=(mc.L_SIZE[0], mc.L_SIZE[1], mc.L_SIZE[2]),
            volume=(mc.L_SIZE[0] * mc.L_BAR + mc.L_BAR * (mc.L_SIZE[2] - mc.L_BAR))
            * mc.L_SIZE[1], more=_bracket_is_decomposed)),
]


def _scene(d, filename, maker, keys):
    (d / filename).parent.mkdir(exist_ok=True)
    maker().export(str(d / filename))
    extra = f", {keys}" if keys else ""
    f = d / "scene.yaml"
    f.write_text(f"objects:\n  - {{name: thing, mesh: {filename}{extra}, pose: [0, 0, 0]}}\n")
    return f


@pytest.mark.parametrize("filename,maker,keys,expect", CASES,
                         ids=[f"{c[0]}:{c[2] or 'as is'}" for c in CASES])
def test_a_mesh_as_found(tmp_path, capsys, filename, maker, keys, expect):
    f = _scene(tmp_path, filename, maker, keys)
    if isinstance(expect, Refused):
        before = sorted(os.listdir(tmp_path))
        cli_fails(capsys, ["scenes", "--check", f, "--preview", tmp_path / "p.png"],
                  "scene.yaml: objects[0]", *expect.fragments)
        assert sorted(os.listdir(tmp_path)) == before
        return
    r, = scenefile.load(f).reports
    if expect.size is not None:
        np.testing.assert_allclose(r.size, expect.size, atol=2e-6)
    if expect.volume is not None:
        assert r.volume == pytest.approx(expect.volume, rel=1e-3)
        assert r.mass == pytest.approx(1000 * expect.volume, rel=1e-3)  # the default density
    for n in expect.notes:
        assert any(n in note for note in r.notes), r.notes
    assert (expect.repaired or "") in r.repaired and bool(r.repaired) == bool(expect.repaired)
    if expect.more:
        expect.more(r)


def test_the_bracket_s_parts_leave_its_inner_corner_free(tmp_path):
    """The low-poly bracket turned by exactly 90 deg is decomposed, not collided as its hull:
    a point in the L's inner corner (inside the hull) is outside every part."""
    import mujoco

    f = _scene(tmp_path, "bracket.obj", mc.low_poly_bracket, "rotate: [90, 0, 0]")
    m = scenes.build_scene(f).compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    parts = []  # the colliding meshes' vertices in the world
    for g in range(m.ngeom):
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_contype[g]:
            i = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[i]:m.mesh_vertadr[i] + m.mesh_vertnum[i]]
            parts.append(d.geom_xpos[g] + v @ d.geom_xmat[g].reshape(3, 3).T)
    assert len(parts) >= 2
    # stood up: the foot along x (from x = -4 cm), the upright at its -x end; the object's
    # footprint centred on the origin, 1 mm above the table. The inner corner: 2 cm in, 2 cm up
    x, depth, z = mc.L_SIZE
    corner = np.array([-x / 2 + mc.L_BAR + 0.02, 0.0, 0.001 + mc.L_BAR + 0.02])
    lo, hi = np.vstack(parts).min(0), np.vstack(parts).max(0)
    np.testing.assert_allclose(hi - lo, mc.L_SIZE, atol=1e-4)
    assert scipy.spatial.Delaunay(np.vstack(parts)).find_simplex(corner) >= 0  # in the hull
    for p in parts:
        assert scipy.spatial.Delaunay(p).find_simplex(corner) < 0


def test_a_textured_glb_of_two_meshes_is_one_body_and_says_so(tmp_path):
    """A GLB scene of two textured meshes: joined into one rigid body (the report says so,
    naming both), weighing density x the two boxes' volumes, drawn in its texture's colour."""
    volume = mc.textured_two_mesh_glb(tmp_path / "lidded.glb", rgb=(200, 30, 30))
    f = tmp_path / "scene.yaml"
    f.write_text("objects:\n  - {mesh: lidded.glb, max_parts: 1, pose: [0, 0, 0]}\n")
    r, = scenefile.load(f).reports
    assert any("the file holds 2 meshes (base, lid): joined into one rigid body" in n
               for n in r.notes), r.notes
    assert r.volume == pytest.approx(volume, rel=1e-6)
    m = scenes.build_scene(f).compile()
    from mjxgrasp.scene import objects

    ids, _ = objects.object_bodies(m)
    assert m.body_subtreemass[ids[0]] == pytest.approx(1000 * volume, rel=1e-6)
    rgba = m.geom_rgba[m.geom_bodyid == ids[0]]
    assert np.allclose(rgba, (200 / 255, 30 / 255, 30 / 255, 1.0), atol=1e-6)
    # what trimesh itself reads: two geometries
    assert len(trimesh.load_scene(str(tmp_path / "lidded.glb")).geometry) == 2
