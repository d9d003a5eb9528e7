"""Re-run the small committed experiments into a temporary folder and diff them against
`results/`: every committed number must come out again from the code as it is.

Each job runs its script with the committed outputs' own arguments, writing elsewhere; then
each CSV is compared cell by cell with the committed one. A job compares like with like: where
a committed table was made by another route than a rerun can take, the job says which part it
compares and why the rest cannot match (`Compare.why`, printed with the result). Timing
columns (`seconds*`) are never compared. Prints one line per file (identical, or the number of
differing cells with the first few) and exits 1 if any file differs.

Jobs (default: all but `agreement`):
  erg_tables      Tables I and II from the committed full-run archives (`erg_tables.py
                  --from-full`, no physics): how results/erg/table1.csv, table2.csv,
                  outcomes.csv and table1_old.csv were made, so every cell must match.
  erg_grouped     the grouped combinations executed again in MuJoCo C with the engine's early
                  exit (`erg_tables.py --early-exit`) against the grouped rows of the same
                  committed tables: the simulator still gives the archives' codes and `held`.
                  Not compared: `lifted`, `object`, `opening` (the archives ran with the early
                  exit before closing failures stopped at their dwell, and did not store the
                  opening), and the poses only to float32 rounding (a rerun generates the
                  grouped hypotheses directly, the archive tables look them up in the ungrouped
                  set: the same float32 EGA kernel on other batches).
  threshold_fit, failure_causes, threshold_sweep, erg_variation, accuracy, real_pair
                  as committed.
  agreement       MJX against C on the grouped hypotheses of results/erg/hypotheses (MJX on the
                  CPU: ~15 min).

    python experiments/reproduce.py                 # the CPU jobs (~15 min on 2 shared cores)
    python experiments/reproduce.py --jobs erg_tables failure_causes
    python experiments/reproduce.py --jobs agreement

Benchmarks (`results/bench/`) are timings and are not reproduced here.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
VOLATILE = ("seconds",)  # columns starting with these are timings
POSE_TOL = {**dict.fromkeys(("x", "y", "z"), 1e-6),  # m
            **dict.fromkeys(("nx", "ny", "nz", "ax", "ay", "az"), 1e-5),  # unit vectors
            **dict.fromkeys(("roll", "pitch", "yaw"), 1e-4)}  # rad, near gimbal lock x10


@dataclasses.dataclass(frozen=True)
class Compare:
    """One committed CSV against the file a job produced.

    Fields:
      committed: path under the repository; produced: name in the job's output folder.
      rows: keep only the committed rows (dicts of text cells) where this holds, in order.
      ignore: columns not compared; tol: column -> absolute tolerance of a numeric cell.
      why: what `rows`, `ignore` and `tol` leave out and why (printed with the result).
    """

    committed: str
    produced: str
    rows: Callable[[dict], bool] | None = None
    ignore: tuple = ()
    tol: dict = dataclasses.field(default_factory=dict)
    why: str = ""


@dataclasses.dataclass(frozen=True)
class Job:
    """A script, its arguments (`{out}`: the job's output folder) and the files it remakes;
    `setup(out)` prepares the folder (e.g. links the committed archives into it)."""

    script: str
    args: tuple
    files: tuple
    setup: Callable[[Path], None] | None = None


def _link_archives(out: Path) -> None:
    """`--from-full` reads OUT/full/: the committed archives, linked, not copied."""
    (out / "full").symlink_to(ROOT / "results" / "erg" / "full", target_is_directory=True)


def _grouped(row: dict) -> bool:
    return row["cues"].startswith("gr")


_EARLY = ("the archives ran with the early exit of their time (closing failures ran on and "
          "could lift), today's stops them at their dwell")
ERG_FILES = ("table1.csv", "table2.csv", "outcomes.csv")
JOBS = {
    "erg_tables": Job("experiments/erg_tables.py", ("--from-full", "--out-dir", "{out}"),
                      tuple(Compare(f"results/erg/{f}", f) for f in
                            (*ERG_FILES, "table1_old.csv")), setup=_link_archives),
    "erg_grouped": Job(
        "experiments/erg_tables.py", ("--backend", "c", "--early-exit", "--out-dir", "{out}"),
        (Compare("results/erg/table1.csv", "table1.csv", rows=_grouped, ignore=("lifted",),
                 why=f"grouped rows only; `lifted` not compared: {_EARLY}"),
         Compare("results/erg/table2.csv", "table2.csv"),
         Compare("results/erg/outcomes.csv", "outcomes.csv",
                 ignore=("lifted", "object", "opening"), tol=POSE_TOL,
                 why=f"`lifted`, `object` not compared: {_EARLY}; `opening` is not in the "
                     "archives; poses to float32 rounding (generated directly, not looked up "
                     "in the ungrouped set)"))),
    "threshold_fit": Job("experiments/threshold_fit.py", ("--out", "{out}/threshold_fit.csv"),
                         (Compare("results/erg/threshold_fit.csv", "threshold_fit.csv"),)),
    "failure_causes": Job("experiments/failure_causes.py", ("--out", "{out}/failure_causes.csv"),
                          (Compare("results/erg/failure_causes.csv", "failure_causes.csv"),)),
    "threshold_sweep": Job("experiments/threshold_sweep.py",
                           ("--out", "{out}/threshold_sweep.csv"),
                           (Compare("results/erg/threshold_sweep.csv", "threshold_sweep.csv"),)),
    "erg_variation": Job("experiments/erg_variation.py", ("--out-dir", "{out}"),
                         (Compare("results/erg/variation/summary.csv", "summary.csv"),
                          Compare("results/erg/variation/steps.csv", "steps.csv"))),
    "accuracy": Job("experiments/primitive_accuracy.py",
                    ("--out", "{out}/accuracy.csv", "--no-plots"),
                    (Compare("results/vision/accuracy.csv", "accuracy.csv"),)),
    "real_pair": Job("experiments/real_pair.py", ("--out", "{out}/real_pair.csv"),
                     (Compare("results/vision/real_pair.csv", "real_pair.csv"),)),
    "agreement": Job("experiments/erg_agreement.py",
                     ("--scenes", "plate", "cup", "cup_knife", "box_cup_bottle", "--cues", "gr",
                      "--grasps-dir", "results/erg/hypotheses", "--out", "{out}/agreement.csv"),
                     (Compare("results/erg/agreement.csv", "agreement.csv"),)),
}
DEFAULT = tuple(j for j in JOBS if j != "agreement")


def read(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def _same(a: str, b: str, tol: float | None) -> bool:
    if a == b:
        return True
    if tol is None:
        return False
    try:
        return abs(float(a) - float(b)) <= tol
    except ValueError:
        return False


def diff(committed: Path, produced: Path, spec: Compare | None = None,
         show: int = 3) -> list[str]:
    """Differences between two CSVs as readable lines ([] if the same, timings and the
    columns `spec` leaves out aside)."""
    spec = spec or Compare(str(committed), str(produced))
    if not produced.exists():
        return [f"{produced} was not written"]
    h1, r1 = read(committed)
    h2, r2 = read(produced)
    if h1 != h2:
        return [f"columns differ: {h1} vs {h2}"]
    if spec.rows is not None:
        r1 = [r for r in r1 if spec.rows(dict(zip(h1, r)))]
    out = []
    if len(r1) != len(r2):
        out.append(f"{len(r1)} rows committed, {len(r2)} produced")
    keep = [i for i, c in enumerate(h1) if not c.startswith(VOLATILE) and c not in spec.ignore]
    cells = [(k, h1[i], a[i], b[i]) for k, (a, b) in enumerate(zip(r1, r2)) for i in keep
             if not _same(a[i], b[i], spec.tol.get(h1[i]))]
    if cells:
        out.append(f"{len(cells)} cells differ, e.g. " + "; ".join(
            f"row {k} {c}: {a} -> {b}" for k, c, a, b in cells[:show]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", nargs="+", default=list(DEFAULT), choices=list(JOBS))
    ap.add_argument("--keep", metavar="DIR", help="write the outputs here (default: a temp dir)")
    args = ap.parse_args(argv)
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.keep or tmp)
        for name in args.jobs:
            job = JOBS[name]
            out = base / name
            out.mkdir(parents=True, exist_ok=True)
            if job.setup is not None and not any(out.iterdir()):
                job.setup(out)
            cmd = [sys.executable, job.script, *(a.format(out=out) for a in job.args)]
            print(f"[{name}] {' '.join(cmd[1:])}", flush=True)
            res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            if res.returncode:
                print(f"  FAILED (exit {res.returncode}):\n{res.stderr[-2000:]}")
                bad += 1
                continue
            for spec in job.files:
                d = diff(ROOT / spec.committed, out / spec.produced, spec)
                print(f"  {spec.committed}: " + ("identical" if not d else "DIFFERS: "
                                                  + " | ".join(d))
                      + (f"  ({spec.why})" if spec.why else ""), flush=True)
                bad += bool(d)
    print("all identical" if not bad else f"{bad} file(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
