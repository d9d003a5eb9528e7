"""`mjxgrasp show`: render one grasp at its target pose (before closing/opening) and after
execution (end of the hold), side by side, with its outcome.

Example:
  mjxgrasp show --scene cup --grasps H.csv --row 3 --out grasp.png

The grasp is executed in MuJoCo's C engine with the protocol and outcome function of
`mjxgrasp evaluate` (so the title's code is the C backend's code). The camera looks at the
grasp point along the finger-plane normal `a` (both fingers side by side in the image), from
slightly above; the red dot is the gripper centre p. Offscreen rendering uses
`MUJOCO_GL=egl` unless MUJOCO_GL is already set (the package sets the default).
"""

from __future__ import annotations

import argparse

HELP = "render one grasp before and after execution (PNG)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scene", required=True)
    parser.add_argument("--seed", type=int, default=0, help="scene seed (clutter only)")
    parser.add_argument("--grasps", required=True, metavar="H.csv")
    parser.add_argument("--row", type=int, required=True, help="row index (0-based) in H.csv")
    parser.add_argument("--out", required=True, metavar="grasp.png")
    parser.add_argument("--size", default="640x480", help="size of each view, WxH (default 640x480)")
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                        help="override a SimConfig field (repeatable)")


def execute_with_frames(sim, g, i: int, frame_steps):
    """Run grasp `i` of `g` in C step by step; return (Outcomes of that grasp, {step: MjData copy})."""
    import mujoco
    import numpy as np

    from mjxgrasp.sim import outcomes, protocol

    m, cfg = sim.mj_model, sim.cfg
    d = mujoco.MjData(m)
    base, fingers = protocol.initial_base(g.position[i], g.approach[i], g.rpy[i], g.delta[i], cfg)
    d.qpos[sim.base_qadr] = base
    d.qpos[sim.finger_qadr] = fingers
    acc = outcomes.init((), sim.n_objects)
    frames = {}
    for t in range(cfg.n_steps):
        d.ctrl[:] = protocol.controls(t, g.position[i], g.approach[i], g.rpy[i], g.delta[i],
                                      g.ega[i], cfg)
        mujoco.mj_step(m, d)
        acc = outcomes.update(acc, d.sensordata.copy(), t, sim.sens, cfg)
        if t in frame_steps:
            frames[t] = mujoco.MjData(m)
            mujoco.mj_copyData(frames[t], m, d)
    acc = {k: np.asarray(v)[None] for k, v in acc.items()}
    return outcomes.finalize(acc, g.ega[i:i + 1], cfg), frames


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco
    import numpy as np

    from mjxgrasp import io
    from mjxgrasp.sim import protocol
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import CODE_NAMES, EGA_NAMES

    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must be WxH, got {args.size!r}") from None
    overrides = dict(kv.split("=", 1) if "=" in kv else (kv, "") for kv in args.set)
    cfg = protocol.replace(protocol.default_config(), overrides)
    g = io.load_grasps_csv(args.grasps)
    if not 0 <= args.row < g.m:
        raise ValueError(f"--row {args.row} out of range: {args.grasps} has {g.m} grasps")
    if not g.valid[args.row]:
        raise ValueError(f"row {args.row} has valid == 0: its frame is undefined, nothing to show")
    sim = build_model(args.scene, cfg, seed=args.seed)
    m = sim.mj_model
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, w)
    m.vis.global_.offheight = max(m.vis.global_.offheight, h)
    e_set = cfg.phase_ends[1]
    before, after = e_set - 1, cfg.n_steps - 1
    out, frames = execute_with_frames(sim, g, args.row, {before, after})

    p, n, a = g.position[args.row], g.approach[args.row], g.normal[args.row]
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    view = a - np.dot(a, [0, 0, 1.0]) * np.array([0, 0, 1.0])  # look along a, levelled
    if np.linalg.norm(view) < 0.3:  # a nearly vertical: look along c instead
        view = np.cross(a, n)
    view /= np.linalg.norm(view)
    cam.azimuth = float(np.degrees(np.arctan2(view[1], view[0])))
    cam.elevation = -25.0
    cam.distance = 0.45
    opt = mujoco.MjvOption()
    opt.sitegroup[4] = True  # the gripper centre marker (touch sites are transparent)
    images = []
    with mujoco.Renderer(m, height=h, width=w) as r:
        for step in (before, after):
            cam.lookat[:] = p if step == before else frames[step].site("grip_center").xpos
            r.update_scene(frames[step], camera=cam, scene_option=opt)
            images.append(r.render())

    code = CODE_NAMES[int(out.code[0])]
    obj = sim.object_names[out.object_index[0]][4:] if out.object_index[0] >= 0 else "none"
    fig, axes = plt.subplots(1, 2, figsize=(2 * w / 100, h / 100 + 0.6), dpi=100)
    titles = (f"row {args.row}: {EGA_NAMES[int(g.ega[args.row])]} at target pose "
              f"(delta {g.delta[args.row] * 100:.1f} cm)",
              f"after: {code}, held={bool(out.held[0])}, object={obj}, "
              f"opening {out.opening[0] * 100:.1f} cm, lifted {out.lifted[0] * 100:.1f} cm")
    for ax, img, title in zip(axes, images, titles):
        ax.imshow(img)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(args.out)
    plt.close(fig)
    print(f"wrote {args.out}: {titles[1]}")
    return 0
