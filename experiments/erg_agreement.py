"""MJX against MuJoCo C on the hypotheses the vision front end actually produces.

The rollout benchmark measures agreement on a synthetic mixed grasp set; this runs the real
ERG hypotheses (stereo primitives -> cue filter) of each scene through both engines with the
identical protocol and writes, per scene and cue combination, how often the two engines give
the same reinforcement code and the same `held`, plus the codes where they differ.

    python experiments/erg_agreement.py [--scenes cup cup_knife] [--cues gr+pl+col]

Writes results/erg/agreement.csv (+ .meta.json). MJX runs on whatever JAX device is present
(on a CPU: sub-batches of <= 32, slow but exact to the same protocol). `--mjx-set
mjx_box_depth=sat` and `--mjx-x64` run MJX with the held-gap options
(benchmarks/NOTES_mjx_held.md) against the default C engine; the `mjx_settings` column says
which.

The GPU machine has no OpenCV, so the vision stage runs here: `--save-grasps DIR` writes each
scene's hypotheses as `DIR/<scene>.<cues>.csv` (the `mjxgrasp hypotheses` format) and stops;
`--grasps-dir DIR` there reads them instead of running the vision front end.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

from mjxgrasp.results import write_csv, write_meta

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["cup", "cup_knife"])
    ap.add_argument("--cues", default="gr+pl+col")
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "agreement.csv"))
    ap.add_argument("--save-grasps", metavar="DIR", help="write the hypotheses and stop")
    ap.add_argument("--grasps-dir", metavar="DIR", help="read the hypotheses (no vision stage)")
    ap.add_argument("--chunk", type=int, default=None,
                    help="MJX grasps per chunk (default: mjxgrasp.execute's, 128 on a CPU, "
                         "4096 on an accelerator)")
    ap.add_argument("--mjx-set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a SimConfig field for MJX only (repeatable), e.g. "
                         "mjx_box_depth=sat; C keeps the defaults")
    ap.add_argument("--mjx-x64", action="store_true",
                    help="run MJX in float64 (jax.enable_x64), MuJoCo C's precision")
    args = ap.parse_args(argv)

    import contextlib

    import jax
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.config import parse_sets, replace
    from mjxgrasp.erg import cues as hypotheses
    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.protocol import SimConfig
    from mjxgrasp.types import CODE_NAMES

    def grasps_of(scene):
        if args.grasps_dir:
            return io.load_grasps_csv(Path(args.grasps_dir) / f"{scene}.{args.cues}.csv")
        from mjxgrasp.vision.extract import scene_primitives

        return hypotheses.generate(scene_primitives(scene)[0], args.cues)

    if args.save_grasps:
        for scene in args.scenes:
            path = Path(args.save_grasps) / f"{scene}.{args.cues}.csv"
            path.parent.mkdir(parents=True, exist_ok=True)
            io.save_grasps_csv(path, grasps_of(scene))
            print(f"wrote {path}")
        write_meta(Path(args.save_grasps) / "hypotheses.csv",
                   {"scenes": args.scenes, "cues": args.cues, "source": "vision front end",
                    "files": [f"{s}.{args.cues}.csv" for s in args.scenes]})
        return 0

    dev = jax.devices()[0]
    device = "cpu" if dev.platform == "cpu" else dev.device_kind
    mjx_overrides = parse_sets(args.mjx_set)
    settings = "+".join(list(args.mjx_set) + (["x64"] if args.mjx_x64 else [])) or "default"
    rows = []
    for scene in args.scenes:
        g = grasps_of(scene)
        sim = build_model(scene)
        t0 = time.perf_counter()
        out_c = evaluate(make_runner(sim, "c", early_exit=False), g)  # as MJX: all steps
        t_c = time.perf_counter() - t0
        # float64 MJX: the model is built and every MJX call traced inside jax.enable_x64
        with jax.enable_x64(True) if args.mjx_x64 else contextlib.nullcontext():
            sim_m = build_model(scene, replace(SimConfig(), mjx_overrides)) \
                if (mjx_overrides or args.mjx_x64) else sim
            t0 = time.perf_counter()
            out_m = evaluate(make_runner(sim_m, "mjx", chunk=args.chunk), g)
            t_m = time.perf_counter() - t0
        ex = np.asarray(out_c.executed, bool)
        same = out_c.code[ex] == out_m.code[ex]
        diff = collections.Counter(f"{CODE_NAMES[int(a)]}->{CODE_NAMES[int(b)]}"
                                   for a, b in zip(out_c.code[ex][~same], out_m.code[ex][~same]))
        row = dict(scene=scene, cues=args.cues, device=device, mjx_settings=settings,
                   grasps=int(ex.sum()),
                   code_agreement=round(float(same.mean()), 4),
                   held_agreement=round(float((out_c.held[ex] == out_m.held[ex]).mean()), 4),
                   rg_c=int((out_c.code[ex] == 0).sum()), rg_mjx=int((out_m.code[ex] == 0).sum()),
                   held_c=int(out_c.held[ex].sum()), held_mjx=int(out_m.held[ex].sum()),
                   lifted_agreement=round(float((out_c.lifted[ex] == out_m.lifted[ex]).mean()), 4),
                   lifted_c=int(out_c.lifted[ex].sum()), lifted_mjx=int(out_m.lifted[ex].sum()),
                   differences=";".join(f"{k} x{v}" for k, v in sorted(diff.items())),
                   seconds_c=round(t_c, 2), seconds_mjx_incl_compile=round(t_m, 1))
        rows.append(row)
        print(row, flush=True)
    out = write_csv(args.out, rows)
    write_meta(out, {"scenes": args.scenes, "cues": args.cues, "chunk": args.chunk,
                     "mjx_overrides": mjx_overrides, "mjx_x64": args.mjx_x64,
                     "grasps_from": args.grasps_dir or "vision front end"})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
