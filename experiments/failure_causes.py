"""What an early failure (R_fe) touched first: gripper part x what it hit, per scene and EGA.

Most of Table I's failures are R_fe ("a contact was detected before the grasp was executed",
ERG sec. VI). This replays every R_fe grasp of the `gr` hypotheses (Table I's first column)
in MuJoCo's C engine, step by step through the approach, and records the first contact whose
normal force exceeds the protocol's `f_contact` on a gripper geom:

  part     palm | tip (finger end, along n; also its corners) | pad (inner finger face) |
           outer (outer finger face) | edge (the finger's narrow faces, along a)
  touched  table | the object's catalog kind (cup, plate, ...) | other object of the scene

The replay (`mjxgrasp.execute.replay`) uses the C backend's own initial states and controls,
so it sees the grasps the tables counted; the contact naming is `mjxgrasp.sim.contacts`. A grasp whose replay finds no such contact is reported as
`none` (the R_fe came from a touch sensor reading without a single contact above the
threshold, e.g. several small ones).

Writes `results/erg/failure_causes.csv` (`scene, ega, part, touched, grasps, share_of_fe`)
and its meta file; prints one table per scene.

    python experiments/failure_causes.py [--scenes plate cup] [--cues gr]
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent

COLUMNS = ["scene", "ega", "part", "touched", "grasps", "share_of_fe"]
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--cues", default="gr")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "failure_causes.csv"))
    args = ap.parse_args(argv)

    import numpy as np
    from tqdm import tqdm

    from mjxgrasp.pipelines import erg as pipeline
    from mjxgrasp.execute import replay
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import EGA_NAMES, R_FE

    rows = []
    for scene in args.scenes:
        run = pipeline.erg_scene(scene, seed=args.seed, cues=(args.cues,), backend="c")
        g, out = run.grasps[args.cues], run.outcomes[args.cues]
        idx = np.nonzero(np.asarray(out.code) == R_FE)[0]
        sim = build_model(scene, seed=args.seed)
        counts = collections.Counter()
        for k in tqdm(idx, desc=f"{scene} R_fe replay", leave=False):
            touch = replay(sim, g, int(k), until=sim.cfg.phases.settle).first_touch
            part, touched = (touch.part, touch.touched) if touch else ("none", "none")
            counts[(EGA_NAMES[int(g.ega[k])], part, touched)] += 1
        n_fe = max(1, len(idx))
        print(f"\n{scene}: {len(idx)} R_fe of {g.m} '{args.cues}' hypotheses")
        print(f"{'ega':>5} {'part':>6} {'touched':>12} {'grasps':>7} {'share':>6}")
        for (ega, part, touched), v in sorted(counts.items(), key=lambda kv: -kv[1]):
            print(f"{ega:>5} {part:>6} {touched:>12} {v:>7} {v / n_fe:>6.1%}")
            rows.append({"scene": scene, "ega": ega, "part": part, "touched": touched,
                         "grasps": v, "share_of_fe": f"{v / n_fe:.4f}"})
    out = Path(args.out)
    write_csv(out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "cues": args.cues, "seed": args.seed, "backend": "c"})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
