"""Learning which feature relations predict success (ERG sec. III, Fig. 2; its future work).

The paper's cognitive loop receives a reinforcement for every grasp it tries and should learn
from it "which feature relations become associated to successful grasps". This module is that
learner: per hypothesis, a vector of what the system knows BEFORE acting (`features`), a small
MLP trained with optax on executed outcomes (`fit`), a score to rank the hypotheses of a new
scene (`score`), and an online update from each new reinforcement (`update`). It also defines
the two baselines the learned order is measured against (`heuristic_order`, `random_order`).

The pool. A scene's hypotheses are the ungrouped set, 8 per unordered primitive pair, in the
order of `erg.cues.generate(prims, "none")` (pair-major, pairs i < j row-major): every cue
combination's hypotheses are among them (`Pool.level` says which cue filter would have picked
each one). Hypotheses with `valid == False` are never ranked.

Features (`FEATURES`, F = 23; all from the primitives, the relations, the groups and the grasp
frame, nothing from physics):
  cop, col, coc        the pair's relation values (primitive level, `erg.relations`);
  cop_g, coc_g         the small-group minima the grouped cue filters threshold
                       (`grouping.group_min`), clipped to [0, 1];
  plane_ok             1 where the pair defines a plane;
  group_i, group_j     log(1 + size) of the large groups of the gripper's primitive (`pair_i`)
                       and of the other one (0 for a primitive outside every large group);
  same_group           1 when both are in the same large group;
  ega1 .. ega5         the EGA type, one-hot;
  approach_z           n . z, the approach against the table normal (-1 = straight down);
  normal_z             a . z, the finger-plane normal against the table normal;
  height               p_z, the gripper centre above the table (z = 0) [m];
  clearance            lowest point of the gripper's boxes (palm and both fingers at the
                       initial opening) at the pre-grasp and at the target pose, above the
                       table [m]: the embodiment's own shape (`mjxgrasp.sim.gripper`), the
                       "knowledge about its embodiment" the paper assumes;
  distance             |Lambda_i - Lambda_j| [m];
  density_2cm, density_5cm   log(1 + primitives within a cube of half-size 2 / 5 cm around p);
  corridor             log(1 + primitives within 1.5 cm cubes at 4 points of the approach
                       path p - t L n, t in {1/4, 1/2, 3/4, 1}, L the pre-grasp distance);
  top_gap              highest primitive within 3 cm of p horizontally, minus p_z [m] (0 when
                       there is none): how far below the local top the grasp sits.
Densities are counted on a 5 mm voxel grid (an integral volume: the voxels whose centres lie
in the cube), the top on a 5 mm height map. One kernel (`_kernel`) computes the features for
NumPy (`features`, the reference, any subset) and on the device for the whole pool
(`make_pool`; `top_learned` also scores it and keeps the best k there, the reflex loop's
ranking): a million hypotheses in a few seconds on two CPU cores.

The model (`RankModel`): standardised features -> Dense(H) -> tanh -> Dense(H) -> tanh ->
Dense(2), two logits: P(R_g) (the paper's reinforcement) and P(held) (R_g and the object
lifted and still held: the strict success, which is what clears a table). The ranking score
is P(held). Loss: the mean of the two heads' binary cross-entropies, each training row
weighted so that every training scene weighs the same; AdamW (`optax.adamw`) on minibatches
drawn by `jax.random` inside one jitted `lax.scan`: the same seed gives bit-identical
parameters (`fit`). Defaults H = 32, 3000 steps of 1024 rows, learning rate 3e-3, weight decay
1e-4: 2 k parameters, a 20 kB file (`save` / `load`; the shipped one is
`mjxgrasp/data/ranking.npz`, `load_default`).

Online update (`update`): a few plain SGD steps on the binary cross-entropy of the rows just
observed (the reinforcements of the current episode), on the output layer only: a logistic
regression on the frozen hidden features, so an outcome moves every hypothesis's logit by an
amount proportional to (1 + h(x') . h(x)), its similarity to the tried one x in the model's
own hidden space (the shared bias term shifts all and changes no order). A failure lowers the
hypothesis tried and those like it; a success raises them (`tests/reflex/test_ranking.py` checks the
direction). Updating every layer instead wrecked the model: one failure at the same rate sent
the tried grasp's P(held) from 0.999 to 0.000 and raised the mean of all the others 2.5 times.
The rate, 0.1 for 5 steps, was set from score shifts on a training scene (clutter seed 1001,
an interim model): one failure of the top hypothesis takes its P(held) from 0.98 to 0.46 and
changes 18 of the top 100, where 0.05 changed 12 and 0.2 raised the dissimilar ones 4 times.

Baselines (the paper gives no order within a cue selection):
  heuristic  the paper's cue filters as a priority: hypotheses picked by gr+pl+col first, then
             gr+pl, then gr+col, then gr, then the rest (the order of the paper's Table I
             precision); within a level a seeded random permutation (`heuristic_order`);
  random     a seeded permutation of all valid hypotheses (`random_order`).

Diversity (not in the paper; issue 18). The learned order's best hypotheses crowd together:
a grasp that scores high has near copies (neighbouring primitive pairs of the same edges) that
score as high, so a scene's top 20 sit on one object. `nms` is greedy non-maximum suppression
over grasp poses: walking the order, a hypothesis is dropped when a kept one (or a grasp
already tried, `prior`) has its centre within `NMS_DIST` = 3 cm, its approach within
`NMS_ANGLE` = 45 deg and its finger axis within 45 deg up to sign (`pose_near`; the parallel
jaw turned 180 deg about its approach is the same grasp). The EGA type is not compared: two
types at one pose touch the same spot. Over poses, not per object: the primitives' `object_id`
comes from the renderer's segmentation (the simulator's ground truth), which a camera does not
give, and the pipeline has no vision-side segment label; a rule that kept one grasp per object
would use knowledge the system does not have. The thresholds were set before any grasp was
ranked with them (3 cm: about half the smallest object's footprint; 45 deg: half the angle
between a side and a top approach). What a top k covers is counted by `distinct_objects`
(labels of what it grasps or touches) and `position_clusters` (single-linkage clusters of the
grasp centres at `CLUSTER_RADIUS` = 3 cm).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import optax

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.erg import cues as cue_mod
from mjxgrasp.erg.egas import HYPOTHESES_PER_PAIR
from mjxgrasp.errors import InputError
from mjxgrasp.types import EGA1, EGA2, EGA3, EGA4, EGA5, Grasps, Primitives3D

FEATURES = ("cop", "col", "coc", "cop_g", "coc_g", "plane_ok", "group_i", "group_j",
            "same_group", "ega1", "ega2", "ega3", "ega4", "ega5", "approach_z", "normal_z",
            "height", "clearance", "distance", "density_2cm", "density_5cm", "corridor",
            "top_gap")
# Priority of the heuristic order: the cue combinations by the paper's Table I precision.
HEURISTIC_LEVELS = ("gr+pl+col", "gr+pl", "gr+col", "gr")
FORMAT = "mjxgrasp.erg.ranking"  # the format name files carry (the module moved; files kept)
VERSION = 1
DEFAULT_MODEL_PATH = pathlib.Path(__file__).resolve().parent.parent / "data" / "ranking.npz"

_VOXEL = 0.005  # m, density grid and height map cell
_NEAR, _FAR = 0.02, 0.05  # m, half-sizes of the density cubes
_CORRIDOR = 0.015  # m, half-size of the corridor cubes
_CORRIDOR_T = (0.25, 0.5, 0.75, 1.0)  # fractions of the pre-grasp distance
_TOP_RADIUS = 0.03  # m, horizontal reach of top_gap
_APPROACH_DIST = 0.10  # m, default pre-grasp distance (SimConfig.approach_dist)
_SCORE_CHUNK = 1 << 18  # rows per jitted scoring call (smaller sets: padded to a power of 2)
_PAD_PRIMITIVES = 64  # relations are computed on sets padded to a multiple of this
_NMS_CHUNK = 4096  # rows of the order compared with the kept ones at once
_MIN_BUFFER = 16  # online update buffers are padded to a power of 2, at least this
ONLINE_LR = 0.1
ONLINE_STEPS = 5
NMS_DIST = 0.03  # m, a grasp this close to a better one (and within NMS_ANGLE) is suppressed
NMS_ANGLE = 45.0  # deg, between approaches and between finger axes (up to sign)
CLUSTER_RADIUS = 0.03  # m, grasp centres closer than this are one position (diversity counts)


# -- the pool and its features ------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Pool:
    """Every hypothesis of one primitive set, with its features (NumPy).

    Fields:
      grasps: `Grasps` (M = 8 C(N, 2)), the order of `cues.generate(prims, "none")`.
      features: (M, F) float32, columns `FEATURES`.
      level: (M,) int, heuristic priority: index into `HEURISTIC_LEVELS` of the first cue
        combination that picks the hypothesis, len(HEURISTIC_LEVELS) for the rest.
    """

    grasps: Grasps
    features: np.ndarray
    level: np.ndarray

    @property
    def m(self) -> int:
        return self.grasps.m


def pair_index(i, j, n: int) -> np.ndarray:
    """Row-major index of the unordered pair (i, j), i != j, among the C(n, 2) pairs i < j."""
    i, j = np.minimum(i, j).astype(np.int64), np.maximum(i, j).astype(np.int64)
    return i * n - i * (i + 1) // 2 + (j - i - 1)


def make_pool(prims: Primitives3D, cfg: GeometryConfig | None = None, *,
              approach_dist: float = _APPROACH_DIST, with_features: bool = True,
              representative: str = "centre") -> Pool:
    """All hypotheses of `prims` with their features and heuristic levels (module docstring).

    `approach_dist` [m]: the pre-grasp distance of the execution protocol (corridor and
    clearance features). `with_features=False` leaves `features` empty, (M, 0): all the
    heuristic and random orders need. `representative`: the grouped cue filters' rule
    (`erg.cues`), which decides `level` only (no feature depends on it). The hypotheses and
    their features are computed on the device in one program (`_device_pool`), then copied to
    the host.
    """
    from mjxgrasp import frames

    cfg = cfg or default_config()
    ctx = cue_mod.Context(prims, cfg, padded_relations(prims, cfg))
    n = prims.n
    m = HYPOTHESES_PER_PAIR * (n * (n - 1) // 2)
    g, tables = _device_pool(prims, ctx, cfg)
    grasps = frames.to_numpy(jax.tree_util.tree_map(lambda x: x[:m], g))
    feats = np.zeros((m, 0), np.float32)
    if with_features:
        feats = np.asarray(_features_jit(tables, g, approach_dist))[:m]
    level = np.full(m, len(HEURISTIC_LEVELS), np.int64)
    for k, name in reversed(list(enumerate(HEURISTIC_LEVELS))):
        sel = ctx.select(cue_mod.parse_cues(name), representative)
        if sel.pairs:
            level[_rows_of(sel.pair_i, sel.pair_j, n)] = k
    return Pool(grasps=grasps, features=feats, level=level)


def _rows_of(pi, pj, n: int) -> np.ndarray:
    """Pool rows (8 per pair, pair-major) of the pairs (pi, pj)."""
    return (HYPOTHESES_PER_PAIR * pair_index(pi, pj, n)[:, None]
            + np.arange(HYPOTHESES_PER_PAIR)[None, :]).ravel()


def top_learned(model: "RankModel", prims: Primitives3D, cfg: GeometryConfig | None = None, *,
                k: int = 4096, approach_dist: float = _APPROACH_DIST):
    """The k valid hypotheses of the pool with the highest P(held), best first, without copying
    the pool to the host (the reflex loop's ranking): (rows into the pool order (k',),
    their Grasps, their features (k', F), their scores (k',))."""
    from mjxgrasp import frames

    cfg = cfg or default_config()
    n = prims.n
    ctx = cue_mod.Context(prims, cfg, padded_relations(prims, cfg))
    g, tables = _device_pool(prims, ctx, cfg)
    # k capped by the padded pool, not the real one: one compiled program per pool bucket
    # (the padding rows score -inf and are dropped below)
    kk = int(min(k, g.ega.shape[0])) if n >= 2 else 0
    if kk == 0:
        e = np.zeros(0, np.int64)
        return e, frames.to_numpy(jax.tree_util.tree_map(lambda x: x[:0], g)), \
            np.zeros((0, len(FEATURES)), np.float32), np.zeros(0)
    scores, rows, feats = _top_jit(model, tables, g, approach_dist, kk)
    rows, scores = np.asarray(rows, np.int64), np.asarray(scores, np.float64)
    keep = np.isfinite(scores)  # invalid hypotheses score -inf
    rows, scores = rows[keep], scores[keep]
    grasps = frames.to_numpy(jax.tree_util.tree_map(lambda x: x[rows], g))
    return rows, grasps, np.asarray(feats)[keep], 1.0 / (1.0 + np.exp(-scores))


def padded_relations(prims: Primitives3D, cfg: GeometryConfig | None = None):
    """`erg.relations.relations` of `prims`, computed on the set padded to a multiple of
    `_PAD_PRIMITIVES` primitives (copies of the last one) and cut back to N x N: the values of
    the real pairs are the same, and a loop that sees a few more or fewer primitives each time
    reuses one compiled program instead of compiling one per N."""
    from mjxgrasp.erg.relations import relations, to_numpy
    from mjxgrasp.types import Relations

    n = prims.n
    m = _padded(n, _PAD_PRIMITIVES)
    if n == 0 or m == n:
        return to_numpy(relations(prims, cfg))
    big = dataclasses.replace(prims, **{k: _pad_rows(np.asarray(getattr(prims, k)), m)
                                        for k in ("position", "direction", "xy", "theta",
                                                  "color", "phase", "object_id")},
                              neighbors=np.full((m, 0), -1, np.int64))
    rel = to_numpy(relations(big, cfg))
    return Relations(**{k: getattr(rel, k)[:n, :n] for k in ("cop", "col", "coc", "plane_ok")})


def _bucket(p: int) -> int:
    """p rounded up to one of 8 sizes per octave (>= 64): at most 12.5 % of padding, and a
    loop whose pair count drifts reuses a few compiled programs."""
    if p <= 64:
        return 64
    step = 1 << max(0, (p - 1).bit_length() - 4)
    return -(-p // step) * step


def _pad_rows(a: np.ndarray, m: int) -> np.ndarray:
    """`a` (n, ...) grown to m rows with copies of its last row."""
    return np.concatenate([a, np.repeat(a[-1:], m - a.shape[0], axis=0)])


def _padded(n: int, multiple: int) -> int:
    return max(multiple, -(-int(n) // multiple) * multiple)


# The per-scene tables the feature kernel reads (host-built, padded to few distinct shapes so
# that a loop reuses its compiled programs).
@functools.partial(jax.tree_util.register_dataclass,
                   data_fields=["rel", "gsize", "label", "pos", "grid", "grid_origin",
                                "grid_lim", "grid_stride", "hmap", "hmap_origin", "hmap_shape"],
                   meta_fields=[])
@dataclasses.dataclass(frozen=True)
class _Tables:
    """rel (6, Np, Np): cop, col, coc, cop_g, coc_g (clipped to [0, 1]), plane_ok; gsize (Np,)
    log(1 + large-group size); label (Np,) large group, -1 none; pos (Np, 3) [m]; grid: the
    flat integral volume of primitive counts (5 mm voxels) from grid_origin (3,) [m], grid_lim
    (3,) voxels, grid_stride (3,); hmap: the flat height map (highest primitive within
    `_TOP_RADIUS`, -1e9 where none) from hmap_origin (2,) [m], hmap_shape (2,) cells."""

    rel: object
    gsize: object
    label: object
    pos: object
    grid: object
    grid_origin: object
    grid_lim: object
    grid_stride: object
    hmap: object
    hmap_origin: object
    hmap_shape: object


_NO_TOP = -1e9  # height map value where no primitive is near


def _tables(prims: Primitives3D, ctx: "cue_mod.Context", xp=np) -> _Tables:
    from scipy.ndimage import maximum_filter

    n = prims.n
    npad = _padded(n, _PAD_PRIMITIVES)
    rel, groups = ctx.rel, ctx.groups
    cop_g, coc_g = ctx.group_min
    stack = np.zeros((6, npad, npad), np.float32)
    for k, v in enumerate((rel.cop, rel.col, rel.coc, np.clip(cop_g, 0, 1),
                           np.clip(coc_g, 0, 1), rel.plane_ok)):
        stack[k, :n, :n] = v
    label = np.full(npad, -1, np.int32)
    label[:n] = groups.large
    size = np.asarray(groups.size)
    gsize = np.zeros(npad, np.float32)
    gsize[:n] = np.log1p(np.where(groups.large >= 0, size[np.maximum(groups.large, 0)]
                                  if size.size else 0, 0))
    pos = np.asarray(prims.position, np.float64).reshape(-1, 3)
    pts = pos if n else np.full((1, 3), 1e3)  # nothing anywhere near
    reach = max(_FAR, _CORRIDOR) + 2 * _VOXEL
    origin = pts.min(0) - reach
    shape = np.ceil((pts.max(0) + reach - origin) / _VOXEL).astype(int) + 1
    shape = np.array([_padded(d, 16) for d in shape])
    vol = np.zeros(shape, np.int32)
    np.add.at(vol, tuple(np.floor((pts[:n] - origin) / _VOXEL).astype(int).T), 1)
    integral = np.zeros(shape + 1, np.int32)
    integral[1:, 1:, 1:] = vol.cumsum(0).cumsum(1).cumsum(2)
    stride = np.array([(shape[1] + 1) * (shape[2] + 1), shape[2] + 1, 1], np.int32)
    r = int(round(_TOP_RADIUS / _VOXEL))
    horigin = pts[:, :2].min(0) - (r + 1) * _VOXEL
    hshape = np.ceil((pts[:, :2].max(0) + (r + 1) * _VOXEL - horigin) / _VOXEL).astype(int) + 1
    hshape = np.array([_padded(d, 16) for d in hshape])
    hmap = np.full(hshape, -np.inf)
    if n:
        np.maximum.at(hmap, tuple(np.floor((pos[:, :2] - horigin) / _VOXEL).astype(int).T),
                      pos[:, 2])
    hmap = maximum_filter(hmap, size=2 * r + 1, mode="constant", cval=-np.inf)
    posp = np.zeros((npad, 3), np.float32)
    posp[:n] = pos
    # the flat grid and height map padded at the end to a `_bucket` length (never indexed:
    # lookups stay inside grid_lim / hmap_shape), so scenes of other extents share a program
    flat = lambda a, fill: np.pad(a.ravel(), (0, _bucket(a.size) - a.size),  # noqa: E731
                                  constant_values=fill)
    t = _Tables(rel=stack, gsize=gsize, label=label, pos=posp, grid=flat(integral, 0),
                grid_origin=origin.astype(np.float32), grid_lim=shape.astype(np.float32),
                grid_stride=stride, hmap=flat(np.where(np.isfinite(hmap), hmap, _NO_TOP)
                                              .astype(np.float32), _NO_TOP),
                hmap_origin=horigin.astype(np.float32),
                hmap_shape=hshape.astype(np.int32))
    return t if xp is np else jax.tree_util.tree_map(jnp.asarray, t)


def _device_pool(prims: Primitives3D, ctx, cfg: GeometryConfig):
    """Every hypothesis of `prims` on the device (JAX Grasps, pairs padded to a `_bucket`
    size: rows past 8 C(N, 2) are padding, valid False) and the feature tables."""
    from mjxgrasp.erg.egas import egas_arrays

    n = prims.n
    iu, ju = np.triu_indices(n, 1)
    pp = _bucket(iu.size)
    pi = np.zeros(pp, np.int32)
    pj = np.zeros(pp, np.int32)
    pi[:iu.size], pj[:iu.size] = iu, ju
    if n < 2:
        pos, dirn = np.zeros((2, 3)), np.tile([1.0, 0, 0], (2, 1))
    else:  # padded with copies of the last primitive (no pair indexes them): fewer programs
        npad = _padded(n, _PAD_PRIMITIVES)
        pos = _pad_rows(np.asarray(prims.position), npad)
        dirn = _pad_rows(np.asarray(prims.direction), npad)
    g = egas_arrays(jnp.asarray(pos, jnp.float32), jnp.asarray(dirn, jnp.float32),
                    jnp.asarray(prims.viewpoint, jnp.float32), jnp.asarray(pi), jnp.asarray(pj),
                    cfg)
    real = jnp.arange(g.ega.shape[0]) < HYPOTHESES_PER_PAIR * iu.size
    g = dataclasses.replace(g, valid=g.valid & real)
    return g, _tables(prims, ctx, jnp)


def _kernel(xp, t: _Tables, gi, gj, ega, p, n, a, delta, approach_dist):
    """(M, F) float32 features (module docstring) of M hypotheses: pair (gi, gj) (M,) int,
    EGA (M,), centre p, approach n, finger-plane normal a (M, 3), opening delta (M,); written
    once for NumPy (the reference) and jax.numpy (the device pool)."""
    f32 = np.float32
    rel = [t.rel[k][gi, gj] for k in range(6)]
    same = (t.label[gi] >= 0) & (t.label[gi] == t.label[gj])
    onehot = [(ega == e).astype(f32) for e in (EGA1, EGA2, EGA3, EGA4, EGA5)]
    low = xp.minimum(_low_point(xp, p, n, a, delta),
                     _low_point(xp, p - approach_dist * n, n, a, delta))
    dist = xp.sqrt(xp.sum((t.pos[gi] - t.pos[gj]) ** 2, axis=-1))
    corridor = sum(_count(xp, t, p - f32(s * approach_dist) * n, _CORRIDOR) for s in _CORRIDOR_T)
    cols = [*rel, t.gsize[gi], t.gsize[gj], same.astype(f32), *onehot, n[:, 2], a[:, 2],
            p[:, 2], low, dist, xp.log1p(_count(xp, t, p, _NEAR).astype(f32)),
            xp.log1p(_count(xp, t, p, _FAR).astype(f32)), xp.log1p(corridor.astype(f32)),
            _top_gap(xp, t, p)]
    return xp.stack([xp.asarray(c, dtype=f32) for c in cols], axis=1)


def _low_point(xp, p, n, a, delta):
    """(M,) lowest z [m] of the gripper's palm and finger boxes with its centre at p (M, 3),
    approach n, finger-plane normal a (M, 3) and opening delta (M,) (`types.GRIPPER`, the
    dimensions `sim.gripper` builds)."""
    from mjxgrasp.types import GRIPPER as G

    cz = a[:, 0] * n[:, 1] - a[:, 1] * n[:, 0]  # z of the closing axis a x n
    acz, az, nz = xp.abs(cz), xp.abs(a[:, 2]), xp.abs(n[:, 2])
    fx, fy, fz = G.finger_half
    finger_z = G.tip_ext - fz
    palm_z = G.tip_ext - 2 * fz - G.palm_half[2]
    half0 = xp.clip(delta, 0.0, G.max_opening) / 2
    low = p[:, 2] + n[:, 2] * palm_z - (acz * G.palm_half[0] + az * G.palm_half[1]
                                        + nz * G.palm_half[2])
    for s in (-1.0, 1.0):
        centre = p[:, 2] + cz * s * (half0 + fx) + n[:, 2] * finger_z
        low = xp.minimum(low, centre - (acz * fx + az * fy + nz * fz))
    return low


def gripper_low_point(p, n, a, delta) -> np.ndarray:
    """(M,) lowest z [m] of the gripper's palm and finger boxes with the gripper centre at p
    (M, 3), approach n, finger-plane normal a (M, 3) and opening delta (M,) (`sim.gripper`)."""
    return _low_point(np, np.asarray(p, float), np.asarray(n, float), np.asarray(a, float),
                      np.asarray(delta, float))


def _count(xp, t: _Tables, q, half: float):
    """(M,) primitives in the cubes [q - half, q + half], from the integral: the voxels whose
    centres lie in the cube (to half a voxel on each side)."""
    u = (q - t.grid_origin) * np.float32(1.0 / _VOXEL)
    h = np.float32(half / _VOXEL)
    lo = (xp.clip(xp.floor(u - h + 0.5), 0, t.grid_lim).astype(np.int32) * t.grid_stride)
    hi = (xp.clip(xp.floor(u + h + 0.5), 0, t.grid_lim).astype(np.int32) * t.grid_stride)
    x0, y0, z0 = lo[:, 0], lo[:, 1], lo[:, 2]
    x1, y1, z1 = hi[:, 0], hi[:, 1], hi[:, 2]
    s = t.grid
    return (s[x1 + y1 + z1] - s[x0 + y1 + z1] - s[x1 + y0 + z1] - s[x1 + y1 + z0]
            + s[x0 + y0 + z1] + s[x0 + y1 + z0] + s[x1 + y0 + z0] - s[x0 + y0 + z0])


def _top_gap(xp, t: _Tables, p):
    """(M,) highest primitive within `_TOP_RADIUS` of p in x-y (a square) minus p_z, 0 if none."""
    q = xp.floor((p[:, :2] - t.hmap_origin) * np.float32(1.0 / _VOXEL)).astype(np.int32)
    inside = xp.all((q >= 0) & (q < t.hmap_shape), axis=1)
    qc = xp.clip(q, 0, t.hmap_shape - 1)
    top = t.hmap[qc[:, 0] * t.hmap_shape[1] + qc[:, 1]]
    ok = inside & (top > _NO_TOP / 2)
    return xp.where(ok, top - p[:, 2], 0.0)


def _grasp_args(g):
    return (g.pair_i, g.pair_j, g.ega, g.position, g.approach, g.normal, g.delta)


@functools.partial(jax.jit, static_argnames=("approach_dist",))
def _features_jit(t: _Tables, g, approach_dist):
    return _kernel(jnp, t, *_grasp_args(g), approach_dist)


@functools.partial(jax.jit, static_argnames=("approach_dist", "k"))
def _top_jit(model, t: _Tables, g, approach_dist, k):
    x = _kernel(jnp, t, *_grasp_args(g), approach_dist)
    z = _logits(model.params, model.mean, model.scale, x)[:, 1]
    z = jnp.where(g.valid, z, -jnp.inf)
    top, rows = jax.lax.top_k(z, k)
    return top, rows, x[rows]


def features(prims: Primitives3D, grasps: Grasps, ctx: "cue_mod.Context | None" = None, *,
             approach_dist: float = _APPROACH_DIST) -> np.ndarray:
    """(M, F) float32 features of any `grasps` made from `prims` (module docstring), in NumPy:
    the reference of the device pool's. `ctx`: the primitives' `cues.Context`, made if None."""
    ctx = ctx or cue_mod.Context(prims, default_config())
    t = _tables(prims, ctx, np)
    g = grasps
    return _kernel(np, t, np.asarray(g.pair_i), np.asarray(g.pair_j), np.asarray(g.ega),
                   np.asarray(g.position, np.float32), np.asarray(g.approach, np.float32),
                   np.asarray(g.normal, np.float32), np.asarray(g.delta, np.float32),
                   approach_dist)


# -- diversity: non-maximum suppression over grasp poses, and what a top k covers -------------


def pose_near(position, approach, normal, p, n, a, dist: float = None,
              angle: float = None) -> np.ndarray:
    """(M,) bool: which of M poses (position (M, 3) [m], approach (M, 3), normal (M, 3), unit)
    lie within `dist` [m] and `angle` [deg] of the one pose (p, n, a) (module docstring,
    "Diversity"): |position - p| < dist, the approaches less than `angle` apart and the finger
    axes less than `angle` apart up to sign (the parallel jaw is the same grasp turned by
    180 deg about its approach). Defaults `NMS_DIST`, `NMS_ANGLE`."""
    dist = NMS_DIST if dist is None else float(dist)
    cos = math.cos(math.radians(NMS_ANGLE if angle is None else float(angle)))
    position = np.asarray(position, np.float64).reshape(-1, 3)
    d = np.linalg.norm(position - np.asarray(p, np.float64), axis=1)
    ca = np.asarray(approach, np.float64).reshape(-1, 3) @ np.asarray(n, np.float64)
    cn = np.abs(np.asarray(normal, np.float64).reshape(-1, 3) @ np.asarray(a, np.float64))
    return (d < dist) & (ca > cos) & (cn > cos)


def nms(grasps: Grasps, order, *, dist: float = None, angle: float = None, k: int | None = None,
        prior: Grasps | None = None) -> np.ndarray:
    """Greedy non-maximum suppression over grasp poses (module docstring, "Diversity").

    Walks `order` (rows of `grasps`, best first) and keeps a row unless a kept row, or one of
    the `prior` poses (grasps already tried: they suppress and are never returned), is within
    `dist` [m] and `angle` [deg] of it (`pose_near`). Stops after `k` kept rows (all when None).
    Returns the kept rows, in `order`'s order. float64 throughout.
    """
    order = np.asarray(order, np.int64)
    pos = np.asarray(grasps.position, np.float64)
    app = np.asarray(grasps.approach, np.float64)
    nor = np.asarray(grasps.normal, np.float64)
    sup = []
    if prior is not None and prior.m:
        pp, pn, pa = (np.asarray(getattr(prior, f), np.float64)
                      for f in ("position", "approach", "normal"))
        sup = [(pp[i], pn[i], pa[i]) for i in range(prior.m)]
    kept: list[int] = []
    limit = order.size if k is None else int(k)
    for s in range(0, order.size, _NMS_CHUNK):
        if len(kept) >= limit:
            break
        rows = order[s:s + _NMS_CHUNK]
        alive = np.ones(rows.size, bool)
        for p, n, a in sup:  # earlier kept rows and the prior poses
            alive &= ~pose_near(pos[rows], app[rows], nor[rows], p, n, a, dist, angle)
        rows = rows[alive]
        while rows.size and len(kept) < limit:
            r = int(rows[0])
            kept.append(r)
            sup.append((pos[r], app[r], nor[r]))
            rest = rows[1:]
            rows = rest[~pose_near(pos[rest], app[rest], nor[rest], pos[r], app[r], nor[r],
                                   dist, angle)]
    return np.asarray(kept, np.int64)


def position_clusters(position, radius: float = CLUSTER_RADIUS) -> int:
    """Number of clusters of grasp centres (position (K, 3) [m]): the connected components of
    the graph joining two centres closer than `radius` (single linkage; independent of the
    order). 0 for no grasp."""
    p = np.asarray(position, np.float64).reshape(-1, 3)
    n = p.shape[0]
    label = np.arange(n)
    near = np.linalg.norm(p[:, None] - p[None], axis=-1) < radius
    for _ in range(n):  # label propagation: each node takes the smallest label it reaches
        new = np.where(near, label[None, :], n).min(1)
        if np.array_equal(new, label):
            break
        label = new
    return int(np.unique(label).size)


def distinct_objects(objects) -> int:
    """Number of distinct objects among labels (>= 0; -1, no object, is not counted)."""
    o = np.asarray(objects).reshape(-1)
    return int(np.unique(o[o >= 0]).size)


# -- baselines -------------------------------------------------------------------------------


def random_order(valid: np.ndarray, seed: int) -> np.ndarray:
    """Indices of the valid hypotheses in a seeded random order (numpy PCG64)."""
    rows = np.flatnonzero(np.asarray(valid, bool))
    return rows[np.random.default_rng(seed).permutation(rows.size)]


def heuristic_order(level: np.ndarray, valid: np.ndarray, seed: int) -> np.ndarray:
    """Indices of the valid hypotheses by cue level (`Pool.level`, lowest first), ties in a
    seeded random order (the paper gives none within a selection)."""
    rows = random_order(valid, seed)
    return rows[np.argsort(np.asarray(level)[rows], kind="stable")]


def learned_order(model: "RankModel", feats: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Indices of the valid hypotheses by decreasing P(held); ties by index."""
    rows = np.flatnonzero(np.asarray(valid, bool))
    s = score(model, feats[rows])
    return rows[np.argsort(-s, kind="stable")]


def baseline_candidates(prims: Primitives3D, method: str, seed, k: int = 4096,
                        cfg: GeometryConfig | None = None) -> tuple[np.ndarray, Grasps]:
    """The first valid hypotheses (up to k) of the pool in the order of 'heuristic' or
    'random', without generating the whole pool: what the reflex loop needs of a baseline.

    The same orders as `heuristic_order` / `random_order` in distribution (not draw for draw):
    the cue-level hypotheses by level, ties in a seeded order, then uniformly drawn rows of the
    rest; invalid ones dropped. Returns (rows: indices into the pool order, their Grasps).
    """
    from mjxgrasp import frames
    from mjxgrasp.erg.egas import egas

    if method not in ("heuristic", "random"):
        raise ValueError(f"method must be 'heuristic' or 'random', got {method!r}")
    cfg = cfg or default_config()
    n = prims.n
    total = HYPOTHESES_PER_PAIR * (n * (n - 1) // 2)
    empty = np.zeros(0, np.int64)
    if total == 0:
        z = np.zeros((0, 3))
        return empty, frames.make_grasps(z, z, z, empty, np.zeros(0))
    rng = np.random.default_rng(seed)
    grouped = empty
    if method == "heuristic":
        ctx = cue_mod.Context(prims, cfg, padded_relations(prims, cfg))
        rows, levels = [], []
        for lvl, name in enumerate(HEURISTIC_LEVELS):
            sel = ctx.select(cue_mod.parse_cues(name))
            r = _rows_of(sel.pair_i, sel.pair_j, n)
            rows.append(r)
            levels.append(np.full(r.size, lvl))
        rows, levels = np.concatenate(rows), np.concatenate(levels)
        tie = rng.permutation(rows.size)
        order = np.lexsort((tie, levels))
        rows = rows[order]
        _, first = np.unique(rows, return_index=True)  # each row at its best level
        grouped = rows[np.sort(first)]
    extra = min(total - grouped.size, k + grouped.size)
    rest = rng.choice(total, size=min(total, extra + grouped.size), replace=False)
    rest = rest[~np.isin(rest, grouped)][:extra]
    rows = np.concatenate([grouped, rest]).astype(np.int64)
    iu, ju = np.triu_indices(n, 1)
    pair, kk = rows // HYPOTHESES_PER_PAIR, rows % HYPOTHESES_PER_PAIR
    up, inv = np.unique(pair, return_inverse=True)
    g = frames.to_numpy(egas(prims, iu[up], ju[up], cfg))
    from mjxgrasp.types import take

    cand = take(g, HYPOTHESES_PER_PAIR * inv.reshape(-1) + kk)
    ok = np.flatnonzero(np.asarray(cand.valid, bool))[:k]
    return rows[ok], take(cand, ok)


# -- the model -------------------------------------------------------------------------------


@functools.partial(jax.tree_util.register_dataclass,
                   data_fields=["mean", "scale", "w1", "b1", "w2", "b2", "w3", "b3"],
                   meta_fields=[])
@dataclasses.dataclass(frozen=True)
class RankModel:
    """The success predictor: standardisation + a 2-hidden-layer tanh MLP with two logits.

    Fields (F features, H hidden units):
      mean, scale: (F,) feature standardisation (training rows; scale 1 for a constant one).
      w1 (F, H), b1 (H,), w2 (H, H), b2 (H,), w3 (H, 2), b3 (2,): the layers; logit 0 is
        R_g, logit 1 is held.
    """

    mean: jax.Array
    scale: jax.Array
    w1: jax.Array
    b1: jax.Array
    w2: jax.Array
    b2: jax.Array
    w3: jax.Array
    b3: jax.Array

    @property
    def params(self) -> dict:
        return {k: getattr(self, k) for k in ("w1", "b1", "w2", "b2", "w3", "b3")}

    def with_params(self, params: dict) -> "RankModel":
        return dataclasses.replace(self, **params)


_ARRAYS = ("mean", "scale", "w1", "b1", "w2", "b2", "w3", "b3")


def _logits(params: dict, mean, scale, x):
    h = jnp.tanh(((x - mean) / scale) @ params["w1"] + params["b1"])
    h = jnp.tanh(h @ params["w2"] + params["b2"])
    return h @ params["w3"] + params["b3"]


def _loss(params, mean, scale, x, y, w):
    """Weighted mean over rows of the two heads' mean binary cross-entropy; y (B, 2) in {0, 1}."""
    z = _logits(params, mean, scale, x)
    bce = optax.sigmoid_binary_cross_entropy(z, y).mean(-1)
    return jnp.sum(w * bce) / jnp.maximum(jnp.sum(w), 1e-12)


def _init(key, n_features: int, hidden: int) -> dict:
    k1, k2, k3 = jax.random.split(key, 3)
    glorot = jax.nn.initializers.glorot_normal()
    return {"w1": glorot(k1, (n_features, hidden)), "b1": jnp.zeros(hidden),
            "w2": glorot(k2, (hidden, hidden)), "b2": jnp.zeros(hidden),
            "w3": glorot(k3, (hidden, 2)) * 0.1, "b3": jnp.zeros(2)}


@functools.partial(jax.jit, static_argnames=("hidden", "steps", "batch", "lr", "weight_decay"))
def _train(key, x, y, w, mean, scale, *, hidden, steps, batch, lr, weight_decay):
    key_init, key_batch = jax.random.split(key)
    params = _init(key_init, x.shape[1], hidden)
    opt = optax.adamw(optax.cosine_decay_schedule(lr, steps, alpha=0.1),
                      weight_decay=weight_decay)
    state = opt.init(params)
    prob = w / jnp.sum(w)
    grad = jax.grad(_loss)

    def step(carry, k):
        params, state = carry
        rows = jax.random.choice(k, x.shape[0], (batch,), p=prob)
        g = grad(params, mean, scale, x[rows], y[rows], jnp.ones(batch))
        upd, state = opt.update(g, state, params)
        return (optax.apply_updates(params, upd), state), None

    (params, _), _ = jax.lax.scan(step, (params, state), jax.random.split(key_batch, steps))
    return params


def fit(x, y_rg, y_held, *, seed: int = 0, weights=None, hidden: int = 32, steps: int = 3000,
        batch: int = 1024, lr: float = 3e-3, weight_decay: float = 1e-4) -> RankModel:
    """Train a `RankModel` on executed hypotheses (module docstring).

    Args:
      x: (R, F) features (`features`); y_rg, y_held: (R,) bool outcomes (code == R_g, held).
      seed: `jax.random` seed of the initialisation and of the minibatches: same seed, same
        data, same parameters.
      weights: (R,) row weights (minibatches are drawn in proportion), default uniform.
      hidden, steps, batch, lr, weight_decay: the architecture and the AdamW schedule
        (cosine decay to 0.1 lr).
    Raises:
      ValueError: shapes that do not match, or no rows.
    """
    x = np.asarray(x, np.float32)
    r = x.shape[0]
    if x.ndim != 2 or x.shape[1] != len(FEATURES) or r == 0:
        raise ValueError(f"x must be (R > 0, {len(FEATURES)}), got {x.shape}")
    y = np.stack([np.asarray(y_rg, bool), np.asarray(y_held, bool)], 1).astype(np.float32)
    if y.shape[0] != r:
        raise ValueError(f"{r} feature rows but {y.shape[0]} outcomes")
    w = np.ones(r, np.float32) if weights is None else np.asarray(weights, np.float32)
    if w.shape != (r,) or not np.all(w >= 0) or w.sum() <= 0:
        raise ValueError("weights must be (R,), >= 0, not all 0")
    mean = x.mean(0)
    scale = x.std(0)
    scale = np.where(scale > 1e-6, scale, 1.0).astype(np.float32)
    params = _train(jax.random.PRNGKey(seed), jnp.asarray(x), jnp.asarray(y), jnp.asarray(w),
                    jnp.asarray(mean), jnp.asarray(scale), hidden=int(hidden), steps=int(steps),
                    batch=int(batch), lr=float(lr), weight_decay=float(weight_decay))
    return RankModel(mean=jnp.asarray(mean), scale=jnp.asarray(scale), **params)


@jax.jit
def _logits_jit(model: RankModel, x):
    return _logits(model.params, model.mean, model.scale, x)


def logits(model: RankModel, x) -> np.ndarray:
    """(M, 2) float32 logits (R_g, held) of feature rows x (M, F), in chunks."""
    x = np.asarray(x, np.float32)
    if x.ndim != 2 or x.shape[1] != model.mean.shape[0]:
        raise ValueError(f"features must be (M, {model.mean.shape[0]}), got {x.shape}")
    out = np.empty((x.shape[0], 2), np.float32)
    for s in range(0, x.shape[0], _SCORE_CHUNK):
        part = x[s:s + _SCORE_CHUNK]
        size = min(_SCORE_CHUNK, max(1024, 1 << max(0, part.shape[0] - 1).bit_length()))
        z = _logits_jit(model, jnp.asarray(np.pad(part, ((0, size - part.shape[0]), (0, 0)))))
        out[s:s + part.shape[0]] = np.asarray(z)[:part.shape[0]]
    return out


def score(model: RankModel, x) -> np.ndarray:
    """(M,) P(held) of feature rows x (M, F): the ranking score."""
    return 1.0 / (1.0 + np.exp(-logits(model, x)[:, 1].astype(np.float64)))


@functools.partial(jax.jit, static_argnames=("steps", "lr"))
def _sgd(model: RankModel, x, y, w, *, steps, lr):
    opt = optax.sgd(lr)
    head = {"w3": model.w3, "b3": model.b3}
    frozen = {k: v for k, v in model.params.items() if k not in head}
    state = opt.init(head)

    def loss(head):
        return _loss({**frozen, **head}, model.mean, model.scale, x, y, w)

    grad = jax.grad(loss)
    for _ in range(steps):
        upd, state = opt.update(grad(head), state, head)
        head = optax.apply_updates(head, upd)
    return model.with_params(head)


def update(model: RankModel, x, y_rg, y_held, *, lr: float = ONLINE_LR,
           steps: int = ONLINE_STEPS) -> RankModel:
    """The model after `steps` SGD steps of rate `lr` on the rows x (R, F) just observed with
    outcomes y_rg, y_held (R,) bool: the online update from reinforcements (module docstring)."""
    x = np.atleast_2d(np.asarray(x, np.float32))
    y = np.stack([np.atleast_1d(np.asarray(y_rg, bool)),
                  np.atleast_1d(np.asarray(y_held, bool))], 1).astype(np.float32)
    if y.shape[0] != x.shape[0]:
        raise ValueError(f"{x.shape[0]} feature rows but {y.shape[0]} outcomes")
    r = x.shape[0]
    if r == 0 or steps < 1:
        return model
    size = max(_MIN_BUFFER, 1 << max(0, r - 1).bit_length())  # padded rows weigh 0
    w = np.zeros(size, np.float32)
    w[:r] = 1.0
    x = np.pad(x, ((0, size - r), (0, 0)))
    y = np.pad(y, ((0, size - r), (0, 0)))
    return _sgd(model, jnp.asarray(x), jnp.asarray(y), jnp.asarray(w), steps=int(steps),
                lr=float(lr))


# -- files -----------------------------------------------------------------------------------


def save(path, model: RankModel, *, meta: dict | None = None) -> pathlib.Path:
    """Write `model` (and JSON-able `meta`) to the `.npz` file `path` (`mjxgrasp.npzfile`);
    returns the path."""
    from mjxgrasp import npzfile

    header = {"format": FORMAT, "version": VERSION, "features": list(FEATURES),
              "meta": dict(meta or {})}
    arrays = {k: np.asarray(getattr(model, k), np.float32) for k in _ARRAYS}
    return npzfile.write(path, arrays, header)


def load(path) -> tuple[RankModel, dict]:
    """Read a file written by `save`: (model, meta).

    Raises:
      ValueError: naming the file, when it cannot be read, is of another format or version,
        was trained on other features, or holds arrays whose shapes do not fit.
    """
    from mjxgrasp import npzfile

    path = pathlib.Path(path)
    files, header = npzfile.read(path, "a ranking model")
    npzfile.check(path, header, FORMAT, VERSION, "a ranking model")
    if header.get("features") != list(FEATURES):
        raise InputError(f"{path}: trained on other features than this code computes")
    missing = [k for k in _ARRAYS if k not in files]
    if missing:
        raise InputError(f"{path}: missing arrays {', '.join(missing)}")
    f, h = len(FEATURES), files["b1"].shape[0] if files["b1"].ndim == 1 else -1
    want = {"mean": (f,), "scale": (f,), "w1": (f, h), "b1": (h,), "w2": (h, h), "b2": (h,),
            "w3": (h, 2), "b3": (2,)}
    bad = [f"{k} {files[k].shape} != {want[k]}" for k in _ARRAYS if files[k].shape != want[k]]
    if h < 1 or bad:
        raise InputError(f"{path}: array shapes do not fit: {'; '.join(bad)}")
    if not all(np.all(np.isfinite(files[k])) for k in _ARRAYS):
        raise InputError(f"{path}: non-finite model values")
    return RankModel(**{k: jnp.asarray(files[k]) for k in _ARRAYS}), dict(header.get("meta", {}))


@functools.lru_cache(maxsize=1)
def _default():
    return load(DEFAULT_MODEL_PATH)


def load_default() -> RankModel:
    """The shipped model (`mjxgrasp/data/ranking.npz`, trained by
    `experiments/learned_ranking.py --ship`)."""
    if not DEFAULT_MODEL_PATH.exists():
        raise ValueError(f"no shipped ranking model at {DEFAULT_MODEL_PATH}; train one with "
                         "experiments/learned_ranking.py --ship")
    return _default()[0]
