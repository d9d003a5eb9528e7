"""Reinforcement codes from the few signals a rollout records (both engines, docs/readings.md sec. 6).

A rollout never stores its trajectory. Each step it folds the step's `sensordata` into a
small `RolloutSummary` (types.py) (per grasp: a handful of scalars and K-object vectors) with `update`; the MJX
scan calls it on traced arrays, the C backend on the recorded sensordata step by step, so
both engines run the same reduction. `finalize` (numpy, host) turns summaries into codes.

Signals (all from MuJoCo sensors, so both engines compute them the same way):
  touch forces of the whole gripper, the inner pads and the outer finger sides [N];
  the finger joint positions (opening = their sum) [m]; the gripper centre and the object
  positions [m]; per object and finger the number of contacts (contact sensor "found").

Codes, checked in this order (ERG sec. V, docs/readings.md sec. 6):
  R_UNSTABLE  the simulation diverged at some step (non-finite or huge qacc: MuJoCo C resets
              the state then, MJX propagates NaN); nothing after it is physics, unless an
              early contact (R_fe) was seen at a strictly earlier step: the code was decided
              by then, and R_fe stands (the C engine does not say at which step it diverged,
              so there an unstable grasp stays R_UNSTABLE);
  R_OVERFLOW  contacts may have been lost at some step (outcome not trusted), unless an
              early contact (R_fe) was seen at that step or before: that one stands;
  R_fe        the gripper touched anything (object or table) with more than `f_contact`
              before the end of the settle phase, i.e. before reaching the target pose;
  R_fl        EGA1/3/5: opening after closing below `closed_max` (fully closed);
  R_ft        EGA1/3: opening after closing above `delta_min` (halted too early);
  R_fh        EGA2: opening after opening above `open_min` (fully opened);
  R_fc        EGA4: the outer-side touch stayed below `f_contact` after opening;
  R_g         otherwise: no failure fired up to the end of the dwell (the paper's code, decided
              at the grasp, before any lift). It is not a physical success: the object may
              still slip out in the lift, and such an R_g ends neither `lifted` nor `held`,
              often fully closed (the cup's Table I run: 60 of 323 R_g end closed on nothing).
              `held` is the physical success.
R_fe is decided at its first touching step and the closing failures R_fl, R_ft, R_fh, R_fc
(`closing_failures`) at the end of the dwell; R_g and `lifted` need the whole protocol (the
C backend's early exits stop there).
`lifted`: both fingers touch something (> `f_contact`) during at least half of the hold steps,
and some object rose at least `lift_frac * lift_height` between the end of the dwell and the end
of the hold while the grasp point (the gripper centre in the object's frame) moved less than
`slip_max` during the hold, whatever the code. That object is `object_index` (-1 if none rose
with the gripper). MJX's JAX backend has no body-level contact sensors, so the object is
identified by its motion, not by contacts. `held` is the stricter physical success of docs/readings.md
sec. 6, a subset of R_g: `lifted` and code R_g.

Measured or not. A rollout stopped early (`steps` below the protocol's: an engine's early exit
stops R_fe at the first contact and the closing failures at the dwell, where their code is
decided) never reached the lift: its `lifted` is False because nothing was lifted in the steps
run, not because the grasp would not lift (run through, some such failures do: the cup's 344
Table I grasps lift 76 objects without the early exit, 61 of them in the grasps that run
through with it), and its `opening` is the one at the stop (the start width for an R_fe).
`as_recorded` marks those rows as not measured (opening and rise NaN) before anything writes
them; `measured` tells them apart: result files leave their lifted, opening and rise cells
empty, grasp datasets flag them (`grasps/qualities/mujoco/measured`). Codes and `held` are
decided either way (a stopped grasp is a failure, never held).

`opening` is the finger joints' sum clipped to the joints' range 0 .. `GRIPPER.max_opening`
(what is physical: the pads meet at 0). The fingers' position actuators command targets past
the joint limits with the grip force, and MuJoCo's soft joint limits give way under it: closed
on nothing the sum reaches -1.9 mm, fully open 101.9 mm; those report 0 and 0.100 m. The codes
are decided on the unclipped opening at the dwell (`closed_max`, `open_min`), which the clip
would not change.
Thresholds sit between the values physical cases produce (closed on nothing ~0 m vs a
3 mm wall; fully open 0.100 m vs 0.095 m), so small engine differences do not flip codes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.sim.protocol import SimConfig, closes
from mjxgrasp.types import (
    EGA1,
    EGA2,
    EGA3,
    EGA4,
    GRIPPER,
    R_FC,
    R_FE,
    R_FH,
    R_FL,
    R_FT,
    R_G,
    R_NOT_RUN,
    R_OVERFLOW,
    R_UNSTABLE,
    Outcomes,
    RolloutSummary,
)

NEVER = 2**30  # step index meaning "did not happen"

def init(batch: tuple, n_objects: int, xp=np) -> RolloutSummary:
    """Empty summary for `batch` grasps (a shape tuple) and K objects (fields: `RolloutSummary`)."""
    # JAX: its default float / int (float32 / int32, float64 / int64 under jax.enable_x64)
    z = lambda *s: xp.zeros(batch + s, dtype=float)  # noqa
    big = lambda: xp.full(batch, NEVER, dtype=int)  # noqa
    return RolloutSummary(touch_fe=z(), fe_first=big(), overflow_first=big(),
                          unstable_first=big(), side=z(), opening_grasp=z(),
                          obj_z_pre=z(n_objects), rel_hold0=z(n_objects, 3),
                          obj_z_end=z(n_objects), rel_end=z(n_objects, 3), grip_hold=z(),
                          opening_end=z(), steps=xp.zeros(batch, dtype=int))


def scatter(full: RolloutSummary, mask, part: RolloutSummary) -> RolloutSummary:
    """`full` (numpy) with the rows where `mask` is True replaced by `part`, in order."""
    out = {}
    for f in dataclasses.fields(full):
        a = np.array(getattr(full, f.name))
        a[mask] = getattr(part, f.name)
        out[f.name] = a
    return RolloutSummary(**out)


def touching(sd, sens, cfg: SimConfig):
    """Whether the gripper touches anything with more than `f_contact` in the step of `sd`
    (B + (nsensordata,)): the test of R_fe before the target pose, one definition for `update`
    and the C backend's stop at the first contact."""
    return sd[..., sens.touch_all].sum(-1) > cfg.f_contact


def update(acc: RolloutSummary, sd, t, sens, cfg: SimConfig, overflow=False, unstable=False,
           xp=np) -> RolloutSummary:
    """Fold the sensordata `sd` (B + (nsensordata,)) of step `t` (scalar) into `acc`.

    `overflow` / `unstable`: whether contacts may have been lost / the state diverged at `t`.
    """
    ph = cfg.phases
    touch_all = sd[..., sens.touch_all].sum(-1)
    side = sd[..., sens.touch_side].sum(-1)
    opening = sd[..., sens.finger_q].sum(-1)
    obj = sd[..., sens.obj_pos]  # B + (K, 3)
    # A host fold (numpy, a Python step) skips what this step cannot change: the same values,
    # without the per-step cost of the grasp-point rotation (C backend folds ~10^8 steps).
    lazy = xp is np and isinstance(t, (int, np.integer))
    if lazy and t not in (ph.lift - 1, ph.hold - 1):
        rel = None  # read at those steps only
    else:
        rel = _rotate_inv(sd[..., sens.obj_quat], sd[..., None, sens.center] - obj, xp)
    fingers = sd[..., sens.touch_all[1:]]  # B + (2,) left, right finger

    def at(step, new, old):
        if lazy:
            return np.array(new) if t == step else old
        flag = t == step
        return xp.where(flag, new, old)

    return RolloutSummary(
        touch_fe=xp.where(t < ph.settle, xp.maximum(acc.touch_fe, touch_all), acc.touch_fe),
        side=xp.where((t >= ph.grasp) & (t < ph.dwell), xp.maximum(acc.side, side),
                      acc.side),
        opening_grasp=at(ph.dwell - 1, opening, acc.opening_grasp),
        obj_z_pre=at(ph.dwell - 1, obj[..., 2], acc.obj_z_pre),
        rel_hold0=at(ph.lift - 1, rel, acc.rel_hold0),
        obj_z_end=at(ph.hold - 1, obj[..., 2], acc.obj_z_end),
        rel_end=at(ph.hold - 1, rel, acc.rel_end),
        grip_hold=acc.grip_hold + ((t >= ph.lift) & (fingers > cfg.f_contact).all(-1)),
        opening_end=opening,  # the latest step's
        fe_first=xp.where((t < ph.settle) & touching(sd, sens, cfg),
                          xp.minimum(acc.fe_first, t), acc.fe_first),
        overflow_first=xp.where(overflow, xp.minimum(acc.overflow_first, t),
                                acc.overflow_first),
        unstable_first=xp.where(unstable, xp.minimum(acc.unstable_first, t),
                                acc.unstable_first),
        steps=xp.maximum(acc.steps, t + 1),
    )


def _rotate_inv(q, v, xp):
    """Rotate v (..., 3) by the inverse of unit quaternions q (..., 4) = (w, x, y, z)."""
    w, r = q[..., :1], -q[..., 1:]
    t = 2.0 * _cross(r, v, xp)
    return v + w * t + _cross(r, t, xp)


def _cross(a, b, xp):
    """a x b over the last axis; numpy: `np.cross`'s own products and differences, without
    its per-call overhead (bit-identical)."""
    if xp is not np:
        return xp.cross(a, b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def closing_failures(ega, opening_grasp, side, cfg: SimConfig):
    """(R_fl, R_ft, R_fh, R_fc) masks of the closing failures (numpy), from the opening at the
    end of the dwell (`RolloutSummary.opening_grasp`) and the largest outer-side touch over the
    grasp and dwell phases (`RolloutSummary.side`).

    All four are decided at the end of the dwell (step `phases.dwell - 1`): no later step
    changes either input, so a grasp that fails here needs no lift and no hold (the C
    backend's `stop_decided`). Only a divergence or a contact overflow found later would
    outrank them in `finalize`.
    """
    ega = np.asarray(ega)
    fl = closes(ega) & (opening_grasp < cfg.closed_max)
    ft = ((ega == EGA1) | (ega == EGA3)) & (opening_grasp > cfg.delta_min)
    fh = (ega == EGA2) & (opening_grasp > cfg.open_min)
    fc = (ega == EGA4) & (side < cfg.f_contact)
    return fl, ft, fh, fc


def closing_bounds(ega, cfg: SimConfig):
    """(M, 3) float bounds of each grasp's closing failures: it fails closing exactly when its
    opening at the end of the dwell is below column 0 or above column 1, or its outer-side
    touch below column 2 (`closing_failures`, as three numbers a device kernel can test;
    -inf / +inf where the EGA has no such failure)."""
    ega = np.asarray(ega)
    inf = np.inf
    lo = np.where(closes(ega), cfg.closed_max, -inf)
    hi = np.select([(ega == EGA1) | (ega == EGA3), ega == EGA2], [cfg.delta_min, cfg.open_min],
                   inf)
    side = np.where(ega == EGA4, cfg.f_contact, -inf)
    return np.stack([lo, hi, side], axis=-1).astype(np.float64)


def finalize(summary: RolloutSummary, ega, cfg: SimConfig, valid=None) -> Outcomes:
    """Codes and physical success (numpy) from summaries; grasps with valid False -> R_NOT_RUN."""
    s = RolloutSummary(**{f.name: np.asarray(getattr(summary, f.name))
                          for f in dataclasses.fields(summary)})
    ega = np.asarray(ega)
    og = s.opening_grasp
    fe = s.fe_first < NEVER
    # an early contact seen no later than the first possible loss is a trustworthy R_fe (the
    # kept contacts are the most penetrating ones, so the touching ones are real); else an
    # overflow makes everything after it untrustworthy
    overflow = (s.overflow_first < NEVER) & ~(s.fe_first <= s.overflow_first)
    fl, ft, fh, fc = closing_failures(ega, og, s.side, cfg)
    unstable_any = s.unstable_first < NEVER
    unstable = unstable_any & ~(s.fe_first < s.unstable_first)
    code = np.select([unstable, overflow, fe, fl, ft, fh, fc],
                     [R_UNSTABLE, R_OVERFLOW, R_FE, R_FL, R_FT, R_FH, R_FC], R_G)
    complete = s.steps >= cfg.n_steps
    lift = s.obj_z_end - s.obj_z_pre  # (M, K)
    slip = np.linalg.norm(s.rel_end - s.rel_hold0, axis=-1)
    moved = (lift > cfg.lift_frac * cfg.lift_height) & (slip < cfg.slip_max) & complete[:, None]
    # the object that rose with the gripper (the highest if several), else none
    obj = np.where(moved.any(-1), np.where(moved, lift, -np.inf).argmax(-1), -1)
    rise = np.where(obj >= 0, np.take_along_axis(lift, np.maximum(obj, 0)[:, None], 1)[:, 0],
                    0.0)
    touching = s.grip_hold >= 0.5 * (cfg.phases.hold - cfg.phases.lift)
    lifted = (moved & touching[:, None]).any(-1) & (s.overflow_first >= NEVER) & ~unstable_any
    executed = np.ones(code.shape, bool) if valid is None else np.asarray(valid, bool)
    code = np.where(executed, code, R_NOT_RUN)
    lifted &= executed
    return Outcomes(code=code, held=lifted & (code == R_G), lifted=lifted,
                    rise=np.where(executed, rise, 0.0),
                    opening=np.where(executed, np.clip(s.opening_end, 0.0, GRIPPER.max_opening),
                                     0.0),
                    object_index=np.where(executed, obj, -1), executed=executed,
                    steps=np.where(executed, s.steps, 0))


def as_recorded(o: Outcomes, n_steps: int) -> Outcomes:
    """`o` as the outputs record it: where a grasp was executed but its rollout stopped before
    the protocol's `n_steps` (an early exit), what the lift would have shown is not measured:
    opening and rise NaN (lifted stays False, the object -1; code and held are decided).
    Module docstring, "Measured or not"."""
    stopped = np.asarray(o.executed, bool) & (np.asarray(o.steps) < n_steps)
    if not stopped.any():
        return o
    return dataclasses.replace(o, opening=np.where(stopped, np.nan, np.asarray(o.opening, float)),
                               rise=np.where(stopped, np.nan, np.asarray(o.rise, float)))


def measured(o: Outcomes) -> np.ndarray:
    """(M,) bool: the grasp was executed and its lift measured (`lifted`, `opening`, `rise`
    mean what they say) in outcomes of `as_recorded` (or read back from a result file): False
    for rows not run and for rollouts stopped early."""
    return np.asarray(o.executed, bool) & np.isfinite(np.asarray(o.opening, float))
