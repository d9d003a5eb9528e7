"""A real calibrated stereo pair through the user's path: PNGs + OpenCV YAML -> `mjxgrasp primitives`.

Data: Middlebury 2014 "Motorcycle" as shipped inside the scikit-image wheel (741 x 500, rectified,
with ground-truth disparity; no download). Calibration as published in
`skimage.data.stereo_motorcycle`'s docstring (Middlebury calib.txt / 4). The oracle is the
dataset's ground-truth disparity: depth = f * B / (d + doffs).
"""

import cv2
import numpy as np
import skimage.data

from mjxgrasp.cli import main
from mjxgrasp.io import load_primitives
from mjxgrasp.rig import StereoRig

F_PX, CX, CY, DOFFS_PX, BASELINE_M = 994.978, 311.193, 254.877, 31.086, 0.193001


def test_motorcycle_depth_against_ground_truth(tmp_path):
    left, right, disp = skimage.data.stereo_motorcycle()
    cv2.imwrite(str(tmp_path / "L.png"), cv2.cvtColor(left, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(tmp_path / "R.png"), cv2.cvtColor(right, cv2.COLOR_RGB2BGR))
    K1 = np.array([[F_PX, 0, CX], [0, F_PX, CY], [0, 0, 1.0]])
    K2 = K1.copy()
    K2[0, 2] += DOFFS_PX
    StereoRig(K1, np.zeros(5), K2, np.zeros(5), np.eye(3), [-BASELINE_M, 0.0, 0.0],
              (left.shape[1], left.shape[0])).to_yaml(tmp_path / "calib.yaml")
    rc = main(["primitives", "--left", str(tmp_path / "L.png"), "--right", str(tmp_path / "R.png"),
               "--calib", str(tmp_path / "calib.yaml"), "--out", str(tmp_path / "P.npz"),
               "--min-depth", "1", "--max-depth", "10"])
    assert rc == 0
    p = load_primitives(tmp_path / "P.npz")
    assert p.n > 1000
    np.testing.assert_array_equal(p.viewpoint, 0.0)  # left camera frame
    # ground truth at the nearest surface of the 3x3 neighbourhood (an edge borders two surfaces)
    gt = np.where(np.isfinite(disp), disp, -np.inf)
    xy = np.rint(p.xy).astype(int)
    h, w = gt.shape
    best = np.full(p.n, -np.inf)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            best = np.maximum(best, gt[np.clip(xy[:, 1] + dy, 0, h - 1), np.clip(xy[:, 0] + dx, 0, w - 1)])
    ok = np.isfinite(best)
    assert ok.mean() > 0.9
    z_gt = F_PX * BASELINE_M / (best[ok] + DOFFS_PX)
    rel = np.abs(p.position[ok, 2] - z_gt) / z_gt
    assert np.median(rel) < 0.01, np.median(rel)  # measured 0.33 %
    assert np.mean(rel > 0.05) < 0.10, np.mean(rel > 0.05)  # measured 4 %
