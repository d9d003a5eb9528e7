"""MJX on MuJoCo Warp's kernels (`mjx.put_model(..., impl="warp")`) beside the direct MuJoCo
Warp engine, on the same hypotheses, every grasp run all T steps (neither has an early exit
here): the cost of keeping the JAX path (`jit`, `vmap`, `lax.scan`) around Warp's kernels.

The MJX path: the grasps' initial states and `protocol.combine` controls are JAX arrays, one
jitted `lax.scan` over the protocol's steps of `vmap(mjx.step)` (MJX batches the Warp call
over the vmapped worlds) folds each step's `sensordata` with `outcomes.update`, as
`backend_warp` does. No overflow or divergence test (MJX's Warp data has no per-world overflow
bits): codes are compared with the archived C run only as a check of the physics. The direct
engine: `backend_warp.WarpRunner(early_exit=False)` with one pool of `--batch` worlds.

    python benchmarks/mjx_warp.py --scene cup --batch 16384       # GPU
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

COLUMNS = ["device", "scene", "engine", "batch", "first_s", "wall_s", "grasps_per_s",
           "code_agree", "held_agree"]


def mjx_warp_rows(sim, g, nconmax: int, njmax: int):
    """(jitted run, its inputs) of MJX-Warp over all grasps of `g` at once."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mjxgrasp.sim import outcomes, protocol
    from mjxgrasp.sim.state import joints

    m, cfg, n, T = sim.mj_model, sim.cfg, g.m, sim.cfg.n_steps
    f = lambda a: np.asarray(a, np.float64)  # noqa: E731
    terms = protocol.control_terms(f(g.position), f(g.approach), f(g.rpy), f(g.delta),
                                   np.asarray(g.ega), cfg)
    base, fingers = protocol.initial_base(f(g.position), f(g.approach), f(g.rpy), f(g.delta),
                                          cfg)
    qpos0, _ = joints(sim, None)
    qpos = np.tile(qpos0, (n, 1))
    qpos[:, sim.base_qadr], qpos[:, sim.finger_qadr] = base, fingers
    mx = mjx.put_model(m, impl="warp")
    d0 = jax.jit(jax.vmap(lambda q: mjx.make_data(m, impl="warp", naconmax=nconmax * n,
                                                  njmax=njmax).replace(qpos=q)))(
        jnp.asarray(qpos, jnp.float32))
    ramps = jnp.asarray(protocol.ramps(np.arange(T), cfg), jnp.float32)
    step = jax.vmap(mjx.step, in_axes=(None, 0))

    @jax.jit
    def run(d, terms):
        def body(carry, t):
            d, acc = carry
            d = d.replace(ctrl=protocol.combine(terms, ramps[t], cfg, jnp))
            d = step(mx, d)
            acc = outcomes.update(acc, d.sensordata, t, sim.sens, cfg, xp=jnp)
            return (d, acc), None

        acc0 = outcomes.init((n,), sim.n_objects, xp=jnp)
        (_, acc), _ = jax.lax.scan(body, (d, acc0), jnp.arange(T))
        return acc

    return run, (d0, jnp.asarray(terms, jnp.float32))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="cup")
    ap.add_argument("--batch", type=int, nargs="+", default=[4096])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "mjx_warp.csv"))
    args = ap.parse_args(argv)
    import jax
    import warp as wp
    from warp_pool import sample

    from mjxgrasp.sim import backend_warp, outcomes
    from mjxgrasp.sim.model import build_model

    backend_warp.import_warp()
    dev = wp.get_device()
    device = dev.name if dev.is_cuda else "cpu"
    sim = build_model(args.scene)
    rows = []
    for b in args.batch:
        g, code_c, held_c = sample(args.scene, b, args.seed)
        for engine in ("warp", "mjx-warp"):
            t0 = time.perf_counter()
            if engine == "warp":
                r = backend_warp.WarpRunner(sim, nworld=g.m, chunk=g.m)
                go = lambda: r.summaries(g)  # noqa: E731
            else:
                run, inputs = mjx_warp_rows(sim, g, backend_warp.NCONMAX, backend_warp.NJMAX)
                go = lambda: jax.tree_util.tree_map(np.asarray, jax.block_until_ready(run(*inputs)))  # noqa: E731
            s = go()
            first = time.perf_counter() - t0
            best = float("inf")
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                s = go()
                best = min(best, time.perf_counter() - t0)
            o = outcomes.finalize(s, g.ega, sim.cfg)
            rows.append(dict(device=device, scene=args.scene, engine=engine, batch=g.m,
                             first_s=round(first, 2), wall_s=round(best, 4),
                             grasps_per_s=round(g.m / best, 1),
                             code_agree=round(float(np.mean(o.code == code_c)), 5),
                             held_agree=round(float(np.mean(o.held == held_c)), 5)))
            print(f"{engine} batch {g.m}: first {first:.1f} s, best {best:.3f} s, "
                  f"{g.m / best:.0f} grasps/s, codes {rows[-1]['code_agree']:.4f} equal to C",
                  flush=True)
    write_csv(Path(args.out), rows, COLUMNS)
    write_meta(Path(args.out), {"scene": args.scene, "batch": args.batch, "seed": args.seed,
                                "repeat": args.repeat, "device": device})
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
