"""StereoRig: OpenCV YAML round trip (read back by plain cv2.FileStorage), MuJoCo cameras
against the rendered depth and segmentation, epipolar geometry, bad calibrations."""

import cv2
import mujoco
import numpy as np
import pytest

from mjxgrasp.rig import StereoRig
from tests.helpers import DATA

# A box and a hollow-looking cup (ring of boxes) on a table, two cameras 10 cm apart; the right
# camera is rolled by 2 deg about its optical axis so that R is not the identity.
SCENE = (DATA / "vision_box_cup.xml").read_text()


def _rig(width=320, height=240):
    m = mujoco.MjModel.from_xml_string(SCENE)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d, StereoRig.from_mujoco(m, d, width=width, height=height)


def _random_rig(rng):
    K1 = np.array([[600.0, 0.0, 330.0], [0, 610.0, 235.0], [0, 0, 1]])
    K2 = np.array([[590.0, 0.0, 318.0], [0, 595.0, 245.0], [0, 0, 1]])
    R = cv2.Rodrigues(rng.normal(size=3) * 0.03)[0]
    return StereoRig(K1, rng.normal(size=5) * 0.01, K2, rng.normal(size=5) * 0.01, R, [-0.12, 0.003, 0.002],
                     (640, 480), np.eye(4))


def test_yaml_round_trip_read_by_plain_filestorage(tmp_path):
    rng = np.random.default_rng(0)
    rig = _random_rig(rng)
    path = tmp_path / "calib.yaml"
    rig.to_yaml(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)  # plain OpenCV, no project code
    for name, want in (("K1", rig.K1), ("K2", rig.K2), ("R", rig.R)):
        np.testing.assert_allclose(fs.getNode(name).mat(), want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fs.getNode("D1").mat().ravel(), rig.D1, atol=1e-12)
    np.testing.assert_allclose(fs.getNode("D2").mat().ravel(), rig.D2, atol=1e-12)
    np.testing.assert_allclose(fs.getNode("T").mat().ravel(), rig.T, atol=1e-12)
    assert int(fs.getNode("image_width").real()) == 640
    assert int(fs.getNode("image_height").real()) == 480
    fs.release()
    back = StereoRig.from_yaml(path)
    for f in ("K1", "D1", "K2", "D2", "R", "T", "T_world_left"):
        np.testing.assert_allclose(getattr(back, f), getattr(rig, f), atol=1e-12)
    assert back.image_size == rig.image_size


def test_yaml_written_by_plain_filestorage_with_stereo_calib_names(tmp_path):
    """A file as OpenCV's stereo_calib sample writes it (M1/M2), no T_world_left."""
    rng = np.random.default_rng(1)
    rig = _random_rig(rng)
    path = str(tmp_path / "c.yml")
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    fs.write("M1", rig.K1)
    fs.write("D1", rig.D1.reshape(1, 5))
    fs.write("M2", rig.K2)
    fs.write("D2", rig.D2.reshape(1, 5))
    fs.write("R", rig.R)
    fs.write("T", rig.T.reshape(3, 1))
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    back = StereoRig.from_yaml(path)
    np.testing.assert_allclose(back.K1, rig.K1)
    np.testing.assert_allclose(back.T_world_left, np.eye(4))


@pytest.mark.parametrize("missing", ["K1", "D1", "K2", "D2", "R", "T", "image_width", "image_height"])
def test_yaml_missing_field_is_a_clear_error(tmp_path, missing):
    rig = _random_rig(np.random.default_rng(2))
    path = str(tmp_path / "c.yaml")
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    for name, value in (("K1", rig.K1), ("D1", rig.D1.reshape(1, 5)), ("K2", rig.K2), ("D2", rig.D2.reshape(1, 5)),
                        ("R", rig.R), ("T", rig.T.reshape(3, 1)), ("image_width", 640), ("image_height", 480)):
        if name != missing:
            fs.write(name, value)
    fs.release()
    with pytest.raises(ValueError, match=missing):
        StereoRig.from_yaml(path)


def test_bad_calibration_values():
    rig = _random_rig(np.random.default_rng(3))
    with pytest.raises(ValueError, match="rotation"):
        StereoRig(rig.K1, rig.D1, rig.K2, rig.D2, 2 * np.eye(3), rig.T, rig.image_size)
    with pytest.raises(ValueError, match="K1"):
        StereoRig(np.zeros((3, 3)), rig.D1, rig.K2, rig.D2, rig.R, rig.T, rig.image_size)
    with pytest.raises(ValueError, match="T"):
        StereoRig(rig.K1, rig.D1, rig.K2, rig.D2, rig.R, [0, 0, 0], rig.image_size)
    with pytest.raises(ValueError, match="image_size"):
        StereoRig(rig.K1, rig.D1, rig.K2, rig.D2, rig.R, rig.T, (0, 480))
    with pytest.raises(FileNotFoundError):
        StereoRig.from_yaml("/nonexistent/calib.yaml")


def test_fundamental_matrix_and_rectification_on_projected_points():
    rng = np.random.default_rng(4)
    rig = _random_rig(rng)
    X = np.c_[rng.uniform(-0.3, 0.3, 50), rng.uniform(-0.2, 0.2, 50), rng.uniform(0.5, 2.0, 50)]
    x1 = rig.project(X, "left", distort=False)
    x2 = rig.project(X, "right", distort=False)
    F = rig.fundamental
    lines = np.c_[x1, np.ones(50)] @ F.T  # epipolar lines in the right image
    dist = np.abs(np.sum(np.c_[x2, np.ones(50)] * lines, axis=1)) / np.hypot(lines[:, 0], lines[:, 1])
    assert dist.max() < 1e-6  # px
    # with distortion: rectified rows agree
    r1 = rig.rectify_points(rig.project(X, "left"), "left")
    r2 = rig.rectify_points(rig.project(X, "right"), "right")
    np.testing.assert_allclose(r1[:, 1], r2[:, 1], atol=1e-3)
    assert np.all(r1[:, 0] > r2[:, 0])  # positive disparity


def test_mujoco_rig_matches_rendered_depth_and_segmentation():
    from mjxgrasp.vision.render import StereoRenderer

    m, d, rig = _rig()
    assert rig.R.shape == (3, 3) and not np.allclose(rig.R, np.eye(3))
    with StereoRenderer(m, 320, 240) as r:
        frame = r.render(d)
        np.testing.assert_allclose(r.rig(d).K1, rig.K1)
    assert frame.object_names == ("box", "cup")
    assert frame.left.shape == (240, 320, 3) and frame.depth_left.dtype == np.float32
    # the gripper (group 4) is not drawn: the camera sees past it; drawn when group 4 is on
    g = rig.world_to_left(np.array([[0.0, 0.0, 0.12]]))
    u, v = np.rint(rig.project(g, "left")[0]).astype(int)
    assert 0 <= u < 320 and 0 <= v < 240
    assert frame.depth_left[v, u] > g[0, 2] + 0.05  # the table behind it
    with StereoRenderer(m, 320, 240, geomgroup=(1, 1, 1, 0, 1, 0)) as r:
        with_gripper = r.render(d)
    assert g[0, 2] - 0.035 < with_gripper.depth_left[v, u] < g[0, 2]  # its near faces
    assert with_gripper.seg_left[v, u] == -1  # not an obj_ body
    ys, xs = np.nonzero(frame.seg_left == 0)
    assert len(xs) > 500
    Pw = rig.left_to_world(rig.backproject(np.c_[xs, ys], frame.depth_left[ys, xs]))
    outside = (np.abs(Pw - [0.08, 0.02, 0.05]) - [0.04, 0.03, 0.05]).max(axis=1)
    assert outside.max() < 1e-4  # back-projected box pixels lie on the box (a 0.5 px principal
    # point error would put them ~0.5 mm off)
    pr = np.rint(rig.project(rig.world_to_left(Pw), "right")).astype(int)
    inside = (pr[:, 0] >= 0) & (pr[:, 0] < 320) & (pr[:, 1] >= 0) & (pr[:, 1] < 240)
    agree = np.mean(frame.seg_right[pr[inside, 1], pr[inside, 0]] == 0)
    assert agree > 0.9  # they project onto the box in the right image (edges, occlusion aside)
    table = frame.seg_left == -1
    assert table.mean() > 0.3
    Pt = rig.left_to_world(rig.backproject(np.c_[np.nonzero(table)[::-1]], frame.depth_left[table]))
    assert np.abs(Pt[:, 2]).max() < 1e-4  # the table plane is z = 0


def test_mujoco_rig_rejects_missing_camera():
    m = mujoco.MjModel.from_xml_string(SCENE.replace('name="right"', 'name="other"'))
    with pytest.raises(ValueError, match="right"):
        StereoRig.from_mujoco(m)
