"""EGAs: JAX float32 and NumPy float64 vs a python-loop reference of the paper's formulas."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from tests.helpers import random_primitives
from mjxgrasp.erg import egas as ega
from mjxgrasp.config import default_config
from mjxgrasp.frames import frame_matrix, rpy_to_matrix, to_numpy
from mjxgrasp.io import make_primitives, validate_grasps

CFG = default_config()


def _unit(v):
    return v / np.linalg.norm(v)


def loop_reference(p, pairs, cfg=CFG):
    """For each pair, the 8 (pair_i, pair_j, ega, p, n, a, delta, valid) of ERG sec. V.A."""
    out = []
    for i, j in pairs:
        li, lj = p.position[i], p.position[j]
        ti, tj = p.direction[i], p.direction[j]
        d = lj - li
        dd = np.linalg.norm(d)
        rows_invalid = dd < cfg.eps_dist_m
        grad = np.array([0.0, 0.0, 1.0])
        if not rows_invalid:
            n1, n2 = np.cross(ti, d), np.cross(tj, d)
            if np.linalg.norm(n1) / dd < cfg.eps_sin:
                n1 = np.zeros(3)
            if np.linalg.norm(n2) / dd < cfg.eps_sin:
                n2 = np.zeros(3)
            sw = -1.0 if n1 @ n2 < 0 else 1.0
            s = n1 + sw * n2
            if np.linalg.norm(s) == 0:
                rows_invalid = True
            else:
                grad = _unit(s)
                if grad @ (p.viewpoint - (li + d / 2)) < 0:
                    grad = -grad
        u = d / dd if dd > 0 else np.array([1.0, 0, 0])
        rows = []
        for k, (e, at_j) in enumerate(zip(ega.EGA_ORDER, ega.AT_J)):
            gi, gj = (j, i) if at_j else (i, j)
            lam = p.position[gi]
            if e in (1, 2, 5):
                n = -grad
            else:
                n = u if not at_j else -u
            if e == 1:
                t = p.direction[gi]
                perp = t - (t @ n) * n
                a = _unit(perp)
                pos = lam
            elif e in (2, 5):
                a = _unit(np.cross(n, d))
                pos = li + d / 2
            else:
                a = _unit(np.cross(n, grad))
                pos = lam if e == 3 else lam - cfg.ega4_eps * grad
            delta = {1: cfg.delta_pinch, 2: cfg.delta_closed, 3: cfg.delta_pinch,
                     4: cfg.delta_closed, 5: cfg.delta_open}[e]
            rows.append((gi, gj, e, pos, n, a, delta, not rows_invalid))
        out.extend(rows)
    return out


def _check_against_reference(g, ref, atol):
    assert g.m == len(ref)
    for k, (gi, gj, e, pos, n, a, delta, valid) in enumerate(ref):
        assert (g.pair_i[k], g.pair_j[k], g.ega[k], bool(g.valid[k])) == (gi, gj, e, valid), k
        assert g.delta[k] == pytest.approx(delta, abs=1e-7)
        if valid:
            np.testing.assert_allclose(g.position[k], pos, atol=atol, err_msg=str(k))
            np.testing.assert_allclose(g.approach[k], n, atol=atol, err_msg=str(k))
            np.testing.assert_allclose(g.normal[k], a, atol=atol, err_msg=str(k))
            np.testing.assert_allclose(rpy_to_matrix(g.rpy[k]), frame_matrix(n, a), atol=atol)


def test_egas_match_loop_reference():
    rng = np.random.default_rng(4)
    p = random_primitives(rng, 20, viewpoint=(0.1, -0.3, 0.8))
    pi, pj = ega.all_pairs(20)
    ref = loop_reference(p, zip(pi, pj))
    _check_against_reference(to_numpy(ega.egas(p, pi, pj, CFG)), ref, atol=5e-5)
    _check_against_reference(ega.egas_numpy(p, pi, pj, CFG), ref, atol=1e-9)


def test_frames_orthonormal_right_handed_and_rpy_consistent():
    rng = np.random.default_rng(5)
    p = random_primitives(rng, 30)
    pi, pj = ega.all_pairs(30)
    g = to_numpy(ega.egas(p, pi, pj, CFG))
    validate_grasps(g)
    Rm = frame_matrix(g.approach, g.normal)
    np.testing.assert_allclose(np.einsum("mji,mjk->mik", Rm, Rm), np.broadcast_to(np.eye(3), Rm.shape), atol=1e-5)
    np.testing.assert_allclose(np.linalg.det(Rm), 1.0, atol=1e-5)
    np.testing.assert_allclose(rpy_to_matrix(g.rpy), Rm, atol=1e-5)
    # EGA1/2/5 approach from the viewer's side: n points away from the viewpoint
    mid = 0.5 * (p.position[g.pair_i] + p.position[g.pair_j])
    top = np.isin(g.ega, [1, 2, 5]) & g.valid
    assert (np.sum(g.approach[top] * (p.viewpoint - mid[top]), axis=1) <= 1e-6).all()


N_PROP = 10


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1), st.integers(0, 2**31 - 1), st.tuples(*[st.floats(-1, 1)] * 3))
def test_egas_equivariant_under_rigid_motion(seed, rseed, t):
    p = random_primitives(np.random.default_rng(seed), N_PROP, viewpoint=(0.0, 0.0, 1.0))
    rot = Rotation.random(random_state=rseed).as_matrix()
    t = np.asarray(t)
    q = make_primitives(position=p.position @ rot.T + t, direction=p.direction @ rot.T,
                        phase=p.phase, color=p.color, xy=p.xy, theta=p.theta,
                        viewpoint=rot @ p.viewpoint + t)
    pi, pj = ega.all_pairs(N_PROP)
    a = to_numpy(ega.egas(p, pi, pj, CFG))
    b = to_numpy(ega.egas(q, pi, pj, CFG))
    np.testing.assert_array_equal(a.valid, b.valid)
    v = a.valid
    np.testing.assert_allclose(a.position[v] @ rot.T + t, b.position[v], atol=1e-5)
    np.testing.assert_allclose(a.approach[v] @ rot.T, b.approach[v], atol=1e-4)
    np.testing.assert_allclose(a.normal[v] @ rot.T, b.normal[v], atol=1e-4)


def _two(pos, dirs, viewpoint=(0, 0, 1)):
    d = np.asarray(dirs, float)
    return make_primitives(position=pos, direction=d / np.linalg.norm(d, axis=1, keepdims=True),
                           phase=[0, 0], color=np.full((2, 3, 3), 0.5), xy=[[0, 0], [10, 0]],
                           theta=[0, 0], viewpoint=viewpoint)


@pytest.mark.parametrize("impl", [ega.egas, ega.egas_numpy])
def test_known_geometry_on_a_table_plane(impl):
    # two edges in the plane z = 0, viewer above: plane normal +z, top-down approach -z
    p = _two([[0, 0, 0], [0.1, 0.05, 0]], [[1, 0, 0], [0, 1, 0]])
    g = to_numpy(impl(p, [0], [1], CFG))
    assert g.valid.all()
    np.testing.assert_allclose(g.approach[[0, 1, 2, 7]], np.tile([0, 0, -1.0], (4, 1)), atol=1e-6)
    np.testing.assert_allclose(np.abs(g.normal[0]), [1, 0, 0], atol=1e-6)  # EGA1 a = edge
    np.testing.assert_allclose(np.abs(g.normal[1]), [0, 1, 0], atol=1e-6)
    closing2 = np.cross(g.normal[2], g.approach[2])  # EGA2 closes along d
    np.testing.assert_allclose(np.abs(closing2), np.abs(_unit(np.array([0.1, 0.05, 0]))), atol=1e-6)
    np.testing.assert_allclose(g.position[2], [0.05, 0.025, 0], atol=1e-7)
    np.testing.assert_allclose(g.position[5], [0, 0, -CFG.ega4_eps], atol=1e-7)  # below i
    np.testing.assert_allclose(g.position[6], [0.1, 0.05, -CFG.ega4_eps], atol=1e-7)
    np.testing.assert_allclose(g.approach[3], _unit(np.array([0.1, 0.05, 0])), atol=1e-6)
    np.testing.assert_allclose(g.approach[4], -_unit(np.array([0.1, 0.05, 0])), atol=1e-6)
    assert (g.pair_i[[1, 4, 6]] == 1).all() and (g.pair_i[[0, 2, 3, 5, 7]] == 0).all()
    np.testing.assert_allclose(g.delta, [0.04, 0.04, 0.0, 0.04, 0.04, 0.0, 0.0, 0.10])
    # viewer below the plane: every normal-based quantity flips
    g2 = to_numpy(impl(_two([[0, 0, 0], [0.1, 0.05, 0]], [[1, 0, 0], [0, 1, 0]],
                                   viewpoint=(0, 0, -1)), [0], [1], CFG))
    np.testing.assert_allclose(g2.approach[0], [0, 0, 1.0], atol=1e-6)
    np.testing.assert_allclose(g2.position[5], [0, 0, CFG.ega4_eps], atol=1e-7)


@pytest.mark.parametrize("impl", [ega.egas, ega.egas_numpy])
def test_degenerate_pairs_are_invalid_and_finite(impl):
    cases = [
        ([[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [0, 1, 0]], False),  # coincident
        ([[0, 0, 0], [0.1, 0, 0]], [[1, 0, 0], [-1, 0, 0]], False),  # both on the joining line
        ([[0, 0, 0], [0.1, 0, 0]], [[1, 0, 0], [0, 1, 0]], True),  # one on the line: plane of the other
    ]
    for pos, dirs, expect in cases:
        g = to_numpy(impl(_two(pos, dirs), [0], [1], CFG))
        assert (g.valid == expect).all(), (pos, dirs)
        for f in ("position", "rpy", "approach", "normal", "delta"):
            assert np.isfinite(getattr(g, f)).all()
        validate_grasps(g)  # placeholders are proper frames too
    g = to_numpy(impl(_two(*cases[2][:2]), [0], [1], CFG))
    np.testing.assert_allclose(np.abs(g.approach[0]), [0, 0, 1], atol=1e-6)  # plane z = 0


def test_bad_pair_indices():
    p = _two([[0, 0, 0], [0.1, 0, 0]], [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="out of range"):
        ega.egas(p, [0], [2], CFG)
    with pytest.raises(ValueError, match="differ in shape"):
        ega.egas(p, [0, 1], [1], CFG)
