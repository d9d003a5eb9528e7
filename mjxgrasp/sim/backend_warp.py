"""The same grasps in MuJoCo Warp (MJWarp): one batched Warp `Data` of `chunk` worlds, one grasp
per world, stepped by Warp kernels on a CUDA GPU or on Warp's CPU device.

The Warp backend runs exactly the protocol of the other two engines: the initial state comes
from `protocol.initial_base` (the rest of `qpos` at the model's `qpos0`, everything else reset
as `mj_resetData` does), the open-loop controls from `protocol.controls`, and the recorded
per-step `sensordata` is folded on the host by the same `outcomes.update` and
`outcomes.finalize`. Each chunk: the controls of every step are put on the device once, then
each protocol step is (copy that step's controls into `ctrl`, `mujoco_warp.step`, record the
step's `sensordata` and its overflow and divergence flags into device buffers); one transfer
brings the (T, chunk, nsensordata) record back. The protocol step is captured once as a Warp
graph (the step index lives in a device counter, so one graph serves every step) and replayed
T times: a CUDA graph on a GPU, Warp's recorded launches on the CPU device, where that is 2.5x
less CPU time than launching each kernel from Python (64 cup grasps: 2.0 s instead of 4.9 s
of CPU); `graph=False` steps eagerly (tested equal).

Choices:
- `mujoco_warp` (PyPI, the `warp` extra) rather than MJX's `impl="warp"`: MJX's Warp path
  wraps the same kernels in JAX FFI calls, and the MJX rollout (`sim.rollout`) reads MJX-JAX
  internals (the contact array for the overflow test, the SAT box depth) that the Warp
  implementation does not have; the direct API also gives the per-world overflow bits.
  mujoco-warp reads the model from the MuJoCo C library: 3.17.0, 4.0.0 and 4.1.0 all put and
  step the pinned mujoco 4.0.1's cup model; 4.1.0, the newest, is pinned, with warp-lang
  1.18.0, the version MJX 3.17's own `warp` extra pins.
- The physics is the C model's (`sim.mj_model`): the MJX-only knobs of `SimConfig`
  (`max_geom_pairs`, `max_contact_points`, `mjx_contact_timeconst`, `mjx_box_depth`) do not
  apply. Warp computes in float32 (as MJX on a GPU; C in float64).
- Contact overflow. MJWarp keeps contacts in one pool of `nconmax * chunk` for all worlds and
  constraints in `njmax` rows per world; a step that runs out sets bits of the world's
  `Data.overflow` mask (nefc > njmax: that world; a full contact pool: every world, MJWarp
  cannot tell whose contacts were dropped). The first step at which any lost-contact bit is set
  is the grasp's `overflow_first` (R_OVERFLOW). The solver's iteration-limit bits are not
  losses (the protocol runs 6 Newton iterations on purpose, as in C) and are ignored. The
  defaults (128 contacts, 400 constraint rows a world) are ~1.7x the most the C engine
  needs on the cup, cup_knife and box_cup_bottle mixed sets (75 contacts, 225 rows).
- Divergence: a world whose `qpos` or `qvel` is not finite, or whose `qacc` exceeds
  mjMAXVAL, at a step (MJWarp does not reset it, unlike C) is `unstable_first` there
  (R_UNSTABLE), the test of `rollout.diverged`.
- No early exit: every world runs all T steps (a world cannot leave a Warp `Data`).
- A chunk is padded to `chunk` worlds with copies of its last grasp (one `Data`, one graph).

Capabilities (module constants; `mjxgrasp.execute` reads EARLY_EXIT): DEVICES, EARLY_EXIT,
FLOAT64, THREADS. Warp's CPU device runs a kernel's threads one after another in the calling thread.
Kernels compile on first use into Warp's kernel cache (`~/.cache/warp`): ~75 s of CPU for the
cup model on Warp's CPU device, seconds once cached.
"""

# no `from __future__ import annotations`: Warp evaluates the kernels' annotations, which name
# the locally imported `wp`
import numpy as np

from mjxgrasp.sim import outcomes, protocol
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import Grasps, RolloutSummary, concat, take

DEVICES = ("cpu", "cuda")
EARLY_EXIT = False
FLOAT64 = False
THREADS = 1  # Warp's CPU device: one thread
CHUNK_CUDA = 4096
CHUNK_CPU = 64
NCONMAX = 128  # contacts per world (MJWarp pools nconmax * nworld)
NJMAX = 400  # constraint rows per world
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
    def set_ctrl(step: wp.array(dtype=wp.int32), ctrl_all: wp.array3d(dtype=wp.float32),
                 ctrl: wp.array2d(dtype=wp.float32)):
        w, j = wp.tid()
        ctrl[w, j] = ctrl_all[step[0], w, j]

    @wp.kernel
    def record(step: wp.array(dtype=wp.int32), sensordata: wp.array2d(dtype=wp.float32),
               qpos: wp.array2d(dtype=wp.float32), qvel: wp.array2d(dtype=wp.float32),
               qacc: wp.array2d(dtype=wp.float32), overflow: wp.array(dtype=wp.int32),
               lost: wp.int32, maxval: wp.float32, sens_all: wp.array3d(dtype=wp.float32),
               overflow_first: wp.array(dtype=wp.int32),
               unstable_first: wp.array(dtype=wp.int32)):
        w = wp.tid()
        t = step[0]
        for j in range(sensordata.shape[1]):
            sens_all[t, w, j] = sensordata[w, j]
        bad = int(0)
        for i in range(qpos.shape[1]):
            if not wp.isfinite(qpos[w, i]):
                bad = int(1)
        for i in range(qvel.shape[1]):
            # `not (|a| <= MAXVAL)` is also true for NaN
            if not wp.isfinite(qvel[w, i]) or not (wp.abs(qacc[w, i]) <= maxval):
                bad = int(1)
        if bad != 0:
            unstable_first[w] = wp.min(unstable_first[w], t)
        if (overflow[w] & lost) != 0:
            overflow_first[w] = wp.min(overflow_first[w], t)

    @wp.kernel
    def tick(step: wp.array(dtype=wp.int32)):
        step[0] = step[0] + 1

    _KERNELS = (set_ctrl, record, tick)
    return _KERNELS


class WarpRunner:
    """Batched MuJoCo Warp rollouts for one `SimModel` (see module docstring).

    Args:
      sim: the model.
      chunk: worlds per `Data` (default: CHUNK_CUDA on a GPU, CHUNK_CPU on the CPU device).
      device: a Warp device ('cpu', 'cuda', 'cuda:1'; default: Warp's preferred one, the
        first GPU if there is one).
      graph: replay one captured protocol step (default), else launch every kernel.
      nconmax, njmax: contacts and constraint rows per world (module docstring).
    Raises:
      ImportError: mujoco_warp / warp are not installed.
      ValueError: chunk, nconmax or njmax < 1, or a device that is neither CPU nor CUDA.
    """

    def __init__(self, sim: SimModel, chunk: int | None = None, device=None,
                 graph: bool = True, nconmax: int = NCONMAX, njmax: int = NJMAX):
        import mujoco

        wp, mjw = import_warp()
        for name, v in (("chunk", chunk if chunk is not None else 1), ("nconmax", nconmax),
                        ("njmax", njmax)):
            if v < 1:
                raise ValueError(f"{name} must be >= 1, got {v}")
        self.device = wp.get_device(device)
        if not (self.device.is_cpu or self.device.is_cuda):
            raise ValueError(f"the warp backend runs on {' or '.join(DEVICES)}, got {self.device}")
        self.sim = sim
        self.chunk = int(chunk or (CHUNK_CUDA if self.device.is_cuda else CHUNK_CPU))
        self.graph = bool(graph)
        self._wp, self._mjw = wp, mjw
        self._kernels = _kernels()
        self._lost = lost_contact_bits(mjw)
        m, cfg, n = sim.mj_model, sim.cfg, self.chunk
        with wp.ScopedDevice(self.device):
            self.m = mjw.put_model(m)
            # the overflow bits are read per step (`record`); MJWarp's own printf is noise
            self.m.opt.warn_overflow = 0
            self.d = mjw.put_data(m, mujoco.MjData(m), nworld=n, nconmax=int(nconmax),
                                  njmax=int(njmax))
            self._ctrl = wp.zeros((cfg.n_steps, n, m.nu), dtype=wp.float32)
            self._sens = wp.zeros((cfg.n_steps, n, m.nsensordata), dtype=wp.float32)
            self._over = wp.zeros(n, dtype=wp.int32)
            self._unst = wp.zeros(n, dtype=wp.int32)
            self._step = wp.zeros(1, dtype=wp.int32)
        self._qpos0 = np.asarray(m.qpos0, np.float64)
        self._captured = None

    def _protocol_step(self):
        wp, d = self._wp, self.d
        set_ctrl, record, tick = self._kernels
        wp.launch(set_ctrl, dim=(self.chunk, self.sim.mj_model.nu),
                  inputs=[self._step, self._ctrl, d.ctrl])
        self._mjw.step(self.m, d)
        wp.launch(record, dim=self.chunk,
                  inputs=[self._step, d.sensordata, d.qpos, d.qvel, d.qacc, d.overflow,
                          self._lost, MAXVAL, self._sens, self._over, self._unst])
        wp.launch(tick, dim=1, inputs=[self._step])

    def _reset(self, g: Grasps):
        """Every world at its grasp's pre-grasp pose (rows past g.m: copies of the last)."""
        sim, n = self.sim, self.chunk
        rows = np.minimum(np.arange(n), g.m - 1)
        f = lambda a: np.asarray(a, np.float64)[rows]  # noqa: E731
        base, fingers = protocol.initial_base(f(g.position), f(g.approach), f(g.rpy),
                                              f(g.delta), sim.cfg)
        qpos = np.tile(self._qpos0, (n, 1))
        qpos[:, sim.base_qadr] = base
        qpos[:, sim.finger_qadr] = fingers
        t = np.arange(sim.cfg.n_steps)[:, None]  # (T, 1): controls (T, n, nu)
        ctrl = protocol.controls(t, f(g.position), f(g.approach), f(g.rpy), f(g.delta),
                                 np.asarray(g.ega)[rows], sim.cfg)
        self._mjw.reset_data(self.m, self.d)
        self.d.qpos.assign(qpos.astype(np.float32))
        self._ctrl.assign(ctrl.astype(np.float32))
        self._over.fill_(outcomes.NEVER)
        self._unst.fill_(outcomes.NEVER)
        self._step.zero_()

    def _capture(self):
        """Capture one protocol step as a graph (its first launch loads every module)."""
        self._protocol_step()
        with self._wp.ScopedCapture(device=self.device) as cap:
            self._protocol_step()
        self._captured = cap.graph

    def _chunk(self, g: Grasps) -> RolloutSummary:
        """Summaries (numpy) of the g.m <= chunk grasps of `g`."""
        wp, sim, n = self._wp, self.sim, g.m
        with wp.ScopedDevice(self.device):
            if self.graph and self._captured is None:
                self._capture()  # on whatever state: `_reset` starts the chunk over
            self._reset(g)
            for _ in range(sim.cfg.n_steps):
                if self.graph:
                    wp.capture_launch(self._captured)
                else:
                    self._protocol_step()
            sens = self._sens.numpy()[:, :n].astype(np.float64)
            over, unst = self._over.numpy()[:n], self._unst.numpy()[:n]
        acc = outcomes.init((n,), sim.n_objects)
        for t in range(sim.cfg.n_steps):
            acc = outcomes.update(acc, sens[t], t, sim.sens, sim.cfg, overflow=over <= t,
                                  unstable=unst <= t)
        return acc

    def summaries(self, g: Grasps) -> RolloutSummary:
        """Summaries (numpy) of every grasp of `g` (assumed valid)."""
        parts = [s for _, _, s in self.stream(g)]
        return concat(parts) if parts else outcomes.init((0,), self.sim.n_objects)

    def stream(self, g: Grasps):
        """Yield `(start, stop, RolloutSummary)` for consecutive chunks of `g` (assumed valid)."""
        for start in range(0, g.m, self.chunk):
            stop = min(g.m, start + self.chunk)
            yield start, stop, self._chunk(take(g, np.arange(start, stop)))
