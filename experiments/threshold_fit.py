"""The relation thresholds the paper's own counts imply (the defaults of `mjxgrasp.config`).

The paper gives no thresholds. Its Table II is the only measurement of them: for each scene it
counts the pairs that co-planarity keeps (pl / none), that co-colority keeps (col / none), and
the large-group pairs that grouping leaves (gr). Those ratios do not depend on how many
primitives a stereo system finds, so they carry over to this system's primitives:

- cop_min: per scene, the threshold at which the share of pairs passing co-planarity (with a
  defined plane) equals the paper's pl / none share of that scene; likewise coc_min with
  col / none. The default is the median over the four scenes.
- col_min and min_group_size (grouping): on a grid, the pair whose `gr` pair count is closest
  to the paper's over the four scenes (sum of |log(ours / paper)|); the paper's grouped counts
  do depend on the number of primitives, but theirs (108-482) and ours (140-342) are alike.

Geometry only (vision + relations), no physics: no grasp outcome enters the fit (issue 18
asked). It is fitted on the four evaluated ERG scenes because the paper's counts exist for
those scenes only; what it matches there is counts (the evaluated quantity of Table II, not of
Table I). Success against each threshold is shown afterwards, not used
(`threshold_sweep.py`). Writes results/erg/threshold_fit.csv (one row per scene and
parameter, plus the chosen default) with its meta file.

    python experiments/threshold_fit.py [--scenes cup]
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
COLUMNS = ["scene", "param", "paper", "ours_at_default", "fitted", "note"]


def fit_share(values: np.ndarray, target: float) -> float:
    """The threshold t at which the share of `values` >= t equals `target` (values: the
    relation over all pairs)."""
    v = np.sort(values)[::-1]
    k = int(round(target * v.size))
    k = min(max(k, 1), v.size)
    return float(v[k - 1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "threshold_fit.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp import config
    from mjxgrasp.erg import cues
    from mjxgrasp.pipelines.erg import paper_reference
    from mjxgrasp.erg.relations import relations, to_numpy
    from mjxgrasp.vision.extract import scene_primitives

    paper = paper_reference()
    base = config.default_config()
    rows, fits, grid = [], {"cop_min": [], "coc_min": []}, {}
    col_values = (0.85, 0.875, 0.9, 0.925, 0.95)
    sizes = (2, 3, 4, 5, 6, 8, 10)
    for scene in args.scenes:
        prims, _ = scene_primitives(scene)
        rel = to_numpy(relations(prims, base))
        iu = np.triu_indices(prims.n, 1)
        cop = np.where(rel.plane_ok, rel.cop, -1.0)[iu]
        coc = rel.coc[iu]
        none = paper[(scene, "none")]["hypotheses"]
        for param, vals, cue in (("cop_min", cop, "pl"), ("coc_min", coc, "col")):
            share = paper[(scene, cue)]["hypotheses"] / none
            t = fit_share(vals, share)
            fits[param].append(t)
            rows.append(dict(scene=scene, param=param, paper=round(share, 4),
                             ours_at_default=round(float(np.mean(vals >= getattr(base, param))), 4),
                             fitted=round(t, 4), note=f"share of pairs kept by {cue}"))
        target = paper[(scene, "gr")]["tested"]
        for cm, ms in itertools.product(col_values, sizes):
            ctx = cues.Context(prims, base.replace(col_min=cm, min_group_size=ms), rel)
            grid.setdefault((cm, ms), []).append((ctx.select(cues.parse_cues("gr")).pairs, target))
        print(f"{scene}: {prims.n} primitives", flush=True)
    for param in fits:
        rows.append(dict(scene="all", param=param, paper="", ours_at_default="",
                         fitted=round(float(np.median(fits[param])), 4),
                         note="median over the scenes"))
    cost = {k: sum(abs(np.log(max(o, 1) / t)) for o, t in v) for k, v in grid.items()}
    (cm, ms), best = min(cost.items(), key=lambda kv: (kv[1], kv[0]))
    at_default = grid.get((base.col_min, base.min_group_size))
    for i, (k, (o, t)) in enumerate(zip(args.scenes, grid[(cm, ms)])):
        rows.append(dict(scene=k, param="gr_pairs", paper=t,
                         ours_at_default=at_default[i][0] if at_default else "",
                         fitted=o, note=f"col_min {cm}, min_group_size {ms}"))
    rows.append(dict(scene="all", param="col_min", paper="", ours_at_default="", fitted=cm,
                     note=f"grouping grid best (sum |log ratio| {best:.3f})"))
    rows.append(dict(scene="all", param="min_group_size", paper="", ours_at_default="", fitted=ms,
                     note="grouping grid best"))
    out = write_csv(args.out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "col_min_grid": col_values, "min_group_size_grid": sizes,
                     "defaults_then": {k: getattr(base, k) for k in
                                       ("cop_min", "coc_min", "col_min", "min_group_size")}})
    for r in rows:
        print(r)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
