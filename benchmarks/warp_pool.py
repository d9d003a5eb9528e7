"""MuJoCo Warp's pool of worlds on the experiment's own hypotheses: grasps/s per lever, with the
codes and `held` against the archived MuJoCo C run of the same grasps.

For each scene of `--scenes`, `--sample` hypotheses are drawn (seeded) from the full-run archive
`results/erg/full/<scene>.s0.npz` (regenerated from its primitives, as `full_run.py` does; the
archive holds the uninterrupted C run's codes and `held`). Each variant of `--variants` (a name
and WarpRunner options, `name:key=value,key=value`; `opt.<field>=v` sets an MJWarp `Model.opt`
field) runs them through pools of each `--nworld` size: the first call (kernels compiled or
read from Warp's cache, the graph captured, the fold compiled) is timed apart, then the best of
`--repeat` calls. Columns:
  device, scene, variant, nworld, chunk, grasps, first_s, wall_s, grasps_per_s,
  pool_steps (protocol steps the pool took), grasp_steps (steps the grasps needed),
  occupancy (grasp_steps / (pool_steps * nworld)), ms_per_step (wall / pool_steps),
  world_steps_per_s, code_agree, held_agree (fractions equal to the archive), options.
`--c-workers N` adds, per scene, the sample's first `--c-grasps` in N MuJoCo C worker processes
(full_run.py's engine: early exit, sweep, stop_decided), timed on the same machine.

Prints a table; writes `--out` (default results/bench/rollouts_warp.csv, appended with
--append) and its .meta.json.

    python benchmarks/warp_pool.py --scenes cup --sample 256 --nworld 64     # CPU smoke
    python benchmarks/warp_pool.py --sample 131072 --nworld 16384 32768 --c-workers 16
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

COLUMNS = ["device", "scene", "variant", "nworld", "chunk", "grasps", "first_s", "wall_s",
           "grasps_per_s", "pool_steps", "grasp_steps", "occupancy", "ms_per_step",
           "world_steps_per_s", "code_agree", "held_agree", "options"]
DEFAULT_VARIANTS = ["pool:", "full:early_exit=0"]


def say(msg: str) -> None:
    """`mjxgrasp.log.say` on stdout (this benchmark's log is its stdout)."""
    from mjxgrasp.log import say as log

    log(msg, file=sys.stdout)


def parse_variant(text: str) -> tuple[str, dict]:
    """'name:key=value,...' -> (name, WarpRunner keyword arguments; opt.* in kw['opt'];
    box_box=0 / 1: 'primitive' / 'convex'; nworld=N overrides --nworld)."""
    name, _, rest = text.partition(":")
    kw: dict = {"early_exit": True}
    opt: dict = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        k, _, v = item.partition("=")
        val = float(v) if "." in v else int(v)
        if k.startswith("opt."):
            opt[k[4:]] = val
        elif k in ("early_exit", "stop_decided", "graph"):
            kw[k] = bool(val)
        elif k in ("nconmax", "njmax", "check_every", "chunk", "nworld"):
            kw[k] = int(val)
        elif k == "box_box":
            kw[k] = ("primitive", "convex")[int(val)]
        else:
            raise ValueError(f"--variants {text!r}: unknown option {k!r}")
    if opt:
        kw["opt"] = opt
    return name or "default", kw


def options_text(kw: dict) -> str:
    """'early_exit=True;njmax=256;opt.broadphase=1': a variant's options as one cell."""
    items = [(k, v) for k, v in kw.items() if k != "opt"]
    items += [(f"opt.{k}", v) for k, v in kw.get("opt", {}).items()]
    return ";".join(f"{k}={v}" for k, v in items)


def sample(scene: str, n: int, seed: int):
    """(grasps, archive code, archive held) of n seeded hypotheses of the scene (0: all)."""
    from full_run import SCENES, hypotheses

    from mjxgrasp.types import take

    g, full = hypotheses(scene)
    valid = np.flatnonzero(np.asarray(g.valid, bool))
    if n and n < valid.size:
        rng = np.random.default_rng([seed, SCENES.index(scene)])
        rows = np.sort(rng.choice(valid, n, replace=False))
    else:
        rows = valid
    return take(g, rows), full["code"][rows], full["held"][rows]


def c_row(scene, g, code_c, held_c, args, device_name) -> dict:
    """The sample's first `--c-grasps` in `--c-workers` MuJoCo C worker processes (early exit,
    sweep, stop_decided: full_run.py's engine), timed from the pool's first task (workers
    started and their models built beforehand)."""
    import multiprocessing as mp

    from full_run import FIELDS, _init, _task

    from mjxgrasp.types import take

    n = min(args.c_grasps or g.m, g.m)
    sub = take(g, np.arange(n))
    chunk = max(64, min(1024, -(-n // (4 * args.c_workers))))
    opts = {"sweep": True, "stop_decided": True}
    with mp.get_context("spawn").Pool(args.c_workers, initializer=_init,
                                      initargs=(opts, chunk)) as pool:
        warm = [(scene, 0, take(sub, np.arange(min(n, 8))))] * args.c_workers
        list(pool.imap_unordered(_task, warm))  # every worker builds its model first
        t0 = time.perf_counter()
        jobs = ((scene, s, take(sub, np.arange(s, min(n, s + chunk)))) for s in range(0, n, chunk))
        parts = sorted(pool.imap_unordered(_task, jobs), key=lambda p: p[0])
        wall = time.perf_counter() - t0
    res = {f: np.concatenate([p[1][f] for p in parts]) for f in FIELDS}
    row = dict(device=f"cpu ({os.cpu_count()} cores) beside {device_name}", scene=scene,
               variant=f"c{args.c_workers}", nworld="", chunk=chunk, grasps=n, first_s="",
               wall_s=round(wall, 4), grasps_per_s=round(n / wall, 1), pool_steps="",
               grasp_steps=int(res["steps"].sum()), occupancy="", ms_per_step="",
               world_steps_per_s="",
               code_agree=round(float(np.mean(res["code"] == code_c[:n])), 5),
               held_agree=round(float(np.mean(res["held"] == held_c[:n])), 5),
               options="workers=%d;early_exit+sweep+stop_decided" % args.c_workers)
    say(f"  c{args.c_workers}: {n} grasps in {wall:.2f} s, {row['grasps_per_s']:.0f} grasps/s, "
        f"codes {row['code_agree']:.4f}, held {row['held_agree']:.4f} equal to the archive")
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["plate", "cup", "cup_knife", "box_cup_bottle"])
    ap.add_argument("--sample", type=int, default=4096, help="hypotheses per scene (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nworld", type=int, nargs="+", default=[16384])
    ap.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--c-workers", type=int, default=0,
                    help="also run the sample (its first --c-grasps) in MuJoCo C worker "
                         "processes, full_run.py's (0: no C rows)")
    ap.add_argument("--c-grasps", type=int, default=0, help="grasps of the C rows (0: all)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "rollouts_warp.csv"))
    ap.add_argument("--append", action="store_true")
    ap.add_argument("--tmp-copy", default="", help="also write the table here (a run's later "
                    "steps read it: benchmarks/pick_levers.py)")
    args = ap.parse_args(argv)
    try:
        variants = [parse_variant(v) for v in args.variants]
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    import warp as wp

    from mjxgrasp.sim import backend_warp, outcomes
    from mjxgrasp.sim.model import build_model

    backend_warp.import_warp()
    dev = wp.get_device()
    device_name = dev.name if dev.is_cuda else "cpu"
    say(f"Warp device {dev} ({device_name}), {os.cpu_count()} CPU cores")
    rows = []
    out = Path(args.out)
    write_meta(out, {"scenes": args.scenes, "sample": args.sample, "seed": args.seed,
                     "nworld": args.nworld, "variants": args.variants, "repeat": args.repeat,
                     "c_workers": args.c_workers, "c_grasps": args.c_grasps,
                     "device": device_name, "warp_device": str(dev)}, append=args.append)
    fresh = [not args.append]

    def emit(row):
        """Each row is written the moment it is measured (a run cut short keeps it)."""
        write_csv(out, [row], COLUMNS, append=not fresh[0])
        fresh[0] = False
        if args.tmp_copy:
            write_csv(Path(args.tmp_copy), [row], COLUMNS, append=True)

    for scene in args.scenes:
        sim = build_model(scene)
        g, code_c, held_c = sample(scene, args.sample, args.seed)
        say(f"{scene}: {g.m} hypotheses")
        for name, kw in variants:
            for nw in ([kw["nworld"]] if "nworld" in kw else args.nworld):
                kw2 = {k: v for k, v in kw.items() if k != "nworld"}
                chunk = kw2.pop("chunk", None) or max(g.m, nw)
                t0 = time.perf_counter()
                r = backend_warp.WarpRunner(sim, nworld=nw, chunk=chunk, **kw2)
                s = r.summaries(g)
                first = time.perf_counter() - t0
                best, stats = float("inf"), None
                for _ in range(args.repeat):
                    r.stats = dict.fromkeys(r.stats, 0)
                    t0 = time.perf_counter()
                    s = r.summaries(g)
                    dt = time.perf_counter() - t0
                    if dt < best:
                        best, stats = dt, dict(r.stats)
                o = outcomes.finalize(s, g.ega, sim.cfg)
                row = dict(device=device_name, scene=scene, variant=name, nworld=nw,
                           chunk=chunk, grasps=g.m, first_s=round(first, 2),
                           wall_s=round(best, 4), grasps_per_s=round(g.m / best, 1),
                           pool_steps=stats["pool_steps"], grasp_steps=stats["grasp_steps"],
                           occupancy=round(stats["grasp_steps"] / (stats["pool_steps"] * nw), 4),
                           ms_per_step=round(best / stats["pool_steps"] * 1e3, 4),
                           world_steps_per_s=round(stats["pool_steps"] * nw / best),
                           code_agree=round(float(np.mean(o.code == code_c)), 5),
                           held_agree=round(float(np.mean(o.held == held_c)), 5),
                           options=options_text(kw))
                rows.append(row)
                emit(row)
                say(f"  {name} nworld {nw}: first {first:.1f} s, {best:.3f} s, "
                    f"{row['grasps_per_s']:.0f} grasps/s, {row['ms_per_step']:.2f} ms a pool "
                    f"step, occupancy {row['occupancy']:.2f}, codes {row['code_agree']:.4f}, "
                    f"held {row['held_agree']:.4f} equal to C")
                del r
        if args.c_workers:
            rows.append(c_row(scene, g, code_c, held_c, args, device_name))
            emit(rows[-1])
    say("")
    say(" | ".join(f"{c:>12}" for c in COLUMNS[:16]))
    for r in rows:
        say(" | ".join(f"{r[c]!s:>12}" for c in COLUMNS[:16]))
    say(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
