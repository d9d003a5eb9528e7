"""Depth error of the 3D primitives on a real, calibrated stereo pair with ground truth.

Usage: python experiments/real_pair.py [--out results/vision/real_pair.csv]

Data: Middlebury 2014 "Motorcycle" (Scharstein et al., GCPR 2014), as shipped inside the
scikit-image wheel (`skimage.data.stereo_motorcycle()`: rectified, down-sampled 4x to 741 x 500,
ground-truth disparity; no download at run time). Calibration as published for the down-sampled
images in that function's docstring (from the Middlebury calib.txt, divided by 4): focal length
994.978 px, principal point (311.193, 254.877) px, principal point x offset of the right camera
(doffs) 31.086 px, baseline 193.001 mm. Ground-truth depth `Z = f * B / (d + doffs)`.

The primitives' depth (z in the left camera frame) is compared with the ground truth at the
primitive's pixel in two ways: `pixel` (the disparity at the rounded pixel) and `foreground`
(the largest disparity in the 3x3 neighbourhood, i.e. the nearest surface, as for the rendered
scenes: an edge pixel borders two surfaces and an occluding edge belongs to the nearer one).
Pixels without ground truth (inf in the map) are left out. Stereo search range 1-10 m (generic,
not taken from the ground truth). Writes a CSV row per reference, a Fig. 1 style plot
(results/vision/real_pair.png) and the sidecar `real_pair.meta.json`.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import importlib.metadata
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Published calibration of the 4x down-sampled Middlebury 2014 Motorcycle pair
# (skimage.data.stereo_motorcycle docstring; Middlebury calib.txt / 4).
F_PX, CX, CY, DOFFS_PX, BASELINE_M = 994.978, 311.193, 254.877, 31.086, 0.193001

COLUMNS = ("reference", "n_2d_left", "n_2d_right", "n_3d", "n_with_gt", "median_abs_depth_err_mm",
           "median_rel_depth_err", "p90_abs_depth_err_mm", "share_rel_err_over_5pct", "median_disparity_err_px",
           "gt_depth_min_m", "gt_depth_max_m", "seconds")


def motorcycle_rig():
    import numpy as np

    from mjxgrasp.rig import StereoRig

    K1 = np.array([[F_PX, 0, CX], [0, F_PX, CY], [0, 0, 1.0]])
    K2 = K1.copy()
    K2[0, 2] += DOFFS_PX
    # right camera BASELINE_M along +x of the left one: X2 = X1 - (B, 0, 0)
    return StereoRig(K1, np.zeros(5), K2, np.zeros(5), np.eye(3), [-BASELINE_M, 0.0, 0.0], (741, 500))


def main(argv: list[str] | None = None) -> int:
    import numpy as np
    import skimage.data

    from mjxgrasp.results import write_meta
    from mjxgrasp.vision.extract import _window, extract_3d
    from mjxgrasp.vision.plot import figure_1
    from mjxgrasp.vision.primitives import PrimitiveParams
    from mjxgrasp.vision.stereo import StereoParams

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "results/vision/real_pair.csv"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)

    left, right, disp = skimage.data.stereo_motorcycle()
    rig = motorcycle_rig()
    if rig.image_size != (left.shape[1], left.shape[0]):
        raise ValueError(f"unexpected image size {left.shape}")
    stereo = StereoParams(min_depth=1.0, max_depth=10.0)
    t0 = time.perf_counter()
    prims, det = extract_3d(left, right, rig, stereo=stereo, return_details=True)
    secs = time.perf_counter() - t0
    z = prims.position[:, 2]
    d_est = det["matches"].disparity  # rectified disparity = d + doffs here (zero-disparity rectification)
    gt = np.where(np.isfinite(disp), disp, -np.inf).astype(np.float64)
    h, w = gt.shape
    xy = np.rint(prims.xy).astype(int)
    refs = {
        "pixel": gt[np.clip(xy[:, 1], 0, h - 1), np.clip(xy[:, 0], 0, w - 1)],
        "foreground": _window(gt, prims.xy, 1).max(axis=1),
    }
    rows = []
    for name, d_gt in refs.items():
        ok = np.isfinite(d_gt)
        z_gt = F_PX * BASELINE_M / (d_gt[ok] + DOFFS_PX)
        err = np.abs(z[ok] - z_gt)
        rows.append({
            "reference": name, "n_2d_left": len(det["left2d"].xy), "n_2d_right": len(det["right2d"].xy),
            "n_3d": prims.n, "n_with_gt": int(ok.sum()),
            "median_abs_depth_err_mm": round(float(np.median(err) * 1e3), 2),
            "median_rel_depth_err": round(float(np.median(err / z_gt)), 5),
            "p90_abs_depth_err_mm": round(float(np.percentile(err, 90) * 1e3), 2),
            "share_rel_err_over_5pct": round(float(np.mean(err / z_gt > 0.05)), 4),
            "median_disparity_err_px": round(float(np.median(np.abs(d_est[ok] - (d_gt[ok] + DOFFS_PX)))), 3),
            "gt_depth_min_m": round(float(z_gt.min()), 3), "gt_depth_max_m": round(float(z_gt.max()), 3),
            "seconds": round(secs, 2),
        })
        print(", ".join(f"{k}={rows[-1][k]}" for k in COLUMNS), flush=True)
    with open(out, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=COLUMNS)
        wr.writeheader()
        wr.writerows(rows)
    figure_1(out.with_suffix(".png"), left, prims, det["left2d"], right, det["right2d"], camera_frame=True,
             title=f"Middlebury 2014 Motorcycle (skimage, 741x500): {prims.n} 3D primitives, median depth "
                   f"error {rows[1]['median_abs_depth_err_mm']:.0f} mm at {rows[1]['gt_depth_min_m']:.1f}-"
                   f"{rows[1]['gt_depth_max_m']:.1f} m")
    write_meta(out, {
        "data": "skimage.data.stereo_motorcycle (Middlebury 2014 Motorcycle, 4x down-sampled)",
        "scikit-image": importlib.metadata.version("scikit-image"),
        "calibration": {"f_px": F_PX, "cx": CX, "cy": CY, "doffs_px": DOFFS_PX, "baseline_m": BASELINE_M},
        "primitives": dataclasses.asdict(PrimitiveParams()), "stereo": dataclasses.asdict(stereo),
    })
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
