"""The relation thresholds examined: hypothesis counts AND success against each threshold.

The paper gives no thresholds (docs/readings.md sec. 2: a relation holds when its value is at least a
threshold, swept in ablations). Every hypothesis of a scene has been executed once by
`experiments/erg_tables.py --full`, whose archive (`results/erg/full/<scene>.s0.npz`) holds
the outcome of every pair's 8 grasps and the primitives. A grasp's pose does not depend on the
relation thresholds, so for every threshold value the cue filters are re-run on the primitives
and their hypotheses are looked up in the archive: counts and success per threshold without
any more physics.

Swept, one at a time with the others at their defaults: cop_min, coc_min, col_min (which acts
on the collinear neighbours of the grouping) and min_group_size. For each value and each of
the eight cue combinations: pairs, hypotheses, R_g and held per hypothesis and per pair, and the
share of pairs the relation keeps (pairs / pairs of the cue combination without it), with the
paper's share beside it (its Table II ratios, e.g. pl / none, the reference line of the plots).

Writes results/erg/threshold_sweep.csv (+ .meta.json) and results/erg/threshold_sweep.png.

    python experiments/threshold_sweep.py [--scenes cup] [--param cop_min --values 0.8 0.9]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
# each preset brackets the default (`config.GeometryConfig`; drawn as a grey line in the plot)
SWEEPS = {"cop_min": (0.2, 0.3, 0.38, 0.5, 0.7, 0.9, 0.99),
          "coc_min": (0.5, 0.7, 0.79, 0.85, 0.9, 0.95),
          "col_min": (0.8, 0.85, 0.875, 0.9, 0.95), "min_group_size": (2, 3, 4, 6, 8)}
# cue combination -> the one without the swept relation (share = pairs / pairs of the base)
BASE = {"pl": "none", "col": "none", "pl+col": "col", "gr+pl": "gr", "gr+col": "gr",
        "gr+pl+col": "gr+col"}
COLUMNS = ["scene", "param", "value", "cues", "pairs", "hypotheses", "share_of_base",
           "paper_share_of_base", "success_rg", "rate_rg", "held", "rate_held",
           "pairs_success_rg", "pair_rate_rg"]


def sweep_scene(full: dict, params, values, paper: dict) -> list[dict]:
    from mjxgrasp import config
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.erg.cues import CUES
    from mjxgrasp.pipelines.erg import none_rows
    from mjxgrasp.erg.relations import relations, to_numpy

    prims = full["primitives"]
    n = prims.n
    code, held = full["code"].astype(int), full["held"]
    if code.shape[0] != 8 * n * (n - 1) // 2:
        raise ValueError(f"{full['scene']}: archive has {code.shape[0]} grasps, expected 8 C(N, 2)")
    base = config.default_config()
    rel = to_numpy(relations(prims, base))  # thresholds do not enter the relation values
    out = []
    for param in params:
        for v in values.get(param) or SWEEPS[param]:
            cfg = base.replace(**{param: v})
            ctx = cue_filters.Context(prims, cfg, rel)
            sel = {c: ctx.select(cue_filters.parse_cues(c)) for c in CUES}
            for c in CUES:
                s = sel[c]
                r = none_rows(n, s.pair_i, s.pair_j)
                ok = code[r] == 0
                pair_ok = ok.reshape(-1, 8).any(axis=1) if s.pairs else np.zeros(0, bool)
                b = BASE.get(c)
                share = s.pairs / sel[b].pairs if b and sel[b].pairs else ""
                pref = paper.get((full["scene"], c), {}).get("hypotheses")
                pbase = paper.get((full["scene"], b), {}).get("hypotheses") if b else None
                out.append(dict(
                    scene=full["scene"], param=param, value=v, cues=c, pairs=s.pairs,
                    hypotheses=8 * s.pairs,
                    share_of_base=round(share, 4) if share != "" else "",
                    paper_share_of_base=round(pref / pbase, 4) if pref and pbase else "",
                    success_rg=int(ok.sum()), rate_rg=round(ok.mean(), 4) if r.size else "",
                    held=int(held[r].sum()), rate_held=round(held[r].mean(), 4) if r.size else "",
                    pairs_success_rg=int(pair_ok.sum()),
                    pair_rate_rg=round(pair_ok.mean(), 4) if s.pairs else ""))
    return out


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjxgrasp import config

    params = list(dict.fromkeys(r["param"] for r in rows))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    shown = {"cop_min": ("pl", "gr+pl"), "coc_min": ("col", "gr+col"),
             "col_min": ("gr", "gr+pl+col"), "min_group_size": ("gr", "gr+pl+col")}
    fig, axes = plt.subplots(2, len(params), figsize=(4.2 * len(params), 7), squeeze=False)
    for k, param in enumerate(params):
        for scene in scenes:
            for c, style in zip(shown[param], ("-", "--")):
                sub = [r for r in rows if r["param"] == param and r["scene"] == scene
                       and r["cues"] == c]
                x = [float(r["value"]) for r in sub]
                line, = axes[0, k].plot(x, [r["hypotheses"] for r in sub], style, marker="o",
                                        ms=3, label=f"{scene} {c}")
                axes[1, k].plot(x, [r["pair_rate_rg"] or np.nan for r in sub], style, marker="o",
                                ms=3, color=line.get_color())
                ref = [r["paper_share_of_base"] for r in sub if r["paper_share_of_base"] != ""]
                if ref and c in ("pl", "col") and sub and sub[0]["share_of_base"] != "":
                    # the paper's share of pairs kept, drawn at the count it would give here
                    base_n = sub[0]["hypotheses"] / sub[0]["share_of_base"]
                    axes[0, k].axhline(ref[0] * base_n, color=line.get_color(), lw=0.8, ls=":")
        default = getattr(config.default_config(), param)
        for ax in axes[:, k]:
            ax.axvline(default, color="0.6", lw=0.8, ls="--")
        axes[0, k].set_yscale("log")
        axes[0, k].set_title(f"{param}: hypotheses (dotted: the paper's share; "
                            f"grey: default {default})", fontsize=8)
        axes[1, k].set_title(f"{param}: per-pair R_g success", fontsize=9)
        axes[1, k].set_xlabel(param)
        axes[1, k].set_ylim(0, 1)
    axes[0, 0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["plate", "cup", "cup_knife", "box_cup_bottle"])
    ap.add_argument("--param", choices=sorted(SWEEPS), action="append",
                    help="threshold(s) to sweep (default: all)")
    ap.add_argument("--values", type=float, nargs="+", help="values (default: a preset per threshold)")
    ap.add_argument("--full-dir", default=str(ROOT / "results" / "erg" / "full"),
                    help="archives of `erg_tables.py --full` (<scene>.s0.npz)")
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "threshold_sweep.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp.pipelines.erg import load_full, paper_reference

    params = args.param or list(SWEEPS)
    values = {p: ([int(v) for v in args.values] if p == "min_group_size" else args.values)
              for p in params} if args.values else {}
    rows = []
    for scene in args.scenes:
        path = Path(args.full_dir) / f"{scene}.s0.npz"
        if not path.exists():
            raise SystemExit(f"{path}: run `python experiments/erg_tables.py --full --scenes "
                             f"{scene}` first")
        rows += sweep_scene(load_full(path), params, values, paper_reference())
        print(f"{scene}: {len(params)} thresholds swept", flush=True)
    out = write_csv(args.out, rows, COLUMNS)
    plot(rows, out.with_suffix(".png"))
    write_meta(out, {"scenes": args.scenes, "params": params,
                     "values": {p: list(values.get(p) or SWEEPS[p]) for p in params},
                     "full_dir": args.full_dir})
    print(f"wrote {out} and {out.with_suffix('.png')} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
