"""`mjxgrasp ivc`: the second paper on one stereo frame: ranked planes, their grasps, executed.

Examples:
  mjxgrasp ivc --scene canister --out results/ivc/canister
  mjxgrasp ivc --left L.png --right R.png --calib C.yaml --out out/ivc   # your own pair
  mjxgrasp ivc --scene magnifier_clutter --fixation 300 260 --out out/ivc  # you pick the object

The object to grasp is the attention's most salient region standing above the table plane
(`mjxgrasp.ivc.attention`), or the one at `--fixation X Y` (a left-image pixel). A scene's
images get sensor noise seeded by --seed and --run-seed (`mjxgrasp.pipelines.ivc`).

Writes under --out (a folder): `planes.csv` (rank, support, normal, centre, eigenvalues, inliers),
`grasps.csv` (the grasp CSV of `mjxgrasp.io`, one per plane, best first), `outcomes.csv` (for a
scene: each grasp executed in simulation, code / held / lifted) and `fig4.png`, a figure like the
paper's Fig. 4 (matched contours with the points more than 1 cm off the rendered depth marked
as false matches, the patch probabilities, the five best planes in red, green, blue, cyan,
magenta). For your own pair there is no simulator: no outcomes, and no false-match marks.
"""

from __future__ import annotations

import argparse

HELP = "the second paper: contours -> DTW stereo -> grasp points -> ranked planes -> grasps (executed for a scene)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_engine_argument, add_source_arguments

    add_source_arguments(p, ", e.g. canister")
    p.add_argument("--fixation", type=float, nargs=2, metavar=("X", "Y"),
                   help="left-image pixel of the object to grasp (default: the attention's "
                        "most salient region above the table)")
    p.add_argument("--model", metavar="M.npz", help="grasp-point model (default: the shipped one)")
    p.add_argument("--strategy", default="proposed", choices=("proposed", "random", "longest_first"),
                   help="seeding of the plane search (default: proposed, the paper's)")
    p.add_argument("--run-seed", type=int, default=0,
                   help="seed of this run: the plane search's RANSAC and, for a scene, the image "
                        "noise (default 0)")
    add_engine_argument(p, help_prefix="physics engine of the executed grasps: ")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import Stages, check_source

    check_source(args)  # (before the bar: bad arguments are one line)
    with Stages(9 if args.scene else 7) as bar:
        return _run(args, bar)


STAGE_TEXT = {"render": "rendering the scene", "segment": "attention and figure-ground "
              "segmentation", "contours": "contours", "wireframe": "stereo contour matching "
              "(DTW)", "grasp_points": "grasp-point probabilities (shape context, SVM)",
              "planes": "plane search (RANSAC)", "grasps": "grasps of the best planes",
              "execute": "executing the grasps", "figure": "drawing Fig. 4"}


def _run(args: argparse.Namespace, bar) -> int:
    from mjxgrasp.commands._common import input_file, output_dir, say

    bar.note("loading JAX, OpenCV and the grasp-point model ...")
    if args.model:
        input_file("--model", args.model)
    out = output_dir("--out", args.out)
    rig = None
    if args.scene is None:
        from mjxgrasp.rig import StereoRig

        rig = StereoRig.from_yaml(args.calib)
    if args.fixation is not None:
        from mjxgrasp.ivc.segment import check_fixation
        from mjxgrasp.scene.catalogue import STEREO

        size = rig.image_size if rig is not None else (STEREO.width, STEREO.height)
        check_fixation(args.fixation, size, "--fixation")

    from mjxgrasp import execute, io
    from mjxgrasp.ivc import svm
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.ivc.figure import figure_4, false_matches
    from mjxgrasp.results import write_csv

    if args.scene:
        from mjxgrasp.scene.catalogue import check_scene

        check_scene(args.scene)
    model = svm.load_grasp_model(args.model) if args.model else svm.load_default_model()
    params = pipeline.IvcParams(strategy=args.strategy)
    if args.scene:
        say(f"rendering {args.scene} and running the second paper's stages ...")
        res, ex = pipeline.ivc_scene(args.scene, seed=args.seed, model=model, params=params,
                                     run_seed=args.run_seed, fixation=args.fixation,
                                     on_stage=lambda s: bar.stage(STAGE_TEXT[s]))
        left = ex["frame"].left
        false = false_matches(res.wireframe, ex["rig"], ex["frame"].depth_left)
    else:
        from mjxgrasp.commands.primitives import read_rgb

        left, right = read_rgb(args.left), read_rgb(args.right)
        res = pipeline.ivc_frame(left, right, rig, model=model, fixation=args.fixation,
                                 params=params, seed=args.run_seed,
                                 on_stage=lambda s: bar.stage(STAGE_TEXT[s]))
        false = None
    out.mkdir(parents=True, exist_ok=True)
    pl = res.planes
    write_csv(out / "planes.csv", [
        dict(rank=k, support=round(float(pl.support[k]), 4), n_inliers=int(pl.n_inliers[k]),
             **{f"n{a}": round(float(pl.normal[k, i]), 5) for i, a in enumerate("xyz")},
             **{f"c{a}": round(float(pl.centre[k, i]), 5) for i, a in enumerate("xyz")},
             **{f"lambda{i + 1}": float(pl.eigenvalues[k, i]) for i in range(3)})
        for k in range(pl.normal.shape[0])])
    io.save_grasps_csv(out / "grasps.csv", res.grasps, scene=args.scene, seed=args.seed)
    if args.scene and res.grasps.m:
        from mjxgrasp.sim.model import build_model
        from mjxgrasp.types import CODE_NAMES

        bar.stage(STAGE_TEXT["execute"], 8)
        runner = execute.make_runner(build_model(args.scene, seed=args.seed), args.backend)
        o = execute.evaluate(runner, res.grasps)
        rank = res.grasps.pair_i
        write_csv(out / "outcomes.csv", [
            dict(rank=int(rank[k]), support=round(float(pl.support[rank[k]]), 4),
                 valid=bool(res.grasps.valid[k]),
                 code=CODE_NAMES[int(o.code[k])], held=bool(o.held[k]),
                 lifted=bool(o.lifted[k]), object=int(o.object_index[k]))
            for k in range(res.grasps.m)])
        say("grasps: " + ", ".join(f"plane #{int(rank[k])} {CODE_NAMES[int(c)]}"
                                   for k, c in enumerate(o.code)))
    bar.stage(STAGE_TEXT["figure"], bar.total)
    figure_4(out / "fig4.png", left, res, false_match=false,
             title=args.scene or args.left)
    ms = ", ".join(f"{s} {1e3 * v:.0f} ms" for s, v in res.seconds.items())
    say(f"{res.wireframe.n} wireframe points, {pl.normal.shape[0]} planes ({ms})")
    say(f"wrote {out / 'planes.csv'}, {out / 'grasps.csv'}, {out / 'fig4.png'}"
        + (f", {out / 'outcomes.csv'}" if args.scene else ""))
    return 0
