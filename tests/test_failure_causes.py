"""experiments/failure_causes.py: the first contact of an early failure, on hand-built grasps
whose cause is known from the geometry (MuJoCo C engine)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "experiments"))

from failure_causes import first_contact  # noqa: E402

from mjxgrasp.sim import backend_c, batch, protocol  # noqa: E402
from mjxgrasp.sim.model import build_model, object_boxes  # noqa: E402
from mjxgrasp.types import EGA1, EGA3, R_FE  # noqa: E402


def _replay(scene, position, approach, normal, ega, delta):
    sim = build_model(scene)
    g = protocol.make_grasps(position, approach, normal, ega, delta)
    runner = backend_c.CRunner(sim, nthread=1)
    code = int(batch.evaluate(runner, g).code[0])
    cause = first_contact(sim, runner.initial_states(g)[0], runner.controls(g)[0],
                          sim.cfg.phase_ends[1], sim.cfg.f_contact)
    return code, cause


def test_side_pinch_near_the_table_hits_it_with_the_palm():
    # EGA3 2 cm above the table, approaching horizontally in free space: the closing axis is
    # vertical and the 13 cm palm reaches below the table top.
    code, cause = _replay("cup", [0.25, 0.25, 0.02], [1, 0, 0], [0, 1, 0], EGA3, 0.04)
    assert code == R_FE
    assert cause == ("palm", "table")


def test_pinch_down_onto_a_solid_box_lands_on_the_fingertips():
    sim = build_model("box_cup_bottle")
    k = list(sim.object_names).index("obj_cereal_box")
    lo, hi = object_boxes(sim)[k]
    top = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] - 0.005]
    code, cause = _replay("box_cup_bottle", top, [0, 0, -1], [0, 1, 0], EGA1, 0.04)
    assert code == R_FE
    assert cause == ("tip", "cereal_box")


@pytest.mark.parametrize("ega", [EGA1, EGA3])
def test_a_grasp_in_empty_air_has_no_first_contact(ega):
    sim = build_model("cup")
    g = protocol.make_grasps([0.25, 0.25, 0.15], [0, 0, -1], [0, 1, 0], ega, 0.04)
    runner = backend_c.CRunner(sim, nthread=1)
    assert first_contact(sim, runner.initial_states(g)[0], runner.controls(g)[0],
                         sim.cfg.phase_ends[1], sim.cfg.f_contact) == ("none", "none")
    assert np.isfinite(runner.initial_states(g)).all()
