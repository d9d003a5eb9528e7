"""Dynamic Time Warping in JAX: accumulated cost, optimal path, open and cyclic ends (IVC sec. 4).

The paper aligns contours with DTW (its refs. [10, 11]) "extended to handle open and partial
contours" and gives no formulas. Written here for ONE pair of padded sequences and `jax.vmap`-ed
over many (`dtw_batch`, `dtw_cyclic_batch`); every shape is static, so a frame's pairs run
in one jitted call and a second call of the same shapes does not recompile.

Definitions (those of `dtw-python`, Giorgino 2009, which the tests use as the oracle):

- Input: a local cost matrix `cost` (L1, L2), query i (rows) against reference j (columns),
  and prefix validity masks (the first n1 rows and n2 columns are the sequences; the rest is
  padding and never influences the result). Cells may be +inf (forbidden).
- Step patterns, with g the accumulated cost and d the local cost:
  `symmetric1`: g(i,j) = d(i,j) + min(g(i-1,j-1), g(i,j-1), g(i-1,j)) (the classic, no
  normalisation); `symmetric2`: the same with 2 d(i,j) on the diagonal step (normalised by
  n1 + n2); `asymmetric`: g(i,j) = d(i,j) + min(g(i-1,j), g(i-1,j-1), g(i-1,j-2)): every query
  sample is matched exactly once, the reference may be skipped or repeated (slope 0..2,
  normalised by n1). g(0,0) = d(0,0).
- Open begin (asymmetric only, as in dtw-python): the alignment may start at any reference
  sample, g(0,j) = d(0,j). Open end (asymmetric or symmetric2): it may end at any reference
  sample, the one with the smallest normalised g(n1-1, j). Both together: subsequence
  alignment of the whole query to the best part of the reference (a partial contour).
- Ties: the first of the pattern's steps in dtw-python's order wins (symmetric: diagonal,
  left, up; asymmetric: up, diagonal, skip).
- Cyclic reference (closed contours): the doubling trick. The reference is repeated (n2 + n2
  columns, padding after both copies) and aligned with open begin and end; reference indices
  are reported modulo n2. Every rotation's alignment is a candidate, so the result is never
  worse than the best rotation with fixed ends, and may be better: the path may cover less
  (or, with asymmetric steps, up to 2 n1) reference samples instead of exactly one turn.
  A closed query needs nothing more: its sample 0 is matched wherever on the doubled
  reference fits best.

Computation: asymmetric is a scan over rows (each row depends only on the previous one);
symmetric patterns scan over anti-diagonals (i + j = k), vectorised along each diagonal. Both
store only the argmin step per cell (int8) and the query's last row, then backtrack with a
static-length scan. Accumulation is in the dtype of `cost` (float32 by default in JAX).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from mjxgrasp.types import _pytree

STEP_PATTERNS = ("symmetric1", "symmetric2", "asymmetric")


@_pytree
class DTWResult:
    """One alignment (or a batch: every field gains a leading batch axis).

    Fields:
      distance: () float, accumulated cost g at the end cell (not normalised); +inf when no
        path avoids forbidden cells.
      normalized: () float, distance / n1 (asymmetric), / (n1 + j_end + 1) (symmetric2),
        NaN for symmetric1.
      path: (P, 2) int32, cells (i, j) from the start to the end, then -1 padding;
        P = L1 (asymmetric) or L1 + L2 - 1 (symmetric). Cyclic: j is modulo n2.
      path_length: () int32, number of valid cells in `path`.
      partner: (L1,) int32, for each query sample the (largest) reference sample aligned with
        it, -1 for padding. Asymmetric: the only one.
      start: () int32, reference index of the first cell (doubled reference when cyclic).
      end: () int32, reference index of the last cell (doubled reference when cyclic).
    """

    distance: jax.Array
    normalized: jax.Array
    path: jax.Array
    path_length: jax.Array
    partner: jax.Array
    start: jax.Array
    end: jax.Array


def _check(cost, mask1, mask2, step, open_begin, open_end):
    if step not in STEP_PATTERNS:
        raise ValueError(f"step must be one of {STEP_PATTERNS}, got {step!r}")
    if open_begin and step != "asymmetric":
        raise ValueError("open_begin needs the asymmetric step pattern (normalisation by the query length)")
    if open_end and step == "symmetric1":
        raise ValueError("open_end needs a normalisable step pattern (symmetric2 or asymmetric), not symmetric1")
    if cost.ndim != 2:
        raise ValueError(f"cost must be an (L1, L2) matrix, got shape {cost.shape}")
    L1, L2 = cost.shape
    if L1 < 1 or L2 < 1:
        raise ValueError(f"cost must not be empty, got shape {cost.shape}")
    m1 = jnp.ones(L1, bool) if mask1 is None else jnp.asarray(mask1, bool)
    m2 = jnp.ones(L2, bool) if mask2 is None else jnp.asarray(mask2, bool)
    if m1.shape != (L1,) or m2.shape != (L2,):
        raise ValueError(f"masks must have shapes ({L1},) and ({L2},), got {m1.shape} and {m2.shape}")
    return m1, m2


def _shift(x, s, fill):
    """x shifted right by s (static) along its last axis, `fill` entering on the left."""
    if s == 0:
        return x
    return jnp.concatenate([jnp.full(x.shape[:-1] + (s,), fill, x.dtype), x[..., :-s]], axis=-1) \
        if s < x.shape[-1] else jnp.full_like(x, fill)


def dtw(cost, mask1=None, mask2=None, *, step: str = "symmetric1", open_begin: bool = False,
        open_end: bool = False) -> DTWResult:
    """Align one pair of (padded) sequences given their local cost matrix.

    Args:
      cost: (L1, L2) float local costs (query rows, reference columns); +inf forbids a cell.
      mask1, mask2: (L1,), (L2,) bool prefix masks of the valid samples (None: all valid).
        Each must hold at least one True.
      step: 'symmetric1', 'symmetric2' or 'asymmetric' (module docstring).
      open_begin: start anywhere on the reference (asymmetric only).
      open_end: end anywhere on the reference (asymmetric or symmetric2).

    Returns:
      DTWResult. Jitted (one compilation per shape and flags); vmap it or use `dtw_batch`.

    Example:
      >>> c = jnp.abs(jnp.arange(4.0)[:, None] - jnp.array([0.0, 1, 1, 2, 3])[None])
      >>> float(dtw(c).distance)
      0.0
    """
    cost = jnp.asarray(cost)
    if not jnp.issubdtype(cost.dtype, jnp.floating):
        cost = cost.astype(jnp.float32)
    m1, m2 = _check(cost, mask1, mask2, step, open_begin, open_end)
    return _dtw(cost, m1, m2, step=step, open_begin=open_begin, open_end=open_end)


@functools.partial(jax.jit, static_argnames=("step", "open_begin", "open_end"))
def _dtw(cost, m1, m2, *, step, open_begin, open_end) -> DTWResult:
    n1 = jnp.sum(m1).astype(jnp.int32)
    n2 = jnp.sum(m2).astype(jnp.int32)
    if step == "asymmetric":
        return _asymmetric(cost, n1, n2, open_begin, open_end)
    return _symmetric(cost, n1, n2, step == "symmetric2", open_end)


def _asymmetric(cost, n1, n2, open_begin, open_end):
    L1, L2 = cost.shape
    inf = jnp.array(jnp.inf, cost.dtype)
    j = jnp.arange(L2)
    row0 = cost[0] if open_begin else jnp.where(j == 0, cost[0, 0], inf)

    def fwd(carry, xs):
        prev, last = carry
        c_row, i = xs
        up, diag, skip = prev, _shift(prev, 1, inf), _shift(prev, 2, inf)
        ds = jnp.minimum(diag, skip)
        # first minimum wins (up, diagonal, skip); comparisons are cheaper than argmin on CPU
        k = jnp.where(up <= ds, 0, jnp.where(diag <= skip, 1, 2))
        row = c_row + jnp.minimum(up, ds)
        last = jnp.where(i == n1 - 1, row, last)
        return (row, last), k.astype(jnp.int8)

    last0 = jnp.where(n1 == 1, row0, jnp.full_like(row0, inf))
    (_, last), dirs = jax.lax.scan(fwd, (row0, last0), (cost[1:], jnp.arange(1, L1)))
    last = jnp.where(j < n2, last, inf)
    j_end = jnp.argmin(last).astype(jnp.int32) if open_end else n2 - 1
    dist = last[j_end]

    def back(jc, xs):
        i, drow = xs
        active = i <= n1 - 1
        out = jnp.where(active, jc, -1)
        return jnp.where(active, jc - drow[jc].astype(jnp.int32), jc), out

    if L1 > 1:
        j0, outs = jax.lax.scan(back, j_end, (jnp.arange(L1 - 1, 0, -1), dirs[::-1]))
        partner = jnp.concatenate([j0[None], outs[::-1]])
    else:
        j0, partner = j_end, j_end[None]
    i_all = jnp.arange(L1)
    valid = i_all < n1
    partner = jnp.where(valid, partner, -1).astype(jnp.int32)
    path = jnp.where(valid[:, None], jnp.stack([i_all, partner], 1), -1).astype(jnp.int32)
    return DTWResult(distance=dist, normalized=dist / n1, path=path, path_length=n1,
                     partner=partner, start=j0.astype(jnp.int32), end=j_end.astype(jnp.int32))


def _symmetric(cost, n1, n2, sym2: bool, open_end: bool):
    L1, L2 = cost.shape
    K = L1 + L2 - 1
    inf = jnp.array(jnp.inf, cost.dtype)
    ii = np.arange(L1)
    jj = np.arange(K)[:, None] - ii[None, :]  # (K, L1): column of cell (i, k - i)
    inside = (jj >= 0) & (jj < L2)
    ck = jnp.where(inside, cost[ii[None, :], np.clip(jj, 0, L2 - 1)], inf)  # skewed costs
    w_diag = 2.0 if sym2 else 1.0
    d0 = jnp.where(ii == 0, cost[0, 0], inf)
    last0 = jnp.full(L2, inf, cost.dtype).at[0].set(jnp.where(n1 == 1, cost[0, 0], inf))

    def fwd(carry, xs):
        dk1, dk2, last = carry
        c, ins, k = xs
        dg = _shift(dk2, 1, inf) + w_diag * c  # diagonal: (i-1, j-1)
        lf = dk1 + c  # left: (i, j-1)
        up = _shift(dk1, 1, inf) + c  # up: (i-1, j)
        lu = jnp.minimum(lf, up)
        arg = jnp.where(dg <= lu, 0, jnp.where(lf <= up, 1, 2))
        dk = jnp.where(ins, jnp.minimum(dg, lu), inf)
        jl = k - (n1 - 1)  # the query's last row crosses this diagonal at column jl
        ok = (jl >= 0) & (jl < L2)
        last = last.at[jnp.clip(jl, 0, L2 - 1)].set(jnp.where(ok, dk[n1 - 1], last[jnp.clip(jl, 0, L2 - 1)]))
        return (dk, dk1, last), arg.astype(jnp.int8)

    (_, _, last), dirs = jax.lax.scan(
        fwd, (d0, jnp.full(L1, inf, cost.dtype), last0), (ck[1:], jnp.asarray(inside[1:]), jnp.arange(1, K)))
    dirs = jnp.concatenate([jnp.zeros((1, L1), jnp.int8), dirs])
    jcol = jnp.arange(L2)
    last = jnp.where(jcol < n2, last, inf)
    if open_end:
        j_end = jnp.argmin(last / (n1 + jcol + 1).astype(cost.dtype)).astype(jnp.int32)
    else:
        j_end = n2 - 1
    dist = last[j_end]

    def back(carry, _):
        i, jc, done = carry
        out = jnp.where(done, jnp.array([-1, -1]), jnp.stack([i, jc]))
        at_origin = (i == 0) & (jc == 0)
        d = dirs[i + jc, i]
        ni = jnp.where(d == 1, i, i - 1)
        nj = jnp.where(d == 2, jc, jc - 1)
        new_done = done | at_origin | (ni < 0) | (nj < 0)  # (no path: stop at the border)
        return (jnp.where(new_done, i, ni), jnp.where(new_done, jc, nj), new_done), out

    P = K
    _, outs = jax.lax.scan(back, (n1 - 1, j_end, jnp.array(False)), None, length=P)
    length = jnp.sum(outs[:, 0] >= 0).astype(jnp.int32)
    src = length - 1 - jnp.arange(P)
    path = jnp.where((src >= 0)[:, None], outs[jnp.clip(src, 0, P - 1)], -1).astype(jnp.int32)
    pi = jnp.where(path[:, 0] >= 0, path[:, 0], L1)
    partner = jnp.full(L1, -1, jnp.int32).at[pi].max(path[:, 1], mode="drop")
    norm = dist / (n1 + j_end + 1).astype(cost.dtype) if sym2 else jnp.array(jnp.nan, cost.dtype)
    return DTWResult(distance=dist, normalized=norm, path=path, path_length=length, partner=partner,
                     start=jnp.array(0, jnp.int32), end=j_end.astype(jnp.int32))


def cyclic_index(mask2, cyclic=True):
    """Columns of the doubled reference of a closed contour (module docstring).

    Args:
      mask2: (L2,) prefix mask of the reference.
      cyclic: bool (may be traced): False keeps the reference as it is (second copy masked).
    Returns:
      (src (2 L2,) int32: the reference sample of each doubled column, valid (2 L2,) bool).
      Gathering the reference's features with `src` and computing the cost on them is cheaper
      than gathering a cost matrix (`cyclic_cost`).
    """
    m2 = jnp.asarray(mask2, bool)
    L2 = m2.shape[0]
    n2 = jnp.sum(m2).astype(jnp.int32)
    c = jnp.arange(2 * L2, dtype=jnp.int32)
    src = jnp.where(cyclic, c % jnp.maximum(n2, 1), jnp.minimum(c, L2 - 1))
    return src, c < jnp.where(cyclic, 2 * n2, n2)


def cyclic_cost(cost, mask2, cyclic=True):
    """The doubled reference of a closed contour: (cost2 (L1, 2 L2), mask2b (2 L2,)).

    Column c of cost2 holds reference sample c mod n2 (`cyclic_index`)."""
    src, valid = cyclic_index(mask2, cyclic)
    return jnp.asarray(cost)[:, src], valid


def dtw_cyclic(cost, mask1=None, mask2=None, cyclic=True) -> DTWResult:
    """Asymmetric open-begin/open-end DTW of a query against a (possibly) closed reference.

    With `cyclic` True (may be traced, one flag per pair in a batch) the reference is doubled
    (`cyclic_cost`) and the reference indices of `path` and `partner` are reported modulo n2;
    with False this is plain subsequence alignment. `start`/`end` stay in doubled columns.
    """
    cost = jnp.asarray(cost)
    if cost.ndim != 2:
        raise ValueError(f"cost must be an (L1, L2) matrix, got shape {cost.shape}")
    m1 = jnp.ones(cost.shape[0], bool) if mask1 is None else jnp.asarray(mask1, bool)
    m2 = jnp.ones(cost.shape[1], bool) if mask2 is None else jnp.asarray(mask2, bool)
    return _dtw_cyclic(cost, m1, m2, jnp.asarray(cyclic, bool))


@jax.jit
def _dtw_cyclic(cost, mask1, m2, cyclic) -> DTWResult:
    n2 = jnp.maximum(jnp.sum(m2), 1).astype(jnp.int32)
    c2, m2b = cyclic_cost(cost, m2, cyclic)
    r = dtw(c2, mask1, m2b, step="asymmetric", open_begin=True, open_end=True)
    wrap = lambda j: jnp.where(j >= 0, j % n2, j)
    return DTWResult(distance=r.distance, normalized=r.normalized,
                     path=jnp.stack([r.path[:, 0], wrap(r.path[:, 1])], 1), path_length=r.path_length,
                     partner=wrap(r.partner), start=r.start, end=r.end)


@functools.partial(jax.jit, static_argnames=("step", "open_begin", "open_end"))
def dtw_batch(cost, mask1, mask2, *, step: str = "symmetric1", open_begin: bool = False,
              open_end: bool = False) -> DTWResult:
    """`dtw` over a batch: cost (B, L1, L2), masks (B, L1), (B, L2); jitted, vmapped."""
    return jax.vmap(lambda c, a, b: dtw(c, a, b, step=step, open_begin=open_begin, open_end=open_end))(
        cost, mask1, mask2)


@jax.jit
def dtw_cyclic_batch(cost, mask1, mask2, cyclic) -> DTWResult:
    """`dtw_cyclic` over a batch: cost (B, L1, L2), masks (B, L1), (B, L2), cyclic (B,) bool."""
    return jax.vmap(_dtw_cyclic)(cost, mask1, mask2, cyclic)
