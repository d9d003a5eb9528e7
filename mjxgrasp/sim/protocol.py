"""The grasp-execution protocol shared by both engines: configuration, phases, open-loop controls.

A grasp is executed open loop, so MuJoCo's C `mujoco.rollout` can run exactly the controls
that the MJX scan computes step by step. One function, `controls`, gives the control vector
at step(s) `t`; the MJX rollout calls it on a traced scalar step, the C backend on the whole
step range at once. Both get bit-identical float64 controls up to the float32 cast of MJX.

Phases (step counts from `SimConfig`, dt = `SimConfig.dt`):
  approach  the base target moves from the pre-grasp pose `p - L n` to `p` (smoothstep),
            orientation fixed at the grasp's rpy, fingers at the initial opening `delta`;
  settle    target at `p`; the end of settle is "reaching the target pose" (R_fe before it);
  grasp     the finger targets ramp from delta/2 to past the closed (EGA1/3/5) or open
            (EGA2/4) joint limit, so blocked fingers squeeze with the clipped grip force;
  dwell     finger targets held;
  lift      the base target rises `lift_height` along world +z;
  hold      everything held; slip is measured over this phase.

Choices where the paper is silent (the robot of the paper is not modelled):
- pre-grasp distance L = 0.10 m, lift 0.10 m (the brief); approach, closing and lift take
  0.12 s each (smoothstep), settle and dwell 0.06 s, hold 0.12 s: 0.60 s in all;
- timestep 4 ms with `solref` = 2 dt (SPEC section 9: contacts must be stiff for a pinch),
  Newton with 6 iterations and 6 line-search steps: 150 steps a grasp. In the C engine, on
  180 mixed cup grasps, 99.4% of the codes agree with a fine reference (dt 2 ms, 30
  iterations, slower 0.72 s phases). At 5 ms (120 steps) C still agrees 97.8%, but MJX's
  fingers squeeze through the 4 mm cup wall in 2 of 58 rim pinches (R_fl where C holds);
  shorter lifts or holds drop rim pinches (the cup slips); fewer iterations lose 1-2%.
- `impratio` 1: with elliptic cones, impratio >= 3 made the Newton solver blow up pinched
  cups at < 20 line-search iterations (cup thrown metres away); at 1 the hold slip of a rim
  pinch is 2-7 mm, so `slip_max` (2 cm) separates held from slipping out.
- outcome thresholds (see `mjxgrasp.sim.outcomes`) sit well away from the values that the
  physical cases produce, so that small engine differences do not flip a code.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import numpy as np

from mjxgrasp.sim import gripper as G
from mjxgrasp.types import EGA1, EGA2, EGA3, EGA4, EGA5, Grasps


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Every number of grasp execution: physics options, phase timing, outcome thresholds.

    Fields (units in brackets):
      dt: [s] timestep.
      iterations, ls_iterations: [1] constraint solver (Newton) and line-search iterations.
      impratio: [1] friction-to-normal impedance ratio (elliptic cones; against creep).
      max_geom_pairs: [pairs] MJX broadphase: at most this many closest geom pairs per
        collision function are tested (-1 = all). Dropped pairs that might touch are
        reported as R_OVERFLOW, never silently ignored.
      max_contact_points: [contacts] MJX: at most this many contacts per condim (-1 = all);
        the most penetrating are kept, so if fewer penetrate none is lost; a step where all
        slots penetrate is reported (R_OVERFLOW). 48 covers ~97% of the mixed cup set in C.
      table_contacts: 'base' (only object parts touching the table at rest collide with it,
        fewer MJX contacts) or 'all' (see `mjxgrasp.sim.objects`).
      approach_dist: [m] pre-grasp distance L back along n.
      t_approach, t_settle, t_grasp, t_dwell, t_lift, t_hold: [s] phase durations.
      lift_height: [m] lift along world +z.
      f_contact: [N] touch force that counts as a contact (R_fe, EGA4 side contact).
      closed_max: [m] opening below which the gripper is "fully closed" (R_fl).
      delta_min: [m] Delta_min of the paper: a pinch halted wider than this is R_ft.
      open_min: [m] opening above which the gripper is "fully open" (R_fh).
      lift_frac: [1] the object must rise at least lift_frac * lift_height to count as held.
      slip_max: [m] largest object displacement relative to the gripper during the hold.
    """

    dt: float = 0.004
    iterations: int = 6
    ls_iterations: int = 6
    impratio: float = 1.0
    max_geom_pairs: int = -1
    max_contact_points: int = 48
    table_contacts: str = "base"
    approach_dist: float = 0.10
    t_approach: float = 0.12
    t_settle: float = 0.06
    t_grasp: float = 0.12
    t_dwell: float = 0.06
    t_lift: float = 0.12
    t_hold: float = 0.12
    lift_height: float = 0.10
    f_contact: float = 0.5
    closed_max: float = 0.0015
    delta_min: float = 0.020
    open_min: float = 0.095
    lift_frac: float = 0.5
    slip_max: float = 0.020

    def steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.dt)))

    @property
    def phase_ends(self) -> tuple[int, int, int, int, int, int]:
        """Cumulative end step (exclusive) of approach, settle, grasp, dwell, lift, hold."""
        ends, t = [], 0
        for s in (self.t_approach, self.t_settle, self.t_grasp, self.t_dwell, self.t_lift,
                  self.t_hold):
            t += self.steps(s)
            ends.append(t)
        return tuple(ends)

    @property
    def n_steps(self) -> int:
        return self.phase_ends[-1]


def default_config() -> SimConfig:
    return SimConfig()


def replace(cfg: SimConfig, overrides: Mapping[str, Any]) -> SimConfig:
    """Apply a flat `{name: value}` dict (values may be strings from the command line)."""
    fields = {f.name: f for f in dataclasses.fields(cfg)}
    out = {}
    for k, v in overrides.items():
        if k not in fields:
            raise ValueError(f"unknown sim setting {k!r}; known: {sorted(fields)}")
        typ = type(getattr(cfg, k))
        try:
            out[k] = typ(v)
            if k == "table_contacts" and out[k] not in ("all", "base"):
                raise ValueError
        except (TypeError, ValueError):
            raise ValueError(f"sim setting {k}={v!r} is not a {typ.__name__}") from None
    return dataclasses.replace(cfg, **out)


# -- controls ---------------------------------------------------------------------------------


def closes(ega, xp=np):
    """True where the EGA closes the fingers (EGA1/3/5), False where it opens (EGA2/4)."""
    return (ega == EGA1) | (ega == EGA3) | (ega == EGA5)


def _ramp(t, start, end, xp):
    u = xp.clip((t - start) / float(max(end - start, 1)), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def controls(t, position, approach, rpy, delta, ega, cfg: SimConfig, xp=np):
    """Control vector(s) of the gripper at step(s) `t`, in `gripper.ACTUATORS` order.

    Args:
      t: step index, any shape broadcastable against the batch shape B of the grasp arrays.
      position: B + (3,) gripper centre p [m]; approach: B + (3,) unit n; rpy: B + (3,) [rad];
      delta: B initial opening [m]; ega: B int.
      xp: numpy or jax.numpy.
    Returns:
      broadcast(B, t.shape) + (8,) controls: base (x, y, z, yaw, pitch, roll), fingers (l, r).
    """
    e_app, e_set, e_grasp, e_dwell, e_lift, _ = cfg.phase_ends
    t = xp.asarray(t)
    s_app = _ramp(t, 0, e_app, xp)[..., None]
    s_grasp = _ramp(t, e_set, e_grasp, xp)
    s_lift = _ramp(t, e_dwell, e_lift, xp)
    pre = position - cfg.approach_dist * approach
    pos = pre + s_app * (position - pre)
    pos = pos + xp.stack([0.0 * s_lift, 0.0 * s_lift, cfg.lift_height * s_lift], axis=-1)
    half0 = xp.clip(delta, 0.0, G.MAX_OPENING) / 2.0
    goal = xp.where(closes(ega, xp), -G.FINGER_OVERDRIVE, G.MAX_OPENING / 2 + G.FINGER_OVERDRIVE)
    q = half0 + s_grasp * (goal - half0)
    ang = xp.broadcast_to(rpy[..., ::-1], pos.shape)  # (yaw, pitch, roll) joint order
    return xp.concatenate([pos, ang, q[..., None], q[..., None]], axis=-1)


def initial_base(position, approach, rpy, delta, cfg: SimConfig, xp=np):
    """Initial base joints B + (6,) and finger joints B + (2,) of each grasp."""
    pre = position - cfg.approach_dist * approach
    half0 = xp.clip(delta, 0.0, G.MAX_OPENING) / 2.0
    return (xp.concatenate([pre, rpy[..., ::-1]], axis=-1),
            xp.stack([half0, half0], axis=-1))


# -- a mixed grasp set from scene geometry (benchmarks and tests; no vision) -------------------


def make_grasps(position, approach, normal, ega, delta, valid=None) -> Grasps:
    """Build numpy `Grasps` from frames (a is re-orthogonalised against n; rpy from
    `mjxgrasp.io.frame_to_rpy`); pair indices are the row numbers."""
    from mjxgrasp import io

    position = np.asarray(position, float).reshape(-1, 3)
    approach = np.asarray(approach, float).reshape(-1, 3)
    normal = np.asarray(normal, float).reshape(-1, 3)
    m = position.shape[0]
    approach = approach / np.linalg.norm(approach, axis=-1, keepdims=True)
    normal = normal - np.sum(normal * approach, -1, keepdims=True) * approach
    normal = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    return io.make_grasps(
        pair_i=np.arange(m), pair_j=np.arange(m), ega=np.broadcast_to(ega, (m,)),
        position=position, rpy=io.frame_to_rpy(approach, normal), delta=np.broadcast_to(delta, (m,)),
        approach=approach, normal=normal, valid=np.ones(m, bool) if valid is None else valid)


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
    return make_grasps(pos + jit, app, nrm, ega, delta)
