"""Ablation: how the relation thresholds change the hypothesis counts (Table II) per scene.

SPEC section 2: a relation holds when its value is at least a threshold, swept in ablations.
For each ERG scene's stereo primitives and each value of the swept threshold (the others at
their defaults), the counts of all eight cue combinations are written to
results/erg/threshold_sweep.csv (+ .meta.json). Geometry only: no physics, fast.

    python experiments/threshold_sweep.py [--scenes plate cup] [--param cop_min --values 0.8 0.9]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent

SWEEPS = {"cop_min": (0.7, 0.8, 0.9, 0.95, 0.99), "coc_min": (0.6, 0.7, 0.8, 0.9, 0.95),
          "col_min": (0.7, 0.8, 0.9, 0.95)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["plate", "cup", "cup_knife", "box_cup_bottle"])
    ap.add_argument("--param", choices=sorted(SWEEPS), action="append",
                    help="threshold(s) to sweep (default: all three)")
    ap.add_argument("--values", type=float, nargs="+", help="values (default: a preset per threshold)")
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "threshold_sweep.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp import config
    from mjxgrasp.erg import cues as hypotheses
    from mjxgrasp.erg.relations import relations, to_numpy
    from mjxgrasp.vision.extract import scene_primitives

    params = args.param or sorted(SWEEPS)
    rows = []
    for scene in args.scenes:
        prims, _ = scene_primitives(scene)
        base = config.default_config()
        rel = to_numpy(relations(prims, base))  # thresholds do not enter the relation values
        for param in params:
            for v in args.values or SWEEPS[param]:
                cfg = base.replace(**{param: v})
                for cues, pairs, hyps in hypotheses.count_table(prims, cfg, rel):
                    rows.append(dict(scene=scene, n_primitives=prims.n, param=param, value=v,
                                     cues=cues, pairs=pairs, hypotheses=hyps))
        print(f"{scene}: {prims.n} primitives, {len(params)} thresholds swept", flush=True)
    out = write_csv(args.out, rows)
    write_meta(out, {"scenes": args.scenes, "params": params,
                     "values": {p: list(args.values or SWEEPS[p]) for p in params}})
    print(f"wrote {out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
