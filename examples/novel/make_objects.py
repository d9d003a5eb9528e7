"""Novel objects: kinds the shipped models never saw, their meshes and their scene files.

The shipped ranking model (`mjxgrasp/data/ranking.npz`) was trained on seeded clutter of the
built-in catalog (`mjxgrasp.scene.objects.CATALOG`: cup, knife, cereal box, bottle, puncher,
canister, magnifier box; plates and tape rolls held out), the IVC grasp-point SVM on the
`ivc/` families. None of the kinds below is in that catalog (`KINDS`,
`tests/scripts/test_novel.py`):

  mug      three mugs with handles (`mjxgrasp.scene.meshes.mug`): an espresso cup (6.4 cm across,
           6.5 cm high, small D handle), a tall mug (9 x 12 cm, long D handle) and a wide low
           one (9 x 7 cm, a short loop high on the wall). The nearest to a training kind: the
           catalog's cup is a hollow 8 x 9.5 cm cylinder with a handle too (`NEAR_TRAINING`).
  bowl     two bowls (`meshes.bowl`): 11 cm across and 4.5 cm deep, 15 cm across and 4 cm deep.
  torus    two rings lying flat: 10.4 cm across with a 2.4 cm tube, 10.6 cm with a 3.6 cm tube.
  bracket  an angle bracket standing on one leg (7 cm and 5 cm legs, 6 mm steel, 3 cm wide)
           and a flat L of wood (10 x 6 cm legs, 2.5 cm wide, 1.8 cm thick).
  blob     three irregular blobs: an icosphere (2 subdivisions, 320 faces) pushed in and out by
           ten seeded Gaussian bumps (star-shaped, with dents), on a random ellipsoid of
           semi-axes 3.2-4.2, 2.8-3.6 and 2.4-3 cm, its lowest fifth cut flat (a round blob
           rolls off the table).
  drill    a drill-like shape: the silhouette of a cordless drill (battery base, slanted
           handle, motor housing, chuck) 19 cm long and 17 cm high, extruded 4.5 cm thick,
           standing on its battery.
A spray bottle is left out: a round body with a neck is the training catalog's bottle, and
its trigger head would need a boolean union (trimesh's engines are not installed).

Every mesh is a closed, consistently wound surface built face by face (no booleans), a few
hundred faces with visible facets (their shading edges are what the stereo primitives see),
written as OBJ without trimesh's header comment: the same `--seed`, the same bytes.

Scene files (YAML, `mjxgrasp.scene.scenefile`): `<name>.yaml`, one object dropped near the
table's centre, and `clutter_<i>.yaml` (i < `--clutter`), 3-5 objects drawn without
replacement from the set by `numpy.random.default_rng([seed, i])` (again until their bounding
boxes cover at most 30 % of the region, and again until every object comes to rest for scene
seeds 0-2: a drop can find no room, `drops_ok`), dropped in a 40 x 30 cm region (the built-in
clutter's). A scene's `--seed` re-draws where its objects fall.

    python examples/novel/make_objects.py [--out examples/novel] [--seed 0] [--clutter 6]
        [--check-seeds 3]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from mjxgrasp.scene.procedural import blob, obj_text, prism, torus, triangulate  # noqa: F401

HERE = Path(__file__).resolve().parent
KINDS = ("mug", "bowl", "torus", "bracket", "blob", "drill")
NEAR_TRAINING = {"mug": "cup"}  # novel kind -> the training kind it most resembles
CLUTTER_SCENES = 6
CHECK_SEEDS = 3  # scene seeds whose drops a clutter scene must survive (the experiment's)


# ---------------------------------------------------------------- meshes, face by face
# the makers are the procedural generator's (`mjxgrasp.scene.procedural`)


DRILL_SILHOUETTE = (  # (x, z) [m], counter-clockwise: battery, handle, housing, chuck
    (0.000, 0.000), (0.090, 0.000), (0.090, 0.032), (0.066, 0.032), (0.074, 0.118),
    (0.150, 0.118), (0.150, 0.128), (0.190, 0.128), (0.190, 0.158), (0.150, 0.158),
    (0.150, 0.168), (0.010, 0.168), (0.000, 0.150), (0.000, 0.118), (0.036, 0.118),
    (0.030, 0.032), (0.000, 0.032))


def objects(seed: int = 0) -> dict:
    """{name: (kind, trimesh.Trimesh, scene-file keys)} of the novel set (module docstring).
    `seed` draws the blobs."""
    from mjxgrasp.scene import meshes

    rng = np.random.default_rng([seed, 17])
    ceramic = dict(density=2400, friction=0.6)
    out = {
        "mug_espresso": ("mug", meshes.mug(radius=0.032, wall=0.004, height=0.065, floor=0.006,
                                           handle=(0.020, 0.048), reach=0.022, bar=0.004),
                         dict(ceramic, color=[0.86, 0.86, 0.83])),
        "mug_tall": ("mug", meshes.mug(radius=0.045, wall=0.005, height=0.12, floor=0.008,
                                       handle=(0.025, 0.100), reach=0.035, bar=0.006),
                     dict(ceramic, color=[0.12, 0.55, 0.28])),
        "mug_loop": ("mug", meshes.mug(radius=0.045, wall=0.004, height=0.07, floor=0.006,
                                       handle=(0.040, 0.060), reach=0.018, bar=0.004),
                     dict(ceramic, color=[0.80, 0.12, 0.10])),
        "bowl_small": ("bowl", meshes.bowl(radius=0.055, height=0.045, wall=0.004, foot=0.028),
                       dict(ceramic, color=[0.30, 0.70, 0.85])),
        "bowl_wide": ("bowl", meshes.bowl(radius=0.075, height=0.04, wall=0.004, foot=0.04),
                      dict(ceramic, color=[0.85, 0.68, 0.20])),
        "torus_thin": ("torus", torus(0.040, 0.012),
                       dict(density=1100, friction=0.8, color=[0.55, 0.30, 0.65])),
        "torus_thick": ("torus", torus(0.035, 0.018),
                        dict(density=400, friction=0.8, color=[0.16, 0.36, 0.72])),
        "bracket_angle": ("bracket", prism([(0, 0), (0.07, 0), (0.07, 0.006), (0.006, 0.006),
                                            (0.006, 0.05), (0, 0.05)], 0.03, "xzy"),
                          dict(density=7800, friction=0.5, color=[0.70, 0.72, 0.75])),
        "bracket_flat": ("bracket", prism([(0, 0), (0.10, 0), (0.10, 0.025), (0.025, 0.025),
                                           (0.025, 0.06), (0, 0.06)], 0.018, "xyz"),
                         dict(density=600, friction=0.7, color=[0.85, 0.55, 0.25])),
    }
    for i in range(3):
        out[f"blob_{i}"] = ("blob", blob(rng),
                            dict(density=1000, friction=0.7,
                                 color=[[0.80, 0.40, 0.50], [0.45, 0.60, 0.20],
                                        [0.90, 0.80, 0.55]][i]))
    out["drill"] = ("drill", prism(DRILL_SILHOUETTE, 0.045, "xzy"),
                    dict(density=600, friction=0.7, color=[0.10, 0.45, 0.35]))
    return out


# ---------------------------------------------------------------- scene files


def _entry(name: str, keys: dict) -> str:
    lines = [f"  - name: {name}", f"    mesh: meshes/{name}.obj"]
    lines += [f"    {k}: {v}" for k, v in keys.items()]
    lines.append("    pose: drop")
    return "\n".join(lines)


def scene_text(names: list[str], keys: dict, description: str, region, seed: int) -> str:
    head = ["# Novel objects (examples/novel/make_objects.py; do not edit, run it again).",
            f"description: {json.dumps(description)}", "objects:"]
    body = [_entry(n, keys[n]) for n in names]
    tail = ["placement:", f"  seed: {seed}", f"  region: [{region[0]}, {region[1]}]"]
    return "\n".join(head + body + tail) + "\n"


CLUTTER_REGION = (0.40, 0.30)  # m, the built-in clutter's
_CLUTTER_FILL = 0.3  # most share of the region the objects' bounding boxes may cover


def clutter_draws(footprint: dict, seed: int, i: int):
    """Candidate object sets of clutter scene i (module docstring), in the order drawn: 3-5
    names whose bounding boxes (`footprint`: name -> x y area [m^2]) cover at most
    `_CLUTTER_FILL` of the region."""
    rng = np.random.default_rng([seed, i])
    limit = _CLUTTER_FILL * CLUTTER_REGION[0] * CLUTTER_REGION[1]
    while True:
        k = int(rng.integers(3, 6))
        names = [str(n) for n in rng.choice(sorted(footprint), size=k, replace=False)]
        if sum(footprint[n] for n in names) <= limit:
            yield names


def drops_ok(path: Path, seeds: int) -> bool:
    """Whether every object of the scene file comes to rest on the table for scene seeds
    0..seeds-1 (`scenefile.layout`: the drop finds room and the simulation settles)."""
    from mjxgrasp.scene import scenefile

    try:
        for s in range(seeds):
            scenefile.layout(str(path), seed=s)
    except ValueError:
        return False
    return True


def write(out: Path, seed: int = 0, clutter: int = CLUTTER_SCENES,
          check_seeds: int = CHECK_SEEDS) -> list[Path]:
    """Write the meshes and the scene files under `out`; returns the paths written. A clutter
    draw whose objects do not all come to rest for scene seeds 0..check_seeds-1 is replaced
    by the next draw (`drops_ok`; 0: no check)."""
    out = Path(out)
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    objs = objects(seed)
    written = []
    for name, (_, mesh, _) in objs.items():
        if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
            raise ValueError(f"{name}: the mesh is not closed and outward")
        p = out / "meshes" / f"{name}.obj"
        p.write_text(obj_text(mesh))
        written.append(p)
    keys = {n: k for n, (_, _, k) in objs.items()}
    for name, (kind, _, _) in objs.items():
        p = out / f"{name}.yaml"
        p.write_text(scene_text([name], keys, f"novel object: {name} ({kind})", (0.30, 0.24),
                                seed))
        written.append(p)
    footprint = {n: float(np.prod(m.extents[:2])) for n, (_, m, _) in objs.items()}
    for i in range(clutter):
        p = out / f"clutter_{i}.yaml"
        for names in clutter_draws(footprint, seed, i):
            p.write_text(scene_text(names, keys, f"novel clutter {i}: {', '.join(names)}",
                                    CLUTTER_REGION, seed))
            if check_seeds <= 0 or drops_ok(p, check_seeds):
                break
        written.append(p)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clutter", type=int, default=CLUTTER_SCENES)
    ap.add_argument("--check-seeds", type=int, default=CHECK_SEEDS,
                    help="scene seeds whose drops each clutter scene must survive (0: none)")
    args = ap.parse_args(argv)
    paths = write(Path(args.out), args.seed, args.clutter, args.check_seeds)
    total = sum(p.stat().st_size for p in paths)
    print(f"wrote {len(paths)} files under {args.out} ({total / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
