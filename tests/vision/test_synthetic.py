"""Synthetic primitive sets: projection (OpenCV as oracle), sampling, sides, neighbours, seeds."""

import cv2
import numpy as np
import pytest

from mjxgrasp.io import validate_primitives
from mjxgrasp.vision import synthetic

NOISELESS = dict(pos_sigma=0.0, dir_sigma=0.0, px_sigma=0.0, color_sigma=0.0)


def test_projection_matches_opencv():
    cam = synthetic.default_camera()
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.2, 0.2, (50, 3)) + [0, 0, 0.1]
    rvec, _ = cv2.Rodrigues(cam.R.T)  # camera-from-world
    tvec = -cam.R.T @ cam.center
    uv, _ = cv2.projectPoints(X, rvec, tvec, cam.K, None)
    np.testing.assert_allclose(cam.project(X), uv[:, 0, :], atol=1e-6)
    assert np.linalg.det(cam.R) == pytest.approx(1.0)
    # the world up axis points up in the image (y down)
    top, bottom = cam.project(np.array([[0, 0, 0.1], [0, 0, 0.0]]))
    assert top[1] < bottom[1]


@pytest.mark.parametrize("name", ["box", "cup", "plate", "box+cup+plate"])
def test_noiseless_scene_is_consistent(name):
    p = synthetic.scene(name, **NOISELESS)
    validate_primitives(p)
    cam = synthetic.default_camera()
    np.testing.assert_allclose(p.xy, cam.project(p.position), atol=1e-6)
    # theta is the image orientation of the projected 3D direction
    o = cam.project(p.position + 1e-4 * p.direction) - p.xy
    proj = np.mod(np.arctan2(o[:, 1], o[:, 0]), np.pi)
    diff = np.abs(np.mod(proj - p.theta + np.pi / 2, np.pi) - np.pi / 2)
    assert diff.max() < 1e-3
    np.testing.assert_allclose(p.viewpoint, cam.center)
    assert (p.position[:, 2] >= -1e-9).all()  # on or above the table
    assert ((p.xy >= 0) & (p.xy <= [640, 480])).all()
    # neighbours lie on the same object, ~5 px apart in the image
    nb = p.neighbors
    ok = nb >= 0
    rows = np.repeat(np.arange(p.n), nb.shape[1]).reshape(nb.shape)[ok]
    assert (p.object_id[rows] == p.object_id[nb[ok]]).all()
    gaps = np.linalg.norm(p.xy[rows] - p.xy[nb[ok]], axis=1)
    assert 4.0 < np.median(gaps) < 6.0 and gaps.max() < 8.0
    assert len(np.unique(p.object_id)) == name.count("+") + 1


def test_box_silhouette_has_table_on_one_side():
    p = synthetic.scene("box", **NOISELESS)
    table = np.asarray(synthetic.TABLE_COLOR)
    left_t = np.all(np.isclose(p.color[:, 0], table), axis=1)
    right_t = np.all(np.isclose(p.color[:, 2], table), axis=1)
    assert not (left_t & right_t).any()  # never table on both sides
    assert (left_t | right_t).sum() > 0.3 * p.n  # outer contour
    assert (~left_t & ~right_t).sum() > 0  # inner edges between two faces
    np.testing.assert_allclose(p.color[:, 1], 0.5 * (p.color[:, 0] + p.color[:, 2]))


def test_cup_rim_sides():
    """On the outer top rim, the side toward the cup axis (the rim's top) has the cup colour."""
    cup = synthetic.Cup()
    p = synthetic.primitives([cup], **NOISELESS)
    rim = np.isclose(p.position[:, 2], cup.height) & np.isclose(
        np.linalg.norm(p.position[:, :2], axis=1), cup.radius) & (np.abs(p.direction[:, 2]) < 0.5)
    assert rim.sum() > 20
    cam = synthetic.default_camera()
    inward = cam.project(p.position[rim] * [0.9, 0.9, 1.0]) - p.xy[rim]  # toward the axis
    o = np.stack([np.cos(p.theta[rim]), np.sin(p.theta[rim])], axis=1)
    left_is_in = (o[:, 0] * inward[:, 1] - o[:, 1] * inward[:, 0]) > 0
    side_in = np.where(left_is_in[:, None], p.color[rim, 0], p.color[rim, 2])
    top = synthetic._shade(cup.color, np.array([0.0, 0.0, 1.0]))[0]
    np.testing.assert_allclose(side_in, np.broadcast_to(top, side_in.shape), atol=1e-9)


def test_seeded_noise():
    a = synthetic.scene("cup", seed=3)
    b = synthetic.scene("cup", seed=3)
    c = synthetic.scene("cup", seed=4)
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.allclose(a.position, c.position)
    clean = synthetic.scene("cup", **NOISELESS)
    err = np.linalg.norm(a.position - clean.position, axis=1)
    assert 0 < np.median(err) < 0.003


def test_unknown_scene():
    with pytest.raises(ValueError, match="unknown synthetic scene 'mug'; valid: box, cup"):
        synthetic.scene("mug")
