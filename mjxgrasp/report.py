"""The first paper's results as one static HTML page: Tables I and II beside the paper's, plots,
and pictures of tested grasps like the paper's Figs. 9-11.

`write_report(d)` reads the tables of `experiments/erg_tables.py` in folder `d`

  table1.csv    one row per (scene, seed, cues): counts, rates with Wilson intervals in both
                units (per hypothesis, per pair), best EGA, the paper's cell, code histogram
  table2.csv    one row per (scene, seed, cues): generated pairs and hypotheses, the paper's
  outcomes.csv  one row per executed hypothesis of the grouped cue combinations, in the order
                of `erg.cues.generate`, runs appended one (scene, seed) after another
  threshold_sweep.png / .csv, table1.meta.json   optional

and writes `d/report.html` (or any `out` path `<folder>/<name>.html`) with its figures in
`<folder>/<name>/` (PNG, relative links; the page has no script and no outside link, so the
page and its folder can be copied or archived as they are).

Provenance (the page's first paragraph and its last line): the commit that the results say
computed them (the last run in `table1.meta.json`: its command, commit and dirty flag), the
git commit that holds the three tables as they are read (or that they have uncommitted
changes, or are not in git), and the commit of the code that drew the page (with a note when
`mjxgrasp/` has uncommitted changes). `mjxgrasp report` refuses to overwrite files tracked by
git unless asked (`--force`); `scripts/erg_report.sh` regenerates the committed report.

Several seeds: Table I pools the counts over the seeds (the Wilson interval is that of the
pooled counts) and gives the mean and the sample standard deviation of the per-seed rates
beside them; Table II gives the mean count (and its spread). A plot of every seed's rate is
added when any cell has more than one seed.

Tested grasps (Figs. 9-11). Per scene, one run is chosen: the lowest seed, and the grouped cue
combination whose outcome rows hold the most distinct codes (ties: the order gr, gr+pl,
gr+col, gr+pl+col). From its rows: the first R_g grasp that is also held (else the first R_g)
and the first grasp of every failure code present, in code order. Each outcome row carries
its grasp's pose (x, y, z, roll, pitch, yaw, delta and the frame nx..az, written exactly by
`pipeline.outcome_rows`), so the grasp is rebuilt from its row alone
(`execute.grasps_of_rows`) and replayed in MuJoCo C from the scene as built
(`execute.replay` through `mjxgrasp.figures`, 0.2-0.5 s a grasp at 320 x 240); the caption
gives the replayed code and, where it differs, the recorded one (an MJX run can differ from
the C replay on a few grasps in a hundred, see results/erg/agreement.csv). Rows without the
pose columns (outcomes.csv written before rows carried them) get no pictures and the page
says so (`experiments/erg_tables.py --from-full` rewrites them from the full-run archives).

The runs of one (scene, cues) in outcomes.csv are told apart by an optional `seed` column, or
else by splitting the rows in table1.csv's order of seeds and its hypothesis counts; where the
counts do not add up (an interrupted run appended twice) that scene gets no pictures and the
page says why.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import html
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from mjxgrasp.erg.pipeline import ALL_CUES, TABLE1_CUES, wilson
from mjxgrasp.results import atomic_output
from mjxgrasp.types import CODE_NAMES, EGA_NAMES

REQUIRED_FILES = ("table1.csv", "table2.csv", "outcomes.csv")
TABLE1_COLUMNS = (
    "scene", "seed", "cues", "backend", "pairs", "hypotheses", "executed", "success_rg",
    "success_held", "lifted", "pairs_success_rg", "pairs_success_held", "rate_rg", "rate_rg_lo",
    "rate_rg_hi", "rate_held", "rate_held_lo", "rate_held_hi", "rate_pairs_rg",
    "rate_pairs_rg_lo", "rate_pairs_rg_hi", "rate_pairs_held", "rate_pairs_held_lo",
    "rate_pairs_held_hi", "best_ega", "best_ega_pairs_rg", "paper_success", "paper_tested",
    "paper_rate", *(f"n_{c}" for c in CODE_NAMES.values()))
TABLE2_COLUMNS = ("scene", "seed", "n_primitives", "cues", "pairs", "hypotheses",
                  "paper_hypotheses")
OUTCOME_COLUMNS = ("scene", "cues", "pair_i", "pair_j", "ega", "code", "held", "lifted",
                   "opening", "object")
_TEXT = {"scene", "cues", "backend", "best_ega", "ega", "code"}
_FAILURES = tuple(c for c in CODE_NAMES.values() if c != "R_g")
FIGURE_DIR = "report"  # figures go to d/report/, linked relatively from d/report.html
IMAGE_SIZE = (320, 240)  # px, each view of a tested grasp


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
        raise FileNotFoundError(f"{path}: no such file")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in required if c not in header]
        if missing:
            raise ValueError(f"{path} lacks columns {missing} (written by an older "
                             "experiments/erg_tables.py? rerun it)")
        return [{k: _value(k, v if v is not None else "") for k, v in r.items()}
                for r in reader]


def check_dir(d: str | os.PathLike) -> Path:
    """`d` must be a folder holding the three tables; raises naming every missing file."""
    d = Path(d)
    if not d.is_dir():
        raise FileNotFoundError(f"results folder {str(d)!r}: no such directory")
    missing = [name for name in REQUIRED_FILES if not (d / name).is_file()]
    if missing:
        raise FileNotFoundError(f"{d}: missing {', '.join(missing)} (run "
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
        raise ValueError(f"{d / 'table1.csv'} has no rows"
                         + (f" of backend {backend!r}" if backend else ""))
    runs: dict = {}
    for r in t1:
        runs.setdefault((r["scene"], r["seed"], r["cues"]), []).append(str(r["backend"]))
    twice = {k: v for k, v in runs.items() if len(v) > 1}
    if twice:
        (scene, seed, cues), b = next(iter(twice.items()))
        hint = "pass --backend" if len(set(b)) > 1 else "a run appended twice?"
        raise ValueError(f"{d / 'table1.csv'} has ({scene}, seed {seed}, {cues}) {len(b)} "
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


def _order(values: Iterable[str], reference: Sequence[str] = ()) -> list[str]:
    """Distinct values: those in `reference` in its order, then the others as first seen."""
    seen = list(dict.fromkeys(values))
    return [v for v in reference if v in seen] + [v for v in seen if v not in reference]


def _num(x) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan


def _spread(values: Sequence[float]) -> tuple[float, float]:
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
    scenes = _order(r["scene"] for r in rows)
    for scene in scenes:
        for cues in _order((r["cues"] for r in rows if r["scene"] == scene), ALL_CUES):
            sub = [r for r in rows if r["scene"] == scene and r["cues"] == cues]
            s = {"scene": scene, "cues": cues, "seeds": [r["seed"] for r in sub],
                 "backends": sorted({str(r["backend"]) for r in sub})}
            for k in ("pairs", "hypotheses", "executed", "pairs_success_rg", "pairs_success_held",
                      "success_rg", "success_held", "lifted",
                      *(f"n_{c}" for c in CODE_NAMES.values())):
                s[k] = int(np.nansum([_num(r[k]) for r in sub]))
            for unit, k, n in (("pairs_rg", "pairs_success_rg", "pairs"),
                               ("pairs_held", "pairs_success_held", "pairs"),
                               ("rg", "success_rg", "executed"),
                               ("held", "success_held", "executed")):
                s[f"rate_{unit}"] = s[k] / s[n] if s[n] else math.nan
                s[f"rate_{unit}_lo"], s[f"rate_{unit}_hi"] = wilson(s[k], s[n])
                s[f"rate_{unit}_mean"], s[f"rate_{unit}_sd"] = _spread(
                    [_num(r[f"rate_{unit}"]) for r in sub])
            s["best_ega"] = sub[0]["best_ega"]
            s["best_ega_pairs_rg"] = sub[0]["best_ega_pairs_rg"]
            for k in ("paper_success", "paper_tested", "paper_rate"):
                s[k] = _num(sub[0][k])
            out.append(s)
    return out


def table2_summary(rows: Sequence[dict]) -> list[dict]:
    """One row per (scene, cues) of table2.csv rows: seeds, n_primitives and hypotheses and
    pairs as (mean, sd) over seeds, the paper's hypotheses (nan if none)."""
    out = []
    for scene in _order(r["scene"] for r in rows):
        for cues in _order((r["cues"] for r in rows if r["scene"] == scene), ALL_CUES):
            sub = [r for r in rows if r["scene"] == scene and r["cues"] == cues]
            s = {"scene": scene, "cues": cues, "seeds": [r["seed"] for r in sub],
                 "paper_hypotheses": _num(sub[0]["paper_hypotheses"])}
            for k in ("n_primitives", "pairs", "hypotheses"):
                s[k], s[f"{k}_sd"] = _spread([_num(r[k]) for r in sub])
            out.append(s)
    return out


def ega_summary(outcomes: Sequence[dict]) -> list[dict]:
    """Per (scene, cues, EGA) over outcomes.csv rows (all seeds): executed, R_g and held
    counts, the R_g rate and its Wilson interval."""
    acc: dict = {}
    for r in outcomes:
        if r["code"] == "not_run":
            continue
        a = acc.setdefault((r["scene"], r["cues"], r["ega"]), [0, 0, 0])
        a[0] += 1
        a[1] += r["code"] == "R_g"
        a[2] += bool(r["held"])
    out = []
    scenes = _order(r["scene"] for r in outcomes)
    cues_all = _order((r["cues"] for r in outcomes), ALL_CUES)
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


def choose_examples(codes: Sequence[str], held: Sequence[bool]) -> list[int]:
    """Positions within one run's rows to picture: the first held R_g (else the first R_g),
    then the first of each failure code present, in code order."""
    codes = list(codes)
    picks = []
    rg = [k for k, c in enumerate(codes) if c == "R_g"]
    if rg:
        held_rg = [k for k in rg if held[k]]
        picks.append((held_rg or rg)[0])
    for c in _FAILURES:
        if c in codes:
            picks.append(codes.index(c))
    return picks


def choose_run(scene: str, blocks: dict, outcomes: Sequence[dict]) -> tuple | None:
    """(seed, cues) of the run pictured for `scene` (module docstring), or None."""
    keys = [k for k in blocks if k[0] == scene and k[2] in TABLE1_CUES and blocks[k]]
    if not keys:
        return None
    seed = min(k[1] for k in keys)

    def variety(cues):
        return len({outcomes[i]["code"] for i in blocks[(scene, seed, cues)]} - {"not_run"})

    cues = sorted((k[2] for k in keys if k[1] == seed),
                  key=lambda c: (-variety(c), TABLE1_CUES.index(c)))
    return seed, cues[0]


# -- figures ---------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    plt = _plt()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    return path


def _yerr(rates, lo, hi) -> np.ndarray:
    r, lo, hi = (np.asarray(v, float) for v in (rates, lo, hi))
    return np.nan_to_num(np.stack([r - lo, hi - r]), nan=0.0)


def plot_rates(summary: Sequence[dict], path: Path) -> Path:
    """Bars of R_g success per cue combination and scene, per pair (the paper's unit, its rate
    marked) and per hypothesis, with Wilson 95 % error bars (pooled over seeds)."""
    plt = _plt()
    scenes = _order(s["scene"] for s in summary)
    cues = _order((s["cues"] for s in summary), ALL_CUES)
    fig, axes = plt.subplots(1, 2, figsize=(max(8.0, 1.1 * len(scenes) * len(cues) / 2), 3.8),
                             squeeze=False, layout="constrained")
    width = 0.8 / len(cues)
    cmap = plt.get_cmap("tab10")
    for ax, unit, title in ((axes[0, 0], "pairs_rg", ("per pair (a pair succeeds if one of its "
                             "grasps does)")), (axes[0, 1], "rg", "per hypothesis")):
        for j, c in enumerate(cues):
            rows = [next((s for s in summary if s["scene"] == sc and s["cues"] == c), None)
                    for sc in scenes]
            x = np.arange(len(scenes)) + (j - (len(cues) - 1) / 2) * width
            r = [s[f"rate_{unit}"] if s else math.nan for s in rows]
            lo = [s[f"rate_{unit}_lo"] if s else math.nan for s in rows]
            hi = [s[f"rate_{unit}_hi"] if s else math.nan for s in rows]
            ax.bar(x, np.nan_to_num(r), width, yerr=_yerr(r, lo, hi), capsize=2,
                   color=cmap(j % 10), label=c, error_kw={"lw": 0.8})
            if unit == "pairs_rg":
                paper = [s["paper_rate"] if s else math.nan for s in rows]
                ax.plot(x, paper, "kD", ms=4, label="paper" if j == len(cues) - 1 else None)
        ax.set_xticks(np.arange(len(scenes)), scenes, fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("R_g success rate")
        ax.set_title(title, fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda k: labels[k] == "paper")
    fig.legend([handles[k] for k in order], [labels[k] for k in order], fontsize=7,
               loc="outside right upper")
    return _save(fig, path)


def plot_counts(summary2: Sequence[dict], path: Path) -> Path:
    """Generated hypotheses per cue combination (log scale), ours (mean over seeds) against
    the paper's Table II, one panel per scene."""
    plt = _plt()
    scenes = _order(s["scene"] for s in summary2)
    fig, axes = plt.subplots(1, len(scenes), figsize=(3.4 * len(scenes) + 1, 3.4),
                             squeeze=False, layout="constrained")
    for ax, scene in zip(axes[0], scenes):
        rows = [s for s in summary2 if s["scene"] == scene]
        x = np.arange(len(rows))
        ours = np.array([s["hypotheses"] for s in rows], float)
        paper = np.array([s["paper_hypotheses"] for s in rows], float)
        ax.bar(x - 0.2, np.where(ours > 0, ours, np.nan), 0.4, label="ours", color="tab:blue")
        ax.bar(x + 0.2, np.where(paper > 0, paper, np.nan), 0.4, label="paper",
               color="tab:gray")
        ax.set_yscale("log")
        ax.set_xticks(x, [s["cues"] for s in rows], rotation=60, fontsize=7)
        ax.set_title(scene, fontsize=9)
    axes[0, 0].set_ylabel("hypotheses")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), fontsize=7, loc="outside right upper")
    return _save(fig, path)


def plot_ega(ega: Sequence[dict], path: Path) -> Path:
    """R_g success per EGA type (per hypothesis, Wilson error bars), one panel per cue
    combination, bars per scene; hatched: held."""
    plt = _plt()
    cues = _order((e["cues"] for e in ega), ALL_CUES)
    scenes = _order(e["scene"] for e in ega)
    names = list(EGA_NAMES.values())
    fig, axes = plt.subplots(1, max(1, len(cues)), figsize=(3.6 * max(1, len(cues)) + 1, 3.4),
                             squeeze=False, layout="constrained")
    width = 0.8 / max(1, len(scenes))
    for ax, c in zip(axes[0], cues):
        for j, scene in enumerate(scenes):
            rows = [next((e for e in ega if e["scene"] == scene and e["cues"] == c
                          and e["ega"] == n), None) for n in names]
            x = np.arange(len(names)) + (j - (len(scenes) - 1) / 2) * width
            r = [e["rate_rg"] if e else math.nan for e in rows]
            ax.bar(x, np.nan_to_num(r), width, label=scene, capsize=2, error_kw={"lw": 0.8},
                   color=f"C{j % 10}",
                   yerr=_yerr(r, [e["rate_rg_lo"] if e else math.nan for e in rows],
                              [e["rate_rg_hi"] if e else math.nan for e in rows]))
            ax.bar(x, [e["success_held"] / e["executed"] if e else 0.0 for e in rows], width,
                   fill=False, hatch="///", edgecolor="0.2", lw=0,
                   label="held" if j == len(scenes) - 1 else None)
        ax.set_xticks(np.arange(len(names)), names, fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{c}: R_g per hypothesis", fontsize=9)
    axes[0, 0].set_ylabel("success rate")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), fontsize=7, loc="outside right upper")
    return _save(fig, path)


def plot_seeds(table1: Sequence[dict], summary: Sequence[dict], path: Path) -> Path:
    """Per-pair R_g of every seed (dots) and mean +- sd over seeds, per cue combination, one
    panel per scene."""
    plt = _plt()
    scenes = _order(s["scene"] for s in summary)
    fig, axes = plt.subplots(1, len(scenes), figsize=(3.4 * len(scenes), 3.2), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        rows = [s for s in summary if s["scene"] == scene]
        for k, s in enumerate(rows):
            v = [_num(r["rate_pairs_rg"]) for r in table1
                 if r["scene"] == scene and r["cues"] == s["cues"]]
            ax.plot(np.full(len(v), k) + np.linspace(-0.15, 0.15, len(v)), v, ".",
                    color="tab:blue", ms=5)
            ax.errorbar(k + 0.3, s["rate_pairs_rg_mean"], yerr=np.nan_to_num(
                s["rate_pairs_rg_sd"]), fmt="o", color="k", ms=3, capsize=2)
            ax.plot(k, s["paper_rate"], "rD", ms=4)
        ax.set_xticks(np.arange(len(rows)), [s["cues"] for s in rows], rotation=60, fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{scene}: per-pair R_g by seed", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def save_grasp_image(images, path: Path, gap: int = 4) -> Path:
    """before | after side by side, `gap` white pixels apart, as PNG."""
    import matplotlib.image as mpimg

    h = images.before.shape[0]
    sep = np.full((h, gap, 3), 255, np.uint8)
    with atomic_output(path) as tmp:
        mpimg.imsave(tmp, np.concatenate([images.before, sep, images.after], axis=1),
                     format="png")
    return path


# -- HTML ------------------------------------------------------------------------------------


def _e(x) -> str:
    return html.escape(str(x))


def _pct(r, lo=math.nan, hi=math.nan) -> str:
    if not math.isfinite(_num(r)):
        return "&mdash;"
    s = f"{100 * r:.0f}%"
    if math.isfinite(_num(lo)) and math.isfinite(_num(hi)):
        s += f" <small>[{100 * lo:.0f}, {100 * hi:.0f}]</small>"
    return s


def _rate_cell(s: dict, unit: str, k: str, n: str) -> str:
    if not s[n]:
        return "&mdash;"
    rate = _pct(s[f"rate_{unit}"], s[f"rate_{unit}_lo"], s[f"rate_{unit}_hi"])
    return f"{s[k]}/{s[n]} = {rate}"


def _spread_cell(mean: float, sd: float, pct: bool = True) -> str:
    if not math.isfinite(mean):
        return "&mdash;"
    f = (lambda v: f"{100 * v:.0f}%") if pct else (lambda v: f"{v:,.0f}")
    return f(mean) + (f" &plusmn; {f(sd)}" if math.isfinite(sd) else "")


def _table(cols: Sequence[str], rows: Iterable[Sequence[str]], table_id: str,
           caption: str = "") -> str:
    head = "".join(f"<th>{c}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>\n" for r in rows)
    cap = f"<caption>{caption}</caption>" if caption else ""
    return (f'<table id="{table_id}">{cap}<thead><tr>{head}</tr></thead>\n'
            f"<tbody>\n{body}</tbody></table>\n")


def _img(rel: str, alt: str, caption: str = "", cls: str = "plot") -> str:
    cap = f"<figcaption>{caption}</figcaption>" if caption else ""
    return (f'<figure class="{cls}"><img src="{_e(rel)}" alt="{_e(alt)}">{cap}</figure>\n')


def _table1_html(summary: Sequence[dict], several: bool) -> str:
    cols = ["scene", "cues", "seeds", "paper: success/tested", "ours per pair R_g",
            "per pair held", "per hypothesis R_g", "per hypothesis held", "best EGA (pairs R_g)"]
    if several:
        cols.append("per pair R_g over seeds (mean &plusmn; sd)")
    rows = []
    for s in summary:
        paper = (f"{int(s['paper_success'])}/{int(s['paper_tested'])} = "
                 f"{_pct(s['paper_rate'])}" if math.isfinite(s["paper_tested"]) else "&mdash;")
        row = [_e(s["scene"]), _e(s["cues"]), str(len(s["seeds"])), paper,
               _rate_cell(s, "pairs_rg", "pairs_success_rg", "pairs"),
               _rate_cell(s, "pairs_held", "pairs_success_held", "pairs"),
               _rate_cell(s, "rg", "success_rg", "executed"),
               _rate_cell(s, "held", "success_held", "executed"),
               f"{_e(s['best_ega'])} ({_e(s['best_ega_pairs_rg'])})"]
        if several:
            row.append(_spread_cell(s["rate_pairs_rg_mean"], s["rate_pairs_rg_sd"]))
        rows.append(row)
    return _table(cols, rows, "table1", "Table I: R_g success, ours against the paper's "
                  "(k/n = rate [Wilson 95 % interval], counts pooled over seeds)")


def _codes_html(summary: Sequence[dict]) -> str:
    names = list(CODE_NAMES.values())
    rows = []
    for s in summary:
        fails = s["executed"] - s["n_R_g"]
        share = f"{100 * s['n_R_fe'] / fails:.0f}%" if fails else "&mdash;"
        rows.append([_e(s["scene"]), _e(s["cues"]), str(s["executed"]),
                     *(str(s[f"n_{c}"]) for c in names), share, str(s["lifted"])])
    return _table(["scene", "cues", "executed", *names, "R_fe share of failures", "lifted"],
                  rows, "codes", "Reinforcement codes of the executed hypotheses (pooled over "
                  "seeds); lifted: an object ended in the gripper, whatever the code")


def _table2_html(summary2: Sequence[dict]) -> str:
    cues = _order((s["cues"] for s in summary2), ALL_CUES)
    scenes = _order(s["scene"] for s in summary2)
    rows = []
    for scene in scenes:
        cells = [_e(scene)]
        sub = [s for s in summary2 if s["scene"] == scene]
        cells.append(_spread_cell(sub[0]["n_primitives"], sub[0]["n_primitives_sd"], False))
        for c in cues:
            s = next((s for s in sub if s["cues"] == c), None)
            if s is None:
                cells.append("&mdash;")
                continue
            paper = s["paper_hypotheses"]
            ratio = (f" <small>(&times;{s['hypotheses'] / paper:.2g})</small>"
                     if math.isfinite(paper) and paper > 0 else "")
            ref = f"{paper:,.0f}" if math.isfinite(paper) else "&mdash;"
            cells.append(f"{_spread_cell(s['hypotheses'], s['hypotheses_sd'], False)}<br>"
                         f"<small>paper {ref}</small>{ratio}")
        rows.append(cells)
    return _table(["scene", "primitives", *cues], rows, "table2",
                  "Table II: generated hypotheses, ours (mean &plusmn; sd over seeds) above "
                  "the paper's; &times;: ours / paper")


def _ega_html(ega: Sequence[dict]) -> str:
    names = list(EGA_NAMES.values())
    keys = list(dict.fromkeys((e["scene"], e["cues"]) for e in ega))
    rows = []
    for scene, c in keys:
        cells = [_e(scene), _e(c)]
        for n in names:
            e = next((e for e in ega if (e["scene"], e["cues"], e["ega"]) == (scene, c, n)), None)
            cells.append("&mdash;" if e is None else
                         f"{e['success_rg']}/{e['executed']} = {_pct(e['rate_rg'])}")
        rows.append(cells)
    return _table(["scene", "cues", *names], rows, "ega",
                  "R_g success per EGA type, per hypothesis (outcomes.csv, all seeds)")


def _generic_html(rows: Sequence[dict], table_id: str, caption: str) -> str:
    cols = list(rows[0]) if rows else []

    def cell(v):
        if isinstance(v, float):
            return "" if math.isnan(v) else f"{v:.4g}"
        return _e(v)

    return _table([_e(c) for c in cols], ([cell(r[c]) for c in cols] for r in rows),
                  table_id, caption)


_CSS = """
body{font-family:sans-serif;margin:1.5em auto;max-width:1200px;color:#222;line-height:1.35}
table{border-collapse:collapse;margin:0.6em 0 1.2em;font-size:0.85em}
th,td{border:1px solid #bbb;padding:2px 6px;text-align:right;vertical-align:top}
th{background:#eee}td:first-child,td:nth-child(2){text-align:left}
caption{caption-side:top;text-align:left;font-weight:bold;padding:3px 0}
figure{display:inline-block;margin:0.4em;vertical-align:top}
figure.plot img{max-width:100%}figure.grasp{width:330px}figure.grasp img{width:100%}
figcaption{font-size:0.8em;max-width:100%}small{color:#555}.note{color:#844}
"""


@dataclasses.dataclass(frozen=True)
class GraspFigure:
    """One pictured grasp: relative image path, its caption, the scene."""

    scene: str
    rel: str
    caption: str


def grasp_figures(res: Results, size=IMAGE_SIZE,
                  log: Callable[[str], None] = lambda s: None,
                  fig_dir: Path | None = None) -> tuple[list, list]:
    """Render the tested grasps of every scene (module docstring) into `fig_dir` (default
    `d/report`), linked as `<fig_dir's name>/grasp_....png` from a page beside it.

    Returns:
      figures: [GraspFigure], scene by scene.
      notes: [str], one per scene pictured or not (where from, how long, or why not).
    """
    from mjxgrasp.execute import grasps_of_rows
    from mjxgrasp.figures import grasp_images, open_renderer
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.scenes import find_scene

    fig_dir = Path(fig_dir) if fig_dir is not None else res.root / FIGURE_DIR
    blocks, unresolved = outcome_blocks(res.outcomes, res.table1)
    backend = {(r["scene"], r["seed"], r["cues"]): r["backend"] for r in res.table1}
    figs, notes = [], []
    for scene in _order(r["scene"] for r in res.table1):
        if scene in unresolved:
            notes.append(f"{scene}: no pictures: {unresolved[scene]}")
            continue
        run = choose_run(scene, blocks, res.outcomes)
        if run is None:
            notes.append(f"{scene}: no pictures: no outcome rows of a grouped cue combination")
            continue
        seed, cues = run
        try:  # a scene file's runs are named by its stem: find the file
            find_scene(scene, [res.root])
        except ValueError as e:
            notes.append(f"{scene}: no pictures: {e}")
            continue
        rows = [res.outcomes[i] for i in blocks[(scene, seed, cues)]]
        picks = choose_examples([r["code"] for r in rows], [bool(r["held"]) for r in rows])
        try:  # the rows carry their grasps
            g = grasps_of_rows([rows[k] for k in picks])
        except ValueError as e:
            notes.append(f"{scene}: no pictures: outcomes.csv {e}")
            continue
        sim = build_model(find_scene(scene, [res.root]), seed=int(seed))
        t1 = time.perf_counter()
        with open_renderer(sim, size) as renderer:
            shots = [grasp_images(sim, g, i, renderer=renderer) for i in range(g.m)]
        for k, shot in zip(picks, shots):
            r = rows[k]
            code = CODE_NAMES[int(shot.outcome.code[0])]
            rel = f"{fig_dir.name}/grasp_{scene}_s{seed}_{cues.replace('+', '-')}_{k}.png"
            save_grasp_image(shot, fig_dir.parent / rel)
            obj = int(shot.outcome.object_index[0])
            cap = (f"<b>{_e(r['ega'])} {_e(code)}</b>, {_e(cues)} hypothesis {k}, pair "
                   f"({r['pair_i']}, {r['pair_j']}); held {bool(shot.outcome.held[0])}, "
                   f"opening {100 * float(shot.outcome.opening[0]):.1f} cm"
                   + (f", lifted {_e(sim.object_names[obj])}" if obj >= 0 else ""))
            if code != r["code"]:
                cap += (f' <span class="note">(recorded: {_e(r["code"])}, '
                        f'{_e(backend.get((scene, seed, cues), "?"))})</span>')
            figs.append(GraspFigure(scene=scene, rel=rel, caption=cap))
        t_img = time.perf_counter() - t1
        notes.append(f"{scene}: seed {seed}, {cues}: {len(picks)} grasps from their outcome "
                     f"rows, replayed and rendered in {t_img:.1f} s")
        log(f"report: {scene} seed {seed} {cues}: {len(picks)} grasp images "
            f"({t_img:.1f} s replay and rendering)")
    return figs, notes


def figure_dir(out: str | os.PathLike) -> Path:
    """The figures' folder of page `out`: `<folder>/<name>/` beside `<folder>/<name>.html`."""
    out = Path(out)
    return out.parent / out.stem


def _git(cwd: Path, *args: str) -> str | None:
    """`git args` in `cwd` (stdout, stripped), None where git or the repository is missing."""
    import subprocess

    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def tracked_files(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Those of `paths` (existing files) that git tracks, in the repository they lie in."""
    out = []
    for p in map(Path, paths):
        if p.is_file() and _git(p.resolve().parent, "ls-files", "--error-unmatch", "--",
                                p.name) is not None:
            out.append(p)
    return out


def provenance(res: Results) -> tuple[str, str]:
    """(where the results come from, which code drew the page): plain text (module
    docstring)."""
    runs = (res.meta or {}).get("runs") or []
    if runs:
        run, git = runs[-1], runs[-1].get("git") or {}
        commit = str(git.get("commit") or "unknown")[:10]
        dirty = {True: " with uncommitted changes", None: " (dirty state unknown)"}.get(
            git.get("dirty"), "")
        made = (f"Computed by {' '.join(map(str, run.get('argv') or ['?']))} at commit "
                f"{commit}{dirty}, {run.get('time_utc', '?')} (table1.meta.json, last of "
                f"{len(runs)} run(s)).")
    else:
        made = "No table1.meta.json: which commit computed them is unknown."
    names = list(REQUIRED_FILES)
    root = res.root.resolve()
    if _git(root, "ls-files", "--error-unmatch", "--", *names) is None:
        held = "The tables are not (all) in a git repository."
    elif _git(root, "status", "--porcelain", "--untracked-files=no", "--", *names):
        held = "The tables have uncommitted changes."
    else:
        c = _git(root, "log", "-1", "--format=%h %cs", "--", *names) or "? ?"
        held = f"The tables as committed in {c.split()[0]} ({c.split()[-1]})."
    code = Path(__file__).resolve().parent
    head = _git(code, "rev-parse", "--short=10", "HEAD")
    if head is None:
        drawn = f"code commit {os.environ.get('GIT_COMMIT', 'unknown')} (no git repository)"
    else:
        changed = _git(code, "status", "--porcelain", "--untracked-files=no", "--", ".")
        drawn = f"code at commit {head}" + (" with uncommitted changes in mjxgrasp/"
                                            if changed else "")
    return f"{made} {held}", drawn


def write_report(d: str | os.PathLike, *, out: str | os.PathLike | None = None,
                 size: tuple[int, int] = IMAGE_SIZE, images: bool = True,
                 backend: str | None = None, log: Callable[[str], None] = lambda s: None
                 ) -> Path:
    """Write the page `out` (default `d/report.html`) and its figures in `figure_dir(out)`
    (module docstring).

    Args:
      d: a results folder of `experiments/erg_tables.py`.
      out: the page's path (`.html`).
      size: (width, height) of each view of a pictured grasp [px].
      images: False: no grasp pictures (tables and plots only, a few seconds).
      backend: only the table1.csv rows of this backend (a registered engine's name).
      log: status lines (the command passes `say`).

    Returns:
      the path of report.html.

    Raises:
      FileNotFoundError: `d` or one of its three tables missing (all missing ones named).
      ValueError: a table lacks columns (named).
    """
    res = load_results(d, backend)
    out = Path(out) if out is not None else res.root / "report.html"
    fig_dir = figure_dir(out)
    t1 = table1_summary(res.table1)
    t2 = table2_summary(res.table2)
    ega = ega_summary(res.outcomes)
    several = any(len(s["seeds"]) > 1 for s in t1)

    parts = []
    rel = lambda name: f"{fig_dir.name}/{name}"
    plot_rates(t1, fig_dir / "rates.png")
    plot_counts(t2, fig_dir / "counts.png")
    if ega:
        plot_ega(ega, fig_dir / "ega.png")
    if several:
        plot_seeds(res.table1, t1, fig_dir / "seeds.png")
    if res.sweep_png is not None:
        with atomic_output(fig_dir / "threshold_sweep.png") as tmp:
            shutil.copyfile(res.sweep_png, tmp)

    seeds = sorted({r["seed"] for r in res.table1})
    backends = sorted({str(r["backend"]) for r in res.table1})
    origin, drawn = provenance(res)
    parts.append(
        f"<h1>Early reactive grasping: reproduction report</h1>\n<p>Results of "
        f"<code>{_e(res.root)}</code>: {len(_order(r['scene'] for r in res.table1))} scene(s), "
        f"seed(s) {_e(', '.join(map(str, seeds)))}, backend {_e(', '.join(backends))}. "
        f"{_e(origin)} Drawn by mjxgrasp report, {_e(drawn)}. "
        f"Paper: Kraft et al., <i>Early Reactive Grasping with Second Order 3D Feature "
        f"Relations</i>, sec. VI, Tables I and II, Figs. 9-11.</p>\n"
        "<p>R_g: the paper's success (no failure code fired); held: R_g and the object lifted "
        "and still in the gripper after the hold. Per pair: a primitive pair succeeds if one "
        "of its 8 grasps does (the paper's Table I counts pairs). Intervals: Wilson 95 %.</p>\n")
    parts.append("<h2>Table I: success</h2>\n" + _table1_html(t1, several))
    parts.append(_img(rel("rates.png"), "R_g success per cue combination",
                      "R_g success per cue combination and scene, Wilson 95 % error bars; "
                      "black diamonds: the paper's rate (per pair)"))
    parts.append("<h2>Failures</h2>\n" + _codes_html(t1))
    parts.append("<h2>Table II: hypotheses</h2>\n" + _table2_html(t2))
    parts.append(_img(rel("counts.png"), "hypotheses per cue combination",
                      "Generated hypotheses per cue combination (log scale), ours and the "
                      "paper's"))
    if ega:
        parts.append("<h2>Success per EGA type</h2>\n" + _ega_html(ega))
        parts.append(_img(rel("ega.png"), "success per EGA type",
                          "R_g success per EGA type and cue combination (bars, Wilson error "
                          "bars); hatched: held"))
    if several:
        detail = [[_e(r["scene"]), _e(r["cues"]), _e(r["seed"]),
                   f"{r['pairs_success_rg']}/{r['pairs']} = {_pct(_num(r['rate_pairs_rg']))}",
                   f"{r['success_rg']}/{r['executed']} = {_pct(_num(r['rate_rg']))}"]
                  for r in res.table1]
        parts.append("<h2>Spread across seeds</h2>\n" + _img(
            rel("seeds.png"), "per-pair success by seed",
            "Per-pair R_g of each seed (dots), mean &plusmn; sd (black), the paper (red)"))
        parts.append("<details><summary>every seed</summary>" + _table(
            ["scene", "cues", "seed", "per pair R_g", "per hypothesis R_g"], detail, "seeds")
            + "</details>\n")
    if res.sweep_png is not None or res.sweep:
        parts.append("<h2>Threshold sweep</h2>\n")
        if res.sweep_png is not None:
            parts.append(_img(rel("threshold_sweep.png"), "threshold sweep",
                              "experiments/threshold_sweep.py"))
        if res.sweep:
            parts.append("<details><summary>threshold_sweep.csv</summary>"
                         + _generic_html(res.sweep, "sweep", "threshold_sweep.csv")
                         + "</details>\n")

    parts.append("<h2>Tested grasps (cf. Figs. 9-11)</h2>\n")
    if images:
        figs, notes = grasp_figures(res, size, log, fig_dir=fig_dir)
        parts.append("<p>Per scene: a successful grasp and one grasp of each failure code "
                     "present, replayed in MuJoCo C; left: at the target pose, right: after "
                     "the hold (the red dot is the gripper centre).</p>\n")
        keep = {Path(f.rel).name for f in figs}
        for old in fig_dir.glob("grasp_*.png"):  # pictures of an earlier report
            if old.name not in keep:
                old.unlink()
        for scene in _order(f.scene for f in figs):
            parts.append(f"<h3>{_e(scene)}</h3>\n<div>" + "".join(
                _img(f.rel, f"{scene} grasp", f.caption, "grasp") for f in figs
                if f.scene == scene) + "</div>\n")
        parts.append("<ul>" + "".join(f"<li><small>{_e(n)}</small></li>" for n in notes)
                     + "</ul>\n")
    else:
        parts.append("<p>Not rendered (--no-images).</p>\n")
    stamp = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    parts.append(f"<hr><p><small>Written by <code>mjxgrasp report</code> at {stamp}: "
                 f"{_e(drawn)}. {_e(origin)}</small></p>\n")
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>mjxgrasp ERG report</title>"
            f"<style>{_CSS}</style></head>\n<body>\n" + "".join(parts) + "</body></html>\n")
    with atomic_output(out) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return out
