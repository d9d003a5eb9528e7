"""ivc.planes: the plane search of IVC sec. 6 against independent fits (Open3D, sklearn, SciPy).

Synthetic wireframes are sampled along the edges of boxes and tilted rectangles (one contour per
edge, 5 mm apart, Gaussian noise), with false matches (edges pushed 10-40 cm along the viewing
ray, as a stereo mismatch does) and scattered points (short contours of 5 random points).
"""

import math

import jax
import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation
from sklearn.linear_model import LinearRegression, RANSACRegressor

from mjxgrasp.ivc import planes as pl

CFG = pl.default_config()
VIEW = np.array([0.5, -0.4, 0.6])  # a camera position, m: false matches move along its rays
BOX = (0.06, 0.15, 0.21)  # m, along x, y, z; standing on the table (z = 0)


# ---------------------------------------------------------------------------- synthetic data

def box_edges(size=BOX, centre=(0.0, 0.0)):
    """The 12 edges (a, b) of an axis-aligned box on the table."""
    sx, sy, sz = size
    corners = np.array([[x, y, z] for x in (centre[0] - sx / 2, centre[0] + sx / 2)
                        for y in (centre[1] - sy / 2, centre[1] + sy / 2) for z in (0.0, sz)])
    return [(corners[a], corners[b]) for a in range(8) for b in range(a + 1, 8)
            if (a ^ b).bit_count() == 1]


def box_faces(size=BOX, centre=(0.0, 0.0)):
    """(normal, offset) of the 6 faces, outward normals, n . x = offset."""
    sx, sy, sz = size
    cx, cy = centre
    return [(np.array(n, float), o) for n, o in
            (((1, 0, 0), cx + sx / 2), ((-1, 0, 0), -(cx - sx / 2)), ((0, 1, 0), cy + sy / 2),
             ((0, -1, 0), -(cy - sy / 2)), ((0, 0, 1), sz), ((0, 0, -1), 0.0))]


def rect_edges(centre, rotation, size=(0.12, 0.08)):
    """The 4 edges of a rectangle in the plane z' = 0 of `rotation`, centred at `centre`."""
    hx, hy = size[0] / 2, size[1] / 2
    local = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]])
    c = local @ rotation.T + centre
    return [(c[k], c[(k + 1) % 4]) for k in range(4)]


def wireframe(edges, rng, spacing=0.005, noise=0.001, n_false=0, n_scatter=0,
              scatter_box=((-0.3, -0.3, 0.0), (0.3, 0.3, 0.5))):
    """Sample edges as contours; add false-match contours and scattered 5-point contours.

    Returns points (P, 3), contour (P,), real (P,) bool (on a true edge).
    """
    pts, cid = [], []

    def sample(a, b):
        n = max(round(np.linalg.norm(b - a) / spacing), 2)
        return a + ((np.arange(n) + 0.5) / n)[:, None] * (b - a)

    for a, b in edges:
        pts.append(sample(a, b))
    n_real = sum(len(q) for q in pts)
    for _ in range(n_false):
        a, b = edges[rng.integers(len(edges))]
        q = sample(a, b)
        ray = VIEW - q.mean(axis=0)
        pts.append(q + rng.uniform(0.1, 0.4) * rng.choice([-1.0, 1.0]) * ray / np.linalg.norm(ray))
    if n_scatter:
        q = rng.uniform(*scatter_box, size=(n_scatter, 3))
        pts.extend(np.array_split(q, max(n_scatter // 5, 1)))
    cid = np.concatenate([np.full(len(q), k) for k, q in enumerate(pts)])
    pts = np.concatenate(pts)
    pts = pts + rng.normal(0.0, noise, pts.shape)
    return pts, cid, np.arange(len(pts)) < n_real


def cues(rng, real, every=7):
    """Grasp probabilities (0.5 +- 0.1, no hint of which points are real) and local maxima:
    one point in `every`, nine in ten of them on real edges (the SVM fires on object edges)."""
    p = real.size
    prob = np.clip(0.5 + rng.normal(0.0, 0.1, p), 0.0, 1.0)
    n = max(p // every, 1)
    n_real = min(round(0.9 * n), int(real.sum()))
    is_max = np.zeros(p, bool)
    is_max[rng.permutation(np.flatnonzero(real))[:n_real]] = True
    is_max[rng.permutation(np.flatnonzero(~real))[: n - n_real]] = True
    return prob, is_max


def angle_deg(n, m):
    return math.degrees(math.acos(min(abs(float(np.dot(n, m))), 1.0)))


def matches(normal, centre, plane, max_deg=3.0, max_off=0.003):
    n, o = plane
    return angle_deg(normal, n) < max_deg and abs(float(n @ centre) - o) < max_off


# ---------------------------------------------------------------------------- pieces

def test_fit_plane_is_the_orthogonal_least_squares_plane():
    """PCA refit vs SciPy least_squares on the orthogonal distances (independent solver)."""
    rng = np.random.default_rng(1)
    rot = Rotation.from_euler("xyz", [35, -20, 10], degrees=True).as_matrix()
    x = np.c_[rng.uniform(-0.1, 0.1, (200, 2)), rng.normal(0, 0.002, 200)] @ rot.T + [0.1, 0.2, 0.3]
    n, c, lam, vec = pl.fit_plane(x)

    def resid(v):
        th, ph, d = v
        m = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        return x @ m - d

    n0 = rot[:, 2] + np.array([0.05, -0.03, 0.02])  # start off the truth
    th0, ph0 = math.acos(n0[2] / np.linalg.norm(n0)), math.atan2(n0[1], n0[0])
    sol = least_squares(resid, [th0, ph0, float(n0 @ x.mean(0)) / np.linalg.norm(n0)], xtol=1e-14,
                        ftol=1e-14, gtol=1e-14)
    th, ph, d = sol.x
    m = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
    assert angle_deg(n, m) < 1e-4
    assert abs(abs(float(n @ c)) - abs(d)) < 1e-8
    assert lam[0] >= lam[1] >= lam[2] >= 0
    np.testing.assert_allclose(vec.T @ vec, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.cross(vec[:, 0], vec[:, 1]), vec[:, 2], atol=1e-12)
    np.testing.assert_allclose(lam, np.linalg.eigvalsh(np.cov(x.T, bias=True))[::-1], rtol=1e-9)


def test_support_eq1_by_hand():
    """Four points at known distances from z = 0; w(d) = 2 - 2 / (1 + exp(-d / s)) by hand."""
    s = 0.005
    pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.005], [0.0, 0.1, -0.01], [0.2, 0.2, 0.1]])
    prob = np.array([1.0, 0.5, 0.2, 0.9])
    lam = np.array([[0.01, 0.005, 1e-6]])
    w = [2 - 2 / (1 + math.exp(-abs(z) / s)) for z in pts[:, 2]]
    assert w[0] == 1.0 and abs(w[1] - 0.5378828427399903) < 1e-12
    want = sum(wi * pi for wi, pi in zip(w, prob)) / (0.01 + 0.005)
    got = pl.plane_support(pts, prob, [[0, 0, 1.0]], [[0.3, -0.2, 0.0]], lam, s)
    assert got.shape == (1,)
    assert abs(got[0] - want) < 1e-9 * want
    # flipping the normal and moving the centre within the plane change nothing
    got2 = pl.plane_support(pts, prob, [[0, 0, -1.0]], [[-1.0, 2.0, 0.0]], lam, s)
    assert abs(got2[0] - want) < 1e-9 * want


def test_config_validation():
    with pytest.raises(ValueError, match="tau"):
        pl.PlaneConfig(tau=-0.001)
    with pytest.raises(ValueError, match="p2_min"):
        pl.PlaneConfig(p2_min=0.05, p2_max=0.03)
    with pytest.raises(ValueError, match="accept_frac"):
        pl.PlaneConfig(accept_frac=1.5)
    with pytest.raises(ValueError, match="ransac_iters"):
        pl.PlaneConfig(ransac_iters=0)
    with pytest.raises(ValueError, match="unknown PlaneConfig field"):
        CFG.replace(tua=0.01)
    assert CFG.replace(tau=0.004).tau == 0.004


# ---------------------------------------------------------------------------- recovery

def _tilted_scene(rng, outlier_frac):
    """A 12 x 8 cm rectangle tilted 30 deg, plus outliers making up `outlier_frac` of points."""
    rot = Rotation.from_euler("xyz", [30, 0, 25], degrees=True).as_matrix()
    centre = np.array([0.02, -0.01, 0.12])
    edges = rect_edges(centre, rot)
    n_real = sum(max(round(np.linalg.norm(b - a) / 0.005), 2) for a, b in edges)
    n_out = round(n_real * outlier_frac / (1 - outlier_frac))
    # about half of the outliers as false-match contours (copies of the edges pushed along the
    # viewing ray), the rest scattered
    n_false = max(n_out // 2 // 20, 1)
    pts, cid, real = wireframe(edges, rng, n_false=n_false, n_scatter=0)
    n_scatter = n_out - int((~real).sum())
    sc = rng.uniform((-0.3, -0.3, 0.0), (0.3, 0.3, 0.5), (n_scatter, 3))
    pts = np.concatenate((pts, sc))
    cid = np.concatenate((cid, cid.max() + 1 + np.arange(n_scatter) // 5))
    real = np.concatenate((real, np.zeros(n_scatter, bool)))
    return pts, cid, real, rot[:, 2], float(rot[:, 2] @ centre)


@pytest.mark.parametrize("outlier_frac", [0.3, 0.5])
def test_recovers_tilted_plane_and_agrees_with_sklearn_ransac(outlier_frac):
    rng = np.random.default_rng(int(outlier_frac * 10))
    pts, cid, real, n_true, o_true = _tilted_scene(rng, outlier_frac)
    assert abs((~real).mean() - outlier_frac) < 0.03
    prob, is_max = cues(rng, real)
    planes = pl.find_planes(pts, cid, prob, is_max, rng=0)
    assert planes.q >= 1
    best = int(np.argmax([abs(planes.normal[q] @ n_true) for q in range(planes.q)]))
    n, c = planes.normal[best], planes.centre[best]
    assert angle_deg(n, n_true) < 1.0
    assert abs(abs(float(n @ c)) - abs(o_true)) < 0.0015
    assert best == 0  # the rectangle is also the best supported plane
    # oracle: scikit-learn's RANSAC of z = f(x, y) (the plane is 30 deg from horizontal)
    reg = RANSACRegressor(LinearRegression(), residual_threshold=CFG.tau * abs(n_true[2]),
                          max_trials=2000, random_state=0).fit(pts[:, :2], pts[:, 2])
    gx, gy = reg.estimator_.coef_
    m = np.array([-gx, -gy, 1.0]) / math.hypot(gx, gy, 1.0)
    assert angle_deg(n, m) < 1.0
    assert abs(abs(float(n @ c)) - abs(reg.estimator_.intercept_ * m[2])) < 0.0015


@pytest.mark.parametrize("outlier_frac", [0.3, 0.5])
def test_agrees_with_open3d_segment_plane(outlier_frac):
    o3d = pytest.importorskip("open3d")
    rng = np.random.default_rng(int(outlier_frac * 10))
    pts, cid, real, _n_true, _o_true = _tilted_scene(rng, outlier_frac)
    prob, is_max = cues(rng, real)
    planes = pl.find_planes(pts, cid, prob, is_max, rng=0)
    o3d.utility.random.seed(0)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    (a, b, cc, d), inl = cloud.segment_plane(distance_threshold=CFG.tau, ransac_n=3,
                                             num_iterations=2000)
    m = np.array([a, b, cc]) / np.linalg.norm([a, b, cc])
    assert angle_deg(planes.normal[0], m) < 1.0
    offset = abs(d) / np.linalg.norm([a, b, cc])
    assert abs(abs(float(planes.normal[0] @ planes.centre[0])) - offset) < 0.0015
    # the same points, mostly: Open3D has no contour rule, so it may take stray points
    ours = set(np.flatnonzero(planes.inlier[0]))
    theirs = {int(i) for i in inl}
    assert len(ours & theirs) >= 0.9 * len(ours)


# ---------------------------------------------------------------------------- the box

def _box(seed, noise=0.001):
    rng = np.random.default_rng(seed)
    pts, cid, real = wireframe(box_edges(), rng, noise=noise, n_false=4, n_scatter=100)
    prob, is_max = cues(rng, real)
    return pts, cid, real, prob, is_max


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_box_top_two_planes_are_faces(seed):
    pts, cid, real, prob, is_max = _box(seed)
    assert (~real).mean() > 0.2  # false matches and scatter are a real share of the points
    planes = pl.find_planes(pts, cid, prob, is_max, rng=seed)
    faces = box_faces()
    for q in range(2):
        assert any(matches(planes.normal[q], planes.centre[q], f) for f in faces), q
    # normals point away from the mean of all points: outward for the faces (the box is the
    # bulk of the points), so the matching face has the same sign
    for q in range(2):
        f = max(faces, key=lambda f: planes.normal[q] @ f[0])
        assert planes.normal[q] @ f[0] > 0.99
    found = [sum(matches(planes.normal[q], planes.centre[q], f) for q in range(planes.q))
             for f in faces]
    assert sum(k > 0 for k in found) >= 4
    assert max(found) == 1  # no face twice: duplicates removed


def test_duplicates_exist_before_removal_and_not_after():
    """The same search without the duplicate rule (dup_angle_deg = 0) finds a face twice."""
    seen = 0
    for seed in range(3):
        pts, cid, _real, prob, is_max = _box(seed)
        raw = pl.find_planes(pts, cid, prob, is_max, rng=seed, cfg=CFG.replace(dup_angle_deg=0.0))
        final = pl.find_planes(pts, cid, prob, is_max, rng=seed)
        for f in box_faces():
            k_raw = sum(matches(raw.normal[q], raw.centre[q], f) for q in range(raw.q))
            k_fin = sum(matches(final.normal[q], final.centre[q], f) for q in range(final.q))
            seen += k_raw > 1
            assert k_fin <= 1
        # removal only drops planes: the kept ones are rows of the raw search, same order
        rows = [int(np.flatnonzero(np.all(raw.inlier == final.inlier[q], axis=1))[0])
                for q in range(final.q)]
        assert rows == sorted(rows)
        np.testing.assert_array_equal(raw.support[rows], final.support)
    assert seen >= 1


def test_degenerate_single_edge_plane_is_dropped():
    """A straight 30 cm edge plus a 6-point stub 2 cm off it: their plane is a line, dropped."""
    rng = np.random.default_rng(3)
    edge = np.c_[np.linspace(0, 0.3, 60), np.zeros(60), np.full(60, 0.1)]
    stub = np.c_[np.linspace(0.14, 0.165, 6), np.full(6, 0.02), np.full(6, 0.1)]
    pts = np.concatenate((edge, stub)) + rng.normal(0, 0.0005, (66, 3))
    cid = np.r_[np.zeros(60, int), np.ones(6, int)]
    prob = np.full(66, 0.5)
    is_max = np.zeros(66, bool)
    is_max[::5] = True
    kept = pl.find_planes(pts, cid, prob, is_max, rng=0)
    assert kept.q == 0
    loose = pl.find_planes(pts, cid, prob, is_max, rng=0,
                           cfg=CFG.replace(min_ratio=0.0, min_width_sd=0.0))
    assert loose.q >= 1  # the plane exists; only the degeneracy rules remove it
    assert loose.eigenvalues[0, 1] / loose.eigenvalues[0, 0] < CFG.min_ratio
    few = pl.find_planes(pts, cid, prob, is_max, rng=0,
                         cfg=CFG.replace(min_ratio=0.0, min_inliers=70, min_width_sd=0.0))
    assert few.q == 0


def test_a_plane_of_small_extension_is_dropped():
    """Two 4 cm edges 11 mm apart (a sliver, sqrt(lambda2) = 5.5 mm < min_width_sd): degenerate."""
    rng = np.random.default_rng(4)
    x = np.linspace(0, 0.04, 30)
    pts = np.concatenate([np.c_[x, np.zeros(30), np.full(30, 0.1)],
                          np.c_[x, np.full(30, 0.011), np.full(30, 0.1)]])
    pts += rng.normal(0, 0.0003, pts.shape)
    cid = np.repeat([0, 1], 30)
    prob = np.full(60, 0.5)
    is_max = np.zeros(60, bool)
    is_max[::6] = True
    assert pl.find_planes(pts, cid, prob, is_max, rng=0).q == 0
    kept = pl.find_planes(pts, cid, prob, is_max, rng=0, cfg=CFG.replace(min_width_sd=0.0))
    assert kept.q >= 1 and np.sqrt(kept.eigenvalues[0, 1]) < CFG.min_width_sd


# ---------------------------------------------------------------------------- bundle invariants

def test_planes_bundle_invariants_and_support_recomputed():
    pts, cid, _real, prob, is_max = _box(0)
    planes = pl.find_planes(pts, cid, prob, is_max, rng=0)
    q, p = planes.q, pts.shape[0]
    assert planes.normal.shape == (q, 3) and planes.centre.shape == (q, 3)
    assert planes.eigenvalues.shape == (q, 3) and planes.eigenvectors.shape == (q, 3, 3)
    assert planes.extent.shape == (q, 2) and planes.inlier.shape == (q, p)
    assert planes.seed.shape == (q,) and planes.n_inliers.shape == (q,)
    assert np.all(np.diff(planes.support) <= 0)
    np.testing.assert_array_equal(planes.n_inliers, planes.inlier.sum(axis=1))
    assert np.all(is_max[planes.seed])  # proposed: every seed is a local maximum
    mean = pts.mean(axis=0)
    for k in range(q):
        x = pts[planes.inlier[k]]
        n, c = planes.normal[k], planes.centre[k]
        lam, e = planes.eigenvalues[k], planes.eigenvectors[k]
        assert abs(np.linalg.norm(n) - 1) < 1e-12
        assert n @ (c - mean) >= 0
        np.testing.assert_allclose(c, x.mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(lam, np.linalg.eigvalsh(np.cov(x.T, bias=True))[::-1],
                                   rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(e.T @ e, np.eye(3), atol=1e-9)
        np.testing.assert_allclose(e[:, 2], n, atol=1e-12)
        np.testing.assert_allclose(np.cross(e[:, 0], e[:, 1]), n, atol=1e-9)
        assert lam[1] >= CFG.min_ratio * lam[0] and planes.n_inliers[k] >= CFG.min_inliers
        assert np.all(np.abs((x - c) @ n) < 2 * CFG.tau)
        ext = np.ptp((x - c) @ e[:, :2], axis=0)
        np.testing.assert_allclose(planes.extent[k], ext, atol=1e-12)
        # eq. (1) from scratch: every point, literal weight
        d = np.abs((pts - c) @ n)
        w = 2 - 2 / (1 + np.exp(-d / CFG.weight_scale))
        want = np.sum(w * prob) / (lam[0] + lam[1])
        assert abs(planes.support[k] - want) < 1e-9 * want
    leaves = jax.tree_util.tree_leaves(planes)
    assert len(leaves) == 9  # seeds_tried is static metadata


def test_box_face_extents_ignore_scattered_points():
    """Scattered false matches touching a face plane do not widen it (min_contour_inliers)."""
    rng = np.random.default_rng(6)
    pts, cid, real = wireframe(box_edges(), rng, n_scatter=400,
                               scatter_box=((-0.3, -0.3, 0.0), (0.3, 0.3, 0.3)))
    prob, is_max = cues(rng, real)
    planes = pl.find_planes(pts, cid, prob, is_max, rng=0)
    sx, sy, sz = BOX
    want = {0: (sz, sy), 1: (sz, sy), 2: (sz, sx), 3: (sz, sx), 4: (sy, sx), 5: (sy, sx)}
    seen = 0
    for i, f in enumerate(box_faces()):
        rows = [k for k in range(planes.q) if matches(planes.normal[k], planes.centre[k], f)]
        if rows:
            seen += 1
            np.testing.assert_allclose(planes.extent[rows[0]], want[i], atol=0.006)
    assert seen >= 5
    # the stray points are there: without the contour rule some of them join a face plane
    loose = pl.find_planes(pts, cid, prob, is_max, rng=0, cfg=CFG.replace(min_contour_inliers=1))
    assert any((~real[loose.inlier[k]]).any() for k in range(loose.q))
    assert not any((~real[planes.inlier[k]]).any() for k in range(planes.q))


# ---------------------------------------------------------------------------- strategies

@pytest.mark.parametrize("strategy", pl.STRATEGIES)
def test_same_seed_same_result(strategy):
    pts, cid, _real, prob, is_max = _box(1)
    a = pl.find_planes(pts, cid, prob, is_max, rng=5, strategy=strategy)
    b = pl.find_planes(pts, cid, prob, is_max, rng=np.random.default_rng(5), strategy=strategy)
    assert a.q >= 2 and a.seeds_tried == b.seeds_tried
    for f in ("normal", "centre", "support", "eigenvalues", "eigenvectors", "extent",
              "n_inliers", "inlier", "seed"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert any(matches(a.normal[k], a.centre[k], f) for k in range(a.q) for f in box_faces())


def test_seed_orders():
    contour = np.r_[np.zeros(3, int), np.ones(5, int), np.full(2, 2)]
    prob = np.array([0.1, 0.9, 0.3, 0.5, 0.9, 0.2, 0.7, 0.4, 0.8, 0.6])
    is_max = np.zeros(10, bool)
    is_max[[0, 1, 4, 6, 9]] = True
    order, budget = pl.seed_order("proposed", contour, prob, is_max, np.random.default_rng(0))
    np.testing.assert_array_equal(order, [1, 4, 6, 9, 0])  # prob desc, ties by index
    assert budget == 5
    order, budget = pl.seed_order("longest_first", contour, prob, is_max, np.random.default_rng(0))
    np.testing.assert_array_equal(order, [3, 4, 5, 6, 7, 0, 1, 2, 8, 9])
    assert budget == 5  # as many tries as the proposed strategy
    o1, _ = pl.seed_order("random", contour, prob, is_max, np.random.default_rng(7))
    o2, _ = pl.seed_order("random", contour, prob, is_max, np.random.default_rng(7))
    np.testing.assert_array_equal(o1, o2)
    assert sorted(o1.tolist()) == list(range(10))
    _, budget = pl.seed_order("random", contour, prob, np.zeros(10, bool), np.random.default_rng(0))
    assert budget == 10
    _, budget = pl.seed_order("proposed", contour, prob, is_max, np.random.default_rng(0),
                              CFG.replace(seed_budget=2))
    assert budget == 2


def test_strategies_differ_in_seeds():
    pts, cid, _real, prob, is_max = _box(2)
    res = {s: pl.find_planes(pts, cid, prob, is_max, rng=0, strategy=s) for s in pl.STRATEGIES}
    assert all(r.q >= 1 for r in res.values())
    assert np.all(is_max[res["proposed"].seed])
    assert not np.all(is_max[res["random"].seed]) or not np.all(is_max[res["longest_first"].seed])
    # the proposed search tries no more seeds than there are local maxima
    assert res["proposed"].seeds_tried <= is_max.sum()


def test_no_local_maxima_gives_no_proposed_planes():
    pts, cid, _real, prob, is_max = _box(0)
    none = pl.find_planes(pts, cid, prob, np.zeros_like(is_max), rng=0)
    assert none.q == 0 and none.inlier.shape == (0, pts.shape[0]) and none.seeds_tried == 0


# ---------------------------------------------------------------------------- bad input

def test_bad_input_raises_clear_errors():
    pts, cid, _real, prob, is_max = _box(0)
    with pytest.raises(ValueError, match="empty wireframe"):
        pl.find_planes(np.zeros((0, 3)), np.zeros(0, int), np.zeros(0), np.zeros(0, bool), rng=0)
    bad = pts.copy()
    bad[[3, 17]] = np.nan
    with pytest.raises(ValueError, match=r"NaN or inf at rows \[3, 17\]"):
        pl.find_planes(bad, cid, prob, is_max, rng=0)
    with pytest.raises(ValueError, match=r"points must have shape \(P, 3\)"):
        pl.find_planes(pts[:, :2], cid, prob, is_max, rng=0)
    with pytest.raises(ValueError, match="prob must have shape"):
        pl.find_planes(pts, cid, prob[:-1], is_max, rng=0)
    with pytest.raises(ValueError, match="contour must have shape"):
        pl.find_planes(pts, cid[:, None], prob, is_max, rng=0)
    with pytest.raises(ValueError, match=r"prob must be in \[0, 1\]"):
        pl.find_planes(pts, cid, prob * 2 + 0.5, is_max, rng=0)
    with pytest.raises(ValueError, match="is_local_max must be bool"):
        pl.find_planes(pts, cid, prob, is_max.astype(int), rng=0)
    split = cid.copy()
    split[:3] = cid[-1]
    with pytest.raises(ValueError, match="consecutive"):
        pl.find_planes(pts, split, prob, is_max, rng=0)
    with pytest.raises(ValueError, match="unknown seeding strategy"):
        pl.find_planes(pts, cid, prob, is_max, rng=0, strategy="best")


# ---------------------------------------------------------------------------- larger inputs

def test_search_on_3000_points():
    """Four boxes, 2.5 mm spacing and clutter (~3000 points): faces are found (its speed is
    benchmarks/ivc.py's business)."""
    rng = np.random.default_rng(4)
    edges, faces = [], []
    for c in ((-0.25, -0.2), (0.2, -0.15), (-0.15, 0.25), (0.25, 0.25)):
        size = tuple(rng.uniform(0.06, 0.2, 3))
        edges += box_edges(size, c)
        faces += box_faces(size, c)[:5]  # the bottoms lie on the table
    pts, cid, real = wireframe(edges, rng, spacing=0.0025, n_false=6, n_scatter=300)
    prob, is_max = cues(rng, real, every=10)
    assert 2500 <= pts.shape[0] <= 3500
    planes = pl.find_planes(pts, cid, prob, is_max, rng=0)
    assert planes.q >= 8
    found = sum(any(matches(planes.normal[q], planes.centre[q], f) for q in range(planes.q))
                for f in faces)
    assert found >= 2  # of the 20 faces above the table (measured: 3; the scatter is dense)


# ---------------------------------------------------------------------------- the support plane

def _boxes_on_table(rng):
    """Two boxes on the table, each with a second ring of contour points around its foot (a
    contact line seen twice, as stereo finds it) so that the table is a plane of its own."""
    edges = box_edges(BOX, (0.0, 0.0)) + box_edges((0.10, 0.08, 0.05), (0.2, 0.05))
    feet = []
    for (sx, sy, _), (cx, cy) in ((BOX, (0.0, 0.0)), ((0.10, 0.08, 0.05), (0.2, 0.05))):
        for grow in (0.01, 0.02):
            x0, x1, y0, y1 = cx - sx / 2 - grow, cx + sx / 2 + grow, cy - sy / 2 - grow, cy + sy / 2 + grow
            c = [np.array(v, float) for v in ((x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0))]
            feet += [(c[k], c[(k + 1) % 4]) for k in range(4)]
    pts, cid, real = wireframe(edges + feet, rng)
    return pts, cid, real


def _is_table(planes, q, cfg=CFG):
    """Plane q coincides with z = 0 (the definitions of planes.py step 9)."""
    n, c = planes.normal[q], planes.centre[q]
    parallel = abs(n[2]) >= math.cos(math.radians(cfg.support_angle_deg)) and abs(c[2]) <= cfg.support_dist
    return parallel


def test_the_support_plane_is_never_returned():
    rng = np.random.default_rng(11)
    pts, cid, real = _boxes_on_table(rng)
    prob, is_max = cues(rng, real, every=5)
    table = np.array([0.0, 0.0, 1.0, 0.0])
    free = pl.find_planes(pts, cid, prob, is_max, rng=0)
    assert any(_is_table(free, q) for q in range(free.q))  # without it, the table is found
    kept = pl.find_planes(pts, cid, prob, is_max, rng=0, support=table)
    assert kept.q >= 4 and not any(_is_table(kept, q) for q in range(kept.q))
    # nor a plane made of table points (at most support_frac of any plane's inliers on it)
    on = np.abs(pts[:, 2]) <= CFG.support_dist
    assert all((kept.inlier[q] & on).sum() < CFG.support_frac * kept.n_inliers[q]
               for q in range(kept.q))
    # the boxes' tops are still there (the low box's top at 5 cm)
    for top in ((np.array([0.0, 0.0, 1.0]), BOX[2]), (np.array([0.0, 0.0, 1.0]), 0.05)):
        assert any(matches(kept.normal[q], kept.centre[q], top) for q in range(kept.q))
    # a support plane 2 cm under the table removes nothing that is there
    low = pl.find_planes(pts, cid, prob, is_max, rng=0, support=np.array([0.0, 0.0, 1.0, 0.02]))
    assert any(_is_table(low, q) for q in range(low.q))
    same = pl.find_planes(pts, cid, prob, is_max, rng=0, support=np.full(4, np.nan))
    np.testing.assert_array_equal(same.normal, free.normal)
    with pytest.raises(ValueError, match="unit vector"):
        pl.find_planes(pts, cid, prob, is_max, rng=0, support=np.array([0.0, 0.0, 2.0, 0.0]))
    with pytest.raises(ValueError, match=r"\(4,\) plane"):
        pl.find_planes(pts, cid, prob, is_max, rng=0, support=np.zeros(3))


# ---------------------------------------------------------------------------- seeded runs

def test_seeded_runs_same_seed_same_planes_other_seeds_other_samples():
    """Each run draws its own RANSAC samples: with 2 samples per pick, which one wins (and so
    the refitted plane) depends on the draw; the same seed gives the same planes."""
    rng = np.random.default_rng(5)
    pts, cid, real = wireframe(box_edges(), rng, noise=0.002)
    prob, is_max = cues(rng, real)
    cfg = CFG.replace(ransac_iters=2, refit_iters=1)
    runs = [pl.find_planes(pts, cid, prob, is_max, rng=s, cfg=cfg) for s in (0, 0, 1, 2)]
    np.testing.assert_array_equal(runs[0].normal, runs[1].normal)
    np.testing.assert_array_equal(runs[0].inlier, runs[1].inlier)
    for other in runs[2:]:
        assert other.normal.shape != runs[0].normal.shape or \
            not np.array_equal(other.normal, runs[0].normal)
