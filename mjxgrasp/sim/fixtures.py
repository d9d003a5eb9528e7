"""Grasp sets with known geometry, for tests and benchmarks (no vision).

- `object_boxes(sim)`: the world AABB of every object of a compiled scene.
- `mixed_grasps(boxes, n, seed)`: a mixed set around those boxes (rim pinches, inverted and
  wide grasps, side grasps, grasps inside objects, each EGA in empty air), the fixed set on
  which MJX is checked against MuJoCo C and the rollout benchmark runs.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjxgrasp.frames import make_grasps
from mjxgrasp.sim import gripper as G
from mjxgrasp.sim.model import SimModel
from mjxgrasp.sim.protocol import closes
from mjxgrasp.types import EGA1, EGA2, EGA3, EGA4, EGA5, Grasps


def object_boxes(sim: SimModel) -> np.ndarray:
    """(K, 2, 3) world AABB (min, max) of each object's geoms at the model's initial state."""
    m = sim.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    out = []
    for b in sim.object_body:
        pts = []
        for g in np.nonzero(m.geom_bodyid == b)[0]:
            c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            local = c + signs * h
            pts.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
        pts = np.concatenate(pts)
        out.append([pts.min(0), pts.max(0)])
    return np.array(out)


def mixed_grasps(object_boxes: np.ndarray, n: int, seed: int = 0) -> Grasps:
    """A mixed grasp set around axis-aligned object boxes, for benchmarks and agreement tests.

    Args:
      object_boxes: (K, 2, 3) world AABB (min, max corners) of each object [m].
      n: number of grasps.
      seed: numpy Generator seed.
    Returns:
      `Grasps` cycling over kinds: top-down rim pinches (EGA1), inverted grasps at the top
      centre (EGA2), wide grasps around the object (EGA5), side pinches at the top edge
      (EGA3), side EGA4 just below the top edge, grasps inside the object's box (EGA1/3),
      and each EGA in empty air beside the objects; positions jittered by a few mm.
    """
    rng = np.random.default_rng(seed)
    boxes = np.asarray(object_boxes, float)
    k = rng.integers(0, boxes.shape[0], n)
    lo, hi = boxes[k, 0], boxes[k, 1]
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    radius = np.min(half[:, :2], axis=1)
    phi = rng.uniform(0, 2 * np.pi, n)
    radial = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], -1)
    tangent = np.stack([-np.sin(phi), np.cos(phi), np.zeros(n)], -1)
    down = np.tile([0.0, 0.0, -1.0], (n, 1))
    top = centre.copy()
    top[:, 2] = hi[:, 2]
    jit = rng.normal(0, 0.002, (n, 3))
    kind = np.arange(n) % 9
    pos = np.zeros((n, 3))
    app = down.copy()
    nrm = tangent.copy()
    ega = np.full(n, EGA1)
    delta = np.full(n, 0.04)
    # 0: rim pinch from above, 1: EGA2 at the top centre, 2: EGA5 around the object
    wall = 0.004  # rim points sit half a typical wall thickness inside the outline
    pos[kind == 0] = (top + (radius - wall / 2)[:, None] * radial)[kind == 0]
    pos[kind == 1] = (top - [0, 0, 0.005])[kind == 1]
    ega[kind == 1], delta[kind == 1] = EGA2, 0.0
    pos[kind == 2] = (top - [0, 0, 0.02])[kind == 2]
    ega[kind == 2], delta[kind == 2] = EGA5, G.MAX_OPENING
    # 3: side pinch at the top edge (approach radially inward), 4: EGA4 below the edge
    side = kind == 3
    pos[side] = (top + (radius - wall / 2)[:, None] * radial)[side]
    app[side], nrm[side], ega[side] = -radial[side], np.tile([0, 0, 1.0], (side.sum(), 1)), EGA3
    e4 = kind == 4
    pos[e4] = (top + (radius - wall / 2)[:, None] * radial - [0, 0, 0.015])[e4]
    app[e4], nrm[e4], ega[e4], delta[e4] = -radial[e4], tangent[e4], EGA4, 0.0
    # 5: inside the object's box (solid objects: collision), 6-8: empty air beside it
    pos[kind == 5] = centre[kind == 5]
    ega[kind == 5] = np.where(rng.random((kind == 5).sum()) < 0.5, EGA1, EGA3)
    air = kind >= 6
    off = (radius + 0.15)[:, None] * radial
    pos[air] = (centre + off + [0, 0, 0.05])[air]
    ega[air] = rng.choice([EGA1, EGA2, EGA3, EGA4, EGA5], air.sum())
    delta[air] = np.where(closes(ega[air]), np.where(ega[air] == EGA5, G.MAX_OPENING, 0.04), 0.0)
    return make_grasps(pos + jit, app, nrm, ega, delta, orthonormalize=True)
