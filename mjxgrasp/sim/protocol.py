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
- timestep 4 ms with `solref` = 2 dt (docs/readings.md sec. 9: contacts must be stiff for a pinch),
  Newton with 6 iterations and 6 line-search steps: 150 steps a grasp. In the C engine, on
  180 mixed cup grasps, 99.4% of the codes agree with a fine reference (dt 2 ms, 30
  iterations, slower 0.72 s phases). At 5 ms (120 steps) C still agrees 97.8%, but MJX's
  fingers squeeze through the 4 mm cup wall in 2 of 58 rim pinches (R_fl where C holds);
  shorter lifts or holds drop rim pinches (the cup slips); fewer iterations lose 1-2%.
- a scene holding a scene-file object (a mesh: `meshes.mesh_kind`) gets at least
  `mesh_ls_iterations` (10) line-search steps. With 6, the Newton solve of a light mesh body
  (blob_2: 110 g, one 32-vertex hull) landing spinning on the table on one vertex contact
  ran out of line-search steps (it needed 7) and stopped after its first iteration,
  gradient 260 where a second iteration reaches 1e-13: the step multiplied the body's energy
  by 43 (7 -> 249 rad/s) and it diverged (mjWARN_BADQACC) at a later landing. Each of the 5
  divergences in 60 000 grasps on the mesh clutter of `examples/novel/` (0 in 40 000 on the
  built-in scenes) began at the first step where a line search hit the cap (the body thrown
  at once: 13-48 m/s, or 249 rad/s); 8 steps removed each of the 5 and 10 gave 0 in
  60 000 (benchmarks/mesh_stability.py). The cap costs nothing where a line search
  converges sooner; scenes of the built-in objects keep 6 (models and results unchanged).
- `impratio` 1: with elliptic cones, impratio >= 3 made the Newton solver blow up pinched
  cups at < 20 line-search iterations (cup thrown metres away); at 1 the hold slip of a rim
  pinch is 2-7 mm, so `slip_max` (2 cm) separates held from slipping out.
- outcome thresholds (see `mjxgrasp.sim.outcomes`) sit well away from the values that the
  physical cases produce, so that small engine differences do not flip a code.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.sim import gripper as G
from mjxgrasp.types import EGA1, EGA3, EGA5


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Every number of grasp execution: physics options, phase timing, outcome thresholds.

    Fields (units in brackets):
      dt: [s] timestep.
      iterations, ls_iterations: [1] constraint solver (Newton) and line-search iterations.
      mesh_ls_iterations: [1] line-search iterations of a scene holding a mesh object
        (`mjxgrasp.scene.meshes.mesh_kind`): it gets max(ls_iterations, mesh_ls_iterations);
        scenes of the built-in objects get ls_iterations (module docstring).
      impratio: [1] friction-to-normal impedance ratio (elliptic cones; against creep).
      max_geom_pairs: [pairs] MJX broadphase: at most this many closest geom pairs per
        collision function are tested (-1 = all). Dropped pairs that might touch are
        reported as R_OVERFLOW, never silently ignored.
      max_contact_points: [contacts] MJX: at most this many contacts per condim (-1 = all);
        the most penetrating are kept, so if fewer penetrate none is lost; a step where all
        slots penetrate is reported (R_OVERFLOW). 48 covers ~97% of the mixed cup set in C.
      mjx_contact_timeconst: [s] MJX only: the contact solref time constant of every geom in
        the MJX model (0 = the C model's, 2 dt). MJX's box-box collider reports deeper
        penetrations than C's for the same poses (benchmarks/NOTES_mjx_held.md); a softer
        MJX contact is the MJX-side knob that leaves the C engine unchanged.
      mjx_box_depth: 'mjx' (MJX's own box-box contact depth) or 'sat' (MJX only: no box-box
        contact point deeper than the boxes' overlap along the contact normal, as MuJoCo C
        reports it; `mjxgrasp.sim.mjx_box_depth`). The C engine is unchanged by either.
      table_contacts: 'base' (only object parts touching the table at rest collide with it,
        fewer MJX contacts) or 'all' (see `mjxgrasp.scene.objects`).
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
    mesh_ls_iterations: int = 10
    impratio: float = 1.0
    max_geom_pairs: int = -1
    max_contact_points: int = 48
    mjx_contact_timeconst: float = 0.0
    mjx_box_depth: str = "mjx"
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

    def __post_init__(self):
        if self.mjx_box_depth not in ("mjx", "sat"):
            raise ValueError(f"mjx_box_depth must be 'mjx' or 'sat', got {self.mjx_box_depth!r}")
        if self.table_contacts not in ("all", "base"):
            raise ValueError(f"table_contacts must be 'all' or 'base', got {self.table_contacts!r}")
        for name in ("dt", "t_approach", "t_settle", "t_grasp", "t_dwell", "t_lift", "t_hold"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)}")
        for name in ("iterations", "ls_iterations", "mesh_ls_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("max_geom_pairs", "max_contact_points"):
            if getattr(self, name) < -1:
                raise ValueError(f"{name} must be -1 (no limit) or >= 0, got {getattr(self, name)}")
        for name in ("impratio", "mjx_contact_timeconst", "approach_dist", "lift_height", "f_contact", "closed_max",
                     "delta_min", "open_min", "lift_frac", "slip_max"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    def steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.dt)))

    @property
    def phases(self) -> "Phases":
        """End step (exclusive) of each protocol phase."""
        ends, t = [], 0
        for s in (self.t_approach, self.t_settle, self.t_grasp, self.t_dwell, self.t_lift,
                  self.t_hold):
            t += self.steps(s)
            ends.append(t)
        return Phases(*ends)

    @property
    def n_steps(self) -> int:
        return self.phases.hold


@dataclasses.dataclass(frozen=True)
class Phases:
    """Cumulative end step (exclusive) of each phase: the phase `grasp` runs from step
    `settle` to step `grasp - 1`. `settle` is "reaching the target pose" (R_fe before it)."""

    approach: int
    settle: int
    grasp: int
    dwell: int
    lift: int
    hold: int


def default_config() -> SimConfig:
    return SimConfig()


# -- controls ---------------------------------------------------------------------------------


def closes(ega):
    """True where the EGA closes the fingers (EGA1/3/5), False where it opens (EGA2/4)."""
    return (ega == EGA1) | (ega == EGA3) | (ega == EGA5)


def _ramp(t, start, end, xp):
    u = xp.clip((t - start) / float(max(end - start, 1)), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def ramps(t, cfg: SimConfig, xp=np):
    """The protocol's three smoothstep ramps at step(s) `t`: t.shape + (3,) = (approach, grasp,
    lift), each 0 before its phase and 1 after it."""
    ph = cfg.phases
    t = xp.asarray(t)
    return xp.stack([_ramp(t, 0, ph.approach, xp), _ramp(t, ph.settle, ph.grasp, xp),
                     _ramp(t, ph.dwell, ph.lift, xp)], axis=-1)


N_TERMS = 11  # control_terms' last axis


def control_terms(position, approach, rpy, delta, ega, cfg: SimConfig, xp=np):
    """What `controls` needs of each grasp, B + (11,): the pre-grasp position `p - L n` (3),
    the approach displacement `p - pre` (3), the base angles (yaw, pitch, roll) (3), the
    initial finger target `delta / 2` and the change of the finger target over the grasp ramp
    (`combine` turns them and `ramps` into controls; the Warp engine does so on the device)."""
    pre = position - cfg.approach_dist * approach
    half0 = xp.clip(delta, 0.0, G.MAX_OPENING) / 2.0
    goal = xp.where(closes(ega), -G.FINGER_OVERDRIVE, G.MAX_OPENING / 2 + G.FINGER_OVERDRIVE)
    return xp.concatenate([pre, position - pre, rpy[..., ::-1], half0[..., None],
                           (goal - half0)[..., None]], axis=-1)


def combine(terms, r, cfg: SimConfig, xp=np):
    """Controls from `control_terms` (B + (11,)) and `ramps` (broadcastable + (3,)): the
    base target moves from the pre-grasp position by the approach ramp and rises by the lift
    ramp; the finger targets move by the grasp ramp."""
    s_app, s_grasp, s_lift = r[..., 0:1], r[..., 1], r[..., 2]
    pos = terms[..., 0:3] + s_app * terms[..., 3:6]
    pos = pos + xp.stack([0.0 * s_lift, 0.0 * s_lift, cfg.lift_height * s_lift], axis=-1)
    q = terms[..., 9] + s_grasp * terms[..., 10]
    ang = xp.broadcast_to(terms[..., 6:9], pos.shape)
    return xp.concatenate([pos, ang, q[..., None], q[..., None]], axis=-1)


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
    return combine(control_terms(position, approach, rpy, delta, ega, cfg, xp),
                   ramps(t, cfg, xp), cfg, xp)


def initial_base(position, approach, rpy, delta, cfg: SimConfig, xp=np):
    """Initial base joints B + (6,) and finger joints B + (2,) of each grasp."""
    pre = position - cfg.approach_dist * approach
    half0 = xp.clip(delta, 0.0, G.MAX_OPENING) / 2.0
    return (xp.concatenate([pre, rpy[..., ::-1]], axis=-1),
            xp.stack([half0, half0], axis=-1))
