"""Executed-grasp labels of the grasp-point database, label sources, `mjxgrasp ivc-train` and
the grasp-point table script."""

import csv
import math
import runpy

import numpy as np
import pytest

from mjxgrasp.ivc import families, render_views, svm
from mjxgrasp.ivc import labels as ivc_labels
from mjxgrasp.ivc import train as ivc_training
from tests.helpers import ROOT


# The catalog cup (mjxgrasp.scene.objects._cup): 16-gon wall of apothem 4 cm, 4 mm thick, 9.5 cm
# high, handle along +x; upright at the origin.
_RIM = (-0.038, 0.0, 0.095)  # on the rim, opposite the handle
_TABLE = (0.25, 0.0, 0.0)  # table, 20 cm from the cup
_FOOT = (-0.041, 0.0, 0.001)  # where the wall meets the table
_DOWN_CAM = ((0.0, 0.0, 0.7), (1.0, 0.0, 0.0, 0.0))  # looking straight down, image y = world -y


def _cup():
    return next(o for o in families.training_objects(0, 0) if o.name == "cup")


def _hand_view(points, tangents):
    """A PatchDataset of one view of the upright cup with hand-placed patches."""
    k = len(points)
    views = render_views.Views(object_index=np.array([0]), obj_pos=np.zeros((1, 3)),
                    obj_quat=np.array([[1.0, 0, 0, 0]]), cam_pos=np.array([_DOWN_CAM[0]]),
                    cam_quat=np.array([_DOWN_CAM[1]]), n_patches=np.array([k]))
    return render_views.PatchDataset(
        features=np.zeros((k, 180), np.float32), graspable_fraction=np.zeros(k, np.float32),
        object_px=np.zeros(k, np.int32), view=np.zeros(k, np.int32), rc=np.zeros((k, 2), np.int32),
        anchor_xy=np.zeros((k, 2), np.float32), anchor_tangent=np.asarray(tangents, np.float32),
        surface=np.asarray(points, np.float32), views=views, objects=("cup",), held_out=(False,))


def test_outcome_labels_of_a_hand_made_view():
    # image tangent -90 deg is world +y under the downward camera: the rim's tangent at _RIM,
    # so the down pinch closes radially across the 4 mm wall
    tang = [-math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0]
    pts = [_RIM, _TABLE, _FOOT, (np.nan, 0.0, 0.0)]
    ds = _hand_view(pts, tang)
    cfg = ivc_labels.OutcomeConfig(approaches=("down",))
    ol = ivc_labels.outcome_labels(ds, [_cup()], config=cfg)
    np.testing.assert_array_equal(ol.labelled, [True, True, True, False])
    np.testing.assert_array_equal(ol.held, [True, False, False, False])
    assert ol.code[1, 0] == 1 and ol.code[2, 0] == 1  # R_fe: the fingertips meet the table
    assert ol.code[3, 0] == -1 and ol.held_by.shape == (4, 1)
    assert ol.settle_motion[0] < 1e-3  # the kinematically placed cup is at rest


def test_patch_grasps_geometry():
    cam_pos, cam_quat = _DOWN_CAM
    pts = np.array([[0.1, 0.05, 0.02], [0.0, 0.0, 0.1], [np.nan, 0, 0]])
    tang = np.array([0.0, -math.pi / 2, 0.0])
    ray = ivc_labels.patch_grasps(pts, tang, cam_pos, cam_quat, "ray")
    v = pts[0] - cam_pos
    np.testing.assert_allclose(ray.approach[0], v / np.linalg.norm(v), atol=1e-12)
    np.testing.assert_allclose(ray.approach[1], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(ray.normal[1], [0, 1, 0], atol=1e-12)  # along the tangent
    assert abs(ray.normal[0] @ ray.approach[0]) < 1e-12
    assert ray.normal[0][0] > 0.9  # image x is world x
    np.testing.assert_array_equal(ray.valid, [True, True, False])
    np.testing.assert_allclose(ray.position[:2], pts[:2])
    np.testing.assert_array_equal(ray.ega, 1)
    np.testing.assert_allclose(ray.delta, 0.04)
    down = ivc_labels.patch_grasps(pts, tang, cam_pos, cam_quat, "down", ivc_labels.OutcomeConfig(depth=0.01))
    np.testing.assert_allclose(down.approach[:2], [[0, 0, -1]] * 2)
    np.testing.assert_allclose(down.position[0], pts[0] + [0, 0, -0.01])
    np.testing.assert_allclose(down.normal[0], [1, 0, 0], atol=1e-12)
    # a vertical image tangent of a side view is parallel to a downward approach: undefined
    side = ivc_labels.patch_grasps([[0, 0, 0.05]], [math.pi / 2], (0, -0.6, 0.05),
                          (math.sqrt(0.5), math.sqrt(0.5), 0, 0), "down")
    assert not side.valid[0]
    with pytest.raises(ValueError, match="approach"):
        ivc_labels.patch_grasps(pts, tang, cam_pos, cam_quat, "side")
    with pytest.raises(ValueError, match="approaches"):
        ivc_labels.OutcomeConfig(approaches=("down", "down"))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The catalog objects and 8 procedural ones, one view each, with outcome labels on 16 rows per view,
    kept in files for the command and the script."""
    d = tmp_path_factory.mktemp("ivct")
    cfg = ivc_labels.OutcomeConfig(per_view=16)
    ds, ol, _ = ivc_training.training_set(0, n_procedural=8, views_per_object=1, outcomes=cfg,
                               dataset_path=d / "ds.npz", outcomes_path=d / "ol.npz",
                               log=BUILD_LOG.append)
    return d, ds, ol, cfg


BUILD_LOG = []  # the fixture's progress lines


def test_progress_lines_count_against_the_totals(built):
    """Each object's line says which of how many (`ivc-train` passes them to stderr): the
    dataset's objects 1..N in order, then the outcome labels' training objects."""
    import re

    _, ds, _, _ = built
    lines = [line for line in BUILD_LOG if line.startswith("object ")]  # (and the summaries)
    parsed = [(re.match(r"object (\d+)/(\d+) (.+?): ", line), line) for line in lines]
    assert lines and all(m for m, _ in parsed), BUILD_LOG
    views = [(int(m[1]), int(m[2]), m[3]) for m, line in parsed if " grasps, " not in line]
    labels = [(int(m[1]), int(m[2])) for m, line in parsed if " grasps, " in line]
    n = len(ds.objects)
    assert views == [(k + 1, n, name) for k, name in enumerate(ds.objects)]
    n_train = len(families.training_objects(0, 8))
    assert labels and all(t == n_train for _, t in labels) and labels == sorted(labels)


def test_outcome_labels_are_seeded(built):
    _, ds, ol, cfg = built
    again = ivc_labels.outcome_labels(ds, families.training_objects(0, 8), seed=0, config=cfg)
    for f in ("held", "held_by", "labelled", "code", "lifted"):
        np.testing.assert_array_equal(getattr(again, f), getattr(ol, f))
    per_view = np.bincount(ds.view[ol.labelled], minlength=len(ds.views.object_index))
    assert np.all(per_view <= 16) and per_view.sum() > 60
    other = ivc_labels.outcome_labels(ds, families.training_objects(0, 8), seed=1, config=cfg)
    assert not np.array_equal(other.labelled, ol.labelled)
    assert ol.held.any() and not ol.held[ol.labelled].all()
    np.testing.assert_array_equal(ol.held, ol.held_by.any(axis=1))
    with pytest.raises(ValueError, match="differ"):
        ivc_labels.outcome_labels(ds, families.training_objects(0, 8)[:3], config=cfg)


def test_label_sources_and_agreement(built):
    _, ds, ol, _ = built
    tags = ivc_labels.tag_labels(ds)
    lab, rows = ivc_labels.combine_labels("tags", tags, ol)
    assert rows.all() and np.array_equal(lab, tags)
    both, r2 = ivc_labels.combine_labels("both", tags, ol)
    either, r3 = ivc_labels.combine_labels("either", tags, ol)
    np.testing.assert_array_equal(r2, ol.labelled)
    np.testing.assert_array_equal(both[r2], tags[r2] & ol.held[r2])
    np.testing.assert_array_equal(either[r3], tags[r3] | ol.held[r3])
    assert not both[~r2].any()
    with pytest.raises(ValueError, match="needs outcome labels"):
        ivc_labels.combine_labels("outcomes", tags, None)
    with pytest.raises(ValueError, match="unknown label source"):
        ivc_labels.combine_labels("votes", tags, ol)
    a = ivc_labels.agreement([1, 1, 0, 0], [1, 0, 0, 0])
    assert a["agree"] == 0.75 and (a["n_tt"], a["n_tf"], a["n_ft"], a["n_ff"]) == (1, 1, 0, 2)
    assert a["kappa"] == pytest.approx(0.5)  # po 0.75, pe 0.5
    assert ivc_labels.agreement([1, 0], [1, 0])["kappa"] == pytest.approx(1.0)


def test_outcome_file_is_checked(built, tmp_path):
    d, ds, ol, cfg = built
    back = ivc_labels.load_outcomes(d / "ol.npz", ds, cfg, 0)
    np.testing.assert_array_equal(back.code, ol.code)
    with pytest.raises(ValueError, match="per_view|config"):
        ivc_labels.load_outcomes(d / "ol.npz", ds, ivc_labels.OutcomeConfig(per_view=5), 0)
    with pytest.raises(ValueError, match="seed"):
        ivc_labels.load_outcomes(d / "ol.npz", ds, cfg, 3)
    with pytest.raises(ValueError, match="n_procedural"):
        ivc_training.training_set(0, n_procedural=4, views_per_object=1, dataset_path=d / "ds.npz")


def _cli(*argv):
    from mjxgrasp.cli import main

    return main(["ivc-train", *argv])


@pytest.mark.parametrize("argv, message", [
    (["--views", "0"], "--views must be >= 1"),
    (["--objects", "-1"], "--objects must be >= 0"),
    (["--C", "-1"], "--C must be"),
    (["--C", "nan"], "--C must be"),
    (["--kernel", "linear", "--components", "64"], "for --kernel rff"),
    (["--gamma", "0"], "--gamma must be"),
    (["--labels", "tags", "--outcomes-file", "o.npz"], "--outcomes-file is for"),
    (["--out", "model.txt"], "file type"),
    ([], "exists; pass --force"),  # the shipped model, by default
])
def test_command_bad_input(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = svm.DEFAULT_MODEL_PATH.stat().st_mtime_ns
    assert _cli(*argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert svm.DEFAULT_MODEL_PATH.stat().st_mtime_ns == before
    assert list(tmp_path.iterdir()) == []  # nothing was built or written


def test_command_trains_and_refuses_to_overwrite(built, capsys):
    d, _, _, _ = built
    out = d / "m.npz"
    args = ["--objects", "8", "--views", "1", "--per-view", "16", "--labels", "either",
            "--kernel", "linear", "--dataset", str(d / "ds.npz"),
            "--outcomes-file", str(d / "ol.npz"), "--out", str(out)]
    assert _cli(*args) == 0
    lines = capsys.readouterr().out.strip().split("\n")
    rows = list(csv.DictReader(lines))
    assert [r["scored_against"] for r in rows] == ["either", "tags", "outcomes"]
    assert all(0 <= float(r["f1"]) <= 1 for r in rows)
    model = svm.load_grasp_model(out)
    assert model.meta["labels"] == "either" and model.svm.config.kernel == "linear"
    assert model.meta["report"]["held_out"]["f1"] == pytest.approx(float(rows[0]["f1"]), abs=1e-4)
    assert _cli(*args) == 2 and "--force" in capsys.readouterr().err
    # the library's recipe of the shipped model, with the same settings, gives the same model
    lib, _ = ivc_training.make_default_model(d / "lib.npz", n_procedural=8, views_per_object=1,
                                  labels="either", outcomes=ivc_labels.OutcomeConfig(per_view=16),
                                  svm=svm.make_linear_svm(C=0.1), dataset_path=d / "ds.npz",
                                  outcomes_path=d / "ol.npz")
    np.testing.assert_array_equal(np.asarray(lib.svm.w), np.asarray(model.svm.w))
    assert svm.load_grasp_model(d / "lib.npz").meta["labels"] == "either"


def test_grasp_points_script(built, tmp_path):
    d, _, _, _ = built
    out = tmp_path / "gp.csv"
    main = runpy.run_path(str(ROOT / "experiments" / "ivc_grasp_points.py"))["main"]
    assert main(["--objects", "8", "--views", "1", "--per-view", "16", "--kernels", "linear",
                 "--dataset", str(d / "ds.npz"), "--outcomes-file", str(d / "ol.npz"),
                 "--scene-runs", "0", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [(r["labels"], r["rows"]) for r in rows] == [
        ("tags", "all"), ("tags", "outcome"), ("outcomes", "outcome"), ("both", "outcome"),
        ("either", "outcome")]
    for r in rows:
        for k in ("precision", "recall", "f1", "positives"):
            assert 0 <= float(r[k]) <= 1
    assert int(rows[0]["n_rows"]) > int(rows[1]["n_rows"]) == int(rows[2]["n_rows"])
    # a model trained on a label source, scored against that source, is its own f1
    assert float(rows[2]["f1_vs_outcomes"]) == pytest.approx(float(rows[2]["f1"]), abs=1e-4)
    agree = list(csv.DictReader((tmp_path / "label_agreement.csv").open()))
    assert agree[-1]["family"] == "all" and int(agree[-1]["n"]) == int(rows[1]["n_rows"])
    assert (tmp_path / "gp.meta.json").exists()


@pytest.mark.slow
def test_grasp_points_script_scene_runs(tmp_path):
    main = runpy.run_path(str(ROOT / "experiments" / "ivc_grasp_points.py"))["scene_rows"]
    rows = main({"shipped": svm.load_default_model()}, ["tape"], 2)
    r, = rows
    assert (r["scene"], r["model"], r["runs"]) == ("tape", "shipped", 2)
    assert 0 < r["grasps"] <= 10 and r["seeds"] > 0
    assert 0 <= r["held"] <= r["r_g"] <= 1 and 0 <= r["best_held"] <= 1
