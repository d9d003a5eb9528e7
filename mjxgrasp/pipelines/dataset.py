"""A generated grasp dataset: procedural objects, single and in clutter, seen in stereo, every
ERG hypothesis (or a seeded sample of them) executed in physics, one file per scene.

`build(out, n_objects, ...)` plans the dataset (`plan`), then, scene by scene of its shard:
  1. objects: `scene.procedural.make_object(index, seed)` for each of the scene's objects (the
     kinds in seeded blocks, every object drawn from its own [seed, 1, index] stream), written
     as OBJ (and a PNG texture) under `scenes/meshes/`, `scenes/textures/`;
  2. the scene file `scenes/<scene>.yaml` (`procedural.scene_text`): the objects dropped in a
     40 x 30 cm region (wider for an object that needs it) and settled in MuJoCo C
     (`scenefile.layout`); a drop that does not come to rest is tried again with the next
     placement seed, up to `DROP_TRIES` times, then the scene is recorded as failed;
  3. the stereo pair rendered and its 3D primitives extracted (`vision.extract.scene_primitives`,
     no image noise);
  4. the hypotheses: every primitive pair's 8 EGAs (`erg.egas`, the ungrouped set 'none'; the
     relations in NumPy float64, `erg.relations.relations_numpy`, the JAX kernel's reference,
     which compiles nothing per primitive count),
     or `pairs` of them drawn by numpy's PCG64 seeded [seed, 9, scene index] plus, with
     `grouped`, every pair of the paper's grouped cue combinations; each hypothesis records
     which of the eight cue combinations select its pair (`grasps/cues`);
  5. executed on `engine` (default MuJoCo C with its early exit, `execute.make_runner`; or on a
     Dask cluster, `cluster.ClusterRunner`), each distinct grasp once;
  6. written atomically as `grasps/<scene>.npz`: the layout `mjxgrasp export` writes
     (`report.grasp_dataset.grasp_arrays`: poses, `held` as `object_in_gripper`, codes,
     `lifted`, `measured`, scores, object poses) plus
       grasps/cues (M, 8) bool, grasps/cue_names (8,)
       images/left, images/right (H, W, 3) uint8; rig/K1, rig/K2, rig/R, rig/T,
       rig/T_world_left, rig/image_size
       primitives/<field> (`io.PRIMITIVE_REQUIRED` + optional ones)
       object/kinds, object/splits, object/index, object/masses, object/frictions,
       object/volumes, object/meshes (paths from the dataset folder), object/params (JSON)
       scene/index, scene/clutter, scene/file, scene/placement_seed
       build/format, build/engine, build/seed, build/pairs_all, build/hypotheses_all,
       build/stages, build/seconds (per stage: objects and drop, vision, hypotheses,
       physics, total)
     readable by `report.grasp_dataset.load_grasps_npz` (which ignores the extra keys).
A scene that fails (no drop at rest) is `grasps/<scene>.failed.json` with the reason.

Resumable: a scene whose file exists is skipped, so a rerun (after Ctrl-C, a crash, or on
another shard) does only the rest, and the files are written under a temporary name and renamed
(`results.atomic_output`), so an interrupted scene leaves nothing. `plan.json` records the
configuration; a rerun with another refuses the folder. Shardable: `shard=(i, n)` builds the
scenes whose index is i mod n; shards may run at once on machines sharing the folder.

`write_card(out)` reads the finished files (never the build's memory, so its counts are the
files') and writes `card.json` and `README.md`: kinds with their splits, parameter ranges and
counts; per kind and per split objects, hypotheses aimed at them, executed, R_g, held, lifted
and the held rate with its Wilson 95 % interval; seeds; the engine; versions; the commit; the
build's time (each run's wall time, host and load in `runs/`, one file a run, and the
scenes' stage times).

Kind-level splits: every object carries its kind's split (`procedural.kind_splits` over all
the kinds, seeded by `split_seed`), train, validation or test, never a scene's: a hypothesis belongs to the split
of the object it aims at (`grasps/object` -> `object/splits`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path
from typing import Callable

import numpy as np

from mjxgrasp.errors import InputError
from mjxgrasp.scene import procedural

CARD_FORMAT = "mjxgrasp-dataset-card-1"
SCENE_FORMAT = "mjxgrasp-dataset-scene-1"
REGION = (0.40, 0.30)  # m, where objects are dropped (the built-in clutter's)
CLUTTER_OBJECTS = (3, 5)  # objects of a clutter scene, inclusive
DROP_TRIES = 4
STAGES = ("objects_and_drop", "vision", "hypotheses", "physics", "total")


@dataclasses.dataclass(frozen=True)
class ScenePlan:
    """One planned scene: its index and name, the dataset indices of its objects, clutter."""

    index: int
    name: str
    objects: tuple
    clutter: bool


@dataclasses.dataclass(frozen=True)
class Config:
    """What a dataset is built from (`plan.json`)."""

    n_objects: int
    clutter_fraction: float = 0.3
    seed: int = 0
    kinds: tuple = procedural.KINDS
    split_seed: int = 0
    pairs: int | None = None
    grouped: bool = True
    engine: str = "c"

    def check(self) -> "Config":
        if not isinstance(self.n_objects, (int, np.integer)) or self.n_objects < 1:
            raise InputError(f"--objects must be at least 1, got {self.n_objects}")
        if not (0.0 <= float(self.clutter_fraction) <= 1.0):
            raise InputError(f"--clutter-fraction must be in [0, 1], got {self.clutter_fraction}")
        if self.pairs is not None and self.pairs < 0:
            raise InputError(f"--pairs must be at least 0, got {self.pairs}")
        try:
            kinds = procedural.check_kinds(self.kinds)
        except ValueError as e:
            raise InputError(f"--kinds: {e}") from None
        return dataclasses.replace(self, kinds=kinds)

    def as_dict(self) -> dict:
        return {**dataclasses.asdict(self), "kinds": list(self.kinds)}


def splits_of(cfg: Config) -> dict:
    """{kind: split} of the dataset's kinds: the split every kind has among all of
    `procedural.KINDS` at `split_seed`, so a kind's split never depends on which kinds a
    dataset holds."""
    full = procedural.kind_splits(procedural.KINDS, cfg.split_seed)
    return {k: full[k] for k in cfg.kinds}


def plan(cfg: Config) -> list[ScenePlan]:
    """The scenes of a dataset: walking numpy's PCG64 seeded [seed, 2], each scene is clutter
    with probability `clutter_fraction` (3-5 objects, fewer at the end) or one object, until
    `n_objects` objects are placed, in object index order."""
    cfg = cfg.check()
    rng = np.random.default_rng([int(cfg.seed), 2])
    out, idx = [], 0
    while idx < cfg.n_objects:
        clutter = bool(rng.random() < cfg.clutter_fraction)
        k = int(rng.integers(CLUTTER_OBJECTS[0], CLUTTER_OBJECTS[1] + 1)) if clutter else 1
        k = min(k, cfg.n_objects - idx)
        i = len(out)
        out.append(ScenePlan(i, f"scene_{i:05d}", tuple(range(idx, idx + k)), clutter and k > 1))
        idx += k
    return out


def parse_shard(text: str) -> tuple[int, int]:
    """'i/n' -> (i, n), 0 <= i < n; InputError otherwise."""
    try:
        i, n = (int(x) for x in str(text).split("/"))
    except ValueError:
        raise InputError(f"--shard must be i/n (e.g. 0/4), got {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise InputError(f"--shard i/n needs 0 <= i < n, got {text!r}")
    return i, n


# ---------------------------------------------------------------- files


def _write_bytes(path: Path, data: bytes) -> None:
    """Write `data` atomically, leaving a file that already holds it untouched."""
    from mjxgrasp.results import atomic_output

    if path.is_file() and path.read_bytes() == data:
        return
    with atomic_output(path) as tmp:
        Path(tmp).write_bytes(data)


def _write_json(path: Path, obj) -> None:
    _write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode())


def scene_path(out, name: str) -> Path:
    return Path(out) / "grasps" / f"{name}.npz"


def failed_path(out, name: str) -> Path:
    return Path(out) / "grasps" / f"{name}.failed.json"


def _objects_of(sp: ScenePlan, cfg: Config) -> list:
    return [procedural.make_object(i, cfg.seed, cfg.kinds) for i in sp.objects]


def _region(objs) -> tuple[float, float]:
    """The drop region: `REGION`, widened where the largest object's footprint needs it."""
    need = max(float(np.hypot(*o.mesh.extents[:2])) for o in objs) + 0.02
    return (max(REGION[0], need), max(REGION[1], need))


def write_scene_inputs(out, sp: ScenePlan, objs, placement_seed: int) -> Path:
    """The meshes, textures and scene file of `sp` under `out/scenes/`; returns the file."""
    root = Path(out) / "scenes"
    for o in objs:
        _write_bytes(root / "meshes" / f"{o.name}.obj", procedural.obj_text(o.mesh).encode())
        if o.texture is not None:
            import cv2

            ok, png = cv2.imencode(".png", np.ascontiguousarray(o.texture[..., ::-1]))
            if not ok:
                raise RuntimeError(f"{o.name}: the texture could not be encoded")
            _write_bytes(root / "textures" / f"{o.name}.png", png.tobytes())
    kinds = ", ".join(f"{o.name}" for o in objs)
    text = procedural.scene_text(objs, placement_seed=placement_seed, region=_region(objs),
                                 description=f"{sp.name}: {kinds}")
    path = root / f"{sp.name}.yaml"
    _write_bytes(path, text.encode())
    return path


def settle(out, sp: ScenePlan, objs) -> tuple[Path | None, int, str]:
    """(scene file, placement seed, '') of the first placement seed whose drop comes to rest
    (`scenefile.layout`), or (None, -1, the last reason) after `DROP_TRIES`."""
    from mjxgrasp.scene import scenefile

    reason = ""
    for t in range(DROP_TRIES):
        path = write_scene_inputs(out, sp, objs, t)
        try:
            scenefile.layout(path, seed=0)
            return path, t, ""
        except ValueError as e:
            reason = str(e).replace(os.fspath(path), path.name)
    return None, -1, reason


# ---------------------------------------------------------------- one scene


def select_hypotheses(prims, cfg: Config, scene_index: int, geometry=None):
    """(Grasps, cues membership (M, 8) bool, all pairs): the scene's hypotheses (module
    docstring, step 4), pairs row-major, 8 EGAs each in `erg.egas` order."""
    from mjxgrasp import frames
    from mjxgrasp.config import default_config
    from mjxgrasp.erg import cues as cue_filters
    from mjxgrasp.erg import egas as ega_mod

    gcfg = geometry or default_config()
    n = int(prims.n)
    total = n * (n - 1) // 2
    if total == 0:
        e = np.zeros(0, np.int64)
        g = frames.to_numpy(ega_mod.egas(prims, e, e, gcfg)) if n else None
        return g, np.zeros((0, len(cue_filters.CUES)), bool), 0
    from mjxgrasp.erg.relations import relations_numpy

    ctx = cue_filters.Context(prims, gcfg, relations_numpy(prims, gcfg))
    sels = {c: ctx.select(cue_filters.parse_cues(c)) for c in cue_filters.CUES}
    if cfg.pairs is None or cfg.pairs >= total:
        keys = np.arange(total, dtype=np.int64)
    else:
        rng = np.random.default_rng([int(cfg.seed), 9, int(scene_index)])
        keys = rng.choice(total, int(cfg.pairs), replace=False).astype(np.int64)
        if cfg.grouped:
            for c in cue_filters.TABLE1_CUES:
                s = sels[c]
                keys = np.concatenate([keys, s.pair_i * (2 * n - s.pair_i - 1) // 2
                                       + (s.pair_j - s.pair_i - 1)])
    keys = np.unique(keys)
    iu, ju = np.triu_indices(n, 1)  # row-major: the order of the ungrouped set
    pi, pj = iu[keys].astype(np.int64), ju[keys].astype(np.int64)
    g = frames.to_numpy(ega_mod.egas(prims, pi, pj, gcfg))
    member = np.zeros((len(keys), len(cue_filters.CUES)), bool)
    for c, name in enumerate(cue_filters.CUES):
        s = sels[name]
        member[:, c] = np.isin(pi * n + pj, s.pair_i * n + s.pair_j)
    return g, np.repeat(member, 8, axis=0), total


def _empty_grasps():
    from mjxgrasp.frames import make_grasps

    z = np.zeros((0, 3))
    return make_grasps(z, z + [0, 0, 1], z + [1, 0, 0], np.zeros(0, np.int64), np.zeros(0))


def build_one(out, sp: ScenePlan, cfg: Config, *, splits: dict, sim_cfg=None, cluster=None,
              nthread: int | None = None) -> Path:
    """Build scene `sp` (module docstring, steps 1-6); returns the file written."""
    from mjxgrasp import execute
    from mjxgrasp.erg.cues import CUES
    from mjxgrasp.io import PRIMITIVE_OPTIONAL, PRIMITIVE_REQUIRED
    from mjxgrasp import npzfile
    from mjxgrasp.report.grasp_dataset import grasp_arrays
    from mjxgrasp.scene.catalogue import build_scene
    from mjxgrasp.sim.model import build_model
    from mjxgrasp.sim.protocol import SimConfig
    from mjxgrasp.vision.extract import scene_primitives

    t0 = time.perf_counter()
    objs = _objects_of(sp, cfg)
    path, placement_seed, reason = settle(out, sp, objs)
    if path is None:
        dest = failed_path(out, sp.name)
        _write_json(dest, {"scene": sp.name, "index": sp.index, "clutter": sp.clutter,
                           "objects": [o.name for o in objs], "kinds": [o.kind for o in objs],
                           "reason": reason, "seconds": time.perf_counter() - t0})
        return dest
    sim_cfg = sim_cfg or SimConfig()
    spec = build_scene(str(path), seed=0, table_contacts=sim_cfg.table_contacts)
    t1 = time.perf_counter()
    prims, extra = scene_primitives(spec, 0)
    frame, rig = extra["frame"], extra["rig"]
    t2 = time.perf_counter()
    g, member, total = select_hypotheses(prims, cfg, sp.index)
    if g is None:
        g = _empty_grasps()
    t3 = time.perf_counter()
    sim = build_model(spec, sim_cfg, name=sp.name)
    if cluster is not None:
        from mjxgrasp.cluster import ClusterRunner

        runner = ClusterRunner(cluster, str(path), sim_cfg, 0, nthread=nthread or 1)
        engine = "c"
    else:
        runner = execute.make_runner(sim, cfg.engine, nthread=nthread)
        engine = execute.backend_name(runner)
    outs = execute.execute_unique(runner, {"all": g})["all"]
    t4 = time.perf_counter()

    arrays = grasp_arrays(g, sim, outs, seed=0)
    by_name = {o.name: o for o in objs}
    order = [by_name[n] for n in sim.object_names]
    rel = lambda p: os.path.relpath(p, out)  # noqa: E731
    arrays.update({
        "grasps/cues": member,
        "grasps/cue_names": np.array(CUES),
        "images/left": np.asarray(frame.left, np.uint8),
        "images/right": np.asarray(frame.right, np.uint8),
        "rig/K1": rig.K1, "rig/K2": rig.K2, "rig/R": rig.R, "rig/T": rig.T,
        "rig/T_world_left": rig.T_world_left, "rig/image_size": np.array(rig.image_size),
        "object/kinds": np.array([o.kind for o in order]),
        "object/splits": np.array([splits[o.kind] for o in order]),
        "object/index": np.array([int(o.name.split("_")[0][1:]) for o in order], np.int64),
        "object/masses": np.array([o.mass for o in order]),
        "object/frictions": np.array([o.friction for o in order]),
        "object/volumes": np.array([o.volume for o in order]),
        "object/meshes": np.array([rel(Path(out) / "scenes" / "meshes" / f"{o.name}.obj")
                                   for o in order]),
        "object/params": np.array([json.dumps(o.params, sort_keys=True) for o in order]),
        "scene/index": np.int64(sp.index),
        "scene/clutter": np.bool_(sp.clutter),
        "scene/file": np.str_(rel(path)),
        "scene/placement_seed": np.int64(placement_seed),
        "build/format": np.str_(SCENE_FORMAT),
        "build/engine": np.str_(engine),
        "build/seed": np.int64(cfg.seed),
        "build/pairs_all": np.int64(total),
        "build/hypotheses_all": np.int64(8 * total),
        "build/stages": np.array(STAGES),
    })
    for k in PRIMITIVE_REQUIRED + PRIMITIVE_OPTIONAL:
        v = getattr(prims, k, None)
        if v is not None:
            arrays[f"primitives/{k}"] = np.asarray(v)
    t5 = time.perf_counter()
    arrays["build/seconds"] = np.array([t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t0])
    dest = scene_path(out, sp.name)
    npzfile.write(dest, arrays, None)  # an interchange file: export's layout, no header
    return dest


# ---------------------------------------------------------------- the build


def _check_plan_file(out: Path, cfg: Config) -> None:
    p = out / "plan.json"
    want = cfg.as_dict()
    if p.is_file():
        try:
            have = json.loads(p.read_text()).get("config")
        except ValueError:
            have = None
        if have != json.loads(json.dumps(want)):
            diff = sorted(k for k in want if (have or {}).get(k) != json.loads(json.dumps(want))[k])
            raise InputError(f"--out {out}: holds a dataset built with another configuration "
                             f"({', '.join(diff) or 'unreadable plan.json'} differ); use another "
                             "folder or the same arguments")
    scenes = plan(cfg)
    _write_json(p, {"format": CARD_FORMAT, "config": want,
                    "splits": splits_of(cfg),
                    "scenes": [dict(name=s.name, objects=list(s.objects), clutter=s.clutter)
                               for s in scenes]})


def build(out, cfg: Config, *, shard: tuple[int, int] = (0, 1), progress: Callable | None = None,
          limit: int | None = None, sim_cfg=None, cluster=None, nthread: int | None = None) -> dict:
    """Build the scenes of `shard` not yet finished (module docstring); then the card.

    Args:
      out: the dataset folder.
      cfg: the dataset (`Config`); refused where `out` holds another's.
      shard: (i, n): the scenes whose index is i mod n.
      progress: `progress(k, total, plan, path, seconds)` after each scene of the shard.
      limit: stop after building this many scenes (tests: an interrupted build).
      cluster: a Dask `distributed.Client` whose workers run the physics.
    Returns:
      {'built', 'skipped', 'failed', 'scenes' (of the shard), 'seconds', 'card'}.
    """
    import datetime
    import platform

    cfg = cfg.check()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    _check_plan_file(out, cfg)
    splits = splits_of(cfg)
    mine = [s for s in plan(cfg) if s.index % shard[1] == shard[0]]
    t0 = time.perf_counter()
    start = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    load0 = os.getloadavg() if hasattr(os, "getloadavg") else None
    built = skipped = failed = 0
    try:
        for k, sp in enumerate(mine):
            if scene_path(out, sp.name).is_file() or failed_path(out, sp.name).is_file():
                skipped += 1
                continue
            if limit is not None and built >= limit:
                break
            ts = time.perf_counter()
            dest = build_one(out, sp, cfg, splits=splits, sim_cfg=sim_cfg, cluster=cluster,
                             nthread=nthread)
            built += 1
            failed += dest.name.endswith(".failed.json")
            if progress:
                progress(k + 1, len(mine), sp, dest, time.perf_counter() - ts)
    finally:
        wall = time.perf_counter() - t0
        if built:  # one file per run: shards running at once never overwrite each other's
            stamp = start.replace(":", "").replace("+0000", "Z")
            _write_json(out / "runs" / f"{stamp}_shard{shard[0]}of{shard[1]}_{os.getpid()}.json",
                        {"start_utc": start, "wall_s": round(wall, 2), "scenes_built": built,
                         "shard": f"{shard[0]}/{shard[1]}", "host": platform.node(),
                         "cpu_count": os.cpu_count(), "platform": platform.platform(),
                         "load_average_start": load0,
                         "load_average_end": os.getloadavg() if load0 else None})
    card = write_card(out)
    return {"built": built, "skipped": skipped, "failed": failed, "scenes": len(mine),
            "seconds": wall, "card": card}


# ---------------------------------------------------------------- the card


def _rate(k: int, n: int) -> dict:
    from mjxgrasp.stats import wilson

    lo, hi = wilson(k, n) if n else (float("nan"), float("nan"))
    return {"rate": round(k / n, 4) if n else None, "lo": round(lo, 4) if n else None,
            "hi": round(hi, 4) if n else None}


def read_scene(path) -> dict:
    """The arrays of one scene file (`report.grasp_dataset.load_grasps_npz`'s checks first)."""
    from mjxgrasp import npzfile
    from mjxgrasp.report.grasp_dataset import load_grasps_npz

    load_grasps_npz(path)
    return npzfile.load(path)


def write_card(out) -> dict:
    """Count the finished files of the dataset in `out` and write `card.json` and `README.md`
    (module docstring); returns the card."""
    import mujoco

    from mjxgrasp.results import _git, _versions

    out = Path(out)
    meta = json.loads((out / "plan.json").read_text())
    cfg, splits = meta["config"], meta["splits"]
    planned = meta["scenes"]
    zero = dict(objects=0, scenes=0, grasps=0, executed=0, r_g=0, held=0, lifted=0)
    per_kind = {k: dict(zero, split=splits[k]) for k in cfg["kinds"]}
    per_split = {s: dict(zero, kinds=sorted(k for k in splits if splits[k] == s))
                 for s in procedural.SPLITS}
    tot = dict(zero, scenes_planned=len(planned), scenes_done=0, scenes_failed=0,
               single_scenes=0, clutter_scenes=0, hypotheses_all=0, primitives=0)
    stage_s = np.zeros(len(STAGES))
    engines, failures = set(), []
    for s in planned:
        f = failed_path(out, s["name"])
        if f.is_file():
            rec = json.loads(f.read_text())
            tot["scenes_failed"] += 1
            failures.append({"scene": rec["scene"], "kinds": rec["kinds"],
                             "reason": rec["reason"]})
            stage_s[-1] += float(rec.get("seconds", 0.0))
            continue
        p = scene_path(out, s["name"])
        if not p.is_file():
            continue
        d = read_scene(p)
        tot["scenes_done"] += 1
        tot["clutter_scenes" if bool(d["scene/clutter"]) else "single_scenes"] += 1
        tot["hypotheses_all"] += int(d["build/hypotheses_all"])
        tot["primitives"] += int(np.asarray(d["primitives/position"]).shape[0])
        stage_s += np.asarray(d["build/seconds"], float)
        engines.add(str(d["build/engine"]))
        kinds = [str(k) for k in d["object/kinds"]]
        ex = np.asarray(d["grasps/executed"], bool)
        code = np.asarray(d["grasps/qualities/mujoco/reinforcement"])
        held = np.asarray(d["grasps/object_in_gripper"], bool)
        lifted = np.asarray(d["grasps/qualities/mujoco/lifted"], bool)
        aim = np.asarray(d["grasps/object"], np.int64)
        for j, k in enumerate(kinds):
            sel = aim == j
            row = dict(objects=1, scenes=0, grasps=int(sel.sum()), executed=int((sel & ex).sum()),
                       r_g=int((sel & ex & (code == 0)).sum()), held=int((sel & held).sum()),
                       lifted=int((sel & lifted).sum()))
            for target in (per_kind[k], per_split[splits[k]], tot):
                for key, v in row.items():
                    target[key] += v
        for k in set(kinds):
            per_kind[k]["scenes"] += 1
    for row in list(per_kind.values()) + list(per_split.values()) + [tot]:
        row["held_rate"] = _rate(row["held"], row["executed"])
        row["r_g_rate"] = _rate(row["r_g"], row["executed"])
    tot["scenes"] = tot["scenes_done"]
    runs = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))]
    card = {
        "format": CARD_FORMAT,
        "layout": "one .npz per scene in the layout of `mjxgrasp export` (ACRONYM/GraspGen: "
                  "grasps/transforms, grasps/object_in_gripper, grasps/qualities/mujoco/...) "
                  "plus images/, rig/, primitives/, object/kinds and object/splits, scene/, "
                  "build/ (mjxgrasp/pipelines/dataset.py)",
        "complete": tot["scenes_done"] + tot["scenes_failed"] == len(planned),
        "config": cfg,
        "seeds": {"dataset": cfg["seed"], "split": cfg["split_seed"],
                  "streams": "object i: PCG64 [seed, 1, i]; kinds: [seed, 3, block]; plan: "
                             "[seed, 2]; sampled pairs of scene s: [seed, 9, s]; splits: "
                             "[split_seed, 5]; a scene's drop: its placement seed (0.."
                             f"{DROP_TRIES - 1}, the first that comes to rest)"},
        "engine": {"names": sorted(engines), "mujoco": mujoco.__version__,
                   "summary": {e: _engine_summary(e) for e in sorted(engines)},
                   "cpu": _cpu_name(),
                   "early_exit": "the engine's default (on in MuJoCo C)"},
        "kinds": {k: {"split": splits[k], "params": procedural.PARAMS[k],
                      "largest_extent_m": procedural.SIZES[k]} for k in cfg["kinds"]},
        "splits": {s: per_split[s]["kinds"] for s in procedural.SPLITS},
        "counts": tot,
        "per_kind": per_kind,
        "per_split": per_split,
        "failures": failures,
        "time": {"scene_stage_seconds": dict(zip(STAGES, [round(float(x), 1) for x in stage_s])),
                 "runs_wall_seconds": round(sum(r["wall_s"] for r in runs), 1), "runs": runs},
        "versions": _versions(),
        "git": _git(),
        "ranges": {"mass_kg": procedural.MASS_RANGE, "friction": procedural.FRICTION_RANGE,
                   "density_kg_m3": procedural.DENSITY_RANGE,
                   "texture_share": procedural.TEXTURE_SHARE},
    }
    _write_json(out / "card.json", card)
    _write_bytes(out / "README.md", card_markdown(card).encode())
    return card


def _engine_summary(name: str) -> str:
    from mjxgrasp.sim import engines

    eng = engines.ENGINES.get(name)
    return eng.summary if eng is not None else name


def _cpu_name() -> str:
    """The CPU model (from /proc/cpuinfo where there is one) and its core count."""
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores"


def _pct(r: dict) -> str:
    if r["rate"] is None:
        return "-"
    return f"{100 * r['rate']:.1f} % ({100 * r['lo']:.1f}-{100 * r['hi']:.1f})"


def card_markdown(card: dict) -> str:
    """The card as a short Markdown page (the dataset folder's README.md)."""
    c, cfg = card["counts"], card["config"]
    t = card["time"]
    lines = [
        "# Generated grasp dataset", "",
        "Procedural objects, single and in clutter, seen by the stereo rig; ERG hypotheses "
        "executed in simulated physics. Written by mjxgrasp/pipelines/dataset.py "
        "(experiments/build_dataset.py); the numbers are read from the files. A scene file "
        "`grasps/<scene>.npz` reads with `mjxgrasp.report.grasp_dataset.load_grasps_npz` "
        "(export's keys) or `numpy.load` (all keys: images/, rig/, primitives/, object/kinds, "
        "object/splits, ...); a hypothesis' object is `grasps/object`, its kind "
        "`object/kinds[grasps/object]`.", "",
        f"- objects: {c['objects']} in {c['scenes_done']} scenes ({c['single_scenes']} single, "
        f"{c['clutter_scenes']} clutter) of {c['scenes_planned']} planned; failed drops: "
        f"{c['scenes_failed']}; complete: {card['complete']}",
        f"- hypotheses: {c['grasps']} executed {c['executed']} (of {c['hypotheses_all']} ERG "
        f"hypotheses of all pairs; pairs sampled per scene: "
        f"{'all' if cfg['pairs'] is None else cfg['pairs']}"
        f"{', plus the grouped sets' if cfg['grouped'] and cfg['pairs'] is not None else ''})",
        f"- R_g {c['r_g']}, held {c['held']} ({_pct(c['held_rate'])}, Wilson 95 %), "
        f"lifted {c['lifted']}",
        f"- engine: {', '.join(f'{e} ({v})' for e, v in card['engine']['summary'].items())}, "
        f"MuJoCo {card['engine']['mujoco']}, on {card['engine']['cpu']}; "
        f"seed {cfg['seed']}, split seed {cfg['split_seed']}, clutter fraction "
        f"{cfg['clutter_fraction']}",
        f"- time: {t['runs_wall_seconds']} s wall over {len(t['runs'])} run(s); per stage "
        + ", ".join(f"{k} {v} s" for k, v in t["scene_stage_seconds"].items()),
        f"- commit {card['git'].get('commit')}", "",
        "| kind | split | objects | scenes | hypotheses | executed | R_g | held | held rate |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for k, r in card["per_kind"].items():
        lines.append(f"| {k} | {r['split']} | {r['objects']} | {r['scenes']} | {r['grasps']} | "
                     f"{r['executed']} | {r['r_g']} | {r['held']} | {_pct(r['held_rate'])} |")
    lines += ["", "| split | kinds | objects | executed | held | held rate |",
              "|---|---|---|---|---|---|"]
    for s, r in card["per_split"].items():
        lines.append(f"| {s} | {', '.join(r['kinds'])} | {r['objects']} | {r['executed']} | "
                     f"{r['held']} | {_pct(r['held_rate'])} |")
    if card["failures"]:
        lines += ["", "Failed scenes:", ""]
        lines += [f"- {f['scene']} ({', '.join(f['kinds'])}): {f['reason']}"
                  for f in card["failures"]]
    return "\n".join(lines) + "\n"
