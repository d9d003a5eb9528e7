"""Tables I and II of the first paper (ERG sec. VI) on the four ERG scenes, end to end.

For each scene (plate, cup, cup_knife, box_cup_bottle) and vision seed: render the stereo pair,
extract 3D primitives, count the hypotheses of all eight cue combinations (Table II), execute the
hypotheses in physics (Table I) and write

  results/erg/table1.csv    per (scene, seed, cues): successes and rates with Wilson intervals,
                            per hypothesis and per pair, the best single EGA, the paper's cell
  results/erg/table2.csv    generated hypotheses per cue combination (with the paper's numbers)
  results/erg/outcomes.csv  one row per executed hypothesis of the grouped combinations
  results/erg/full/<scene>.s<seed>.npz  with --full: every executed hypothesis of the scene
                            (`pipeline.save_full`), the input of the threshold sweep
  results/erg/table1.meta.json  config, versions, commit, and per scene the wall time,
                            distinct grasps executed, grasps/s, backend and device

Default: the four grouped combinations of the paper's Table I (a few minutes on a laptop CPU).
`--full`: all eight, every hypothesis (about 1.2 M grasps over the four scenes at seed 0;
with the engine's early exit of decided grasps, on in C). Resumable: a (scene, seed) whose rows
are already in table1.csv is skipped; within a scene every finished chunk is appended to a
checkpoint file (`full/<scene>.s<seed>.partial`), so an interrupted run loses no finished chunk.
Each scene's rows are appended and flushed as soon as it finishes. `--fresh` starts over.

    python experiments/erg_tables.py [--scenes plate cup] [--seeds 0 1 2] [--full] [--backend c]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
from pathlib import Path

from mjxgrasp import config, execute, pipeline
from mjxgrasp.results import devices, write_csv, write_meta
from mjxgrasp.sim import engines

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")


def _done(path: Path, backend: str, cues: tuple) -> set[tuple[str, int]]:
    """(scene, seed) pairs whose rows of all `cues` are in table1.csv for this backend."""
    if not path.exists():
        return set()
    have: dict = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if r["backend"] == backend:
                have.setdefault((r["scene"], int(r["seed"])), set()).add(r["cues"])
    return {k for k, v in have.items() if set(cues) <= v}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="vision seeds (seed > 0: pose jitter and image noise)")
    ap.add_argument("--backend", default="auto", choices=engines.choices(),
                    help=engines.help_text())
    ap.add_argument("--full", action="store_true",
                    help="execute every hypothesis of all eight cue combinations")
    ap.add_argument("--sample-pairs", type=int, default=None, metavar="N",
                    help="all eight combinations, the ungrouped ones on a seeded sample of N "
                         "pairs each (the variation across seeds at a fraction of the cost)")
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--fresh", action="store_true", help="delete previous results first")
    ap.add_argument("--from-full", action="store_true",
                    help="no physics: rewrite the tables from the full-run archives in "
                         "OUT/full/ under the current thresholds (--set)")
    args = ap.parse_args(argv)
    if args.from_full:
        return from_full(args)
    from tqdm import tqdm

    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    backend = execute.resolve_backend(args.backend)
    cues = pipeline.ALL_CUES if (args.full or args.sample_pairs) else pipeline.TABLE1_CUES
    if args.full and args.sample_pairs:
        raise SystemExit("--full executes every hypothesis: drop --sample-pairs")
    out = Path(args.out_dir)
    (out / "full").mkdir(parents=True, exist_ok=True)
    t1p, t2p, op = out / "table1.csv", out / "table2.csv", out / "outcomes.csv"
    if args.fresh:
        for p in (t1p, t2p, op, *(out / "full").glob("*.partial")):
            p.unlink(missing_ok=True)
    done = _done(t1p, backend, cues)
    for scene in args.scenes:
        for seed in args.seeds:
            if (scene, seed) in done:
                print(f"{scene} seed {seed}: already in {t1p}, skipped")
                continue
            archive = out / "full" / f"{scene}.s{seed}.npz"
            partial = out / "full" / f"{scene}.s{seed}.partial"
            bar = tqdm(unit="grasp", desc=f"{scene} s{seed}", file=sys.stderr, smoothing=0.1)

            def progress(n, total, bar=bar):
                bar.total = total
                bar.update(n)

            run = pipeline.erg_scene(scene, seed=seed, cues=cues, backend=backend, geometry=cfg,
                                     progress=progress, sample_pairs=args.sample_pairs,
                                     # the engine's early exit where the run is large;
                                     # else every row's `lifted` in outcomes.csv
                                     early_exit=None if args.full or args.sample_pairs
                                     else False,
                                     checkpoint=partial if args.full else None)
            bar.close()
            t1, t2 = pipeline.table1_rows(run), pipeline.table2_rows(run)
            if args.full:
                pipeline.save_full(archive, run)
            # outcomes first, table1 last: table1 marks the scene as finished
            write_csv(op, pipeline.outcome_rows(run), append=True)
            write_csv(t2p, t2, append=True)
            write_csv(t1p, t1, append=True)
            partial.unlink(missing_ok=True)
            # the rate of this process: grasps resumed from a checkpoint ran before it
            rate = (run.executed - run.resumed) / run.seconds if run.seconds else 0.0
            write_meta(t1p, {"scene": scene, "seed": seed, "backend": backend,
                             "full": args.full, "cues": list(cues),
                             "distinct_grasps_executed": run.executed,
                             "resumed_from_checkpoint": run.resumed,
                             "execution_seconds": round(run.seconds, 2),
                             "grasps_per_s": round(rate, 1), "device": devices() or ["cpu"],
                             "geometry": dataclasses.asdict(cfg)}, append=True)
            print(f"\n{scene} seed {seed}: {run.primitives.n} primitives, {run.executed} distinct "
                  f"grasps in {run.seconds:.1f} s ({rate:.0f}/s, {backend})")
            for r in t1:
                print(f"  {r['cues']:>10}: pairs R_g {r['pairs_success_rg']}/{r['pairs']}  "
                      f"held {r['pairs_success_held']}/{r['pairs']}  | hypotheses R_g "
                      f"{r['success_rg']}/{r['executed']}  held {r['success_held']}/"
                      f"{r['executed']}  | paper {r['paper_success']}/{r['paper_tested']}")
    return 0


def from_full(args) -> int:
    """Tables I and II of every (scene, seed) archive in OUT/full, under the given thresholds."""
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    out = Path(args.out_dir)
    t1, t2, oc = [], [], []
    for scene in args.scenes:
        for seed in args.seeds:
            path = out / "full" / f"{scene}.s{seed}.npz"
            if not path.exists():
                raise SystemExit(f"{path}: run with --full first")
            run = pipeline.run_from_full(path, cfg)
            t1 += pipeline.table1_rows(run)
            t2 += pipeline.table2_rows(run)
            oc += pipeline.outcome_rows(run)
            print(f"{scene} seed {seed}: tables from {path}")
    write_csv(out / "outcomes.csv", oc)
    write_csv(out / "table2.csv", t2)
    write_csv(out / "table1.csv", t1)
    write_meta(out / "table1.csv", {"from_full": [str(out / "full")], "scenes": args.scenes,
                                    "seeds": args.seeds, "geometry": dataclasses.asdict(cfg)},
               append=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
