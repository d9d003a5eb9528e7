"""Scene files (`mjxgrasp.scene.scenefile`): the schema's errors (one line, exit 2, no files),
masses against trimesh and the primitives' volumes, drops that come to rest without overlap
(MuJoCo C), seeds, a calibrated rig read back against the rig it was written from (OpenCV),
the scene's name in results, `scenes --check`'s preview, numbers YAML reads as text and
explicit poses off the table."""

import os

import matplotlib.image
import mujoco
import numpy as np
import pytest
import scipy.spatial
import trimesh
from tests.helpers import cli_fails

from mjxgrasp import cli
from mjxgrasp.scene import meshes, objects, scenefile, catalogue as scenes
from mjxgrasp.sim.model import build_model

PRIMS = """\
objects:
  - {name: can, cylinder: {radius: 0.03, height: 0.1}, density: 800, pose: [0.1, 0, 0]}
  - {name: ball, sphere: 0.025, mass: 0.05, pose: drop}
  - {name: pill, capsule: {radius: 0.015, height: 0.08}, rotate: [90, 0, 0], pose: drop}
  - {name: brick, box: [0.06, 0.04, 0.03], density: 600, friction: [0.8, 0.01, 0.001], pose: drop}
placement: {seed: 3, region: [0.4, 0.3]}
"""


def _write(d, name, text):
    f = d / name
    f.write_text(text)
    return f


def test_primitives_masses_and_shapes(tmp_path):
    f = _write(tmp_path, "prims.yaml", PRIMS)
    m = scenes.build_scene(f).compile()
    ids, names = objects.object_bodies(m)
    mass = dict(zip(names, m.body_subtreemass[ids]))
    prism = scipy.spatial.ConvexHull(meshes.cylinder_points(0.03, 0.1)).volume
    assert mass["can"] == pytest.approx(800 * prism)
    assert prism == pytest.approx(np.pi * 0.03**2 * 0.1, rel=0.03)  # 16-gon about the circle
    assert mass["ball"] == pytest.approx(0.05)
    assert mass["brick"] == pytest.approx(600 * 0.06 * 0.04 * 0.03)
    r = 0.015  # the capsule: 8 cm end to end, a 5 cm cylinder and two half spheres
    assert mass["pill"] == pytest.approx(1000 * (np.pi * r**2 * 0.05 + 4 / 3 * np.pi * r**3))
    types = {n: {int(m.geom_type[g]) for g in range(m.ngeom) if m.geom_bodyid[g] == b}
             for b, n in zip(ids, names)}
    assert types["can"] == {int(mujoco.mjtGeom.mjGEOM_MESH)}  # no cylinder (docs/readings.md sec. 9)
    can_mesh = m.geom_dataid[[g for g in range(m.ngeom) if m.geom_bodyid[g] == ids[0]][0]]
    assert m.mesh_vertnum[can_mesh] == 32
    brick = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ids[names.index("brick")]][0]
    np.testing.assert_allclose(m.geom_friction[brick], [0.8, 0.01, 0.001])
    assert m.geom_condim[brick] == 3 and m.geom_margin[brick] == 0


def test_textures_of_the_table_and_an_object_are_rendered(tmp_path):
    from mjxgrasp.vision.render import render_scene

    stripes = np.zeros((32, 32, 3), np.uint8)
    stripes[:, ::8] = (250, 250, 250)
    matplotlib.image.imsave(tmp_path / "stripes.png", stripes)
    green = np.full((16, 16, 3), (20, 200, 40), np.uint8)
    matplotlib.image.imsave(tmp_path / "green.png", green)
    f = _write(tmp_path, "tex.yaml", "table: {size: [1.2, 0.8], texture: stripes.png}\n"
               "objects:\n  - {box: [0.08, 0.08, 0.08], texture: green.png, pose: [0, 0, 0]}\n")
    frame, *_ = render_scene(str(f), width=160, height=120, multisamples=0)
    obj, table = frame.seg_left >= 0, frame.seg_left < 0
    rgb = frame.left.astype(float)
    # the box shows its green image (shaded), the table its black and white stripes
    assert obj.sum() > 100 and np.median(rgb[obj][:, 1] - rgb[obj][:, 0]) > 40
    grey = rgb[table].mean(1)
    assert np.percentile(grey, 5) < 40 and np.percentile(grey, 95) > 150


def test_dropped_objects_rest_apart_and_the_same_seed_gives_the_same_scene(tmp_path):
    f = _write(tmp_path, "prims.yaml", PRIMS)
    a = scenes.layout(f)
    scenefile._load.cache_clear()
    scenefile._layout.cache_clear()
    b = scenes.layout(f)
    assert [p.pose for p in a.placements] == [p.pose for p in b.placements]
    c = scenes.layout(f, seed=1)
    dropped = [i for i, p in enumerate(a.placements) if p.pose is not None]
    assert dropped == [1, 2, 3]
    assert all(np.linalg.norm(np.subtract(a.placements[i].xy, c.placements[i].xy)) > 1e-3
               for i in dropped)
    # the placed can is re-placed by hand at seed 1 (+-5 mm), the rig does not move
    assert 0 < np.linalg.norm(np.subtract(a.placements[0].xy, c.placements[0].xy)) <= 0.0075
    np.testing.assert_allclose(scenes.rig_poses(c)["left"][0], scenes.rig_poses(a)["left"][0])
    # at rest: the built scene, simulated on, stays where it is, nothing penetrates
    m = scenes.build_scene(f).compile()
    d = mujoco.MjData(m)
    ids, _ = objects.object_bodies(m)
    mujoco.mj_forward(m, d)
    start = d.xpos[ids].copy()
    for _ in range(250):
        mujoco.mj_step(m, d)
    assert np.abs(d.xpos[ids] - start).max() < 2e-3
    assert all(c.dist > -1e-3 for c in d.contact[:d.ncon])
    # the capsule was laid on its side by `rotate` and rests so: its axis is horizontal
    pill = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ids[2]]
    assert len(pill) == 1 and abs(d.geom_xmat[pill[0]].reshape(3, 3)[2, 2]) < 0.05


def test_a_mesh_scene_builds_with_its_stem_as_name(tmp_path):
    m = meshes.mug()
    m.export(str(tmp_path / "cup.ply"))
    f = _write(tmp_path, "my_mug.yaml",
               "objects:\n  - {mesh: cup.ply, density: 2400, pose: [0, 0, 15]}\n")
    sim = build_model(str(f))
    assert sim.scene == "my_mug" and sim.object_names == ("cup",)
    assert scenes.scene_label(str(f)) == "my_mug"
    ids, _ = objects.object_bodies(sim.mj_model)
    assert sim.mj_model.body_subtreemass[ids[0]] == pytest.approx(2400 * m.volume)
    s = scenes.layout(str(f))
    assert s.name == "my_mug" and len(s.digest) == 64 and s.source == str(f)
    assert "my_mug" in scenes.describe(str(f))


def test_urdf_and_mjcf_objects(tmp_path):
    _write(tmp_path, "block.xml", """<mujoco><worldbody><body name="b">
      <geom type="box" size="0.02 0.03 0.01" mass="0.1"/>
      <geom type="sphere" size="0.01" pos="0 0 0.02" contype="0" conaffinity="0" rgba="1 0 0 1"/>
    </body></worldbody></mujoco>""")
    _write(tmp_path, "can.urdf", """<robot name="can"><link name="can">
      <inertial><mass value="0.2"/>
        <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
      <collision><geometry><cylinder radius="0.03" length="0.1"/></geometry></collision>
    </link></robot>""")
    f = _write(tmp_path, "files.yaml", "objects:\n  - {mjcf: block.xml, pose: [0, 0, 0]}\n"
               "  - {urdf: can.urdf, pose: [0.15, 0, 0]}\n")
    m = scenes.build_scene(f).compile()
    ids, names = objects.object_bodies(m)
    assert names == ["block", "can"]
    mass = dict(zip(names, m.body_subtreemass[ids]))
    assert mass["can"] == pytest.approx(0.2)  # the file's own mass
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # the block rests on its box (2 cm high); the visual sphere does not collide
    bb = [g for g in range(m.ngeom) if m.geom_bodyid[g] == ids[0]]
    assert sorted(int(m.geom_contype[g]) for g in bb) == [0, objects.CT_OBJECT]
    assert d.geom_xpos[bb[0]][2] == pytest.approx(0.011, abs=1e-6)  # 1 mm drop + half height
    arts = _write(tmp_path, "arm.xml", """<mujoco><worldbody><body><geom size="0.01"/>
      <body><joint type="hinge"/><geom size="0.01" pos="0 0 0.05"/></body></body>
      </worldbody></mujoco>""")
    assert arts.exists()
    g = _write(tmp_path, "bad.yaml", "objects:\n  - {mjcf: arm.xml}\n")
    with pytest.raises(ValueError, match=r"objects\[0\]\.mjcf: arm.xml: an articulated"):
        scenefile.load(g)


def test_urdf_package_uris(tmp_path, capsys, monkeypatch):
    """A ROS package's URDF (urdf/x.urdf naming meshes/x.obj as package://x/meshes/x.obj):
    the mesh is found from the file's parent folder, collides as the box it is (mass from the
    file), and one found nowhere exits 2 naming the URI; `$ROS_PACKAGE_PATH` is searched."""
    pkg = tmp_path / "ws" / "thing"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    trimesh.creation.box((0.05, 0.04, 0.06)).export(str(pkg / "meshes" / "thing.obj"))

    def urdf(uri):
        return (f'<robot name="thing"><link name="base"><inertial><mass value="0.2"/><inertia '
                f'ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
                f'<collision><geometry><mesh filename="{uri}"/></geometry></collision>'
                f'</link></robot>')

    _write(pkg / "urdf", "thing.urdf", urdf("package://thing/meshes/thing.obj"))
    f = _write(tmp_path, "s.yaml",
               "objects:\n  - {urdf: ws/thing/urdf/thing.urdf, pose: [0, 0, 0]}\n")
    m = scenes.build_scene(f).compile()
    ids, _ = objects.object_bodies(m)
    assert m.body_subtreemass[ids[0]] == pytest.approx(0.2)
    sizes = sorted(np.round(2 * m.geom_size[g], 4).tolist() for g in range(m.ngeom)
                   if m.geom_bodyid[g] == ids[0] and m.geom_contype[g])
    assert len(sizes) == 1  # one convex part: the box
    # elsewhere: through $ROS_PACKAGE_PATH only
    other = tmp_path / "elsewhere"
    other.mkdir()
    _write(other, "thing.urdf", urdf("package://thing/meshes/thing.obj"))
    g = _write(tmp_path, "o.yaml",
               "objects:\n  - {urdf: elsewhere/thing.urdf, pose: [0, 0, 0]}\n")
    cli_fails(capsys, ["scenes", "--check", g, "--preview", tmp_path / "p.png"],
              "objects[0].urdf", "package://thing/meshes/thing.obj", "ROS_PACKAGE_PATH")
    assert not (tmp_path / "p.png").exists()
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))
    assert objects.object_bodies(scenes.build_scene(g).compile())[1] == ["thing"]


def test_a_calibrated_rig_renders_from_the_calibrated_poses(tmp_path):
    from mjxgrasp.rig import StereoRig

    cup = scenes.build_scene("cup").compile()
    ref = StereoRig.from_mujoco(cup)  # the built-in cup rig, world = table at z = 0
    T = ref.T_world_left.copy()
    T[2, 3] += 0.75  # the calibration's world has the table top 75 cm up
    StereoRig(ref.K1, ref.D1, ref.K2, ref.D2, ref.R, ref.T, ref.image_size, T).to_yaml(
        tmp_path / "rig.yaml")  # written by OpenCV
    f = _write(tmp_path, "cal.yaml", "table: {height: 0.75}\nrig: {calibration: rig.yaml}\n"
               "objects:\n  - {box: [0.05, 0.05, 0.05], pose: [0, 0, 0]}\n")
    got = StereoRig.from_mujoco(scenes.build_scene(f).compile())
    for k in ("K1", "K2", "R", "T", "T_world_left"):
        np.testing.assert_allclose(getattr(got, k), getattr(ref, k), atol=1e-6, err_msg=k)
    # a distorted calibration is refused, naming the key
    StereoRig(ref.K1, [0.1, 0, 0, 0, 0], ref.K2, ref.D2, ref.R, ref.T, ref.image_size,
              T).to_yaml(tmp_path / "distorted.yaml")
    g = _write(tmp_path, "dist.yaml", "rig: {calibration: distorted.yaml}\n"
               "objects:\n  - {box: [0.05, 0.05, 0.05]}\n")
    with pytest.raises(ValueError, match=r"dist.yaml: rig.calibration: distorted.yaml: D1 is not"):
        scenefile.load(g)


def test_scenes_check_prints_the_objects_and_renders_a_preview(tmp_path, capsys, monkeypatch):
    f = _write(tmp_path, "prims.yaml", PRIMS)
    monkeypatch.setenv("MJXGRASP_PROGRESS", "1")  # the stage bar, as on a terminal
    assert cli.main(["scenes", "--check", str(f)]) == 0
    captured = capsys.readouterr()
    out = captured.out
    for name in ("can", "ball", "pill", "brick", "dropped ->", "1 (convex)"):
        assert name in out, out
    # its stages, counted, the imports first (they take seconds); the bar leaves stdout alone
    for k, what in ((1, "importing MuJoCo"), (2, "reading the scene file"), (3, "compiling"),
                    (4, "checking that MJX takes it"), (5, "rendering the preview")):
        assert f"[{k}/5] {what}" in captured.err, captured.err
    assert "[" not in out.splitlines()[0] and f"wrote {tmp_path / 'prims.preview.png'}" in captured.err
    img = matplotlib.image.imread(tmp_path / "prims.preview.png")
    assert img.shape[:2] == (480, 2 * 640 + 6)
    left, parts = img[:, :640, :3], img[:, 646:, :3]
    table = np.asarray(objects.TABLE_RGBA[:3])
    # the objects are seen in both halves: pixels far from the table's colour
    for half in (left, parts):
        assert (np.abs(half - table).max(-1) > 0.3).mean() > 0.005


# -------------------------------------------------------------------- bad files


def _bad(tmp_path, capsys, text, *fragments, extra=None):
    """`scenes --check` on `text`: exit 2, one line naming every fragment, no file written."""
    d = tmp_path / f"case{len(list(tmp_path.iterdir()))}"
    d.mkdir()
    for name, content in (extra or {}).items():
        if isinstance(content, trimesh.Trimesh):
            content.export(str(d / name))
        else:
            (d / name).write_text(content)
    f = _write(d, "scene.yaml", text)
    before = sorted(os.listdir(d))
    cli_fails(capsys, ["scenes", "--check", f, "--preview", d / "p.png"], *fragments)
    assert sorted(os.listdir(d)) == before


def test_unknown_keys_are_refused(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects:\n  - {box: [0.1, 0.1, 0.1], colour_x: [1, 0, 0]}\n",
         "scene.yaml: objects[0].colour_x: unknown key")


def test_unknown_top_and_nested_keys_are_refused(tmp_path, capsys):
    _bad(tmp_path, capsys,
         "objects:\n  - {box: [0.1, 0.1, 0.1]}\ntable: {colour: [1, 0, 0], legs: 4}\n",
         "scene.yaml: table.legs: unknown key")


def test_a_bad_value_names_the_key(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects:\n  - {box: [0.1, 0.1, 0.1]}\n  - {sphere: 0.02, scale: -1}\n",
         "scene.yaml: objects[1].scale: must be > 0")


def test_a_missing_mesh_file(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects:\n  - {mesh: nothere.obj}\n",
         "scene.yaml: objects[0].mesh: nothere.obj: no such file")


def test_a_mesh_path_that_is_a_folder(tmp_path, capsys):
    folder = tmp_path.parent / f"{tmp_path.name}_meshes"
    folder.mkdir()
    _bad(tmp_path, capsys, f"objects:\n  - {{mesh: {folder}}}\n",
         f"scene.yaml: objects[0].mesh: {folder}: is a folder, not a file")


def test_an_empty_mesh(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects:\n  - {mesh: empty.obj}\n", "objects[0].mesh", "empty",
         extra={"empty.obj": "# nothing\n"})


def test_a_mesh_with_a_hole(tmp_path, capsys):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    _bad(tmp_path, capsys, "objects:\n  - {mesh: holed.stl}\n", "objects[0].mesh: holed.stl",
         "1 hole (4 open edges", extra={"holed.stl": trimesh.Trimesh(box.vertices, box.faces[:-2])})


def test_a_mesh_with_a_hole_is_closed_by_repair(tmp_path, capsys):
    """`repair: true` (MeshFix): the mug with its floor cut away is refused as it is, and
    repaired it encloses the closed mug's volume (the oracle: the mesh before the cut) and
    builds a model whose object weighs density x that volume; `scenes --check` says what was
    repaired. A repair on a primitive is refused."""
    closed = meshes.mug()
    cut = closed.triangles_center[:, 2] < 1e-3
    assert cut.sum() >= 16
    holed = trimesh.Trimesh(closed.vertices, closed.faces[~cut])
    _bad(tmp_path, capsys, "objects:\n  - {mesh: open_mug.stl}\n", "1 hole",
         "repair: true", extra={"open_mug.stl": holed})
    d = tmp_path / "repaired"
    d.mkdir()
    holed.export(str(d / "open_mug.stl"))
    f = _write(d, "scene.yaml", "objects:\n  - {mesh: open_mug.stl, repair: true, "
                                "density: 1000, pose: [0, 0, 0]}\n")
    assert cli.main(["scenes", "--check", str(f), "--preview", str(d / "p.png")]) == 0
    assert "open_mug: repaired by MeshFix" in capsys.readouterr().out
    m = scenes.build_scene(f).compile()
    ids, _ = objects.object_bodies(m)
    assert m.body_subtreemass[ids[0]] == pytest.approx(1000 * closed.volume, rel=1e-3)
    _bad(tmp_path, capsys, "objects:\n  - {box: [0.1, 0.1, 0.1], repair: true}\n",
         "objects[0].repair", "not a box")


def test_a_textured_file_with_seams_builds_in_its_own_colour(tmp_path):
    """A textured OBJ (its vertices repeated along every UV seam, as a scan's are) is one
    closed surface: it builds without `repair`, collides as the closed box (mass = density x
    the box's volume) and is drawn in its texture's colour, the scene file giving none."""
    from PIL import Image

    box = trimesh.creation.box((0.05, 0.04, 0.03))
    v = box.vertices[box.faces].reshape(-1, 3)  # every face its own three vertices
    uv = np.random.default_rng(0).random((len(v), 2))
    red = (200, 30, 30)
    texture = trimesh.visual.TextureVisuals(uv=uv, image=Image.new("RGB", (8, 8), red))
    seamed = trimesh.Trimesh(v, np.arange(len(v)).reshape(-1, 3), process=False, visual=texture)
    seamed.export(str(tmp_path / "tin.obj"))
    assert not trimesh.load(str(tmp_path / "tin.obj"), force="mesh").is_watertight
    f = _write(tmp_path, "scene.yaml",
               "objects:\n  - {mesh: tin.obj, density: 500, pose: [0, 0, 0]}\n")
    m = scenes.build_scene(f).compile()
    ids, _ = objects.object_bodies(m)
    assert m.body_subtreemass[ids[0]] == pytest.approx(500 * 0.05 * 0.04 * 0.03, rel=1e-6)
    rgba = m.geom_rgba[m.geom_bodyid == ids[0]]
    assert len(rgba) and np.allclose(rgba, (*np.array(red) / 255, 1.0), atol=1e-6)


def test_a_mesh_in_millimetres(tmp_path, capsys):
    mm = trimesh.creation.box((50.0, 80.0, 95.0))
    _bad(tmp_path, capsys, "objects:\n  - {mesh: mm.ply}\n", "objects[0]", "95 m across",
         "scale: 0.001", extra={"mm.ply": mm})


def test_overlapping_explicit_poses(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects:\n  - {name: a, box: [0.1, 0.1, 0.1], pose: [0, 0, 0]}\n"
         "  - {name: b, cylinder: {radius: 0.03, height: 0.1}, pose: [0.07, 0, 0]}\n",
         "scene.yaml", "'a' and 'b' overlap")


def test_not_yaml_and_no_objects(tmp_path, capsys):
    _bad(tmp_path, capsys, "objects: [\n", "scene.yaml: not valid YAML")
    _bad(tmp_path, capsys, "table: {size: [1, 1]}\n", "scene.yaml: objects: missing")


def test_commands_take_a_scene_file_and_refuse_a_missing_one(tmp_path, capsys):
    cli_fails(capsys, ["run", "--scene", tmp_path / "none.yaml"], "none.yaml", "no such file")
    cli_fails(capsys, ["run", "--scene", "nosuchscene"], "unknown scene", "FILE.yaml")
    cli_fails(capsys, ["reflex", "--scene", tmp_path / "none.yaml"], "no such file")


def test_numbers_written_as_yaml_reads_text(tmp_path, capsys):
    """PyYAML (YAML 1.1) reads `1e-9` as a string: such numbers are taken as numbers; text
    that is no number is still refused."""
    import yaml

    assert yaml.safe_load("mass: 1e-9")["mass"] == "1e-9"  # the trap
    f = _write(tmp_path, "s.yaml", "objects:\n  - {box: [0.05, 0.05, 0.05], mass: 1e-9, "
               "friction: 5E-1, pose: [0, 0, 0]}\n")
    r, = scenefile.load(f).reports
    assert r.mass == 1e-9
    _bad(tmp_path, capsys, "objects:\n  - {box: [0.05, 0.05, 0.05], mass: 1e-9kg}\n",
         "objects[0].mass: must be a number, got '1e-9kg'")


def test_an_explicit_pose_must_keep_the_object_on_the_table(tmp_path, capsys):
    """The table top is `table.size` (default 2 x 2 m) centred on the origin: a box at x = 5 m
    is refused; a 16 x 2 cm box at x = 0.93 m reaches 1.01 m along x (refused) but 0.94 m
    turned by 90 deg (accepted); a larger table takes it."""
    box = "{name: bar, box: [0.16, 0.02, 0.02], pose: [%s]}"
    _bad(tmp_path, capsys, "objects:\n  - " + box % "5, 0, 0" + "\n",
         "objects[0].pose: x 5, y 0", "off the table top (2 x 2 m", "|x| <= 1")
    _bad(tmp_path, capsys, "objects:\n  - " + box % "0.93, 0, 0" + "\n",
         "reaches |x| 1.01")
    f = _write(tmp_path, "turned.yaml", "objects:\n  - " + box % "0.93, 0, 90" + "\n")
    assert scenefile.load(f).reports[0].placement.startswith("x +0.930")
    g = _write(tmp_path, "wide.yaml", "table: {size: [10.5, 2]}\nobjects:\n  - "
               + box % "5, 0, 0" + "\n")
    assert len(scenefile.load(g).reports) == 1


def test_the_drop_settles_under_the_physics_options():
    """A scene file's drop simulation sets its MuJoCo options itself (the world description
    imports no simulator); they are the physics' defaults, `configure(spec, SimConfig())`."""
    import mujoco

    from mjxgrasp.scene import catalogue, scenefile
    from mjxgrasp.sim.model import configure
    from mjxgrasp.sim.protocol import SimConfig

    a, b = catalogue.build_scene("cup"), catalogue.build_scene("cup")
    scenefile._settle_options(a)
    configure(b, SimConfig())
    ma, mb = a.compile(), b.compile()
    for field in ("timestep", "integrator", "cone", "impratio", "solver", "iterations",
                  "ls_iterations"):
        assert getattr(ma.opt, field) == getattr(mb.opt, field), field
    np.testing.assert_array_equal(ma.geom_solref, mb.geom_solref)
    np.testing.assert_array_equal(ma.jnt_solref, mb.jnt_solref)
    assert [ma.numeric(i).name for i in range(ma.nnumeric)] == \
        [mb.numeric(i).name for i in range(mb.nnumeric)]
    np.testing.assert_array_equal(ma.numeric_data, mb.numeric_data)
    assert isinstance(ma, mujoco.MjModel)
