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
All of them skip repeats of a grasp already tried in the episode (`mjxgrasp.reflex`).

Scenes: the four ERG scenes (plate, cup, cup_knife, box_cup_bottle) and `--clutter` seeded
clutter scenes (seeds 0..N-1, 3-5 objects each); `--seeds` run seeds each (image noise and the
permutations).

Writes (appending, so an interrupted run resumes: an existing (scene, method, seed) is skipped)
  results/erg/reflex.csv        one row per (scene, method, seed): attempts, objects_cleared,
                                objects_total, cleared, end, seconds
  results/erg/reflex_steps.csv  one row per attempt (the `mjxgrasp reflex` step log)
  results/erg/reflex.png        objects cleared vs attempts, and attempts to clear
  results/erg/reflex_summary.csv  per (scene group, method): mean objects cleared, share of
                                episodes cleared, mean attempts of the cleared ones, with 95 %
                                intervals over seeds
each with a .meta.json.

    python experiments/reflex.py [--clutter 20] [--seeds 3] [--budget 10] [--jobs 1]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
ERG_SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
METHODS = ("learned_online", "learned", "heuristic", "random")
COLUMNS = ["scene", "method", "seed", "attempts", "objects_cleared", "objects_total", "cleared",
           "end", "scene_seed", "seconds"]
STEP_COLUMNS = ["scene", "method", "seed"]
SUMMARY_COLUMNS = ["group", "method", "episodes", "objects_cleared_mean", "objects_cleared_lo",
                   "objects_cleared_hi", "share_cleared_mean", "share_cleared_lo",
                   "share_cleared_hi", "cleared_episodes", "attempts_to_clear_mean",
                   "attempts_to_clear_lo", "attempts_to_clear_hi"]


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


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
    from mjxgrasp import reflex
    from mjxgrasp.erg import ranking

    model = ranking.load(model_path)[0] if model_path else None
    base = "learned" if method.startswith("learned") else method
    if base == "learned" and model is None:
        model = ranking.load_default()
    t0 = time.perf_counter()
    ep = reflex.run(scene, scene_seed, method=base, model=model,
                    online=method == "learned_online", run_seed=seed,
                    cfg=reflex.ReflexConfig(budget=budget))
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


def t_interval(values) -> tuple[float, float, float]:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), float("nan")
    m = float(v.mean())
    if v.size < 2:
        return m, m, m
    from scipy.stats import t

    half = float(t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - half, m + half


def summarise(rows: list[dict]) -> list[dict]:
    """Per (group, method): statistics per seed (over the group's scenes), interval over seeds."""
    groups = {"erg": lambda s: not s.startswith("clutter"), "clutter": lambda s: s.startswith("clutter"),
              "all": lambda s: True}
    seeds = sorted({int(r["seed"]) for r in rows})
    out = []
    for g, keep in groups.items():
        for method in METHODS:
            sel = [r for r in rows if r["method"] == method and keep(r["scene"])]
            if not sel:
                continue
            frac, share, att = [], [], []
            for s in seeds:
                rs = [r for r in sel if int(r["seed"]) == s]
                if not rs:
                    continue
                frac.append(np.mean([int(r["objects_cleared"]) / int(r["objects_total"]) for r in rs]))
                share.append(np.mean([int(r["cleared"]) for r in rs]))
                a = [int(r["attempts"]) for r in rs if int(r["cleared"])]
                att.append(np.mean(a) if a else np.nan)
            row = dict(group=g, method=method, episodes=len(sel),
                       cleared_episodes=sum(int(r["cleared"]) for r in sel))
            for name, v in (("objects_cleared", frac), ("share_cleared", share),
                            ("attempts_to_clear", att)):
                m, lo, hi = t_interval(v)
                row.update({f"{name}_mean": round(m, 4), f"{name}_lo": round(lo, 4),
                            f"{name}_hi": round(hi, 4)})
            out.append(row)
    return out


def plot(rows: list[dict], steps: list[dict], budget: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"learned_online": "tab:blue", "learned": "tab:cyan", "heuristic": "tab:orange",
              "random": "tab:gray"}
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (title, keep) in zip(axes[:2], (("ERG scenes", lambda s: not s.startswith("clutter")),
                                            ("clutter scenes", lambda s: s.startswith("clutter")))):
        for method in METHODS:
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
    for j, method in enumerate(METHODS):
        a = [int(r["attempts"]) for r in rows if r["method"] == method and int(r["cleared"])]
        n = sum(1 for r in rows if r["method"] == method)
        if a:
            ax.boxplot([a], positions=[j], widths=0.5)
        ax.text(j, budget + 0.5, f"{len(a)}/{n}\ncleared", ha="center", fontsize=7)
    ax.set_xticks(range(len(METHODS)), METHODS, fontsize=8)
    ax.set_ylim(0, budget + 2.5)
    ax.set_ylabel("attempts to clear (cleared episodes)")
    ax.set_title("attempts needed, all scenes", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--erg-scenes", nargs="*", default=list(ERG_SCENES))
    ap.add_argument("--clutter", type=int, default=20, help="clutter seeds 0..N-1")
    ap.add_argument("--clutter-start", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--budget", type=int, default=10)
    ap.add_argument("--model", help="ranking model (default: the shipped one)")
    ap.add_argument("--jobs", type=int, default=1, help="episodes run in parallel processes")
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--fresh", action="store_true", help="delete previous results first")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, steps_path = out / "reflex.csv", out / "reflex_steps.csv"
    if args.fresh:
        for p in (csv_path, steps_path):
            p.unlink(missing_ok=True)
    done = done_keys(csv_path)
    scenes = [(s, 0) for s in args.erg_scenes] + [("clutter", s) for s in
                                                   range(args.clutter_start,
                                                         args.clutter_start + args.clutter)]
    jobs = [(sc, sd, m, seed, args.budget, args.model) for sc, sd in scenes
            for seed in range(args.seeds) for m in args.methods
            if (scene_name(sc, sd), m, seed) not in done]
    say(f"{len(jobs)} episodes to run ({len(done)} done)")
    t0 = time.perf_counter()
    from mjxgrasp import reflex

    step_cols = STEP_COLUMNS + list(reflex.STEP_COLUMNS)

    def keep(result):
        row, steps = result
        write_csv(steps_path, steps, step_cols, append=True)
        write_csv(csv_path, [row], COLUMNS, append=True)
        say(f"{row['scene']:>14} {row['method']:>14} seed {row['seed']}: "
            f"{row['objects_cleared']}/{row['objects_total']} in {row['attempts']} ({row['end']}, "
            f"{row['seconds']:.0f} s)")

    if args.jobs > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(args.jobs) as pool:
            for result in pool.imap_unordered(episode, jobs):
                keep(result)
    else:
        for job in jobs:
            keep(episode(job))
    rows = read(csv_path)
    steps = read(steps_path) if steps_path.exists() else []
    summary = summarise(rows)
    write_csv(out / "reflex_summary.csv", summary, SUMMARY_COLUMNS)
    plot(rows, steps, args.budget, out / "reflex.png")
    meta = {"scenes": [scene_name(s, d) for s, d in scenes], "seeds": args.seeds,
            "methods": args.methods, "budget": args.budget, "model": args.model or "shipped",
            "jobs": args.jobs, "seconds_this_run": round(time.perf_counter() - t0, 1),
            "reflex_config": reflex.ReflexConfig(budget=args.budget).__dict__}
    for p in (csv_path, steps_path, out / "reflex_summary.csv"):
        write_meta(p, meta, append=p != out / "reflex_summary.csv")
    for r in summary:
        say(f"{r['group']:>8} {r['method']:>14}: objects cleared {r['objects_cleared_mean']:.2f} "
            f"[{r['objects_cleared_lo']:.2f}, {r['objects_cleared_hi']:.2f}], tables cleared "
            f"{r['cleared_episodes']}/{r['episodes']}, attempts to clear "
            f"{r['attempts_to_clear_mean']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
