"""The C backend's fast paths give the codes of the uninterrupted run (MuJoCo's own rollout).

Grasps: real hypotheses of the committed full-run archives (every pair of a cup and a
box-cup-bottle archive row of each code, regenerated from the archive's primitives; the
archive only chooses them) plus the hand-built cup cases of tests/helpers.py. The oracle is the
uninterrupted C run: one `mujoco.rollout` of all 150 steps (`CRunner`, no early exit), and its
raw sensordata for the first touching step.

- `stop_decided`: grasps whose closing failed stop at the end of the dwell; everything else
  is the full run's bit for bit.
- `sweep`: the first contact before the target pose found by moving the gripper alone against
  the resting objects; grasps stepped from there. Codes and held are the full run's; a grasp
  stopped at its first touch (as with the early exit alone) lifts nothing; every grasp that
  reaches the target pose is the full run's bit for bit.
"""

import dataclasses

import mujoco
import numpy as np
import pytest
from tests.helpers import ROOT, grasps_of, hand_cases
from mujoco import rollout as mj_rollout

from mjxgrasp.execute import evaluate
from mjxgrasp.sim import backend_c, outcomes
from mjxgrasp.sim.backend_c import CRunner
from mjxgrasp.sim.gripper import MAX_OPENING
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import (EGA1, EGA2, EGA3, EGA4, EGA5, R_FC, R_FE, R_FH, R_FL, R_FT, R_G,
                            R_OVERFLOW, R_UNSTABLE, concat, take)

CLOSING = (R_FL, R_FT, R_FH, R_FC)


def real_grasps(scene: str):
    """The 8 hypotheses of the first archive pair with each code (R_g: held, two pairs)."""
    from mjxgrasp import frames
    from mjxgrasp.config import default_config
    from mjxgrasp.erg.egas import egas
    from mjxgrasp.pipelines.erg import load_full

    d = load_full(ROOT / "results" / "erg" / "full" / f"{scene}.s0.npz")
    pairs = set()
    for code in (R_G, R_FL, R_FT, R_FH, R_FC, R_FE):
        hit = np.flatnonzero((d["code"] == code) & (d["held"] | (code != R_G)) & d["valid"])
        pairs |= set(np.unique(hit // 8)[:2 if code == R_G else 1].tolist())
    rows = np.array(sorted(pairs)) * 8
    g = frames.to_numpy(egas(d["primitives"], d["pair_i"][rows].astype(np.int64),
                             d["pair_j"][rows].astype(np.int64), default_config()))
    assert np.array_equal(g.ega, d["ega"][(rows[:, None] + np.arange(8)).ravel()])
    return take(g, np.flatnonzero(g.valid))


@pytest.fixture(scope="module", params=["cup", "box_cup_bottle"])
def case(request):
    scene = request.param
    sim = build_model(scene)
    g = real_grasps(scene)
    if scene == "cup":
        g = concat([g, grasps_of(hand_cases(sim))])
    full = evaluate(CRunner(sim, nthread=2), g)  # one rollout of all steps
    _, sens = mj_rollout.rollout(sim.mj_model, [mujoco.MjData(sim.mj_model)],
                                 backend_c.initial_states(sim, g), backend_c.controls(sim, g))
    settle = sim.cfg.phases.settle
    touch = sens[:, :settle, sim.sens.touch_all].sum(-1) > sim.cfg.f_contact
    first = np.where(touch.any(1), touch.argmax(1), -1)
    # the opening at that step (what a grasp stopped there reports)
    at_first = sens[np.arange(g.m), np.maximum(first, 0)][:, sim.sens.finger_q].sum(-1)
    return sim, g, full, first, at_first


def test_the_set_is_mixed(case):
    sim, g, full, first, at_first = case
    codes = set(full.code.tolist())
    assert {R_G, R_FE} <= codes and len(codes & set(CLOSING)) >= 2
    assert full.held.any() and (first == 0).any() and (first > 0).any()
    assert {EGA1, EGA2, EGA3, EGA4, EGA5} <= set(np.asarray(g.ega).tolist())


def test_stop_decided_matches_the_full_run(case):
    """Closing failures stop at the end of the dwell with the full run's code; every other
    grasp is the full run's bit for bit (the early exit's R_fe stop included)."""
    sim, g, full, first, at_first = case
    fast = evaluate(CRunner(sim, nthread=2, stop_decided=True), g)
    for f in ("code", "held"):
        np.testing.assert_array_equal(getattr(fast, f), getattr(full, f))
    dwell = sim.cfg.phases.dwell
    stopped = fast.steps == dwell
    np.testing.assert_array_equal(stopped, np.isin(full.code, CLOSING))
    assert stopped.sum() >= 2 and not fast.lifted[stopped].any()
    fe = first >= 0
    np.testing.assert_array_equal(fast.steps[fe], first[fe] + 1)
    go = ~stopped & ~fe
    assert go.sum() >= 3
    for f in ("lifted", "object_index", "opening", "rise", "steps"):
        np.testing.assert_array_equal(getattr(fast, f)[go], getattr(full, f)[go])


def test_sweep_matches_the_full_run(case):
    """The sweep's first contact is the full run's first touching step wherever a touch
    decides R_fe; codes, held, lifted and the object are the full run's everywhere, and the
    grasps that reach the target pose are bit-identical to it."""
    sim, g, full, first, at_first = case
    runner = CRunner(sim, nthread=2, sweep=True)
    fast = evaluate(runner, g)
    for f in ("code", "held"):
        np.testing.assert_array_equal(getattr(fast, f), getattr(full, f))
    fe = first >= 0
    np.testing.assert_array_equal(fast.steps[fe], first[fe] + 1)
    assert not fast.lifted[fe].any()  # stopped at the touch (the full run may lift some)
    assert (fast.steps[~fe] == sim.cfg.n_steps).all()
    for f in ("lifted", "object_index", "opening", "rise"):
        np.testing.assert_array_equal(getattr(fast, f)[~fe], getattr(full, f)[~fe])
    # a first touch decided from a gripper state off by rounding (a finger at its limit): the
    # same step, an opening equal to rounding (<= 1e-8 m seen on 16 000 grasps); the reported
    # opening is the joints' sum clipped to their range (a width of 10 cm starts 0.2 um past it)
    np.testing.assert_allclose(fast.opening[fe], np.clip(at_first[fe], 0.0, MAX_OPENING),
                               rtol=0, atol=1e-7)
    _, exact, approx, restepped = runner.sweep_paths
    assert exact >= 5 and approx >= 1, runner.sweep_paths


def test_sweep_and_stop_decided_together(case):
    sim, g, full, _, _ = case
    fast = evaluate(CRunner(sim, nthread=1, sweep=True, stop_decided=True), g)
    for f in ("code", "held"):
        np.testing.assert_array_equal(getattr(fast, f), getattr(full, f))


def test_composed_state_is_the_rollouts(case):
    """A grasp that touches nothing before the target pose: the gripper moved alone, joined
    with the resting objects, is MuJoCo's own rollout state after the settle phase, bit for
    bit (time, positions, velocities)."""
    sim, g, full, first, at_first = case
    sw = backend_c._Sweep(sim)
    assert sw.alone  # the gripper-only model passed its check, no fallback
    T, m = sw.T, sim.mj_model
    state0, ctrl = backend_c.initial_states(sim, g), backend_c.controls(sim, g)
    dg, ds = sw.thread_datas(0)
    d = mujoco.MjData(m)
    checked = 0
    for i in np.flatnonzero(first < 0)[:4]:
        k, exact, _ = sw.first_contact(dg, ds, state0[i], ctrl[i])
        if k < T or not exact:
            continue
        sw.compose(d, dg, k)
        mine = np.zeros(state0.shape[1])
        mujoco.mj_getState(m, d, mine, backend_c.STATE)
        ref, _ = mj_rollout.rollout(m, [mujoco.MjData(m)], state0[i:i + 1], ctrl[i:i + 1, :T])
        np.testing.assert_array_equal(mine, ref[0, -1])
        checked += 1
    assert checked >= 1


def test_worker_processes_give_the_threads_results(case):
    """The early exit's chunks in spawned worker processes (`processes=True`: what a call of
    PROCESS_MIN grasps or more on several cores gets) give the threaded runner's summaries bit
    for bit, in order, over several chunks; and auto picks processes only where it pays."""
    sim, g, *_ = case
    opts = dict(chunk=8, early_exit=True, stop_decided=True, sweep=True)
    threads = CRunner(sim, nthread=2, processes=False, **opts)
    procs = CRunner(sim, nthread=2, processes=True, **opts)
    try:
        a, b = threads.summaries(g), procs.summaries(g)
        for f in dataclasses.fields(a):
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)
        np.testing.assert_array_equal(procs.sweep_paths, threads.sweep_paths)
        assert procs._procs is not None and threads._procs is None
    finally:
        procs.close()
    auto = CRunner(sim, nthread=2, early_exit=True)
    assert auto._use_processes(backend_c.PROCESS_MIN)
    assert not auto._use_processes(backend_c.PROCESS_MIN - 1)
    assert not CRunner(sim, nthread=1, early_exit=True)._use_processes(10**6)
    assert not CRunner(sim, nthread=2)._use_processes(10**6)  # no early exit: rollout's threads


def test_sweep_steps_grasps_with_unusual_initial_states(monkeypatch):
    """An initial state whose objects are not at rest (here: a cup thrown at 1e12 m/s) is not
    swept but stepped from step 0: R_UNSTABLE as without the sweep; the healthy grasp beside
    it keeps its code."""
    sim = build_model("cup")
    g = grasps_of(hand_cases(sim)[:2])
    good = evaluate(CRunner(sim, nthread=1, sweep=True), g)
    states = backend_c.initial_states(sim, g)
    m = sim.mj_model
    states[1, 1 + m.nq + m.jnt_dofadr[m.body_jntadr[sim.object_body[0]]]] = 1e12
    runner = CRunner(sim, nthread=1, sweep=True)  # its sweep made from the scene as built
    monkeypatch.setattr(backend_c, "initial_states", lambda _sim, _g, _state=None: states)
    out = evaluate(runner, g)
    assert out.code[1] == R_UNSTABLE and out.code[0] == good.code[0]
    assert runner.sweep_paths[0] == 1  # the thrown cup: not swept


def test_sweep_reports_contact_overflow():
    """With an 8 kB arena the resting objects already overflow: no sweep, every grasp stepped
    from step 0 and reported R_OVERFLOW."""
    from mjxgrasp.sim import model as M
    from mjxgrasp.scene import catalogue as scenes

    sim = build_model("cup")
    spec = scenes.build_scene("cup", table_contacts=sim.cfg.table_contacts)
    spec.memory = 8000
    small = M.build_model(spec, sim.cfg)
    out = evaluate(CRunner(small, nthread=1, sweep=True, stop_decided=True),
                   grasps_of(hand_cases(sim)[:2]))
    assert (out.code == R_OVERFLOW).all() and not out.held.any()


def test_host_fold_equals_the_traced_fold():
    """`outcomes.update` with a Python step (the C backend's fold, which skips what a step
    cannot change) gives the summaries of the general path (a numpy array step, as traced)
    bit for bit; its cross product is numpy's."""
    sim = build_model("box_cup_bottle")
    rng = np.random.default_rng(0)
    n = sim.cfg.n_steps
    sd = rng.normal(size=(n, 5, sim.mj_model.nsensordata))
    q = sd[..., sim.sens.obj_quat]
    sd[..., sim.sens.obj_quat] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    sd[..., sim.sens.touch_all] = np.abs(sd[..., sim.sens.touch_all])
    host = traced = outcomes.init((5,), sim.n_objects)
    for t in range(n):
        host = outcomes.update(host, sd[t], t, sim.sens, sim.cfg)
        traced = outcomes.update(traced, sd[t], np.asarray(t), sim.sens, sim.cfg)
    for f in dataclasses.fields(host):
        np.testing.assert_array_equal(getattr(host, f.name), getattr(traced, f.name))
    assert np.abs(host.rel_end).sum() > 0
    a, b = rng.normal(size=(2, 7, 4, 3))
    np.testing.assert_array_equal(outcomes._cross(a, b, np), np.cross(a, b))


@pytest.mark.parametrize("ega, opening, side, code", [
    (EGA1, 0.001, 0.0, R_FL), (EGA5, 0.001, 0.0, R_FL), (EGA3, 0.030, 0.0, R_FT),
    (EGA1, 0.010, 0.0, R_G), (EGA2, 0.099, 0.0, R_FH), (EGA2, 0.060, 0.0, R_G),
    (EGA4, 0.000, 0.1, R_FC), (EGA4, 0.000, 3.0, R_G), (EGA5, 0.050, 0.0, R_G)])
def test_closing_failures(ega, opening, side, code):
    """The closing failures of the outcomes docstring (closed below 1.5 mm, halted wider than
    2 cm for EGA1/3, open past 95 mm for EGA2, no side touch above 0.5 N for EGA4), as
    `finalize` codes them and as the stop at the dwell tests them."""
    from mjxgrasp.sim.protocol import default_config

    cfg = default_config()
    s = outcomes.init((1,), 1)
    s.opening_grasp[:], s.side[:] = opening, side
    assert outcomes.finalize(s, np.array([ega]), cfg).code[0] == code
    assert bool(np.any(outcomes.closing_failures(ega, opening, side, cfg))) == (code != R_G)
    lo, hi, side_min = outcomes.closing_bounds(np.array([ega]), cfg)[0]  # the Warp kernel's test
    assert (opening < lo or opening > hi or side < side_min) == (code != R_G)


def test_closing_bounds_are_the_closing_failures():
    """Over random EGAs, openings and side touches (thresholds included): the three bounds
    that the Warp engine's stop tests give exactly `closing_failures`."""
    from mjxgrasp.sim.protocol import default_config

    cfg = default_config()
    rng = np.random.default_rng(0)
    ega = rng.integers(1, 6, 4000)
    edges = np.array([cfg.closed_max, cfg.delta_min, cfg.open_min])
    opening = np.where(rng.random(4000) < 0.2, rng.choice(edges, 4000), rng.uniform(0, 0.1, 4000))
    side = np.where(rng.random(4000) < 0.2, cfg.f_contact, rng.uniform(0, 1.0, 4000))
    b = outcomes.closing_bounds(ega, cfg)
    got = (opening < b[:, 0]) | (opening > b[:, 1]) | (side < b[:, 2])
    want = np.any(outcomes.closing_failures(ega, opening, side, cfg), axis=0)
    np.testing.assert_array_equal(got, want)
    assert 0.2 < want.mean() < 0.8
