"""MuJoCo Warp (`sim.backend_warp`) on Warp's CPU device against MuJoCo's C engine.

The same protocol and outcome fold as the other engines, on the hand-built cup grasps of
tests/conftest.py (codes known from the physics of each case, far from any threshold) and a
few grasps of the fixed mixed set; the C engine is the oracle. Overflow and divergence are
forced (too few constraint rows; a NaN pose) on cases whose row counts and states are far
apart.

These tests need the optional `warp` extra (mujoco-warp, warp-lang); without it they are
skipped (reported by `-ra`), except the check that `make_runner` then refuses 'warp' with
the install line. They are marked slow: the first run compiles MJWarp's kernels for the CPU
(~75 s of CPU for the cup, then cached in ~/.cache/warp); after that ~20 s of CPU.
"""

import dataclasses

import numpy as np
import pytest
from conftest import grasps_of, hand_cases

from mjxgrasp.execute import backend_name, evaluate, make_runner
from mjxgrasp.sim import backend_warp, outcomes
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import CODE_NAMES, R_FC, R_FE, R_FH, R_FL, R_G, R_OVERFLOW, R_UNSTABLE
from mjxgrasp.types import concat, take

N_MIXED = 22  # + 10 hand cases = one Data of 32 worlds

needs_warp = pytest.mark.skipif(not backend_warp.available(),
                                reason="MuJoCo Warp not installed (the `warp` extra)")


@pytest.fixture(scope="module")
def sim():
    return build_model("cup")


@pytest.fixture(scope="module")
def results(sim):
    cases = hand_cases(sim)
    g = concat([grasps_of(cases), mixed_grasps(object_boxes(sim), N_MIXED, seed=0)])
    out_c = evaluate(make_runner(sim, "c", nthread=2), g)
    runner = make_runner(sim, "warp", chunk=32)
    out_w = evaluate(runner, g)
    return cases, g, runner, out_c, out_w


def test_make_runner_refuses_warp_without_the_extra(sim, monkeypatch):
    monkeypatch.setattr(backend_warp, "available", lambda: False)
    with pytest.raises(ValueError, match=r"backend 'warp' needs MuJoCo Warp: pip install"):
        make_runner(sim, "warp")
    with pytest.raises(ValueError, match="no early exit"):
        make_runner(sim, "warp", early_exit=True)


@pytest.mark.slow
@needs_warp
def test_hand_cases_match_the_physics_and_the_c_engine(results):
    cases, _, runner, out_c, out_w = results
    assert backend_name(runner) == "warp" and runner.device.is_cpu and runner.chunk == 32
    n = len(cases)
    expected = np.array([c[6] for c in cases])
    got = [CODE_NAMES[int(c)] for c in out_w.code[:n]]
    assert (out_w.code[:n] == expected).all(), list(zip([c[0] for c in cases], got))
    np.testing.assert_array_equal(out_w.code[:n], out_c.code[:n])
    np.testing.assert_array_equal(out_w.lifted[:n], [c[7] for c in cases])
    assert (out_w.steps[:n] == runner.sim.cfg.n_steps).all()  # no early exit


@pytest.mark.slow
@needs_warp
def test_mixed_codes_and_physical_success_agree_with_c(results):
    _, g, _, out_c, out_w = results
    same = out_c.code == out_w.code
    bad = [(i, int(g.ega[i]), CODE_NAMES[int(out_c.code[i])], CODE_NAMES[int(out_w.code[i])])
           for i in np.nonzero(~same)[0]]
    assert same.mean() >= 0.9, bad
    assert {R_G, R_FE, R_FL, R_FH, R_FC} <= set(out_c.code.tolist())
    assert (out_c.held == out_w.held)[same].mean() >= 0.9
    both = out_c.held & out_w.held
    assert both.sum() >= 4
    assert (np.abs(out_w.opening - out_c.opening)[both] < 3e-3).mean() >= 0.9
    assert (np.abs(out_w.rise - out_c.rise)[both] < 5e-3).mean() >= 0.9


@pytest.mark.slow
@needs_warp
def test_eager_steps_over_padded_chunks_give_the_graph_replay(results):
    """Every kernel launched from Python, over two chunks of 8 worlds (the second padded with
    copies of its last grasp), gives the one-chunk run that replays one captured protocol step
    T times (Warp's CPU graph, the default)."""
    cases, g, runner, _, out_w = results
    n = len(cases)
    assert runner.graph and runner._captured is not None
    eager = backend_warp.WarpRunner(runner.sim, chunk=8, device="cpu", graph=False)
    out = evaluate(eager, take(g, np.arange(n)))
    assert eager._captured is None
    np.testing.assert_array_equal(out.code, out_w.code[:n])
    np.testing.assert_array_equal(out.lifted, out_w.lifted[:n])
    np.testing.assert_allclose(out.opening, out_w.opening[:n], atol=1e-3)


@pytest.mark.slow
@needs_warp
def test_too_few_constraint_rows_is_an_overflow(sim):
    """With 40 constraint rows a world, the rim pinch (~60 rows in MJWarp: cup on the table and
    in the fingers) loses constraints and becomes R_OVERFLOW; the grasp in empty air (~26 rows:
    the cup resting on the table, the finger limits) keeps its code, R_fl."""
    g = take(grasps_of(hand_cases(sim)), [0, 8])  # rim pinch EGA1, EGA1 on air
    out = evaluate(backend_warp.WarpRunner(sim, chunk=2, device="cpu", njmax=40), g)
    np.testing.assert_array_equal(out.code, [R_OVERFLOW, R_FL])


@pytest.mark.slow
@needs_warp
def test_a_nan_pose_is_unstable_and_leaves_the_other_worlds_alone(sim):
    g = take(grasps_of(hand_cases(sim)), [0, 8])
    pos = np.array(g.position)
    pos[0, 0] = np.nan
    bad = dataclasses.replace(g, position=pos)
    runner = backend_warp.WarpRunner(sim, chunk=2, device="cpu")
    s = runner.summaries(bad)
    assert s.unstable_first[0] == 0 and s.unstable_first[1] == outcomes.NEVER
    out = outcomes.finalize(s, bad.ega, sim.cfg)
    # the oracle: MuJoCo C warns (BADQPOS) on the same grasp alone
    one = take(bad, [0])
    out_c = outcomes.finalize(make_runner(sim, "c", nthread=1).summaries(one), one.ega, sim.cfg)
    assert out.code[0] == out_c.code[0] == R_UNSTABLE
    clean = evaluate(runner, g)
    assert out.code[1] == clean.code[1] == R_FL
    np.testing.assert_allclose(out.opening[1], clean.opening[1], atol=1e-6)
