"""Table I across vision seeds: mean and spread of every cell, and whether cue steps are real.

Reads the seed-0 table (`results/erg/table1.csv`, every hypothesis executed) and the tables of
further vision seeds (`results/erg/variation/table1.csv`: `erg_tables.py --seeds 1 2 3
--sample-pairs 200`, image noise and small pose jitter of the objects; the ungrouped
combinations on 200 sampled pairs, the grouped ones whole). For each (scene, cues): the number
of seeds, the mean, standard deviation, min and max over seeds of the per-hypothesis R_g and
held rates and of the per-pair R_g rate. For each scene, the step from `gr` to each richer
grouped combination: the mean over seeds of the paired difference (same seed, same
primitives) with its standard deviation and in how many seeds it was positive.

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
STEP_COLUMNS = ["scene", "step", "seeds", "diff_rg_mean", "diff_rg_sd", "positive_seeds"]


def read(path: Path) -> list[dict]:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such table (run experiments/erg_tables.py first)")
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _stats(values: list[float]) -> tuple[float, float, float, float]:
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return statistics.fmean(values), sd, min(values), max(values)


def summarize(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    cells: dict[tuple[str, str], dict[int, dict]] = {}
    for r in rows:
        if r["rate_rg"] == "":
            continue
        cells.setdefault((r["scene"], r["cues"]), {})[int(r["seed"])] = r
    summary = []
    for (scene, cues), by_seed in cells.items():
        out = {"scene": scene, "cues": cues, "seeds": len(by_seed)}
        for rate in RATES:
            m, sd, lo, hi = _stats([float(r[rate]) for r in by_seed.values()])
            out.update({f"{rate}_mean": round(m, 4), f"{rate}_sd": round(sd, 4),
                        f"{rate}_min": round(lo, 4), f"{rate}_max": round(hi, 4)})
        summary.append(out)
    steps = []
    for scene in dict.fromkeys(s for s, _ in cells):
        base = cells.get((scene, "gr"), {})
        for cues in ("gr+pl", "gr+col", "gr+pl+col"):
            other = cells.get((scene, cues), {})
            seeds = sorted(set(base) & set(other))
            if not seeds:
                continue
            d = [float(other[s]["rate_rg"]) - float(base[s]["rate_rg"]) for s in seeds]
            m, sd, _, _ = _stats(d)
            steps.append({"scene": scene, "step": f"gr -> {cues}", "seeds": len(seeds),
                          "diff_rg_mean": round(m, 4), "diff_rg_sd": round(sd, 4),
                          "positive_seeds": sum(x > 0 for x in d)})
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
    summary, steps = summarize(rows)
    out = Path(args.out_dir)
    p1 = write_csv(out / "summary.csv", summary, SUMMARY_COLUMNS)
    p2 = write_csv(out / "steps.csv", steps, STEP_COLUMNS)
    for p in (p1, p2):
        write_meta(p, {"seed0": args.seed0, "seeds_table": args.seeds_table})
    for s in steps:
        print(f"{s['scene']:>15} {s['step']:>16}: R_g {s['diff_rg_mean']:+.3f} "
              f"(sd {s['diff_rg_sd']:.3f}), positive in {s['positive_seeds']}/{s['seeds']} seeds")
    print(f"wrote {p1} and {p2}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
