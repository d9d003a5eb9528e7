"""Unstable grasps per 10 000 on mesh scenes against the built-in scenes, in one engine.

For each scene (the four ERG scenes, then the mesh clutter scenes of `examples/novel/`, or
`--scenes` names and scene files), `--grasps` grasps of the fixed mixed set around the
scene's objects (`sim.fixtures.mixed_grasps`: rim pinches, inverted, wide, side and inside
grasps, each EGA in empty air) run in MuJoCo C through the whole protocol (no early exit, so
a divergence anywhere in the lift or hold is seen). A grasp is unstable when MuJoCo warned
of a divergence (`R_UNSTABLE`); overflow (`R_OVERFLOW`) is counted apart;
`unstable_early_exit` counts the unstable grasps of the same set run with the engine's default
early exit (what `mjxgrasp run` and `evaluate` report: a grasp stopped at its first touch
before the target pose is R_fe, whatever the protocol would have done after it).
Columns: scene, kind (built-in / mesh), objects, ls_iterations (the line-search steps the
scene's model got: `SimConfig.mesh_ls_iterations` where it holds a scene-file object, see
`mjxgrasp.sim.protocol`), grasps, unstable, unstable_per_10k, overflow, unstable_early_exit,
seconds. Prints the table; writes `--out` (default
results/bench/mesh_stability.csv) and its .meta.json.

    python benchmarks/mesh_stability.py                 # all scenes, 10 000 grasps each
    python benchmarks/mesh_stability.py --grasps 200 --scenes cup examples/novel/clutter_0.yaml
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUILTIN = ("plate", "cup", "cup_knife", "box_cup_bottle")
COLUMNS = ["scene", "kind", "objects", "ls_iterations", "grasps", "unstable", "unstable_per_10k", "overflow",
           "unstable_early_exit", "seconds"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=None,
                    help="scene names or files (default: the ERG scenes and examples/novel/"
                         "clutter_*.yaml)")
    ap.add_argument("--grasps", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nthread", type=int, default=None)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "mesh_stability.csv"))
    args = ap.parse_args(argv)
    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.results import write_csv, write_meta
    from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import R_OVERFLOW, R_UNSTABLE

    scenes = args.scenes or [*BUILTIN, *sorted(str(p.relative_to(ROOT)) for p in
                                               (ROOT / "examples" / "novel").glob("clutter_*.yaml"))]
    rows = []
    for scene in scenes:
        path = ROOT / scene
        sim = build_model(str(path) if path.suffix in (".yaml", ".yml") else scene)
        g = mixed_grasps(object_boxes(sim), args.grasps, seed=args.seed)
        t0 = time.perf_counter()
        out = evaluate(make_runner(sim, "c", nthread=args.nthread, early_exit=False), g)
        dt = time.perf_counter() - t0
        fast = evaluate(make_runner(sim, "c", nthread=args.nthread), g)
        n = int(out.executed.sum())
        unstable = int((out.code == R_UNSTABLE).sum())
        rows.append(dict(scene=scene, kind="built-in" if scene in BUILTIN else "mesh",
                         objects=sim.n_objects,
                         ls_iterations=int(sim.mj_model.opt.ls_iterations), grasps=n, unstable=unstable,
                         unstable_per_10k=round(1e4 * unstable / max(n, 1), 2),
                         overflow=int((out.code == R_OVERFLOW).sum()),
                         unstable_early_exit=int((fast.code == R_UNSTABLE).sum()),
                         seconds=round(dt, 1)))
        print(" | ".join(f"{rows[-1][c]!s:>10}" for c in COLUMNS), flush=True)
    for kind in ("built-in", "mesh"):
        sub = [r for r in rows if r["kind"] == kind]
        if sub:
            u, n = sum(r["unstable"] for r in sub), sum(r["grasps"] for r in sub)
            print(f"{kind}: {u} unstable in {n} grasps ({1e4 * u / max(n, 1):.2f} per 10 000)")
    write_csv(Path(args.out), rows, COLUMNS)
    write_meta(Path(args.out), {"scenes": scenes, "grasps": args.grasps, "seed": args.seed,
                                "engine": "c", "early_exit": False})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
