"""ivc.grasps: plane -> EGA5 grasp frames, checked against the box geometry and SciPy rotations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from .test_ivc_planes import BOX, box_edges, box_faces, cues, matches, wireframe

from mjxgrasp.frames import rpy_to_matrix
from mjxgrasp.io import validate_grasps
from mjxgrasp.ivc import grasps as gr
from mjxgrasp.ivc import planes as pl
from mjxgrasp.types import EGA5

CFG = gr.default_config()


@pytest.fixture(scope="module")
def box_planes():
    rng = np.random.default_rng(11)
    pts, cid, real = wireframe(box_edges(), rng, n_false=2, n_scatter=60)
    prob, is_max = cues(rng, real)
    return pl.find_planes(pts, cid, prob, is_max, rng=0)


def _face_of(planes, k):
    for i, f in enumerate(box_faces()):
        if matches(planes.normal[k], planes.centre[k], f):
            return i
    return None


def test_frames_orthonormal_and_validated(box_planes):
    g = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0))
    assert g.m == box_planes.q
    validate_grasps(g)
    R = rpy_to_matrix(g.rpy)
    for k in range(g.m):
        np.testing.assert_allclose(R[k].T @ R[k], np.eye(3), atol=1e-9)
        assert abs(np.linalg.det(R[k]) - 1) < 1e-9
        np.testing.assert_allclose(R[k][:, 2], g.approach[k], atol=1e-9)
        np.testing.assert_allclose(R[k][:, 1], g.normal[k], atol=1e-9)
    # the same angles from SciPy (extrinsic x-y-z = scipy's lowercase "xyz")
    frames = np.stack([np.cross(g.normal, g.approach), g.normal, g.approach], axis=-1)
    np.testing.assert_allclose(Rotation.from_euler("xyz", g.rpy).as_matrix(), frames, atol=1e-9)


def test_approach_antiparallel_to_outward_normal_and_into_the_box(box_planes):
    g = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0))
    np.testing.assert_allclose(np.sum(g.approach * box_planes.normal, axis=1), -1.0, atol=1e-12)
    box_centre = np.array([0.0, 0.0, BOX[2] / 2])
    for k in range(g.m):
        if _face_of(box_planes, k) is not None:
            assert g.approach[k] @ (box_centre - box_planes.centre[k]) > 0
    np.testing.assert_allclose(g.position, box_planes.centre + CFG.depth * g.approach, atol=1e-12)
    np.testing.assert_array_equal(g.pair_i, np.arange(g.m))
    np.testing.assert_array_equal(g.pair_j, box_planes.seed)
    assert np.all(g.ega == EGA5) and np.all(g.delta == CFG.delta_open)


def test_closing_axis_is_the_minor_in_plane_axis(box_planes):
    """Closing axis (a x n) = +-e2; for the box faces, across their narrow side (geometry)."""
    g = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0))
    closing = np.cross(g.normal, g.approach)
    e2 = box_planes.eigenvectors[:, :, 1]
    np.testing.assert_allclose(np.abs(np.sum(closing * e2, axis=1)), 1.0, atol=1e-9)
    x, y = np.eye(3)[0], np.eye(3)[1]
    # face index -> axis of its narrow side (box 6 x 15 x 21 cm along x, y, z)
    narrow = {0: y, 1: y, 2: x, 3: x, 4: x, 5: x}
    width = {0: BOX[1], 1: BOX[1], 2: BOX[0], 3: BOX[0], 4: BOX[0], 5: BOX[0]}
    seen = set()
    for k in range(g.m):
        f = _face_of(box_planes, k)
        if f is None:
            continue
        seen.add(f)
        assert abs(closing[k] @ narrow[f]) > 0.99, (k, f)
        assert g.valid[k] == (width[f] < CFG.delta_open), (k, f)  # 15 cm faces are too wide
    assert {0, 1} & seen and seen - {0, 1}  # both kinds of face were checked


def test_max_grasps_and_clearance(box_planes):
    assert gr.plane_grasps(box_planes).m == min(5, box_planes.q)
    assert gr.plane_grasps(box_planes, CFG.replace(max_grasps=2)).m == 2
    tight = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0, clearance=0.05))
    np.testing.assert_array_equal(tight.valid, box_planes.extent[:, 1] + 0.05 <= CFG.delta_open)
    assert tight.valid.sum() < gr.plane_grasps(box_planes, CFG.replace(max_grasps=0)).valid.sum()


def test_empty_and_bad_planes():
    empty = pl._empty(10, 0)
    g = gr.plane_grasps(empty)
    assert g.m == 0
    validate_grasps(g)
    p = pl.Planes(normal=np.array([[0, 0, 1.0]]), centre=np.zeros((1, 3)), support=np.ones(1),
                  eigenvalues=np.ones((1, 3)), eigenvectors=np.eye(3)[None], extent=np.ones((1, 2)),
                  n_inliers=np.ones(1, int), inlier=np.ones((1, 4), bool), seed=np.zeros(1, int))
    validate_grasps(gr.plane_grasps(p))
    with pytest.raises(ValueError, match="Planes.centre must have shape"):
        gr.plane_grasps(pl.Planes(**{**p.__dict__, "centre": np.zeros((2, 3))}))
    with pytest.raises(ValueError, match="Planes.normal is not finite at planes \\[0\\]"):
        gr.plane_grasps(pl.Planes(**{**p.__dict__, "normal": np.full((1, 3), np.nan)}))
    with pytest.raises(ValueError, match="depth"):
        gr.GraspConfig(depth=-0.01)
    with pytest.raises(ValueError, match="unknown GraspConfig field"):
        CFG.replace(opening=0.1)


def test_planes_reachable_only_from_below_are_passed_over(box_planes):
    """With the table's up direction known, a plane whose grasp would approach upwards (from
    under the table: the box's bottom face, found from its lower edges) gets no grasp, and
    the next reachable planes take its place in rank order."""
    up = np.array([0.0, 0.0, 1.0])
    every = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0))
    rising = every.approach @ up > CFG.max_rise
    reachable = gr.plane_grasps(box_planes, CFG.replace(max_grasps=0), up=up)
    np.testing.assert_array_equal(reachable.pair_i, np.flatnonzero(~rising))
    assert (reachable.approach @ up <= CFG.max_rise + 1e-12).all()
    top = gr.plane_grasps(box_planes, CFG.replace(max_grasps=3), up=up)
    np.testing.assert_array_equal(top.pair_i, np.flatnonzero(~rising)[:3])
    # a downward normal (the outward normal of a bottom face) is always ruled out
    flipped = type(box_planes)(**{**box_planes.__dict__,
                                  "normal": np.tile([0.0, 0.0, -1.0], (box_planes.q, 1))})
    assert gr.plane_grasps(flipped, CFG, up=up).m == 0
