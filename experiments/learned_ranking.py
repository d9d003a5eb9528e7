"""Learned ranking of grasp hypotheses vs the paper's cue filters vs random order, top-k success.

The first paper's future work: learn, from the reinforcements of executed grasps, which feature
relations predict success. `mjxgrasp.erg.ranking` holds the features and the model; this script
makes the training data, trains, evaluates on held-out scenes and ships the model.

Scenes and split (`HELD_OUT_KINDS` = plate, tape: no training scene contains them):
  train   seeded `clutter` scenes, the first `--train-scenes` seeds from 1000 up whose layout
          has no held-out kind (24 by default);
  test    the four ERG scenes (plate, cup, cup_knife, box_cup_bottle; vision seed 0) and
          `--test-scenes` clutter seeds from 0 up (12 by default). A test scene's `split` is
          'object' when it holds a held-out kind (plate; clutter with a tape roll), else
          'scene' (only kinds seen in training, in layouts never seen).

Training data (per training scene, cached in `--data-dir/<scene>.s<seed>.npz`):
  round 1  every hypothesis that a grouped cue filter picks (`ranking.Pool.level` < 4), a
           uniform sample of `--uniform` valid hypotheses and `--topdown` more among those
           approaching from above (n_z < -0.7), executed in MuJoCo C (early exit);
  round 2  the `--active` best hypotheses not yet executed by a model trained on round 1
           (seed 0): its mistakes at the top of the ranking are what a ranking must learn.
Sampling on features does not bias P(success | features); each scene weighs the same in the loss.

Evaluation: on each test scene, the valid hypotheses of the whole ungrouped pool are ordered by
each method, seeds 0..S-1 (`--seeds`):
  learned    P(held) of the model trained with that seed (the same data),
  heuristic  the paper's cue filters as a priority (gr+pl+col, gr+pl, gr+col, gr, the rest),
             ties in the seed's random order (`ranking.heuristic_order`),
  random     the seed's random permutation;
and the top k (1, 5, 20) are looked up in the scene's full archive (`--full-dir/<scene>.s0.npz`
from `experiments/erg_tables.py --full`) when there is one, else executed (C, early exit) and
cached in `--data-dir/<scene>.s<seed>.eval.npz`. success_rate = share of R_g (the paper's
success) among the top k, held_rate = share held (lifted and still held: the strict one, which
the model ranks by).

Writes
  results/erg/learned_ranking.csv          one row per (scene, method, k, seed)
  results/erg/learned_ranking_summary.csv  per (split, method, k): mean over the split's
                                           scenes, 95 % t-interval over seeds; and the paired
                                           difference learned - heuristic
  results/erg/learned_ranking.png          the summary as bars
  mjxgrasp/data/ranking.npz                with --ship: the seed-0 model (the shipped one)
each with a .meta.json.

    python experiments/learned_ranking.py [--train-scenes 24] [--test-scenes 12] [--seeds 5]
        [--ship]
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
ERG_SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
HELD_OUT_KINDS = ("plate", "tape")
TRAIN_SEED0 = 1000
FEATURES_VERSION = 2  # bump when `ranking.features` changes: cached features are remade
KS = (1, 5, 20)
METHODS = ("learned", "heuristic", "random")
COLUMNS = ["scene", "split", "method", "k", "seed", "success_rate", "held_rate", "successes",
           "held", "pool", "source"]
SUMMARY_COLUMNS = ["split", "method", "k", "scenes", "seeds", "success_mean", "success_lo",
                   "success_hi", "held_mean", "held_lo", "held_hi"]


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def scene_kinds(scene: str, seed: int) -> list[str]:
    from mjxgrasp.sim.scenes import layout

    return [p.kind for p in layout(scene, seed=seed).placements]


def scene_id(scene: str, seed: int) -> str:
    """'cup' for a fixed scene at seed 0, else '<scene>.s<seed>' (the archives' naming)."""
    return scene if scene != "clutter" and seed == 0 else f"{scene}.s{seed}"


def train_seeds(n: int) -> list[int]:
    """The first n clutter seeds >= TRAIN_SEED0 whose layout has no held-out kind."""
    out, seed = [], TRAIN_SEED0
    while len(out) < n:
        if not set(scene_kinds("clutter", seed)) & set(HELD_OUT_KINDS):
            out.append(seed)
        seed += 1
    return out


def split_of(scene: str, seed: int) -> str:
    return "object" if set(scene_kinds(scene, seed)) & set(HELD_OUT_KINDS) else "scene"


def digest(prims) -> str:
    return hashlib.sha1(np.ascontiguousarray(prims.position, np.float64).tobytes()).hexdigest()[:16]


# -- perception, pools, execution ---------------------------------------------------------------


def perceive(scene: str, seed: int, full_dir: Path):
    """(primitives, archive or None): the full archive's primitives where there is one."""
    from mjxgrasp.erg.pipeline import primitives_for

    return primitives_for(scene, seed, full_dir)


class Executor:
    """Runs chosen pool rows of one scene in MuJoCo C (early exit), once each, with a cache."""

    def __init__(self, scene: str, seed: int, pool, cache: Path | None, key: str):
        self.scene, self.seed, self.pool, self.cache, self.key = scene, seed, pool, cache, key
        self.done: dict[int, tuple[int, bool]] = {}
        self._runner = None
        if cache is not None and cache.exists():
            with np.load(cache) as z:
                if str(z["digest"]) == key:
                    for r, c, h in zip(z["rows"], z["code"], z["held"]):
                        self.done[int(r)] = (int(c), bool(h))

    def outcomes(self, rows) -> tuple[np.ndarray, np.ndarray]:
        from mjxgrasp import execute
        from mjxgrasp.sim.model import build_model
        from mjxgrasp.types import take

        rows = np.asarray(rows, np.int64)
        todo = np.array(sorted(set(rows.tolist()) - set(self.done)), np.int64)
        if todo.size:
            if self._runner is None:
                self._runner = execute.make_runner(build_model(self.scene, seed=self.seed), "c",
                                                   early_exit=True)
            out = execute.evaluate(self._runner, take(self.pool.grasps, todo))
            for r, c, h in zip(todo, out.code, out.held):
                self.done[int(r)] = (int(c), bool(h))
            self.save()
        code = np.array([self.done[int(r)][0] for r in rows], np.int64)
        held = np.array([self.done[int(r)][1] for r in rows], bool)
        return code, held

    def save(self):
        if self.cache is None:
            return
        from mjxgrasp.results import atomic_output

        rows = np.array(sorted(self.done), np.int64)
        with atomic_output(self.cache) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, digest=np.str_(self.key), rows=rows,
                                code=np.array([self.done[r][0] for r in rows], np.int8),
                                held=np.array([self.done[r][1] for r in rows], bool))


def collect(seed: int, args, model=None) -> dict:
    """The training rows of clutter scene `seed` (module docstring): round 1 always, round 2
    (`args.active` rows) when `model` is given. Cached in `--data-dir` (rows, outcomes and
    features; the outcomes also in the executor's cache, so features of another
    `FEATURES_VERSION` are remade without physics); returns the arrays."""
    from mjxgrasp.erg import ranking
    from mjxgrasp.results import atomic_output

    path = Path(args.data_dir) / f"clutter.s{seed}.npz"
    have = {}
    if path.exists():
        with np.load(path) as z:
            have = {k: z[k] for k in z.files}
    done = int(have.get("rounds", 0))
    want = 2 if model is not None and args.active > 0 else 1
    if done >= want and int(have.get("features_version", 0)) == FEATURES_VERSION:
        return have
    prims, _ = perceive("clutter", seed, Path(args.full_dir))
    pool = ranking.make_pool(prims)
    valid = np.asarray(pool.grasps.valid, bool)
    ex = Executor("clutter", seed, pool, Path(args.data_dir) / f"clutter.s{seed}.exec.npz",
                  digest(prims))
    if done == 0:
        rng = np.random.default_rng([seed, 1])
        ok = np.flatnonzero(valid)
        grouped = np.flatnonzero(valid & (pool.level < len(ranking.HEURISTIC_LEVELS)))
        top = np.flatnonzero(valid & (pool.features[:, ranking.FEATURES.index("approach_z")]
                                      < -0.7))
        rows = np.union1d(grouped, rng.choice(ok, min(args.uniform, ok.size), replace=False))
        rows = np.union1d(rows, rng.choice(top, min(args.topdown, top.size), replace=False))
        rounds = np.ones(rows.size, np.int8)
    else:
        rows, rounds = have["rows"], have["round"]
    if want == 2 and done < 2:
        order = ranking.learned_order(model, pool.features, valid)
        new = order[~np.isin(order, rows)][:args.active]
        rows = np.concatenate([rows, new])
        rounds = np.concatenate([rounds, np.full(new.size, 2, np.int8)])
    t0 = time.perf_counter()
    code, held = ex.outcomes(rows)
    say(f"clutter.s{seed}: {prims.n} primitives, {pool.m} hypotheses, {rows.size} executed "
        f"(round {max(done, want)}, {time.perf_counter() - t0:.0f} s), R_g "
        f"{int((code == 0).sum())}, held {int(held.sum())}")
    data = dict(rows=rows, round=rounds, code=code.astype(np.int8), held=held,
                features=pool.features[rows], rounds=np.int64(max(done, want)),
                features_version=np.int64(FEATURES_VERSION), digest=np.str_(digest(prims)),
                n_primitives=np.int64(prims.n))
    with atomic_output(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **data)
    return data


def training_set(datas: list[dict]):
    x = np.concatenate([d["features"] for d in datas])
    y_rg = np.concatenate([d["code"] == 0 for d in datas])
    y_held = np.concatenate([d["held"] for d in datas])
    w = np.concatenate([np.full(d["rows"].size, 1.0 / d["rows"].size) for d in datas])
    return x, y_rg, y_held, w * (w.size / w.sum())


# -- evaluation --------------------------------------------------------------------------------


def t_interval(values) -> tuple[float, float, float]:
    """Mean and 95 % Student-t interval of `values` (the mean twice for one value)."""
    v = np.asarray(values, float)
    m = float(v.mean())
    if v.size < 2:
        return m, m, m
    from scipy.stats import t

    half = float(t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return m, m - half, m + half


def evaluate_scene(scene: str, seed: int, models: list, args) -> list[dict]:
    from mjxgrasp.erg import ranking

    prims, full = perceive(scene, seed, Path(args.full_dir))
    pool = ranking.make_pool(prims)
    valid = np.asarray(pool.grasps.valid, bool)
    name, split = scene_id(scene, seed), split_of(scene, seed)
    if full is not None:
        lookup = lambda rows: (full["code"][rows].astype(int), full["held"][rows])  # noqa: E731
        source = "archive"
    else:
        ex = Executor(scene, seed, pool, Path(args.data_dir) / f"{name}.eval.npz", digest(prims))
        lookup, source = ex.outcomes, "executed"
    kmax = max(KS)
    rows = []
    for s, model in enumerate(models):
        orders = {"learned": ranking.learned_order(model, pool.features, valid),
                  "heuristic": ranking.heuristic_order(pool.level, valid, s),
                  "random": ranking.random_order(valid, s)}
        for method in METHODS:
            top = orders[method][:kmax]
            code, held = lookup(top)
            for k in KS:
                c, h = code[:k], held[:k]
                rows.append(dict(scene=name, split=split, method=method, k=k, seed=s,
                                 success_rate=round(float((c == 0).mean()), 4) if c.size else "",
                                 held_rate=round(float(h.mean()), 4) if h.size else "",
                                 successes=int((c == 0).sum()), held=int(h.sum()),
                                 pool=int(valid.sum()), source=source))
    best = {m: np.mean([r["held_rate"] for r in rows if r["method"] == m and r["k"] == 5])
            for m in METHODS}
    say(f"{name} ({split}, {source}): {prims.n} primitives, {int(valid.sum())} hypotheses; "
        f"held@5 " + ", ".join(f"{m} {v:.2f}" for m, v in best.items()))
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    out = []
    splits = sorted({r["split"] for r in rows}) + ["all"]
    seeds = sorted({r["seed"] for r in rows})
    for split in splits:
        sel = [r for r in rows if split == "all" or r["split"] == split]
        scenes = sorted({r["scene"] for r in sel})
        for k in KS:
            per = {}
            for method in METHODS:
                for name in ("success_rate", "held_rate"):
                    per[(method, name)] = [np.mean([r[name] for r in sel if r["method"] == method
                                                    and r["k"] == k and r["seed"] == s])
                                           for s in seeds]
            for method in (*METHODS, "learned-heuristic", "learned-random"):
                row = dict(split=split, method=method, k=k, scenes=len(scenes), seeds=len(seeds))
                for name, col in (("success_rate", "success"), ("held_rate", "held")):
                    if "-" in method:
                        a, b = method.split("-")
                        v = np.subtract(per[(a, name)], per[(b, name)])
                    else:
                        v = per[(method, name)]
                    m, lo, hi = t_interval(v)
                    row.update({f"{col}_mean": round(m, 4), f"{col}_lo": round(lo, 4),
                                f"{col}_hi": round(hi, 4)})
                out.append(row)
    return out


def plot(summary: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    splits = [s for s in ("scene", "object", "all") if any(r["split"] == s for r in summary)]
    fig, axes = plt.subplots(2, len(splits), figsize=(4.2 * len(splits), 6.4), squeeze=False)
    colors = {"learned": "tab:blue", "heuristic": "tab:orange", "random": "tab:gray"}
    for col, split in enumerate(splits):
        for row, (measure, label) in enumerate((("success", "R_g"), ("held", "held"))):
            ax = axes[row, col]
            for j, method in enumerate(METHODS):
                sel = [r for r in summary if r["split"] == split and r["method"] == method]
                x = np.arange(len(KS)) + (j - 1) * 0.27
                m = np.array([r[f"{measure}_mean"] for r in sel])
                lo = np.array([r[f"{measure}_lo"] for r in sel])
                hi = np.array([r[f"{measure}_hi"] for r in sel])
                ax.bar(x, m, 0.27, color=colors[method], label=method,
                       yerr=np.stack([m - lo, hi - m]), capsize=3)
            ax.set_xticks(np.arange(len(KS)), [f"top {k}" for k in KS])
            n = next(r["scenes"] for r in summary if r["split"] == split)
            ax.set_title(f"held-out {split}s ({n} scenes): {label}" if split != "all"
                         else f"all held-out ({n} scenes): {label}", fontsize=9)
            ax.set_ylim(0, 1)
            if col == 0:
                ax.set_ylabel(f"{label} rate of the top k")
    axes[0, -1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--train-scenes", type=int, default=24)
    ap.add_argument("--test-scenes", type=int, default=12, help="held-out clutter seeds 0..N-1")
    ap.add_argument("--erg-scenes", nargs="*", default=list(ERG_SCENES))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--uniform", type=int, default=3000)
    ap.add_argument("--topdown", type=int, default=2000)
    ap.add_argument("--active", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=3000, help="training steps")
    ap.add_argument("--data-dir", default=str(ROOT / "results" / "erg" / "ranking_data"))
    ap.add_argument("--full-dir", default=str(ROOT / "results" / "erg" / "full"))
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg"))
    ap.add_argument("--ship", action="store_true", help="write the seed-0 model to "
                    "mjxgrasp/data/ranking.npz")
    args = ap.parse_args(argv)
    from mjxgrasp.erg import ranking

    Path(args.data_dir).mkdir(parents=True, exist_ok=True)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    seeds = train_seeds(args.train_scenes)
    datas = [collect(s, args) for s in seeds]
    if args.active > 0:
        x, y_rg, y_held, w = training_set(datas)
        first = ranking.fit(x, y_rg, y_held, seed=0, weights=w, steps=args.steps)
        datas = [collect(s, args, first) for s in seeds]
    x, y_rg, y_held, w = training_set(datas)
    say(f"training: {len(seeds)} scenes, {x.shape[0]} rows, {int(y_rg.sum())} R_g, "
        f"{int(y_held.sum())} held")
    t0 = time.perf_counter()
    models = [ranking.fit(x, y_rg, y_held, seed=s, weights=w, steps=args.steps)
              for s in range(args.seeds)]
    t_fit = (time.perf_counter() - t0) / max(1, args.seeds)
    train_info = {"train_scenes": [scene_id("clutter", s) for s in seeds], "rows": int(x.shape[0]),
                  "rg": int(y_rg.sum()), "held": int(y_held.sum()), "steps": args.steps,
                  "held_out_kinds": list(HELD_OUT_KINDS), "fit_seconds": round(t_fit, 1)}
    if args.ship:
        ranking.save(ranking.DEFAULT_MODEL_PATH, models[0], meta={**train_info, "seed": 0})
        say(f"wrote {ranking.DEFAULT_MODEL_PATH}")
    tests = [(s, 0) for s in args.erg_scenes] + [("clutter", s) for s in range(args.test_scenes)]
    rows = []
    for scene, seed in tests:
        rows += evaluate_scene(scene, seed, models, args)
    csv_path = out / "learned_ranking.csv"
    write_csv(csv_path, rows, COLUMNS)
    summary = summarise(rows)
    write_csv(out / "learned_ranking_summary.csv", summary, SUMMARY_COLUMNS)
    plot(summary, out / "learned_ranking.png")
    meta = {**train_info, "test_scenes": [scene_id(s, d) for s, d in tests], "seeds": args.seeds,
            "ks": list(KS), "uniform": args.uniform, "topdown": args.topdown,
            "active": args.active, "seconds": round(time.perf_counter() - t_start, 1)}
    for p in (csv_path, out / "learned_ranking_summary.csv"):
        write_meta(p, meta)
    for r in summary:
        if r["k"] == 5:
            say(f"{r['split']:>6} {r['method']:>18} k=5: R_g {r['success_mean']:.3f} "
                f"[{r['success_lo']:.3f}, {r['success_hi']:.3f}]  held {r['held_mean']:.3f} "
                f"[{r['held_lo']:.3f}, {r['held_hi']:.3f}]")
    say(f"wrote {csv_path} ({len(rows)} rows) in {time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
