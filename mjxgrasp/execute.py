"""The execution stage: grasps -> outcomes, in any registered engine, from any world state.

Everything that executes grasps goes through this module: commands, the pipeline, experiments
and benchmarks.

- Engines are registered once in `mjxgrasp.sim.engines` (name, capabilities, defaults); each
  is a `Runner`: a `sim`, a `chunk` size, its registered name `backend`, and
  `stream(grasps, state=None) -> (start, stop, RolloutSummary)` over grasps that are all
  valid, each from the `types.WorldState` `state` (None: the scene as built).
- `make_runner(sim, backend)` makes the runner of a registered engine ('auto' resolved in
  `engines.resolve`, the only place) with its defaults: chunk, threads, early exit.
- `run_chunks(runner, grasps, state)` streams `(start, stop, Outcomes)` over consecutive input
  rows: invalid rows (`valid == False`) are never simulated (code -1, `executed == False`),
  valid rows are packed into full chunks, and MJX dispatches the next chunk before fetching
  the current one. `evaluate` collects everything; `execute_unique` runs each distinct grasp
  of several hypothesis sets once.
- Result rows. One row format for every result file: `row`, the grasp's columns
  (`io.GRASP_COLUMNS`: pair, EGA, pose, opening, frame, valid) and `RESULT_COLUMNS` (code,
  held, lifted, opening, rise, object, steps; floats written exactly, `repr`; lifted, opening
  and rise empty where not measured: a grasp the early exit stopped before the lift,
  `sim.outcomes.as_recorded`). What `execute_rows` and `execute_unique` return is recorded so
  too, so a resumed run returns what an uninterrupted one does. `execute_rows`
  is the one resumable execution: it appends each finished chunk's rows to a file (flushed,
  fsynced) and, run again on the same file, does only the rows not in it. `mjxgrasp
  evaluate`'s `R.csv.partial` and `execute_unique`'s checkpoint (`mjxgrasp run --full`) are
  such files. `grasps_of_rows` turns any rows carrying the pose columns (a result file, the
  pipeline's `outcomes.csv`) back into `Grasps`, so a replay needs only the row.
- `replay(sim, grasps, row, state=...)` runs one grasp in the C engine step by step
  (`mjxgrasp.sim.replay`, equal to the C runner bit for bit), with the states at chosen steps,
  the first touch before the target pose and the end state: what `mjxgrasp show`, the report,
  the reflex loop, the failure-cause and contact-comparison experiments look at.

Engine defaults: `mjxgrasp.sim.engines` (MJX: chunk 4096 on an accelerator, 128 on a CPU, no
early exit; C: chunk 256, all cores, early exit on; Warp: its runner's chunk, no early exit).
"""

from __future__ import annotations

import os
from typing import Callable, Iterator, Protocol, Sequence

import numpy as np

from mjxgrasp.errors import InputError, user_input
from mjxgrasp.sim import engines, outcomes
from mjxgrasp.sim.model import SimModel
from mjxgrasp.types import (CODE_NAMES, R_NOT_RUN, Grasps, Outcomes, RolloutSummary, concat,
                            take)

RESULT_COLUMNS = ("code", "held", "lifted", "opening", "rise", "object", "steps")


class Runner(Protocol):
    """A grasp executor for one `SimModel` (an engine of `mjxgrasp.sim.engines`)."""

    sim: SimModel
    chunk: int
    backend: str

    def stream(self, g: Grasps, state=None) -> Iterator[tuple[int, int, RolloutSummary]]:
        """Summaries of consecutive row ranges of `g` (every row valid), from `state`."""


def resolve_backend(backend: str) -> str:
    """'auto' -> the registry's engine for JAX's default platform; a registered name unchanged
    (`mjxgrasp.sim.engines.resolve`). Raises InputError for an unknown name."""
    with user_input():  # the user's --backend
        return engines.resolve(backend)


def make_runner(sim: SimModel, backend: str = "auto", *, chunk: int | None = None,
                nthread: int | None = None, devices=None, early_exit: bool | None = None) -> Runner:
    """The runner of `sim` on the registered engine `backend`, with its defaults.

    Args:
      sim: the compiled scene (`mjxgrasp.sim.model.build_model`).
      backend: 'auto' or a registered engine (`mjxgrasp.sim.engines.choices()`).
      chunk: grasps per chunk (MJX: the compiled batch; C: per `mujoco.rollout` call); default
        the engine's for JAX's default platform.
      nthread: CPU threads, for engines with threads (C; default: all cores).
      devices: JAX devices to shard over, for engines that take them (MJX; default: all local).
      early_exit: stop grasps decided by an early contact (R_fe) or at the dwell (no code
        changes; their lift is not measured: `outcomes.as_recorded`); None: the engine's
        default (`engines` module docstring). C: each grasp stops
        at its first contact (`steps` = that step + 1), the others resume bit-identically after
        the settle phase (`backend_c`). MJX (one device): every grasp runs to the end of the
        settle phase (`steps` = its end), then only the undecided ones go on (`backend_mjx`).
    Raises:
      InputError: unknown or uninstalled backend, an option the engine does not take, or
        early_exit on an engine without one (the user's choices).
      ValueError: chunk < 1, nthread < 1 (the commands check those first).
    """
    engine = engines.ENGINES[resolve_backend(backend)]
    if chunk is not None and chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    if nthread is not None and nthread < 1:
        raise ValueError(f"nthread must be >= 1, got {nthread}")
    if nthread is not None and not engine.threads:
        raise InputError(f"nthread: backend {engine.name!r} takes no CPU threads")
    if devices is not None and not engine.devices_option:
        raise InputError(f"devices: backend {engine.name!r} takes no JAX devices")
    if early_exit is None:
        early_exit = engine.early_exit_default
    if early_exit and not engine.early_exit:
        raise InputError(f"backend {engine.name!r} has no early exit")
    with user_input():  # installed? (after the options: those errors need nothing)
        engines.get(engine.name)
    if chunk is None:  # the engine's default for JAX's platform (None: the runner's own)
        chunk = engine.chunk_cpu
        if engine.chunk_accelerator != engine.chunk_cpu and engines.default_platform() != "cpu":
            chunk = engine.chunk_accelerator
    kw = dict(chunk=None if chunk is None else int(chunk), early_exit=bool(early_exit))
    kw.update({k: bool(early_exit) for k in engine.early_exit_options})
    if engine.threads:
        kw["nthread"] = nthread or os.cpu_count() or 1
    if engine.devices_option:
        kw["devices"] = devices
    return engine.load()(sim, **kw)


def backend_name(runner: Runner) -> str:
    """The registered engine name of `runner` (its class attribute `backend`)."""
    return runner.backend


def run_chunks(runner: Runner, g: Grasps, state=None) -> Iterator[tuple[int, int, Outcomes]]:
    """Yield `(start, stop, Outcomes)` for consecutive input rows of `g`, every grasp from the
    `types.WorldState` `state` (None: the scene as built; module docstring).

    Raises:
      ValueError: at the call, before any work: a state for an engine that cannot start from
        one, or a state that does not fit the scene (`sim.state.check`).
    """
    if state is not None:
        engine = engines.ENGINES.get(runner.backend)
        if engine is not None and not engine.from_state:
            raise ValueError(f"backend {runner.backend!r} cannot start from a world state")
        from mjxgrasp.sim.state import check

        state = check(runner.sim, state)
    return _chunks(runner, g, state)


def _chunks(runner: Runner, g: Grasps, state) -> Iterator[tuple[int, int, Outcomes]]:
    sim = runner.sim
    valid = np.asarray(g.valid, bool)
    ega = np.asarray(g.ega)
    rows = np.flatnonzero(valid)
    prev = 0
    if not rows.size:
        stream = iter(())
    elif state is None:
        stream = runner.stream(take(g, rows))
    else:
        stream = runner.stream(take(g, rows), state)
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


def evaluate(runner: Runner, g: Grasps, state=None) -> Outcomes:
    """All outcomes of `g` at once, every grasp from `state` (None: the scene as built)."""
    parts = [o for _, _, o in run_chunks(runner, g, state)]
    return concat(parts) if parts else _empty(runner.sim)


def _empty(sim: SimModel, m: int = 0) -> Outcomes:
    return outcomes.finalize(outcomes.init((m,), sim.n_objects), np.zeros(m, int), sim.cfg,
                             np.zeros(m, bool))


def execute_unique(runner: Runner, grasp_sets: dict, progress: Callable | None = None,
                   checkpoint: str | os.PathLike | None = None,
                   on_resume: Callable[[int], None] | None = None, state=None) -> dict:
    """Execute every distinct grasp of several hypothesis sets once; outcomes per set.

    Hypotheses are identified by (pair_i, pair_j, ega) and their pose: the grouped cue
    combinations share most of their representative pairs, and the ungrouped set of a scene
    holds every other set's hypotheses. `progress(n, total)` is called chunk by chunk with the
    number of distinct grasps just finished (or resumed) and their total.

    `checkpoint`: a result file (`execute_rows`; one row per distinct grasp, in a fixed
    order) to which each finished chunk is appended as it ends; a call with the same grasps
    and checkpoint does only the rows not in it (a torn last line is redone), so an
    interrupted run loses no finished chunk and ends with the same outcomes. A file written
    for other grasps is refused (ValueError). `on_resume(n)` is called once with the number
    of distinct grasps taken from the checkpoint (0 for a fresh run).
    """
    names = list(grasp_sets)
    if not names:
        return {}
    allg = concat([grasp_sets[k] for k in names])
    if allg.m == 0:
        return {k: _empty(runner.sim) for k in names}
    key = np.concatenate([np.stack([allg.pair_i, allg.pair_j, allg.ega], 1).astype(np.float64),
                          np.round(np.asarray(allg.position, np.float64), 7)], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    todo = take(allg, first)
    if checkpoint is None:
        if on_resume is not None:
            on_resume(0)
        parts = []
        for s0, s1, out in run_chunks(runner, todo, state):
            parts.append(outcomes.as_recorded(out, runner.sim.cfg.n_steps))  # as execute_rows
            if progress:
                progress(s1 - s0, todo.m)
        done = concat(parts)
    else:
        done, _ = execute_rows(runner, todo, np.arange(todo.m), os.fspath(checkpoint),
                               state=state, progress=progress, on_resume=on_resume)
    result, offset = {}, 0
    for k in names:
        m = grasp_sets[k].m
        result[k] = take(done, inverse.reshape(-1)[offset:offset + m])
        offset += m
    return result


# -- result rows: one format for every result file, and the one resumable execution ----------


def row_header() -> list[str]:
    """The columns of a result file: `row`, `io.GRASP_COLUMNS`, `RESULT_COLUMNS`."""
    from mjxgrasp.io import GRASP_COLUMNS

    return ["row", *GRASP_COLUMNS, *RESULT_COLUMNS]


def grasp_cells(g: Grasps, i: int) -> list[str]:
    """The `io.GRASP_COLUMNS` cells of grasp `i` (the grasp CSV's own format, `%.9g`)."""
    f = lambda v: f"{float(v):.9g}"  # noqa: E731  (the format of io.save_grasps_csv)
    return [str(int(g.pair_i[i])), str(int(g.pair_j[i])), str(int(g.ega[i])),
            *map(f, g.position[i]), *map(f, g.rpy[i]), f(g.delta[i]),
            *map(f, g.approach[i]), *map(f, g.normal[i]), str(int(bool(g.valid[i])))]


def exact(v) -> str:
    """A float as the shortest text that reads back to the same double (`repr`)."""
    return repr(float(v))


def result_cells(o: Outcomes, k: int, object_names: Sequence[str]) -> list[str]:
    """The `RESULT_COLUMNS` cells of outcome row `k` of `as_recorded` outcomes: `lifted`,
    `opening` and `rise` empty where not measured (`outcomes.measured`: a rollout stopped
    early, or a state with no finite opening)."""
    code = CODE_NAMES[int(o.code[k])]  # 'not_run' for a row with valid == 0
    obj = object_names[o.object_index[k]] if o.object_index[k] >= 0 else ""
    if bool(o.executed[k]) and not np.isfinite(o.opening[k]):  # not measured
        lifted = opening = rise = ""
    else:
        lifted, opening, rise = str(int(bool(o.lifted[k]))), exact(o.opening[k]), exact(o.rise[k])
    return [code, str(int(bool(o.held[k]))), lifted, opening, rise, obj, str(int(o.steps[k]))]


def result_lines(g: Grasps, rows: np.ndarray, o: Outcomes, object_names) -> list[str]:
    """One result line per outcome row k: input row `rows[k]` of `g` and its outcome."""
    return [",".join([str(int(r)), *grasp_cells(g, int(r)), *result_cells(o, k, object_names)])
            for k, r in enumerate(rows)]


def read_results(path: str | os.PathLike, g: Grasps) -> dict[int, str]:
    """{row: line} of the finished rows of a result file (none if it does not exist); a torn
    last line (no newline, or too few cells) is dropped: that row is redone.

    Raises:
      ValueError: the file is not a result file of this format, or a row was computed for
        other grasps than `g` (its grasp cells differ).
    """
    done: dict[int, str] = {}
    if not os.path.exists(path):
        return done
    cols = row_header()
    try:
        with open(path, newline="", encoding="utf-8") as f:
            text = f.read()
    except UnicodeDecodeError:
        text = ""
    lines = text.split("\n")
    if not lines or lines[0].strip() != ",".join(cols):
        raise InputError(f"{os.fspath(path)} is not a result file of this format (header "
                         "differs); remove it or choose another file")
    body = lines[1:]
    if body and body[-1] == "":
        body = body[:-1]
    elif body:
        body = body[:-1]  # torn last line (no newline): redo that row
    n_in = len(cols) - len(RESULT_COLUMNS)  # row + the grasp cells
    for line in body:
        cells = line.split(",")
        if len(cells) != len(cols):
            continue  # torn line: redo that row
        row = int(cells[0])
        if row >= g.m or cells[1:n_in] != grasp_cells(g, row):
            raise InputError(f"{os.fspath(path)} row {row} was computed for other grasps; "
                             "remove it or choose another file")
        done[row] = line
    return done


def parse_results(lines: Sequence[str], object_names: Sequence[str]) -> tuple[np.ndarray, Outcomes]:
    """(rows (n,), Outcomes (n,)) of result lines (`result_lines`), exactly as written (empty
    cells, not measured: lifted False, opening and rise NaN, as `outcomes.as_recorded`)."""
    codes = {v: k for k, v in CODE_NAMES.items()}
    objects = {n: k for k, n in enumerate(object_names)}
    objects[""] = -1
    k0 = len(row_header()) - len(RESULT_COLUMNS)
    table = [line.split(",") for line in lines]
    col = lambda j, f, dt: np.array([f(c[k0 + j]) for c in table], dt).reshape(-1)  # noqa: E731
    num = lambda v: float(v) if v else np.nan  # noqa: E731  (empty: not measured)
    code = col(0, codes.__getitem__, np.int64)
    o = Outcomes(code=code, held=col(1, lambda v: v == "1", bool),
                 lifted=col(2, lambda v: v == "1", bool), opening=col(3, num, np.float64),
                 rise=col(4, num, np.float64), object_index=col(5, objects.__getitem__, np.int64),
                 executed=code != R_NOT_RUN, steps=col(6, int, np.int64))
    return np.array([int(c[0]) for c in table], np.int64).reshape(-1), o


def execute_rows(runner: Runner, g: Grasps, rows, path: str, *, state=None,
                 progress: Callable | None = None, on_resume: Callable[[int], None] | None = None,
                 on_chunk: Callable | None = None,
                 resume_from: str | None = None) -> tuple[Outcomes, int]:
    """Execute rows `rows` of `g` into the result file `path`, resumably (module docstring).

    The finished rows already in `path` (or, when it does not exist, in `resume_from`: e.g. a
    complete `R.csv` being extended) are kept, rewritten in row order; the others run chunk by
    chunk from `state`, each chunk's lines appended in one write, flushed and fsynced. So an
    interruption (KeyboardInterrupt is not caught) loses no finished chunk, and a second call
    gives what one uninterrupted call gives.

    Args:
      progress: `progress(n, total)` with the rows just finished (first the resumed ones).
      on_resume: called once with the number of rows of `rows` taken from the file.
      on_chunk: called with (input rows, Outcomes) of each chunk run here, once it is written.
    Returns:
      (Outcomes of `rows`, in their order; how many of them were taken from the file).
    Raises:
      ValueError: the file is not a result file, or was written for other grasps.
    """
    names = runner.sim.object_names
    rows = np.asarray(rows, np.int64).reshape(-1)
    src = path if os.path.exists(path) or resume_from is None else resume_from
    done = read_results(src, g)
    have = np.isin(rows, np.fromiter(done, np.int64, len(done)))
    todo = rows[~have]
    n_resumed = int(have.sum())
    sub = take(g, todo)  # (a bad state is refused here, before the file is touched)
    chunks = run_chunks(runner, sub, state)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        f.write(",".join(row_header()) + "\n")
        f.write("".join(done[r] + "\n" for r in sorted(done)))
    os.replace(tmp, path)
    if on_resume is not None:
        on_resume(n_resumed)
    if progress and n_resumed:
        progress(n_resumed, rows.size)
    parts = []
    if n_resumed:
        parts.append(parse_results([done[int(r)] for r in rows[have]], names))
    n_steps = runner.sim.cfg.n_steps
    with open(path, "a", newline="") as f:
        for start, stop, o in chunks:
            o = outcomes.as_recorded(o, n_steps)  # as a resumed row reads back
            idx = todo[start:stop]
            f.write("\n".join(result_lines(g, idx, o, names)) + "\n")
            f.flush()
            os.fsync(f.fileno())
            parts.append((idx, o))
            if on_chunk is not None:
                on_chunk(idx, o)
            if progress:
                progress(stop - start, rows.size)
    if done and todo.size and todo[0] < max(done):  # a gap was filled: keep rows in order
        _sort_rows(path)
    if not parts:
        return _empty(runner.sim), 0
    idx = np.concatenate([p[0] for p in parts])
    out = concat([p[1] for p in parts])
    pos = {int(r): k for k, r in enumerate(idx)}
    return take(out, np.array([pos[int(r)] for r in rows], np.int64)), n_resumed


def _sort_rows(path: str) -> None:
    with open(path) as f:
        head, *rows = f.read().rstrip("\n").split("\n")
    rows.sort(key=lambda line: int(line.split(",", 1)[0]))
    with open(path + ".tmp", "w") as f:
        f.write(head + "\n" + "".join(r + "\n" for r in rows))
    os.replace(path + ".tmp", path)


def grasps_of_rows(rows: Sequence[dict]) -> Grasps:
    """`Grasps` from result rows (dicts, e.g. `csv.DictReader`'s) that carry the pose columns
    x, y, z, roll, pitch, yaw, delta and ega (an integer or 'EGA<k>'); the frame columns nx..az
    where present, else the frame of the rpy angles; pair_i, pair_j and valid where present.

    Raises:
      ValueError: a row without the pose columns (a file written before rows carried them).
    """
    from mjxgrasp.frames import make_grasps, rpy_to_matrix

    need = ("x", "y", "z", "roll", "pitch", "yaw", "delta", "ega")
    if rows and (missing := [c for c in need if c not in rows[0] or rows[0][c] in ("", None)]):
        raise InputError(f"result rows without the grasp pose columns {missing}: written "
                         "before result rows carried the grasp; run the experiment again")
    f = lambda c: np.array([float(r[c]) for r in rows], np.float64)  # noqa: E731
    pos = np.stack([f("x"), f("y"), f("z")], -1).reshape(-1, 3)
    rpy = np.stack([f("roll"), f("pitch"), f("yaw")], -1).reshape(-1, 3)
    if rows and all(c in rows[0] for c in ("nx", "ny", "nz", "ax", "ay", "az")):
        n = np.stack([f("nx"), f("ny"), f("nz")], -1)
        a = np.stack([f("ax"), f("ay"), f("az")], -1)
    else:
        R = rpy_to_matrix(rpy)
        n, a = R[..., :, 2], R[..., :, 1]
    ega = [int(str(r["ega"]).upper().removeprefix("EGA")) for r in rows]
    opt = lambda c: np.array([int(float(r[c])) for r in rows]) if rows and c in rows[0] else None  # noqa: E731
    valid = opt("valid")
    return make_grasps(pos, n, a, ega, f("delta"), rpy=rpy, pair_i=opt("pair_i"),
                       pair_j=opt("pair_j"), valid=None if valid is None else valid == 1)


# -- one grasp, step by step, in the C engine ---------------------------------------------------


def replay(sim: SimModel, g: Grasps, row: int, keep=(), until: int | None = None, state=None,
           early_exit: bool = False):
    """Replay grasp `row` of `g` in the C engine, one `mj_step` at a time, from the world state
    `state` (None: the scene as built): `mjxgrasp.sim.replay.replay`, the one replay path.

    Args:
      keep: steps whose state (after the step) is copied into `Replay.states`.
      until: stop after this many steps (default: the whole protocol).
      early_exit: stop at the first contact before the target pose (as the C runner).
    Returns:
      `mjxgrasp.sim.replay.Replay` (outcome, states, first_touch, stopped, end).
    """
    from mjxgrasp.sim import replay as one

    return one.replay(sim, g, row, keep=keep, until=until, state=state, early_exit=early_exit)
