"""Pictures of executed grasps: one grasp replayed in MuJoCo C and rendered before and after, and
the report's tested grasps (the paper's Figs. 9-11).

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
OpenGL context: the package sets `MUJOCO_GL=egl` unless it is already set. Used by
`mjxgrasp show` (one grasp to a PNG), the reflex loop's episode pictures and the report:

Tested grasps (`grasp_figures`). Per scene, one run is chosen (`choose_run`): the lowest seed,
and the grouped cue combination whose outcome rows hold the most distinct codes (ties: the
order gr, gr+pl, gr+col, gr+pl+col). From its rows (`choose_examples`): the first R_g grasp
that is also held (else the first R_g) and the first grasp of every failure code present, in
code order. Each outcome row carries its grasp's pose (x, y, z, roll, pitch, yaw, delta and
the frame nx..az, written exactly by `pipelines.erg.outcome_rows`), so the grasp is rebuilt
from its row alone (`execute.grasps_of_rows`) and replayed as above (0.2-0.5 s a grasp at
320 x 240); the caption gives the replayed code and, where it differs, the recorded one (an
MJX run can differ from the C replay on a few grasps in a hundred, see
results/erg/agreement.csv). Rows without the pose columns (outcomes.csv written before rows
carried them) get no pictures and the page says so (`experiments/erg_tables.py --from-full`
rewrites them from the full-run archives).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from html import escape
from pathlib import Path

import numpy as np

from mjxgrasp.erg.cues import TABLE1_CUES
from mjxgrasp.report.tables import Results, ordered, outcome_blocks
from mjxgrasp.results import atomic_output
from mjxgrasp.types import CODE_NAMES, EXECUTED_CODES, R_G, R_NOT_RUN, Grasps, Outcomes

_ELEVATION = -25.0  # deg, camera slightly above the grasp
_DISTANCE = 0.45  # m, camera to the point looked at
_LEVEL_MIN = 0.3  # |a levelled| below this: a is nearly vertical, look along the closing axis
_FAILURES = tuple(CODE_NAMES[c] for c in EXECUTED_CODES if c != R_G)
FIGURE_DIR = "report"  # figures go to d/report/, linked relatively from d/report.html
IMAGE_SIZE = (320, 240)  # px, each view of a tested grasp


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


# -- the report's tested grasps -------------------------------------------------------------


def choose_examples(codes: Sequence[str], held: Sequence[bool]) -> list[int]:
    """Positions within one run's rows to picture: the first held R_g (else the first R_g),
    then the first of each failure code present, in code order."""
    codes = list(codes)
    picks = []
    rg = [k for k, c in enumerate(codes) if c == "R_g"]
    if rg:
        held_rg = [k for k in rg if held[k]]
        picks.append((held_rg or rg)[0])
    for c in _FAILURES:
        if c in codes:
            picks.append(codes.index(c))
    return picks


def choose_run(scene: str, blocks: dict, outcomes: Sequence[dict]) -> tuple | None:
    """(seed, cues) of the run pictured for `scene` (module docstring), or None."""
    keys = [k for k in blocks if k[0] == scene and k[2] in TABLE1_CUES and blocks[k]]
    if not keys:
        return None
    seed = min(k[1] for k in keys)

    def variety(cues):
        return len({outcomes[i]["code"] for i in blocks[(scene, seed, cues)]}
                   - {CODE_NAMES[R_NOT_RUN]})

    cues = sorted((k[2] for k in keys if k[1] == seed),
                  key=lambda c: (-variety(c), TABLE1_CUES.index(c)))
    return seed, cues[0]


def save_grasp_image(images, path: Path, gap: int = 4) -> Path:
    """before | after side by side, `gap` white pixels apart, as PNG."""
    import matplotlib.image as mpimg

    h = images.before.shape[0]
    sep = np.full((h, gap, 3), 255, np.uint8)
    with atomic_output(path) as tmp:
        mpimg.imsave(tmp, np.concatenate([images.before, sep, images.after], axis=1),
                     format="png")
    return path


@dataclasses.dataclass(frozen=True)
class GraspFigure:
    """One pictured grasp: relative image path, its caption, the scene."""

    scene: str
    rel: str
    caption: str


def grasp_figures(res: Results, size=IMAGE_SIZE,
                  log: Callable[[str], None] = lambda s: None,
                  fig_dir: Path | None = None) -> tuple[list, list]:
    """Render the tested grasps of every scene (module docstring) into `fig_dir` (default
    `d/report`), linked as `<fig_dir's name>/grasp_....png` from a page beside it.

    Returns:
      figures: [GraspFigure], scene by scene.
      notes: [str], one per scene pictured or not (where from, how long, or why not).
    """
    from mjxgrasp.execute import grasps_of_rows
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.scene.catalogue import find_scene

    fig_dir = Path(fig_dir) if fig_dir is not None else res.root / FIGURE_DIR
    blocks, unresolved = outcome_blocks(res.outcomes, res.table1)
    backend = {(r["scene"], r["seed"], r["cues"]): r["backend"] for r in res.table1}
    figs, notes = [], []
    for scene in ordered(r["scene"] for r in res.table1):
        if scene in unresolved:
            notes.append(f"{scene}: no pictures: {unresolved[scene]}")
            continue
        run = choose_run(scene, blocks, res.outcomes)
        if run is None:
            notes.append(f"{scene}: no pictures: no outcome rows of a grouped cue combination")
            continue
        seed, cues = run
        try:  # a scene file's runs are named by its stem: find the file
            find_scene(scene, [res.root])
        except ValueError as e:
            notes.append(f"{scene}: no pictures: {e}")
            continue
        rows = [res.outcomes[i] for i in blocks[(scene, seed, cues)]]
        picks = choose_examples([r["code"] for r in rows], [bool(r["held"]) for r in rows])
        try:  # the rows carry their grasps
            g = grasps_of_rows([rows[k] for k in picks])
        except ValueError as e:
            notes.append(f"{scene}: no pictures: outcomes.csv {e}")
            continue
        sim = build_model(find_scene(scene, [res.root]), seed=int(seed))
        t1 = time.perf_counter()
        with open_renderer(sim, size) as renderer:
            shots = [grasp_images(sim, g, i, renderer=renderer) for i in range(g.m)]
        for k, shot in zip(picks, shots):
            r = rows[k]
            code = CODE_NAMES[int(shot.outcome.code[0])]
            rel = f"{fig_dir.name}/grasp_{scene}_s{seed}_{cues.replace('+', '-')}_{k}.png"
            save_grasp_image(shot, fig_dir.parent / rel)
            obj = int(shot.outcome.object_index[0])
            cap = (f"<b>{_h(r['ega'])} {_h(code)}</b>, {_h(cues)} hypothesis {k}, pair "
                   f"({r['pair_i']}, {r['pair_j']}); held {bool(shot.outcome.held[0])}, "
                   f"opening {100 * float(shot.outcome.opening[0]):.1f} cm"
                   + (f", lifted {_h(sim.object_names[obj])}" if obj >= 0 else ""))
            if code != r["code"]:
                cap += (f' <span class="note">(recorded: {_h(r["code"])}, '
                        f'{_h(backend.get((scene, seed, cues), "?"))})</span>')
            figs.append(GraspFigure(scene=scene, rel=rel, caption=cap))
        t_img = time.perf_counter() - t1
        notes.append(f"{scene}: seed {seed}, {cues}: {len(picks)} grasps from their outcome "
                     f"rows, replayed and rendered in {t_img:.1f} s")
        log(f"report: {scene} seed {seed} {cues}: {len(picks)} grasp images "
            f"({t_img:.1f} s replay and rendering)")
    return figs, notes


def _h(x) -> str:
    return escape(str(x))
