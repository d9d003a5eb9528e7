"""Mesh objects (`mjxgrasp.scene.meshes`): checks, hull reduction, CoACD parts and their cache,
and that a decomposed mug collides as itself (MuJoCo C's distance between a finger and the
mug's parts) and can be grasped with one finger inside it (the execution stage). Meshes as
found: each diagnosis against its construction, CoACD past its time limit (a tool that
never returns, killed in its real child process; the real CoACD under a tiny limit through
`scenes --check`), a degenerate repair refused with its numbers, scale hints
(tests/scene/test_mesh_corpus.py: the corpus of such meshes)."""

import os

import mujoco
import numpy as np
import pytest
import scipy.spatial
import trimesh

from mjxgrasp import execute
from mjxgrasp.frames import make_grasps
from mjxgrasp.scene import meshes, objects, scenefile
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import EGA3, R_FE, R_G
from tests.helpers import ROOT, SHARED_CACHE


@pytest.fixture(scope="module")
def mug():
    """The mug in its object frame and its convex parts."""
    m = meshes.frame_mesh(meshes.check_mesh(meshes.mug(), "mug"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MJXGRASP_CACHE", SHARED_CACHE)
        parts = meshes.decompose(m).parts
    return m, parts


def test_the_mug_is_one_closed_surface_with_a_handle_hole():
    m = meshes.mug()
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    assert m.euler_number == 0  # genus 1: the handle's hole
    # volume against the analytic cup (the handle adds its bar's volume)
    r, t, h, f = 0.04, 0.004, 0.095, 0.006
    n = 32
    area = lambda a: n * a * a * np.sin(2 * np.pi / n) / 2  # noqa: E731 (a polygon of n sides)
    cup = area(r) * h - area(r - t) * (h - f)
    assert cup < m.volume < cup * 1.15
    b = meshes.bowl()
    assert b.is_watertight and b.is_winding_consistent and b.euler_number == 2


def test_check_mesh_says_what_is_wrong():
    box = trimesh.creation.box((0.1, 0.1, 0.1))
    with pytest.raises(ValueError, match="empty"):
        meshes.check_mesh(trimesh.Trimesh(), "m")
    holed = trimesh.Trimesh(box.vertices, box.faces[:-1])
    with pytest.raises(ValueError, match=r"1 hole \(3 open edges"):
        meshes.check_mesh(holed, "m")
    flipped = box.copy()
    flipped.faces[0] = flipped.faces[0][::-1]
    with pytest.raises(ValueError, match=r"1 flipped face \(wound against their neighbours: "
                                         r"3 edges"):
        meshes.check_mesh(flipped, "m")
    inside_out = box.copy()
    inside_out.invert()
    notes = []
    assert meshes.check_mesh(inside_out, "m", notes).volume == pytest.approx(1e-3)
    assert notes == ["turned outward: every face was wound inward (an inside-out file)"]


def test_reduce_hull_keeps_a_subset_inside_the_hull_and_most_of_its_volume():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(150, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= [0.03, 0.02, 0.01]
    out = meshes.reduce_hull(pts, 32)
    assert len(out) <= 32
    # every kept vertex is one of the input points
    d = np.linalg.norm(out[:, None] - pts[None], axis=-1).min(1)
    assert d.max() == 0.0
    full = scipy.spatial.ConvexHull(pts).volume
    kept = scipy.spatial.ConvexHull(out).volume
    assert 0.8 * full < kept <= full * (1 + 1e-12)
    # and a hull that is small enough is returned as it is
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    np.testing.assert_array_equal(np.sort(meshes.reduce_hull(cube, 8), 0), np.sort(cube, 0))


def test_a_convex_mesh_is_one_part_without_coacd(tmp_path, monkeypatch):
    monkeypatch.setenv("MJXGRASP_CACHE", str(tmp_path))
    monkeypatch.setattr(meshes, "_run_coacd", lambda *a: pytest.fail("CoACD called"))
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=64)
    dec = meshes.decompose(cyl)
    assert dec.n_parts == 1 and dec.convex and len(dec.parts[0]) <= 32
    assert dec.volume_kept > 0.95


# a coarse decomposition (high concavity threshold, short search): a fraction of a second
_QUICK = dict(max_parts=6, threshold=0.3, resolution=300, mcts_iterations=5, mcts_nodes=5,
              mcts_max_depth=1)


def test_the_second_decomposition_comes_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MJXGRASP_CACHE", str(tmp_path))
    calls = []
    real = meshes._run_coacd

    def counted(mesh, params, seconds):
        calls.append(params)
        return real(mesh, params, seconds)

    monkeypatch.setattr(meshes, "_run_coacd", counted)
    m = meshes.frame_mesh(meshes.bowl(radius=0.05, height=0.03, n=16, k=5))
    params = meshes.DecompositionParams(**_QUICK)
    first = meshes.decompose(m, params)
    assert len(calls) == 1 and not first.from_cache and 1 < first.n_parts <= 6
    assert all(len(p) <= objects._MAX_MESH_VERTS for p in first.parts)
    files = list((tmp_path / "coacd").glob("*.npz"))
    assert [f.stem for f in files] == [meshes.mesh_digest(m, params)]
    again = meshes.decompose(m, params)
    assert len(calls) == 1 and again.from_cache
    for a, b in zip(first.parts, again.parts):
        np.testing.assert_array_equal(a, b)
    # the key changes with every parameter and with the geometry
    keys = {meshes.mesh_digest(m, meshes.DecompositionParams(**{**_QUICK, k: v}))
            for k, v in [("max_parts", 5), ("threshold", 0.2), ("seed", 1), ("max_vertices", 20)]}
    bigger = m.copy()
    bigger.apply_scale(1.001)
    keys.add(meshes.mesh_digest(bigger, params))
    assert len(keys) == 5 and meshes.mesh_digest(m, params) not in keys


def _mug_model(parts, finger_half, finger_pos):
    """The mug's collision parts (a fixed body) and a box finger, compiled."""
    spec = mujoco.MjSpec()
    b = spec.worldbody.add_body()
    b.name = "mug"
    for i, p in enumerate(parts):
        mesh = spec.add_mesh()
        mesh.name = f"p{i}"
        mesh.uservert = np.asarray(p).ravel().tolist()
        g = b.add_geom()
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = f"p{i}"
        g.margin = 0.0
    f = spec.worldbody.add_body()
    f.name = "finger"
    f.pos = finger_pos
    g = f.add_geom()
    g.name = "finger"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = finger_half
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def _clearance(parts, finger_half, finger_pos) -> float:
    """m, MuJoCo C's signed distance between the finger and the nearest part (< 0: inside)."""
    m, d = _mug_model(parts, finger_half, finger_pos)
    fid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "finger")
    return min(mujoco.mj_geomDistance(m, d, g, fid, 0.1, None)
               for g in range(m.ngeom) if g != fid)


def test_a_finger_fits_inside_the_decomposed_mug_and_through_its_handle(mug):
    m, parts = mug
    hull = [m.vertices]  # how MuJoCo collides the mesh undecomposed
    lo, hi = m.bounds
    axis = np.array([lo[0] + 0.04, 0.0])  # the cup's axis (the handle is along +x)
    # a finger (1 x 2 x 5 cm, the gripper's) upright in the middle of the cup
    inside = ((0.005, 0.01, 0.025), (axis[0], 0.0, 0.06))
    # a 8 mm bar through the handle's gap, along y (the gap: 2.5 cm wide, 4.5 cm high)
    gap = ((0.004, 0.03, 0.004), (axis[0] + 0.052, 0.0, 0.0525))
    for half, pos in (inside, gap):
        assert _clearance(parts, half, pos) > 0.003  # free by several mm
        assert _clearance(hull, half, pos) < -0.003  # inside the hull
    # and the parts are the mug: a finger in its wall touches them
    wall = ((0.001, 0.005, 0.01), (axis[0] - 0.038, 0.0, 0.05))
    assert _clearance(parts, *wall) < 0


def _mug_scene(tmp_path, mesh, max_parts):
    obj = tmp_path / "mug.obj"
    mesh.export(str(obj))
    f = tmp_path / f"mug_{max_parts}.yaml"
    f.write_text(f"max_parts: {max_parts}\n"
                 "objects:\n"
                 "  - {name: mug, mesh: mug.obj, density: 2400, friction: 0.6, pose: [0, 0, 0]}\n")
    return f


def test_a_pinch_with_one_finger_inside_lifts_the_decomposed_mug_not_its_hull(tmp_path, mug):
    m, _ = mug
    lo, hi = m.bounds
    axis = np.array([lo[0] + 0.04, 0.0, 0.0])
    top = hi[2] + 0.001  # the mug starts 1 mm above the table
    # EGA3-style pinch of the wall opposite the handle, from above: the closing axis is
    # radial, so one finger goes down inside the mug and one outside
    g = make_grasps([axis + [-0.038, 0.0, top]], [(0.0, 0.0, -1.0)], [(0.0, 1.0, 0.0)], EGA3,
                    0.04, orthonormalize=True)
    decomposed = build_model(_mug_scene(tmp_path, m, 16))
    assert decomposed.scene == "mug_16" and decomposed.object_names == ("mug",)
    out = execute.evaluate(execute.make_runner(decomposed, "c", nthread=1), g)
    assert int(out.code[0]) == R_G and bool(out.held[0]) and out.rise[0] > 0.05
    hull = build_model(_mug_scene(tmp_path, m, 1))
    out = execute.evaluate(execute.make_runner(hull, "c", nthread=1), g)
    assert int(out.code[0]) == R_FE and not bool(out.lifted[0])


def test_mjx_accepts_a_scene_of_meshes_and_primitives(tmp_path, mug):
    from mjxgrasp.sim import import_mjx
    from mjxgrasp.scene import catalogue as scenes

    m, _ = mug
    m.export(str(tmp_path / "mug.obj"))
    f = tmp_path / "mixed.yaml"
    f.write_text("objects:\n"
                 "  - {name: mug, mesh: mug.obj, pose: [0, 0, 0]}\n"
                 "  - {cylinder: {radius: 0.03, height: 0.1}, pose: [0.15, 0, 0]}\n"
                 "  - {sphere: 0.02, pose: [-0.15, 0, 0]}\n"
                 "  - {capsule: {radius: 0.015, height: 0.08}, pose: [0, 0.15, 0]}\n"
                 "  - {box: [0.04, 0.03, 0.02], pose: [0, -0.15, 0]}\n")
    model = scenes.build_scene(f).compile()
    mx = import_mjx().put_model(model)
    assert mx.ngeom == model.ngeom
    assert int(mujoco.mjtGeom.mjGEOM_CYLINDER) not in set(model.geom_type.tolist())
    # the mesh parts collide, the mesh as given is drawn only
    ids, names = objects.object_bodies(model)
    mug_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == ids[names.index("mug")]]
    drawn = [g for g in mug_geoms if model.geom_group[g] == objects.GROUP_OBJECT]
    assert len(drawn) == 1 and model.geom_contype[drawn[0]] == model.geom_conaffinity[drawn[0]] == 0
    assert all(model.geom_group[g] == objects.GROUP_COLLISION and model.geom_contype[g]
               == objects.CT_OBJECT for g in mug_geoms if g not in drawn)
    assert len(scenefile.load(f).reports) == 5


# -------------------------------------------------------------------- meshes as found


def _box(size=0.04, at=(0.0, 0.0, 0.0)):
    b = trimesh.creation.box((size, size, size))
    b.apply_translation(at)
    return b


def test_each_diagnosis_is_named_with_its_count():
    """`diagnose` against the constructions (and trimesh's own counts where it has them):
    holes and their open edges, edges of more than two faces, flipped faces, components."""
    box = _box()
    c = box.triangles_center
    two_holes = trimesh.Trimesh(box.vertices, box.faces[np.abs(c[:, 0]) < 0.019], process=False)
    d = meshes.diagnose(two_holes)  # the +x and -x sides cut away: two square holes
    assert (d.holes, d.open_edges, d.nonmanifold_edges, d.flipped_faces) == (2, 8, 0, 0)
    assert d.open_edges == len(trimesh.grouping.group_rows(two_holes.edges_sorted,
                                                           require_count=1))
    assert "2 holes (8 open edges, of one face only)" in d.problems()
    # a fin: a triangle on one of the box's edges (3 faces on it), its other two edges open
    a, b = box.faces[0][:2]
    fin = trimesh.Trimesh(np.vstack([box.vertices, [[0.0, 0.0, 0.1]]]),
                          np.vstack([box.faces, [[a, b, 8]]]), process=False)
    d = meshes.diagnose(fin)
    assert (d.nonmanifold_edges, d.open_edges, d.holes, d.components) == (1, 2, 1, 1)
    # flipped faces: two triangles sharing no edge
    f = box.faces.copy()
    adjacent = {tuple(sorted(p)) for p in box.face_adjacency.tolist()}
    i, j = next((i, j) for i in range(12) for j in range(i + 1, 12) if (i, j) not in adjacent)
    f[[i, j]] = f[[i, j]][:, ::-1]
    d = meshes.diagnose(trimesh.Trimesh(box.vertices, f, process=False))
    assert (d.flipped_faces, d.misoriented_edges, d.open_edges, d.nonmanifold_edges) == (2, 6, 0, 0)
    assert "2 flipped faces (wound against their neighbours: 6 edges)" in d.problems()
    # components: three separate closed boxes (trimesh's split agrees), nothing wrong
    three = trimesh.util.concatenate([_box(at=(0.1 * k, 0, 0)) for k in range(3)])
    d = meshes.diagnose(three)
    assert d.closed and d.components == 3 == len(three.split(only_watertight=False))
    # the case: 6 edges shared by more than two faces in 3 components, no hole
    chains = []
    for k in range(3):  # each a row of three cubes glued along two vertical edges
        chains += [_box(at=(0.04 * i, 0.04 * i + 0.3 * k, 0)) for i in range(3)]
    glued = trimesh.util.concatenate(chains)
    glued.merge_vertices()
    with pytest.raises(ValueError, match=r"^m: the mesh is not a closed, consistently wound "
                       r"surface: 6 non-manifold edges \(each shared by more than two faces\), "
                       r"in 3 components; give the object `repair: true`"):
        meshes.check_mesh(glued, "m")


def test_an_inside_out_component_is_refused_unless_it_is_a_cavity():
    outer, inner = _box(0.06), _box(0.02)
    inner.invert()
    hollow = trimesh.util.concatenate([outer, inner])  # a box with a cubic cavity
    assert meshes.check_mesh(hollow, "m").volume == pytest.approx(0.06 ** 3 - 0.02 ** 3)
    beside = _box(0.02, at=(0.1, 0, 0))
    beside.invert()
    with pytest.raises(ValueError, match=r"component 2 of 2 \(12 faces, 2.0 x 2.0 x 2.0 cm\) "
                                         r"is inside out"):
        meshes.check_mesh(trimesh.util.concatenate([outer, beside]), "m")


def test_a_coacd_run_past_its_time_limit_is_killed_falls_back_and_is_remembered(
        tmp_path, monkeypatch):
    """CoACD replaced by a function that never returns, run in the real child process: after
    the limit the child is killed (both tries: as given and perturbed), the object is its
    hull with a note saying so; the fallback is cached (no child the second time) and tried
    again under a longer limit, where the real CoACD decomposes it."""
    from tests.scene import mesh_corpus

    monkeypatch.setenv("MJXGRASP_CACHE", str(tmp_path))
    pids = tmp_path / "pids.txt"
    monkeypatch.setenv("MESH_CORPUS_PIDS", str(pids))
    m = meshes.frame_mesh(mesh_corpus.low_poly_bracket())
    assert not meshes.is_convex(m)
    real = meshes._COACD
    monkeypatch.setattr(meshes, "_COACD", ("tests.scene.mesh_corpus", "hang"))
    dec = meshes.decompose(m, timeout=1.5)
    assert dec.n_parts == 1 and not dec.from_cache and not dec.convex
    np.testing.assert_allclose(scipy.spatial.ConvexHull(dec.parts[0]).volume,
                               m.convex_hull.volume, rtol=1e-9)
    assert dec.note.startswith("CoACD did not finish in 1.5 s, nor on the mesh perturbed "
                               "(did not finish in 1.5 s): collides as its convex hull"), dec.note
    started = [int(p) for p in pids.read_text().split()]
    assert len(started) == 2
    for pid in started:  # killed and reaped
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    monkeypatch.setattr(meshes, "_run_coacd", lambda *a: pytest.fail("CoACD ran again"))
    again = meshes.decompose(m, timeout=1.5)
    assert again.from_cache and again.n_parts == 1 and again.note == dec.note
    monkeypatch.undo()
    monkeypatch.setenv("MJXGRASP_CACHE", str(tmp_path))
    assert meshes._COACD == real
    longer = meshes.decompose(m, timeout=60)
    assert not longer.from_cache and longer.n_parts >= 2 and longer.note == ""
    assert meshes.decompose(m, timeout=60).from_cache


def test_scenes_check_says_when_coacd_ran_out_of_time(tmp_path, capsys, monkeypatch):
    """$MJXGRASP_COACD_TIMEOUT far below CoACD's time (the real CoACD killed): the scene
    builds, `--check` says the object collides as its hull, and the next check reads that
    from the cache."""
    from tests.scene import mesh_corpus

    from mjxgrasp import cli

    monkeypatch.setenv("MJXGRASP_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("MJXGRASP_COACD_TIMEOUT", "0.01")
    mesh_corpus.low_poly_bracket().export(str(tmp_path / "bracket.obj"))
    f = tmp_path / "s.yaml"
    f.write_text("objects:\n  - {mesh: bracket.obj, pose: [0, 0, 0]}\n")
    assert cli.main(["scenes", "--check", str(f)]) == 0
    out = capsys.readouterr().out
    assert ("bracket: CoACD did not finish in 0.01 s, nor on the mesh perturbed (did not "
            "finish in 0.01 s): collides as its convex hull (remembered in the cache") in out, out
    scenefile._load.cache_clear()
    r, = scenefile.load(f).reports
    assert r.cached and r.parts == 1 and "collides as its convex hull" in r.notes[0]


def test_a_degenerate_repair_is_refused_with_its_numbers(tmp_path, capsys, monkeypatch):
    """MeshFix replaced (in its child process) by what it made of a 956-face can in the
    wild, a 4-face sliver: `repair: true` is refused, naming the numbers before and after."""
    from tests.helpers import cli_fails

    can = trimesh.creation.cylinder(radius=0.033, height=0.122, sections=40)
    open_can = trimesh.Trimesh(can.vertices, can.faces[can.triangles_center[:, 2] < 0.06])
    open_can.export(str(tmp_path / "can.stl"))
    f = tmp_path / "s.yaml"
    f.write_text("objects:\n  - {mesh: can.stl, repair: true}\n")
    monkeypatch.setattr(meshes, "_MESHFIX", ("tests.scene.mesh_corpus", "degenerate_meshfix"))
    cli_fails(capsys, ["scenes", "--check", f, "--preview", tmp_path / "p.png"],
              "objects[0].mesh: can.stl: `repair: true` refused: MeshFix changed the mesh",
              "bounding box 6.6 x 6.6 x 12.2 cm -> 0.2 x 0.1 x 0.1 cm",
              f"faces {len(open_can.faces)} -> 4", "hull volume")
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("size,scale,hints", [
    (95.0, 1, ["larger than 1.5 m", "a file in millimetres? scale: 0.001 makes it 9.5 cm"]),
    (5.0, 1, ["a file in centimetres? scale: 0.01 makes it 5 cm",
              "a file in inches? scale: 0.0254 makes it 12.7 cm"]),
    (2.4, 1, ["a file in centimetres? scale: 0.01 makes it 2.4 cm",
              "a file in inches? scale: 0.0254 makes it 6.1 cm"]),
    (95.0, 1000, ["1000 x too large? scale: 1 makes it 9.5 cm"]),
    (1e-4, 0.001, ["smaller than 0.005 m", "1000 x too small? scale: 1 makes it 10 cm"]),
    (2000.0, 1, ["2000 m across", "scale: 0.0001 makes it 20 cm"]),
])
def test_an_implausible_size_gets_the_scale_that_fixes_it(size, scale, hints):
    with pytest.raises(ValueError) as e:
        meshes.check_size(np.array([size, size / 2, size / 3]), "o", scale)
    for h in hints:
        assert h in str(e.value), str(e.value)
    # and the hinted scale makes it plausible: the check passes
    for h in hints:
        if "scale: " in h:
            new = float(h.split("scale: ")[1].split()[0])
            meshes.check_size(np.array([size, size / 2, size / 3]) / scale * new, "o", new)
    for ok in (0.005, 0.1, 1.5):
        meshes.check_size(np.array([ok, 0.001, 0.001]), "o", 1.0)


# -------------------------------------------------------------------- MJX's flat-face cap


def _mjx_face_warnings(model) -> list[str]:
    """The meshes of `model` for which MJX's own convex-mesh conversion warns of a flat face
    with more than its `_MAX_HULL_FACE_VERTICES` vertices."""
    import warnings

    from mujoco.mjx._src import mesh as mjx_mesh

    bad = []
    for i in range(model.nmesh):
        if model.mesh_graphadr[i] < 0:
            continue
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            mjx_mesh.convex(model, i)
        if any("coplanar face" in str(x.message) for x in w):
            bad.append(model.mesh(i).name)
    return bad


def _cone(n=24, radius=0.03, height=0.05):
    verts, rings = meshes.lathe([(0, 0.0), (radius, 0.0), (0, height)], n)
    return meshes._closed(verts, meshes._ring_faces(rings, n))


def test_no_part_has_a_flat_face_over_mjx_s_vertex_cap(tmp_path):
    from mujoco.mjx._src import mesh as mjx_mesh

    assert meshes.MAX_FACE_VERTICES == mjx_mesh._MAX_HULL_FACE_VERTICES
    cone = _cone()
    hull = cone.vertices[scipy.spatial.ConvexHull(cone.vertices).vertices]
    assert len(hull) == 25 and meshes.hull_face_sizes(hull).max() == 24
    # the cone as MuJoCo would collide it: MJX warns
    spec = mujoco.MjSpec()
    spec.add_mesh(name="raw", uservert=hull.ravel())
    spec.worldbody.add_body().add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="raw")
    assert _mjx_face_warnings(spec.compile()) == ["raw"]
    # capped: a subset of its vertices, inside its hull, most of its volume, no warning
    capped = meshes.cap_face_vertices(hull)
    assert meshes.hull_face_sizes(capped).max() <= 20
    assert np.linalg.norm(capped[:, None] - hull[None], axis=-1).min(1).max() == 0.0
    assert 0.9 * cone.volume < scipy.spatial.ConvexHull(capped).volume < cone.volume
    # a part with no face over the cap is returned as it is
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    assert meshes.cap_face_vertices(cube) is cube
    # and a scene file's cone (convex: one part, its hull) compiles to a part MJX takes as is
    cone.export(str(tmp_path / "cone.obj"))
    f = tmp_path / "cone.yaml"
    f.write_text("objects:\n  - {name: cone, mesh: cone.obj, density: 1000, pose: [0, 0, 0]}\n")
    from mjxgrasp.scene import catalogue as scenes

    model = scenes.build_scene(f).compile()
    assert _mjx_face_warnings(model) == []
    body = objects.object_bodies(model)[0][0]
    # the mass is the mesh's (density x volume) whatever the cap took from the part
    assert model.body_mass[body] == pytest.approx(1000 * cone.volume, rel=1e-6)


# -------------------------------------------------------------------- physics of mesh objects

# blob_2 (examples/novel: 110 g, one 32-vertex hull) as it was one step before it landed
# spinning on the table in grasp 1948 of clutter_3's mixed set (10 000, seed 0), step 60:
# freejoint qpos (x, y moved to the blob's own scene) and qvel
_BLOB_QPOS = [0.0, 0.0, 0.00534788286654797, 0.200885622913311, -0.0878549706257202,
              -0.02668910029567859, 0.9753020878520111]
_BLOB_QVEL = [0.17673500417772867, 0.4259625669184599, -0.15988770130662283,
              -1.1646821323850751, 5.007450763201988, 4.882747655536091]
_BLOB = str(ROOT / "examples" / "novel" / "blob_2.yaml")


def _blob_energy_after_landing(cfg=None, steps=4):
    """(energy before, energies after each step [J], warnings) of blob_2 landing from the
    state above, the gripper 40 cm up: its kinetic energy (principal inertia, COM
    velocity) plus its potential energy."""
    from mjxgrasp.sim.protocol import SimConfig

    sim = build_model(_BLOB, cfg or SimConfig())
    m = sim.mj_model
    d = mujoco.MjData(m)
    b = int(sim.object_body[0])
    qa, va = m.jnt_qposadr[m.body_jntadr[b]], m.jnt_dofadr[m.body_jntadr[b]]
    d.qpos[qa:qa + 7], d.qvel[va:va + 6] = _BLOB_QPOS, _BLOB_QVEL
    d.qpos[sim.base_qadr[2]] = d.ctrl[2] = 0.4  # the gripper far above
    mujoco.mj_forward(m, d)

    def energy():
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 1)
        return (0.5 * m.body_mass[b] * vel[3:] @ vel[3:] + 0.5 * m.body_inertia[b] @ vel[:3] ** 2
                + m.body_mass[b] * -m.opt.gravity[2] * d.xipos[b, 2])

    e0, out = energy(), []
    for _ in range(steps):
        mujoco.mj_step(m, d)
        out.append(energy())
    return e0, np.array(out), int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)


def test_a_light_mesh_body_landing_spinning_on_the_table_loses_energy():
    from mjxgrasp.sim.protocol import SimConfig

    e0, e, warned = _blob_energy_after_landing()
    # a frictional contact only dissipates: no step adds energy (1 uJ of rounding)
    assert np.all(np.diff(np.concatenate([[e0], e])) < 1e-6) and not warned
    # the regression: at the built-in scenes' 6 line-search steps the first contact step's
    # Newton solve stops unconverged and throws the blob (40x its energy; it diverged at its
    # next landing in the clutter)
    e0, e, _ = _blob_energy_after_landing(SimConfig(mesh_ls_iterations=6))
    assert e[1] > 10 * e0


def test_mesh_scenes_get_the_mesh_line_search_and_built_in_scenes_keep_theirs():
    from mjxgrasp.sim.protocol import SimConfig

    cfg = SimConfig()
    blob = build_model(_BLOB).mj_model
    assert blob.opt.ls_iterations == cfg.mesh_ls_iterations == 10
    assert blob.numeric(meshes.MESH_SCENE).data[0] == 1  # one mesh object
    for scene in ("plate", "cup", "cup_knife", "box_cup_bottle"):
        m = build_model(scene).mj_model
        assert m.opt.ls_iterations == cfg.ls_iterations == 6, scene
        names = [m.numeric(i).name for i in range(m.nnumeric)]
        assert meshes.MESH_SCENE not in names, scene


def test_a_mesh_body_s_inertia_is_its_collision_part_s_not_the_drawn_mesh_s():
    sim = build_model(_BLOB)
    m, b = sim.mj_model, int(sim.object_body[0])
    geoms = range(m.body_geomadr[b], m.body_geomadr[b] + m.body_geomnum[b])
    parts = [g for g in geoms if m.geom_contype[g]]
    assert len(parts) == 1 and all(m.geom_contype[g] == 0 for g in geoms if g not in parts)
    # the hull of the part's vertices, as trimesh computes its inertia (an independent oracle)
    mid = m.geom_dataid[parts[0]]
    v = m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
    hull = trimesh.convex.convex_hull(v)
    hull.density = m.body_mass[b] / hull.volume
    np.testing.assert_allclose(np.sort(m.body_inertia[b]),
                               np.sort(np.linalg.eigvalsh(hull.moment_inertia)), rtol=1e-6)


# -------------------------------------------------------------------- thin parts

def test_part_width_is_exact_on_shapes_of_known_width():
    """Widths known in closed form: a 10 x 5 x 0.1 cm slab turned at random (facet against
    vertex: 1 mm along its short side), a sliver tetrahedron whose two opposite edges are
    1 mm apart (edge against edge: every facet is wider), a flat polygon (0)."""
    from scipy.spatial.transform import Rotation

    rot = Rotation.random(random_state=3).as_matrix()
    slab = np.array([[x, y, z] for x in (-.05, .05) for y in (-.025, .025) for z in (-5e-4, 5e-4)])
    w, n = meshes.part_width(slab @ rot.T)
    assert w == pytest.approx(1e-3, rel=1e-9) and abs(n @ rot[:, 2]) == pytest.approx(1.0)
    tet = np.array([[-.03, 0, 0], [.03, 0, 0], [0, -.03, 1e-3], [0, .03, 1e-3]])
    hull = scipy.spatial.ConvexHull(tet)
    facet = min(np.ptp(tet @ e[:3]) for e in hull.equations)
    assert facet > 1.5e-3  # the facets alone would miss it
    assert meshes.part_width(tet)[0] == pytest.approx(1e-3, rel=1e-9)
    flat = np.c_[np.random.default_rng(0).uniform(-.02, .02, (10, 2)), np.zeros(10)]
    assert meshes.part_width(flat)[0] == 0.0


def test_thin_parts_are_thickened_to_the_minimum_and_wide_ones_kept():
    from scipy.spatial.transform import Rotation

    rot = Rotation.random(random_state=4).as_matrix()
    slab = np.array([[x, y, z] for x in (-.05, .05) for y in (-.025, .025) for z in (-5e-4, 5e-4)])
    t = meshes.thicken_part(slab @ rot.T) @ rot  # back in the slab's frame
    # stretched about its mid-plane along its thin side only: 10 x 5 x 0.2 cm
    np.testing.assert_allclose(np.ptp(t, 0), [0.1, 0.05, meshes.MIN_PART_WIDTH], rtol=1e-6)
    np.testing.assert_allclose(t.mean(0), 0.0, atol=1e-12)
    # a flat outline is extruded by +-1 mm: twice its vertices, its area x 2 mm of volume
    rng = np.random.default_rng(1)
    flat = np.c_[rng.uniform(-.02, .02, (10, 2)), np.full(10, 0.01)]
    area = scipy.spatial.ConvexHull(flat[:, :2]).volume
    ext = meshes.thicken_part(flat)
    assert len(ext) == 2 * len(scipy.spatial.ConvexHull(flat[:, :2]).vertices)
    assert scipy.spatial.ConvexHull(ext).volume == pytest.approx(area * meshes.MIN_PART_WIDTH)
    # a flat outline of more vertices than the cap allows is refused, naming it
    circle = np.c_[np.cos(np.linspace(0, 2 * np.pi, 40, endpoint=False)),
                   np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False)), np.zeros(40)] * 0.02
    with pytest.raises(ValueError, match="flat .* 40 vertices"):
        meshes.thicken_part(circle, where="disc: collision part 0")
    cube = np.array([[x, y, z] for x in (0, .02) for y in (0, .02) for z in (0, .02)], float)
    assert meshes.thicken_part(cube) is cube


def test_a_thin_plate_s_collision_part_is_thickened_in_the_compiled_model(tmp_path, capsys):
    """A 6 x 4 x 0.1 cm plate from a file: MuJoCo's compiled collision mesh is 2 mm thick,
    the drawn mesh keeps its 1 mm, and `scenes --check` says so."""
    from mjxgrasp.cli import main
    from mjxgrasp.scene import catalogue

    trimesh.creation.box([0.06, 0.04, 0.001]).export(str(tmp_path / "plate.stl"))
    f = tmp_path / "thin.yaml"
    f.write_text("objects:\n  - {name: card, mesh: plate.stl, mass: 0.01, pose: [0, 0, 0]}\n")
    model = catalogue.build_scene(f).compile()
    thick = {}
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        m = model.geom_dataid[g]
        v = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        # MuJoCo stores a mesh in its principal frame: the thin side is one of its axes
        thick[bool(model.geom_contype[g] or model.geom_conaffinity[g])] = float(np.ptp(v, 0).min())
    assert thick[True] == pytest.approx(meshes.MIN_PART_WIDTH, rel=1e-6)
    assert thick[False] == pytest.approx(0.001, rel=1e-6)
    assert main(["scenes", "--check", str(f)]) == 0
    assert "1 collision part thinner than 2 mm thickened" in capsys.readouterr().out
