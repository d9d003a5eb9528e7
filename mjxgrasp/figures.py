"""Pictures of executed grasps: one grasp replayed in MuJoCo C and rendered before and after.

`grasp_images(sim, grasps, row, size)` replays grasp `row` step by step with
`mjxgrasp.execute.replay` (the C engine, the protocol and outcome function of
`mjxgrasp evaluate`, so the outcome is the C backend's) and renders two views with
`mujoco.Renderer`:

  before  the last step of the approach (`phases.settle - 1`): the gripper at its target pose,
          before closing or opening;
  after   the last step of the protocol (end of the hold).

Camera: looks at the grasp centre p (after: at the gripper centre wherever it went) along the
finger-plane normal a, levelled, so both fingers are side by side in the image; when a is
nearly vertical it looks along the closing axis instead; elevation -25 deg, 0.45 m away. The
gripper centre marker (site group 4) is drawn as a red dot. Offscreen rendering needs an
OpenGL context: the package sets `MUJOCO_GL=egl` unless it is already set.

Used by `mjxgrasp show` (one grasp to a PNG) and `mjxgrasp.report` (the tested grasps of the
paper's Figs. 9-11).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjxgrasp.types import Grasps, Outcomes

_ELEVATION = -25.0  # deg, camera slightly above the grasp
_DISTANCE = 0.45  # m, camera to the point looked at
_LEVEL_MIN = 0.3  # |a levelled| below this: a is nearly vertical, look along the closing axis


@dataclasses.dataclass(frozen=True)
class GraspImages:
    """Two renderings of one executed grasp and its outcome.

    Fields:
      before: (H, W, 3) uint8, the gripper at its target pose (end of the approach).
      after: (H, W, 3) uint8, the end of the hold.
      outcome: the C replay's `Outcomes`, batch of one (code, held, lifted, opening [m], ...).
    """

    before: np.ndarray
    after: np.ndarray
    outcome: Outcomes


def camera_azimuth(approach: np.ndarray, normal: np.ndarray) -> float:
    """Azimuth [deg] of a camera looking along the finger-plane normal a, levelled (along the
    closing axis a x n when a is nearly vertical). approach n, normal a: (3,) unit."""
    up = np.array([0.0, 0.0, 1.0])
    view = normal - np.dot(normal, up) * up
    if np.linalg.norm(view) < _LEVEL_MIN:
        view = np.cross(normal, approach)
    view = view / np.linalg.norm(view)
    return float(np.degrees(np.arctan2(view[1], view[0])))


def open_renderer(sim, size: tuple[int, int] = (640, 480)):
    """A `mujoco.Renderer` of `size` = (width, height) [px] for `sim`'s model (the offscreen
    buffer enlarged to fit), to pass to several `grasp_images` calls: an OpenGL context costs
    about as much as a replay, so a picture series shares one. Use it as a context manager.

    Raises:
      ValueError: offscreen rendering could not start.
    """
    import mujoco

    w, h = (int(v) for v in size)
    m = sim.mj_model
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, w)
    m.vis.global_.offheight = max(m.vis.global_.offheight, h)
    try:
        return mujoco.Renderer(m, height=h, width=w)
    except mujoco.FatalError as e:
        raise ValueError(f"size {w}x{h}: offscreen rendering failed ({e})") from None


def grasp_images(sim, grasps: Grasps, row: int, size: tuple[int, int] = (640, 480),
                 renderer=None) -> GraspImages:
    """Replay grasp `row` of `grasps` in MuJoCo C and render it before and after (module
    docstring).

    Args:
      sim: `mjxgrasp.sim.model.SimModel` of the scene the grasps were made for.
      grasps: NumPy `Grasps` (M,); row: 0 <= row < M, a valid grasp.
      size: (width, height) of each view [px] (ignored when `renderer` is given).
      renderer: an `open_renderer(sim, size)` to draw with (default: one made and closed here).

    Returns:
      `GraspImages` (before, after: (height, width, 3) uint8; the outcome).

    Raises:
      ValueError: row out of range, a grasp with valid == 0, or offscreen rendering failed.
    """
    import mujoco

    from mjxgrasp.execute import replay

    if not 0 <= row < grasps.m:
        raise ValueError(f"row {row} out of range: {grasps.m} grasps")
    if not bool(np.asarray(grasps.valid)[row]):
        raise ValueError(f"row {row} has valid == 0: its frame is undefined, nothing to show")
    if renderer is None:
        with open_renderer(sim, size) as r:
            return grasp_images(sim, grasps, row, renderer=r)
    cfg = sim.cfg
    before, after = cfg.phases.settle - 1, cfg.n_steps - 1
    rep = replay(sim, grasps, row, keep=(before, after))

    p = np.asarray(grasps.position[row], float)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth = camera_azimuth(np.asarray(grasps.approach[row], float),
                                 np.asarray(grasps.normal[row], float))
    cam.elevation = _ELEVATION
    cam.distance = _DISTANCE
    opt = mujoco.MjvOption()
    opt.sitegroup[4] = True  # the gripper centre marker (touch sites are transparent)
    images = []
    try:
        for step in (before, after):
            cam.lookat[:] = p if step == before else rep.states[step].site("grip_center").xpos
            renderer.update_scene(rep.states[step], camera=cam, scene_option=opt)
            images.append(renderer.render().copy())
    except mujoco.FatalError as e:
        raise ValueError(f"offscreen rendering failed ({e})") from None
    return GraspImages(before=images[0], after=images[1], outcome=rep.outcome)
