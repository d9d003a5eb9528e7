"""Interchange formats: primitive sets (`.npz`) and grasp hypotheses (`.csv`), plus frame helpers.

NumPy only: no OpenCV or MuJoCo import (the physics worker and the GPU machine read these);
JAX comes in only through `mjxgrasp.types` (pytree registration). The frame helpers take an
array module `xp` (NumPy by default; `mjxgrasp.ega` passes `jax.numpy`).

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

Rotation convention (types.py): the gripper's z axis is the approach n, its y axis is a, and
(roll, pitch, yaw) are extrinsic x-y-z angles, R = Rz(yaw) @ Ry(pitch) @ Rx(roll). The x axis is
the closing axis. NOTE: types.py names the closing axis c = n x a; a matrix with columns
(n x a, a, n) has determinant -1, so R's first column is x = a x n = -c (the same line, the
fingers are symmetric), which makes R a proper rotation. `frame_matrix` builds that R.
At pitch = +-90 deg (gimbal lock) roll is set to 0 and yaw carries the whole rotation.
"""

from __future__ import annotations

import os
import zipfile
import numpy as np

from mjxgrasp.types import Grasps, Primitives3D

GRASP_COLUMNS = (
    "pair_i", "pair_j", "ega", "x", "y", "z", "roll", "pitch", "yaw", "delta",
    "nx", "ny", "nz", "ax", "ay", "az", "valid",
)

PRIMITIVE_REQUIRED = ("position", "direction", "phase", "color", "xy", "theta")
PRIMITIVE_OPTIONAL = ("neighbors", "object_id", "viewpoint")

_UNIT_TOL = 1e-3  # allowed | |v| - 1 | and |n . a| for unit vectors read from files
_RPY_TOL = 1e-3  # allowed max |R(rpy) - R(n, a)| entry


# ---------------------------------------------------------------------------- frame helpers

def frame_matrix(n, a, xp=np):
    """Rotation matrix with columns (a x n, a, n). n, a: (..., 3) -> (..., 3, 3)."""
    x = xp.cross(a, n)
    return xp.stack([x, a, n], axis=-1)


def matrix_to_rpy(R, xp=np):
    """(..., 3, 3) rotation -> (..., 3) extrinsic x-y-z angles (roll, pitch, yaw), rad."""
    r00, r10, r20 = R[..., 0, 0], R[..., 1, 0], R[..., 2, 0]
    r21, r22 = R[..., 2, 1], R[..., 2, 2]
    r01, r11 = R[..., 0, 1], R[..., 1, 1]
    cp = xp.sqrt(r00 * r00 + r10 * r10)
    pitch = xp.arctan2(-r20, cp)
    lock = cp < 1e-6
    roll = xp.where(lock, 0.0, xp.arctan2(r21, r22))
    yaw = xp.where(lock, xp.arctan2(-r01, r11), xp.arctan2(r10, r00))
    return xp.stack([roll, pitch, yaw], axis=-1)


def frame_to_rpy(n, a, xp=np):
    """Approach n and finger-plane normal a, (..., 3) unit and orthogonal -> (..., 3) rpy."""
    return matrix_to_rpy(frame_matrix(n, a, xp), xp)


def rpy_to_matrix(rpy, xp=np):
    """(..., 3) (roll, pitch, yaw) -> (..., 3, 3) R = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    rpy = xp.asarray(rpy)
    cr, sr = xp.cos(rpy[..., 0]), xp.sin(rpy[..., 0])
    cp, sp = xp.cos(rpy[..., 1]), xp.sin(rpy[..., 1])
    cy, sy = xp.cos(rpy[..., 2]), xp.sin(rpy[..., 2])
    row0 = xp.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=-1)
    row1 = xp.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=-1)
    row2 = xp.stack([-sp, cp * sr, cp * cr], axis=-1)
    return xp.stack([row0, row1, row2], axis=-2)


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


def save_primitives(path: str | os.PathLike, prims: Primitives3D) -> None:
    """Validate and write a primitive set as `.npz` (all keys, optional ones included)."""
    validate_primitives(prims)
    arrays = {k: np.asarray(getattr(prims, k)) for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL}
    with open(path, "wb") as f:  # a file object: numpy must not append ".npz" to the name
        np.savez(f, **arrays)


def load_primitives(path: str | os.PathLike, unit_tol: float = _UNIT_TOL) -> Primitives3D:
    """Read and validate a `.npz` primitive set.

    Raises:
      FileNotFoundError: no such file.
      ValueError: not a readable `.npz`, a required key missing, or invalid contents.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"no primitives file {os.fspath(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        raise ValueError(f"malformed .npz {os.fspath(path)!r}: {e}") from None
    missing = [k for k in PRIMITIVE_REQUIRED if k not in data]
    if missing:
        raise ValueError(f"malformed .npz {os.fspath(path)!r}: missing keys {missing}")
    for k in ("neighbors", "object_id"):  # checked before the int cast would truncate them
        if k in data and data[k].size and data[k].dtype.kind not in "iu":
            raise ValueError(f"malformed .npz {os.fspath(path)!r}: {k} must be integer, "
                             f"got dtype {data[k].dtype}")
    try:
        prims = make_primitives(**{k: data[k] for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL
                                   if k in data})
    except (TypeError, ValueError) as e:
        raise ValueError(f"malformed .npz {os.fspath(path)!r}: {e}") from None
    validate_primitives(prims, unit_tol)
    return prims


# ---------------------------------------------------------------------------- grasps

def make_grasps(pair_i, pair_j, ega, position, rpy, delta, approach, normal, valid) -> Grasps:
    """Build a NumPy `Grasps` with canonical dtypes (int64, float64, bool)."""
    return Grasps(
        pair_i=np.asarray(pair_i, dtype=np.int64).reshape(-1),
        pair_j=np.asarray(pair_j, dtype=np.int64).reshape(-1),
        ega=np.asarray(ega, dtype=np.int64).reshape(-1),
        position=np.asarray(position, dtype=np.float64).reshape(-1, 3),
        rpy=np.asarray(rpy, dtype=np.float64).reshape(-1, 3),
        delta=np.asarray(delta, dtype=np.float64).reshape(-1),
        approach=np.asarray(approach, dtype=np.float64).reshape(-1, 3),
        normal=np.asarray(normal, dtype=np.float64).reshape(-1, 3),
        valid=np.asarray(valid).astype(bool).reshape(-1),
    )


def to_numpy_grasps(grasps: Grasps) -> Grasps:
    return make_grasps(*(np.asarray(getattr(grasps, f)) for f in
                         ("pair_i", "pair_j", "ega", "position", "rpy", "delta",
                          "approach", "normal", "valid")))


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


def save_grasps_csv(path: str | os.PathLike, grasps: Grasps) -> None:
    """Validate and write grasps, one row per hypothesis, header `GRASP_COLUMNS`."""
    g = to_numpy_grasps(grasps)
    validate_grasps(g)
    ints = np.stack([g.pair_i, g.pair_j, g.ega], axis=1)
    floats = np.concatenate([g.position, g.rpy, g.delta[:, None], g.approach, g.normal], axis=1)
    with open(path, "w", newline="") as f:
        f.write(",".join(GRASP_COLUMNS) + "\n")
        if g.m:
            table = np.concatenate([ints.astype(np.float64), floats,
                                    g.valid.astype(np.float64)[:, None]], axis=1)
            fmt = ["%d"] * 3 + ["%.9g"] * 13 + ["%d"]
            np.savetxt(f, table, fmt=fmt, delimiter=",")


def load_grasps_csv(path: str | os.PathLike) -> Grasps:
    """Read and validate a grasp CSV written by `save_grasps_csv` (or by anyone else).

    Columns are found by name (order free, extra columns ignored).

    Raises:
      FileNotFoundError: no such file.
      ValueError: missing columns, non-numeric cells, ragged rows, or invalid grasps.
    """
    if not os.path.exists(path):
        raise FileNotFoundError(f"no grasp CSV {os.fspath(path)!r}")
    with open(path, newline="") as f:
        header = f.readline().strip()
        if not header:
            raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: empty file, no header")
        names = [h.strip() for h in header.split(",")]
        missing = [c for c in GRASP_COLUMNS if c not in names]
        if missing:
            raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: missing columns {missing}")
        body = f.read()
    if body.strip():
        try:
            table = np.loadtxt(body.splitlines(), delimiter=",", ndmin=2, dtype=np.float64)
        except ValueError as e:
            raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: {e}") from None
    else:
        table = np.zeros((0, len(names)))
    if table.shape[1] != len(names):
        raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: {table.shape[1]} values per "
                         f"row, header has {len(names)}")
    col = {c: table[:, names.index(c)] for c in GRASP_COLUMNS}
    for c in ("pair_i", "pair_j", "ega", "valid"):
        v = col[c]
        bad = ~np.isfinite(v) | (v != np.round(v))
        if bad.any():
            raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: column {c} is not "
                             f"integer at rows {_rows(bad)}")
    bad = (col["valid"] != 0) & (col["valid"] != 1)
    if bad.any():
        raise ValueError(f"malformed grasp CSV {os.fspath(path)!r}: valid not 0/1 at rows {_rows(bad)}")
    grasps = make_grasps(
        pair_i=col["pair_i"], pair_j=col["pair_j"], ega=col["ega"],
        position=np.stack([col["x"], col["y"], col["z"]], axis=1),
        rpy=np.stack([col["roll"], col["pitch"], col["yaw"]], axis=1),
        delta=col["delta"],
        approach=np.stack([col["nx"], col["ny"], col["nz"]], axis=1),
        normal=np.stack([col["ax"], col["ay"], col["az"]], axis=1),
        valid=col["valid"] == 1,
    )
    validate_grasps(grasps)
    return grasps
