"""Gripper frames: rotation matrices, roll-pitch-yaw angles, and the one `Grasps` constructor.

Written once over an array module `xp` (NumPy by default; `mjxgrasp.erg.egas` passes
`jax.numpy`), so the NumPy reference and the jitted JAX code run the same source.

Rotation convention (`mjxgrasp.types`): the gripper's z axis is the approach n, its y axis is
the finger-plane normal a, and (roll, pitch, yaw) are extrinsic x-y-z angles,
R = Rz(yaw) @ Ry(pitch) @ Rx(roll). The x axis is the closing axis. types.py names the
closing line c = n x a; a matrix with columns (n x a, a, n) has determinant -1, so R's first
column is x = a x n = -c (the same line, the fingers are symmetric), which makes R a proper
rotation. At pitch = +-90 deg (gimbal lock) roll is set to 0 and yaw carries the rotation.
"""

from __future__ import annotations

import numpy as np

from mjxgrasp.types import Grasps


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


def pose_matrix(g: Grasps) -> np.ndarray:
    """(M, 4, 4) world pose of each grasp's gripper frame: rotation columns (a x n, a, n), origin
    at the gripper centre p."""
    R = frame_matrix(np.asarray(g.approach, float), np.asarray(g.normal, float))
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = np.asarray(g.position, float)
    T[..., 3, 3] = 1.0
    return T


def make_grasps(position, approach, normal, ega, delta, *, rpy=None, pair_i=None, pair_j=None,
                valid=None, orthonormalize: bool = False) -> Grasps:
    """The one constructor of NumPy `Grasps` (canonical dtypes int64, float64, bool).

    Args:
      position: (M, 3) gripper centres p [m]; approach: (M, 3) unit n; normal: (M, 3) unit a.
      ega: (M,) or scalar EGA type; delta: (M,) or scalar initial opening [m].
      rpy: (M, 3) angles of the (a x n, a, n) frame; computed from n and a when None.
      pair_i, pair_j: (M,) primitive pair (default: the row numbers).
      valid: (M,) bool (default all True).
      orthonormalize: normalise n and re-orthogonalise a against it first (hand-made frames).
    """
    position = np.asarray(position, np.float64).reshape(-1, 3)
    approach = np.asarray(approach, np.float64).reshape(-1, 3)
    normal = np.asarray(normal, np.float64).reshape(-1, 3)
    m = position.shape[0]
    if orthonormalize:
        approach = approach / np.linalg.norm(approach, axis=-1, keepdims=True)
        normal = normal - np.sum(normal * approach, -1, keepdims=True) * approach
        normal = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    rows = np.arange(m)
    return Grasps(
        pair_i=np.asarray(rows if pair_i is None else pair_i, np.int64).reshape(-1),
        pair_j=np.asarray(rows if pair_j is None else pair_j, np.int64).reshape(-1),
        ega=np.broadcast_to(np.asarray(ega, np.int64), (m,)).copy(),
        position=position,
        rpy=(frame_to_rpy(approach, normal) if rpy is None
             else np.asarray(rpy, np.float64).reshape(-1, 3)),
        delta=np.broadcast_to(np.asarray(delta, np.float64), (m,)).copy(),
        approach=approach,
        normal=normal,
        valid=(np.ones(m, bool) if valid is None
               else np.broadcast_to(np.asarray(valid).astype(bool), (m,)).copy()),
    )


def to_numpy(g: Grasps) -> Grasps:
    """Any `Grasps` (JAX or NumPy arrays) as NumPy with canonical dtypes."""
    return make_grasps(g.position, g.approach, g.normal, g.ega, g.delta, rpy=g.rpy,
                       pair_i=g.pair_i, pair_j=g.pair_j, valid=g.valid)
