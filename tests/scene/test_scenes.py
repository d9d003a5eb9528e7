"""Scenes and objects: compile, MJX acceptance, resting on the table (C engine and MJX against
it), clutter determinism and non-overlap, the stereo rig (pinhole projection), the CLI.

The checks are independent of the builders' own bookkeeping: rest heights come from the
compiled geometry (box corners, mesh vertices, capsule ends) after simulating, overlap from
MuJoCo's collision detection, projections from cam_xpos / cam_xmat / fovy.
"""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest

from mjxgrasp import cli
from mjxgrasp.scene import objects, catalogue as scenes
from mjxgrasp.sim.contacts import collision_pairs

EXPECTED_SCENES = ["plate", "cup", "cup_knife", "box_cup_bottle", "dinner_plate", "puncher", "tape",
                   "canister", "magnifier_clutter", "clutter"]
FIXED_SCENES = [n for n in EXPECTED_SCENES if n != "clutter"]
W, H = scenes.STEREO.width, scenes.STEREO.height

_MODELS: dict = {}



def _bodies(m):
    """Body names of the movable objects."""
    from mjxgrasp.scene.objects import object_bodies

    return [m.body(i).name for i in object_bodies(m)[0]]

def _model(name: str, seed: int = 0) -> mujoco.MjModel:
    key = (name, seed)
    if key not in _MODELS:
        _MODELS[key] = scenes.build_scene(name, seed=seed).compile()
    return _MODELS[key]


def _object_geoms(m, body: str, collide_only: bool = False) -> list[int]:
    bid = m.body(body).id
    gs = range(m.body_geomadr[bid], m.body_geomadr[bid] + m.body_geomnum[bid])
    if collide_only:
        return [g for g in gs if m.geom_contype[g] | m.geom_conaffinity[g]]
    return list(gs)


def _geom_points(m, d, g) -> tuple[np.ndarray, float]:
    """World points of geom g and a radius to inflate them by (capsules)."""
    pos, mat, size = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
    t = m.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return pos + (corners * size) @ mat.T, 0.0
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        ends = np.array([[0, 0, -size[1]], [0, 0, size[1]]])
        return pos + ends @ mat.T, float(size[0])
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        i = m.geom_dataid[g]
        v = m.mesh_vert[m.mesh_vertadr[i] : m.mesh_vertadr[i] + m.mesh_vertnum[i]]
        return pos + v @ mat.T, 0.0
    raise AssertionError(f"unexpected geom type {t} on an object")


def _z_range(m, d, geoms) -> tuple[float, float]:
    lo, hi = np.inf, -np.inf
    for g in geoms:
        p, r = _geom_points(m, d, g)
        lo, hi = min(lo, p[:, 2].min() - r), max(hi, p[:, 2].max() + r)
    return lo, hi


def _kind(body: str, scene: str, seed: int = 0) -> str:
    return next(p.kind for p in scenes.layout(scene, seed=seed).placements if f"obj_{p.name}" == body)


# ------------------------------------------------------------------------------ catalogue


def test_list_and_unknown_names():
    assert scenes.list_scenes() == EXPECTED_SCENES
    with pytest.raises(ValueError, match="known scenes: plate, cup"):
        scenes.build_scene("mug")
    with pytest.raises(ValueError, match="unknown scene"):
        scenes.describe("mug")
    with pytest.raises(ValueError, match="unknown object kind"):
        objects.info("spoon")
    with pytest.raises(ValueError, match="table_contacts"):
        scenes.build_scene("cup", table_contacts="some")
    with pytest.raises(ValueError, match="finite"):
        objects.add_object(mujoco.MjSpec(), "cup", xy=(np.nan, 0.0))
    for n in EXPECTED_SCENES:
        line = scenes.describe(n)
        assert line.startswith(n + ":") and "\n" not in line


@pytest.mark.parametrize("name", EXPECTED_SCENES)
def test_model_conventions_and_mjx_accepts(name):
    from mujoco import mjx

    m = _model(name)
    mjx.put_model(m)  # must not raise (no cylinder-box pair, every collider exists)
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.vis.global_.offwidth >= 640 and m.vis.global_.offheight >= 480
    table = m.geom("table")
    assert table.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and np.allclose(table.pos, 0)
    assert not np.any(m.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
    bodies = _bodies(m)
    assert bodies and all(b.startswith("obj_") for b in bodies)
    # every non-world body is an object with exactly one freejoint
    assert len(bodies) == m.nbody - 1 and m.njnt == len(bodies)
    total = 0.0
    for b in bodies:
        bid = m.body(b).id
        assert m.jnt_type[m.body_jntadr[bid]] == mujoco.mjtJoint.mjJNT_FREE
        for g in _object_geoms(m, b):
            assert m.geom(g).name.startswith(b + "/")
            if m.geom_contype[g] | m.geom_conaffinity[g]:
                assert m.geom_condim[g] in (3, 4) and m.geom_margin[g] == 0.0
                if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
                    assert m.mesh_vertnum[m.geom_dataid[g]] <= 32
        mass = float(m.body_subtreemass[bid])
        assert mass == pytest.approx(objects.info(_kind(b, name)).mass, rel=1e-6)
        total += mass
    assert total > 0.05


@pytest.mark.parametrize("kind", objects.kinds())
def test_object_info_matches_geometry(kind):
    """Footprint radius, footprint rectangle and height agree with the compiled geometry."""
    spec = mujoco.MjSpec()
    objects.add_object(spec, kind, drop=0.0)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    inf, (x0, x1, y0, y1) = objects.info(kind), objects.footprint_rect(kind)
    pts, rad = zip(*(_geom_points(m, d, g) for g in range(m.ngeom)))
    for p, r in zip(pts, rad):
        assert np.hypot(p[:, 0], p[:, 1]).max() + r <= inf.footprint + 1e-4, kind
        assert np.all((p[:, 0] - r >= x0 - 1e-9) & (p[:, 0] + r <= x1 + 1e-9)), kind
        assert np.all((p[:, 1] - r >= y0 - 1e-9) & (p[:, 1] + r <= y1 + 1e-9)), kind
    lo, hi = _z_range(m, d, range(m.ngeom))
    assert lo == pytest.approx(0.0, abs=1e-6) and hi == pytest.approx(inf.height, abs=1e-3), kind
    assert m.body_subtreemass[1] == pytest.approx(inf.mass)


def test_plate_designs():
    """A plate design outside the catalog builds through `build_layout` like a catalog kind;
    the catalog's plate is that design, and its mass is porcelain's density times its volume."""
    import dataclasses

    kind = objects.plate_kind("plate", objects.saucer(0.08))
    base = scenes.layout("plate")
    scene = dataclasses.replace(base, placements=(scenes.Placement(kind, "plate", (0.0, 0.0), 0.0),))
    a, b = scenes.build_layout(scene).compile(), _model("plate")
    for f in ("geom_size", "geom_pos", "geom_quat", "body_mass", "cam_pos", "cam_quat"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert objects.info(kind) == dataclasses.replace(objects.info("plate"), description=kind.info.description)
    plate, dinner = objects.info("plate"), objects.info("dinner_plate")
    assert 2 * plate.footprint < 0.1 < 2 * dinner.footprint  # the gripper opens 10 cm
    assert 0.05 < plate.mass < 0.15 and 0.01 < plate.height < 0.03
    m = mujoco.MjSpec()
    objects.add_object(m, objects.plate_kind("p7", objects.saucer(0.07)))
    m = m.compile()
    assert m.body_subtreemass[1] == pytest.approx(2400.0 * objects.saucer(0.07).volume())
    with pytest.raises(ValueError, match="rim_width"):
        objects.PlateDesign(diameter=0.08, rim_width=0.05, height=0.02)


def test_colours_distinct_and_canister_textured():
    m = _model("magnifier_clutter")
    table = m.geom_rgba[m.geom("table").id, :3]
    for b in _bodies(m):
        for g in _object_geoms(m, b):
            if m.geom_group[g] == objects.GROUP_COLLISION:
                continue  # not rendered
            mat = m.geom_matid[g]
            rgb = m.geom_rgba[g, :3]
            if mat >= 0 and m.mat_texid[mat, mujoco.mjtTextureRole.mjTEXROLE_RGB] >= 0:
                t = m.mat_texid[mat, mujoco.mjtTextureRole.mjTEXROLE_RGB]
                n = m.tex_width[t] * m.tex_height[t] * m.tex_nchannel[t]
                tex = m.tex_data[m.tex_adr[t] : m.tex_adr[t] + n].reshape(-1, m.tex_nchannel[t])
                assert tex.std(axis=0).mean() > 30, "the tea canister must be strongly textured"
                rgb = tex.mean(axis=0)[:3] / 255.0
            assert np.linalg.norm(rgb - table) > 0.2, m.geom(g).name


# ------------------------------------------------------------------------------ physics


def _settle_case(name, seed=0):
    m = _model(name, seed)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    start = {b: d.xpos[m.body(b).id].copy() for b in _bodies(m)}
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    for b, p0 in start.items():
        bid = m.body(b).id
        lo, _ = _z_range(m, d, _object_geoms(m, b, collide_only=True))
        _, hi = _z_range(m, d, [g for g in _object_geoms(m, b)
                                if m.geom_group[g] != objects.GROUP_COLLISION])
        assert -0.003 < lo < 0.0005, f"{b}: lowest point {lo:.4f} m (fell through or floats)"
        assert abs(d.xpos[bid, 2]) < 0.003, f"{b}: origin at {d.xpos[bid, 2]:.4f}, rest is 0"
        assert hi == pytest.approx(objects.info(_kind(b, name, seed)).height, abs=0.003), b
        assert np.hypot(*(d.xpos[bid, :2] - p0[:2])) < 0.005, f"{b} slid"
        assert d.xmat[bid].reshape(3, 3)[2, 2] > math.cos(math.radians(2.0)), f"{b} tipped"
        assert np.linalg.norm(d.cvel[bid]) < 0.02, f"{b} still moving"


@pytest.mark.parametrize("name", EXPECTED_SCENES)
def test_objects_settle_on_table_c_engine(name):
    _settle_case(name)


def test_clutter_other_seeds_settle():
    for seed in (1, 2):
        _settle_case("clutter", seed)


def test_base_contacts_are_the_resting_parts():
    """With table_contacts='base' exactly the geoms touching the table at rest collide with it."""
    for name in ("cup", "plate", "dinner_plate", "puncher", "box_cup_bottle"):
        m = scenes.build_scene(name, table_contacts="base").compile()
        d = mujoco.MjData(m)
        for _ in range(300):
            mujoco.mj_step(m, d)
        table = m.geom("table").id
        touching, colliding = set(), set()
        for b in _bodies(m):
            for g in _object_geoms(m, b, collide_only=True):
                if _z_range(m, d, [g])[0] < 0.0005:
                    touching.add(g)
                if m.geom_conaffinity[g] & m.geom_contype[table]:
                    colliding.add(g)
        assert touching == colliding, name


def test_object_contacts_off_leaves_only_table_pairs():
    from mujoco.mjx._src import collision_driver

    m = scenes.build_scene("magnifier_clutter", object_contacts=False).compile()
    table = m.geom("table").id
    pairs = list(collision_driver.geom_pairs(m))
    assert pairs and all(table in (g1, g2) for g1, g2, _ in pairs)


def _tilted_drop(m, d):
    """Raise every object 1.5 cm and tilt it 3 deg about x: a non-trivial landing."""
    for b in _bodies(m):
        a = m.jnt_qposadr[m.body_jntadr[m.body(b).id]]
        d.qpos[a + 2] += 0.015
        q = np.zeros(4)
        h = math.radians(3.0) / 2
        mujoco.mju_mulQuat(q, d.qpos[a + 3 : a + 7].copy(), np.array([math.cos(h), math.sin(h), 0, 0]))
        d.qpos[a + 3 : a + 7] = q


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cup_knife", "canister"])
def test_mjx_matches_c_engine(name):
    """A jitted MJX rollout (300 steps) lands the objects where the C engine does."""
    import jax
    from mujoco import mjx

    m = _model(name)
    d = mujoco.MjData(m)
    _tilted_drop(m, d)
    mx, dx = mjx.put_model(m), mjx.put_data(m, d)
    n = 300

    def rollout(dx):
        return jax.lax.fori_loop(0, n, lambda i, x: mjx.step(mx, x), dx)

    # compile time is a benchmark's business (machine load decides it), not a test's
    out = jax.block_until_ready(jax.jit(rollout)(dx))
    for _ in range(n):
        mujoco.mj_step(m, d)
    xpos, xquat = np.asarray(out.xpos), np.asarray(out.xquat)
    assert np.all(np.isfinite(xpos))
    for b in _bodies(m):
        bid = m.body(b).id
        assert np.linalg.norm(xpos[bid] - d.xpos[bid]) < 1e-3, b
        dot = abs(float(np.dot(xquat[bid], d.xquat[bid])))
        assert 2 * math.degrees(math.acos(min(1.0, dot))) < 1.0, b
        assert abs(d.xpos[bid, 2]) < 0.003  # and both have landed


# ------------------------------------------------------------------------------ clutter


def test_clutter_deterministic_and_seed_dependent():
    a, b = scenes.layout("clutter", seed=3), scenes.layout("clutter", seed=3)
    assert a == b
    ma, mb = scenes.build_scene("clutter", seed=3).compile(), scenes.build_scene("clutter", seed=3).compile()
    assert np.array_equal(ma.body_pos, mb.body_pos) and np.array_equal(ma.body_quat, mb.body_quat)
    assert np.array_equal(ma.cam_pos, mb.cam_pos)
    layouts = [scenes.layout("clutter", seed=s).placements for s in range(6)]
    assert all(layouts[i] != layouts[j] for i in range(6) for j in range(i + 1, 6))


def test_clutter_objects_do_not_overlap():
    for seed in range(12):
        s = scenes.layout("clutter", seed=seed)
        kinds = [p.kind for p in s.placements]
        assert 3 <= len(kinds) <= 5 and len(set(kinds)) == len(kinds), (seed, kinds)
        m = _model("clutter", seed)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)  # MuJoCo's collision detection is the oracle
        body_of = m.geom_bodyid
        for c in d.contact[: d.ncon]:
            b1, b2 = body_of[c.geom1], body_of[c.geom2]
            assert c.dist >= 0 or b1 == 0 or b2 == 0, (seed, m.geom(c.geom1).name, m.geom(c.geom2).name)
        # and the geometry itself: no point of one object inside another's footprint circle
        for p in s.placements:
            for q in s.placements:
                if p is q:
                    continue
                pts = np.concatenate([_geom_points(m, d, g)[0][:, :2]
                                      for g in _object_geoms(m, f"obj_{p.name}")])
                r = np.hypot(*(pts - np.array(q.xy)).T).min()
                assert r > 0.0, (seed, p.kind, q.kind)


# ------------------------------------------------------------------------------ re-placement


def test_seed_zero_is_the_designed_scene():
    """Seed 0 of a fixed scene is the layout the committed results were made with."""
    deg = math.radians
    want = {"cup": [("cup", 0.0, 0.0, deg(-30))],
            "cup_knife": [("cup", -0.07, 0.04, deg(-40)), ("knife", 0.06, -0.06, deg(20))],
            "box_cup_bottle": [("cereal_box", -0.13, 0.05, deg(15)), ("cup", 0.0, -0.05, deg(-30)),
                               ("bottle", 0.12, 0.05, 0.0)],
            "plate": [("plate", 0.0, 0.0, 0.0)], "dinner_plate": [("dinner_plate", 0.0, 0.0, 0.0)]}
    for name in FIXED_SCENES:
        s = scenes.layout(name, seed=0)
        assert s == scenes.layout(name) and s.aim == (), name
        if name in want:
            assert [(p.kind, *p.xy, p.yaw) for p in s.placements] == want[name], name
        m = _model(name)
        for p in s.placements:
            assert np.array_equal(m.body(f"obj_{p.name}").pos[:2], p.xy), name


@pytest.mark.parametrize("name", FIXED_SCENES)
def test_jitter_small_seeded_distinct(name):
    """Seeds 1, 2 move every object by at most JITTER_XY in x, y and JITTER_YAW in yaw, differently
    for each seed, the same for the same seed; the cameras stay where seed 0 has them."""
    base = scenes.layout(name, seed=0).placements
    moved = {}
    for seed in (1, 2):
        s = scenes.layout(name, seed=seed)
        assert s == scenes.layout(name, seed=seed)
        assert [p.kind for p in s.placements] == [p.kind for p in base]
        d = np.array([(*np.subtract(p.xy, q.xy), p.yaw - q.yaw) for p, q in zip(s.placements, base)])
        assert np.all(np.abs(d[:, :2]) <= scenes.JITTER_XY) and np.all(np.abs(d[:, 2]) <= scenes.JITTER_YAW)
        assert np.all(np.abs(d) > 0), (name, seed, d)  # every object moved
        moved[seed] = d
        m, m0 = _model(name, seed), _model(name)
        assert np.array_equal(m.cam_pos, m0.cam_pos) and np.array_equal(m.cam_quat, m0.cam_quat)
        for p in s.placements:
            assert np.allclose(m.body(f"obj_{p.name}").pos[:2], p.xy, atol=1e-12)
    assert not np.allclose(moved[1], moved[2])
    assert 0.0 < scenes.JITTER_XY <= 0.01 and 0.0 < scenes.JITTER_YAW <= math.radians(5)
    with pytest.raises(ValueError, match="seed"):
        scenes.layout(name, seed=-1)


@pytest.mark.parametrize("name", FIXED_SCENES)
def test_jittered_scenes_settle_and_do_not_overlap(name):
    for seed in (1, 2):
        m = _model(name, seed)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)  # MuJoCo's collision detection is the oracle
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            assert c.dist >= 0 or b1 == 0 or b2 == 0, (seed, m.geom(c.geom1).name, m.geom(c.geom2).name)
        _settle_case(name, seed)


# ------------------------------------------------------------------------------ cameras


def _project(m, d, cam: int, pts: np.ndarray) -> np.ndarray:
    """Pinhole projection (px, x right, y down) of world points with MuJoCo's camera model."""
    c, r = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
    pc = (pts - c) @ r  # camera frame: x right, y up, looking along -z
    assert np.all(pc[:, 2] < 0), "points behind the camera"
    f = 0.5 * H / math.tan(math.radians(m.cam_fovy[cam]) / 2)
    return np.column_stack([W / 2 + f * pc[:, 0] / -pc[:, 2], H / 2 - f * pc[:, 1] / -pc[:, 2]])


@pytest.mark.parametrize("name", EXPECTED_SCENES)
def test_stereo_rig_and_projection(name):
    m = _model(name)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    left, right = m.camera("left").id, m.camera("right").id
    assert m.cam_fovy[left] == m.cam_fovy[right] == scenes.STEREO.fovy
    rl, rr = d.cam_xmat[left].reshape(3, 3), d.cam_xmat[right].reshape(3, 3)
    assert np.allclose(rl, rr, atol=1e-12)  # parallel optical axes, same image axes
    base = d.cam_xpos[right] - d.cam_xpos[left]
    assert np.allclose(base, scenes.STEREO.baseline * rl[:, 0], atol=1e-9)
    assert 0.10 <= scenes.STEREO.baseline <= 0.12
    axis = -rl[:, 2]
    elev = math.degrees(math.asin(-axis[2]))
    assert 40 <= elev <= 60 and elev == pytest.approx(scenes.STEREO.elevation)
    assert abs(rl[2, 0]) < 1e-12  # image rows are horizontal
    pts = []
    for b in _bodies(m):
        for g in _object_geoms(m, b):
            if m.geom_group[g] != objects.GROUP_COLLISION:
                pts.append(_geom_points(m, d, g)[0])
    pts = np.concatenate(pts)
    com = np.array([d.xipos[m.body(b).id] for b in _bodies(m)])
    centre = (d.cam_xpos[left] + d.cam_xpos[right]) / 2
    dist = np.linalg.norm(com - centre, axis=1)
    assert np.all((dist > 0.5) & (dist < 0.95)), dist
    for cam in (left, right):
        uv = _project(m, d, cam, com)
        assert np.all((uv >= 0) & (uv <= [W, H])), (name, uv)
        uv = _project(m, d, cam, pts)
        assert np.all((uv >= -2) & (uv <= [W + 2, H + 2])), f"{name}: object outside the image"
        span = uv.max(0) - uv.min(0)
        assert span[0] > 0.2 * W or span[1] > 0.3 * H, f"{name}: objects too small {span}"
        # the table fills the image: the corner rays hit the plane inside its extent
        f = 0.5 * H / math.tan(math.radians(m.cam_fovy[cam]) / 2)
        r = d.cam_xmat[cam].reshape(3, 3)
        for u, v in [(0, 0), (W, 0), (0, H), (W, H)]:
            ray = r @ np.array([(u - W / 2) / f, -(v - H / 2) / f, -1.0])
            assert ray[2] < 0
            hit = d.cam_xpos[cam] + ray * (-d.cam_xpos[cam][2] / ray[2])
            assert np.all(np.abs(hit[:2]) < scenes.TABLE_HALF), (name, u, v, hit)
    # disparity: the right image is shifted left, by f * b / depth
    uvl, uvr = _project(m, d, left, com), _project(m, d, right, com)
    depth = -((com - d.cam_xpos[left]) @ rl)[:, 2]
    f = 0.5 * H / math.tan(math.radians(scenes.STEREO.fovy) / 2)
    assert np.allclose(uvl[:, 0] - uvr[:, 0], f * scenes.STEREO.baseline / depth, atol=1e-6)
    assert np.allclose(uvl[:, 1], uvr[:, 1], atol=1e-6)


# ------------------------------------------------------------------------------ docs and CLI


def test_docstring_pair_table_matches_mjx_pairs():
    rows = re.findall(r"^\| (\w+)\s+\| ([^|]+)\| ([^|]+)\|$", scenes.__doc__, re.MULTILINE)
    table = {r[0]: r for r in rows if r[0] in EXPECTED_SCENES and r[0] != "clutter"}
    assert set(table) == set(EXPECTED_SCENES) - {"clutter"}
    for name, (_, obj_table, obj_obj) in table.items():
        want = {}
        for cell in (obj_table, obj_obj):
            for item in re.findall(r"([A-Z]-[A-Z]) (\d+)", cell):
                want[item[0]] = want.get(item[0], 0) + int(item[1])
        assert dict(collision_pairs(_model(name))) == want, name


def test_cli_lists_and_shows(capsys, tmp_path):
    assert cli.main(["scenes"]) == 0
    out = capsys.readouterr().out
    assert [line.split(":")[0] for line in out.strip().splitlines()] == EXPECTED_SCENES
    xml = tmp_path / "cup.xml"
    assert cli.main(["scenes", "cup", "--xml", str(xml)]) == 0
    out = capsys.readouterr().out
    assert "obj_cup" in out and "mass 0.250 kg" in out
    reloaded = mujoco.MjModel.from_xml_path(str(xml))  # an independent path: MJCF text
    m = _model("cup")
    assert reloaded.ngeom == m.ngeom
    assert np.allclose(reloaded.body_mass, m.body_mass) and np.allclose(reloaded.geom_size, m.geom_size)
    xml = tmp_path / "can.xml"
    assert cli.main(["scenes", "canister", "--xml", str(xml)]) == 0
    assert (tmp_path / "can_tea_tin.png").exists()
    reloaded, m = mujoco.MjModel.from_xml_path(str(xml)), _model("canister")
    assert np.array_equal(reloaded.tex_data, m.tex_data) and reloaded.ngeom == m.ngeom
    assert cli.main(["scenes", "mug"]) == 2
    assert "unknown scene 'mug'" in capsys.readouterr().err
