"""Benchmark: ms per stereo frame of each vision stage, on rendered scenes (CPU).

Usage: MUJOCO_GL=egl python benchmarks/vision.py [--scenes cup box_cup_bottle] [--repeats 15]
       [--width 640 --height 480] [--out results/bench/vision.csv]

Stages (median over --repeats after one warm-up call):
  render_rgb_pair    the two RGB images (4x MSAA, no shadows), as the pipeline needs them;
  render_full        RGB + depth + segmentation of both cameras (what scene_primitives renders);
  extract_2d_left    2D primitives of the left image;
  extract_2d_right   2D primitives of the right image;
  match              stereo correspondence;
  reconstruct        3D positions, directions and the Primitives3D assembly;
  total_excl_render  extract_2d_left + extract_2d_right + match + reconstruct, timed as one call
                     sequence (the goal: <= 100 ms per 640 x 480 pair on the 2-core CPU).
Writes results/bench/vision.csv (scene,width,height,stage,ms,n,loadavg_1min) and its
.meta.json. The CPU is shared: the 1-minute load average at the time of each row is recorded.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent

COLUMNS = ("scene", "width", "height", "stage", "ms", "n", "loadavg_1min")


def _median_ms(fn, repeats: int):
    import numpy as np

    out = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), out


def main(argv: list[str] | None = None) -> int:
    import cv2
    import mujoco

    from mjxgrasp.results import write_meta
    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.vision.extract import SCENE_STEREO, assemble
    from mjxgrasp.vision.primitives import extract_primitives
    from mjxgrasp.vision.render import StereoRenderer
    from mjxgrasp.vision.stereo import match

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=["cup", "box_cup_bottle", "magnifier_clutter"])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--out", default=str(ROOT / "results/bench/vision.csv"))
    args = ap.parse_args(argv)
    rows = []

    def add(scene, stage, ms, n=""):
        rows.append({"scene": scene, "width": args.width, "height": args.height, "stage": stage,
                     "ms": round(ms, 2), "n": n, "loadavg_1min": round(os.getloadavg()[0], 2)})
        print(f"{scene:18s} {stage:18s} {ms:8.2f} ms  {n}", flush=True)

    for name in args.scenes:
        model = build_scene(name).compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        with StereoRenderer(model, args.width, args.height, multisamples=4) as r:
            rig = r.rig(data)
            ms, (left, right) = _median_ms(lambda: (r.render_rgb(data, "left"), r.render_rgb(data, "right")), args.repeats)
            add(name, "render_rgb_pair", ms)
            ms, _ = _median_ms(lambda: r.render(data), args.repeats)
            add(name, "render_full", ms)
        ms, L = _median_ms(lambda: extract_primitives(left), args.repeats)
        add(name, "extract_2d_left", ms, len(L.xy))
        ms, R = _median_ms(lambda: extract_primitives(right), args.repeats)
        add(name, "extract_2d_right", ms, len(R.xy))
        ms, M = _median_ms(lambda: match(L, R, rig, SCENE_STEREO), args.repeats)
        add(name, "match", ms, M.m)
        ms, P = _median_ms(lambda: assemble(L, M, rig), args.repeats)
        add(name, "reconstruct", ms, P.n)

        def total():
            a, b = extract_primitives(left), extract_primitives(right)
            return assemble(a, match(a, b, rig, SCENE_STEREO), rig)

        ms, P = _median_ms(total, args.repeats)
        add(name, "total_excl_render", ms, P.n)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    write_meta(out, {"scenes": args.scenes, "repeats": args.repeats, "width": args.width, "height": args.height,
                     "multisamples": 4, "cv2_threads": cv2.getNumThreads(),
                     "goal_ms_total_excl_render": 100})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
