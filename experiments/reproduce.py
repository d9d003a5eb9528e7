"""Re-run the small committed experiments into a temporary folder and diff them against
`results/`: every committed number must come out again from the code as it is.

Each job runs its script with the committed outputs' own arguments, writing elsewhere; then
each CSV is compared cell by cell with the committed one. Timing columns (`seconds*`) are
the only cells not compared. Prints one line per file (identical, or the number of differing
cells with the first few) and exits 1 if any file differs.

    python experiments/reproduce.py                 # the CPU jobs (a few minutes on 2 cores)
    python experiments/reproduce.py --jobs erg_tables failure_causes
    python experiments/reproduce.py --jobs agreement  # MJX on the CPU: ~15 min

Benchmarks (`results/bench/`) are timings and are not reproduced here.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VOLATILE = ("seconds",)  # columns starting with these are timings

# job -> (script, extra args with {out} for the output folder, [(committed, produced)])
JOBS = {
    "erg_tables": ("experiments/erg_tables.py", ["--backend", "c", "--out-dir", "{out}"],
                   [("results/erg/table1.csv", "table1.csv"),
                    ("results/erg/table2.csv", "table2.csv"),
                    ("results/erg/outcomes.csv", "outcomes.csv")]),
    "failure_causes": ("experiments/failure_causes.py", ["--out", "{out}/failure_causes.csv"],
                       [("results/erg/failure_causes.csv", "failure_causes.csv")]),
    "threshold_sweep": ("experiments/threshold_sweep.py", ["--out", "{out}/threshold_sweep.csv"],
                        [("results/erg/threshold_sweep.csv", "threshold_sweep.csv")]),
    "accuracy": ("experiments/primitive_accuracy.py", ["--out", "{out}/accuracy.csv",
                                                       "--no-plots"],
                 [("results/vision/accuracy.csv", "accuracy.csv")]),
    "real_pair": ("experiments/real_pair.py", ["--out", "{out}/real_pair.csv"],
                  [("results/vision/real_pair.csv", "real_pair.csv")]),
    "agreement": ("experiments/erg_agreement.py",
                  ["--scenes", "plate", "cup", "cup_knife", "box_cup_bottle", "--cues", "gr",
                   "--grasps-dir", "results/erg/hypotheses", "--out", "{out}/agreement.csv"],
                  [("results/erg/agreement.csv", "agreement.csv")]),
}
DEFAULT = ("erg_tables", "failure_causes", "threshold_sweep", "accuracy", "real_pair")


def read(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def diff(committed: Path, produced: Path, show: int = 3) -> list[str]:
    """Differences between two CSVs as readable lines ([] if the same, timings aside)."""
    if not produced.exists():
        return [f"{produced} was not written"]
    h1, r1 = read(committed)
    h2, r2 = read(produced)
    if h1 != h2:
        return [f"columns differ: {h1} vs {h2}"]
    out = []
    if len(r1) != len(r2):
        out.append(f"{len(r1)} rows committed, {len(r2)} produced")
    keep = [i for i, c in enumerate(h1) if not c.startswith(VOLATILE)]
    cells = [(k, h1[i], a[i], b[i]) for k, (a, b) in enumerate(zip(r1, r2)) for i in keep
             if a[i] != b[i]]
    if cells:
        out.append(f"{len(cells)} cells differ, e.g. " + "; ".join(
            f"row {k} {c}: {a} -> {b}" for k, c, a, b in cells[:show]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", nargs="+", default=list(DEFAULT), choices=sorted(JOBS))
    ap.add_argument("--keep", metavar="DIR", help="write the outputs here (default: a temp dir)")
    args = ap.parse_args(argv)
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.keep or tmp)
        for job in args.jobs:
            script, extra, files = JOBS[job]
            out = base / job
            out.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, script, *(a.format(out=out) for a in extra)]
            print(f"[{job}] {' '.join(cmd[1:])}", flush=True)
            res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            if res.returncode:
                print(f"  FAILED (exit {res.returncode}):\n{res.stderr[-2000:]}")
                bad += 1
                continue
            for committed, produced in files:
                d = diff(ROOT / committed, out / produced)
                print(f"  {committed}: " + ("identical" if not d else "DIFFERS: " + " | ".join(d)))
                bad += bool(d)
    print("all identical" if not bad else f"{bad} file(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
