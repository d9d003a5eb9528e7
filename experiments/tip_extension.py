"""The fingertip extension re-chosen on scenes that no table evaluates (issue 18, item 2).

`sim.gripper.TIP_EXT` is how far the fingertips reach past the grasp centre p along the
approach. Its default, 1 cm, was chosen by executing the `gr` hypotheses of the cup and of the
8 cm plate with the tips at p, 1 cm and 2.5 cm past it (the gripper docstring's table): two of
the four scenes whose Tables I and II are then reported, so the choice used outcomes of the
evaluation. Here it is made again where nothing is reported:

- select: seeded `clutter` scenes, seeds `--seeds` (default 500-507; other experiments use
  clutter seeds 0-19 (reflex, learned ranking's test scenes 0-11) and 1000 up (learned
  ranking's training scenes)). Per scene and tip value, the hypotheses of the four grouped
  combinations of Table I (current thresholds and representative rule, `erg.cues`) are
  executed with the C backend (early exit). The rule, fixed before any of these grasps ran:
  the value with the most `held` grasps (R_g and still held after the hold, the physical
  success) over all clutter scenes' `gr` hypotheses, pooled; R_g is reported beside it.
- evaluation: the same grasps on the four ERG scenes (primitives from the full-run archives,
  `results/erg/full`), i.e. what their grouped Table I rows would be at each tip value. These
  rows are not used to choose; at the default they repeat the committed table (checked: the
  script fails if the default's counts differ from `results/erg/table1.csv`).

A tip value changes one thing: the fingers and palm slide together along n, so p sits
`tip_ext` behind the fingertips (the module constant is set before each model is built; the
finger length, opening and everything else stay).

Writes results/erg/tip_extension.csv (one row per split, scene, seed, tip value and cue
combination, plus pooled rows `scene = all`) and tip_extension_choice.csv (per split and tip
value: pooled counts, and which value the rule picks) with meta files. Resumable: each
(scene, seed, tip value) is appended to tip_extension.csv as it finishes and skipped by a rerun.

    python experiments/tip_extension.py [--seeds 500 501] [--tips 0 0.01] [--no-evaluation]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
TIPS = (0.0, 0.005, 0.010, 0.015, 0.025)
SEEDS = tuple(range(500, 508))
EVAL_SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")
CODES = ("R_g", "R_fe", "R_fl", "R_ft", "R_fh", "R_fc")
COLUMNS = (["split", "scene", "seed", "tip_ext", "cues", "n_primitives", "pairs", "hypotheses",
            "executed", "success_rg", "held", "pairs_success_rg", "rate_rg", "rate_held",
            "rate_pairs_rg"] + [f"n_{c}" for c in CODES])
CHOICE_COLUMNS = ["split", "tip_ext", "cues", "scenes", "hypotheses", "executed", "success_rg",
                  "held", "rate_rg", "rate_held", "rate_held_lo", "rate_held_hi", "chosen",
                  "default"]


def _row_of(split, scene, seed, tip, n_prims, cues, g, o) -> dict:
    from mjxgrasp.pipelines.erg import success_by_pair
    from mjxgrasp.types import CODE_NAMES, R_G

    code, ex = np.asarray(o.code), np.asarray(o.executed, bool)
    rg = (code == R_G) & ex
    held = np.asarray(o.held, bool) & ex
    pairs_rg, pairs = success_by_pair(g, rg)
    n = int(ex.sum())
    row = dict(split=split, scene=scene, seed=seed, tip_ext=tip, cues=cues,
               n_primitives=n_prims, pairs=pairs, hypotheses=g.m, executed=n,
               success_rg=int(rg.sum()), held=int(held.sum()), pairs_success_rg=pairs_rg,
               rate_rg=round(rg.sum() / n, 4) if n else "",
               rate_held=round(held.sum() / n, 4) if n else "",
               rate_pairs_rg=round(pairs_rg / pairs, 4) if pairs else "")
    names = {v: k for k, v in CODE_NAMES.items()}
    for c in CODES:
        row[f"n_{c}"] = int(((code == names[c]) & ex).sum())
    return row


def model_with_tip(scene: str, seed: int, tip: float):
    """The compiled scene with the fingertips `tip` m past p (`gripper.TIP_EXT` set for this
    build only, restored after)."""
    from mjxgrasp.sim import gripper
    from mjxgrasp.sim.model import build_model

    default = gripper.TIP_EXT
    gripper.TIP_EXT = float(tip)
    try:
        return build_model(scene, None, seed=seed)
    finally:
        gripper.TIP_EXT = default


def run_one(split: str, scene: str, seed: int, tip: float, prims) -> list[dict]:
    """Rows of one (scene, seed, tip value): the grouped hypotheses executed once each."""
    from mjxgrasp import execute
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.erg.cues import TABLE1_CUES

    grasps = {c: cue_filters.generate(prims, c) for c in TABLE1_CUES}
    sim = model_with_tip(scene, seed, tip)
    outs = execute.execute_unique(execute.make_runner(sim, "c", early_exit=True), grasps)
    return [_row_of(split, scene, seed, tip, prims.n, c, grasps[c], outs[c]) for c in grasps]


def choose(rows: list[dict], default: float) -> list[dict]:
    """Pooled counts per (split, tip, cues) and the rule's pick (module docstring)."""
    from mjxgrasp.stats import wilson

    pooled: dict = {}
    for r in rows:
        k = (r["split"], float(r["tip_ext"]), r["cues"])
        p = pooled.setdefault(k, {"scenes": 0, "hypotheses": 0, "executed": 0,
                                  "success_rg": 0, "held": 0})
        p["scenes"] += 1
        for f in ("hypotheses", "executed", "success_rg", "held"):
            p[f] += int(r[f])
    out = []
    for (split, tip, cues), p in sorted(pooled.items()):
        n = p["executed"]
        lo, hi = wilson(p["held"], n)
        out.append(dict(split=split, tip_ext=tip, cues=cues, **p,
                        rate_rg=round(p["success_rg"] / n, 4) if n else "",
                        rate_held=round(p["held"] / n, 4) if n else "",
                        rate_held_lo=round(lo, 4) if n else "",
                        rate_held_hi=round(hi, 4) if n else "", chosen=False,
                        default=tip == default))
    sel = [r for r in out if r["split"] == "select" and r["cues"] == "gr"]
    if sel:
        best = max(sel, key=lambda r: (r["held"], r["success_rg"], -r["tip_ext"]))
        best["chosen"] = True
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS),
                    help="clutter seeds of the selection (not evaluated anywhere)")
    ap.add_argument("--tips", type=float, nargs="+", default=list(TIPS),
                    help="fingertip extensions past p to compare [m]")
    ap.add_argument("--no-evaluation", action="store_true",
                    help="skip the counterfactual rows of the four ERG scenes")
    ap.add_argument("--full-dir", default=str(ROOT / "results" / "erg" / "full"))
    ap.add_argument("--table1", default=str(ROOT / "results" / "erg" / "table1.csv"),
                    help="the committed Table I, which the default's evaluation rows must repeat")
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "tip_extension.csv"))
    args = ap.parse_args(argv)
    try:
        if any(not 0.0 <= t <= 0.05 for t in args.tips):
            raise ValueError(f"--tips must lie in [0, 0.05] m (the pads are 5 cm long), got "
                             f"{args.tips}")
        if any(s in range(0, 20) or s >= 1000 for s in args.seeds):
            raise ValueError(f"--seeds {args.seeds}: clutter seeds 0-19 and >= 1000 are used by "
                             "other experiments (module docstring)")
        full = Path(args.full_dir)
        if not args.no_evaluation:
            for s in EVAL_SCENES:
                if not (full / f"{s}.s0.npz").is_file():
                    raise ValueError(f"{full / f'{s}.s0.npz'}: no such archive "
                                     "(or pass --no-evaluation)")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return _run(args)


def _run(args) -> int:
    from mjxgrasp.pipelines.erg import load_full
    from mjxgrasp.sim import gripper
    from mjxgrasp.vision.extract import scene_primitives

    out = Path(args.out)
    have = set()
    if out.exists():
        with open(out, newline="") as f:
            have = {(r["split"], r["scene"], int(r["seed"]), float(r["tip_ext"]))
                    for r in csv.DictReader(f)}
    jobs = [("select", "clutter", s) for s in args.seeds]
    if not args.no_evaluation:
        jobs += [("evaluation", s, 0) for s in EVAL_SCENES]
    for split, scene, seed in jobs:
        todo = [t for t in args.tips if (split, scene, seed, float(t)) not in have]
        if not todo:
            continue
        if split == "evaluation":
            prims = load_full(Path(args.full_dir) / f"{scene}.s0.npz")["primitives"]
        else:
            prims, _ = scene_primitives(scene, seed=seed)
        for tip in todo:
            rows = run_one(split, scene, seed, tip, prims)
            write_csv(out, rows, COLUMNS, append=True)
            gr = rows[0]
            print(f"{split} {scene} s{seed} tip {tip * 100:.1f} cm: gr {gr['hypotheses']} "
                  f"hypotheses, R_g {gr['success_rg']}, held {gr['held']}, R_fe {gr['n_R_fe']}, "
                  f"R_fl {gr['n_R_fl']}", flush=True)
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    _check_default(rows, Path(args.table1), gripper.TIP_EXT)
    choice = choose(rows, gripper.TIP_EXT)
    cp = write_csv(out.with_name(out.stem + "_choice.csv"), choice, CHOICE_COLUMNS)
    meta = {"seeds": args.seeds, "tips": args.tips, "default_tip_ext": gripper.TIP_EXT,
            "rule": "most held over the clutter scenes' gr hypotheses, pooled",
            "backend": "c", "early_exit": True}
    write_meta(out, meta, append=True)
    write_meta(cp, meta)
    for r in choice:
        if r["cues"] == "gr":
            print(f"{r['split']:>10} tip {r['tip_ext'] * 100:4.1f} cm: R_g {r['success_rg']}/"
                  f"{r['executed']} held {r['held']} ({r['rate_held']})"
                  f"{'  <- chosen' if r['chosen'] else ''}{'  (default)' if r['default'] else ''}")
    return 0


def _check_default(rows: list[dict], table1: Path, default: float) -> None:
    """The evaluation rows at the default tip repeat the committed Table I's counts."""
    if not table1.is_file():
        return
    with open(table1, newline="") as f:
        ref = {(r["scene"], r["cues"]): r for r in csv.DictReader(f) if int(r["seed"]) == 0}
    for r in rows:
        if r["split"] != "evaluation" or float(r["tip_ext"]) != default:
            continue
        t = ref.get((r["scene"], r["cues"]))
        if t and (int(t["success_rg"]), int(t["success_held"]), int(t["executed"])) != (
                int(r["success_rg"]), int(r["held"]), int(r["executed"])):
            raise ValueError(f"{r['scene']} {r['cues']} at the default tip: R_g/held/executed "
                             f"{r['success_rg']}/{r['held']}/{r['executed']} here, "
                             f"{t['success_rg']}/{t['success_held']}/{t['executed']} in {table1}")


if __name__ == "__main__":
    sys.exit(main())
