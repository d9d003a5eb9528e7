"""Tables I and II of the first paper (ERG sec. VI) on the four ERG scenes, end to end.

For each scene (plate, cup, cup_knife, box_cup_bottle) and vision seed: render the stereo pair,
extract 3D primitives, count the hypotheses of all eight cue combinations (Table II), execute the
hypotheses in physics (Table I) and write

  results/erg/table1.csv    per (scene, seed, cues): successes and rates with Wilson intervals,
                            per hypothesis and per pair, the best single EGA, the paper's cell
  results/erg/table2.csv    generated hypotheses per cue combination (with the paper's numbers)
  results/erg/outcomes.csv  one row per executed hypothesis of the grouped combinations
  results/erg/full/<scene>.s<seed>.npz  with --full: every executed hypothesis of the scene
                            (`pipeline.save_full`), the input of the threshold sweep
  results/erg/table1.meta.json  config, versions, commit, and per scene the wall time,
                            distinct grasps executed, grasps/s, backend and device

Default: the four grouped combinations of the paper's Table I (a few minutes on a laptop CPU).
`--full`: all eight, every hypothesis (about 1.2 M grasps over the four scenes at seed 0;
with the engine's early exit of decided grasps, on in C). Resumable: a (scene, seed) whose rows
are already in table1.csv is skipped; within a scene every finished chunk is appended to a
checkpoint file (`full/<scene>.s<seed>.partial`), so an interrupted run loses no finished chunk.
Each scene's rows are appended and flushed as soon as it finishes. `--fresh` starts over.
The grouped tables run every grasp through (each outcome row's `lifted` measured);
`--early-exit` gives them the engine's early exit as `--full` runs it (what
`experiments/reproduce.py` compares with the committed tables, made from the archives).

Without physics or with only the rollouts that are missing (issue 18: the grouped combinations'
representative pair is now chosen by geometry only, `erg.cues`):
- `--from-full`: the tables of every (scene, seed) archive in OUT/full under the current
  thresholds (`--set`); every looked-up hypothesis is checked (`pipeline.run_from_full`). Also
  writes OUT/table1_old.csv: the grouped rows under the representative rule used before
  (`representative` column 'cue_score'), from the same archives.
- `--regroup`: for seeds without an archive (`results/erg/variation`, where only the grouped
  hypotheses' outcomes were kept): the grouped rows again under the current rule. The first
  call keeps the old tables as OUT/table1_old.csv and OUT/outcomes_old.csv. Per (scene, seed)
  the vision stage is rerun and must give the old primitives (its Table II counts and the old
  rule's hypotheses equal the committed ones, else an error); the new grouped hypotheses found
  in outcomes_old.csv take those outcomes, the others are executed (`--backend`, resumable:
  `regroup/<scene>.s<seed>.partial`, then `regroup/<scene>.s<seed>.npz`), and `--verify N`
  known ones are executed again and must reproduce their stored code and `held`. The
  ungrouped rows (a sample of pairs, not affected by the rule) are kept as they were.

    python experiments/erg_tables.py [--scenes plate cup] [--seeds 0 1 2] [--full] [--backend c]
    python experiments/erg_tables.py --from-full
    python experiments/erg_tables.py --regroup --seeds 1 2 3 --out-dir results/erg/variation \
        --backend c
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp import config, execute, npzfile
from mjxgrasp.pipelines import erg as pipeline
from mjxgrasp.erg.cues import CUES, TABLE1_CUES
from mjxgrasp.results import devices, write_csv, write_meta
from mjxgrasp.sim import engines

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")


def _done(path: Path, backend: str, cues: tuple) -> set[tuple[str, int]]:
    """(scene, seed) pairs whose rows of all `cues` are in table1.csv for this backend."""
    if not path.exists():
        return set()
    have: dict = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if r["backend"] == backend:
                have.setdefault((r["scene"], int(r["seed"])), set()).add(r["cues"])
    return {k for k, v in have.items() if set(cues) <= v}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="vision seeds (seed > 0: pose jitter and image noise)")
    ap.add_argument("--backend", default="auto", choices=engines.choices(),
                    help=engines.help_text())
    ap.add_argument("--full", action="store_true",
                    help="execute every hypothesis of all eight cue combinations")
    ap.add_argument("--sample-pairs", type=int, default=None, metavar="N",
                    help="all eight combinations, the ungrouped ones on a seeded sample of N "
                         "pairs each (the variation across seeds at a fraction of the cost)")
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--fresh", action="store_true", help="delete previous results first")
    ap.add_argument("--early-exit", action="store_true",
                    help="the engine's early exit for the grouped tables too (as --full and the "
                         "archives ran: R_fe and the closing failures lift nothing); default: "
                         "every grasp run through, so each outcome row's `lifted` is measured")
    ap.add_argument("--from-full", action="store_true",
                    help="no physics: rewrite the tables from the full-run archives in "
                         "OUT/full/ under the current thresholds (--set)")
    ap.add_argument("--representative", default="centre", choices=("centre", "cue_score"),
                    help="the grouped combinations' representative pair (erg.cues; "
                         "cue_score: the rule before issue 18)")
    ap.add_argument("--regroup", action="store_true",
                    help="seeds without an archive: the grouped rows under the current "
                         "representative rule, executing only the missing hypotheses")
    ap.add_argument("--verify", type=int, default=48, metavar="N",
                    help="--regroup: re-execute N known hypotheses per (scene, seed) and "
                         "require their stored outcome")
    args = ap.parse_args(argv)
    if args.from_full or args.regroup:
        try:
            if args.from_full and args.regroup:
                raise ValueError("--from-full and --regroup exclude each other")
            if args.verify < 0:
                raise ValueError(f"--verify must be >= 0, got {args.verify}")
            return from_full(args) if args.from_full else regroup(args)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    from tqdm import tqdm

    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    backend = execute.resolve_backend(args.backend)
    cues = CUES if (args.full or args.sample_pairs) else TABLE1_CUES
    if args.full and args.sample_pairs:
        raise SystemExit("--full executes every hypothesis: drop --sample-pairs")
    out = Path(args.out_dir)
    (out / "full").mkdir(parents=True, exist_ok=True)
    t1p, t2p, op = out / "table1.csv", out / "table2.csv", out / "outcomes.csv"
    if args.fresh:
        for p in (t1p, t2p, op, *(out / "full").glob("*.partial")):
            p.unlink(missing_ok=True)
    done = _done(t1p, backend, cues)
    for scene in args.scenes:
        for seed in args.seeds:
            if (scene, seed) in done:
                print(f"{scene} seed {seed}: already in {t1p}, skipped")
                continue
            archive = out / "full" / f"{scene}.s{seed}.npz"
            partial = out / "full" / f"{scene}.s{seed}.partial"
            bar = tqdm(unit="grasp", desc=f"{scene} s{seed}", file=sys.stderr, smoothing=0.1)

            def progress(n, total, bar=bar):
                bar.total = total
                bar.update(n)

            run = pipeline.erg_scene(scene, seed=seed, cues=cues, backend=backend, geometry=cfg,
                                     progress=progress, sample_pairs=args.sample_pairs,
                                     # the engine's early exit where the run is large;
                                     # else every row's `lifted` in outcomes.csv
                                     early_exit=None if (args.full or args.sample_pairs
                                                         or args.early_exit) else False,
                                     checkpoint=partial if args.full else None,
                                     representative=args.representative)
            bar.close()
            t1, t2 = pipeline.table1_rows(run), pipeline.table2_rows(run)
            if args.full:
                pipeline.save_full(archive, run)
            # outcomes first, table1 last: table1 marks the scene as finished
            write_csv(op, pipeline.outcome_rows(run), append=True)
            write_csv(t2p, t2, append=True)
            write_csv(t1p, t1, append=True)
            partial.unlink(missing_ok=True)
            # the rate of this process: grasps resumed from a checkpoint ran before it
            rate = (run.executed - run.resumed) / run.seconds if run.seconds else 0.0
            write_meta(t1p, {"scene": scene, "seed": seed, "backend": backend,
                             "full": args.full, "cues": list(cues),
                             "early_exit": bool(args.full or args.sample_pairs
                                                or args.early_exit),
                             "distinct_grasps_executed": run.executed,
                             "resumed_from_checkpoint": run.resumed,
                             "execution_seconds": round(run.seconds, 2),
                             "grasps_per_s": round(rate, 1), "device": devices() or ["cpu"],
                             "representative": args.representative,
                             "geometry": dataclasses.asdict(cfg)}, append=True)
            print(f"\n{scene} seed {seed}: {run.primitives.n} primitives, {run.executed} distinct "
                  f"grasps in {run.seconds:.1f} s ({rate:.0f}/s, {backend})")
            for r in t1:
                print(f"  {r['cues']:>10}: pairs R_g {r['pairs_success_rg']}/{r['pairs']}  "
                      f"held {r['pairs_success_held']}/{r['pairs']}  | hypotheses R_g "
                      f"{r['success_rg']}/{r['executed']}  held {r['success_held']}/"
                      f"{r['executed']}  | paper {r['paper_success']}/{r['paper_tested']}")
    return 0


def from_full(args) -> int:
    """Tables I and II of every (scene, seed) archive in OUT/full, under the given thresholds,
    and table1_old.csv: the grouped rows under the representative rule before issue 18."""
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    out = Path(args.out_dir)
    paths = [(scene, seed, out / "full" / f"{scene}.s{seed}.npz")
             for scene in args.scenes for seed in args.seeds]
    for _, _, path in paths:
        if not path.exists():
            raise ValueError(f"{path}: no such archive (run with --full first)")
    t1, t2, oc, old = [], [], [], []
    for scene, seed, path in paths:
        full = pipeline.load_full(path)
        run = pipeline.run_from_full(full, cfg)
        t1 += pipeline.table1_rows(run)
        t2 += pipeline.table2_rows(run)
        oc += pipeline.outcome_rows(run)
        before = pipeline.run_from_full(full, cfg, TABLE1_CUES, "cue_score")
        old += pipeline.table1_rows(before)
        print(f"{scene} seed {seed}: tables from {path}")
        _print_steps(t1[-len(run.grasps):], old[-len(before.grasps):])
    write_csv(out / "outcomes.csv", oc)
    write_csv(out / "table2.csv", t2)
    write_csv(out / "table1_old.csv", old)
    meta = {"from_full": [str(out / "full")], "scenes": args.scenes, "seeds": args.seeds,
            "geometry": dataclasses.asdict(cfg)}
    write_meta(out / "table1_old.csv", {**meta, "representative": "cue_score (before issue 18)"})
    write_csv(out / "table1.csv", t1)
    write_meta(out / "table1.csv", {**meta, "representative": "centre"}, append=True)
    return 0


def _print_steps(new: list[dict], old: list[dict]) -> None:
    before = {r["cues"]: r for r in old}
    for r in new:
        if r["cues"] in before:
            b = before[r["cues"]]
            print(f"  {r['cues']:>10}: R_g per hypothesis {b['rate_rg']} -> {r['rate_rg']}, "
                  f"per pair {b['rate_pairs_rg']} -> {r['rate_pairs_rg']} ({r['pairs']} pairs)")


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _keep_old(out: Path) -> None:
    """First --regroup call: the tables of the old rule become table1_old / outcomes_old."""
    t1_old, oc_old = out / "table1_old.csv", out / "outcomes_old.csv"
    if t1_old.exists() and oc_old.exists():
        return
    for p in (out / "table1.csv", out / "outcomes.csv", out / "table2.csv"):
        if not p.exists():
            raise ValueError(f"--regroup: {p} does not exist (run erg_tables.py with "
                             "--out-dir there first)")
    note = {"copied_from": "", "representative": "cue_score (the rule before issue 18)"}
    rows = _read(out / "table1.csv")
    if any(r.get("representative", "cue_score") not in ("cue_score", "") for r in rows):
        raise ValueError(f"{out / 'table1.csv'} is not a table of the old rule (its "
                         "representative column says otherwise), and there is no table1_old.csv")
    rows = [{**{k: v for k, v in r.items() if k in ("scene", "seed", "cues")},
             "representative": "cue_score" if r["cues"].startswith("gr") else "",
             **{k: v for k, v in r.items() if k not in ("scene", "seed", "cues", "representative")}}
            for r in rows]
    write_csv(oc_old, _read(out / "outcomes.csv"))
    write_meta(oc_old, {**note, "copied_from": str(out / "outcomes.csv")})
    write_csv(t1_old, rows)
    write_meta(t1_old, {**note, "copied_from": str(out / "table1.csv")})


def _known(rows: list[dict], scene: str, seed: int) -> dict:
    """(pair_i, pair_j, ega name) -> outcome row of one (scene, seed), checked consistent."""
    known: dict = {}
    for r in rows:
        if r["scene"] != scene or int(r["seed"]) != seed:
            continue
        k = (int(r["pair_i"]), int(r["pair_j"]), r["ega"])
        v = (r["code"], r["held"], r["lifted"], r["opening"], r["object"])
        if known.setdefault(k, v) != v:
            raise ValueError(f"{scene} seed {seed}: hypothesis {k} has two outcomes in "
                             "outcomes_old.csv")
    return known


def _outcomes_of(g, known: dict, fresh: dict):
    """Outcomes of the hypotheses `g` from the stored rows (`known`) and the new rollouts
    (`fresh`: same key -> (code, held, lifted, opening, object))."""
    from mjxgrasp.types import CODE_NAMES, EGA_NAMES, R_NOT_RUN, Outcomes

    code_of = {v: k for k, v in CODE_NAMES.items()}
    code, held, lifted, opening, obj = [], [], [], [], []
    for i, j, e, ok in zip(g.pair_i.tolist(), g.pair_j.tolist(), g.ega.tolist(),
                           np.asarray(g.valid, bool).tolist()):
        k = (i, j, EGA_NAMES[e])
        if not ok:  # no frame: never executed (`pipeline.table1_rows` counts executed ones)
            c, h, li, op, ob = R_NOT_RUN, False, False, float("nan"), -1
        elif k in fresh:
            c, h, li, op, ob = fresh[k]
        elif k in known:
            c, h, li, op, ob = known[k]
            c, h, li = code_of.get(c, R_NOT_RUN), h == "True", li == "True"
            op, ob = float(op) if op != "" else float("nan"), int(ob)
        else:
            raise ValueError(f"hypothesis {k} has no outcome (a bug: it should have been run)")
        code.append(c), held.append(h), lifted.append(li), opening.append(op), obj.append(ob)
    m = g.m
    code = np.asarray(code, np.int64)
    return Outcomes(code=code, held=np.asarray(held, bool), lifted=np.asarray(lifted, bool),
                    rise=np.zeros(m), opening=np.asarray(opening, float),
                    object_index=np.asarray(obj, np.int64), executed=code >= 0,
                    steps=np.full(m, -1, np.int64))


def _same_hypotheses(g, rows: list[dict]) -> bool:
    from mjxgrasp.types import EGA_NAMES

    rows = sorted(rows, key=lambda r: int(r["row"]))
    return (len(rows) == g.m and [(int(r["pair_i"]), int(r["pair_j"]), r["ega"]) for r in rows]
            == [(i, j, EGA_NAMES[e]) for i, j, e in
                zip(g.pair_i.tolist(), g.pair_j.tolist(), g.ega.tolist())])


def _regroup_one(args, out: Path, scene: str, seed: int, cfg, backend: str,
                 old_t2: list[dict], old_oc: list[dict]):
    """The grouped ErgRun of one (scene, seed) under the current rule (module docstring)."""
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import EGA_NAMES, concat, take
    from mjxgrasp.vision.extract import scene_primitives

    prims, _ = scene_primitives(scene, seed=seed)
    ctx = cue_filters.Context(prims, cfg)
    counts = cue_filters.count_table(prims, cfg, ctx.rel)
    want = {r["cues"]: (int(r["pairs"]), int(r["hypotheses"])) for r in old_t2
            if r["scene"] == scene and int(r["seed"]) == seed}
    if want != {c: (p, h) for c, p, h in counts}:
        raise ValueError(f"{scene} seed {seed}: the vision stage no longer gives the committed "
                         f"Table II counts ({want} vs {counts}); the stored outcomes do not apply")
    rows = [r for r in old_oc if r["scene"] == scene and int(r["seed"]) == seed]
    olds = []
    for c in TABLE1_CUES:
        g_old = cue_filters.generate(prims, c, cfg, ctx.rel, "cue_score")
        olds.append(g_old)
        if not _same_hypotheses(g_old, [r for r in rows if r["cues"] == c]):
            raise ValueError(f"{scene} seed {seed} {c}: the old rule on today's primitives does "
                             "not give the hypotheses of outcomes_old.csv")
    known = _known(rows, scene, seed)
    grasps = {c: cue_filters.generate(prims, c, cfg, ctx.rel) for c in TABLE1_CUES}
    done = out / "regroup" / f"{scene}.s{seed}.npz"
    info = {"scene": scene, "seed": seed, "backend": backend}
    if done.exists():
        d, head = npzfile.read(done, "a regroup archive", legacy=("seconds", "verified"))
        info.update(executed=int(d["pair_i"].size), seconds=float(head["seconds"]),
                    verified=int(head["verified"]), reused="from " + done.name)
    else:
        allg = concat(list(grasps.values()))
        keys = [(i, j, EGA_NAMES[e]) for i, j, e in
                zip(allg.pair_i.tolist(), allg.pair_j.tolist(), allg.ega.tolist())]
        miss = np.array([k not in known and v for k, v in zip(keys, allg.valid.tolist())])
        miss_g = take(allg, np.flatnonzero(miss)) if miss.size else allg
        rng = np.random.default_rng([seed, 18])
        old_g = concat(olds)  # the old rule's hypotheses: all stored
        kn = np.flatnonzero(np.asarray(old_g.valid, bool))
        ver = take(old_g, np.sort(rng.choice(kn, min(args.verify, kn.size), replace=False)))
        runner = execute.make_runner(build_model(scene, None, seed=seed), backend)
        (out / "regroup").mkdir(parents=True, exist_ok=True)
        partial = out / "regroup" / f"{scene}.s{seed}.partial"
        t0 = time.perf_counter()
        res = execute.execute_unique(runner, {"missing": miss_g, "verify": ver},
                                     checkpoint=partial)
        seconds = time.perf_counter() - t0
        o, ov = res["missing"], res["verify"]
        bad = [(k, known[k][:2], (int(c), bool(h))) for k, c, h in
               zip([(i, j, EGA_NAMES[e]) for i, j, e in
                    zip(ver.pair_i.tolist(), ver.pair_j.tolist(), ver.ega.tolist())],
                   ov.code.tolist(), ov.held.tolist())
               if (known[k][0], known[k][1] == "True") != (_code_name(c), bool(h))]
        if bad:
            raise ValueError(f"{scene} seed {seed}: {len(bad)} of {ver.m} re-executed hypotheses "
                             f"differ from their stored outcome (e.g. {bad[:3]}): the simulator "
                             "changed since, the stored outcomes cannot be mixed with new ones")
        d = dict(pair_i=np.asarray(miss_g.pair_i), pair_j=np.asarray(miss_g.pair_j),
                 ega=np.asarray(miss_g.ega), code=np.asarray(o.code), held=np.asarray(o.held),
                 lifted=np.asarray(o.lifted), opening=np.asarray(o.opening, np.float64),
                 object_index=np.asarray(o.object_index), steps=np.asarray(o.steps))
        npzfile.write(done, d, {"format": "mjxgrasp.erg.regroup", "version": 1,
                                "seconds": float(seconds), "verified": int(ver.m)})
        partial.unlink(missing_ok=True)
        info.update(executed=int(miss_g.m), seconds=round(seconds, 2), verified=int(ver.m))
    fresh = {(int(i), int(j), EGA_NAMES[int(e)]): (int(c), bool(h), bool(li), float(op), int(ob))
             for i, j, e, c, h, li, op, ob in zip(d["pair_i"], d["pair_j"], d["ega"], d["code"],
                                                  d["held"], d["lifted"], d["opening"],
                                                  d["object_index"])}
    outs = {c: _outcomes_of(g, known, fresh) for c, g in grasps.items()}
    run = pipeline.ErgRun(scene=scene, seed=seed, primitives=prims, counts=counts, grasps=grasps,
                          outcomes=outs, backend=backend)
    return run, info


def _code_name(c: int) -> str:
    from mjxgrasp.types import CODE_NAMES

    return CODE_NAMES[int(c)]


def regroup(args) -> int:
    """The grouped rows of archive-less seeds under the current rule (module docstring)."""
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    backend = execute.resolve_backend(args.backend)
    out = Path(args.out_dir)
    src = out / "table1_old.csv" if (out / "table1_old.csv").exists() else out / "table1.csv"
    if not src.exists():
        raise ValueError(f"--regroup: {src} does not exist (run erg_tables.py with --out-dir "
                         "there first)")
    have = {(r["scene"], int(r["seed"])) for r in _read(src)}
    todo = [(s, k) for s in args.scenes for k in args.seeds]
    if set(todo) != have:  # outcomes.csv is rewritten whole: every run of the folder at once
        raise ValueError(f"--regroup: --scenes x --seeds {sorted(todo)} must be the runs of "
                         f"{src}: {sorted(have)}")
    _keep_old(out)
    old_t1 = _read(out / "table1_old.csv")
    old_t2 = _read(out / "table2.csv")
    old_oc = _read(out / "outcomes_old.csv")
    new_rows, oc, infos = {}, [], []
    for scene, seed in todo:
        run, info = _regroup_one(args, out, scene, seed, cfg, backend, old_t2, old_oc)
        infos.append(info)
        new_rows[(scene, seed)] = pipeline.table1_rows(run)
        oc += pipeline.outcome_rows(run)
        print(f"{scene} seed {seed}: {info['executed']} hypotheses executed "
              f"({info['seconds']:.1f} s), {info['verified']} re-executed as stored")
        _print_steps(new_rows[(scene, seed)],
                     [r for r in old_t1 if r["scene"] == scene and int(r["seed"]) == seed])
    columns = list(next(iter(new_rows.values()))[0])
    t1 = []
    for r in old_t1:  # the old order; grouped rows replaced, ungrouped ones kept
        key = (r["scene"], int(r["seed"]))
        if r["cues"].startswith("gr") and key in new_rows:
            t1 += [n for n in new_rows[key] if n["cues"] == r["cues"]]
        else:
            t1.append({c: r.get(c, "") for c in columns})
    write_csv(out / "outcomes.csv", oc)
    write_csv(out / "table1.csv", t1, columns)
    write_meta(out / "table1.csv", {"regroup": infos, "representative": "centre",
                                    "geometry": dataclasses.asdict(cfg)}, append=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
