"""The novel objects (`examples/novel/make_objects.py`) and their report
(`experiments/novel_objects.py`)."""

import importlib.util
import runpy

import numpy as np
import pytest
from tests.helpers import ROOT

NOVEL = ROOT / "examples" / "novel"


@pytest.fixture(scope="module")
def gen():
    spec = importlib.util.spec_from_file_location("make_objects", NOVEL / "make_objects.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def objs(gen):
    return gen.objects(0)


def test_same_seed_same_mesh_bytes(gen, objs):
    again = gen.objects(0)
    other = gen.objects(1)
    for name, (_, mesh, _) in objs.items():
        assert gen.obj_text(mesh) == gen.obj_text(again[name][1]), name
    # the seed draws the blobs, and only them
    for name, (kind, mesh, _) in objs.items():
        same = gen.obj_text(mesh) == gen.obj_text(other[name][1])
        assert same == (kind != "blob"), name


def test_committed_meshes_are_the_generators(gen, objs):
    files = sorted(p.stem for p in (NOVEL / "meshes").glob("*.obj"))
    assert files == sorted(objs)
    for name, (_, mesh, _) in objs.items():
        assert (NOVEL / "meshes" / f"{name}.obj").read_text() == gen.obj_text(mesh), name
    total = sum(p.stat().st_size for p in NOVEL.rglob("*") if p.is_file())
    assert total < 1 << 20


def test_meshes_are_closed_and_of_unseen_kinds(gen, objs):
    import trimesh

    from mjxgrasp.scene.objects import CATALOG

    assert {k for k, _, _ in objs.values()} == set(gen.KINDS)
    for name, (kind, mesh, _) in objs.items():
        back = trimesh.load(NOVEL / "meshes" / f"{name}.obj", force="mesh")
        for m in (mesh, back):
            assert m.is_watertight and m.is_winding_consistent and m.volume > 0, name
        assert back.volume == pytest.approx(mesh.volume, rel=1e-6)
        assert kind not in CATALOG and name not in CATALOG
        assert not any(kind in c or c in name for c in CATALOG), name
        # graspable by the 10 cm jaw in some direction, at most 20 cm long
        assert sorted(mesh.extents)[0] < 0.10 and max(mesh.extents) <= 0.20, name
    # a mug's handle leaves a gap: far less volume than its convex hull
    mug = objs["mug_tall"][1]
    assert mug.volume < 0.4 * mug.convex_hull.volume


def test_prism_and_torus_against_closed_forms(gen):
    # an L of legs 10 x 2.5 and 6 x 2.5 (area 0.10*0.025 + 0.035*0.025), 1.8 cm thick
    poly = [(0, 0), (0.10, 0), (0.10, 0.025), (0.025, 0.025), (0.025, 0.06), (0, 0.06)]
    p = gen.prism(poly, 0.018)
    area = 0.10 * 0.025 + 0.035 * 0.025
    assert p.volume == pytest.approx(area * 0.018, rel=1e-9)
    assert len(gen.triangulate(poly)) == len(poly) - 2
    # a faceted torus: its volume converges to 2 pi^2 R r^2 from below
    t = gen.torus(0.04, 0.012, 96, 48)
    assert t.is_watertight and t.volume == pytest.approx(2 * np.pi ** 2 * 0.04 * 0.012 ** 2,
                                                         rel=5e-3)
    assert t.volume < 2 * np.pi ** 2 * 0.04 * 0.012 ** 2


def test_scene_files_hold_only_novel_objects(gen, objs):
    from mjxgrasp.scene import scenefile
    from mjxgrasp.scene.objects import CATALOG

    files = sorted(NOVEL.glob("*.yaml"))
    assert len(files) == len(objs) + gen.CLUTTER_SCENES
    for f in files:
        names = [k.info.kind for k, _ in scenefile.load(str(f)).objects]
        assert names and set(names) <= set(objs) and not set(names) & set(CATALOG), f.name
        if f.stem.startswith("clutter"):
            assert 3 <= len(names) <= 5
        else:
            assert names == [f.stem]


def _report():
    return runpy.run_path(str(ROOT / "experiments" / "novel_objects.py"))


def test_report_summary_intervals_and_first_held(tmp_path):
    from mjxgrasp.stats import wilson

    mod = _report()
    assert mod["first_held"](np.array([False, False, True, True]), True) == 3
    assert mod["first_held"](np.array([False, False, True, True]), False) == pytest.approx(5 / 3)
    assert mod["first_held"](np.zeros(4, bool), True) == 5
    rows = []
    for scene, kind, near in (("mug_a", "mug", "cup"), ("bowl_a", "bowl", ""),
                              ("blob_a", "blob", ""), ("clutter_0", "clutter", "cup")):
        for seed in range(3):
            held = {"mug_a": 4, "bowl_a": 1, "blob_a": 2, "clutter_0": 3}[scene]
            rows.append(dict(scene=scene, kind=kind, near_training=near, seed=seed,
                             method="learned", k=5, tested=5, held=held, successes=held + 1,
                             objects_aimed=1, positions=2))
    s = {(r["group"], r["method"], r["k"]): r for r in mod["summarise"](rows)}
    one = s[("mug_a", "learned", 5)]
    assert (one["held"], one["tested"], one["interval"]) == (12, 15, "wilson")
    assert (one["held_lo"], one["held_hi"]) == pytest.approx(wilson(12, 15), abs=1e-4)
    far = s[("single_far", "learned", 5)]
    assert far["scenes"] == 2 and far["held"] == 9 and far["tested"] == 30
    assert far["held_lo"] == pytest.approx(0.2) and far["held_hi"] == pytest.approx(0.4)
    single = s[("single", "learned", 5)]
    assert single["scenes"] == 3 and single["held_rate"] == pytest.approx(21 / 45, abs=1e-4)
    assert single["held_lo"] <= single["held_rate"] <= single["held_hi"]
    assert s[("clutter", "learned", 5)]["held"] == 9 and ("kind:mug", "learned", 5) in s
    summary = mod["summarise"](rows)
    mod["plot"](summary, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 0


def test_report_counts_held_objects():
    mod = _report()
    held = np.array([True, True, False, True, True])
    obj = np.array([2, 0, 1, 2, -1])
    assert mod["held_objects"](held, obj, ["mug", "bowl", "blob"]) == "mug:1 blob:2"
    rows = [dict(scene="s", kind="clutter", near_training="", seed=sd, method="learned", k=5,
                 tested=5, held=3, successes=3, objects_aimed=1, positions=1,
                 held_objects=h) for sd, h in enumerate(["mug:1 blob:2", "blob:1"])]
    s = {(r["group"], r["method"], r["k"]): r for r in mod["summarise"](rows)}
    assert s[("clutter", "learned", 5)]["held_objects"] == "blob:3 mug:1"


def test_report_refuses_missing_scene_files(tmp_path):
    mod = _report()
    with pytest.raises(ValueError, match="no such file"):
        mod["scene_files"]([str(tmp_path / "none.yaml")])
