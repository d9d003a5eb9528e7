"""An MJX-only correction of MJX's box-box contact depth (`SimConfig.mjx_box_depth = 'sat'`).

MJX's JAX box-box collider (`mujoco.mjx._src.collision_convex._box_box_impl`, mujoco-mjx
3.17) finds the separating axis with a SAT test, then clips the incident face against the
reference face and measures each clipped point's depth along the *reference face normal*;
for an edge-edge contact it keeps the deepest clipped face point ("roughly the edge contact
point"). Where the finger's edges meet the edges of the cup's thin wall tiles that depth is
larger than the boxes' overlap along the contact normal, which MuJoCo C reports: on the
same poses (C states replayed through both colliders, benchmarks/NOTES_mjx_held.md) MJX's
deepest finger-wall contacts were 13-16 % deeper than C's at 1-5 mm. With contacts as stiff
as the timestep allows (solref 2 dt) the extra depth becomes 50-110 N force spikes that kick
the pinched cup out of the fingers in MJX only.

`sat_depth()` is a context manager that, while a rollout is traced, wraps `_box_box_impl`
so that no contact point of a box pair is deeper than the two boxes' overlap along the
returned contact normal (the SAT depth). Positions and normals are unchanged. The C engine
is not touched. The wrap is active only inside the `with` block (tracing time), so models
traced outside it keep MJX's own collider.
"""

from __future__ import annotations

import contextlib

import jax.numpy as jnp

DEPTHS = ("mjx", "sat")


def _wrap(impl):
    def box_box_impl(faces_a, faces_b, vertices_a, vertices_b, normals_a, normals_b,
                     edges_a, edges_b):
        dist, pos, normal = impl(faces_a, faces_b, vertices_a, vertices_b, normals_a,
                                 normals_b, edges_a, edges_b)
        n = normal[0]
        pa, pb = vertices_a @ n, vertices_b @ n
        overlap = jnp.minimum(pa.max() - pb.min(), pb.max() - pa.min())
        return jnp.maximum(dist, -overlap), pos, normal

    box_box_impl.wrapped = impl
    return box_box_impl


@contextlib.contextmanager
def sat_depth(enabled: bool = True):
    """While active (and `enabled`), MJX box-box contacts are no deeper than the SAT overlap."""
    from mujoco.mjx._src import collision_convex as cc

    if not enabled or hasattr(cc._box_box_impl, "wrapped"):
        yield
        return
    orig = cc._box_box_impl
    cc._box_box_impl = _wrap(orig)
    try:
        yield
    finally:
        cc._box_box_impl = orig
