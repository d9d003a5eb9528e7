"""The main job (`mjxgrasp run`) and the first-paper orchestration (`mjxgrasp.pipelines.erg`).

Oracles: the Table II count of `none` is 8 C(N, 2) of the primitives it saved; the outcomes of
the deduplicated execution equal a direct, independent execution of each cue set's grasps;
per-pair successes recomputed here by brute force from the outcome rows.
"""

import csv
import math

import numpy as np
import pytest

from mjxgrasp import cli, execute, io
from mjxgrasp.pipelines import erg as pipeline
from mjxgrasp.erg import cues as hypotheses
from mjxgrasp.frames import make_grasps
from mjxgrasp.sim.model import build_model


@pytest.fixture(scope="module")
def cup_prims():
    from mjxgrasp.vision.extract import scene_primitives

    prims, _ = scene_primitives("cup")
    return prims


def test_dedup_execution_equals_direct_execution(cup_prims):
    cues = ("gr+pl", "gr+pl+col")
    sets = {c: hypotheses.generate(cup_prims, c) for c in cues}
    runner = execute.make_runner(build_model("cup"), "c", nthread=2)
    shared = execute.execute_unique(runner, sets)
    for c in cues:
        direct = execute.evaluate(runner, sets[c])
        np.testing.assert_array_equal(shared[c].code, direct.code)
        np.testing.assert_array_equal(shared[c].held, direct.held)


def test_success_by_pair_brute_force():
    g = make_grasps(pair_i=[0, 1, 0, 2, 3, 2], pair_j=[1, 0, 1, 3, 2, 3], ega=[1, 1, 2, 1, 1, 2],
                    position=np.zeros((6, 3)), rpy=np.zeros((6, 3)), delta=np.zeros(6),
                    approach=np.tile([0, 0, -1.0], (6, 1)), normal=np.tile([0, 1.0, 0], (6, 1)),
                    valid=np.ones(6, bool))
    assert pipeline.success_by_pair(g, np.array([0, 1, 0, 0, 0, 0], bool)) == (1, 2)
    assert pipeline.success_by_pair(g, np.zeros(6, bool)) == (0, 2)


def test_run_command_writes_consistent_tables(tmp_path, capsys):
    rc = cli.main(["run", "--scene", "cup", "--backend", "c", "--cues", "gr,gr+pl+col",
                   "--out-dir", str(tmp_path)])
    assert rc == 0
    assert "Table I" in capsys.readouterr().out
    n = io.load_primitives(tmp_path / "primitives.npz").n
    t2 = {r["cues"]: r for r in csv.DictReader(open(tmp_path / "table2.csv"))}
    assert set(t2) == set(hypotheses.CUES)
    assert int(t2["none"]["hypotheses"]) == 8 * math.comb(n, 2)
    t1 = {r["cues"]: r for r in csv.DictReader(open(tmp_path / "table1.csv"))}
    rows = list(csv.DictReader(open(tmp_path / "outcomes.csv")))
    for cues in ("gr", "gr+pl+col"):
        r = t1[cues]
        assert int(r["hypotheses"]) == int(t2[cues]["hypotheses"]) == 8 * int(t2[cues]["pairs"])
        mine = [o for o in rows if o["cues"] == cues]
        assert len(mine) == int(r["hypotheses"])
        assert int(r["success_rg"]) == sum(o["code"] == "R_g" for o in mine)
        hit = {}
        for o in mine:
            key = tuple(sorted((int(o["pair_i"]), int(o["pair_j"]))))
            hit[key] = hit.get(key, False) or o["code"] == "R_g"
        assert int(r["pairs"]) == len(hit) and int(r["pairs_success_rg"]) == sum(hit.values())
        codes = sum(int(v) for k, v in r.items() if k.startswith("n_"))
        assert codes == int(r["executed"])


def test_run_rejects_unknown_scene_and_cues(tmp_path, capsys):
    assert cli.main(["run", "--scene", "nope", "--out-dir", str(tmp_path)]) == 2
    assert "unknown scene" in capsys.readouterr().err
    assert cli.main(["run", "--scene", "cup", "--cues", "gr+xx", "--out-dir", str(tmp_path)]) == 2
    assert "unknown cues" in capsys.readouterr().err


@pytest.mark.parametrize("k,n", [(0, 10), (7, 10), (10, 10), (33, 434), (1, 1)])
def test_wilson_interval_matches_scipy(k, n):
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(pipeline.wilson(k, n), (ci.low, ci.high), atol=1e-6)


def test_paper_reference_follows_spec_counting():
    """The paper's Table I 'tested' is its Table II grouped count / 8 (docs/readings.md sec. 4) and its
    'no gr' count is 8 C(N, 2) of its primitive counts (plate 108, cup 208, ...)."""
    ref = pipeline.paper_reference()
    for (scene, cues), r in ref.items():
        if cues.startswith("gr"):
            assert r["tested"] * 8 == r["hypotheses"] and r["success"] <= r["tested"]
    for scene, n in (("plate", 108), ("cup", 208), ("cup_knife", 260), ("box_cup_bottle", 482)):
        assert ref[(scene, "none")]["hypotheses"] == 8 * math.comb(n, 2)


def test_run_full_executes_every_hypothesis_of_all_eight(tmp_path, capsys, monkeypatch):
    """`mjxgrasp run --full` on a small primitive set (the vision stage replaced): all 8 cue
    combinations, executed == hypotheses == Table II in each, and the archive written."""
    import mjxgrasp.vision.extract as extract
    from tests.helpers import random_primitives

    prims = random_primitives(np.random.default_rng(3), 14, extent=0.06, k=2,
                              viewpoint=(0.0, -0.5, 0.6))
    prims = type(prims)(**{**prims.__dict__, "position": prims.position + [0, 0, 0.07]})
    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (prims, {}))
    assert cli.main(["run", "--scene", "cup", "--backend", "c", "--full",
                     "--out-dir", str(tmp_path)]) == 0
    t1 = {r["cues"]: r for r in csv.DictReader(open(tmp_path / "table1.csv"))}
    assert set(t1) == set(hypotheses.CUES)
    assert int(t1["none"]["executed"]) == int(t1["none"]["hypotheses"]) == 8 * math.comb(14, 2)
    for r in t1.values():
        assert int(r["executed"]) == int(r["hypotheses"])
    full = pipeline.load_full(tmp_path / "cup.s0.npz")
    assert full["code"].shape == (8 * math.comb(14, 2),) and not list(tmp_path.glob("*.partial"))
    # primitives_for: the archive's primitives (no vision call), else the vision stage's
    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (None, {}))
    got, archive = pipeline.primitives_for("cup", 0, tmp_path)
    np.testing.assert_allclose(np.asarray(got.position), np.asarray(prims.position), atol=1e-6)
    assert archive is not None and pipeline.primitives_for("cup", 1, tmp_path) == (None, None)
    run = pipeline.run_from_full(tmp_path / "cup.s0.npz")
    again = {r["cues"]: r for r in pipeline.table1_rows(run)}
    for c, r in t1.items():
        assert str(again[c]["success_rg"]) == r["success_rg"]

