"""Gripper and model assembly, checked in MuJoCo's C engine against the frame helpers of io."""

import mujoco
import numpy as np
import pytest

from mjxgrasp.frames import frame_matrix, frame_to_rpy
from mjxgrasp.sim import gripper as G
from mjxgrasp.sim import protocol as P
from mjxgrasp.sim.fixtures import object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.scene.objects import object_bodies


def _place(sim, position, rpy, opening):
    m = sim.mj_model
    d = mujoco.MjData(m)
    d.qpos[sim.base_qadr] = np.concatenate([position, np.asarray(rpy)[::-1]])
    d.qpos[sim.finger_qadr] = opening / 2
    mujoco.mj_forward(m, d)
    return m, d


def test_base_pose_matches_grasp_frame(sim):
    rng = np.random.default_rng(0)
    for _ in range(5):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a = np.cross(n, rng.normal(size=3))
        a /= np.linalg.norm(a)
        p = rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.4]
        rpy = frame_to_rpy(n, a)
        m, d = _place(sim, p, rpy, 0.04)
        body = m.body("gripper").id
        np.testing.assert_allclose(d.xpos[body], p, atol=1e-9)
        np.testing.assert_allclose(d.xmat[body].reshape(3, 3), frame_matrix(n, a), atol=1e-9)
        # the fingertips reach TIP_EXT past p along n; the pads are `opening` apart along c
        fl = d.geom_xpos[m.geom("finger_l_geom").id]
        fr = d.geom_xpos[m.geom("finger_r_geom").id]
        c = np.cross(a, n)
        tip = (fl + fr) / 2 + G.FINGER_HALF[2] * n
        np.testing.assert_allclose(tip, p + G.TIP_EXT * n, atol=1e-9)
        pad_gap = abs(np.dot(fr - fl, c)) - 2 * G.FINGER_HALF[0]
        assert pad_gap == pytest.approx(0.04, abs=1e-9)


def test_ids_resolved(sim):
    m = sim.mj_model
    assert sim.object_names == ("cup",)
    assert m.nu == len(G.ACTUATORS)
    assert len(sim.sens.touch_all) == 3 and sim.sens.obj_pos.shape == (1, 3)
    assert m.opt.timestep == sim.cfg.dt
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert np.allclose(m.geom_solref[:, 0], 2 * sim.cfg.dt)
    assert not (m.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER).any()


def test_touch_sites_see_their_contacts(sim):
    """Fingers straddling the cup wall light the pads only; fingers inside the cup pressing
    their outer sides against the wall light the sides only (EGA4's tactile sensor)."""
    # radial direction through the centre of a wall tile (the cup is yawed by -30 deg)
    ang = np.radians(-30 + 22.5 * 5)
    c = np.array([np.cos(ang), np.sin(ang), 0.0])
    n = np.array([0, 0, -1.0])
    a = np.cross(n, c)
    rpy = frame_to_rpy(n, a)
    z = object_boxes(sim)[0, 1, 2] - 0.02
    wall_mid = 0.040 - 0.002
    _, d = _place(sim, np.array([0, 0, z]) + wall_mid * c, rpy, 0.002)  # 1 mm into each face
    sd = d.sensordata
    assert (sd[sim.sens.touch_pad] > 0).all()
    assert (sd[sim.sens.touch_side] == 0).all()
    assert sd[sim.sens.touch_all[0]] == 0  # palm above the rim
    opening = 2 * (0.036 + 0.001 - 2 * G.FINGER_HALF[0])  # outer sides 1 mm into the wall
    _, d = _place(sim, np.array([0, 0, z]), rpy, opening)
    sd = d.sensordata
    assert (sd[sim.sens.touch_side] > 0).all()
    assert (sd[sim.sens.touch_pad] == 0).all()


def test_gripper_collides_with_table(sim):
    m, d = _place(sim, np.array([0.3, 0.3, 0.0]), frame_to_rpy(
        np.array([0, 0, -1.0]), np.array([1.0, 0, 0])), 0.04)
    table = m.geom("table").id
    pairs = {(int(c.geom1), int(c.geom2)) for c in d.contact[: d.ncon]}
    assert any(table in p for p in pairs)
    assert d.sensordata[sim.sens.touch_all].sum() > 0


def test_unknown_scene():
    with pytest.raises(ValueError, match="unknown scene"):
        build_model("no_such_scene")


def test_config_overrides():
    """The one override parser (`mjxgrasp.config`) serves SimConfig too, typed and validated."""
    from mjxgrasp.config import parse_sets, replace

    cfg = replace(P.default_config(), parse_sets(["dt=0.002", "table_contacts=all",
                                                  "max_contact_points=32"]))
    assert cfg.dt == 0.002 and cfg.n_steps > P.default_config().n_steps
    assert cfg.table_contacts == "all" and cfg.max_contact_points == 32
    assert isinstance(cfg.max_contact_points, int)
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['nope'\]"):
        replace(cfg, {"nope": 1})
    with pytest.raises(ValueError, match="setting dt expects float, got 'fast'"):
        replace(cfg, {"dt": "fast"})
    with pytest.raises(ValueError, match="dt must be > 0"):
        replace(cfg, {"dt": "0"})
    with pytest.raises(ValueError, match="table_contacts must be 'all' or 'base'"):
        replace(cfg, {"table_contacts": "some"})
    with pytest.raises(ValueError, match="iterations must be >= 1"):
        replace(cfg, {"iterations": "0"})
    with pytest.raises(ValueError, match="given twice"):
        parse_sets(["dt=0.002", "dt=0.003"])


def test_every_scene_assembles_for_both_engines():
    """Contract over all registered scenes: gripper + sensors compile, MJX accepts the model
    (no unsupported collider or sensor), the object ids match the scene's own list."""
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.sim.rollout import put_model

    for name in scenes.list_scenes():
        sim = build_model(name)
        assert list(sim.object_names) == object_bodies(sim.mj_model)[1]
        assert sim.sens.obj_pos.shape == (sim.n_objects, 3)
        put_model(sim)


def _finger_boxes(m, d):
    """Per finger geom: (centre (3,), axes (3, 3) columns = box x, y, z, half sizes (3,))."""
    out = []
    for name in ("finger_l_geom", "finger_r_geom"):
        g = m.geom(name).id
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        out.append((d.geom_xpos[g].copy(), d.geom_xmat[g].reshape(3, 3).copy(), m.geom_size[g].copy()))
    return out


def test_grasp_point_in_the_middle_between_the_pads(sim):
    """ERG sec. V: 'the gripper centre is placed in the middle of the gripper'. Measured on the
    compiled model (geom boxes and the grip_center site, no gripper constants): p lies on the
    centre plane between the two pads, at the middle of their width, and on the pads along n
    in their fingertip half, so that an edge at p is pinched by the last part of the pads."""
    rng = np.random.default_rng(1)
    for opening in (0.0, 0.03, G.MAX_OPENING):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a = np.cross(n, rng.normal(size=3))
        a /= np.linalg.norm(a)
        c = np.cross(a, n)
        p = rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.4]
        m, d = _place(sim, p, frame_to_rpy(n, a), opening)
        site = d.site_xpos[m.site("grip_center").id]
        np.testing.assert_allclose(site, p, atol=1e-9)
        inner, tips, bases = [], [], []
        for centre, axes, half in _finger_boxes(m, d):
            # the box axis along c is the pad normal; its face nearer p is the pad
            k = int(np.argmax(np.abs(axes.T @ c)))
            normal = axes[:, k] * np.sign(np.dot(p - centre, axes[:, k]))
            inner.append(np.dot(centre + half[k] * normal - p, c))
            # p is at the middle of the pad's width (along a)
            assert np.dot(centre - p, a) == pytest.approx(0.0, abs=1e-9)
            kn = int(np.argmax(np.abs(axes.T @ n)))
            tips.append(np.dot(centre - p, n) + half[kn])
            bases.append(np.dot(centre - p, n) - half[kn])
        # the pads face each other `opening` apart, p midway
        assert min(inner) == pytest.approx(-opening / 2, abs=1e-9)
        assert max(inner) == pytest.approx(opening / 2, abs=1e-9)
        ext, length = tips[0], tips[0] - bases[0]
        assert tips[1] == pytest.approx(ext, abs=1e-9) and bases[1] == pytest.approx(bases[0], abs=1e-9)
        assert 0.0 < ext < length / 2, (ext, length)  # p on the pads, in their fingertip half


@pytest.mark.parametrize("kind, spans", [("plate", True), ("dinner_plate", False)])
def test_open_gripper_spans_the_plate_from_above(kind, spans):
    """The reading of the gripper centre that ERG's Fig. 9 needs (a successful EGA5 on the
    plate): the fully open gripper with p at the top of the plate's rim, approaching from
    above, straddles the plate (nothing touches), its fingertips below the rim's top and above
    the table, so that closing grips the rim. The 25 cm dinner plate is wider than it opens."""
    sim = build_model(kind)
    m = sim.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body = m.body(f"obj_{kind}").id
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pts = np.concatenate([d.geom_xpos[g] + (corners * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T
                          for g in range(m.ngeom) if m.geom_bodyid[g] == body
                          and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX])
    top, centre = pts[:, 2].max(), d.xpos[body]
    n, a = np.array([0, 0, -1.0]), np.array([0, 1.0, 0])  # closing axis c = a x n = world -x
    m, d = _place(sim, np.array([centre[0], centre[1], top]), frame_to_rpy(n, a), G.MAX_OPENING)
    boxes = _finger_boxes(m, d)
    pads = sorted(float(c[0] - np.abs(ax[0]) @ h) if c[0] > centre[0] else float(c[0] + np.abs(ax[0]) @ h)
                  for c, ax, h in boxes)  # inner faces along world x
    width = pts[:, 0].max() - pts[:, 0].min()
    assert (pads[0] < pts[:, 0].min() and pts[:, 0].max() < pads[1]) == spans, (pads, width)
    lowest = min(float(c[2] - np.abs(ax[2]) @ h) for c, ax, h in boxes)
    assert 0.0 < lowest < top - 0.005, (lowest, top)  # tips between table and rim top
    if spans:
        grip = {m.body(b).id for b in G.GRIPPER_BODIES}
        touching = [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]
                    if {m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]} & grip]
        assert not touching, touching
