"""The same grasps in MuJoCo Warp (MJWarp): a pool of `nworld` worlds on a CUDA GPU (or Warp's
CPU device) through which a queue of grasps streams, each world refilled with the next grasp
the step its own grasp is decided.

The protocol is the other engines': the initial state comes from `sim.state.joints` (the
objects where the `types.WorldState` puts them) with the gripper at the grasp's pre-grasp pose
(`protocol.initial_base`), everything else reset as `mj_resetData` does; the open-loop controls
are `protocol.combine` of the grasp's `protocol.control_terms` and the step's `protocol.ramps`
(computed on the host in float64, combined on the device in float32); the recorded
`sensordata` is folded by the same `outcomes.update` (traced in JAX on the record, on the
record's device) and `outcomes.finalize`.

The pool (one protocol step, captured once as a CUDA graph and replayed):
  1. `set_ctrl`: each world's controls at its own step `t` of its own grasp;
  2. `mujoco_warp.step`;
  3. `record`: the world's `sensordata` into the record `(T, chunk, nsensordata)` at (t, its
     grasp); divergence and lost contacts noted per grasp; then, if the grasp is decided, its
     step count is written and the world claims the next grasp of the queue (an atomic
     counter) or, when the queue is empty, goes idle (parked 1 m above the origin, its
     steps ignored);
  4. `reset_data` of the worlds that changed grasp (MJWarp's per-world reset: the state of a
     fresh world, warm start included) and `init_worlds`: their grasp's initial state.
A world's grasp is decided (with `early_exit`): at its first touch before the target pose
(R_fe; `outcomes.touching`), at a divergence or a lost contact (R_UNSTABLE / R_OVERFLOW, which
no later step changes), with `stop_decided` also at the end of the dwell if it failed closing
(`outcomes.closing_bounds`: R_fl, R_ft, R_fh, R_fc); otherwise at the protocol's last step.
Without `early_exit` every grasp runs all T steps (the pool refills at T).
The host replays `check_every` steps between two reads of the finished-grasp counter.
A refilled world starts from exactly the state a fresh `Data` would give it, so its grasp
takes the steps it takes in an uninterrupted run (tested on Warp's CPU device, where kernels
run one thread after another: bit for bit). On a GPU, MJWarp's atomics make the order of
contacts and sums vary between runs at the rounding level, refill or not.

What the early exits change (as in the C engine, `engines`): a stopped grasp lifts nothing
(`lifted`, `opening`, `rise`, `steps` are those of a grasp stopped there); no code changes,
except with `stop_decided` where the uninterrupted run diverges or loses contacts after the
dwell of a grasp that failed closing (it would then be coded R_UNSTABLE / R_OVERFLOW).

Memory: the record holds `n_steps * chunk * nsensordata` float32 (cup, chunk 2^18: 3.0 GB;
box_cup_bottle: 5.2 GB); `chunk` grasps are one wave (one `stream` item); the last wave of a
call may be shorter.

Choices:
- `mujoco_warp` (PyPI, the `warp` extra) rather than MJX's `impl="warp"`: MJX's Warp path
  wraps the same kernels in JAX FFI calls, and the MJX rollout (`sim.rollout`) reads MJX-JAX
  internals (the contact array for the overflow test, the SAT box depth) that the Warp
  implementation does not have; the direct API also gives the per-world overflow bits and the
  per-world reset that the pool needs. mujoco-warp 4.1.0 (the newest) with warp-lang 1.18.0
  (the version MJX 3.17's own `warp` extra pins) runs the pinned mujoco 4.0.1's models.
- The physics is the C model's (`sim.mj_model`): the MJX-only knobs of `SimConfig` do not
  apply. Warp computes in float32 (as MJX on a GPU; C in float64).
- Contact overflow. MJWarp keeps contacts in one pool of `nconmax * nworld` for all worlds and
  constraints in `njmax` rows per world; a step that runs out sets bits of the world's
  `Data.overflow` mask (nefc > njmax: that world; a full contact pool: every world, MJWarp
  cannot tell whose contacts were dropped). The first step at which any lost-contact bit is
  set is the grasp's `overflow_first` (R_OVERFLOW). The solver's iteration-limit bits are not
  losses (the protocol runs 6 Newton iterations on purpose, as in C) and are ignored.
- Divergence: a world whose `qpos` or `qvel` is not finite, or whose `qacc` exceeds mjMAXVAL,
  at a step (MJWarp does not reset it, unlike C) is `unstable_first` there (R_UNSTABLE), the
  test of `rollout.diverged`.

Capabilities: registered in `mjxgrasp.sim.engines` (the module constants DEVICES, EARLY_EXIT,
FLOAT64, THREADS say the same). Kernels compile on first use into Warp's kernel cache
(`~/.cache/warp`): ~75 s of CPU for the cup model on Warp's CPU device, seconds once cached.
"""

# no `from __future__ import annotations`: Warp evaluates the kernels' annotations, which name
# the locally imported `wp`
import copy

import numpy as np

from mjxgrasp.sim import outcomes, protocol
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import Grasps, RolloutSummary, concat, take

DEVICES = ("cpu", "cuda")
EARLY_EXIT = True
FLOAT64 = False
THREADS = 1  # Warp's CPU device: one thread
NWORLD_CUDA = 16384  # worlds in the pool on a GPU
NWORLD_CPU = 64
CHUNK_CUDA = 1 << 18  # grasps a wave on a GPU (the record: module docstring)
# Capacities (module docstring, "Contact overflow"): the C engine needs at most 75 contacts and
# 225 constraint rows in a world of the mixed cup, cup_knife and box_cup_bottle sets; MJWarp
# pools contacts over all worlds, so 64 a world on average leaves room for the few that touch
# most. Measured on an H100 (benchmarks/NOTES_speed.md): 256 / 64 instead of 400 / 128 is
# 7-11 % more grasps/s on the ERG scenes with the same codes. A world that would need more is
# R_OVERFLOW, never silently truncated.
NCONMAX = 64  # contacts per world (MJWarp pools nconmax * nworld)
NJMAX = 256  # constraint rows per world
CHECK_EVERY = 10  # protocol steps between two reads of the finished-grasp counter
STEPS_PER_GRASP = 20  # run_in_turn: fewest steps an early-exit grasp takes on average (ERG: 23-45)
PARK_Z = 1.0  # m, height of an idle world's gripper above the table plane
BOX_BOX = "primitive"  # the box-box collider (WarpRunner)
MAXVAL = 1e10  # MuJoCo's mjMAXVAL (as `rollout.MAXVAL`)
INSTALL = "pip install 'mjxgrasp[warp]' (mujoco-warp, warp-lang)"


def import_warp():
    """(warp, mujoco_warp), or ImportError naming the extra to install."""
    try:
        import mujoco_warp
        import warp
    except ImportError as e:
        raise ImportError(f"the warp backend needs MuJoCo Warp: {INSTALL} ({e})") from e
    # no banner and no line per kernel module loaded on stdout (warnings still show)
    warp.config.quiet = True
    if hasattr(warp, "LOG_WARNING"):
        warp.config.log_level = warp.LOG_WARNING
    return warp, mujoco_warp


def available() -> bool:
    """Whether mujoco_warp and warp import."""
    try:
        import_warp()
    except ImportError:
        return False
    return True


def cuda_available() -> bool:
    """Whether MuJoCo Warp is installed and Warp sees a CUDA GPU (what `--backend auto` asks
    before it picks this engine)."""
    if not available():
        return False
    import warp

    try:
        return warp.get_cuda_device_count() > 0
    except Exception:  # no driver: Warp's CPU device only
        return False


def lost_contact_bits(mjw) -> int:
    """The `Data.overflow` bits that mean contacts or constraints were dropped (or a contact's
    depth not computed): all but the solver's iteration limits and the divergence flag."""
    T = mjw.OverflowType
    bits = int(T.ALL)
    for name in ("ITERATIONS", "LS_ITERATIONS", "BADQACC"):
        bits &= ~int(getattr(T, name, 0))
    return bits


_KERNELS = None


def _kernels():
    """The backend's own Warp kernels, defined on first use (warp is an optional import)."""
    global _KERNELS
    if _KERNELS is not None:
        return _KERNELS
    import warp as wp

    @wp.kernel
    def set_ctrl(gid: wp.array(dtype=wp.int32), tw: wp.array(dtype=wp.int32),
                 terms: wp.array2d(dtype=wp.float32), ramps: wp.array2d(dtype=wp.float32),
                 park: wp.array(dtype=wp.float32), lift: wp.float32,
                 ctrl: wp.array2d(dtype=wp.float32)):
        # protocol.combine, term by term, in its order of operations
        w = wp.tid()
        g = gid[w]
        if g < 0:
            for j in range(8):
                ctrl[w, j] = park[j]
            return
        t = tw[w]
        s_app = ramps[t, 0]
        s_grasp = ramps[t, 1]
        s_lift = ramps[t, 2]
        ctrl[w, 0] = (terms[g, 0] + s_app * terms[g, 3]) + 0.0 * s_lift
        ctrl[w, 1] = (terms[g, 1] + s_app * terms[g, 4]) + 0.0 * s_lift
        ctrl[w, 2] = (terms[g, 2] + s_app * terms[g, 5]) + lift * s_lift
        ctrl[w, 3] = terms[g, 6]
        ctrl[w, 4] = terms[g, 7]
        ctrl[w, 5] = terms[g, 8]
        q = terms[g, 9] + s_grasp * terms[g, 10]
        ctrl[w, 6] = q
        ctrl[w, 7] = q

    @wp.kernel
    def record(gid: wp.array(dtype=wp.int32), tw: wp.array(dtype=wp.int32),
               sensordata: wp.array2d(dtype=wp.float32), qpos: wp.array2d(dtype=wp.float32),
               qvel: wp.array2d(dtype=wp.float32), qacc: wp.array2d(dtype=wp.float32),
               overflow: wp.array(dtype=wp.int32), lost: wp.int32, maxval: wp.float32,
               touch_all: wp.array(dtype=wp.int32), touch_side: wp.array(dtype=wp.int32),
               finger_q: wp.array(dtype=wp.int32), bounds: wp.array2d(dtype=wp.float32),
               side_acc: wp.array(dtype=wp.float32), n_steps: wp.int32, settle: wp.int32,
               grasp: wp.int32, dwell: wp.int32, f_contact: wp.float32, early: wp.int32,
               decided: wp.int32, n_grasps: wp.array(dtype=wp.int32),
               rec: wp.array3d(dtype=wp.float32), steps_out: wp.array(dtype=wp.int32),
               over_out: wp.array(dtype=wp.int32), unst_out: wp.array(dtype=wp.int32),
               queue: wp.array(dtype=wp.int32), refill: wp.array(dtype=wp.bool)):
        w = wp.tid()
        refill[w] = False
        g = gid[w]
        if g < 0:
            return
        t = tw[w]
        for j in range(sensordata.shape[1]):
            rec[t, g, j] = sensordata[w, j]
        bad = int(0)
        for i in range(qpos.shape[1]):
            if not wp.isfinite(qpos[w, i]):
                bad = int(1)
        for i in range(qvel.shape[1]):
            # `not (|a| <= MAXVAL)` is also true for NaN
            if not wp.isfinite(qvel[w, i]) or not (wp.abs(qacc[w, i]) <= maxval):
                bad = int(1)
        lost_now = int(0)
        if (overflow[w] & lost) != 0:
            lost_now = int(1)
        if bad != 0:
            unst_out[g] = wp.min(unst_out[g], t)
        if lost_now != 0:
            over_out[g] = wp.min(over_out[g], t)
        stop = int(0)
        if t >= n_steps - 1:
            stop = int(1)
        if early != 0:
            if bad != 0 or lost_now != 0:
                stop = int(1)
            # outcomes.touching, before the target pose: R_fe
            touch = float(0.0)
            for k in range(touch_all.shape[0]):
                touch = touch + sensordata[w, touch_all[k]]
            if t < settle and touch > f_contact:
                stop = int(1)
        if decided != 0:
            if t >= grasp and t < dwell:
                side = float(0.0)
                for k in range(touch_side.shape[0]):
                    side = side + sensordata[w, touch_side[k]]
                side_acc[w] = wp.max(side_acc[w], side)
            if t == dwell - 1:
                opening = float(0.0)
                for k in range(finger_q.shape[0]):
                    opening = opening + sensordata[w, finger_q[k]]
                if opening < bounds[g, 0] or opening > bounds[g, 1] or side_acc[w] < bounds[g, 2]:
                    stop = int(1)
        if stop == 0:
            tw[w] = t + 1
            return
        steps_out[g] = t + 1
        wp.atomic_add(queue, 1, 1)  # grasps finished
        nxt = wp.atomic_add(queue, 0, 1)  # the next grasp of the queue
        if nxt < n_grasps[0]:
            gid[w] = nxt
        else:
            gid[w] = -1
        tw[w] = 0
        side_acc[w] = 0.0
        refill[w] = True

    @wp.kernel
    def init_worlds(refill: wp.array(dtype=wp.bool), gid: wp.array(dtype=wp.int32),
                    terms: wp.array2d(dtype=wp.float32), qpos_t: wp.array(dtype=wp.float32),
                    qvel_t: wp.array(dtype=wp.float32), base_adr: wp.array(dtype=wp.int32),
                    finger_adr: wp.array(dtype=wp.int32), park: wp.array(dtype=wp.float32),
                    qpos: wp.array2d(dtype=wp.float32), qvel: wp.array2d(dtype=wp.float32)):
        w = wp.tid()
        if not refill[w]:
            return
        for i in range(qpos.shape[1]):
            qpos[w, i] = qpos_t[i]
        for i in range(qvel.shape[1]):
            qvel[w, i] = qvel_t[i]
        g = gid[w]
        if g < 0:
            for k in range(6):
                qpos[w, base_adr[k]] = park[k]
            qpos[w, finger_adr[0]] = park[6]
            qpos[w, finger_adr[1]] = park[7]
            return
        # protocol.initial_base: (pre, yaw, pitch, roll), fingers at delta / 2
        for k in range(3):
            qpos[w, base_adr[k]] = terms[g, k]
            qpos[w, base_adr[3 + k]] = terms[g, 6 + k]
        qpos[w, finger_adr[0]] = terms[g, 9]
        qpos[w, finger_adr[1]] = terms[g, 9]

    _KERNELS = (set_ctrl, record, init_worlds)
    return _KERNELS


def _fold_fn(sim: SimModel, chunk: int):
    """A jitted `(record (T, chunk, S), steps, overflow_first, unstable_first) ->
    RolloutSummary`: `outcomes.update` over each grasp's recorded steps (t < steps)."""
    import jax
    import jax.numpy as jnp

    cfg, sens, k = sim.cfg, sim.sens, sim.n_objects

    def fold(rec, steps, over, unst):
        def body(acc, t):
            new = outcomes.update(acc, rec[t], t, sens, cfg, overflow=over <= t,
                                  unstable=unst <= t, xp=jnp)
            live = t < steps

            def pick(n, o):
                return jnp.where(live.reshape(live.shape + (1,) * (n.ndim - 1)), n, o)

            return jax.tree_util.tree_map(pick, new, acc), None

        acc0 = outcomes.init((chunk,), k, xp=jnp)
        acc, _ = jax.lax.scan(body, acc0, jnp.arange(cfg.n_steps))
        return acc

    return jax.jit(fold)


class WarpRunner:
    """Batched MuJoCo Warp rollouts for one `SimModel` through a pool of worlds (module
    docstring).

    Args:
      sim: the model.
      chunk: grasps a wave (default: CHUNK_CUDA on a GPU; 4 * nworld on the CPU device).
      device: a Warp device ('cpu', 'cuda', 'cuda:1'; default: Warp's preferred one, the
        first GPU if there is one).
      graph: replay one captured protocol step (default), else launch every kernel.
      nconmax, njmax: contacts and constraint rows per world (module docstring).
      early_exit: stop each grasp the step its code is decided (R_fe, divergence, lost
        contacts) and refill its world; False: every grasp runs all T steps.
      stop_decided: with early_exit, also stop the closing failures at the end of the dwell
        (None: as early_exit).
      nworld: worlds in the pool (default: NWORLD_CUDA on a GPU, NWORLD_CPU on the CPU, at
        most `chunk`).
      check_every: protocol steps between two reads of the finished-grasp counter.
      opt: MJWarp `Model.opt` fields to set after `put_model` (e.g. {'broadphase': 1}): the
        speed levers of benchmarks/NOTES_speed.md; None: MJWarp's defaults.
      box_box: 'primitive' (MJWarp's box-box collider, the algorithm of MuJoCo C's
        `mjc_BoxBox`) or 'convex' (MJWarp's default for box pairs: GJK/EPA with a
        multi-contact manifold; module docstring).
    Raises:
      ImportError: mujoco_warp / warp are not installed.
      ValueError: chunk, nworld, nconmax, njmax or check_every < 1, stop_decided without
        early_exit, or a device that is neither CPU nor CUDA.
    """

    backend = "warp"  # its name in the engine registry (`mjxgrasp.sim.engines`)

    def __init__(self, sim: SimModel, chunk: int | None = None, device=None,
                 graph: bool = True, nconmax: int = NCONMAX, njmax: int = NJMAX,
                 early_exit: bool = False, stop_decided: bool | None = None,
                 nworld: int | None = None, check_every: int = CHECK_EVERY,
                 opt: dict | None = None, box_box: str = BOX_BOX):
        import mujoco

        wp, mjw = import_warp()
        if stop_decided is None:
            stop_decided = early_exit
        if stop_decided and not early_exit:
            raise ValueError("stop_decided needs early_exit")
        for name, v in (("chunk", chunk if chunk is not None else 1),
                        ("nworld", nworld if nworld is not None else 1), ("nconmax", nconmax),
                        ("njmax", njmax), ("check_every", check_every)):
            if v < 1:
                raise ValueError(f"{name} must be >= 1, got {v}")
        self.device = wp.get_device(device)
        if not (self.device.is_cpu or self.device.is_cuda):
            raise ValueError(f"the warp backend runs on {' or '.join(DEVICES)}, got {self.device}")
        m, cfg = sim.mj_model, sim.cfg
        if box_box not in ("primitive", "convex"):
            raise ValueError(f"box_box must be 'primitive' or 'convex', got {box_box!r}")
        if m.nu != 8:
            raise ValueError(f"the warp backend drives the 8 gripper actuators, model has {m.nu}")
        self.sim = sim
        cuda = self.device.is_cuda
        if nworld is None:  # no more worlds than a wave has grasps
            nworld = min(NWORLD_CUDA if cuda else NWORLD_CPU, chunk or 1 << 30)
        self.nworld = int(nworld)
        self.chunk = int(chunk or (CHUNK_CUDA if cuda else 4 * self.nworld))
        self.graph = bool(graph)
        self.early_exit, self.stop_decided = bool(early_exit), bool(stop_decided)
        self.check_every = int(check_every)
        self._wp, self._mjw = wp, mjw
        self._kernels = _kernels()
        self._lost = lost_contact_bits(mjw)
        n, T, S, G = self.nworld, cfg.n_steps, m.nsensordata, self.chunk
        ph = cfg.phases
        self._phase = (T, ph.settle, ph.grasp, ph.dwell)
        park = np.zeros(8)
        park[2] = PARK_Z
        self.stats = {"waves": 0, "pool_steps": 0, "grasp_steps": 0, "grasps": 0}
        with wp.ScopedDevice(self.device):
            mw = m
            if box_box == "primitive":  # in MJWarp this flag only selects the box-box collider
                mw = copy.copy(m)
                mw.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
            self.m = mjw.put_model(mw)
            # the overflow bits are read per step (`record`); MJWarp's own printf is noise
            self.m.opt.warn_overflow = 0
            for k, v in (opt or {}).items():
                if not hasattr(self.m.opt, k):
                    raise ValueError(f"MJWarp's Model.opt has no field {k!r}")
                setattr(self.m.opt, k, type(getattr(self.m.opt, k))(v))
            self.d = mjw.put_data(m, mujoco.MjData(m), nworld=n, nconmax=int(nconmax),
                                  njmax=int(njmax))
            i32 = lambda a: wp.array(np.asarray(a, np.int32), dtype=wp.int32)  # noqa: E731
            f32 = lambda a: wp.array(np.asarray(a, np.float32), dtype=wp.float32)  # noqa: E731
            self._ramps = wp.array(protocol.ramps(np.arange(T), cfg).astype(np.float32),
                                   dtype=wp.float32)
            self._park = f32(park)
            self._touch_all, self._touch_side = i32(sim.sens.touch_all), i32(sim.sens.touch_side)
            self._finger_q = i32(sim.sens.finger_q)
            self._base_adr, self._finger_adr = i32(sim.base_qadr), i32(sim.finger_qadr)
            self._terms = wp.zeros((G, protocol.N_TERMS), dtype=wp.float32)
            self._bounds = wp.zeros((G, 3), dtype=wp.float32)
            self._rec = wp.zeros((T, G, S), dtype=wp.float32)
            self._steps = wp.zeros(G, dtype=wp.int32)
            self._over = wp.zeros(G, dtype=wp.int32)
            self._unst = wp.zeros(G, dtype=wp.int32)
            self._n_grasps = wp.zeros(1, dtype=wp.int32)
            self._queue = wp.zeros(2, dtype=wp.int32)  # (next grasp, grasps finished)
            self._gid = wp.zeros(n, dtype=wp.int32)
            self._tw = wp.zeros(n, dtype=wp.int32)
            self._side = wp.zeros(n, dtype=wp.float32)
            self._refill = wp.zeros(n, dtype=wp.bool)
            self._qpos_t = wp.zeros(m.nq, dtype=wp.float32)
            self._qvel_t = wp.zeros(m.nv, dtype=wp.float32)
            cuda_stream = self.device.is_cuda
            self._stream = wp.Stream(self.device) if cuda_stream else None
            self._queue_host = (wp.zeros(2, dtype=wp.int32, device="cpu", pinned=True)
                                if cuda_stream else None)
        self._captured = None
        self._fold = None
        self._wave_grasps = self._wave_steps = self._claimed = self._done = 0

    # -- the protocol step -------------------------------------------------------------------

    def _protocol_step(self):
        wp, d, n = self._wp, self.d, self.nworld
        set_ctrl, record, _ = self._kernels
        T, settle, grasp, dwell = self._phase
        cfg = self.sim.cfg
        wp.launch(set_ctrl, dim=n, inputs=[self._gid, self._tw, self._terms, self._ramps,
                                           self._park, float(cfg.lift_height), d.ctrl])
        self._mjw.step(self.m, d)
        wp.launch(record, dim=n,
                  inputs=[self._gid, self._tw, d.sensordata, d.qpos, d.qvel, d.qacc,
                          d.overflow, self._lost, MAXVAL, self._touch_all, self._touch_side,
                          self._finger_q, self._bounds, self._side, T, settle, grasp, dwell,
                          float(cfg.f_contact), int(self.early_exit), int(self.stop_decided),
                          self._n_grasps, self._rec, self._steps, self._over, self._unst,
                          self._queue, self._refill])
        self._refill_worlds()

    def _refill_worlds(self):
        wp, d = self._wp, self.d
        init_worlds = self._kernels[2]
        self._mjw.reset_data(self.m, d, reset=self._refill)
        wp.launch(init_worlds, dim=self.nworld,
                  inputs=[self._refill, self._gid, self._terms, self._qpos_t, self._qvel_t,
                          self._base_adr, self._finger_adr, self._park, d.qpos, d.qvel])

    def _capture(self):
        """Capture one protocol step as a graph (its first launch loads every module); the
        pool is started over by `_start` afterwards."""
        self._protocol_step()
        with self._wp.ScopedCapture(device=self.device, stream=self._stream) as cap:
            self._protocol_step()
        self._captured = cap.graph

    # -- one wave ----------------------------------------------------------------------------

    def _start(self, g: Grasps, state):
        """Put a wave's grasps on the device and every world at its first grasp (or idle)."""
        from mjxgrasp.sim.state import joints

        wp, sim, n, G = self._wp, self.sim, self.nworld, g.m
        f = lambda a: np.asarray(a, np.float64)  # noqa: E731
        terms = protocol.control_terms(f(g.position), f(g.approach), f(g.rpy), f(g.delta),
                                       np.asarray(g.ega), sim.cfg)
        pad = lambda a: np.concatenate([a, np.zeros((self.chunk - G,) + a.shape[1:], a.dtype)])  # noqa: E731
        self._terms.assign(pad(terms.astype(np.float32)))
        self._bounds.assign(pad(outcomes.closing_bounds(g.ega, sim.cfg).astype(np.float32)))
        qpos0, qvel0 = joints(sim, state)
        self._qpos_t.assign(np.asarray(qpos0, np.float32))
        self._qvel_t.assign(np.asarray(qvel0, np.float32) if state is not None
                            else np.zeros(sim.mj_model.nv, np.float32))
        self._steps.zero_()
        self._over.fill_(outcomes.NEVER)
        self._unst.fill_(outcomes.NEVER)
        self._n_grasps.assign(np.array([G], np.int32))
        first = min(G, n)
        self._queue.assign(np.array([first, 0], np.int32))
        gid = np.where(np.arange(n) < first, np.arange(n), -1).astype(np.int32)
        self._gid.assign(gid)
        self._tw.zero_()
        self._side.zero_()
        self._refill.fill_(True)
        self._refill_worlds()

    def _scope(self):
        """The runner's device, and on a GPU its own stream (runners on other streams run
        beside it: `run_concurrently`)."""
        wp = self._wp
        if self._stream is None:
            return wp.ScopedDevice(self.device)
        return wp.ScopedStream(self._stream)

    def _begin(self, g: Grasps, state=None) -> None:
        """Start a wave of the g.m <= chunk grasps of `g` (nothing is waited for)."""
        with self._scope():
            if self.graph and self._captured is None:
                self._capture()  # on whatever state: `_start` starts the pool over
            self._start(g, state)
        self._wave_grasps, self._wave_steps = g.m, 0
        self._claimed, self._done = min(g.m, self.nworld), 0

    def prepare(self, fold: bool = True) -> "WarpRunner":
        """Capture the protocol step's graph and (with `fold`) compile the record's fold now
        rather than at the first wave (`run_in_turn` does it while another runner's steps
        run; the first job's fold once it runs)."""
        import time

        import jax.numpy as jnp

        t0 = time.perf_counter()
        if self.graph and self._captured is None:
            with self._scope():
                self._capture()
            self.stats["capture_s"] = round(time.perf_counter() - t0, 3)
        if fold and self._fold is None:
            t0 = time.perf_counter()
            self._fold = _fold_fn(self.sim, self.chunk)
            T, G, S = self._rec.shape
            self._fold.lower(jnp.zeros((T, G, S), jnp.float32), jnp.zeros(G, jnp.int32),
                             jnp.zeros(G, jnp.int32), jnp.zeros(G, jnp.int32)).compile()
            self.stats["fold_compile_s"] = round(time.perf_counter() - t0, 3)
        return self

    def _advance(self, steps: int | None = None) -> None:
        """Queue `steps` (default `check_every`) more protocol steps of the pool (returns at
        once on a GPU)."""
        wp = self._wp
        steps = self.check_every if steps is None else int(steps)
        with self._scope():
            for _ in range(steps):
                if self.graph:
                    wp.capture_launch(self._captured, stream=self._stream)
                else:
                    self._protocol_step()
        self._wave_steps += steps

    def _finished(self) -> bool:
        """Whether every grasp of the wave is decided (waits for this runner's stream only)."""
        wp = self._wp
        if self._stream is None:
            q = self._queue.numpy()
        else:
            wp.copy(self._queue_host, self._queue, stream=self._stream)
            wp.synchronize_stream(self._stream)
            q = self._queue_host.numpy()
        self._claimed, self._done = int(q[0]), int(q[1])
        return self._done >= self._wave_grasps

    def _draining(self) -> bool:
        """Whether, at the last `_finished`, every grasp of the wave had a world (the pool
        is in its tail: worlds go idle as their grasps are decided)."""
        return self._claimed >= self._wave_grasps

    def _end(self) -> RolloutSummary:
        """The wave's summaries (numpy): the record folded on its device."""
        import jax

        wp, G = self._wp, self._wave_grasps
        with self._scope():
            if self._stream is not None:
                wp.synchronize_stream(self._stream)
            if self._fold is None:
                self._fold = _fold_fn(self.sim, self.chunk)
            acc = self._fold(wp.to_jax(self._rec), wp.to_jax(self._steps),
                             wp.to_jax(self._over), wp.to_jax(self._unst))
            acc = jax.tree_util.tree_map(lambda a: np.asarray(a)[:G], acc)
        self.stats["waves"] += 1
        self.stats["pool_steps"] += self._wave_steps
        self.stats["grasp_steps"] += int(acc.steps.sum())
        self.stats["grasps"] += G
        return acc

    def _wave(self, g: Grasps, state=None) -> RolloutSummary:
        """Summaries (numpy) of the g.m <= chunk grasps of `g`, from `state`."""
        self._begin(g, state)
        while True:
            self._advance()
            if self._finished():
                return self._end()

    def summaries(self, g: Grasps, state=None) -> RolloutSummary:
        """Summaries (numpy) of every grasp of `g` (assumed valid)."""
        parts = [s for _, _, s in self.stream(g, state)]
        return concat(parts) if parts else outcomes.init((0,), self.sim.n_objects)

    def stream(self, g: Grasps, state=None):
        """Yield `(start, stop, RolloutSummary)` for consecutive waves of `g` (assumed valid),
        each grasp from the `types.WorldState` `state` (None: the scene as built)."""
        for start in range(0, g.m, self.chunk):
            stop = min(g.m, start + self.chunk)
            yield start, stop, self._wave(take(g, np.arange(start, stop)), state)


def _begin_wave(job) -> None:
    """Start the next wave of a scheduler's job `[k, runner, grasps, state, next start]`."""
    k, runner, g, state, start = job
    stop = min(g.m, start + runner.chunk)
    runner._begin(take(g, np.arange(start, stop)), state)
    job[4] = stop


def _step_jobs(active: list, out: list, done) -> None:
    """One round of a scheduler: queue steps of every active pool, then end each finished wave
    (the job's next wave begins, or the job leaves `active` and `done(k, summaries)` is told)."""
    for job in active:
        job[1]._advance()
    for job in list(active):
        k, runner, g, _, start = job
        if not runner._finished():
            continue
        out[k].append(runner._end())
        if start < g.m:
            _begin_wave(job)
        else:
            active.remove(job)
            if done is not None:
                done(k, concat(out[k]))


def run_concurrently(jobs, done=None) -> list[RolloutSummary]:
    """Summaries of several `(runner, grasps, state)` jobs, their pools stepped side by side:
    on a GPU each runner queues its steps on its own stream, so the kernels of several scenes
    (or of one scene's several runners, or of runners on several GPUs) overlap and the tail of
    one wave is hidden by the others' work; on Warp's CPU device they take turns. Each job's
    summaries are those of `runner.summaries(grasps, state)`; `done(k, summaries)` is called
    as job k finishes (e.g. to write its results before the others end).
    """
    out: list[list] = [[] for _ in jobs]
    active = [[k, runner, g, state, 0] for k, (runner, g, state) in enumerate(jobs) if g.m]
    for job in active:
        _begin_wave(job)
    while active:
        _step_jobs(active, out, done)
    return [concat(parts) if parts else outcomes.init((0,), jobs[k][0].sim.n_objects)
            for k, parts in enumerate(out)]


def run_in_turn(makers, done=None, ahead: int = 400, started=None,
                side_by_side: bool = False) -> list[RolloutSummary]:
    """Summaries of jobs run one after another (or side by side), each made just in time.

    `makers`: callables `() -> (runner, grasps, state)` (build the hypotheses, the model, the
    runner: host work). While job k's pool runs, the host makes the later jobs and `prepare`s
    their runners, before each first queuing up to `ahead` more steps of the running pools
    (no more than their grasps can still use) so that the GPU stays busy meanwhile; job k+1's
    pool starts the moment job k's last wave has handed every grasp to a world, so the tail
    of one pool overlaps the first steps of the next; with `side_by_side`, the moment it is
    made (the pools then run together on their own streams, as in `run_concurrently`, and the
    first starts before the others are made). Put the longest job first: the others are then
    made while it runs. Each job's summaries are those of `runner.summaries(grasps, state)`;
    `done(k, summaries)` is called as job k finishes, `started(k)` (if given) as its pool
    starts.
    """
    makers = list(makers)
    n = len(makers)
    out: list[list] = [[] for _ in makers]
    made: dict = {}
    sims: dict = {}
    active: list = []  # [k, runner, grasps, state, next wave start]
    to_make = to_start = 0

    def make(k):
        runner, g, state = makers[k]()
        # the first job's fold is compiled once its pool runs (below): it starts sooner
        made[k] = (runner.prepare(fold=bool(active) or k > 0), g, state)
        sims[k] = runner.sim

    while to_start < n or active:
        if to_start < n and to_start in made and (side_by_side or all(
                j[4] >= j[2].m and j[1]._draining() for j in active)):
            runner, g, state = made.pop(to_start)
            if started is not None:
                started(to_start)
            if g.m:
                job = [to_start, runner, g, state, 0]
                _begin_wave(job)
                active.append(job)
            elif done is not None:
                done(to_start, outcomes.init((0,), runner.sim.n_objects))
            to_start += 1
            continue
        if to_make < n and (active or to_make == to_start):
            for job in active:  # keep the GPU busy while the host makes a later job
                r = job[1]
                # fewest steps the pool will take from its wave's start: a protocol's length,
                # and ~STEPS_PER_GRASP for each grasp of this wave and the later ones
                todo = job[2].m - (job[4] - r._wave_grasps)
                need = r.sim.cfg.n_steps + todo * STEPS_PER_GRASP // r.nworld
                more = min(ahead, need - r._wave_steps)
                if more > 0:
                    r._advance(more)
            for job in active:
                job[1].prepare()  # no-op once done
            make(to_make)
            to_make += 1
            continue
        _step_jobs(active, out, done)
    return [concat(parts) if parts else outcomes.init((0,), sims[k].n_objects)
            for k, parts in enumerate(out)]
