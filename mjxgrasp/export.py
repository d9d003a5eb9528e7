"""Grasp hypotheses with their outcomes as a `.npz` grasp dataset, laid out like ACRONYM and
GraspGen.

ACRONYM (Eppner et al. 2021, NVlabs/acronym) stores one HDF5 file per object with
`grasps/transforms` (N, 4, 4) and `grasps/qualities/flex/object_in_gripper` (N,) (the FleX
simulator's success label); GraspGen (NVlabs/GraspGen) reads one JSON per object with
`grasps/transforms` (N, 4, 4 poses of the gripper's base link) and `grasps/object_in_gripper`
(N,) (the success mask). Both use the same gripper frame: z the approach direction, x the
closing axis (the fingers at +-x), the origin at the gripper base (the wrist side of the palm),
the point between the fingertips at `depth` along +z (Franka hand 0.1034 m, Robotiq 2F-85
0.130 m in GraspGen's gripper configs). Here the keys of one `.npz` (numpy, no HDF5 needed;
the '/' in the names mirrors the HDF5 paths) are:

  grasps/transforms            (M, 4, 4) float64  world pose of the gripper BASE frame [m]
  grasps/object_in_gripper     (M,) bool   GraspGen's mask: `held` (R_g, lifted, still held
                                           after the hold: SPEC section 6)
  grasps/qualities/mujoco/object_in_gripper   (M,) bool  the same, in ACRONYM's layout
                                           qualities/<simulator>/<measure> (MuJoCo, not FleX)
  grasps/qualities/mujoco/reinforcement       (M,) int8  code: 0 R_g, 1 R_fe, 2 R_fl, 3 R_ft,
                                           4 R_fh, 5 R_fc, 6 overflow, 7 unstable, -1 no result
  grasps/qualities/mujoco/reinforcement_names (8,) str  the names of codes 0..7
  grasps/qualities/mujoco/lifted              (M,) bool  an object ended lifted, any code
  grasps/qualities/mujoco/lifted_object       (M,) int64 index into object/names, -1 none
  grasps/qualities/mujoco/final_width         (M,) float64 pad-to-pad opening at the end [m]
                                           (nan: no result)
  grasps/score                 (M,) float64  1.0 held, 0.5 R_g but not held, 0.0 any failure
                                           code, nan no result
  grasps/executed              (M,) bool   has an outcome (a results row, valid == 1)
  grasps/width                 (M,) float64  the EGA's initial opening delta [m]
  grasps/ega                   (M,) int8   EGA type 1..5
  grasps/pair                  (M, 2) int64  the primitive pair (pair_i, pair_j)
  grasps/valid                 (M,) bool   the hypothesis has a defined frame
  grasps/object                (M,) int64  the object the grasp aims at: nearest object box
                                           to the grasp centre p (index into object/names)
  gripper/depth                () float64  base origin -> grasp centre p along +z [m]
  gripper/max_width            () float64  maximum opening [m]
  gripper/name                 () str
  object/scene, object/seed    () str, () int64
  object/names                 (K,) str
  object/transforms            (K, 4, 4) float64  world poses of the object bodies in the
                                           scene as built (before any physics)
  format                       () str  "mjxgrasp-grasps-1"

Frame mapping. This project's grasp frame (`mjxgrasp.frames.pose_matrix`) has rotation
columns (a x n, a, n): x the closing axis, y the finger-plane normal a, z the approach n,
and its origin at the grasp centre p (between the pads; the fingertips reach
`sim.gripper.TIP_EXT` past it). That is ACRONYM's and GraspGen's rotation already (right-
handed, x = a x n is the closing line; the fingers are symmetric, so its sign is free), so
only the origin moves back along the approach to the base, the wrist face of the palm:

  transforms = pose_matrix(grasps) @ Tz(-depth),   depth = 0.06 m for this gripper
  (palm back face at p - 0.06 n: fingers 5 cm long reaching 1 cm past p, a 2 cm palm).

The frame is re-orthonormalised on export (n normalised, a made orthogonal to it), so every
rotation is proper to float64 rounding; from a grasp CSV (9 digits, unit to 1e-9) that moves
the poses by about 1e-9.

Poses are in the world frame of the scene, as executed; `inv(object/transforms[k]) @
grasps/transforms[i]` gives grasp i in object k's body frame (ACRONYM's and GraspGen's
grasps are per object, in the mesh frame). One file holds a whole scene; a GraspGen JSON for
object k is `{"object": {"file": ..., "scale": 1.0}, "grasps": {"transforms": T_obj[k]^-1 @
T[sel], "object_in_gripper": held[sel]}}` with sel = grasps/object == k.

`export_grasps` writes the file (atomically), `load_grasps_npz` reads and checks it, and
`to_grasps` rebuilds the `Grasps` (the round trip is exact up to float64 rounding).
"""

from __future__ import annotations

import csv
import dataclasses
import os
import zipfile

import numpy as np

from mjxgrasp.frames import make_grasps, pose_matrix
from mjxgrasp.results import atomic_output
from mjxgrasp.types import CODE_NAMES, Grasps, Outcomes

FORMAT = "mjxgrasp-grasps-1"
GRIPPER_NAME = "mjxgrasp parallel jaw (mjxgrasp.sim.gripper)"
SCORE_HELD, SCORE_RG, SCORE_FAIL = 1.0, 0.5, 0.0
NO_RESULT = -1  # code of a grasp without an outcome (as `sim.outcomes.R_NOT_RUN`)
_ROT_TOL = 1e-6  # allowed max |R^T R - I| entry and |det R - 1| of a stored pose
_Q = "grasps/qualities/mujoco/"

KEYS = (
    "grasps/transforms", "grasps/object_in_gripper", _Q + "object_in_gripper",
    _Q + "reinforcement", _Q + "reinforcement_names", _Q + "lifted", _Q + "lifted_object",
    _Q + "final_width", "grasps/score", "grasps/executed", "grasps/width", "grasps/ega",
    "grasps/pair", "grasps/valid", "grasps/object", "gripper/depth", "gripper/max_width",
    "gripper/name", "object/scene", "object/seed", "object/names", "object/transforms",
    "format")


def gripper_depth() -> float:
    """Distance [m] from the gripper base (wrist face of the palm) to the grasp centre p,
    from the gripper's geometry: fingertips TIP_EXT past p, fingers then palm behind them."""
    from mjxgrasp.sim import gripper as G

    return float(2 * G.FINGER_HALF[2] + 2 * G.PALM_HALF[2] - G.TIP_EXT)


def _tz(d: float) -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = d
    return t


@dataclasses.dataclass(frozen=True)
class GraspDataset:
    """An exported grasp file, read back (keys and units: module docstring).

    Fields:
      transforms: (M, 4, 4) world poses of the gripper base frame [m].
      poses: (M, 4, 4) world poses of this project's grasp frame (origin at p), equal to
        `frames.pose_matrix` of the exported grasps.
      width: (M,) initial opening delta [m]; ega: (M,) 1..5; pair: (M, 2); valid: (M,) bool.
      code: (M,) reinforcement code (-1 no result); held, lifted, executed: (M,) bool;
      lifted_object, object: (M,) object indices (-1 none); final_width: (M,) [m]; score: (M,).
      depth: base -> p [m]; max_width [m]; scene, seed; object_names: (K,);
      object_transforms: (K, 4, 4).
    """

    transforms: np.ndarray
    poses: np.ndarray
    width: np.ndarray
    ega: np.ndarray
    pair: np.ndarray
    valid: np.ndarray
    code: np.ndarray
    held: np.ndarray
    lifted: np.ndarray
    executed: np.ndarray
    lifted_object: np.ndarray
    object: np.ndarray
    final_width: np.ndarray
    score: np.ndarray
    depth: float
    max_width: float
    scene: str
    seed: int
    object_names: tuple
    object_transforms: np.ndarray

    @property
    def m(self) -> int:
        return int(self.ega.shape[0])


def scores(code: np.ndarray, held: np.ndarray, executed: np.ndarray) -> np.ndarray:
    """(M,) score: 1.0 held, 0.5 R_g but not held, 0.0 any failure code, nan no result."""
    code = np.asarray(code)
    s = np.where(np.asarray(held, bool), SCORE_HELD,
                 np.where(code == 0, SCORE_RG, SCORE_FAIL)).astype(np.float64)
    return np.where(np.asarray(executed, bool), s, np.nan)


def nearest_object(position: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(M,) index of the object box (K, 2, 3 world AABB min/max) nearest to each grasp centre
    position (M, 3) [m] (distance 0 inside a box; ties to the lower index)."""
    p = np.asarray(position, float)[:, None, :]
    gap = np.maximum(boxes[None, :, 0] - p, 0) + np.maximum(p - boxes[None, :, 1], 0)
    return np.argmin(np.linalg.norm(gap, axis=-1), axis=1).astype(np.int64)


def _object_transforms(sim) -> np.ndarray:
    import mujoco

    m = sim.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    t = np.tile(np.eye(4), (sim.n_objects, 1, 1))
    for k, b in enumerate(sim.object_body):
        t[k, :3, :3] = d.xmat[b].reshape(3, 3)
        t[k, :3, 3] = d.xpos[b]
    return t


def no_outcomes(m: int) -> Outcomes:
    """Outcomes of M grasps without results (code -1, nothing executed)."""
    z = np.zeros(m)
    return Outcomes(code=np.full(m, NO_RESULT, np.int64), held=z.astype(bool),
                    lifted=z.astype(bool), rise=z.copy(), opening=np.full(m, np.nan),
                    object_index=np.full(m, -1, np.int64), executed=z.astype(bool),
                    steps=z.astype(np.int64))


def read_results_csv(path: str | os.PathLike, grasps: Grasps, object_names: tuple,
                     tol: float = 1e-6) -> Outcomes:
    """The outcomes of `mjxgrasp evaluate`'s result CSV (`R.csv`) for `grasps`, in row order;
    rows missing from the file (e.g. `--limit`) have no result (code -1, executed False).

    Raises:
      FileNotFoundError: no such file.
      ValueError: missing columns, a row index out of range or repeated, an unknown code or
        object, or a row whose input columns differ from `grasps` (results of other grasps).
    """
    from mjxgrasp.io import GRASP_COLUMNS

    name = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no results CSV {name!r}")
    need = ("row", *GRASP_COLUMNS, "code", "held", "lifted", "opening", "rise", "object")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in need if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{name}: missing columns {missing} (not an `mjxgrasp evaluate` "
                             "result file?)")
        rows = list(reader)
    out = no_outcomes(grasps.m)
    names = {v: k for k, v in CODE_NAMES.items()}
    objects = {n: k for k, n in enumerate(object_names)}
    ref = np.concatenate([np.stack([grasps.pair_i, grasps.pair_j, grasps.ega], 1),
                          grasps.position, grasps.rpy, np.asarray(grasps.delta)[:, None],
                          grasps.approach, grasps.normal,
                          np.asarray(grasps.valid, float)[:, None]], 1).astype(float)
    seen = set()
    for n, r in enumerate(rows):
        try:
            i = int(r["row"])
            cells = np.array([float(r[c]) for c in GRASP_COLUMNS])
            held, lifted = bool(int(r["held"])), bool(int(r["lifted"]))
            opening, rise = float(r["opening"]), float(r["rise"])
        except (TypeError, ValueError):
            raise ValueError(f"{name}: line {n + 2} has a non-numeric value") from None
        if not 0 <= i < grasps.m:
            raise ValueError(f"{name}: row {i} out of range: the grasps have {grasps.m} rows")
        if i in seen:
            raise ValueError(f"{name}: row {i} appears twice")
        seen.add(i)
        if np.abs(cells - ref[i]).max() > tol * (1 + np.abs(ref[i]).max()):
            raise ValueError(f"{name}: row {i} was computed for other grasps than the "
                             "grasp file (its input columns differ)")
        code = r["code"]
        if code not in names and code != "not_run":
            raise ValueError(f"{name}: row {i} has unknown code {code!r}")
        if r["object"] and r["object"] not in objects:
            raise ValueError(f"{name}: row {i} names object {r['object']!r}, not in the "
                             f"scene's {list(object_names)}")
        run = code != "not_run"
        out.code[i] = names[code] if run else NO_RESULT
        out.executed[i] = run
        out.held[i], out.lifted[i], out.rise[i] = held, lifted, rise
        out.opening[i] = opening if run else np.nan
        out.object_index[i] = objects.get(r["object"], -1)
    return out


def export_grasps(path: str | os.PathLike, grasps: Grasps, sim, outcomes: Outcomes | None = None,
                  seed: int = 0) -> None:
    """Write `grasps` (M,) and their `outcomes` (M,; None: no results) as a grasp dataset
    `.npz` (module docstring); `sim` is the `SimModel` of the scene (object names, poses and
    boxes, the scene name) and `seed` its seed."""
    from mjxgrasp.frames import to_numpy
    from mjxgrasp.io import validate_grasps
    from mjxgrasp.sim import gripper as G
    from mjxgrasp.sim.fixtures import object_boxes

    g = to_numpy(grasps)
    validate_grasps(g)
    o = outcomes if outcomes is not None else no_outcomes(g.m)
    if np.asarray(o.code).shape != (g.m,):
        raise ValueError(f"outcomes have shape {np.asarray(o.code).shape}, the grasps ({g.m},)")
    depth = gripper_depth()
    # n normalised, a made orthogonal to it: rotations proper to float64 rounding, where a
    # 9-digit grasp CSV leaves them 1e-9 off (the poses move by no more than that)
    proper = make_grasps(g.position, g.approach, g.normal, g.ega, g.delta, orthonormalize=True)
    executed = np.asarray(o.executed, bool)
    code = np.where(executed, np.asarray(o.code), NO_RESULT)
    held = np.asarray(o.held, bool) & executed
    arrays = {
        "grasps/transforms": pose_matrix(proper) @ _tz(-depth),
        "grasps/object_in_gripper": held,
        _Q + "object_in_gripper": held,
        _Q + "reinforcement": code.astype(np.int8),
        _Q + "reinforcement_names": np.array([CODE_NAMES[k] for k in sorted(CODE_NAMES)]),
        _Q + "lifted": np.asarray(o.lifted, bool) & executed,
        _Q + "lifted_object": np.where(executed, np.asarray(o.object_index), -1).astype(np.int64),
        _Q + "final_width": np.where(executed, np.asarray(o.opening, float), np.nan),
        "grasps/score": scores(code, held, executed),
        "grasps/executed": executed,
        "grasps/width": np.asarray(g.delta, np.float64),
        "grasps/ega": np.asarray(g.ega, np.int8),
        "grasps/pair": np.stack([g.pair_i, g.pair_j], 1).astype(np.int64),
        "grasps/valid": np.asarray(g.valid, bool),
        "grasps/object": nearest_object(g.position, object_boxes(sim)),
        "gripper/depth": np.float64(depth),
        "gripper/max_width": np.float64(G.MAX_OPENING),
        "gripper/name": np.str_(GRIPPER_NAME),
        "object/scene": np.str_(sim.scene),
        "object/seed": np.int64(seed),
        "object/names": np.array(sim.object_names, dtype=str),
        "object/transforms": _object_transforms(sim),
        "format": np.str_(FORMAT),
    }
    with atomic_output(path) as tmp, open(tmp, "wb") as f:  # numpy must not append ".npz"
        np.savez_compressed(f, **arrays)


def _check_rotations(name: str, t: np.ndarray) -> None:
    r = t[:, :3, :3]
    err = np.abs(np.swapaxes(r, 1, 2) @ r - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(r) if len(r) else np.zeros(0)
    bad = (err > _ROT_TOL) | (np.abs(det - 1) > _ROT_TOL) | \
        (np.abs(t[:, 3] - [0, 0, 0, 1]).max(axis=1) > 0)
    if bad.any():
        raise ValueError(f"{name}: grasps/transforms rows {np.flatnonzero(bad)[:10].tolist()} "
                         "are not proper rigid transforms")


def load_grasps_npz(path: str | os.PathLike) -> GraspDataset:
    """Read and check a file written by `export_grasps`.

    Raises:
      FileNotFoundError: no such file.
      ValueError: not an `.npz`, another format, keys missing, inconsistent shapes, or poses
        that are not proper rigid transforms.
    """
    name = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no grasp dataset {name!r}")
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        raise ValueError(f"{name}: not a readable .npz ({e})") from None
    if str(d.get("format", "")) != FORMAT:
        raise ValueError(f"{name}: not an mjxgrasp grasp dataset (format "
                         f"{str(d.get('format', 'missing'))!r}, expected {FORMAT!r})")
    missing = [k for k in KEYS if k not in d]
    if missing:
        raise ValueError(f"{name}: missing keys {missing}")
    t = d["grasps/transforms"].astype(np.float64)
    m = t.shape[0] if t.ndim == 3 else -1
    if t.shape != (m, 4, 4):
        raise ValueError(f"{name}: grasps/transforms must have shape (M, 4, 4), got {t.shape}")
    for k in KEYS:
        if k.startswith("grasps/") and k != _Q + "reinforcement_names" and \
                d[k].shape[0] != m:
            raise ValueError(f"{name}: {k} has {d[k].shape[0]} rows, grasps/transforms {m}")
    if not np.isfinite(t).all():
        raise ValueError(f"{name}: grasps/transforms contain NaN or inf")
    _check_rotations(name, t)
    if not np.array_equal(d["grasps/object_in_gripper"], d[_Q + "object_in_gripper"]):
        raise ValueError(f"{name}: grasps/object_in_gripper and {_Q}object_in_gripper differ")
    depth = float(d["gripper/depth"])
    names = tuple(str(s) for s in d["object/names"])
    return GraspDataset(
        transforms=t, poses=t @ _tz(depth), width=d["grasps/width"].astype(np.float64),
        ega=d["grasps/ega"].astype(np.int64), pair=d["grasps/pair"].astype(np.int64),
        valid=d["grasps/valid"].astype(bool), code=d[_Q + "reinforcement"].astype(np.int64),
        held=d["grasps/object_in_gripper"].astype(bool), lifted=d[_Q + "lifted"].astype(bool),
        executed=d["grasps/executed"].astype(bool),
        lifted_object=d[_Q + "lifted_object"].astype(np.int64),
        object=d["grasps/object"].astype(np.int64),
        final_width=d[_Q + "final_width"].astype(np.float64),
        score=d["grasps/score"].astype(np.float64), depth=depth,
        max_width=float(d["gripper/max_width"]), scene=str(d["object/scene"]),
        seed=int(d["object/seed"]), object_names=names,
        object_transforms=d["object/transforms"].astype(np.float64))


def to_grasps(ds: GraspDataset) -> Grasps:
    """The `Grasps` of a loaded dataset (position p, approach n, normal a from the poses; rpy
    recomputed from them)."""
    r = ds.poses[:, :3, :3]
    return make_grasps(ds.poses[:, :3, 3], r[:, :, 2], r[:, :, 1], ds.ega, ds.width,
                       pair_i=ds.pair[:, 0], pair_j=ds.pair[:, 1], valid=ds.valid)
