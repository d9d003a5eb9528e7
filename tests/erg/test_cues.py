"""Cue filters and counts (docs/readings.md secs. 3, 4) against independent brute-force counts, and
the grouped representative against a float64 loop reference of its rule."""

import dataclasses
import itertools
from math import comb

import numpy as np
import pytest

from tests.helpers import random_primitives
from mjxgrasp.config import default_config, parse_sets, replace
from mjxgrasp.erg import cues as H, egas as ega, grouping
from mjxgrasp.erg.relations import relations, to_numpy
from mjxgrasp.vision import synthetic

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
    """Qualifying large-group pairs and, for each, its qualifying primitive pairs with the keys
    of both rules (float64, loops): centre = (no plane, distance to the two centres), the
    old cue score."""
    small = grouping.small_groups(p, rel, cfg)
    label, _ = grouping.large_groups(small, cfg.min_group_size)
    members = [[k for k in row if k >= 0] for row in small]
    pos = np.asarray(p.position, np.float64)
    centre = {g: pos[label == g].mean(axis=0) for g in set(label.tolist()) if g >= 0}
    out = {c: {} for c in H.TABLE1_CUES}
    for i, j in itertools.combinations(range(p.n), 2):
        if label[i] < 0 or label[j] < 0 or label[i] == label[j]:
            continue
        cop = min(rel.cop[a, b] for a in members[i] for b in members[j])
        coc = min(rel.coc[a, b] for a in members[i] for b in members[j])
        key = (min(label[i], label[j]), max(label[i], label[j]))
        dist = (np.sqrt(np.sum((pos[i] - centre[label[i]]) ** 2))
                + np.sqrt(np.sum((pos[j] - centre[label[j]]) ** 2)))
        for cues, q in out.items():
            if "pl" in cues and not (cop >= cfg.cop_min and rel.plane_ok[i, j]):
                continue
            if "col" in cues and not coc >= cfg.coc_min:
                continue
            q.setdefault(key, []).append(((i, j), (not rel.plane_ok[i, j], dist),
                                          rel.plane_ok[i, j] + (cop + coc) / 4))
    return out


def _reference_pick(cands, rule):
    if rule == "centre":
        return min(cands, key=lambda c: (c[1], c[0]))[0]
    best = max(s for _, _, s in cands)
    return min(ij for ij, _, s in cands if s == best)


def _assert_matches_bruteforce(p, rel, cfg=CFG):
    brute = _bruteforce_grouped(p, rel, cfg)
    table = {c: (pairs, hyps) for c, pairs, hyps in H.count_table(p, cfg, rel=rel)}
    for cues, q in brute.items():
        assert table[cues] == (len(q), 8 * len(q)), cues
        for rule in H.REPRESENTATIVES:
            sel = H.select(p, cues, cfg, rel=rel, representative=rule)
            assert sel.pairs == len(q)
            for i, j, gi, gj in zip(sel.pair_i, sel.pair_j, sel.group_i, sel.group_j):
                assert (i, j) == _reference_pick(q[(min(gi, gj), max(gi, gj))], rule), (cues, rule)
    return brute


@pytest.mark.parametrize("scene", ["cup+box"])
def test_grouped_counts_and_representatives_match_bruteforce(scene):
    p = synthetic.scene(scene, seed=2)
    brute = _assert_matches_bruteforce(p, to_numpy(relations(p, CFG)))
    assert len(brute["gr+pl+col"]) < len(brute["gr"])  # the cues do filter


@pytest.mark.parametrize("scene,seed", [("box", 3), ("cup", 4), ("box+cup+plate", 5)])
def test_representative_is_the_stated_rule(scene, seed):
    """The representative against the float64 loop reference, on noisy synthetic scenes with
    a random fifth of the pairs made plane-less (so the plane_ok preference is exercised)."""
    rng = np.random.default_rng(seed)
    p = synthetic.scene(scene, seed=seed, pos_sigma=0.002, color_sigma=0.1)
    rel = to_numpy(relations(p, CFG))
    drop = np.triu(rng.random(rel.plane_ok.shape) < 0.2, 1)
    rel = dataclasses.replace(rel, plane_ok=rel.plane_ok & ~(drop | drop.T))
    _assert_matches_bruteforce(p, rel)
    sel = H.select(p, "gr", CFG, rel=rel)
    # a group pair with a plane-less cross pair nearest its centres still gets a plane
    dist = H.Context(p, CFG, rel).centre_distance
    assert rel.plane_ok[sel.pair_i, sel.pair_j].all()
    assert np.isfinite(dist[sel.pair_i]).all() and np.isfinite(dist[sel.pair_j]).all()


def _permuted(rel, rng, names):
    """`rel` with the values of `names` shuffled among the pairs (kept symmetric)."""
    n = rel.cop.shape[0]
    iu = np.triu_indices(n, 1)
    out = {}
    for name in names:
        v = np.asarray(getattr(rel, name)).copy()
        vals = v[iu][rng.permutation(iu[0].size)]
        v[iu], v[iu[1], iu[0]] = vals, vals
        out[name] = v
    return dataclasses.replace(rel, **out)


def _pairs(sel):
    return list(zip(sel.pair_i.tolist(), sel.pair_j.tolist()))


def test_gr_uses_no_relation_value():
    """Permuting the co-planarity and co-colority values (plane_ok and collinearity kept)
    leaves `gr` as it is; the old cue score does move with them (the test can fail)."""
    p = synthetic.scene("cup+box", seed=1)
    rel = to_numpy(relations(p, CFG))
    other = _permuted(rel, np.random.default_rng(0), ("cop", "coc"))
    gr = H.parse_cues("gr")
    assert _pairs(H.Context(p, CFG, other).select(gr)) == _pairs(H.Context(p, CFG, rel).select(gr))
    old = [_pairs(H.Context(p, CFG, r).select(gr, "cue_score")) for r in (rel, other)]
    assert old[0] != old[1]


def test_colours_do_not_move_gr_nor_gr_pl():
    """Shuffling the primitives' colours (relations recomputed) leaves `gr` and `gr+pl`
    unchanged, representatives included; `gr+col` does change (the colours do matter)."""
    p = synthetic.scene("box+cup+plate", seed=0)
    rng = np.random.default_rng(1)
    shuffled = dataclasses.replace(p, color=np.asarray(p.color)[rng.permutation(p.n)])
    a, b = H.Context(p, CFG), H.Context(shuffled, CFG)
    np.testing.assert_array_equal(a.rel.cop, b.rel.cop)
    assert not np.array_equal(a.rel.coc, b.rel.coc)
    for cues in ("gr", "gr+pl"):
        c = H.parse_cues(cues)
        assert _pairs(a.select(c)) == _pairs(b.select(c)), cues
    col = H.parse_cues("gr+col")
    assert _pairs(a.select(col)) != _pairs(b.select(col))
    old = H.parse_cues("gr+pl")
    assert _pairs(a.select(old, "cue_score")) != _pairs(b.select(old, "cue_score"))


def test_richer_cues_keep_grs_representative_where_it_passes():
    """gr -> gr+pl -> gr+pl+col differ only by the filters: a group pair whose `gr`
    representative passes a richer combination's filters keeps it there."""
    p = synthetic.scene("box+cup+plate", seed=2)
    ctx = H.Context(p, CFG)
    cop_g, coc_g = ctx.group_min
    base = ctx.select(H.parse_cues("gr"))
    kept = 0
    for cues in ("gr+pl", "gr+col", "gr+pl+col"):
        c = H.parse_cues(cues)
        sel = ctx.select(c)
        rich = dict(zip(zip(sel.group_i.tolist(), sel.group_j.tolist()), _pairs(sel)))
        for gi, gj, (i, j) in zip(base.group_i.tolist(), base.group_j.tolist(), _pairs(base)):
            ok = ((not c.pl or (cop_g[i, j] >= CFG.cop_min and ctx.rel.plane_ok[i, j]))
                  and (not c.col or coc_g[i, j] >= CFG.coc_min))
            if ok:
                assert rich[(gi, gj)] == (i, j), cues
                kept += 1
            else:
                assert rich.get((gi, gj)) != (i, j)
    assert kept > 0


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
