"""One frame of the second paper, stage by stage: images -> ranked planes (CPU).

For each IVC scene the rendered pair goes through `mjxgrasp.ivc.pipeline.ivc_frame` `--repeats`
+ 1 times; the first call compiles the JAX stages (DTW, shape context, SVM) and is reported
apart (`compile_s`), the others give the median time of each stage. Rendering is not included.
Goal: <= 1 s a frame on a 2-core CPU.

Writes results/bench/ivc.csv (device, scene, stage, ms, compile_s) + .meta.json.

    python benchmarks/ivc.py [--scenes canister] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ["device", "scene", "stage", "ms", "compile_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["puncher", "tape", "canister", "magnifier_clutter"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "ivc.csv"))
    args = ap.parse_args(argv)
    import os

    from mjxgrasp.ivc import pipeline, svm
    from mjxgrasp.sim.objects import object_bodies
    from mjxgrasp.vision.render import render_scene

    model = svm.load_default_model()
    rows = []
    print(f"{'scene':>18} {'stage':>13} {'ms':>8}")
    for scene in args.scenes:
        frame, rig, mj_model, data = render_scene(scene)
        fix = pipeline.fixation_of(rig, mj_model, data, object_bodies(mj_model)[0][0])
        t0 = time.perf_counter()
        pipeline.ivc_frame(frame.left, frame.right, rig, model=model, fixation=fix)
        first = time.perf_counter() - t0
        runs = [pipeline.ivc_frame(frame.left, frame.right, rig, model=model, fixation=fix).seconds
                for _ in range(args.repeats)]
        for stage in (*pipeline.STAGES, "total"):
            vals = [sum(r.values()) if stage == "total" else r[stage] for r in runs]
            ms = 1e3 * statistics.median(vals)
            rows.append(dict(device=f"cpu ({os.cpu_count()} cores)", scene=scene, stage=stage,
                             ms=round(ms, 1), compile_s=round(first, 1) if stage == "total" else ""))
            print(f"{scene:>18} {stage:>13} {ms:>8.1f}", flush=True)
    out = write_csv(args.out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "repeats": args.repeats})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
