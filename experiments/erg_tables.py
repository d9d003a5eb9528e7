"""Tables I and II of the first paper (ERG sec. VI) on the four ERG scenes, end to end.

For each scene (plate, cup, cup_knife, box_cup_bottle): render the stereo pair, extract 3D
primitives, count the hypotheses of all eight cue combinations (Table II), execute the hypotheses
of gr, gr+pl, gr+col, gr+pl+col in physics (Table I) and write

  results/erg/table1.csv    successes per hypothesis and per pair (R_g and held) + code counts
  results/erg/table2.csv    generated hypotheses per cue combination (with the paper's numbers)
  results/erg/outcomes.csv  one row per executed hypothesis
  results/erg/table1.meta.json  config, versions, commit

Resumable: a scene whose rows are already in table1.csv (same backend) is skipped, and each scene's
rows are appended and flushed as soon as it finishes, so an interrupted run loses at most the
scene in progress. `--fresh` starts over.

    python experiments/erg_tables.py [--scenes plate cup] [--backend c|mjx|auto] [--fresh]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from pathlib import Path

from mjxgrasp import config, execute, pipeline
from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent

SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
# The paper's Table II (hypotheses) and Table I (successful/tested pairs), for comparison.
PAPER_T2 = {
    "plate": {"none": 46224, "pl": 35608, "col": 38512, "pl+col": 30224,
              "gr": 80, "gr+pl": 48, "gr+col": 56, "gr+pl+col": 40},
    "cup": {"none": 172224, "pl": 96112, "col": 89392, "pl+col": 56120,
            "gr": 528, "gr+pl": 296, "gr+col": 392, "gr+pl+col": 192},
    "cup_knife": {"none": 269360, "pl": 140920, "col": 139136, "pl+col": 79104,
                  "gr": 360, "gr+pl": 256, "gr+col": 280, "gr+pl+col": 160},
    "box_cup_bottle": {"none": 927368, "pl": 303960, "col": 315336, "pl+col": 166008,
                       "gr": 3472, "gr+pl": 784, "gr+col": 1112, "gr+pl+col": 424},
}
PAPER_T1 = {
    "plate": {"gr": "7/10", "gr+pl": "5/6", "gr+col": "4/7", "gr+pl+col": "5/5"},
    "cup": {"gr": "17/66", "gr+pl": "14/37", "gr+col": "13/49", "gr+pl+col": "8/24"},
    "cup_knife": {"gr": "14/45", "gr+pl": "9/32", "gr+col": "11/35", "gr+pl+col": "5/20"},
    "box_cup_bottle": {"gr": "33/434", "gr+pl": "9/98", "gr+col": "18/139", "gr+pl+col": "8/53"},
}


def _done(path: Path, backend: str) -> set[str]:
    if not path.exists():
        return set()
    with open(path) as f:
        return {r["scene"] for r in csv.DictReader(f) if r["backend"] == backend}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--backend", default="auto", choices=execute.BACKENDS)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--fresh", action="store_true", help="delete previous results first")
    args = ap.parse_args(argv)
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    backend = execute.resolve_backend(args.backend)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t1p, t2p, op = out / "table1.csv", out / "table2.csv", out / "outcomes.csv"
    if args.fresh:
        for p in (t1p, t2p, op):
            p.unlink(missing_ok=True)
    done = _done(t1p, backend)
    for scene in args.scenes:
        if scene in done:
            print(f"{scene}: already in {t1p}, skipped")
            continue
        t0 = time.perf_counter()
        run = pipeline.erg_scene(scene, seed=args.seed, backend=backend, geometry=cfg)
        t2 = pipeline.table2_rows(run)
        for r in t2:
            r["paper_hypotheses"] = PAPER_T2.get(scene, {}).get(r["cues"], "")
        t1 = pipeline.table1_rows(run)
        for r in t1:
            r["paper_success_tested"] = PAPER_T1.get(scene, {}).get(r["cues"], "")
        # outcomes first, table1 last: table1 marks the scene as finished
        write_csv(op, pipeline.outcome_rows(run), append=True)
        write_csv(t2p, t2, append=True)
        write_csv(t1p, t1, append=True)
        dt = time.perf_counter() - t0
        print(f"\n{scene}: {run.primitives.n} primitives, {dt:.1f} s ({backend})")
        for r in t1:
            print(f"  {r['cues']:>10}: pairs R_g {r['pairs_success_rg']}/{r['pairs']}  "
                  f"held {r['pairs_success_held']}/{r['pairs']}  | hypotheses R_g "
                  f"{r['success_rg']}/{r['executed']}  held {r['success_held']}/{r['executed']}  "
                  f"| paper {r['paper_success_tested']}")
    write_meta(t1p, {"scenes": args.scenes, "backend": backend, "seed": args.seed,
                     "geometry": dataclasses.asdict(cfg)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
