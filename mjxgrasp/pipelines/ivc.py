"""The second paper end to end on one stereo frame: images -> ranked planes -> grasps.

`ivc_frame(left, right, rig)` runs the stages of IVC Fig. 1 (d-h) in order, each from its own
module, and returns every intermediate result with the time each stage took:

  segment      the table plane, the attention's fixation (`ivc.attention`) and the
               figure-ground segmentation of the fixated object (`ivc.segment`)
  contours     Canny contours inside the object mask, left and right (`ivc.contours`)
  wireframe    DTW stereo contour matching -> sparse 3D wireframe (`ivc.wireframe`)
  grasp_points shape context of the matched contours -> SVM grasp-point probability per
               10 x 10 px patch, read at every wireframe point (`ivc.shape_context`, `ivc.svm`)
  planes       seeded RANSAC plane search ranked by the support of eq. (1), the planes that
               coincide with the table dropped (`ivc.planes`)
  grasps       the best planes as EGA-type grasps (`ivc.grasps`)

`ivc_scene(scene)` renders a scene of `mjxgrasp.scene.catalogue` and runs `ivc_frame` on it. What
the pipeline perceives comes from the two images only: the object is the attention's most
salient region standing above the table (`ivc.attention`), unless a fixation pixel is given;
nothing reads the simulator's object poses (the rendered depth and segmentation are for
evaluation only). The scene's world frame gives the direction of gravity (z up, as a robot's
head kinematics would), which `ivc.attention` uses to measure the table's height. A rendered
image has no sensor noise, so `ivc_scene` adds Gaussian noise of `noise` grey levels (default
`vision.extract.SEED_NOISE`, 2 of 255, the first paper's noise for seeded scenes) to both
images, drawn from a Generator seeded by (scene seed, run seed); the run seed also seeds the
plane search, so every run draws its own randomness and the same seeds give the same result.
Executing the grasps is the execution stage's job (`mjxgrasp.execute`), done by the command
and the experiments.

Input to the grasp-point model: "the projection of this wireframe in one of the images" (IVC
sec. 3): the left-image samples of the matched contours, each contour in its sample order
(only samples that gave a 3D point), so texture contours without a stereo partner do not vote.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.ivc import contours as contours_mod
from mjxgrasp.ivc import grasps as grasps_mod
from mjxgrasp.ivc import planes as planes_mod
from mjxgrasp.ivc import segment as segment_mod
from mjxgrasp.ivc import wireframe as wireframe_mod
from mjxgrasp.rig import StereoRig

STAGES = ("segment", "contours", "wireframe", "grasp_points", "planes", "grasps")


@dataclasses.dataclass(frozen=True)
class IvcParams:
    """Settings of every stage (each stage's own frozen config) and of the frame.

    Fields:
      segment, contours, wireframe, planes, grasps: the stage configs.
      strategy: seeding of the plane search ('proposed', 'random', 'longest_first').
      min_prob: a probability-map patch is a seed candidate (local maximum) at or above this.
        0.1 (issue 27; was 0.5): the paper seeds at "local maxima from the classification
        result" with no threshold; at 0.5 the SVM's maps on objects unlike its training set
        (the held-out generated scenes, `scene.generated`) left 13 of 60 design scenes with
        no seed at all and so no plane; 0.1 only drops the flat near-zero background. Chosen
        on the design split only.
      min_points: fewest wireframe points the plane search is run on.
    """

    segment: segment_mod.SegmentParams = dataclasses.field(
        default_factory=segment_mod.SegmentParams)
    contours: contours_mod.ContourParams = dataclasses.field(
        default_factory=contours_mod.ContourParams)
    wireframe: wireframe_mod.WireframeParams = dataclasses.field(
        default_factory=wireframe_mod.WireframeParams)
    planes: planes_mod.PlaneConfig = dataclasses.field(default_factory=planes_mod.PlaneConfig)
    grasps: grasps_mod.GraspConfig = dataclasses.field(default_factory=grasps_mod.GraspConfig)
    strategy: str = "proposed"
    min_prob: float = 0.1
    min_points: int = 20

    def __post_init__(self):
        if self.strategy not in planes_mod.STRATEGIES:
            raise ValueError(f"unknown seeding strategy {self.strategy!r}; "
                             f"valid: {', '.join(planes_mod.STRATEGIES)}")


@dataclasses.dataclass(frozen=True, eq=False)
class IvcResult:
    """One frame through the second paper's pipeline (fields: the stages' outputs).

    Fields:
      segmentation: `ivc.segment.Segmentation`.
      left_contours, right_contours: `ivc.contours.Contours`.
      wireframe: `ivc.wireframe.Wireframe` (P points).
      prob_map: (Hp, Wp) grasp-point probability per patch.
      point_prob: (P,) P(p_j) of every wireframe point.
      is_local_max: (P,) bool, the point lies in a local-maximum patch (proposed seeds).
      planes: `ivc.planes.Planes`, best first.
      grasps: `mjxgrasp.types.Grasps`, one per plane (the first `grasps.max_grasps`).
      seconds: {stage: wall seconds} (module docstring's stages).
      cpu_seconds: {stage: CPU seconds of the process, all its threads}.
    """

    segmentation: object
    left_contours: object
    right_contours: object
    wireframe: object
    prob_map: np.ndarray
    point_prob: np.ndarray
    is_local_max: np.ndarray
    planes: object
    grasps: object
    seconds: dict
    cpu_seconds: dict


def up_of(seg, rig: StereoRig, up=None):
    """The direction away from the table in the rig's world frame: `up` if given, else the
    normal of the table plane the segmentation fitted (it points to the camera side), else
    None (unknown: no plane is ruled out as unreachable)."""
    if up is not None:
        return np.asarray(up, float)
    plane = np.asarray(seg.plane, float)
    if np.all(np.isfinite(plane)):
        return rig.rotate_to_world(plane[:3][None])[0]
    return None


STAGES = ("segment", "contours", "wireframe", "grasp_points", "planes", "grasps")  # in order


def ivc_frame(left, right, rig: StereoRig, *, model=None, fixation=None,
              params: IvcParams | None = None, seed: int = 0, up=None,
              on_stage=None) -> IvcResult:
    """Run the second paper on one calibrated stereo pair (module docstring).

    Args:
      left, right: (H, W, 3) uint8 RGB images of `rig`.
      rig: the calibrated stereo rig (`mjxgrasp.rig.StereoRig`).
      model: grasp-point model (`ivc.svm.GraspPointModel`; default: the shipped one).
      fixation: (2,) left-image pixel of the object to grasp (default: the attention's
        fixation, `ivc.attention`).
      params: `IvcParams`.
      seed: seed of the plane search's RANSAC (and of the random seeding strategy).
      up: (3,) direction away from the table in the rig's world frame: the table's height is
        measured along it (`ivc.attention`) and it rules out planes reachable only from below
        (`ivc.grasps`); default: unknown (the table plane is then fitted to dense
        disparities, which needs a textured table, and its normal is used as up).
      on_stage: called with each stage's name (`STAGES`) as it starts (progress).
    Raises:
      InputError: no object, no contours, no contour matches, or too few wireframe points
        (what the images hold).
    """
    from mjxgrasp.ivc import svm

    p = params or IvcParams()
    model = model or svm.load_default_model()
    t, cpu = {}, {}

    def timed(stage, fn, *a, **k):
        if on_stage is not None and stage not in t:
            on_stage(stage)
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn(*a, **k)
        t[stage] = t.get(stage, 0.0) + time.perf_counter() - t0
        cpu[stage] = cpu.get(stage, 0.0) + time.process_time() - c0
        return out

    seg = timed("segment", segment_mod.segment, left, right, rig, fixation=fixation,
                params=p.segment, up=up)
    def contours(image, mask, side):
        try:
            return contours_mod.extract_contours(image, mask, p.contours)
        except InputError as e:  # the image has no contour there
            raise InputError(f"{side} image, inside the object's {side} mask: {e}") from None

    lc = timed("contours", contours, left, seg.mask, "left")
    rc = timed("contours", contours, right, seg.right_mask, "right")
    wf = timed("wireframe", wireframe_mod.match_contours, lc, rc, rig, p.wireframe,
               disparity_range=seg.disparity_range)
    if wf.n < p.min_points:
        raise InputError(f"the stereo wireframe has {wf.n} points, fewer than the {p.min_points} "
                         "a plane search needs (no contour matches?)")

    def grasp_points():
        h, w = left.shape[:2]
        polys = [wf.xy[wf.contour == c] for c in np.unique(wf.contour)]
        polys = [q for q in polys if len(q) >= 2]
        prob_map = np.asarray(svm.grasp_probability(model, polys, (h, w)))
        patch = model.features.patch_px
        point_prob = svm.probability_at(prob_map, wf.xy, patch)
        rcs, _ = svm.local_maxima(prob_map, min_prob=p.min_prob, patch_px=patch)
        cell = np.floor(wf.xy / patch).astype(np.int64)
        peaks = {(int(r), int(c)) for r, c in rcs}
        is_max = np.array([(int(y), int(x)) in peaks for x, y in cell], bool)
        return prob_map, point_prob, is_max

    prob_map, point_prob, is_max = timed("grasp_points", grasp_points)
    planes = timed("planes", planes_mod.find_planes, wf.points, wf.contour, point_prob, is_max,
                   np.random.default_rng(seed), strategy=p.strategy, cfg=p.planes,
                   support=table_in_world(seg, rig), viewpoint=rig.left_centre_world)
    grasps = timed("grasps", grasps_mod.plane_grasps, planes, p.grasps, up=up_of(seg, rig, up))
    return IvcResult(segmentation=seg, left_contours=lc, right_contours=rc, wireframe=wf,
                     prob_map=prob_map, point_prob=point_prob, is_local_max=is_max,
                     planes=planes, grasps=grasps, seconds=t, cpu_seconds=cpu)


def table_in_world(seg, rig: StereoRig) -> np.ndarray:
    """(4,) the segmentation's table plane (n, d), n . X + d = 0, in the rig's world frame (the
    wireframe's frame); NaN when there is none."""
    pl = np.asarray(seg.plane, np.float64)
    if not np.all(np.isfinite(pl)):
        return np.full(4, np.nan)
    n = rig.rotate_to_world(pl[:3][None])[0]
    return np.r_[n, pl[3] - n @ rig.T_world_left[:3, 3]]


def noisy_frame(frame, sigma: float, seed: int, run_seed: int):
    """The rendered frame with Gaussian image noise of `sigma` grey levels on both images, from
    a Generator seeded by (seed, run_seed) (module docstring)."""
    from mjxgrasp.vision.extract import add_image_noise

    if sigma <= 0:
        return frame
    rng = np.random.default_rng([int(seed), int(run_seed), 7])
    return dataclasses.replace(frame, left=add_image_noise(frame.left, sigma, rng),
                               right=add_image_noise(frame.right, sigma, rng))


def ivc_scene(scene: str, *, seed: int = 0, model=None, params: IvcParams | None = None,
              run_seed: int = 0, fixation=None, noise: float | None = None, rendered=None,
              on_stage=None):
    """Render `scene` and run `ivc_frame` on it (module docstring).

    Args:
      scene, seed: the scene of `mjxgrasp.scene.catalogue` and its seed.
      model, params: as `ivc_frame`.
      run_seed: seeds the image noise (with `seed`) and the plane search.
      fixation: (2,) left-image pixel of the object (default: the attention's).
      noise: image noise std in grey levels (default `vision.extract.SEED_NOISE`).
      rendered: (frame, rig, MjModel, MjData) of `vision.render.render_scene(scene, seed)`,
        to render a scene once for many runs.
      on_stage: as `ivc_frame`'s, and first with 'render' (unless `rendered` is given).
    Returns:
      (IvcResult, extras) with extras `frame` (the StereoFrame the pipeline saw, noise
      included; its depth and segmentation are ground truth for evaluation), `rig`, `model`,
      `data`, `target` (name of the object most of the segmented mask shows in the rendered
      segmentation: evaluation only, None if the mask shows none).
    """
    from mjxgrasp.vision.extract import SEED_NOISE
    from mjxgrasp.vision.render import render_scene

    if rendered is None and on_stage is not None:
        on_stage("render")
    frame, rig, mj_model, data = rendered if rendered is not None else render_scene(scene, seed)
    frame = noisy_frame(frame, SEED_NOISE if noise is None else float(noise), seed, run_seed)
    res = ivc_frame(frame.left, frame.right, rig, model=model, fixation=fixation, params=params,
                    seed=run_seed, up=(0.0, 0.0, 1.0),  # the scenes' world: z up
                    on_stage=on_stage)
    return res, {"frame": frame, "rig": rig, "model": mj_model, "data": data,
                 "target": target_of(frame, res.segmentation.mask)}


def target_of(frame, mask) -> str | None:
    """Evaluation only: the object that most of `mask` shows in the rendered segmentation."""
    ids = frame.seg_left[np.asarray(mask, bool)]
    ids = ids[ids >= 0]
    if ids.size == 0:
        return None
    return frame.object_names[int(np.bincount(ids).argmax())]
