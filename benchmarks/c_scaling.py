"""The CPU path: MuJoCo C backend throughput against threads, with and without early exit.

On a grasp set like the first paper's ungrouped hypotheses (most end in an early contact):
the cup's stereo primitives (those of the committed full-run archive
`results/erg/full/<scene>.s0.npz` when there is one, so no OpenCV is needed) -> all 8 C(N, 2)
hypotheses -> a seeded sample of `--grasps` of
them. Each configuration (threads x early exit) runs the same grasps once after a warm-up;
the codes must be identical across configurations (early exit changes no code).

With `--mjx-grasps N` MJX also runs the first N grasps without and with its early exit (one
chunk; on a CPU only the ratio means something, MJX is for the GPU).

Writes results/bench/c_scaling.csv (device, scene, backend, threads, early_exit, grasps, seconds,
grasps_per_s, stopped_share, mean_steps: protocol steps simulated per grasp,
speedup_vs_1_thread) + .meta.json. The projected time of the full
first-paper experiment (all hypotheses of the four scenes) at that rate is printed.

    python benchmarks/c_scaling.py [--grasps 4096] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ["device", "scene", "backend", "threads", "early_exit", "grasps", "seconds", "grasps_per_s",
           "stopped_share", "mean_steps", "speedup_vs_1_thread"]


def full_grasps() -> int:
    """Hypotheses of the full first-paper experiment: the 'none' counts of results/erg/table2.csv
    at seed 0 (every other cue combination's hypotheses are among them)."""
    import csv

    path = ROOT / "results" / "erg" / "table2.csv"
    with open(path, newline="") as f:
        return sum(int(r["hypotheses"]) for r in csv.DictReader(f)
                   if r["cues"] == "none" and r["seed"] == "0")


def mjx_rows(sim, g, codes_c) -> list[dict]:
    """MJX on `g` without and with its early exit, each timed on its second call (the first
    compiles); the codes must agree between the two."""
    import jax

    from mjxgrasp import execute

    dev = jax.devices()[0]
    device = f"cpu ({os.cpu_count()} cores)" if dev.platform == "cpu" else dev.device_kind
    rows, first, base = [], None, None
    for early in (False, True):
        runner = execute.make_runner(sim, "mjx", chunk=g.m, early_exit=early)
        execute.evaluate(runner, g)  # compile
        t0 = time.perf_counter()
        out = execute.evaluate(runner, g)
        dt = time.perf_counter() - t0
        first = out.code if first is None else first
        if not np.array_equal(first, out.code):
            raise SystemExit("MJX codes differ with the early exit")
        rate = g.m / dt
        base = base or rate
        rows.append(dict(device=device, scene=sim.scene, backend="mjx", threads="",
                         early_exit=early, grasps=g.m, seconds=round(dt, 2),
                         grasps_per_s=round(rate, 2),
                         stopped_share=round(float(np.mean(out.steps < sim.cfg.n_steps)), 4),
                         mean_steps=round(float(np.mean(out.steps)), 1),
                         speedup_vs_1_thread=""))
        print(f"MJX, early exit {early}: {rate:.2f} grasps/s ({rate / base:.2f}x); codes agree "
              f"with C on {np.mean(out.code == codes_c[:g.m]):.3f}", flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="cup")
    ap.add_argument("--grasps", type=int, default=4096)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mjx-grasps", type=int, default=0,
                    help="also MJX with and without its early exit on the first N of the "
                         "grasps (one chunk; compile excluded): the ratio, not a speed")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "c_scaling.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp import execute
    from mjxgrasp.erg import cues
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import take
    from mjxgrasp.pipeline import primitives_for

    # the primitives of the committed full run where there is one: no vision, no OpenCV
    prims, _ = primitives_for(args.scene, 0, ROOT / "results" / "erg" / "full")
    allg = cues.generate(prims, "none")
    rng = np.random.default_rng(args.seed)
    idx = np.sort(rng.choice(np.flatnonzero(allg.valid), min(args.grasps, int(allg.valid.sum())),
                             replace=False))
    g = take(allg, idx)
    sim = build_model(args.scene)
    total = full_grasps()
    rows, codes, base = [], None, {}
    for early in (False, True):
        for n in args.threads:
            runner = execute.make_runner(sim, "c", nthread=n, early_exit=early)
            execute.evaluate(runner, take(g, np.arange(min(64, g.m))))  # warm the pool
            t0 = time.perf_counter()
            out = execute.evaluate(runner, g)
            dt = time.perf_counter() - t0
            if codes is None:
                codes = out.code
            if not np.array_equal(codes, out.code):
                raise SystemExit(f"codes differ at {n} threads, early exit {early}")
            rate = g.m / dt
            base.setdefault(early, rate if n == 1 else None)
            rows.append(dict(device=f"cpu ({os.cpu_count()} cores)", scene=args.scene,
                             backend="c", threads=n, early_exit=early, grasps=g.m, seconds=round(dt, 2),
                             grasps_per_s=round(rate, 1),
                             stopped_share=round(float(np.mean(out.steps < sim.cfg.n_steps)), 4),
                             mean_steps=round(float(np.mean(out.steps)), 1),
                             speedup_vs_1_thread=round(rate / base[early], 2)
                             if base.get(early) else ""))
            print(f"threads {n}, early exit {early}: {rate:7.1f} grasps/s; the full experiment "
                  f"({total} grasps) would take {total / rate / 60:.1f} min", flush=True)
    if args.mjx_grasps:
        rows += mjx_rows(sim, take(g, np.arange(min(args.mjx_grasps, g.m))), codes)
    out_path = write_csv(args.out, rows, COLUMNS)
    write_meta(out_path, {"scene": args.scene, "grasps": g.m, "threads": args.threads,
                          "seed": args.seed, "sim_config": vars(sim.cfg)})
    print(f"wrote {out_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
