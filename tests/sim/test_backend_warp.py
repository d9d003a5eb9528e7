"""MuJoCo Warp (`sim.backend_warp`) on Warp's CPU device against MuJoCo's C engine.

The same protocol and outcome fold as the other engines, on the hand-built cup grasps of
tests/helpers.py (codes known from the physics of each case, far from any threshold) and a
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
from tests.helpers import grasps_of, hand_cases

from mjxgrasp.execute import backend_name, evaluate, make_runner
from mjxgrasp.sim import backend_warp, outcomes
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.types import CODE_NAMES, R_FC, R_FE, R_FH, R_FL, R_FT, R_G, R_OVERFLOW, R_UNSTABLE
from mjxgrasp.types import concat, take

N_MIXED = 22  # + 10 hand cases = one Data of 32 worlds

needs_warp = pytest.mark.skipif(not backend_warp.available(),
                                reason="MuJoCo Warp not installed (the `warp` extra)")


@pytest.fixture(scope="module")
def results(sim):
    cases = hand_cases(sim)
    g = concat([grasps_of(cases), mixed_grasps(object_boxes(sim), N_MIXED, seed=0)])
    out_c = evaluate(make_runner(sim, "c", nthread=2, early_exit=False), g)
    runner = make_runner(sim, "warp", chunk=32, early_exit=False)
    out_w = evaluate(runner, g)
    return cases, g, runner, out_c, out_w


def test_make_runner_refuses_warp_without_the_extra(sim, monkeypatch):
    monkeypatch.setattr(backend_warp, "available", lambda: False)
    with pytest.raises(ValueError, match=r"backend 'warp' needs MuJoCo Warp: pip install"):
        make_runner(sim, "warp")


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


def _summary_fields(s):
    return {f.name: np.asarray(getattr(s, f.name)) for f in dataclasses.fields(s)}


@pytest.fixture(scope="module")
def pool_runs(sim, results):
    """The 32 grasps through pools of 8 worlds: uninterrupted (each world refilled at T) and
    with the early exits (refilled the step its grasp is decided), against one pool of 32."""
    _, g, one, _, _ = results
    full = one.summaries(g)
    small = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu")
    fast = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu", early_exit=True)
    fe_only = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu", early_exit=True,
                                      stop_decided=False)
    return g, full, small.summaries(g), fast, fast.summaries(g), fe_only.summaries(g)


@pytest.mark.slow
@needs_warp
def test_a_world_refilled_at_the_end_runs_its_next_grasp_as_a_fresh_one(pool_runs):
    """Uninterrupted grasps through 8 worlds (three refills each) give the summaries of one
    pool of 32 bit for bit (Warp's CPU device: kernels run in order, nothing races)."""
    _, full, small, *_ = pool_runs
    for k, v in _summary_fields(small).items():
        np.testing.assert_array_equal(v, _summary_fields(full)[k], err_msg=k)


@pytest.mark.slow
@needs_warp
def test_refilling_decided_worlds_gives_the_codes_of_the_uninterrupted_run(sim, pool_runs):
    """Each world takes the next grasp the step its own is decided: R_fe at its first touch,
    the closing failures at the end of the dwell; every code and `held` is the uninterrupted
    run's, and every grasp that was not stopped has its summary bit for bit."""
    g, full, _, fast, s_fast, s_fe = pool_runs
    cfg = sim.cfg
    o_full = outcomes.finalize(full, g.ega, cfg)
    o_fast = outcomes.finalize(s_fast, g.ega, cfg)
    o_fe = outcomes.finalize(s_fe, g.ega, cfg)
    for o in (o_fast, o_fe):
        np.testing.assert_array_equal(o.code, o_full.code)
        np.testing.assert_array_equal(o.held, o_full.held)
    fe = o_full.code == R_FE
    closing = np.isin(o_full.code, [R_FL, R_FT, R_FH, R_FC])
    assert fe.sum() >= 3 and closing.sum() >= 3
    # where each stopped: its first touch (the uninterrupted run's fe_first), the dwell's end
    np.testing.assert_array_equal(o_fast.steps[fe], np.asarray(full.fe_first)[fe] + 1)
    assert (o_fast.steps[closing] == cfg.phases.dwell).all()
    assert (o_fe.steps[closing] == cfg.n_steps).all()
    ran = o_fast.steps == cfg.n_steps
    assert ran.sum() >= 5 and not ran[fe | closing].any()
    for k, v in _summary_fields(s_fast).items():
        np.testing.assert_array_equal(v[ran], _summary_fields(full)[k][ran], err_msg=k)
    # the pool was kept full: fewer pool steps than the 4 x 150 of the uninterrupted pool
    st = fast.stats
    assert st["grasp_steps"] == int(o_fast.steps.sum()) < 32 * cfg.n_steps
    assert st["pool_steps"] < 4 * cfg.n_steps


@pytest.mark.slow
@needs_warp
def test_eager_steps_give_the_graph_replay(sim, results):
    """Every kernel launched from Python gives the replay of the captured protocol step."""
    cases, g, runner, _, _ = results
    n = len(cases)
    sub = take(g, np.arange(n))
    graph = backend_warp.WarpRunner(sim, nworld=4, chunk=n, device="cpu", early_exit=True)
    eager = backend_warp.WarpRunner(sim, nworld=4, chunk=n, device="cpu", early_exit=True,
                                    graph=False)
    a, b = graph.summaries(sub), eager.summaries(sub)
    assert runner.graph and graph._captured is not None and eager._captured is None
    for k, v in _summary_fields(a).items():
        np.testing.assert_array_equal(v, _summary_fields(b)[k], err_msg=k)


@pytest.mark.slow
@needs_warp
def test_runners_stepped_side_by_side_give_their_own_summaries(sim, pool_runs):
    """Two pools stepped in turns (`run_concurrently`; on a GPU each on its own stream), one of
    them over two waves, give what each gives alone; so do the same jobs made just in time and
    run one after another with overlapping tails (`run_in_turn`), or each started the moment
    it is made (`side_by_side`)."""
    g, full, _, _, s_fast, _ = pool_runs
    a = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu", early_exit=True)
    b = backend_warp.WarpRunner(sim, nworld=4, chunk=20, device="cpu")
    sa, sb = backend_warp.run_concurrently([(a, g, None), (b, g, None)])
    assert b.stats["waves"] == 2
    made = []

    def maker(runner):
        def make():
            made.append(runner)
            return runner, g, None
        return make

    c = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu", early_exit=True)
    d = backend_warp.WarpRunner(sim, nworld=4, chunk=20, device="cpu")
    finished = []
    sc, sd = backend_warp.run_in_turn([maker(c), maker(d)],
                                      done=lambda k, s: finished.append(k))
    assert made == [c, d] and finished == [0, 1] and d.stats["waves"] == 2
    # side by side: the second pool starts the moment it is made, beside the first
    e = backend_warp.WarpRunner(sim, nworld=8, chunk=32, device="cpu", early_exit=True)
    f = backend_warp.WarpRunner(sim, nworld=4, chunk=20, device="cpu")
    starts, made = [], []
    se, sf = backend_warp.run_in_turn([maker(e), maker(f)], side_by_side=True,
                                      started=lambda k: starts.append((k, len(made))))
    assert starts == [(0, 1), (1, 2)] and e.stats["pool_steps"] > 0
    for k, v in _summary_fields(sa).items():
        for got, want in ((v, s_fast), (_summary_fields(sb)[k], full),
                          (_summary_fields(sc)[k], s_fast), (_summary_fields(sd)[k], full),
                          (_summary_fields(se)[k], s_fast), (_summary_fields(sf)[k], full)):
            np.testing.assert_array_equal(got, _summary_fields(want)[k], err_msg=k)


def test_auto_picks_warp_only_where_it_is_installed_and_a_gpu_exists(monkeypatch):
    from mjxgrasp.sim import engines

    monkeypatch.setattr(backend_warp, "available", lambda: True)
    monkeypatch.setattr(backend_warp, "cuda_available", lambda: True)
    assert engines.resolve("auto", "gpu") == "warp"
    assert engines.resolve("auto", "cpu") == "c"  # Warp's CPU device is for tests
    monkeypatch.setattr(backend_warp, "cuda_available", lambda: False)
    assert engines.resolve("auto", "gpu") == "mjx"


def test_cuda_available_needs_the_packages(monkeypatch):
    monkeypatch.setattr(backend_warp, "available", lambda: False)
    assert backend_warp.cuda_available() is False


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
