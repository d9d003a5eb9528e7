"""The rendered grasp-point database: objects, tags, labels, reproducibility, the shipped model."""

import dataclasses

import jax
import mujoco
import numpy as np
import pytest

from mjxgrasp.ivc import families, render_views, svm
from mjxgrasp.ivc import labels as ivc_labels
from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc import train as ivc_training
from mjxgrasp.scene import objects


def _objs(*names):
    by_name = {o.name: o for o in families.training_objects(0, 8)}
    return [by_name[n] for n in names]


@pytest.fixture(scope="module")
def small():
    """Two training objects and one held-out one, 2 views each."""
    return render_views.build_dataset(5, views_per_object=2, objects_list=_objs("cup", "mug_000", "tape"))


def test_object_set_is_seeded_and_split_by_object():
    a, b = families.training_objects(3, 16), families.training_objects(3, 16)
    assert a == b and a != families.training_objects(4, 16)
    names = [o.name for o in a]
    assert len(set(names)) == len(names) == len(objects.CATALOG) + 16
    held = {o.name for o in a if o.held_out}
    assert set(families.HELD_OUT_KINDS) <= held
    proc = [o for o in a if o.family not in objects.CATALOG]
    assert [o.held_out for o in proc] == [i % 5 == 4 for i in range(16)]
    with pytest.raises(ValueError, match="n_procedural"):
        families.training_objects(0, -1)


def test_a_share_of_the_objects_is_printed_and_shapes_do_not_depend_on_it():
    plain = families.training_objects(0, 48, textured=0.0)
    dressed = families.training_objects(0, 48)
    strip = [dataclasses.replace(o, texture=-1) for o in dressed]
    assert tuple(strip) == plain  # the same shapes, colours and split
    printed = [o for o in dressed if o.texture >= 0]
    assert all(o.family not in objects.CATALOG for o in printed)
    assert 0.2 < len(printed) / 48 < 0.6  # TEXTURED_SHARE = 1/3 drawn, and every tin
    obj = next(o for o in printed if o.family == "box")
    m = families.object_spec(obj).compile()
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"obj_{obj.name}/box")
    mat = m.geom_matid[g]
    assert mat >= 0 and m.mat(mat).name == f"print_{obj.name}"
    np.testing.assert_allclose(m.geom_rgba[g], 1.0)
    img = families.print_texture(obj.texture)
    assert img.shape == (6 * 128, 128, 3) and len(np.unique(img.reshape(-1, 3), axis=0)) >= 4
    np.testing.assert_array_equal(img, families.print_texture(obj.texture))
    with pytest.raises(ValueError, match="textured"):
        families.training_objects(0, 4, textured=1.5)


def test_every_tag_names_parts_of_its_object():
    for obj in families.training_objects(1, len(families._FAMILIES)):
        m = families.object_spec(obj).compile()
        prefix = f"obj_{obj.name}/"
        parts = [m.geom(g).name[len(prefix):] for g in range(m.ngeom)
                 if m.geom(g).name.startswith(prefix)]
        assert obj.tags, obj.name
        for tag in obj.tags:
            assert any(p.startswith(tag.part) for p in parts), (obj.name, tag)
    with pytest.raises(ValueError, match="coord"):
        families.PartTag("wall", "height")


def test_narrow_box_faces():
    cereal = families.narrow_faces([0.03, 0.075, 0.105])  # 6 x 15 x 21 cm
    np.testing.assert_array_equal(cereal, [False, True, True])  # its 6 cm sides and its top
    assert not families.narrow_faces([0.1, 0.1, 0.1]).any()
    assert families.narrow_faces(np.full((4, 2, 3), 0.01)).shape == (4, 2, 3)


def test_tagged_pixels_of_a_cup():
    obj, = _objs("cup")
    scene = render_views._Scene(obj)
    try:
        rng = np.random.default_rng(0)
        seen_rim = seen_lower = False
        for _ in range(3):
            scene.place(rng)
            scene.aim(rng)
            _, gid, depth = scene.render()
            obj_mask, grasp = render_views.graspable_mask(scene, gid, depth)
            assert obj_mask.sum() > 500 and not (grasp & ~obj_mask).any()
            parts = np.array([p or "" for p in scene.part], dtype=object)[np.maximum(gid, 0)]
            handle = obj_mask & np.char.startswith(parts.astype(str), "handle")
            bottom = obj_mask & np.char.startswith(parts.astype(str), "bottom")
            assert grasp[handle].all() and not grasp[bottom].any()
            wall = obj_mask & np.char.startswith(parts.astype(str), "wall")
            rows, cols = np.nonzero(wall)
            pw = scene.world_points(depth, rows, cols)
            z = (pw - scene.data.xpos[scene.body]) @ scene.data.xmat[scene.body].reshape(3, 3)
            rim = z[:, 2] >= 0.095 - families._RIM_BAND
            np.testing.assert_array_equal(grasp[rows, cols], rim)
            seen_rim |= bool(rim.any())
            seen_lower |= bool((~rim).any())
        assert seen_rim and seen_lower
    finally:
        scene.close()


def test_build_is_reproducible_and_consistent(small):
    again = render_views.build_dataset(5, views_per_object=2, objects_list=_objs("cup", "mug_000", "tape"))
    np.testing.assert_array_equal(small.features, again.features)
    np.testing.assert_array_equal(small.graspable_fraction, again.graspable_fraction)
    m = len(small.view)
    assert small.features.shape == (m, 180) and small.rc.shape == (m, 2)
    assert np.all((small.graspable_fraction >= 0) & (small.graspable_fraction <= 1))
    assert small.objects == ("cup", "mug_000", "tape") and small.held_out == (False, False, True)
    np.testing.assert_array_equal(np.bincount(small.view), small.views.n_patches)
    assert small.held_out_rows.sum() == np.sum(small.object_of_row == 2) > 0
    labels = ivc_labels.tag_labels(small)
    assert 0.05 < labels.mean() < 0.95
    np.testing.assert_array_equal(
        labels, (small.graspable_fraction >= 0.5) & (small.object_px >= ivc_labels.MIN_OBJECT_PX))


def test_train_takes_any_label_source(small):
    recipe = svm.make_linear_svm(C=0.1, calibration_fraction=0.0)
    model, report = ivc_training.train(small, svm=recipe, key=jax.random.key(0))
    assert model.features == small.config and set(report["per_object"]) == {"tape"}
    for part in ("train", "held_out"):
        assert 0 <= report[part]["f1"] <= 1 and 0 <= report[part]["auc"] <= 1
    flipped = ~ivc_labels.tag_labels(small)
    _, rep2 = ivc_training.train(small, svm=recipe, key=jax.random.key(0), labels=flipped)
    assert rep2["held_out"]["positives"] == pytest.approx(1 - report["held_out"]["positives"])
    with pytest.raises(ValueError, match="labels must be"):
        ivc_training.train(small, svm=recipe, labels=np.ones(3, bool))


def test_scores_and_auc():
    s = ivc_training.scores([1, 1, 0, 0, 1], [1, 0, 0, 1, 1], prob=[0.9, 0.8, 0.1, 0.3, 0.7])
    assert s["precision"] == pytest.approx(2 / 3) and s["recall"] == pytest.approx(2 / 3)
    assert s["f1"] == pytest.approx(2 / 3) and s["accuracy"] == pytest.approx(0.6)
    assert s["auc"] == pytest.approx(4 / 6)  # 4 of the 6 positive-negative pairs ranked right


def test_dataset_file_roundtrip(tmp_path, small):
    path = render_views.save_dataset(tmp_path / "ds.npz", small)
    back = render_views.load_dataset(path)
    for f in render_views._ROW_ARRAYS:
        np.testing.assert_array_equal(getattr(back, f), getattr(small, f))
    assert back.objects == small.objects and back.config == small.config
    assert back.contours == small.contours and back.source == small.source == ()
    np.testing.assert_array_equal(back.views.cam_quat, small.views.cam_quat)
    (tmp_path / "x.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match="x.npz"):
        render_views.load_dataset(tmp_path / "x.npz")


def test_shipped_model_on_a_scene_frame():
    model = svm.load_default_model()
    assert model.svm.n_features == 180 and model.features == scm.DEFAULT_CONFIG
    assert model.meta["report"]["held_out"]["n"] > 0
    assert svm.DEFAULT_MODEL_PATH.stat().st_size < 1_000_000
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.vision.render import StereoRenderer

    m = scenes.build_scene("puncher").compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with StereoRenderer(m) as r:
        frame = r.render(d)
    c = render_views.image_contours(frame.left, frame.seg_left >= 0)
    prob = np.asarray(svm.grasp_probability(model, c.xy, frame.left.shape[:2], lengths=c.length,
                                            closed=c.closed))
    assert prob.shape == (48, 64) and np.all((prob >= 0) & (prob <= 1)) and prob.max() > 0
    rc, xy = svm.local_maxima(prob, min_prob=0.0)
    np.testing.assert_allclose(svm.probability_at(prob, xy), prob[rc[:, 0], rc[:, 1]])
    with pytest.raises(ValueError, match="180 features"):
        dataclasses.replace(model, features=scm.ShapeContextConfig(n_radius=4))


def test_features_are_those_of_the_contour_stage(small):
    """A view re-rendered from its record, through the pipeline's contour stage and shape
    context, gives the dataset's rows of that view (training features = inference features)."""
    from mjxgrasp.ivc import contours

    obj, = _objs("mug_000")
    v = int(np.flatnonzero(small.views.object_index == 1)[0])
    scene = render_views._Scene(obj)
    try:
        m, d = scene.model, scene.data
        adr = m.jnt_qposadr[m.body_jntadr[scene.body]]
        d.qpos[adr:adr + 3] = small.views.obj_pos[v]
        d.qpos[adr + 3:adr + 7] = small.views.obj_quat[v]
        m.cam_pos[scene.cam] = small.views.cam_pos[v]
        m.cam_quat[scene.cam] = small.views.cam_quat[v]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_camlight(m, d)
        rgb, gid, depth = scene.render()
        obj_mask, _ = render_views.graspable_mask(scene, gid, depth)
    finally:
        scene.close()
    from mjxgrasp.vision.extract import SEED_NOISE, add_image_noise

    # the view's sensor noise: seed 5, object 1, its first view (build_dataset's Generator)
    rgb = add_image_noise(rgb, SEED_NOISE, np.random.default_rng([5, 4, 1, 0]))
    c = contours.extract_contours(rgb, obj_mask, contours.ContourParams())
    assert c.energy.max() <= contours.ContourParams().max_energy  # the stage's filters
    _, pf = scm.contour_features(c.xy, render_views.IMAGE_SIZE, lengths=c.length, closed=c.closed)
    has = np.asarray(pf.has_samples)
    rows = small.view == v
    np.testing.assert_array_equal(np.argwhere(has), small.rc[rows])
    np.testing.assert_allclose(np.asarray(pf.features)[has], small.features[rows], atol=1e-6)


def test_anchors_and_surface_points(small):
    """Each row's anchor lies in its patch, and its surface point projects back next to it
    (pinhole of the stereo rig's intrinsics) from above the table."""
    p = small.config.patch_px
    np.testing.assert_array_equal(np.floor(small.anchor_xy[:, ::-1] / p).astype(int), small.rc)
    h, w = render_views.IMAGE_SIZE
    f = 0.5 * h / np.tan(np.radians(families._FOVY) / 2)
    for v in range(len(small.views.object_index)):
        rows = small.view == v
        rot = ivc_labels._quat_mat(small.views.cam_quat[v])
        pc = (small.surface[rows] - small.views.cam_pos[v]) @ rot  # camera frame, looks -z
        assert np.all(pc[:, 2] < 0)
        xy = np.stack([f * pc[:, 0] / -pc[:, 2] + (w - 1) / 2,
                       -f * pc[:, 1] / -pc[:, 2] + (h - 1) / 2], 1)
        gap = np.linalg.norm(xy - small.anchor_xy[rows], axis=1)
        assert gap.max() <= render_views._SURFACE_RADIUS_PX + 1.0
    assert np.all(small.surface[:, 2] > -1e-3) and np.isfinite(small.surface).all()
    # patch_anchors picks the sample nearest the centre of its patch
    sc = scm.ShapeContexts(xy=np.array([[1.0, 1.0], [5.0, 4.0], [13.0, 2.0]]),
                           tangent=np.array([[1.0, 0], [0, 1.0], [-1.0, 0]]),
                           hist=np.zeros((3, 12, 5)), mean_dist=np.ones(()))
    xy, tan = render_views.patch_anchors(sc, np.array([[0, 0], [0, 1]]), 10)
    np.testing.assert_allclose(xy, [[5, 4], [13, 2]])
    np.testing.assert_allclose(tan, [np.pi / 2, np.pi])
    with pytest.raises(ValueError, match="holds no"):
        render_views.patch_anchors(sc, np.array([[3, 3]]), 10)
