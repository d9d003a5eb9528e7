"""Grouping: small groups (given neighbours or radius rule), large groups, group-level minima."""

import numpy as np
import pytest

from tests.helpers import random_primitives
from mjxgrasp.erg import grouping
from mjxgrasp.config import default_config
from mjxgrasp.io import make_primitives
from mjxgrasp.erg.relations import relations_numpy

CFG = default_config()


def _components_bruteforce(small):
    """Large groups by repeated merging of overlapping member sets (the paper's definition)."""
    sets = [set(int(k) for k in row if k >= 0) for row in small]
    merged = True
    while merged:
        merged = False
        for a in range(len(sets)):
            for b in range(a + 1, len(sets)):
                if sets[a] and sets[b] and sets[a] & sets[b]:
                    sets[a] |= sets[b]
                    sets[b] = set()
                    merged = True
    return [s for s in sets if s]


def _prims_with_neighbors(nb):
    n = len(nb)
    rng = np.random.default_rng(0)
    p = random_primitives(rng, n)
    return make_primitives(position=p.position, direction=p.direction, phase=p.phase,
                           color=p.color, xy=p.xy, theta=p.theta, neighbors=nb)


def test_large_groups_from_given_neighbours():
    nb = np.full((12, 2), -1)
    nb[0] = [1, -1]; nb[1] = [0, 2]; nb[2] = [1, 3]; nb[3] = [2, 3]  # chain 0-3 (self ignored)
    nb[4] = [5, -1]  # pair 4-5: too small
    nb[6] = [7, -1]; nb[8] = [7, -1]; nb[9] = [8, -1]; nb[10] = [11, 9]  # asymmetric chain 6-11
    g = grouping.group(_prims_with_neighbors(nb), None, CFG.replace(min_group_size=3))
    np.testing.assert_array_equal(g.large, [0, 0, 0, 0, -1, -1, 1, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(g.size, [4, 6])
    assert g.small[3].tolist() == [3, 2, -1]
    assert g.n_groups == 2


def test_large_groups_match_bruteforce_merging():
    rng = np.random.default_rng(7)
    for trial in range(5):
        n = 60
        nb = np.where(rng.random((n, 3)) < 0.35, rng.integers(0, n, (n, 3)), -1)
        g = grouping.group(_prims_with_neighbors(nb), None, CFG.replace(min_group_size=1))
        comps = _components_bruteforce(g.small)
        assert len(comps) == g.n_groups
        for comp in comps:
            labels = {int(g.large[k]) for k in comp}
            assert len(labels) == 1
            assert g.size[labels.pop()] == len(comp)
        # drop rule
        g3 = grouping.group(_prims_with_neighbors(nb), None, CFG.replace(min_group_size=3))
        kept = sorted(sorted(c) for c in comps if len(c) >= 3)
        got = sorted(sorted(np.flatnonzero(g3.large == k).tolist()) for k in range(g3.n_groups))
        assert got == kept
        firsts = [np.flatnonzero(g3.large == k).min() for k in range(g3.n_groups)]
        assert firsts == sorted(firsts)  # numbered by smallest member


def test_radius_rule_uses_distance_and_collinearity():
    # two parallel horizontal lines 3 px apart (within the radius, but side by side: not
    # collinear), primitives 5 px apart along each, and one far-away primitive
    xa = np.arange(0, 50, 5.0)
    xy = np.concatenate([np.stack([xa, np.full_like(xa, 100)], 1),
                         np.stack([xa + 2.5, np.full_like(xa, 103)], 1), [[400, 400]]])
    n = xy.shape[0]
    p0 = random_primitives(np.random.default_rng(1), n)
    p = make_primitives(position=p0.position, direction=p0.direction, phase=p0.phase,
                        color=p0.color, xy=xy, theta=np.zeros(n))
    rel = relations_numpy(p, CFG)
    g = grouping.group(p, rel, CFG.replace(min_group_size=3))
    assert g.n_groups == 2
    np.testing.assert_array_equal(g.large[:10], 0)
    np.testing.assert_array_equal(g.large[10:20], 1)
    assert g.large[20] == -1


def test_radius_rule_matches_loops():
    rng = np.random.default_rng(8)
    p = random_primitives(rng, 80)
    p = make_primitives(position=p.position, direction=p.direction, phase=p.phase,
                        color=p.color, xy=rng.uniform(0, 60, (80, 2)), theta=p.theta)
    rel = relations_numpy(p, CFG)
    cfg = CFG.replace(col_min=0.7)
    small = grouping.small_groups(p, rel, cfg)
    for i in range(80):
        want = [j for j in range(80) if j != i and np.hypot(*(p.xy[i] - p.xy[j])) <= cfg.group_radius_px
                and rel.col[i, j] >= cfg.col_min]
        got = [int(k) for k in small[i, 1:] if k >= 0]
        assert small[i, 0] == i and got == want


def test_radius_rule_needs_relations():
    p = random_primitives(np.random.default_rng(0), 5)
    with pytest.raises(ValueError, match="radius rule"):
        grouping.small_groups(p, None, CFG)


def test_group_min_matches_loops():
    rng = np.random.default_rng(9)
    n = 25
    vals = rng.random((n, n))
    small = np.concatenate([np.arange(n)[:, None], np.where(rng.random((n, 3)) < 0.5,
                                                            rng.integers(0, n, (n, 3)), -1)], 1)
    got = grouping.group_min(vals, small)
    for i in range(n):
        for j in range(n):
            gi = [k for k in small[i] if k >= 0]
            gj = [k for k in small[j] if k >= 0]
            assert got[i, j] == min(vals[a, b] for a in gi for b in gj)
