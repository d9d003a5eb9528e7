"""`mjxgrasp scenes`: list the scenes, or show one (objects, masses, geoms, collision pairs)."""

from __future__ import annotations

import argparse

HELP = "list the scenes, or show one scene's objects, masses and collision pairs (--xml saves it)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", help="a scene to show (default: list all scenes)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (clutter layout; pose jitter of the fixed scenes for seed > 0)")
    parser.add_argument("--xml", metavar="PATH", help="write the scene's MJCF to PATH")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import output_file
    from mjxgrasp.sim import scenes
    from mjxgrasp.sim.objects import object_bodies

    if args.name is None:
        for name in scenes.list_scenes():
            print(scenes.describe(name))
        if args.xml:
            raise ValueError("--xml needs a scene name")
        return 0
    if args.xml:
        output_file("--xml", args.xml, (".xml",))
    spec = scenes.build_scene(args.name, seed=args.seed)
    model = spec.compile()
    s = scenes.layout(args.name, seed=args.seed)
    print(f"{args.name}: {s.description}")
    print(f"  geoms {model.ngeom}, bodies {model.nbody}, meshes {model.nmesh}, "
          f"rig distance {scenes.rig_poses(s)['distance']:.3f} m")
    for bid in object_bodies(model)[0]:
        ng = int(model.body_geomnum[bid])
        print(f"  {model.body(bid).name:<20s} mass {model.body_subtreemass[bid]:.3f} kg, {ng} geoms")
    pairs = scenes.collision_pairs(model)
    print("  collision pairs: " + ", ".join(f"{k} {v}" for k, v in sorted(pairs.items())))
    if args.xml:
        for path in scenes.save_xml(spec, args.xml):
            print(f"  wrote {path}")
    return 0
