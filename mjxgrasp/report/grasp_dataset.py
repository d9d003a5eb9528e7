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
the '/' in the names mirrors the HDF5 paths; `export_grasps` writes the same keys as HDF5
datasets for a `.h5` path) are:

  grasps/transforms            (M, 4, 4) float64  world pose of the gripper BASE frame [m]
  grasps/object_in_gripper     (M,) bool   GraspGen's mask: `held` (R_g, lifted, still held
                                           after the hold: docs/readings.md sec. 6)
  grasps/qualities/mujoco/object_in_gripper   (M,) bool  the same, in ACRONYM's layout
                                           qualities/<simulator>/<measure> (MuJoCo, not FleX)
  grasps/qualities/mujoco/reinforcement       (M,) int8  code: 0 R_g, 1 R_fe, 2 R_fl, 3 R_ft,
                                           4 R_fh, 5 R_fc, 6 overflow, 7 unstable, -1 no result
  grasps/qualities/mujoco/reinforcement_names (8,) str  the names of codes 0..7
  grasps/qualities/mujoco/lifted              (M,) bool  an object ended lifted, any code
                                           (False where not measured: see measured)
  grasps/qualities/mujoco/lifted_object       (M,) int64 index into object/names, -1 none
  grasps/qualities/mujoco/final_width         (M,) float64 pad-to-pad opening at the end [m]
                                           (nan: no result, or not measured)
  grasps/qualities/mujoco/measured            (M,) bool  the grasp ran the whole protocol, so
                                           lifted and final_width are measured; False where
                                           an early exit stopped it before the lift (a
                                           failure, its code decided: `sim.outcomes`) and
                                           where it has no result
  grasps/qualities/mujoco/width_exceeds_max   (M,) bool  grasps/width > gripper/max_width:
                                           executed from fully open (the protocol clips)
  grasps/qualities/mujoco/object_names        (K,) str   the objects lifted_object indexes
  grasps/qualities/mujoco/scene, seed         () str, () int64  the scene that executed them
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

Grasps of other planners (`import_grasps`, `mjxgrasp evaluate --grasps G.npz|G.h5`). Any file
of this layout is read, `.npz` or HDF5 (`.h5`, `.hdf5`). HDF5 goes through h5py, an optional
dependency (`pip install mjxgrasp[hdf5]`, or h5py): without it an HDF5 file is refused with
that advice, and `.npz` needs nothing. Needed: `grasps/transforms` (M, 4, 4), world poses of
the gripper base frame in the scene that executes them (ACRONYM's and GraspGen's grasps are
per object, in its mesh frame: bring them into the scene first, `T_world_object @ T`; a set
far from every object is warned about). Used where present: `grasps/width`, `grasps/ega`,
`grasps/valid`, `grasps/pair`, `gripper/depth`, `object/scene` and `object/seed` (the scene
check of `mjxgrasp.io.check_scene`). A pose with NaN or inf, or that is not rigid (rotation
orthonormal to 1e-6 with det +1, last row 0 0 0 1), is refused with its row numbers; the
rotations are then re-orthonormalised like the export's.

Gripper frames (`--grasp-frame`). Both have z the approach and x the closing axis, y the
finger-plane normal a, so the rotation maps as is (n = z column, a = y column); they differ
in the origin, the base of the hand, p lying `depth` along +z:
  mjxgrasp  this package's exported base frame: depth = the file's `gripper/depth`, else
            0.06 m (the palm's wrist face).
  acronym   ACRONYM's Franka Panda hand frame (`panda_hand`), depth 0.1034 m. In NVlabs/acronym,
            acronym_tools/acronym.py `create_gripper_marker` draws the fingers at x = +-0.041
            m from z = 0.066 to 0.1122 m (the fingertips), and
            data/franka_gripper_collision_mesh.stl spans x +-0.10 m, y +-0.032 m (the hand body
            is long along the fingers' travel); the point between the pads is the Franka TCP,
            frankaemika/franka_description robots/common/franka_hand.xacro `tcp_xyz='0 0
            0.1034'` (finger joints at z 0.0584 m, the rubber tip boxes centred 0.04525 m
            further). The fingertips thus reach 8.8 mm past p, this gripper's 10 mm.
            GraspGen's gripper configs give `depth` (base to TCP): Franka 0.10527 m, 2 mm
            further (config/grippers/franka_panda.yaml, as stored in the Sukhvansh2004/GraspGen
            copy), Robotiq 2F-85 0.130 m (NVlabs/GraspGen config/grippers/robotiq_2f_85.yaml;
            not offered here).
  auto      (default) mjxgrasp for this package's files (key `format`), acronym for a file whose
            `gripper/type` is "panda" (ACRONYM's); any other file must name its frame, and a
            frame that contradicts the file's own keys is refused.
A check of the acronym frame on NVlabs/acronym's example data/examples/grasps/Mug_...h5 (2000
grasps, 65 % successful): the mug's vertices lie between the pads (|y| < 1 cm, |x| < 4 cm, z
0.09..0.115 m) in 99 % of 300 successful grasps, and in the band z 0.04..0.07 m, where a 0.06
m depth would put p, in 8 %.

Widths. `grasps/width` (M,) [m] where the file has it; else, for an ACRONYM file, twice its
`gripper/configuration` (the Franka finger joint is one finger's travel: 0.04 = 8 cm open);
else this gripper's maximum opening (fully open, as ACRONYM and GraspGen start a grasp). A
width above this gripper's maximum opening (`gripper.MAX_OPENING`, 0.10 m) is not clipped in
the data: the grasp starts fully open (the protocol clips the finger targets), `evaluate`
counts such rows on stderr and `grasps/qualities/mujoco/width_exceeds_max` flags them.

EGA type. Another planner's grasp is an external pinch of a parallel gripper that closes from
its width. Of the paper's five EGAs, EGA1, EGA3 and EGA5 close (EGA2/EGA4 start closed and
open: internal grasps). The protocol moves EGA1 and EGA3 alike (they differ only in how the
ERG places them); their outcome adds the paper's pinch test, R_ft when the fingers halt wider
than Delta_min (2 cm: a pinch holds a thin edge), where EGA5 has none (R_fl only: closed on
nothing). ACRONYM's and GraspGen's grasps hold parts of any thickness up to the opening, and
their label `object_in_gripper` means "closed on it, lifted, still held", which is EGA5's
`held`: so EGA5 is the default. `--ega 1` (or 3, the same outcome) applies the pinch test. A
file with `grasps/ega` (this package's exports) keeps its own unless `--ega` is given.

Output (`write_evaluated`): the input file again, same type, every key kept, with the outcome
keys above (`grasps/object_in_gripper`, `grasps/qualities/mujoco/...`, `grasps/score`,
`grasps/executed`) added or replaced. From an exported file, that is the file `mjxgrasp
export --results` writes for the same grasps.
"""

from __future__ import annotations

import csv
import dataclasses
import os

import numpy as np

from mjxgrasp import npzfile
from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.frames import make_grasps, pose_matrix
from mjxgrasp.io import _h5py, dataset_kind, read_arrays
from mjxgrasp.results import atomic_output
from mjxgrasp.types import CODE_NAMES, EXECUTED_CODES, R_NOT_RUN, Grasps, Outcomes

FORMAT = "mjxgrasp-grasps-1"
GRIPPER_NAME = "mjxgrasp parallel jaw (mjxgrasp.sim.gripper)"
SCORE_HELD, SCORE_RG, SCORE_FAIL = 1.0, 0.5, 0.0
_ROT_TOL = 1e-6  # allowed max |R^T R - I| entry and |det R - 1| of a stored pose
_Q = "grasps/qualities/mujoco/"

KEYS = (
    "grasps/transforms", "grasps/object_in_gripper", _Q + "object_in_gripper",
    _Q + "reinforcement", _Q + "reinforcement_names", _Q + "lifted", _Q + "lifted_object",
    _Q + "final_width", _Q + "measured", "grasps/score", "grasps/executed", "grasps/width", "grasps/ega",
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
      measured: (M,) bool, lifted and final_width measured (the whole protocol ran);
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
    measured: np.ndarray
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


def no_outcomes(m: int) -> Outcomes:
    """Outcomes of M grasps without results (code -1, nothing executed)."""
    z = np.zeros(m)
    return Outcomes(code=np.full(m, R_NOT_RUN, np.int64), held=z.astype(bool),
                    lifted=z.astype(bool), rise=z.copy(), opening=np.full(m, np.nan),
                    object_index=np.full(m, -1, np.int64), executed=z.astype(bool),
                    steps=z.astype(np.int64))


def read_results_csv(path: str | os.PathLike, grasps: Grasps, object_names: tuple,
                     tol: float = 1e-6) -> Outcomes:
    """The outcomes of `mjxgrasp evaluate`'s result CSV (`R.csv`) for `grasps`, in row order;
    rows missing from the file (e.g. `--limit`) have no result (code -1, executed False).
    Empty lifted / opening / rise cells (a grasp the early exit stopped before the lift) are
    not measured: lifted False, opening and rise NaN (`sim.outcomes.measured`).

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: missing columns, a row index out of range or repeated, an unknown code or
        object, or a row whose input columns differ from `grasps` (results of other grasps).
    """
    from mjxgrasp.io import GRASP_COLUMNS

    name = os.fspath(path)
    if not os.path.isfile(path):
        raise MissingInput(f"no results CSV {name!r}")
    need = ("row", *GRASP_COLUMNS, "code", "held", "lifted", "opening", "rise", "object")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in need if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"{name}: missing columns {missing} (not an `mjxgrasp evaluate` "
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
            held = bool(int(r["held"]))
            # empty lifted / opening / rise: not measured (a grasp stopped by the early exit)
            lifted = bool(int(r["lifted"])) if r["lifted"] else False
            opening = float(r["opening"]) if r["opening"] else np.nan
            rise = float(r["rise"]) if r["rise"] else np.nan
        except (TypeError, ValueError):
            raise InputError(f"{name}: line {n + 2} has a non-numeric value") from None
        if not 0 <= i < grasps.m:
            raise InputError(f"{name}: row {i} out of range: the grasps have {grasps.m} rows")
        if i in seen:
            raise InputError(f"{name}: row {i} appears twice")
        seen.add(i)
        if np.abs(cells - ref[i]).max() > tol * (1 + np.abs(ref[i]).max()):
            raise InputError(f"{name}: row {i} was computed for other grasps than the "
                             "grasp file (its input columns differ)")
        code = r["code"]
        if code not in names:
            raise InputError(f"{name}: row {i} has unknown code {code!r}")
        if r["object"] and r["object"] not in objects:
            raise InputError(f"{name}: row {i} names object {r['object']!r}, not in the "
                             f"scene's {list(object_names)}")
        out.code[i] = names[code]
        run = out.code[i] != R_NOT_RUN
        out.executed[i] = run
        out.held[i], out.lifted[i], out.rise[i] = held, lifted, rise
        out.opening[i] = opening if run else np.nan
        out.object_index[i] = objects.get(r["object"], -1)
    return out


def outcome_arrays(grasps: Grasps, outcomes: Outcomes, sim, seed: int = 0) -> dict:
    """The outcome keys of the layout (module docstring) for `grasps` (M,) and `outcomes`
    (M,) executed in `sim` (scene `seed`): what `export_grasps` writes beside the poses and
    `write_evaluated` adds to another planner's file."""
    from mjxgrasp.sim import gripper as G
    from mjxgrasp.sim.outcomes import measured

    o = outcomes
    executed = np.asarray(o.executed, bool)
    code = np.where(executed, np.asarray(o.code), R_NOT_RUN)
    held = np.asarray(o.held, bool) & executed
    return {
        "grasps/object_in_gripper": held,
        _Q + "object_in_gripper": held,
        _Q + "reinforcement": code.astype(np.int8),
        _Q + "reinforcement_names": np.array([CODE_NAMES[k] for k in EXECUTED_CODES]),
        _Q + "lifted": np.asarray(o.lifted, bool) & executed,
        _Q + "lifted_object": np.where(executed, np.asarray(o.object_index), -1).astype(np.int64),
        _Q + "final_width": np.where(executed, np.asarray(o.opening, float), np.nan),
        _Q + "measured": measured(o),
        _Q + "width_exceeds_max": np.asarray(grasps.delta, float) > G.MAX_OPENING,
        _Q + "object_names": np.array(sim.object_names, dtype=str),
        _Q + "scene": np.str_(sim.scene),
        _Q + "seed": np.int64(seed),
        "grasps/score": scores(code, held, executed),
        "grasps/executed": executed,
    }


def grasp_arrays(grasps: Grasps, sim, outcomes: Outcomes | None = None, seed: int = 0) -> dict:
    """The keys `export_grasps` writes (module docstring) for `grasps` (M,) and their
    `outcomes` (M,; None: no results) executed in `sim` at scene `seed`: a caller may add keys
    of its own before writing them (`npzfile.write(path, arrays, None)`)."""
    from mjxgrasp.frames import to_numpy
    from mjxgrasp.io import validate_grasps
    from mjxgrasp.sim import gripper as G
    from mjxgrasp.sim.fixtures import object_boxes
    from mjxgrasp.sim.state import object_poses

    g = to_numpy(grasps)
    validate_grasps(g)
    o = outcomes if outcomes is not None else no_outcomes(g.m)
    if np.asarray(o.code).shape != (g.m,):
        raise ValueError(f"outcomes have shape {np.asarray(o.code).shape}, the grasps ({g.m},)")
    depth = gripper_depth()
    # n normalised, a made orthogonal to it: rotations proper to float64 rounding, where a
    # 9-digit grasp CSV leaves them 1e-9 off (the poses move by no more than that)
    proper = make_grasps(g.position, g.approach, g.normal, g.ega, g.delta, orthonormalize=True)
    arrays = {
        "grasps/transforms": pose_matrix(proper) @ _tz(-depth),
        **outcome_arrays(g, o, sim, seed),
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
        "object/transforms": object_poses(sim),
        "format": np.str_(FORMAT),
    }
    return arrays


def export_grasps(path: str | os.PathLike, grasps: Grasps, sim, outcomes: Outcomes | None = None,
                  seed: int = 0) -> None:
    """Write `grasps` (M,) and their `outcomes` (M,; None: no results) as a grasp dataset
    (module docstring), `.npz`, or HDF5 for a path ending in `.h5`/`.hdf5` (the same keys as
    datasets, strings as UTF-8 strings; needs h5py), atomically; `sim` is the `SimModel` of
    the scene (object names, poses and boxes, the scene name) and `seed` its seed."""
    arrays = grasp_arrays(grasps, sim, outcomes, seed)
    if dataset_kind(path) == "h5":
        _write_h5(path, arrays)
    else:
        npzfile.write(path, arrays, None)  # an interchange file: its own `format` key, no header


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
    """Read and check a file written by `export_grasps` (`.npz`, or `.h5` through h5py).

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: not an `.npz`, another format, keys missing, inconsistent shapes, or poses
        that are not proper rigid transforms.
    """
    name = os.fspath(path)
    if not os.path.isfile(path):
        raise MissingInput(f"no grasp dataset {name!r}")
    if dataset_kind(path) == "h5":
        d = read_arrays(path)
    else:
        try:
            d = npzfile.load(path)
        except ValueError as e:
            raise InputError(f"{name}: not a readable .npz ({e})") from None
    if str(d.get("format", "")) != FORMAT:
        raise InputError(f"{name}: not an mjxgrasp grasp dataset (format "
                         f"{str(d.get('format', 'missing'))!r}, expected {FORMAT!r})")
    if _Q + "measured" not in d and _Q + "final_width" in d:  # a file written before the key
        d[_Q + "measured"] = np.asarray(d.get("grasps/executed", False), bool) & \
            np.isfinite(np.asarray(d[_Q + "final_width"], float))
    missing = [k for k in KEYS if k not in d]
    if missing:
        raise InputError(f"{name}: missing keys {missing}")
    t = d["grasps/transforms"].astype(np.float64)
    m = t.shape[0] if t.ndim == 3 else -1
    if t.shape != (m, 4, 4):
        raise InputError(f"{name}: grasps/transforms must have shape (M, 4, 4), got {t.shape}")
    for k in KEYS:
        if k.startswith("grasps/") and k != _Q + "reinforcement_names" and \
                d[k].shape[0] != m:
            raise InputError(f"{name}: {k} has {d[k].shape[0]} rows, grasps/transforms {m}")
    if not np.isfinite(t).all():
        raise InputError(f"{name}: grasps/transforms contain NaN or inf")
    _check_rotations(name, t)
    if not np.array_equal(d["grasps/object_in_gripper"], d[_Q + "object_in_gripper"]):
        raise InputError(f"{name}: grasps/object_in_gripper and {_Q}object_in_gripper differ")
    depth = float(d["gripper/depth"])
    names = tuple(str(s) for s in d["object/names"])
    return GraspDataset(
        transforms=t, poses=t @ _tz(depth), width=d["grasps/width"].astype(np.float64),
        ega=d["grasps/ega"].astype(np.int64), pair=d["grasps/pair"].astype(np.int64),
        valid=d["grasps/valid"].astype(bool), code=d[_Q + "reinforcement"].astype(np.int64),
        held=d["grasps/object_in_gripper"].astype(bool), lifted=d[_Q + "lifted"].astype(bool),
        executed=d["grasps/executed"].astype(bool), measured=d[_Q + "measured"].astype(bool),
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


# ---------------------------------------------------------------------------- other planners

FRANKA_TCP_DEPTH = 0.1034  # [m] panda_hand -> panda_hand_tcp, the centre between the pads
FRAMES = ("mjxgrasp", "acronym")
DATASET_SUFFIXES = (".npz", ".h5", ".hdf5")


@dataclasses.dataclass(frozen=True)
class ImportedGrasps:
    """A grasp file of this layout from any planner, read for execution (module docstring).

    Fields:
      path: the file; kind: 'npz' or 'h5'.
      grasps: (M,) `Grasps` in this package's frame (p, n, a), EGA and opening delta.
      arrays: every key of the file as read (strings as str), kept in the output.
      frame: 'mjxgrasp' or 'acronym'; depth: base origin -> p along z [m].
      width_from: where delta came from: 'grasps/width', 'gripper/configuration' or 'open'.
      ega_from: 'grasps/ega', '--ega' or 'default'.
      wide: (M,) bool, delta wider than this gripper's maximum opening.
      made_for: the scene the file records (`mjxgrasp.io.GraspScene`), or None.
    """

    path: str
    kind: str
    grasps: Grasps
    arrays: dict
    frame: str
    depth: float
    width_from: str
    ega_from: str
    wide: np.ndarray
    made_for: object


def _rows(mask) -> str:
    from mjxgrasp.io import _rows as rows

    return rows(np.asarray(mask, bool))


def _frame_of(name: str, d: dict, frame: str) -> str:
    """The gripper frame of a file: its own keys say it, or `frame` must (module docstring)."""
    own = ("mjxgrasp" if str(d.get("format", "")) == FORMAT else
           "acronym" if str(d.get("gripper/type", "")).lower() == "panda" else None)
    if frame not in ("auto", *FRAMES):
        raise InputError(f"--grasp-frame {frame!r}: one of auto, {', '.join(FRAMES)}")
    if frame == "auto":
        if own is None:
            raise InputError(f"--grasp-frame: {name} does not say its gripper frame (no "
                             f"'format' {FORMAT!r} nor gripper/type 'panda'); give "
                             f"--grasp-frame {' or '.join(FRAMES)}")
        return own
    if own is not None and own != frame:
        raise InputError(f"--grasp-frame {frame}: {name} is in the {own} frame (its "
                         f"{'format' if own == 'mjxgrasp' else 'gripper/type'} key)")
    return frame


def _column(name: str, d: dict, key: str, m: int) -> np.ndarray:
    v = np.asarray(d[key])
    if v.shape not in ((m,), ()) or not (np.issubdtype(v.dtype, np.number) or v.dtype == bool):
        raise InputError(f"{name}: {key} must be numeric of shape ({m},), got {v.dtype} "
                         f"{v.shape}")
    return np.broadcast_to(v, (m,))


def import_grasps(path: str | os.PathLike, frame: str = "auto",
                  ega: int | None = None, world_from=None) -> ImportedGrasps:
    """Read the grasps of an `.npz`/`.h5` grasp dataset (ACRONYM, GraspGen, `mjxgrasp
    export`) as this package's `Grasps` (frames, widths and EGA: module docstring).

    Args:
      frame: 'auto', 'mjxgrasp' or 'acronym' (`--grasp-frame`).
      ega: EGA type for every grasp (1, 3 or 5), or None: the file's `grasps/ega`, else EGA5.
      world_from: (4, 4) rigid pose the file's poses are given in (an object's own frame,
        `sim.state.object_frame`: ACRONYM's per-object grasps), or None: world poses.

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: unreadable, grasps/transforms missing, empty or of another shape, rows
        with NaN or inf or not rigid (named), widths negative or not finite (named), a frame
        the file does not have.
    """
    from mjxgrasp.io import GraspScene
    from mjxgrasp.sim import gripper as G
    from mjxgrasp.types import EGA1, EGA3, EGA5

    name = os.fspath(path)
    d = read_arrays(path)
    key = "grasps/transforms"
    if key not in d:
        raise InputError(f"{name}: no {key} key (an ACRONYM/GraspGen grasp file has (M, 4, 4) "
                         "gripper poses there)")
    t = np.asarray(d[key])
    if t.ndim != 3 or t.shape[1:] != (4, 4) or not np.issubdtype(t.dtype, np.number):
        raise InputError(f"{name}: {key} must be numeric (M, 4, 4), got {t.dtype} {t.shape}")
    t = t.astype(np.float64)
    m = t.shape[0]
    if m == 0:
        raise InputError(f"{name}: {key} holds no grasps (shape {t.shape}): nothing to evaluate")
    bad = ~np.isfinite(t).reshape(m, -1).all(axis=1)
    if bad.any():
        raise InputError(f"{name}: {key} has NaN or inf at rows {_rows(bad)}")
    r = t[:, :3, :3]
    err = np.abs(np.swapaxes(r, 1, 2) @ r - np.eye(3)).max(axis=(1, 2)) if m else np.zeros(0)
    det = np.linalg.det(r) if m else np.zeros(0)
    bad = (err > _ROT_TOL) | (np.abs(det - 1) > _ROT_TOL) | \
        (np.abs(t[:, 3] - [0, 0, 0, 1]).max(axis=1) > _ROT_TOL)
    if bad.any():
        raise InputError(f"{name}: {key} rows {_rows(bad)} are not rigid transforms "
                         "(rotation orthonormal with det +1, last row 0 0 0 1)")
    if world_from is not None:
        t = np.asarray(world_from, np.float64) @ t
        r = t[:, :3, :3]
    frame = _frame_of(name, d, frame)
    depth = FRANKA_TCP_DEPTH if frame == "acronym" else float(
        d.get("gripper/depth", gripper_depth()))

    if "grasps/width" in d:
        width, width_from = _column(name, d, "grasps/width", m).astype(np.float64), "grasps/width"
    elif frame == "acronym" and np.asarray(d.get("gripper/configuration", [])).size == 1:
        # the Franka's finger joint is the travel of one finger: the opening is twice it
        q = float(np.asarray(d["gripper/configuration"]).ravel()[0])
        width, width_from = np.full(m, 2.0 * q), "gripper/configuration"
    else:
        width, width_from = np.full(m, G.MAX_OPENING), "open"
    bad = ~np.isfinite(width) | (width < 0)
    if bad.any():
        raise InputError(f"{name}: {width_from} is negative or not finite at rows {_rows(bad)}")

    if ega is not None:
        if ega not in (EGA1, EGA3, EGA5):
            raise InputError(f"--ega {ega}: an external grasp closing from its width is EGA "
                             f"{EGA1}, {EGA3} or {EGA5}")
        egas, ega_from = np.full(m, ega, np.int64), "--ega"
    elif "grasps/ega" in d:
        egas, ega_from = _column(name, d, "grasps/ega", m), "grasps/ega"
        bad = (egas != np.round(egas)) | (egas < 1) | (egas > 5)
        if bad.any():
            raise InputError(f"{name}: grasps/ega outside 1..5 at rows {_rows(bad)}")
        egas = egas.astype(np.int64)
    else:
        egas, ega_from = np.full(m, EGA5, np.int64), "default"

    pair = np.asarray(d.get("grasps/pair", np.stack([np.arange(m)] * 2, 1)))
    if pair.shape != (m, 2) or pair.dtype.kind not in "iu":
        raise InputError(f"{name}: grasps/pair must be integer ({m}, 2), got {pair.dtype} "
                         f"{pair.shape}")
    valid = (np.asarray(_column(name, d, "grasps/valid", m)) != 0) if "grasps/valid" in d \
        else np.ones(m, bool)
    p = (t @ _tz(depth))[:, :3, 3]
    # frames re-orthonormalised: proper to float64 rounding (a file's 1e-10 rotations stay)
    g = make_grasps(p, r[:, :, 2], r[:, :, 1], egas, width, pair_i=pair[:, 0],
                    pair_j=pair[:, 1], valid=valid, orthonormalize=True)
    made_for = None
    for sk, dk in (("object/scene", "object/seed"), (_Q + "scene", _Q + "seed")):
        if sk in d:
            made_for = GraspScene(str(d[sk]), int(d[dk]) if dk in d else 0)
            break
    return ImportedGrasps(path=name, kind=dataset_kind(path), grasps=g, arrays=d, frame=frame,
                          depth=depth, width_from=width_from, ega_from=ega_from,
                          wide=width > G.MAX_OPENING, made_for=made_for)


def write_evaluated(path: str | os.PathLike, imported: ImportedGrasps, outcomes: Outcomes,
                    sim, seed: int = 0) -> None:
    """Write `imported`'s file again at `path` (same type, every key kept) with the outcomes
    of its grasps in this layout's outcome keys (`outcome_arrays`; replaced where the input
    had them, e.g. an earlier evaluation)."""
    new = outcome_arrays(imported.grasps, outcomes, sim, seed)
    if imported.kind == "npz":
        npzfile.write(path, {**imported.arrays, **new}, None)
        return
    _write_h5(path, new, copy_from=imported.path)


def _write_h5(path: str | os.PathLike, arrays: dict, copy_from=None) -> None:
    """Write `arrays` ({'/'-joined key: array}, str arrays as UTF-8 strings) as an HDF5 file,
    atomically; with `copy_from`, into a copy of that file (its datasets and attributes),
    replacing the keys it has."""
    h5py = _h5py(os.fspath(path))
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as dst:
            if copy_from is not None:
                with h5py.File(copy_from, "r") as src:
                    for k, v in src.attrs.items():
                        dst.attrs[k] = v
                    for k in src:
                        src.copy(src[k], dst, name=k)
            for k, v in arrays.items():
                if k in dst:
                    del dst[k]
                v = np.asarray(v)
                if v.dtype.kind == "U":
                    dst.create_dataset(k, data=v.astype(object), dtype=h5py.string_dtype())
                else:
                    dst.create_dataset(k, data=v)
