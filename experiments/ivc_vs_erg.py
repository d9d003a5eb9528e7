"""The two papers' grasps on the same scenes, executed: IVC's best planes vs ERG's hypotheses.

For each IVC scene: the second paper's pipeline gives its ranked planes and one grasp per plane
(the five best reachable) of the object its attention fixates (`ivc.attention`; run 0's image
noise), the first paper's pipeline gives its grouped hypotheses (`gr`, the paper's Table I
cue) over the whole scene; both are executed with the same engine and protocol. (On a scene
of several objects IVC grasps one object, ERG all of them.) Per method and scene:
  grasps tested, R_g and held successes per tested grasp, objects of the scene with a held
  grasp, and the number of grasps needed to find the first held success: IVC tries its grasps
  in rank order (support); ERG has no ranking, so its number is the expectation under a random
  order, (n + 1) / (k + 1) for k successes among n grasps (hypergeometric), and n + 1 (none
  found) when k = 0.

Writes results/ivc/vs_erg.csv (+ .meta.json).

    python experiments/ivc_vs_erg.py [--scenes canister] [--backend c]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("puncher", "tape", "canister", "magnifier_clutter")
COLUMNS = ["scene", "method", "tested", "success_rg", "rate_rg", "held", "rate_held",
           "objects", "objects_held", "grasps_to_first_held", "ranked"]


def first_success(ok: np.ndarray, ranked: bool) -> float:
    """Grasps tried until the first success (rank order, or the random-order expectation)."""
    n, k = int(ok.size), int(ok.sum())
    if ranked:
        hit = np.flatnonzero(ok)
        return float(hit[0] + 1) if hit.size else float(n + 1)
    return (n + 1) / (k + 1) if k else float(n + 1)


def row(scene, method, o, valid, n_objects, ranked) -> dict:
    ex = np.asarray(o.executed, bool) & valid
    rg = (np.asarray(o.code) == 0) & ex
    held = np.asarray(o.held, bool) & ex
    objs = {int(i) for i in np.asarray(o.object_index)[held] if i >= 0}
    n = int(ex.sum())
    return dict(scene=scene, method=method, tested=n, success_rg=int(rg.sum()),
                rate_rg=round(rg.sum() / n, 4) if n else "", held=int(held.sum()),
                rate_held=round(held.sum() / n, 4) if n else "", objects=n_objects,
                objects_held=len(objs), grasps_to_first_held=round(first_success(held[ex], ranked), 2),
                ranked=ranked)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    from mjxgrasp.sim import engines

    ap.add_argument("--backend", default="auto", choices=engines.choices(),
                    help=engines.help_text())
    ap.add_argument("--erg-cues", default="gr")
    ap.add_argument("--out", default=str(ROOT / "results" / "ivc" / "vs_erg.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp import execute
    from mjxgrasp.pipelines import erg
    from mjxgrasp.pipelines import ivc
    from mjxgrasp.sim.model import build_model

    rows = []
    for scene in args.scenes:
        sim = build_model(scene)
        runner = execute.make_runner(sim, args.backend)
        res, _ = ivc.ivc_scene(scene)
        o = execute.evaluate(runner, res.grasps)
        rows.append(row(scene, "ivc", o, np.asarray(res.grasps.valid, bool), sim.n_objects, True))
        run = erg.erg_scene(scene, cues=(args.erg_cues,), backend=args.backend)
        g = run.grasps[args.erg_cues]
        rows.append(row(scene, f"erg_{args.erg_cues}", run.outcomes[args.erg_cues],
                        np.asarray(g.valid, bool), sim.n_objects, False))
        for r in rows[-2:]:
            print(f"{scene:>18} {r['method']:>7}: held {r['held']}/{r['tested']}, R_g "
                  f"{r['success_rg']}/{r['tested']}, first held after "
                  f"{r['grasps_to_first_held']} grasps", flush=True)
    out = write_csv(args.out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "backend": args.backend, "erg_cues": args.erg_cues})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
