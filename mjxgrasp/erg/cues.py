"""Cue filters (Table II): which primitive pairs become grasp hypotheses, and how many.

Cue combinations (paper notation: "pl" co-planarity, "col" CO-COLORITY, "gr" collinear
grouping): none, pl, col, pl+col, gr, gr+pl, gr+col, gr+pl+col. `parse_cues` accepts any order
of the parts ("col+pl" = "pl+col").

Counting (docs/readings.md sec. 4); every qualifying pair yields 8 hypotheses (`mjxgrasp.erg.egas`):
- Without grouping, the pairs are the unordered primitive pairs i < j that pass the active
  relations: "pl" = cop >= cop_min AND plane_ok (a pair without a plane can give no grasp
  plane, so it is not co-planar evidence); "col" = coc >= coc_min. `none` takes every pair,
  degenerate ones included (their hypotheses have valid = False), so `none` = 8 C(N, 2).
- With grouping, primitives outside the large groups are dropped; a primitive pair (i, j)
  qualifies when i and j lie in different large groups and pass the active relations at the
  small-group level (`grouping.group_min`: every cross pair of g_i x g_j passes; "pl" also
  needs plane_ok(i, j)). A pair of large groups qualifies when one of its primitive pairs does;
  it yields one representative primitive pair (so one hypothesis of each EGA kind per group
  pair), and Table I's "tested" column is the number of qualifying group pairs.
- Representative (docs/readings.md sec. 3: chosen by no relation the cue combination leaves out). Among
  the qualifying primitive pairs (i, j) of the group pair (A, B), i in A, j in B, the rule is
  the same for every combination and is geometry only, so a combination's filters are the only
  thing that changes it:
    1. pairs that define a grasp plane (`plane_ok`) first;
    2. then the smallest |Lambda_i - c_A| + |Lambda_j - c_B|, c_G the mean 3D position of all
       primitives of the large group G (its centre, whatever the cues): the cross pair nearest
       the two groups' centres;
    3. ties to the smallest (i, j) (i < j) in row-major order. Reported with i < j.
  Why `plane_ok` may come first under `gr` alone: it is not the co-planarity relation (the value
  cop compared with cop_min) but whether the pair has a plane at all (both primitives on the
  line joining them: no plane, docs/readings.md sec. 2); such a pair gives 8 hypotheses with no frame
  (`valid` False, `egas`), i.e. no grasp. So the representative is a pair that is a grasp
  whenever the group pair has one. Consequences, tested in tests/erg/test_cues.py: permuting the
  cop and coc values (plane_ok kept) leaves `gr` unchanged, shuffling the primitives' colours
  leaves `gr` and `gr+pl` unchanged, and where `gr`'s representative passes a richer
  combination's filters it is that combination's representative too, so `gr -> gr+pl ->
  gr+pl+col` differ only by the filters added.
  `representative="cue_score"` gives the rule used before (issue 18): the highest
  plane_ok + (cop_g + coc_g) / 4 whether or not pl or col is active, which made `gr` use
  co-planarity and co-colority; it is kept only to show what the change did
  (`experiments/erg_tables.py` writes the tables of both).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp import frames
from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.erg import egas as ega_mod
from mjxgrasp.erg import grouping
from mjxgrasp.erg.relations import relations, to_numpy
from mjxgrasp.errors import InputError
from mjxgrasp.types import Grasps, Groups, Primitives3D, Relations

CUES = ("none", "pl", "col", "pl+col", "gr", "gr+pl", "gr+col", "gr+pl+col")  # Table II's order
TABLE1_CUES = tuple(c for c in CUES if c.startswith("gr"))  # the grouped four of Table I
_PARTS = ("gr", "pl", "col")
REPRESENTATIVES = ("centre", "cue_score")  # the rule of the module docstring, the one before


@dataclasses.dataclass(frozen=True)
class Cues:
    gr: bool
    pl: bool
    col: bool

    @property
    def name(self) -> str:
        parts = [p for p in _PARTS if getattr(self, p)]
        return "+".join(parts) if parts else "none"


def parse_cues(text: str) -> Cues:
    """'gr+pl+col' -> Cues(gr=True, pl=True, col=True). Unknown -> ValueError listing CUES."""
    raw = str(text).strip().lower()
    if not raw:
        raise InputError(f"empty cues; valid: {', '.join(CUES)}")
    parts = [p.strip() for p in raw.split("+")] if raw != "none" else []
    if any(p not in _PARTS for p in parts) or len(set(parts)) != len(parts):
        raise InputError(f"unknown cues {text!r}; valid: {', '.join(CUES)}")
    return Cues(gr="gr" in parts, pl="pl" in parts, col="col" in parts)


@dataclasses.dataclass(frozen=True)
class Selection:
    """Qualifying pairs of one cue combination (NumPy).

    Fields:
      pair_i, pair_j: (P,) int, primitive pairs with pair_i < pair_j.
      group_i, group_j: (P,) int, their large groups (-1 without grouping).
    """

    pair_i: np.ndarray
    pair_j: np.ndarray
    group_i: np.ndarray
    group_j: np.ndarray

    @property
    def pairs(self) -> int:
        return int(self.pair_i.shape[0])


class Context:
    """Relations and groups of one primitive set, computed once and shared by all cues."""

    def __init__(self, prims: Primitives3D, cfg: GeometryConfig, rel: Relations | None = None):
        self.prims, self.cfg = prims, cfg
        self.rel = to_numpy(rel if rel is not None else relations(prims, cfg))
        self._groups = None
        self._gmin = None
        self._cdist = None

    @property
    def groups(self) -> Groups:
        if self._groups is None:
            self._groups = grouping.group(self.prims, self.rel, self.cfg)
        return self._groups

    @property
    def group_min(self) -> tuple[np.ndarray, np.ndarray]:
        if self._gmin is None:
            small = self.groups.small
            self._gmin = (grouping.group_min(self.rel.cop, small),
                          grouping.group_min(self.rel.coc, small))
        return self._gmin

    @property
    def centre_distance(self) -> np.ndarray:
        """(N,) float64: |Lambda_i - c_G| for i in large group G (inf outside the groups)."""
        if self._cdist is None:
            label = self.groups.large
            pos = np.asarray(self.prims.position, dtype=np.float64)
            dist = np.full(label.shape, np.inf)
            for g in range(self.groups.n_groups):
                m = label == g
                dist[m] = np.linalg.norm(pos[m] - pos[m].mean(axis=0), axis=1)
            self._cdist = dist
        return self._cdist

    def select(self, cues: Cues, representative: str = "centre") -> Selection:
        if representative not in REPRESENTATIVES:
            raise ValueError(f"unknown representative {representative!r}; "
                             f"valid: {', '.join(REPRESENTATIVES)}")
        cfg, rel = self.cfg, self.rel
        n = rel.cop.shape[0]
        upper = np.triu(np.ones((n, n), dtype=bool), k=1)
        if not cues.gr:
            mask = upper.copy()
            if cues.pl:
                mask &= (rel.cop >= cfg.cop_min) & rel.plane_ok
            if cues.col:
                mask &= rel.coc >= cfg.coc_min
            pi, pj = np.nonzero(mask)
            none = np.full(pi.shape, -1, dtype=np.int64)
            return Selection(pi.astype(np.int64), pj.astype(np.int64), none, none.copy())
        label = self.groups.large
        cop_g, coc_g = self.group_min
        mask = upper & (label[:, None] >= 0) & (label[None, :] >= 0) & (label[:, None] != label[None, :])
        if cues.pl:
            mask &= (cop_g >= cfg.cop_min) & rel.plane_ok
        if cues.col:
            mask &= coc_g >= cfg.coc_min
        pi, pj = np.nonzero(mask)  # row-major order
        if pi.size == 0:
            e = np.zeros(0, dtype=np.int64)
            return Selection(e, e.copy(), e.copy(), e.copy())
        plane = rel.plane_ok[pi, pj]
        if representative == "centre":
            dist = self.centre_distance
            keys = (-plane.astype(np.int8), dist[pi] + dist[pj])  # plane first, then nearest
        else:
            score = plane + (np.minimum(cop_g[pi, pj], 1.0) + np.minimum(coc_g[pi, pj], 1.0)) / 4
            keys = (-score,)
        gi, gj = label[pi], label[pj]
        lo, hi = np.minimum(gi, gj), np.maximum(gi, gj)
        key = lo * (self.groups.n_groups + 1) + hi
        rank = np.arange(pi.size)  # row-major position: tie break
        order = np.lexsort((rank, *keys[::-1], key))
        first = np.ones(order.size, dtype=bool)
        first[1:] = key[order][1:] != key[order][:-1]
        pick = order[first]  # one per group pair, sorted by (lo, hi)
        return Selection(pi[pick].astype(np.int64), pj[pick].astype(np.int64),
                         gi[pick].astype(np.int64), gj[pick].astype(np.int64))


def select(prims: Primitives3D, cues: str | Cues, cfg: GeometryConfig | None = None,
           rel: Relations | None = None, representative: str = "centre") -> Selection:
    """The qualifying primitive pairs of one cue combination."""
    cues = parse_cues(cues) if isinstance(cues, str) else cues
    return Context(prims, cfg or default_config(), rel).select(cues, representative)


def count_table(prims: Primitives3D, cfg: GeometryConfig | None = None,
                rel: Relations | None = None) -> list[tuple[str, int, int]]:
    """Table II for one primitive set: [(cues, pairs, hypotheses)] for the 8 combinations."""
    ctx = Context(prims, cfg or default_config(), rel)
    rows = []
    for name in CUES:
        p = ctx.select(parse_cues(name)).pairs
        rows.append((name, p, ega_mod.HYPOTHESES_PER_PAIR * p))
    return rows


def generate(prims: Primitives3D, cues: str | Cues, cfg: GeometryConfig | None = None,
             rel: Relations | None = None, representative: str = "centre") -> Grasps:
    """The hypotheses of one cue combination: 8 per qualifying pair, pair-major (NumPy)."""
    cfg = cfg or default_config()
    sel = select(prims, cues, cfg, rel, representative)
    return frames.to_numpy(ega_mod.egas(prims, sel.pair_i, sel.pair_j, cfg))
