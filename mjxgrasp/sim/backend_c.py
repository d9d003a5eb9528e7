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

Stop at the dwell (`stop_decided=True`, implies the early exit). The closing failures R_fl,
R_ft, R_fh and R_fc are decided at the end of the dwell (`outcomes.closing_failures`: the
opening then and the largest outer-side touch of the grasp and dwell phases). The grasps that
reach the target pose untouched go on in the same stepping to the end of the dwell; those
whose closing failed stop there (`steps` = the end of the dwell, they lift nothing), the
others resume in one rollout from their state and warm start (bit-identical to the full run).
A divergence or contact overflow that the lift or hold of a stopped grasp would have met is
not seen (the full run would code it R_UNSTABLE / R_OVERFLOW; 5 of the 950 728 archived
hypotheses diverge at all), and `lifted` of a stopped grasp is False where the full run may
find its object raised (0.07 % of the archived hypotheses: lifted although not R_g).

Sweep (`sweep=True`, implies the early exit). Until the gripper first touches something, it
moves as if alone and the objects rest as if the gripper were absent: MuJoCo's island solver
keeps the two apart (tested bit for bit). So per scene the objects' trajectory over the
approach and settle phases is computed once (`_Sweep.rest_*`, the gripper's geoms not
colliding), and per grasp only the gripper is stepped, alone (a model of the gripper only:
~5 us a step against ~40 us for box_cup_bottle at rest), and collided at each step's pose
with the resting objects (`mj_kinematics` + `mj_collision` on a scene copy in which only the
gripper's pairs collide: the same pairs, margins and colliders as the scene). At the first
step with a contact the scene's state is composed (objects from the rest trajectory, the
gripper's state and warm start from its own model) and stepped as by the early exit; a grasp
with no contact before the target pose is composed there. Exact (bit-identical to the scene)
while the gripper alone meets no constraint. When a finger sits at its joint limit (EGA2 and
EGA4 start closed, EGA5 wide open: half the hypotheses) the limit becomes active and the
scene's solver starts that island from a warm start chosen over all islands (MuJoCo's
`warmstart()` compares the costs of the whole problem), so the gripper alone is off by
rounding (<= 8e-10 m seen): such a grasp is decided R_fe only at a contact deeper than `EPS`
(10 um) whose first touch exceeds f_contact by `DELTA` (0.01 N): the code of the exact run,
and its step unless the exact run has an earlier contact shallower than the rounding (16 000
of 16 000 sampled steps equal); anything else of it is stepped from step 0.
Grasps whose objects do not start at the rest trajectory's state, and every grasp of a scene
whose objects warn at rest, are stepped from step 0. Tried and dropped: skipping collision
checks while the gripper is farther from everything than a margin (box-box contacts within a
margin are not all reported, so the skip missed first contacts).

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

Many cores (`processes`). The early exit steps grasps one `mj_step` at a time from Python
threads, which hold the GIL between steps: 16 threads ran no faster than 4. With more than
one thread and at least PROCESS_MIN grasps in a call, the chunks go instead to `nthread`
spawned worker processes, each a single-threaded runner with the same options (its own
MuJoCo, nothing shared; started on first use, ~1 s each, kept for the runner's life, `close()`
ends them). Results are those of one runner, bit for bit, in order (tested).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import os

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from mjxgrasp.sim import gripper as G
from mjxgrasp.sim import outcomes, protocol
from mjxgrasp.sim import state as world_state
from mjxgrasp.sim.model import SimModel, configure
from mjxgrasp.types import Grasps, RolloutSummary, concat, take

_OVERFLOW_WARNINGS = (mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL)
_UNSTABLE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                      mujoco.mjtWarning.mjWARN_BADQVEL)
_ALL_WARNINGS = tuple(w for k, w in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING")
PROCESS_MIN = 2048  # grasps in a call from which the early exit runs in worker processes
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def initial_states(sim: SimModel, g: Grasps, state=None) -> np.ndarray:
    """(M, nstate) full physics states at the pre-grasp poses, the objects where the
    `types.WorldState` `state` puts them (None: the scene as built; `sim.state.joints`)."""
    m, d, cfg = sim.mj_model, mujoco.MjData(sim.mj_model), sim.cfg
    qpos, qvel = world_state.joints(sim, state)
    base, fingers = protocol.initial_base(np.asarray(g.position, float),
                                          np.asarray(g.approach, float),
                                          np.asarray(g.rpy, float),
                                          np.asarray(g.delta, float), cfg)
    out = np.empty((g.m, mujoco.mj_stateSize(m, STATE)))
    for i in range(g.m):
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = qpos, qvel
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


def _fold(sim: SimModel, sens, t0: int, acc: RolloutSummary | None = None) -> RolloutSummary:
    """Fold recorded sensordata `sens` (M, T, nsensordata), protocol steps t0 .. t0 + T - 1,
    into `acc` (default: empty)."""
    acc = outcomes.init((sens.shape[0],), sim.n_objects) if acc is None else acc
    for t in range(sens.shape[1]):
        acc = outcomes.update(acc, sens[:, t], t0 + t, sim.sens, sim.cfg)
    return acc


class _Sweep:
    """The kinematic sweep of the approach for one `SimModel` (module docstring, "Sweep").

    Holds the gripper alone (`grip`: a model of the gripper only, checked at construction to
    move bit-identically to the gripper of the scene; else the scene with contacts disabled),
    the objects' trajectory over the approach and settle phases while the gripper touches
    nothing (`rest_*`, states before each step 0 .. T) and a copy of the scene in which only
    the gripper collides (`collide`).
    """

    # A gripper moved alone while a finger met its limit is off the scene's by rounding: on
    # 456 such cup grasps positions by <= 8e-10 m (99 % by < 1e-17), first touches by
    # <= 3e-7 N. Margins far above that:
    EPS = 1e-5  # [m] a contact deeper than this is one at the exact pose too
    DELTA = 1e-2  # [N] a first touch this far above f_contact is one in the exact run too

    def __init__(self, sim: SimModel):
        m, cfg = sim.mj_model, sim.cfg
        self.sim, self.T = sim, cfg.phases.settle
        if np.any(m.geom_margin != 0) or np.any(m.geom_gap != 0):
            raise ValueError("sweep: every geom needs margin 0 and gap 0 (a contact is then a "
                             "penetration, which the sweep tests)")
        if m.npair:
            raise ValueError("sweep: explicit contact pairs (<pair>) are not supported")
        bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in G.GRIPPER_BODIES]
        grip_geom = np.isin(m.geom_bodyid, bodies)
        joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
                  for j in G.BASE_JOINTS + G.FINGER_JOINTS]
        self.gq = np.asarray(m.jnt_qposadr[joints])
        self.gdof = np.asarray(m.jnt_dofadr[joints])
        if m.body_dofnum[bodies].sum() != len(joints):
            raise ValueError("sweep: the gripper must be the bodies and joints of "
                             "mjxgrasp.sim.gripper")
        # the gripper's joints are one block of qpos in the scenes built here: slices, cheaper
        # than index arrays in the per-step loop
        g0, v0 = int(self.gq[0]), int(self.gdof[0])
        self.gq_s = (slice(g0, g0 + 8) if np.array_equal(self.gq, np.arange(g0, g0 + 8))
                     else self.gq)
        self.gdof_s = (slice(v0, v0 + 8) if np.array_equal(self.gdof, np.arange(v0, v0 + 8))
                       else self.gdof)
        self.oq = np.setdiff1d(np.arange(m.nq), self.gq)
        self.odof = np.setdiff1d(np.arange(m.nv), self.gdof)
        self.nq, self.nv = m.nq, m.nv
        self.grip = self._gripper_model(sim)
        self.alone = self.grip.nq == 8

        # the objects while the gripper touches nothing: its geoms do not collide
        mr = copy.copy(m)
        mr.geom_contype[grip_geom] = 0
        mr.geom_conaffinity[grip_geom] = 0
        dr = mujoco.MjData(mr)
        T = self.T
        self.rest_time = np.zeros(T + 1)
        self.rest_qpos = np.zeros((T + 1, m.nq))  # full rows; the gripper part is overwritten
        self.rest_qvel = np.zeros((T + 1, m.nv))
        self.rest_warm = np.zeros((T + 1, m.nv))
        for t in range(T + 1):
            if t:
                mujoco.mj_step(mr, dr)
            self.rest_time[t] = dr.time
            self.rest_qpos[t], self.rest_qvel[t] = dr.qpos, dr.qvel
            self.rest_warm[t] = dr.qacc_warmstart
        # objects that warn at rest: no sweep (every grasp is stepped from step 0)
        self.usable = not any(dr.warning[w].number > 0
                              for w in _OVERFLOW_WARNINGS + _UNSTABLE_WARNINGS)

        # the scene's gripper contacts only: every other geom keeps just the bits that meet
        # the gripper's, then the pair sets are compared
        grip_type = np.bitwise_or.reduce(m.geom_contype[grip_geom])
        grip_aff = np.bitwise_or.reduce(m.geom_conaffinity[grip_geom])
        ms = copy.copy(m)
        ms.geom_contype[~grip_geom] &= grip_aff
        ms.geom_conaffinity[~grip_geom] &= grip_type
        if _pairs(ms, grip_geom, others=True):
            raise ValueError("sweep: the scene's objects share contact bits with the gripper")
        if _pairs(ms, grip_geom) != _pairs(m, grip_geom):
            raise RuntimeError("sweep: the gripper-only copy lost a gripper contact pair")
        self.collide = ms
        self._datas: dict = {}

    @staticmethod
    def _gripper_model(sim: SimModel):
        """A model of the gripper alone with the scene's options, if it moves bit-identically
        to the scene's gripper over the approach (two reference grasps far above the scene,
        one with closed fingers at their limit); else the scene with contacts disabled."""
        m = sim.mj_model
        spec = mujoco.MjSpec()
        G.add_gripper(spec)
        configure(spec, sim.cfg)
        alone = spec.compile()
        for name in dir(m.opt):
            if not name.startswith("_"):
                try:
                    setattr(alone.opt, name, getattr(m.opt, name))
                except (AttributeError, TypeError):
                    pass
        # it has nothing to collide (fingers excluded, palm their parent) and its sensors are
        # not read: skipping both changes no state (checked below), ~1.5 of ~7.7 us a step
        alone.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                                      | mujoco.mjtDisableBit.mjDSBL_SENSOR)
        free = copy.copy(m)
        free.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        T = sim.cfg.phases.settle
        ref = _far_grasps(sim)
        state0, ctrl = initial_states(sim, ref), controls(sim, ref)[:, :T]
        for candidate, is_alone in ((alone, True), (free, False)):
            if all(_same_gripper_motion(sim, candidate, is_alone, state0[i], ctrl[i])
                   for i in range(ref.m)):
                return candidate
        raise RuntimeError("sweep: neither the gripper alone nor the contact-free scene moves "
                           "like the scene's gripper")

    def thread_datas(self, k: int):
        """(gripper data, collision data) of worker thread k."""
        if k not in self._datas:
            self._datas[k] = (mujoco.MjData(self.grip), mujoco.MjData(self.collide))
        return self._datas[k]

    def eligible(self, state0) -> np.ndarray:
        """(M,) whether each initial state (M, nstate) has the objects where the rest
        trajectory starts (and the scene's objects rest without warnings)."""
        nq, nv = self.nq, self.nv
        q, v = state0[:, 1:1 + nq], state0[:, 1 + nq:1 + nq + nv]
        return (self.usable & (state0[:, 0] == self.rest_time[0])
                & (q[:, self.oq] == self.rest_qpos[0, self.oq]).all(1)
                & (v[:, self.odof] == self.rest_qvel[0, self.odof]).all(1))

    def first_contact(self, dg, ds, s0, c):
        """The first step k (0 .. T - 1) of the approach and settle phases whose pose has a
        gripper contact, T if none; `dg` then holds the gripper's state before step k (moved
        alone through steps 0 .. k - 1 under the controls `c`).

        Returns (k, exact, robust): `exact`, the gripper alone met no constraint (a finger at
        its joint limit) in those steps, so its state is the scene's bit for bit; `robust`,
        every contact at k is deeper than `EPS`.
        """
        T, gq, nq = self.T, self.gq_s, self.nq
        model, grip, rest = self.collide, self.grip, self.rest_qpos
        kinematics, collision, step = mujoco.mj_kinematics, mujoco.mj_collision, mujoco.mj_step
        mujoco.mj_resetData(grip, dg)
        if self.alone:
            dg.qpos[:] = s0[1:1 + nq][self.gq]
            dg.qvel[:] = s0[1 + nq:][self.gdof]
            q = dg.qpos  # live view
        else:
            mujoco.mj_setState(grip, dg, s0, STATE)
        dg.time = s0[0]
        u, sq = dg.ctrl, ds.qpos
        exact = True
        for t in range(T):
            sq[:] = rest[t]
            sq[gq] = q if self.alone else dg.qpos[gq]
            kinematics(model, ds)
            collision(model, ds)
            if ds.ncon:
                return t, exact, bool((ds.contact.dist[:ds.ncon] < -self.EPS).all())
            u[:] = c[t]
            step(grip, dg)
            if dg.nefc:
                exact = False
        return T, exact, True

    def compose(self, d, dg, k: int) -> None:
        """`d` (a data of the scene) := the state before step k of a grasp whose gripper did
        not touch anything before it: the objects from the rest trajectory, the gripper (state
        and solver warm start) from `dg`."""
        mujoco.mj_resetData(self.sim.mj_model, d)
        d.time = self.rest_time[k]
        d.qpos[:] = self.rest_qpos[k]
        d.qvel[:] = self.rest_qvel[k]
        d.qacc_warmstart[:] = self.rest_warm[k]
        gq, gv = self.gq_s, self.gdof_s
        if self.alone:
            d.qpos[gq], d.qvel[gv], d.qacc_warmstart[gv] = dg.qpos, dg.qvel, dg.qacc_warmstart
        else:
            d.qpos[gq], d.qvel[gv] = dg.qpos[gq], dg.qvel[gv]
            d.qacc_warmstart[gv] = dg.qacc_warmstart[gv]

    @staticmethod
    def warnings(ds) -> int:
        """Contact-overflow warnings of a collision data so far (a sweep that dropped contacts
        raised the count)."""
        return sum(ds.warning[w].number for w in _OVERFLOW_WARNINGS)


def _pairs(m, grip_geom, others: bool = False) -> set:
    """Geom pairs that contype/conaffinity allow to collide (different bodies, not excluded):
    those with a gripper geom, or (others) those without."""
    out = set()
    ex = {(int(a), int(b)) for a, b in zip(m.exclude_signature >> 16,
                                             m.exclude_signature & 0xFFFF)}
    for i in range(m.ngeom):
        for j in range(i + 1, m.ngeom):
            bi, bj = int(m.geom_bodyid[i]), int(m.geom_bodyid[j])
            if (bool(grip_geom[i] or grip_geom[j]) == others or bi == bj
                    or (min(bi, bj), max(bi, bj)) in ex):
                continue
            ti, tj = m.geom_contype[i], m.geom_contype[j]
            if (ti & m.geom_conaffinity[j]) or (tj & m.geom_conaffinity[i]):
                out.add((i, j))
    return out


def _far_grasps(sim: SimModel) -> Grasps:
    """Two grasps 3 m above the table (nothing to touch): fingers half open, and closed at
    their joint limit."""
    from mjxgrasp.frames import make_grasps

    return make_grasps([[0.1, -0.2, 3.0], [-0.3, 0.1, 3.2]],
                       [[0.3, -0.2, -0.93], [-0.5, 0.4, 0.77]],
                       [[1.0, 0.2, 0.1], [0.1, 1.0, 0.3]], [1, 2], [0.04, 0.0],
                       orthonormalize=True)


def _same_gripper_motion(sim, model, alone, s0, c) -> bool:
    """Whether `model` (the gripper alone if `alone`, else a scene copy) moves the gripper
    bit-identically to the scene under controls `c` from `s0` (state, velocity, warm start)
    for as long as it meets no constraint."""
    m = sim.mj_model
    d, dm = mujoco.MjData(m), mujoco.MjData(model)
    mujoco.mj_resetData(m, d)
    mujoco.mj_setState(m, d, s0, STATE)
    nq = m.nq
    joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
              for j in G.BASE_JOINTS + G.FINGER_JOINTS]
    gq, gdof = m.jnt_qposadr[joints], m.jnt_dofadr[joints]
    mujoco.mj_resetData(model, dm)
    if alone:
        dm.qpos[:], dm.qvel[:] = s0[1:1 + nq][gq], s0[1 + nq:][gdof]
        dm.time = s0[0]
        mq, mv = slice(None), slice(None)
    else:
        mujoco.mj_setState(model, dm, s0, STATE)
        mq, mv = gq, gdof
    for t in range(c.shape[0]):
        d.ctrl[:] = dm.ctrl[:] = c[t]
        mujoco.mj_step(m, d)
        mujoco.mj_step(model, dm)
        if dm.nefc:  # a finger at its limit: the scene's solver start may differ from here on
            return t > 0
        if not (np.array_equal(d.qpos[gq], dm.qpos[mq])
                and np.array_equal(d.qvel[gdof], dm.qvel[mv])
                and np.array_equal(d.qacc_warmstart[gdof], dm.qacc_warmstart[mv])):
            return False
    return True


class CRunner:
    """Threaded C rollouts for one `SimModel`.

    Args:
      sim: the model.
      nthread: threads (default: all cores, `os.cpu_count()`).
      chunk: grasps per `rollout` call (memory: chunk * steps * (nstate + nsensordata) doubles).
      early_exit: stop grasps whose code is decided by an early contact (module docstring).
      stop_decided: also stop the grasps whose closing failed (R_fl, R_ft, R_fh, R_fc) at the
        end of the dwell, where that code is decided; they lift nothing (module docstring).
        Implies early_exit.
      sweep: find each grasp's first contact before the target pose by moving the gripper
        alone and colliding it with the resting objects (module docstring, "Sweep"); the
        scene is stepped from there only. Implies early_exit; same results.
      processes: run the chunks in `nthread` spawned single-threaded worker processes
        (module docstring, "Many cores"); None: where it pays, with the early exit on more
        than one thread and at least PROCESS_MIN grasps in a call.
    """

    backend = "c"  # its name in the engine registry (`mjxgrasp.sim.engines`)

    def __init__(self, sim: SimModel, nthread: int | None = None, chunk: int = 256,
                 early_exit: bool = False, *, stop_decided: bool = False, sweep: bool = False,
                 processes: bool | None = None):
        self.sim = sim
        self.nthread = int(nthread or os.cpu_count() or 1)
        self.chunk = int(chunk)
        self.stop_decided = bool(stop_decided)
        self.sweep = bool(sweep)
        self.early_exit = bool(early_exit) or self.stop_decided or self.sweep
        if self.nthread < 1 or self.chunk < 1:
            raise ValueError(f"nthread and chunk must be >= 1, got {self.nthread}, {self.chunk}")
        m = sim.mj_model
        self.datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._pool = None  # the early exit's stepping threads, made on first use
        self._sweep = _Sweep(sim) if self.sweep else None
        # grasps by sweep path so far: not swept, exact, R_fe at a robust touch, from step 0
        self.sweep_paths = np.zeros(4, int)
        self.processes = processes
        self._procs = None  # the worker processes, made on first use
        install_warning_log()

    def options(self) -> dict:
        """The engine options, for result files."""
        return dict(engine="c", nthread=self.nthread, chunk=self.chunk,
                    early_exit=self.early_exit, stop_decided=self.stop_decided,
                    sweep=self.sweep, processes=self.processes)

    def _use_processes(self, m: int) -> bool:
        if self.processes is not None:
            return bool(self.processes) and self.nthread > 1
        return self.early_exit and self.nthread > 1 and m >= PROCESS_MIN

    def close(self) -> None:
        """End the worker processes (if any were started)."""
        if self._procs is not None:
            self._procs.terminate()
            self._procs.join()
            self._procs = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

    def _stream_processes(self, g: Grasps, state):
        """`stream` through the worker processes: chunk k of `g` runs in a worker's own
        single-threaded CRunner (the same options), results in order."""
        import multiprocessing as mp

        if self._procs is None:
            opts = dict(chunk=self.chunk, early_exit=self.early_exit,
                        stop_decided=self.stop_decided, sweep=self.sweep)
            self._procs = mp.get_context("spawn").Pool(
                self.nthread, initializer=_worker_init, initargs=(self.sim, opts))
        jobs = ((start, take(g, np.arange(start, min(g.m, start + self.chunk))), state)
                for start in range(0, g.m, self.chunk))
        for start, stop, acc, paths in self._procs.imap(_worker_task, jobs):
            self.sweep_paths += paths
            yield start, stop, acc

    def _map(self, work, m: int) -> None:
        """Run `work(k)` in min(nthread, m) threads (k: the thread's index)."""
        import concurrent.futures

        if self._pool is None:
            self._pool = concurrent.futures.ThreadPoolExecutor(self.nthread)
        if min(self.nthread, m) == 1:
            work(0)
            return
        for f in [self._pool.submit(work, k) for k in range(min(self.nthread, m))]:
            f.result()  # re-raises a worker's exception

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

    def _until_contact(self, state0, ctrl, go_on: int = 0):
        """Step each grasp alone through `ctrl` (M, T + go_on, nu) from `state0`, stopping at
        its first contact (`outcomes.touching`) in the first T steps; with `sweep`, from the
        step of its first contact found by the sweep. A grasp that ran the T steps without a
        contact goes on for the `go_on` steps after them. Returns (summary of the steps run,
        whether each grasp ran all T steps without a contact, their full physics states and
        solver warm starts after the last step run)."""
        sim, m, T = self.sim, state0.shape[0], ctrl.shape[1] - go_on
        model, cfg = sim.mj_model, sim.cfg
        if T > cfg.phases.settle:
            raise ValueError(f"stepping to the first contact covers the approach and settle "
                             f"phases ({cfg.phases.settle} steps), got {T}")
        sw = self._sweep
        if sw is not None and T != sw.T:
            raise ValueError(f"the sweep covers all {sw.T} steps to the target pose, got {T}")
        sens = np.zeros((m, T, model.nsensordata))
        sens2 = np.zeros((m, go_on, model.nsensordata))
        went_on = np.zeros(m, bool)
        length = np.zeros(m, int)
        over, unstable = np.zeros(m, bool), np.zeros(m, bool)
        state_end = np.zeros((m, state0.shape[1]))
        warm_end = np.zeros((m, model.nv))
        paths = np.zeros(m, int)  # sweep: 0 not swept, 1 exact, 2 R_fe at a robust touch, 3 from 0
        eligible = sw.eligible(state0) if sw is not None else None

        # the R_fe test of `outcomes.touching` on Python floats (the same sum in the same order,
        # cheaper than numpy per step: the threads hold the GIL only between `mj_step`s)
        cols, f_contact = [int(c) for c in sim.sens.touch_all], float(cfg.f_contact)

        rows = iter(range(m))  # shared by the threads: each takes the next grasp when free

        def work(k):
            d = self.datas[k]
            u, sd = d.ctrl, d.sensordata  # live views
            if sw is not None:
                dg, ds = sw.thread_datas(k)
            for i in rows:
                t0, out, c = 0, sens[i], ctrl[i]
                if sw is not None and eligible[i]:
                    n_warn = sw.warnings(ds)
                    t0, exact, robust = sw.first_contact(dg, ds, state0[i], ctrl[i])
                    if sw.warnings(ds) > n_warn:
                        t0 = 0  # contacts dropped in the sweep: step this grasp from 0
                    elif t0 and not exact:
                        # The gripper alone is off by rounding (a finger met its limit: the
                        # scene's solver starts from its own choice of warm start). A first
                        # touch well above f_contact at a robust contact decides R_fe as in
                        # the exact run; anything else is stepped from 0.
                        if robust and t0 < T:
                            sw.compose(d, dg, t0)
                            u[:] = c[t0]
                            mujoco.mj_step(model, d)
                            if (sum(sd[j] for j in cols) > f_contact + sw.DELTA
                                    and not any(d.warning[w].number > 0 for w in
                                                _OVERFLOW_WARNINGS + _UNSTABLE_WARNINGS)):
                                out[t0:] = sd
                                length[i] = t0 + 1
                                mujoco.mj_getState(model, d, state_end[i], STATE)
                                warm_end[i] = d.qacc_warmstart
                                paths[i] = 2
                                continue
                        t0 = 0
                        paths[i] = 3
                    else:
                        paths[i] = 1
                if t0:
                    sw.compose(d, dg, t0)
                else:
                    mujoco.mj_resetData(model, d)
                    mujoco.mj_setState(model, d, state0[i], STATE)
                t, touched = t0 - 1, False  # t0 == T: reached the target pose untouched
                for t in range(t0, T):
                    u[:] = c[t]
                    mujoco.mj_step(model, d)
                    out[t] = sd
                    if sum(sd[j] for j in cols) > f_contact:
                        touched = True
                        break
                out[t + 1:] = out[t]  # a stopped grasp's last step, repeated (the fold below)
                length[i] = t + 1
                if go_on and not touched:
                    out2 = sens2[i]
                    for t in range(go_on):
                        u[:] = c[T + t]
                        mujoco.mj_step(model, d)
                        out2[t] = sd
                    went_on[i] = True
                over[i], unstable[i] = WARNINGS.record(d)
                mujoco.mj_getState(model, d, state_end[i], STATE)
                warm_end[i] = d.qacc_warmstart

        self._map(work, m)
        if sw is not None:
            self.sweep_paths += np.bincount(paths, minlength=4)
        # Fold all T steps of every grasp, a stopped one's last step repeated: within the
        # approach and settle phases that changes no field but `steps` (maxima, a first step
        # and the latest opening see the same values again), which is then set to the steps
        # run. Steps the sweep skipped had no contact: all-zero rows (no touch; a later
        # recorded step overwrites the rest).
        acc = dataclasses.replace(_fold(sim, sens, 0), steps=length.copy())
        # stopped at a contact, or ran to the end without one (the fold decides R_fe)
        through = (length == T) & (acc.fe_first >= outcomes.NEVER)
        if (bad := np.flatnonzero(((length < T) & (acc.fe_first != length - 1))
                                  | (go_on and (went_on != through)))).size:
            raise RuntimeError(f"C early exit: grasps {bad[:10].tolist()} stopped at a step "
                               "that outcomes.update does not count as their first contact")
        if go_on and through.any():
            acc = outcomes.scatter(acc, through, _fold(sim, sens2[through], T, take(acc, through)))
        return _suspect(acc, over, unstable), through, state_end, warm_end

    def summaries(self, g: Grasps, state=None) -> RolloutSummary:
        """Summaries (numpy, float64) of every grasp of `g` (assumed valid)."""
        parts = [s for _, _, s in self.stream(g, state)]
        return concat(parts) if parts else outcomes.init((0,), self.sim.n_objects)

    def stream(self, g: Grasps, state=None):
        """Yield `(start, stop, RolloutSummary)` for consecutive chunks of `g` (assumed valid),
        each grasp from the `types.WorldState` `state` (None: the scene as built). The sweep
        knows the objects' rest from the scene as built: from another state its grasps are
        stepped in the scene from step 0 (`_Sweep.eligible`)."""
        settle, dwell = self.sim.cfg.phases.settle, self.sim.cfg.phases.dwell
        if state is not None:
            state = world_state.check(self.sim, state)
        if self._use_processes(g.m):
            yield from self._stream_processes(g, state)
            return
        for start in range(0, g.m, self.chunk):
            idx = np.arange(start, min(g.m, start + self.chunk))
            sub = take(g, idx)
            state0 = (initial_states(self.sim, sub) if state is None
                      else initial_states(self.sim, sub, state))
            ctrl = controls(self.sim, sub)
            if not self.early_exit:
                yield int(idx[0]), int(idx[-1]) + 1, self._summaries(state0, ctrl)
                continue
            # stop_decided: the grasps that reach the target pose untouched go on in the same
            # stepping to the end of the dwell, where their closing may have failed
            go_on = dwell - settle if self.stop_decided else 0
            first, through, state1, warm1 = self._until_contact(state0, ctrl[:, :settle + go_on],
                                                                go_on)
            on = through.copy()
            if self.stop_decided and through.any():
                failed = np.any(outcomes.closing_failures(
                    np.asarray(sub.ega)[through], first.opening_grasp[through],
                    first.side[through], self.sim.cfg), axis=0)
                on[np.flatnonzero(through)[failed]] = False
            acc = first
            if on.any():  # not decided yet: resume where they are in one rollout
                t1 = settle + go_on
                acc = outcomes.scatter(first, on, self._summaries(
                    state1[on], ctrl[on, t1:], warm1[on], t0=t1, acc=take(first, on)))
            yield int(idx[0]), int(idx[-1]) + 1, acc


# -- many cores: worker processes ---------------------------------------------------------------

_WORKER: dict = {}


def _worker_init(sim: SimModel, opts: dict) -> None:
    """A worker process's single-threaded runner (spawned: its own MuJoCo, no GIL to share)."""
    _WORKER["runner"] = CRunner(sim, nthread=1, processes=False, **opts)


def _worker_task(job):
    """(start, stop, summary, sweep paths) of one chunk in the worker's runner."""
    start, g, state = job
    r = _WORKER["runner"]
    paths0 = r.sweep_paths.copy()
    acc = concat([part for _, _, part in r.stream(g, state)])
    return start, start + g.m, acc, r.sweep_paths - paths0
