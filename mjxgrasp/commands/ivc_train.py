"""`mjxgrasp ivc-train`: build the grasp-point database, label it, train the SVM, write the model.

Examples:
  mjxgrasp ivc-train --out M.npz                                   # tags, RFF, the shipped recipe
  mjxgrasp ivc-train --labels outcomes --out M.npz                 # labels from executed grasps
  mjxgrasp ivc-train --objects 8 --views 4 --kernel linear --out M.npz   # a quick small one
  mjxgrasp ivc-train --force                                       # retrain the shipped model

The database is `mjxgrasp.ivc.render_views.build_dataset(--seed, n_procedural=--objects,
views_per_object=--views)`: the catalog objects and --objects procedural ones, rendered,
cut into shape-context patches of the contour stage's contours. Labels (`--labels`): `tags`
(the tagged graspable parts), `outcomes` (a patch is positive when a pinch at it, executed in
MuJoCo C, holds the object; --per-view patches of each view get grasps), `both` (tag AND
outcome) or `either` (tag OR outcome). The SVM (`--kernel`, `--C`, ...) trains on the
training objects and is scored on the held-out ones (never seen); the scores go to stdout,
one line per label source scored against (the training labels first), as CSV.

`--out` defaults to the shipped model `mjxgrasp/ivc/data/grasp_svm.npz`; an existing file is
never overwritten without --force. `--dataset` / `--outcomes-file` keep the built set and the
outcome labels in files, reused by a rerun with the same --seed/--objects/--views (and
--per-view for the outcomes).
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

HELP = "build the grasp-point database (tags or executed-grasp labels), train the SVM, write the model"
LABELS = ("tags", "outcomes", "both", "either")
KERNELS = ("linear", "rff")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the objects, poses, cameras, grasp subsets and training (default 0)")
    p.add_argument("--objects", type=int, default=48,
                   help="procedural objects besides the catalog ones (default 48)")
    p.add_argument("--views", type=int, default=16, help="views per object (default 16)")
    p.add_argument("--labels", choices=LABELS, default="tags",
                   help="label source: tags, outcomes (executed grasps), both (AND), either (OR)")
    p.add_argument("--per-view", type=int, default=32,  # dataset.SHIPPED_PER_VIEW
                   help="outcome labels: patches of each view that get a grasp (0 = all; default 32)")
    p.add_argument("--kernel", choices=KERNELS, default="rff",
                   help="linear, or rff (RBF by random Fourier features; default)")
    p.add_argument("--C", type=float, default=None,
                   help="SVM C (default 0.1 for linear, 1 for rff: the house recipes)")
    p.add_argument("--components", type=int, default=None,
                   help="rff: random Fourier features (default 1024)")
    p.add_argument("--gamma", type=float, default=None,
                   help="rff: RBF width on standardised features (default 0.5 / F)")
    p.add_argument("--steps", type=int, default=300, help="L-BFGS iterations (default 300)")
    p.add_argument("--max-train-rows", type=int, default=60000,
                   help="training rows are subsampled to at most this many (default 60000)")
    p.add_argument("--dataset", metavar="D.npz", help="keep the built patch set here (reused if it exists)")
    p.add_argument("--outcomes-file", metavar="O.npz",
                   help="keep the outcome labels here (reused if it exists)")
    p.add_argument("--nthread", type=int, default=None, help="MuJoCo C threads (default: all cores)")
    p.add_argument("--out", metavar="M.npz", default=None,
                   help="model file (default: the shipped mjxgrasp/ivc/data/grasp_svm.npz)")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out")


def _check(args) -> None:
    import math
    import os

    from mjxgrasp.commands._common import at_least, output_file

    at_least("--seed", args.seed, 0)
    at_least("--objects", args.objects, 0)
    at_least("--views", args.views, 1)
    at_least("--per-view", args.per_view, 0)
    at_least("--steps", args.steps, 1)
    at_least("--max-train-rows", args.max_train_rows, 2)
    at_least("--nthread", args.nthread, 1)
    if args.C is not None and not (math.isfinite(args.C) and args.C > 0):
        raise InputError(f"--C must be a finite number > 0, got {args.C}")
    if args.kernel == "linear" and (args.components is not None or args.gamma is not None):
        raise InputError("--components and --gamma are for --kernel rff")
    at_least("--components", args.components, 1)
    if args.gamma is not None and not (math.isfinite(args.gamma) and args.gamma > 0):
        raise InputError(f"--gamma must be a finite number > 0, got {args.gamma}")
    if args.labels == "tags" and args.outcomes_file:
        raise InputError("--outcomes-file is for --labels outcomes, both or either")
    output_file("--out", args.out, (".npz",))
    if os.path.exists(args.out) and not args.force:
        raise InputError(f"--out {args.out!r} exists; pass --force to overwrite it")
    for flag, path in (("--dataset", args.dataset), ("--outcomes-file", args.outcomes_file)):
        if path is not None:
            output_file(flag, path, (".npz",))
            if os.path.abspath(path) == os.path.abspath(args.out):
                raise InputError(f"{flag} and --out name the same file {path!r}")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.ivc import svm

    if args.out is None:
        args.out = str(svm.DEFAULT_MODEL_PATH)
    _check(args)

    import dataclasses
    import sys

    from mjxgrasp.commands._common import say
    from mjxgrasp.ivc import labels as L
    from mjxgrasp.ivc import train as T
    from mjxgrasp.ivc.train import recipe
    from mjxgrasp.results import atomic_output
    from mjxgrasp.scene.objects import CATALOG

    need = args.labels != "tags"
    ocfg = L.OutcomeConfig(per_view=args.per_view) if need else None
    say(f"building the grasp-point database (seed {args.seed}, {len(CATALOG) + args.objects} objects, "
        f"{args.views} views each) ...")
    ds, ol, seconds = T.training_set(args.seed, n_procedural=args.objects,
                                     views_per_object=args.views, outcomes=ocfg,
                                     dataset_path=args.dataset, outcomes_path=args.outcomes_file,
                                     nthread=args.nthread, log=say)
    say(f"training a {args.kernel} SVM on {args.labels} labels ...")
    model, report = T.fit_grasp_model(
        ds, ol, args.labels, svm=recipe(args.kernel, args.C, args.components, args.gamma,
                                        args.steps),
        seed=args.seed, max_train_rows=args.max_train_rows, outcome_config=ocfg)
    scored = report["held_out_vs"]
    model = dataclasses.replace(model, meta={**model.meta, "build_seconds": seconds})
    with atomic_output(args.out) as tmp:
        svm.save_grasp_model(tmp, model)
    w = sys.stdout
    w.write("scored_against,precision,recall,f1,auc,rows,positives\n")
    for name, s in scored.items():
        w.write(f"{name},{s['precision']:.4f},{s['recall']:.4f},{s['f1']:.4f},{s['auc']:.4f},"
                f"{s['n']},{s['positives']:.4f}\n")
    w.flush()
    say(f"wrote {args.out} ({args.kernel}, {args.labels} labels, {report['train_rows']} training "
        f"rows, {report['train_seconds']:.0f} s training; held-out F1 "
        f"{report['held_out']['f1']:.3f}, AUC {report['held_out']['auc']:.3f})")
    return 0
