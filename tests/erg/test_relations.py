"""Relations: JAX float32 and NumPy float64 vs an independent python-loop float64 reference."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from tests.helpers import random_primitives
from mjxgrasp.erg import relations as R
from mjxgrasp.config import default_config
from mjxgrasp.io import make_primitives

CFG = default_config()


def _sub(a, b):
    return [x - y for x, y in zip(a, b)]


def _crs(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _len(a):
    return math.sqrt(_dot(a, a))


def loop_reference(p, cfg=CFG):
    """Per-pair python floats, written from docs/readings.md sec. 2 by another route: the sine between the
    normals from the paper's projection (|proj_{n_j} n_i| / |n_i| = |cos|), alpha by acos."""
    n = p.position.shape[0]
    cop = np.zeros((n, n)); col = np.zeros((n, n)); coc = np.zeros((n, n))
    ok = np.zeros((n, n), dtype=bool)
    pos = p.position.tolist(); dr = p.direction.tolist(); xy = p.xy.tolist()
    th = p.theta.tolist(); colr = p.color.tolist()
    for i in range(n):
        for j in range(n):
            v = _sub(pos[i], pos[j])
            lv = _len(v)
            if lv < cfg.eps_dist_m:
                cop[i, j], ok[i, j] = 1.0, False
            else:
                ni, nj = _crs(dr[i], v), _crs(dr[j], v)
                li, lj = _len(ni) / lv, _len(nj) / lv
                if li < cfg.eps_sin or lj < cfg.eps_sin:
                    cop[i, j] = 1.0
                    ok[i, j] = not (li < cfg.eps_sin and lj < cfg.eps_sin)
                else:
                    c = abs(_dot(ni, nj)) / (_len(ni) * _len(nj))
                    cop[i, j] = 1.0 - math.sqrt(max(0.0, 1.0 - c * c))
                    ok[i, j] = True
            oi = [math.cos(th[i]), math.sin(th[i])]
            oj = [math.cos(th[j]), math.sin(th[j])]
            w = [xy[j][0] - xy[i][0], xy[j][1] - xy[i][1]]
            lw = math.hypot(*w)
            if lw < cfg.eps_px:
                a = math.acos(min(1.0, abs(oi[0] * oj[0] + oi[1] * oj[1])))
                ai = aj = a
            else:
                ai = math.acos(min(1.0, abs(oi[0] * w[0] + oi[1] * w[1]) / lw))
                aj = math.acos(min(1.0, abs(oj[0] * w[0] + oj[1] * w[1]) / lw))
            col[i, j] = 1.0 - abs(math.sin((ai + aj) / 2))

            def facing(k, o, to):
                if lw < cfg.eps_px:
                    return colr[k][1]
                s = (o[0] * to[1] - o[1] * to[0]) / lw
                if abs(s) <= cfg.eps_sin:
                    return colr[k][1]
                return colr[k][0] if s > 0 else colr[k][2]

            ci = facing(i, oi, w)
            cj = facing(j, oj, [-w[0], -w[1]])
            coc[i, j] = max(0.0, 1.0 - _len(_sub(ci, cj)) / math.sqrt(3.0))
    return cop, col, coc, ok


def test_jax_and_numpy_match_loop_reference():
    rng = np.random.default_rng(1)
    p = random_primitives(rng, 37)
    ref = loop_reference(p)
    jx = R.to_numpy(R.relations(p, CFG.replace(chunk_size=8)))  # 37 rows: padded last block
    npy = R.relations_numpy(p, CFG.replace(chunk_size=10))
    for k, name in enumerate(("cop", "col", "coc")):
        np.testing.assert_allclose(getattr(npy, name), ref[k], atol=1e-9, err_msg=name)
        np.testing.assert_allclose(getattr(jx, name), ref[k], atol=2e-4, err_msg=name)
    np.testing.assert_array_equal(npy.plane_ok, ref[3])
    np.testing.assert_array_equal(jx.plane_ok, ref[3])
    assert jx.cop.shape == (37, 37) and np.asarray(R.relations(p).cop).dtype == np.float32


def test_chunk_size_does_not_change_result():
    rng = np.random.default_rng(2)
    p = random_primitives(rng, 37)
    a = R.to_numpy(R.relations(p, CFG.replace(chunk_size=8)))
    b = R.to_numpy(R.relations(p, CFG.replace(chunk_size=512)))
    for name in ("cop", "col", "coc", "plane_ok"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-6)


N_PROP = 12  # fixed size: one compilation for all examples


@st.composite
def prim_sets(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    return random_primitives(np.random.default_rng(seed), N_PROP)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(prim_sets())
def test_symmetric_and_in_unit_range(p):
    rel = R.to_numpy(R.relations(p, CFG))
    for name in ("cop", "col", "coc"):
        m = getattr(rel, name)
        assert np.isfinite(m).all()
        assert (m >= 0).all() and (m <= 1).all(), name
        np.testing.assert_allclose(m, m.T, atol=1e-6, err_msg=name)
    np.testing.assert_array_equal(rel.plane_ok, rel.plane_ok.T)
    assert not rel.plane_ok.diagonal().any()  # a primitive with itself defines no plane


@settings(max_examples=30, deadline=None, derandomize=True)
@given(prim_sets(), st.integers(0, 2**31 - 1),
       st.tuples(*[st.floats(-2, 2)] * 3))
def test_cop_invariant_under_rigid_motion(p, seed, t):
    rot = Rotation.random(random_state=seed).as_matrix()
    q = make_primitives(position=p.position @ rot.T + np.asarray(t), direction=p.direction @ rot.T,
                        phase=p.phase, color=p.color, xy=p.xy, theta=p.theta,
                        viewpoint=rot @ p.viewpoint + np.asarray(t))
    a, b = R.to_numpy(R.relations(p, CFG)), R.to_numpy(R.relations(q, CFG))
    np.testing.assert_allclose(a.cop, b.cop, atol=5e-4)
    np.testing.assert_array_equal(a.plane_ok, b.plane_ok)
    np.testing.assert_array_equal(a.col, b.col)  # 2D parents unchanged


@settings(max_examples=25, deadline=None, derandomize=True)
@given(prim_sets(), st.floats(0, 2 * np.pi), st.tuples(st.floats(-100, 100), st.floats(-100, 100)))
def test_col_coc_invariant_under_image_rotation(p, ang, t):
    c, s = np.cos(ang), np.sin(ang)
    rot = np.array([[c, -s], [s, c]])
    # theta is taken mod pi: where it wraps, the orientation vector flips and so do the
    # left / right colour slots
    flip = (np.floor((p.theta + ang) / np.pi) % 2).astype(bool)
    color = np.where(flip[:, None, None], p.color[:, ::-1, :], p.color)
    q = make_primitives(position=p.position, direction=p.direction, phase=p.phase, color=color,
                        xy=p.xy @ rot.T + np.asarray(t), theta=np.mod(p.theta + ang, np.pi),
                        viewpoint=p.viewpoint)
    a, b = R.relations_numpy(p, CFG), R.relations_numpy(q, CFG)
    np.testing.assert_allclose(a.col, b.col, atol=1e-9)
    np.testing.assert_allclose(a.coc, b.coc, atol=1e-9)


def _pair(pos, dirs, xy=((0, 0), (10, 0)), theta=(0.0, 0.0), color=None):
    color = np.full((2, 3, 3), 0.5) if color is None else color
    d = np.asarray(dirs, float)
    return make_primitives(position=pos, direction=d / np.linalg.norm(d, axis=1, keepdims=True),
                           phase=[0, 0], color=color, xy=xy, theta=theta)


@pytest.mark.parametrize("impl", [R.relations, R.relations_numpy])
def test_degenerate_pairs(impl):
    # coincident 3D points: cop 1, no plane
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [0, 1, 0]])))
    assert r.cop[0, 1] == 1.0 and not r.plane_ok[0, 1]
    # one direction along the joining line: coplanar with the other's plane, plane defined
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[1, 0, 0], [0, 0.3, 1]])))
    assert r.cop[0, 1] == 1.0 and r.plane_ok[0, 1]
    # both along the joining line: collinear, plane undefined
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[1, 0, 0], [-1, 0, 0]])))
    assert r.cop[0, 1] == 1.0 and not r.plane_ok[0, 1]
    # perpendicular planes: cop 0
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 0, 1]])))
    assert r.cop[0, 1] == pytest.approx(0.0, abs=1e-6) and r.plane_ok[0, 1]
    # coincident 2D points: the other orientation replaces the joining line
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 0, 1]],
                              xy=((5, 5), (5, 5)), theta=(0.0, np.pi / 3))))
    assert r.col[0, 1] == pytest.approx(1 - np.sin(np.pi / 3), abs=1e-6)
    # 2D collinear along x: col 1; orientation perpendicular to joining line on both: col 0
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 0, 1]], theta=(0.0, np.pi))))
    assert r.col[0, 1] == pytest.approx(1.0, abs=1e-6)
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 0, 1]],
                              theta=(np.pi / 2, np.pi / 2))))
    assert r.col[0, 1] == pytest.approx(0.0, abs=1e-6)
    for m in (r.cop, r.col, r.coc):
        assert np.isfinite(m).all()


@pytest.mark.parametrize("impl", [R.relations, R.relations_numpy])
def test_cocolority_uses_facing_sides(impl):
    red, green, blue = [1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]
    # two vertical edges side by side in the image (theta = pi/2, orientation (0, 1)):
    # primitive 0 at x=0, primitive 1 at x=10. orient (0,1) x (10,0) = -10 < 0 -> 0's right side
    # faces 1; orient (0,1) x (-10,0) = +10 > 0 -> 1's left side faces 0.
    color = np.array([[green, red, red], [green, red, red]])
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 1, 0]],
                              theta=(np.pi / 2, np.pi / 2), color=color)))
    assert r.coc[0, 1] == pytest.approx(1.0 - np.sqrt(2) / np.sqrt(3), abs=1e-6)  # red vs green
    color = np.array([[green, red, blue], [blue, red, green]])
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 1, 0]],
                              theta=(np.pi / 2, np.pi / 2), color=color)))
    assert r.coc[0, 1] == pytest.approx(1.0, abs=1e-6)  # blue faces blue
    # on each other's line: middle colours are compared (all side pairs would differ)
    color = np.array([[green, red, green], [blue, red, blue]])
    r = R.to_numpy(impl(_pair([[0, 0, 0], [0.1, 0, 0]], [[0, 1, 0], [0, 1, 0]],
                              theta=(0.0, 0.0), color=color)))
    assert r.coc[0, 1] == pytest.approx(1.0, abs=1e-6)


def test_never_nan_with_duplicates():
    rng = np.random.default_rng(3)
    p = random_primitives(rng, 16)
    pos = p.position.copy(); pos[5] = pos[4]; pos[7] = pos[6] + 0.1 * p.direction[6]
    d = p.direction.copy(); d[7] = d[6]
    xy = p.xy.copy(); xy[9] = xy[8]
    q = make_primitives(position=pos, direction=d, phase=p.phase, color=p.color, xy=xy, theta=p.theta)
    rel = R.to_numpy(R.relations(q, CFG))
    for m in (rel.cop, rel.col, rel.coc):
        assert np.isfinite(m).all()
    assert not rel.plane_ok[4, 5] and not rel.plane_ok[6, 7]
    ref = loop_reference(q)
    np.testing.assert_allclose(rel.cop, ref[0], atol=2e-4)
    np.testing.assert_allclose(rel.col, ref[1], atol=2e-4)
