"""`mjxgrasp export`: grasp hypotheses (and their outcomes) as an ACRONYM/GraspGen-style
grasp dataset, `.npz` or HDF5 `.h5`.

Examples:
  mjxgrasp export --grasps H.csv --results R.csv --scene cup --out G.npz
  mjxgrasp export --grasps H.csv --results R.csv --scene cup --out G.h5   # HDF5 (h5py)
  mjxgrasp export --grasps H.csv --scene cup --out G.npz          # poses only, no labels

`--out G.h5` (or `.hdf5`) writes the same keys as HDF5 datasets (needs h5py, `pip install
mjxgrasp[hdf5]`); `mjxgrasp evaluate --grasps G.h5` reads either.

Writes `grasps/transforms` (M, 4, 4 world poses of the gripper base frame: z approach,
x closing, origin `gripper/depth` behind the grasp centre), `grasps/object_in_gripper`
(held), the reinforcement codes, widths, EGA types, scores and the scene's objects; the keys,
units and the frame mapping are in `mjxgrasp.report.grasp_dataset`;
`mjxgrasp.report.grasp_dataset.load_grasps_npz`
reads it back. R.csv is the output of `mjxgrasp evaluate` for the same H.csv (rows missing
from it, e.g. after --limit, are exported without a result: their number is said on stderr,
and `--require-all` refuses to export such partial results). A grasp CSV that records its
scene (`# scene=... seed=...`) is refused for another `--scene`/`--seed` unless `--any-scene`.
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

HELP = "export grasps with outcomes as an ACRONYM/GraspGen-style grasp dataset (.npz or .h5)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_scene_arguments

    parser.add_argument("--grasps", required=True, metavar="H.csv", help="grasp CSV (mjxgrasp.io)")
    parser.add_argument("--results", metavar="R.csv", default=None,
                        help="result CSV of `mjxgrasp evaluate` for these grasps")
    add_scene_arguments(parser, required=True)
    parser.add_argument("--out", required=True, metavar="G.npz|G.h5",
                        help="the dataset: .npz, or .h5/.hdf5 (HDF5, needs h5py)")
    parser.add_argument("--require-all", action="store_true",
                        help="refuse (exit 2, nothing written) unless R.csv has a result for "
                             "every valid grasp")
    parser.add_argument("--any-scene", action="store_true",
                        help="export grasps made for another scene or seed than --scene/--seed")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import input_file, output_file, say

    input_file("--grasps", args.grasps)
    if args.results is not None:
        input_file("--results", args.results)
    from mjxgrasp.report.grasp_dataset import DATASET_SUFFIXES, _h5py, dataset_kind

    output_file("--out", args.out, DATASET_SUFFIXES)
    if dataset_kind(args.out) == "h5":
        _h5py(f"--out {args.out}")  # h5py there? (before any work)
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.commands.evaluate import warn_other_scene
    from mjxgrasp.report import grasp_dataset as export
    from mjxgrasp.sim.model import build_model

    if args.require_all and args.results is None:
        raise InputError("--require-all needs --results R.csv")
    g = io.load_grasps_csv(args.grasps)
    made_for = io.read_scene(args.grasps)
    io.check_scene(args.grasps, made_for, args.scene, args.seed, args.any_scene)
    sim = build_model(args.scene, seed=args.seed)  # InputError on an unknown scene
    if made_for is None:
        warn_other_scene(sim, g, args.grasps, args.scene)
    o = None
    if args.results is not None:
        o = export.read_results_csv(args.results, g, sim.object_names)
        missing = np.asarray(g.valid, bool) & ~np.asarray(o.executed, bool)
        if missing.any():
            what = (f"{int(missing.sum())} of {int(np.sum(g.valid))} valid grasps in "
                    f"{args.grasps} have no result in {args.results}")
            if args.require_all:
                raise InputError(f"--require-all: {what} (run `mjxgrasp evaluate` on all rows)")
            say(f"note: {what}; they are exported without one (code -1, score nan)")
    export.export_grasps(args.out, g, sim, o, seed=args.seed)
    n_ex = 0 if o is None else int(np.sum(o.executed))
    n_held = 0 if o is None else int(np.sum(o.held & o.executed))
    say(f"wrote {args.out}: {g.m} grasps, {n_ex} with a result, {n_held} held")
    return 0
