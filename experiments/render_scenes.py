"""Preview every scene from the stereo rig: results/scenes/<scene>_<camera>.png.

Usage: MUJOCO_GL=egl python experiments/render_scenes.py [--scenes cup plate] [--seed 0]
       [--cameras left right] [--out results/scenes]

Writes results/scenes/render_scenes.meta.json beside the images (config, versions, commit,
per-scene geom counts and masses).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys

os.environ.setdefault("MUJOCO_GL", "egl")


def _git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    import mujoco
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.image

    from mjxgrasp.sim import scenes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=scenes.list_scenes())
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cameras", nargs="*", default=["left"])
    ap.add_argument("--out", default="results/scenes")
    args = ap.parse_args(argv)

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rig = scenes.STEREO
    meta = {
        "script": "experiments/render_scenes.py",
        "argv": sys.argv[1:] if argv is None else argv,
        "config": {"seed": args.seed, "cameras": args.cameras, "rig": rig.__dict__},
        "versions": {"mujoco": mujoco.__version__, "numpy": np.__version__,
                     "python": platform.python_version()},
        "git_commit": _git_commit(),
        "scenes": {},
    }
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
            "objects": {b: round(float(model.body_subtreemass[model.body(b).id]), 4)
                        for b in scenes.object_bodies(model)},
            "collision_pairs": dict(scenes.collision_pairs(model)),
        }
    (out / "render_scenes.meta.json").write_text(json.dumps(meta, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
