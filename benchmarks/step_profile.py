"""Where an MJX grasp step spends its time: one vmapped batch, stage by stage.

The mixed grasp set of `benchmarks/rollouts.py` is run to step `--at` of the protocol (default:
the middle of the close phase, when the fingers touch the objects) by the rollout's own steps
(`rollout.make_state_at`), and from that batched state each stage below is jitted, vmapped and
timed on its own (median of `--repeats`):

  kinematics      positions and frames of all bodies and geoms
  collision       kinematics + every candidate geom pair (MJX's JAX backend evaluates all)
  fwd_position    kinematics, inertia, factorisation, collision and constraint rows
  forward         fwd_position + velocity, actuation, the constraint solver (Newton)
  step            forward + implicitfast integration (the rollout's unit of work)

`solver` (forward - fwd_position) is a difference of two medians (separately compiled
functions fuse differently, so `forward` can even come out slower than `step`; integration
is not split off for that reason). Prints a table; writes `results/bench/step_profile.csv` (`device, batch, stage, ms,
share_of_step`) with its meta file. Ratios between stages are what this is for: which part to
cut (contacts, pairs, iterations) to make rollouts faster.

  python benchmarks/step_profile.py                    # CPU: batch 64
  python benchmarks/step_profile.py --batches 4096,16384   # GPU
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

COLUMNS = ["device", "batch", "stage", "ms", "share_of_step"]
STAGES = ("kinematics", "collision", "fwd_position", "forward", "step")


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default="cup")
    p.add_argument("--batches", default=None, help="comma-separated (default 64 on CPU, 4096,16384 on GPU)")
    p.add_argument("--at", type=int, default=None, help="protocol step of the profiled state")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--out", default="results/bench/step_profile.csv")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    import jax
    import jax.numpy as jnp
    import numpy as np

    from mjxgrasp.config import parse_sets, replace
    from mjxgrasp.sim import import_mjx, protocol
    from mjxgrasp.sim.backend_mjx import MATMUL_PRECISION, grasp_arrays
    from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.rollout import make_state_at, put_model
    from mjxgrasp.types import take

    mjx = import_mjx()
    jax.config.update("jax_default_matmul_precision", MATMUL_PRECISION)
    cfg = replace(protocol.default_config(), parse_sets(args.set))
    dev0 = jax.devices()[0]
    device = "cpu" if dev0.platform == "cpu" else dev0.device_kind
    batches = [int(b) for b in (args.batches or ("64" if dev0.platform == "cpu"
                                                  else "4096,16384")).split(",")]
    ph = cfg.phases
    at = args.at if args.at is not None else (ph.settle + ph.grasp) // 2
    sim = build_model(args.scene, cfg)
    mx = put_model(sim)
    d0 = mjx.make_data(mx)
    g_all = mixed_grasps(object_boxes(sim), max(batches), seed=args.seed)
    state_at = make_state_at(sim, mx)

    fns = {"kinematics": mjx.kinematics, "collision": lambda m, d: mjx.collision(m, mjx.kinematics(m, d)),
           "fwd_position": mjx.fwd_position, "forward": mjx.forward, "step": mjx.step}
    rows = []
    for b in batches:
        arrays = [jnp.asarray(a) for a in grasp_arrays(take(g_all, np.arange(b)))]
        t0 = time.perf_counter()
        d = jax.block_until_ready(jax.jit(jax.vmap(state_at, in_axes=(None, 0, 0, 0, 0, 0)))(
            at, *arrays))
        print(f"batch {b}: state at step {at} in {time.perf_counter() - t0:.1f} s", flush=True)
        ms = {}
        for name in STAGES:
            f = jax.jit(jax.vmap(lambda dd, f=fns[name]: f(mx, dd)))
            jax.block_until_ready(f(d))
            ts = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                jax.block_until_ready(f(d))
                ts.append(1e3 * (time.perf_counter() - t0))
            ms[name] = statistics.median(ts)
        ms["solver"] = ms["forward"] - ms["fwd_position"]
        for name, v in ms.items():
            rows.append({"device": device, "batch": b, "stage": name, "ms": f"{v:.4g}",
                         "share_of_step": f"{v / ms['step']:.3f}"})
            print(f"{device:>12} {b:>7} {name:>13} {v:>10.3f} ms {v / ms['step']:>7.1%}", flush=True)
    out = Path(args.out)
    write_csv(out, rows, COLUMNS)
    write_meta(out, {"scene": args.scene, "batches": batches, "at_step": at, "repeats": args.repeats,
                     "seed": args.seed, "ncon_candidates": int(d0._impl.contact.dist.shape[0]),
                     "sim_config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__}})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
