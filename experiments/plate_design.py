"""Which plate is ERG's 'Plane'? Candidate plates through vision, hypotheses and physics.

The paper's plate fitted its gripper (docs/readings.md sec. 7): Fig. 9 shows a successful EGA5, a wide
grasp on two edges of the outer contour, and Table I has 7/10 of its grouped pairs succeed.
This script measures, for candidate plates alone on the table (the `plate` scene's layout with
another plate in it), what the stereo front end sees and what the `gr` hypotheses achieve in
MuJoCo's C engine:

  candidate  'saucer_7' ... 'saucer_10' (`objects.saucer(d)`: the same 1.8 cm high, 38 deg
             rim on every diameter, in the `plate` scene's layout), the chosen 8 cm one with
             a steeper and a shallower rim ('saucer_8_rim46deg', 'saucer_8_rim28deg'), and
             'dinner_25' (the scene `dinner_plate`)
  diameter, rim_width, rim_slope, height, mass, distance (m, m, deg, m, kg, m of the stereo
             rig from the plate)
  seed       0 = as placed, > 0 = re-placed by hand (`scenes.jitter`), the rig unmoved
  primitives 3D primitives; gr_pairs, gr_hypotheses (Table II's 'gr'; 8 per pair)
  rg, held, rg_pairs, held_pairs, R_fe, ega5_rg, ega5_held: R_g and held successes per
             hypothesis and per pair (a pair succeeds if one of its 8 grasps does), early
             failures, EGA5 (the grasp of Fig. 9) with R_g and held

Writes `results/erg/plate_design.csv` and its meta file; prints the table.

    python experiments/plate_design.py [--diameters 0.07 0.08 0.09 0.10] [--rims 0.012 0.024]
        [--seeds 0 1 2] [--distance 0.55] [--out results/erg/plate_design.csv]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

COLUMNS = ["candidate", "diameter", "rim_width", "rim_slope", "height", "mass", "distance", "seed",
           "primitives",
           "gr_pairs", "gr_hypotheses", "rg", "held", "rg_pairs", "held_pairs", "R_fe", "ega5_rg", "ega5_held"]


def candidates(diameters, rims, distance):
    """[(name, PlateDesign, Scene)]: each saucer in the `plate` scene's layout (at rig
    `distance`), the chosen plate's diameter with other rims (`rims`: rim widths in m),
    then the `dinner_plate` scene itself."""
    import dataclasses

    from mjxgrasp.scene import objects, catalogue as scenes

    plate = scenes.layout("plate")
    designs = [(f"saucer_{100 * d:g}", objects.saucer(d)) for d in diameters]
    d0 = objects.PLATE.diameter
    designs += [(f"saucer_{100 * d0:g}_rim{objects.saucer(d0, r).slope:.0f}deg", objects.saucer(d0, r))
                for r in rims]
    out = []
    for name, design in designs:
        kind = objects.plate_kind("plate", design)
        scene = dataclasses.replace(plate, distance=distance, description=kind.info.description,
                                    placements=(scenes.Placement(kind, "plate", (0.0, 0.0), 0.0),))
        out.append((name, design, scene))
    out.append(("dinner_25", objects.DINNER_PLATE, scenes.layout("dinner_plate")))
    return out


def primitives_of(model):
    """The stereo front end on a compiled scene (what `vision.extract.scene_primitives` does
    for a registered scene name): 3D primitives with object ids."""
    import mujoco

    from mjxgrasp.types import Primitives3D
    from mjxgrasp.vision.extract import (
        SCENE_STEREO,
        extract_3d,
        object_ids_from_segmentation,
    )
    from mjxgrasp.vision.render import StereoRenderer

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, 640, 480, multisamples=4) as r:
        frame, rig = r.render(data), r.rig(data)
    p3 = extract_3d(frame.left, frame.right, rig, stereo=SCENE_STEREO)
    oid = object_ids_from_segmentation(p3, rig, frame.depth_left, frame.seg_left)
    return Primitives3D(**{**{k: getattr(p3, k) for k in p3.__dataclass_fields__}, "object_id": oid})


def measure(base, seed: int) -> dict:
    """One candidate scene `base` re-placed by `seed`: primitives, gr hypotheses, outcomes."""
    import numpy as np

    from mjxgrasp import execute
    from mjxgrasp.pipelines import erg as pipeline
    from mjxgrasp.erg import cues
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.protocol import default_config
    from mjxgrasp.types import EGA5, R_FE, R_G

    scene = scenes.jitter(base, seed)
    prims = primitives_of(scenes.build_layout(scene).compile())
    g = cues.generate(prims, "gr")
    row = {"distance": base.distance, "seed": seed, "primitives": prims.n, "gr_hypotheses": g.m}
    if g.m == 0:
        return {**row, "gr_pairs": 0, "rg": 0, "held": 0, "rg_pairs": 0, "held_pairs": 0,
                "R_fe": 0, "ega5_rg": 0, "ega5_held": 0}
    cfg = default_config()
    sim = build_model(scenes.build_layout(scene, table_contacts=cfg.table_contacts), cfg)
    o = execute.evaluate(execute.make_runner(sim, "c"), g)
    code, ex = np.asarray(o.code), np.asarray(o.executed, bool)
    rg, held = (code == R_G) & ex, np.asarray(o.held, bool) & ex
    rg_pairs, pairs = pipeline.success_by_pair(g, rg)
    held_pairs, _ = pipeline.success_by_pair(g, held)
    return {**row, "gr_pairs": pairs, "rg": int(rg.sum()), "held": int(held.sum()),
            "rg_pairs": rg_pairs, "held_pairs": held_pairs, "R_fe": int((code == R_FE).sum()),
            "ega5_rg": int((rg & (np.asarray(g.ega) == EGA5)).sum()),
            "ega5_held": int((held & (np.asarray(g.ega) == EGA5)).sum())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diameters", nargs="+", type=float, default=[0.07, 0.08, 0.09, 0.10],
                    help="saucer diameters [m] (the 25 cm dinner plate is always added)")
    ap.add_argument("--rims", nargs="*", type=float, default=[0.012, 0.024],
                    help="other rim widths [m] tried on the chosen plate's diameter")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--distance", type=float, default=None,
                    help="rig distance [m] for the saucers (default: the plate scene's)")
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "plate_design.csv"))
    args = ap.parse_args(argv)

    from mjxgrasp.results import write_csv, write_meta
    from mjxgrasp.scene import objects, catalogue as scenes

    distance = args.distance or scenes.layout("plate").distance
    rows = []
    print(" ".join(f"{c:>13}" if i == 0 else f"{c:>8}" for i, c in enumerate(COLUMNS)))
    for name, design, scene in candidates(args.diameters, args.rims, distance):
        inf = objects.info(scene.placements[0].kind)
        for seed in args.seeds:
            t0 = time.perf_counter()
            row = {"candidate": name, "diameter": design.diameter,
                   "rim_width": round(design.rim_width, 4), "rim_slope": round(design.slope, 1),
                   "height": inf.height,
                   "mass": round(inf.mass, 4), **measure(scene, seed)}
            rows.append(row)
            print(" ".join(f"{row[c]:>13}" if i == 0 else f"{row[c]:>8}"
                           for i, c in enumerate(COLUMNS)), f"({time.perf_counter() - t0:.0f} s)",
                  flush=True)
    out = Path(args.out)
    write_csv(out, rows, COLUMNS)
    write_meta(out, {"diameters": args.diameters, "rims": args.rims, "seeds": args.seeds,
                     "distance": distance,
                     "cues": "gr", "backend": "c"})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
