"""The MJX backend: many grasps at once, vmap over grasps, fixed-size chunks, all local devices.

`MJXRunner(sim, chunk)` compiles one function for a chunk of `chunk` grasps (a multiple of
`n_devices * sub_batch`; every chunk is padded to it, so there is exactly one compile) and
`summaries(grasps)` runs them chunk by chunk: host memory and device memory are bounded by the
chunk, whatever the number of grasps (1M grasps = a host loop). It implements the `Runner`
protocol of `mjxgrasp.execute`, which owns the chunk loop, de-duplication and outcomes.

- Devices: the chunk is split over a 1-D mesh of `jax.local_devices()` with `jax.shard_map`
  (inputs placed with a `NamedSharding`); each device runs its own shard.
- On CPU, a vmapped rollout can hang in XLA:CPU (every thread parked, 0 % CPU, forever) at a
  model-dependent batch: ~240 for the cup (docs/readings.md sec. 9), 128 for cup_knife, and once 64
  for box_cup_bottle (seen 2026-12-14 with jax 0.10.2; `--xla_cpu_multi_thread_eigen=false`
  did not help). Each device processes its shard in sub-batches of <= 32 through
  `jax.lax.map` over vmapped sub-batches (`_batched`): every run so far at <= 64 per step
  finished.
  On GPU the whole shard is one vmap.
- The next chunk is dispatched before the current one is fetched (JAX dispatch is async), so
  the host's outcome code overlaps the device's physics.
- Matmuls are traced at "highest" precision (no TF32 on GPUs): see `MATMUL_PRECISION`.
"""

from __future__ import annotations

import math

import jax
import numpy as np

from mjxgrasp.sim import outcomes
from mjxgrasp.sim.model import SimModel
from mjxgrasp.sim.rollout import make_phases, make_rollout
from mjxgrasp.types import Grasps, RolloutSummary, concat

CPU_SUB_BATCH = 32
# Float32 matmuls run as TF32 on recent GPUs by default; the constraint solver's small dense
# products then lose ~3 digits and the outcomes drift from the C engine. Traced as "highest".
MATMUL_PRECISION = "highest"


def grasp_arrays(g: Grasps) -> tuple[np.ndarray, ...]:
    """(position, approach, rpy, delta, ega) as float32/int32 numpy arrays."""
    return (np.asarray(g.position, np.float32), np.asarray(g.approach, np.float32),
            np.asarray(g.rpy, np.float32), np.asarray(g.delta, np.float32),
            np.asarray(g.ega, np.int32))


def state_arrays(sim: SimModel, state, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The world each of `m` grasps starts from, (M, nq) qpos and (M, nv) qvel float32
    (`sim.state.joints` of the `types.WorldState` `state`, None: the scene as built)."""
    from mjxgrasp.sim.state import joints

    qpos, qvel = joints(sim, state)
    return (np.broadcast_to(qpos.astype(np.float32), (m, qpos.size)),
            np.broadcast_to(qvel.astype(np.float32), (m, qvel.size)))


def _batched(f, sub_batch: int, *args):
    """vmap of f over the leading axis of args, in sub-batches of `sub_batch` (the XLA:CPU
    hang; the row count is a multiple of it). By hand, not `lax.map(batch_size=)`: that one
    cannot reshape the zero-size leaves of a returned MJX `Data` (ZeroDivisionError, jax
    0.10.2)."""
    n = jax.tree.leaves(args)[0].shape[0]
    if n <= sub_batch:
        return jax.vmap(f)(*args)
    k = n // sub_batch
    split = jax.tree.map(lambda x: x.reshape((k, sub_batch) + x.shape[1:]), args)
    out = jax.lax.map(lambda a: jax.vmap(f)(*a), split)
    return jax.tree.map(lambda x: x.reshape((n,) + x.shape[2:]), out)


class MJXRunner:
    """Compiled batched MJX rollouts for one `SimModel` (see module docstring).

    Args:
      sim: the model.
      chunk: grasps per chunk (rounded up to a multiple of n_devices * sub_batch).
      devices: devices to shard over (default: all local devices).
      sub_batch: vmap width per `lax.map` step (default 32 on CPU, whole shard on GPU).
      early_exit: run each chunk over the approach and settle phases, then only the grasps
        not decided by an early contact (R_fe) over the rest, gathered into a batch of one of
        four bucket sizes (chunk / 8 .. chunk): exact, the MJX `Data` carries the whole state.
        One device only.
    """

    backend = "mjx"  # its name in the engine registry (`mjxgrasp.sim.engines`)

    def __init__(self, sim: SimModel, chunk: int = 1024, devices=None, sub_batch=None,
                 early_exit: bool = False):
        self.sim = sim
        self.devices = list(devices or jax.local_devices())
        nd = len(self.devices)
        cpu = self.devices[0].platform == "cpu"
        per_dev = max(1, math.ceil(chunk / nd))
        if sub_batch is None:
            sub_batch = min(CPU_SUB_BATCH, per_dev) if cpu else per_dev
        sub_batch = max(1, min(sub_batch, per_dev))
        per_dev = math.ceil(per_dev / sub_batch) * sub_batch
        self.sub_batch = sub_batch
        self.chunk = per_dev * nd
        rollout = make_rollout(sim)

        def local(*grasp):
            return _batched(rollout, sub_batch, *grasp)

        self.mesh = jax.sharding.Mesh(np.array(self.devices), ("grasps",))
        spec = jax.sharding.PartitionSpec("grasps")
        self.sharding = jax.sharding.NamedSharding(self.mesh, spec)
        fn = local
        if nd > 1:
            # MJX uses lax.cond on per-device values: skip the replication (vma) type check
            fn = jax.shard_map(local, mesh=self.mesh, in_specs=spec, out_specs=spec,
                               check_vma=False)
        self._fn = jax.jit(fn)
        self.early_exit = bool(early_exit)
        if self.early_exit:
            if nd > 1:
                raise ValueError(f"the MJX early exit runs on one device, got {nd}")
            start, finish = make_phases(sim)

            self._start = jax.jit(lambda *g: _batched(start, sub_batch, *g))
            self._finish = jax.jit(lambda d, acc, *g: _batched(finish, sub_batch, d, acc, *g))
            self._gather = jax.jit(lambda tree, idx: jax.tree.map(lambda x: x[idx], tree))

    def _pad(self, arrays):
        pad = self.chunk - arrays[0].shape[0]
        return [np.concatenate([a, np.repeat(a[-1:], pad, 0)]) if pad else a for a in arrays]

    def _dispatch(self, arrays):
        placed = [jax.device_put(a, self.sharding) for a in self._pad(arrays)]
        with jax.default_matmul_precision(MATMUL_PRECISION):
            return self._fn(*placed)

    def bucket(self, n: int) -> int:
        """The finish batch for n survivors: the smallest of chunk / 8, / 4, / 2, chunk that
        holds them, a multiple of the sub-batch (few shapes, few compiles)."""
        for div in (8, 4, 2, 1):
            b = -(-max(1, self.chunk // div) // self.sub_batch) * self.sub_batch
            if b >= n:
                return b
        return self.chunk

    def _two_phase(self, arrays) -> RolloutSummary:
        """One chunk with the early exit (class docstring): host summaries of its rows."""
        n = arrays[0].shape[0]
        padded = self._pad(arrays)
        with jax.default_matmul_precision(MATMUL_PRECISION):
            d, acc = self._start(*padded)
            first = jax.tree.map(lambda x: np.asarray(x)[:n], acc)
            left = np.flatnonzero(first.fe_first >= outcomes.NEVER)
            if not left.size:
                return first
            idx = np.concatenate([left, np.repeat(left[-1:], self.bucket(left.size) - left.size)])
            d_s, acc_s = self._gather((d, acc), idx)
            rest = self._finish(d_s, acc_s, *(a[idx] for a in padded))
        rest = jax.tree.map(lambda x: np.asarray(x)[:left.size], rest)
        return outcomes.scatter(first, np.isin(np.arange(n), left), rest)

    def summaries(self, g: Grasps, state=None) -> RolloutSummary:
        """Summaries (numpy) of all grasps of `g` (assumed valid)."""
        parts = [s for _, _, s in self.stream(g, state)]
        return concat(parts) if parts else outcomes.init((0,), self.sim.n_objects)

    def stream(self, g: Grasps, state=None):
        """Yield `(start, stop, RolloutSummary)` chunk by chunk over the rows of `g` (assumed
        valid), each grasp from the `types.WorldState` `state` (None: the scene as built);
        chunk k + 1 is dispatched before chunk k is fetched."""
        arrays, m = grasp_arrays(g) + state_arrays(self.sim, state, g.m), g.m
        if self.early_exit:  # each chunk waits for its first phase: no overlap
            for start in range(0, m, self.chunk):
                stop = min(m, start + self.chunk)
                yield start, stop, self._two_phase([a[start:stop] for a in arrays])
            return
        pending = None
        for start in range(0, m, self.chunk):
            stop = min(m, start + self.chunk)
            out = self._dispatch([a[start:stop] for a in arrays])
            if pending is not None:
                yield self._fetch(*pending)
            pending = (start, stop, out)
        if pending is not None:
            yield self._fetch(*pending)

    @staticmethod
    def _fetch(start, stop, out):
        return start, stop, jax.tree.map(lambda x: np.asarray(x)[:stop - start], out)
