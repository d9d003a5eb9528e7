"""`mjxgrasp.pipelines.reflex`: the loop ends, acts on the current state, removes what it lifted."""

import numpy as np
import pytest

from mjxgrasp.cli import main
from mjxgrasp.commands.reflex import RANKS
from mjxgrasp.frames import make_grasps
from mjxgrasp.pipelines import reflex
from mjxgrasp.reflex import ranking
from mjxgrasp.types import R_FE, R_G

from tests.helpers import ROOT, grasps_of, hand_cases


def _case(sim, name):
    cases = [c for c in hand_cases(sim) if c[0] == name]
    return grasps_of(cases)


def test_hand_grasps_from_the_current_state(cup_world):
    """A rim pinch lifts the cup out of the scene; a grasp into the wall stops at the contact."""
    w = cup_world
    start = w.state()
    g = _case(w.sim, "EGA3 into the wall")
    att = w.attempt(g)
    assert int(att.outcome.code[0]) == R_FE and att.stopped < w.sim.cfg.phases.settle
    w.finish(att, start, 0.2)
    assert w.objects_left == 1
    pushed = w.state()
    # from under the table: the pre-grasp pose is inside it, nothing moves
    cup_qpos = w.data.qpos[:7].copy()
    under = make_grasps([[0.2, 0.2, 0.02]], [[0, 0, 1.0]], [[0, 1.0, 0]], 1, 0.04)
    att = w.attempt(under)
    assert int(att.outcome.code[0]) == R_FE and att.stopped == -1
    w.finish(att, pushed, 0.0)
    np.testing.assert_array_equal(w.data.qpos[:7], cup_qpos)
    att = w.attempt(_case(w.sim, "rim pinch EGA1"))
    assert int(att.outcome.code[0]) == R_G and bool(att.outcome.held[0])
    w.finish(att, pushed, 0.2)
    assert w.objects_left == 0 and w.removed.all()
    cup = w.sim.object_body[0]
    assert w.data.xpos[cup][1] < -3.0  # in the store behind the cameras
    prims, frame = w.perceive((0,), noise=0.0)
    assert not (prims.object_id == 0).any() and not (frame.seg_left == 0).any()
    w.set_state(start, np.zeros(1, bool))  # the fixture's world, as it was


def test_removed_object_is_gone_from_the_next_perception():
    w = reflex.World("cup_knife")
    try:
        prims, _ = w.perceive((1,))
        ids = set(np.unique(prims.object_id).tolist())
        assert {0, 1} <= ids
        w.remove(0)
        w.settle(0.1)
        again, _ = w.perceive((2,))
        assert 0 not in set(again.object_id.tolist()) and (again.object_id == 1).any()
        assert again.n < prims.n and w.objects_left == 1
    finally:
        w.close()


def test_the_loop_ends_within_its_budget_and_replays(cup_world, tmp_path):
    start = cup_world.state()
    steps = []
    ep = reflex.run("cup", method="random", run_seed=3, world=cup_world,
                    cfg=reflex.ReflexConfig(budget=2), on_step=steps.append)
    assert 1 <= ep.attempts <= 2 and ep.end in reflex.END_REASONS
    assert ep.end == "budget" or (ep.end == "clear" and ep.objects_cleared == 1)
    assert len(steps) == ep.attempts and ep.states.shape[0] == ep.attempts + 1
    assert [s.objects_left for s in ep.steps][-1] == 1 - ep.objects_cleared
    path = reflex.save_episode(tmp_path / "ep.npz", ep)
    back = reflex.load_episode(path)
    assert [s.code for s in back.steps] == [s.code for s in ep.steps]
    pics = reflex.replay_images(back, tmp_path / "frames", (160, 120), world=cup_world)
    assert len(pics) == ep.attempts and all(p.stat().st_size > 0 for p in pics)
    cup_world.set_state(start, np.zeros(1, bool))


def test_repeats_are_skipped():
    g = make_grasps([[0, 0, 0.1], [0.005, 0, 0.1], [0.05, 0, 0.1], [0, 0, 0.1]],
                    [[0, 0, -1.0]] * 4, [[0, 1.0, 0]] * 4, [1, 1, 1, 2], [0.04] * 4)
    tried = [(1, np.array([0, 0, 0.1]), np.array([0, 0, -1.0]))]
    rep = reflex._repeats(g, np.arange(4), tried, 0.01, 20.0)
    np.testing.assert_array_equal(rep, [True, True, False, False])


def test_learned_nms_moves_away_from_what_it_tried():
    # candidates best first: the best, copies of it 4 and 12 mm away, a 90-deg turn of it
    # 2 cm away, one 5 cm away
    g = make_grasps([[0, 0, 0.1], [0.004, 0, 0.1], [0.012, 0, 0.1], [0.02, 0, 0.1],
                     [0.05, 0, 0.1]], [[0, 0, -1.0]] * 5,
                    [[0, 1.0, 0], [0, 1.0, 0], [0, 1.0, 0], [1.0, 0, 0], [0, 1.0, 0]],
                    [1] * 5, [0.04] * 5)
    cfg = reflex.ReflexConfig()
    np.testing.assert_array_equal(reflex.candidate_order("learned", g, [], cfg), np.arange(5))
    # nothing tried: the kept ones (0, 3, 4), then the suppressed ones in order
    np.testing.assert_array_equal(reflex.candidate_order("learned_nms", g, [], cfg),
                                  [0, 3, 4, 1, 2])
    # row 0 tried and failed: it and its copies go behind the others
    tried = [(1, np.array([0, 0, 0.1]), np.array([0, 0, -1.0]), np.array([0, 1.0, 0]))]
    order = reflex.candidate_order("learned_nms", g, tried, cfg)
    np.testing.assert_array_equal(order, [3, 4, 0, 1, 2])
    # the loop picks the first non-repeat: learned the 12 mm copy, learned_nms the turned one
    rep = reflex._repeats(g, np.arange(5), tried, cfg.repeat_dist, cfg.repeat_angle)
    np.testing.assert_array_equal(rep, [True, True, False, False, False])
    assert int(np.argmin(rep)) == 2 and order[np.argmin(rep[order])] == 3


def test_the_online_loop_moves_the_tried_grasps_score_toward_its_outcome(cup_world):
    """One attempt of the learned loop with online updates: the model it goes on with scores
    the grasp it tried closer to that grasp's outcome than the shipped model did, and the
    update was fitted to exactly that attempt."""
    start = cup_world.state()
    seen = []
    ep = reflex.run("cup", method="learned", online=True, world=cup_world,
                    cfg=reflex.ReflexConfig(budget=1),
                    on_update=lambda *a: seen.append(a))
    cup_world.set_state(start, np.zeros(1, bool))
    assert ep.attempts == 1 and ep.online and len(seen) == 1
    after, x, rg, held = seen[0]
    step = ep.steps[0]
    assert x.shape[0] == 1 and bool(held[0]) == step.held and bool(rg[0]) == (step.code == R_G)
    shipped = ranking.load_default()
    assert ranking.score(shipped, x)[0] == pytest.approx(step.score, abs=1e-6)  # scored before
    before_logit = float(ranking.logits(shipped, x)[0, 1])
    after_logit = float(ranking.logits(after, x)[0, 1])
    # toward the outcome, by more than float32 rounding of a logit (~1e-6)
    assert (after_logit - before_logit) * (1 if step.held else -1) > 1e-3


def test_attempt_from_a_settled_world_is_stepping_by_hand(cup_world):
    """The reflex loop's settle-then-attempt is MuJoCo C stepped by hand from the world's state
    (a fresh MjData with the objects' poses and velocities, the gripper at the pre-grasp pose
    at rest, the protocol's controls step by step, stopped at the first contact), bit for bit:
    outcome and end state; and it is the C runner started from that state."""
    import dataclasses

    import mujoco

    from mjxgrasp import execute
    from mjxgrasp.sim import outcomes, protocol
    from mjxgrasp.types import RolloutSummary

    w = cup_world
    start = w.state()
    w.settle(0.02)  # the cup still rocks a little: a state with velocities
    before, ws = w.state(), w.world_state()
    assert np.abs(ws.obj_vel).max() > 0
    sim, m, cfg = w.sim, w.sim.mj_model, w.sim.cfg
    for name in ("rim pinch EGA1", "EGA3 into the wall"):
        g = _case(sim, name)
        w.set_state(before)
        world = mujoco.MjData(m)
        mujoco.mj_copyData(world, m, w.data)
        att = w.attempt(g)
        # by hand
        d = mujoco.MjData(m)
        d.qpos[:] = m.qpos0
        for k in range(sim.n_objects):
            adr = m.jnt_qposadr[m.body_jntadr[sim.object_body[k]]]
            dof = m.jnt_dofadr[m.body_jntadr[sim.object_body[k]]]
            d.qpos[adr:adr + 7] = world.qpos[adr:adr + 7]
            d.qvel[dof:dof + 6] = world.qvel[dof:dof + 6]
        base, fingers = protocol.initial_base(g.position, g.approach, g.rpy, g.delta, cfg)
        d.qpos[sim.base_qadr], d.qpos[sim.finger_qadr] = base[0], fingers[0]
        acc = outcomes.init((), sim.n_objects)
        for t in range(cfg.n_steps):
            d.ctrl[:] = protocol.controls(t, g.position[0], g.approach[0], g.rpy[0],
                                          g.delta[0], g.ega[0], cfg)
            mujoco.mj_step(m, d)
            acc = outcomes.update(acc, d.sensordata.copy(), t, sim.sens, cfg)
            if acc.fe_first < outcomes.NEVER:
                break
        acc = RolloutSummary(**{f.name: np.asarray(getattr(acc, f.name))[None]
                                for f in dataclasses.fields(acc)})
        ref = outcomes.finalize(acc, g.ega, cfg)
        runner = execute.evaluate(execute.make_runner(sim, "c", nthread=1), g, state=ws)
        for f in dataclasses.fields(ref):
            np.testing.assert_array_equal(getattr(att.outcome, f.name), getattr(ref, f.name))
            np.testing.assert_array_equal(getattr(runner, f.name), getattr(ref, f.name))
        np.testing.assert_array_equal(w.data.qpos, d.qpos)
        np.testing.assert_array_equal(w.data.qvel, d.qvel)
        assert att.stopped == t and (name == "rim pinch EGA1") == (t == cfg.n_steps - 1)
    w.set_state(start, np.zeros(1, bool))


def test_cli_refuses_bad_input(tmp_path, capsys):
    assert main(["reflex", "--scene", "nowhere"]) == 2
    assert "unknown scene" in capsys.readouterr().err
    assert main(["reflex", "--scene", "cup", "--budget", "0"]) == 2
    assert main(["reflex", "--replay", str(tmp_path / "none.npz"), "--images", str(tmp_path)]) == 2
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"x")
    assert main(["reflex", "--replay", str(bad), "--images", str(tmp_path / "f")]) == 2
    assert "not a reflex episode" in capsys.readouterr().err


def test_cli_offers_every_method_and_runs_learned_nms(capsys, monkeypatch):
    """`--rank` offers each of the loop's methods; learned_nms loads the shipped model and acts;
    the attempt's progress (perceive, rank, execute, counted against --budget) is on stderr."""
    assert RANKS == reflex.METHODS
    monkeypatch.setenv("MJXGRASP_PROGRESS", "1")  # the progress bar, as on a terminal
    assert main(["reflex", "--scene", "cup", "--rank", "learned_nms", "--budget", "1",
                 "--no-online"]) == 0
    captured = capsys.readouterr()
    out = captured.out.strip().splitlines()
    assert out[0] == ",".join(reflex.STEP_COLUMNS) and len(out) == 2
    hypotheses = out[1].split(",")[reflex.STEP_COLUMNS.index("hypotheses")]
    for what in ("perceiving", f"ranking {hypotheses} hypotheses", "executing"):
        assert f"attempt 1/1: {what}" in captured.err, captured.err


def test_reflex_experiment_summary_and_plot(tmp_path):
    import runpy

    mod = runpy.run_path(str(ROOT / "experiments" / "reflex.py"))
    rows, steps = [], []
    for scene, total in (("cup", 1), ("clutter.s0", 4)):
        for seed in range(2):
            for method, cleared in (("learned_online", total), ("random", 0)):
                rows.append(dict(scene=scene, method=method, seed=seed, attempts=3 if cleared
                                 else 5, objects_cleared=cleared, objects_total=total,
                                 cleared=int(cleared == total)))
                for k in range(rows[-1]["attempts"]):
                    steps.append(dict(scene=scene, method=method, seed=seed, step=k,
                                      objects_left=max(0, total - (k + 1) * cleared)))
    as_read = [{k: str(v) for k, v in r.items()} for r in rows]  # as csv.DictReader gives them
    summary = mod["summarise"](as_read)
    get = {(r["group"], r["method"]): r for r in summary}
    assert get[("all", "learned_online")]["object_share_mean"] == 1.0
    assert get[("all", "random")]["table_share_mean"] == 0.0
    assert get[("clutter", "learned_online")]["attempts_to_clear_mean"] == 3.0
    # no episode cleared its table: no attempts statistic (empty, not NaN)
    assert get[("all", "random")]["attempts_to_clear_mean"] is None
    # another method in the rows leaves the others' intervals as they were
    more = as_read + [dict(r, method=mod["ONLINE_LR_X10"]) for r in as_read
                      if r["method"] == "random"]
    again = {(r["group"], r["method"]): r for r in mod["summarise"](more)}
    assert again[("all", "learned_online")] == get[("all", "learned_online")]
    pairs = {(r["group"], r["method_a"], r["method_b"]): r for r in mod["paired"](as_read)}
    assert set(pairs) == set()  # no pair of PAIRS ran here (learned_online vs random is none)
    pairs = {(r["group"], r["method_a"], r["method_b"]): r
             for r in mod["paired"](as_read + [dict(r, method="learned") for r in as_read
                                               if r["method"] == "random"])}
    r = pairs[("all", "learned_online", "learned")]  # online cleared all, learned none
    assert r["pairs"] == 4 and (r["a_better"], r["b_better"], r["ties"]) == (4, 0, 0)
    assert r["object_share_diff_mean"] == 1.0
    mod["plot"](rows, [{k: str(v) for k, v in s.items()} for s in steps], 5, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 0


def test_reflex_scene_bootstrap_against_numpy():
    """The interval resamples whole scenes (all their seeds): checked against a direct NumPy
    computation with the same generator, and the paired rows against per-episode differences."""
    import runpy

    mod = runpy.run_path(str(ROOT / "experiments" / "reflex.py"))
    rng = np.random.default_rng(5)
    per_scene = {f"s{i}": list(rng.uniform(size=rng.integers(1, 4))) for i in range(6)}
    mean, lo, hi = mod["scene_bootstrap"](per_scene, np.random.default_rng(1), boot=500)
    flat = np.concatenate([per_scene[k] for k in per_scene])
    assert mean == pytest.approx(flat.mean())
    ref_rng = np.random.default_rng(1)
    keys = list(per_scene)
    pick = ref_rng.integers(0, len(keys), size=(500, len(keys)))
    ref = [np.concatenate([per_scene[keys[j]] for j in row]).mean() for row in pick]
    assert (lo, hi) == pytest.approx(tuple(np.percentile(ref, [2.5, 97.5])))
    assert lo <= mean <= hi
    assert mod["scene_bootstrap"]({"a": []}, np.random.default_rng(0)) == (None, None, None)

    rows = []
    for scene, total in (("cup", 1), ("clutter.s0", 4), ("clutter.s1", 5)):
        for seed in range(3):
            for method in ("learned", "heuristic"):
                c = int(rng.integers(0, total + 1))
                rows.append(dict(scene=scene, method=method, seed=str(seed), attempts="8",
                                 objects_cleared=str(c), objects_total=str(total),
                                 cleared=str(int(c == total))))
    rows.append(dict(rows[0], seed="9"))  # learned only: not a pair
    got = {(r["group"], r["method_a"], r["method_b"]): r for r in mod["paired"](rows)}
    share = {(r["scene"], r["seed"], r["method"]):
             int(r["objects_cleared"]) / int(r["objects_total"]) for r in rows}
    diff = np.array([share[(sc, sd, "learned")] - share[(sc, sd, "heuristic")]
                     for sc, sd, m in share if m == "learned" and (sc, sd, "heuristic") in share])
    r = got[("all", "learned", "heuristic")]
    assert r["pairs"] == 9 == diff.size
    assert r["object_share_diff_mean"] == pytest.approx(diff.mean(), abs=1e-4)
    # the interval: whole scenes resampled, by hand, with the statistic's own generator
    by_scene = {}
    for (sc, sd, m), v in share.items():
        if m == "learned" and (sc, sd, "heuristic") in share:
            by_scene.setdefault(sc, []).append(v - share[(sc, sd, "heuristic")])
    keys = sorted(by_scene)  # `paired` meets the scenes in sorted order
    pick = mod["_rng"](0, "all", "learned", "heuristic").integers(
        0, len(keys), size=(mod["BOOT"], len(keys)))
    ref = [np.concatenate([by_scene[keys[j]] for j in row]).mean() for row in pick]
    lo, hi = np.percentile(ref, [2.5, 97.5])
    assert (r["object_share_diff_lo"], r["object_share_diff_hi"]) == pytest.approx(
        (lo, hi), abs=1e-4)
    assert r["object_share_diff_lo"] < r["object_share_diff_hi"]
    assert (r["a_better"], r["b_better"], r["ties"]) == (
        int((diff > 0).sum()), int((diff < 0).sum()), int((diff == 0).sum()))
    assert got[("clutter", "learned", "heuristic")]["pairs"] == 6
