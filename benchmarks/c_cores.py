"""`evaluate --backend c` on many cores: grasps/s of the C engine's default runner (early
exit, sweep, stop_decided; worker processes from PROCESS_MIN grasps on) at each thread count,
on the experiment's own hypotheses of one scene.

Each thread count runs the same `--grasps` hypotheses (seeded sample of the full-run archive)
through `execute.make_runner(sim, 'c', nthread=k)` and `execute.evaluate`, the path of
`mjxgrasp evaluate --backend c`: once (workers started, timed as `first_s`), then `--repeat`
times (the best kept). Columns: device, scene, nthread, grasps, first_s, wall_s, grasps_per_s,
speedup (over the first thread count's row), codes_equal (to that row's codes), processes.

    python benchmarks/c_cores.py --threads 1 2                # this machine
    python benchmarks/c_cores.py --threads 1 16 --grasps 16384   # the GPU machine's 16 cores
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from mjxgrasp.results import write_csv, write_meta  # noqa: E402

COLUMNS = ["device", "scene", "nthread", "grasps", "first_s", "wall_s", "grasps_per_s",
           "speedup", "codes_equal", "processes"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="cup")
    ap.add_argument("--grasps", type=int, default=4096)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default=f"cpu ({os.cpu_count()} cores)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "c_cores.csv"))
    args = ap.parse_args(argv)
    from warp_pool import sample

    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.sim.model import build_model

    sim = build_model(args.scene)
    g, _, _ = sample(args.scene, args.grasps, args.seed)
    rows, ref = [], None
    for k in args.threads:
        r = make_runner(sim, "c", nthread=k)
        t0 = time.perf_counter()
        out = evaluate(r, g)
        first = time.perf_counter() - t0
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = evaluate(r, g)
            best = min(best, time.perf_counter() - t0)
        procs = r._use_processes(g.m)
        if hasattr(r, "close"):
            r.close()
        if ref is None:
            ref = (best, out.code)
        rows.append(dict(device=args.device, scene=args.scene, nthread=k, grasps=g.m,
                         first_s=round(first, 3), wall_s=round(best, 3),
                         grasps_per_s=round(g.m / best, 1), speedup=round(ref[0] / best, 2),
                         codes_equal=bool(np.array_equal(out.code, ref[1])), processes=procs))
        print(f"{k} threads: {g.m} grasps, first {first:.2f} s, best {best:.3f} s, "
              f"{g.m / best:.0f} grasps/s, x{ref[0] / best:.2f}, processes {procs}", flush=True)
    write_csv(Path(args.out), rows, COLUMNS)
    write_meta(Path(args.out), {"scene": args.scene, "grasps": args.grasps, "seed": args.seed,
                                "threads": args.threads, "repeat": args.repeat})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
