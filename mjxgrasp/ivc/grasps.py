"""Grasps from the best plane hypotheses (IVC sec. 6, last paragraph).

"The normals of the final plane hypotheses are then defining the approach direction of the
grasp and the smallest eigenvector of the related set of contour points the wrist orientation."

Choices where the paper is silent or cannot be read literally:
- Approach: n = -normal. `Planes.normal` points away from the wireframe's mean (outward), so
  the gripper comes from outside onto the face, moving along +n (types.py).
- Wrist: the smallest eigenvector of coplanar points is the plane normal itself, parallel to
  the approach, which fixes no wrist angle. Read as the smaller IN-PLANE eigenvector e2 (the
  minor axis of the inliers' PCA): the fingers close along e2, across the face's narrow
  extent, as a hand closes across a box lid. In the frame of types.py the closing axis is
  x = a x n, so a = n x e2 (the normal of the plane between the fingers, along the major
  axis e1) gives x = e2 exactly; the rotation columns are (e2, n x e2, n).
- Grasp type: one EGA5-style wide grasp per plane (ERG's EGA5: start fully open, close): the
  plane's two rims along e1 are gripped from outside. Opening `delta_open` = 10 cm, the
  gripper's maximum (mjxgrasp.sim.gripper.MAX_OPENING, GeometryConfig.delta_open).
- Position: the plane centre (the inliers' mean) pushed `depth` along the approach, i.e.
  below the plane into the object, so that the pads close on the object's sides rather than
  over its face. 1.5 cm, the fingertip depth of ERG's EGA4 (GeometryConfig.ega4_eps); the
  fingertips reach a further TIP_EXT = 1 cm (mjxgrasp.sim.gripper).
- valid: False when the plane's narrow extent (`Planes.extent[:, 1]`) plus `clearance`
  exceeds the opening: the open gripper cannot span it. Such grasps are still returned (the
  hypothesis count includes them), as the first paper's pipeline does for undefined frames.
- pair_i = the plane's rank in `Planes` (0 = best supported), pair_j = its seed point p1 (an
  index into the wireframe), so a grasp can be traced to its plane and its seed.
- Only the best `max_grasps` planes (0 = all): the paper shows the five best.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mjxgrasp.frames import make_grasps
from mjxgrasp.ivc.planes import Planes
from mjxgrasp.types import EGA5, Grasps


@dataclasses.dataclass(frozen=True)
class GraspConfig:
    """Parameters of the plane grasps (units in brackets).

    Fields:
      delta_open: [m] initial opening (EGA5 starts fully open), the gripper's maximum.
      depth: [m] the gripper centre sits this far beyond the plane along the approach.
      clearance: [m] required margin between the narrow extent and the opening for `valid`.
      max_grasps: [grasps] grasps for the best this-many planes; 0 = every plane.
      max_rise: [1] with a known `up` direction, a plane is reachable when its approach
        satisfies n . up <= max_rise (sin 10 deg: from above or the side, never from below the
        table: the paper keeps "the best hypothesis with respect to plane support and kinematic
        restrictions"); unreachable planes are passed over.
    """

    delta_open: float = 0.10
    depth: float = 0.015
    clearance: float = 0.0
    max_grasps: int = 5
    max_rise: float = 0.17364817766693033

    def __post_init__(self):
        for name in ("delta_open", "depth", "clearance"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"GraspConfig.{name} must be finite and >= 0 [m], got {v}")
        if not -1.0 <= self.max_rise <= 1.0:
            raise ValueError(f"GraspConfig.max_rise must be in [-1, 1], got {self.max_rise}")
        if not (isinstance(self.max_grasps, (int, np.integer)) and self.max_grasps >= 0):
            raise ValueError(f"GraspConfig.max_grasps must be an int >= 0, got {self.max_grasps!r}")

    def replace(self, **overrides: Any) -> GraspConfig:
        """A validated copy with some fields changed; unknown names are a ValueError."""
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown GraspConfig field(s) {unknown}; valid: {sorted(names)}")
        return dataclasses.replace(self, **overrides)


def default_config() -> GraspConfig:
    """The locked defaults."""
    return GraspConfig()


def plane_grasps(planes: Planes, cfg: GraspConfig | None = None, up=None) -> Grasps:
    """One EGA5-style grasp per plane, best supported first.

    Args:
      planes: Planes from `mjxgrasp.ivc.planes.find_planes` (sorted by support).
      cfg: GraspConfig; `default_config()` if None.
      up: (3,) unit vector away from the table (world frame of the planes), or None when
        unknown: then every plane counts as reachable.
    Returns:
      NumPy Grasps for the best min(reachable, max_grasps) reachable planes (all of them when
      max_grasps = 0): approach n = -normal, closing axis e2 (minor in-plane eigenvector),
      a = n x e2, position centre + depth n, delta = delta_open, ega = EGA5, pair_i = the
      plane's rank in `planes`, pair_j = its seed.
    Raises:
      ValueError: planes with inconsistent shapes or non-finite normals/centres/eigenvectors.

    Example:
      >>> grasps = plane_grasps(find_planes(pts, contour, prob, is_max, rng=0))
      >>> mjxgrasp.io.validate_grasps(grasps)
    """
    cfg = cfg or default_config()
    normal = np.asarray(planes.normal, np.float64)
    q = normal.shape[0] if normal.ndim == 2 else -1
    fields = {"normal": (q, 3), "centre": (q, 3), "eigenvectors": (q, 3, 3), "extent": (q, 2),
              "seed": (q,)}
    for name, shape in fields.items():
        got = np.shape(getattr(planes, name))
        if q < 0 or got != shape:
            raise ValueError(f"Planes.{name} must have shape {shape} (Q planes), got {got}")
    rank = np.arange(q)
    if up is not None and q:
        u = np.asarray(up, np.float64).reshape(3)
        rank = rank[(-normal @ (u / np.linalg.norm(u))) <= cfg.max_rise]
    if cfg.max_grasps:
        rank = rank[:cfg.max_grasps]
    normal = normal[rank]
    centre = np.asarray(planes.centre, np.float64)[rank]
    vec = np.asarray(planes.eigenvectors, np.float64)[rank]
    for name, arr in (("normal", normal), ("centre", centre), ("eigenvectors", vec)):
        bad = ~np.isfinite(arr).all(axis=tuple(range(1, arr.ndim)))
        if bad.any():
            rows = np.flatnonzero(bad).tolist()
            raise ValueError(f"Planes.{name} is not finite at planes {rows}")
    n = -normal
    e2 = vec[:, :, 1]
    e2 = e2 - np.sum(e2 * n, axis=1, keepdims=True) * n  # exactly in-plane (PCA is already)
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    a = np.cross(n, e2)
    valid = np.asarray(planes.extent, np.float64)[rank, 1] + cfg.clearance <= cfg.delta_open
    return make_grasps(centre + cfg.depth * n, n, a, EGA5, cfg.delta_open,
                       pair_i=rank, pair_j=np.asarray(planes.seed)[rank], valid=valid)
