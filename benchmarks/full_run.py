"""The whole first-paper experiment in one engine: every hypothesis of the four ERG scenes, timed.

The hypotheses are those of the committed full-run archives `results/erg/full/<scene>.s0.npz`
(regenerated from the archive's primitives, `erg.cues.generate(prims, 'none')`, and checked
equal to the archive's pair / ega / valid), run by `--engine`:
- `c` (default): `--workers` single-threaded worker processes (spawned: each has its own
  MuJoCo and no GIL to share), each a `CRunner` with the chosen engine options, in tasks of
  `--chunk` grasps;
- `warp`: one process, MuJoCo Warp on the GPU (`backend_warp.WarpRunner`, early exit on: a
  pool of `--nworld` worlds per scene, each world refilled the step its grasp is decided;
  `stop_decided` from `--options`), each scene one wave, its hypotheses regenerated in a worker
  process; by `--schedule` (`run_warp`): each scene started the moment it is made, its pool
  beside those running on their own CUDA streams (default), started in the previous one's
  tail, all made first and then run side by side, or one after another.
Every outcome is compared with the archive's, which an uninterrupted run made (C backend,
early exit v1, identical codes).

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

Resumable: each finished task (Warp: each finished scene) is written to
`<out>.partial/<run key>/<scene>/<start>.npz` (the run key names the engine, the selection
and the options), so an interrupted run started again with the same arguments skips what is
done; a scene's row is written when all its tasks are in. Wall time and CPU of a resumed
scene are summed over the sessions that ran it.

    python benchmarks/full_run.py                    # the full experiment (950 960 grasps)
    python benchmarks/full_run.py --sample 20000     # 20k random hypotheses per scene
    python benchmarks/full_run.py --engine warp      # on the GPU (MuJoCo Warp)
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
           "archive_grasps", "projected_full_s", "load", "engine", "device"]
WARP_OPTIONS = ("stop_decided",)  # WarpRunner options on top of early_exit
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
    from mjxgrasp.pipelines.erg import load_full

    path = ROOT / "results" / "erg" / "full" / f"{scene}.s{seed}.npz"
    if not path.is_file():
        raise ValueError(f"--scenes: no full-run archive {path}")
    full = load_full(path)
    g = cues.generate(full["primitives"], "none")
    for k in ("pair_i", "pair_j", "ega", "valid"):
        if not np.array_equal(np.asarray(getattr(g, k)), full[k]):
            raise ValueError(f"{path}: its {k} differ from the hypotheses of its primitives")
    return g, full


def select_rows(g, scene: str, sample: int, seed: int) -> np.ndarray:
    """The hypotheses of `g` the run executes: every valid one, or `sample` of them (seeded)."""
    valid = np.flatnonzero(np.asarray(g.valid, bool))
    if sample:
        rng = np.random.default_rng([seed, SCENES.index(scene)])
        return np.sort(rng.choice(valid, min(sample, valid.size), replace=False))
    return valid


def _host_init() -> None:
    # the hypotheses on the host's cores: the GPU is MuJoCo Warp's (and JAX's of the parent)
    os.environ["JAX_PLATFORMS"] = "cpu"


def _host_scene(scene: str, sample: int, seed: int):
    """A scene's host work for the Warp engine, in a worker process: (rows, the grasps of
    those rows, the archive's outcome arrays, seconds it took)."""
    from mjxgrasp.types import take

    t0 = time.perf_counter()
    g, full = hypotheses(scene)
    rows = select_rows(g, scene, sample, seed)
    return (rows, take(g, rows), {f: full[f] for f in ("code", "held", "lifted", "valid")},
            time.perf_counter() - t0)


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
    row = scene_row(scene, rows, res, full, args, options, wall, cpu)
    say(f"{scene}: sweep paths {paths.tolist()}")
    row["_paths"] = paths.tolist()
    return row


def scene_row(scene, rows, res, full, args, options, wall, cpu) -> dict:
    """A scene's CSV row: its outcomes `res` (FIELDS arrays of `rows`) against the archive."""
    n = rows.size
    same = {f: res[f] == full[f][rows] for f in ("code", "held", "lifted")}
    diff = {f: int((~same[f]).sum()) for f in same}
    archive_n = int(full["valid"].sum())
    workers = args.workers if args.engine == "c" else 1
    per_grasp = cpu / n if args.engine == "c" else wall / n
    row = dict(scene=scene, sample=args.sample or "all", grasps=n, wall_s=round(wall, 2),
               grasps_per_s=round(n / wall, 1) if wall > 0 else "", cpu_s=round(cpu, 1),
               cpu_ms_per_grasp=round(cpu / n * 1e3, 4), workers=workers,
               cores=os.cpu_count(), options=options_name(options, args),
               code_agree=round(1 - diff["code"] / n, 6), held_agree=round(1 - diff["held"] / n, 6),
               lifted_agree=round(1 - diff["lifted"] / n, 6), code_diff=diff["code"],
               held_diff=diff["held"], code_diff_ub=round(upper_bound(diff["code"], n), 7),
               held_diff_ub=round(upper_bound(diff["held"], n), 7), archive_grasps=archive_n,
               projected_full_s=round(archive_n * per_grasp / workers, 1), engine=args.engine,
               device=args.device_name)
    bad = np.flatnonzero(~same["code"] | ~same["held"])
    say(f"{scene}: {n} grasps, {wall:.2f} s wall, {cpu / n * 1e3:.3f} ms CPU a grasp; codes "
        f"{row['code_agree']:.5f}, held {row['held_agree']:.5f}, lifted "
        f"{row['lifted_agree']:.5f} equal to the archive")
    if bad.size:
        say(f"  differing rows (archive index): {rows[bad[:20]].tolist()}")
    row["_lifted_diff"] = diff["lifted"]
    row["_wall"], row["_cpu"] = wall, cpu
    return row


def options_name(options: dict, args) -> str:
    if args.engine == "warp":
        return (f"pool{args.nworld_used}+early_exit"
                + "".join(f"+{k}" for k in WARP_OPTIONS if options.get(k))
                + (f"+box_box_{args.box_box}" if args.box_box != "primitive" else "")
                + (f"+njmax{args.njmax}" if args.njmax else "")
                + (f"+nconmax{args.nconmax}" if args.nconmax else "")
                + "".join(f"+{o}" for o in args.opt)
                + f"+{args.schedule}")  # (rows before the schedule was named: in_turn)
    return "early_exit" + "".join(f"+{k}" for k in OPTIONS if options.get(k))


def run_warp(args, options, part_root: Path, t_start: float) -> list[dict]:
    """Every scene's hypotheses through MuJoCo Warp pools on the GPU (module docstring).

    The host work is spread so that the GPU starts early and stays busy: each scene's
    hypotheses are regenerated in its own spawned worker process (JAX on the CPU) from the
    start, while this process imports Warp and JAX and brings up CUDA (JAX's in a thread
    beside Warp's); here each scene's model and runner are built and prepared (graph captured,
    fold compiled). With `--schedule side_by_side` (default) the largest scene starts first
    and each other one starts the moment it is made, its pool beside those running on its own
    CUDA stream (`backend_warp.run_in_turn(side_by_side=True)`); `in_turn`: each starts in
    the previous one's tail; `concurrent`: all made first, then all side by side
    (`run_concurrently`); `sequential`: one after another. `timeline` (written to the meta) gets each step's time
    from the start.
    """
    import concurrent.futures as cf
    import threading

    todo = [s for s in args.scenes if not (part_root / s / "0.npz").is_file()]
    for s in args.scenes:
        if s not in todo:
            say(f"{s}: done in an earlier session ({part_root / s / '0.npz'})")
    # the largest scene first: the others are made while it runs (run_in_turn)
    size = {s: int(np.load(ROOT / "results" / "erg" / "full" / f"{s}.s0.npz")["valid"].sum())
            for s in args.scenes}
    todo.sort(key=lambda s: -size[s])
    timeline: dict = {}
    args.timeline = timeline
    mark = lambda key: timeline.__setitem__(key, round(time.perf_counter() - t_start, 3))  # noqa: E731
    hosts = cf.ProcessPoolExecutor(max(1, len(args.scenes)), mp.get_context("spawn"),
                                   initializer=_host_init)
    futures = {s: hosts.submit(_host_scene, s, args.sample, args.seed)
               for s in todo + [s for s in args.scenes if s not in todo]}

    def jax_up():
        import jax

        jax.devices()
        mark("jax_ready")

    jax_thread = threading.Thread(target=jax_up)
    jax_thread.start()
    import warp as wp

    from mjxgrasp.sim import backend_warp, outcomes
    from mjxgrasp.sim.model import build_model

    backend_warp.import_warp()
    mark("warp_ready")
    jax_thread.join()
    args.device_name = wp.get_device().name if wp.get_device().is_cuda else "cpu"
    say(f"warp: imports done at {time.perf_counter() - t_start:.2f} s")
    info: dict = {}
    clock = {"t0": None}

    def host(scene):
        rows, gk, full, took = futures[scene].result()
        timeline[f"{scene}:hypotheses_s"] = round(took, 3)
        mark(f"{scene}:hypotheses_here")
        return rows, gk, full

    def maker(scene):
        def make():
            a = time.perf_counter()
            sim = build_model(scene)
            kw = dict(early_exit=True, stop_decided=bool(options.get("stop_decided")),
                      chunk=size[scene] if not args.sample else min(args.sample, size[scene]),
                      box_box=args.box_box)
            for k in ("nworld", "njmax", "nconmax"):
                if getattr(args, k):
                    kw[k] = getattr(args, k)
            if args.opt:
                kw["opt"] = {k: int(v) for k, v in (o.split("=", 1) for o in args.opt)}
            runner = backend_warp.WarpRunner(sim, **kw)
            args.nworld_used = runner.nworld
            b = time.perf_counter()
            # graph captured, fold compiled (run_in_turn's call then is free); the first
            # scene's fold once its pool runs
            runner.prepare(fold=clock["t0"] is not None or args.schedule not in (
                "side_by_side", "in_turn"))
            c = time.perf_counter()
            mark(f"{scene}:prepared")
            rows, gk, full = host(scene)
            info[scene] = (rows, full, runner, gk.ega)
            if clock["t0"] is None:
                clock["t0"] = time.perf_counter()  # the execution starts with the first pool
            say(f"  {scene}: made at {c - t_start:.2f} s (model and runner {b - a:.2f} s, "
                f"graph {runner.stats.get('capture_s', 0):.2f} s, fold compiled "
                f"{runner.stats.get('fold_compile_s', 0):.2f} s)")
            timeline[f"{scene}:runner_s"] = round(b - a, 3)
            for k in ("capture_s", "fold_compile_s"):
                timeline[f"{scene}:{k}"] = runner.stats.get(k)
            return runner, gk, None
        return make

    def started(k):
        mark(f"{todo[k]}:started")

    def save(k, summary):
        scene = todo[k]
        mark(f"{scene}:done")
        rows, full, runner, ega = info[scene]
        o = outcomes.finalize(summary, ega, runner.sim.cfg)
        arrays = {f: np.asarray(getattr(o, f)) for f in FIELDS}
        (part_root / scene).mkdir(parents=True, exist_ok=True)
        npzfile.write(part_root / scene / "0.npz", arrays,
                      {"format": "mjxgrasp.bench.full_run_task", "version": 1,
                       "cpu": float(time.process_time()),
                       "wall": float(time.perf_counter() - clock["t0"]), "stats": runner.stats},
                      compress=False)
        say(f"  {scene}: {rows.size} grasps done at {time.perf_counter() - t_start:.2f} s "
            f"({runner.stats['pool_steps']} pool steps, "
            f"{runner.stats['grasp_steps'] / rows.size:.1f} steps a grasp)")

    makers = [maker(s) for s in todo]
    if makers and args.schedule in ("side_by_side", "in_turn"):
        backend_warp.run_in_turn(makers, done=save, started=started, ahead=args.ahead,
                                 side_by_side=args.schedule == "side_by_side")
    elif makers:
        jobs = [m() for m in makers]
        clock["t0"] = time.perf_counter()  # every scene made first: execution from here
        if args.schedule == "concurrent":
            backend_warp.run_concurrently(jobs, done=save)
        else:
            for k, (runner, gk, state) in enumerate(jobs):
                started(k)
                save(k, runner.summaries(gk, state))
    mark("executed")
    out = []
    for scene in args.scenes:
        arrays, header = npzfile.read(part_root / scene / "0.npz", "a scene's results",
                                      legacy=("cpu",))
        rows, full = info[scene][:2] if scene in info else host(scene)[::2]
        res = {f: arrays[f] for f in FIELDS}
        out.append(scene_row(scene, rows, res, full, args, options, float(header["wall"]),
                             float(header["cpu"])))
        out[-1]["_paths"] = []
    hosts.shutdown()
    return out


def write_table(out: Path, rows: list[dict]) -> None:
    """Append rows to the table, first rewriting one written before the engine and device
    columns existed (its rows: engine c, device cpu)."""
    import csv

    if out.is_file():
        with open(out, newline="") as f:
            reader = csv.DictReader(f)
            old_cols, old = reader.fieldnames or [], list(reader)
        if old_cols != COLUMNS:
            for r in old:
                r.setdefault("engine", "c")
                r.setdefault("device", "cpu")
            write_csv(out, [{c: r.get(c, "") for c in COLUMNS} for r in old], COLUMNS)
    write_csv(out, rows, COLUMNS, append=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--sample", type=int, default=0,
                    help="N random hypotheses per scene (seeded), 0: all")
    ap.add_argument("--seed", type=int, default=0, help="of the sample")
    ap.add_argument("--engine", choices=("c", "warp"), default="c",
                    help="c: worker processes of MuJoCo C; warp: MuJoCo Warp on the GPU")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="c: worker processes, one thread each (default: all cores)")
    ap.add_argument("--chunk", type=int, default=1024, help="c: grasps per task")
    ap.add_argument("--nworld", type=int, default=0,
                    help="warp: worlds per scene's pool (default: the engine's)")
    ap.add_argument("--box-box", choices=("primitive", "convex"), default="primitive",
                    help="warp: the box-box collider (backend_warp.WarpRunner)")
    ap.add_argument("--njmax", type=int, default=0,
                    help="warp: constraint rows a world (default: the engine's)")
    ap.add_argument("--nconmax", type=int, default=0,
                    help="warp: contacts a world (default: the engine's)")
    ap.add_argument("--opt", action="append", default=[], metavar="FIELD=VALUE",
                    help="warp: an MJWarp Model.opt field (repeatable; WarpRunner(opt=...))")
    ap.add_argument("--schedule", choices=("side_by_side", "in_turn", "concurrent", "sequential"),
                    default="side_by_side",
                    help="warp: each scene started the moment it is made, beside those running "
                         "(side_by_side); made while the previous one runs and started in its "
                         "tail (in_turn); all made, then all side by side (concurrent); one "
                         "after another (sequential)")
    ap.add_argument("--ahead", type=int, default=2000,
                    help="warp, in_turn: protocol steps queued at most before making the next "
                         "scene (backend_warp.run_in_turn)")
    ap.add_argument("--options", default=None,
                    help=f"engine options on top of the early exit, comma-separated, from "
                         f"{', '.join(OPTIONS)} (c; default both) or {', '.join(WARP_OPTIONS)} "
                         "(warp; default it); 'none' for the early exit alone")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "full_run.csv"))
    ap.add_argument("--partial-dir", default="",
                    help="where finished tasks are kept (default: <out stem>.partial/ beside it)")
    args = ap.parse_args(argv)
    valid_opts = OPTIONS if args.engine == "c" else WARP_OPTIONS
    if args.options is None:
        args.options = ",".join(valid_opts)
    try:
        unknown = sorted(set(args.scenes) - set(SCENES))
        if unknown:
            raise ValueError(f"--scenes: unknown {unknown}; valid: {', '.join(SCENES)}")
        for name in ("sample", "workers", "chunk", "nworld", "njmax", "nconmax"):
            low = 0 if name in ("sample", "nworld", "njmax", "nconmax") else 1
            if getattr(args, name) < low:
                raise ValueError(f"--{name} must be >= {low}, got {getattr(args, name)}")
        chosen = [] if args.options.strip() == "none" else \
            [o.strip() for o in args.options.split(",") if o.strip()]
        if bad := sorted(set(chosen) - set(valid_opts)):
            raise ValueError(f"--options: unknown {bad} for --engine {args.engine}; valid: "
                             f"{', '.join(valid_opts)} or none")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    options = {k: k in chosen for k in valid_opts}
    args.device_name = "cpu"
    args.nworld_used = args.nworld
    out = Path(args.out)
    keyed = [args.sample, args.seed, args.chunk, sorted(chosen)]
    if args.engine == "warp":
        keyed += ["warp", args.nworld, args.box_box, args.schedule, args.njmax, args.nconmax,
                  sorted(args.opt)]
    key = hashlib.sha1(json.dumps(keyed).encode()).hexdigest()[:10]
    part_root = (Path(args.partial_dir) if args.partial_dir
                 else out.with_name(out.stem + ".partial")) / key
    run_id = time.strftime("%Y-%m-%dT%H:%M:%S")
    load0, start = os.getloadavg()[0], time.perf_counter()
    for scene in args.scenes:
        path = ROOT / "results" / "erg" / "full" / f"{scene}.s0.npz"
        if not path.is_file():
            print(f"error: --scenes: no full-run archive {path}", file=sys.stderr)
            return 2

    def selection(scene):
        g, full = hypotheses(scene)
        return g, full, select_rows(g, scene, args.sample, args.seed)

    rows_out = []
    if args.engine == "warp":
        rows_out = run_warp(args, options, part_root, start)
    else:
        # one pool for the run (spawned: the parent has JAX loaded); each worker builds a
        # scene's runner on its first task of that scene
        with mp.get_context("spawn").Pool(args.workers, initializer=_init,
                                          initargs=(options, args.chunk)) as pool:
            for scene in args.scenes:
                g, full, rows = selection(scene)
                rows_out.append(run_scene(pool, scene, rows, g, full, args, options,
                                          part_root / scene))
    load1 = os.getloadavg()[0]
    if args.engine == "c":  # the machine's cores, and the GPU beside them if there is one
        import jax

        dev = jax.devices()[0]
        args.device_name = f"cpu ({os.cpu_count()} cores)" + (
            f" beside {dev.device_kind}" if dev.platform == "gpu" else "")
        for r in rows_out:
            r["device"] = args.device_name
    n = sum(r["grasps"] for r in rows_out)
    walls = [r.pop("_wall") for r in rows_out]
    # Warp: each scene's wall is counted from the start of the execution (the pools overlap);
    # the whole execution is the last scene's end, its CPU the process's
    warp = args.engine == "warp"
    wall = max(walls) if warp else sum(walls)
    cpu = sum(r.pop("_cpu") for r in rows_out)
    if warp:
        cpu = max(r["cpu_s"] for r in rows_out)
    total_archive = sum(r["archive_grasps"] for r in rows_out)
    # a simultaneous 95 % bound on the whole experiment's disagreeing share: each scene's at
    # 1 - 0.05 / k, weighted by its share of all hypotheses
    conf = 1 - 0.05 / len(rows_out)
    ub = {f: sum(r["archive_grasps"] / total_archive
                 * upper_bound(r[f"{f}_diff"], r["grasps"], conf) for r in rows_out)
          for f in ("code", "held")}
    workers = args.workers if args.engine == "c" else 1
    projected = (sum(r["archive_grasps"] * r["cpu_ms_per_grasp"] * 1e-3 for r in rows_out)
                 / workers if args.engine == "c" else total_archive * wall / n)
    total = dict(scene="total", sample=args.sample or "all", grasps=n, wall_s=round(wall, 2),
                 grasps_per_s=round(n / wall, 1) if wall > 0 else "", cpu_s=round(cpu, 1),
                 cpu_ms_per_grasp=round(cpu / n * 1e3, 4), workers=workers,
                 cores=os.cpu_count(), options=options_name(options, args),
                 code_agree=round(1 - sum(r["code_diff"] for r in rows_out) / n, 6),
                 held_agree=round(1 - sum(r["held_diff"] for r in rows_out) / n, 6),
                 lifted_agree=round(1 - sum(r.pop("_lifted_diff") for r in rows_out) / n, 6),
                 code_diff=sum(r["code_diff"] for r in rows_out),
                 held_diff=sum(r["held_diff"] for r in rows_out),
                 code_diff_ub=round(ub["code"], 7), held_diff_ub=round(ub["held"], 7),
                 archive_grasps=total_archive, projected_full_s=round(projected, 1),
                 engine=args.engine, device=args.device_name)
    paths = {r["scene"]: r.pop("_paths") for r in rows_out}
    elapsed = time.perf_counter() - start
    for r in rows_out + [total]:
        r.update(run=run_id, load=f"{load0:.2f}-{load1:.2f}", elapsed_s=round(elapsed, 2))
    write_table(out, rows_out + [total])
    write_meta(out, {"run": run_id, "engine": args.engine, "device": args.device_name,
                     "scenes": args.scenes, "sample": args.sample, "seed": args.seed,
                     "workers": workers, "chunk": args.chunk, "nworld": args.nworld_used,
                     "options": options_name(options, args), "sweep_paths": paths,
                     "timeline": getattr(args, "timeline", {}),
                     "note": "sweep paths (c): not swept, exact, R_fe at a robust first "
                             "touch, stepped from step 0"}, append=True)
    say(f"total: {n} grasps, {wall:.2f} s wall in the execution ({n / max(wall, 1e-9):.0f} "
        f"grasps/s), {elapsed:.1f} s from start to end ({args.engine}, {args.device_name}); "
        f"the full experiment ({total_archive} grasps): {total['projected_full_s']:.1f} s "
        f"projected; codes {total['code_agree']:.5f}, held {total['held_agree']:.5f} equal "
        f"(95 % bound on the whole experiment's disagreeing share: codes {ub['code']:.2e}, "
        f"held {ub['held']:.2e})")
    say(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
