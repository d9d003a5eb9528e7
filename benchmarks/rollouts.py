"""Grasp-rollout throughput: MJX (vmap + scan, all local devices) and MuJoCo Warp vs MuJoCo C.

For one scene, a mixed grasp set is generated from the scene geometry
(`mjxgrasp.sim.fixtures.mixed_grasps`: rim pinches, inverted and wide grasps, side grasps, grasps inside
objects, each EGA in empty air). Each engine of `--engines` (default mjx; `mjx,warp` adds
MuJoCo Warp, `sim.backend_warp`, the optional `warp` extra) runs chunks of each `--batches`
size (one compile per size, timed separately and excluded); the C backend (`mujoco.rollout`,
`--nthread` threads) runs the first `--c-grasps` of the same grasps. The agreement column is
the fraction of those grasps where the engine gives the same reinforcement code as C. Warp
runs the C model's settings (the `--mjx-set` / `--mjx-x64` options are MJX-only) on Warp's
preferred device (the GPU, else the CPU) and has no early exit.
`--clock cpu` times with the process's CPU time (all its threads) instead of wall time: for a
shared machine, where wall time measures the neighbours (the meta file records the clock).

Prints a table and writes `results/bench/rollouts.csv` (columns `device, scene, backend, batch,
steps, grasps_per_s, steps_per_s, agreement_vs_c`) plus `rollouts.meta.json` (config,
versions, commit, devices). `device` is the machine's accelerator name ('cpu' without one;
the C row ran on that machine's CPU cores, `backend` = c<threads>; MJX rows run with other
settings than C, `--mjx-set` / `--mjx-x64`, say so: `mjx:mjx_box_depth=sat+x64`). `steps` is the protocol's
step count per grasp; steps/s counts grasp-steps (batch * steps / wall time).

What limits MJX speed (measured on the CPU, one vmapped step of 32 pinches): the constraint
rows. All 254 candidate contacts of the cup: 123 steps/s; capped at 48 (`max_contact_points`,
the default): 917; at 24: 1520 (but 32 already overflows on ~15% of the mixed set);
2 instead of 6 solver iterations: 1271. Try `--set max_contact_points=... --set
iterations=... --set ls_iterations=...` on the GPU; agreement_vs_c shows the cost.

  python benchmarks/rollouts.py                       # CPU: tiny defaults
  python benchmarks/rollouts.py --batches 1024,4096,16384,65536 --c-grasps 2048   # GPU
  python benchmarks/rollouts.py --engines mjx,warp --batches 64 --c-grasps 64 --nthread 1 \
      --clock cpu --out results/bench/rollouts_mixed_warp.csv   # CPU: Warp vs C vs MJX
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

COLUMNS = ["device", "scene", "backend", "batch", "steps", "grasps_per_s", "steps_per_s",
           "agreement_vs_c"]
ENGINES = ("mjx", "warp")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default="cup")
    p.add_argument("--batches", default=None,
                   help="comma-separated MJX batch sizes (default: 128 on CPU, 1024,4096,16384 on GPU)")
    p.add_argument("--c-grasps", type=int, default=None,
                   help="grasps for the C backend (default: the smallest batch)")
    p.add_argument("--nthread", type=int, default=None, help="C threads (default: all cores)")
    p.add_argument("--repeat", type=int, default=2, help="timed MJX runs per batch (best kept)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a SimConfig field for both engines (repeatable)")
    p.add_argument("--mjx-set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a SimConfig field for MJX only (repeatable): the agreement "
                        "column then compares cheaper MJX settings with the C reference")
    p.add_argument("--early-exit", action="store_true",
                   help="both engines stop grasps decided by an early contact (R_fe): C at the "
                        "first contact, MJX after the settle phase (`execute.make_runner`)")
    p.add_argument("--mjx-x64", action="store_true",
                   help="run MJX in float64 (jax.enable_x64), MuJoCo C's precision")
    p.add_argument("--engines", default="mjx",
                   help=f"comma-separated engines timed beside C: {', '.join(ENGINES)} "
                        "(default mjx)")
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                   help="wall time, or the process's CPU time (a shared machine)")
    p.add_argument("--out", default="results/bench/rollouts.csv")
    p.add_argument("--append", action="store_true", help="append rows to an existing CSV")
    args = p.parse_args(argv)
    args.engines = [e.strip() for e in args.engines.split(",") if e.strip()]
    bad = [e for e in args.engines if e not in ENGINES]
    if bad or not args.engines:
        p.error(f"--engines: unknown {bad or 'empty list'}; valid: {', '.join(ENGINES)}")
    if "warp" in args.engines and args.early_exit:
        p.error("--early-exit: the warp engine has no early exit")
    return args


def _clock(args):
    return time.process_time if args.clock == "cpu" else time.perf_counter


def _engine_rows(args, engine, sim_e, batches, first, out_c, n_c, device, steps):
    """Time `engine` ('mjx' or 'warp') at each batch size (compile excluded) against the C
    codes `out_c`."""
    import numpy as np

    from mjxgrasp.execute import evaluate, make_runner

    # 'mjx', or e.g. 'mjx:mjx_box_depth=sat+x64' when MJX ran with other settings than C
    opts = [] if engine != "mjx" else list(args.mjx_set) + (["x64"] if args.mjx_x64 else []) + (
        ["early_exit"] if args.early_exit else [])
    label = engine + (":" + "+".join(opts) if opts else "")
    clock = _clock(args)
    rows = []
    for b in batches:
        runner = make_runner(sim_e, engine, chunk=b, early_exit=args.early_exit)
        where = (f"{len(runner.devices)} device(s)" if engine == "mjx"
                 else f"Warp device {runner.device}")
        g = first(b)
        t0 = clock()
        out = evaluate(runner, g)
        t_compile = clock() - t0
        best = float("inf")
        for _ in range(args.repeat):
            t0 = clock()
            out = evaluate(runner, g)
            best = min(best, clock() - t0)
        k = min(b, n_c)
        agree = float(np.mean(out.code[:k] == out_c.code[:k]))
        rows.append(dict(device=device, scene=args.scene, backend=label, batch=b, steps=steps,
                         grasps_per_s=b / best, steps_per_s=b * steps / best,
                         agreement_vs_c=agree))
        print(f"{label} batch {b} (chunk {runner.chunk}, {where}): first call "
              f"{t_compile:.1f} s, best {best:.3f} s ({args.clock}), agreement {agree:.3f} on {k}",
              flush=True)
    return rows


def main(argv=None) -> int:
    args = parse_args(argv)
    import contextlib

    import jax
    import numpy as np

    from mjxgrasp.config import parse_sets, replace
    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.sim import protocol
    from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import take

    if "warp" in args.engines:
        from mjxgrasp.sim import backend_warp

        if not backend_warp.available():
            print(f"error: --engines warp needs MuJoCo Warp: {backend_warp.INSTALL}",
                  file=sys.stderr)
            return 2
    cfg = replace(protocol.default_config(), parse_sets(args.set))
    dev0 = jax.devices()[0]
    device = "cpu" if dev0.platform == "cpu" else dev0.device_kind
    default_batches = "128" if dev0.platform == "cpu" else "1024,4096,16384"
    batches = [int(b) for b in (args.batches or default_batches).split(",")]
    n_c = args.c_grasps or min(batches)
    nthread = args.nthread or os.cpu_count()

    sim = build_model(args.scene, cfg)
    mjx_overrides = parse_sets(args.mjx_set)
    cfg_mjx = replace(cfg, mjx_overrides)
    # float64 MJX: the model is built and every MJX call traced inside jax.enable_x64
    x64 = jax.enable_x64(True) if args.mjx_x64 else contextlib.nullcontext()
    steps = cfg.n_steps
    g_all = mixed_grasps(object_boxes(sim), max(max(batches), n_c), seed=args.seed)
    first = lambda n: take(g_all, np.arange(n))  # noqa: E731

    rows = []
    g_c = first(n_c)
    runner_c = make_runner(sim, "c", nthread=nthread, chunk=max(64, n_c // 4),
                           early_exit=args.early_exit)
    evaluate(runner_c, first(min(n_c, nthread)))  # warm the thread pool
    clock = _clock(args)
    t0 = clock()
    out_c = evaluate(runner_c, g_c)
    t_c = clock() - t0
    rows.append(dict(device=device, scene=args.scene,
                     backend=f"c{nthread}" + (":early_exit" if args.early_exit else ""),
                     batch=n_c, steps=steps, grasps_per_s=n_c / t_c,
                     steps_per_s=n_c * steps / t_c, agreement_vs_c=1.0))
    print(f"C ({nthread} threads): {n_c} grasps in {t_c:.2f} s ({args.clock})", flush=True)

    for engine in args.engines:
        if engine == "mjx":
            with x64:
                sim_mjx = (build_model(args.scene, cfg_mjx) if (args.mjx_set or args.mjx_x64)
                           else sim)
                rows += _engine_rows(args, "mjx", sim_mjx, batches, first, out_c, n_c, device,
                                     steps)
        else:  # the C model's settings: the MJX-only options do not apply
            rows += _engine_rows(args, engine, sim, batches, first, out_c, n_c, device, steps)

    print()
    print(" | ".join(f"{c:>14}" for c in COLUMNS))
    for r in rows:
        print(" | ".join(f"{r[c]:>14.4g}" if isinstance(r[c], float) else f"{r[c]!s:>14}"
                         for c in COLUMNS))
    c_rate = rows[0]["grasps_per_s"]
    for r in rows[1:]:
        print(f"{r['backend']} batch {r['batch']}: {r['grasps_per_s'] / c_rate:.2f}x the C backend")

    out_path = Path(args.out)
    new = not (args.append and out_path.exists())
    write_csv(out_path, [{c: (f"{r[c]:.6g}" if isinstance(r[c], float) else r[c]) for c in COLUMNS}
                         for r in rows], COLUMNS, append=args.append)
    write_meta(out_path, {"scene": args.scene, "batches": batches, "c_grasps": n_c,
                          "nthread": nthread, "repeat": args.repeat, "seed": args.seed,
                          "sim_config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
                          "mjx_overrides": mjx_overrides, "mjx_x64": args.mjx_x64,
                          "early_exit": args.early_exit, "engines": args.engines,
                          "clock": args.clock, "warp_versions": _warp_versions(args),
                          "steps": steps}, append=not new)
    print(f"wrote {out_path}")
    return 0


def _warp_versions(args) -> dict | None:
    """mujoco-warp and warp-lang versions where Warp ran (results.py records the others)."""
    if "warp" not in args.engines:
        return None
    import importlib.metadata as md

    return {n: md.version(n) for n in ("mujoco-warp", "warp-lang")}


if __name__ == "__main__":
    sys.exit(main())
