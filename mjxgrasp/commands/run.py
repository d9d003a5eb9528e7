"""`mjxgrasp run`: the main job, the first paper end to end on one scene.

Renders the scene's stereo pair, extracts 3D primitives, prints Table II (hypothesis counts for
all eight cue combinations), executes the hypotheses of the grouped cue combinations in physics
and prints Table I (successes per hypothesis and per pair, paper's R_g and physical `held`).
Writes primitives.npz, table1.csv, table2.csv and outcomes.csv, each with its `.meta.json`
(`mjxgrasp.results.write_meta`: the command, the commit, the versions, the run's settings),
under --out-dir, by default `out/run/<scene>` (`<scene>.s<seed>` for a seed > 0; a scene
file's stem), so scenes and seeds do not overwrite each other's tables; all at the end (each
atomically): an interrupted run leaves the previous outputs as they were. The folder is the
input of `mjxgrasp report`.

`--cluster ADDRESS` / `--workers N`: the grasps run in MuJoCo C on the workers of a Dask
cluster (`mjxgrasp.cluster`); with `--full` the checkpoint and the archive are the same as
a one-process run's. The scheduler is reached (or the local cluster started) before the
vision stage, so a bad address fails at once.
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

HELP = "the main job: scene -> stereo primitives -> hypotheses -> grasps executed in physics -> Tables I, II"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_engine_argument, add_override_argument, add_scene_arguments

    add_scene_arguments(p, default="cup", help="scene name (see `mjxgrasp scenes`) or a scene "
                        "file FILE.yaml (default cup)", seed_help="scene seed (default 0)")
    p.add_argument("--cues", default=None,
                   help="comma-separated cue combinations to execute (default: Table I's four, "
                        "the grouped ones)")
    add_engine_argument(p)
    add_override_argument(p, "override a geometry threshold, e.g. --set cop_min=0.9 (repeatable)")
    p.add_argument("--full", action="store_true",
                   help="execute every hypothesis of all eight cue combinations (the ungrouped "
                        "ones too: ~120 000 grasps on the cup; resumable; the engine's "
                        "early exit, on in C)")
    p.add_argument("--out-dir", default=None,
                   help="where to write the tables (default out/run/<scene>, "
                        "out/run/<scene>.s<seed> for a seed > 0)")
    from mjxgrasp.commands import _cluster

    _cluster.add_arguments(p)  # --cluster ADDRESS, --workers N: the grasps on Dask workers


def print_table(rows: list[dict], cols: list[str]) -> None:
    widths = [max(len(c), *(len(str(r[c])) for r in rows)) for c in cols] if rows else [len(c) for c in cols]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths)))
    for r in rows:
        print("  ".join(str(r[c]).rjust(w) for c, w in zip(cols, widths)))


def parse_cue_list(text: str) -> list[str]:
    """'gr,gr+pl' -> ['gr', 'gr+pl'] (canonical names); empty items are an error."""
    from mjxgrasp.erg.cues import parse_cues

    items = [c.strip() for c in text.split(",")]
    if not text.strip() or any(not c for c in items):
        raise InputError(f"--cues {text!r}: give comma-separated cue combinations, e.g. gr,gr+pl "
                         "(use 'none' for no cue)")
    return [parse_cues(c).name for c in items]


def default_out_dir(scene, seed: int) -> str:
    """`out/run/<scene>` (`<scene>.s<seed>` for seed > 0): one folder per scene and seed."""
    import os

    from mjxgrasp.scene.catalogue import scene_label

    label = scene_label(scene) + (f".s{seed}" if seed else "")
    return os.path.join("out", "run", label)


def run(args: argparse.Namespace) -> int:
    from mjxgrasp import config, execute
    from mjxgrasp.commands import _cluster
    from mjxgrasp.commands._common import output_dir
    from mjxgrasp.erg.cues import CUES, TABLE1_CUES
    from mjxgrasp.scene.catalogue import check_scene

    check_scene(args.scene)
    cues = (CUES if args.full else TABLE1_CUES if args.cues is None
            else parse_cue_list(args.cues))
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    out = output_dir("--out-dir", args.out_dir or default_out_dir(args.scene, args.seed))
    if not _cluster.wanted(args):
        return _run(args, cues, cfg, out, execute.resolve_backend(args.backend), None)
    _cluster.check(args, args.backend)
    with _cluster.client(args) as client:  # before the vision stage: a bad address fails fast
        return _run(args, cues, cfg, out, "c", client)


def _run(args, cues, cfg, out, backend: str, client) -> int:
    import sys

    from tqdm import tqdm

    from mjxgrasp import io
    from mjxgrasp.commands._common import say
    from mjxgrasp.pipelines import erg as pipeline
    from mjxgrasp.results import atomic_output, write_csv, write_meta
    from mjxgrasp.scene.catalogue import scene_label
    from mjxgrasp.vision.extract import scene_primitives

    label = scene_label(args.scene)  # a scene file's stem names its outputs

    say(f"[1/3] rendering {args.scene} (seed {args.seed}) and extracting stereo primitives ...")
    prims, _ = scene_primitives(args.scene, seed=args.seed)
    say(f"      {prims.n} 3D primitives")
    say(f"[2/3] hypotheses; executing {', '.join(cues)} with the {backend} backend ...")
    bar = None

    def progress(n: int, total: int) -> None:
        nonlocal bar
        if bar is None:  # made at the first report, which carries the total
            bar = tqdm(total=total, unit="grasp", desc="      distinct grasps", leave=False,
                       file=sys.stderr)
        bar.update(n)

    out.mkdir(parents=True, exist_ok=True)
    checkpoint = out / f"{label}.s{args.seed}.partial" if args.full else None
    try:
        result = pipeline.erg_scene(args.scene, seed=args.seed, cues=cues, backend=backend,
                                    geometry=cfg, primitives=prims, progress=progress,
                                    # every row's `lifted` in the tables, unless --full
                                    early_exit=None if args.full else False,
                                    checkpoint=checkpoint, cluster=client)
    except KeyboardInterrupt:
        if checkpoint is None:
            raise
        from mjxgrasp.commands._common import Interrupted

        raise Interrupted(f"interrupted; the finished grasps are kept in {checkpoint} (run the "
                          "same command again to resume)") from None
    finally:
        if bar is not None:
            bar.close()
    t2, t1 = pipeline.table2_rows(result), pipeline.table1_rows(result)
    meta = dict(scene=str(args.scene), seed=args.seed, cues=list(cues), backend=backend,
                full=bool(args.full), early_exit=None if args.full else False,
                geometry_overrides=list(args.set), cluster=client is not None,
                primitives=int(prims.n), distinct_grasps_executed=int(result.executed),
                resumed_from_checkpoint=int(result.resumed),
                execution_seconds=round(float(result.seconds), 2))
    written = [out / "primitives.npz", out / "table2.csv", out / "outcomes.csv",
               out / "table1.csv"]
    with atomic_output(written[0]) as tmp:
        io.save_primitives(tmp, prims, scene=args.scene, seed=args.seed)
    write_csv(written[1], t2)
    write_csv(written[2], pipeline.outcome_rows(result))
    write_csv(written[3], t1)
    if args.full:
        written.append(out / f"{label}.s{args.seed}.npz")
        pipeline.save_full(written[-1], result)
        checkpoint.unlink(missing_ok=True)
    for path in written:  # each output's provenance beside it (the report reads table1's)
        write_meta(path, meta)
    print("Table II: generated hypotheses")
    print_table(t2, ["cues", "pairs", "hypotheses"])
    print("\nTable I: executed (per hypothesis: successes/tested; per pair: pairs with a success/pairs)")
    rows = [dict(cues=r["cues"], R_g=f"{r['success_rg']}/{r['executed']}",
                 held=f"{r['success_held']}/{r['executed']}",
                 pairs_R_g=f"{r['pairs_success_rg']}/{r['pairs']}",
                 pairs_held=f"{r['pairs_success_held']}/{r['pairs']}",
                 R_fe=r["n_R_fe"], R_fl=r["n_R_fl"], R_ft=r["n_R_ft"], R_fh=r["n_R_fh"],
                 R_fc=r["n_R_fc"], overflow=r["n_overflow"], unstable=r["n_unstable"]) for r in t1]
    print_table(rows, list(rows[0]) if rows else ["cues"])
    say(f"[3/3] wrote {', '.join(map(str, written))} (each with its .meta.json)")
    return 0
