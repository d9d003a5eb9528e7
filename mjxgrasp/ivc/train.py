"""Training and scoring the grasp-point SVM on the patch set, and the shipped model.

`training_set(seed, ...)` builds (or reuses) the patch set of `ivc.render_views` and its
outcome labels (`ivc.labels`); `train` fits an SVM (`ivc.svm`) on the training objects' rows
and scores it on the held-out objects' rows; `fit_grasp_model` does so for a label source;
`make_default_model()` writes the shipped `mjxgrasp/ivc/data/grasp_svm.npz` (`mjxgrasp
ivc-train` wires them together).

Choices where the paper is silent:
- Metrics: precision / recall / F1 of the margin sign (and the ROC AUC of the probability)
  on the held-out objects' rows.
- The shipped model (`make_default_model`, or `mjxgrasp ivc-train --force`, which rebuilds it
  bit for bit): seed 0, the 10 catalog kinds and 48 procedural objects (9 families, tins
  among them; a third printed, `ivc.families`), 16 views each with the pipeline's image
  noise, tag labels, `default_svm()` (RFF) on at most 60 000 training rows; its training
  report is in the file's metadata (`load_default_model().meta`). Held-out AUC 0.65 (F1
  0.56) on the held-out objects, which now include printed ones; the previous file (no
  textures, no noise, no tins: commit 2b5bbce) had 0.73 on held-out objects without prints.
  How the textured set was chosen, on the canister (results/ivc/grasp_points_parts.csv):
  printed variants of the eight old families alone left the canister as it was (AUC of its
  lid against its body 0.19 in its own views, 0.10 on its scene's wireframe); adding tins
  gave 0.56 / 0.40; 72 procedural objects, all training rows, or the canister's own texture
  on half the prints did not do better on the canister (0.46-0.56 / 0.28-0.42). The design
  with tins, 48 objects and the house recipe was kept. So the canister's lid is now scored
  above its body in views of the object alone, and about level with it (still slightly
  below) in its scene.
  Why tags and not outcomes (results/ivc/grasp_points*.csv, measured with the previous
  set): the outcome-trained RFF predicts its own labels far better (held-out AUC 0.93
  against 0.73 for the tag model on tags) but those labels describe 4 cm pinches, while the
  pipeline executes EGA5 plane grasps and seeds its plane search at probabilities >= 0.5:
  with the outcome models no top-5 plane grasp of the four IVC scenes was held over 10
  RANSAC seeds, and the magnifier got no seed at all, where the tag model holds 52 % of the
  canister's and 20 % of the tape's. Tag OR outcome ('either') sits between them.
"""

from __future__ import annotations

import dataclasses
import pathlib
import time
from collections.abc import Callable

import jax
import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.ivc import shape_context as scm
from mjxgrasp.ivc import svm as svmm
from mjxgrasp.ivc.families import training_objects
from mjxgrasp.ivc.labels import (
    OutcomeConfig,
    OutcomeLabels,
    agreement,
    combine_labels,
    load_outcomes,
    outcome_labels,
    save_outcomes,
    tag_labels,
)
from mjxgrasp.ivc.render_views import (
    PatchDataset,
    build_dataset,
    load_dataset,
    save_dataset,
)

SHIPPED_LABELS = "tags"  # label source of the shipped model (module docstring: why)
SHIPPED_PER_VIEW = 32  # outcome-labelled rows per view of the shipped set


def scores(pred, labels, prob=None) -> dict:
    """Precision, recall, F1, accuracy, counts (and ROC AUC of `prob` if given) of bool
    predictions against bool labels."""
    pred, labels = np.asarray(pred, bool), np.asarray(labels, bool)
    tp = int(np.sum(pred & labels))
    fp = int(np.sum(pred & ~labels))
    fn = int(np.sum(~pred & labels))
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    out = {"precision": precision, "recall": recall, "f1": f1,
           "accuracy": float(np.mean(pred == labels)) if len(labels) else 0.0,
           "n": len(labels), "positives": float(np.mean(labels)) if len(labels) else 0.0}
    if prob is not None:
        out["auc"] = roc_auc(prob, labels)
    return out


def roc_auc(prob, labels) -> float:
    """Area under the ROC curve (Mann-Whitney U with tied ranks averaged); nan if one class."""
    import scipy.stats

    labels = np.asarray(labels, bool)
    n1 = int(labels.sum())
    n0 = len(labels) - n1
    if n1 == 0 or n0 == 0:
        return float("nan")
    r = scipy.stats.rankdata(np.asarray(prob, np.float64))
    return float((r[labels].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def default_svm() -> svmm.SVM:
    """The recipe of the shipped model: RBF by 1024 random Fourier features, gamma 0.5 / F
    (F = 180), C = 1 (best held-out AUC of the few settings tried; see the report)."""
    return svmm.make_rff_svm(C=1.0, n_components=1024, gamma=0.5 / scm.DEFAULT_CONFIG.n_features)


def _check_rows(ds: PatchDataset, labels, rows) -> tuple[np.ndarray, np.ndarray]:
    m = len(ds.view)
    labels = tag_labels(ds) if labels is None else np.asarray(labels)
    if labels.shape != (m,) or not np.all((labels == 0) | (labels == 1)):
        raise ValueError(f"labels must be ({m},) bool, got shape {labels.shape}")
    rows = np.ones(m, bool) if rows is None else np.asarray(rows)
    if rows.shape != (m,) or rows.dtype != bool:
        raise ValueError(f"rows must be a ({m},) bool mask, got {rows.dtype} {rows.shape}")
    return labels.astype(bool), rows


def held_out_scores(model: svmm.GraspPointModel, ds: PatchDataset, labels=None,
                    rows=None) -> dict:
    """`scores` (with AUC) of `model` on the held-out objects' rows (those of `rows`, default
    all) against `labels` (default `tag_labels(ds)`): e.g. a model trained on one label
    source scored against another."""
    labels, rows = _check_rows(ds, labels, rows)
    sel = ds.held_out_rows & rows
    x = np.asarray(ds.features)[sel]
    return scores(np.asarray(svmm.predict(model.svm, x)), labels[sel],
                  np.asarray(svmm.predict_proba(model.svm, x)))


def train(ds: PatchDataset, *, svm: svmm.SVM | None = None, key=None, labels=None, rows=None,
          max_train_rows: int = 60000) -> tuple[svmm.GraspPointModel, dict]:
    """Fit a grasp-point SVM on the training objects' rows and score it on the held-out ones.

    Args:
      ds: the patch dataset.
      svm: the recipe (default `svm.make_linear_svm(C=0.1)`; the shipped model uses
        `default_svm()`).
      key: jax.random key (default key 0): row subsampling, calibration split, RFF draws.
      labels: (M,) bool per-patch labels (default `tag_labels(ds)`): any label source.
      rows: (M,) bool, the rows whose labels are known (default all, e.g.
        `OutcomeLabels.labelled`): training and scores use only these.
      max_train_rows: training rows are subsampled to at most this many.

    Returns:
      (model, report): report has 'train' and 'held_out' scores (see `scores`), per-object
      held-out F1 'per_object', 'train_seconds' and the sizes.
    """
    svm = svm if svm is not None else svmm.make_linear_svm(C=0.1)
    key = key if key is not None else jax.random.key(0)
    labels, known = _check_rows(ds, labels, rows)
    held = ds.held_out_rows & known
    train_rows = np.flatnonzero(~ds.held_out_rows & known)
    if len(train_rows) == 0 or not held.any():
        raise ValueError("need rows of both training and held-out objects")
    key_sub, key_fit = jax.random.split(key)
    if len(train_rows) > max_train_rows:
        pick = np.asarray(jax.random.choice(key_sub, len(train_rows), (max_train_rows,), replace=False))
        train_rows = np.sort(train_rows[pick])
    x = np.asarray(ds.features)
    groups = ds.object_of_row
    t0 = time.perf_counter()
    fitted = svm.fit(key_fit, x[train_rows], labels[train_rows], groups=groups[train_rows])
    jax.block_until_ready(fitted.w)
    seconds = time.perf_counter() - t0
    model = svmm.GraspPointModel(fitted, ds.config)
    prob = np.asarray(svmm.predict_proba(fitted, x))
    pred = np.asarray(svmm.predict(fitted, x))
    per_object = {}
    for oi, name in enumerate(ds.objects):
        if ds.held_out[oi]:
            sel = (groups == oi) & known
            per_object[name] = scores(pred[sel], labels[sel])["f1"]
    report = {"train": scores(pred[train_rows], labels[train_rows], prob[train_rows]),
              "held_out": scores(pred[held], labels[held], prob[held]), "per_object": per_object,
              "train_seconds": seconds, "rows": int(known.sum()), "train_rows": len(train_rows),
              "views": len(ds.views.object_index), "objects": len(ds.objects),
              "svm": fitted.config.to_dict()}
    model = dataclasses.replace(model, meta={"report": report})
    return model, report


def training_set(seed: int = 0, *, n_procedural: int = 48, views_per_object: int = 16,
                 outcomes: OutcomeConfig | None = None, dataset_path=None, outcomes_path=None,
                 nthread: int | None = None, log: Callable[[str], None] | None = None
                 ) -> tuple[PatchDataset, OutcomeLabels | None, dict]:
    """The patch set of `build_dataset(seed, ...)` and, with `outcomes`, its outcome labels.

    `dataset_path` / `outcomes_path`: files to reuse if they exist (checked against the
    arguments: a file made with others is a ValueError) and to write otherwise.

    Returns:
      (dataset, outcome labels or None, seconds {'dataset', 'outcomes'}: 0 when reused).
    """
    say = log or (lambda _m: None)
    from mjxgrasp.ivc.families import FAMILY_NAMES, TEXTURED_SHARE
    from mjxgrasp.vision.extract import SEED_NOISE

    want = (("seed", int(seed)), ("n_procedural", int(n_procedural)),
            ("views_per_object", int(views_per_object)),
            ("textured", round(TEXTURED_SHARE, 6)), ("noise", float(SEED_NOISE)),
            ("families", ",".join(FAMILY_NAMES)))
    seconds = {"dataset": 0.0, "outcomes": 0.0}
    if dataset_path is not None and pathlib.Path(dataset_path).exists():
        ds = load_dataset(dataset_path)
        if ds.source != want:
            raise InputError(f"{dataset_path}: a dataset of {dict(ds.source) or 'other objects'}, "
                             f"not of {dict(want)}; remove it or choose another file")
        say(f"read {dataset_path}: {len(ds.view)} rows")
    else:
        t0 = time.perf_counter()
        ds = build_dataset(seed, n_procedural=n_procedural, views_per_object=views_per_object,
                           log=log)
        seconds["dataset"] = time.perf_counter() - t0
        say(f"dataset: {len(ds.view)} rows of {len(ds.views.object_index)} views, "
            f"{seconds['dataset']:.0f} s")
        if dataset_path is not None:
            save_dataset(dataset_path, ds)
    if outcomes is None:
        return ds, None, seconds
    if outcomes_path is not None and pathlib.Path(outcomes_path).exists():
        ol = load_outcomes(outcomes_path, ds, outcomes, seed)
        say(f"read {outcomes_path}: {int(ol.labelled.sum())} labelled rows")
    else:
        t0 = time.perf_counter()
        ol = outcome_labels(ds, training_objects(seed, n_procedural), seed=seed, config=outcomes,
                            nthread=nthread, log=log)
        seconds["outcomes"] = time.perf_counter() - t0
        say(f"outcomes: {int(ol.labelled.sum())} labelled rows, {seconds['outcomes']:.0f} s")
        if outcomes_path is not None:
            save_outcomes(outcomes_path, ol, ds, outcomes, seed)
    return ds, ol, seconds


def fit_grasp_model(ds: PatchDataset, outcomes: OutcomeLabels | None = None,
                    source: str = "tags", *, svm: svmm.SVM | None = None, seed: int = 0,
                    max_train_rows: int = 60000, outcome_config: OutcomeConfig | None = None
                    ) -> tuple[svmm.GraspPointModel, dict]:
    """`train` on a label source (`combine_labels`) with key `seed`; with outcome labels the
    model is also scored against the other source on the same rows, and the agreement of the
    two sources is reported. The model's metadata records all of it.

    Returns:
      (model, report): `train`'s report plus 'held_out_vs' {source: held-out scores} (the
      training source first) and, with outcomes, 'agreement_tags_outcomes'.
    """
    tags = tag_labels(ds)
    labels, rows = combine_labels(source, tags, outcomes)
    model, report = train(ds, svm=svm or default_svm(), key=jax.random.key(seed), labels=labels,
                          rows=rows, max_train_rows=max_train_rows)
    scored = {source: report["held_out"]}
    if outcomes is not None:
        for other in ("tags", "outcomes"):
            if other != source:
                scored[other] = held_out_scores(model, ds, combine_labels(other, tags, outcomes)[0],
                                                rows)
        report["agreement_tags_outcomes"] = agreement(tags[rows], np.asarray(outcomes.held)[rows])
    report["held_out_vs"] = scored
    ocfg = None
    if outcome_config is not None:
        ocfg = {**dataclasses.asdict(outcome_config), "approaches": list(outcome_config.approaches)}
    meta = {"report": report, "labels": source,
            "dataset": {**dict(ds.source), "positives": float(labels[rows].mean())},
            "outcomes": ocfg}
    return dataclasses.replace(model, meta=meta), report


def make_default_model(path=svmm.DEFAULT_MODEL_PATH, *, seed: int = 0, n_procedural: int = 48,
                       views_per_object: int = 16, labels: str = SHIPPED_LABELS,
                       outcomes: OutcomeConfig | None = None, svm: svmm.SVM | None = None,
                       dataset_path=None, outcomes_path=None, max_train_rows: int = 60000,
                       log: Callable[[str], None] | None = None) -> tuple[svmm.GraspPointModel, dict]:
    """Build (or reuse, see `training_set`) the database, label it with `labels` (outcomes of
    `outcomes`, default `OutcomeConfig(per_view=SHIPPED_PER_VIEW)`), train `svm` (default
    `default_svm()`) with key `seed` (`fit_grasp_model`) and write the model to `path` (the
    shipped model by default; `mjxgrasp ivc-train --force` does the same).

    Returns:
      (model, report) as `fit_grasp_model`.
    """
    ocfg = None if labels == "tags" else (outcomes or OutcomeConfig(per_view=SHIPPED_PER_VIEW))
    ds, ol, _ = training_set(seed, n_procedural=n_procedural, views_per_object=views_per_object,
                             outcomes=ocfg, dataset_path=dataset_path,
                             outcomes_path=outcomes_path, log=log)
    model, report = fit_grasp_model(ds, ol, labels, svm=svm, seed=seed,
                                    max_train_rows=max_train_rows, outcome_config=ocfg)
    svmm.save_grasp_model(path, model)
    return model, report


def recipe(kernel: str, C: float | None, components: int | None, gamma: float | None,
           steps: int = 300):
    """The SVM of `mjxgrasp ivc-train`'s flags (`mjxgrasp.ivc.svm`); None: the defaults (linear C 0.1;
    rff C 1, 1024 components, gamma 0.5 / F: `dataset.default_svm`)."""
    from mjxgrasp.ivc import shape_context as scm
    from mjxgrasp.ivc import svm

    if kernel == "linear":
        return svm.make_linear_svm(C=0.1 if C is None else C, steps=steps)
    return svm.make_rff_svm(C=1.0 if C is None else C, n_components=components or 1024, steps=steps,
                            gamma=gamma if gamma is not None else 0.5 / scm.DEFAULT_CONFIG.n_features)
