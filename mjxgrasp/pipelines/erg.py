"""The first paper end to end, in one place: scene -> stereo primitives -> hypotheses -> physics.

`erg_scene(scene)` renders the scene's stereo pair, extracts the 3D primitives (vision), counts
the hypotheses of all eight cue combinations (Table II), generates the hypotheses of the cue
combinations to test, executes each distinct grasp once in simulation and returns everything.
By default the four grouped combinations of the paper's Table I are executed
(`erg.cues.TABLE1_CUES`); `cues=erg.cues.CUES` executes every hypothesis of all eight (the
ungrouped set of a scene holds every other set's hypotheses, so de-duplicated that is one pass
over it: about 1.2 M grasps over the four scenes).
With `cluster=` (a Dask client) the grasps run in MuJoCo C on its workers
(`mjxgrasp.cluster`), through the same de-duplication and the same checkpoint.

`table1_rows` and `table2_rows` turn the result into the rows of the paper's tables, in both
units of docs/readings.md sec. 4, each rate with its Wilson 95 % interval and the paper's rate beside it:
  per hypothesis  R_g (or held) over executed grasps;
  per pair        a primitive pair succeeds if one of its 8 grasps does (the paper's Table I
                  counts pairs: its "tested" is its Table II count / 8);
  best EGA        per pair, if only one EGA type were tried: the type with the most successful
                  pairs (`best_ega`) and its rate.

Two success measures (docs/readings.md sec. 6): `R_g`, the paper's reinforcement (no failure code fired
by the end of the dwell: decided before the lift, so an R_g may still drop the object and end
closed on nothing), and `held`, the stricter physical one and a subset of R_g (R_g and the
object lifted and still held after the hold). `lifted` counts grasps that ended with an object
in the gripper whatever the code (e.g. an R_fe whose open-loop approach went on and still
lifted it), among those whose lift was measured: a failure the engine's early exit stopped
before the lift (`run --full`; the tables without it run every grasp through) counts as not
lifted, and its outcomes.csv row leaves `lifted` and `opening` empty (`sim.outcomes`,
"Measured or not").

The paper's Tables I and II are read from `mjxgrasp/data/erg_paper.csv` (`paper_reference`).

Stages are imported lazily so that the geometry and the simulator stay usable without the vision
front end (and without OpenCV) where only they are needed. This is the one module of `erg/`
that executes grasps (through `mjxgrasp.execute`); the geometry modules beside it (relations,
grouping, egas, cues) import no simulator.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.erg.cues import CUES, TABLE1_CUES
from mjxgrasp.errors import InputError
from mjxgrasp.stats import wilson
from mjxgrasp.types import (CODE_NAMES, EGA_NAMES, EXECUTED_CODES, R_G, Grasps, Outcomes,
                            Primitives3D)

PAPER_CSV = Path(__file__).resolve().parent.parent / "data" / "erg_paper.csv"
FULL_FORMAT, FULL_VERSION = "mjxgrasp.erg.full_run", 1  # the header of a `save_full` archive


@dataclasses.dataclass(frozen=True)
class ErgRun:
    """One scene through the whole first-paper pipeline.

    Fields:
      scene, seed: the scene and its seed.
      primitives: the 3D primitives seen by the stereo rig (world frame).
      counts: Table II, `(cues, pairs, hypotheses)` for all eight cue combinations.
      grasps: cue combination -> its hypotheses (Grasps, numpy).
      outcomes: cue combination -> the outcome of each of its hypotheses (Outcomes, numpy).
      backend: the engine that executed the grasps (its registered name).
      seconds: wall time of the execution stage [s].
      executed: number of distinct grasps simulated.
      resumed: how many of them came from a checkpoint (run before `seconds` started).
      representative: the rule that picked the grouped combinations' pairs
        (`erg.cues.REPRESENTATIVES`; 'centre' everywhere but the tables of the rule before).
    """

    scene: str
    seed: int
    primitives: Primitives3D
    counts: list
    grasps: dict
    outcomes: dict
    backend: str
    seconds: float = 0.0
    executed: int = 0
    resumed: int = 0
    representative: str = "centre"


def erg_scene(scene: str, *, seed: int = 0, cues: Sequence[str] = TABLE1_CUES,
              backend: str = "auto", geometry: GeometryConfig | None = None, sim_cfg=None,
              primitives: Primitives3D | None = None, progress: Callable | None = None,
              early_exit: bool | None = None, checkpoint=None, vision_noise: float | None = None,
              sample_pairs: int | None = None, cluster=None, chunk: int | None = None,
              nthread: int | None = None, representative: str = "centre") -> ErgRun:
    """Run the first paper's pipeline on one scene (see module docstring).

    Args:
      scene: a scene name (`mjxgrasp scenes`) or scene file (its stem names the run).
      seed: scene seed (clutter layout; small pose jitter and image noise of the fixed scenes
        for seed > 0, see `mjxgrasp.scene.catalogue` and `mjxgrasp.vision.extract`).
      cues: the cue combinations whose hypotheses are executed.
      backend: 'auto' or a registered engine (`mjxgrasp.sim.engines`).
      geometry: thresholds and EGA constants (`mjxgrasp.config`).
      sim_cfg: simulation protocol (`mjxgrasp.sim.protocol.SimConfig`).
      primitives: skip the vision stage and use these (world frame of the scene).
      progress: `progress(n, total)`, called chunk by chunk (`execute.execute_unique`).
      early_exit: stop grasps decided by an early contact (`execute.make_runner`; None: the
        engine's default, on in C).
      checkpoint: file that makes the execution resumable (`execute.execute_unique`).
      vision_noise: image noise sigma of the vision stage (default: its own, 0 at seed 0).
      sample_pairs: execute, of each ungrouped combination with more qualifying pairs, a random
        sample of this many pairs (all 8 hypotheses each; seeded by `seed`): an estimate of its
        rates at a fraction of the cost (Table I's `pairs` / `executed` then count the sample).
      cluster: a `distributed.Client`: the grasps run in MuJoCo C on its workers, chunk by
        chunk (`mjxgrasp.cluster.ClusterRunner`; same outcomes, same checkpoint).
      chunk: grasps per chunk (`execute.make_runner`; on a cluster: per task, default 256).
      nthread: C threads (of the local runner, default all cores; or of each task on the
        cluster, default 1).
      representative: the grouped combinations' rule (`erg.cues.REPRESENTATIVES`).
    Raises:
      ValueError: `cluster` with backend 'mjx'.
    """
    import time

    from mjxgrasp import execute
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.sim.model import build_model

    cfg = geometry or default_config()
    backend = "c" if cluster is not None and backend == "auto" else execute.resolve_backend(backend)
    if cluster is not None and backend != "c":
        raise ValueError(f"a cluster runs MuJoCo C on its workers, not {backend}")
    from mjxgrasp.scene.catalogue import build_scene, scene_label
    from mjxgrasp.sim.protocol import SimConfig

    # the scene's name becomes its spec here, once: the cameras see it, the physics runs it
    # (a cluster's workers build their own from the name)
    spec = (build_scene(scene, seed=seed, table_contacts=(sim_cfg or SimConfig()).table_contacts)
            if primitives is None or cluster is None else None)
    if primitives is None:
        from mjxgrasp.vision.extract import scene_primitives

        kw = {} if vision_noise is None else {"noise": vision_noise}
        primitives, _ = scene_primitives(spec, seed=seed, **kw)
    counts = cue_filters.count_table(primitives, cfg)
    grasps = {c: cue_filters.generate(primitives, c, cfg, representative=representative)
              for c in cues}
    if sample_pairs is not None:
        from mjxgrasp.types import take

        rng = np.random.default_rng([seed, 11])
        for c, g in grasps.items():
            n_pairs = g.m // 8
            if not c.startswith("gr") and n_pairs > sample_pairs:
                pick = np.sort(rng.choice(n_pairs, sample_pairs, replace=False))
                grasps[c] = take(g, (8 * pick[:, None] + np.arange(8)).reshape(-1))
    if cluster is not None:
        from mjxgrasp.cluster import CHUNK as C_CHUNK, ClusterRunner

        runner = ClusterRunner(cluster, scene, sim_cfg, seed, chunk=chunk or C_CHUNK,
                               nthread=nthread or 1, early_exit=early_exit)
    else:
        runner = execute.make_runner(build_model(spec, sim_cfg, name=scene_label(scene)), backend,
                                     chunk=chunk, nthread=nthread, early_exit=early_exit)
    done, resumed = [0], []

    def counted(n, total):
        done[0] = total
        if progress:
            progress(n, total)

    t0 = time.perf_counter()
    outs = execute.execute_unique(runner, grasps, counted, checkpoint=checkpoint,
                                  on_resume=resumed.append)
    return ErgRun(scene=scene_label(scene), seed=seed, primitives=primitives, counts=counts,
                  grasps=grasps, outcomes=outs, backend=backend, seconds=time.perf_counter() - t0,
                  executed=done[0], resumed=resumed[0], representative=representative)


# -- tables ----------------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def paper_reference() -> dict:
    """{(scene, cues): {'hypotheses': int, 'success': int | None, 'tested': int | None}} from
    the paper's Tables I and II (`mjxgrasp/data/erg_paper.csv`)."""
    out = {}
    with open(PAPER_CSV, newline="") as f:
        for r in csv.DictReader(f):
            out[(r["scene"], r["cues"])] = {
                "hypotheses": int(r["hypotheses"]),
                "success": int(r["success"]) if r["success"] else None,
                "tested": int(r["tested"]) if r["tested"] else None}
    return out


def _pair_keys(g: Grasps) -> tuple[np.ndarray, int]:
    """(M,) index of each grasp's unordered primitive pair, number of pairs."""
    a, b = np.asarray(g.pair_i), np.asarray(g.pair_j)
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], 1)
    if key.shape[0] == 0:
        return np.zeros(0, int), 0
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    return inv.reshape(-1), len(uniq)


def success_by_pair(g: Grasps, ok: np.ndarray) -> tuple[int, int]:
    """(pairs with at least one success, pairs) over unordered primitive pairs of `g`."""
    inv, n = _pair_keys(g)
    hit = np.zeros(n, bool)
    np.logical_or.at(hit, inv, np.asarray(ok, bool))
    return int(hit.sum()), n


def best_ega(g: Grasps, ok: np.ndarray) -> tuple[str, int]:
    """The EGA type that alone makes the most pairs succeed: (name, pairs with a success)."""
    inv, n = _pair_keys(g)
    ega = np.asarray(g.ega)
    best, hits = "", -1
    for e, name in EGA_NAMES.items():
        hit = np.zeros(n, bool)
        sel = ega == e
        np.logical_or.at(hit, inv[sel], np.asarray(ok, bool)[sel])
        if hit.sum() > hits:
            best, hits = name, int(hit.sum())
    return best, max(hits, 0)


def table1_rows(run: ErgRun) -> list[dict]:
    """Table I rows of every executed cue combination (module docstring): counts, rates with
    Wilson intervals in both units, the best single EGA, the paper's cell, the code histogram.

    `hypotheses` and `pairs_total` are the combination's Table II counts; `executed` and
    `pairs` what was tested (the same, unless a random sample of pairs was executed)."""
    paper = paper_reference()
    total = {c: (p, h) for c, p, h in run.counts}
    rows = []
    for cues, g in run.grasps.items():
        o: Outcomes = run.outcomes[cues]
        code = np.asarray(o.code)
        executed = np.asarray(o.executed, bool)
        n_ex = int(executed.sum())
        rg = (code == R_G) & executed
        held = np.asarray(o.held, bool) & executed
        pairs_rg, pairs = success_by_pair(g, rg)
        pairs_held, _ = success_by_pair(g, held)
        ega_name, ega_pairs = best_ega(g, rg)
        ref = paper.get((run.scene, cues), {})
        p_total, h_total = total.get(cues, (pairs, g.m))
        row = dict(scene=run.scene, seed=run.seed, cues=cues,
                   representative=run.representative if cues.startswith("gr") else "",
                   backend=run.backend, pairs=pairs,
                   pairs_total=p_total, hypotheses=h_total, executed=n_ex,
                   success_rg=int(rg.sum()),
                   success_held=int(held.sum()), lifted=int((np.asarray(o.lifted) & executed).sum()),
                   pairs_success_rg=pairs_rg, pairs_success_held=pairs_held)
        for name, k, n in (("rg", int(rg.sum()), n_ex), ("held", int(held.sum()), n_ex),
                           ("pairs_rg", pairs_rg, pairs), ("pairs_held", pairs_held, pairs)):
            lo, hi = wilson(k, n)
            row[f"rate_{name}"] = round(k / n, 4) if n else ""
            row[f"rate_{name}_lo"] = round(lo, 4) if n else ""
            row[f"rate_{name}_hi"] = round(hi, 4) if n else ""
        row["best_ega"] = ega_name
        row["best_ega_pairs_rg"] = ega_pairs
        row["paper_success"] = "" if ref.get("success") is None else ref["success"]
        row["paper_tested"] = "" if ref.get("tested") is None else ref["tested"]
        row["paper_rate"] = (round(ref["success"] / ref["tested"], 4)
                             if ref.get("tested") else "")
        for c in EXECUTED_CODES:
            row[f"n_{CODE_NAMES[c]}"] = int(((code == c) & executed).sum())
        rows.append(row)
    return rows


def table2_rows(run: ErgRun) -> list[dict]:
    """Table II rows: generated hypotheses (and pairs) per cue combination, the paper's beside."""
    paper = paper_reference()
    return [dict(scene=run.scene, seed=run.seed, n_primitives=run.primitives.n, cues=c, pairs=p,
                 hypotheses=h,
                 paper_hypotheses=paper.get((run.scene, c), {}).get("hypotheses", ""))
            for c, p, h in run.counts]


POSE_COLUMNS = ("x", "y", "z", "roll", "pitch", "yaw", "delta", "nx", "ny", "nz", "ax", "ay",
                "az")  # the grasp's own columns (`io.GRASP_COLUMNS`), written exactly


def outcome_rows(run: ErgRun, cues: Sequence[str] = TABLE1_CUES) -> list[dict]:
    """One row per hypothesis of the tested cue combinations among `cues` (`row`: its index in
    the combination's hypotheses, the order of `erg.cues.generate`), with the grasp's pose
    (`POSE_COLUMNS`, exact), so a replay needs only the row (`execute.grasps_of_rows`)."""
    from mjxgrasp.execute import exact

    rows = []
    for name in cues:
        if name not in run.grasps:
            continue
        g, o = run.grasps[name], run.outcomes[name]
        for k in range(g.m):
            rows.append(dict(scene=run.scene, seed=run.seed, backend=run.backend, cues=name,
                             row=k, pair_i=int(g.pair_i[k]),
                             pair_j=int(g.pair_j[k]), ega=EGA_NAMES[int(g.ega[k])],
                             code=CODE_NAMES[int(o.code[k])],
                             held=bool(o.held[k]),
                             # empty: not measured (stopped by the early exit before the lift)
                             lifted=bool(o.lifted[k]) if np.isfinite(o.opening[k]) else "",
                             opening=(round(float(o.opening[k]), 6)
                                      if np.isfinite(o.opening[k]) else ""),
                             object=int(o.object_index[k]),
                             **dict(zip(POSE_COLUMNS, map(exact, (
                                 *g.position[k], *g.rpy[k], g.delta[k], *g.approach[k],
                                 *g.normal[k]))))))
    return rows


# -- the full run's archive: every hypothesis of a scene, the input of the threshold sweep -----


def save_full(path, run: ErgRun) -> None:
    """Write the outcome of every hypothesis of the ungrouped set ('none': all pairs x 8, in
    the order of `erg.cues.generate`) with the primitives that produced them, compressed
    (`mjxgrasp.npzfile`; the header: format, version, scene, seed, backend).

    Every other cue combination's hypotheses are among these (the filters select pairs; the
    grouped ones pick representative pairs), so any threshold's tables can be recomputed from
    this file without physics (`experiments/threshold_sweep.py`).
    """
    from mjxgrasp import npzfile
    from mjxgrasp.io import PRIMITIVE_OPTIONAL, PRIMITIVE_REQUIRED

    if "none" not in run.grasps:
        raise ValueError("save_full needs the ungrouped set: run with cues=erg.cues.CUES")
    g, o = run.grasps["none"], run.outcomes["none"]
    arrays = {f"prim_{k}": np.asarray(getattr(run.primitives, k))
              for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL}
    arrays.update(pair_i=np.asarray(g.pair_i, np.int16), pair_j=np.asarray(g.pair_j, np.int16),
                  ega=np.asarray(g.ega, np.int8), valid=np.asarray(g.valid, bool),
                  code=np.asarray(o.code, np.int8), held=np.asarray(o.held, bool),
                  lifted=np.asarray(o.lifted, bool), steps=np.asarray(o.steps, np.int16),
                  opening=np.asarray(o.opening, np.float32),
                  object_index=np.asarray(o.object_index, np.int8))
    npzfile.write(path, arrays, {"format": FULL_FORMAT, "version": FULL_VERSION,
                                 "scene": run.scene, "seed": int(run.seed),
                                 "backend": run.backend})


def load_full(path) -> dict:
    """The arrays of a `save_full` file, with `primitives` rebuilt as a `Primitives3D` and
    `scene`, `seed`, `backend` from its header (archives written before the header, e.g. the
    committed results/erg/full/, carry them as 0-d arrays: read the same).

    Raises:
      ValueError: naming the file, when it is not a full-run archive.
    """
    from mjxgrasp import npzfile
    from mjxgrasp.io import make_primitives

    what = "a full-run archive"
    d, header = npzfile.read(path, what, legacy=("scene", "seed", "backend"))
    if "format" in header:
        npzfile.check(path, header, FULL_FORMAT, FULL_VERSION, what)
    missing = [k for k in ("scene", "seed", "backend") if k not in header]
    if missing:
        raise InputError(f"{path}: no {', '.join(missing)}; not {what}")
    prims = make_primitives(**{k[5:]: d.pop(k) for k in list(d) if k.startswith("prim_")})
    d["primitives"] = prims
    d["scene"], d["backend"], d["seed"] = (str(header["scene"]), str(header["backend"]),
                                           int(header["seed"]))
    return d


def primitives_for(scene: str, seed: int = 0, full_dir=None):
    """(primitives, archive or None) of (scene, seed): those of the full-run archive
    `full_dir/<scene>.s<seed>.npz` (`load_full`) when there is one, so no vision stage and no
    OpenCV is needed, else `vision.extract.scene_primitives`."""
    if full_dir is not None:
        path = Path(full_dir) / f"{scene}.s{seed}.npz"
        if path.is_file():
            full = load_full(path)
            return full["primitives"], full
    from mjxgrasp.vision.extract import scene_primitives as extract

    return extract(scene, seed)[0], None


def none_rows(n: int, pi, pj) -> np.ndarray:
    """Row indices in the ungrouped set ('none': pairs i < j row-major, 8 hypotheses each,
    `erg.cues.generate` order) of the 8 hypotheses of each pair (pi < pj), pair-major."""
    pi, pj = np.asarray(pi, np.int64), np.asarray(pj, np.int64)
    idx = pi * (2 * n - pi - 1) // 2 + (pj - pi - 1)
    return (8 * idx[:, None] + np.arange(8)[None, :]).reshape(-1)


def run_from_full(full, geometry: GeometryConfig | None = None,
                  cues: Sequence[str] = CUES, representative: str = "centre") -> ErgRun:
    """The `ErgRun` of a full-run archive (`save_full`) under (other) thresholds or another
    representative rule (`erg.cues.REPRESENTATIVES`), without physics: each cue combination's
    pairs are selected again on the archive's primitives and their hypotheses' outcomes looked
    up (a grasp's pose depends on its pair only, not on the thresholds or on why the pair
    was chosen).

    Every looked-up hypothesis is checked against the same combination generated directly
    (`erg.cues.generate`: pair, EGA and pose), and every one with a frame must have been
    executed in the archive; anything else is a ValueError, never a silent gap.

    Args:
      full: a `load_full` dict or the path of an archive.
    Raises:
      ValueError: the archive's hypotheses are not those the primitives generate, or a
        selected hypothesis is missing from it.
    """
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.types import take

    d = load_full(full) if not isinstance(full, dict) else full
    cfg = geometry or default_config()
    prims = d["primitives"]
    none = cue_filters.generate(prims, "none", cfg)
    if not (np.array_equal(none.pair_i, d["pair_i"]) and np.array_equal(none.pair_j, d["pair_j"])
            and np.array_equal(none.ega, d["ega"])):
        raise ValueError(f"{d['scene']}: the archive's hypotheses are not those of its primitives")
    m = none.m
    out = Outcomes(code=d["code"].astype(np.int64), held=d["held"], lifted=d["lifted"],
                   rise=np.zeros(m), opening=d.get("opening", np.full(m, np.nan)).astype(float),
                   object_index=d["object_index"].astype(np.int64), executed=d["code"] >= 0,
                   steps=d["steps"].astype(np.int64))
    ctx = cue_filters.Context(prims, cfg)
    grasps, outs = {}, {}
    for c in cues:
        sel = ctx.select(cue_filters.parse_cues(c), representative)
        rows = none_rows(prims.n, sel.pair_i, sel.pair_j)
        grasps[c], outs[c] = take(none, rows), take(out, rows)
        _check_found(d["scene"], c, grasps[c], outs[c],
                     cue_filters.generate(prims, c, cfg, ctx.rel, representative))
    counts = cue_filters.count_table(prims, cfg, ctx.rel)
    return ErgRun(scene=d["scene"], seed=d["seed"], primitives=prims, counts=counts,
                  grasps=grasps, outcomes=outs, backend=d["backend"], executed=0,
                  representative=representative)


def _check_found(scene: str, cues: str, found: Grasps, found_out: Outcomes, want: Grasps) -> None:
    """The hypotheses looked up in an archive are those of `want` and were executed."""
    same = (found.m == want.m and np.array_equal(found.pair_i, want.pair_i)
            and np.array_equal(found.pair_j, want.pair_j) and np.array_equal(found.ega, want.ega)
            and np.allclose(found.position, want.position, rtol=0, atol=1e-6)
            and np.allclose(found.approach, want.approach, rtol=0, atol=1e-5)
            and np.allclose(found.normal, want.normal, rtol=0, atol=1e-5))
    if not same:
        raise ValueError(f"{scene} {cues}: the hypotheses looked up in the archive are not those "
                         "the cue filters generate")
    missing = int((np.asarray(want.valid, bool) & ~np.asarray(found_out.executed, bool)).sum())
    if missing:
        raise ValueError(f"{scene} {cues}: {missing} hypotheses with a frame were never executed "
                         "in the archive")
