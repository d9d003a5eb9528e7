"""Pick the fastest MuJoCo Warp settings of a lever sweep that keep the default's agreement.

Reads a `warp_pool.py` table (its --tmp-copy), takes per scene the variant `pool` (the
engine's defaults) as the baseline, keeps the variants whose codes and `held` agree with the
archived C run within `--tol` of the baseline's on every scene, and prints the `full_run.py
--engine warp` arguments of the one with the most grasps per second summed over the scenes
(the time of all scenes' grasps over all their walls), with the table it chose from on stderr.

    python benchmarks/pick_levers.py /tmp/levers.csv     # -> e.g. --nworld 32768 --njmax 256
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict

FLAGS = {"nworld": "--nworld", "njmax": "--njmax", "nconmax": "--nconmax", "box_box": "--box-box"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("table")
    ap.add_argument("--tol", type=float, default=0.0005)
    ap.add_argument("--as", dest="form", choices=("full_run", "variant"), default="full_run",
                    help="print full_run.py's arguments, or a warp_pool.py variant 'best:...'")
    args = ap.parse_args(argv)
    with open(args.table, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["nworld"]]
    by = defaultdict(dict)  # (variant, nworld) -> scene -> row
    for r in rows:
        by[(r["variant"], r["nworld"])][r["scene"]] = r
    scenes = {r["scene"] for r in rows}
    base = {}
    for (v, _), per in by.items():
        if v == "pool":
            for s, r in per.items():
                b = base.setdefault(s, r)
                if float(r["grasps_per_s"]) > float(b["grasps_per_s"]):
                    base[s] = r
    best, best_rate = None, 0.0
    for key, per in sorted(by.items()):
        if set(per) != scenes:
            continue
        ok = all(float(per[s]["code_agree"]) >= float(base[s]["code_agree"]) - args.tol
                 and float(per[s]["held_agree"]) >= float(base[s]["held_agree"]) - args.tol
                 for s in scenes if s in base)
        rate = sum(float(per[s]["grasps"]) for s in scenes) / sum(float(per[s]["wall_s"])
                                                                   for s in scenes)
        print(f"{key[0]:>12} nworld {key[1]:>6}: {rate:9.0f} grasps/s, "
              f"{'kept' if ok else 'agreement lost'}", file=sys.stderr)
        if ok and rate > best_rate:
            best, best_rate = per, rate
    if best is None:
        print("--nworld 16384" if args.form == "full_run" else "best:")
        return 0
    r = next(iter(best.values()))
    opts = dict(kv.split("=", 1) for kv in r["options"].split(";") if "=" in kv)
    print(f"picked {r['variant']} nworld {r['nworld']}: {best_rate:.0f} grasps/s", file=sys.stderr)
    if args.form == "variant":
        kv = [f"nworld={r['nworld']}"] + [f"{k}={opts[k]}" for k in ("njmax", "nconmax")
                                          if k in opts]
        if opts.get("box_box") == "convex":
            kv.append("box_box=1")
        kv += [f"{k}={v}" for k, v in opts.items() if k.startswith("opt.")]
        print("best:" + ",".join(kv))
        return 0
    out = [f"--nworld {r['nworld']}"]
    for k in ("njmax", "nconmax"):
        if k in opts:
            out.append(f"{FLAGS[k]} {opts[k]}")
    if opts.get("box_box") in ("convex", "primitive"):
        out.append(f"--box-box {opts['box_box']}")
    out += [f"--opt {k[4:]}={v}" for k, v in opts.items() if k.startswith("opt.")]
    print(" ".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
