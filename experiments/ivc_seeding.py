"""IVC sec. 7: seeding the plane search at grasp-point maxima vs random vs longest-first.

For each of the four IVC scenes the frame is processed once up to the wireframe and its grasp-
point probabilities (deterministic); then the plane search (RANSAC: random) is run `--runs`
times per strategy with seeds 0..runs-1, and each run's two best planes are judged against the
simulator: a plane is a real object face when, inside the image hull of its inlier points, the
target object's surface (the rendered depth map, back-projected, and the segmentation: ground
truth never given to the pipeline) lies on the plane: at least `--face-frac` of those surface
pixels within `--face-tol` of it, over at least 30 pixels. (A face the left camera cannot see
is judged false: its hull shows other surfaces; the bias is the same for every strategy.)

Writes results/ivc/seeding.csv, one row per run: scene, strategy, run, top2_real_faces (the
share, 0-1, of the two best planes that are real faces), support_best, n_planes, seconds
(the plane search), and a summary table on stdout.

    python experiments/ivc_seeding.py [--scenes canister] [--runs 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
SCENES = ("puncher", "tape", "canister", "magnifier_clutter")
COLUMNS = ["scene", "strategy", "run", "top2_real_faces", "support_best", "n_planes", "seconds"]


def surface_points(ex) -> tuple[np.ndarray, np.ndarray]:
    """The target object's visible surface: (K, 2) left pixels and (K, 3) world points."""
    frame, rig = ex["frame"], ex["rig"]
    target = frame.object_names.index(ex["target"])
    v, u = np.nonzero((frame.seg_left == target) & np.isfinite(frame.depth_left))
    xy = np.stack([u, v], 1).astype(np.float64)
    return xy, rig.left_to_world(rig.backproject(xy, frame.depth_left[v, u].astype(np.float64)))


def real_faces(planes, wireframe, surf_xy, surf_world, k: int, tol: float, frac: float) -> list:
    """For the k best planes: is each a real face of the target (module docstring)?"""
    from matplotlib.path import Path as MplPath
    from scipy.spatial import ConvexHull, QhullError

    out = []
    for q in range(min(k, planes.normal.shape[0])):
        pts = wireframe.xy[np.asarray(planes.inlier[q], bool)]
        try:
            hull = MplPath(pts[ConvexHull(pts).vertices])
        except (QhullError, ValueError):
            out.append(False)
            continue
        inside = hull.contains_points(surf_xy)
        if inside.sum() < 30:
            out.append(False)
            continue
        d = np.abs((surf_world[inside] - planes.centre[q]) @ planes.normal[q])
        out.append(bool((d < tol).mean() >= frac))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--face-tol", type=float, default=0.005, help="m (default 5 mm)")
    ap.add_argument("--face-frac", type=float, default=0.6)
    ap.add_argument("--out", default=str(ROOT / "results" / "ivc" / "seeding.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp.ivc import pipeline, planes as planes_mod

    rows = []
    for scene in args.scenes:
        res, ex = pipeline.ivc_scene(scene)
        wf = res.wireframe
        surf_xy, surf_world = surface_points(ex)
        cfg = pipeline.IvcParams().planes
        for strategy in planes_mod.STRATEGIES:
            for run in range(args.runs):
                t0 = time.perf_counter()
                pl = planes_mod.find_planes(wf.points, wf.contour, res.point_prob,
                                            res.is_local_max, np.random.default_rng(run),
                                            strategy=strategy, cfg=cfg)
                dt = time.perf_counter() - t0
                real = real_faces(pl, wf, surf_xy, surf_world, 2, args.face_tol, args.face_frac)
                rows.append(dict(scene=scene, strategy=strategy, run=run,
                                 top2_real_faces=round(sum(real) / 2, 2),
                                 support_best=round(float(pl.support[0]), 4) if len(real) else 0.0,
                                 n_planes=int(pl.normal.shape[0]), seconds=round(dt, 4)))
        print(f"{scene}: {wf.n} wireframe points, {int(res.is_local_max.sum())} at maxima")
        for strategy in planes_mod.STRATEGIES:
            sub = [r for r in rows if r["scene"] == scene and r["strategy"] == strategy]
            share = np.array([r["top2_real_faces"] for r in sub])
            print(f"  {strategy:>13}: top-2 real faces {share.mean():.2f} (sd {share.std():.2f}), "
                  f"all-real runs {np.mean(share == 1.0):.2f}, planes "
                  f"{np.mean([r['n_planes'] for r in sub]):.1f}", flush=True)
    out = write_csv(args.out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "runs": args.runs, "face_tol": args.face_tol,
                     "face_frac": args.face_frac})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
