"""`mjxgrasp run`: the main job, the first paper end to end on one scene.

Renders the scene's stereo pair, extracts 3D primitives, prints Table II (hypothesis counts for
all eight cue combinations), executes the hypotheses of the grouped cue combinations in physics
and prints Table I (successes per hypothesis and per pair, paper's R_g and physical `held`).
Writes primitives.npz, table1.csv, table2.csv and outcomes.csv under --out-dir.
"""

from __future__ import annotations

import argparse

HELP = "the main job: scene -> stereo primitives -> hypotheses -> grasps executed in physics -> Tables I, II"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="cup", help="scene name (see `mjxgrasp scenes`; default cup)")
    p.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    p.add_argument("--cues", default="gr,gr+pl,gr+col,gr+pl+col",
                   help="comma-separated cue combinations to execute (default: Table I's four)")
    p.add_argument("--backend", default="auto", choices=("auto", "mjx", "c"),
                   help="physics engine: mjx, c (MuJoCo C, threaded) or auto (mjx on an accelerator, else c)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a geometry threshold, e.g. --set cop_min=0.9 (repeatable)")
    p.add_argument("--out-dir", default="out/run", help="where to write the CSVs (default out/run)")


def _print_table(rows: list[dict], cols: list[str]) -> None:
    widths = [max(len(c), *(len(str(r[c])) for r in rows)) for c in cols] if rows else [len(c) for c in cols]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths)))
    for r in rows:
        print("  ".join(str(r[c]).rjust(w) for c, w in zip(cols, widths)))


def _write_csv(path, rows: list[dict]) -> None:
    import csv

    with open(path, "w", newline="") as f:
        if not rows:
            return
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from mjxgrasp import config, io, pipeline
    from mjxgrasp.hypotheses import parse_cues
    from mjxgrasp.sim.scenes import list_scenes

    if args.scene not in list_scenes():
        raise ValueError(f"unknown scene {args.scene!r}; known: {', '.join(list_scenes())}")
    cues = [parse_cues(c).name for c in args.cues.split(",") if c.strip()]
    cfg = config.replace(config.default_config(), config.parse_sets(args.set))
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    backend = pipeline.resolve_backend(args.backend)

    from mjxgrasp.vision.pipeline import scene_primitives

    print(f"[1/3] rendering {args.scene} (seed {args.seed}) and extracting stereo primitives ...")
    prims, _ = scene_primitives(args.scene, seed=args.seed)
    io.save_primitives(out / "primitives.npz", prims)
    print(f"      {prims.n} 3D primitives -> {out / 'primitives.npz'}")
    print(f"[2/3] hypotheses; executing {', '.join(cues)} with the {backend} backend ...")
    bar = tqdm(unit="grasp", desc="      grasps", leave=False)
    result = pipeline.erg_scene(args.scene, seed=args.seed, cues=cues, backend=backend,
                                geometry=cfg, primitives=prims, progress=bar.update)
    bar.close()
    t2, t1 = pipeline.table2_rows(result), pipeline.table1_rows(result)
    _write_csv(out / "table2.csv", t2)
    _write_csv(out / "table1.csv", t1)
    _write_csv(out / "outcomes.csv", pipeline.outcome_rows(result))
    print("[3/3] results")
    print("\nTable II: generated hypotheses")
    _print_table(t2, ["cues", "pairs", "hypotheses"])
    print("\nTable I: executed (per hypothesis: successes/tested; per pair: pairs with a success/pairs)")
    rows = [dict(cues=r["cues"], R_g=f"{r['success_rg']}/{r['executed']}",
                 held=f"{r['success_held']}/{r['executed']}",
                 pairs_R_g=f"{r['pairs_success_rg']}/{r['pairs']}",
                 pairs_held=f"{r['pairs_success_held']}/{r['pairs']}",
                 R_fe=r["n_R_fe"], R_fl=r["n_R_fl"], R_ft=r["n_R_ft"], R_fh=r["n_R_fh"],
                 R_fc=r["n_R_fc"], overflow=r["n_overflow"], unstable=r["n_unstable"]) for r in t1]
    _print_table(rows, list(rows[0]) if rows else ["cues"])
    print(f"\nwrote {out / 'table1.csv'}, {out / 'table2.csv'}, {out / 'outcomes.csv'}")
    return 0
