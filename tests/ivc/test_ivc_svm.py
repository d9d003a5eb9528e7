"""The optax SVM against scikit-learn (test-only oracle), files, probabilities, the map."""

import jax
import numpy as np
import pytest
from sklearn.datasets import make_circles, make_classification
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, LinearSVC

from mjxgrasp.ivc import families, render_views, svm
from mjxgrasp.ivc import labels as ivc_labels
from mjxgrasp.ivc import shape_context as scm

KEY = jax.random.key(0)


def _split(x, y, n_train):
    return x[:n_train], y[:n_train], x[n_train:], y[n_train:]


@pytest.fixture(scope="module")
def blobs():
    x, y = make_classification(1200, 20, n_informative=8, flip_y=0.05, weights=[0.7],
                               random_state=0)
    return _split(x, y, 900)


@pytest.fixture(scope="module")
def circles():
    """Not linearly separable: an RBF kernel is needed."""
    x, y = make_circles(1200, noise=0.15, factor=0.5, random_state=0)
    x = np.c_[x, np.random.default_rng(0).normal(size=(1200, 2))]  # 2 noise features
    return _split(x, y, 900)


@pytest.fixture(scope="module")
def real_features():
    """Shape-context patch features of a few rendered views (random row split)."""
    objs = [o for o in families.training_objects(0, 0) if o.name in ("cup", "cereal_box")]
    ds = render_views.build_dataset(3, views_per_object=3, objects_list=objs)
    x, y = np.asarray(ds.features), ivc_labels.tag_labels(ds)
    order = np.random.default_rng(0).permutation(len(y))
    x, y = x[order], y[order]
    return _split(x, y, int(0.7 * len(y)))


def _sk_accuracy(est, xt, yt, xv, yv):
    sc = StandardScaler().fit(xt)
    return est.fit(sc.transform(xt), yt).score(sc.transform(xv), yv)


def _accuracy(model, xv, yv):
    return float(np.mean(np.asarray(svm.predict(model, xv)) == yv))


@pytest.mark.parametrize("loss", ["squared_hinge", "hinge"])
def test_linear_matches_liblinear(blobs, loss):
    xt, yt, xv, yv = blobs
    model = svm.make_linear_svm(C=0.1, loss=loss, calibration_fraction=0.0).fit(KEY, xt, yt)
    sk = _sk_accuracy(LinearSVC(C=0.1, loss=loss, class_weight="balanced", max_iter=50000),
                      xt, yt, xv, yv)
    assert abs(_accuracy(model, xv, yv) - sk) <= 0.03


def test_rff_matches_libsvm_rbf(circles):
    xt, yt, xv, yv = circles
    model = svm.make_rff_svm(C=1.0, n_components=512, calibration_fraction=0.0).fit(KEY, xt, yt)
    sk = _sk_accuracy(SVC(C=1.0, kernel="rbf", gamma="scale", class_weight="balanced"),
                      xt, yt, xv, yv)
    linear = _sk_accuracy(LinearSVC(C=1.0, class_weight="balanced"), xt, yt, xv, yv)
    assert abs(_accuracy(model, xv, yv) - sk) <= 0.04
    assert _accuracy(model, xv, yv) > linear + 0.2  # the kernel matters here


def test_real_shape_context_features_match_sklearn(real_features):
    xt, yt, xv, yv = real_features
    assert xt.shape[1] == 180 and 0.1 < yt.mean() < 0.9
    # calibration_fraction=0: train on the same rows as scikit-learn (a 20 % hold-out costs
    # several points on a set this small)
    lin = svm.make_linear_svm(C=0.1, calibration_fraction=0.0).fit(KEY, xt, yt)
    sk_lin = _sk_accuracy(LinearSVC(C=0.1, class_weight="balanced", max_iter=50000), xt, yt, xv, yv)
    assert abs(_accuracy(lin, xv, yv) - sk_lin) <= 0.03
    rff = svm.make_rff_svm(C=1.0, n_components=512, calibration_fraction=0.0).fit(KEY, xt, yt)
    sk_rbf = _sk_accuracy(SVC(C=1.0, kernel="rbf", gamma="scale", class_weight="balanced"),
                          xt, yt, xv, yv)
    assert abs(_accuracy(rff, xv, yv) - sk_rbf) <= 0.04


def test_reproducible_from_the_key(circles):
    xt, yt, _, _ = circles
    recipe = svm.make_rff_svm(C=1.0, n_components=512)
    a, b = recipe.fit(KEY, xt, yt), recipe.fit(KEY, xt, yt)
    for f in ("proj", "phase", "w", "b", "platt_a", "platt_b"):
        np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
    c = recipe.fit(jax.random.key(1), xt, yt)
    assert not np.array_equal(np.asarray(a.proj), np.asarray(c.proj))


def test_no_recompilation_of_predict(blobs):
    xt, yt, xv, _ = blobs
    model = svm.make_linear_svm(C=0.1, calibration_fraction=0.0).fit(KEY, xt, yt)
    p1 = svm.predict_proba(model, xv)
    before = svm._decision._cache_size()
    p2 = svm.predict_proba(model, xv + 1e-3)
    assert svm._decision._cache_size() == before
    assert p1.shape == p2.shape == (len(xv),)


def test_probabilities_and_class_weights(blobs):
    xt, yt, xv, yv = blobs
    groups = np.arange(len(yt)) % 10
    model = svm.make_linear_svm(C=0.1).fit(KEY, xt, yt, groups=groups)
    f = np.asarray(svm.decision_function(model, xv))
    p = np.asarray(svm.predict_proba(model, xv))
    assert np.all((p > 0) & (p < 1)) and float(model.platt_a) > 0
    assert np.all(np.diff(p[np.argsort(f)]) >= 0)  # monotone in the margin
    assert abs(p.mean() - yv.mean()) < 0.08  # Platt sees the real class ratio
    keep = (yt == 0) | (np.arange(len(yt)) % 6 == 0)  # few positives
    xi, yi = xt[keep], yt[keep]
    rec = {}
    for cw in ("balanced", "none"):
        m = svm.make_linear_svm(C=0.1, class_weight=cw, calibration_fraction=0.0).fit(KEY, xi, yi)
        rec[cw] = np.mean(np.asarray(svm.predict(m, xv))[yv == 1])
    assert rec["balanced"] > rec["none"] + 0.1


def test_save_load_roundtrip(tmp_path, circles):
    xt, yt, xv, _ = circles
    for recipe in (svm.make_linear_svm(C=0.5), svm.make_rff_svm(C=1.0, n_components=512)):
        model = recipe.fit(KEY, xt, yt)
        path = svm.save_model(tmp_path / f"{recipe.config.kernel}.npz", model, meta={"note": "x"})
        back, meta = svm.load_model(path)
        assert back.config == model.config and meta == {"note": "x"}
        np.testing.assert_allclose(svm.predict_proba(back, xv), svm.predict_proba(model, xv),
                                   rtol=1e-6)
        assert path.stat().st_size < 1_000_000


def test_bad_model_files(tmp_path, blobs):
    xt, yt, _, _ = blobs
    model = svm.make_linear_svm(C=0.1, calibration_fraction=0.0).fit(KEY, xt, yt)
    with pytest.raises(ValueError, match="missing.npz"):
        svm.load_model(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="junk.npz"):
        svm.load_model(junk)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ValueError, match="other.npz.*header"):
        svm.load_model(other)
    good = svm.save_model(tmp_path / "good.npz", model)
    with np.load(good) as z:
        files = dict(z)
    bad = tmp_path / "bad_shape.npz"
    np.savez(bad, **{**files, "w": np.zeros(3, np.float32)})
    with pytest.raises(ValueError, match="bad_shape.npz.*shapes"):
        svm.load_model(bad)
    old = tmp_path / "old.npz"
    np.savez(old, **{**files, "header": np.array(str(files["header"]).replace('"version": 1', '"version": 99'))})
    with pytest.raises(ValueError, match="old.npz.*version"):
        svm.load_model(old)
    with pytest.raises(ValueError, match="good.npz.*shape_context"):
        svm.load_grasp_model(good)  # a plain SVM file: no feature settings
    mismatched = tmp_path / "mismatched.npz"
    svm.save_model(mismatched, model, meta={"shape_context": scm.DEFAULT_CONFIG.to_dict()})
    with pytest.raises(ValueError, match="mismatched.npz.*20 features"):
        svm.load_grasp_model(mismatched)


def test_bad_training_input(blobs):
    xt, yt, _, _ = blobs
    recipe = svm.make_linear_svm()
    bad = xt.copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite values in rows \[5\]"):
        recipe.fit(KEY, bad, yt)
    with pytest.raises(ValueError, match="both classes"):
        recipe.fit(KEY, xt, np.zeros(len(yt)))
    with pytest.raises(ValueError, match="y must be"):
        recipe.fit(KEY, xt, yt[:-1])
    with pytest.raises(ValueError, match="0/1"):
        recipe.fit(KEY, xt, yt * 2)
    with pytest.raises(ValueError, match="C must be > 0"):
        svm.make_linear_svm(C=0.0)
    with pytest.raises(ValueError, match="n_components"):
        svm.make_rff_svm(n_components=0)
    with pytest.raises(ValueError, match="loss"):
        svm.make_linear_svm(loss="log")
    model = recipe.fit(KEY, xt, yt)
    with pytest.raises(ValueError, match=r"x must be \(n, 20\)"):
        svm.predict(model, xt[:, :5])


def test_grasp_probability_map_and_readout(real_features):
    xt, yt, _, _ = real_features
    fitted = svm.make_linear_svm(C=0.1, calibration_fraction=0.0).fit(KEY, xt, yt)
    model = svm.GraspPointModel(fitted, scm.DEFAULT_CONFIG)
    circle = 60 * np.stack([np.cos(np.linspace(0, 2 * np.pi, 100)),
                            np.sin(np.linspace(0, 2 * np.pi, 100))], 1) + [100, 80]
    handle = np.array([[160.0, 60.0], [185.0, 60.0], [185.0, 100.0], [160.0, 100.0]])
    size = render_views.IMAGE_SIZE  # (480, 640): the shapes compiled for the fixture
    prob = np.asarray(svm.grasp_probability(model, [circle, handle], size))
    _, pf = scm.contour_features([circle, handle], size)
    has = np.asarray(pf.has_samples)
    assert prob.shape == (48, 64) and np.all((prob >= 0) & (prob <= 1))
    assert np.all(prob[~has] == 0) and np.all(prob[has] > 0)
    xy = np.array([[100.0 + 60, 80.0], [5.0, 5.0], [-3.0, 4.0], [np.nan, 1.0], [639.0, 479.0]])
    got = svm.probability_at(prob, xy)
    np.testing.assert_allclose(got, [prob[8, 16], prob[0, 0], 0.0, 0.0, prob[47, 63]])
    rc, centres = svm.local_maxima(prob, min_prob=0.0)
    vals = prob[rc[:, 0], rc[:, 1]]
    assert len(rc) >= 1 and np.all(np.diff(vals) <= 0) and vals[0] == prob.max()
    np.testing.assert_allclose(centres[0], (rc[0, ::-1] + 0.5) * 10)
    for r, c in rc:
        assert prob[r, c] >= prob[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].max()
    with pytest.raises(ValueError, match="xy must be"):
        svm.probability_at(prob, np.zeros(3))
