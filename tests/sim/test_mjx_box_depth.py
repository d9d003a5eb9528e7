"""MJX's box-box contact depth against MuJoCo C's on the same poses (`mjxgrasp.sim.mjx_box_depth`).

The poses are C states of two box_cup_bottle grasps (rows 72 and 96 of the committed `gr`
hypotheses) where a finger box pinches the cup's wall tiles at a tile edge: MJX's own
collider reports those contacts 0.5-0.8 mm deeper than C (the cause of MJX losing the cup,
benchmarks/NOTES_mjx_held.md); with `mjx_box_depth='sat'` the depths are C's.
"""


import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from mjxgrasp import io
from mjxgrasp.execute import replay
from mjxgrasp.sim.model import build_model
from mjxgrasp.sim.mjx_box_depth import sat_depth
from mjxgrasp.sim.protocol import SimConfig
from tests.helpers import ROOT

GRASPS = ROOT / "results" / "erg" / "hypotheses" / "box_cup_bottle.gr.csv"
ROWS_STEPS = {72: (61, 62, 63, 64), 96: (61, 62, 63, 64)}


def _deepest_finger_cup(m, sim, geom_pairs_dist):
    """{(finger body, cup geom): deepest dist} over contacts given as ((g1, g2), dist)."""
    fingers = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("finger_l", "finger_r")}
    cup = int(sim.object_body[sim.object_names.index("cup")])
    out = {}
    for (g1, g2), dist in geom_pairs_dist:
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if dist >= 0 or {b1, b2} & fingers == set() or cup not in (b1, b2):
            continue
        key = (min(b1, b2), int(g2 if b2 == cup else g1))
        out[key] = min(out.get(key, 0.0), float(dist))
    return out


@pytest.mark.slow
def test_sat_depth_matches_c_on_tile_edges():
    from mujoco import mjx

    sim = build_model("box_cup_bottle", SimConfig())
    m = sim.mj_model
    g = io.load_grasps_csv(GRASPS)
    qpos = []
    for row, steps in ROWS_STEPS.items():
        rep = replay(sim, g, row, keep=steps, until=max(steps) + 1)
        qpos += [rep.states[t].qpos.copy() for t in steps]
    qpos = np.stack(qpos)

    mx = mjx.put_model(m, impl="jax")
    d0 = mjx.make_data(mx)

    def collide(q, sat):
        with sat_depth(sat):
            d = mjx.collision(mx, mjx.kinematics(mx, d0.replace(qpos=q)))
        return d._impl.contact.dist, d._impl.contact.geom

    worst = {}
    for sat in (False, True):
        dist, geom = jax.jit(jax.vmap(lambda q, s=sat: collide(q, s)))(jnp.asarray(qpos))
        dist, geom = np.asarray(dist), np.asarray(geom)
        dc = mujoco.MjData(m)
        diffs = []
        for i, q in enumerate(qpos):
            dc.qpos[:] = q
            mujoco.mj_forward(m, dc)
            c = _deepest_finger_cup(m, sim, [((x.geom1, x.geom2), x.dist)
                                             for x in dc.contact[:dc.ncon]])
            x = _deepest_finger_cup(m, sim, [(tuple(geom[i, j]), dist[i, j])
                                             for j in range(dist.shape[1])])
            assert c, "the chosen poses pinch the cup"
            diffs += [abs(c.get(k, 0.0) - x.get(k, 0.0)) for k in set(c) | set(x)]
        worst[sat] = max(diffs)
    assert worst[False] > 4e-4  # MJX's own collider: >= 0.4 mm deeper somewhere
    assert worst[True] < 5e-5  # capped at the SAT overlap: C's depths within 0.05 mm


# cup_knife rows (committed `gr` hypotheses) that C holds, and holds again with the gripper
# centre moved 1 mm along each axis (6 shifts: far from the held / dropped boundary), and that
# MJX with its own box-box depth dropped (results/sim/held_gap/cup_knife.base.candidates.npz).
# In float32 MJX is chaotic on such pinches (its solver, not the depth: float32 MJX with the SAT
# depth holds 37 of the 51 robust rows, float64 49, results/sim/held_gap/cup_knife.mjx_sat*):
# an outcome that rounding decides, so it is checked in float64 (`jax.enable_x64`).
CUP_KNIFE_ROWS = [177, 353, 369, 399, 473, 491, 504, 512]
SHIFTS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]) * 1e-3


@pytest.mark.slow
def test_sat_depth_mjx_holds_what_c_holds():
    import dataclasses

    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.types import concat, take

    g = take(io.load_grasps_csv(ROOT / "results" / "erg" / "hypotheses" / "cup_knife.gr.csv"),
             CUP_KNIFE_ROWS)
    shifted = concat([dataclasses.replace(g, position=np.asarray(g.position) + s)
                      for s in SHIFTS])
    c = make_runner(build_model("cup_knife"), "c", nthread=2)
    assert evaluate(c, g).held.all() and evaluate(c, shifted).held.all()  # far from the boundary
    with jax.enable_x64(True):
        sim = build_model("cup_knife", SimConfig(mjx_box_depth="sat"))
        out_m = evaluate(make_runner(sim, "mjx", chunk=len(CUP_KNIFE_ROWS)), g)
    assert out_m.held.all(), out_m.code
