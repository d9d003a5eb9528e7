"""The first touch of an early failure (`mjxgrasp.execute.replay`, `mjxgrasp.sim.contacts`), on
hand-built grasps whose cause is known from the geometry (MuJoCo C engine)."""

import numpy as np
import pytest

from mjxgrasp.execute import evaluate, make_runner, replay
from mjxgrasp.frames import make_grasps
from mjxgrasp.sim import backend_c
from mjxgrasp.sim.fixtures import object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import EGA1, EGA3, R_FE


def _replay(sim, position, approach, normal, ega, delta):
    g = make_grasps(position, approach, normal, ega, delta, orthonormalize=True)
    code = int(evaluate(make_runner(sim, "c", nthread=1), g).code[0])
    rep = replay(sim, g, 0, until=sim.cfg.phases.settle)
    touch = rep.first_touch
    return code, (touch.part, touch.touched) if touch else ("none", "none"), touch


def test_side_pinch_near_the_table_hits_it_with_the_palm():
    # EGA3 2 cm above the table, approaching horizontally in free space: the closing axis is
    # vertical and the 13 cm palm reaches below the table top.
    sim = build_model("cup")
    code, cause, touch = _replay(sim, [0.25, 0.25, 0.02], [1, 0, 0], [0, 1, 0], EGA3, 0.04)
    assert code == R_FE
    assert cause == ("palm", "table")
    assert touch.step < sim.cfg.phases.settle and touch.force > sim.cfg.f_contact


def test_pinch_down_onto_a_solid_box_lands_on_the_fingertips():
    sim = build_model("box_cup_bottle")
    k = list(sim.object_names).index("cereal_box")
    lo, hi = object_boxes(sim)[k]
    top = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] - 0.005]
    code, cause, _ = _replay(sim, top, [0, 0, -1], [0, 1, 0], EGA1, 0.04)
    assert code == R_FE
    assert cause == ("tip", "cereal_box")


@pytest.mark.parametrize("ega", [EGA1, EGA3])
def test_a_grasp_in_empty_air_has_no_first_contact(ega):
    sim = build_model("cup")
    code, cause, _ = _replay(sim, [0.25, 0.25, 0.15], [0, 0, -1], [0, 1, 0], ega, 0.04)
    assert cause == ("none", "none") and code != R_FE


def test_replay_equals_the_threaded_backend():
    """The step-by-step replay is the same physics as `mujoco.rollout` in the C backend: the
    same outcome for every hand-built case, and states at the kept steps."""
    from tests.helpers import grasps_of, hand_cases

    sim = build_model("cup")
    g = grasps_of(hand_cases(sim))
    out = evaluate(make_runner(sim, "c", nthread=2, early_exit=False), g)  # all steps, too
    for i in range(g.m):
        rep = replay(sim, g, i, keep=(10, sim.cfg.n_steps - 1))
        assert rep.outcome.code[0] == out.code[i] and rep.outcome.lifted[0] == out.lifted[i]
        np.testing.assert_allclose(rep.outcome.opening[0], out.opening[i], atol=1e-9)
        assert set(rep.states) == {10, sim.cfg.n_steps - 1}
    assert np.isfinite(backend_c.initial_states(sim, g)).all()
