"""The first paper end to end, in one place: scene -> stereo primitives -> hypotheses -> physics.

`erg_scene(scene)` renders the scene's stereo pair, extracts the 3D primitives (vision), counts
the hypotheses of all eight cue combinations (Table II), generates the hypotheses of the cue
combinations to test (Table I: gr, gr+pl, gr+col, gr+pl+col by default), executes each distinct
grasp once in simulation and returns everything. `table1_rows` and `table2_rows` turn the result
into the rows of the paper's tables, in both units of SPEC section 4: per hypothesis and per
primitive pair (a pair succeeds if one of its 8 grasps does).

Two success measures are reported (SPEC section 6): `R_g`, the paper's reinforcement (no failure
code fired), and `held`, the stricter physical one (object lifted and still held after the hold).

Stages are imported lazily so that the geometry and the simulator stay usable without the vision
front end (and without OpenCV) where only they are needed.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Sequence

import numpy as np

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.types import CODE_NAMES, R_G, Grasps, Outcomes, Primitives3D

TABLE1_CUES = ("gr", "gr+pl", "gr+col", "gr+pl+col")


@dataclasses.dataclass(frozen=True)
class ErgRun:
    """One scene through the whole first-paper pipeline.

    Fields:
      scene, seed: the scene and its seed.
      primitives: the 3D primitives seen by the stereo rig (world frame).
      counts: Table II, `(cues, pairs, hypotheses)` for all eight cue combinations.
      grasps: cue combination -> its hypotheses (Grasps, numpy).
      outcomes: cue combination -> the outcome of each of its hypotheses (Outcomes, numpy).
      backend: the engine that executed the grasps ('mjx' or 'c').
    """

    scene: str
    seed: int
    primitives: Primitives3D
    counts: list
    grasps: dict
    outcomes: dict
    backend: str


def erg_scene(scene: str, *, seed: int = 0, cues: Sequence[str] = TABLE1_CUES,
              backend: str = "auto", geometry: GeometryConfig | None = None, sim_cfg=None,
              primitives: Primitives3D | None = None, progress: Callable | None = None) -> ErgRun:
    """Run the first paper's pipeline on one scene (see module docstring).

    Args:
      scene: a scene name (`mjxgrasp scenes`).
      seed: scene seed.
      cues: the cue combinations whose hypotheses are executed.
      backend: 'auto', 'mjx' or 'c'.
      geometry: thresholds and EGA constants (`mjxgrasp.config`).
      sim_cfg: simulation protocol (`mjxgrasp.sim.protocol.SimConfig`).
      primitives: skip the vision stage and use these (world frame of the scene).
      progress: `progress(n, total)`, called chunk by chunk (`execute.execute_unique`).
    """
    from mjxgrasp import execute
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.sim.model import build_model

    cfg = geometry or default_config()
    backend = execute.resolve_backend(backend)
    if primitives is None:
        from mjxgrasp.vision.extract import scene_primitives

        primitives, _ = scene_primitives(scene, seed=seed)
    counts = cue_filters.count_table(primitives, cfg)
    grasps = {c: cue_filters.generate(primitives, c, cfg) for c in cues}
    runner = execute.make_runner(build_model(scene, sim_cfg, seed=seed), backend)
    outs = execute.execute_unique(runner, grasps, progress)
    return ErgRun(scene=scene, seed=seed, primitives=primitives, counts=counts, grasps=grasps,
                  outcomes=outs, backend=backend)


def success_by_pair(g: Grasps, ok: np.ndarray) -> tuple[int, int]:
    """(pairs with at least one success, pairs) over unordered primitive pairs of `g`."""
    if g.m == 0:
        return 0, 0
    a, b = np.asarray(g.pair_i), np.asarray(g.pair_j)
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], 1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    hit = np.zeros(len(uniq), bool)
    np.logical_or.at(hit, inv.reshape(-1), np.asarray(ok, bool))
    return int(hit.sum()), int(len(uniq))


def table1_rows(run: ErgRun) -> list[dict]:
    """Table I rows: success per hypothesis and per pair, R_g and held, plus the code histogram."""
    rows = []
    for cues, g in run.grasps.items():
        o: Outcomes = run.outcomes[cues]
        code = np.asarray(o.code)
        executed = np.asarray(o.executed, bool)
        rg = (code == R_G) & executed
        held = np.asarray(o.held, bool) & executed
        pairs_rg, pairs = success_by_pair(g, rg)
        pairs_held, _ = success_by_pair(g, held)
        row = dict(scene=run.scene, seed=run.seed, cues=cues, backend=run.backend, pairs=pairs,
                   hypotheses=g.m, executed=int(executed.sum()), success_rg=int(rg.sum()),
                   success_held=int(held.sum()), pairs_success_rg=pairs_rg,
                   pairs_success_held=pairs_held,
                   lifted=int((np.asarray(o.lifted, bool) & executed).sum()))
        for c, name in CODE_NAMES.items():
            row[f"n_{name}"] = int(((code == c) & executed).sum())
        rows.append(row)
    return rows


def table2_rows(run: ErgRun) -> list[dict]:
    """Table II rows: number of generated hypotheses (and pairs) per cue combination."""
    return [dict(scene=run.scene, seed=run.seed, n_primitives=run.primitives.n, cues=c, pairs=p,
                 hypotheses=h) for c, p, h in run.counts]


def outcome_rows(run: ErgRun) -> list[dict]:
    """One row per executed hypothesis of every tested cue combination."""
    from mjxgrasp.types import EGA_NAMES

    rows = []
    for cues, g in run.grasps.items():
        o = run.outcomes[cues]
        for k in range(g.m):
            rows.append(dict(scene=run.scene, cues=cues, pair_i=int(g.pair_i[k]),
                             pair_j=int(g.pair_j[k]), ega=EGA_NAMES[int(g.ega[k])],
                             code=CODE_NAMES.get(int(o.code[k]), "not_run"),
                             held=bool(o.held[k]), lifted=bool(o.lifted[k]),
                             opening=round(float(o.opening[k]), 6),
                             object=int(o.object_index[k])))
    return rows
