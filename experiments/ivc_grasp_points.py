"""IVC sec. 5: the grasp-point SVM by label source (tags, executed grasps, AND, OR) and kernel.

One database (`mjxgrasp.ivc.train.training_set`: --objects procedural objects and the nine
catalog ones, --views views each, contours of the pipeline's contour stage) with two label
sources: the tagged graspable parts of every row, and executed-grasp outcomes (a pinch from
above and one along the viewing ray at the patch's surface point, MuJoCo C; positive if one
holds) on --per-view rows of each view. Each label source x kernel is trained on the training
objects and scored on the held-out objects: against its own labels (precision, recall, F1,
AUC) and against the other source (`f1_vs_outcomes`, `auc_vs_tags`, ...). `tags` is trained
twice: on every row (`rows` = all) and on the rows that have outcome labels (`rows` =
outcome), so that the label sources are compared on the same rows.

Writes results/ivc/grasp_points.csv (columns below) and results/ivc/label_agreement.csv
(agreement of tags and outcomes per object family: share equal, Cohen's kappa, counts), each
with its .meta.json.

Then (`--scene-runs` > 0) the RFF model of each label source, and the models given by
`--models NAME=M.npz` (e.g. the shipped one), are run through the whole second paper on the
four IVC scenes: per scene and model the frame once (`ivc.pipeline.ivc_scene`), then the
plane search with RANSAC seeds 0..runs-1 and the grasps of the five best planes executed in
MuJoCo C. results/ivc/grasp_points_scenes.csv: scene, model, runs, grasps, held (share of
the grasps), r_g (share coded R_g), best_held (share of runs whose best plane's grasp is
held), planes (mean), seeds (local-maximum points of the probability map).

    python experiments/ivc_grasp_points.py [--objects 48 --views 16 --per-view 32]
        [--dataset /tmp/ds.npz --outcomes-file /tmp/ol.npz]   # reuse the built set
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ["labels", "rows", "kernel", "precision", "recall", "f1", "auc", "f1_vs_tags",
           "auc_vs_tags", "f1_vs_outcomes", "auc_vs_outcomes", "n_rows", "train_rows",
           "held_out_rows", "positives", "train_seconds"]
AGREE_COLUMNS = ["family", "objects", "n", "tags_pos", "outcomes_pos", "agree", "kappa",
                 "n_tt", "n_tf", "n_ft", "n_ff"]
SCENES = ("canister", "puncher", "tape", "magnifier_clutter")
SCENE_COLUMNS = ["scene", "model", "runs", "grasps", "held", "r_g", "best_held", "planes",
                 "seeds"]
SOURCES = (("tags", "all"), ("tags", "outcome"), ("outcomes", "outcome"), ("both", "outcome"),
           ("either", "outcome"))


def agreement_rows(ds, objs, tags, ol) -> list[dict]:
    """Tags vs outcomes on the outcome-labelled rows, per family and over all."""
    from mjxgrasp.ivc import labels as ivc_labels

    fam_of_obj = np.array([o.family for o in objs])
    fam = fam_of_obj[ds.object_of_row]
    rows = np.asarray(ol.labelled, bool)
    out = []
    for f in [*sorted(set(fam_of_obj)), "all"]:
        sel = rows & ((fam == f) if f != "all" else True)
        a = ivc_labels.agreement(tags[sel], ol.held[sel])
        n_obj = len(set(ds.object_of_row[sel])) if sel.any() else 0
        out.append(dict(family=f, objects=n_obj, n=a["n"],
                        tags_pos=round(float(tags[sel].mean()), 4) if a["n"] else "",
                        outcomes_pos=round(float(ol.held[sel].mean()), 4) if a["n"] else "",
                        agree=round(a["agree"], 4), kappa=round(a["kappa"], 4),
                        **{k: a[k] for k in ("n_tt", "n_tf", "n_ft", "n_ff")}))
    return out


def scene_rows(models: dict, scenes, runs: int) -> list[dict]:
    """The IVC scenes through the whole pipeline with each model (module docstring)."""
    from mjxgrasp import execute
    from mjxgrasp.ivc import grasps as grasps_mod
    from mjxgrasp.ivc import pipeline
    from mjxgrasp.ivc import planes as planes_mod
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import R_G, concat

    out = []
    for scene in scenes:
        runner = execute.make_runner(build_model(scene), "c")
        for name, model in models.items():
            try:
                res, _ = pipeline.ivc_scene(scene, model=model)
            except ValueError as e:  # e.g. no wireframe: a row of zeros, with the reason printed
                print(f"  {scene} / {name}: {e}")
                res = None
            params = pipeline.IvcParams()
            gs, ranks, n_planes = [], [], []
            for run in range(runs if res is not None else 0):
                pl = planes_mod.find_planes(res.wireframe.points, res.wireframe.contour,
                                            res.point_prob, res.is_local_max,
                                            np.random.default_rng(run), strategy=params.strategy,
                                            cfg=params.planes)
                g = grasps_mod.plane_grasps(pl, params.grasps)
                gs.append(g)
                ranks.append(np.arange(g.m))
                n_planes.append(pl.normal.shape[0])
            g = concat(gs) if gs else None
            o = execute.evaluate(runner, g) if g is not None and g.m else None
            m = 0 if o is None else g.m
            held = np.asarray(o.held, bool) if o is not None else np.zeros(0, bool)
            first = np.concatenate(ranks) == 0 if ranks else np.zeros(0, bool)
            out.append({
                "scene": scene, "model": name, "runs": runs, "grasps": m,
                "held": round(float(held.mean()), 4) if m else 0.0,
                "r_g": round(float(np.mean(np.asarray(o.code) == R_G)), 4) if m else 0.0,
                "best_held": round(float(held[first].sum()) / runs, 4) if m else 0.0,
                "planes": round(float(np.mean(n_planes)), 2) if n_planes else 0.0,
                "seeds": int(res.is_local_max.sum()) if res is not None else 0})
            r = out[-1]
            print(f"  {scene:>17} {name:>16}: held {r['held']:.2f} R_g {r['r_g']:.2f} best held "
                  f"{r['best_held']:.2f} ({r['grasps']} grasps, {r['planes']} planes, "
                  f"{r['seeds']} seeds)", flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects", type=int, default=48, help="procedural objects")
    ap.add_argument("--views", type=int, default=16, help="views per object")
    ap.add_argument("--per-view", type=int, default=32, help="rows of each view that get grasps")
    ap.add_argument("--kernels", nargs="+", default=["linear", "rff"], choices=["linear", "rff"])
    ap.add_argument("--max-train-rows", type=int, default=60000)
    ap.add_argument("--dataset", help="patch-set file to reuse / write")
    ap.add_argument("--outcomes-file", help="outcome-label file to reuse / write")
    ap.add_argument("--scene-runs", type=int, default=10,
                    help="RANSAC seeds per IVC scene and model (0: no scene runs)")
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--models", nargs="*", default=[], metavar="NAME=M.npz",
                    help="other grasp-point models to run on the scenes")
    ap.add_argument("--out", default=str(ROOT / "results" / "ivc" / "grasp_points.csv"))
    args = ap.parse_args(argv)
    extra = {}
    for item in args.models:
        name, sep, path = item.partition("=")
        if not sep or not name or not Path(path).is_file():
            ap.error(f"--models wants NAME=M.npz of an existing file, got {item!r}")
        extra[name] = path

    import jax

    from mjxgrasp.commands._common import say
    from mjxgrasp.commands.ivc_train import recipe
    from mjxgrasp.ivc import families
    from mjxgrasp.ivc import labels as ivc_labels
    from mjxgrasp.ivc import train as ivc_training

    ocfg = ivc_labels.OutcomeConfig(per_view=args.per_view)
    ds, ol, seconds = ivc_training.training_set(args.seed, n_procedural=args.objects,
                                     views_per_object=args.views, outcomes=ocfg,
                                     dataset_path=args.dataset, outcomes_path=args.outcomes_file,
                                     log=say)
    objs = families.training_objects(args.seed, args.objects)
    tags = ivc_labels.tag_labels(ds)
    agree = agreement_rows(ds, objs, tags, ol)
    for r in agree:
        print(f"  {r['family']:>13}: n {r['n']:6d} tags+ {r['tags_pos']} outcomes+ "
              f"{r['outcomes_pos']} agree {r['agree']:.3f} kappa {r['kappa']:.3f}")
    lab_tags, _ = ivc_labels.combine_labels("tags", tags, ol)
    lab_out, out_rows = ivc_labels.combine_labels("outcomes", tags, ol)
    table, rff_models = [], {}
    for source, which in SOURCES:
        labels, _ = ivc_labels.combine_labels(source, tags, ol)
        rows = np.ones(len(labels), bool) if which == "all" else out_rows
        for kernel in args.kernels:
            model, rep = ivc_training.train(ds, svm=recipe(kernel, None, None, None, 300),
                                 key=jax.random.key(args.seed), labels=labels, rows=rows,
                                 max_train_rows=args.max_train_rows)
            if kernel == "rff":
                rff_models[f"{source}" + ("" if which == "outcome" else "_all")] = model
            vs_t = ivc_training.held_out_scores(model, ds, lab_tags, out_rows)
            vs_o = ivc_training.held_out_scores(model, ds, lab_out, out_rows)
            h = rep["held_out"]
            table.append({
                "labels": source, "rows": which, "kernel": kernel,
                "precision": round(h["precision"], 4), "recall": round(h["recall"], 4),
                "f1": round(h["f1"], 4), "auc": round(h["auc"], 4),
                "f1_vs_tags": round(vs_t["f1"], 4), "auc_vs_tags": round(vs_t["auc"], 4),
                "f1_vs_outcomes": round(vs_o["f1"], 4), "auc_vs_outcomes": round(vs_o["auc"], 4),
                "n_rows": rep["rows"], "train_rows": rep["train_rows"], "held_out_rows": h["n"],
                "positives": round(float(labels[rows].mean()), 4),
                "train_seconds": round(rep["train_seconds"], 1)})
            t = table[-1]
            print(f"{source:>8} {which:>7} {kernel:>6}: P {t['precision']:.3f} R {t['recall']:.3f} "
                  f"F1 {t['f1']:.3f} AUC {t['auc']:.3f} | vs tags F1 {t['f1_vs_tags']:.3f} AUC "
                  f"{t['auc_vs_tags']:.3f} | vs outcomes F1 {t['f1_vs_outcomes']:.3f} AUC "
                  f"{t['auc_vs_outcomes']:.3f} | {t['n_rows']} rows, {t['positives']:.3f} pos, "
                  f"{t['train_seconds']:.0f} s", flush=True)
    out = write_csv(args.out, table, COLUMNS)
    config = {"seed": args.seed, "objects": args.objects, "views": args.views,
              "per_view": args.per_view, "kernels": args.kernels,
              "max_train_rows": args.max_train_rows, "outcome_config": {
                  **{k: getattr(ocfg, k) for k in ("opening", "depth", "per_view", "settle_s",
                                                    "settle_tol")},
                  "approaches": list(ocfg.approaches)},
              "seconds": seconds, "views_unsettled": int(np.sum(ol.settle_motion > ocfg.settle_tol)),
              "svm": {"linear": "make_linear_svm(C=0.1)", "rff": "make_rff_svm(C=1, 1024, 0.5 / F)"}}
    write_meta(out, config)
    agree_out = write_csv(Path(args.out).with_name("label_agreement.csv"), agree, AGREE_COLUMNS)
    write_meta(agree_out, config)
    print(f"wrote {out}, {agree_out}")
    if args.scene_runs > 0:
        from mjxgrasp.ivc import svm

        models = {**{k: svm.load_grasp_model(v) for k, v in extra.items()}, **rff_models}
        scenes = scene_rows(models, args.scenes, args.scene_runs)
        scene_out = write_csv(Path(args.out).with_name("grasp_points_scenes.csv"), scenes,
                              SCENE_COLUMNS)
        write_meta(scene_out, {**config, "scene_runs": args.scene_runs, "scenes": args.scenes,
                               "models": {**extra, **{k: "rff, trained here" for k in rff_models}}})
        print(f"wrote {scene_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
