"""Shape context: the jitted stages against a plain float64 Python-loop reference."""

import math

import jax
import numpy as np
import pytest

from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc.shape_context import ShapeContextConfig

CFG = ShapeContextConfig(n_samples=48)
SIZE = (200, 200)  # (height, width) px of the small tests: one compiled patch stage


def random_contours(rng, n_contours=3, origin=(40.0, 30.0), extent=(60.0, 50.0)):
    """Smooth-ish random polylines (random walks with inertia) inside a box."""
    out = []
    for _ in range(n_contours):
        n = int(rng.integers(5, 30))
        heading = rng.uniform(0, 2 * math.pi)
        p = np.asarray(origin) + rng.uniform(0, 1, 2) * extent
        pts = [p]
        for _ in range(n - 1):
            heading += rng.normal(0, 0.5)
            p = p + rng.uniform(1.0, 4.0) * np.array([math.cos(heading), math.sin(heading)])
            pts.append(p)
        out.append(np.array(pts))
    return out


# ---------------------------------------------------------------- plain-Python reference


def ref_samples(contours, n, h):
    """Sample positions, tangents (sign fixed later) with plain loops, float64."""
    segs = []  # (contour, p0, p1, arc0, length)
    arc = 0.0
    ranges = []
    for c, poly in enumerate(contours):
        start = arc
        for k in range(len(poly) - 1):
            length = math.dist(poly[k], poly[k + 1])
            segs.append((c, poly[k], poly[k + 1], arc, length))
            arc += length
        ranges.append((start, arc))
    total = arc

    def point_at(c, s):
        best = None
        for cc, p0, p1, a0, length in segs:
            if cc != c:
                continue
            if a0 <= s <= a0 + length:
                best = (p0, p1, a0, length)
                if s < a0 + length:
                    break
        p0, p1, a0, length = best
        t = (s - a0) / length if length > 0 else 0.0
        return [p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])]

    xy, tan = [], []
    for k in range(n):
        s = (k + 0.5) * total / n
        c = next(cc for cc, _, _, a0, length in segs if a0 <= s < a0 + length)
        xy.append(point_at(c, s))
        lo, hi = ranges[c]
        a = point_at(c, min(max(s - h, lo), hi))
        b = point_at(c, min(max(s + h, lo), hi))
        d = [b[0] - a[0], b[1] - a[1]]
        norm = math.hypot(*d)
        tan.append([d[0] / norm, d[1] / norm] if norm > 0 else [1.0, 0.0])
    mx = sum(p[0] for p in xy) / n
    my = sum(p[1] for p in xy) / n
    for i in range(n):
        cross = tan[i][0] * (my - xy[i][1]) - tan[i][1] * (mx - xy[i][0])
        if cross < 0:
            tan[i] = [-tan[i][0], -tan[i][1]]
    return xy, tan


def ref_hist(xy, tan, cfg):
    n = len(xy)
    total = 0.0
    for i in range(n):
        for j in range(n):
            if i != j:
                total += math.dist(xy[i], xy[j])
    mean = total / (n * (n - 1))
    edges = [cfg.r_inner * (cfg.r_outer / cfg.r_inner) ** (k / cfg.n_radius)
             for k in range(cfg.n_radius + 1)]
    hist = np.zeros((n, cfg.n_angle, cfg.n_radius))
    for i in range(n):
        t_ang = math.atan2(tan[i][1], tan[i][0])
        for j in range(n):
            if i == j:
                continue
            dx, dy = xy[j][0] - xy[i][0], xy[j][1] - xy[i][1]
            r = math.hypot(dx, dy) / mean
            if r >= cfg.r_outer:
                continue
            rb = 0
            while rb < cfg.n_radius - 1 and r >= edges[rb + 1]:
                rb += 1
            ang = (math.atan2(dy, dx) - t_ang + math.pi / cfg.n_angle) % (2 * math.pi)
            ab = min(int(ang / (2 * math.pi / cfg.n_angle)), cfg.n_angle - 1)
            hist[i, ab, rb] += 1.0 / (n - 1)
    return hist, mean


def ref_patches(xy, hist, image_size, cfg):
    h, w = image_size
    p = cfg.patch_px
    hp, wp = -(-h // p), -(-w // p)
    sums = np.zeros((hp, wp, cfg.n_bins))
    counts = np.zeros((hp, wp))
    for (x, y), hh in zip(xy, hist):
        c, r = math.floor(x / p), math.floor(y / p)
        if 0 <= r < hp and 0 <= c < wp:
            sums[r, c] += hh.reshape(-1)
            counts[r, c] += 1
    feats = np.zeros((hp, wp, cfg.n_features))
    cnt = np.zeros((hp, wp, len(cfg.scales)), int)
    for r in range(hp):
        for c in range(wp):
            for k, s in enumerate(cfg.scales):
                acc, m = np.zeros(cfg.n_bins), 0.0
                for rr in range(r - s // 2, r + s // 2 + 1):
                    for cc in range(c - s // 2, c + s // 2 + 1):
                        if 0 <= rr < hp and 0 <= cc < wp:
                            acc += sums[rr, cc]
                            m += counts[rr, cc]
                feats[r, c, k * cfg.n_bins:(k + 1) * cfg.n_bins] = acc / max(m, 1.0)
                cnt[r, c, k] = int(m)
    return feats, cnt, counts > 0


# ---------------------------------------------------------------- tests


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_python_reference_float64(seed):
    rng = np.random.default_rng(seed)
    contours = random_contours(rng)
    size = SIZE
    with jax.enable_x64(True):
        sc, pf = scm.contour_features(contours, size, config=CFG)
        sc, pf = jax.tree.map(np.asarray, (sc, pf))
    xy, tan = ref_samples(contours, CFG.n_samples, CFG.tangent_px)
    np.testing.assert_allclose(sc.xy, xy, atol=1e-9)
    np.testing.assert_allclose(sc.tangent, tan, atol=1e-9)
    hist, mean = ref_hist(xy, tan, CFG)
    np.testing.assert_allclose(sc.mean_dist, mean, rtol=1e-12)
    np.testing.assert_allclose(sc.hist, hist, atol=1e-12)
    feats, cnt, has = ref_patches(xy, hist, size, CFG)
    assert pf.features.shape == (20, 20, 180)
    np.testing.assert_allclose(pf.features, feats, atol=1e-12)
    np.testing.assert_array_equal(pf.count, cnt)
    np.testing.assert_array_equal(pf.has_samples, has)


def test_float32_close_to_float64():
    contours = random_contours(np.random.default_rng(3))
    with jax.enable_x64(True):
        h64 = np.asarray(scm.shape_contexts(contours, config=CFG).hist)
    h32 = np.asarray(scm.shape_contexts(contours, config=CFG).hist)
    assert h32.dtype == np.float32
    # a float32 rounding may move a pair over a bin edge: allow a handful of such pairs
    assert np.abs(h32 - h64).sum() * (CFG.n_samples - 1) <= 4 + 1e-3


def test_padded_input_equals_list():
    contours = random_contours(np.random.default_rng(4))
    lens = np.array([len(c) for c in contours])
    padded = np.zeros((len(contours), lens.max() + 3, 2))
    for i, c in enumerate(contours):
        padded[i, : len(c)] = c
    a = scm.shape_contexts(contours, config=CFG)
    b = scm.shape_contexts(padded, lengths=lens, config=CFG)
    np.testing.assert_array_equal(np.asarray(a.hist), np.asarray(b.hist))
    cv2_layout = [c[:, None, :] for c in contours]  # cv2.findContours gives (n, 1, 2)
    c = scm.shape_contexts(cv2_layout, config=CFG)
    np.testing.assert_array_equal(np.asarray(a.hist), np.asarray(c.hist))


def test_translation_by_whole_patches():
    contours = random_contours(np.random.default_rng(5))
    shift = np.array([20.0, 30.0])  # 2 patches right, 3 down
    with jax.enable_x64(True):
        sc0, pf0 = scm.contour_features(contours, SIZE, config=CFG)
        sc1, pf1 = scm.contour_features([c + shift for c in contours], SIZE, config=CFG)
    np.testing.assert_allclose(sc1.hist, sc0.hist, atol=1e-12)
    np.testing.assert_allclose(sc1.xy, np.asarray(sc0.xy) + shift, atol=1e-9)
    np.testing.assert_allclose(pf1.features[3:, 2:], pf0.features[:-3, :-2], atol=1e-12)
    assert not np.asarray(pf0.has_samples)[-3:].any() and not np.asarray(pf0.has_samples)[:, -2:].any()


@pytest.mark.parametrize("angle", [0.7, 2.5, -1.9])
def test_rotation_and_scale_invariance_of_histograms(angle):
    contours = random_contours(np.random.default_rng(6))
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    centre = np.array([70.0, 55.0])
    scale = 1.7
    moved = [(p - centre) @ rot.T * scale + centre for p in contours]
    cfg2 = ShapeContextConfig(n_samples=CFG.n_samples, tangent_px=CFG.tangent_px * scale)
    with jax.enable_x64(True):
        a = jax.tree.map(np.asarray, scm.shape_contexts(contours, config=CFG))
        b = jax.tree.map(np.asarray, scm.shape_contexts(moved, config=cfg2))
    np.testing.assert_allclose(b.tangent, a.tangent @ rot.T, atol=1e-9)
    np.testing.assert_allclose(b.mean_dist, a.mean_dist * scale, rtol=1e-12)
    np.testing.assert_allclose(b.hist, a.hist, atol=1e-12)


def test_traversal_direction_does_not_matter():
    contours = random_contours(np.random.default_rng(7))
    backwards = [c[::-1] for c in contours[::-1]]  # the whole path reversed: same samples
    with jax.enable_x64(True):
        a = jax.tree.map(np.asarray, scm.shape_contexts(contours, config=CFG))
        b = jax.tree.map(np.asarray, scm.shape_contexts(backwards, config=CFG))
    np.testing.assert_allclose(b.xy[::-1], a.xy, atol=1e-9)
    np.testing.assert_allclose(b.tangent[::-1], a.tangent, atol=1e-9)
    np.testing.assert_allclose(b.hist[::-1], a.hist, atol=1e-12)


def test_shapes_sums_and_samples_outside_image():
    contours = [np.array([[-30.0, 5.0], [45.0, 5.0], [45.0, 38.0]])]  # starts left of the image
    sc, pf = scm.contour_features(contours, (480, 640))  # the default config, as the model's
    n = scm.DEFAULT_CONFIG.n_samples
    assert sc.xy.shape == (n, 2) and sc.hist.shape == (n, 12, 5) and sc.mean_dist.shape == ()
    assert pf.features.shape == (48, 64, 180) and pf.count.shape == (48, 64, 3)
    assert pf.has_samples.shape == (48, 64) and pf.patch_px == 10
    assert scm.grid_shape((475, 631)) == (48, 64)
    sums = np.asarray(sc.hist).sum((1, 2))
    assert np.all(sums <= 1.0 + 1e-6) and np.all(sums > 0.3)
    inside = np.asarray(sc.xy)[:, 0] >= 0
    assert int(np.asarray(pf.count)[..., 0].sum()) == int(inside.sum()) < n
    np.testing.assert_allclose(sc.xy, scm.sample_points(contours, n), atol=1e-4)


def test_no_recompilation_within_a_point_bucket():
    rng = np.random.default_rng(8)
    scm.shape_contexts(random_contours(rng, 2), config=CFG)
    before = scm._describe._cache_size()
    scm.shape_contexts(random_contours(rng, 3), config=CFG)  # fewer than 4096 points: same buffer
    assert scm._describe._cache_size() == before


@pytest.mark.parametrize("contours, match", [
    ([], "no contours"),
    ([np.zeros((1, 2))], "contour 0: needs at least 2"),
    ([np.ones((3, 2)), np.array([[0.0, 0.0], [np.nan, 1.0]])], "contour 1: non-finite"),
    ([np.zeros((4, 3))], r"contour 0: expected \(n, 2\)"),
    ([np.ones((5, 2))], "zero total length"),
])
def test_bad_contours(contours, match):
    with pytest.raises(ValueError, match=match):
        scm.shape_contexts(contours)


def test_bad_arguments():
    good = [np.array([[0.0, 0.0], [10.0, 0.0]])]
    with pytest.raises(ValueError, match="image_size"):
        scm.contour_features(good, (0, 10))
    with pytest.raises(ValueError, match="image_size"):
        scm.contour_features(good, 640)
    with pytest.raises(ValueError, match=r"padded contours must be \(C, L, 2\)"):
        scm.shape_contexts(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="lengths must be in"):
        scm.shape_contexts(np.zeros((2, 4, 2)), lengths=np.array([2, 9]))
    with pytest.raises(ValueError, match="scales must be odd"):
        ShapeContextConfig(scales=(1, 2))
    with pytest.raises(ValueError, match="r_inner < r_outer"):
        ShapeContextConfig(r_inner=3.0)
    with pytest.raises(ValueError, match="unknown ShapeContextConfig fields: bogus"):
        ShapeContextConfig.from_dict({"bogus": 1})
    assert ShapeContextConfig.from_dict(CFG.to_dict()) == CFG
    sc = scm.shape_contexts(good, config=CFG)
    with pytest.raises(ValueError, match="bins"):
        scm.patch_features(sc, (20, 20), config=ShapeContextConfig(n_angle=8))


def test_closed_flag_and_empty_padding_rows():
    square = np.array([[10.0, 10.0], [40.0, 10.0], [40.0, 40.0], [10.0, 40.0]])
    a = scm.shape_contexts([square], closed=np.array([True]), config=CFG)
    b = scm.shape_contexts([np.vstack([square, square[:1]])], config=CFG)
    np.testing.assert_array_equal(np.asarray(a.hist), np.asarray(b.hist))
    padded = np.zeros((3, 6, 2))
    padded[1, :4] = square
    c = scm.shape_contexts(padded, lengths=np.array([0, 4, 0]), closed=np.array([False, True, False]),
                           config=CFG)
    np.testing.assert_array_equal(np.asarray(a.hist), np.asarray(c.hist))
    with pytest.raises(ValueError, match="closed must be"):
        scm.shape_contexts([square], closed=np.array([True, False]))


@pytest.mark.parametrize("angle", [0.0, math.pi / 4, math.pi / 2, 1.0])
def test_straight_edges_do_not_sit_on_angle_bin_edges(angle):
    """Samples along one straight edge lie exactly along the tangent: mid-bin, so a rotated
    rectangle keeps its histograms in float32 but for a few symmetric pairs (exactly 45 deg
    apart, on a bin edge); with bin edges on the tangent 5-12 % of the pairs moved."""
    rect = np.array([[0.0, 0.0], [80.0, 0.0], [80.0, 30.0], [0.0, 30.0], [0.0, 0.0]])
    c, s = math.cos(angle), math.sin(angle)
    moved = (rect - [40.0, 15.0]) @ np.array([[c, -s], [s, c]]).T + [100.0, 100.0]
    a = np.asarray(scm.shape_contexts([rect], config=CFG).hist)
    b = np.asarray(scm.shape_contexts([moved], config=CFG).hist)
    n = CFG.n_samples
    assert np.abs(a - b).sum() * (n - 1) / 2 <= 0.005 * n * (n - 1)
