"""Benchmark: all-pairs relations, and relations + the 8 EGAs of every pair, JAX vs NumPy.

For N in --n (default 256 1024 4096) random primitives (seeded), two stages:
  relations      cop/col/coc/plane_ok over the N x N matrix;
  relations+ega  the same plus the 8 EGA hypotheses of every unordered pair i < j
                 (8 C(N, 2) grasps, e.g. 67 M at N = 4096: ~4.4 GB of float32 output).
JAX: jitted, one warm-up call, `block_until_ready`, median over --repeats. NumPy float64 (the
reference implementation): median over at most --numpy-repeats (1 above N = 1024).
`pairs` = C(N, 2), the number of distinct primitive pairs. Device = jax.devices()[0].device_kind
for JAX, 'cpu' for NumPy.

Imports only JAX, NumPy and the geometry modules (no scipy, OpenCV, MuJoCo), so it runs on the
GPU machine:  python benchmarks/relations.py --append --chunk 4096
Writes results/bench/relations.csv (columns device,impl,stage,n,pairs,ms) and its .meta.json.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.config import default_config
from mjxgrasp.erg import egas as ega
from mjxgrasp.erg import relations
from mjxgrasp.io import make_primitives
from mjxgrasp.results import write_csv, write_meta
from mjxgrasp.types import Primitives3D

ROOT = Path(__file__).resolve().parent.parent

COLUMNS = ("device", "impl", "stage", "n", "pairs", "ms")


def random_set(n: int, seed: int) -> Primitives3D:
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return make_primitives(position=rng.uniform(-0.2, 0.2, (n, 3)) + [0, 0, 0.5], direction=d,
                           phase=rng.uniform(-np.pi, np.pi, n), color=rng.random((n, 3, 3)),
                           xy=rng.uniform(0, 1, (n, 2)) * [640, 480], theta=rng.uniform(0, np.pi, n))


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def bench_jax(prims: Primitives3D, stage: str, cfg, repeats: int) -> float:
    dev = {k: jnp.asarray(getattr(prims, k), jnp.float32)
           for k in ("position", "direction", "xy", "theta", "color", "viewpoint")}
    pj = Primitives3D(position=dev["position"], direction=dev["direction"], phase=None,
                      color=dev["color"], xy=dev["xy"], theta=dev["theta"], neighbors=None,
                      object_id=None, viewpoint=dev["viewpoint"])
    pi_np, pj_np = ega.all_pairs(prims.n)
    pi = jnp.asarray(pi_np, jnp.int32)
    pk = jnp.asarray(pj_np, jnp.int32)
    del pi_np, pj_np

    def run():
        rel = relations.relations(pj, cfg)
        if stage == "relations":
            return jax.block_until_ready(rel)
        g = ega.egas_arrays(dev["position"], dev["direction"], dev["viewpoint"], pi, pk, cfg)
        return jax.block_until_ready((rel, g))

    run()  # compile + warm up
    return _median_ms(run, repeats)


def bench_numpy(prims: Primitives3D, stage: str, cfg, repeats: int) -> float:
    pi, pj = ega.all_pairs(prims.n)

    def run():
        rel = relations.relations_numpy(prims, cfg)
        if stage == "relations+ega":
            return rel, ega.egas_numpy(prims, pi, pj, cfg)
        return rel

    return _median_ms(run, repeats)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[256, 1024, 4096])
    ap.add_argument("--stages", nargs="+", default=["relations", "relations+ega"],
                    choices=["relations", "relations+ega"])
    ap.add_argument("--impls", nargs="+", default=["jax", "numpy"], choices=["jax", "numpy"])
    ap.add_argument("--repeats", type=int, default=10, help="JAX timing repeats (median)")
    ap.add_argument("--numpy-repeats", type=int, default=3, help="NumPy repeats, 1 above N = 1024")
    ap.add_argument("--ega-max-n", type=int, default=4096,
                    help="largest N for relations+ega with JAX (8 C(N,2) grasps in memory)")
    ap.add_argument("--numpy-ega-max-n", type=int, default=1024,
                    help="largest N for relations+ega with NumPy (float64: ~2x the JAX memory)")
    ap.add_argument("--numpy-max-n", type=int, default=4096, help="largest N for NumPy relations")
    ap.add_argument("--chunk", type=int, default=None, help="relations row block (default: config)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "relations.csv"))
    ap.add_argument("--append", action="store_true", help="append rows to an existing CSV")
    args = ap.parse_args(argv)

    cfg = default_config()
    if args.chunk:
        cfg = cfg.replace(chunk_size=args.chunk)
    device = jax.devices()[0].device_kind if "jax" in args.impls else "cpu"
    rows = []
    print(f"{'device':>14} {'impl':>6} {'stage':>14} {'n':>6} {'pairs':>9} {'ms':>10}")
    for n in args.n:
        prims = random_set(n, args.seed)
        for stage in args.stages:
            for impl in args.impls:
                if impl == "jax" and stage == "relations+ega" and n > args.ega_max_n:
                    print(f"{'':>14} {impl:>6} {stage:>14} {n:>6} skipped (--ega-max-n {args.ega_max_n})")
                    continue
                if impl == "numpy" and (n > args.numpy_max_n or
                                        (stage == "relations+ega" and n > args.numpy_ega_max_n)):
                    print(f"{'':>14} {impl:>6} {stage:>14} {n:>6} skipped (numpy size cap)")
                    continue
                if impl == "jax":
                    ms = bench_jax(prims, stage, cfg, args.repeats)
                    dev = device
                else:
                    ms = bench_numpy(prims, stage, cfg, args.numpy_repeats if n <= 1024 else 1)
                    dev = "cpu"
                row = dict(device=dev, impl=impl, stage=stage, n=n, pairs=n * (n - 1) // 2,
                           ms=round(ms, 3))
                rows.append(row)
                print(f"{dev:>14} {impl:>6} {stage:>14} {n:>6} {row['pairs']:>9} {ms:>10.2f}", flush=True)

    out = Path(args.out)
    new = not (args.append and out.exists())
    write_csv(out, rows, COLUMNS, append=args.append)
    write_meta(out, {**vars(args), "geometry": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
                     "jax_backend": jax.default_backend()}, append=not new)
    print(f"wrote {out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
