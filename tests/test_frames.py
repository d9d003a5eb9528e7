"""Gripper frames (`mjxgrasp.frames`): rpy helpers against SciPy's rotations, the grasp
constructor, and the 4x4 poses."""

import numpy as np
from scipy.spatial.transform import Rotation

from mjxgrasp.frames import frame_matrix, frame_to_rpy, make_grasps, pose_matrix, rpy_to_matrix


def test_rpy_to_matrix_matches_scipy_extrinsic_xyz():
    rng = np.random.default_rng(0)
    rpy = rng.uniform(-np.pi, np.pi, (50, 3)) * [1, 0.5, 1]
    np.testing.assert_allclose(rpy_to_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12)


def test_frame_to_rpy_roundtrip_including_gimbal_lock():
    rot = Rotation.random(200, random_state=1).as_matrix()
    extra = Rotation.from_euler("xyz", [[0.3, np.pi / 2, -1.0], [0.0, -np.pi / 2, 2.0]]).as_matrix()
    rot = np.concatenate([rot, extra])
    n, a = rot[:, :, 2], rot[:, :, 1]
    rpy = frame_to_rpy(n, a)
    np.testing.assert_allclose(rpy_to_matrix(rpy), rot, atol=1e-9)
    np.testing.assert_allclose(frame_matrix(n, a), rot, atol=1e-12)  # x = a x n
    assert (np.abs(rpy[-2:, 0]) < 1e-12).all()  # gimbal lock: roll set to 0


def test_make_grasps_orthonormalizes_and_poses_match_scipy():
    rng = np.random.default_rng(4)
    rot = Rotation.random(20, random_state=2).as_matrix()
    n, a = rot[:, :, 2], rot[:, :, 1]
    p = rng.normal(size=(20, 3))
    skew = a + 0.2 * n  # not orthogonal to n: re-orthogonalised to a
    g = make_grasps(p, 3.0 * n, skew, 1, 0.04, orthonormalize=True)
    np.testing.assert_allclose(g.approach, n, atol=1e-12)
    np.testing.assert_allclose(g.normal, a, atol=1e-12)
    T = pose_matrix(g)
    np.testing.assert_allclose(T[:, :3, :3], rot, atol=1e-9)
    np.testing.assert_allclose(T[:, :3, 3], p)
    np.testing.assert_array_equal(T[:, 3], np.tile([0, 0, 0, 1.0], (20, 1)))
    assert g.ega.dtype == np.int64 and (g.ega == 1).all() and g.valid.all()
    np.testing.assert_array_equal(g.pair_i, np.arange(20))
