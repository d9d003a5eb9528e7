"""2D primitives on synthetic images of known geometry: orientation and phase of step edges and
lines of known angle and polarity, colour sides, spacing, neighbours, optical flow, bad input."""

import numpy as np
import pytest

from mjxgrasp.vision.primitives import PrimitiveParams, extract_primitives

H, W, SS = 160, 200, 8  # image size and supersampling factor (area anti-aliasing)


def _render(fn, h=H, w=W):
    """Evaluate fn(x, y) -> (h, w, 3) colours on an 8x supersampled grid, box-filter down."""
    ys, xs = np.mgrid[0:h * SS, 0:w * SS]
    x = (xs + 0.5) / SS - 0.5
    y = (ys + 0.5) / SS - 0.5  # pixel centres at integer coordinates
    img = fn(x, y)
    return img.reshape(h, SS, w, SS, 3).mean(axis=(1, 3))


def _signed_dist(x, y, theta, c=(W / 2 + 0.3, H / 2 - 0.2)):
    """Distance to the line through c with orientation theta, positive on its left side
    (the side of the left normal (-sin theta, cos theta), types.py convention)."""
    return -(x - c[0]) * np.sin(theta) + (y - c[1]) * np.cos(theta)


def _ang_err(a, b):
    d = np.mod(a - b, np.pi)
    return np.minimum(d, np.pi - d)


def _central(prims, margin=25):
    xy = prims.xy
    return (xy[:, 0] > margin) & (xy[:, 0] < W - margin) & (xy[:, 1] > margin) & (xy[:, 1] < H - margin)


ANGLES = [0.0, 0.3, np.pi / 4, 1.2, np.pi / 2, 2.0, 2.9]


@pytest.mark.parametrize("theta", ANGLES)
@pytest.mark.parametrize("bright_left", [True, False])
def test_step_edge_orientation_and_phase(theta, bright_left):
    lo, hi = 0.2, 0.8
    img = _render(lambda x, y: np.repeat(np.where((_signed_dist(x, y, theta) > 0) == bright_left, hi, lo)[..., None], 3, 2))
    p = extract_primitives(img)
    c = _central(p)
    assert c.sum() >= 15
    assert np.median(_ang_err(p.theta[c], theta)) < np.deg2rad(0.5)
    assert np.all(_ang_err(p.theta[c], theta) < np.deg2rad(2.0))
    # the phase says which side is brighter, relative to each primitive's own left normal
    own_left_bright = np.where(np.cos(p.theta[c] - theta) > 0, bright_left, not bright_left)
    want = np.where(own_left_bright, np.pi / 2, -np.pi / 2)
    assert np.all(np.abs(p.phase[c] - want) < 0.25)
    # sub-pixel position on the edge
    d = _signed_dist(p.xy[c, 0], p.xy[c, 1], theta)
    assert np.median(np.abs(d)) < 0.1 and np.abs(d).max() < 0.3
    # about 5 px apart along the contour
    gaps = np.linalg.norm(np.diff(p.xy[c], axis=0), axis=1)
    assert 4.0 < np.median(gaps) < 6.5


@pytest.mark.parametrize("theta", [0.2, 1.0, np.pi / 2, 2.5])
@pytest.mark.parametrize("bright", [True, False])
def test_line_orientation_and_phase(theta, bright):
    width = 1.5  # px
    line = lambda x, y: np.abs(_signed_dist(x, y, theta)) < width / 2
    img = _render(lambda x, y: np.repeat(np.where(line(x, y) == bright, 0.8, 0.25)[..., None], 3, 2))
    p = extract_primitives(img)
    c = _central(p)
    d = np.abs(_signed_dist(p.xy[c, 0], p.xy[c, 1], theta))
    on = c.copy()
    on[c] = d < 0.5  # primitives on the line's centre
    assert on.sum() >= 15
    assert (~on & c).sum() <= 2  # no side lobes beside the line
    assert np.median(_ang_err(p.theta[on], theta)) < np.deg2rad(0.5)
    want = 0.0 if bright else np.pi
    assert np.all(np.abs(np.angle(np.exp(1j * (p.phase[on] - want)))) < 0.3)


def test_colour_sides_on_two_colour_image():
    theta = np.pi / 3
    red, blue = np.array([0.9, 0.1, 0.1]), np.array([0.1, 0.2, 0.8])
    img = _render(lambda x, y: np.where((_signed_dist(x, y, theta) > 0)[..., None], red, blue))
    p = extract_primitives(img)
    c = _central(p)
    assert c.sum() >= 15
    same = np.cos(p.theta[c] - theta) > 0  # primitive's left side is the construction's left
    left = np.where(same[:, None], red, blue)
    right = np.where(same[:, None], blue, red)
    np.testing.assert_allclose(p.color[c, 0], left, atol=0.03)
    np.testing.assert_allclose(p.color[c, 2], right, atol=0.03)
    np.testing.assert_allclose(p.color[c, 1], np.broadcast_to((red + blue) / 2, (c.sum(), 3)), atol=0.1)  # on the edge: mixed


def test_neighbours_are_collinear_adjacent_primitives_of_one_contour():
    # a square: 4 straight sides, corners break collinearity
    img = _render(lambda x, y: np.repeat(np.where((np.abs(x - 100) < 40) & (np.abs(y - 80) < 40), 0.8, 0.2)[..., None], 3, 2))
    p = extract_primitives(img)
    nb = p.neighbors
    assert nb.shape == (len(p.xy), 2)
    linked = nb >= 0
    assert linked.mean() > 0.8
    i, k = np.nonzero(linked)
    j = nb[i, k]
    assert np.all(p.contour_id[i] == p.contour_id[j])
    assert np.all(np.linalg.norm(p.xy[i] - p.xy[j], axis=1) < 8)
    # docs/readings.md sec. 2 collinearity, recomputed here, passes the threshold for every link
    ang = np.arctan2(*(p.xy[j] - p.xy[i]).T[::-1])
    col = 1 - np.abs(np.sin((_ang_err(p.theta[i], ang) + _ang_err(p.theta[j], ang)) / 2))
    assert np.all(col >= PrimitiveParams().col_min - 1e-9)
    # symmetric links
    for a, b in zip(i, j):
        assert a in nb[b]
    # no link across a corner: linked pairs share a side of the square
    side = lambda q: np.argmin(np.abs(np.c_[q[:, 0] - 60, q[:, 0] - 140, q[:, 1] - 40, q[:, 1] - 120]), axis=1)
    assert np.all(side(p.xy[i]) == side(p.xy[j]))


def test_optical_flow_of_a_shifted_image():
    shift = np.array([2.0, -1.0])
    blob = lambda x, y: np.repeat(np.where((np.abs(x - 100) < 30) & (np.abs(y - 80) < 25), 0.8, 0.2)[..., None], 3, 2)
    a = _render(blob)
    b = _render(lambda x, y: blob(x - shift[0], y - shift[1]))
    p = extract_primitives(a, next_image=b)
    tracked = np.any(p.flow != 0, axis=1)  # LK fails on straight edges (aperture problem)
    assert tracked.mean() > 0.2
    np.testing.assert_allclose(p.flow[tracked], np.broadcast_to(shift, (tracked.sum(), 2)), atol=0.2)
    assert np.all(extract_primitives(a).flow == 0)


def test_bad_input():
    img = np.zeros((60, 80, 3), np.uint8)
    with pytest.raises(ValueError, match="grayscale"):
        extract_primitives(np.zeros((60, 80), np.uint8))
    with pytest.raises(ValueError, match="grayscale"):
        extract_primitives(np.zeros((60, 80, 1), np.uint8))
    with pytest.raises(ValueError, match="empty"):
        extract_primitives(np.zeros((0, 0, 3), np.uint8))
    with pytest.raises(ValueError, match="NaN"):
        extract_primitives(np.full((60, 80, 3), np.nan))
    with pytest.raises(ValueError, match="next_image"):
        extract_primitives(img, next_image=np.zeros((61, 80, 3), np.uint8))
    p = extract_primitives(img)  # a blank image has no primitives, but a valid empty set
    assert p.xy.shape == (0, 2) and p.neighbors.shape == (0, 2)


def test_spacing_parameter():
    img = _render(lambda x, y: np.repeat(np.where(_signed_dist(x, y, 1.0) > 0, 0.8, 0.2)[..., None], 3, 2))
    n5 = len(extract_primitives(img).xy)
    n10 = len(extract_primitives(img, PrimitiveParams(spacing=10.0)).xy)
    assert 1.7 < n5 / n10 < 2.3
