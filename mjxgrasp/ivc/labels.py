"""Labels of the patch set: tagged graspable parts, and the outcomes of grasps executed at them.

Two label sources for the rows of an `ivc.render_views.PatchDataset` (ground truth from the
simulator is allowed here: these are training labels): `tag_labels` from the tagged parts
of `ivc.families`, `outcome_labels` from pinches executed in MuJoCo C; `combine_labels` joins
them, `agreement` compares them, `save_outcomes` / `load_outcomes` keep the outcome labels.

Choices where the paper is silent:
- Tag label per patch: `graspable_fraction` = tagged pixels / object pixels in the 10 x 10 px
  patch; `tag_labels` calls a patch positive when it is >= 0.5 with at least 10 object
  pixels. Only patches that hold contour samples are rows of the set. The label source is
  pluggable: `train` takes any (M,) bool array and a mask of the rows that have one.
- Outcome label per patch (`outcome_labels`, ground truth allowed): "a simple pinch at the
  point seen in this patch holds the object". Per row two grasps, ERG's EGA1 (pinch: start
  4 cm open, close; its codes, so a pinch halted wider than 2 cm is R_ft), the gripper
  centre at the surface point (the fingertips reach 1 cm beyond), the fingers closing
  across the contour: the finger-plane normal is the tangent's world direction (camera
  rotation applied to the image tangent) made orthogonal to the approach. Approaches: from
  above (world -z, how a pinch of an object on a table is made, and ERG's EGA1 on a
  horizontal face) and along the camera's viewing ray (reaches parts seen from the side,
  e.g. the rim of a cup lying down). The row is positive when one of them is `held` (R_g,
  lifted and still held after the hold; docs/readings.md sec. 6). A pilot on ten objects: from above
  alone 28 % positives, the ray alone 10 %, both 29 %; placing the centre 5 mm short of or
  10 mm past the point changed little or lost grasps. Rows without a surface point have no
  label; a pinch undefined at a row (tangent along the approach) counts as failed.
- Executing them: one `sim.model.build_model` per object (`object_spec` + gripper, SimConfig
  defaults), the C engine with early exit. The views place objects kinematically, so each
  view's object is first simulated alone for 0.4 s from its rendered pose (gripper parked
  1 m up); the view's grasps are carried along by that rigid motion and start from the
  settled pose (a `types.WorldState`, `sim.state`); a view whose grasp points move more than 1 cm (the object rolled
  or tipped: not what was rendered) gets no outcome labels. On the shipped set (912 views)
  the largest motion was 1.5 mm, 99 % of the views moved less than 0.12 mm. `OutcomeConfig.per_view` draws a seeded subset of each view's
  rows (numpy Generator of (seed, 2, view)), to keep it to minutes.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.ivc.families import TrainingObject, object_spec
from mjxgrasp.ivc.render_views import PatchDataset, _quat
from mjxgrasp.types import Array, _pytree, concat

POSITIVE_FRACTION = 0.5  # share of a patch's object pixels that must be tagged graspable
MIN_OBJECT_PX = 10  # a positive patch shows at least this many object pixels


def tag_labels(ds: PatchDataset, min_fraction: float = POSITIVE_FRACTION,
               min_object_px: int = MIN_OBJECT_PX) -> np.ndarray:
    """(M,) bool labels from the tagged parts (see the module docstring)."""
    return (np.asarray(ds.graspable_fraction) >= min_fraction) & (np.asarray(ds.object_px) >= min_object_px)



APPROACHES = ("down", "ray")


@dataclasses.dataclass(frozen=True)
class OutcomeConfig:
    """How each patch's grasp is made and executed (units in brackets; module docstring).

    Fields:
      opening: [m] initial opening of the EGA1 pinch (ERG's `delta_pinch`).
      depth: [m] the gripper centre sits this far beyond the surface point along the
        approach (0: at the point, as ERG's EGA1 sits at the edge point; the fingertips reach
        `gripper.TIP_EXT` = 1 cm further; negative: it stops short of the point).
      approaches: the pinches tried at each patch, each 'down' (vertically, world -z) or
        'ray' (along the camera's viewing ray); the patch is positive if any is held.
      per_view: [rows] at most this many rows of each view get a grasp (a subset seeded per
        view); 0 = every row.
      settle_s: [s] the object alone is simulated this long from its rendered pose first.
      settle_tol: [m] a view whose grasp points move more than this while the object settles
        gets no outcome labels (the object rolled or tipped: not the view that was rendered).
    """

    opening: float = 0.04
    depth: float = 0.0
    approaches: tuple[str, ...] = ("down", "ray")
    per_view: int = 0
    settle_s: float = 0.4
    settle_tol: float = 0.01

    def __post_init__(self):
        from mjxgrasp.sim.gripper import MAX_OPENING

        if not 0 < self.opening <= MAX_OPENING:
            raise ValueError(f"opening must be in (0, {MAX_OPENING}] m, got {self.opening}")
        for name in ("settle_s", "settle_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.depth) and abs(self.depth) <= 0.05):
            raise ValueError(f"depth must be in [-0.05, 0.05] m, got {self.depth}")
        aps = tuple(self.approaches)
        if not aps or any(a not in APPROACHES for a in aps) or len(set(aps)) != len(aps):
            raise ValueError(f"approaches must be distinct names of {APPROACHES}, got {self.approaches!r}")
        object.__setattr__(self, "approaches", aps)
        if not (isinstance(self.per_view, (int, np.integer)) and self.per_view >= 0):
            raise ValueError(f"per_view must be an int >= 0, got {self.per_view!r}")


@_pytree
class OutcomeLabels:
    """Executed-grasp labels of the rows of a PatchDataset (M rows, V views).

    Fields (A = len(OutcomeConfig.approaches)):
      held: (M,) bool, one of the row's grasps was `held` (R_g, lifted and still held).
      held_by: (M, A) bool, per approach.
      labelled: (M,) bool, the row has an outcome label: it was sampled, its view settled
        and it has a surface point (a pinch undefined there, tangent along the approach,
        is not executed and counts as a failure); `held` is meaningful only there.
      code: (M, A) int, reinforcement codes (`mjxgrasp.types.CODE_NAMES`), R_NOT_RUN (-1) if
        not run.
      lifted: (M,) bool, one grasp ended with the object lifted between the fingers,
        whatever its code.
      settle_motion: (V,) float, m, largest displacement of a view's grasp points while its
        object settled (NaN for a view without grasp points).
    """

    held: Array
    held_by: Array
    labelled: Array
    code: Array
    lifted: Array
    settle_motion: Array


def _quat_mat(q) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, np.float64))
    return out.reshape(3, 3)


def patch_grasps(surface, tangent, cam_pos, cam_quat, approach: str = "down",
                 config: OutcomeConfig | None = None):
    """One EGA1 pinch per patch, from what the camera saw (module docstring).

    Args:
      surface: (K, 3) world points to grasp [m] (NaN rows give invalid grasps).
      tangent: (K,) image tangent angles of the contour there [rad] (x right, y down).
      cam_pos: (3,) camera position [m]; cam_quat: (4,) MuJoCo camera orientation (looks
        along its -z, image x along its +x, image y along its -y).
      approach: 'down' (n = world -z) or 'ray' (n along the viewing ray, camera -> point).
      config: OutcomeConfig (opening, depth).
    Returns:
      NumPy `Grasps` (K rows): approach n, fingers closing across the tangent (a = the tangent's world direction made orthogonal to n),
      position = point + depth n, ega 1, delta = opening; valid False where the point is not
      finite or the tangent is parallel to n.
    """
    from mjxgrasp.frames import make_grasps
    from mjxgrasp.types import EGA1

    cfg = config or OutcomeConfig()
    p = np.asarray(surface, np.float64).reshape(-1, 3)
    th = np.asarray(tangent, np.float64).reshape(-1)
    if th.shape[0] != p.shape[0]:
        raise ValueError(f"surface has {p.shape[0]} rows, tangent {th.shape[0]}")
    ok = np.all(np.isfinite(p), axis=1) & np.isfinite(th)
    p = np.where(ok[:, None], p, 0.0)
    th = np.where(ok, th, 0.0)
    ray = p - np.asarray(cam_pos, np.float64)
    dist = np.linalg.norm(ray, axis=1, keepdims=True)
    ok &= dist[:, 0] > 1e-6
    if approach not in APPROACHES:
        raise ValueError(f"approach must be one of {APPROACHES}, got {approach!r}")
    if approach == "ray":
        n = np.where(ok[:, None], ray / np.maximum(dist, 1e-12), [0.0, 0.0, -1.0])
    else:
        n = np.broadcast_to(np.array([0.0, 0.0, -1.0]), p.shape).copy()
    rot = _quat_mat(cam_quat)
    t_world = np.stack([np.cos(th), -np.sin(th), np.zeros_like(th)], axis=1) @ rot.T
    a = t_world - np.sum(t_world * n, axis=1, keepdims=True) * n
    na = np.linalg.norm(a, axis=1, keepdims=True)
    ok &= na[:, 0] > 1e-6
    a = np.where(ok[:, None], a / np.maximum(na, 1e-12), [0.0, 1.0, 0.0])
    return make_grasps(p + cfg.depth * n, n, a, EGA1, cfg.opening, valid=ok)


_PARK = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # gripper base joints while an object settles


def settle(sim, pos, quat, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Simulate the object of `sim` (a `SimModel` of one object) from pose (pos (3,), quat
    (4,)) for `seconds`, the gripper parked 1 m up; returns its final (pos, quat)."""
    m = sim.mj_model
    d = mujoco.MjData(m)
    adr = m.jnt_qposadr[m.body_jntadr[sim.object_body[0]]]
    d.qpos[adr:adr + 3] = pos
    d.qpos[adr + 3:adr + 7] = quat
    d.qpos[sim.base_qadr] = _PARK
    d.ctrl[:6] = _PARK
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=sim.cfg.steps(seconds))
    q = d.qpos[adr + 3:adr + 7].copy()
    return d.qpos[adr:adr + 3].copy(), q / np.linalg.norm(q)


def outcome_sim(obj: TrainingObject, cfg=None):
    """The `SimModel` (object + gripper, `mjxgrasp.sim.model.build_model`) of one object."""
    from mjxgrasp.sim.model import build_model

    return build_model(object_spec(obj), cfg)


def outcome_labels(ds: PatchDataset, objects_list: Sequence[TrainingObject], *, seed: int = 0,
                   config: OutcomeConfig | None = None, nthread: int | None = None,
                   log: Callable[[str], None] | None = None) -> OutcomeLabels:
    """Execute one grasp per (sampled) row in MuJoCo C and label it by its outcome.

    Args:
      ds: the patch dataset (its views say where the object and the camera were).
      objects_list: the dataset's objects, in the order of `ds.objects` (e.g.
        `training_objects(seed, n_procedural)`).
      seed: seeds the per-view row subsets (with `config.per_view`).
      config: OutcomeConfig.
      nthread: C engine threads (default: all cores).
      log: called with one progress line per object.
    Returns:
      OutcomeLabels (numpy).
    """
    from mjxgrasp import execute
    from mjxgrasp.sim import state as world_state

    cfg = config or OutcomeConfig()
    objs = tuple(objects_list)
    if tuple(o.name for o in objs) != tuple(ds.objects):
        raise ValueError(f"objects_list names {[o.name for o in objs][:5]}... differ from the "
                         f"dataset's objects {list(ds.objects)[:5]}...")
    m = len(ds.view)
    n_ap = len(cfg.approaches)
    out = {"held_by": np.zeros((m, n_ap), bool), "labelled": np.zeros(m, bool),
           "code": np.full((m, n_ap), -1, np.int64), "lifted": np.zeros(m, bool)}
    n_views = len(ds.views.object_index)
    motion = np.full(n_views, np.nan)
    view_rows = np.split(np.argsort(ds.view, kind="stable"),
                         np.cumsum(np.bincount(ds.view, minlength=n_views))[:-1])
    for oi, obj in enumerate(objs):
        views = np.flatnonzero(np.asarray(ds.views.object_index) == oi)
        if not len(views):
            continue
        t0 = time.perf_counter()
        sim = outcome_sim(obj)
        runner = execute.make_runner(sim, "c", nthread=nthread, early_exit=True)
        placed = world_state.initial(sim)
        n_done = 0
        for v in views:
            rows = view_rows[v]
            if cfg.per_view and len(rows) > cfg.per_view:
                pick = np.random.default_rng([seed, 2, int(v)]).choice(len(rows), cfg.per_view,
                                                                       replace=False)
                rows = np.sort(rows[pick])
            gs, pose, motion[v] = view_grasps(sim, ds, int(v), rows, cfg)
            if gs is None:
                continue
            # all approaches of the view in one call (fuller chunks), from the settled pose
            o = execute.evaluate(runner, concat(gs), state=world_state.with_pose(placed, 0, *pose))
            k = len(rows)
            ran = np.asarray(o.executed, bool).reshape(n_ap, k).T
            # a row with a surface point is labelled; an undefined pinch there is a failure
            out["labelled"][rows] = np.all(np.isfinite(np.asarray(ds.surface)[rows]), axis=1)
            out["held_by"][rows] = np.asarray(o.held, bool).reshape(n_ap, k).T & ran
            out["lifted"][rows] = np.any(np.asarray(o.lifted, bool).reshape(n_ap, k).T & ran, axis=1)
            out["code"][rows] = np.asarray(o.code).reshape(n_ap, k).T
            n_done += int(ran.sum())
        if log is not None:
            log(f"object {oi + 1}/{len(objs)} {obj.name}: {n_done} grasps, "
                f"{time.perf_counter() - t0:.1f} s")
    return OutcomeLabels(held=out["held_by"].any(axis=1), **out, settle_motion=motion)


def view_grasps(sim, ds: PatchDataset, v: int, rows, config: OutcomeConfig | None = None):
    """The grasps of rows `rows` of view `v`, after the view's object has settled in `sim`.

    Returns:
      (grasps, (pos (3,), quat (4,)) the settled object pose, motion m): a list, per
      approach of `config.approaches`, of the rows' `patch_grasps`, carried along with the
      object by its settling motion (the largest displacement of the rows' surface points);
      grasps is None when no row has a surface point or the motion exceeds `settle_tol`
      (motion NaN in the first case).
    """
    cfg = config or OutcomeConfig()
    pts = np.asarray(ds.surface, np.float64)[rows]
    fin = np.all(np.isfinite(pts), axis=1)
    if not fin.any():
        return None, None, float("nan")
    x_r, q_r = ds.views.obj_pos[v], ds.views.obj_quat[v]
    x_s, q_s = settle(sim, x_r, q_r, cfg.settle_s)
    rel = _quat_mat(q_s) @ _quat_mat(q_r).T
    moved = (pts - x_r) @ rel.T + x_s
    motion = float(np.max(np.linalg.norm(moved[fin] - pts[fin], axis=1)))
    if motion > cfg.settle_tol:
        return None, (x_s, q_s), motion
    # the view carried along by the few mm the object settled (points and camera)
    cam_pos = (ds.views.cam_pos[v] - x_r) @ rel.T + x_s
    cam_quat = _quat(rel @ _quat_mat(ds.views.cam_quat[v]))
    gs = [patch_grasps(moved, ds.anchor_tangent[rows], cam_pos, cam_quat, a, cfg)
          for a in cfg.approaches]
    return gs, (x_s, q_s), motion


LABEL_SOURCES = ("tags", "outcomes", "both", "either")


def combine_labels(source: str, tags, outcomes: OutcomeLabels | None) -> tuple[np.ndarray, np.ndarray]:
    """(labels (M,) bool, rows (M,) bool: where the labels are known) of a label source:
    'tags' (every row), 'outcomes' (held; rows with an executed grasp), 'both' (tag AND
    held) or 'either' (tag OR held), these two on the rows with an executed grasp."""
    if source not in LABEL_SOURCES:
        raise ValueError(f"unknown label source {source!r}; valid: {', '.join(LABEL_SOURCES)}")
    tags = np.asarray(tags, bool)
    if source == "tags":
        return tags, np.ones(len(tags), bool)
    if outcomes is None:
        raise ValueError(f"label source {source!r} needs outcome labels")
    held, rows = np.asarray(outcomes.held, bool), np.asarray(outcomes.labelled, bool)
    if held.shape != tags.shape:
        raise ValueError(f"outcome labels have {held.shape[0]} rows, tags {tags.shape[0]}")
    lab = {"outcomes": held, "both": tags & held, "either": tags | held}[source]
    return lab & rows, rows


def agreement(a, b) -> dict:
    """Agreement of two bool label arrays: share equal, Cohen's kappa, and the 2 x 2 counts
    (n_tt: both positive, n_tf: a only, n_ft: b only, n_ff: neither)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    n = len(a)
    counts = {"n_tt": int(np.sum(a & b)), "n_tf": int(np.sum(a & ~b)),
              "n_ft": int(np.sum(~a & b)), "n_ff": int(np.sum(~a & ~b))}
    if n == 0:
        return {"n": 0, "agree": float("nan"), "kappa": float("nan"), **counts}
    po = float(np.mean(a == b))
    pe = float(a.mean() * b.mean() + (1 - a.mean()) * (1 - b.mean()))
    kappa = (po - pe) / (1 - pe) if pe < 1 else float("nan")
    return {"n": n, "agree": po, "kappa": kappa, **counts}


_OL_FORMAT = "mjxgrasp.ivc.outcome_labels"


def _outcome_header(config: OutcomeConfig, seed: int, ds: PatchDataset) -> dict:
    cfg = dataclasses.asdict(config)
    cfg["approaches"] = list(config.approaches)
    return {"format": _OL_FORMAT, "version": 1, "seed": int(seed), "config": cfg,
            "rows": len(ds.view), "views": len(ds.views.object_index),
            "objects": list(ds.objects)}


def save_outcomes(path, labels: OutcomeLabels, ds: PatchDataset, config: OutcomeConfig,
                  seed: int) -> pathlib.Path:
    """Write outcome labels (and what they were made with: config, seed, the dataset's size
    and objects) as one compressed `.npz` (`mjxgrasp.npzfile`)."""
    from mjxgrasp import npzfile

    arrays = {f.name: np.asarray(getattr(labels, f.name)) for f in dataclasses.fields(OutcomeLabels)}
    return npzfile.write(path, arrays, _outcome_header(config, seed, ds))


def load_outcomes(path, ds: PatchDataset, config: OutcomeConfig, seed: int) -> OutcomeLabels:
    """Read a file of `save_outcomes`; ValueError naming the file if it is not one, or was
    made for another dataset, config or seed."""
    from mjxgrasp import npzfile

    path = pathlib.Path(path)
    files, header = npzfile.read(path, "an outcome-label file")
    try:
        labels = OutcomeLabels(**{f.name: files[f.name] for f in dataclasses.fields(OutcomeLabels)})
    except (KeyError, TypeError) as e:
        raise InputError(f"{path}: not an outcome-label file (missing {e})") from None
    want = _outcome_header(config, seed, ds)
    diff = sorted(k for k in want if header.get(k) != want[k])
    if diff:
        raise InputError(f"{path}: outcome labels of another dataset or setting (differs in "
                         f"{', '.join(diff)})")
    return labels
