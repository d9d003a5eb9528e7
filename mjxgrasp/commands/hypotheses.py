"""`mjxgrasp hypotheses`: primitives -> grasp hypotheses (CSV), or the Table II counts.

Examples:
  mjxgrasp hypotheses --primitives P.npz --cues gr+pl+col --out H.csv
  mjxgrasp hypotheses --primitives P.npz --count-only            # cues,pairs,hypotheses
  mjxgrasp hypotheses --synthetic cup --count-only --set cop_min=0.95
"""

from __future__ import annotations

import argparse

HELP = "grasp hypotheses (EGAs) from a primitive set, or the Table II counts of all cue filters"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--primitives", metavar="P.npz", help="primitive set (.npz, see mjxgrasp.io)")
    src.add_argument("--synthetic", metavar="SCENE",
                     help="built-in synthetic scene instead of a file: box, cup, plate, cup+box, box+cup+plate")
    parser.add_argument("--seed", type=int, default=0, help="noise seed of --synthetic (default 0)")
    parser.add_argument("--cues", default="gr+pl+col",
                        help="cue filter: none, pl, col, pl+col, gr, gr+pl, gr+col, gr+pl+col "
                             "(col = co-colority, gr = collinear grouping; default gr+pl+col)")
    parser.add_argument("--out", metavar="H.csv", help="write one row per hypothesis here")
    parser.add_argument("--count-only", action="store_true",
                        help="print the counts of all 8 cue filters as CSV cues,pairs,hypotheses")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                        help="override a GeometryConfig field, e.g. --set cop_min=0.9 (repeatable)")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp import config, io, synthetic
    from mjxgrasp.commands._common import input_file, output_file, say
    from mjxgrasp.erg import cues

    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    chosen = cues.parse_cues(args.cues)
    if not args.count_only:
        if not args.out:
            raise ValueError("--out H.csv is required unless --count-only is given")
        output_file("--out", args.out, (".csv",))
    if args.primitives:
        prims = io.load_primitives(input_file("--primitives", args.primitives),
                                   unit_tol=cfg.unit_tol)
    else:
        prims = synthetic.scene(args.synthetic, seed=args.seed)
    if args.count_only:
        print("cues,pairs,hypotheses")
        for name, pairs, hyps in cues.count_table(prims, cfg):
            print(f"{name},{pairs},{hyps}")
        return 0
    grasps = cues.generate(prims, chosen, cfg)
    io.save_grasps_csv(args.out, grasps)
    say(f"{grasps.m} hypotheses ({grasps.m // 8} pairs, {int(grasps.valid.sum())} valid) "
        f"from {prims.n} primitives, cues {chosen.name} -> {args.out}")
    return 0
