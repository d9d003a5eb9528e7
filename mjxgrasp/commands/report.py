"""`mjxgrasp report`: the first paper's results folder as one static HTML page.

Examples:
  mjxgrasp report results/erg                                   # tables, plots, grasp pictures
  mjxgrasp report /tmp/erg_cup --no-images                      # tables and plots only

Reads DIR/table1.csv, table2.csv and outcomes.csv (`experiments/erg_tables.py --out-dir DIR`;
threshold_sweep.png/.csv and table1.meta.json if present) and writes DIR/report.html with its
figures in DIR/report/ (see `mjxgrasp.report` for what is on the page and how the pictured
grasps are chosen). A pictured grasp is rebuilt from its outcome row, which carries its pose,
and replayed in MuJoCo C: no hypothesis is regenerated.
"""

from __future__ import annotations

import argparse

HELP = "HTML report of an ERG results folder: Tables I/II against the paper, plots, grasps"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", metavar="DIR", help="results folder (table1.csv, table2.csv, "
                        "outcomes.csv)")
    parser.add_argument("--size", default="320x240",
                        help="size of each view of a pictured grasp, WxH (default 320x240)")
    from mjxgrasp.sim import engines

    parser.add_argument("--backend", choices=engines.names(), default=None,
                        help="only the table1.csv rows of this backend (where both ran)")
    parser.add_argument("--no-images", action="store_true",
                        help="no grasp pictures (no physics, no rendering)")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import image_size, say

    size = image_size("--size", args.size)
    from mjxgrasp import report

    report.check_dir(args.dir)  # names every missing table before any work
    out = report.write_report(args.dir, size=size,
                              images=not args.no_images, backend=args.backend, log=say)
    say(f"wrote {out}")
    return 0
