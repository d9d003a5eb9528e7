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
import os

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


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import (
        IMAGE_SUFFIXES,
        image_size,
        input_file,
        output_file,
        say,
    )

    w, h = image_size("--size", args.size)
    input_file("--grasps", args.grasps)
    output_file("--out", args.out, IMAGE_SUFFIXES)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco
    import numpy as np

    from mjxgrasp import config, io
    from mjxgrasp.commands.evaluate import warn_other_scene
    from mjxgrasp.execute import replay
    from mjxgrasp.results import atomic_output
    from mjxgrasp.sim import protocol
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import CODE_NAMES, EGA_NAMES

    cfg = config.replace(protocol.default_config(), config.parse_sets(args.set))
    g = io.load_grasps_csv(args.grasps)
    if not 0 <= args.row < g.m:
        raise ValueError(f"--row {args.row} out of range: {args.grasps} has {g.m} grasps")
    if not g.valid[args.row]:
        raise ValueError(f"row {args.row} has valid == 0: its frame is undefined, nothing to show")
    sim = build_model(args.scene, cfg, seed=args.seed)
    warn_other_scene(sim, g, args.grasps, args.scene)
    m = sim.mj_model
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, w)
    m.vis.global_.offheight = max(m.vis.global_.offheight, h)
    before, after = cfg.phases.settle - 1, cfg.n_steps - 1
    rep = replay(sim, g, args.row, keep=(before, after))
    out = rep.outcome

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
    try:
        with mujoco.Renderer(m, height=h, width=w) as r:
            for step in (before, after):
                cam.lookat[:] = p if step == before else rep.states[step].site("grip_center").xpos
                r.update_scene(rep.states[step], camera=cam, scene_option=opt)
                images.append(r.render())
    except mujoco.FatalError as e:
        raise ValueError(f"--size {args.size}: offscreen rendering failed ({e})") from None

    code = CODE_NAMES[int(out.code[0])]
    obj = sim.object_names[out.object_index[0]] if out.object_index[0] >= 0 else "none"
    fig, axes = plt.subplots(1, 2, figsize=(2 * w / 100, h / 100 + 0.6), dpi=100)
    titles = (f"row {args.row}: {EGA_NAMES[int(g.ega[args.row])]} at target pose "
              f"(delta {g.delta[args.row] * 100:.1f} cm)",
              f"after: {code}, held={bool(out.held[0])}, lifted={bool(out.lifted[0])}, "
              f"object={obj}, opening {out.opening[0] * 100:.1f} cm, "
              f"rise {out.rise[0] * 100:.1f} cm")
    for ax, img, title in zip(axes, images, titles):
        ax.imshow(img)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fmt = os.path.splitext(args.out)[1].lower().lstrip(".")
    with atomic_output(args.out) as tmp:
        fig.savefig(tmp, format="jpeg" if fmt == "jpg" else fmt)
    plt.close(fig)
    say(f"wrote {args.out}: {titles[1]}")
    return 0
