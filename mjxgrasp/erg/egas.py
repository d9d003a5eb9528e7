"""The five Elementary Grasping Actions: primitive pair -> 8 gripper poses (ERG sec. V.A).

For a pair Gamma = (Pi_1, Pi_2) = (i, j), with the formulas as written in the paper:
  d = Lambda_j - Lambda_i,  n_1 = Theta_i x d,  n_2 = Theta_j x d,
  sw = -1 if n_1 . n_2 < 0 else 1,  P_p = Lambda_i + d / 2,
  grad(p) = (n_1 + sw n_2) / |n_1 + sw n_2|.
A primitive lying on the joining line (|Theta x d^| < eps_sin) has n = 0 and contributes
nothing (the plane is the other's, as in `relations`); n_1 and n_2 are zeroed explicitly there.

Sign of the plane normal (the paper leaves it free): grad(p) is oriented toward the viewer,
grad(p) . (viewpoint - P_p) >= 0, with `Primitives3D.viewpoint` (zeros = the left camera centre
when the positions are in the left camera frame, which is then consistent). Only this one sign
is used: no extra hypotheses are invented (docs/readings.md sec. 5).

The 8 hypotheses of a pair, in this fixed order (index k = 0..7 within the pair):
  k  EGA   at         approach n       finger-plane normal a             opening delta
  0  EGA1  Lambda_i   -grad(p)         perp_n(Theta_i)/|.|               delta_pinch
  1  EGA1  Lambda_j   -grad(p)         perp_n(Theta_j)/|.|               delta_pinch
  2  EGA2  P_p        -grad(p)         n x d / |n x d|                   delta_closed
  3  EGA3  Lambda_i   d/|d|            n x grad(p)                       delta_pinch
  4  EGA3  Lambda_j   -d/|d|           n x grad(p)                       delta_pinch
  5  EGA4  Lambda_i - eps grad(p)   d/|d|    n x grad(p)                 delta_closed
  6  EGA4  Lambda_j - eps grad(p)  -d/|d|    n x grad(p)                 delta_closed
  7  EGA5  P_p        -grad(p)         n x d / |n x d|                   delta_open
EGA1/2/5 approach along -grad(p): the gripper comes from the viewer's side onto the plane.
EGA3/EGA4 approach along the joining line toward the other primitive; EGA4 sits eps below the
primitive (away from the viewer). For the "j" variants (k = 1, 4, 6) the reported pair is
(pair_i, pair_j) = (j, i): the gripper always sits at primitive `pair_i` (types.py).

The rotation is the matrix with columns (a x n, a, n) and rpy its extrinsic x-y-z angles (see
`mjxgrasp.frames`), a proper right-handed orthonormal frame by construction.

Undefined frames -> valid = False with finite placeholder values (never NaN): coincident
primitives, both primitives on the joining line (no plane), and for EGA1 an edge parallel to
the approach (perp_n(Theta) ~ 0; exactly that cannot happen, since Theta_i is orthogonal to n_1
and n_1 . (sw n_2) >= 0, so this is a guard against round-off only). Placeholders: n = (0, 0, -1), a = (0, 1, 0), position the
formula's (finite) value.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.frames import frame_to_rpy
from mjxgrasp.types import EGA1, EGA2, EGA3, EGA4, EGA5, Grasps, Primitives3D

# EGA type of hypothesis k of a pair, and whether the gripper sits at j (pair reported swapped).
EGA_ORDER = (EGA1, EGA1, EGA2, EGA3, EGA3, EGA4, EGA4, EGA5)
AT_J = (False, True, False, False, True, False, True, False)
HYPOTHESES_PER_PAIR = len(EGA_ORDER)

_TINY = 1e-30


def _norm(xp, v):
    return xp.sqrt(xp.sum(v * v, axis=-1, keepdims=True))


def _unit(xp, v):
    """v / |v| with a finite value where |v| = 0; returns (unit, norm (..., 1))."""
    nv = _norm(xp, v)
    return v / xp.maximum(nv, _TINY), nv


def _dot(xp, a, b):
    return xp.sum(a * b, axis=-1, keepdims=True)


def _egas_xp(xp, pos, dirn, viewpoint, pi, pj, eps_sin, eps_dist, eps, deltas):
    """All 8 hypotheses of P pairs. Returns arrays shaped (P, 8, ...)."""
    cross = xp.cross
    li, lj = pos[pi], pos[pj]
    ti, tj = dirn[pi], dirn[pj]
    ti, _ = _unit(xp, ti)
    tj, _ = _unit(xp, tj)
    d = lj - li
    u, dist = _unit(xp, d)
    coincident = dist[..., 0] < eps_dist
    # sines of the angles between each direction and the joining line
    si, sj = _norm(xp, cross(ti, u)), _norm(xp, cross(tj, u))
    n1 = xp.where(si < eps_sin, 0.0, cross(ti, d))
    n2 = xp.where(sj < eps_sin, 0.0, cross(tj, d))
    sw = xp.where(_dot(xp, n1, n2) < 0, -1.0, 1.0)
    pp = li + 0.5 * d
    g, gn = _unit(xp, n1 + sw * n2)
    plane_ok = ~coincident & ~((si[..., 0] < eps_sin) & (sj[..., 0] < eps_sin)) & (gn[..., 0] > 0)
    g = xp.where(_dot(xp, g, viewpoint - pp) < 0, -g, g)  # toward the viewer

    down = -g
    # EGA1 (k = 0, 1)
    a1i, a1i_n = _unit(xp, ti - _dot(xp, ti, down) * down)
    a1j, a1j_n = _unit(xp, tj - _dot(xp, tj, down) * down)
    # EGA2 / EGA5 (k = 2, 7)
    a2, _ = _unit(xp, cross(down, u))
    # EGA3 / EGA4 (k = 3..6)
    a3, _ = _unit(xp, cross(u, g))
    a3r, _ = _unit(xp, cross(-u, g))

    P = pi.shape[0]
    n = xp.stack([down, down, down, u, -u, u, -u, down], axis=1)  # (P, 8, 3)
    a = xp.stack([a1i, a1j, a2, a3, a3r, a3, a3r, a2], axis=1)
    p = xp.stack([li, lj, pp, li, lj, li - eps * g, lj - eps * g, pp], axis=1)
    ok = xp.stack([
        plane_ok & (a1i_n[..., 0] >= eps_sin), plane_ok & (a1j_n[..., 0] >= eps_sin),
        plane_ok, plane_ok, plane_ok, plane_ok, plane_ok, plane_ok,
    ], axis=1)
    n = xp.where(ok[..., None], n, xp.asarray([0.0, 0.0, -1.0], dtype=pos.dtype))
    a = xp.where(ok[..., None], a, xp.asarray([0.0, 1.0, 0.0], dtype=pos.dtype))
    rpy = frame_to_rpy(n, a, xp)
    delta = xp.broadcast_to(xp.asarray(deltas, dtype=pos.dtype), (P, HYPOTHESES_PER_PAIR))
    at_j = xp.asarray(AT_J)
    gi = xp.where(at_j[None, :], pj[:, None], pi[:, None])
    gj = xp.where(at_j[None, :], pi[:, None], pj[:, None])
    ega = xp.broadcast_to(xp.asarray(EGA_ORDER), (P, HYPOTHESES_PER_PAIR))
    return gi, gj, ega, p, rpy, delta, n, a, ok


def _deltas(cfg: GeometryConfig) -> tuple[float, ...]:
    by_ega = {EGA1: cfg.delta_pinch, EGA2: cfg.delta_closed, EGA3: cfg.delta_pinch,
              EGA4: cfg.delta_closed, EGA5: cfg.delta_open}
    return tuple(float(by_ega[e]) for e in EGA_ORDER)


@functools.partial(jax.jit, static_argnames=("eps_sin", "eps_dist", "eps", "deltas"))
def _egas_jax(pos, dirn, viewpoint, pi, pj, *, eps_sin, eps_dist, eps, deltas):
    return _pack(jnp, _egas_xp(jnp, pos, dirn, viewpoint, pi, pj, eps_sin, eps_dist, eps, deltas))


def _pack(xp, out) -> Grasps:
    gi, gj, ega, p, rpy, delta, n, a, ok = out
    flat = lambda x, *tail: xp.reshape(x, (-1,) + tail)  # noqa: E731
    return Grasps(pair_i=flat(gi), pair_j=flat(gj), ega=flat(ega), position=flat(p, 3),
                  rpy=flat(rpy, 3), delta=flat(delta), approach=flat(n, 3), normal=flat(a, 3),
                  valid=flat(ok))


def _pairs(pair_i, pair_j, n):
    pi = np.asarray(pair_i, dtype=np.int64).reshape(-1)
    pj = np.asarray(pair_j, dtype=np.int64).reshape(-1)
    if pi.shape != pj.shape:
        raise ValueError(f"pair_i and pair_j differ in shape: {pi.shape} vs {pj.shape}")
    bad = (pi < 0) | (pi >= n) | (pj < 0) | (pj >= n)
    if bad.any():
        raise ValueError(f"pair indices out of range [0, {n}) at pairs {np.flatnonzero(bad)[:10].tolist()}")
    return pi, pj


def _bucket(k: int, least: int) -> int:
    """The power of two >= k, at least `least`."""
    return max(least, 1 << max(0, int(k) - 1).bit_length())


def _pad_rows(x, rows: int) -> np.ndarray:
    """(N, 3) float32 `x` with zero rows appended up to `rows`."""
    x = np.asarray(x, np.float32)
    return np.concatenate([x, np.zeros((rows - len(x), x.shape[1]), np.float32)])


def egas(prims: Primitives3D, pair_i, pair_j, cfg: GeometryConfig | None = None) -> Grasps:
    """The 8 hypotheses of each pair (pair_i[k], pair_j[k]), JAX float32.

    Args:
      prims: primitive set (N primitives).
      pair_i, pair_j: (P,) int primitive indices.
    Returns:
      `Grasps` of jax arrays with M = 8 P rows, pair-major (rows 8k..8k+7 belong to pair k,
      in the order of the module docstring).
    """
    cfg = cfg or default_config()
    n = int(np.shape(prims.position)[0])
    pi, pj = _pairs(pair_i, pair_j, n)
    p = pi.shape[0]
    # pad P to a power of two (>= 64) and N to one (>= 256) so that varying pair and
    # primitive counts reuse a few compilations (padding rows are never indexed)
    padded = _bucket(p, 64)
    pad = np.zeros(padded - p, dtype=np.int64)
    out = _egas_jax(jnp.asarray(_pad_rows(prims.position, _bucket(n, 256))),
                    jnp.asarray(_pad_rows(prims.direction, _bucket(n, 256))),
                    jnp.asarray(prims.viewpoint, jnp.float32),
                    jnp.asarray(np.concatenate([pi, pad]), jnp.int32),
                    jnp.asarray(np.concatenate([pj, pad]), jnp.int32), eps_sin=float(cfg.eps_sin),
                    eps_dist=float(cfg.eps_dist_m), eps=float(cfg.ega4_eps), deltas=_deltas(cfg))
    if padded != p:
        out = jax.tree_util.tree_map(lambda x: x[:HYPOTHESES_PER_PAIR * p], out)
    return out


def egas_arrays(position, direction, viewpoint, pair_i, pair_j,
                cfg: GeometryConfig | None = None) -> Grasps:
    """`egas` on device arrays, without host round trips or padding (device pipelines, benchmarks).

    Args: position, direction (N, 3) float32; viewpoint (3,); pair_i, pair_j (P,) int32, valid
    indices (not checked). Returns `Grasps` of jax arrays, M = 8 P, pair-major.
    """
    cfg = cfg or default_config()
    return _egas_jax(position, direction, viewpoint, pair_i, pair_j, eps_sin=float(cfg.eps_sin),
                     eps_dist=float(cfg.eps_dist_m), eps=float(cfg.ega4_eps), deltas=_deltas(cfg))


def egas_numpy(prims: Primitives3D, pair_i, pair_j, cfg: GeometryConfig | None = None) -> Grasps:
    """Same as `egas`, NumPy float64 (benchmark and test reference)."""
    cfg = cfg or default_config()
    n = int(np.shape(prims.position)[0])
    pi, pj = _pairs(pair_i, pair_j, n)
    out = _egas_xp(np, np.asarray(prims.position, np.float64), np.asarray(prims.direction, np.float64),
                   np.asarray(prims.viewpoint, np.float64), pi, pj, cfg.eps_sin, cfg.eps_dist_m,
                   cfg.ega4_eps, _deltas(cfg))
    return _pack(np, out)


def all_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every unordered pair i < j of n primitives, row-major: (C(n, 2),) each."""
    return np.triu_indices(n, k=1)
