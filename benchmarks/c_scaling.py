"""The CPU path: MuJoCo C backend cost per grasp by engine option, threads and processes.

On grasp sets like the first paper's (every hypothesis of a scene, most end in an early
contact): a seeded sample of `--grasps` valid hypotheses of each scene's committed full-run
archive `results/erg/full/<scene>.s0.npz` (regenerated from its primitives, so no OpenCV is
needed; the archive's codes, from an uninterrupted run, are the reference).

Engine configurations (`--configs`; all `CRunner` options, one thread unless said):
  full      no early exit: one `mujoco.rollout` of all 150 steps;
  v2        early exit: each grasp stepped to its first contact, the rest resumed (rollout);
  decided   v2 + stop_decided: closing failures stop at the end of the dwell;
  sweep     v2 + sweep: the first contact found by the gripper moving alone;
  fast      v2 + sweep + stop_decided.
CPU rows: each configuration runs the same grasps `--rounds` times, the rounds interleaved
(configurations in a seeded random order each round), in one thread; the CPU seconds of the
process per grasp (`time.process_time`), least and median over the rounds: on a shared
machine the least is the nearest to an idle one. Wall rows (`--threads`, `--processes`): the
`--wall-configs` at each thread count, and `fast` in P spawned single-threaded worker
processes, each timed once after a warm-up (wall time: meaningful on an idle machine only).

Writes results/bench/c_scaling.csv (device, scene, config, threads, processes, chunk, grasps,
rounds, seconds (wall, least round), grasps_per_s (wall), cpu_ms_per_grasp (least),
cpu_ms_per_grasp_median, stopped_share, mean_steps (protocol steps simulated per grasp, the
sweep's skipped ones counted), code_agree / held_agree (with the archive), speedup_vs_1_thread,
load (1-minute load average before and after)) + .meta.json. The projected time of the full
first-paper experiment (all hypotheses of the four scenes) is printed per configuration: the
scenes' CPU per grasp times their archive counts, over the cores.

With `--mjx-grasps N` MJX also runs the first N grasps of the first scene without and with
its early exit (one chunk; on a CPU only the ratio means something, MJX is for the GPU).

    python benchmarks/c_scaling.py [--scenes cup ...] [--grasps 2048] [--threads 1 2]
                                   [--processes 2] [--configs full v2 fast ...] [--rounds 1]
    # the levers of NOTES_speed.md, one thread, the four scenes:
    python benchmarks/c_scaling.py --scenes plate cup cup_knife box_cup_bottle \
        --configs v2 decided sweep fast --rounds 3 --threads --wall-configs
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
CONFIGS = {
    "full": dict(),
    "v2": dict(early_exit=True),
    "decided": dict(early_exit=True, stop_decided=True),
    "sweep": dict(early_exit=True, sweep=True),
    "fast": dict(early_exit=True, sweep=True, stop_decided=True),
}
COLUMNS = ["device", "scene", "config", "threads", "processes", "chunk", "grasps", "rounds",
           "seconds", "grasps_per_s", "cpu_ms_per_grasp", "cpu_ms_per_grasp_median",
           "stopped_share", "mean_steps", "code_agree", "held_agree", "speedup_vs_1_thread",
           "load"]


def sample(scene: str, n: int, seed: int):
    """(grasps, archive codes, archive held, archive hypothesis count) of a seeded sample."""
    from mjxgrasp.erg import cues
    from mjxgrasp.pipelines.erg import primitives_for
    from mjxgrasp.types import take

    prims, full = primitives_for(scene, 0, ROOT / "results" / "erg" / "full")
    if full is None:
        raise ValueError(f"--scenes: {scene} has no full-run archive under results/erg/full")
    allg = cues.generate(prims, "none")
    valid = np.flatnonzero(allg.valid)
    idx = np.sort(np.random.default_rng(seed).choice(valid, min(n, valid.size), replace=False))
    return take(allg, idx), full["code"][idx], full["held"][idx], int(valid.size)


def load() -> float:
    return os.getloadavg()[0]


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
        rows.append(dict(device=device, scene=sim.scene, config="mjx" + ("_early" if early else ""),
                         threads="", processes="", chunk=g.m, grasps=g.m, rounds=1,
                         seconds=round(dt, 2), grasps_per_s=round(rate, 2),
                         stopped_share=round(float(np.mean(out.steps < sim.cfg.n_steps)), 4),
                         mean_steps=round(float(np.mean(out.steps)), 1)))
        print(f"MJX, early exit {early}: {rate:.2f} grasps/s ({rate / base:.2f}x); codes agree "
              f"with C on {np.mean(out.code == codes_c[:g.m]):.3f}", flush=True)
    return rows


# -- worker processes (the `--processes` rows) -------------------------------------------------

_RUNNER = None


def _init(scene: str, options: dict, chunk: int) -> None:
    global _RUNNER
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.model import build_model

    _RUNNER = CRunner(build_model(scene), nthread=1, chunk=chunk, **options)


def _run(g):
    from mjxgrasp import execute

    return execute.evaluate(_RUNNER, g).code


def in_processes(scene, g, options, chunk, processes) -> tuple[float, np.ndarray]:
    """Wall seconds of `g` in `processes` spawned workers (pool started and warmed first)."""
    from mjxgrasp.types import take

    parts = [take(g, np.arange(s, min(g.m, s + chunk))) for s in range(0, g.m, chunk)]
    with mp.get_context("spawn").Pool(processes, initializer=_init,
                                      initargs=(scene, options, chunk)) as pool:
        pool.map(_run, [take(g, np.arange(4))] * processes)  # warm
        t0 = time.perf_counter()
        codes = pool.map(_run, parts, chunksize=1)
        return time.perf_counter() - t0, np.concatenate(codes)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["cup"])
    ap.add_argument("--scene", help="one scene (as --scenes SCENE)")
    ap.add_argument("--grasps", type=int, default=2048, help="per scene")
    ap.add_argument("--configs", nargs="+", default=["full", "v2", "fast"],
                    choices=list(CONFIGS))
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--chunk", type=int, default=256)
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--wall-configs", nargs="*", default=["v2", "fast"], choices=list(CONFIGS))
    ap.add_argument("--processes", type=int, default=0,
                    help="also `fast` in P single-threaded worker processes (wall)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mjx-grasps", type=int, default=0,
                    help="also MJX with and without its early exit on the first N of the "
                         "grasps (one chunk; compile excluded): the ratio, not a speed")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "c_scaling.csv"))
    args = ap.parse_args(argv)
    scenes = [args.scene] if args.scene else args.scenes
    if bad := sorted(set(scenes) - set(SCENES)):
        print(f"error: --scenes: unknown {bad}; valid: {', '.join(SCENES)}", file=sys.stderr)
        return 2
    for name in ("grasps", "rounds", "chunk"):
        if getattr(args, name) < 1:
            print(f"error: --{name} must be >= 1", file=sys.stderr)
            return 2

    from mjxgrasp import execute
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import take

    device = f"cpu ({os.cpu_count()} cores)"
    rows, cpu_rate, archive_n = [], {}, {}
    for scene in scenes:
        g, code_ref, held_ref, archive_n[scene] = sample(scene, args.grasps, args.seed)
        sim = build_model(scene)

        def row(config, out, **kw):
            stopped = float(np.mean(out.steps < sim.cfg.n_steps))
            return dict(device=device, scene=scene, config=config, chunk=args.chunk,
                        grasps=g.m, stopped_share=round(stopped, 4),
                        mean_steps=round(float(np.mean(out.steps)), 1),
                        code_agree=round(float(np.mean(out.code == code_ref)), 6),
                        held_agree=round(float(np.mean(out.held == held_ref)), 6), **kw)

        # CPU of one thread, rounds interleaved
        runners = {c: CRunner(sim, nthread=1, chunk=args.chunk, **CONFIGS[c]) for c in args.configs}
        for r in runners.values():
            execute.evaluate(r, take(g, np.arange(min(16, g.m))))  # warm
        cpu = {c: [] for c in runners}
        wall = {c: [] for c in runners}
        outs = {}
        load0 = load()
        order = np.random.default_rng(args.seed)
        for _ in range(args.rounds):
            for c in order.permutation(list(runners)):
                w0, c0 = time.perf_counter(), time.process_time()
                outs[c] = execute.evaluate(runners[c], g)
                cpu[c].append(time.process_time() - c0)
                wall[c].append(time.perf_counter() - w0)
        ld = f"{load0:.2f}-{load():.2f}"
        for c in runners:
            t = np.array(cpu[c]) / g.m * 1e3
            cpu_rate.setdefault(c, {})[scene] = float(t.min())
            rows.append(row(c, outs[c], threads=1, processes="", rounds=args.rounds,
                            seconds=round(min(wall[c]), 2),
                            grasps_per_s=round(g.m / min(wall[c]), 1),
                            cpu_ms_per_grasp=round(float(t.min()), 4),
                            cpu_ms_per_grasp_median=round(float(np.median(t)), 4), load=ld))
            print(f"{scene:>14} {c:>8}: {t.min():.3f} ms CPU a grasp (median {np.median(t):.3f}); "
                  f"codes {rows[-1]['code_agree']:.4f}, held {rows[-1]['held_agree']:.4f} as "
                  f"the archive; {rows[-1]['mean_steps']} steps a grasp", flush=True)

        # wall time by threads, and in processes
        for c in args.wall_configs:
            base = None
            for n in args.threads:
                runner = CRunner(sim, nthread=n, chunk=args.chunk, **CONFIGS[c])
                execute.evaluate(runner, take(g, np.arange(min(64, g.m))))  # warm the pool
                load0 = load()
                w0, c0 = time.perf_counter(), time.process_time()
                out = execute.evaluate(runner, g)
                dt, dc = time.perf_counter() - w0, time.process_time() - c0
                base = base or (g.m / dt if n == 1 else None)
                rows.append(row(c, out, threads=n, processes="", rounds=1, seconds=round(dt, 2),
                                grasps_per_s=round(g.m / dt, 1),
                                cpu_ms_per_grasp=round(dc / g.m * 1e3, 4),
                                speedup_vs_1_thread=round(g.m / dt / base, 2) if base else "",
                                load=f"{load0:.2f}-{load():.2f}"))
                print(f"{scene:>14} {c:>8}: {n} threads {g.m / dt:7.1f} grasps/s (wall)",
                      flush=True)
        if args.processes:
            load0 = load()
            dt, codes = in_processes(scene, g, CONFIGS["fast"], args.chunk, args.processes)
            rows.append(dict(device=device, scene=scene, config="fast", threads=1,
                             processes=args.processes, chunk=args.chunk, grasps=g.m, rounds=1,
                             seconds=round(dt, 2), grasps_per_s=round(g.m / dt, 1),
                             code_agree=round(float(np.mean(codes == code_ref)), 6),
                             load=f"{load0:.2f}-{load():.2f}"))
            print(f"{scene:>14}     fast: {args.processes} processes {g.m / dt:7.1f} grasps/s "
                  f"(wall)", flush=True)
        if args.mjx_grasps and scene == scenes[0]:
            rows += mjx_rows(sim, take(g, np.arange(min(args.mjx_grasps, g.m))), code_ref)

    for c, per in cpu_rate.items():
        if set(per) == set(SCENES):
            total = sum(per[s] * 1e-3 * archive_n[s] for s in SCENES)
            print(f"{c:>8}: the full experiment ({sum(archive_n.values())} grasps) is "
                  f"{total:.0f} CPU s: {total / (os.cpu_count() or 1) / 60:.1f} min on "
                  f"{os.cpu_count()} perfectly shared cores")
    out_path = write_csv(args.out, rows, COLUMNS)
    write_meta(out_path, {"scenes": scenes, "grasps": args.grasps, "configs": args.configs,
                          "rounds": args.rounds, "chunk": args.chunk, "threads": args.threads,
                          "processes": args.processes, "seed": args.seed,
                          "options": {c: CONFIGS[c] for c in args.configs},
                          "sim_config": vars(build_model(scenes[0]).cfg)})
    print(f"wrote {out_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
