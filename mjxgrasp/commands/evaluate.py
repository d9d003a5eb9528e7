"""`mjxgrasp evaluate`: execute grasp hypotheses in simulation, one result row per grasp.

Examples:
  mjxgrasp evaluate --scene cup --grasps H.csv --out R.csv                 # MJX, all devices
  mjxgrasp evaluate --scene cup --grasps H.csv --backend c --out R.csv     # MuJoCo C, all cores
  mjxgrasp evaluate --scene cup --grasps H.csv --out R.csv --limit 1000 --chunk 256

Output: the input columns (`mjxgrasp.io.GRASP_COLUMNS`) preceded by `row` (the input row
index) and followed by `code` (R_g, R_fe, R_fl, R_ft, R_fh, R_fc, overflow, unstable, or not_run for
valid == 0), `held` (0/1, object lifted and still held after the hold), `opening` [m],
`lifted` [m] and `object` (the object that rose with the gripper, empty if none).

Resumable. Rows go to `R.csv.partial`, appended and flushed (fsync) one chunk at a time, whole
rows in one write; when every requested row is there the file is renamed to `R.csv`. So a
file named `R.csv` is always complete for the rows it holds, and `R.csv.partial` is work in
progress. A rerun with the same arguments skips finished rows (reading `R.csv.partial`, or
`R.csv` when extending it, e.g. after `--limit`), drops a torn last line, and refuses to mix
results of different grasp files (the input columns of finished rows must match).
"""

from __future__ import annotations

import argparse
import os
import sys

HELP = "execute grasps in simulation (MJX or MuJoCo C): reinforcement codes, held, opening"

RESULT_COLUMNS = ("code", "held", "opening", "lifted", "object")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True, help="scene name (see `mjxgrasp scenes`)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (clutter only)")
    parser.add_argument("--grasps", required=True, metavar="H.csv", help="grasp CSV (mjxgrasp.io)")
    parser.add_argument("--out", required=True, metavar="R.csv", help="result CSV")
    parser.add_argument("--backend", choices=("mjx", "c"), default="mjx")
    parser.add_argument("--limit", type=int, default=None, help="only the first N grasps")
    parser.add_argument("--chunk", type=int, default=None,
                        help="grasps per chunk (MJX: compiled batch; default 1024 on GPU, 128 on CPU)")
    parser.add_argument("--nthread", type=int, default=None, help="C backend threads (default: all)")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                        help="override a SimConfig field, e.g. --set dt=0.002 (repeatable)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def header() -> list[str]:
    from mjxgrasp.io import GRASP_COLUMNS

    return ["row", *GRASP_COLUMNS, *RESULT_COLUMNS]


def _input_cells(g, i: int) -> list[str]:
    f = lambda v: f"{float(v):.9g}"  # noqa: E731  (the format of io.save_grasps_csv)
    return [str(int(g.pair_i[i])), str(int(g.pair_j[i])), str(int(g.ega[i])),
            *map(f, g.position[i]), *map(f, g.rpy[i]), f(g.delta[i]),
            *map(f, g.approach[i]), *map(f, g.normal[i]), str(int(bool(g.valid[i])))]


def read_done(path: str, g, cols: list[str]) -> dict[int, str]:
    """{row: line} of finished rows in a result file; drops a torn last line; checks inputs."""
    done: dict[int, str] = {}
    if not os.path.exists(path):
        return done
    with open(path, newline="") as f:
        text = f.read()
    lines = text.split("\n")
    if not lines or lines[0].strip() != ",".join(cols):
        raise ValueError(f"{path} is not a result file of this format (header differs); "
                         "remove it or choose another --out")
    body = lines[1:]
    if body and body[-1] == "":
        body = body[:-1]
    elif body:
        body = body[:-1]  # torn last line (no newline): redo that row
    for line in body:
        cells = line.split(",")
        if len(cells) != len(cols):
            continue  # torn line: redo that row
        row = int(cells[0])
        if row >= g.m or cells[1:1 + 17] != _input_cells(g, row):
            raise ValueError(f"{path} row {row} was computed for other grasps than "
                             "--grasps; remove it or choose another --out")
        done[row] = line
    return done


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.sim import batch, protocol
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.outcomes import R_NOT_RUN
    from mjxgrasp.types import CODE_NAMES, take

    if args.limit is not None and args.limit < 0:
        raise ValueError(f"--limit must be >= 0, got {args.limit}")
    if args.chunk is not None and args.chunk < 1:
        raise ValueError(f"--chunk must be >= 1, got {args.chunk}")
    overrides = dict(kv.split("=", 1) if "=" in kv else (kv, "") for kv in args.set)
    cfg = protocol.replace(protocol.default_config(), overrides)
    g = io.load_grasps_csv(args.grasps)  # ValueError on NaN, bad frames, bad columns
    sim = build_model(args.scene, cfg, seed=args.seed)  # ValueError on an unknown scene
    n_req = g.m if args.limit is None else min(args.limit, g.m)

    cols = header()
    out, partial = args.out, args.out + ".partial"
    done = read_done(partial, g, cols) if os.path.exists(partial) else read_done(out, g, cols)
    todo = np.array([r for r in range(n_req) if r not in done], dtype=int)
    if todo.size == 0 and not os.path.exists(partial) and os.path.exists(out):
        print(f"{out}: all {n_req} rows already done", file=sys.stderr)
        return 0

    # rewrite the finished rows in order (drops torn lines), then append chunk by chunk
    tmp = partial + ".tmp"
    with open(tmp, "w", newline="") as f:
        f.write(",".join(cols) + "\n")
        f.write("".join(done[r] + "\n" for r in sorted(done)))
    os.replace(tmp, partial)
    if todo.size:
        if args.backend == "mjx":
            import jax

            cpu = jax.devices()[0].platform == "cpu"
            runner = batch.MJXRunner(sim, chunk=args.chunk or (128 if cpu else 1024))
        else:
            from mjxgrasp.sim.backend_c import CRunner

            runner = CRunner(sim, nthread=args.nthread, chunk=args.chunk or 256)
        sub = take(g, todo)
        bar = None
        if not args.no_progress:
            from tqdm import tqdm

            bar = tqdm(total=n_req, initial=n_req - todo.size, unit="grasp", file=sys.stderr)
        names = [n[len("obj_"):] for n in sim.object_names]
        with open(partial, "a", newline="") as f:
            for start, stop, o in batch.run_chunks(runner, sub):
                lines = []
                for k in range(stop - start):
                    row = int(todo[start + k])
                    code = "not_run" if o.code[k] == R_NOT_RUN else CODE_NAMES[int(o.code[k])]
                    obj = names[o.object_index[k]] if o.object_index[k] >= 0 else ""
                    lines.append(",".join([str(row), *_input_cells(g, row), code,
                                           str(int(bool(o.held[k]))), f"{float(o.opening[k]):.6f}",
                                           f"{float(o.lifted[k]):.6f}", obj]))
                f.write("\n".join(lines) + "\n")
                f.flush()
                os.fsync(f.fileno())
                if bar is not None:
                    bar.update(stop - start)
        if bar is not None:
            bar.close()
    if done and todo.size and todo[0] < max(done):  # a gap was filled: keep rows in order
        _sort_rows(partial)
    os.replace(partial, out)
    print(f"wrote {out}: {n_req} rows ({todo.size} simulated, {args.backend})", file=sys.stderr)
    return 0


def _sort_rows(path: str) -> None:
    with open(path) as f:
        head, *rows = f.read().rstrip("\n").split("\n")
    rows.sort(key=lambda line: int(line.split(",", 1)[0]))
    with open(path + ".tmp", "w") as f:
        f.write(head + "\n" + "".join(r + "\n" for r in rows))
    os.replace(path + ".tmp", path)
