"""Figure-ground segmentation (mjxgrasp.ivc.segment) against the renderer's segmentation."""

import numpy as np
import pytest
from tests.helpers import textured_table

from mjxgrasp.ivc.segment import Segmentation, SegmentParams, _sweep, fit_plane, segment

IVC_SCENES = ("puncher", "tape", "canister", "magnifier_clutter")
# measured IoU (MSAA 4, 640x480): puncher 0.993, tape 0.991, canister 0.992, magnifier 0.989
MIN_IOU = 0.97
# with a textured table (the plane cue on): puncher 0.976, tape 0.966, canister 0.952, magnifier 0.982
MIN_IOU_TEXTURED = 0.93


def _render(name: str, textured: bool = False):
    """(frame, rig, fixation) of an IVC scene; the fixation is the first object's body origin
    projected into the left image: a user's pick (`--fixation`), here taken from the ground
    truth (the pipeline's own fixation is the attention's: tests/ivc/test_ivc_attention.py)."""
    import mujoco

    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.vision.render import StereoRenderer

    spec = build_scene(name)
    if textured:
        textured_table(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, 640, 480, multisamples=4) as r:
        frame, rig = r.render(data), r.rig(data)
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obj_" + frame.object_names[0])
    fix = rig.project(rig.world_to_left(data.xpos[bid][None]))[0]
    return frame, rig, fix


@pytest.fixture(scope="module")
def frames():
    return {name: _render(name) for name in IVC_SCENES}


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


@pytest.mark.parametrize("name", IVC_SCENES)
def test_iou_with_rendered_segmentation(frames, name):
    frame, rig, fix = frames[name]
    seg = segment(frame.left, frame.right, rig, fixation=fix)
    assert isinstance(seg, Segmentation)
    assert seg.mask.shape == (480, 640) and seg.mask.dtype == bool
    assert _iou(seg.mask, frame.seg_left == 0) >= MIN_IOU
    # the right band holds the object's right-image pixels
    rgt = frame.seg_right == 0
    assert (seg.right_mask & rgt).sum() >= 0.99 * rgt.sum()
    assert not np.any(np.isfinite(seg.plane))  # untextured table, up unknown: colour cue only
    assert not bool(seg.attended) and seg.region_stands.all()  # no plane: colour alone


def test_textured_table_uses_the_plane():
    frame, rig, fix = _render("magnifier_clutter", textured=True)
    seg = segment(frame.left, frame.right, rig, fixation=fix)
    o = rig.world_to_left(np.zeros((1, 3)))[0]
    n_true = rig.world_to_left(np.array([[0.0, 0.0, 1.0]]))[0] - o  # table normal, camera side
    assert np.degrees(np.arccos(np.clip(seg.plane[:3] @ n_true, -1, 1))) < 1.0
    assert abs(seg.plane[3] - (-(n_true @ o))) < 0.003  # m
    assert seg.plane_inliers > 10_000
    assert _iou(seg.mask, frame.seg_left == 0) >= MIN_IOU_TEXTURED
    # colour alone merges texture into the foreground here (IoU 0.2); the plane cue removes it
    assert _iou(seg.colour_foreground, frame.seg_left == 0) < 0.5
    again = segment(frame.left, frame.right, rig, fixation=fix)
    np.testing.assert_array_equal(again.plane, seg.plane)
    np.testing.assert_array_equal(again.mask, seg.mask)


def test_without_a_fixation_the_attention_picks_the_object(frames):
    frame, rig, _ = frames["tape"]  # no table plane (up unknown): the most salient colour region
    seg = segment(frame.left, frame.right, rig)
    assert bool(seg.attended) and seg.mask[round(seg.fixation[1]), round(seg.fixation[0])]
    assert _iou(seg.mask, frame.seg_left == 0) >= MIN_IOU


def test_fixation_picks_the_object_in_clutter(frames):
    frame, rig, _ = frames["magnifier_clutter"]
    for k in range(len(frame.object_names)):
        ys, xs = np.nonzero(frame.seg_left == k)
        i = len(xs) // 2
        seg = segment(frame.left, frame.right, rig, fixation=(xs[i], ys[i]))
        assert _iou(seg.mask, frame.seg_left == k) >= 0.9, frame.object_names[k]


def test_errors(frames):
    frame, rig, _ = frames["puncher"]
    blank = np.full_like(frame.left, 120)
    with pytest.raises(ValueError, match="no object above the table plane"):
        segment(blank, blank, rig)
    with pytest.raises(ValueError, match="RGB image"):
        segment(frame.left[..., 0], frame.right, rig)
    with pytest.raises(ValueError, match="calibration is for"):
        segment(frame.left[:100], frame.right[:100], rig)
    with pytest.raises(ValueError, match="outside"):
        segment(frame.left, frame.right, rig, fixation=(700, 10))
    with pytest.raises(ValueError, match="min_depth"):
        SegmentParams(min_depth=2.0, max_depth=1.0)
    with pytest.raises(ValueError, match="colour_bins"):
        SegmentParams(colour_bins=30)


def test_sweep_and_plane_fit():
    m = np.zeros((3, 20), bool)
    m[1, 12] = True
    out = _sweep(m, 3.0, 5.0)  # right x = 12 - d, d in [3, 5]
    assert np.flatnonzero(out[1]).tolist() == [7, 8, 9]
    assert not out[0].any() and not out[2].any()
    rng = np.random.default_rng(0)
    X = np.c_[rng.uniform(-1, 1, (500, 2)), np.zeros(500)]
    X[:100, 2] = rng.uniform(0.1, 1, 100)  # 20 % outliers above z = 0
    pl, inl = fit_plane(X, 1e-3, 100, np.random.default_rng(1), 1000)
    assert abs(abs(pl[2]) - 1) < 1e-9 and abs(pl[3]) < 1e-9
    assert inl[100:].all() and not inl[:100].any()
