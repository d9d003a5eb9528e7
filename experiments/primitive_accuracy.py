"""Accuracy of the 3D primitives against the simulator's ground truth, every scene.

Usage: MUJOCO_GL=egl python experiments/primitive_accuracy.py [--scenes cup plate] [--seed 0]
       [--out results/vision/accuracy.csv] [--no-plots]

For each scene (rendered at the default rig, 640 x 480, 4x MSAA), writes one CSV row:
primitive counts (2D left/right, 3D, and the paper's count where ERG gives one), the median and
90th percentile of the 3D position error (vs. the left viewing ray at the rendered foreground
depth), the median distance to the rendered depth map's point cloud, the median and 90th
percentile of the direction error (vs. the chord of the reference points of the contour
neighbours two samples away) and its median over edges at least 30 deg from the epipolar
lines (`median_dir_deg_steep`; edges within 12 deg are rejected, between 12 and 30 deg the two
viewing planes meet at a small angle and the direction is least certain), the share of primitives more than 1 cm off any surface, the share
on objects, and the stereo rejections. `mjxgrasp.vision.extract` documents the references.
Also writes a Fig. 1 style PNG per scene (results/vision/fig1_<scene>.png) and the sidecar
`accuracy.meta.json` (config, versions, commit).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent

PAPER_COUNTS = {"plate": 108, "cup": 208, "cup_knife": 260, "box_cup_bottle": 482}  # ERG Table II via docs/readings.md sec. 4

COLUMNS = ("scene", "seed", "n_2d_left", "n_2d_right", "n_3d", "paper_n", "median_pos_mm", "p90_pos_mm",
           "median_surface_mm", "median_dir_deg", "p90_dir_deg", "median_dir_deg_steep", "dir_defined_share", "outlier_1cm_share",
           "on_objects_share", "rej_near_epipolar", "rej_no_candidate", "rej_ambiguous", "rej_lr_inconsistent",
           "rej_unsupported", "seconds")


def main(argv: list[str] | None = None) -> int:
    import numpy as np

    from mjxgrasp.results import write_meta
    from mjxgrasp.scene.catalogue import list_scenes
    from mjxgrasp.vision import extract as pipeline
    from mjxgrasp.vision.plot import figure_1
    from mjxgrasp.vision.primitives import PrimitiveParams

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=None, help="default: all scenes")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "results/vision/accuracy.csv"))
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    scenes = args.scenes or list_scenes()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in scenes:
        t0 = time.perf_counter()
        prims, ex = pipeline.scene_primitives(name, seed=args.seed)
        secs = time.perf_counter() - t0
        err = pipeline.ground_truth_errors(prims, ex["rig"], ex["frame"].depth_left, ex["left2d"],
                                           ex["matches"].left)
        pos_mm, surf_mm = err["position"] * 1e3, err["surface"] * 1e3
        dir_deg = np.degrees(err["direction"])
        rej = ex["matches"].rejected
        # edges at least 30 deg from the epipolar lines (rectified rows): better conditioned
        steep = np.abs(np.sin(ex["matches"].theta_left_rect)) >= 0.5
        row = {
            "scene": name, "seed": args.seed, "n_2d_left": len(ex["left2d"].xy), "n_2d_right": len(ex["right2d"].xy),
            "n_3d": prims.n, "paper_n": PAPER_COUNTS.get(name, ""),
            "median_pos_mm": round(float(np.median(pos_mm)), 3),
            "p90_pos_mm": round(float(np.percentile(pos_mm, 90)), 3),
            "median_surface_mm": round(float(np.median(surf_mm)), 3),
            "median_dir_deg": round(float(np.nanmedian(dir_deg)), 3),
            "p90_dir_deg": round(float(np.nanpercentile(dir_deg, 90)), 3),
            "median_dir_deg_steep": round(float(np.nanmedian(dir_deg[steep])), 3),
            "dir_defined_share": round(float(np.isfinite(dir_deg).mean()), 4),
            "outlier_1cm_share": round(float(np.mean(err["surface"] > 0.01)), 4),
            "on_objects_share": round(float(np.mean(prims.object_id >= 0)), 4),
            "rej_near_epipolar": rej["near_epipolar"], "rej_no_candidate": rej["no_candidate"],
            "rej_ambiguous": rej["ambiguous"], "rej_lr_inconsistent": rej["lr_inconsistent"],
            "rej_unsupported": rej["unsupported"],
            "seconds": round(secs, 2),
        }
        rows.append(row)
        print(", ".join(f"{k}={row[k]}" for k in COLUMNS), flush=True)
        if not args.no_plots:
            figure_1(out.parent / f"fig1_{name}.png", ex["frame"].left, prims, ex["left2d"], ex["frame"].right,
                     ex["right2d"], title=f"{name}: {prims.n} 3D primitives, median error "
                                          f"{row['median_pos_mm']:.1f} mm / {row['median_dir_deg']:.1f} deg")
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    write_meta(out, {
        "scenes": scenes, "seed": args.seed, "width": 640, "height": 480, "multisamples": 4,
        "primitives": dataclasses.asdict(PrimitiveParams()), "stereo": dataclasses.asdict(pipeline.SCENE_STEREO),
        "goal": "median position <= 5 mm, median direction <= 10 deg, outliers (> 1 cm off any surface) <= 10 %",
    })
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
