"""`mjxgrasp evaluate`: execute grasp hypotheses in simulation, one result row per grasp.

Examples:
  mjxgrasp evaluate --scene cup --grasps H.csv --out R.csv                 # MJX, all devices
  mjxgrasp evaluate --scene cup --grasps H.csv --backend c --out R.csv     # MuJoCo C, all cores
  mjxgrasp evaluate --scene cup --grasps H.csv --out R.csv --limit 1000 --chunk 256
  mjxgrasp evaluate --scene cup --grasps G.h5 --grasp-frame acronym --out E.h5  # ACRONYM poses
  mjxgrasp evaluate --scene my.yaml --grasps mug.h5 --object mug --out E.h5  # per-object grasps

Grasp files. `--grasps` is this package's grasp CSV (`mjxgrasp.io`) or a grasp dataset in the
ACRONYM/GraspGen layout, `.npz` or `.h5` (`mjxgrasp.report.grasp_dataset`: `grasps/transforms`
gripper base poses, `grasps/width`; `--grasp-frame` says where the base sits, `--ega` which EGA
executes them, EGA5 by default). A dataset's results are written back in its own layout and file type
(`--out E.npz` / `E.h5`: the input's keys kept, the outcomes added as
`grasps/qualities/mujoco/...` and `grasps/object_in_gripper`, as `mjxgrasp export` writes
them); the rows go through `E.h5.rows.csv` (the result CSV below, resumable), removed once the
dataset is written. Widths above the gripper's maximum opening are counted on stderr (they
start fully open) and flagged in the dataset (`width_exceeds_max`). A dataset's poses are
world poses, unless `--object NAME` says they are in that object's own frame (ACRONYM's and
GraspGen's grasps are per object, in its mesh's frame): they are then moved onto the object
where the scene places it at `--seed` (`sim.state.object_frame`: for a scene file's mesh
the file's frame after its `scale` and `rotate`); the written dataset keeps them as given.

Scene check. A grasp file that records the scene it was made for (the CSV's `# scene=...
seed=...` line, a dataset's `object/scene`) is refused on another `--scene` or `--seed`
(`mjxgrasp.io.check_scene`), unless `--any-scene`; a file that records none is only warned
about when most grasps are far from every object.

Output: the input columns (`mjxgrasp.io.GRASP_COLUMNS`) preceded by `row` (the input row
index) and followed by `code` (R_g, R_fe, R_fl, R_ft, R_fh, R_fc, overflow, unstable, or not_run for
valid == 0; the paper's codes, decided by the end of the dwell: R_g means no failure fired
there, not that the object was lifted), `held` (0/1: R_g and the object lifted and still held
after the hold: the physical success), `lifted` (0/1: an object ended lifted in the gripper,
whatever the code), `opening` [m, the final pad-to-pad opening, 0 .. 0.100: the finger
joints clipped to their range], `rise` [m, height the lifted object gained; both written
exactly], `object` (the object that rose with the gripper, empty if none) and `steps`
(protocol steps simulated). The row format of every result file
(`mjxgrasp.execute.row_header`).

Early exit. The engine may stop a failure where its code is decided (R_fe at the first
contact, the closing failures R_fl, R_ft, R_fh, R_fc at the dwell): no code and no `held`
changes, but the grasp never reaches the lift, so its `lifted`, `opening` and `rise` are not
measured and their cells are left empty (`steps` says where it stopped; run through, some such
failures do lift the object). On by default in C for a CSV; `--no-early-exit` runs every grasp
through and measures every row. A dataset (`--grasps G.npz|.h5`) is run without it unless
`--early-exit` is given, since its `lifted` and `final_width` qualities are written for every
grasp; with it, the stopped grasps are flagged `grasps/qualities/mujoco/measured` False, with
`lifted` False and `final_width` NaN (`mjxgrasp.sim.outcomes`, "Measured or not").

Distributed (`--distributed`). Started once per process (host) with the same arguments,
each process takes a contiguous block of the rows, runs it on its local devices into its own
resumable `R.csv.part<k>of<n>`, and waits at a `jax.distributed` barrier; process 0 then merges
the blocks, in order, into `R.csv`: the same file as one process writes.

Cluster (`--cluster ADDRESS`, or `--workers N` for a local one). One process sends the chunks
(`--chunk`, default 256 grasps) to the workers of a Dask scheduler, which run them in MuJoCo C
(`mjxgrasp.cluster`), and writes them itself into the same resumable file, in order: the same
file as one process writes; a worker lost mid-chunk only makes its chunk run again elsewhere.

Resumable. Rows go to `R.csv.partial`, appended and flushed (fsync) one chunk at a time, whole
rows in one write; when every requested row is there the file is renamed to `R.csv`. So a
file named `R.csv` is always complete for the rows it holds, and `R.csv.partial` is work in
progress. A rerun with the same arguments skips finished rows (reading `R.csv.partial`, or
`R.csv` when extending it, e.g. after `--limit`), drops a torn last line, and refuses to mix
results of different grasp files (the input columns of finished rows must match). This is
`mjxgrasp.execute.execute_rows`, the one resumable execution (`mjxgrasp run --full`'s
checkpoint is the same).
"""

from __future__ import annotations

import argparse
import os
import sys

from mjxgrasp.errors import InputError

HELP = "execute grasps in simulation (MJX or MuJoCo C): reinforcement codes, held, opening"
RESULT_COLUMNS = ("code", "held", "lifted", "opening", "rise", "object", "steps")  # = execute's
GRASP_FRAMES = ("mjxgrasp", "acronym")  # = report.grasp_dataset.FRAMES (not imported at start-up)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_engine_argument, add_override_argument, add_scene_arguments

    add_scene_arguments(parser, required=True)
    parser.add_argument("--grasps", required=True, metavar="H.csv|G.npz|G.h5",
                        help="grasp CSV (mjxgrasp.io) or an ACRONYM/GraspGen-layout grasp "
                             "dataset (.npz, .h5; mjxgrasp.report.grasp_dataset)")
    parser.add_argument("--out", required=True, metavar="R.csv|E.npz|E.h5",
                        help="result CSV, or for a dataset the same file type with outcomes")
    parser.add_argument("--grasp-frame", choices=("auto", *GRASP_FRAMES), default=None,
                        help="gripper frame of a dataset's poses: mjxgrasp (this package's "
                             "export, base 0.06 m behind the grasp centre) or acronym (Franka "
                             "hand, centre 0.1034 m along z); default auto, from the file's keys")
    parser.add_argument("--ega", type=int, choices=(1, 3, 5), default=None,
                        help="EGA that executes a dataset's grasps: 5 (default: close from the "
                             "width on anything) or 1/3 (the paper's pinch test, R_ft if halted "
                             "wider than Delta_min); default: the file's grasps/ega, else 5")
    parser.add_argument("--object", metavar="NAME", default=None,
                        help="a dataset's poses are in object NAME's own frame (ACRONYM's "
                             "per-object grasps; for a scene file's mesh: the file's frame "
                             "after its scale), not the world's: they are moved onto the "
                             "object where the scene places it (at --seed)")
    parser.add_argument("--any-scene", action="store_true",
                        help="run grasps made for another scene or seed than --scene/--seed")
    add_engine_argument(parser, help_prefix="")
    parser.add_argument("--limit", type=int, default=None, help="only the first N grasps")
    parser.add_argument("--chunk", type=int, default=None,
                        help="grasps per chunk (MJX: compiled batch; default 4096 on an "
                             "accelerator, 128 on a CPU; C: 256)")
    parser.add_argument("--nthread", type=int, default=None, help="C backend threads (default: all)")
    parser.add_argument("--early-exit", action=argparse.BooleanOptionalAction, default=None,
                        help="stop the failures where their code is decided (no code "
                             "changes; their lifted, opening and rise are then not measured: "
                             "empty cells): C at the first contact (R_fe) or the dwell "
                             "(closing failures), MJX (one device) R_fe at the end of the "
                             "settle phase; default: the engine's (C on, MJX off) for a CSV, "
                             "off for a dataset (its lifted quality is written)")
    add_override_argument(parser, "override a SimConfig field, e.g. --set dt=0.002 (repeatable)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--distributed", action="store_true",
                        help="one of several processes (hosts) sharing the grasps through "
                             "jax.distributed (environment: JAX_COORDINATOR_ADDRESS, "
                             "JAX_NUM_PROCESSES, JAX_PROCESS_ID): each runs its block of rows "
                             "on its own devices, process 0 merges one result file")
    parser.add_argument("--join-timeout", type=float, default=60.0, metavar="S",
                        help="--distributed: seconds to wait for every process to join "
                             "(default 60); then exit 2 naming the missing ones")

    from mjxgrasp.commands import _cluster

    _cluster.add_arguments(parser)  # --cluster ADDRESS, --workers N: chunks on Dask workers


def header() -> list[str]:
    """The result file's columns (`mjxgrasp.execute.row_header`)."""
    from mjxgrasp.execute import row_header

    return row_header()


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from mjxgrasp import config, io
    from mjxgrasp.commands._common import at_least, input_file
    from mjxgrasp.sim import protocol
    from mjxgrasp.sim.model import build_model

    at_least("--limit", args.limit, 0)
    at_least("--chunk", args.chunk, 1)
    at_least("--nthread", args.nthread, 1)
    if not args.join_timeout > 0:
        raise InputError(f"--join-timeout must be > 0 s, got {args.join_timeout}")
    input_file("--grasps", args.grasps)
    kind = _check_out(args)
    cfg = config.replace(protocol.default_config(), config.parse_sets(args.set))
    world_from, sim = None, None
    if args.object is not None:  # the object's pose first: the file's poses are relative to it
        from mjxgrasp.errors import user_input
        from mjxgrasp.sim.state import object_frame

        sim = build_model(args.scene, cfg, seed=args.seed)  # InputError on an unknown scene
        with user_input():  # an --object the scene does not have
            world_from = object_frame(sim, args.object, args.scene)
    g, imported = load_grasps(args, kind, world_from)  # InputError on NaN, bad frames, columns
    if imported is not None and args.early_exit is None:
        args.early_exit = False  # a dataset's lifted quality is measured for every grasp
    made_for = io.read_scene(args.grasps) if imported is None else imported.made_for
    io.check_scene(args.grasps, made_for, args.scene, args.seed, args.any_scene)
    if sim is None:
        sim = build_model(args.scene, cfg, seed=args.seed)  # InputError on an unknown scene
    if made_for is None:
        warn_other_scene(sim, g, args.grasps, args.scene)
    warn_wide(g, args.grasps)
    rows_out = args.out if imported is None else args.out + ".rows.csv"
    n_req = g.m if args.limit is None else min(args.limit, g.m)
    from mjxgrasp.commands import _cluster

    if not args.distributed or _cluster.wanted(args):
        # --cluster/--workers: the chunks run in MuJoCo C on Dask workers (else runner None)
        with _cluster.runner(args, cfg) as runner:
            evaluate_rows(args, sim, g, np.arange(n_req), rows_out, runner=runner,
                          keep=imported is None)
        if imported is not None:
            write_dataset(args, sim, imported, rows_out)
        return 0
    rank, size, client = init_distributed(args.join_timeout)
    lo, hi = rank * n_req // size, (rank + 1) * n_req // size
    part = f"{rows_out}.part{rank}of{size}"
    evaluate_rows(args, sim, g, np.arange(lo, hi), part, label=f"process {rank}/{size}: ",
                  keep=False)
    client.wait_at_barrier("mjxgrasp-evaluate-parts", 24 * 3600 * 1000)
    if rank == 0:
        merge_parts(rows_out, [f"{rows_out}.part{k}of{size}" for k in range(size)])
        if imported is not None:
            write_dataset(args, sim, imported, rows_out)
    client.wait_at_barrier("mjxgrasp-evaluate-merged", 600 * 1000)
    return 0


def _check_out(args) -> str | None:
    """`--out` must be of the `--grasps` file type (a dataset's results go back in its
    layout); the dataset-only flags need a dataset. Returns the dataset kind, None for CSV."""
    from mjxgrasp.commands._common import output_file
    from mjxgrasp.report.grasp_dataset import DATASET_SUFFIXES, dataset_kind

    kind = dataset_kind(args.grasps)
    if kind is None:
        for flag, value in (("--grasp-frame", args.grasp_frame), ("--ega", args.ega),
                            ("--object", args.object)):
            if value is not None:
                raise InputError(f"{flag} applies to grasp datasets (.npz, .h5); the grasp "
                                 f"CSV {args.grasps} has its frames and EGA per row")
        output_file("--out", args.out, (".csv",))
        return None
    output_file("--out", args.out, DATASET_SUFFIXES)
    if dataset_kind(args.out) != kind:
        raise InputError(f"--out {args.out!r}: the results of {args.grasps} are written in its "
                         f"own file type, .{kind}")
    return kind


def load_grasps(args, kind, world_from=None):
    """(Grasps, the `ImportedGrasps` of a dataset or None for a grasp CSV); `world_from`: the
    pose a dataset's poses are relative to (`--object`), None: world poses."""
    from mjxgrasp import io
    from mjxgrasp.report import grasp_dataset as export

    if kind is None:
        return io.load_grasps_csv(args.grasps), None
    imported = export.import_grasps(args.grasps, frame=args.grasp_frame or "auto", ega=args.ega,
                                    world_from=world_from)
    return imported.grasps, imported


def warn_wide(g, path: str) -> None:
    """Count on stderr the grasps wider than the gripper opens (they start fully open)."""
    import numpy as np

    from mjxgrasp.commands._common import say
    from mjxgrasp.io import _rows
    from mjxgrasp.sim.gripper import MAX_OPENING

    wide = np.asarray(g.delta, float) > MAX_OPENING
    if wide.any():
        say(f"warning: {int(wide.sum())} of {g.m} grasps in {path} are wider than the "
            f"gripper's maximum opening {MAX_OPENING:.3f} m (rows {_rows(wide)}): they start "
            "fully open")


def write_dataset(args, sim, imported, rows_out: str) -> None:
    """The dataset `--out` from the finished result rows: the input's keys plus outcomes."""
    from mjxgrasp.commands._common import say
    from mjxgrasp.report import grasp_dataset as export

    o = export.read_results_csv(rows_out, imported.grasps, sim.object_names)
    export.write_evaluated(args.out, imported, o, sim, seed=args.seed)
    os.remove(rows_out)
    say(f"wrote {args.out}: {imported.grasps.m} grasps ({int(o.executed.sum())} executed, "
        f"{int((o.held & o.executed).sum())} held; frame {imported.frame}, EGA from "
        f"{imported.ega_from}, widths from {imported.width_from})")


def init_distributed(timeout: float = 60.0):
    """`jax.distributed.initialize` from the environment: JAX_COORDINATOR_ADDRESS (host:port of
    process 0), JAX_NUM_PROCESSES and JAX_PROCESS_ID where set, else JAX's own cluster
    detection (SLURM, Open MPI, ...). Every process must join within `timeout` seconds, else
    one line names the missing ones (`mjxgrasp.commands._distributed`). Returns (process id,
    process count, the runtime client)."""
    import jax
    from jax._src import distributed

    from mjxgrasp.commands import _distributed

    kw = {}
    for key, name in (("JAX_NUM_PROCESSES", "num_processes"), ("JAX_PROCESS_ID", "process_id")):
        if key in os.environ:
            try:
                kw[name] = int(os.environ[key])
            except ValueError:
                raise InputError(f"{key} must be an integer, got {os.environ[key]!r}") from None
    coordinator = os.environ.get("JAX_COORDINATOR_ADDRESS")
    if coordinator and len(kw) == 2:
        n, rank = kw["num_processes"], kw["process_id"]
        if not 0 <= rank < n:
            raise InputError(f"--distributed: JAX_PROCESS_ID must be in 0..{n - 1}, got {rank}")
        _distributed.rendezvous(coordinator, n, rank, timeout)
        what = "jax.distributed.initialize did not return (all processes had joined)"
    else:
        what = "not every process joined jax.distributed (which: JAX's cluster detection does not say)"
    done = _distributed.watchdog(timeout, what)
    try:
        jax.distributed.initialize(**kw, initialization_timeout=int(timeout) + 30)
    except (RuntimeError, ValueError) as e:
        raise InputError(f"--distributed: cannot initialise jax.distributed ({e}); set "
                         "JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES and JAX_PROCESS_ID") from None
    finally:
        done.set()
    return jax.process_index(), jax.process_count(), distributed.global_state.client


def merge_parts(out: str, parts: list[str]) -> None:
    """Concatenate the complete part files (each in row order, blocks in order) into `out`."""
    from mjxgrasp.commands._common import say
    from mjxgrasp.results import atomic_output

    with atomic_output(out) as tmp, open(tmp, "w", newline="") as f:
        for k, part in enumerate(parts):
            with open(part, newline="") as p:
                head, *rows = p.read().rstrip("\n").split("\n")
            if k == 0:
                f.write(head + "\n")
            f.write("".join(r + "\n" for r in rows if r))
    for part in parts:
        os.remove(part)
    say(f"merged {len(parts)} parts -> {out}")


def evaluate_rows(args, sim, g, rows, out: str, label: str = "", runner=None,
                  keep: bool = True) -> int:
    """Execute rows `rows` of `g` into the result file `out` (resumable through
    `out.partial`: `execute.execute_rows`), the work of one process (with `runner`, default:
    `execute.make_runner`). `keep` False: `out` is an intermediate file (a dataset's rows, a
    process's part), removed once the output is written: not announced as written."""
    import numpy as np

    from mjxgrasp import execute
    from mjxgrasp.commands._common import Interrupted, say
    from mjxgrasp.sim.backend_c import WARNINGS
    from mjxgrasp.types import R_OVERFLOW, R_UNSTABLE

    n_req = len(rows)
    partial = out + ".partial"
    if not os.path.exists(partial) and os.path.exists(out):
        done = execute.read_results(out, g)
        if all(int(r) in done for r in rows):
            say(f"{label}{out}: all {n_req} rows already done" if keep
                else f"{label}all {n_req} rows already done")
            return 0
    if runner is None:
        runner = execute.make_runner(sim, args.backend, chunk=args.chunk, nthread=args.nthread,
                                     early_exit=args.early_exit)
    backend = execute.backend_name(runner)
    warnings0, rollouts0 = WARNINGS.count, WARNINGS.rollouts.copy()
    coded = {"unstable": 0, "overflow": 0}  # this run's rows with those codes
    bar, n_todo = None, [n_req]

    def progress(n: int, total: int) -> None:
        nonlocal bar
        if bar is None and not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="grasp", file=sys.stderr, desc=label.rstrip(": ") or None)
        if bar is not None:
            bar.update(n)

    def resumed(n: int) -> None:
        n_todo[0] = n_req - n
        if n_todo[0] and backend == "mjx":
            say(f"compiling the MJX rollout for chunks of {runner.chunk} grasps "
                "(a minute on a CPU) ...")

    def count(_rows, o) -> None:
        for name, code in (("unstable", R_UNSTABLE), ("overflow", R_OVERFLOW)):
            coded[name] += int((np.asarray(o.code) == code).sum())

    try:
        execute.execute_rows(runner, g, np.asarray(rows), partial, progress=progress,
                             on_resume=resumed, on_chunk=count, resume_from=out)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted; the finished rows are kept in {partial} (run the same "
                          "command again to resume)") from None
    finally:
        if bar is not None:
            bar.close()
    os.replace(partial, out)
    n_warn = WARNINGS.count - warnings0
    if n_warn or any(coded.values()):
        line = warning_summary(coded, WARNINGS.rollouts - rollouts0, n_warn)
        if n_warn:  # MJX codes from its state; only the C engine has messages
            log = (out[:-4] if out.endswith(".csv") else out) + ".log"
            with open(log, "w") as f:
                f.write("".join(m + "\n" for m in list(WARNINGS.messages)[-n_warn:]))
            line += f" -> {log}"
        say(label + line)
    done = f"{n_req} rows ({n_todo[0]} simulated, {backend})"
    say(f"{label}wrote {out}: {done}" if keep else f"{label}executed {done}")
    return 0


def warning_summary(coded: dict, rollouts, n_messages: int) -> str:
    """One line on the grasps whose simulation went wrong in a run: the rows coded unstable /
    overflow (as in the CSV; C: from MuJoCo's warnings, MJX: a NaN state or full contact
    slots), the MuJoCo warning types that change no code (counted per grasp rollout), and the
    number of MuJoCo's messages (written to the log)."""
    from mjxgrasp.sim.backend_c import _OVERFLOW_WARNINGS, _UNSTABLE_WARNINGS

    coding = {w.name for w in (*_OVERFLOW_WARNINGS, *_UNSTABLE_WARNINGS)}
    other = {k: v for k, v in sorted(rollouts.items()) if k not in coding and v}
    text = (f"{coded['unstable']} grasp(s) coded unstable (the simulation diverged), "
            f"{coded['overflow']} overflow (contacts lost)")
    if other:
        text += ("; MuJoCo warnings that change no code: "
                 + ", ".join(f"{k.removeprefix('mjWARN_')} in {v} grasp(s)" for k, v in other.items()))
    return text + f"; {n_messages} MuJoCo warning message(s)"


def warn_other_scene(sim, g, path: str, scene: str, margin: float = 0.15) -> None:
    """Warn (stderr) when most valid grasps of `g` lie far from every object of `sim`: a grasp
    file made for another scene."""
    import numpy as np

    from mjxgrasp.commands._common import say
    from mjxgrasp.sim.fixtures import object_boxes

    valid = np.asarray(g.valid, bool)
    if not valid.any():
        return
    boxes = object_boxes(sim)  # (K, 2, 3)
    p = np.asarray(g.position, float)[valid]
    gap = np.maximum(boxes[None, :, 0] - p[:, None], 0) + np.maximum(p[:, None] - boxes[None, :, 1], 0)
    far = np.linalg.norm(gap, axis=-1).min(axis=1) > margin
    if far.mean() > 0.5:
        say(f"warning: {int(far.sum())} of {int(valid.sum())} grasps in {path} are more than "
            f"{margin * 100:.0f} cm from every object of scene {scene!r}: grasps of another scene?")
