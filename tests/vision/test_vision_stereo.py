"""Stereo matching and reconstruction: DLT against cv2.triangulatePoints (oracle), exact 3D
positions and directions of synthetic 3D segments seen by a non-trivial rig, rejection of edges
along the epipolar lines and of ambiguous matches."""

import cv2
import numpy as np

from mjxgrasp.types import Primitives2D
from mjxgrasp.vision.extract import assemble
from mjxgrasp.rig import StereoRig
from mjxgrasp.vision.stereo import StereoParams, match, reconstruct, triangulate


def _rig():
    K1 = np.array([[620.0, 0, 322.0], [0, 615.0, 238.0], [0, 0, 1]])
    K2 = np.array([[610.0, 0, 315.0], [0, 612.0, 242.0], [0, 0, 1]])
    R = cv2.Rodrigues(np.array([0.01, -0.03, 0.005]))[0]
    T = np.array([-0.11, 0.003, 0.002])
    Twl = np.eye(4)
    Twl[:3, :3] = cv2.Rodrigues(np.array([2.2, 0.1, -0.2]))[0]
    Twl[:3, 3] = [0.1, -0.5, 0.6]
    return StereoRig(K1, np.zeros(5), K2, np.zeros(5), R, T, (640, 480), Twl)


def test_triangulation_matches_cv2_oracle():
    rng = np.random.default_rng(0)
    rig = _rig()
    X = np.c_[rng.uniform(-0.3, 0.3, 200), rng.uniform(-0.2, 0.2, 200), rng.uniform(0.4, 3.0, 200)]
    x1 = rig.project(X, "left") + rng.normal(scale=0.5, size=(200, 2))  # noisy: a real least-squares problem
    x2 = rig.project(X, "right") + rng.normal(scale=0.5, size=(200, 2))
    ours = triangulate(rig.P1, rig.P2, x1, x2)
    h = cv2.triangulatePoints(rig.P1, rig.P2, x1.T.copy(), x2.T.copy())
    theirs = (h[:3] / h[3]).T
    np.testing.assert_allclose(ours, theirs, rtol=1e-7, atol=1e-9)
    exact = triangulate(rig.P1, rig.P2, rig.project(X, "left"), rig.project(X, "right"))
    np.testing.assert_allclose(exact, X, atol=1e-9)


def _segment_prims(segs, rig, camera, offset, spacing=5.0):
    """2D primitives sampled along the projections of 3D segments (left-camera frame).

    offset: fraction of a step by which the samples are shifted (0 left, 0.5 right), so that
    left and right samples are different points of the segment."""
    xy, th, ph, col, cid, truth = [], [], [], [], [], []
    for k, (a, b, colour) in enumerate(segs):
        pa, pb = rig.project(np.array([a, b]), camera)
        n = int(np.linalg.norm(pb - pa) / spacing)
        t = (np.arange(n) + 0.5 + offset) / (n + 1)
        X = a + t[:, None] * (b - a)
        p = rig.project(X, camera)
        e = rig.project(X + 1e-4 * (b - a), camera) - p  # image direction of a -> b
        ang = np.arctan2(e[:, 1], e[:, 0])
        theta = np.mod(ang, np.pi)
        flip = np.cos(ang - theta) < 0  # theta points against a -> b: sides swap
        c = np.array([colour, colour * 0.5 + 0.25, 1.0 - colour])
        xy.append(p)
        th.append(theta)
        ph.append(np.where(flip, -np.pi / 2, np.pi / 2))
        col.append(np.where(flip[:, None, None], c[::-1], c))
        cid.append(np.full(n, k))
        truth.append(X)
    n = sum(len(x) for x in xy)
    idx = np.arange(n)
    cid = np.concatenate(cid)
    nb = np.full((n, 2), -1)
    same = cid[1:] == cid[:-1]
    nb[1:, 0] = np.where(same, idx[:-1], -1)
    nb[:-1, 1] = np.where(same, idx[1:], -1)
    prims = Primitives2D(xy=np.concatenate(xy), theta=np.concatenate(th), phase=np.concatenate(ph),
                         color=np.concatenate(col), flow=np.zeros((n, 2)), neighbors=nb, contour_id=cid)
    return prims, np.concatenate(truth)


SEGS = [  # (start, end, colour) in the left camera frame, metres
    (np.array([-0.15, -0.10, 0.8]), np.array([-0.12, 0.12, 0.9]), np.array([0.9, 0.1, 0.1])),
    (np.array([0.05, -0.12, 0.7]), np.array([0.15, 0.10, 0.75]), np.array([0.1, 0.8, 0.1])),
    (np.array([-0.05, 0.05, 1.2]), np.array([0.08, -0.10, 1.0]), np.array([0.1, 0.2, 0.9])),
    (np.array([0.20, -0.05, 0.6]), np.array([0.22, 0.05, 0.5]), np.array([0.8, 0.8, 0.1])),
]


def test_reconstruction_of_synthetic_segments_is_exact():
    rig = _rig()
    left, truth = _segment_prims(SEGS, rig, "left", 0.0)
    right, _ = _segment_prims(SEGS, rig, "right", 0.5)
    m = match(left, right, rig)
    assert m.m >= 0.9 * len(left.xy)
    pos, dirs = reconstruct(m, rig)
    np.testing.assert_allclose(pos, truth[m.left], atol=1e-6)
    seg_dir = np.array([(b - a) / np.linalg.norm(b - a) for a, b, _ in SEGS])[left.contour_id[m.left]]
    assert np.min(np.abs(np.sum(dirs * seg_dir, axis=1))) > 1 - 1e-9
    # Primitives3D in the world frame of the rig, neighbours remapped to the 3D set
    p3 = assemble(left, m, rig)
    np.testing.assert_allclose(p3.position, rig.left_to_world(truth[m.left]), atol=1e-6)
    np.testing.assert_allclose(p3.viewpoint, rig.T_world_left[:3, 3])
    np.testing.assert_allclose(p3.xy, left.xy[m.left])
    nb = p3.neighbors
    ok = nb >= 0
    assert ok.mean() > 0.8
    rows = np.nonzero(ok)[0]
    assert np.all(np.abs(m.left[nb[ok]] - m.left[rows]) == 1)  # still the adjacent 2D primitive


def test_edges_along_epipolar_lines_are_rejected():
    rig = _rig()
    horizontal = [(np.array([-0.2, 0.0, 0.8]), np.array([0.2, 0.005, 0.8]), np.array([0.9, 0.1, 0.1]))]
    left, _ = _segment_prims(SEGS[:1] + horizontal, rig, "left", 0.0)
    right, _ = _segment_prims(SEGS[:1] + horizontal, rig, "right", 0.5)
    m = match(left, right, rig)
    assert np.all(left.contour_id[m.left] == 0)
    assert m.rejected["near_epipolar"] == int(np.sum(left.contour_id == 1))


def test_ambiguous_matches_are_rejected():
    """Two identical vertical segments 3 cm apart at the same depth: every left primitive has
    two equally good candidates (disparity apart by more than distinct_px)."""
    rig = _rig()
    c = np.array([0.3, 0.6, 0.9])
    twins = [(np.array([x, -0.1, 0.8]), np.array([x, 0.1, 0.8]), c) for x in (0.0, 0.03)]
    left, _ = _segment_prims(twins, rig, "left", 0.0)
    right, _ = _segment_prims(twins, rig, "right", 0.5)
    loose = StereoParams(min_depth=0.3, max_depth=3.0)
    m = match(left, right, rig, loose)
    assert m.m <= 0.1 * len(left.xy)
    assert m.rejected["ambiguous"] >= 0.8 * len(left.xy)
    # with a colour cue that tells them apart, they match again
    told = [(a, b, col) for (a, b, _), col in zip(twins, (np.array([0.9, 0.1, 0.1]), np.array([0.1, 0.1, 0.9])))]
    left, truth = _segment_prims(told, rig, "left", 0.0)
    right, _ = _segment_prims(told, rig, "right", 0.5)
    m = match(left, right, rig, loose)
    assert m.m >= 0.8 * len(left.xy)
    np.testing.assert_allclose(reconstruct(m, rig)[0], truth[m.left], atol=1e-6)


def test_depth_range_limits_matches():
    rig = _rig()
    left, _ = _segment_prims(SEGS, rig, "left", 0.0)
    right, _ = _segment_prims(SEGS, rig, "right", 0.5)
    m = match(left, right, rig, StereoParams(min_depth=0.95, max_depth=5.0))
    z = reconstruct(m, rig)[0][:, 2]
    assert m.m > 0 and z.min() >= 0.94  # only the far segment (0.9-1.2 m) parts remain


def test_isolated_matches_need_contour_support():
    """A segment so short that it gives a single left primitive has no neighbour to agree
    with: dropped by the continuity check, kept without it."""
    rig = _rig()
    short = [(np.array([0.0, 0.0, 0.8]), np.array([0.0, 0.012, 0.8]), np.array([0.2, 0.9, 0.9]))]
    segs = SEGS + short
    left, truth = _segment_prims(segs, rig, "left", 0.0)
    right, _ = _segment_prims(segs, rig, "right", 0.5)
    lone = np.flatnonzero(left.contour_id == len(SEGS))
    assert len(lone) == 1
    m = match(left, right, rig)
    assert lone[0] not in m.left and m.rejected["unsupported"] >= 1
    m0 = match(left, right, rig, StereoParams(support=False))
    assert lone[0] in m0.left and m0.rejected["unsupported"] == 0
    assert set(m.left) <= set(m0.left)
