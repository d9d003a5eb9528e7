"""Write the mesh and texture files of the example scene `mug_bowl.yaml` (committed; run this
to make them again, the same bytes each time).

    python examples/scenes/make_meshes.py [--out examples/scenes/meshes]

- `mug.obj`: a mug with a handle (`mjxgrasp.scene.meshes.mug`: 8 cm across, 9.5 cm high, 4 mm
  wall, a D-shaped handle with a 4.5 cm gap), OBJ;
- `bowl.stl`: a bowl (`meshes.bowl`: 14 cm across, 5 cm high, 4 mm wall), binary STL;
- `speckle.png`: a 64 x 64 speckled glaze for the bowl, drawn from a seeded numpy Generator
  (`--seed`, default 0), so that its surface has texture for the stereo matcher.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def speckle(seed: int, px: int = 64) -> np.ndarray:
    """(px, px, 3) uint8: a cream glaze with brown speckles."""
    rng = np.random.default_rng(seed)
    img = np.empty((px, px, 3), np.uint8)
    img[:] = (226, 214, 188)
    for _ in range(px * px // 12):
        y, x = rng.integers(0, px, 2)
        r = int(rng.integers(1, 3))
        brown = rng.random() < 0.7
        img[max(0, y - r):y + r, max(0, x - r):x + r] = (96, 62, 40) if brown else (40, 30, 24)
    return img


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "meshes"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import matplotlib.image

    from mjxgrasp.scene import meshes

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mug, bowl = meshes.mug(), meshes.bowl()
    for m in (mug, bowl):
        assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    # OBJ without the header comment trimesh writes (it names the trimesh version)
    text = mug.export(file_type="obj", include_normals=False, include_texture=False)
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    (out / "mug.obj").write_text("\n".join(lines) + "\n")
    bowl.export(str(out / "bowl.stl"), file_type="stl")
    matplotlib.image.imsave(out / "speckle.png", speckle(args.seed), metadata={"Software": None})
    for f in sorted(out.iterdir()):
        print(f"wrote {f} ({f.stat().st_size / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
