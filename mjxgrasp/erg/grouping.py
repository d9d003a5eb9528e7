"""Collinear grouping: small groups, large groups, group-level relations (ERG sec. V.B.1).

NumPy + scipy on the host (the group structure is ragged; it is small next to N x N).

- Small groups. g_i = {i} + the collinear neighbours of i. When the primitive set carries
  `neighbors` (K > 0) they are the candidates (the 2D extraction knows the contours: its
  neighbours are the adjacent samples of the same contour), kept where col(i, j) >= col_min, so
  that the collinearity threshold means the same with and without contour knowledge (docs/readings.md
  sec. 3). Otherwise the radius rule: j != i is a neighbour of i when |x_i - x_j| <=
  group_radius_px in the left image and col(i, j) >= col_min. Neighbour lists need not be
  symmetric.
- Large groups. Small groups overlapping (sharing a primitive) are merged transitively: the
  connected components of the undirected graph with an edge i - k for every k in g_i
  (scipy.sparse.csgraph.connected_components). Every primitive is in exactly one component.
  Components with fewer than `min_group_size` primitives are dropped (label -1); the others are
  numbered 0..G-1 in the order of their smallest primitive index.
- Group-level relations. Pi_i (in g_i) and Pi_j (in g_j) are coplanar (cocolour) only if every
  cross pair (a, b), a in g_i, b in g_j, is: we take g_i to be the small group centred at i
  (the paper does not say which of the small groups containing Pi_i is meant). Computed as
  min over the cross pairs of the relation value, compared with the threshold by the caller.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from mjxgrasp.config import GeometryConfig, default_config
from mjxgrasp.types import Groups, Primitives3D, Relations


def small_groups(prims: Primitives3D, rel: Relations | None, cfg: GeometryConfig) -> np.ndarray:
    """(N, K+1) int: row i = [i, neighbours of i..., -1 padding]."""
    nb = np.asarray(prims.neighbors, dtype=np.int64)
    n = int(np.shape(prims.position)[0])
    if nb.ndim == 2 and nb.shape[1] > 0:
        nb = np.where(nb == np.arange(n)[:, None], -1, nb)  # a self entry is not a neighbour
        if rel is not None:
            col = np.asarray(rel.col)
            ok = nb >= 0
            nb = np.where(ok & (col[np.arange(n)[:, None], np.maximum(nb, 0)] >= cfg.col_min),
                          nb, -1)
    else:
        if rel is None:
            raise ValueError("the radius rule needs the relations (col) when neighbors is empty")
        xy = np.asarray(prims.xy, dtype=np.float64)
        dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
        adj = (dist <= cfg.group_radius_px) & (np.asarray(rel.col) >= cfg.col_min)
        np.fill_diagonal(adj, False)
        k = int(adj.sum(axis=1).max()) if n else 0
        nb = np.full((n, k), -1, dtype=np.int64)
        # stable ordering: neighbours by increasing index
        order = np.argsort(~adj, axis=1, kind="stable")[:, :k]
        take = np.take_along_axis(adj, order, axis=1)
        nb[take] = order[take]
    return np.concatenate([np.arange(n, dtype=np.int64)[:, None], nb], axis=1)


def large_groups(small: np.ndarray, min_size: int) -> tuple[np.ndarray, np.ndarray]:
    """Connected components of overlapping small groups -> (label (N,), size (G,))."""
    n = small.shape[0]
    rows = np.repeat(np.arange(n), small.shape[1])
    cols = small.reshape(-1)
    keep = cols >= 0
    graph = coo_matrix((np.ones(int(keep.sum()), dtype=np.int8), (rows[keep], cols[keep])),
                       shape=(n, n))
    _, comp = connected_components(graph, directed=True, connection="weak")
    sizes = np.bincount(comp, minlength=comp.max() + 1 if n else 0)
    big = sizes[comp] >= min_size
    # renumber kept components by their smallest member
    first = {}
    for idx in np.flatnonzero(big):
        first.setdefault(int(comp[idx]), len(first))
    label = np.full(n, -1, dtype=np.int64)
    for idx in np.flatnonzero(big):
        label[idx] = first[int(comp[idx])]
    size = np.bincount(label[label >= 0], minlength=len(first)).astype(np.int64)
    return label, size


def group(prims: Primitives3D, rel: Relations | None = None,
          cfg: GeometryConfig | None = None) -> Groups:
    """Small and large collinear groups of a primitive set (NumPy arrays)."""
    cfg = cfg or default_config()
    small = small_groups(prims, rel, cfg)
    label, size = large_groups(small, cfg.min_group_size)
    return Groups(small=small, large=label, size=size)


def group_min(values: np.ndarray, small: np.ndarray) -> np.ndarray:
    """M[i, j] = min over a in g_i, b in g_j of values[a, b]. values (N, N), small (N, K+1)."""
    values = np.asarray(values, dtype=np.float64)
    n = values.shape[0]
    out = np.full((n, n), np.inf)
    # step 1: R[a, j] = min_{b in g_j} values[a, b]
    r = np.full((n, n), np.inf)
    for k in range(small.shape[1]):
        idx = small[:, k]
        ok = idx >= 0
        r[:, ok] = np.minimum(r[:, ok], values[:, idx[ok]])
    # step 2: M[i, j] = min_{a in g_i} R[a, j]
    for k in range(small.shape[1]):
        idx = small[:, k]
        ok = idx >= 0
        out[ok, :] = np.minimum(out[ok, :], r[idx[ok], :])
    return out
