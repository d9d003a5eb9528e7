"""ivc.attention: the table plane from the stereo pair and the fixation, against the simulator's
ground truth (the table is z = 0 in the scenes' world; the renderer's depth and segmentation).

Nothing here gives the pipeline an object pose: the frames are rendered, noised as the pipeline
does (2 grey levels), and the ground truth is used only to judge the result.
"""

import math

import mujoco
import numpy as np
import pytest
from tests.helpers import textured_table

from mjxgrasp.ivc import attention as att
from mjxgrasp.pipelines import ivc as pipeline
from mjxgrasp.ivc.segment import check_fixation, segment
from mjxgrasp.scene.catalogue import build_scene
from mjxgrasp.vision.render import StereoRenderer

IVC_SCENES = ("puncher", "tape", "canister", "magnifier_clutter")
UP = (0.0, 0.0, 1.0)  # the scenes' world: z up, table at z = 0
# measured (seed 0, noise of run 0): the table 1.0-1.5 mm above z = 0 on these scenes, 1.0-3.2
# mm on clutter seeds 1-8
MAX_TABLE_ERR = 0.005  # m


def _frame(spec, run_seed=0):
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, 640, 480, multisamples=4) as r:
        frame, rig = r.render(data), r.rig(data)
    return pipeline.noisy_frame(frame, 2.0, 0, run_seed), rig




def _decal(spec, xy, half=(0.06, 0.045), rgba=(0.05, 0.05, 0.3, 1.0)):
    """A flat, strongly coloured patch lying on the table (0.5 mm thick, visual only): a shadow
    or a printed mat, salient by colour but not standing above the table."""
    g = spec.worldbody.add_geom()
    g.name = "decal"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = [half[0], half[1], 0.00025]
    g.pos = [xy[0], xy[1], 0.00025]
    g.rgba = list(rgba)
    g.contype = g.conaffinity = 0
    return spec


def _table_height(seg, rig):
    """Height of the fitted table at the world origin along z (its plane in the world)."""
    n, d = pipeline.table_in_world(seg, rig)[:3], pipeline.table_in_world(seg, rig)[3]
    return -d / n[2]


def _object_points(frame, rig, mask):
    """World points (rendered depth) of the mask's pixels that show an object."""
    v, u = np.nonzero(mask & (frame.seg_left >= 0))
    xy = np.stack([u, v], 1).astype(np.float64)
    return rig.left_to_world(rig.backproject(xy, frame.depth_left[v, u].astype(np.float64)))


@pytest.fixture(scope="module")
def frames():
    return {name: _frame(build_scene(name)) for name in IVC_SCENES}


def test_lowest_supported_height_against_the_truth():
    rng = np.random.default_rng(0)
    table = rng.normal(0.012, 0.001, 60)  # contact lines (table at 12 mm)
    tops = rng.normal(0.062, 0.001, 300)  # a lid with many more edges
    sides = rng.uniform(0.015, 0.06, 200)
    wrong = rng.uniform(-0.5, -0.05, 8)  # mismatches below the table
    h = rng.permutation(np.r_[table, tops, sides, wrong, np.nan])
    est = att.lowest_supported_height(h, 0.004, 10, 0.05)
    assert abs(est - 0.012) < 0.001
    # too little support anywhere: no table
    assert math.isnan(att.lowest_supported_height(rng.uniform(0, 1, 50), 0.004, 10, 0.05))
    assert math.isnan(att.lowest_supported_height(np.zeros(0), 0.004, 10, 0.05))


@pytest.mark.parametrize("name", IVC_SCENES)
def test_the_table_is_measured_and_the_fixation_is_on_an_object(frames, name):
    frame, rig = frames[name]
    seg = segment(frame.left, frame.right, rig, up=UP)
    assert np.all(np.isfinite(seg.plane)) and seg.plane[3] > 0
    assert abs(_table_height(seg, rig)) < MAX_TABLE_ERR
    assert bool(seg.attended)
    x, y = np.round(seg.fixation).astype(int)
    obj = frame.seg_left[y, x]
    assert obj >= 0, "the fixation is on the table"
    assert np.mean(frame.seg_left[seg.mask] >= 0) > 0.98  # the region shows objects
    target = frame.seg_left == obj
    assert (seg.mask & target).sum() / (seg.mask | target).sum() > 0.95
    z = _object_points(frame, rig, seg.mask)[:, 2]
    assert np.median(z) > 0.01  # its 3D points stand above the table
    # the regions that stand above the table are exactly the objects' (rendered) ones
    for k in range(1, int(seg.regions.max()) + 1):
        shows = np.mean(frame.seg_left[seg.regions == k] >= 0)
        assert bool(seg.region_stands[k - 1]) == (shows > 0.5), (k, shows)


def test_a_flat_salient_patch_on_a_textured_table_never_stands_above_it():
    spec = _decal(textured_table(build_scene("tape")), (-0.16, 0.02))
    frame, rig = _frame(spec)
    seg = segment(frame.left, frame.right, rig, up=UP)
    assert abs(_table_height(seg, rig)) < MAX_TABLE_ERR
    x, y = np.round(seg.fixation).astype(int)
    assert frame.seg_left[y, x] == 0  # the tape, not the patch
    tape = frame.seg_left == 0
    assert (seg.mask & tape).sum() / (seg.mask | tape).sum() > 0.9
    # the patch is a region of its own (colour), more salient than the tape, and it is the
    # height cue that rules it out: it does not stand above the table
    flat = [k for k in range(1, int(seg.regions.max()) + 1)
            if np.mean(frame.seg_left[seg.regions == k] >= 0) < 0.05]
    assert len(flat) == 1 and not seg.region_stands[flat[0] - 1]
    import cv2

    lab = cv2.cvtColor(frame.left, cv2.COLOR_RGB2LAB)
    ring = np.ones(lab.shape[:2], bool)
    ring[12:-12, 12:-12] = False
    s = att.region_saliency(lab, seg.regions, [int(seg.fixated), flat[0]],
                            lab[ring].astype(float).mean(0), lab.shape[0] * lab.shape[1])
    assert s[1, 0] > s[0, 0]


def test_a_users_fixation_replaces_the_attention(frames):
    frame, rig = frames["magnifier_clutter"]
    for k in range(len(frame.object_names)):
        ys, xs = np.nonzero(frame.seg_left == k)
        i = len(xs) // 2
        seg = segment(frame.left, frame.right, rig, fixation=(xs[i], ys[i]), up=UP)
        assert not bool(seg.attended)
        target = frame.seg_left == k
        assert (seg.mask & target).sum() / (seg.mask | target).sum() > 0.9, frame.object_names[k]


def test_fixation_errors_name_the_flag_in_plain_numbers():
    with pytest.raises(ValueError) as e:
        check_fixation(np.array([5000.0, 5000.0]), (640, 480), "--fixation")
    assert str(e.value) == "--fixation 5000 5000: outside the 640x480 left image"
    with pytest.raises(ValueError, match="finite pixel"):
        check_fixation((np.nan, 3), (640, 480))
    np.testing.assert_array_equal(check_fixation((639, 0), (640, 480)), [639.0, 0.0])
    with pytest.raises(ValueError, match="AttentionParams.min_height"):
        att.AttentionParams(min_height=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("scene", (*IVC_SCENES, "clutter"))
def test_the_table_plane_is_never_among_the_returned_planes(scene):
    """The whole pipeline on rendered scenes: no returned plane coincides with the true table
    z = 0 (planes.py step 9's definitions); on the clutter scene, where a search without the
    support plane finds the table, the rejection is what keeps it out."""
    from mjxgrasp.ivc import planes as planes_mod

    seed = 3 if scene == "clutter" else 0
    res, ex = pipeline.ivc_scene(scene, seed=seed)
    cfg = pipeline.IvcParams().planes
    pl, wf = res.planes, res.wireframe
    assert pl.q >= 1
    cos = math.cos(math.radians(cfg.support_angle_deg))
    on_table = np.abs(wf.points[:, 2]) <= cfg.support_dist
    for q in range(pl.q):
        parallel = abs(pl.normal[q, 2]) >= cos and abs(pl.centre[q, 2]) <= cfg.support_dist
        made_of = (pl.inlier[q] & on_table).sum() >= cfg.support_frac * pl.n_inliers[q]
        assert not (parallel or made_of), (scene, q, pl.normal[q], pl.centre[q])
    if scene == "clutter":
        # the same search without the support plane, seeded at the table points too, returns
        # the table on this scene's contact lines (measured: 2 such planes; none forms on
        # the single objects' few contact points); with it, none (same seeds)
        seeds = on_table | res.is_local_max
        for support, want in ((None, True), (pipeline.table_in_world(res.segmentation, ex["rig"]), False)):
            pl = planes_mod.find_planes(wf.points, wf.contour, res.point_prob, seeds,
                                        np.random.default_rng(0), cfg=cfg, support=support)
            found = any(abs(pl.normal[q, 2]) >= cos and abs(pl.centre[q, 2]) <= cfg.support_dist
                        or (pl.inlier[q] & on_table).sum() >= cfg.support_frac * pl.n_inliers[q]
                        for q in range(pl.q))
            assert found == want
