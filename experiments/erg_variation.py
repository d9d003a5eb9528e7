"""Table I across vision seeds: mean and spread of every cell, and whether cue steps are real.

Reads the seed-0 table (`results/erg/table1.csv`, every hypothesis executed) and the tables of
further vision seeds (`results/erg/variation/table1.csv`: `erg_tables.py --seeds 1 2 3
--sample-pairs 200`, image noise and small pose jitter of the objects; the ungrouped
combinations on 200 sampled pairs, the grouped ones whole). For each (scene, cues): the number
of seeds, the mean, standard deviation, min and max over seeds of the per-hypothesis R_g and
held rates and of the per-pair R_g rate. For each scene, the cue steps (`STEPS`: from `gr` to
each richer grouped combination, `gr+pl -> gr+pl+col`, and ungrouped -> grouped with the same
relations): the mean over seeds of the paired difference of the per-hypothesis R_g (same seed,
same primitives) with its standard deviation and in how many seeds it was positive.

The grouped rows before issue 18 (representative pair chosen with the cue score, `erg.cues`)
are in `table1_old.csv` beside each table (`erg_tables.py --from-full` / `--regroup`); where
both exist, every grouped cell and step is also computed from them (`*_old` columns: the
ungrouped rows are the same under both rules).

Writes results/erg/variation/summary.csv and results/erg/variation/steps.csv (+ .meta.json).

    python experiments/erg_variation.py
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
RATES = ("rate_rg", "rate_held", "rate_pairs_rg")
SUMMARY_COLUMNS = ["scene", "cues", "seeds"] + [f"{r}_{s}" for r in RATES
                                                 for s in ("mean", "sd", "min", "max")]
STEP_STATS = ["seeds", "diff_rg_mean", "diff_rg_sd", "positive_seeds"]
STEP_COLUMNS = ["scene", "step"] + STEP_STATS
OLD_SUMMARY = ["rate_rg_mean_old", "rate_rg_sd_old", "rate_pairs_rg_mean_old"]
OLD_STEPS = [f"{c}_old" for c in STEP_STATS]
STEPS = (("gr", "gr+pl"), ("gr", "gr+col"), ("gr", "gr+pl+col"), ("gr+pl", "gr+pl+col"),
         ("none", "gr"), ("pl", "gr+pl"), ("pl+col", "gr+pl+col"))


def read(path: Path) -> list[dict]:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such table (run experiments/erg_tables.py first)")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _stats(values: list[float]) -> tuple[float, float, float, float]:
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return statistics.fmean(values), sd, min(values), max(values)


def _cells(rows: list[dict]) -> dict:
    cells: dict[tuple[str, str], dict[int, dict]] = {}
    for r in rows:
        if r["rate_rg"] == "":
            continue
        cells.setdefault((r["scene"], r["cues"]), {})[int(r["seed"])] = r
    return cells


def _steps(cells: dict) -> list[dict]:
    steps = []
    for scene in dict.fromkeys(s for s, _ in cells):
        for a, b in STEPS:
            base, other = cells.get((scene, a), {}), cells.get((scene, b), {})
            seeds = sorted(set(base) & set(other))
            if not seeds:
                continue
            d = [float(other[s]["rate_rg"]) - float(base[s]["rate_rg"]) for s in seeds]
            m, sd, _, _ = _stats(d)
            steps.append({"scene": scene, "step": f"{a} -> {b}", "seeds": len(seeds),
                          "diff_rg_mean": round(m, 4), "diff_rg_sd": round(sd, 4),
                          "positive_seeds": sum(x > 0 for x in d)})
    return steps


def summarize(rows: list[dict], old: list[dict] | None = None) -> tuple[list[dict], list[dict]]:
    """(summary, steps) of the tables' rows; with `old` (the grouped rows of the rule before,
    which replace the grouped ones of `rows`) also their `*_old` columns."""
    cells = _cells(rows)
    summary = []
    for (scene, cues), by_seed in cells.items():
        out = {"scene": scene, "cues": cues, "seeds": len(by_seed)}
        for rate in RATES:
            m, sd, lo, hi = _stats([float(r[rate]) for r in by_seed.values()])
            out.update({f"{rate}_mean": round(m, 4), f"{rate}_sd": round(sd, 4),
                        f"{rate}_min": round(lo, 4), f"{rate}_max": round(hi, 4)})
        summary.append(out)
    steps = _steps(cells)
    if old is not None:
        old_cells = {k: dict(v) for k, v in cells.items() if not k[1].startswith("gr")}
        for k, v in _cells([r for r in old if r["cues"].startswith("gr")]).items():
            old_cells[k] = v
        for out in summary:
            by_seed = old_cells.get((out["scene"], out["cues"]), {})
            if by_seed:
                m, sd, _, _ = _stats([float(r["rate_rg"]) for r in by_seed.values()])
                pm = _stats([float(r["rate_pairs_rg"]) for r in by_seed.values()])[0]
                out.update(rate_rg_mean_old=round(m, 4), rate_rg_sd_old=round(sd, 4),
                           rate_pairs_rg_mean_old=round(pm, 4))
        before = {(s["scene"], s["step"]): s for s in _steps(old_cells)}
        for s in steps:
            b = before.get((s["scene"], s["step"]), {})
            s.update({f"{c}_old": b.get(c, "") for c in STEP_STATS})
    return summary, steps


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed0", default=str(ROOT / "results" / "erg" / "table1.csv"))
    ap.add_argument("--seeds-table", default=str(ROOT / "results" / "erg" / "variation" / "table1.csv"))
    ap.add_argument("--out-dir", default=str(ROOT / "results" / "erg" / "variation"))
    args = ap.parse_args(argv)
    try:
        rows = read(Path(args.seed0)) + read(Path(args.seeds_table))
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    olds = [Path(p).with_name("table1_old.csv") for p in (args.seed0, args.seeds_table)]
    old = [r for p in olds if p.is_file() for r in read(p)] if all(
        p.is_file() for p in olds) else None
    summary, steps = summarize(rows, old)
    out = Path(args.out_dir)
    p1 = write_csv(out / "summary.csv", summary, SUMMARY_COLUMNS + (OLD_SUMMARY if old else []))
    p2 = write_csv(out / "steps.csv", steps, STEP_COLUMNS + (OLD_STEPS if old else []))
    for p in (p1, p2):
        write_meta(p, {"seed0": args.seed0, "seeds_table": args.seeds_table,
                       "old_tables": [str(p) for p in olds] if old else None})
    for s in steps:
        was = (f"  [old rule {s['diff_rg_mean_old']:+.3f}, {s['positive_seeds_old']}/"
               f"{s['seeds_old']}]" if old and s.get("seeds_old") != "" else "")
        print(f"{s['scene']:>15} {s['step']:>22}: R_g {s['diff_rg_mean']:+.3f} "
              f"(sd {s['diff_rg_sd']:.3f}), positive in {s['positive_seeds']}/{s['seeds']} "
              f"seeds{was}")
    print(f"wrote {p1} and {p2}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
