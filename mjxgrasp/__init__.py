"""mjxgrasp: early reactive grasping from stereo primitives, executed in parallel in MuJoCo MJX.

The public API (each function imports what it needs when called, so `import mjxgrasp` stays
cheap):

  load_scene(name, seed)          a scene of the catalogue or a scene file, as a `Scene`
  perceive(scene, seed)           the scene rendered by its stereo rig -> 3D primitives
  hypotheses(primitives, cues)    ERG's grasp hypotheses (EGAs) of a cue filter -> `Grasps`
  evaluate(scene, grasps, engine) the grasps executed in physics -> `Outcomes`
  run_erg / run_ivc / run_reflex  a paper's pipeline on one scene

Load a scene, make hypotheses from its primitives and execute some of them:

>>> import mjxgrasp
>>> cup = mjxgrasp.load_scene("cup")
>>> [p.kind for p in cup.placements]
['cup']
>>> from mjxgrasp.vision import synthetic
>>> prims = synthetic.scene("cup")  # or mjxgrasp.perceive("cup"): rendered and matched
>>> g = mjxgrasp.hypotheses(prims, "gr+pl+col")
>>> g.m > 0
True
>>> out = mjxgrasp.evaluate("cup", g, engine="c", limit=4)
>>> len(out.code)
4

Run the first paper's pipeline on one scene (one cue filter; MuJoCo C):

>>> run = mjxgrasp.run_erg("plate", cues=["gr+pl+col"], engine="c")
>>> sorted(run.outcomes)
['gr+pl+col']

The command line (`mjxgrasp --help`) is built on the same pieces: `mjxgrasp.pipelines` orders
the stages (`mjxgrasp.scene`, `vision`, `erg`, `ivc`, `reflex`, `sim`, `report`); the layering
is tests/test_layers.py.
"""

import os as _os

# MuJoCo picks its OpenGL backend when `mujoco` is first imported. Offscreen EGL works on a
# headless CPU machine (Mesa llvmpipe) and on the GPU machines; set it before any submodule
# imports mujoco, unless the user chose another backend.
_os.environ.setdefault("MUJOCO_GL", "egl")
# JAX takes 75 % of a GPU's memory at its first use unless told otherwise; MuJoCo Warp (the GPU
# engine) allocates beside it, so JAX allocates what it uses (unless the user chose).
_os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

__version__ = "0.1.0"

__all__ = ["load_scene", "perceive", "hypotheses", "evaluate", "run_erg", "run_ivc",
           "run_reflex", "__version__"]


def load_scene(name, seed: int = 0):
    """The `Scene` (object placements, table, rig design) of `name`: a scene of the catalogue
    (`mjxgrasp scenes` lists them) or a scene file FILE.yaml; `seed` picks clutter's layout
    and re-places the fixed scenes' objects (0: as designed).

    Raises `mjxgrasp.errors.InputError` on an unknown name."""
    from mjxgrasp.scene import catalogue

    return catalogue.layout(name, seed=seed)


def perceive(scene, seed: int = 0, **kwargs):
    """The 3D primitives (`Primitives3D`, world frame) of `scene` rendered by its stereo rig
    and matched (`mjxgrasp.vision.extract.scene_primitives`; keyword arguments go there)."""
    from mjxgrasp.vision.extract import scene_primitives

    return scene_primitives(scene, seed, **kwargs)


def hypotheses(primitives, cues: str = "gr+pl+col", geometry=None):
    """ERG's grasp hypotheses (`Grasps`: 8 a pair, `valid` marks the usable ones) of the pairs
    of `primitives` that pass the cue filter `cues` ('none', 'pl', 'col', 'pl+col', 'gr',
    'gr+pl', 'gr+col', 'gr+pl+col'); `geometry`: a `GeometryConfig` (default thresholds)."""
    from mjxgrasp.erg import cues as cue_filters

    return cue_filters.generate(primitives, cues, geometry)


def evaluate(scene, grasps, *, engine: str = "c", seed: int = 0, limit: int | None = None,
             sim_cfg=None):
    """Execute `grasps` in the physics of `scene` (a name, scene file or `MjSpec`) with
    `engine` ('c', 'mjx', 'warp' or 'auto'); the first `limit` grasps only if given.
    Returns their `Outcomes` (reinforcement codes, held, lifted, ...)."""
    import numpy as np

    from mjxgrasp import execute
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.types import take

    if limit is not None:
        grasps = take(grasps, np.arange(min(int(limit), grasps.m)))
    runner = execute.make_runner(build_model(scene, sim_cfg, seed=seed), engine)
    return execute.evaluate(runner, grasps)


def run_erg(scene, *, seed: int = 0, engine: str = "auto", **kwargs):
    """The first paper's pipeline on `scene` (`mjxgrasp.pipelines.erg.erg_scene`; keyword
    arguments go there, e.g. `cues`): an `ErgRun` (primitives, Table II counts, grasps and
    outcomes by cue filter)."""
    from mjxgrasp.pipelines import erg

    return erg.erg_scene(scene, seed=seed, backend=engine, **kwargs)


def run_ivc(scene, *, seed: int = 0, **kwargs):
    """The second paper's pipeline on `scene` (`mjxgrasp.pipelines.ivc.ivc_scene`): contours,
    wireframe, grasp points, ranked planes and their grasps."""
    from mjxgrasp.pipelines import ivc

    return ivc.ivc_scene(scene, seed=seed, **kwargs)


def run_reflex(scene, *, seed: int = 0, **kwargs):
    """One episode of ERG's reflex loop on `scene` (`mjxgrasp.pipelines.reflex.run`):
    perceive, rank, grasp, learn, until the table is clear or the budget is spent."""
    from mjxgrasp.pipelines import reflex

    return reflex.run(scene, seed, **kwargs)
