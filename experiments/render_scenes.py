"""Preview every scene from the stereo rig: results/scenes/<scene>_<camera>.png.

Usage: MUJOCO_GL=egl python experiments/render_scenes.py [--scenes cup plate] [--seed 0]
       [--cameras left right] [--out results/scenes]

Writes results/scenes/render_scenes.meta.json beside the images (config, versions, commit,
per-scene geom counts and masses).
"""

from __future__ import annotations

import argparse
import pathlib
import sys


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    import mujoco

    matplotlib.use("Agg")
    import matplotlib.image

    from mjxgrasp.results import write_meta
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.scene.objects import object_bodies
    from mjxgrasp.sim.contacts import collision_pairs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=scenes.list_scenes())
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cameras", nargs="*", default=["left"])
    ap.add_argument("--out", default="results/scenes")
    args = ap.parse_args(argv)

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rig = scenes.STEREO
    meta = {"seed": args.seed, "cameras": args.cameras, "rig": rig.__dict__, "scenes": {}}
    for name in args.scenes:
        model = scenes.build_scene(name, seed=args.seed).compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        with mujoco.Renderer(model, height=rig.height, width=rig.width) as r:
            for cam in args.cameras:
                r.update_scene(data, camera=cam)
                img = r.render()
                path = out / f"{name}_{cam}.png"
                matplotlib.image.imsave(path, img)
                print(f"wrote {path}")
        meta["scenes"][name] = {
            "description": scenes.describe(name),
            "ngeom": int(model.ngeom),
            "objects": {model.body(b).name: round(float(model.body_subtreemass[b]), 4)
                        for b in object_bodies(model)[0]},
            "collision_pairs": dict(collision_pairs(model)),
        }
    write_meta(out / "render_scenes", meta)
    return 0


if __name__ == "__main__":
    sys.exit(main())
