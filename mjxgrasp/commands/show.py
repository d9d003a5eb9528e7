"""`mjxgrasp show`: render one grasp at its target pose (before closing/opening) and after
execution (end of the hold), side by side, with its outcome.

Example:
  mjxgrasp show --scene cup --grasps H.csv --row 3 --out grasp.png

`--grasps` is a grasp CSV (`mjxgrasp.io`) or a result file of `mjxgrasp evaluate` (its rows
carry their grasps, `mjxgrasp.execute.grasps_of_rows`); for a result row the recorded code is
printed beside the replayed one. The grasp is replayed in MuJoCo's C engine
(`mjxgrasp.execute.replay`, the one replay path: the C runner's numbers, so the title's code
is the C backend's code) and rendered by `mjxgrasp.report.pictures.grasp_images`: the camera
looks at the grasp point along the finger-plane normal `a` (both fingers side by side in the
image), from slightly above; the red dot is the gripper centre p. Offscreen rendering uses
`MUJOCO_GL=egl` unless MUJOCO_GL is already set (the package sets the default). A grasp CSV that records its scene is refused for another
`--scene`/`--seed` unless `--any-scene` (`mjxgrasp.io.check_scene`).
"""

from __future__ import annotations

import argparse
import os

from mjxgrasp.errors import InputError

HELP = "render one grasp before and after execution (PNG)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_override_argument, add_scene_arguments

    add_scene_arguments(parser, required=True, help=None)
    parser.add_argument("--grasps", required=True, metavar="H.csv|R.csv",
                        help="grasp CSV, or a result file of `mjxgrasp evaluate`")
    parser.add_argument("--row", type=int, required=True, help="row index (0-based) in H.csv")
    parser.add_argument("--out", required=True, metavar="grasp.png")
    parser.add_argument("--size", default="640x480", help="size of each view, WxH (default 640x480)")
    add_override_argument(parser, "override a SimConfig field (repeatable)")
    parser.add_argument("--any-scene", action="store_true",
                        help="show a grasp made for another scene or seed than --scene/--seed")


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

    from mjxgrasp import config, io
    from mjxgrasp.commands.evaluate import warn_other_scene
    from mjxgrasp.report.pictures import grasp_images
    from mjxgrasp.results import atomic_output
    from mjxgrasp.sim import protocol
    from mjxgrasp.sim.backend_c import WARNINGS
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import CODE_NAMES, EGA_NAMES, R_OVERFLOW, R_UNSTABLE

    cfg = config.replace(protocol.default_config(), config.parse_sets(args.set))
    g, recorded = load(args.grasps)
    if not 0 <= args.row < g.m:  # checked here too, to name the file before any physics
        raise InputError(f"--row {args.row} out of range: {args.grasps} has {g.m} grasps")
    if recorded is not None and recorded[args.row] is None:
        raise InputError(f"--row {args.row}: {args.grasps} has no result for it yet")
    if not g.valid[args.row]:
        raise InputError(f"row {args.row} has valid == 0: its frame is undefined, nothing to show")
    made_for = io.read_scene(args.grasps)
    io.check_scene(args.grasps, made_for, args.scene, args.seed, args.any_scene)
    sim = build_model(args.scene, cfg, seed=args.seed)
    if made_for is None:
        warn_other_scene(sim, g, args.grasps, args.scene)
    heard = WARNINGS.count
    shot = grasp_images(sim, g, args.row, (w, h))
    out, images = shot.outcome, (shot.before, shot.after)
    new = WARNINGS.count - heard
    messages = list(WARNINGS.messages)[-new:] if new else []

    code = CODE_NAMES[int(out.code[0])]
    obj = sim.object_names[out.object_index[0]] if out.object_index[0] >= 0 else "none"
    fig, axes = plt.subplots(1, 2, figsize=(2 * w / 100, h / 100 + 0.6), dpi=100)
    if out.code[0] in (R_UNSTABLE, R_OVERFLOW):
        # MuJoCo reset the state (or dropped contacts): the final opening and lift mean nothing
        what = ("the simulation was unstable (MuJoCo reset the state)" if out.code[0] == R_UNSTABLE
                else "the contact arena overflowed (MuJoCo dropped contacts)")
        say(f"warning: row {args.row}: {what}; MuJoCo said: "
            + ("; ".join(dict.fromkeys(messages)) or "(no message)"))
        after = f"after: {code}: {what}"
    else:
        after = (f"after: {code}, held={bool(out.held[0])}, lifted={bool(out.lifted[0])}, "
                 f"object={obj}, opening {out.opening[0] * 100:.1f} cm, "
                 f"rise {out.rise[0] * 100:.1f} cm")
    titles = ((f"row {args.row}: {EGA_NAMES[int(g.ega[args.row])]} at target pose "
               f"(delta {g.delta[args.row] * 100:.1f} cm)"), after)
    for ax, img, title in zip(axes, images, titles):
        ax.imshow(img)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fmt = os.path.splitext(args.out)[1].lower().lstrip(".")
    with atomic_output(args.out) as tmp:
        fig.savefig(tmp, format="jpeg" if fmt == "jpg" else fmt)
    plt.close(fig)
    note = ""
    if recorded is not None:
        note = (f" (recorded: {recorded[args.row]}" + (", the same)" if recorded[args.row] == code
                                                       else ")"))
    say(f"wrote {args.out}: {titles[1]}{note}")
    return 0


def load(path: str):
    """(Grasps, the recorded code of each row or None): a grasp CSV, or a result file."""
    import csv

    from mjxgrasp import io

    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        head = f.readline()
    if "code" not in [c.strip() for c in head.split(",")]:
        return io.load_grasps_csv(path), None
    from mjxgrasp.execute import grasps_of_rows

    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if not str(r.get("row", "")).startswith("#")]
    try:  # by the `row` column: a partial file (evaluate --limit) may lack some rows
        by_row = {int(r["row"]): r for r in rows}
        order = [by_row[k] for k in sorted(by_row)]
        g = grasps_of_rows(order)
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"--grasps {path!r}: not a grasp CSV or a result file ({e})") from None
    if g.m and sorted(by_row) != list(range(g.m)):  # rows 0 .. n-1 as in the grasp file
        n = max(by_row) + 1
        pad = [order[0]] * n
        for k, r in by_row.items():
            pad[k] = r
        g = grasps_of_rows(pad)
    io.validate_grasps(g)
    return g, [by_row[k]["code"] if k in by_row else None for k in range(g.m)]
