"""`mjxgrasp primitives`: stereo images (rendered scene or your own pair) -> 3D primitives (.npz).

Examples:
  mjxgrasp primitives --scene cup --out P.npz --plot P.png
  mjxgrasp primitives --left L.png --right R.png --calib C.yaml --out P.npz

For a scene, positions are in the MuJoCo world frame and the viewpoint is the left camera
centre; object_id comes from the rendered segmentation. For your own images, positions are in
the left camera frame (OpenCV: x right, y down, z forward, metres), viewpoint zeros and
object_id -1. A rendered scene's P.npz also records `scene` and `seed` (`mjxgrasp.io`), so
that `mjxgrasp hypotheses` can stamp its grasp CSV with them. The calibration is OpenCV
FileStorage YAML with K1, D1, K2, D2, R, T, image_width, image_height (see
mjxgrasp.rig).
"""

from __future__ import annotations

import argparse

from mjxgrasp.errors import InputError, MissingInput

HELP = "3D spatial primitives from a rendered scene or a calibrated stereo pair (.npz, optional Fig. 1 plot)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mjxgrasp.commands._common import add_source_arguments

    add_source_arguments(parser)
    parser.add_argument("--out", metavar="P.npz", required=True, help="write the primitives here")
    parser.add_argument("--plot", metavar="F.png", help="also draw a Fig. 1 style figure")
    parser.add_argument("--width", type=int, default=640, help="render width for --scene (default 640)")
    parser.add_argument("--height", type=int, default=480, help="render height for --scene (default 480)")
    parser.add_argument("--max-depth", type=float, default=None,
                        help="farthest depth searched, m (default 2 for --scene, 5 for your own pair)")
    parser.add_argument("--min-depth", type=float, default=None,
                        help="nearest depth searched, m (default 0.2 for --scene, 0.1 for your own pair)")


def read_rgb(path: str):
    """Read an image file as RGB; InputError for unreadable or grayscale files."""
    import os

    import cv2

    if not os.path.exists(path):
        raise MissingInput(f"no image file {path!r}")
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise InputError(f"cannot read image {path!r} (empty or not an image)")
    if img.ndim == 2 or img.shape[2] == 1:
        raise InputError(f"image {path!r} is grayscale: a colour image is needed for the colour modality")
    return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)


MIN_IMAGE_PX = 64  # smaller renders hold too few contour pixels for a primitive


def run(args: argparse.Namespace) -> int:
    from mjxgrasp.commands._common import IMAGE_SUFFIXES, check_source, output_file, say

    check_source(args)
    for name in ("width", "height"):
        if getattr(args, name) < MIN_IMAGE_PX:
            raise InputError(f"--{name} must be >= {MIN_IMAGE_PX} px, got {getattr(args, name)}")
    for name in ("min_depth", "max_depth"):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise InputError(f"--{name.replace('_', '-')} must be > 0 m, got {v}")
    output_file("--out", args.out, (".npz",))
    if args.plot:
        output_file("--plot", args.plot, IMAGE_SUFFIXES)

    from mjxgrasp import io
    from mjxgrasp.vision import extract
    from mjxgrasp.rig import StereoRig
    from mjxgrasp.vision.stereo import StereoParams

    base = extract.SCENE_STEREO if args.scene else StereoParams()
    from mjxgrasp.errors import user_input

    with user_input():  # the class's check of --min-depth < --max-depth
        stereo = StereoParams(
            min_depth=base.min_depth if args.min_depth is None else args.min_depth,
            max_depth=base.max_depth if args.max_depth is None else args.max_depth,
        )
    if args.scene:
        prims, ex = extract.scene_primitives(args.scene, seed=args.seed, width=args.width,
                                             height=args.height, stereo=stereo)
        left_img, right_img, camera_frame = ex["frame"].left, ex["frame"].right, False
    else:
        rig = StereoRig.from_yaml(args.calib)
        left_img, right_img = read_rgb(args.left), read_rgb(args.right)
        prims, ex = extract.extract_3d(left_img, right_img, rig, stereo=stereo, return_details=True)
        camera_frame = True
    if args.plot:
        from mjxgrasp.results import atomic_output
        from mjxgrasp.vision.plot import figure_1

        with atomic_output(args.plot) as tmp:
            figure_1(tmp, left_img, prims, ex["left2d"], right_img, ex["right2d"],
                     camera_frame=camera_frame, title=args.scene or args.left,
                     fmt=args.plot.rsplit(".", 1)[-1].lower())
    if args.scene:  # the scene and seed, so that the grasps made from them can be checked
        io.save_primitives(args.out, prims, scene=args.scene, seed=args.seed)
    else:
        io.save_primitives(args.out, prims)
    rej = ex["matches"].rejected
    say(f"{prims.n} 3D primitives from {len(ex['left2d'].xy)} left / {len(ex['right2d'].xy)} right "
        f"2D primitives (rejected: {rej}) -> {args.out}")
    return 0
