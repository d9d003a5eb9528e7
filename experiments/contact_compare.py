"""Side by side: the contacts of one grasp in MuJoCo C and in MJX, at chosen protocol steps.

A debugging aid for MJX-vs-C disagreements (it prints; it writes no results). For each grasp
row of a hypotheses CSV, both engines run the identical protocol step by step; at the end of
the dwell, in the lift and at the end of the hold it prints the height of one object in each
engine and the active contacts (distance < 0 in MJX) counted by pair (object bodies by name,
gripper geoms by name).

    python experiments/contact_compare.py --scene box_cup_bottle \\
        --grasps results/erg/hypotheses/box_cup_bottle.gr.csv --rows 9 16 --object obj_cup
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", required=True)
    ap.add_argument("--grasps", required=True, help="hypotheses CSV (mjxgrasp hypotheses)")
    ap.add_argument("--rows", type=int, nargs="+", required=True)
    ap.add_argument("--object", default=None, help="body whose height is printed (default: first object)")
    ap.add_argument("--steps", type=int, nargs="*", default=None,
                    help="protocol steps to print (default: end of dwell, mid-lift, end of lift, end of hold)")
    args = ap.parse_args(argv)

    import jax
    import jax.numpy as jnp
    import mujoco
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.sim import batch, import_mjx
    from mjxgrasp.sim.backend_c import CRunner
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.rollout import initial_data, put_model
    from mjxgrasp.types import take

    mjx = import_mjx()
    jax.config.update("jax_default_matmul_precision", batch.MATMUL_PRECISION)
    g = io.load_grasps_csv(args.grasps)
    sim = build_model(args.scene)
    cfg, m = sim.cfg, sim.mj_model
    e = cfg.phase_ends
    steps = set(args.steps) if args.steps else {e[3] - 1, (e[3] + e[4]) // 2, e[4] - 1, e[5] - 1}
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, args.object or sim.object_names[0])
    if obj < 0:
        raise ValueError(f"no body {args.object!r}; objects: {sim.object_names}")

    def label(geom: int) -> str:
        b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[geom]))
        return b.removeprefix("obj_") if b.startswith("obj_") else mujoco.mj_id2name(
            m, mujoco.mjtObj.mjOBJ_GEOM, int(geom))

    mx = put_model(sim)
    d0 = mjx.make_data(mx)
    runner_c = CRunner(sim, nthread=1)
    step = jax.jit(lambda d, c: mjx.step(mx, d.replace(ctrl=c)))
    arr = [np.asarray(a, float) for a in batch.grasp_arrays(g)]
    for row in args.rows:
        one = take(g, [row])
        state0, ctrl = runner_c.initial_states(one)[0], runner_c.controls(one)[0]
        dc = mujoco.MjData(m)
        mujoco.mj_setState(m, dc, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        dm = initial_data(sim, d0, *(a[row] for a in arr[:4]))
        print(f"row {row}: EGA{int(arr[4][row])}")
        for t in range(cfg.n_steps):
            dc.ctrl[:] = ctrl[t]
            mujoco.mj_step(m, dc)
            dm = step(dm, jnp.asarray(ctrl[t], jnp.float32))
            if t not in steps:
                continue
            cc = collections.Counter("-".join(sorted((label(x.geom1), label(x.geom2))))
                                     for x in dc.contact[:dc.ncon])
            dist, gg = np.asarray(dm._impl.contact.dist), np.asarray(dm._impl.contact.geom)
            cm = collections.Counter("-".join(sorted((label(gg[i, 0]), label(gg[i, 1]))))
                                     for i in np.nonzero(dist < 0)[0])
            print(f"  step {t}: z C {dc.xpos[obj][2]:.3f} m, MJX {float(dm.xpos[obj][2]):.3f} m")
            print(f"    C   {dict(sorted(cc.items()))}")
            print(f"    MJX {dict(sorted(cm.items()))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
