"""One grasp in MuJoCo C, one `mj_step` at a time: the states along the way, the end state.

`replay(sim, grasps, row, ...)` executes one grasp from a world state (`types.WorldState`,
`sim.state`) with the C engine's own initial state and controls (`backend_c.initial_states`,
`backend_c.controls`), folds each step's sensordata with `outcomes.update` and checks MuJoCo's
warning counters as `backend_c` does, so its outcome is the C runner's, bit for bit, with or
without the early exit (tests/sim/test_engines.py). What it adds to the runner: copies of the
state after chosen steps, the first gripper contact before the target pose
(`sim.contacts`), and the `MjData` where the grasp ended, from which a world goes on
(`mjxgrasp.pipelines.reflex`).

The one replay path of the package: `mjxgrasp.execute.replay` (pictures in `report.pictures`, `show`,
the report; the failure-cause and contact-comparison experiments) and the reflex loop's
attempts (`reflex.World.attempt`) call it; no other module steps a grasp by hand.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjxgrasp.sim import backend_c, outcomes
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import Grasps, Outcomes, RolloutSummary, take


@dataclasses.dataclass
class Replay:
    """One grasp replayed in MuJoCo C (`replay`).

    Fields:
      outcome: Outcomes of the grasp (one row); None when `until` stopped it before its code
        was decided.
      states: {step: MjData copy after that step} for the requested steps that were run.
      first_touch: the first gripper contact above `f_contact` before the target pose
        (`mjxgrasp.sim.contacts.Touch`: step, part, touched, force), None if there was none.
      stopped: the last step simulated (the first contact with the early exit, `until` - 1, or
        the protocol's last step).
      end: the MjData after step `stopped` (the gripper still there).
      warnings: {MuJoCo warning type name (e.g. 'mjWARN_BADQACC'): the first step after which
        it was counted}; a divergence (BADQACC, BADQPOS, BADQVEL: MuJoCo reset the state) codes
        the grasp R_UNSTABLE and a full arena R_OVERFLOW, as in the C backend.
    """

    outcome: Outcomes | None
    states: dict
    first_touch: object
    stopped: int
    end: object
    warnings: dict = dataclasses.field(default_factory=dict)


def replay(sim: SimModel, g: Grasps, row: int, keep=(), until: int | None = None, state=None,
           early_exit: bool = False) -> Replay:
    """Replay grasp `row` of `g` from the world state `state` (None: the scene as built).

    Args:
      keep: steps whose state (after the step) is copied into `Replay.states`.
      until: stop after this many steps (default: the whole protocol).
      state: a `types.WorldState`: where the objects are when the grasp starts.
      early_exit: stop at the first contact before the target pose (R_fe), as the C runner's
        early exit does.
    """
    from mjxgrasp.sim.contacts import gripper_bodies, gripper_touches

    m, cfg = sim.mj_model, sim.cfg
    one = take(g, [row])
    n = cfg.n_steps if until is None else min(int(until), cfg.n_steps)
    state0 = backend_c.initial_states(sim, one, state)[0]
    ctrl = backend_c.controls(sim, one)[0]
    backend_c.install_warning_log()
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state0, backend_c.STATE)
    keep = set(int(k) for k in keep)
    gripper = gripper_bodies(m)
    acc = outcomes.init((), sim.n_objects)
    states, first, t, warned = {}, None, -1, {}
    for t in range(n):
        d.ctrl[:] = ctrl[t]
        mujoco.mj_step(m, d)
        for w in backend_c._ALL_WARNINGS:
            if w.name not in warned and d.warning[w].number > 0:
                warned[w.name] = t
        acc = outcomes.update(acc, d.sensordata.copy(), t, sim.sens, cfg)
        if first is None and t < cfg.phases.settle:
            touches = gripper_touches(m, d, t, cfg.f_contact, gripper)
            first = touches[0] if touches else None
        if t in keep:
            states[t] = mujoco.MjData(m)
            mujoco.mj_copyData(states[t], m, d)
        if early_exit and acc.fe_first < outcomes.NEVER:
            break
    decided = n == cfg.n_steps or acc.fe_first < outcomes.NEVER and early_exit
    out = None
    if decided:
        kinds = lambda ws: np.array([any(w.name in warned for w in ws)])  # noqa: E731
        acc = RolloutSummary(**{f.name: np.asarray(getattr(acc, f.name))[None]
                                for f in dataclasses.fields(acc)})
        acc = backend_c._suspect(acc, kinds(backend_c._OVERFLOW_WARNINGS),
                                 kinds(backend_c._UNSTABLE_WARNINGS))
        out = outcomes.finalize(acc, one.ega, cfg)
    return Replay(outcome=out, states=states, first_touch=first, stopped=t, end=d,
                  warnings=warned)
