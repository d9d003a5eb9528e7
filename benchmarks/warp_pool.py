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
`--profile N` also steps N uninterrupted grasps of each scene eagerly under MJWarp's event
tracer (CUDA only) and writes the time of each stage per step (`<out stem>.profile.csv`), with
the most contacts and constraint rows a world needed.

Prints a table; writes `--out` (default results/bench/rollouts_warp.csv, appended with
--append) and its .meta.json.

    python benchmarks/warp_pool.py --scenes cup --sample 256 --nworld 64     # CPU smoke
    python benchmarks/warp_pool.py --sample 65536 --nworld 8192 16384 32768 --profile 8192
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
    print(msg, flush=True)


def parse_variant(text: str) -> tuple[str, dict]:
    """'name:key=value,...' -> (name, WarpRunner keyword arguments; opt.* in kw['opt'])."""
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
        elif k in ("nconmax", "njmax", "check_every", "chunk"):
            kw[k] = int(val)
        else:
            raise ValueError(f"--variants {text!r}: unknown option {k!r}")
    if opt:
        kw["opt"] = opt
    return name or "default", kw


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


def profile(sim, g, n: int, out_rows: list, device_name: str) -> None:
    """Step n uninterrupted grasps eagerly under MJWarp's event tracer; per-stage ms a step."""
    import warp as wp
    from mujoco_warp._src import warp_util

    from mjxgrasp.sim.backend_warp import WarpRunner
    from mjxgrasp.types import take

    r = WarpRunner(sim, nworld=n, chunk=n, graph=False)
    sub = take(g, np.arange(min(n, g.m)))
    r.summaries(sub)  # load every module
    T = sim.cfg.n_steps
    ncon, nefc = [], []
    with wp.ScopedDevice(r.device):
        r._start(sub, None)
        trace: dict = {}
        with warp_util.EventTracer(enabled=True) as tracer:
            for t in range(T):
                r._mjw.step(r.m, r.d)  # the controls of step 0 are irrelevant to the cost
                wp.synchronize_device(r.device)
                step_trace = tracer.trace()
                for k, (times, sub_trace) in step_trace.items():
                    trace.setdefault(k, []).append(sum(times))
                    for k2, (t2, _) in sub_trace.items():
                        trace.setdefault(f"{k}.{k2}", []).append(sum(t2))
                ncon.append(int(r.d.nacon.numpy()[0]))
                nefc.append(int(r.d.nefc.numpy().max()))
                # a fresh stack each step: EventTracer keeps appending otherwise
                warp_util._STACK = {}
        wp.synchronize_device(r.device)
    for k, v in trace.items():
        out_rows.append(dict(device=device_name, scene=sim.scene, nworld=n, stage=k,
                             ms_per_step=round(float(np.mean(v)), 4),
                             max_contacts_per_world=round(max(ncon) / n, 2),
                             max_efc_rows=max(nefc)))
    say(f"profile {sim.scene} ({n} worlds, {T} eager steps): "
        + ", ".join(f"{k} {np.mean(v):.3f} ms" for k, v in trace.items() if "." not in k)
        + f"; contacts <= {max(ncon) / n:.1f} a world (pool max), rows <= {max(nefc)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["plate", "cup", "cup_knife", "box_cup_bottle"])
    ap.add_argument("--sample", type=int, default=4096, help="hypotheses per scene (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nworld", type=int, nargs="+", default=[16384])
    ap.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--profile", type=int, default=0, help="worlds of the eager profile (0: none)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "rollouts_warp.csv"))
    ap.add_argument("--append", action="store_true")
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
    rows, prof = [], []
    for scene in args.scenes:
        sim = build_model(scene)
        g, code_c, held_c = sample(scene, args.sample, args.seed)
        say(f"{scene}: {g.m} hypotheses")
        for name, kw in variants:
            for nw in args.nworld:
                kw2 = dict(kw)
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
                           options=";".join(f"{k}={v}" for k, v in kw.items()))
                rows.append(row)
                say(f"  {name} nworld {nw}: first {first:.1f} s, {best:.3f} s, "
                    f"{row['grasps_per_s']:.0f} grasps/s, {row['ms_per_step']:.2f} ms a pool "
                    f"step, occupancy {row['occupancy']:.2f}, codes {row['code_agree']:.4f}, "
                    f"held {row['held_agree']:.4f} equal to C")
                del r
        if args.profile and dev.is_cuda:
            profile(sim, g, args.profile, prof, device_name)
    say("")
    say(" | ".join(f"{c:>12}" for c in COLUMNS[:16]))
    for r in rows:
        say(" | ".join(f"{r[c]!s:>12}" for c in COLUMNS[:16]))
    out = Path(args.out)
    write_csv(out, rows, COLUMNS, append=args.append)
    write_meta(out, {"scenes": args.scenes, "sample": args.sample, "seed": args.seed,
                     "nworld": args.nworld, "variants": args.variants, "repeat": args.repeat,
                     "device": device_name, "warp_device": str(dev)}, append=args.append)
    if prof:
        pout = out.with_name(out.stem + ".profile.csv")
        write_csv(pout, prof, list(prof[0]), append=args.append)
        say(f"wrote {pout}")
    say(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
