"""`mjxgrasp hypotheses`: primitives -> grasp hypotheses (CSV), or the Table II counts.

Examples:
  mjxgrasp hypotheses --primitives P.npz --cues gr+pl+col --out H.csv
  mjxgrasp hypotheses --primitives P.npz --count-only            # cues,pairs,hypotheses
  mjxgrasp hypotheses --synthetic cup --count-only --set cop_min=0.95
  mjxgrasp hypotheses --primitives P.npz --cues none --rank learned --top 20 --out H.csv

`--rank` orders the hypotheses of the cue filter (`mjxgrasp.reflex.ranking`): `learned` by the
shipped model's P(held) (a `score` column is added), `heuristic` by the paper's cue filters as
a priority (gr+pl+col, gr+pl, gr+col, gr, the rest; ties in the `--rank-seed` order), `random`
in the `--rank-seed` permutation; `none` (default) keeps the generation order.

The grasp CSV records the scene the primitives were rendered from (`# scene=... seed=...`
after the header, `mjxgrasp.io`) when P.npz records one (`mjxgrasp primitives --scene`);
primitives of one's own images and `--synthetic` sets carry none.
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

HELP = "grasp hypotheses (EGAs) from a primitive set, or the Table II counts of all cue filters"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_override_argument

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
    add_override_argument(parser, "override a GeometryConfig field, e.g. --set cop_min=0.9 (repeatable)")
    parser.add_argument("--rank", default="none", choices=("none", "learned", "heuristic", "random"),
                        help="order of the hypotheses written (default none: generation order)")
    parser.add_argument("--rank-seed", type=int, default=0,
                        help="tie order of --rank heuristic, permutation of --rank random")
    parser.add_argument("--top", type=int, metavar="K", help="write only the first K (with --rank)")
    parser.add_argument("--model", metavar="M.npz",
                        help="ranking model of --rank learned (default: the shipped one)")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp import config, io
    from mjxgrasp.commands._common import at_least, input_file, output_file, say
    from mjxgrasp.erg import cues
    from mjxgrasp.vision import synthetic

    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    chosen = cues.parse_cues(args.cues)
    at_least("--top", args.top, 1)
    if args.top is not None and args.rank == "none":
        raise InputError("--top needs --rank learned, heuristic or random")
    if args.model:
        input_file("--model", args.model)
    if not args.count_only:
        if not args.out:
            raise InputError("--out H.csv is required unless --count-only is given")
        output_file("--out", args.out, (".csv",))
    made_for = None
    if args.primitives:
        prims = io.load_primitives(input_file("--primitives", args.primitives),
                                   unit_tol=cfg.unit_tol)
        made_for = io.read_scene(args.primitives)
    else:
        prims = synthetic.scene(args.synthetic, seed=args.seed)
    if args.count_only:
        print("cues,pairs,hypotheses")
        for name, pairs, hyps in cues.count_table(prims, cfg):
            print(f"{name},{pairs},{hyps}")
        return 0
    if args.rank != "none":
        return _ranked(args, prims, chosen, cfg, made_for)
    grasps = cues.generate(prims, chosen, cfg)
    _save(args.out, grasps, made_for)
    say(f"{grasps.m} hypotheses ({grasps.m // 8} pairs, {int(grasps.valid.sum())} valid) "
        f"from {prims.n} primitives, cues {chosen.name} -> {args.out}")
    return 0


def _ranked(args, prims, chosen, cfg, made_for) -> int:
    """Write the valid hypotheses of the cue filter in the order of `--rank`."""
    import numpy as np

    from mjxgrasp.commands._common import say
    from mjxgrasp.erg import cues
    from mjxgrasp.reflex import ranking
    from mjxgrasp.erg.egas import HYPOTHESES_PER_PAIR
    from mjxgrasp.results import atomic_output
    from mjxgrasp.types import take

    model = None
    if args.rank == "learned":
        model = ranking.load(args.model)[0] if args.model else ranking.load_default()
    pool = ranking.make_pool(prims, cfg, with_features=model is not None)
    valid = np.asarray(pool.grasps.valid, bool)
    if args.rank == "learned":
        order = ranking.learned_order(model, pool.features, valid)
    elif args.rank == "heuristic":
        order = ranking.heuristic_order(pool.level, valid, args.rank_seed)
    else:
        order = ranking.random_order(valid, args.rank_seed)
    sel = cues.select(prims, chosen, cfg)
    rows = (HYPOTHESES_PER_PAIR * ranking.pair_index(sel.pair_i, sel.pair_j, prims.n)[:, None]
            + np.arange(HYPOTHESES_PER_PAIR)[None, :]).ravel()
    order = order[np.isin(order, rows)][:args.top]
    grasps = take(pool.grasps, order)
    _save(args.out, grasps, made_for)
    if model is not None:  # the score as a last column (the grasp CSV reader ignores extras)
        scores = ranking.score(model, pool.features[order])
        with open(args.out) as f:
            lines = f.read().splitlines()
        comments = [ln for ln in lines[1:] if ln.startswith("#")]  # the scene line
        body = [ln for ln in lines[1:] if not ln.startswith("#")]
        with atomic_output(args.out) as tmp, open(tmp, "w") as f:
            f.write(lines[0] + ",score\n" + "".join(c + "\n" for c in comments))
            for line, sc in zip(body, scores):
                f.write(f"{line},{sc:.6g}\n")
    say(f"{grasps.m} of {rows.size} hypotheses (cues {chosen.name}, valid only) from "
        f"{prims.n} primitives, ranked {args.rank} -> {args.out}")
    return 0


def _save(path, grasps, made_for) -> None:
    """The grasp CSV, with the scene line where the primitives record their scene."""
    from mjxgrasp import io

    scene, seed = made_for if made_for is not None else (None, 0)
    io.save_grasps_csv(path, grasps, scene=scene, seed=seed)
