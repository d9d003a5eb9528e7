"""Benchmark: a scene file of 5 mesh objects -> compiled MjModel, cold (no decomposition
cache) and warm (cached), with the convex parts per object (CPU).

Usage: python benchmarks/scene_build.py [--repeats 3] [--drop] [--out results/bench/scene_build.csv]

The scene (written to a temporary folder): four concave meshes made by `mjxgrasp.scene.meshes`
(the example mug and bowl, a smaller mug, a deep bowl) and one convex mesh (a 64-sided
trimesh cylinder), placed explicitly (`--drop`: all dropped and settled in physics instead).
A build is `scenes.build_scene(FILE.yaml).compile()` in a fresh state: the in-process caches
of the scene file, its layout and the footprints are cleared first, so a warm build re-reads
the YAML and the meshes, reads the parts from the disk cache, checks overlaps and compiles.
Cold: the cache folder ($MJXGRASP_CACHE) is a new empty temporary folder. Goal: a warm build
under 5 s.

Times: wall and process CPU time (time.process_time: all threads of the process; CoACD runs
threads, so a cold build's CPU time can exceed its wall time). The machine is shared: wall
times include waiting for the CPU (the 1-minute load average is in every row); the CPU
times are the better measure of the work done.
Writes results/bench/scene_build.csv (phase, object, faces, parts, wall_s, cpu_s,
loadavg_1min): one 'cold' and one 'warm' (median of --repeats) row for the whole build, and one
'parts' row per object (its CoACD CPU time in the cold build), plus its .meta.json.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ("phase", "object", "faces", "parts", "wall_s", "cpu_s", "loadavg_1min")
GOAL_S = 5.0


def write_scene(folder: Path, drop: bool) -> Path:
    import trimesh

    from mjxgrasp.scene import meshes

    shapes = {
        "mug": meshes.mug(),
        "bowl": meshes.bowl(),
        "small_mug": meshes.mug(radius=0.033, height=0.08, handle=(0.022, 0.066), reach=0.026),
        "deep_bowl": meshes.bowl(radius=0.05, height=0.06),
        "can": trimesh.creation.cylinder(radius=0.033, height=0.12, sections=64),
    }
    poses = {"mug": [-0.12, 0.06, 0], "bowl": [0.06, 0.07, 0], "small_mug": [-0.12, -0.08, 90],
             "deep_bowl": [0.06, -0.09, 0], "can": [0.2, 0.0, 0]}
    lines = ["description: benchmark scene of five meshes", "objects:"]
    for name, m in shapes.items():
        m.export(str(folder / f"{name}.stl"))
        pose = "drop" if drop else str(poses[name])
        lines.append(f"  - {{name: {name}, mesh: {name}.stl, density: 1500, pose: {pose}}}")
    lines.append("placement: {region: [0.5, 0.4]}")
    f = folder / "five_meshes.yaml"
    f.write_text("\n".join(lines) + "\n")
    return f


def build(path: Path) -> tuple[float, float, object]:
    from mjxgrasp.scene import objects, scenefile, catalogue as scenes

    scenefile._load.cache_clear()
    scenefile._layout.cache_clear()
    objects.footprint_rect.cache_clear()
    w0, c0 = time.perf_counter(), time.process_time()
    model = scenes.build_scene(path).compile()
    return time.perf_counter() - w0, time.process_time() - c0, model


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--drop", action="store_true", help="drop every object (settled in physics)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "scene_build.csv"))
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    from mjxgrasp.results import write_csv, write_meta
    from mjxgrasp.scene import scenefile

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["MJXGRASP_CACHE"] = str(tmp / "cache")  # cold: nothing cached yet
        path = write_scene(tmp, args.drop)
        wall, cpu, model = build(path)
        reports = scenefile.load(path).reports
        load = lambda: round(os.getloadavg()[0], 2)  # noqa: E731
        total = sum(r.parts for r in reports)
        rows.append(dict(phase="cold", object="(scene)", faces=sum(r.faces for r in reports),
                         parts=total, wall_s=round(wall, 3), cpu_s=round(cpu, 3),
                         loadavg_1min=load()))
        for r in reports:
            rows.append(dict(phase="parts", object=r.name, faces=r.faces, parts=r.parts,
                             wall_s="", cpu_s=round(r.decompose_cpu_s, 3), loadavg_1min=load()))
        warm = [build(path)[:2] for _ in range(args.repeats)]
        assert all(r.cached for r in scenefile.load(path).reports if r.faces and not r.convex)
        rows.insert(1, dict(phase="warm", object="(scene)", faces=rows[0]["faces"], parts=total,
                            wall_s=round(statistics.median(w for w, _ in warm), 3),
                            cpu_s=round(statistics.median(c for _, c in warm), 3),
                            loadavg_1min=load()))
    write_csv(args.out, rows, COLUMNS)
    from importlib.metadata import version

    write_meta(args.out, {"script": "benchmarks/scene_build.py", "repeats": args.repeats,
                          "trimesh": version("trimesh"), "coacd": version("coacd"),
                          "drop": args.drop, "goal_warm_s": GOAL_S, "ngeom": model.ngeom,
                          "nmesh": model.nmesh, "cpu_count": os.cpu_count()})
    print(f"{'phase':<6} {'object':<10} {'faces':>6} {'parts':>5} {'wall s':>7} {'cpu s':>7} "
          f"{'load':>5}")
    for r in rows:
        print(f"{r['phase']:<6} {r['object']:<10} {r['faces']:>6} {r['parts']:>5} "
              f"{r['wall_s']!s:>7} {r['cpu_s']!s:>7} {r['loadavg_1min']:>5}")
    w = rows[1]["wall_s"]
    print(f"warm build {w:.2f} s wall, {rows[1]['cpu_s']:.2f} s CPU: goal < {GOAL_S:g} s "
          f"{'met' if w < GOAL_S else 'NOT met'} (wall on a shared machine; see the load column)")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
