"""`mjxgrasp reflex`: the first paper's reflex loop on a simulated scene (`mjxgrasp.pipelines.reflex`).

Perceive the scene, trigger when enough primitives are visible, rank the hypotheses, execute
one grasp from the current state, learn from its reinforcement, remove a lifted object, look
again: until the table is clear or the budget is spent. Each attempt is printed as a CSV line
on stdout as it ends (step, primitives, hypotheses, chosen EGA and pose, score, code, held,
object, objects left).

Examples:
  mjxgrasp reflex --scene box_cup_bottle                       # learned ranking, online updates
  mjxgrasp reflex --scene clutter --seed 3 --rank heuristic --budget 5 --log steps.csv
  mjxgrasp reflex --scene cup --record ep.npz --images frames/  # and one picture per attempt
  mjxgrasp reflex --replay ep.npz --images frames/             # pictures of a recorded episode
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

RANKS = ("learned", "learned_nms", "heuristic", "random")  # mjxgrasp.pipelines.reflex.METHODS
HELP = ("the reflex loop: perceive, rank, grasp, learn from the reinforcement, until the table "
        "is clear")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_scene_arguments

    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", help="scene to clear (mjxgrasp scenes)")
    src.add_argument("--replay", metavar="EP.npz", help="render a recorded episode (--images)")
    add_scene_arguments(parser, scene=False, seed_help="scene seed (clutter layout)")
    parser.add_argument("--run-seed", type=int, default=0,
                        help="image noise and the heuristic/random permutations (default 0)")
    parser.add_argument("--rank", default="learned", choices=RANKS,
                        help="hypothesis order (default learned; learned_nms: the same order "
                             "with grasps near a better or an already tried one suppressed)")
    parser.add_argument("--no-online", action="store_true",
                        help="do not update the learned model from the reinforcements")
    parser.add_argument("--model", metavar="M.npz",
                        help="ranking model (default: the shipped mjxgrasp/data/ranking.npz)")
    parser.add_argument("--budget", type=int, default=10, help="most attempts (default 10)")
    parser.add_argument("--min-primitives", type=int, default=30,
                        help="trigger: fewest primitives seen to act (default 30)")
    parser.add_argument("--log", metavar="STEPS.csv", help="also write the steps here")
    parser.add_argument("--record", metavar="EP.npz",
                        help="save the episode (states included) for --replay")
    parser.add_argument("--images", metavar="DIR", help="write one PNG per attempt here")
    parser.add_argument("--size", default="480x360", help="size of each view, WxH (default 480x360)")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import (at_least, image_size, input_file, output_dir,
                                           output_file, say)

    size = image_size("--size", args.size)
    if args.images:
        output_dir("--images", args.images)
    if args.replay:
        input_file("--replay", args.replay)
        if not args.images:
            raise InputError("--replay needs --images DIR")
        from mjxgrasp.pipelines import reflex

        ep = reflex.load_episode(args.replay)
        paths = reflex.replay_images(ep, args.images, size)
        say(f"wrote {len(paths)} pictures to {args.images}")
        return 0
    from mjxgrasp.scene.catalogue import check_scene

    check_scene(args.scene)
    at_least("--budget", args.budget, 1)
    at_least("--min-primitives", args.min_primitives, 2)
    if args.log:
        output_file("--log", args.log, (".csv",))
    if args.record:
        output_file("--record", args.record, (".npz",))
    model = None
    from mjxgrasp.pipelines import reflex
    from mjxgrasp.reflex import ranking

    if args.rank in ("learned", "learned_nms"):
        model = (ranking.load(input_file("--model", args.model))[0] if args.model
                 else ranking.load_default())
    cfg = reflex.ReflexConfig(budget=args.budget, min_primitives=args.min_primitives)
    from mjxgrasp.commands._common import Stages

    with Stages(args.budget, unit="attempt") as bar:  # at most --budget attempts
        bar.write(",".join(reflex.STEP_COLUMNS))
        bar.note("building the scene ...")

        def show(step):
            bar.write(",".join(str(v) for v in step.row().values()))

        ep = reflex.run(args.scene, args.seed, method=args.rank, model=model,
                        online=not args.no_online, run_seed=args.run_seed, cfg=cfg, on_step=show,
                        on_stage=lambda k, what: bar.stage(what, k + 1))
    say(reflex.summary_line(ep))
    if args.log:
        from mjxgrasp.results import write_csv

        write_csv(args.log, [s.row() for s in ep.steps], reflex.STEP_COLUMNS)
        say(f"wrote {args.log}")
    if args.record:
        reflex.save_episode(args.record, ep)
        say(f"wrote {args.record}")
    if args.images:
        paths = reflex.replay_images(ep, args.images, size)
        say(f"wrote {len(paths)} pictures to {args.images}")
    return 0

