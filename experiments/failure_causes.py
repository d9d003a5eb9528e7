"""What an early failure (R_fe) touched first: gripper part x what it hit, per scene and EGA.

Most of Table I's failures are R_fe ("a contact was detected before the grasp was executed",
ERG sec. VI). This replays every R_fe grasp of the `gr` hypotheses (Table I's first column)
in MuJoCo's C engine, step by step through the approach, and records the first contact whose
normal force exceeds the protocol's `f_contact` on a gripper geom:

  part     palm | tip (finger end, along n; also its corners) | pad (inner finger face) |
           outer (outer finger face) | edge (the finger's narrow faces, along a)
  touched  table | the object's catalog kind (cup, plate, ...) | other object of the scene

The replay uses the C backend's own initial states and controls (`CRunner`), so it sees the
grasps the tables counted. A grasp whose replay finds no such contact is reported as
`none` (the R_fe came from a touch sensor reading without a single contact above the
threshold, e.g. several small ones).

Writes `results/erg/failure_causes.csv` (`scene, ega, part, touched, grasps, share_of_fe`)
and its meta file; prints one table per scene.

    python experiments/failure_causes.py [--scenes plate cup] [--cues gr]
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _meta import write_csv, write_meta  # noqa: E402

COLUMNS = ["scene", "ega", "part", "touched", "grasps", "share_of_fe"]
SCENES = ("plate", "cup", "cup_knife", "box_cup_bottle")


def _finger_face(m, d, geom: int, pos) -> str:
    """Which face of a finger box the contact point `pos` lies on."""
    import numpy as np

    half = m.geom_size[geom]
    local = d.geom_xmat[geom].reshape(3, 3).T @ (np.asarray(pos) - d.geom_xpos[geom])
    u = np.abs(local) / half  # 1 on a face; corners are tip first, then pad/outer
    if u[2] >= 0.95:
        return "tip" if local[2] > 0 else "base"
    if u[0] < 0.95:
        return "edge"
    # finger_l's box sits at -x of its body (pad at local +x), finger_r's at +x (pad at -x)
    inward = -np.sign(m.geom_pos[geom][0])
    return "pad" if np.sign(local[0]) == inward else "outer"


def first_contact(sim, state0, ctrl, n_steps: int, f_contact: float):
    """(part, touched) of the first gripper contact above f_contact, or ('none', 'none')."""
    import mujoco
    import numpy as np

    m = sim.mj_model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    gripper = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in ("gripper", "finger_l", "finger_r")}
    f6 = np.zeros(6)
    for t in range(n_steps):
        d.ctrl[:] = ctrl[t]
        mujoco.mj_step(m, d)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if (b1 in gripper) == (b2 in gripper):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            if abs(f6[0]) <= f_contact:
                continue
            g, other = (c.geom1, c.geom2) if b1 in gripper else (c.geom2, c.geom1)
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            part = "palm" if name == "palm" else _finger_face(m, d, g, c.pos)
            ob = m.geom_bodyid[other]
            touched = "table" if ob == 0 else mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, ob)
            return part, touched.removeprefix("obj_")
    return "none", "none"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--cues", default="gr")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "results" / "erg" / "failure_causes.csv"))
    args = ap.parse_args(argv)

    import numpy as np
    from tqdm import tqdm

    from mjxgrasp import pipeline
    from mjxgrasp.types import EGA_NAMES, R_FE, take

    rows = []
    for scene in args.scenes:
        run = pipeline.erg_scene(scene, seed=args.seed, cues=(args.cues,), backend="c")
        g, out = run.grasps[args.cues], run.outcomes[args.cues]
        idx = np.nonzero(np.asarray(out.code) == R_FE)[0]
        runner = pipeline.make_runner(scene, "c", seed=args.seed)
        sim = runner.sim
        e_set = sim.cfg.phase_ends[1]
        gf = take(g, idx)
        states, ctrls = runner.initial_states(gf), runner.controls(gf)
        counts = collections.Counter()
        for k in tqdm(range(len(idx)), desc=f"{scene} R_fe replay", leave=False):
            part, touched = first_contact(sim, states[k], ctrls[k], e_set, sim.cfg.f_contact)
            counts[(EGA_NAMES[int(gf.ega[k])], part, touched)] += 1
        n_fe = max(1, len(idx))
        print(f"\n{scene}: {len(idx)} R_fe of {g.m} '{args.cues}' hypotheses")
        print(f"{'ega':>5} {'part':>6} {'touched':>12} {'grasps':>7} {'share':>6}")
        for (ega, part, touched), v in sorted(counts.items(), key=lambda kv: -kv[1]):
            print(f"{ega:>5} {part:>6} {touched:>12} {v:>7} {v / n_fe:>6.1%}")
            rows.append({"scene": scene, "ega": ega, "part": part, "touched": touched,
                         "grasps": v, "share_of_fe": f"{v / n_fe:.4f}"})
    out = Path(args.out)
    write_csv(out, rows, COLUMNS)
    write_meta(out, {"scenes": args.scenes, "cues": args.cues, "seed": args.seed, "backend": "c"})
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
