"""Grasps executed on a Dask cluster: MuJoCo C on many machines, one result in input order.

`ClusterRunner(client, scene, cfg, seed)` is a `mjxgrasp.execute.Runner` whose chunks run on the
workers of a Dask `distributed` cluster (a local one, one reached over SSH, Kubernetes, or SLURM
through `dask-jobqueue`). It plugs in wherever a runner does: `execute.run_chunks`, and so
`execute.execute_unique(..., checkpoint=)` (`mjxgrasp run --full`) and `mjxgrasp evaluate`'s
`.partial` file, which stay the only code that writes results and resumes.

How a chunk runs:
- The client cuts the grasps into chunks of `chunk` rows and submits one task per chunk, a
  sliding window of at most `4 x` the cluster's worker threads (at least 8) in flight, so a
  million grasps are never all in the scheduler at once and workers that join later get work.
- A task carries the chunk's grasps (numpy) and a `WorkerSpec`: the scene name, its seed, the
  `SimConfig` and the runner options, never an `MjModel`. Each worker builds the model and its
  `CRunner` once per spec (and per worker thread: a `CRunner` holds its `MjData`s) and keeps
  them in a small module-level cache (`worker_runner`), so the next chunk of the same scene
  only rolls out.
- The worker returns the chunk's `RolloutSummary` (the engine's raw per-grasp summary), the
  MuJoCo warnings it raised and a fingerprint of the model it built (the SHA-1 of the binary
  model, `mj_saveModel`, and the MuJoCo version). The client refuses a result whose model is
  not its own (a worker with another MuJoCo or other scene definitions would give other
  numbers; another mjxgrasp that builds the same model is not detected).
  Codes are then reduced on the client by `run_chunks`, as for a local runner.
- Results are yielded in input order (chunks that finish early wait in memory until those
  before them are in), so the caller appends them as it would a local runner's: a chunk is
  written once, by the client, or not at all.

A worker that dies mid-chunk (killed, out of memory, its node lost) loses nothing: Dask's
scheduler gives the tasks it held, running or finished and not yet fetched, to other workers
(up to `distributed.scheduler.allowed-failures` times, default 3, then the run stops with the
chunk named). A retried chunk yields once, so no row is written twice. Interrupting the
client cancels the tasks still in flight.

The same grasp gives the same numbers on every worker: each C rollout is independent of its
chunk neighbours and of the thread count (`backend_c`), so a cluster run's codes, `held`,
`lifted`, `steps` ... equal a one-process run's (tested), for workers with the same MuJoCo
build on the same CPU architecture.

Threads. A worker process with `T` task threads runs up to `T` chunks at once, each in a
`CRunner` of `nthread` C threads, by default 1: the cluster is sized in Dask's own terms, one
worker thread per core. Prefer processes to threads (`dask worker ADDR --nworkers 16 --nthreads
1`, `SLURMCluster(cores=16, processes=16)`): the early exit steps grasps in Python threads,
which share their process's GIL between `mj_step`s (2 threads on 2 cores: x1.47, README),
and processes share nothing. A worker cannot tell how many other workers share its host, so it
does not guess a larger `nthread` itself.

`distributed` is imported only here and only when a cluster is used: the package works
without it (`pip install 'mjxgrasp[cluster]'` adds it).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import threading
import time
import uuid
from typing import Iterator

import numpy as np

from mjxgrasp.sim.protocol import SimConfig
from mjxgrasp.types import Grasps, RolloutSummary, concat, take

CHUNK = 256            # grasps per task: the C backend's chunk (execute.C_CHUNK)
WINDOW_PER_THREAD = 4  # tasks in flight per worker thread ...
WINDOW_MIN = 8         # ... and at least this many
CACHE_SIZE = 8         # runners kept per worker process (scenes x specs x task threads)
TIMEOUT = 30.0         # [s] default wait for the scheduler and for its first worker


@dataclasses.dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs to rebuild the model and its runner (hashable: the cache key).

    Fields:
      scene: scene name (`mjxgrasp scenes`).
      seed: scene seed.
      cfg: the `SimConfig` (overrides included).
      early_exit: the C runner's early exit (`execute.make_runner`).
      chunk: grasps per `mujoco.rollout` call on the worker.
      nthread: C threads per task (module docstring).
    """

    scene: str
    seed: int
    cfg: SimConfig
    early_exit: bool = False
    chunk: int = CHUNK
    nthread: int = 1


# -- on the workers -----------------------------------------------------------------------------

_RUNNERS: collections.OrderedDict = collections.OrderedDict()
_LOCK = threading.Lock()


def model_fingerprint(mj_model) -> str:
    """SHA-1 of the binary model (`mj_saveModel`) and the MuJoCo version."""
    import hashlib

    import mujoco

    buf = np.empty(mujoco.mj_sizeModel(mj_model), np.uint8)
    mujoco.mj_saveModel(mj_model, None, buf)
    return hashlib.sha1(mujoco.__version__.encode() + buf.tobytes()).hexdigest()


def worker_runner(spec: WorkerSpec):
    """The cached `(CRunner, fingerprint)` of `spec` for the calling thread (built on first use)."""
    key = (spec, threading.get_ident())
    with _LOCK:
        if key in _RUNNERS:
            _RUNNERS.move_to_end(key)
            return _RUNNERS[key]
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.model import build_model

    sim = build_model(spec.scene, spec.cfg, seed=spec.seed)
    entry = (CRunner(sim, nthread=spec.nthread, chunk=spec.chunk, early_exit=spec.early_exit),
             model_fingerprint(sim.mj_model))
    with _LOCK:
        _RUNNERS[key] = entry
        while len(_RUNNERS) > CACHE_SIZE:
            _RUNNERS.popitem(last=False)
    return entry


def run_chunk(spec: WorkerSpec, g: Grasps) -> tuple[str, RolloutSummary, list]:
    """A task: (model fingerprint, summaries of every grasp of `g` (all valid), the MuJoCo
    warnings raised meanwhile)."""
    from mjxgrasp.sim.backend_c import WARNINGS

    runner, fingerprint = worker_runner(spec)
    n0 = WARNINGS.count
    summary = concat([s for _, _, s in runner.stream(g)])
    n = WARNINGS.count - n0  # other task threads of this worker may add theirs: a log only
    return fingerprint, summary, (list(WARNINGS.messages)[-n:] if n > 0 else [])


# -- on the client ------------------------------------------------------------------------------


class ClusterRunner:
    """A `Runner` (`mjxgrasp.execute`) whose chunks run in MuJoCo C on a Dask cluster.

    Args:
      client: a `distributed.Client` (`connect`).
      scene: scene name; the workers build `build_model(scene, cfg, seed)` themselves.
      cfg: `SimConfig` (default: the protocol's defaults).
      seed: scene seed.
      chunk: grasps per task (the unit of retry and of resume).
      nthread: C threads per task on a worker (module docstring).
      early_exit: the C early exit (`execute.make_runner`).
    Raises:
      ValueError: unknown scene, chunk < 1 or nthread < 1.

    Example:
      with cluster.connect("tcp://head:8786") as client:
          runner = cluster.ClusterRunner(client, "cup")
          outcomes = execute.evaluate(runner, grasps)
    """

    backend = "c"

    def __init__(self, client, scene: str, cfg: SimConfig | None = None, seed: int = 0, *,
                 chunk: int = CHUNK, nthread: int = 1, early_exit: bool = False):
        from mjxgrasp.sim.model import build_model
        from mjxgrasp.sim.protocol import default_config

        if chunk < 1:
            raise ValueError(f"chunk must be >= 1, got {chunk}")
        if nthread < 1:
            raise ValueError(f"nthread must be >= 1, got {nthread}")
        cfg = cfg or default_config()
        self.client = client
        self.sim = build_model(scene, cfg, seed=seed)  # the client's own copy: codes, names
        self.chunk = int(chunk)
        self.spec = WorkerSpec(scene, int(seed), cfg, bool(early_exit), self.chunk, int(nthread))
        self.fingerprint = model_fingerprint(self.sim.mj_model)
        self._window = (0.0, WINDOW_MIN)

    def window(self) -> int:
        """Tasks to keep in flight: `WINDOW_PER_THREAD` per worker thread now in the cluster
        (asked at most once a second), at least `WINDOW_MIN`."""
        t, n = self._window
        if time.monotonic() - t > 1.0:
            threads = sum(self.client.nthreads().values())
            n = max(WINDOW_MIN, WINDOW_PER_THREAD * threads)
            self._window = (time.monotonic(), n)
        return n

    def stream(self, g: Grasps) -> Iterator[tuple[int, int, RolloutSummary]]:
        """Yield `(start, stop, RolloutSummary)` for consecutive chunks of `g` (every row
        valid), in input order, whatever order the workers finish them in."""
        from distributed import as_completed

        from mjxgrasp.sim.backend_c import WARNINGS

        bounds = [(s, min(g.m, s + self.chunk)) for s in range(0, g.m, self.chunk)]
        token = uuid.uuid4().hex[:12]
        pending = as_completed()
        inflight, ready = {}, {}  # task key -> (chunk, future); chunk -> result
        submitted = yielded = 0
        try:
            while yielded < len(bounds):
                while submitted < len(bounds) and submitted - yielded < self.window():
                    s0, s1 = bounds[submitted]
                    f = self.client.submit(run_chunk, self.spec, take(g, np.arange(s0, s1)),
                                           key=f"mjxgrasp-chunk-{token}-{submitted}", pure=False)
                    inflight[f.key] = (submitted, f)
                    pending.add(f)
                    submitted += 1
                f = next(pending)
                if f.key not in inflight:  # already taken (a future reported twice)
                    continue
                i, _ = inflight.pop(f.key)
                ready[i] = self._result(f, i)
                f.release()
                while yielded in ready:
                    summary, messages = ready.pop(yielded)
                    for m in messages:
                        WARNINGS(m)
                    yield (*bounds[yielded], summary)
                    yielded += 1
        finally:
            if inflight:  # interrupted, or a chunk failed: stop the others
                self.client.cancel([f for _, f in inflight.values()])

    def _result(self, f, i: int):
        from distributed.scheduler import KilledWorker

        try:
            fingerprint, summary, messages = f.result()
        except KilledWorker as e:
            raise RuntimeError(f"chunk {i} of this run killed every worker that ran it ({e}); "
                               "the chunks before it are kept") from e
        except ImportError as e:  # raised on the worker, unpickling the task
            raise RuntimeError(f"a worker cannot import {e.name or 'mjxgrasp'} ({e}): install "
                               "mjxgrasp and MuJoCo on every worker") from e
        if fingerprint != self.fingerprint:
            raise RuntimeError(
                f"a worker built another model of scene {self.spec.scene!r} (seed "
                f"{self.spec.seed}) than this process: install the same mjxgrasp and MuJoCo "
                "on every worker")
        return summary, messages


@contextlib.contextmanager
def connect(address: str | None = None, *, workers: int | None = None,
            timeout: float = TIMEOUT):
    """A `distributed.Client` with at least one worker, closed on exit.

    Args:
      address: the scheduler's address (`tcp://host:8786`, as `dask scheduler` prints it).
      workers: instead of `address`: start a local cluster of this many worker processes (one
        task thread each), closed with the client.
      timeout: [s] how long to wait for the scheduler, and then for its first worker.
    Raises:
      ImportError: `distributed` is not installed.
      ConnectionError: no scheduler answered, or no worker joined, within `timeout`.
      ValueError: neither or both of `address` and `workers`, workers < 1, timeout <= 0.
    """
    if (address is None) == (workers is None):
        raise ValueError("give a scheduler address or a number of local workers, not both")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if not timeout > 0:
        raise ValueError(f"timeout must be > 0 s, got {timeout}")
    import distributed

    with contextlib.ExitStack() as stack:
        if address is None:
            local = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"}))
            address = local.scheduler_address
        try:
            client = distributed.Client(address, timeout=timeout)
        except (OSError, TimeoutError):
            raise ConnectionError(f"no Dask scheduler at {address} answered within "
                                  f"{timeout:g} s") from None
        stack.enter_context(client)
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError):
            raise ConnectionError(f"the Dask scheduler at {address} has no worker (none joined "
                                  f"within {timeout:g} s; start `dask worker {address}`)") from None
        yield client
