"""The IVC experiment scripts' own pieces: the seeding summary (intervals, paired differences),
the face test, and the ground-truth tags of a rendered scene (experiments/ivc_*.py)."""

import runpy

import numpy as np
import pytest
from tests.helpers import ROOT

SEEDING = runpy.run_path(str(ROOT / "experiments" / "ivc_seeding.py"))
POINTS = runpy.run_path(str(ROOT / "experiments" / "ivc_grasp_points.py"))


def _rows(rng, scenes=("a", "b"), runs=12):
    out = []
    for s in scenes:
        for r in range(runs):
            for st in SEEDING["STRATEGIES"]:
                g = int(rng.integers(0, 6))
                out.append(dict(scene=s, strategy=st, run=str(r),
                                top2_real_faces=str(rng.choice([0.0, 0.5, 1.0])), grasps=str(g),
                                held=str(int(rng.integers(0, g + 1))),
                                best_held=str(bool(rng.random() < 0.5))))
    return out


def test_summary_means_sds_and_paired_differences_against_numpy():
    rows = _rows(np.random.default_rng(3))
    summ = SEEDING["summary_rows"](rows, ["a", "b"])
    get = {(r["scene"], r["strategy"], r["metric"]): r for r in summ}

    def values(scene, st, metric):
        sub = sorted((r for r in rows if r["strategy"] == st and (scene == "all" or r["scene"] == scene)),
                     key=lambda r: (r["scene"], int(r["run"])))
        if metric == "held":
            return np.array([int(r["held"]) / int(r["grasps"]) if int(r["grasps"]) else 0.0 for r in sub])
        if metric == "best_held":
            return np.array([r["best_held"] == "True" for r in sub], float)
        return np.array([float(r[metric]) for r in sub])

    for scene in ("a", "b", "all"):
        for metric in SEEDING["METRICS"]:
            p = values(scene, "proposed", metric)
            for st in SEEDING["STRATEGIES"]:
                v = values(scene, st, metric)
                r = get[(scene, st, metric)]
                assert r["runs"] == len(v)
                assert r["mean"] == pytest.approx(v.mean(), abs=1e-4)
                assert r["sd"] == pytest.approx(v.std(ddof=1), abs=1e-4)
                assert r["ci_lo"] <= r["mean"] <= r["ci_hi"]
                if st != "proposed":
                    assert r["diff_vs_proposed"] == pytest.approx((p - v).mean(), abs=1e-4)
                    assert r["diff_ci_lo"] <= r["diff_vs_proposed"] <= r["diff_ci_hi"]
    assert SEEDING["parse_scene"]("clutter:3") == ("clutter", 3)
    assert SEEDING["parse_scene"]("tape") == ("tape", 0)


def test_face_test_on_a_synthetic_face():
    """A plane whose inlier hull covers a flat surface is a face; tilted by 20 deg it is not."""
    from types import SimpleNamespace

    g = np.stack(np.meshgrid(np.arange(100, 200), np.arange(100, 200)), -1).reshape(-1, 2)
    surf_world = np.c_[g * 0.001, np.full(len(g), 0.05)]  # a flat top 5 cm up, 1 mm a pixel
    corners = np.array([[110, 110], [190, 110], [190, 190], [110, 190]], float)
    wf = SimpleNamespace(xy=corners)
    inl = np.ones((2, 4), bool)
    tilt = np.array([np.sin(np.radians(20)), 0.0, np.cos(np.radians(20))])
    planes = SimpleNamespace(normal=np.array([[0, 0, 1.0], tilt]), centre=np.array([[0.15, 0.15, 0.05]] * 2),
                             inlier=inl)
    real = SEEDING["real_faces"](planes, wf, [(g.astype(float), surf_world)], 2, 0.005, 0.6)
    assert real == [True, False]


@pytest.mark.slow
def test_scene_tags_are_the_canisters_lid():
    """The ground-truth tags of the rendered canister scene: the lid (from 11.8 cm up)."""
    rendered, tagged, obj_mask, depth = POINTS["scene_tags"]("canister", "canister")
    frame, rig, _, _ = rendered
    assert tagged.any() and not (tagged & ~obj_mask).any()
    v, u = np.nonzero(tagged)
    z = rig.left_to_world(rig.backproject(np.stack([u, v], 1).astype(float),
                                          depth[v, u].astype(float)))[:, 2]
    assert z.min() > 0.115 and z.max() < 0.15
    v, u = np.nonzero(obj_mask & ~tagged)
    z = rig.left_to_world(rig.backproject(np.stack([u, v], 1).astype(float),
                                          depth[v, u].astype(float)))[:, 2]
    assert np.percentile(z, 99) < 0.12  # the body, below the lid
    np.testing.assert_array_equal(obj_mask, frame.seg_left == 0)
