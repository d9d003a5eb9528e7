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
four IVC scenes: per scene, model and run 0..runs-1 the whole pipeline on a frame with that
run's image noise and RANSAC seed (`pipelines.ivc.ivc_scene(run_seed=run)`, the attention's
fixation), and the grasps of the five best reachable planes executed in MuJoCo C.
results/ivc/grasp_points_scenes.csv: scene, model, runs, grasps, held (share of the grasps),
r_g (share coded R_g), best_held (share of runs whose best plane's grasp is held), planes
(mean), seeds (local-maximum points of the probability map, mean over runs).

Labelled parts (results/ivc/grasp_points_parts.csv): does a model score the tagged graspable
parts of the four IVC test objects above their other parts? Per model (the shipped one, those
of --models and, in a full run, the RFF model of each label source) and object, two sources:
`views`, 16 fresh views of the object alone (`render_views.build_dataset(--seed + 1000)`,
noise as in training), every patch row with its tag label; `scene`, the object's IVC scene
through the whole pipeline (fixated at the object's innermost pixel in the rendered
segmentation: which object is evaluated is fixed here, not left to the attention), every
wireframe point labelled by the tag of the object pixel nearest the camera within 3 px
(points with none are left out). Columns: model, object, source, n_tagged, n_untagged,
prob_tagged, prob_untagged (mean grasp-point probability; empty without such points), auc
(ROC AUC of the probability against the tag labels: > 0.5 when the tagged parts score higher;
empty where one of the two is missing). Written with the scene runs
(`--scene-runs` > 0); `--parts-only` writes only this file (no training).

    python experiments/ivc_grasp_points.py [--objects 48 --views 16 --per-view 32]
        [--dataset /tmp/ds.npz --outcomes-file /tmp/ol.npz]   # reuse the built set
    python experiments/ivc_grasp_points.py --parts-only --models old=old.npz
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
PARTS_COLUMNS = ["model", "object", "source", "n_tagged", "n_untagged", "prob_tagged",
                 "prob_untagged", "auc"]
PART_SCENES = (("puncher", "puncher"), ("tape", "tape"), ("canister", "canister"),
               ("magnifier_clutter", "magnifier"))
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


def _part_row(name, obj, source, prob, tagged) -> dict:
    from mjxgrasp.ivc.train import roc_auc

    prob, tagged = np.asarray(prob, np.float64), np.asarray(tagged, bool)
    return dict(model=name, object=obj, source=source, n_tagged=int(tagged.sum()),
                n_untagged=int((~tagged).sum()),
                prob_tagged=round(float(prob[tagged].mean()), 4) if tagged.any() else "",
                prob_untagged=round(float(prob[~tagged].mean()), 4) if (~tagged).any() else "",
                # AUC is undefined without both classes (the magnifier's scene points are
                # all tagged): left empty, as the missing mean is
                auc=round(roc_auc(prob, tagged), 4) if tagged.any() and (~tagged).any() else "")


def scene_tags(scene: str, kind: str):
    """Ground truth of a rendered IVC scene's left image: (rendered, tagged (H, W) bool,
    object (H, W) bool, depth (H, W)) for the object `kind` (`families` tags)."""
    import types

    import mujoco

    from mjxgrasp.ivc import families, render_views
    from mjxgrasp.vision.render import render_scene

    rendered = render_scene(scene)
    frame, rig, model, data = rendered
    h, w = frame.depth_left.shape
    with mujoco.Renderer(model, h, w) as r:
        r.update_scene(data, camera="left")
        r.enable_segmentation_rendering()
        seg = r.render().copy()
    gid = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1).astype(np.int32)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"obj_{kind}")
    tags = families._CATALOG_TAGS[kind][0]
    prefix = f"obj_{kind}/"
    part = [model.geom(g).name[len(prefix):] if model.geom(g).name.startswith(prefix) else None
            for g in range(model.ngeom)]

    def world_points(depth, rows, cols):
        xy = np.stack([cols, rows], 1).astype(np.float64)
        return rig.left_to_world(rig.backproject(xy, depth[rows, cols].astype(np.float64)))

    view = types.SimpleNamespace(
        model=model, data=data, body=body, obj=types.SimpleNamespace(tags=tags),
        on_object=np.asarray(model.geom_bodyid) == body, world_points=world_points,
        tag_geoms=np.array([[q is not None and q.startswith(t.part) for q in part] for t in tags],
                           bool).reshape(len(tags), model.ngeom))
    obj_mask, tagged = render_views.graspable_mask(view, gid, frame.depth_left)
    return rendered, tagged, obj_mask, frame.depth_left


def part_rows(models: dict, seed: int, pairs=PART_SCENES, views: int = 16) -> list[dict]:
    """The labelled parts of the IVC objects under each model (module docstring); `pairs`:
    (scene, object) of each object."""
    from mjxgrasp.ivc import attention, families, render_views, svm
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.ivc import labels as ivc_labels

    objs = {o.name: o for o in families.training_objects(seed, 0)}
    ds = render_views.build_dataset(seed + 1000, views_per_object=views,
                                    objects_list=[objs[k] for _, k in pairs])
    tags = ivc_labels.tag_labels(ds)
    out = []
    for name, model in models.items():
        prob = np.asarray(svm.predict_proba(model.svm, np.asarray(ds.features)))
        for oi, obj in enumerate(ds.objects):
            sel = ds.object_of_row == oi
            out.append(_part_row(name, obj, "views", prob[sel], tags[sel]))
    for scene, kind in pairs:
        rendered, tagged, obj_mask, depth = scene_tags(scene, kind)
        fix = attention.innermost_pixel(obj_mask)
        for name, model in models.items():
            res, _ = pipeline.ivc_scene(scene, model=model, fixation=fix, rendered=rendered)
            xy = np.round(res.wireframe.xy).astype(np.int64)
            h, w = obj_mask.shape
            lab = np.full(len(xy), -1)
            for i, (x, y) in enumerate(xy):
                y0, y1, x0, x1 = max(y - 3, 0), min(y + 4, h), max(x - 3, 0), min(x + 4, w)
                yy, xx = np.mgrid[y0:y1, x0:x1]
                near = ((yy - y) ** 2 + (xx - x) ** 2 <= 9) & obj_mask[y0:y1, x0:x1]
                if near.any():
                    k = np.argmin(np.where(near, depth[y0:y1, x0:x1], np.inf))
                    lab[i] = tagged[y0:y1, x0:x1].ravel()[k]
            ok = lab >= 0
            out.append(_part_row(name, kind, "scene", res.point_prob[ok], lab[ok] == 1))
    for r in out:
        print(f"  {r['model']:>14} {r['object']:>10} {r['source']:>6}: tagged {r['prob_tagged']} "
              f"(n {r['n_tagged']}) untagged {r['prob_untagged']} (n {r['n_untagged']}) AUC "
              f"{r['auc']}", flush=True)
    return out


def scene_rows(models: dict, scenes, runs: int) -> list[dict]:
    """The IVC scenes through the whole pipeline with each model (module docstring)."""
    from mjxgrasp import execute
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import R_G, concat
    from mjxgrasp.vision.render import render_scene

    out = []
    for scene in scenes:
        runner = execute.make_runner(build_model(scene), "c")
        rendered = render_scene(scene)
        for name, model in models.items():
            gs, ranks, n_planes, seeds = [], [], [], []
            for run in range(runs):
                try:
                    res, _ = pipeline.ivc_scene(scene, model=model, run_seed=run,
                                                rendered=rendered)
                except ValueError as e:  # e.g. no wireframe: this run gives no grasp
                    print(f"  {scene} / {name} run {run}: {e}")
                    n_planes.append(0)
                    seeds.append(0)
                    continue
                gs.append(res.grasps)
                ranks.append(np.arange(res.grasps.m))
                n_planes.append(res.planes.q)
                seeds.append(int(res.is_local_max.sum()))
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
                "seeds": round(float(np.mean(seeds)), 1) if seeds else 0})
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
    ap.add_argument("--parts-only", action="store_true",
                    help="only the labelled parts of the shipped model and --models")
    ap.add_argument("--out", default=str(ROOT / "results" / "ivc" / "grasp_points.csv"))
    args = ap.parse_args(argv)
    extra = {}
    for item in args.models:
        name, sep, path = item.partition("=")
        if not sep or not name or not Path(path).is_file():
            ap.error(f"--models wants NAME=M.npz of an existing file, got {item!r}")
        extra[name] = path

    from mjxgrasp.ivc import svm

    parts_out = Path(args.out).with_name("grasp_points_parts.csv")
    if args.parts_only:
        models = {"shipped": svm.load_default_model(),
                  **{k: svm.load_grasp_model(v) for k, v in extra.items()}}
        out = write_csv(parts_out, part_rows(models, args.seed), PARTS_COLUMNS)
        write_meta(out, {"seed": args.seed, "models": {"shipped": str(svm.DEFAULT_MODEL_PATH),
                                                       **extra}})
        print(f"wrote {out}")
        return 0

    import jax

    from mjxgrasp.ivc import families
    from mjxgrasp.ivc import labels as ivc_labels
    from mjxgrasp.ivc import train as ivc_training
    from mjxgrasp.ivc.train import recipe
    from mjxgrasp.log import say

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
        models = {"shipped": svm.load_default_model(),
                  **{k: svm.load_grasp_model(v) for k, v in extra.items()}, **rff_models}
        parts = write_csv(parts_out, part_rows(models, args.seed), PARTS_COLUMNS)
        write_meta(parts, {**config, "models": {"shipped": str(svm.DEFAULT_MODEL_PATH), **extra,
                                                **{k: "rff, trained here" for k in rff_models}}})
        print(f"wrote {parts}")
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
