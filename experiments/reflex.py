"""The reflex loop measured: attempts to clear a table and objects cleared within a budget.

Each episode runs `mjxgrasp.reflex.run` on one scene from its initial state until the table is
clear, the budget is spent, or the reflex is not triggered. Methods (the order in which the
loop tries hypotheses):
  learned_online  the shipped ranking model (`mjxgrasp/data/ranking.npz`, trained on clutter
                  seeds >= 1000 without plates and tape rolls: no scene here was seen in
                  training), updated online from each reinforcement of the episode;
  learned         the same model, never updated;
  heuristic       the paper's cue filters as a priority, seeded ties;
  random          a seeded random order.
  learned_online_lr10x  (only with --methods) learned_online at 10x the online rate.
  learned_nms     (only with --methods) the fixed model's order through non-maximum
                  suppression over poses, the grasps tried in the episode suppressing too
                  (`mjxgrasp.pipelines.reflex`, `ranking.nms`: 3 cm, 45 deg); compared with
                  `learned` in reflex_paired.csv.
All of them skip repeats of a grasp already tried in the episode (`mjxgrasp.pipelines.reflex`).

Scenes: the four ERG scenes (plate, cup, cup_knife, box_cup_bottle) and `--clutter` seeded
clutter scenes (seeds 0..N-1, 3-5 objects each); `--seeds` run seeds each (image noise and the
permutations).

Writes (appending, so an interrupted run resumes: an existing (scene, method, seed) is skipped)
  results/erg/reflex.csv        one row per (scene, method, seed): attempts, objects_cleared,
                                objects_total, cleared, end, seconds
  results/erg/reflex_steps.csv  one row per attempt (the `mjxgrasp reflex` step log)
  results/erg/reflex.png        objects cleared vs attempts, and attempts to clear
  results/erg/reflex_summary.csv  per (scene group, method): share of the objects cleared,
                                share of the tables cleared, mean attempts of the episodes that
                                cleared their table (empty where none did)
  results/erg/reflex_paired.csv   per (scene group, method pair a, b): the share of the objects
                                cleared, a - b, on the same scenes and seeds, and how often
                                a / b cleared more
                                (intervals: 95 % percentile bootstrap over scenes, a scene's
                                seeds kept together, 2000 resamples, seed 0)
each with a .meta.json.

    python experiments/reflex.py [--clutter 20] [--seeds 3] [--budget 10] [--jobs 1]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta
from mjxgrasp.log import say

ROOT = Path(__file__).resolve().parent.parent
ERG_SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
METHODS = ("learned_online", "learned", "heuristic", "random")  # the default set
# an ablation, run only when asked for (--methods): online updates at 10x the rate
ONLINE_LR_X10 = "learned_online_lr10x"
NMS = "learned_nms"  # the diversity rule, run only when asked for (--methods)
ALL_METHODS = METHODS + (ONLINE_LR_X10, NMS)
COLUMNS = ["scene", "method", "seed", "attempts", "objects_cleared", "objects_total", "cleared",
           "end", "scene_seed", "seconds"]
STEP_COLUMNS = ["scene", "method", "seed"]
SUMMARY_COLUMNS = ["group", "method", "episodes", "scenes", "object_share_mean",
                   "object_share_lo", "object_share_hi", "tables_cleared", "table_share_mean",
                   "table_share_lo", "table_share_hi", "attempts_to_clear_mean",
                   "attempts_to_clear_lo", "attempts_to_clear_hi"]
PAIRED_COLUMNS = ["group", "method_a", "method_b", "pairs", "object_share_diff_mean",
                  "object_share_diff_lo", "object_share_diff_hi", "a_better", "b_better", "ties"]


def scene_name(scene: str, seed: int) -> str:
    return scene if scene != "clutter" else f"clutter.s{seed}"


def jax_cache() -> None:
    """JAX's persistent compilation cache (the tests' folder): the ranking programs of each
    pool size are compiled once, not once per worker process."""
    import os
    import tempfile

    import jax

    jax.config.update("jax_compilation_cache_dir",
                      os.path.join(tempfile.gettempdir(), "mjxgrasp_jax_cache"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def episode(job):
    """Run one (scene, scene_seed, method, seed, budget, model_path) job: (row, step rows)."""
    scene, scene_seed, method, seed, budget, model_path = job
    jax_cache()
    from mjxgrasp.pipelines import reflex
    from mjxgrasp.reflex import ranking

    model = ranking.load(model_path)[0] if model_path else None
    base = NMS if method == NMS else "learned" if method.startswith("learned") else method
    if base in ("learned", NMS) and model is None:
        model = ranking.load_default()
    cfg = reflex.ReflexConfig(budget=budget)
    if method == ONLINE_LR_X10:
        cfg = dataclasses.replace(cfg, online_lr=10 * cfg.online_lr)
    t0 = time.perf_counter()
    ep = reflex.run(scene, scene_seed, method=base, model=model,
                    online=method.startswith("learned_online"), run_seed=seed, cfg=cfg)
    name = scene_name(scene, scene_seed)
    row = dict(scene=name, method=method, seed=seed, attempts=ep.attempts,
               objects_cleared=ep.objects_cleared, objects_total=len(ep.objects),
               cleared=int(ep.end == "clear"), end=ep.end, scene_seed=scene_seed,
               seconds=round(time.perf_counter() - t0, 1))
    steps = [dict(scene=name, method=method, seed=seed, **s.row()) for s in ep.steps]
    return row, steps


def done_keys(path: Path) -> set:
    if not path.exists():
        return set()
    with open(path) as f:
        return {(r["scene"], r["method"], int(r["seed"])) for r in csv.DictReader(f)}


def read(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


BOOT = 2000  # bootstrap resamples of the scenes (seeded: the same rows give the same intervals)
PAIRS = (("learned", "heuristic"), ("learned", "random"), ("learned_online", "learned"),
         ("heuristic", "random"), (ONLINE_LR_X10, "learned"), (NMS, "learned"))
GROUPS = {"erg": lambda s: not s.startswith("clutter"),
          "clutter": lambda s: s.startswith("clutter"), "all": lambda s: True}


def scene_bootstrap(per_scene: dict, rng, boot: int = BOOT):
    """`mjxgrasp.stats.scene_bootstrap` (mean, 95 % interval resampling whole scenes)."""
    from mjxgrasp.stats import scene_bootstrap as bootstrap

    return bootstrap(per_scene, rng, boot)


def _by_scene(rows, value) -> dict:
    out: dict = {}
    for r in rows:
        v = value(r)
        out.setdefault(r["scene"], [])
        if v is not None:
            out[r["scene"]].append(v)
    return out


def _share(r) -> float:
    return int(r["objects_cleared"]) / int(r["objects_total"])


def _rng(seed: int, *key: str):
    """A generator of its own for each statistic (seed, names): adding a method or a group
    leaves every other interval as it was."""
    import zlib

    return np.random.default_rng([seed, zlib.crc32("/".join(key).encode())])


def _put(row, name, stats, digits=4):
    for suffix, v in zip(("mean", "lo", "hi"), stats):
        row[f"{name}_{suffix}"] = None if v is None else round(v, digits)


def summarise(rows: list[dict], seed: int = 0) -> list[dict]:
    """Per (scene group, method): share of the objects cleared and of the tables cleared (mean
    over episodes), mean attempts of the episodes that cleared their table (empty where none
    did), each with a scene-bootstrap 95 % interval."""
    out = []
    for g, keep in GROUPS.items():
        for method in ALL_METHODS:
            sel = [r for r in rows if r["method"] == method and keep(r["scene"])]
            if not sel:
                continue
            row = dict(group=g, method=method, episodes=len(sel),
                       scenes=len({r["scene"] for r in sel}),
                       tables_cleared=sum(int(r["cleared"]) for r in sel))
            _put(row, "object_share", scene_bootstrap(_by_scene(sel, _share),
                                                      _rng(seed, g, method, "objects")))
            _put(row, "table_share", scene_bootstrap(_by_scene(sel, lambda r: int(r["cleared"])),
                                                     _rng(seed, g, method, "tables")))
            _put(row, "attempts_to_clear", scene_bootstrap(_by_scene(
                sel, lambda r: int(r["attempts"]) if int(r["cleared"]) else None),
                _rng(seed, g, method, "attempts")), 2)
            out.append(row)
    return out


def paired(rows: list[dict], seed: int = 0) -> list[dict]:
    """Per scene group and method pair (a, b): the share of the objects cleared, a - b, over
    the episodes both ran (same scene and seed), with a scene-bootstrap 95 % interval, and in
    how many of them a cleared more, b more, or both the same."""
    by = {(r["scene"], int(r["seed"]), r["method"]): r for r in rows}
    out = []
    for g, keep in GROUPS.items():
        for a, b in PAIRS:
            keys = sorted({(sc, sd) for sc, sd, m in by if m == a and keep(sc)
                           and (sc, sd, b) in by})
            if not keys:
                continue
            d = {k: _share(by[(*k, a)]) - _share(by[(*k, b)]) for k in keys}
            per_scene: dict = {}
            for (sc, _), v in d.items():
                per_scene.setdefault(sc, []).append(v)
            row = dict(group=g, method_a=a, method_b=b, pairs=len(keys),
                       a_better=sum(v > 0 for v in d.values()),
                       b_better=sum(v < 0 for v in d.values()),
                       ties=sum(v == 0 for v in d.values()))
            _put(row, "object_share_diff", scene_bootstrap(per_scene, _rng(seed, g, a, b)))
            out.append(row)
    return out


def plot(rows: list[dict], steps: list[dict], budget: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"learned_online": "tab:blue", "learned": "tab:cyan", "heuristic": "tab:orange",
              "random": "tab:gray", ONLINE_LR_X10: "tab:purple", NMS: "tab:green"}
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (title, keep) in zip(axes[:2], (("ERG scenes", lambda s: not s.startswith("clutter")),
                                            ("clutter scenes", lambda s: s.startswith("clutter")))):
        for method in ALL_METHODS:
            eps = [r for r in rows if r["method"] == method and keep(r["scene"])]
            if not eps:
                continue
            curve = np.zeros((len(eps), budget + 1))
            for i, r in enumerate(eps):
                own = [s for s in steps if s["scene"] == r["scene"] and s["method"] == method
                       and int(s["seed"]) == int(r["seed"])]
                total = int(r["objects_total"])
                left = [total] + [int(s["objects_left"]) for s in sorted(own, key=lambda s: int(s["step"]))]
                left += [left[-1]] * (budget + 1 - len(left))
                curve[i] = 1 - np.array(left[:budget + 1]) / total
            m = curve.mean(0)
            se = curve.std(0, ddof=1) / math.sqrt(len(eps)) if len(eps) > 1 else 0 * m
            x = np.arange(budget + 1)
            ax.plot(x, m, color=colors[method], label=f"{method} ({len(eps)} episodes)")
            ax.fill_between(x, m - 1.96 * se, m + 1.96 * se, color=colors[method], alpha=0.15)
        ax.set_xlabel("attempts")
        ax.set_ylabel("share of the objects cleared")
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 1)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no episodes", ha="center", transform=ax.transAxes)
    ax = axes[2]
    present = [m for m in ALL_METHODS if any(r["method"] == m for r in rows)]
    for j, method in enumerate(present):
        a = [int(r["attempts"]) for r in rows if r["method"] == method and int(r["cleared"])]
        n = sum(1 for r in rows if r["method"] == method)
        if a:
            ax.boxplot([a], positions=[j], widths=0.5)
        ax.text(j, budget + 0.5, f"{len(a)}/{n}\ncleared", ha="center", fontsize=7)
    ax.set_xticks(range(len(present)), present, fontsize=7)
    ax.set_ylim(0, budget + 2.5)
    ax.set_ylabel("attempts to clear (cleared episodes)")
    ax.set_title("attempts needed, all scenes", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def drop_methods(paths, methods: set) -> None:
    """Remove every row of `methods` from the CSV files `paths` (each rewritten atomically)."""
    for p in paths:
        if p.exists():
            rows = read(p)
            cols = list(rows[0]) if rows else None
            if cols:
                write_csv(p, [r for r in rows if r["method"] not in methods], cols)
    say(f"dropped the finished episodes of {', '.join(sorted(methods))}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--erg-scenes", nargs="*", default=list(ERG_SCENES))
    ap.add_argument("--clutter", type=int, default=20, help="clutter seeds 0..N-1")
    ap.add_argument("--clutter-start", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=ALL_METHODS,
                    help=f"default: {' '.join(METHODS)}; {ONLINE_LR_X10}: online updates at "
                         f"10x the rate (an ablation); {NMS}: non-maximum suppression over "
                         "poses")
    ap.add_argument("--budget", type=int, default=10)
    ap.add_argument("--model", help="ranking model (default: the shipped one)")
    ap.add_argument("--jobs", type=int, default=1, help="episodes run in parallel processes")
    ap.add_argument("--recycle", type=int, default=24,
                    help="episodes per worker process before a fresh one takes over (0: run "
                         "in this process); a long run in one process piles up compiled JAX "
                         "programs until XLA:CPU fails ('LLVM compilation error: Cannot "
                         "allocate memory', seen after ~150 episodes)")
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--fresh", action="store_true", help="delete previous results first")
    ap.add_argument("--rerun", nargs="+", default=[], choices=ALL_METHODS, metavar="METHOD",
                    help="drop the finished episodes of these methods (rows and steps) and run "
                         "them again, e.g. after a change that alters their order")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, steps_path = out / "reflex.csv", out / "reflex_steps.csv"
    if args.fresh:
        for p in (csv_path, steps_path):
            p.unlink(missing_ok=True)
    if args.rerun:
        drop_methods((csv_path, steps_path), set(args.rerun))
        args.methods = list(dict.fromkeys([*args.methods, *args.rerun]))
    done = done_keys(csv_path)
    scenes = [(s, 0) for s in args.erg_scenes] + [("clutter", s) for s in
                                                   range(args.clutter_start,
                                                         args.clutter_start + args.clutter)]
    jobs = [(sc, sd, m, seed, args.budget, args.model) for sc, sd in scenes
            for seed in range(args.seeds) for m in args.methods
            if (scene_name(sc, sd), m, seed) not in done]
    say(f"{len(jobs)} episodes to run ({len(done)} done)")
    t0 = time.perf_counter()
    from mjxgrasp.pipelines import reflex

    step_cols = STEP_COLUMNS + list(reflex.STEP_COLUMNS)

    def keep(result):
        row, steps = result
        write_csv(steps_path, steps, step_cols, append=True)
        write_csv(csv_path, [row], COLUMNS, append=True)
        say(f"{row['scene']:>14} {row['method']:>14} seed {row['seed']}: "
            f"{row['objects_cleared']}/{row['objects_total']} in {row['attempts']} ({row['end']}, "
            f"{row['seconds']:.0f} s)")

    if args.jobs > 1 or args.recycle > 0:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(args.jobs,
                                          maxtasksperchild=args.recycle or None) as pool:
            for result in pool.imap_unordered(episode, jobs):
                keep(result)
    else:
        for job in jobs:
            keep(episode(job))
    rows = read(csv_path)
    steps = read(steps_path) if steps_path.exists() else []
    summary = summarise(rows)
    write_csv(out / "reflex_summary.csv", summary, SUMMARY_COLUMNS)
    pairs = paired(rows)
    write_csv(out / "reflex_paired.csv", pairs, PAIRED_COLUMNS)
    plot(rows, steps, args.budget, out / "reflex.png")
    meta = {"scenes": [scene_name(s, d) for s, d in scenes], "seeds": args.seeds,
            "methods": args.methods, "budget": args.budget, "model": args.model or "shipped",
            "jobs": args.jobs, "seconds_this_run": round(time.perf_counter() - t0, 1),
            "reflex_config": reflex.ReflexConfig(budget=args.budget).__dict__}
    derived = (out / "reflex_summary.csv", out / "reflex_paired.csv")
    for p in (csv_path, steps_path) + derived:
        write_meta(p, meta, append=p not in derived)
    for r in summary:
        att = r["attempts_to_clear_mean"]
        say(f"{r['group']:>8} {r['method']:>14}: objects cleared {r['object_share_mean']:.2f} "
            f"[{r['object_share_lo']:.2f}, {r['object_share_hi']:.2f}], tables cleared "
            f"{r['tables_cleared']}/{r['episodes']}, attempts to clear "
            + ("-" if att is None else f"{att:.1f}"))
    for r in pairs:
        say(f"{r['group']:>8} {r['method_a']:>14} - {r['method_b']:<10}: "
            f"{r['object_share_diff_mean']:+.2f} [{r['object_share_diff_lo']:+.2f}, "
            f"{r['object_share_diff_hi']:+.2f}] over {r['pairs']} ({r['a_better']} / "
            f"{r['b_better']} / {r['ties']} better / worse / same)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
