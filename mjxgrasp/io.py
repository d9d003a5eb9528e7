"""Interchange formats: primitive sets (`.npz`) and grasp hypotheses (`.csv`).

NumPy only: no OpenCV or MuJoCo import (the physics worker and the GPU machine read these);
JAX comes in only through `mjxgrasp.types` (pytree registration). The geometry and the physics
never import this module: it sits at the edge, where files are read and written.

Primitive sets (`.npz`, one array per key; see `mjxgrasp.types.Primitives3D`):
  position (N, 3) m, direction (N, 3) unit, phase (N,) rad, color (N, 3, 3) RGB in [0, 1],
  xy (N, 2) px, theta (N,) rad; optional neighbors (N, K) int, -1 padded (default K = 0),
  object_id (N,) int (default -1), viewpoint (3,) m (default zeros = the left camera centre
  when positions are in the left camera frame). `theta` is not range-checked: every stage
  treats it as an undirected line, so any value is the same orientation modulo pi.

Grasp hypotheses (`.csv`, one row per hypothesis, header first), columns exactly
  pair_i,pair_j,ega,x,y,z,roll,pitch,yaw,delta,nx,ny,nz,ax,ay,az,valid
with (x, y, z) the gripper centre p in metres, n the unit approach, a the unit normal of the
plane between the fingers, delta the initial opening in metres and valid 0/1.

The scene a file was made for. Grasps are world poses of one simulated scene, so a grasp CSV
made from a rendered scene says which, in a comment line right after the header:
  pair_i,pair_j,...,valid
  # scene=cup seed=0
The comment sits after the header, not before it, so that the file stays readable as it is by
`numpy.loadtxt(f, delimiter=",", skiprows=1)`, `numpy.genfromtxt(f, delimiter=",",
names=True)` (which would take a first-line comment for the column names) and
`pandas.read_csv(f, comment="#")`. Files without the line (older ones, grasps of the user's
own images, synthetic primitive sets) carry no scene and are checked by nothing.
A primitive set rendered from a scene records it in two more keys, `scene` () str and `seed`
() int; the grasp datasets of `mjxgrasp.report.grasp_dataset` in `object/scene` and `object/seed`.
`read_scene` reads any of the three; `check_scene` refuses grasps of another scene. Scenes
are compared by name, or by file stem where a scene is given as a file (`--scene my.yaml` and
`my` are the same scene); the seed must match too (it places the clutter and jitters the fixed
scenes' poses).

The gripper frame and its roll-pitch-yaw angles are defined in `mjxgrasp.frames`.
"""

from __future__ import annotations

import os
import re
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from mjxgrasp import npzfile
from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.frames import frame_matrix, make_grasps, rpy_to_matrix, to_numpy
from mjxgrasp.results import atomic_output
from mjxgrasp.types import Grasps, Primitives3D

GRASP_COLUMNS = (
    "pair_i", "pair_j", "ega", "x", "y", "z", "roll", "pitch", "yaw", "delta",
    "nx", "ny", "nz", "ax", "ay", "az", "valid",
)

PRIMITIVE_REQUIRED = ("position", "direction", "phase", "color", "xy", "theta")
PRIMITIVE_OPTIONAL = ("neighbors", "object_id", "viewpoint")

_SCENE_LINE = re.compile(r"^#\s*scene=(?P<scene>.+?)\s+seed=(?P<seed>-?\d+)\s*$")

_UNIT_TOL = 1e-3  # allowed | |v| - 1 | and |n . a| for unit vectors read from files
_RPY_TOL = 1e-3  # allowed max |R(rpy) - R(n, a)| entry


# ---------------------------------------------------------------------------- helpers

def _rows(mask: np.ndarray, limit: int = 10) -> str:
    idx = np.flatnonzero(mask)
    shown = ", ".join(str(int(i)) for i in idx[:limit])
    more = f", ... ({idx.size} rows)" if idx.size > limit else ""
    return f"[{shown}{more}]"


def _bad_finite(name: str, arr: np.ndarray, what: str) -> None:
    flat = arr.reshape(arr.shape[0], -1) if arr.ndim > 1 else arr[:, None]
    nan = np.isnan(flat).any(axis=1)
    if nan.any():
        raise ValueError(f"{what} contain NaN at rows {_rows(nan)} (field {name})")
    inf = np.isinf(flat).any(axis=1)
    if inf.any():
        raise ValueError(f"{what} contain inf at rows {_rows(inf)} (field {name})")


# ---------------------------------------------------------------------------- primitives

def validate_primitives(prims: Primitives3D, unit_tol: float = _UNIT_TOL) -> None:
    """Raise ValueError naming the first problem found in a primitive set."""
    fields = {k: np.asarray(getattr(prims, k)) for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL}
    pos = fields["position"]
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"position must have shape (N, 3), got {pos.shape}")
    n = pos.shape[0]
    if n < 2:
        raise ValueError(f"need at least 2 primitives, got N = {n}")
    expected = {
        "direction": (n, 3), "phase": (n,), "color": (n, 3, 3), "xy": (n, 2), "theta": (n,),
        "object_id": (n,), "viewpoint": (3,),
    }
    for name, shape in expected.items():
        if fields[name].shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {fields[name].shape}")
    nb = fields["neighbors"]
    if nb.ndim != 2 or nb.shape[0] != n:
        raise ValueError(f"neighbors must have shape (N, K) = ({n}, K), got {nb.shape}")
    for name in ("position", "direction", "phase", "color", "xy", "theta"):
        arr = fields[name]
        if not np.issubdtype(arr.dtype, np.number):
            raise ValueError(f"{name} must be numeric, got dtype {arr.dtype}")
        _bad_finite(name, arr.astype(np.float64), "primitives")
    vp = fields["viewpoint"].astype(np.float64)
    if not np.isfinite(vp).all():
        raise ValueError(f"viewpoint must be finite, got {vp}")
    norms = np.linalg.norm(fields["direction"].astype(np.float64), axis=1)
    bad = np.abs(norms - 1.0) > unit_tol
    if bad.any():
        raise ValueError(
            f"direction is not unit length at rows {_rows(bad)} (norms {norms[bad][:5].round(4).tolist()})")
    col = fields["color"].astype(np.float64)
    bad = ((col < 0.0) | (col > 1.0)).reshape(n, -1).any(axis=1)
    if bad.any():
        raise ValueError(f"color outside [0, 1] at rows {_rows(bad)}")
    for name in ("neighbors", "object_id"):
        if fields[name].size and not np.issubdtype(fields[name].dtype, np.integer):
            raise ValueError(f"{name} must be integer, got dtype {fields[name].dtype}")
    if nb.size:
        bad = ((nb < -1) | (nb >= n)).any(axis=1)
        if bad.any():
            raise ValueError(f"neighbors out of range [-1, {n}) at rows {_rows(bad)}")


def make_primitives(position, direction, phase, color, xy, theta, neighbors=None,
                    object_id=None, viewpoint=None) -> Primitives3D:
    """Build a NumPy `Primitives3D`, filling the optional fields with their defaults."""
    position = np.asarray(position, dtype=np.float64)
    n = position.shape[0] if position.ndim >= 1 else 0
    if neighbors is None:
        neighbors = np.zeros((n, 0), dtype=np.int64)
    if object_id is None:
        object_id = np.full((n,), -1, dtype=np.int64)
    if viewpoint is None:
        viewpoint = np.zeros(3)
    return Primitives3D(
        position=position,
        direction=np.asarray(direction, dtype=np.float64),
        phase=np.asarray(phase, dtype=np.float64),
        color=np.asarray(color, dtype=np.float64),
        xy=np.asarray(xy, dtype=np.float64),
        theta=np.asarray(theta, dtype=np.float64),
        neighbors=np.asarray(neighbors, dtype=np.int64),
        object_id=np.asarray(object_id, dtype=np.int64),
        viewpoint=np.asarray(viewpoint, dtype=np.float64),
    )


def save_primitives(path: str | os.PathLike, prims: Primitives3D, scene: str | None = None,
                    seed: int = 0) -> None:
    """Validate and write a primitive set as `.npz` (all keys, optional ones included); with
    `scene`, the scene and seed it was rendered from as keys `scene` and `seed`."""
    validate_primitives(prims)
    arrays = {k: np.asarray(getattr(prims, k)) for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL}
    if scene is not None:
        arrays.update(scene=np.str_(_scene_name(scene)), seed=np.int64(seed))
    npzfile.write(path, arrays, None, compress=False)  # an interchange file: no header


def load_primitives(path: str | os.PathLike, unit_tol: float = _UNIT_TOL) -> Primitives3D:
    """Read and validate a `.npz` primitive set.

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: not a readable `.npz`, a required key missing, or invalid contents.
    """
    name = os.fspath(path)
    if not os.path.exists(path):
        raise MissingInput(f"no primitives file {name!r}")
    if os.path.isdir(path):
        raise InputError(f"primitives file {name!r} is a directory")
    with open(path, "rb") as f:
        magic = f.read(6)
    if magic.startswith(b"\x93NUMPY"):
        raise InputError(f"malformed .npz {name!r}: a single .npy array, not a primitive set "
                         f"(one array per key: {', '.join(PRIMITIVE_REQUIRED)})")
    if not magic.startswith((b"PK\x03\x04", b"PK\x05\x06")):
        raise InputError(f"malformed .npz {name!r}: not a zip archive of arrays")
    try:
        data = npzfile.load(path)
    except ValueError as e:
        raise InputError(f"malformed .npz {name!r}: {e}") from None
    missing = [k for k in PRIMITIVE_REQUIRED if k not in data]
    if missing:
        raise InputError(f"malformed .npz {name!r}: missing keys {missing}")
    for k in ("neighbors", "object_id"):  # checked before the int cast would truncate them
        if k in data and data[k].size and data[k].dtype.kind not in "iu":
            raise InputError(f"malformed .npz {os.fspath(path)!r}: {k} must be integer, "
                             f"got dtype {data[k].dtype}")
    try:
        prims = make_primitives(**{k: data[k] for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL
                                   if k in data})
    except (TypeError, ValueError) as e:
        raise InputError(f"malformed .npz {os.fspath(path)!r}: {e}") from None
    try:
        validate_primitives(prims, unit_tol)
    except ValueError as e:
        raise InputError(f"{name}: {e}") from None
    return prims


# ---------------------------------------------------------------------------- grasps

def validate_grasps(grasps: Grasps, tol: float = _UNIT_TOL) -> None:
    """Raise ValueError naming the first problem found in a set of grasps."""
    g = {f: np.asarray(getattr(grasps, f)) for f in
         ("pair_i", "pair_j", "ega", "position", "rpy", "delta", "approach", "normal", "valid")}
    m = g["ega"].shape[0] if g["ega"].ndim == 1 else -1
    if m < 0:
        raise ValueError(f"ega must have shape (M,), got {g['ega'].shape}")
    shapes = {"pair_i": (m,), "pair_j": (m,), "position": (m, 3), "rpy": (m, 3), "delta": (m,),
              "approach": (m, 3), "normal": (m, 3), "valid": (m,)}
    for name, shape in shapes.items():
        if g[name].shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {g[name].shape}")
    if m == 0:
        return
    for name in ("position", "rpy", "delta", "approach", "normal"):
        _bad_finite(name, g[name].astype(np.float64), "grasps")
    bad = (g["ega"] < 1) | (g["ega"] > 5)
    if bad.any():
        raise ValueError(f"ega outside 1..5 at rows {_rows(bad)}")
    bad = g["delta"] < 0
    if bad.any():
        raise ValueError(f"negative delta at rows {_rows(bad)}")
    n = g["approach"].astype(np.float64)
    a = g["normal"].astype(np.float64)
    for name, v in (("approach n", n), ("normal a", a)):
        bad = np.abs(np.linalg.norm(v, axis=1) - 1.0) > tol
        if bad.any():
            raise ValueError(f"{name} is not unit length at rows {_rows(bad)}")
    bad = np.abs(np.sum(n * a, axis=1)) > tol
    if bad.any():
        raise ValueError(f"approach n and normal a are not orthogonal at rows {_rows(bad)}")
    err = np.abs(rpy_to_matrix(g["rpy"].astype(np.float64)) - frame_matrix(n, a)).max(axis=(1, 2))
    bad = err > _RPY_TOL
    if bad.any():
        raise ValueError(f"rpy inconsistent with the (a x n, a, n) frame at rows {_rows(bad)}")


def save_grasps_csv(path: str | os.PathLike, grasps: Grasps, scene: str | None = None,
                    seed: int = 0) -> None:
    """Validate and write grasps, one row per hypothesis, header `GRASP_COLUMNS`; with `scene`,
    the comment line `# scene=<scene> seed=<seed>` after the header (module docstring)."""
    g = to_numpy(grasps)
    validate_grasps(g)
    ints = np.stack([g.pair_i, g.pair_j, g.ega], axis=1)
    floats = np.concatenate([g.position, g.rpy, g.delta[:, None], g.approach, g.normal], axis=1)
    with atomic_output(path) as tmp, open(tmp, "w", newline="") as f:
        f.write(",".join(GRASP_COLUMNS) + "\n")
        if scene is not None:
            f.write(scene_comment(scene, seed) + "\n")
        if g.m:
            table = np.concatenate([ints.astype(np.float64), floats,
                                    g.valid.astype(np.float64)[:, None]], axis=1)
            fmt = ["%d"] * 3 + ["%.9g"] * 13 + ["%d"]
            np.savetxt(f, table, fmt=fmt, delimiter=",")


def load_grasps_csv(path: str | os.PathLike) -> Grasps:
    """Read and validate a grasp CSV written by `save_grasps_csv` (or by anyone else).

    Columns are found by name (order free, extra columns ignored); lines starting with '#'
    are comments (the scene line: `read_scene`).

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: missing columns, non-numeric cells, ragged rows, or invalid grasps.
    """
    name = os.fspath(path)
    if not os.path.exists(path):
        raise MissingInput(f"no grasp CSV {name!r}")
    if os.path.isdir(path):
        raise InputError(f"grasp CSV {name!r} is a directory")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            text = f.read()
    except UnicodeDecodeError:
        raise InputError(f"malformed grasp CSV {name!r}: not a text file") from None
    lines = [ln for ln in text.splitlines() if not ln.lstrip().startswith("#")]  # scene line
    header = lines[0].strip() if lines else ""
    if not header:
        raise InputError(f"malformed grasp CSV {name!r}: empty file, no header")
    names = [h.strip() for h in header.split(",")]
    missing = [c for c in GRASP_COLUMNS if c not in names]
    if missing:
        raise InputError(f"malformed grasp CSV {name!r}: missing columns {missing}")
    body = [ln for ln in lines[1:] if ln.strip()]
    try:  # the fast path; on any failure the loop below names the row
        table = np.loadtxt(body, delimiter=",", ndmin=2, dtype=np.float64) if body else \
            np.zeros((0, len(names)))
        if table.shape[1] != len(names):
            raise ValueError
        body = []
    except ValueError:
        table = np.zeros((len(body), len(names)))
    for r, line in enumerate(body):
        cells = line.split(",")
        if len(cells) != len(names):
            raise InputError(f"malformed grasp CSV {name!r}: row {r} has {len(cells)} values, "
                             f"the header {len(names)} (torn or edited line?)")
        try:
            table[r] = [float(c) for c in cells]
        except ValueError:
            raise InputError(f"malformed grasp CSV {name!r}: row {r} has a non-numeric "
                             "value") from None
    col = {c: table[:, names.index(c)] for c in GRASP_COLUMNS}
    for c in ("pair_i", "pair_j", "ega", "valid"):
        v = col[c]
        bad = ~np.isfinite(v) | (v != np.round(v))
        if bad.any():
            raise InputError(f"malformed grasp CSV {name!r}: column {c} is not "
                             f"integer at rows {_rows(bad)}")
    bad = (col["valid"] != 0) & (col["valid"] != 1)
    if bad.any():
        raise InputError(f"malformed grasp CSV {name!r}: valid not 0/1 at rows {_rows(bad)}")
    grasps = make_grasps(
        position=np.stack([col["x"], col["y"], col["z"]], axis=1),
        approach=np.stack([col["nx"], col["ny"], col["nz"]], axis=1),
        normal=np.stack([col["ax"], col["ay"], col["az"]], axis=1),
        ega=col["ega"], delta=col["delta"],
        rpy=np.stack([col["roll"], col["pitch"], col["yaw"]], axis=1),
        pair_i=col["pair_i"], pair_j=col["pair_j"], valid=col["valid"] == 1,
    )
    try:
        validate_grasps(grasps)
    except ValueError as e:
        raise InputError(f"{name}: {e}") from None
    return grasps


# ---------------------------------------------------------------------------- scenes

class GraspScene(NamedTuple):
    """The scene (a name, or a scene file) and seed that grasps were made for."""

    scene: str
    seed: int

    def __str__(self) -> str:
        return f"scene {self.scene!r} seed {self.seed}"


def _scene_name(scene) -> str:
    name = os.fspath(scene)
    if not name.strip() or "\n" in name or "\r" in name:
        raise ValueError(f"scene name {name!r} cannot be recorded (empty or several lines)")
    return name


def scene_comment(scene: str, seed: int = 0) -> str:
    """The grasp CSV's scene line, `# scene=<scene> seed=<seed>`."""
    return f"# scene={_scene_name(scene)} seed={int(seed)}"


def scene_key(scene: str) -> str:
    """What two scene names are compared by: a scene file (`.yaml`/`.yml`, or any path) by its
    stem, a built-in scene by its name."""
    name = os.fspath(scene).strip()
    if name.lower().endswith((".yaml", ".yml")) or "/" in name or os.sep in name:
        return Path(name).stem
    return name


def read_scene(path: str | os.PathLike) -> GraspScene | None:
    """The scene and seed recorded in a grasp CSV (its `# scene=... seed=...` line), a
    primitive set (keys `scene`, `seed`) or a grasp dataset (`.npz` or `.h5`: `object/scene`
    and `object/seed` of `mjxgrasp export`, else `grasps/qualities/mujoco/scene` and `seed` of
    an `evaluate` output); None where the file records none. The file itself is checked by its
    reader, not here: an unreadable file gives None."""
    name = os.fspath(path)
    suffix = Path(name).suffix.lower()
    try:
        if suffix == ".csv":
            header = False
            with open(path, encoding="utf-8", errors="replace") as f:
                for line in f:
                    text = line.strip()
                    if text.startswith("#"):
                        m = _SCENE_LINE.match(text)
                        if m:
                            return GraspScene(m["scene"], int(m["seed"]))
                    elif text:
                        if header:
                            return None  # the first data row: the scene line is before it
                        header = True
            return None
        if suffix in (".h5", ".hdf5"):
            keys = read_arrays(path)
        else:
            keys = {k: v for k, v in npzfile.load(path).items() if k.endswith(("scene", "seed"))}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        return None
    for sk, dk in (("scene", "seed"), ("object/scene", "object/seed"),
                   ("grasps/qualities/mujoco/scene", "grasps/qualities/mujoco/seed")):
        if sk in keys:
            return GraspScene(str(keys[sk]), int(keys[dk]) if dk in keys else 0)
    return None


def check_scene(path: str | os.PathLike, made_for: GraspScene | None, scene: str,
                seed: int, any_scene: bool = False) -> None:
    """Refuse grasps made for another scene or seed than `--scene`/`--seed` (one line naming
    both), unless `any_scene`; files that record no scene pass."""
    if made_for is None or any_scene:
        return
    if scene_key(made_for.scene) == scene_key(scene) and made_for.seed == seed:
        return
    flag = "--scene" if scene_key(made_for.scene) != scene_key(scene) else "--seed"
    raise InputError(f"{flag}: {os.fspath(path)} was made for {made_for}, not for "
                     f"{GraspScene(os.fspath(scene), seed)} (pass --any-scene to run it there "
                     "anyway)")


# ---------------------------------------------------------------- grasp datasets (.npz, HDF5)

def dataset_kind(path: str | os.PathLike) -> str | None:
    """'npz' or 'h5' by the file name's suffix, None for anything else (a grasp CSV)."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    return {".npz": "npz", ".h5": "h5", ".hdf5": "h5"}.get(suffix)


def _h5py(name: str):
    try:
        import h5py
    except ImportError:
        raise InputError(f"{name}: reading or writing HDF5 needs h5py (pip install h5py, or "
                         "mjxgrasp[hdf5]); or give the grasps as .npz") from None
    return h5py


def _from_h5(v):
    if isinstance(v, bytes):
        return np.str_(v.decode("utf-8", "replace"))
    v = np.asarray(v)
    if v.dtype == object or v.dtype.kind == "S":
        return np.array([x.decode("utf-8", "replace") if isinstance(x, bytes) else str(x)
                         for x in v.ravel()]).reshape(v.shape)
    return v


def read_arrays(path: str | os.PathLike) -> dict:
    """Every dataset of an `.npz` or HDF5 file: {key ('/'-joined path): array}; strings as
    str arrays.

    Raises:
      MissingInput (a FileNotFoundError): no such file.
      InputError: another suffix, an unreadable file, object arrays, or HDF5 without h5py.
    """
    name = os.fspath(path)
    if not os.path.isfile(path):
        raise MissingInput(f"no grasp dataset {name!r}")
    kind = dataset_kind(path)
    if kind == "npz":
        try:
            return npzfile.load(path)
        except ValueError as e:
            raise InputError(f"{name}: not a readable .npz ({e})") from None
    if kind != "h5":
        raise InputError(f"{name}: a grasp dataset is .npz, .h5 or .hdf5")
    h5py = _h5py(name)
    out = {}
    try:
        with h5py.File(path, "r") as f:
            f.visititems(lambda k, obj: out.__setitem__(k, _from_h5(obj[()]))
                         if isinstance(obj, h5py.Dataset) else None)
    except OSError as e:
        raise InputError(f"{name}: not a readable HDF5 file ({e})") from None
    return out
