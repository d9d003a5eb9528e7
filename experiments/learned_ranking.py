"""Learned ranking of grasp hypotheses vs the paper's cue filters vs random order, top-k success.

The first paper's future work: learn, from the reinforcements of executed grasps, which feature
relations predict success. `mjxgrasp.reflex.ranking` holds the features and the model; this script
makes the training data, trains, evaluates on held-out scenes and ships the model.

Scenes and split (`HELD_OUT_KINDS` = plate, tape: no training scene contains them):
  train   seeded `clutter` scenes, the first `--train-scenes` seeds from 1000 up whose layout
          has no held-out kind (24 by default);
  test    the four ERG scenes (plate, cup, cup_knife, box_cup_bottle; vision seed 0),
          `--test-scenes` clutter seeds from 0 up (12 by default) and the scene files of
          `--novel` (default every examples/novel/*.yaml: 13 single novel objects and 6
          clutter scenes of them, scene seed 0; `examples/novel/make_objects.py`). A test
          scene's `split` is
            'novel'   every object of a kind outside the catalog the model trained on
                      (`scene.objects.CATALOG`): mugs, bowls, tori, brackets, blobs, a drill;
            'object'  some object of an unseen kind: a held-out one (plate; clutter with a
                      tape roll) or one outside the catalog;
            'scene'   only kinds seen in training, in layouts never seen.
          The 'object' split names where a held-out kind is in the scene, not what its top k
          grasps: `held_unseen` counts the held grasps whose object is of an unseen kind.

Training data (per training scene, cached in `--data-dir/<scene>.s<seed>.npz`):
  round 1  every hypothesis that a grouped cue filter picks (`ranking.Pool.level` < 4), a
           uniform sample of `--uniform` valid hypotheses and `--topdown` more among those
           approaching from above (n_z < -0.7), executed in MuJoCo C (early exit);
  round 2  the `--active` best hypotheses not yet executed by a model trained on round 1
           (seed 0): its mistakes at the top of the ranking are what a ranking must learn.
Sampling on features does not bias P(success | features); each scene weighs the same in the loss.
The grouped rows of round 1 are picked under the cue filters' representative rule the shipped
model was trained with (`TRAIN_REPRESENTATIVE` = 'cue_score', `erg.cues`); the evaluation's
heuristic uses today's default rule. A cache's key is a digest of the primitives'
float64 positions, which move by ~1e-10 m between builds of the vision stack: a cache of
another digest is kept only when `VERIFY_ROWS` of its rows, executed again, give the same
outcomes (`Executor._verify`; the counts are in the meta file).

Evaluation: on each test scene, the valid hypotheses of the whole ungrouped pool are ordered by
each method, seeds 0..S-1 (`--seeds`):
  learned    P(held) of the model trained with that seed (the same data),
  heuristic  the paper's cue filters as a priority (gr+pl+col, gr+pl, gr+col, gr, the rest),
             ties in the seed's random order (`ranking.heuristic_order`),
  random     the seed's random permutation;
  learned_nms  the learned order through non-maximum suppression over poses
             (`ranking.nms`: a hypothesis within 3 cm and 45 deg of a better kept one is
             dropped);
and the top k (1, 5, 20) are looked up in the scene's full archive (`--full-dir/<scene>.s0.npz`
from `experiments/erg_tables.py --full`) when there is one, else executed (C, early exit) and
cached in `--data-dir/<scene>.s<seed>.eval.npz`. success_rate = share of R_g (the paper's
success) among the top k, held_rate = share held (lifted and still held: the strict one, which
the model ranks by). What the top k covers: `objects`, the distinct objects its grasps aim at
(the object of the gripper's primitive, `pair_i`: the primitives' segmentation label),
`objects_held`, the distinct objects it holds (`Outcomes.object_index` of its held grasps),
`positions`, the clusters of its grasp centres (single linkage at 3 cm,
`ranking.position_clusters`), and `held_unseen`, its held grasps whose object is of a kind
not in training. Evaluation caches written before object indices were kept are executed again
for the rows whose object is asked for (only those: codes and held stay as cached).

Writes
  results/erg/learned_ranking.csv          one row per (scene, method, k, seed)
  results/erg/learned_ranking_summary.csv  per (split, method, k): mean over the split's
                                           scenes, 95 % t-interval over seeds (rates and the
                                           diversity counts), held and held_unseen totals; and
                                           the paired differences learned - heuristic,
                                           learned - random, learned_nms - learned
  results/erg/learned_ranking.png          the summary as bars
  mjxgrasp/data/ranking.npz                with --ship: the seed-0 model (the shipped one)
each with a .meta.json.

    python experiments/learned_ranking.py [--train-scenes 24] [--test-scenes 12] [--seeds 5]
        [--novel examples/novel/*.yaml] [--ship]
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp import npzfile
from mjxgrasp.results import write_csv, write_meta
from mjxgrasp.log import say

ROOT = Path(__file__).resolve().parent.parent
ERG_SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
HELD_OUT_KINDS = ("plate", "tape")
TRAIN_SEED0 = 1000
FEATURES_VERSION = 2  # bump when `ranking.features` changes: cached features are remade
# The grouped rows of round 1 were picked under the cue filters' representative rule of the
# time the shipped model was trained ('cue_score', `erg.cues`); kept for the training data so
# that the model stays the shipped one. The evaluation's heuristic uses today's rule.
TRAIN_REPRESENTATIVE = "cue_score"
VERIFY_ROWS = 32  # cached rows executed again when a cache's primitives digest differs
# the caches' formats (`mjxgrasp.npzfile`; those from before their header keep these values in
# 0-d arrays); a training-rows cache's header holds ROWS_META
OUTCOME_CACHE = "mjxgrasp.experiments.ranking_outcomes"
ROWS_CACHE = "mjxgrasp.experiments.ranking_rows"
ROWS_META = ("rounds", "features_version", "digest", "n_primitives")
KS = (1, 5, 20)
METHODS = ("learned", "learned_nms", "heuristic", "random")
PAIRS = ("learned-heuristic", "learned-random", "learned_nms-learned")
SPLITS = ("scene", "object", "novel")
NOVEL_DIR = ROOT / "examples" / "novel"
UNKNOWN = -2  # object index of a cached outcome from before object indices were kept
COLUMNS = ["scene", "split", "method", "k", "seed", "success_rate", "held_rate", "successes",
           "held", "objects", "objects_held", "positions", "held_unseen", "pool", "source"]
MEASURES = (("success_rate", "success"), ("held_rate", "held"), ("objects", "objects"),
            ("objects_held", "objects_held"), ("positions", "positions"))
SUMMARY_COLUMNS = ["split", "method", "k", "scenes", "seeds"] + [
    f"{c}_{x}" for _, c in MEASURES for x in ("mean", "lo", "hi")] + ["held_total",
                                                                      "held_unseen_total"]


def scene_kinds(scene: str, seed: int) -> list[str]:
    """The kind of each object, in object index order (a scene file's object: its name)."""
    from mjxgrasp.scene import objects
    from mjxgrasp.scene.catalogue import layout

    return [objects.info(p.kind).kind for p in layout(scene, seed=seed).placements]


def unseen(kind: str) -> bool:
    """Whether the model never trained on `kind`: a held-out kind or one outside the catalog."""
    from mjxgrasp.scene.objects import CATALOG

    return kind in HELD_OUT_KINDS or kind not in CATALOG


def scene_id(scene: str, seed: int) -> str:
    """'cup' for a fixed scene (or a scene file's stem) at seed 0, else '<name>.s<seed>' (the
    archives' naming)."""
    from mjxgrasp.scene.catalogue import scene_label

    name = scene_label(scene)
    return name if scene != "clutter" and seed == 0 else f"{name}.s{seed}"


def train_seeds(n: int) -> list[int]:
    """The first n clutter seeds >= TRAIN_SEED0 whose layout has no held-out kind."""
    out, seed = [], TRAIN_SEED0
    while len(out) < n:
        if not set(scene_kinds("clutter", seed)) & set(HELD_OUT_KINDS):
            out.append(seed)
        seed += 1
    return out


def split_of(scene: str, seed: int) -> str:
    """'novel', 'object' or 'scene' (module docstring)."""
    from mjxgrasp.scene.objects import CATALOG

    kinds = scene_kinds(scene, seed)
    if not any(k in CATALOG for k in kinds):
        return "novel"
    return "object" if any(unseen(k) for k in kinds) else "scene"


def digest(prims) -> str:
    return hashlib.sha1(np.ascontiguousarray(prims.position, np.float64).tobytes()).hexdigest()[:16]


# -- perception, pools, execution ---------------------------------------------------------------


def perceive(scene: str, seed: int, full_dir: Path):
    """(primitives, archive or None): the full archive's primitives where there is one."""
    from mjxgrasp.pipelines.erg import primitives_for

    return primitives_for(scene, seed, full_dir)


class Executor:
    """Runs chosen pool rows of one scene in MuJoCo C (early exit), once each, with a cache of
    (code, held, object index) per row (`UNKNOWN` object in caches from before it was kept)."""

    rerun = 0  # cached rows executed again for their object (all executors), and of them
    changed = 0  # how many gave another code or held (reported in the meta file)
    verified = 0  # caches of another primitives digest kept after `_verify`, and dropped
    dropped = 0

    def __init__(self, scene: str, seed: int, pool, cache: Path | None, key: str):
        self.scene, self.seed, self.pool, self.cache, self.key = scene, seed, pool, cache, key
        self.done: dict[int, tuple[int, bool, int]] = {}
        self._runner = None
        self._unverified = False
        if cache is not None and cache.exists():
            z, head = npzfile.read(cache, "an outcome cache", legacy=("digest",))
            obj = z["obj"] if "obj" in z else np.full(z["rows"].size, UNKNOWN)
            for r, c, h, o in zip(z["rows"], z["code"], z["held"], obj):
                self.done[int(r)] = (int(c), bool(h), int(o))
            self._unverified = str(head.get("digest")) != key

    def check(self) -> None:
        """Verify a cache of another primitives digest now (`_verify`), once."""
        if self._unverified:
            self._verify()

    def _verify(self) -> None:
        """A cache whose primitives digest differs (the vision stage's float64 positions move
        by ~1e-10 m from one machine or library build to another, and the digest hashes their
        bits): `VERIFY_ROWS` of its rows (seeded) are executed again; all the same, and the
        cache is kept (and saved under today's digest), else it is dropped. Counted in
        `Executor.verified` / `Executor.dropped`."""
        from mjxgrasp import execute
        from mjxgrasp.sim.model import build_model
        from mjxgrasp.types import take

        self._unverified = False
        if not self.done:
            return
        rows = np.array(sorted(self.done), np.int64)
        pick = np.sort(np.random.default_rng(0).choice(rows, min(VERIFY_ROWS, rows.size),
                                                       replace=False))
        self._runner = self._runner or execute.make_runner(
            build_model(self.scene, seed=self.seed), "c", early_exit=True)
        out = execute.evaluate(self._runner, take(self.pool.grasps, pick))
        same = all(self.done[int(r)][:2] == (int(c), bool(h))
                   for r, c, h in zip(pick, out.code, out.held))
        say(f"{self.cache.name}: primitives digest differs; {pick.size} cached rows executed "
            f"again: {'the same, cache kept' if same else 'DIFFERENT, cache dropped'}")
        if same:
            Executor.verified += 1
            self.save()
        else:
            Executor.dropped += 1
            self.done = {}

    def outcomes(self, rows, need_object: bool = False):
        """(code, held, object index) of pool `rows`, executing those not cached (and with
        `need_object` those cached without their object)."""
        from mjxgrasp import execute
        from mjxgrasp.sim.model import build_model
        from mjxgrasp.types import take

        rows = np.asarray(rows, np.int64)
        self.check()
        todo = np.array(sorted(r for r in set(rows.tolist()) if r not in self.done or (
            need_object and self.done[r][2] == UNKNOWN)), np.int64)
        if todo.size:
            if self._runner is None:
                self._runner = execute.make_runner(build_model(self.scene, seed=self.seed), "c",
                                                   early_exit=True)
            out = execute.evaluate(self._runner, take(self.pool.grasps, todo))
            for r, c, h, o in zip(todo, out.code, out.held, out.object_index):
                if int(r) in self.done:  # executed again for its object: same physics?
                    Executor.rerun += 1
                    Executor.changed += (self.done[int(r)][:2] != (int(c), bool(h)))
                self.done[int(r)] = (int(c), bool(h), int(o))
            self.save()
        code = np.array([self.done[int(r)][0] for r in rows], np.int64)
        held = np.array([self.done[int(r)][1] for r in rows], bool)
        obj = np.array([self.done[int(r)][2] for r in rows], np.int64)
        return code, held, obj

    def save(self):
        if self.cache is None:
            return
        rows = np.array(sorted(self.done), np.int64)
        npzfile.write(self.cache, dict(rows=rows,
                                       code=np.array([self.done[r][0] for r in rows], np.int8),
                                       held=np.array([self.done[r][1] for r in rows], bool),
                                       obj=np.array([self.done[r][2] for r in rows], np.int8)),
                      {"format": OUTCOME_CACHE, "version": 1, "digest": self.key})


def collect(seed: int, args, model=None) -> dict:
    """The training rows of clutter scene `seed` (module docstring): round 1 always, round 2
    (`args.active` rows) when `model` is given. Cached in `--data-dir` (rows, outcomes and
    features; the outcomes also in the executor's cache, so features of another
    `FEATURES_VERSION` are remade without physics); returns the arrays."""
    from mjxgrasp.reflex import ranking

    path = Path(args.data_dir) / f"clutter.s{seed}.npz"
    have = {}
    if path.exists():
        arrays, head = npzfile.read(path, "a training-rows cache", legacy=ROWS_META)
        have = {**arrays, **{k: head[k] for k in ROWS_META if k in head}}
    done = int(have.get("rounds", 0))
    want = 2 if model is not None and args.active > 0 else 1
    if done >= want and int(have.get("features_version", 0)) == FEATURES_VERSION:
        return have
    prims, _ = perceive("clutter", seed, Path(args.full_dir))
    pool = ranking.make_pool(prims, representative=TRAIN_REPRESENTATIVE)
    valid = np.asarray(pool.grasps.valid, bool)
    ex = Executor("clutter", seed, pool, Path(args.data_dir) / f"clutter.s{seed}.exec.npz",
                  digest(prims))
    ex.check()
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
    code, held, _ = ex.outcomes(rows)
    say(f"clutter.s{seed}: {prims.n} primitives, {pool.m} hypotheses, {rows.size} executed "
        f"(round {max(done, want)}, {time.perf_counter() - t0:.0f} s), R_g "
        f"{int((code == 0).sum())}, held {int(held.sum())}")
    data = dict(rows=rows, round=rounds, code=code.astype(np.int8), held=held,
                features=pool.features[rows])
    meta = dict(rounds=int(max(done, want)), features_version=FEATURES_VERSION,
                digest=digest(prims), n_primitives=int(prims.n))
    npzfile.write(path, data, {"format": ROWS_CACHE, "version": 1, **meta})
    return {**data, **meta}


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


def diversity(pool, prims, top, held, obj, unseen_obj) -> dict:
    """What the top rows `top` cover (module docstring): objects aimed at, objects held,
    position clusters, held grasps of an unseen kind (`unseen_obj`: (K,) bool per object)."""
    from mjxgrasp.reflex import ranking

    aim = np.asarray(prims.object_id)[np.asarray(pool.grasps.pair_i)[top]]
    held_obj = obj[held & (obj >= 0)]
    return dict(objects=ranking.distinct_objects(aim),
                objects_held=ranking.distinct_objects(held_obj),
                positions=ranking.position_clusters(np.asarray(pool.grasps.position)[top]),
                held_unseen=int(unseen_obj[held_obj].sum()))


def evaluate_scene(scene: str, seed: int, models: list, args) -> list[dict]:
    from mjxgrasp.reflex import ranking

    prims, full = perceive(scene, seed, Path(args.full_dir))
    pool = ranking.make_pool(prims)
    valid = np.asarray(pool.grasps.valid, bool)
    name, split = scene_id(scene, seed), split_of(scene, seed)
    unseen_obj = np.array([unseen(k) for k in scene_kinds(scene, seed)], bool)
    if full is not None:
        lookup = lambda rows: (full["code"][rows].astype(int), full["held"][rows],  # noqa: E731
                               full["object_index"][rows].astype(int))
        source = "archive"
    else:
        ex = Executor(scene, seed, pool, Path(args.data_dir) / f"{name}.eval.npz", digest(prims))
        lookup, source = lambda rows: ex.outcomes(rows, need_object=True), "executed"  # noqa: E731
    kmax = max(KS)
    rows = []
    for s, model in enumerate(models):
        learned = ranking.learned_order(model, pool.features, valid)
        orders = {"learned": learned, "learned_nms": ranking.nms(pool.grasps, learned, k=kmax),
                  "heuristic": ranking.heuristic_order(pool.level, valid, s),
                  "random": ranking.random_order(valid, s)}
        for method in METHODS:
            top = orders[method][:kmax]
            code, held, obj = lookup(top)
            for k in KS:
                c, h = code[:k], held[:k]
                rows.append(dict(scene=name, split=split, method=method, k=k, seed=s,
                                 success_rate=round(float((c == 0).mean()), 4) if c.size else "",
                                 held_rate=round(float(h.mean()), 4) if h.size else "",
                                 successes=int((c == 0).sum()), held=int(h.sum()),
                                 **diversity(pool, prims, top[:k], h, obj[:k], unseen_obj),
                                 pool=int(valid.sum()), source=source))
    best = {m: np.mean([r["held_rate"] for r in rows if r["method"] == m and r["k"] == 5])
            for m in METHODS}
    obj20 = {m: np.mean([r["objects"] for r in rows if r["method"] == m and r["k"] == 20])
             for m in ("learned", "learned_nms")}
    say(f"{name} ({split}, {source}): {prims.n} primitives, {int(valid.sum())} hypotheses; "
        f"held@5 " + ", ".join(f"{m} {v:.2f}" for m, v in best.items())
        + "; objects@20 " + ", ".join(f"{m} {v:.1f}" for m, v in obj20.items()))
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    """Per (split, method, k): the mean over the split's scenes of each measure (`MEASURES`),
    with a 95 % t-interval over seeds, and the held and held_unseen totals; per method pair
    (`PAIRS`) the same of the paired difference (no totals)."""
    out = []
    splits = [x for x in SPLITS if any(r["split"] == x for r in rows)]
    splits += sorted({r["split"] for r in rows} - set(SPLITS)) + ["all"]
    seeds = sorted({r["seed"] for r in rows})
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    for split in splits:
        sel = [r for r in rows if split == "all" or r["split"] == split]
        scenes = sorted({r["scene"] for r in sel})
        for k in KS:
            per = {}
            for method in methods:
                mine = [r for r in sel if r["method"] == method and r["k"] == k]
                for name, _ in MEASURES:
                    per[(method, name)] = [np.mean([float(r[name]) for r in mine
                                                    if r["seed"] == s and name in r])
                                           if any(name in r for r in mine) else np.nan
                                           for s in seeds]
            pairs = [p for p in PAIRS if all(m in methods for m in p.split("-"))]
            for method in (*methods, *pairs):
                row = dict(split=split, method=method, k=k, scenes=len(scenes), seeds=len(seeds))
                for name, col in MEASURES:
                    if "-" in method:
                        a, b = method.split("-")
                        v = np.subtract(per[(a, name)], per[(b, name)])
                    else:
                        v = per[(method, name)]
                    m, lo, hi = t_interval(v) if np.all(np.isfinite(v)) else ("", "", "")
                    row.update({f"{col}_mean": m if m == "" else round(m, 4),
                                f"{col}_lo": lo if lo == "" else round(lo, 4),
                                f"{col}_hi": hi if hi == "" else round(hi, 4)})
                if "-" not in method:
                    mine = [r for r in sel if r["method"] == method and r["k"] == k]
                    row["held_total"] = sum(int(r.get("held", 0)) for r in mine)
                    row["held_unseen_total"] = (sum(int(r["held_unseen"]) for r in mine)
                                                if all("held_unseen" in r for r in mine) else "")
                out.append(row)
    return out


_SPLIT_TITLES = {"scene": "unseen layouts, trained kinds", "object": "with an unseen kind",
                 "novel": "novel kinds only", "all": "all test scenes"}


def plot(summary: list[dict], path: Path) -> None:
    """Bars per split (columns): R_g and held rates of the top k, and the distinct objects its
    grasps aim at, per method, with the t-intervals over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    splits = [s for s in (*SPLITS, "all") if any(r["split"] == s for r in summary)]
    methods = [m for m in METHODS if any(r["method"] == m for r in summary)]
    fig, axes = plt.subplots(3, len(splits), figsize=(4.2 * len(splits), 9.0), squeeze=False)
    colors = {"learned": "tab:blue", "learned_nms": "tab:green", "heuristic": "tab:orange",
              "random": "tab:gray"}
    width = 0.8 / len(methods)
    rows = (("success", "R_g rate of the top k"), ("held", "held rate of the top k"),
            ("objects", "distinct objects aimed at"))
    for col, split in enumerate(splits):
        for row, (measure, label) in enumerate(rows):
            ax = axes[row, col]
            for j, method in enumerate(methods):
                sel = [r for r in summary if r["split"] == split and r["method"] == method]
                x = np.arange(len(KS)) + (j - (len(methods) - 1) / 2) * width
                m = np.array([r[f"{measure}_mean"] for r in sel], float)
                lo = np.array([r[f"{measure}_lo"] for r in sel], float)
                hi = np.array([r[f"{measure}_hi"] for r in sel], float)
                ax.bar(x, m, width, color=colors.get(method), label=method,
                       yerr=np.stack([m - lo, hi - m]), capsize=2)
            ax.set_xticks(np.arange(len(KS)), [f"top {k}" for k in KS])
            n = next(r["scenes"] for r in summary if r["split"] == split)
            ax.set_title(f"{_SPLIT_TITLES.get(split, split)} ({n} scenes)", fontsize=9)
            if measure != "objects":
                ax.set_ylim(0, 1)
            if col == 0:
                ax.set_ylabel(label, fontsize=8)
    axes[0, -1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--train-scenes", type=int, default=24)
    ap.add_argument("--test-scenes", type=int, default=12, help="held-out clutter seeds 0..N-1")
    ap.add_argument("--erg-scenes", nargs="*", default=list(ERG_SCENES))
    ap.add_argument("--novel", nargs="*", default=None, metavar="FILE.yaml",
                    help="scene files of novel objects (default: examples/novel/*.yaml; none "
                         "with an empty list), scene seed 0")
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
    from mjxgrasp.reflex import ranking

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
    shipped_same = None
    if ranking.DEFAULT_MODEL_PATH.exists() and not args.ship:
        ref = ranking.load_default()
        shipped_same = all(np.array_equal(np.asarray(getattr(ref, k)), np.asarray(
            getattr(models[0], k), np.float32)) for k in ("w1", "w2", "w3", "b3"))
        say(f"seed-0 model {'equals' if shipped_same else 'DIFFERS FROM'} the shipped one")
    train_info = {"train_scenes": [scene_id("clutter", s) for s in seeds], "rows": int(x.shape[0]),
                  "rg": int(y_rg.sum()), "held": int(y_held.sum()), "steps": args.steps,
                  "held_out_kinds": list(HELD_OUT_KINDS), "fit_seconds": round(t_fit, 1),
                  "seed0_equals_shipped": shipped_same}
    if args.ship:
        ranking.save(ranking.DEFAULT_MODEL_PATH, models[0], meta={**train_info, "seed": 0})
        say(f"wrote {ranking.DEFAULT_MODEL_PATH}")
    novel = sorted(str(p) for p in NOVEL_DIR.glob("*.yaml")) if args.novel is None else args.novel
    tests = [(s, 0) for s in args.erg_scenes] + [("clutter", s) for s in range(args.test_scenes)]
    tests += [(f, 0) for f in novel]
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
            "active": args.active, "nms": {"dist": ranking.NMS_DIST, "angle": ranking.NMS_ANGLE},
            "cluster_radius": ranking.CLUSTER_RADIUS,
            "caches_of_another_digest_kept": Executor.verified,
            "caches_of_another_digest_dropped": Executor.dropped,
            "train_representative": TRAIN_REPRESENTATIVE,
            "cached_rows_executed_again": Executor.rerun,
            "of_them_another_outcome": Executor.changed,
            "seconds": round(time.perf_counter() - t_start, 1)}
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
