"""The whole first-paper experiment in MuJoCo C: every hypothesis of the four ERG scenes, timed.

The hypotheses are those of the committed full-run archives `results/erg/full/<scene>.s0.npz`
(regenerated from the archive's primitives, `erg.cues.generate(prims, 'none')`, and checked
equal to the archive's pair / ega / valid), run in `--workers` single-threaded worker
processes (spawned: each has its own MuJoCo and no GIL to share), each a `CRunner` with the
chosen engine options, in tasks of `--chunk` grasps. Every outcome is compared with the
archive's, which an uninterrupted run made (C backend, early exit v1, identical codes).

Written: `results/bench/full_run.csv` (appended, one row per scene and a `total` row per run):
  run (start time), scene, sample (hypotheses drawn per scene, or 'all'), grasps, wall_s
  (the scene's tasks, summed over the sessions that ran them), elapsed_s (this session from
  start to end: regenerating the hypotheses and starting the workers included), grasps_per_s,
  cpu_s (worker CPU seconds), cpu_ms_per_grasp (CPU of one worker thread per
  grasp: what machine load disturbs least), workers, cores, options (engine options),
  code_agree / held_agree / lifted_agree (fractions equal to the archive), code_diff /
  held_diff (counts), code_diff_ub / held_diff_ub (one-sided 95 % Clopper-Pearson upper bound
  of the disagreeing share; the total row: a simultaneous bound for the whole experiment,
  each scene at 1 - 0.05/4, weighted by its share of all hypotheses), archive_grasps (the
  scene's executed hypotheses), projected_full_s (archive_grasps x cpu per grasp / workers:
  the full experiment on `workers` otherwise idle cores), load (1-minute load average at the
  start and the end) + .meta.json.

Resumable: each finished task is written to `<out>.partial/<run key>/<scene>/<start>.npz`
(the run key names the selection and the options), so an interrupted run started again with
the same arguments skips what is done; a scene's row is written when all its tasks are in.
Wall time and CPU of a resumed scene are summed over the sessions that ran it.

    python benchmarks/full_run.py                    # the full experiment (950 960 grasps)
    python benchmarks/full_run.py --sample 20000     # 20k random hypotheses per scene
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp import npzfile
from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent

SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
OPTIONS = ("sweep", "stop_decided")  # CRunner options on top of early_exit
COLUMNS = ["run", "scene", "sample", "grasps", "wall_s", "elapsed_s", "grasps_per_s", "cpu_s",
           "cpu_ms_per_grasp", "workers", "cores", "options", "code_agree", "held_agree",
           "lifted_agree", "code_diff", "held_diff", "code_diff_ub", "held_diff_ub",
           "archive_grasps", "projected_full_s", "load"]
FIELDS = ("code", "held", "lifted", "steps", "object_index")


def say(msg: str) -> None:
    print(msg, flush=True)


def upper_bound(k: int, n: int, conf: float = 0.95) -> float:
    """One-sided Clopper-Pearson upper bound of a rate with k events in n trials."""
    from scipy.stats import beta

    return 1.0 if k >= n else float(beta.ppf(conf, k + 1, n - k))


def hypotheses(scene: str, seed: int = 0):
    """(grasps, archive) of a scene: every hypothesis, regenerated from the archive's
    primitives and checked against it."""
    from mjxgrasp.erg import cues
    from mjxgrasp.erg.pipeline import load_full

    path = ROOT / "results" / "erg" / "full" / f"{scene}.s{seed}.npz"
    if not path.is_file():
        raise ValueError(f"--scenes: no full-run archive {path}")
    full = load_full(path)
    g = cues.generate(full["primitives"], "none")
    for k in ("pair_i", "pair_j", "ega", "valid"):
        if not np.array_equal(np.asarray(getattr(g, k)), full[k]):
            raise ValueError(f"{path}: its {k} differ from the hypotheses of its primitives")
    return g, full


# -- worker processes --------------------------------------------------------------------------

_OPTIONS: dict = {}
_RUNNERS: dict = {}


def _init(options: dict, chunk: int) -> None:
    _OPTIONS.update(options, chunk=chunk)


def _task(job):
    """Run one task's grasps; (start, outcome arrays, worker CPU seconds, sweep paths)."""
    from mjxgrasp import execute
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.model import build_model

    scene, start, g = job
    if scene not in _RUNNERS:  # once per scene and worker
        opts = dict(_OPTIONS)
        chunk = opts.pop("chunk")
        _RUNNERS[scene] = CRunner(build_model(scene), nthread=1, chunk=chunk, early_exit=True,
                                  **opts)
    runner = _RUNNERS[scene]
    paths0 = runner.sweep_paths.copy()
    c0 = time.process_time()
    out = execute.evaluate(runner, g)
    cpu = time.process_time() - c0
    return start, {f: np.asarray(getattr(out, f)) for f in FIELDS}, cpu, \
        runner.sweep_paths - paths0


# -- one scene ---------------------------------------------------------------------------------


def run_scene(pool, scene, rows, g, full, args, options, part_dir: Path) -> dict:
    """Run `rows` of the scene's hypotheses `g` in `pool` (resuming from `part_dir`); the CSV
    row."""
    from mjxgrasp.types import take

    part_dir.mkdir(parents=True, exist_ok=True)
    starts = list(range(0, rows.size, args.chunk))
    done = {int(p.stem) for p in part_dir.glob("*.npz")}
    todo = [s for s in starts if s not in done]
    book_path = part_dir / "book.json"
    book = json.loads(book_path.read_text()) if book_path.is_file() else {"wall_s": 0.0}
    say(f"{scene}: {rows.size} grasps in {len(starts)} tasks, {len(starts) - len(todo)} done")
    t0 = time.perf_counter()
    if todo:
        jobs = ((scene, s, take(g, rows[s:s + args.chunk])) for s in todo)
        n = 0
        for start, arrays, cpu, paths in pool.imap_unordered(_task, jobs):
            npzfile.write(part_dir / f"{start}.npz", {"paths": paths, **arrays},
                          {"format": "mjxgrasp.bench.full_run_task", "version": 1,
                           "cpu": float(cpu)}, compress=False)
            n += 1
            book_path.write_text(json.dumps(
                {"wall_s": book["wall_s"] + time.perf_counter() - t0}))
            if n % max(1, len(todo) // 20) == 0 or n == len(todo):
                el = time.perf_counter() - t0
                say(f"  {scene}: {n}/{len(todo)} tasks, {el:.0f} s, "
                    f"{el / n * (len(todo) - n):.0f} s to go")
    wall = book["wall_s"] + (time.perf_counter() - t0 if todo else 0.0)
    book_path.write_text(json.dumps({"wall_s": wall}))
    parts = [npzfile.read(part_dir / f"{s}.npz", "a task's results", legacy=("cpu",))
             for s in starts]
    res = {f: np.concatenate([p[f] for p, _ in parts]) for f in FIELDS}
    cpu = float(sum(float(h["cpu"]) for _, h in parts))
    paths = np.sum([p["paths"] for p, _ in parts], axis=0)
    n = rows.size
    same = {f: res[f] == full[f][rows] for f in ("code", "held", "lifted")}
    diff = {f: int((~same[f]).sum()) for f in same}
    archive_n = int(full["valid"].sum())
    row = dict(scene=scene, sample=args.sample or "all", grasps=n, wall_s=round(wall, 1),
               grasps_per_s=round(n / wall, 1) if wall > 0 else "", cpu_s=round(cpu, 1),
               cpu_ms_per_grasp=round(cpu / n * 1e3, 4), workers=args.workers,
               cores=os.cpu_count(), options=options_name(options),
               code_agree=round(1 - diff["code"] / n, 6), held_agree=round(1 - diff["held"] / n, 6),
               lifted_agree=round(1 - diff["lifted"] / n, 6), code_diff=diff["code"],
               held_diff=diff["held"], code_diff_ub=round(upper_bound(diff["code"], n), 7),
               held_diff_ub=round(upper_bound(diff["held"], n), 7), archive_grasps=archive_n,
               projected_full_s=round(archive_n * cpu / n / args.workers, 1))
    bad = np.flatnonzero(~same["code"] | ~same["held"])
    say(f"{scene}: {n} grasps, {wall:.0f} s wall, {cpu / n * 1e3:.3f} ms CPU a grasp; codes "
        f"{row['code_agree']:.5f}, held {row['held_agree']:.5f}, lifted "
        f"{row['lifted_agree']:.5f} equal to the archive; sweep paths {paths.tolist()}")
    if bad.size:
        say(f"  differing rows (archive index): {rows[bad[:20]].tolist()}")
    row["_paths"], row["_lifted_diff"] = paths.tolist(), diff["lifted"]
    row["_wall"], row["_cpu"] = wall, cpu
    return row


def options_name(options: dict) -> str:
    return "early_exit" + "".join(f"+{k}" for k in OPTIONS if options.get(k))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--sample", type=int, default=0,
                    help="N random hypotheses per scene (seeded), 0: all")
    ap.add_argument("--seed", type=int, default=0, help="of the sample")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="worker processes, one thread each (default: all cores)")
    ap.add_argument("--chunk", type=int, default=1024, help="grasps per task")
    ap.add_argument("--options", default="sweep,stop_decided",
                    help=f"engine options on top of the early exit, comma-separated, from "
                         f"{', '.join(OPTIONS)}; 'none' for the early exit alone")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "full_run.csv"))
    args = ap.parse_args(argv)
    try:
        unknown = sorted(set(args.scenes) - set(SCENES))
        if unknown:
            raise ValueError(f"--scenes: unknown {unknown}; valid: {', '.join(SCENES)}")
        for name in ("sample", "workers", "chunk"):
            if getattr(args, name) < (0 if name == "sample" else 1):
                raise ValueError(f"--{name} must be >= {0 if name == 'sample' else 1}, "
                                 f"got {getattr(args, name)}")
        chosen = [] if args.options.strip() == "none" else \
            [o.strip() for o in args.options.split(",") if o.strip()]
        if bad := sorted(set(chosen) - set(OPTIONS)):
            raise ValueError(f"--options: unknown {bad}; valid: {', '.join(OPTIONS)} or none")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    options = {k: k in chosen for k in OPTIONS}
    out = Path(args.out)
    key = hashlib.sha1(json.dumps([args.sample, args.seed, args.chunk, sorted(chosen)])
                       .encode()).hexdigest()[:10]
    part_root = out.with_name(out.stem + ".partial") / key
    run_id = time.strftime("%Y-%m-%dT%H:%M:%S")
    load0, start = os.getloadavg()[0], time.perf_counter()
    for scene in args.scenes:
        path = ROOT / "results" / "erg" / "full" / f"{scene}.s0.npz"
        if not path.is_file():
            print(f"error: --scenes: no full-run archive {path}", file=sys.stderr)
            return 2
    rows_out = []
    # one pool for the run (spawned: the parent has JAX loaded); each worker builds a scene's
    # runner on its first task of that scene
    with mp.get_context("spawn").Pool(args.workers, initializer=_init,
                                      initargs=(options, args.chunk)) as pool:
        for scene in args.scenes:
            g, full = hypotheses(scene)
            valid = np.flatnonzero(np.asarray(g.valid, bool))
            if args.sample:
                rng = np.random.default_rng([args.seed, SCENES.index(scene)])
                rows = np.sort(rng.choice(valid, min(args.sample, valid.size), replace=False))
            else:
                rows = valid
            rows_out.append(run_scene(pool, scene, rows, g, full, args, options,
                                      part_root / scene))
    load1 = os.getloadavg()[0]
    n = sum(r["grasps"] for r in rows_out)
    wall = sum(r.pop("_wall") for r in rows_out)
    cpu = sum(r.pop("_cpu") for r in rows_out)
    total_archive = sum(r["archive_grasps"] for r in rows_out)
    # a simultaneous 95 % bound on the whole experiment's disagreeing share: each scene's at
    # 1 - 0.05 / k, weighted by its share of all hypotheses
    conf = 1 - 0.05 / len(rows_out)
    ub = {f: sum(r["archive_grasps"] / total_archive
                 * upper_bound(r[f"{f}_diff"], r["grasps"], conf) for r in rows_out)
          for f in ("code", "held")}
    total = dict(scene="total", sample=args.sample or "all", grasps=n, wall_s=round(wall, 1),
                 grasps_per_s=round(n / wall, 1) if wall > 0 else "", cpu_s=round(cpu, 1),
                 cpu_ms_per_grasp=round(cpu / n * 1e3, 4), workers=args.workers,
                 cores=os.cpu_count(), options=options_name(options),
                 code_agree=round(1 - sum(r["code_diff"] for r in rows_out) / n, 6),
                 held_agree=round(1 - sum(r["held_diff"] for r in rows_out) / n, 6),
                 lifted_agree=round(1 - sum(r.pop("_lifted_diff") for r in rows_out) / n, 6),
                 code_diff=sum(r["code_diff"] for r in rows_out),
                 held_diff=sum(r["held_diff"] for r in rows_out),
                 code_diff_ub=round(ub["code"], 7), held_diff_ub=round(ub["held"], 7),
                 archive_grasps=total_archive,
                 projected_full_s=round(sum(r["archive_grasps"] * r["cpu_ms_per_grasp"] * 1e-3
                                            for r in rows_out) / args.workers, 1))
    paths = {r["scene"]: r.pop("_paths") for r in rows_out}
    elapsed = time.perf_counter() - start
    for r in rows_out + [total]:
        r.update(run=run_id, load=f"{load0:.2f}-{load1:.2f}", elapsed_s=round(elapsed, 1))
    write_csv(out, rows_out + [total], COLUMNS, append=True)
    write_meta(out, {"run": run_id, "scenes": args.scenes, "sample": args.sample,
                     "seed": args.seed, "workers": args.workers, "chunk": args.chunk,
                     "options": options_name(options), "sweep_paths": paths,
                     "note": "sweep paths: not swept, exact, R_fe at a robust first touch, "
                             "stepped from step 0"}, append=True)
    say(f"total: {n} grasps, {wall:.0f} s wall in the tasks ({n / max(wall, 1e-9):.0f} "
        f"grasps/s), {elapsed:.0f} s from start to end, "
        f"{cpu / n * 1e3:.3f} ms CPU a grasp; the full experiment ({total_archive} grasps) on "
        f"{args.workers} idle cores: {total['projected_full_s'] / 60:.1f} min; codes "
        f"{total['code_agree']:.5f}, held {total['held_agree']:.5f} equal (95 % bound on the "
        f"whole experiment's disagreeing share: codes {ub['code']:.2e}, held {ub['held']:.2e})")
    say(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
