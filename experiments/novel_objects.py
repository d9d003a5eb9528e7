"""Novel objects: what the learned ranking, the cue filters and IVC do on kinds no model saw.

Scenes: the scene files of `examples/novel/` (`make_objects.py`: 13 single objects of six kinds
outside the training catalog, and 6 clutter scenes of 3-5 of them), each at scene seeds
0..S-1 (`--seeds`, default 3: where the dropped objects fall; seeds > 0 add the vision
stage's image noise, `vision.extract.SEED_NOISE`).

Per (scene, seed): the vision stage (`vision.extract.scene_primitives`) gives the primitives
(with their segmentation object labels), then, executed in MuJoCo C with early exit
(`execute.make_runner(sim, 'c', early_exit=True)`), the outcomes of
  learned      the top k (1, 5, 20) of the ungrouped pool by the shipped model's P(held)
               (`mjxgrasp/data/ranking.npz`, trained on catalog clutter; `ranking.learned_order`);
  learned_nms  the same order through non-maximum suppression over poses (`ranking.nms`);
  heuristic    the top k in the paper's cue-filter priority, ties in the seed's order
               (`ranking.heuristic_order`);
  random       the top k of the seed's random order (`ranking.random_order`);
  erg_<cues>   every hypothesis of each of the paper's grouped cue combinations (gr, gr+pl,
               gr+col, gr+pl+col: Table I), as `mjxgrasp run --scene FILE` runs them
               (`pipelines.erg.erg_scene` on the same primitives; `erg.cues` as it is when the
               script runs: the results were made with main's grouped representative, the
               'centre' rule);
  ivc          IVC's plane grasps, best first (`pipelines.ivc.ivc_scene`: the second paper on
               the same render, fixating the scene's first object, its current fixation
               model), k = 1, 5 (it gives at most `ivc.grasps.GraspConfig.max_grasps`).
Per row: grasps tested, R_g and held counts and rates; what the grasps cover (distinct objects
aimed at: the object of the gripper's primitive; objects held; clusters of grasp centres at
3 cm, `ranking.position_clusters`; `held_objects`, each held object's name and count);
`first_held`, the grasps tried until the first held one (in rank order; for the unordered ERG
sets the random-order expectation (n + 1) / (h + 1), n + 1 when none holds, as
`experiments/ivc_vs_erg.py`).

Intervals (results/objects/novel_summary.csv, per group and method): the held and R_g rate
pooled over the group's grasps (and the held grasps per object, most first); for one scene a
Wilson 95 % interval over its grasps (its seeds' grasps counted as independent: optimistic),
for a group of scenes a 95 % percentile bootstrap over the scenes (a scene's seeds and grasps
kept together, 2000 resamples, seeded). Groups: each scene; 'single' (the 13 single objects),
'single_far' (those but the mugs, the kind nearest the training cup); 'kind:<kind>' for each
kind; 'clutter' (the 6 clutter scenes).

Writes
  results/objects/novel.csv          one row per (scene, seed, method, k)
  results/objects/novel_summary.csv  per (group, method, k): pooled rates and intervals
  results/objects/novel.png          held rate of the top 5 per scene and method, and the groups
  results/objects/novel_scenes.png   with --sheet (only): each scene's left view at seed 0 with
                                     its primitives, and their count per object in the meta
  results/objects/cache/<scene>.s<seed>.json   each (scene, seed)'s rows: a run resumes from
                                     them (remade when a scene file, a mesh, the shipped model
                                     or erg/cues.py changes)
each CSV with a .meta.json.

    nice -n 10 python experiments/novel_objects.py [--seeds 3] [--scenes FILE.yaml ...]
    python experiments/novel_objects.py --sheet
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta
from mjxgrasp.log import say

ROOT = Path(__file__).resolve().parent.parent
NOVEL_DIR = ROOT / "examples" / "novel"
OUT_DIR = ROOT / "results" / "objects"
KS = (1, 5, 20)
IVC_KS = (1, 5)
RANKED = ("learned", "learned_nms", "heuristic", "random")
CACHE_VERSION = 1  # bump when a row's meaning changes: cached scenes are remade
COLUMNS = ["scene", "kind", "objects", "near_training", "seed", "method", "k", "tested",
           "successes", "held", "success_rate", "held_rate", "objects_aimed", "objects_held",
           "positions", "held_objects", "first_held", "primitives", "pool", "seconds", "note"]
SUMMARY_COLUMNS = ["group", "method", "k", "scenes", "seeds", "tested", "held", "held_rate",
                   "held_lo", "held_hi", "successes", "success_rate", "success_lo",
                   "success_hi", "objects_aimed_mean", "positions_mean", "held_objects",
                   "interval"]
BOOT = 2000


def _make_objects():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_objects", NOVEL_DIR / "make_objects.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def scene_files(paths) -> list[Path]:
    """The scene files to run (default every examples/novel/*.yaml); ValueError naming a
    missing file, or one outside the novel set's kinds."""
    files = [Path(p) for p in paths] if paths else sorted(NOVEL_DIR.glob("*.yaml"))
    if not files:
        raise ValueError(f"--scenes: no scene files (none in {NOVEL_DIR}: run "
                         "examples/novel/make_objects.py)")
    for f in files:
        if not f.is_file():
            raise ValueError(f"--scenes: {f}: no such file")
    return files


def kind_of(name: str) -> str:
    """The novel kind of an object name ('mug_tall' -> 'mug')."""
    return name.split("_")[0]


def scene_info(path: Path) -> dict:
    """The scene's object names (file order), their kind (one kind, or 'clutter') and the
    training kind the nearest resembles ('' for none)."""
    from mjxgrasp.scene import scenefile

    names = [k.info.kind for k, _ in scenefile.load(str(path)).objects]
    near = _make_objects().NEAR_TRAINING
    kinds = sorted({kind_of(n) for n in names})
    return dict(names=names, kind=kinds[0] if len(names) == 1 else "clutter",
                near=",".join(sorted({near[k] for k in kinds if k in near})))


def cache_key(path: Path) -> str:
    """What a scene's cached rows depend on: the scene file and its meshes, the shipped model,
    the cue filters' code, `CACHE_VERSION`."""
    from mjxgrasp.erg import cues
    from mjxgrasp.reflex import ranking
    from mjxgrasp.scene import scenefile

    h = hashlib.sha256(f"v{CACHE_VERSION}".encode())
    h.update(path.read_bytes())
    for k, _ in scenefile.load(str(path)).objects:
        h.update(k.info.kind.encode())
    for mesh in sorted((path.parent / "meshes").glob("*.obj")):
        h.update(mesh.read_bytes())
    h.update(ranking.DEFAULT_MODEL_PATH.read_bytes())
    h.update(Path(cues.__file__).read_bytes())
    return h.hexdigest()[:20]


def first_held(held: np.ndarray, ranked: bool) -> float:
    """Grasps tried until the first held one: in rank order, or the random-order expectation
    for an unordered set; n + 1 when none holds."""
    n, h = int(held.size), int(held.sum())
    if ranked:
        hit = np.flatnonzero(held)
        return float(hit[0] + 1) if hit.size else float(n + 1)
    return (n + 1) / (h + 1) if h else float(n + 1)


def held_objects(held, obj, names) -> str:
    """'name:count' of each object held, in object order ('mug_tall:3 blob_0:1')."""
    o = np.asarray(obj)[np.asarray(held, bool)]
    return " ".join(f"{names[i]}:{int((o == i).sum())}" for i in sorted(set(o[o >= 0].tolist())))


def cover(prims, grasps, rows, held, obj, names) -> dict:
    """Distinct objects aimed at (the gripper primitive's label) and held, position clusters,
    and which objects were held how often."""
    from mjxgrasp.reflex import ranking

    rows = np.asarray(rows, np.int64)
    aim = np.asarray(prims.object_id)[np.asarray(grasps.pair_i)[rows]]
    return dict(objects_aimed=ranking.distinct_objects(aim),
                objects_held=ranking.distinct_objects(np.asarray(obj)[np.asarray(held, bool)]),
                positions=ranking.position_clusters(np.asarray(grasps.position)[rows]),
                held_objects=held_objects(held, obj, names))


def _row(base: dict, method: str, k, code, held, extra: dict, ranked: bool) -> dict:
    code, held = np.asarray(code), np.asarray(held, bool)
    n = int(code.size)
    return dict(base, method=method, k=k, tested=n, successes=int((code == 0).sum()),
                held=int(held.sum()),
                success_rate=round(float((code == 0).mean()), 4) if n else "",
                held_rate=round(float(held.mean()), 4) if n else "",
                first_held=round(first_held(held, ranked), 2) if n else "", **extra)


def run_scene(path: Path, seed: int, model) -> list[dict]:
    """Every method's rows of one (scene, seed) (module docstring)."""
    from mjxgrasp import execute
    from mjxgrasp.pipelines import erg as pipeline
    from mjxgrasp.reflex import ranking
    from mjxgrasp.erg.cues import TABLE1_CUES
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import take
    from mjxgrasp.vision.extract import scene_primitives

    t0 = time.perf_counter()
    info = scene_info(path)
    base = dict(scene=path.stem, kind=info["kind"], objects="+".join(info["names"]),
                near_training=info["near"], seed=seed, note="")
    prims, _ = scene_primitives(str(path), seed)
    pool = ranking.make_pool(prims)
    valid = np.asarray(pool.grasps.valid, bool)
    base.update(primitives=prims.n, pool=int(valid.sum()))
    sim = build_model(str(path), seed=seed)
    runner = execute.make_runner(sim, "c", early_exit=True)
    learned = ranking.learned_order(model, pool.features, valid)
    orders = {"learned": learned[:max(KS)],
              "learned_nms": ranking.nms(pool.grasps, learned, k=max(KS)),
              "heuristic": ranking.heuristic_order(pool.level, valid, seed)[:max(KS)],
              "random": ranking.random_order(valid, seed)[:max(KS)]}
    need = np.unique(np.concatenate(list(orders.values())))
    out = execute.evaluate(runner, take(pool.grasps, need))
    at = {int(r): i for i, r in enumerate(need)}
    code, held, obj = (np.asarray(x) for x in (out.code, out.held, out.object_index))
    rows = []
    for method, top in orders.items():
        i = np.array([at[int(r)] for r in top], np.int64)
        for k in KS:
            sel = i[:k]
            rows.append(_row(base, method, k, code[sel], held[sel],
                             cover(prims, pool.grasps, top[:k], held[sel], obj[sel],
                                   sim.object_names), True))
    t_rank = time.perf_counter() - t0
    run = pipeline.erg_scene(str(path), seed=seed, cues=TABLE1_CUES, backend="c",
                             early_exit=True, primitives=prims)
    for cues in TABLE1_CUES:
        g, o = run.grasps[cues], run.outcomes[cues]
        ok = np.asarray(o.executed, bool) & np.asarray(g.valid, bool)
        rows_ok = np.flatnonzero(ok)
        h = np.asarray(o.held, bool)[rows_ok]
        extra = cover(prims, g, rows_ok, h, np.asarray(o.object_index)[rows_ok],
                      sim.object_names)
        rows.append(_row(base, f"erg_{cues}", "", np.asarray(o.code)[rows_ok], h, extra, False))
    t_erg = time.perf_counter() - t0 - t_rank
    rows += ivc_rows(path, seed, base, runner, sim.object_names)
    t_all = time.perf_counter() - t0
    for r in rows:
        r["seconds"] = round(t_rank if r["method"] in RANKED else
                             t_erg if r["method"].startswith("erg") else t_all - t_rank - t_erg, 1)
    return rows


def ivc_rows(path: Path, seed: int, base: dict, runner, names) -> list[dict]:
    """IVC's plane grasps of the scene, executed (k = 1, 5); one empty row with the reason
    where its pipeline finds no grasp."""
    from mjxgrasp import execute
    from mjxgrasp.pipelines import ivc
    from mjxgrasp.types import take

    try:
        res, _ = ivc.ivc_scene(str(path), seed=seed)
        ok = np.flatnonzero(np.asarray(res.grasps.valid, bool))
        if ok.size == 0:
            raise ValueError("no valid plane grasp")
    except ValueError as e:
        return [dict(base, method="ivc", k=k, tested=0, successes=0, held=0, success_rate="",
                     held_rate="", first_held="", objects_aimed="", objects_held="",
                     positions="", held_objects="", note=f"ivc: {e}"[:200]) for k in IVC_KS]
    g = take(res.grasps, ok)
    o = execute.evaluate(runner, g)
    code, held, obj = (np.asarray(x) for x in (o.code, o.held, o.object_index))
    rows = []
    for k in IVC_KS:
        n = min(k, g.m)
        pos = np.asarray(g.position)[:n]
        from mjxgrasp.reflex import ranking

        extra = dict(objects_aimed="", objects_held=ranking.distinct_objects(obj[:n][held[:n]]),
                     positions=ranking.position_clusters(pos),
                     held_objects=held_objects(held[:n], obj[:n], names))
        rows.append(_row(base, "ivc", k, code[:n], held[:n], extra, True))
    return rows


# -- summary ----------------------------------------------------------------------------------


def groups_of(rows: list[dict]) -> dict:
    """group name -> predicate on a row (module docstring)."""
    kinds = sorted({r["kind"] for r in rows} - {"clutter"})
    out = {s: (lambda r, s=s: r["scene"] == s) for s in sorted({r["scene"] for r in rows})}
    out["single"] = lambda r: r["kind"] != "clutter"
    out["single_far"] = lambda r: r["kind"] != "clutter" and not r["near_training"]
    for k in kinds:
        out[f"kind:{k}"] = lambda r, k=k: r["kind"] == k
    out["clutter"] = lambda r: r["kind"] == "clutter"
    return out


def _wilson(k: int, n: int):
    from mjxgrasp.stats import wilson

    return wilson(k, n)


def _bootstrap(per_scene: list[tuple[int, int]], seed_key: str):
    """95 % percentile interval of sum(k) / sum(n) resampling scenes (k, n) with replacement."""
    import zlib

    from mjxgrasp.stats import pooled_bootstrap

    return pooled_bootstrap(per_scene, np.random.default_rng([0, zlib.crc32(seed_key.encode())]),
                            BOOT)


def summarise(rows: list[dict]) -> list[dict]:
    """Per (group, method, k): pooled rates with intervals (module docstring)."""
    out = []
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for g, keep in groups_of(rows).items():
        for method in methods:
            for k in sorted({r["k"] for r in rows if r["method"] == method}, key=str):
                sel = [r for r in rows if keep(r) and r["method"] == method and r["k"] == k]
                if not sel:
                    continue
                scenes = sorted({r["scene"] for r in sel})
                tested = sum(int(r["tested"]) for r in sel)
                row = dict(group=g, method=method, k=k, scenes=len(scenes),
                           seeds=len({r["seed"] for r in sel}), tested=tested,
                           held=sum(int(r["held"]) for r in sel),
                           successes=sum(int(r["successes"]) for r in sel))
                for name, col in (("held", "held"), ("successes", "success")):
                    x = row[name]
                    row[f"{col}_rate"] = round(x / tested, 4) if tested else ""
                    if not tested:
                        row[f"{col}_lo"] = row[f"{col}_hi"] = ""
                        continue
                    if len(scenes) == 1:
                        lo, hi = _wilson(x, tested)
                    else:
                        per = [(sum(int(r[name]) for r in sel if r["scene"] == s),
                                sum(int(r["tested"]) for r in sel if r["scene"] == s))
                               for s in scenes]
                        lo, hi = _bootstrap(per, f"{g}/{method}/{k}/{name}")
                    row[f"{col}_lo"], row[f"{col}_hi"] = round(lo, 4), round(hi, 4)
                for name in ("objects_aimed", "positions"):
                    v = [float(r[name]) for r in sel if r.get(name, "") != ""]
                    row[f"{name}_mean"] = round(float(np.mean(v)), 3) if v else ""
                count: dict = {}
                for r in sel:
                    for item in str(r.get("held_objects", "")).split():
                        obj, c = item.rsplit(":", 1)
                        count[obj] = count.get(obj, 0) + int(c)
                row["held_objects"] = " ".join(f"{o}:{c}" for o, c in sorted(
                    count.items(), key=lambda oc: (-oc[1], oc[0])))
                row["interval"] = "wilson" if len(scenes) == 1 else "scene bootstrap"
                out.append(row)
    return out


def plot(summary: list[dict], path: Path) -> None:
    """Held rate of the top 5 (ERG sets: per hypothesis; IVC: its top 5) per scene and method,
    and the same for the groups, with the summary's intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = [("learned", 5), ("learned_nms", 5), ("heuristic", 5), ("random", 5),
               ("erg_gr", ""), ("erg_gr+pl+col", ""), ("ivc", 5)]
    colors = ["tab:blue", "tab:green", "tab:orange", "tab:gray", "tab:red", "tab:brown",
              "tab:purple"]
    get = {(r["group"], r["method"], r["k"]): r for r in summary}
    scenes = [g for g in dict.fromkeys(r["group"] for r in summary)
              if g not in ("single", "single_far", "clutter") and not g.startswith("kind:")]
    groups = [g for g in dict.fromkeys(r["group"] for r in summary)
              if g in ("single", "single_far", "clutter") or g.startswith("kind:")]
    fig, axes = plt.subplots(2, 1, figsize=(max(10, 0.75 * len(scenes)), 8.5))
    w = 0.8 / len(methods)
    for ax, names in zip(axes, (scenes, groups)):
        for j, ((m, k), c) in enumerate(zip(methods, colors)):
            x = np.arange(len(names)) + (j - (len(methods) - 1) / 2) * w
            rs = [get.get((g, m, k)) for g in names]
            v = np.array([r["held_rate"] if r and r["held_rate"] != "" else np.nan for r in rs],
                         float)
            lo = np.array([r["held_lo"] if r and r["held_lo"] != "" else np.nan for r in rs],
                          float)
            hi = np.array([r["held_hi"] if r and r["held_hi"] != "" else np.nan for r in rs],
                          float)
            label = f"{m} top {k}" if k != "" else f"{m} (every hypothesis)"
            ax.bar(x, np.nan_to_num(v), w, color=c, label=label,
                   yerr=np.nan_to_num(np.stack([v - lo, hi - v])), capsize=1.5)
        ax.set_xticks(np.arange(len(names)), names, rotation=40, ha="right", fontsize=7)
        ax.set_ylim(0, 1)
        ax.set_ylabel("held rate")
    seeds = max(int(r["seeds"]) for r in summary)
    axes[0].set_title(f"novel objects: held share of the top 5 per scene ({seeds} scene seeds "
                      "each; Wilson 95 %; ERG: every hypothesis of the set)", fontsize=9)
    axes[1].set_title("groups of scenes (scene bootstrap 95 %)", fontsize=9)
    axes[0].legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sheet(files: list[Path], path: Path) -> list[dict]:
    """The left view of every scene at seed 0 with its 3D primitives drawn where they project
    (`vision.plot.draw_primitives_2d`): does each object look like what it is, and does the
    vision stage find primitives on it? Returns per scene the primitives on each object."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjxgrasp.vision.extract import scene_primitives
    from mjxgrasp.vision.plot import draw_primitives_2d

    cols = 5
    rows = -(-len(files) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    out = []
    for ax, f in zip(axes.flat, files):
        prims, ex = scene_primitives(str(f), 0)
        names = scene_info(f)["names"]
        oid = np.asarray(prims.object_id)
        per = {n: int((oid == i).sum()) for i, n in enumerate(names)}
        out.append(dict(scene=f.stem, primitives=prims.n, **{"on_objects": per}))
        h, w = ex["frame"].left.shape[:2]
        # the cameras look at the middle of the image: crop to the objects' part of it
        draw_primitives_2d(ax, ex["frame"].left, prims, sides=False,
                           title=f"{f.stem}: {prims.n} primitives")
        xy = np.asarray(prims.xy, float)
        if len(xy):
            lo, hi = xy.min(0) - 40, xy.max(0) + 40
            ax.set_xlim(max(0, lo[0]), min(w, hi[0]))
            ax.set_ylim(min(h, hi[1]), max(0, lo[1]))
    for ax in axes.flat[len(files):]:
        ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="*", help="scene files (default examples/novel/*.yaml)")
    ap.add_argument("--seeds", type=int, default=3, help="scene seeds 0..N-1 (default 3)")
    ap.add_argument("--out-dir", default=str(OUT_DIR))
    ap.add_argument("--sheet", action="store_true", help="only draw results/objects/"
                    "novel_scenes.png: each scene's left view (seed 0) with its primitives")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    files = scene_files(args.scenes)
    if args.sheet:
        out = Path(args.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        per = sheet(files, out / "novel_scenes.png")
        write_meta(out / "novel_scenes.png", {"scenes": [f.stem for f in files], "seed": 0,
                                              "primitives": per})
        for r in per:
            say(f"{r['scene']:>14}: {r['primitives']:4d} primitives, on the objects "
                + ", ".join(f"{k} {v}" for k, v in r["on_objects"].items()))
        return 0
    from mjxgrasp.reflex import ranking

    model = ranking.load_default()
    out = Path(args.out_dir)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    rows, ran = [], 0
    jobs = [(f, s) for f in files for s in range(args.seeds)]
    for n, (f, seed) in enumerate(jobs):
        key = cache_key(f)
        path = cache / f"{f.stem}.s{seed}.json"
        got = json.loads(path.read_text()) if path.exists() else {}
        if got.get("key") != key:
            t0 = time.perf_counter()
            got = {"key": key, "rows": run_scene(f, seed, model)}
            from mjxgrasp.results import atomic_output

            with atomic_output(path) as tmp:
                Path(tmp).write_text(json.dumps(got))
            ran += 1
            top5 = {r["method"]: r["held"] for r in got["rows"] if r["k"] == 5}
            say(f"[{n + 1}/{len(jobs)}] {f.stem} seed {seed}: {got['rows'][0]['primitives']} "
                f"primitives, held of the top 5: " + ", ".join(f"{m} {v}" for m, v in
                                                               top5.items())
                + f" ({time.perf_counter() - t0:.0f} s)")
        rows += got["rows"]
    csv_path = write_csv(out / "novel.csv", rows, COLUMNS)
    summary = summarise(rows)
    sum_path = write_csv(out / "novel_summary.csv", summary, SUMMARY_COLUMNS)
    plot(summary, out / "novel.png")
    meta = {"scenes": [str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else str(f)
                       for f in files],
            "seeds": args.seeds, "ks": list(KS), "ivc_ks": list(IVC_KS),
            "model": str(ranking.DEFAULT_MODEL_PATH.relative_to(ROOT)),
            "nms": {"dist": ranking.NMS_DIST, "angle": ranking.NMS_ANGLE},
            "scene_seeds_run_now": ran, "seconds": round(time.perf_counter() - t_start, 1)}
    for p in (csv_path, sum_path):
        write_meta(p, meta)
    for r in summary:
        if r["group"] in ("single", "single_far", "clutter") and r["k"] in (5, ""):
            say(f"{r['group']:>10} {r['method']:>14} k={r['k']!s:>2}: held {r['held']}/"
                f"{r['tested']} = {r['held_rate']} [{r['held_lo']}, {r['held_hi']}]")
    say(f"wrote {csv_path} ({len(rows)} rows), {ran} scene seeds run, "
        f"{time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as e:  # bad input: one line, before any work
        print(f"novel_objects.py: error: {e}", file=sys.stderr)
        sys.exit(2)
