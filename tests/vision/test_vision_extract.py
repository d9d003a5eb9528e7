"""End to end on the rendered cup scene against the simulator's ground truth (rendered depth
and segmentation), the `mjxgrasp primitives` command for a scene and for a user's own pair,
and bad input."""

import cv2
import numpy as np
import pytest

from mjxgrasp import io
from mjxgrasp.cli import main
from mjxgrasp.vision.extract import SCENE_STEREO, extract_3d, ground_truth_errors, scene_primitives
from mjxgrasp.rig import StereoRig
from tests.helpers import DATA


@pytest.fixture(scope="module")
def cup():
    return scene_primitives("cup")


def test_cup_accuracy_against_rendered_ground_truth(cup):
    prims, ex = cup
    assert 100 <= prims.n <= 500  # paper: 208 on its cup scene
    err = ground_truth_errors(prims, ex["rig"], ex["frame"].depth_left, ex["left2d"], ex["matches"].left)
    assert np.median(err["position"]) <= 0.005  # m
    assert np.nanmedian(np.degrees(err["direction"])) <= 10.0
    assert np.isfinite(err["direction"]).mean() > 0.7
    assert np.mean(err["surface"] > 0.01) <= 0.10
    # the reference itself: a primitive moved 2 cm along its viewing ray is counted as 2 cm off
    moved = prims.position + 0.02 * (prims.position - prims.viewpoint) / np.linalg.norm(
        prims.position - prims.viewpoint, axis=1, keepdims=True)
    shifted = type(prims)(**{**{k: getattr(prims, k) for k in prims.__dataclass_fields__}, "position": moved})
    err2 = ground_truth_errors(shifted, ex["rig"], ex["frame"].depth_left, ex["left2d"], ex["matches"].left)
    assert np.median(err2["position"]) > 0.015


def test_cup_fields_and_object_ids(cup):
    prims, ex = cup
    io.validate_primitives(prims)
    assert ex["frame"].object_names == ("cup",)
    assert np.mean(prims.object_id == 0) > 0.8  # the table is plain: nearly all edges are the cup's
    np.testing.assert_allclose(prims.viewpoint, ex["rig"].left_centre_world)
    # the object ids agree with the segmentation at the primitive's projection in the right image
    rig = ex["rig"]
    pr = np.rint(rig.project(rig.world_to_left(prims.position), "right")).astype(int)
    seg = ex["frame"].seg_right
    ok = (pr[:, 0] >= 2) & (pr[:, 0] < seg.shape[1] - 2) & (pr[:, 1] >= 2) & (pr[:, 1] < seg.shape[0] - 2)
    near = np.zeros(len(pr), bool)
    for dx in (-2, -1, 0, 1, 2):
        for dy in (-2, -1, 0, 1, 2):
            near[ok] |= seg[pr[ok, 1] + dy, pr[ok, 0] + dx] == prims.object_id[ok]
    assert near[ok].mean() > 0.9
    # z up: the cup stands on the table, no primitive far below it
    assert np.percentile(prims.position[:, 2], 2) > -0.01
    nb = prims.neighbors
    assert nb.shape[0] == prims.n and nb.max() < prims.n and (nb >= 0).mean() > 0.5


def test_command_scene_and_own_pair_agree(cup, tmp_path):
    prims, ex = cup
    out = tmp_path / "P.npz"
    plot = tmp_path / "P.png"
    assert main(["primitives", "--scene", "cup", "--out", str(out), "--plot", str(plot)]) == 0
    loaded = io.load_primitives(out)
    np.testing.assert_allclose(loaded.position, prims.position)
    assert plot.stat().st_size > 10_000
    # the same images as a user's own pair: camera frame, viewpoint zeros, object_id -1
    rig = ex["rig"]
    cv2.imwrite(str(tmp_path / "L.png"), cv2.cvtColor(ex["frame"].left, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(tmp_path / "R.png"), cv2.cvtColor(ex["frame"].right, cv2.COLOR_RGB2BGR))
    fs = cv2.FileStorage(str(tmp_path / "C.yaml"), cv2.FILE_STORAGE_WRITE)  # as a user would write it
    for name in ("K1", "K2", "R"):
        fs.write(name, getattr(rig, name))
    fs.write("D1", rig.D1.reshape(1, 5))
    fs.write("D2", rig.D2.reshape(1, 5))
    fs.write("T", rig.T.reshape(3, 1))
    fs.write("image_width", rig.width)
    fs.write("image_height", rig.height)
    fs.release()
    own = tmp_path / "own.npz"
    assert main(["primitives", "--left", str(tmp_path / "L.png"), "--right", str(tmp_path / "R.png"),
                 "--calib", str(tmp_path / "C.yaml"), "--out", str(own),
                 "--min-depth", "0.2", "--max-depth", "2.0"]) == 0  # the scene's search range
    mine = io.load_primitives(own)
    assert mine.n == prims.n
    np.testing.assert_allclose(mine.position, rig.world_to_left(prims.position), atol=1e-9)
    np.testing.assert_allclose(mine.viewpoint, 0.0)
    assert np.all(mine.object_id == -1)
    np.testing.assert_allclose(mine.xy, prims.xy)


def test_bad_input(cup, tmp_path, capsys):
    prims, ex = cup
    rig, left, right = ex["rig"], ex["frame"].left, ex["frame"].right
    with pytest.raises(ValueError, match="differ in size"):
        extract_3d(left, right[:-10], rig)
    with pytest.raises(ValueError, match="calibration is for"):
        extract_3d(left[:-10], right[:-10], rig)
    with pytest.raises(ValueError, match="grayscale"):
        extract_3d(left.mean(axis=2), right, rig)
    with pytest.raises(ValueError, match="empty"):
        extract_3d(np.zeros((0, 0, 3), np.uint8), right, rig)
    # through the command: one clear line, exit code 2
    cv2.imwrite(str(tmp_path / "G.png"), cv2.cvtColor(left, cv2.COLOR_RGB2GRAY))
    cv2.imwrite(str(tmp_path / "R.png"), cv2.cvtColor(right, cv2.COLOR_RGB2BGR))
    (tmp_path / "E.png").write_bytes(b"")
    rig.to_yaml(tmp_path / "C.yaml")
    fs = cv2.FileStorage(str(tmp_path / "noT.yaml"), cv2.FILE_STORAGE_WRITE)
    for name in ("K1", "K2", "R"):
        fs.write(name, getattr(rig, name))
    fs.write("D1", rig.D1.reshape(1, 5))
    fs.write("D2", rig.D2.reshape(1, 5))
    fs.write("image_width", rig.width)
    fs.write("image_height", rig.height)
    fs.release()
    cases = [
        (["--left", "G.png", "--right", "R.png", "--calib", "C.yaml"], "grayscale"),
        (["--left", "E.png", "--right", "R.png", "--calib", "C.yaml"], "cannot read image"),
        (["--left", "R.png", "--right", "R.png", "--calib", "noT.yaml"], "missing field T"),
        (["--left", "R.png", "--right", "R.png"], "missing --calib"),
    ]
    for args, msg in cases:
        argv = ["primitives", *[str(tmp_path / a) if a.endswith((".png", ".yaml")) else a for a in args],
                "--out", str(tmp_path / "x.npz")]
        assert main(argv) == 2
        assert msg in capsys.readouterr().err


def test_unrectified_pair_with_rotated_right_camera():
    """The right camera is rolled by 2 deg (R != I): matching goes through rectification."""
    import mujoco

    from mjxgrasp.vision.render import StereoRenderer

    m = mujoco.MjModel.from_xml_path(str(DATA / "vision_box_cup.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with StereoRenderer(m, 640, 480, multisamples=4) as r:
        frame, rig = r.render(d), r.rig(d)
    assert np.degrees(np.arccos((np.trace(rig.R) - 1) / 2)) > 1.5
    prims, det = extract_3d(frame.left, frame.right, rig, stereo=SCENE_STEREO, return_details=True)
    assert prims.n >= 80
    err = ground_truth_errors(prims, rig, frame.depth_left, det["left2d"], det["matches"].left)
    assert np.median(err["position"]) <= 0.005
    assert np.nanmedian(np.degrees(err["direction"])) <= 10.0
    assert np.mean(err["surface"] > 0.01) <= 0.10


def test_distorted_pair_with_distortion_in_the_calibration(cup):
    """Warp the rendered pair with lens distortion and give the coefficients in the rig: the
    primitives (undistorted back to ideal pixels) meet the same accuracy bounds."""
    prims, ex = cup
    rig = ex["rig"]
    D = np.array([-0.12, 0.03, 0.001, -0.0005, 0.0])
    drig = StereoRig(rig.K1, D, rig.K2, D, rig.R, rig.T, rig.image_size, rig.T_world_left)
    h, w = rig.height, rig.width
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)

    def distort(img, K):
        ideal = cv2.undistortPoints(np.stack([xx.ravel(), yy.ravel()], 1)[:, None, :], K, D, P=K).reshape(h, w, 2)
        return cv2.remap(img, ideal[..., 0], ideal[..., 1], cv2.INTER_LINEAR)

    left, right = distort(ex["frame"].left, rig.K1), distort(ex["frame"].right, rig.K2)
    assert np.abs(left.astype(float) - ex["frame"].left).mean() > 1.0  # really warped
    p3, det = extract_3d(left, right, drig, stereo=SCENE_STEREO, return_details=True)
    assert p3.n >= 0.7 * prims.n

    def ideal(p):  # distorted left pixels -> ideal pixels of the rendered depth map
        return cv2.undistortPoints(np.asarray(p, np.float64)[:, None, :], rig.K1, D, P=rig.K1).reshape(-1, 2)

    l2 = det["left2d"]
    l2u = type(l2)(**{**{k: getattr(l2, k) for k in l2.__dataclass_fields__}, "xy": ideal(l2.xy)})
    p3u = type(p3)(**{**{k: getattr(p3, k) for k in p3.__dataclass_fields__}, "xy": ideal(p3.xy)})
    err = ground_truth_errors(p3u, rig, ex["frame"].depth_left, l2u, det["matches"].left)
    assert np.median(err["position"]) <= 0.005
    assert np.nanmedian(np.degrees(err["direction"])) <= 10.0
    assert np.mean(err["surface"] > 0.01) <= 0.10
    # ignoring the distortion is measurably worse: the calibration's D is used
    p3n, detn = extract_3d(left, right, rig, stereo=SCENE_STEREO, return_details=True)
    errn = ground_truth_errors(p3n, rig, ex["frame"].depth_left, detn["left2d"], detn["matches"].left)
    assert np.median(errn["position"]) > 1.5 * np.median(err["position"])


def test_perceive_frame_noise_is_drawn_from_the_given_generator(cup):
    """The one perception of a rendered view: noise needs an explicit generator; the same
    generator seed gives the same primitives, another seed other images."""
    from mjxgrasp.vision.extract import perceive_frame

    _, ex = cup
    with pytest.raises(ValueError, match="rng"):
        perceive_frame(ex["frame"], ex["rig"], noise=2.0)
    a, da = perceive_frame(ex["frame"], ex["rig"], noise=2.0, rng=np.random.default_rng([5, 7]))
    b, _ = perceive_frame(ex["frame"], ex["rig"], noise=2.0, rng=np.random.default_rng([5, 7]))
    _, dc = perceive_frame(ex["frame"], ex["rig"], noise=2.0, rng=np.random.default_rng([6, 7]))
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(da["frame"].left, dc["frame"].left)
    # the noise is the std asked for: grey-level differences to the clean image
    diff = da["frame"].left.astype(float) - ex["frame"].left.astype(float)
    assert 1.5 < diff.std() < 2.5


def test_a_scene_s_spec_renders_as_its_name_and_is_left_usable():
    """The pipelines build a scene once and hand its spec to the cameras and the physics:
    rendering the spec gives the name's images (contact settings are not drawn) and leaves
    the spec whole for `build_model`."""
    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.vision.render import render_scene

    spec = build_scene("cup_knife", seed=2, table_contacts="base")
    by_spec, by_name = render_scene(spec, 2)[0], render_scene("cup_knife", 2)[0]
    for k in ("left", "right", "depth_left", "seg_left"):
        np.testing.assert_array_equal(getattr(by_spec, k), getattr(by_name, k))
    sim = build_model(spec, name="cup_knife")
    ref = build_model("cup_knife", seed=2)
    assert sim.scene == ref.scene and sim.object_names == ref.object_names
    np.testing.assert_array_equal(sim.mj_model.body_pos, ref.mj_model.body_pos)
