"""The dataset generator (`mjxgrasp.pipelines.dataset`, experiments/build_dataset.py): a
CI-sized build (two scenes of convex kinds, two sampled pairs a scene) writes files that
`load_grasps_npz` reads back with the grasps the primitives generate and the outcomes the
physics gives, a card whose counts are the files', and a resumed build skips finished scenes
and remakes the same files."""

import json
import runpy

import numpy as np
import pytest

from mjxgrasp.errors import InputError
from mjxgrasp.pipelines import dataset as D
from mjxgrasp.scene import procedural
from tests.helpers import ROOT

CFG = D.Config(n_objects=4, clutter_fraction=0.5, seed=0, kinds=("superquadric", "flat"),
               pairs=2, grouped=False)  # scene_00000: 3 objects in clutter, scene_00001: 1


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The build interrupted after one scene, then resumed: (folder, results, first file's
    bytes and mtime before the resume)."""
    out = tmp_path_factory.mktemp("ds")
    first = D.build(out, CFG, limit=1)
    names = sorted(p.name for p in (out / "grasps").iterdir())
    assert first["built"] == 1 and names == ["scene_00000.npz"]
    assert first["card"]["complete"] is False and first["card"]["counts"]["scenes_done"] == 1
    f0 = out / "grasps" / "scene_00000.npz"
    before = (f0.read_bytes(), f0.stat().st_mtime_ns)
    second = D.build(out, CFG)
    return out, first, second, before


def test_plan_is_seeded_and_covers_the_objects():
    for cfg in (CFG, D.Config(n_objects=23, clutter_fraction=0.3, seed=5)):
        a, b = D.plan(cfg), D.plan(cfg)
        assert a == b
        objs = [i for s in a for i in s.objects]
        assert objs == list(range(cfg.n_objects))
        assert all(s.clutter == (len(s.objects) > 1) for s in a)
    scenes = D.plan(D.Config(n_objects=23, clutter_fraction=0.3, seed=5))
    shards = [[s for s in scenes if s.index % 3 == i] for i in range(3)]
    assert sorted(s.index for sh in shards for s in sh) == list(range(len(scenes)))


def test_resume_skips_finished_scenes(built):
    out, first, second, before = built
    assert second["skipped"] == 1 and second["built"] == 1 and second["failed"] == 0
    f0 = out / "grasps" / "scene_00000.npz"
    assert (f0.read_bytes(), f0.stat().st_mtime_ns) == before  # untouched
    again = D.build(out, CFG)
    assert again["built"] == 0 and again["skipped"] == 2
    runs = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))]
    assert sorted(r["scenes_built"] for r in runs) == [1, 1]


def test_files_read_back_with_their_grasps_and_outcomes(built):
    """Each file: export's layout (`load_grasps_npz`), the grasps `select_hypotheses` makes from
    the file's own primitives, and outcomes the physics repeats."""
    from mjxgrasp import execute
    from mjxgrasp.io import make_primitives
    from mjxgrasp.report.grasp_dataset import load_grasps_npz, to_grasps
    from mjxgrasp.sim.model import build_model

    out = built[0]
    for name, n_obj in (("scene_00000", 3), ("scene_00001", 1)):
        path = out / "grasps" / f"{name}.npz"
        ds = load_grasps_npz(path)
        d = D.read_scene(path)
        assert ds.scene == name and len(ds.object_names) == n_obj
        assert ds.m == 16 and ds.executed.all()  # two pairs, 8 EGAs each
        assert list(d["object/kinds"]) == [n.split("_", 1)[1] for n in ds.object_names]
        assert set(d["object/splits"]) <= set(procedural.SPLITS)
        assert d["images/left"].shape == (480, 640, 3) and d["images/left"].dtype == np.uint8
        assert d["grasps/cues"].shape == (16, 8)
        assert d["grasps/cues"][:, 0].all()  # 'none' selects every pair
        prims = make_primitives(**{k[len("primitives/"):]: d[k] for k in d
                                   if k.startswith("primitives/")})
        g, member, total = D.select_hypotheses(prims, CFG, int(d["scene/index"]))
        assert total == int(d["build/pairs_all"]) and np.array_equal(member, d["grasps/cues"])
        back = to_grasps(ds)
        assert np.array_equal(back.ega, g.ega) and np.array_equal(back.pair_i, g.pair_i)
        np.testing.assert_allclose(back.position, g.position, atol=1e-6)
        np.testing.assert_allclose(back.approach, g.approach, atol=1e-6)
        # the physics again, on the scene file the dataset holds
        sim = build_model(str(out / str(d["scene/file"])))
        o = execute.execute_unique(execute.make_runner(sim, "c", nthread=1), {"a": g})["a"]
        assert np.array_equal(np.where(ds.executed, ds.code, -1), np.asarray(o.code))
        assert np.array_equal(ds.held, np.asarray(o.held, bool))


def test_card_counts_are_the_files(built):
    out = built[0]
    card = json.loads((out / "card.json").read_text())
    assert card["complete"] and card["counts"]["scenes_done"] == 2
    files = [D.read_scene(p) for p in sorted((out / "grasps").glob("*.npz"))]
    tot = card["counts"]
    assert tot["objects"] == sum(len(d["object/names"]) == len(d["object/kinds"]) and
                                 len(d["object/names"]) for d in files) == 4
    assert tot["grasps"] == sum(len(d["grasps/executed"]) for d in files)
    assert tot["executed"] == sum(int(d["grasps/executed"].sum()) for d in files)
    assert tot["held"] == sum(int(d["grasps/object_in_gripper"].sum()) for d in files)
    assert tot["lifted"] == sum(int(d["grasps/qualities/mujoco/lifted"].sum()) for d in files)
    assert tot["clutter_scenes"] == 1 and tot["single_scenes"] == 1
    for kind, row in card["per_kind"].items():
        n = sum(int((d["object/kinds"] == kind).sum()) for d in files)
        held = sum(int(d["grasps/object_in_gripper"][d["object/kinds"][d["grasps/object"]]
                                                     == kind].sum()) for d in files)
        assert (row["objects"], row["held"]) == (n, held), kind
        assert row["split"] == D.splits_of(CFG)[kind]
    assert sum(r["objects"] for r in card["per_split"].values()) == 4
    assert card["engine"]["names"] == ["c"] and card["git"]["commit"]
    assert set(card["kinds"]) == set(CFG.kinds)
    text = (out / "README.md").read_text()
    assert "| superquadric |" in text and f"objects: {tot['objects']} in 2 scenes" in text


def test_a_scene_rebuilt_is_the_same_file(built):
    out = built[0]
    path = out / "grasps" / "scene_00001.npz"
    old = D.read_scene(path)
    path.unlink()
    res = D.build(out, CFG)
    assert res["built"] == 1 and res["skipped"] == 1
    new = D.read_scene(path)
    assert sorted(old) == sorted(new)
    for k in old:
        if k != "build/seconds":
            nan = old[k].dtype.kind == "f"
            assert np.array_equal(old[k], new[k], equal_nan=nan), k


def test_another_configuration_is_refused(built):
    import dataclasses

    with pytest.raises(InputError, match="another configuration \\(pairs differ\\)"):
        D.build(built[0], dataclasses.replace(CFG, pairs=3))


@pytest.mark.parametrize("argv, message", [
    (["--objects", "0"], "error: --objects must be at least 1, got 0"),
    (["--objects", "2", "--kinds", "blob,teapot"], "error: --kinds: unknown object kind "
                                                   "'teapot'; the kinds are superquadric"),
    (["--objects", "2", "--clutter-fraction", "1.5"], "error: --clutter-fraction must be in"),
    (["--objects", "2", "--shard", "3/2"], "error: --shard i/n needs 0 <= i < n"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, message):
    mod = runpy.run_path(str(ROOT / "experiments" / "build_dataset.py"))
    assert mod["main"](argv + ["--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1, err
    assert not (tmp_path / "d").exists()


def test_ctrl_c_mid_scene_leaves_the_finished_ones(tmp_path, monkeypatch):
    """A KeyboardInterrupt in the middle of the second scene: the first scene's file stays,
    nothing half-written is left, and the next build does the second one only."""
    real = D.select_hypotheses
    calls = []

    def interrupted(prims, cfg, index, geometry=None):
        calls.append(index)
        if index == 1:
            raise KeyboardInterrupt
        return real(prims, cfg, index, geometry)

    monkeypatch.setattr(D, "select_hypotheses", interrupted)
    with pytest.raises(KeyboardInterrupt):
        D.build(tmp_path, CFG)
    assert sorted(p.name for p in (tmp_path / "grasps").iterdir()) == ["scene_00000.npz"]
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]
    monkeypatch.setattr(D, "select_hypotheses", real)
    res = D.build(tmp_path, CFG)
    assert (res["built"], res["skipped"]) == (1, 1) and res["card"]["complete"]


def test_hypotheses_are_ergs_own():
    """All pairs: exactly the ungrouped set `erg.cues.generate(prims, 'none')`; a sample: the
    drawn pairs plus every pair of the grouped combinations; `grasps/cues` marks the pairs each
    combination selects."""
    import dataclasses

    from mjxgrasp.erg import cues
    from mjxgrasp.vision import synthetic

    prims = synthetic.scene("cup")
    g, member, total = D.select_hypotheses(prims, dataclasses.replace(CFG, pairs=None), 0)
    none = cues.generate(prims, "none")
    assert total == prims.n * (prims.n - 1) // 2 and g.m == none.m == 8 * total
    assert np.array_equal(g.pair_i, none.pair_i) and np.array_equal(g.ega, none.ega)
    np.testing.assert_allclose(g.position, none.position, atol=1e-6)
    sample, smember, _ = D.select_hypotheses(prims, dataclasses.replace(CFG, pairs=5,
                                                                        grouped=True), 3)
    def pairs(h):  # a hypothesis' pair, unordered (an EGA may take its pair either way)
        return list(zip(np.minimum(h.pair_i, h.pair_j).tolist(),
                        np.maximum(h.pair_i, h.pair_j).tolist()))

    have = set(pairs(sample))
    for c, name in enumerate(cues.CUES):
        sel = cues.select(prims, name)
        want = set(zip(sel.pair_i.tolist(), sel.pair_j.tolist()))
        mine = {p for p, m in zip(pairs(g), member[:, c]) if m}
        assert mine == want, name
        if name.startswith("gr"):
            assert want <= have, name
    assert len(have) >= 5 and smember[:, 0].all()
