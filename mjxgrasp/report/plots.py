"""The report's plots: bar charts of Tables I and II and of the EGA types, the seeds' spread.

Each function takes the summary rows of `mjxgrasp.report.tables` and writes one PNG (matplotlib
with the Agg backend, no display; written to a temporary name and renamed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mjxgrasp.erg.cues import CUES
from mjxgrasp.report.tables import number, ordered
from mjxgrasp.results import atomic_output
from mjxgrasp.types import EGA_NAMES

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
    scenes = ordered(s["scene"] for s in summary)
    cues = ordered((s["cues"] for s in summary), CUES)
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
    scenes = ordered(s["scene"] for s in summary2)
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
    cues = ordered((e["cues"] for e in ega), CUES)
    scenes = ordered(e["scene"] for e in ega)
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
    scenes = ordered(s["scene"] for s in summary)
    fig, axes = plt.subplots(1, len(scenes), figsize=(3.4 * len(scenes), 3.2), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        rows = [s for s in summary if s["scene"] == scene]
        for k, s in enumerate(rows):
            v = [number(r["rate_pairs_rg"]) for r in table1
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
