"""Side by side: the contacts of one grasp in MuJoCo C and in MJX, at chosen protocol steps.

A debugging aid for MJX-vs-C disagreements (it prints; it writes no results). For each grasp
row of a hypotheses CSV, both engines run the identical protocol step by step; at the end of
the dwell, in the lift and at the end of the hold it prints the height of one object in each
engine and the active contacts (distance < 0 in MJX) counted by pair (object bodies by name,
gripper geoms by name).

    python experiments/contact_compare.py --scene box_cup_bottle \\
        --grasps results/erg/hypotheses/box_cup_bottle.gr.csv --rows 9 16 --object cup
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", required=True)
    ap.add_argument("--grasps", required=True, help="hypotheses CSV (mjxgrasp hypotheses)")
    ap.add_argument("--rows", type=int, nargs="+", required=True)
    ap.add_argument("--object", default=None, help="object whose height is printed (default: the first)")
    ap.add_argument("--steps", type=int, nargs="*", default=None,
                    help="protocol steps to print (default: end of dwell, mid-lift, end of lift, end of hold)")
    args = ap.parse_args(argv)

    import jax
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.execute import replay
    from mjxgrasp.sim.backend_mjx import MATMUL_PRECISION, grasp_arrays
    from mjxgrasp.sim.contacts import pair_counts
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.scene.objects import body_name
    from mjxgrasp.sim.rollout import make_state_at

    jax.config.update("jax_default_matmul_precision", MATMUL_PRECISION)
    g = io.load_grasps_csv(args.grasps)
    sim = build_model(args.scene)
    cfg, m = sim.cfg, sim.mj_model
    ph = cfg.phases
    steps = sorted(set(args.steps) if args.steps else
                   {ph.dwell - 1, (ph.dwell + ph.lift) // 2, ph.lift - 1, ph.hold - 1})
    name = args.object or sim.object_names[0]
    if name not in sim.object_names:
        raise ValueError(f"no object {name!r}; objects: {sim.object_names}")
    obj = int(sim.object_body[sim.object_names.index(name)])
    state_at = jax.jit(make_state_at(sim))
    arrays = grasp_arrays(g)
    for row in args.rows:
        rep = replay(sim, g, row, keep=steps)
        print(f"row {row}: EGA{int(g.ega[row])} ({body_name(name)})")
        for t in steps:
            dc = rep.states[t]
            dm = state_at(t + 1, *(a[row] for a in arrays))  # the state after step t
            dist, gg = np.asarray(dm._impl.contact.dist), np.asarray(dm._impl.contact.geom)
            cc = pair_counts(m, [(x.geom1, x.geom2) for x in dc.contact[:dc.ncon]])
            cm = pair_counts(m, [tuple(gg[i]) for i in np.nonzero(dist < 0)[0]])
            print(f"  step {t}: z C {dc.xpos[obj][2]:.3f} m, MJX {float(dm.xpos[obj][2]):.3f} m")
            print(f"    C   {cc}")
            print(f"    MJX {cm}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
