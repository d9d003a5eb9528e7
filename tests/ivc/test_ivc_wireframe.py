"""DTW stereo contour matching (mjxgrasp.ivc.wireframe): synthetic shifts and a rendered scene."""

import dataclasses

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjxgrasp.ivc.contours import Contours, extract_contours
from mjxgrasp.ivc.dtw import dtw_cyclic
from mjxgrasp.ivc.segment import segment
from mjxgrasp.ivc.wireframe import (
    Wireframe,
    WireframeParams,
    _bucket,
    _candidates,
    _rows,
    contour_features,
    match_contours,
    match_pairs,
    pair_cost,
)
from mjxgrasp.vision.extract import reference_points
from mjxgrasp.rig import StereoRig

F, BASE, W, H = 300.0, 0.1, 320, 240  # px, m, image size of the synthetic rig


def _rig():
    K = np.array([[F, 0, (W - 1) / 2], [0, F, (H - 1) / 2], [0, 0, 1]])
    return StereoRig(K, np.zeros(5), K, np.zeros(5), np.eye(3), np.array([-BASE, 0, 0]), (W, H))


def _scene(shift: int):
    """A grey image with an ellipse, a rotated square and a triangle, and its copy moved left
    by `shift` px (a fronto-parallel scene at depth F * BASE / shift)."""
    img = np.full((H, W), 60, np.uint8)
    cv2.ellipse(img, (110, 80), (40, 25), 20, 0, 360, 200, -1)
    box = cv2.boxPoints(((200, 150), (60, 50), 30)).astype(np.int32)
    cv2.fillPoly(img, [box], 150)
    cv2.fillPoly(img, [np.array([[60, 200], [120, 170], [140, 225]], np.int32)], 230)
    right = np.roll(img, -shift, axis=1)
    right[:, -shift:] = 60
    return np.dstack([img] * 3), np.dstack([right] * 3)


def test_shifted_images_give_the_disparity():
    d = 40
    left, right = _scene(d)
    rig = _rig()
    cl, cr = extract_contours(left), extract_contours(right)
    wf = match_contours(cl, cr, rig)
    assert isinstance(wf, Wireframe) and wf.n > 100
    assert np.all(wf.contour_match >= 0)  # every contour found its copy
    for a in range(cl.n):  # ... the right one: same shape, moved by d
        ca = cl.xy[a, : cl.length[a]].mean(0)
        b = wf.contour_match[a]
        cb = cr.xy[b, : cr.length[b]].mean(0)
        np.testing.assert_allclose(ca - cb, [d, 0], atol=1.0)
    np.testing.assert_allclose(wf.disparity, d, atol=0.3)
    np.testing.assert_allclose(wf.points[:, 2], F * BASE / d, rtol=0.01)  # world = left camera
    np.testing.assert_allclose(wf.xy_right, wf.xy - [d, 0], atol=0.3)
    assert np.all(wf.cost < WireframeParams().align_cost)
    assert wf.contour_points.sum() == wf.n


def test_shifted_copy_of_the_contour_bundle():
    d = 25.0
    left, _ = _scene(10)
    cl = extract_contours(left)
    valid = cl.valid[..., None]
    cr = dataclasses.replace(cl, xy=np.where(valid, cl.xy - np.float32([d, 0]), 0).astype(np.float32))
    wf = match_contours(cl, cr, _rig())
    np.testing.assert_array_equal(wf.contour_match, np.arange(cl.n))
    np.testing.assert_allclose(wf.disparity, d, atol=1e-3)
    # points on near-horizontal stretches are left out (the epipolar cost cannot place them)
    t = np.asarray(contour_features(cl, _rig(), "left").tangent)[wf.contour, wf.sample]
    assert np.all(np.abs(np.sin(t)) >= np.sin(np.deg2rad(WireframeParams().min_epipolar_deg)) - 1e-6)


def test_batched_matcher_equals_a_per_pair_loop():
    left, right = _scene(40)
    rig = _rig()
    p = WireframeParams()
    fl = contour_features(extract_contours(left), rig, "left")
    fr = contour_features(extract_contours(right), rig, "right")
    dr = np.array([F * BASE / p.max_depth, F * BASE / p.min_depth], np.float32)
    pairs = _candidates(fl, fr, dr, p)  # the pairs match_contours aligns (same jit shapes)
    assert 0 < len(pairs) < fl.u.shape[0] * fr.u.shape[0]  # the prefilter drops some
    closed = np.asarray(fr.closed)
    for cyc in (False, True):
        sel = pairs[closed[pairs[:, 1]] == cyc]
        m = jax.device_get(match_pairs(fl, fr, jnp.asarray(_bucket(sel)), jnp.asarray(dr), p, True, cyc))
        for k, (a, b) in enumerate(sel):
            fa, fb = _rows(fl, a), _rows(fr, b)
            c = pair_cost(fa, fb, dr, p, True)
            r = dtw_cyclic(c, fa.mask, fb.mask, fb.closed)
            n = int(fa.mask.sum())
            assert float(m.score[k]) == pytest.approx(float(r.normalized), rel=1e-6, abs=1e-6)
            np.testing.assert_array_equal(m.partner[k], np.asarray(r.partner))
            pc = np.asarray(c)[np.arange(n), np.asarray(r.partner)[:n]]
            np.testing.assert_allclose(m.point_cost[k, :n], pc, rtol=1e-6, atol=1e-6)


def test_rendered_tape_against_depth():
    import mujoco

    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.vision.render import StereoRenderer

    model = build_scene("tape").compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, 640, 480, multisamples=4) as r:
        frame, rig = r.render(data), r.rig(data)
    seg = segment(frame.left, frame.right, rig)
    cl = extract_contours(frame.left, seg.mask)
    cr = extract_contours(frame.right, seg.right_mask)
    wf = match_contours(cl, cr, rig, disparity_range=seg.disparity_range)
    ref = reference_points(rig, frame.depth_left, wf.xy)  # left ray at the rendered depth
    err = np.linalg.norm(rig.world_to_left(wf.points) - ref, axis=1)
    # measured: 455 points on 11 of 12 contours, median 1.1 mm, 6.4 % beyond 1 cm (false matches
    # among the roll's close parallel edges, as in the paper)
    assert wf.n >= 300 and np.sum(wf.contour_match >= 0) >= 8
    assert np.median(err) < 0.003
    assert np.mean(err > 0.01) < 0.15
    assert np.all(np.isfinite(wf.points))
    assert np.all(wf.points[:, 2] > -0.01)  # nothing under the table (world z up, table z = 0)


def test_errors():
    left, right = _scene(40)
    rig = _rig()
    cl, cr = extract_contours(left), extract_contours(right)
    far = dataclasses.replace(cr, xy=np.where(cr.valid[..., None], cr.xy + np.float32([0, 500]), 0).astype(np.float32))
    with pytest.raises(ValueError, match="no contour matches"):
        match_contours(cl, far, rig)  # nothing on common rows
    with pytest.raises(ValueError, match="no contour matches"):
        match_contours(cl, cr, rig, disparity_range=(5.0, 20.0))  # the true disparity (40) excluded
    with pytest.raises(ValueError, match="disparity_range"):
        match_contours(cl, cr, rig, disparity_range=(30.0, 20.0))
    with pytest.raises(ValueError, match="sum to 1"):
        WireframeParams(w_epipolar=0.9)
    with pytest.raises(ValueError, match="min_depth"):
        WireframeParams(min_depth=0.0)
    assert isinstance(cl, Contours)
