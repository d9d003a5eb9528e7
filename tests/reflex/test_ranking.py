"""`mjxgrasp.reflex.ranking`: the pool and its features, the baselines, training, online update."""

import numpy as np
import pytest

from mjxgrasp.cli import main
from mjxgrasp.erg import cues
from mjxgrasp.erg.egas import HYPOTHESES_PER_PAIR
from mjxgrasp.reflex import ranking
from mjxgrasp.sim import gripper as G
from mjxgrasp.types import take
from mjxgrasp.vision import synthetic
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def pool():
    prims = synthetic.scene("cup+box", seed=1)
    return prims, ranking.make_pool(prims)


def _toy_data(seed=0, rows=1000):
    """Features with a known rule: success when approach_z < -0.5 and clearance > 0."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(rows, len(ranking.FEATURES))).astype(np.float32)
    az, cl = ranking.FEATURES.index("approach_z"), ranking.FEATURES.index("clearance")
    held = (x[:, az] < -0.5) & (x[:, cl] > 0)
    rg = held | (rng.random(rows) < 0.05)
    return x, rg, held


_FIT = dict(steps=300, batch=128)  # one compiled training program for the whole file


@pytest.fixture(scope="module")
def toy_model():
    x, rg, held = _toy_data()
    return ranking.fit(x, rg, held, seed=0, **_FIT), (x, rg, held)


def test_pool_is_the_ungrouped_set_with_finite_features(pool):
    prims, p = pool
    ref = cues.generate(prims, "none")
    assert p.m == ref.m == HYPOTHESES_PER_PAIR * prims.n * (prims.n - 1) // 2
    np.testing.assert_array_equal(p.grasps.pair_i, ref.pair_i)
    np.testing.assert_array_equal(p.grasps.ega, ref.ega)
    assert p.features.shape == (p.m, len(ranking.FEATURES)) and p.features.dtype == np.float32
    assert np.isfinite(p.features).all()
    onehot = p.features[:, [ranking.FEATURES.index(f"ega{k}") for k in range(1, 6)]]
    np.testing.assert_array_equal(onehot.sum(1), 1.0)
    np.testing.assert_array_equal(onehot.argmax(1) + 1, p.grasps.ega)
    for name in ("cop", "col", "coc", "cop_g", "coc_g"):
        v = p.features[:, ranking.FEATURES.index(name)]
        assert v.min() >= 0 and v.max() <= 1
    # pool rows of a grouped cue set carry its level (or a better one)
    sel = cues.select(prims, "gr+pl")
    rows = HYPOTHESES_PER_PAIR * ranking.pair_index(sel.pair_i, sel.pair_j, prims.n)
    assert (p.level[rows] <= ranking.HEURISTIC_LEVELS.index("gr+pl")).all()
    np.testing.assert_array_equal(p.grasps.pair_i[rows], sel.pair_i)


def test_pair_index_is_row_major():
    i, j = np.triu_indices(9, 1)
    np.testing.assert_array_equal(ranking.pair_index(i, j, 9), np.arange(i.size))
    np.testing.assert_array_equal(ranking.pair_index(j, i, 9), np.arange(i.size))


def test_gripper_low_point_top_down():
    """Straight down, fingers vertical: the fingertips, TIP_EXT below the centre, are lowest."""
    p = np.array([[0.0, 0.0, 0.05]])
    low = ranking.gripper_low_point(p, np.array([[0.0, 0.0, -1.0]]), np.array([[0.0, 1.0, 0.0]]),
                                    np.array([0.04]))
    np.testing.assert_allclose(low, 0.05 - G.TIP_EXT)


def test_gripper_low_point_is_the_built_gripper_lowest_corner():
    """Against the MuJoCo model (the gripper `sim.gripper` builds from `types.GRIPPER`): random
    frames and openings placed at their pre-grasp poses; the lowest corner of the gripper's
    collision boxes after `mj_forward` is the ranking's low point there."""
    import mujoco

    from mjxgrasp.frames import make_grasps
    from mjxgrasp.sim import backend_c
    from mjxgrasp.sim.model import build_model

    sim = build_model("cup")
    m, d = sim.mj_model, mujoco.MjData(sim.mj_model)
    rng = np.random.default_rng(0)
    n = rng.normal(size=(12, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = np.cross(n, rng.normal(size=(12, 3)))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    g = make_grasps(rng.uniform(-0.05, 0.05, (12, 3)) + [0, 0, 0.3], n, a, [5] * 12,
                    rng.uniform(0.0, 0.1, 12))
    bodies = {m.body(b).id for b in G.GRIPPER_BODIES}
    boxes = [i for i in range(m.ngeom) if m.geom_bodyid[i] in bodies
             and m.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX and m.geom_contype[i]]
    assert len(boxes) >= 3  # palm and two fingers
    want = []
    for x in backend_c.initial_states(sim, g):
        mujoco.mj_setState(m, d, x, backend_c.STATE)
        mujoco.mj_forward(m, d)
        want.append(min(d.geom_xpos[i, 2] - np.abs(d.geom_xmat[i].reshape(3, 3)[2]) @ m.geom_size[i]
                        for i in boxes))
    pre = np.asarray(g.position) - sim.cfg.approach_dist * np.asarray(g.approach)
    got = ranking.gripper_low_point(pre, g.approach, g.normal, g.delta)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)


def test_density_counts_match_brute_force():
    from tests.helpers import random_primitives

    rng = np.random.default_rng(3)
    prims = random_primitives(rng, 300, extent=0.1)
    t = ranking._tables(prims, cues.Context(prims, ranking.default_config()))
    q = rng.uniform(-0.1, 0.1, (50, 3)).astype(np.float32)
    got = ranking._count(np, t, q, 0.02)
    brute = (np.abs(prims.position[None] - q[:, None]).max(-1) <= 0.02).sum(1)
    err = np.abs(got - brute)  # voxels of 5 mm: points within 2.5 mm of a face may differ
    assert err.max() <= 2 and err.mean() < 0.5 and got.sum() > 50


def test_device_features_match_the_numpy_reference(pool, toy_model):
    prims, p = pool
    ref = ranking.features(prims, p.grasps)
    np.testing.assert_allclose(p.features, ref, atol=1e-5)
    model, _ = toy_model
    rows, g, x, s = ranking.top_learned(model, prims, k=50)
    order = ranking.learned_order(model, p.features, p.grasps.valid)
    np.testing.assert_allclose(s, ranking.score(model, p.features[order[:50]]), atol=1e-5)
    np.testing.assert_allclose(x, p.features[rows], atol=1e-5)
    np.testing.assert_array_equal(g.ega, p.grasps.ega[rows])
    assert len(set(rows) & set(order[:50])) >= 45  # equal scores may swap places


def test_baseline_orders(pool):
    prims, p = pool
    valid = np.asarray(p.grasps.valid, bool)
    r = ranking.random_order(valid, 4)
    np.testing.assert_array_equal(np.sort(r), np.flatnonzero(valid))
    np.testing.assert_array_equal(r, ranking.random_order(valid, 4))
    assert not np.array_equal(r, ranking.random_order(valid, 5))
    h = ranking.heuristic_order(p.level, valid, 4)
    assert (np.diff(p.level[h]) >= 0).all()
    for method in ("heuristic", "random"):
        rows, g = ranking.baseline_candidates(prims, method, [4, 0], k=300)
        assert 0 < rows.size <= 300 and g.valid.all()
        ref = take(p.grasps, rows)
        np.testing.assert_array_equal(g.ega, ref.ega)
        np.testing.assert_allclose(g.position, ref.position, atol=1e-6)
        again, _ = ranking.baseline_candidates(prims, method, [4, 0], k=300)
        np.testing.assert_array_equal(rows, again)
    rows, _ = ranking.baseline_candidates(prims, "heuristic", [4, 0], k=300)
    n_grouped = int((p.level < len(ranking.HEURISTIC_LEVELS)).sum())
    lv = p.level[rows]
    assert (np.diff(lv[:min(n_grouped, rows.size)]) >= 0).all()


def test_training_is_reproducible_from_a_seed():
    x, rg, held = _toy_data(1)
    a = ranking.fit(x, rg, held, seed=7, **_FIT)
    b = ranking.fit(x, rg, held, seed=7, **_FIT)
    c = ranking.fit(x, rg, held, seed=8, **_FIT)
    for k in ranking._ARRAYS:
        np.testing.assert_array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)))
    assert not np.array_equal(np.asarray(a.w1), np.asarray(c.w1))


def test_the_model_learns_the_rule(toy_model):
    model, _ = toy_model
    x, rg, held = _toy_data(2)
    s = ranking.score(model, x)
    assert s[held].mean() > s[~held].mean() + 0.5
    top = np.argsort(-s)[:50]
    # 46 of the top 50 here; a float32 training elsewhere may swap a grasp or two at rank 50
    # (the base rate of `held` is 0.15): a margin of several grasps, not one
    assert held[top].mean() >= 0.8


def test_online_update_moves_the_ranking_toward_the_outcome(toy_model):
    model, (x, _, held) = toy_model
    valid = np.ones(x.shape[0], bool)
    order = ranking.learned_order(model, x, valid)
    row = int(order[10])  # a hypothesis the model likes
    fail = ranking.update(model, x[row], False, False)
    worse = ranking.learned_order(fail, x, valid)
    assert ranking.score(fail, x[row:row + 1])[0] < ranking.score(model, x[row:row + 1])[0]
    assert np.flatnonzero(worse == row)[0] > 10
    row = int(order[-10])  # and one it does not
    ok = ranking.update(model, x[row], True, True)
    better = ranking.learned_order(ok, x, valid)
    assert ranking.score(ok, x[row:row + 1])[0] > ranking.score(model, x[row:row + 1])[0]
    assert np.flatnonzero(better == row)[0] < x.shape[0] - 10
    # a buffer of several observations, padded to a fixed size, gives the same as unpadded rows
    again = ranking.update(model, x[[row, row]], [True, True], [True, True])
    assert ranking.score(again, x[row:row + 1])[0] > ranking.score(model, x[row:row + 1])[0]


def test_save_load_roundtrip_and_bad_files(toy_model, tmp_path):
    model, (x, _, _) = toy_model
    path = ranking.save(tmp_path / "m.npz", model, meta={"note": "toy"})
    back, meta = ranking.load(path)
    assert meta == {"note": "toy"}
    np.testing.assert_array_equal(ranking.score(back, x[:20]), ranking.score(model, x[:20]))
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.npz"):
        ranking.load(bad)
    np.savez(tmp_path / "other.npz", header=np.array('{"format": "x", "version": 1}'))
    with pytest.raises(ValueError, match="format"):
        ranking.load(tmp_path / "other.npz")


@pytest.fixture(scope="module")
def executed_cup():
    """The cup scene's 'gr' hypotheses (results/erg/hypotheses/cup.gr.csv) with their outcomes
    in MuJoCo C (the full-run archive results/erg/full/cup.s0.npz: every hypothesis of the
    scene executed) and their features on the archive's primitives. The cup is not among the
    shipped model's training scenes (`experiments/learned_ranking.py`)."""
    from mjxgrasp import io
    from mjxgrasp.pipelines import erg as pipeline

    root = ROOT / "results" / "erg"
    full = pipeline.load_full(root / "full" / "cup.s0.npz")
    prims = full["primitives"]
    g = io.load_grasps_csv(root / "hypotheses" / "cup.gr.csv")
    first = np.arange(0, g.m, HYPOTHESES_PER_PAIR)  # a pair's 8 hypotheses are consecutive
    lo = np.minimum(g.pair_i[first], g.pair_j[first])
    hi = np.maximum(g.pair_i[first], g.pair_j[first])
    rows = pipeline.none_rows(prims.n, lo, hi)
    assert np.array_equal(full["ega"][rows], g.ega)
    assert np.array_equal(full["pair_i"][rows], g.pair_i)
    assert (full["code"][rows] >= 0).all()
    return ranking.features(prims, g), full["held"][rows].astype(bool)


def test_shipped_model_ranks_executed_grasps_of_a_scene_it_never_saw(executed_cup):
    """Ordered by the shipped model, the cup's executed 'gr' hypotheses put the held ones first:
    far better than chance (AUC 0.5, top 20 at the base rate)."""
    from scipy.stats import mannwhitneyu

    assert ranking.DEFAULT_MODEL_PATH.stat().st_size < 100_000
    x, held = executed_cup
    assert 50 <= held.sum() <= held.size - 50  # both classes well represented
    s = ranking.score(ranking.load_default(), x)
    auc = mannwhitneyu(s[held], s[~held]).statistic / (held.sum() * (~held).sum())
    assert auc > 0.8  # 0.96 measured
    top = np.argsort(-s, kind="stable")[:20]
    assert held[top].mean() > 3 * held.mean()  # 0.9 measured against 0.13


def test_online_update_moves_one_grasp_and_keeps_the_others_order(executed_cup):
    """An online update on one executed grasp's outcome (the shipped model, the reflex loop's
    rate) moves that grasp's rank toward its outcome and its logit more than most others',
    while the order of the other grasps stays nearly as it was. The grasps updated are the
    model's mistakes: the held grasp it ranks lowest, the failure it ranks highest."""
    from scipy.stats import spearmanr

    x, held = executed_cup
    model = ranking.load_default()
    s = ranking.score(model, x)
    lo = int(np.flatnonzero(held)[np.argmin(s[held])])
    hi = int(np.flatnonzero(~held)[np.argmax(s[~held])])
    rank = lambda v: np.argsort(np.argsort(-v, kind="stable"), kind="stable")  # noqa: E731
    for row, outcome in ((lo, True), (hi, False)):
        after = ranking.update(model, x[row], outcome, outcome)
        l0, l1 = ranking.logits(model, x)[:, 1], ranking.logits(after, x)[:, 1]
        r0, r1 = rank(l0), rank(l1)
        sign = 1 if outcome else -1
        assert sign * (l1[row] - l0[row]) > 0
        assert sign * (r0[row] - r1[row]) >= 1  # up the ranking if held, down if not
        others = np.arange(x.shape[0]) != row
        assert abs(l1[row] - l0[row]) > np.median(np.abs(l1 - l0)[others])
        assert spearmanr(l0[others], l1[others]).statistic > 0.8


def test_cli_hypotheses_rank_learned(tmp_path, pool):
    from mjxgrasp import io

    prims, p = pool
    npz, out = tmp_path / "p.npz", tmp_path / "h.csv"
    io.save_primitives(npz, prims)
    assert main(["hypotheses", "--primitives", str(npz), "--cues", "none", "--rank", "learned",
                 "--top", "7", "--out", str(out)]) == 0
    g = io.load_grasps_csv(out)
    assert g.m == 7
    header, *lines = out.read_text().splitlines()
    scores = [float(line.split(",")[-1]) for line in lines]
    assert header.endswith(",score") and scores == sorted(scores, reverse=True)
    top = ranking.learned_order(ranking.load_default(), p.features, p.grasps.valid)[:7]
    np.testing.assert_allclose(g.position, p.grasps.position[top], atol=1e-6)
    assert main(["hypotheses", "--primitives", str(npz), "--top", "3", "--out", str(out)]) == 2


def _experiment():
    import runpy

    return runpy.run_path(str(ROOT / "experiments" / "learned_ranking.py"))


def test_learned_ranking_summary_and_plot(tmp_path):
    """The experiment's summary: means over a split's scenes, intervals over seeds, paired
    differences, diversity means and held totals; the plot is written."""
    mod = _experiment()
    rows = []
    for scene, split in (("a", "scene"), ("b", "object"), ("c", "novel"), ("d", "novel")):
        for seed in range(3):
            for method, base in (("learned", 0.6), ("learned_nms", 0.5), ("heuristic", 0.2),
                                 ("random", 0.1)):
                for k in mod["KS"]:
                    v = base + 0.1 * seed
                    rows.append(dict(scene=scene, split=split, method=method, k=k, seed=seed,
                                     success_rate=v, held_rate=v / 2, held=2,
                                     objects=1 + (method == "learned_nms"), objects_held=1,
                                     positions=3, held_unseen=int(split != "scene")))
    summary = mod["summarise"](rows)
    get = {(r["split"], r["method"], r["k"]): r for r in summary}
    r = get[("all", "learned", 5)]
    assert r["scenes"] == 4 and r["seeds"] == 3
    assert r["success_mean"] == pytest.approx(0.7)
    assert r["success_lo"] < r["success_mean"] < r["success_hi"]
    d = get[("scene", "learned-heuristic", 5)]
    assert d["success_mean"] == pytest.approx(0.4) and d["success_lo"] == pytest.approx(0.4)
    n = get[("novel", "learned_nms-learned", 20)]
    assert n["scenes"] == 2 and n["objects_mean"] == pytest.approx(1.0)
    assert n["success_mean"] == pytest.approx(-0.1)
    assert get[("novel", "learned", 5)]["held_unseen_total"] == 6  # 2 scenes x 3 seeds
    assert get[("scene", "learned", 5)]["held_unseen_total"] == 0
    assert get[("object", "random", 1)]["held_total"] == 6
    mod["plot"](summary, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0


def test_learned_ranking_splits_by_kind():
    """'novel' only where every object's kind is outside the training catalog; 'object' where
    a held-out kind is in the scene."""
    from mjxgrasp.scene.objects import CATALOG

    mod = _experiment()
    novel = str(ROOT / "examples" / "novel" / "clutter_0.yaml")
    assert mod["split_of"](novel, 0) == "novel"
    assert not set(mod["scene_kinds"](novel, 0)) & set(CATALOG)
    assert mod["split_of"]("cup", 0) == "scene" and mod["split_of"]("plate", 0) == "object"
    assert mod["scene_id"](novel, 0) == "clutter_0" and mod["scene_id"](novel, 2) == "clutter_0.s2"
    tape = next(s for s in range(40) if "tape" in mod["scene_kinds"]("clutter", s))
    assert mod["split_of"]("clutter", tape) == "object"


def _random_poses(n, seed):
    rng = np.random.default_rng(seed)
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
    # a few clumps, as a ranking's top has: many near copies and some far ones
    centres = rng.uniform(-0.1, 0.1, (6, 3))
    pos = centres[rng.integers(0, 6, n)] + rng.normal(0, 0.02, (n, 3))
    base = unit(rng.normal(size=(6, 3)))
    app = unit(base[rng.integers(0, 6, n)] + rng.normal(0, 0.4, (n, 3)))
    nor = unit(rng.normal(size=(n, 3)))
    z = np.zeros(n)
    from mjxgrasp.types import Grasps

    return Grasps(pair_i=z.astype(int), pair_j=z.astype(int), ega=np.ones(n, int), position=pos,
                  rpy=np.zeros((n, 3)), delta=z, approach=app, normal=nor,
                  valid=np.ones(n, bool))


def _near64(g, i, j, dist, angle):
    """float64 scalar reference of `ranking.pose_near` for the pair (i, j)."""
    p, n, a = (np.asarray(x, np.float64) for x in (g.position, g.approach, g.normal))
    c = np.cos(np.radians(angle))
    return (np.sqrt(((p[i] - p[j]) ** 2).sum()) < dist and float(n[i] @ n[j]) > c
            and abs(float(a[i] @ a[j])) > c)


@pytest.mark.parametrize("chunk", [ranking._NMS_CHUNK, 7])
def test_nms_against_a_brute_force_reference(chunk, monkeypatch):
    monkeypatch.setattr(ranking, "_NMS_CHUNK", chunk)
    g = _random_poses(600, seed=3)
    order = np.random.default_rng(4).permutation(g.m)
    dist, angle = 0.03, 45.0
    kept = ranking.nms(g, order, dist=dist, angle=angle)
    # reference: greedy in order, a row survives when no kept row is near it
    ref = []
    for r in order:
        if not any(_near64(g, r, q, dist, angle) for q in ref):
            ref.append(int(r))
    np.testing.assert_array_equal(kept, ref)
    assert 20 < kept.size < g.m - 100  # the case suppresses a lot and keeps a lot
    rank = np.empty(g.m, int)
    rank[order] = np.arange(g.m)
    ks = set(kept.tolist())
    for a in kept:  # no two kept ones near each other
        assert not any(_near64(g, a, b, dist, angle) for b in kept if b != a)
    for r in set(range(g.m)) - ks:  # every suppressed one has a better kept one near it
        assert any(_near64(g, r, q, dist, angle) and rank[q] < rank[r] for q in kept)
    # k: the first k of the same walk; prior poses suppress but are never returned
    np.testing.assert_array_equal(ranking.nms(g, order, dist=dist, angle=angle, k=5), ref[:5])
    prior = take(g, [ref[0]])
    with_prior = ranking.nms(g, order, dist=dist, angle=angle, prior=prior)
    assert ref[0] not in with_prior.tolist()
    assert not any(_near64(g, ref[0], q, dist, angle) for q in with_prior)


def test_nms_treats_the_finger_swap_as_the_same_grasp():
    from mjxgrasp.frames import make_grasps

    g = make_grasps([[0, 0, 0.1], [0.01, 0, 0.1], [0.01, 0, 0.1], [0.05, 0, 0.1]],
                    [[0, 0, -1.0]] * 4, [[0, 1.0, 0], [0, -1.0, 0], [1.0, 0, 0], [0, 1.0, 0]],
                    [1, 2, 1, 1], [0.04] * 4)
    # row 1: the same jaw turned 180 deg (and another EGA), suppressed; row 2 turned 90 deg
    # about the approach, kept; row 3 5 cm away, kept
    np.testing.assert_array_equal(ranking.nms(g, np.arange(4)), [0, 2, 3])


def test_diversity_counts_a_hand_computed_case():
    # centres 2 cm apart chain into one cluster (single linkage at 3 cm); 0.10 and 0.20 alone
    x = np.array([0.0, 0.02, 0.04, 0.10, 0.20])
    pos = np.column_stack([x, np.zeros(5), np.full(5, 0.05)])
    assert ranking.position_clusters(pos, 0.03) == 3
    assert ranking.position_clusters(pos, 0.015) == 5
    assert ranking.position_clusters(pos[:0]) == 0
    assert ranking.distinct_objects([0, 0, 2, -1, 2, 5]) == 3
    assert ranking.distinct_objects([-1, -1]) == 0
    # against SciPy's single linkage on random centres (no distance near the cut)
    from scipy.cluster.hierarchy import fcluster, linkage

    p = _random_poses(40, seed=5).position
    z = linkage(p, method="single")
    assert ranking.position_clusters(p, 0.03) == fcluster(z, 0.03, "distance").max()


def test_learned_ranking_cache_of_another_digest_is_verified(tmp_path):
    """An evaluation cache keyed by another primitives digest is kept only when its rows,
    executed again, give the same outcomes; an old cache without object indices is executed
    again for the rows whose object is asked for."""
    import types

    from tests.helpers import grasps_of, hand_cases

    from mjxgrasp import npzfile
    from mjxgrasp.sim.model import build_model

    mod = _experiment()
    Executor = mod["Executor"]
    cases = hand_cases(build_model("cup"))
    pool = types.SimpleNamespace(grasps=grasps_of(cases))
    rows = np.arange(pool.grasps.m)
    path = tmp_path / "cup.eval.npz"
    first = Executor("cup", 0, pool, path, "a")
    code, held, obj = first.outcomes(rows)
    np.testing.assert_array_equal(code, [c[6] for c in cases])
    # the C early exit stops R_fe and the closing failures where they are decided: those lift
    # nothing (only held grasps' objects enter the diversity columns)
    from mjxgrasp.types import R_FC, R_FE, R_FH, R_FL, R_FT

    stopped = np.isin(code, (R_FE, R_FL, R_FT, R_FH, R_FC))
    assert ((obj >= 0) == (np.asarray([c[7] for c in cases]) & ~stopped)).all()
    # another digest, the same scene: verified on re-executed rows and kept
    again = Executor("cup", 0, pool, path, "b")
    again.check()
    d, head = npzfile.read(path, "a cache")
    assert len(again.done) == rows.size and head["digest"] == "b"
    # a cache whose outcomes are not those of the scene is dropped
    d["code"] = (d["code"] + 1) % 3
    npzfile.write(path, d, {**head, "digest": "c"})
    wrong = Executor("cup", 0, pool, path, "d")
    wrong.check()
    assert wrong.done == {}
    # without object indices (an old cache): codes kept, objects executed again on request
    first.save()
    d = {k: v for k, v in np.load(path).items() if k not in ("obj", "header")}
    np.savez(path, digest=np.str_("a"), **d)  # as written before the header
    old = Executor("cup", 0, pool, path, "a")
    assert all(v[2] == mod["UNKNOWN"] for v in old.done.values())
    before = Executor.rerun
    _, _, obj2 = old.outcomes(rows, need_object=True)
    np.testing.assert_array_equal(obj2, obj)
    assert Executor.rerun - before == rows.size
