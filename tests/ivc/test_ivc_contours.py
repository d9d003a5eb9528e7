"""Contours (mjxgrasp.ivc.contours) on synthetic images whose answer is known."""

import cv2
import numpy as np
import pytest

from mjxgrasp.ivc.contours import (
    ContourParams,
    Contours,
    contours_from_edges,
    extract_contours,
    link_edges,
    thin,
)


def _filled(shape_fn, value=200, bg=40, size=(240, 320)):
    img = np.full(size, bg, np.uint8)
    shape_fn(img, value)
    return np.dstack([img] * 3)


def _edges(draw, size=(120, 160)):
    """A 1-px edge map drawn by `draw(img)` and zero gradients (orientation untouched)."""
    img = np.zeros(size, np.uint8)
    draw(img)
    z = np.zeros(size, np.float32)
    return img > 0, z, z + 1.0  # gradient +y everywhere


UNCUT = ContourParams(corner_deg=180.0)  # the chains as linked, corners not cut


def test_rectangle_is_one_closed_contour_when_corners_are_not_cut():
    img = _filled(lambda im, v: cv2.rectangle(im, (60, 50), (179, 129), v, -1))  # 120 x 80 px
    c = extract_contours(img, params=UNCUT)
    assert isinstance(c, Contours) and c.n == 1
    assert bool(c.closed[0])
    assert abs(c.arc_length[0] - 2 * (120 + 80)) < 0.02 * 400  # corners cut by the smoothing
    m = int(c.length[0])
    assert c.xy.shape == (1, c.xy.shape[1], 2) and c.xy.shape[1] % 32 == 0 and c.xy.shape[1] >= m
    assert abs(m - c.arc_length[0] / 2.0) <= 1  # one sample every 2 px
    np.testing.assert_array_equal(c.xy[0, m:], 0)  # padding
    x, y = c.xy[0, :m].T
    assert 58 <= x.min() <= 61 and 178 <= x.max() <= 181 and 48 <= y.min() <= 51 and 128 <= y.max() <= 131
    # a straight edge has ~zero curvature, the four corners carry the turning: total 2 pi
    assert abs(abs(np.sum(c.curvature[0, :m]) * 2.0) - 2 * np.pi) < 0.1


def test_a_rectangle_is_cut_at_its_corners_into_its_four_sides():
    img = _filled(lambda im, v: cv2.rectangle(im, (60, 50), (179, 129), v, -1))  # 120 x 80 px
    c = extract_contours(img)
    assert c.n == 4 and not c.closed.any()
    w = ContourParams().corner_window_px
    lengths = sorted(float(a) for a in c.arc_length)
    # each side less the stretch dropped at both of its corners (the window and a sample)
    for got, side in zip(lengths, (80, 80, 120, 120)):
        assert side - 2 * w - 10 < got < side - 2 * w + 2, (got, side)
    for k in range(4):
        m = int(c.length[k])
        xy = c.xy[k, :m]
        assert np.ptp(xy[:, 0]) < 1.5 or np.ptp(xy[:, 1]) < 1.5  # straight, axis-parallel
        assert np.abs(c.curvature[k, :m]).max() < 0.05
    # a circle has no corner: one closed contour (test_circle_length_curvature_...)


def test_long_contours_are_cut_into_open_pieces():
    img = _filled(lambda im, v: cv2.rectangle(im, (60, 50), (179, 129), v, -1))
    whole = int(extract_contours(img, params=UNCUT).length[0])  # ~200 samples
    c = extract_contours(img, params=ContourParams(max_points=64, corner_deg=180.0))
    assert c.n == 4 and not c.closed.any()  # 64 + 64 + 64 + the rest
    assert c.xy.shape[1] == 64 and sorted(c.length.tolist()) == [whole - 192, 64, 64, 64]


@pytest.mark.parametrize("bright", [True, False])
def test_circle_length_curvature_and_orientation(bright):
    r = 50
    img = _filled(lambda im, v: cv2.circle(im, (160, 120), r, v, -1),
                  value=200 if bright else 40, bg=40 if bright else 200)
    c = extract_contours(img)
    assert c.n == 1 and bool(c.closed[0])
    m = int(c.length[0])
    assert abs(c.arc_length[0] - 2 * np.pi * r) < 0.03 * 2 * np.pi * r
    kappa = c.curvature[0, :m]
    # orientation rule: gradient on the +90 deg side of travel; a bright disc is then
    # traversed turning towards +90 deg (curvature > 0), a dark one the other way
    assert np.mean(np.sin(c.gradient[0, :m] - c.tangent[0, :m])) > 0.9
    assert np.sign(np.mean(kappa)) == (1 if bright else -1)
    assert abs(abs(np.mean(kappa)) - 1.0 / r) < 0.1 / r
    # energy = mean^2 + variance of the curvature: 1/r^2 plus the pixel grid's noise (~2e-4)
    assert 1.0 / r ** 2 < c.energy[0] < 1.0 / r ** 2 + 5e-4


def test_curvature_energy_and_length_filters():
    t = np.linspace(0, 1, 200)

    def draw(img):
        cv2.line(img, (10, 20), (150, 20), 1, 1)  # straight, 140 px: kept
        wig = np.stack([10 + 80 * t, 70 + 4 * np.sin(2 * np.pi * 8 * t)], 1)  # 8 wiggles in 80 px
        cv2.polylines(img, [np.round(wig).astype(np.int32)], False, 1, 1)
        cv2.line(img, (10, 110), (22, 110), 1, 1)  # 12 px: too short

    e, gx, gy = _edges(draw)
    c = contours_from_edges(e, gx, gy)
    assert c.n == 1
    assert abs(c.arc_length[0] - 140) < 3 and c.energy[0] < 1e-3
    # the wiggly curve alone is long enough, but its energy is far above the limit
    e2, _, _ = _edges(lambda im: cv2.polylines(
        im, [np.round(np.stack([10 + 80 * t, 70 + 4 * np.sin(2 * np.pi * 8 * t)], 1)).astype(np.int32)],
        False, 1, 1))
    with pytest.raises(ValueError, match="no contours"):
        contours_from_edges(e2, gx, gy)
    relaxed = contours_from_edges(e2, gx, gy, ContourParams(max_energy=10.0, corner_deg=180.0))
    assert relaxed.n >= 1 and relaxed.energy.max() > ContourParams().max_energy


def test_junctions_split_chains():
    def tee(img):
        cv2.line(img, (10, 30), (110, 30), 1, 1)
        cv2.line(img, (60, 31), (60, 100), 1, 1)

    chains = link_edges(thin(_edges(tee)[0]))
    lengths = sorted(len(xy) for xy, _ in chains)
    assert len(chains) == 3 and not any(cl for _, cl in chains)
    assert lengths == [50, 50, 70]  # the junction pixel (60, 30) is removed

    def cross(img):
        cv2.line(img, (10, 50), (110, 50), 1, 1)
        cv2.line(img, (60, 5), (60, 95), 1, 1)

    assert len(link_edges(thin(_edges(cross)[0]))) == 4

    def ring_with_tail(img):
        cv2.circle(img, (60, 60), 30, 1, 1)
        cv2.line(img, (91, 60), (140, 60), 1, 1)

    ch = link_edges(thin(_edges(ring_with_tail)[0]))
    assert len(ch) == 2 and not any(cl for _, cl in ch)  # the ring is opened at the junction
    ring = link_edges(thin(_edges(lambda im: cv2.circle(im, (60, 60), 30, 1, 1))[0]))
    assert len(ring) == 1 and ring[0][1]


def test_staircases_and_blobs_are_simple_paths():
    e = np.zeros((20, 20), bool)
    for k in range(8):  # a 4-connected staircase
        e[2 + k, 2 + k] = e[2 + k, 3 + k] = True
    e[12:14, 12:14] = True  # a 2x2 blob at its end
    chains = link_edges(thin(e))
    assert len(chains) == 1 and not chains[0][1]
    xy = chains[0][0]
    assert np.all(np.abs(np.diff(xy, axis=0)).max(axis=1) == 1)  # consecutive neighbours


def test_mask_and_errors():
    img = _filled(lambda im, v: (cv2.rectangle(im, (20, 20), (100, 100), v, -1),
                                 cv2.rectangle(im, (180, 60), (260, 160), v, -1)))
    mask = np.zeros(img.shape[:2], bool)
    mask[60:161, 180:261] = True
    c = extract_contours(img, mask)
    assert c.n == 4 and all(c.xy[k, : c.length[k], 0].min() > 170 for k in range(4))  # 4 sides
    with pytest.raises(ValueError, match="no contours"):
        extract_contours(np.zeros((50, 60, 3), np.uint8))
    with pytest.raises(ValueError, match="mask shape"):
        extract_contours(img, mask[:10])
    with pytest.raises(ValueError, match="image must be"):
        extract_contours(np.zeros((5, 5, 4)))
    with pytest.raises(ValueError, match="canny_low"):
        ContourParams(canny_low=60, canny_high=50)
    with pytest.raises(ValueError, match="corner_deg"):
        ContourParams(corner_deg=0.0)
    a, b = extract_contours(img), extract_contours(img)  # deterministic
    np.testing.assert_array_equal(a.xy, b.xy)
    assert np.all(np.diff(a.arc_length) <= 0)  # sorted by decreasing length
