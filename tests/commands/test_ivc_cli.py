"""`mjxgrasp ivc`: the second paper end to end through the command line, and its bad input.

The end-to-end run executes the best planes' grasps in MuJoCo C on a rendered scene; the bad
input cases are a user's own pair (synthetic images with a known calibration) that has no
object, no stereo match, or a grasp-point model file that does not load: each a clear one-line
error with exit status 2 and no output left behind.
"""

import csv
import re

import numpy as np
import pytest
from tests.helpers import cli_fails

from mjxgrasp import cli
from mjxgrasp.rig import StereoRig

W, H = 320, 240


def _rig(tmp_path):
    K = np.array([[300.0, 0, (W - 1) / 2], [0, 300.0, (H - 1) / 2], [0, 0, 1]])
    rig = StereoRig(K, np.zeros(5), K, np.zeros(5), np.eye(3), [-0.1, 0, 0], (W, H))
    path = tmp_path / "calib.yaml"
    rig.to_yaml(path)
    return path


def _pair(tmp_path, name, left, right):
    import cv2

    paths = []
    for side, img in (("L", left), ("R", right)):
        p = tmp_path / f"{name}_{side}.png"
        cv2.imwrite(str(p), img[..., ::-1])
        paths.append(p)
    return paths


def _table():
    return np.full((H, W, 3), (150, 110, 80), np.uint8)




def test_own_pair_with_no_object(tmp_path, capsys):
    calib = _rig(tmp_path)
    left, right = _pair(tmp_path, "empty", _table(), _table())
    out = tmp_path / "out_empty"
    cli_fails(capsys, ["ivc", "--left", left, "--right", right, "--calib", calib, "--out", out],
           "segmentation found no object")
    assert not out.exists()


def test_own_pair_with_no_contour_where_the_object_can_be(tmp_path, capsys):
    calib = _rig(tmp_path)
    left, right = _table(), _table()
    left[90:150, 120:200] = (30, 60, 200)  # a box in the left image ...
    right[10:50, 40:90] = (200, 200, 40)  # ... nothing on its rows in the right one
    lp, rp = _pair(tmp_path, "norows", left, right)
    out = tmp_path / "out_norows"
    cli_fails(capsys, ["ivc", "--left", lp, "--right", rp, "--calib", calib, "--out", out],
           "right image", "no contours")
    assert not out.exists()


def _no_match_pair(tmp_path):
    """(left, right) image files of a pair no contour of which matches: a box in the left
    image, a small disc in the right one (the box's sides, cut at its corners, are open
    contours that a larger disc's arcs partly match: 20 points at r = 28)."""
    import cv2

    left, right = _table(), _table()
    left[90:150, 120:200] = (30, 60, 200)
    cv2.circle(right, (150, 120), 16, (30, 60, 200), -1)
    return _pair(tmp_path, "nomatch", left, right)


def test_own_pair_with_no_stereo_match(tmp_path, capsys):
    calib = _rig(tmp_path)
    lp, rp = _no_match_pair(tmp_path)
    out = tmp_path / "out_nomatch"
    cli_fails(capsys, ["ivc", "--left", lp, "--right", rp, "--calib", calib, "--out", out],
           "no contour matches")
    assert not out.exists()


def test_a_model_file_that_does_not_load(tmp_path, capsys):
    calib = _rig(tmp_path)
    left, right = _pair(tmp_path, "m", _table(), _table())
    bad = tmp_path / "model.npz"
    bad.write_bytes(b"not a model")
    cli_fails(capsys, ["ivc", "--left", left, "--right", right, "--calib", calib, "--model", bad,
                    "--out", tmp_path / "out_model"], "model.npz")


def test_source_arguments(tmp_path, capsys):
    cli_fails(capsys, ["ivc", "--out", tmp_path / "o"], "--scene")
    cli_fails(capsys, ["ivc", "--scene", "nope", "--out", tmp_path / "o"], "unknown scene")
    cli_fails(capsys, ["ivc", "--scene", "tape", "--left", "x.png", "--out", tmp_path / "o"],
           "not both")


def test_fixation_outside_the_image(tmp_path, capsys):
    calib = _rig(tmp_path)
    left, right = _pair(tmp_path, "f", _table(), _table())
    err = cli_fails(capsys, ["ivc", "--scene", "tape", "--fixation", "5000", "5000",
                             "--out", tmp_path / "o1"])
    assert err.strip().endswith("--fixation 5000 5000: outside the 640x480 left image"), err
    err = cli_fails(capsys, ["ivc", "--left", left, "--right", right, "--calib", calib,
                             "--fixation", "320", "-1", "--out", tmp_path / "o2"])
    assert err.strip().endswith(f"--fixation 320 -1: outside the {W}x{H} left image"), err
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()


@pytest.mark.slow
def test_scene_end_to_end_executes_the_best_planes(tmp_path, capsys):
    """Exit status 0; the outcomes written are those of executing the written grasps again,
    independently, in MuJoCo C; the status lines name them."""
    from mjxgrasp import execute, io
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import CODE_NAMES

    out = tmp_path / "magnifier"
    rc = cli.main(["ivc", "--scene", "magnifier_clutter", "--backend", "c", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    planes = list(csv.DictReader(open(out / "planes.csv")))
    outcomes = list(csv.DictReader(open(out / "outcomes.csv")))
    support = [float(r["support"]) for r in planes]
    assert len(planes) >= 2 and support == sorted(support, reverse=True)
    assert [int(r["rank"]) for r in planes] == list(range(len(planes)))
    ranks = [int(r["rank"]) for r in outcomes]
    assert 1 <= len(outcomes) <= 5 and ranks == sorted(set(ranks))  # best reachable planes first
    grasps = io.load_grasps_csv(out / "grasps.csv")
    assert grasps.m == len(outcomes)
    again = execute.evaluate(execute.make_runner(build_model("magnifier_clutter"), "c"), grasps)
    assert [r["code"] for r in outcomes] == [CODE_NAMES.get(int(c), "not_run") for c in again.code]
    assert [r["held"] == "True" for r in outcomes] == [bool(h) for h in again.held]
    lines = err.strip().splitlines()
    assert lines[0] == "rendering magnifier_clutter and running the second paper's stages ..."
    assert lines[1] == "grasps: " + ", ".join(f"plane #{r['rank']} {r['code']}" for r in outcomes)
    stages = ", ".join(rf"{s} \d+ ms" for s in ("segment", "contours", "wireframe",
                                                 "grasp_points", "planes", "grasps"))
    assert re.fullmatch(rf"\d+ wireframe points, {len(planes)} planes \({stages}\)", lines[2])
    assert lines[3] == (f"wrote {out / 'planes.csv'}, {out / 'grasps.csv'}, {out / 'fig4.png'}, "
                        f"{out / 'outcomes.csv'}")
    import matplotlib.image as mpimg

    assert mpimg.imread(out / "fig4.png").shape[1] > 1000
