"""Co-planarity, collinearity and co-colority over all N x N primitive pairs (ERG sec. IV).

`relations(prims, cfg)` is the JAX version (float32, jitted, rows computed in blocks of
`cfg.chunk_size` through `jax.lax.map`, so memory grows as chunk * N, not N^2 * 3 temporaries);
`relations_numpy(prims, cfg)` is the same mathematics vectorised in NumPy float64 (the
reference of the benchmark). Both come from one kernel `_block`, written once against an
array module `xp`; the tests check both against an independent python-loop reference.

Definitions (docs/readings.md sec. 2), for a pair (i, j):
- Co-planarity, in 3D. u = (Lambda_i - Lambda_j) / |.|, n_i = Theta_i x u, n_j = Theta_j x u
  (|n_i| = sine of the angle between Theta_i and the joining line).
  cop = 1 - |sin angle(n_i, n_j)| = 1 - |n_i^ x n_j^|.
  Degenerate cases (documented values, never NaN):
    * one primitive on the joining line (|n_i| < eps_sin): the pair lies in the plane of the
      other, cop = 1, plane_ok = True;
    * both on the joining line: collinear, trivially coplanar but the plane is undefined:
      cop = 1, plane_ok = False;
    * coincident positions (|Lambda_i - Lambda_j| < eps_dist_m, which includes i == j): two
      lines through one point are coplanar, but the EGA formulas need the joining vector d:
      cop = 1, plane_ok = False.
- Collinearity, in 2D on the left-image parents. alpha_i = angle in [0, pi/2] between the
  undirected orientation (cos theta_i, sin theta_i) and the joining line x_j - x_i;
  col = 1 - |sin((alpha_i + alpha_j) / 2)|. Coincident 2D positions (< eps_px, i == j
  included): the joining line is undefined and the other primitive's orientation takes its
  place, so alpha_i = alpha_j = angle between the two orientations (col = 1 for parallel).
- Co-colority, in 2D. The side of primitive i facing j is the left one (`color[i, 0]`) when
  the 2D cross product orient_i x (x_j - x_i) > 0 (types.py convention), the right one
  (`color[i, 2]`) when < 0, and the middle colour `color[i, 1]` when j lies on i's line
  (|sin| < eps_sin) or the points coincide: no side faces the other then.
  coc = 1 - |c_i - c_j| / sqrt(3), clipped to [0, 1].
All three are symmetric in (i, j) and in [0, 1].
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.types import Primitives3D, Relations

_TINY = 1e-30


def _norm(xp, v):
    return xp.sqrt(xp.sum(v * v, axis=-1))


def _cross3(xp, a, b):
    """Broadcasting 3D cross product over the last axis (cheaper than stacking in jnp.cross)."""
    return xp.stack([
        a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
        a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
        a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
    ], axis=-1)


def _block(xp, rows, cols, eps_sin, eps_dist, eps_px):
    """Relations between a block of B rows and all N columns.

    rows, cols: tuples (position (., 3), direction (., 3), xy (., 2), theta (.,), color (., 3, 3)).
    Returns cop, col, coc (B, N) float and plane_ok (B, N) bool.
    """
    pos_b, dir_b, xy_b, th_b, colr_b = rows
    pos, dirn, xy, th, colr = cols
    # --- co-planarity (3D)
    v = pos_b[:, None, :] - pos[None, :, :]
    dist = _norm(xp, v)
    coincident = dist < eps_dist
    u = v / xp.where(coincident, 1.0, dist)[..., None]
    ni = _cross3(xp, dir_b[:, None, :], u)
    nj = _cross3(xp, dirn[None, :, :], u)
    si, sj = _norm(xp, ni), _norm(xp, nj)
    on_i, on_j = si < eps_sin, sj < eps_sin
    ni = ni / xp.maximum(si, _TINY)[..., None]
    nj = nj / xp.maximum(sj, _TINY)[..., None]
    sin_ij = xp.clip(_norm(xp, _cross3(xp, ni, nj)), 0.0, 1.0)
    degenerate = coincident | on_i | on_j
    cop = xp.where(degenerate, 1.0, 1.0 - sin_ij)
    plane_ok = ~coincident & ~(on_i & on_j)
    # --- collinearity (2D)
    w = xy[None, :, :] - xy_b[:, None, :]  # x_j - x_i
    d2 = _norm(xp, w)
    coinc2 = d2 < eps_px
    w = w / xp.where(coinc2, 1.0, d2)[..., None]
    oi = xp.stack([xp.cos(th_b), xp.sin(th_b)], axis=-1)[:, None, :]  # (B, 1, 2)
    oj = xp.stack([xp.cos(th), xp.sin(th)], axis=-1)[None, :, :]  # (1, N, 2)
    cross_i = oi[..., 0] * w[..., 1] - oi[..., 1] * w[..., 0]  # orient_i x (x_j - x_i)^
    cross_j = -(oj[..., 0] * w[..., 1] - oj[..., 1] * w[..., 0])  # orient_j x (x_i - x_j)^
    dot_i = oi[..., 0] * w[..., 0] + oi[..., 1] * w[..., 1]
    dot_j = oj[..., 0] * w[..., 0] + oj[..., 1] * w[..., 1]
    cross_ij = oi[..., 0] * oj[..., 1] - oi[..., 1] * oj[..., 0]
    dot_ij = oi[..., 0] * oj[..., 0] + oi[..., 1] * oj[..., 1]
    alpha_ij = xp.arctan2(xp.abs(cross_ij), xp.abs(dot_ij))
    alpha_i = xp.where(coinc2, alpha_ij, xp.arctan2(xp.abs(cross_i), xp.abs(dot_i)))
    alpha_j = xp.where(coinc2, alpha_ij, xp.arctan2(xp.abs(cross_j), xp.abs(dot_j)))
    col = 1.0 - xp.abs(xp.sin(0.5 * (alpha_i + alpha_j)))
    # --- co-colority (2D, facing sides)
    def facing(colr_x, cross_x):
        left = colr_x[..., 0, :]
        mid = colr_x[..., 1, :]
        right = colr_x[..., 2, :]
        c = xp.where((cross_x > eps_sin)[..., None], left, right)
        return xp.where((xp.abs(cross_x) <= eps_sin)[..., None] | coinc2[..., None], mid, c)

    ci = facing(colr_b[:, None, :, :], cross_i)
    cj = facing(colr[None, :, :, :], cross_j)
    coc = xp.clip(1.0 - _norm(xp, ci - cj) / math.sqrt(3.0), 0.0, 1.0)
    return cop, col, coc, plane_ok


def _fields(prims: Primitives3D, xp, dtype):
    return tuple(xp.asarray(getattr(prims, k), dtype=dtype)
                 for k in ("position", "direction", "xy", "theta", "color"))


@functools.partial(jax.jit, static_argnames=("block", "eps_sin", "eps_dist", "eps_px"))
def _relations_jax(pos, dirn, xy, th, colr, *, block, eps_sin, eps_dist, eps_px):
    n = pos.shape[0]
    nb = -(-n // block)
    pad = nb * block - n
    cols = (pos, dirn, xy, th, colr)

    def split(x):
        x = jnp.concatenate([x, jnp.repeat(x[:1], pad, axis=0)], axis=0) if pad else x
        return x.reshape((nb, block) + x.shape[1:])

    rows = tuple(split(x) for x in cols)
    out = jax.lax.map(lambda r: _block(jnp, r, cols, eps_sin, eps_dist, eps_px), rows)
    return tuple(o.reshape((nb * block, n))[:n] for o in out)


def relations(prims: Primitives3D, cfg: GeometryConfig | None = None) -> Relations:
    """All-pairs relations, JAX float32. Returns `Relations` of jax arrays, each (N, N)."""
    cfg = cfg or default_config()
    n = int(np.shape(prims.position)[0])
    block = max(1, min(cfg.chunk_size, n))
    cop, col, coc, ok = _relations_jax(
        *_fields(prims, jnp, jnp.float32), block=block, eps_sin=float(cfg.eps_sin),
        eps_dist=float(cfg.eps_dist_m), eps_px=float(cfg.eps_px))
    return Relations(cop=cop, col=col, coc=coc, plane_ok=ok)


def relations_numpy(prims: Primitives3D, cfg: GeometryConfig | None = None) -> Relations:
    """All-pairs relations, NumPy float64, rows in blocks of `cfg.chunk_size`."""
    cfg = cfg or default_config()
    cols = _fields(prims, np, np.float64)
    n = cols[0].shape[0]
    block = max(1, min(cfg.chunk_size, n))
    outs = [np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n), dtype=bool)]
    for s in range(0, n, block):
        rows = tuple(c[s:s + block] for c in cols)
        for o, r in zip(outs, _block(np, rows, cols, cfg.eps_sin, cfg.eps_dist_m, cfg.eps_px)):
            o[s:s + block] = r
    return Relations(cop=outs[0], col=outs[1], coc=outs[2], plane_ok=outs[3])


def to_numpy(rel: Relations) -> Relations:
    """Host copy of a `Relations` (float64 values, bool mask)."""
    return Relations(cop=np.asarray(rel.cop, dtype=np.float64),
                     col=np.asarray(rel.col, dtype=np.float64),
                     coc=np.asarray(rel.coc, dtype=np.float64),
                     plane_ok=np.asarray(rel.plane_ok, dtype=bool))
