"""Typed data passed between the pipeline stages.

Every bundle is a frozen dataclass registered as a JAX pytree, so it can cross `jax.jit`,
`jax.vmap` and `jax.lax.scan` boundaries unchanged. Array fields hold either `numpy` or
`jax.numpy` arrays; the stage that produces a bundle says which. Shapes use `N` for primitives,
`K` for neighbour slots, `G` for groups and `M` for grasps. Units are SI (metres, radians) and
pixels for image coordinates.

Conventions fixed here (docs/readings.md secs. 1 and 5):
- A 2D orientation `theta` is in [0, pi): an edge has no direction in the image.
- Colours are RGB in [0, 1]; `color[:, 0]` is the left side of the primitive, `color[:, 1]`
  the middle, `color[:, 2]` the right. "Left" is the side of the image normal
  `(-sin theta, cos theta)` rotated +90 deg from the orientation vector `(cos theta, sin theta)`
  in image coordinates (x right, y down): i.e. the side where the 2D cross product
  `orient x (p - x) > 0`.
- A grasp frame is `(p, n, a)`: `p` the gripper centre (between the fingertips), `n` the unit
  approach direction (the gripper moves along `+n` towards the object), `a` the unit normal of the
  plane between the fingers. The fingers close along the line of `n x a`. The gripper's rotation
  matrix has columns `(a x n, a, n)` (x = closing axis, y = a, z = approach; `(n x a, a, n)` would be a
  mirror, determinant -1), and `(roll, pitch, yaw)` are the extrinsic x-y-z Euler angles of that
  matrix: `R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`.
- `delta` is the initial finger opening in metres (distance between the pads).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax

Array = Any  # numpy.ndarray or jax.Array

# Elementary grasping actions (ERG sec. V). Integer codes used in every table.
EGA1, EGA2, EGA3, EGA4, EGA5 = 1, 2, 3, 4, 5
EGA_NAMES = {EGA1: "EGA1", EGA2: "EGA2", EGA3: "EGA3", EGA4: "EGA4", EGA5: "EGA5"}

# Reinforcement codes (ERG sec. V, docs/readings.md sec. 6). Integer codes used in every table.
R_G, R_FE, R_FL, R_FT, R_FH, R_FC, R_OVERFLOW, R_UNSTABLE = 0, 1, 2, 3, 4, 5, 6, 7
R_NOT_RUN = -1  # a grasp never executed (valid == 0: its pair defines no frame)
# the codes an executed grasp gets, in the order of every table's code columns
EXECUTED_CODES = (R_G, R_FE, R_FL, R_FT, R_FH, R_FC, R_OVERFLOW, R_UNSTABLE)
CODE_NAMES = {
    R_G: "R_g",
    R_FE: "R_fe",
    R_FL: "R_fl",
    R_FT: "R_ft",
    R_FH: "R_fh",
    R_FC: "R_fc",
    R_OVERFLOW: "overflow",
    R_UNSTABLE: "unstable",
    R_NOT_RUN: "not_run",
}


@dataclasses.dataclass(frozen=True)
class GripperDims:
    """The parallel gripper's geometry [m], for the stages that reason about it without the
    simulator (the learned ranking's clearance features); `mjxgrasp.sim.gripper` builds the
    MuJoCo gripper from these same numbers.

    Fields:
      finger_half: half thickness (along the closing axis), half width (along a), half length
        (along n) of a finger box.
      tip_ext: the fingertips reach this far past the grasp centre p along +n.
      max_opening: pad-to-pad distance when fully open.
      palm_half: the palm box's half extents (closing axis, a, n); it spans both fingers.
    """

    finger_half: tuple = (0.005, 0.010, 0.025)
    tip_ext: float = 0.010
    max_opening: float = 0.100
    palm_half: tuple = (0.065, 0.015, 0.010)


GRIPPER = GripperDims()


def _pytree(cls):
    """Frozen dataclass registered as a pytree; fields marked static=True are metadata."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    data, meta = [], []
    for f in dataclasses.fields(cls):
        (meta if f.metadata.get("static", False) else data).append(f.name)
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def take(bundle, idx):
    """The same bundle (Grasps, Outcomes, ...) with rows `idx` of every field, as numpy arrays."""
    import numpy as np

    return type(bundle)(**{f.name: np.asarray(getattr(bundle, f.name))[idx]
                           for f in dataclasses.fields(bundle)})


def concat(parts):
    """One bundle from a non-empty list of bundles of the same type, rows concatenated (numpy)."""
    import numpy as np

    first = parts[0]
    return type(first)(**{f.name: np.concatenate([np.asarray(getattr(p, f.name)) for p in parts])
                          for f in dataclasses.fields(first)})


def static(default=dataclasses.MISSING):
    """A dataclass field that is pytree metadata (hashable, not traced)."""
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata={"static": True})
    return dataclasses.field(default=default, metadata={"static": True})


@_pytree
class Primitives2D:
    """Sparse multi-modal 2D primitives of one image (ERG sec. IV, Fig. 1f).

    Fields:
      xy: (N, 2) float, pixel position (x right, y down).
      theta: (N,) float, orientation in [0, pi) rad.
      phase: (N,) float, contrast transition in (-pi, pi] rad: 0 bright line, pi dark line,
        +-pi/2 step edges (sign = polarity of the step across the normal).
      color: (N, 3, 3) float, RGB in [0, 1] of the left, middle and right side.
      flow: (N, 2) float, optical flow in px/frame (zeros when one frame only).
      neighbors: (N, K) int, indices of collinear neighbours in this image, -1 padded.
      contour_id: (N,) int, index of the image contour the primitive was sampled on.
    """

    xy: Array
    theta: Array
    phase: Array
    color: Array
    flow: Array
    neighbors: Array
    contour_id: Array


@_pytree
class Primitives3D:
    """Spatial primitives with their left-image 2D parents (ERG sec. IV; the `.npz` format).

    Fields:
      position: (N, 3) float, Lambda, metres (scene/world frame, or the left camera frame for a
        user's images).
      direction: (N, 3) float, Theta, unit edge direction (sign arbitrary).
      phase: (N,) float, Omega, rad.
      color: (N, 3, 3) float, (c_l, c_m, c_r) RGB in [0, 1].
      xy: (N, 2) float, pixel position of the left-image 2D primitive.
      theta: (N,) float, orientation in [0, pi) rad of the left-image 2D primitive.
      neighbors: (N, K) int, collinear 2D neighbours (indices into this set), -1 padded; K may
        be 0 when unknown (grouping then uses the radius rule on `xy`).
      object_id: (N,) int, ground-truth object index, -1 for background/unknown.
      viewpoint: (3,) float, centre of the left camera in the same frame as `position` (zeros
        when positions are in the left camera frame). Plane normals are oriented toward it.
    """

    position: Array
    direction: Array
    phase: Array
    color: Array
    xy: Array
    theta: Array
    neighbors: Array
    object_id: Array
    viewpoint: Array

    @property
    def n(self) -> int:
        return int(self.position.shape[0])


@_pytree
class Relations:
    """Second-order relations over all primitive pairs (ERG sec. IV, docs/readings.md sec. 2).

    Fields:
      cop: (N, N) float in [0, 1], co-planarity (1 = coplanar), computed in 3D.
      col: (N, N) float in [0, 1], collinearity, computed on the 2D parents.
      coc: (N, N) float in [0, 1], co-colority of the facing sides, computed in 2D.
      plane_ok: (N, N) bool, False where the pair defines no plane (both primitives on the
        joining line, or coincident points); such pairs yield no grasp.
    """

    cop: Array
    col: Array
    coc: Array
    plane_ok: Array


@_pytree
class Groups:
    """Collinear grouping (ERG sec. V.B.1, docs/readings.md sec. 3).

    Fields:
      small: (N, K+1) int, small group of each primitive: itself first, then its collinear
        neighbours, -1 padded.
      large: (N,) int, large group label in [0, G), -1 for primitives dropped (group too small).
      size: (G,) int, number of primitives in each large group.
    """

    small: Array
    large: Array
    size: Array

    @property
    def n_groups(self) -> int:
        return int(self.size.shape[0])


@_pytree
class Grasps:
    """Grasp hypotheses (ERG sec. V.A): EGA(x, y, z, roll, pitch, yaw, delta) plus the frame.

    Fields:
      pair_i, pair_j: (M,) int, the primitive pair that produced the grasp (for EGA1/3/4 the
        gripper sits at primitive `pair_i`).
      ega: (M,) int in 1..5.
      position: (M, 3) float, gripper centre `p`, metres.
      rpy: (M, 3) float, roll, pitch, yaw in rad (see module docstring).
      delta: (M,) float, initial finger opening, metres.
      approach: (M, 3) float, unit approach direction `n`.
      normal: (M, 3) float, unit `a`, normal of the plane between the fingers.
      valid: (M,) bool, False for a hypothesis whose frame is undefined (degenerate pair); it
        is counted (Table II counts every generated hypothesis) but never executed.
    """

    pair_i: Array
    pair_j: Array
    ega: Array
    position: Array
    rpy: Array
    delta: Array
    approach: Array
    normal: Array
    valid: Array

    @property
    def m(self) -> int:
        return int(self.ega.shape[0])


@_pytree
class Outcomes:
    """Result of executing grasps in simulation (docs/readings.md sec. 6).

    Fields:
      code: (M,) int, reinforcement code R_G/R_FE/R_FL/R_FT/R_FH/R_FC (the paper's, decided by
        the end of the dwell: R_g is "no failure fired", not a lift; `sim.outcomes`), or
        R_OVERFLOW when the contact buffer overflowed, or R_UNSTABLE when the simulation diverged (NaN/huge
        accelerations; outcome not trusted either way), or R_NOT_RUN (-1) for a grasp not
        executed.
      held: (M,) bool, the stricter physical success, a subset of R_g: code R_g AND an object
        was lifted and still held between the fingers after the hold phase.
      lifted: (M,) bool, an object ended lifted and held between the fingers, whatever the
        code (an open-loop approach may go on after an early contact and still lift the
        object: such a grasp is R_fe and `lifted`, never `held`). False for a grasp whose
        rollout was stopped early (`steps` < the protocol's steps): not measured there
        (`sim.outcomes.as_recorded` / `measured`; outputs leave it empty).
      rise: (M,) float, height gained by the lifted object [m] (0 if none; NaN where not
        measured, after `as_recorded`).
      opening: (M,) float, final pad-to-pad opening [m] (after the last simulated step; the
        finger joints' sum clipped to 0 .. the maximum opening; NaN where not measured, after
        `as_recorded`).
      object_index: (M,) int, which scene object ended between the fingers, -1 if none.
      executed: (M,) bool, False for grasps not run (valid == False; code is then -1).
      steps: (M,) int, protocol steps simulated: all of them, or fewer where the engine stopped
        a grasp whose code was already decided (an early contact, `early_exit`).
    """

    code: Array
    held: Array
    lifted: Array
    rise: Array
    opening: Array
    object_index: Array
    executed: Array
    steps: Array


@_pytree
class RolloutSummary:
    """What a rollout keeps of its trajectory: a few values per grasp (docs/readings.md sec. 6).

    Folded step by step by `mjxgrasp.sim.outcomes.update` (the MJX scan carries it; the C
    backend folds its recorded sensordata) and turned into codes by `outcomes.finalize`.
    Shapes: batch shape B first, K objects; step indices are protocol steps, NEVER (2**30)
    when the event did not happen.

    Fields:
      touch_fe: B, max whole-gripper touch [N] before the target pose.
      fe_first: B int, first step with whole-gripper touch > f_contact before the target pose.
      overflow_first: B int, first step whose contacts may be incomplete.
      unstable_first: B int, first step at which the simulation diverged.
      side: B, max outer-side touch [N] over the dwell (after the fingers opened/closed).
      opening_grasp: B, opening at the end of the dwell [m].
      obj_z_pre: B + (K,), object heights at the end of the dwell [m].
      rel_hold0: B + (K, 3), the gripper centre in each object's frame at the start of the
        hold [m] (a grasp point that stays put in the object frame has not slipped, even if
        the object swings about it).
      obj_z_end: B + (K,), object heights at the last step [m].
      rel_end: B + (K, 3), the gripper centre in each object's frame at the last step [m].
      grip_hold: B, number of hold steps with both fingers touching (> f_contact).
      opening_end: B, opening after the latest step folded in [m].
      steps: B int, protocol steps folded in (fewer than the protocol's after an early exit).
    """

    touch_fe: Array
    fe_first: Array
    overflow_first: Array
    unstable_first: Array
    side: Array
    opening_grasp: Array
    obj_z_pre: Array
    rel_hold0: Array
    obj_z_end: Array
    rel_end: Array
    grip_hold: Array
    opening_end: Array
    steps: Array



@_pytree
class WorldState:
    """Where the scene's objects are when a grasp starts (the world an execution starts from).

    An engine puts every object where this says (`mjxgrasp.sim.state.joints`), the gripper at
    the grasp's pre-grasp pose at rest, everything else as `mj_resetData` leaves it (time 0,
    a cold solver warm start), and runs the protocol from there. K objects, in the order of
    `SimModel.object_names`; each object is one free body.

    Fields:
      obj_pos: (K, 3) float, object body position in the world frame [m] (its free joint).
      obj_quat: (K, 4) float, object body orientation, unit quaternion (w, x, y, z).
      obj_vel: (K, 6) float, free-joint velocity: linear [m/s] in the world frame, then
        angular [rad/s] in the body frame (MuJoCo's free-joint `qvel`).
      removed: (K,) bool, objects taken off the table: an engine puts them in the store out of
        reach (`mjxgrasp.sim.state.STORE`, at rest, upright) whatever their pose says.
    """

    obj_pos: Array
    obj_quat: Array
    obj_vel: Array
    removed: Array

    @property
    def k(self) -> int:
        return int(self.removed.shape[0])
