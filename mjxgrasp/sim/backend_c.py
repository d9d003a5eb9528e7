"""The same grasps in MuJoCo's C engine, threaded: `mujoco.rollout` over per-thread `MjData`.

The C backend runs exactly the protocol of the MJX rollout: the initial state comes from
`protocol.initial_base`, the open-loop controls from `protocol.controls` (all steps at once),
and the recorded per-step `sensordata` is folded by the same `outcomes.update` and
`outcomes.finalize`. Only the arithmetic differs (float64 here, float32 in MJX; MJX's own
collision routines).

Contact overflow. The C engine allocates contacts and constraints in its arena (`<size
memory>`; MuJoCo 4 does not enforce `nconmax`); when the arena is full it drops them and
raises `mjWARN_CONTACTFULL` / `mjWARN_CNSTRFULL`. The default arena (~14 MB for the cup) never
fills in a grasp scene; tests shrink it to force the case. The warning counters of each
thread's `MjData` are checked after every `rollout` call; if any fired, that call's grasps are
re-run one at a time to find which ones overflowed, and those get R_OVERFLOW (from step 0: the
C engine does not say at which step).

Early exit (`early_exit=True`). Most hypotheses of a scene end in an early contact (R_fe),
decided before the target pose, a quarter of the cup's already in the first step. Each grasp
is first stepped alone (`mj_step` in `nthread` Python threads, each with its own `MjData`;
MuJoCo releases the GIL) through the approach and settle phases and stops at the first step
whose touch exceeds `f_contact` (`outcomes.touching`, the R_fe test): its `steps` is that step
+ 1 and it lifts nothing. The others are resumed at the end of the settle phase by one
threaded `mujoco.rollout` from their full physics state and their solver warm start
(`qacc_warmstart`, `initial_warmstart`), so their states are bit-identical to a run without
early exit (tested). An early contact that the full protocol would have turned into a
divergence later stays R_fe, as in MJX (`outcomes`: an early contact before a divergence
stands).

Divergence. When a step's accelerations are not finite or exceed mjMAXVAL, MuJoCo warns
(mjWARN_BADQACC, or BADQPOS / BADQVEL) and silently resets the state, which would make any
code computed after it meaningless. Those warnings are checked the same way, and the grasps
that fired them get R_UNSTABLE.

Which grasps warned. `mujoco.rollout` clears an `MjData`'s warning counters at the start of
every trajectory, so after a batched call they tell only of each thread's last grasp. A
batch is therefore suspect when its counters are set *or* the warning handler (`WARNINGS`)
was called during it; then each of its grasps is re-run alone (the handler muted: the same
messages again), and its own counters say which warning types it fired. `WARNINGS.rollouts`
counts, per warning type, the grasp rollouts that fired it (the types other than the overflow
and divergence ones, e.g. mjWARN_INERTIA, change no code).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from mjxgrasp.sim import outcomes, protocol
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import Grasps, RolloutSummary, concat, take

_OVERFLOW_WARNINGS = (mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL)
_UNSTABLE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                      mujoco.mjtWarning.mjWARN_BADQVEL)
_ALL_WARNINGS = tuple(w for k, w in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING")
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def initial_states(sim: SimModel, g: Grasps) -> np.ndarray:
    """(M, nstate) full physics states at the pre-grasp poses."""
    m, d, cfg = sim.mj_model, mujoco.MjData(sim.mj_model), sim.cfg
    base, fingers = protocol.initial_base(np.asarray(g.position, float),
                                          np.asarray(g.approach, float),
                                          np.asarray(g.rpy, float),
                                          np.asarray(g.delta, float), cfg)
    out = np.empty((g.m, mujoco.mj_stateSize(m, STATE)))
    for i in range(g.m):
        mujoco.mj_resetData(m, d)
        d.qpos[sim.base_qadr] = base[i]
        d.qpos[sim.finger_qadr] = fingers[i]
        mujoco.mj_getState(m, d, out[i], STATE)
    return out


def controls(sim: SimModel, g: Grasps) -> np.ndarray:
    """(M, T, nu) open-loop controls of every step."""
    t = np.arange(sim.cfg.n_steps)[None, :]
    col = lambda a: np.asarray(a, float)[:, None]  # noqa: E731
    return protocol.controls(t, col(g.position), col(g.approach), col(g.rpy), col(g.delta),
                             np.asarray(g.ega)[:, None], sim.cfg)


class WarningLog:
    """MuJoCo's warnings, collected instead of printed (and instead of `MUJOCO_LOG.TXT`).

    MuJoCo C reports an unstable simulation (and a full contact arena) through its warning
    handler, which by default prints to the terminal and appends to `MUJOCO_LOG.TXT` in the
    current directory. The C backend installs this handler once: the messages are kept here
    (the last `maxlen`), counted, and the affected grasps are already coded (R_UNSTABLE,
    R_OVERFLOW) from the warning counters. Commands write them into their own log.
    """

    def __init__(self, maxlen: int = 1000):
        import collections
        import threading

        self.messages = collections.deque(maxlen=maxlen)
        self.count = 0
        self.rollouts = collections.Counter()  # warning type name -> grasp rollouts that fired it
        self._lock = threading.Lock()
        self._muted = False

    def __call__(self, message: str) -> None:
        if self._muted:
            return
        with self._lock:
            self.count += 1
            self.messages.append(message)

    @contextlib.contextmanager
    def muted(self):
        """Drop the messages of re-runs (the culprit search repeats the batch's warnings)."""
        self._muted = True
        try:
            yield self
        finally:
            self._muted = False

    def record(self, d: mujoco.MjData) -> tuple[bool, bool]:
        """Count the warning types set in `d` after the steps of one grasp; returns (contact
        overflow, divergence) for that grasp."""
        fired = [w for w in _ALL_WARNINGS if d.warning[w].number > 0]
        if fired:
            with self._lock:
                self.rollouts.update(w.name for w in fired)
        return (any(w in _OVERFLOW_WARNINGS for w in fired),
                any(w in _UNSTABLE_WARNINGS for w in fired))


WARNINGS = WarningLog()


def install_warning_log() -> WarningLog:
    """Route MuJoCo's warnings into `WARNINGS` (idempotent)."""
    if mujoco.get_mju_user_warning() is not WARNINGS:
        mujoco.set_mju_user_warning(WARNINGS)
    return WARNINGS


def _suspect(acc: RolloutSummary, over, unstable) -> RolloutSummary:
    """`acc` with the grasps whose engine warned of lost contacts (`over`) or a divergence
    (`unstable`) marked from step 0: C cannot tell at which step, the whole rollout is suspect
    (a mark made in the settle phase stays through the resumed rest)."""
    return dataclasses.replace(
        acc, overflow_first=np.where(over, 0, acc.overflow_first),
        unstable_first=np.where(unstable, 0, acc.unstable_first))


class CRunner:
    """Threaded C rollouts for one `SimModel`.

    Args:
      sim: the model.
      nthread: threads (default: all cores, `os.cpu_count()`).
      chunk: grasps per `rollout` call (memory: chunk * steps * (nstate + nsensordata) doubles).
      early_exit: stop grasps whose code is decided by an early contact (module docstring).
    """

    def __init__(self, sim: SimModel, nthread: int | None = None, chunk: int = 256,
                 early_exit: bool = False):
        self.sim = sim
        self.nthread = int(nthread or os.cpu_count() or 1)
        self.chunk = int(chunk)
        self.early_exit = bool(early_exit)
        if self.nthread < 1 or self.chunk < 1:
            raise ValueError(f"nthread and chunk must be >= 1, got {self.nthread}, {self.chunk}")
        m = sim.mj_model
        self.datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._pool = None  # the early exit's stepping threads, made on first use
        install_warning_log()

    def _rollout(self, datas, state0, ctrl, warmstart=None):
        """(sensordata, whether any grasp may have warned: module docstring)."""
        for d in datas:
            mujoco.mj_resetData(self.sim.mj_model, d)
        heard = WARNINGS.count
        _, sens = mj_rollout.rollout(self.sim.mj_model, datas, state0, ctrl,
                                     initial_warmstart=warmstart,
                                     persistent_pool=len(datas) > 1)
        warned = WARNINGS.count > heard or any(d.warning[w].number > 0 for d in datas
                                               for w in _ALL_WARNINGS)
        return sens, warned

    def _summaries(self, state0, ctrl, warmstart=None, t0=0, acc=None) -> RolloutSummary:
        """Roll out `ctrl` (M, T, nu) from `state0` (M, nstate) (and solver warm starts
        `warmstart` (M, nv), else cold) and fold the T steps, protocol steps t0 .. t0 + T - 1,
        into `acc` (default: empty)."""
        sim, m = self.sim, state0.shape[0]
        sens, warned = self._rollout(self.datas, state0, ctrl, warmstart)
        over = np.zeros(m, bool)
        unstable = np.zeros(m, bool)
        if warned:  # find the culprits one grasp at a time
            with WARNINGS.muted():
                for i in range(m):
                    w = None if warmstart is None else warmstart[i:i + 1]
                    self._rollout(self.datas[:1], state0[i:i + 1], ctrl[i:i + 1], w)
                    over[i], unstable[i] = WARNINGS.record(self.datas[0])
        acc = outcomes.init((m,), sim.n_objects) if acc is None else acc
        for t in range(ctrl.shape[1]):
            acc = outcomes.update(acc, sens[:, t], t0 + t, sim.sens, sim.cfg)
        return _suspect(acc, over, unstable)

    def _until_contact(self, state0, ctrl):
        """Step each grasp alone through `ctrl` (M, T, nu) from `state0`, stopping at its first
        contact (`outcomes.touching`). Returns (summary of the steps run, whether each grasp
        ran all T steps without a contact, their full physics states and solver warm starts
        after step T - 1)."""
        import concurrent.futures

        sim, m, T = self.sim, state0.shape[0], ctrl.shape[1]
        model, cfg = sim.mj_model, sim.cfg
        if T > cfg.phases.settle:
            raise ValueError(f"stepping to the first contact covers the approach and settle "
                             f"phases ({cfg.phases.settle} steps), got {T}")
        sens = np.zeros((m, T, model.nsensordata))
        length = np.zeros(m, int)
        over, unstable = np.zeros(m, bool), np.zeros(m, bool)
        state_end = np.zeros((m, state0.shape[1]))
        warm_end = np.zeros((m, model.nv))

        # the R_fe test of `outcomes.touching` on Python floats (the same sum in the same order,
        # cheaper than numpy per step: the threads hold the GIL only between `mj_step`s)
        cols, f_contact = [int(c) for c in sim.sens.touch_all], float(cfg.f_contact)

        rows = iter(range(m))  # shared by the threads: each takes the next grasp when free

        def work(k):
            d = self.datas[k]
            u, sd = d.ctrl, d.sensordata  # live views
            for i in rows:
                mujoco.mj_resetData(model, d)
                mujoco.mj_setState(model, d, state0[i], STATE)
                out, c = sens[i], ctrl[i]
                for t in range(T):
                    u[:] = c[t]
                    mujoco.mj_step(model, d)
                    out[t] = sd
                    if sum(sd[j] for j in cols) > f_contact:
                        break
                out[t + 1:] = out[t]  # a stopped grasp's last step, repeated (the fold below)
                length[i] = t + 1
                over[i], unstable[i] = WARNINGS.record(d)
                mujoco.mj_getState(model, d, state_end[i], STATE)
                warm_end[i] = d.qacc_warmstart

        if self._pool is None:
            self._pool = concurrent.futures.ThreadPoolExecutor(self.nthread)
        for f in [self._pool.submit(work, k) for k in range(min(self.nthread, m))]:
            f.result()  # re-raises a worker's exception
        # Fold all T steps of every grasp, a stopped one's last step repeated: within the
        # approach and settle phases that changes no field but `steps` (maxima, a first step
        # and the latest opening see the same values again), which is then set to the steps run.
        acc = outcomes.init((m,), sim.n_objects)
        for t in range(T):
            acc = outcomes.update(acc, sens[:, t], t, sim.sens, cfg)
        acc = dataclasses.replace(acc, steps=length.copy())
        # stopped at a contact, or ran to the end without one (the fold decides R_fe)
        through = (length == T) & (acc.fe_first >= outcomes.NEVER)
        if (bad := np.flatnonzero((length < T) & (acc.fe_first != length - 1))).size:
            raise RuntimeError(f"C early exit: grasps {bad[:10].tolist()} stopped at a step "
                               "that outcomes.update does not count as their first contact")
        return _suspect(acc, over, unstable), through, state_end, warm_end

    def summaries(self, g: Grasps) -> RolloutSummary:
        """Summaries (numpy, float64) of every grasp of `g` (assumed valid)."""
        parts = [s for _, _, s in self.stream(g)]
        return concat(parts) if parts else outcomes.init((0,), self.sim.n_objects)

    def stream(self, g: Grasps):
        """Yield `(start, stop, RolloutSummary)` for consecutive chunks of `g` (assumed valid)."""
        settle = self.sim.cfg.phases.settle
        for start in range(0, g.m, self.chunk):
            idx = np.arange(start, min(g.m, start + self.chunk))
            sub = take(g, idx)
            state0, ctrl = initial_states(self.sim, sub), controls(self.sim, sub)
            if not self.early_exit:
                yield int(idx[0]), int(idx[-1]) + 1, self._summaries(state0, ctrl)
                continue
            first, through, state1, warm1 = self._until_contact(state0, ctrl[:, :settle])
            acc = first
            if through.any():  # not decided by the target pose: resume where they are
                acc = outcomes.scatter(first, through, self._summaries(
                    state1[through], ctrl[through, settle:], warm1[through], t0=settle,
                    acc=take(first, through)))
            yield int(idx[0]), int(idx[-1]) + 1, acc
