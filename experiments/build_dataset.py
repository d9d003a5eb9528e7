"""Build a generated grasp dataset (`mjxgrasp.pipelines.dataset`): procedural objects of many
kinds, single and in clutter, their stereo pairs, primitives and ERG hypotheses executed in
physics, one file per scene in the layout `mjxgrasp export` writes, and the dataset card.

Resumable: a finished scene is one file, written under a temporary name and renamed; a rerun
with the same arguments skips the finished scenes (Ctrl-C loses none of them). Shardable:
`--shard i/n` builds every n-th scene from the i-th (shards may run at once on one folder);
`--cluster ADDRESS` runs the physics on a Dask scheduler's workers (they must see `--out`).

Writes, under --out: plan.json, scenes/ (meshes, textures, scene files), grasps/<scene>.npz
(or <scene>.failed.json), runs/ (one file a run), card.json and README.md (the card: kinds, splits,
counts, held rates per kind, seeds, engine, versions, commit, time). With `--results PREFIX`
the card is also copied to PREFIX.json / PREFIX.md with a PREFIX.meta.json
(`results.write_meta`), e.g. results/objects/dataset_card.

    nice -n 10 python experiments/build_dataset.py --objects 60 --clutter-fraction 0.3 \\
        --seed 0 --pairs 16 --out /tmp/mjxgrasp_dataset [--shard 0/1] [--engine c] \\
        [--results results/objects/dataset_card]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def parse(argv=None):
    from mjxgrasp.scene.procedural import KINDS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, required=True, help="objects in the dataset")
    ap.add_argument("--clutter-fraction", type=float, default=0.3,
                    help="share of the scenes that are clutter (3-5 objects; default 0.3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--split-seed", type=int, default=0,
                    help="seed of the kind-level train/validation/test split")
    ap.add_argument("--kinds", default=",".join(KINDS),
                    help=f"comma-separated object kinds (default all: {','.join(KINDS)})")
    ap.add_argument("--pairs", type=int, default=None,
                    help="primitive pairs sampled per scene (8 hypotheses each); default all")
    ap.add_argument("--no-grouped", action="store_true",
                    help="with --pairs: do not add the grouped cue combinations' pairs")
    ap.add_argument("--shard", default="0/1", help="i/n: build scenes i, i+n, ... (default 0/1)")
    ap.add_argument("--out", required=True, help="the dataset folder")
    ap.add_argument("--engine", default="c", help="physics engine (default c: MuJoCo C)")
    ap.add_argument("--threads", type=int, default=None, help="C threads (default all cores)")
    ap.add_argument("--cluster", default=None, help="a Dask scheduler address for the physics")
    ap.add_argument("--results", default=None,
                    help="also copy the card to PREFIX.json/.md (+ .meta.json)")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    from mjxgrasp.errors import InputError
    from mjxgrasp.log import say
    from mjxgrasp.pipelines import dataset

    args = parse(argv)
    try:
        cfg = dataset.Config(n_objects=args.objects, clutter_fraction=args.clutter_fraction,
                             seed=args.seed, kinds=tuple(k.strip() for k in args.kinds.split(",")
                                                         if k.strip()),
                             split_seed=args.split_seed, pairs=args.pairs,
                             grouped=not args.no_grouped, engine=args.engine).check()
        shard = dataset.parse_shard(args.shard)
        if args.threads is not None and args.threads < 1:
            raise InputError(f"--threads must be at least 1, got {args.threads}")
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    client = None
    if args.cluster:
        from distributed import Client

        client = Client(args.cluster)
    t0 = time.perf_counter()

    def progress(k, total, sp, path, seconds):
        what = "failed (drop)" if path.name.endswith(".failed.json") else path.name
        say(f"[{k}/{total}] {sp.name}: {len(sp.objects)} object(s), {what}, {seconds:.1f} s "
            f"(elapsed {time.perf_counter() - t0:.0f} s)")

    try:
        res = dataset.build(args.out, cfg, shard=shard, progress=progress, cluster=client,
                            nthread=args.threads)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: the finished scenes are kept; run the same command again to "
              "resume", file=sys.stderr)
        return 130
    c = res["card"]["counts"]
    say(f"built {res['built']} scene(s), skipped {res['skipped']} finished, "
        f"{res['failed']} failed, in {res['seconds']:.0f} s; the dataset: {c['objects']} "
        f"objects, {c['scenes_done']} scenes, {c['executed']} grasps executed, "
        f"{c['held']} held")
    if args.results:
        from mjxgrasp.results import write_meta

        prefix = Path(args.results)
        prefix.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(args.out) / "card.json", prefix.with_suffix(".json"))
        shutil.copyfile(Path(args.out) / "README.md", prefix.with_suffix(".md"))
        write_meta(prefix.with_suffix(".json"), {**cfg.as_dict(), "shard": args.shard,
                                                 "out": str(args.out)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
