"""`mjxgrasp report`: the first paper's results folder as one static HTML page.

Examples:
  mjxgrasp report /tmp/erg_cup                                  # /tmp/erg_cup/report.html
  mjxgrasp report results/erg --out /tmp/erg.html               # figures in /tmp/erg/
  mjxgrasp report results/erg --force                           # the committed one
  mjxgrasp report /tmp/erg_cup --no-images                      # tables and plots only

Reads DIR/table1.csv, table2.csv and outcomes.csv (`experiments/erg_tables.py --out-dir DIR`;
threshold_sweep.png/.csv and table1.meta.json if present) and writes --out (default
DIR/report.html) with its figures in the folder of the same name beside it (DIR/report/; see
`mjxgrasp.report` for what is on the page, its provenance lines, and how the pictured grasps
are chosen). Files that git tracks are not overwritten unless --force is given
(`scripts/erg_report.sh` regenerates the committed results/erg/report.html); other files of an
earlier report (the page, its figures) are replaced, and a line says so before any work
(files in the figures' folder that the report does not write are left as they are). A pictured grasp
is rebuilt from its outcome row, which carries its pose, and replayed in MuJoCo C: no
hypothesis is regenerated.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from mjxgrasp.errors import InputError

HELP = "HTML report of an ERG results folder: Tables I/II against the paper, plots, grasps"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", metavar="DIR", help="results folder (table1.csv, table2.csv, "
                        "outcomes.csv)")
    parser.add_argument("--out", metavar="R.html", default=None,
                        help="the page (default DIR/report.html); its figures go to the folder "
                             "of the same name beside it")
    parser.add_argument("--force", action="store_true",
                        help="overwrite files that git tracks (the committed report)")
    parser.add_argument("--size", default="320x240",
                        help="size of each view of a pictured grasp, WxH (default 320x240)")
    from mjxgrasp.sim import engines

    parser.add_argument("--backend", choices=engines.names(), default=None,
                        help="only the table1.csv rows of this backend (where both ran)")
    parser.add_argument("--no-images", action="store_true",
                        help="no grasp pictures (no physics, no rendering)")


def _what(files, page, fig_dir) -> str:
    """What of an earlier report is there: the page, and how many files its figures' folder
    holds."""
    figs = [p for p in files if p != page]
    parts = [str(page)] if page in files else []
    if figs:
        parts.append(f"the figures in {fig_dir}{os.sep} ({len(figs)} file(s) there now; "
                     "those this report draws are overwritten)")
    return " and ".join(parts)


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import image_size, output_dir, output_file, say

    out = args.out if args.out is not None else os.path.join(args.dir, "report.html")
    output_file("--out", out, (".html",))
    from mjxgrasp.report.html import figure_dir, write_report
    from mjxgrasp.report.provenance import tracked_files
    from mjxgrasp.report.tables import check_dir

    fig_dir = figure_dir(out)
    output_dir("--out", str(fig_dir))  # its figures' folder
    size = image_size("--size", args.size)
    check_dir(args.dir)  # names every missing table before any work
    if not args.force:
        tracked = tracked_files([out, *(fig_dir.glob("*") if fig_dir.is_dir() else ())])
        if tracked:
            raise InputError(
                f"--out {out!r}: {len(tracked)} file(s) there are tracked by git "
                f"({', '.join(str(p) for p in tracked[:2])}{', ...' if len(tracked) > 2 else ''}): "
                "pass --force to overwrite them, or --out another page")
    earlier = [p for p in (Path(out), *(sorted(fig_dir.glob("*")) if fig_dir.is_dir() else ()))
               if p.is_file()]
    if earlier:
        say(f"note: replacing an earlier report: {_what(earlier, Path(out), fig_dir)}")
    out = write_report(args.dir, out=out, size=size, images=not args.no_images,
                       backend=args.backend, log=say)
    say(f"wrote {out}")
    return 0
