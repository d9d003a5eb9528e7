"""`mjxgrasp scenes`: list the scenes, show one (objects, masses, geoms, collision pairs), or
check a scene file.

  mjxgrasp scenes                                     # the built-in scenes
  mjxgrasp scenes cup --xml cup.xml                   # one scene; its MJCF
  mjxgrasp scenes --check my_scene.yaml               # validate a scene file, print its objects
                                                      # and write my_scene.preview.png
  mjxgrasp scenes --check my_scene.yaml --preview p.png --max-parts 8

`--check` prints, per object, its size, mass, volume and convex part count (and whether the
parts came from the decomposition cache), what was done to it beyond the file's words (a
repair, meshes joined, turned outward, several components, a decomposition that ran out of
time and collides as its hull: `scenefile.ObjectReport`), then renders a preview beside
the file (or to --preview): the left camera's view as the vision stage sees it, and beside it the same view
of what collides, each convex part in its own colour. Every check runs before anything is
written: a bad file writes nothing.
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError

HELP = ("list the scenes, show one scene's objects, masses and collision pairs (--xml saves "
        "it), or check a scene file (--check FILE.yaml)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_scene_arguments

    parser.add_argument("name", nargs="?", help="a scene to show: a name or FILE.yaml (default: "
                        "list all scenes)")
    add_scene_arguments(parser, scene=False)
    parser.add_argument("--xml", metavar="PATH", help="write the scene's MJCF to PATH")
    parser.add_argument("--check", metavar="FILE.yaml",
                        help="validate a scene file, list its objects and render a preview")
    parser.add_argument("--preview", metavar="OUT.png",
                        help="where --check writes its preview (default: FILE.preview.png "
                             "beside the scene file)")
    parser.add_argument("--max-parts", type=int, default=None,
                        help="--check: cap of convex parts per object (default: the file's, 16)")


def preview_path(scene_file: str) -> str:
    """The default preview of a scene file: `<stem>.preview.png` beside it."""
    from pathlib import Path

    p = Path(scene_file)
    return str(p.with_name(f"{p.stem}.preview.png"))


def check(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import Stages, at_least, input_file, output_file

    input_file("--check", args.check)
    if not args.check.lower().endswith((".yaml", ".yml")):  # = scene.catalogue.SCENE_FILE_SUFFIXES
        raise InputError(f"--check {args.check!r}: a scene file must end in .yaml or .yml")
    at_least("--max-parts", args.max_parts, 1)
    out = output_file("--preview", args.preview or preview_path(args.check), (".png",))
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    with Stages(5) as bar:  # the imports alone take seconds: the bar is up before them
        return _check(args, out, bar)


def _check(args, out: str, bar) -> int:
    from mjxgrasp.commands._common import say

    bar.stage("importing MuJoCo and the mesh tools")
    from mjxgrasp.errors import user_input
    from mjxgrasp.sim import import_mjx
    from mjxgrasp.sim.contacts import collision_pairs
    from mjxgrasp.scene import scenefile, catalogue as scenes

    bar.stage("reading the scene file and its meshes (convex parts: decomposed or cached)")
    with user_input():  # what is wrong in the scene file (or its meshes) is the user's to fix
        sf = scenefile.load(args.check, max_parts=args.max_parts)
        s = scenefile.layout(args.check, seed=args.seed, max_parts=args.max_parts)
    bar.stage("compiling the scene")
    spec = scenes.build_layout(s)
    model = spec.compile()
    bar.stage("checking that MJX takes it (importing JAX)")
    import_mjx().put_model(model)  # MJX accepts it (raises on a collision it cannot do)
    bar.write(f"{sf.name}: {sf.description} ({sf.path}, sha256 {sf.digest[:12]})")
    rig = "calibrated (fixed cameras)" if s.cameras else (
        f"built-in design, distance {scenes.rig_poses(s)['distance']:.3f} m")
    bar.write(f"  table {2 * s.table.half[0]:g} x {2 * s.table.half[1]:g} m; rig {rig}; "
              f"geoms {model.ngeom}, meshes {model.nmesh}")
    cols = ("object", "size x y z [cm]", "mass [g]", "volume [cm3]", "parts", "pose", "source")
    rows = []
    for r, p in zip(sf.reports, s.placements):
        parts = ("1 (convex)" if r.parts == 1 and r.convex else
                 f"{r.parts}" + (" cached" if r.cached else "")
                 + (f", {100 * r.volume_kept:.0f} % hull volume kept" if r.volume_kept < 0.995
                    else ""))
        pose = r.placement if r.placement != "drop" else (
            f"dropped -> x {p.xy[0]:+.3f} y {p.xy[1]:+.3f} yaw "
            f"{__import__('math').degrees(p.yaw):+.0f} deg")
        rows.append((r.name, " x ".join(f"{100 * v:.1f}" for v in r.size), f"{1000 * r.mass:.0f}",
                     f"{1e6 * r.volume:.1f}", parts, pose, r.source))
    widths = [max(len(c), *(len(row[i]) for row in rows)) for i, c in enumerate(cols)]
    bar.write("  " + "  ".join(c.ljust(w) for c, w in zip(cols, widths)))
    for row in rows:
        bar.write("  " + "  ".join(v.ljust(w) for v, w in zip(row, widths)))
    for r in sf.reports:
        if r.repaired:
            bar.write(f"  {r.name}: {r.repaired}; volume {1e6 * r.volume:.1f} cm3 after")
        for note in r.notes:
            bar.write(f"  {r.name}: {note}")
    pairs = collision_pairs(model)
    bar.write("  collision pairs: " + ", ".join(f"{k} {v}" for k, v in sorted(pairs.items())))
    bar.stage("rendering the preview")
    write_preview(model, out)
    say(f"wrote {out}")
    return 0


def write_preview(model, path: str, size=(640, 480)) -> None:
    """Left camera view | the same view of what collides (each collision geom of an object in
    its own colour, the visual-only meshes hidden)."""
    import colorsys
    import copy

    import matplotlib.image
    import mujoco
    import numpy as np

    from mjxgrasp.results import atomic_output
    from mjxgrasp.scene.objects import GROUP_COLLISION, object_bodies
    from mjxgrasp.vision.render import StereoRenderer

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with StereoRenderer(model, *size, multisamples=4) as r:
        seen = r.render_rgb(data, "left")
    m2 = copy.copy(model)
    ids = set(object_bodies(m2)[0])
    hidden = 5  # a group neither view draws
    k = 0
    for g in range(m2.ngeom):
        if m2.geom_bodyid[g] not in ids:
            continue
        if m2.geom_contype[g] | m2.geom_conaffinity[g]:
            m2.geom_rgba[g] = (*colorsys.hsv_to_rgb((0.618 * k) % 1.0, 0.65, 0.95), 1.0)
            m2.geom_matid[g] = -1
            m2.geom_group[g] = GROUP_COLLISION
            k += 1
        else:
            m2.geom_group[g] = hidden
    group = [1, 0, 0, 0, 0, 0]
    group[GROUP_COLLISION] = 1
    with StereoRenderer(m2, *size, multisamples=4, geomgroup=tuple(group)) as r:
        parts = r.render_rgb(data, "left")
    gap = np.full((size[1], 6, 3), 255, np.uint8)
    with atomic_output(path) as tmp:
        matplotlib.image.imsave(tmp, np.hstack([seen, gap, parts]), format="png")


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import output_file
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.scene.objects import object_bodies
    from mjxgrasp.sim.contacts import collision_pairs

    if args.check:
        if args.name or args.xml:
            raise InputError("--check FILE.yaml takes no scene name and no --xml")
        return check(args)
    if args.preview or args.max_parts is not None:
        raise InputError("--preview and --max-parts go with --check FILE.yaml")
    if args.name is None:
        for name in scenes.list_scenes():
            print(scenes.describe(name))
        if args.xml:
            raise InputError("--xml needs a scene name")
        return 0
    scenes.check_scene(args.name)
    if args.xml:
        output_file("--xml", args.xml, (".xml",))
    spec = scenes.build_scene(args.name, seed=args.seed)
    model = spec.compile()
    s = scenes.layout(args.name, seed=args.seed)
    print(f"{s.name}: {s.description}")
    print(f"  geoms {model.ngeom}, bodies {model.nbody}, meshes {model.nmesh}, "
          f"rig distance {scenes.rig_poses(s)['distance']:.3f} m")
    for bid in object_bodies(model)[0]:
        ng = int(model.body_geomnum[bid])
        print(f"  {model.body(bid).name:<20s} mass {model.body_subtreemass[bid]:.3f} kg, {ng} geoms")
    pairs = collision_pairs(model)
    print("  collision pairs: " + ", ".join(f"{k} {v}" for k, v in sorted(pairs.items())))
    if args.xml:
        for path in scenes.save_xml(spec, args.xml):
            print(f"  wrote {path}")
    return 0
