"""The results tables of `experiments/erg_tables.py`, read, checked and summarised for the page.

A results folder holds

  table1.csv    one row per (scene, seed, cues): counts, rates with Wilson intervals in both
                units (per hypothesis, per pair), best EGA, the paper's cell, code histogram
  table2.csv    one row per (scene, seed, cues): generated pairs and hypotheses, the paper's
  outcomes.csv  one row per executed hypothesis of the grouped cue combinations, in the order
                of `erg.cues.generate`, runs appended one (scene, seed) after another
  threshold_sweep.png / .csv, table1.meta.json   optional

`load_results` reads and checks them (`Results`); `table1_summary`, `table2_summary` and
`ega_summary` are the rows the page shows.

Several seeds: Table I pools the counts over the seeds (the Wilson interval is that of the
pooled counts) and gives the mean and the sample standard deviation of the per-seed rates
beside them; Table II gives the mean count (and its spread).

The runs of one (scene, cues) in outcomes.csv are told apart by an optional `seed` column, or
else by splitting the rows in table1.csv's order of seeds and its hypothesis counts; where the
counts do not add up (an interrupted run appended twice) that scene gets no pictures and the
page says why (`outcome_blocks`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from mjxgrasp.erg.cues import CUES
from mjxgrasp.stats import wilson
from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.types import CODE_NAMES, EGA_NAMES, EXECUTED_CODES, R_NOT_RUN

REQUIRED_FILES = ("table1.csv", "table2.csv", "outcomes.csv")
TABLE1_COLUMNS = (
    "scene", "seed", "cues", "backend", "pairs", "hypotheses", "executed", "success_rg",
    "success_held", "lifted", "pairs_success_rg", "pairs_success_held", "rate_rg", "rate_rg_lo",
    "rate_rg_hi", "rate_held", "rate_held_lo", "rate_held_hi", "rate_pairs_rg",
    "rate_pairs_rg_lo", "rate_pairs_rg_hi", "rate_pairs_held", "rate_pairs_held_lo",
    "rate_pairs_held_hi", "best_ega", "best_ega_pairs_rg", "paper_success", "paper_tested",
    "paper_rate", *(f"n_{CODE_NAMES[c]}" for c in EXECUTED_CODES))
TABLE2_COLUMNS = ("scene", "seed", "n_primitives", "cues", "pairs", "hypotheses",
                  "paper_hypotheses")
OUTCOME_COLUMNS = ("scene", "cues", "pair_i", "pair_j", "ega", "code", "held", "lifted",
                   "opening", "object")
_TEXT = {"scene", "cues", "backend", "best_ega", "ega", "code"}


# -- reading ---------------------------------------------------------------------------------


def _value(name: str, text: str):
    if name in _TEXT:
        return text
    if text in ("True", "False"):
        return text == "True"
    if text == "":
        return math.nan
    try:
        f = float(text)
    except ValueError:
        return text
    return int(f) if f.is_integer() and "." not in text and "e" not in text.lower() else f


def read_table(path: Path, required: Sequence[str]) -> list[dict]:
    """Rows of a CSV with numbers parsed (empty cells -> nan, True/False -> bool).

    Raises:
      FileNotFoundError: no such file.
      ValueError: a required column missing (the message names the file and the columns).
    """
    path = Path(path)
    if not path.is_file():
        raise MissingInput(f"{path}: no such file")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError(f"{path} lacks columns {missing} (written by an older "
                             "experiments/erg_tables.py? rerun it)")
        return [{k: _value(k, v if v is not None else "") for k, v in r.items()}
                for r in reader]


def check_dir(d: str | os.PathLike) -> Path:
    """`d` must be a folder holding the three tables; raises naming every missing file."""
    d = Path(d)
    if not d.is_dir():
        raise MissingInput(f"results folder {str(d)!r}: no such directory")
    missing = [name for name in REQUIRED_FILES if not (d / name).is_file()]
    if missing:
        raise MissingInput(f"{d}: missing {', '.join(missing)} (run "
                                "experiments/erg_tables.py --out-dir DIR first)")
    return d


@dataclasses.dataclass(frozen=True)
class Results:
    """The tables of one results folder (lists of parsed rows, see `read_table`).

    Fields:
      root: the folder.
      table1, table2, outcomes: rows of table1.csv, table2.csv, outcomes.csv, in file order.
      sweep: rows of threshold_sweep.csv, or None.
      sweep_png: threshold_sweep.png, or None.
      meta: table1.meta.json parsed, or None.
    """

    root: Path
    table1: list
    table2: list
    outcomes: list
    sweep: list | None
    sweep_png: Path | None
    meta: dict | None


def load_results(d: str | os.PathLike, backend: str | None = None) -> Results:
    """Read and check a results folder (module docstring); `backend`: keep only table1.csv
    rows of that backend (a folder where both engines ran the same scenes).

    Raises:
      as `check_dir` and `read_table`; ValueError: no rows, or a (scene, seed, cues) twice.
    """
    d = check_dir(d)
    t1 = read_table(d / "table1.csv", TABLE1_COLUMNS)
    t2 = read_table(d / "table2.csv", TABLE2_COLUMNS)
    out = read_table(d / "outcomes.csv", OUTCOME_COLUMNS)
    if backend is not None:
        t1 = [r for r in t1 if r["backend"] == backend]
    if not t1:
        raise InputError(f"{d / 'table1.csv'} has no rows"
                         + (f" of backend {backend!r}" if backend else ""))
    runs: dict = {}
    for r in t1:
        runs.setdefault((r["scene"], r["seed"], r["cues"]), []).append(str(r["backend"]))
    twice = {k: v for k, v in runs.items() if len(v) > 1}
    if twice:
        (scene, seed, cues), b = next(iter(twice.items()))
        hint = "pass --backend" if len(set(b)) > 1 else "a run appended twice?"
        raise InputError(f"{d / 'table1.csv'} has ({scene}, seed {seed}, {cues}) {len(b)} "
                         f"times (backends {', '.join(b)}; {len(twice)} such cells): {hint}")
    first: dict = {}  # table2.csv gets a row per run of either backend: the same counts
    for r in t2:
        first.setdefault((r["scene"], r["seed"], r["cues"]), r)
    t2 = list(first.values())
    sweep = read_table(d / "threshold_sweep.csv", ()) if (d / "threshold_sweep.csv").is_file() \
        else None
    png = d / "threshold_sweep.png"
    meta = None
    if (d / "table1.meta.json").is_file():
        try:
            meta = json.loads((d / "table1.meta.json").read_text())
        except ValueError:
            meta = None
    return Results(root=d, table1=t1, table2=t2, outcomes=out, sweep=sweep,
                   sweep_png=png if png.is_file() else None, meta=meta)


# -- summaries -------------------------------------------------------------------------------


def ordered(values: Iterable[str], reference: Sequence[str] = ()) -> list[str]:
    """Distinct values: those in `reference` in its order, then the others as first seen."""
    seen = list(dict.fromkeys(values))
    return [v for v in reference if v in seen] + [v for v in seen if v not in reference]


def number(x) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan


def spread(values: Sequence[float]) -> tuple[float, float]:
    """(mean, sample standard deviation) of the finite values; sd nan below two values."""
    v = np.array([x for x in values if math.isfinite(x)], float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan


def table1_summary(rows: Sequence[dict]) -> list[dict]:
    """One row per (scene, cues) of table1.csv rows, pooled over seeds.

    Each row: scene, cues, seeds (list), backends, the pooled counts (pairs, executed,
    pairs_success_rg, pairs_success_held, success_rg, success_held, n_<code>), for each of
    the four rates `rate_<unit>` = pooled k / n with `_lo`, `_hi` (Wilson 95 %) and
    `_mean`, `_sd` over the seeds' own rates; best_ega (of the first seed), and the paper's
    success, tested and rate (nan where the paper has no cell).
    """
    out = []
    scenes = ordered(r["scene"] for r in rows)
    for scene in scenes:
        for cues in ordered((r["cues"] for r in rows if r["scene"] == scene), CUES):
            sub = [r for r in rows if r["scene"] == scene and r["cues"] == cues]
            s = {"scene": scene, "cues": cues, "seeds": [r["seed"] for r in sub],
                 "backends": sorted({str(r["backend"]) for r in sub})}
            for k in ("pairs", "hypotheses", "executed", "pairs_success_rg", "pairs_success_held",
                      "success_rg", "success_held", "lifted",
                      *(f"n_{CODE_NAMES[c]}" for c in EXECUTED_CODES)):
                s[k] = int(np.nansum([number(r[k]) for r in sub]))
            for unit, k, n in (("pairs_rg", "pairs_success_rg", "pairs"),
                               ("pairs_held", "pairs_success_held", "pairs"),
                               ("rg", "success_rg", "executed"),
                               ("held", "success_held", "executed")):
                s[f"rate_{unit}"] = s[k] / s[n] if s[n] else math.nan
                s[f"rate_{unit}_lo"], s[f"rate_{unit}_hi"] = wilson(s[k], s[n])
                s[f"rate_{unit}_mean"], s[f"rate_{unit}_sd"] = spread(
                    [number(r[f"rate_{unit}"]) for r in sub])
            s["best_ega"] = sub[0]["best_ega"]
            s["best_ega_pairs_rg"] = sub[0]["best_ega_pairs_rg"]
            for k in ("paper_success", "paper_tested", "paper_rate"):
                s[k] = number(sub[0][k])
            out.append(s)
    return out


def table2_summary(rows: Sequence[dict]) -> list[dict]:
    """One row per (scene, cues) of table2.csv rows: seeds, n_primitives and hypotheses and
    pairs as (mean, sd) over seeds, the paper's hypotheses (nan if none)."""
    out = []
    for scene in ordered(r["scene"] for r in rows):
        for cues in ordered((r["cues"] for r in rows if r["scene"] == scene), CUES):
            sub = [r for r in rows if r["scene"] == scene and r["cues"] == cues]
            s = {"scene": scene, "cues": cues, "seeds": [r["seed"] for r in sub],
                 "paper_hypotheses": number(sub[0]["paper_hypotheses"])}
            for k in ("n_primitives", "pairs", "hypotheses"):
                s[k], s[f"{k}_sd"] = spread([number(r[k]) for r in sub])
            out.append(s)
    return out


def ega_summary(outcomes: Sequence[dict]) -> list[dict]:
    """Per (scene, cues, EGA) over outcomes.csv rows (all seeds): executed, R_g and held
    counts, the R_g rate and its Wilson interval."""
    acc: dict = {}
    for r in outcomes:
        if r["code"] == CODE_NAMES[R_NOT_RUN]:
            continue
        a = acc.setdefault((r["scene"], r["cues"], r["ega"]), [0, 0, 0])
        a[0] += 1
        a[1] += r["code"] == "R_g"
        a[2] += bool(r["held"])
    out = []
    scenes = ordered(r["scene"] for r in outcomes)
    cues_all = ordered((r["cues"] for r in outcomes), CUES)
    for scene in scenes:
        for cues in cues_all:
            for ega in EGA_NAMES.values():
                if (scene, cues, ega) not in acc:
                    continue
                n, k, held = acc[(scene, cues, ega)]
                lo, hi = wilson(k, n)
                out.append({"scene": scene, "cues": cues, "ega": ega, "executed": n,
                            "success_rg": k, "success_held": held, "rate_rg": k / n,
                            "rate_rg_lo": lo, "rate_rg_hi": hi})
    return out


def outcome_blocks(outcomes: Sequence[dict], table1: Sequence[dict]
                   ) -> tuple[dict, dict]:
    """Which outcomes.csv rows belong to which run (module docstring).

    Returns:
      blocks: {(scene, seed, cues): [indices into `outcomes`]} in hypothesis order.
      unresolved: {scene: reason} for scenes whose rows could not be split into runs.
    """
    by_key: dict = {}
    has_seed = bool(outcomes) and "seed" in outcomes[0]
    for i, r in enumerate(outcomes):
        key = (r["scene"], r["seed"], r["cues"]) if has_seed else (r["scene"], r["cues"])
        by_key.setdefault(key, []).append(i)
    if has_seed:
        return by_key, {}
    blocks, unresolved = {}, {}
    for (scene, cues), idx in by_key.items():
        runs = [(r["seed"], int(r["hypotheses"])) for r in table1
                if r["scene"] == scene and r["cues"] == cues]
        if sum(n for _, n in runs) != len(idx):
            unresolved[scene] = (f"outcomes.csv has {len(idx)} rows of ({scene}, {cues}), "
                                 f"table1.csv counts {sum(n for _, n in runs)} hypotheses over "
                                 f"{len(runs)} seed(s)")
            continue
        start = 0
        for seed, n in runs:
            blocks[(scene, seed, cues)] = idx[start:start + n]
            start += n
    return blocks, unresolved
