"""Gripper and model assembly, checked in MuJoCo's C engine against the frame helpers of io."""

import mujoco
import numpy as np
import pytest

from mjxgrasp.frames import frame_matrix, frame_to_rpy
from mjxgrasp.sim import gripper as G
from mjxgrasp.sim import protocol as P
from mjxgrasp.sim.fixtures import object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.sim.objects import object_bodies


@pytest.fixture(scope="module")
def sim():
    return build_model("cup")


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
    from mjxgrasp.sim import scenes
    from mjxgrasp.sim.rollout import put_model

    for name in scenes.list_scenes():
        sim = build_model(name)
        assert list(sim.object_names) == object_bodies(sim.mj_model)[1]
        assert sim.sens.obj_pos.shape == (sim.n_objects, 3)
        put_model(sim)
