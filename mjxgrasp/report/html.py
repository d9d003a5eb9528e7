"""The first paper's results as one static HTML page: Tables I and II beside the paper's, plots,
and pictures of tested grasps like the paper's Figs. 9-11.

`write_report(d)` reads the tables of `experiments/erg_tables.py` in folder `d`
(`mjxgrasp.report.tables`) and writes `d/report.html` (or any `out` path
`<folder>/<name>.html`) with its figures in `<folder>/<name>/` (PNG, relative links; the page
has no script and no outside link, so the page and its folder can be copied or archived as
they are). On the page: where the results come from and which code drew it
(`mjxgrasp.report.provenance`), Table I with both units and the paper's cell, the failure
codes, Table II, the success per EGA type, the spread across seeds (a plot of every seed's
rate when any cell has more than one seed), the threshold sweep when the folder has it
(`mjxgrasp.report.plots`), and the tested grasps (`mjxgrasp.report.pictures`).
"""

from __future__ import annotations

import datetime
import html
import math
import os
import shutil
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from mjxgrasp.erg.cues import CUES
from mjxgrasp.report.pictures import IMAGE_SIZE, grasp_figures
from mjxgrasp.report.plots import plot_counts, plot_ega, plot_rates, plot_seeds
from mjxgrasp.report.provenance import provenance
from mjxgrasp.report.tables import (ega_summary, load_results, number, ordered, table1_summary,
                                    table2_summary)
from mjxgrasp.results import atomic_output
from mjxgrasp.types import CODE_NAMES, EGA_NAMES, EXECUTED_CODES


def _e(x) -> str:
    return html.escape(str(x))


def _pct(r, lo=math.nan, hi=math.nan) -> str:
    if not math.isfinite(number(r)):
        return "&mdash;"
    s = f"{100 * r:.0f}%"
    if math.isfinite(number(lo)) and math.isfinite(number(hi)):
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
    names = [CODE_NAMES[c] for c in EXECUTED_CODES]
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
    cues = ordered((s["cues"] for s in summary2), CUES)
    scenes = ordered(s["scene"] for s in summary2)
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



def figure_dir(out: str | os.PathLike) -> Path:
    """The figures' folder of page `out`: `<folder>/<name>/` beside `<folder>/<name>.html`."""
    out = Path(out)
    return out.parent / out.stem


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
        f"<code>{_e(res.root)}</code>: {len(ordered(r['scene'] for r in res.table1))} scene(s), "
        f"seed(s) {_e(', '.join(map(str, seeds)))}, backend {_e(', '.join(backends))}. "
        f"{_e(origin)} Drawn by mjxgrasp report, {_e(drawn)}. "
        f"Paper: Kraft et al., <i>Early Reactive Grasping with Second Order 3D Feature "
        f"Relations</i>, sec. VI, Tables I and II, Figs. 9-11.</p>\n"
        "<p>R_g: the paper's success (no failure code fired by the end of the dwell, before the "
        "lift: an R_g may still lose the object and end closed on nothing); held: R_g and the "
        "object lifted and still in the gripper after the hold. Per pair: a primitive pair succeeds if one "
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
                   f"{r['pairs_success_rg']}/{r['pairs']} = {_pct(number(r['rate_pairs_rg']))}",
                   f"{r['success_rg']}/{r['executed']} = {_pct(number(r['rate_rg']))}"]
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
        for scene in ordered(f.scene for f in figs):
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
