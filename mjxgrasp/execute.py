"""The execution stage: grasps -> outcomes, in MJX, in MuJoCo's C engine or in MuJoCo Warp.

Everything that executes grasps goes through this module: commands, the pipeline, experiments
and benchmarks.

- `Runner` is the protocol every engine implements (`mjxgrasp.sim.backend_mjx.MJXRunner`,
  `mjxgrasp.sim.backend_c.CRunner`, `mjxgrasp.sim.backend_warp.WarpRunner`): a `sim`, a
  `chunk` size and `stream(grasps) -> (start, stop, RolloutSummary)` over grasps that are all
  valid.
- `make_runner(sim, backend)` picks the engine and its device-aware defaults (below).
- `run_chunks(runner, grasps)` streams `(start, stop, Outcomes)` over consecutive input rows:
  invalid rows (`valid == False`) are never simulated (code -1, `executed == False`), valid
  rows are packed into full chunks, and MJX dispatches the next chunk before fetching the
  current one. `evaluate` collects everything; `execute_unique` runs each distinct grasp of
  several hypothesis sets once.
- `replay(sim, grasps, row)` runs one grasp in the C engine step by step, with the states at
  chosen steps and the first touch before the target pose: what `mjxgrasp show`, the
  failure-cause and contact-comparison experiments look at.

Backend defaults (`make_runner`):
  auto  MJX where JAX has an accelerator, else MuJoCo C on all cores (MJX on a CPU is ~50x
        slower than C threads; it is for tests).
  mjx   chunk 4096 grasps on an accelerator, 128 on a CPU (run in vmaps of 32: larger vmaps
        can hang XLA:CPU, see `backend_mjx`).
  c     chunk 256 grasps per `mujoco.rollout` call, threads = all cores.
  warp  MuJoCo Warp (the optional `warp` extra; never picked by auto): Warp's preferred device
        (the first GPU, else the CPU), chunk 4096 worlds on a GPU, 64 on the CPU; no early
        exit, float32 (capabilities: `backend_warp`'s module constants).
"""

from __future__ import annotations

import dataclasses
import os
from typing import Callable, Iterator, Protocol

import numpy as np

from mjxgrasp.sim import outcomes
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import Grasps, Outcomes, RolloutSummary, concat, take

BACKENDS = ("auto", "mjx", "c", "warp")
MJX_CHUNK_ACCELERATOR = 4096
MJX_CHUNK_CPU = 128
C_CHUNK = 256


class Runner(Protocol):
    """A grasp executor for one `SimModel`."""

    sim: SimModel
    chunk: int

    def stream(self, g: Grasps) -> Iterator[tuple[int, int, RolloutSummary]]:
        """Summaries of consecutive row ranges of `g` (every row valid)."""


def accelerator() -> bool:
    """Whether JAX's default backend is an accelerator (imports JAX)."""
    import jax

    return jax.default_backend() != "cpu"


def resolve_backend(backend: str) -> str:
    """'auto' -> 'mjx' when JAX has an accelerator, else 'c'; the others unchanged."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend != "auto":
        return backend
    return "mjx" if accelerator() else "c"


def make_runner(sim: SimModel, backend: str = "auto", *, chunk: int | None = None,
                nthread: int | None = None, devices=None, early_exit: bool = False) -> Runner:
    """The executor of `sim` on `backend` ('auto', 'mjx', 'c' or 'warp'), with the defaults above.

    Args:
      sim: the compiled scene (`mjxgrasp.sim.model.build_model`).
      backend: 'auto', 'mjx', 'c' or 'warp'.
      chunk: grasps per chunk (MJX: the compiled batch; C: per `mujoco.rollout` call; Warp:
        the worlds of one Warp `Data`).
      nthread: C threads (default: all cores).
      devices: MJX devices to shard over (default: all local devices).
      early_exit: stop grasps decided by an early contact (R_fe; they lift nothing). C: each
        grasp stops at its first contact (`steps` = that step + 1), the others resume
        bit-identically after the settle phase (`backend_c`). MJX (one device): every grasp
        runs to the end of the settle phase (`steps` = its end), then only the undecided ones
        go on, gathered into smaller batches (`backend_mjx`).
    Raises:
      ValueError: unknown backend, chunk < 1 or nthread < 1; 'warp' without MuJoCo Warp
        installed or with early_exit.
    """
    backend = resolve_backend(backend)
    if chunk is not None and chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    if nthread is not None and nthread < 1:
        raise ValueError(f"nthread must be >= 1, got {nthread}")
    if backend == "mjx":
        from mjxgrasp.sim.backend_mjx import MJXRunner

        default = MJX_CHUNK_ACCELERATOR if accelerator() else MJX_CHUNK_CPU
        return MJXRunner(sim, chunk=chunk or default, devices=devices, early_exit=early_exit)
    if backend == "warp":
        from mjxgrasp.sim import backend_warp

        if early_exit and not backend_warp.EARLY_EXIT:
            raise ValueError("backend 'warp' has no early exit")
        if not backend_warp.available():
            raise ValueError(f"backend 'warp' needs MuJoCo Warp: {backend_warp.INSTALL}")
        return backend_warp.WarpRunner(sim, chunk=chunk)
    from mjxgrasp.sim.backend_c import CRunner

    return CRunner(sim, nthread=nthread or os.cpu_count() or 1, chunk=chunk or C_CHUNK,
                   early_exit=early_exit)


def backend_name(runner: Runner) -> str:
    """'mjx', 'c' or 'warp' (a runner of none of these classes names its own: `mjxgrasp.cluster`)."""
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.backend_warp import WarpRunner

    if getattr(runner, "backend", None):
        return runner.backend
    if isinstance(runner, WarpRunner):
        return "warp"
    return "c" if isinstance(runner, CRunner) else "mjx"


def run_chunks(runner: Runner, g: Grasps) -> Iterator[tuple[int, int, Outcomes]]:
    """Yield `(start, stop, Outcomes)` for consecutive input rows of `g` (module docstring)."""
    sim = runner.sim
    valid = np.asarray(g.valid, bool)
    ega = np.asarray(g.ega)
    rows = np.flatnonzero(valid)
    prev = 0
    stream = runner.stream(take(g, rows)) if rows.size else iter(())
    for _, end, part in stream:
        stop = g.m if end == rows.size else int(rows[end - 1]) + 1
        mask = valid[prev:stop]
        full = outcomes.scatter(outcomes.init((stop - prev,), sim.n_objects), mask, part)
        yield prev, stop, outcomes.finalize(full, ega[prev:stop], sim.cfg, mask)
        prev = stop
    if prev < g.m:  # only rows that are not run are left
        mask = valid[prev:]
        yield prev, g.m, outcomes.finalize(outcomes.init((g.m - prev,), sim.n_objects),
                                           ega[prev:], sim.cfg, mask)


def evaluate(runner: Runner, g: Grasps) -> Outcomes:
    """All outcomes of `g` at once."""
    return concat([o for _, _, o in run_chunks(runner, g)])


def execute_unique(runner: Runner, grasp_sets: dict, progress: Callable | None = None,
                   checkpoint: str | os.PathLike | None = None,
                   on_resume: Callable[[int], None] | None = None) -> dict:
    """Execute every distinct grasp of several hypothesis sets once; outcomes per set.

    Hypotheses are identified by (pair_i, pair_j, ega) and their pose: the grouped cue
    combinations share most of their representative pairs, and the ungrouped set of a scene
    holds every other set's hypotheses. `progress(n, total)` is called chunk by chunk with the
    number of distinct grasps just finished (or resumed) and their total.

    `checkpoint`: a file to which each finished chunk is appended (and flushed) as it ends; a
    call with the same grasps and checkpoint resumes after the last complete chunk (a torn
    last record is dropped), so an interrupted run loses no finished chunk. The file is
    refused (ValueError) if it was written for other grasps. `on_resume(n)` is called once
    with the number of distinct grasps taken from the checkpoint (0 for a fresh run).
    """
    names = list(grasp_sets)
    if not names:
        return {}
    allg = concat([grasp_sets[k] for k in names])
    if allg.m == 0:
        empty = outcomes.finalize(outcomes.init((0,), runner.sim.n_objects), np.zeros(0, int),
                                  runner.sim.cfg, np.zeros(0, bool))
        return {k: empty for k in names}
    key = np.concatenate([np.stack([allg.pair_i, allg.pair_j, allg.ega], 1).astype(np.float64),
                          np.round(np.asarray(allg.position, np.float64), 7)], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    todo = take(allg, first)
    parts, start = [], 0
    log = None
    if checkpoint is not None:
        digest = _digest(todo)
        parts = _read_checkpoint(checkpoint, digest)
        start = sum(p.code.shape[0] for p in parts)
        log = open(checkpoint, "ab")
        if start == 0:
            log.truncate(0)
            np.save(log, np.frombuffer(digest.encode(), np.uint8))
    if on_resume is not None:
        on_resume(start)
    try:
        if progress and start:
            progress(start, todo.m)
        rest = take(todo, np.arange(start, todo.m))
        for s0, s1, out in run_chunks(runner, rest):
            parts.append(out)
            if log is not None:
                np.save(log, _record(out))
                log.flush()
                os.fsync(log.fileno())
            if progress:
                progress(s1 - s0, todo.m)
    finally:
        if log is not None:
            log.close()
    done = concat(parts)
    result, offset = {}, 0
    for k in names:
        m = grasp_sets[k].m
        result[k] = take(done, inverse.reshape(-1)[offset:offset + m])
        offset += m
    return result


_RECORD = [(f.name, t) for f, t in zip(dataclasses.fields(Outcomes),
                                        ("i4", "?", "?", "f8", "f8", "i4", "?", "i4"))]


def _record(o: Outcomes) -> np.ndarray:
    rec = np.empty(o.code.shape[0], dtype=_RECORD)
    for name, _ in _RECORD:
        rec[name] = np.asarray(getattr(o, name))
    return rec


def _digest(g: Grasps) -> str:
    import hashlib

    h = hashlib.sha1()
    for f in ("pair_i", "pair_j", "ega", "position", "approach", "normal", "delta", "valid"):
        h.update(np.ascontiguousarray(getattr(g, f)).tobytes())
    return h.hexdigest()


def _read_checkpoint(path, digest: str) -> list:
    """The complete chunk records of a checkpoint file, [] if it does not exist."""
    if not os.path.exists(path):
        return []
    parts = []
    with open(path, "rb") as f:
        try:
            head = np.load(f, allow_pickle=False)
        except (ValueError, EOFError, OSError):
            return []  # torn before the first chunk: start over
        if bytes(head).decode(errors="replace") != digest:
            raise ValueError(f"checkpoint {os.fspath(path)!r} was written for other grasps; "
                             "remove it to start over")
        while True:
            try:
                rec = np.load(f, allow_pickle=False)
            except (ValueError, EOFError, OSError):
                break  # end of file, or a torn last record
            parts.append(Outcomes(**{name: rec[name] for name, _ in _RECORD}))
    with open(path, "r+b") as f:  # drop a torn tail so appends start on a record boundary
        f.seek(0)
        np.load(f, allow_pickle=False)
        for _ in parts:
            np.load(f, allow_pickle=False)
        f.truncate(f.tell())
    return parts


# -- one grasp, step by step, in the C engine ---------------------------------------------------


@dataclasses.dataclass
class Replay:
    """One grasp replayed in MuJoCo C (`replay`).

    Fields:
      outcome: Outcomes of the grasp (one row), None when the replay stopped early (`until`).
      states: {step: MjData copy after that step} for the requested steps.
      first_touch: the first gripper contact above `f_contact` before the target pose
        (`mjxgrasp.sim.contacts.Touch`: step, part, touched, force), None if there was none.
      warnings: {MuJoCo warning type name (e.g. 'mjWARN_BADQACC'): the first step after which
        it was counted}; a divergence (BADQACC, BADQPOS, BADQVEL: MuJoCo reset the state) codes
        the grasp R_UNSTABLE and a full arena R_OVERFLOW, as in the C backend.
    """

    outcome: Outcomes | None
    states: dict
    first_touch: object
    warnings: dict = dataclasses.field(default_factory=dict)


def replay(sim: SimModel, g: Grasps, row: int, keep=(), until: int | None = None) -> Replay:
    """Replay grasp `row` of `g` in the C engine from the C backend's initial state, with its
    controls, one `mj_step` at a time (the same physics as `mujoco.rollout`).

    Args:
      keep: steps whose state (after the step) is copied into `Replay.states`.
      until: stop after this many steps (default: the whole protocol).
    """
    import mujoco

    from mjxgrasp.sim import backend_c
    from mjxgrasp.sim.contacts import gripper_bodies, gripper_touches

    m, cfg = sim.mj_model, sim.cfg
    backend_c.install_warning_log()  # MuJoCo's messages kept, not printed
    one = take(g, [row])
    n = cfg.n_steps if until is None else min(int(until), cfg.n_steps)
    state0 = backend_c.initial_states(sim, one)[0]
    ctrl = backend_c.controls(sim, one)[0]
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state0, backend_c.STATE)
    keep = set(int(k) for k in keep)
    gripper = gripper_bodies(m)
    acc = outcomes.init((), sim.n_objects)
    states, first, warned = {}, None, {}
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
    out = None
    if n == cfg.n_steps:
        acc = RolloutSummary(**{f.name: np.asarray(getattr(acc, f.name))[None]
                                for f in dataclasses.fields(acc)})
        kinds = lambda ws: np.array([any(w.name in warned for w in ws)])  # noqa: E731
        acc = backend_c._suspect(acc, kinds(backend_c._OVERFLOW_WARNINGS),
                                 kinds(backend_c._UNSTABLE_WARNINGS))
        out = outcomes.finalize(acc, one.ega, cfg)
    return Replay(outcome=out, states=states, first_touch=first, warnings=warned)
