"""IVC sec. 7: seeding the plane search at grasp-point maxima vs random vs longest-first, judged
by the paper's face test and by executing each strategy's best planes.

Scenes: the four IVC scenes and seeded random clutter (`clutter:S` is `clutter` with seed S;
default seeds 1-4), i.e. single objects and scenes of several object kinds. Per scene `--runs`
runs; run r is one noisy frame: the rendered pair gets its own image noise (2 grey levels,
`pipelines.ivc.noisy_frame`, seeded by (scene seed, r)), and the pipeline finds its object by
itself (the attention's fixation, `ivc.attention`), segments, matches and scores the grasp
points once; then each strategy searches planes on that same input with its own RANSAC
Generator (seeded by (r, strategy)), as the paper runs its three methods on the same data
("all three methods will result in different plane hypotheses for each run due to the
application of RANSAC"). Every run's randomness is its own: the spread over runs is real.

Judged per run and strategy:
- Face test (the paper's): of the two best planes (support), the share that are real object
  faces: inside the image hull of a plane's inlier points, some object's visible surface (the
  rendered depth back-projected, per object of the rendered segmentation: ground truth never
  given to the pipeline) lies on the plane: at least `--face-frac` of that object's surface
  pixels in the hull within `--face-tol` of it, over at least 30 pixels. Any object counts: in
  clutter the fixated region can hold several (`ivc.segment`). (A face the left camera cannot
  see is judged false; the bias is the same for every strategy.)
- Executed (what a user sees): the grasps of the strategy's five best reachable planes
  (`ivc.grasps.plane_grasps`, best first) executed in MuJoCo C (`execute.make_runner(sim,
  'c')`) on the scene: R_g (the paper's success) and held (R_g, lifted and still held after
  the hold) per grasp; `best_rg` / `best_held`: the first grasp (the one a user would run)
  succeeds; `first_held`: rank (1-based) of the first held grasp, empty if none.

Writes results/ivc/seeding.csv, one row per (scene, run, strategy): scene, strategy, run,
fixated (the object most of the segmented mask shows: evaluation only), top2_real_faces,
n_planes, grasps, r_g, held, best_rg, best_held, first_held, support_best, seconds (plane
search); and results/ivc/seeding_summary.csv: per scene (and `all`, runs pooled) and
strategy, for top2_real_faces, best_held and held (the share of a run's executed grasps): the
mean over runs, the run-to-run sd, a 95 % bootstrap interval of the mean (2000 resamples of
runs, stratified by scene for `all`; seeded), and the paired difference to `proposed` on the
same frames (mean and interval). Resumable: finished (scene, run) rows are kept in
seeding.csv.partial and skipped on a rerun.

    python experiments/ivc_seeding.py [--scenes canister clutter:3] [--runs 20]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("puncher", "tape", "canister", "magnifier_clutter", "clutter:1", "clutter:2",
          "clutter:3", "clutter:4")
STRATEGIES = ("proposed", "random", "longest_first")
COLUMNS = ["scene", "strategy", "run", "fixated", "top2_real_faces", "n_planes", "grasps", "r_g",
           "held", "best_rg", "best_held", "first_held", "support_best", "seconds"]
SUMMARY_COLUMNS = ["scene", "strategy", "metric", "runs", "mean", "sd", "ci_lo", "ci_hi",
                   "diff_vs_proposed", "diff_ci_lo", "diff_ci_hi"]
METRICS = ("top2_real_faces", "best_held", "held")


def parse_scene(spec: str) -> tuple[str, int]:
    """'clutter:3' -> ('clutter', 3); 'tape' -> ('tape', 0)."""
    name, _, seed = spec.partition(":")
    return name, int(seed) if seed else 0


def object_surfaces(frame, rig) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per object of the rendered segmentation: (K, 2) left pixels and (K, 3) world points of
    its visible surface."""
    out = []
    for k in range(len(frame.object_names)):
        v, u = np.nonzero((frame.seg_left == k) & np.isfinite(frame.depth_left))
        xy = np.stack([u, v], 1).astype(np.float64)
        out.append((xy, rig.left_to_world(rig.backproject(xy, frame.depth_left[v, u].astype(np.float64)))))
    return out


def real_faces(planes, wireframe, surfaces, k: int, tol: float, frac: float) -> list:
    """For the k best planes: is each a real face of some object (module docstring)?"""
    from matplotlib.path import Path as MplPath
    from scipy.spatial import ConvexHull, QhullError

    out = []
    for q in range(min(k, planes.normal.shape[0])):
        pts = wireframe.xy[np.asarray(planes.inlier[q], bool)]
        try:
            hull = MplPath(pts[ConvexHull(pts).vertices])
        except (QhullError, ValueError):
            out.append(False)
            continue
        ok = False
        for surf_xy, surf_world in surfaces:
            inside = hull.contains_points(surf_xy) if len(surf_xy) else np.zeros(0, bool)
            if inside.sum() < 30:
                continue
            d = np.abs((surf_world[inside] - planes.centre[q]) @ planes.normal[q])
            if (d < tol).mean() >= frac:
                ok = True
                break
        out.append(ok)
    return out


def run_rows(spec: str, run: int, rendered, runner, args) -> list[dict]:
    """The three strategies on one noisy frame of a scene (module docstring)."""
    from mjxgrasp import execute
    from mjxgrasp.ivc import grasps as grasps_mod
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.ivc import planes as planes_mod
    from mjxgrasp.types import R_G

    name, seed = parse_scene(spec)
    res, ex = pipeline.ivc_scene(name, seed=seed, run_seed=run, rendered=rendered)
    surfaces = object_surfaces(ex["frame"], ex["rig"])
    params = pipeline.IvcParams()
    support = pipeline.table_in_world(res.segmentation, ex["rig"])
    wf, rows = res.wireframe, []
    for si, strategy in enumerate(STRATEGIES):
        t0 = time.perf_counter()
        pl = planes_mod.find_planes(wf.points, wf.contour, res.point_prob, res.is_local_max,
                                    np.random.default_rng([run, si]), strategy=strategy,
                                    cfg=params.planes, support=support,
                                    viewpoint=ex["rig"].left_centre_world)
        dt = time.perf_counter() - t0
        real = real_faces(pl, wf, surfaces, 2, args.face_tol, args.face_frac)
        g = grasps_mod.plane_grasps(pl, params.grasps, up=(0.0, 0.0, 1.0))
        if g.m:
            o = execute.evaluate(runner, g)
            ran = np.asarray(o.executed, bool) & np.asarray(g.valid, bool)
            rg = (np.asarray(o.code) == R_G) & ran
            held = np.asarray(o.held, bool) & ran
        else:
            rg = held = np.zeros(0, bool)
        hit = np.flatnonzero(held)
        rows.append(dict(
            scene=spec, strategy=strategy, run=run, fixated=ex["target"] or "",
            top2_real_faces=round(sum(real) / 2, 2), n_planes=int(pl.normal.shape[0]),
            grasps=int(g.m), r_g=int(rg.sum()), held=int(held.sum()),
            best_rg=bool(rg[0]) if g.m else False, best_held=bool(held[0]) if g.m else False,
            first_held=int(hit[0]) + 1 if hit.size else "",
            support_best=round(float(pl.support[0]), 4) if pl.normal.shape[0] else 0.0,
            seconds=round(dt, 4)))
    return rows


def _bootstrap(values_by_scene: list[np.ndarray], rng: np.random.Generator, n: int = 2000):
    """95 % interval of the mean of all values, resampling runs within each scene."""
    from mjxgrasp.stats import within_bootstrap

    return within_bootstrap(values_by_scene, rng, n)


def _value(row: dict, metric: str) -> float:
    if metric == "held":
        return int(row["held"]) / int(row["grasps"]) if int(row["grasps"]) else 0.0
    v = row[metric]
    return float(v == "True" or v is True) if metric == "best_held" else float(v)


def summary_rows(rows: list[dict], scenes) -> list[dict]:
    """Mean, sd, bootstrap interval and paired difference to proposed (module docstring)."""
    rng = np.random.default_rng(0)
    out = []
    groups = [(s, [s]) for s in scenes] + [("all", list(scenes))]
    for label, members in groups:
        for metric in METRICS:
            base = {}
            for strategy in STRATEGIES:
                per_scene = []
                for s in members:
                    sub = sorted((r for r in rows if r["scene"] == s and r["strategy"] == strategy),
                                 key=lambda r: int(r["run"]))
                    per_scene.append(np.array([_value(r, metric) for r in sub]))
                base[strategy] = per_scene
            for strategy in STRATEGIES:
                per_scene = base[strategy]
                allv = np.concatenate(per_scene)
                lo, hi = _bootstrap(per_scene, rng)
                row = dict(scene=label, strategy=strategy, metric=metric, runs=len(allv),
                           mean=round(float(allv.mean()), 4), sd=round(float(allv.std(ddof=1)), 4)
                           if len(allv) > 1 else 0.0, ci_lo=round(float(lo), 4),
                           ci_hi=round(float(hi), 4), diff_vs_proposed="", diff_ci_lo="",
                           diff_ci_hi="")
                if strategy != "proposed":
                    diffs = [a - b for a, b in zip(base["proposed"], per_scene)]
                    d = np.concatenate(diffs)
                    dlo, dhi = _bootstrap(diffs, rng)
                    row.update(diff_vs_proposed=round(float(d.mean()), 4),
                               diff_ci_lo=round(float(dlo), 4), diff_ci_hi=round(float(dhi), 4))
                out.append(row)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--face-tol", type=float, default=0.005, help="m (default 5 mm)")
    ap.add_argument("--face-frac", type=float, default=0.6)
    ap.add_argument("--out", default=str(ROOT / "results" / "ivc" / "seeding.csv"))
    args = ap.parse_args(argv)
    from mjxgrasp.scene.catalogue import list_scenes

    for spec in args.scenes:
        name, _ = parse_scene(spec)
        if name not in list_scenes():
            ap.error(f"--scenes: unknown scene {name!r}; known: {', '.join(list_scenes())}")
    if args.runs < 1:
        ap.error(f"--runs must be >= 1, got {args.runs}")

    from mjxgrasp import execute
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.vision.render import render_scene

    out = Path(args.out)
    partial = out.with_name(out.name + ".partial")
    rows = list(csv.DictReader(open(partial))) if partial.exists() else []
    done = {(r["scene"], int(r["run"])) for r in rows}
    for spec in args.scenes:
        name, seed = parse_scene(spec)
        todo = [r for r in range(args.runs) if (spec, r) not in done]
        if todo:
            rendered = render_scene(name, seed)
            runner = execute.make_runner(build_model(name, seed=seed), "c")
        for run in todo:
            t0 = time.perf_counter()
            try:
                new = run_rows(spec, run, rendered, runner, args)
            except ValueError as e:  # e.g. no wireframe: every strategy finds nothing
                print(f"  {spec} run {run}: {e}", flush=True)
                new = [dict(scene=spec, strategy=s, run=run, fixated="", top2_real_faces=0.0,
                            n_planes=0, grasps=0, r_g=0, held=0, best_rg=False, best_held=False,
                            first_held="", support_best=0.0, seconds=0.0) for s in STRATEGIES]
            write_csv(partial, new, COLUMNS, append=True)
            rows += [{k: str(v) for k, v in r.items()} for r in new]
            print(f"{spec:>18} run {run:2d} ({time.perf_counter() - t0:4.1f} s, {new[0]['fixated']}): "
                  + ", ".join(f"{r['strategy']} faces {r['top2_real_faces']} held {r['held']}/"
                              f"{r['grasps']}" for r in new), flush=True)
    rows = [r for r in rows if r["scene"] in args.scenes and int(r["run"]) < args.runs]
    rows.sort(key=lambda r: (args.scenes.index(r["scene"]), int(r["run"]),
                             STRATEGIES.index(r["strategy"])))
    final = write_csv(out, rows, COLUMNS)
    config = {"scenes": args.scenes, "runs": args.runs, "face_tol": args.face_tol,
              "face_frac": args.face_frac, "strategies": list(STRATEGIES), "backend": "c",
              "grasps": "five best reachable planes (ivc.grasps defaults)",
              "noise": "vision.extract.SEED_NOISE, Generator (scene seed, run, 7)",
              "ransac": "Generator (run, strategy index)"}
    write_meta(final, config)
    summ = summary_rows(rows, args.scenes)
    sp = write_csv(out.with_name("seeding_summary.csv"), summ, SUMMARY_COLUMNS)
    write_meta(sp, {**config, "bootstrap": "2000 resamples of runs (stratified by scene), "
                                           "numpy Generator seed 0, 95 % percentile interval"})
    partial.unlink(missing_ok=True)
    print(f"{'scene':>18} {'strategy':>13} {'faces':>17} {'best held':>17} {'held':>17}")
    for label in [*args.scenes, "all"]:
        for strategy in STRATEGIES:
            cells = []
            for metric in METRICS:
                r = next(x for x in summ if x["scene"] == label and x["strategy"] == strategy
                         and x["metric"] == metric)
                cells.append(f"{r['mean']:.2f} [{r['ci_lo']:.2f},{r['ci_hi']:.2f}]")
            print(f"{label:>18} {strategy:>13} " + " ".join(f"{c:>17}" for c in cells))
    print(f"wrote {final}, {sp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
