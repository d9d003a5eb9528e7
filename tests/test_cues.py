"""Cue filters and counts (SPEC section 4) against independent brute-force counts."""

import itertools
from math import comb

import numpy as np
import pytest

from conftest import random_primitives
from mjxgrasp import synthetic
from mjxgrasp.erg import cues as H, egas as ega, grouping
from mjxgrasp.config import default_config, parse_sets, replace
from mjxgrasp.erg.relations import relations, to_numpy

CFG = default_config()


def test_parse_cues():
    assert H.parse_cues("col+pl").name == "pl+col"
    assert H.parse_cues("GR+col+pl") == H.Cues(gr=True, pl=True, col=True)
    assert H.parse_cues("none") == H.Cues(False, False, False)
    for c in H.CUES:
        assert H.parse_cues(c).name == c
    for bad in ("foo", "pl+pl", "gr+cl", "pl,col"):
        with pytest.raises(ValueError, match="valid: none, pl, col, pl\\+col, gr"):
            H.parse_cues(bad)


def test_none_is_8_times_all_pairs():
    p = random_primitives(np.random.default_rng(0), 108)
    table = dict((c, (pairs, hyps)) for c, pairs, hyps in H.count_table(p, CFG))
    assert table["none"] == (comb(108, 2), 46_224)


def test_ungrouped_counts_match_bruteforce():
    p = synthetic.scene("cup", seed=1)
    rel = to_numpy(relations(p, CFG))
    n = p.n
    want = {"none": 0, "pl": 0, "col": 0, "pl+col": 0}
    for i, j in itertools.combinations(range(n), 2):
        pl = rel.cop[i, j] >= CFG.cop_min and rel.plane_ok[i, j]
        co = rel.coc[i, j] >= CFG.coc_min
        want["none"] += 1
        want["pl"] += pl
        want["col"] += co
        want["pl+col"] += pl and co
    table = {c: (pairs, hyps) for c, pairs, hyps in H.count_table(p, CFG, rel=rel)}
    for c, w in want.items():
        assert table[c] == (w, 8 * w), c
    assert 0 < want["pl+col"] < want["pl"] < want["none"]


def _bruteforce_grouped(p, rel, cfg):
    """Qualifying large-group pairs and, for each, its qualifying primitive pairs with scores."""
    small = grouping.small_groups(p, rel, cfg)
    label, _ = grouping.large_groups(small, cfg.min_group_size)
    members = [[k for k in row if k >= 0] for row in small]
    out = {c: {} for c in ("gr", "gr+pl", "gr+col", "gr+pl+col")}
    for i, j in itertools.combinations(range(p.n), 2):
        if label[i] < 0 or label[j] < 0 or label[i] == label[j]:
            continue
        cop = min(rel.cop[a, b] for a in members[i] for b in members[j])
        coc = min(rel.coc[a, b] for a in members[i] for b in members[j])
        key = (min(label[i], label[j]), max(label[i], label[j]))
        for cues, q in out.items():
            if "pl" in cues and not (cop >= cfg.cop_min and rel.plane_ok[i, j]):
                continue
            if "col" in cues and not coc >= cfg.coc_min:
                continue
            q.setdefault(key, []).append(((i, j), rel.plane_ok[i, j] + (cop + coc) / 4))
    return out


@pytest.mark.parametrize("scene", ["cup+box"])
def test_grouped_counts_and_representatives_match_bruteforce(scene):
    p = synthetic.scene(scene, seed=2)
    rel = to_numpy(relations(p, CFG))
    brute = _bruteforce_grouped(p, rel, CFG)
    table = {c: (pairs, hyps) for c, pairs, hyps in H.count_table(p, CFG, rel=rel)}
    for cues, q in brute.items():
        assert table[cues] == (len(q), 8 * len(q)), cues
        sel = H.select(p, cues, CFG, rel=rel)
        assert sel.pairs == len(q)
        for i, j, gi, gj in zip(sel.pair_i, sel.pair_j, sel.group_i, sel.group_j):
            cands = q[(min(gi, gj), max(gi, gj))]
            best = max(s for _, s in cands)
            first_best = min(ij for ij, s in cands if s == best)
            assert (i, j) == first_best
    assert len(brute["gr+pl+col"]) < len(brute["gr"])  # the cues do filter


def test_generate_is_pair_major_8_per_pair():
    p = synthetic.scene("box", seed=0)
    rel = to_numpy(relations(p, CFG))
    sel = H.select(p, "gr+pl", CFG, rel=rel)
    g = H.generate(p, "gr+pl", CFG, rel=rel)
    assert g.m == 8 * sel.pairs > 0
    np.testing.assert_array_equal(g.ega.reshape(-1, 8), np.tile(ega.EGA_ORDER, (sel.pairs, 1)))
    np.testing.assert_array_equal(g.pair_i[0::8], sel.pair_i)
    np.testing.assert_array_equal(g.pair_j[0::8], sel.pair_j)
    np.testing.assert_array_equal(g.pair_i[1::8], sel.pair_j)  # EGA1 at j
    assert g.valid.all()  # pl requires plane_ok


def test_thresholds_change_counts_monotonically():
    p = synthetic.scene("cup", seed=0)
    rel = to_numpy(relations(p, CFG))
    lo = dict((c, n) for c, n, _ in H.count_table(p, CFG.replace(cop_min=0.5, coc_min=0.5), rel=rel))
    hi = dict((c, n) for c, n, _ in H.count_table(p, CFG.replace(cop_min=0.99, coc_min=0.95), rel=rel))
    for c in H.CUES:
        assert hi[c] <= lo[c]
    assert hi["pl"] < lo["pl"] and hi["col"] < lo["col"]
    assert hi["none"] == lo["none"] and hi["gr"] == lo["gr"]


def test_config_overrides_from_flat_strings():
    before = default_config().cop_min
    cfg = replace(default_config(), parse_sets(["cop_min=0.95", "chunk_size=256", "ega4_eps=0.02"]))
    assert (cfg.cop_min, cfg.chunk_size, cfg.ega4_eps) == (0.95, 256, 0.02)
    assert isinstance(cfg.chunk_size, int)
    assert default_config().replace(coc_min=0.5).coc_min == 0.5
    assert default_config().cop_min == before != 0.95  # defaults are not mutated
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['cop'\]; valid: .*cop_min"):
        replace(default_config(), {"cop": 1})
    with pytest.raises(ValueError, match="setting chunk_size expects int, got '2.5'"):
        replace(default_config(), {"chunk_size": "2.5"})
    with pytest.raises(ValueError, match="cop_min expects float"):
        replace(default_config(), {"cop_min": "high"})
    with pytest.raises(ValueError, match=r"cop_min must be in \[0, 1\]"):
        default_config().replace(cop_min=1.5)
    with pytest.raises(ValueError, match="NAME=VALUE"):
        parse_sets(["cop_min"])
