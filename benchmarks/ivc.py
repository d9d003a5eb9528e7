"""One frame of the second paper, stage by stage: images -> ranked planes (CPU).

For each IVC scene the rendered pair, with the pipeline's image noise (run 0), goes through
`mjxgrasp.pipelines.ivc.ivc_frame` (the attention's own fixation, the scenes' up direction)
`--repeats` + 1 times; the first call compiles the JAX stages (DTW, shape context, SVM) and
is reported apart (`compile_s`), the others give the median of each stage: wall time (`ms`)
and the process's CPU time (`cpu_ms`, all its threads: on a machine shared with others the
wall time is disturbed, the CPU time much less). Rendering is not included.
Goal: <= 1 s a frame on a 2-core CPU.

Writes results/bench/ivc.csv (device, scene, stage, ms, cpu_ms, compile_s) + .meta.json.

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
COLUMNS = ["device", "scene", "stage", "ms", "cpu_ms", "compile_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["puncher", "tape", "canister", "magnifier_clutter"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "ivc.csv"))
    args = ap.parse_args(argv)
    import os

    from mjxgrasp.ivc import svm
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.vision.extract import SEED_NOISE
    from mjxgrasp.vision.render import render_scene

    model = svm.load_default_model()
    rows = []
    print(f"{'scene':>18} {'stage':>13} {'ms':>8} {'cpu_ms':>8}")
    for scene in args.scenes:
        frame, rig, _, _ = render_scene(scene)
        frame = pipeline.noisy_frame(frame, SEED_NOISE, 0, 0)

        def once():
            return pipeline.ivc_frame(frame.left, frame.right, rig, model=model, up=(0, 0, 1))

        t0 = time.perf_counter()
        once()
        first = time.perf_counter() - t0
        runs = [once() for _ in range(args.repeats)]
        for stage in (*pipeline.STAGES, "total"):
            ms, cpu = (1e3 * statistics.median(sum(getattr(r, f).values()) if stage == "total"
                                               else getattr(r, f)[stage] for r in runs)
                       for f in ("seconds", "cpu_seconds"))
            rows.append(dict(device=f"cpu ({os.cpu_count()} cores)", scene=scene, stage=stage,
                             ms=round(ms, 1), cpu_ms=round(cpu, 1),
                             compile_s=round(first, 1) if stage == "total" else ""))
            print(f"{scene:>18} {stage:>13} {ms:>8.1f} {cpu:>8.1f}", flush=True)
    out = write_csv(args.out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "repeats": args.repeats, "noise": SEED_NOISE,
                     "loadavg_1min": os.getloadavg()[0]})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
