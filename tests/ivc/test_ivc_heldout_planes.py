"""Issue 27 property: on a generated box (`mjxgrasp.scene.generated`) the table plane and a plane
spanning a corner (two faces) are never ranked first; the best planes are real faces.

The wireframe is the box's own visible edges as the contour stage now gives them (one contour
per edge, cut short at the corners, `ivc.contours`), seen from the scene's compiled stereo
rig, with depth noise and scattered false matches; the table's contact lines are among them.
Fast: no rendering and no DTW (the stages before the plane search have their own tests)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjxgrasp.ivc import planes as pl
from mjxgrasp.rig import StereoRig
from mjxgrasp.scene import generated as G
from mjxgrasp.scene.catalogue import build_scene

BOX_SEEDS = [s for s in G.DESIGN_SEEDS if G.scene_spec(s).kind == "box"][:5]
TABLE = np.array([0.0, 0.0, 1.0, 0.0])


def _scene(seed, tmp):
    model = build_scene(str(G.write_scene(seed, tmp))).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rig = StereoRig.from_mujoco(model, data)
    return G.target_faces(model, data, "box"), rig.left_centre_world


def _edges_wireframe(faces, eye, rng, step=0.002, cut=0.006, noise=0.001, n_false=15):
    """Points on the visible faces' edges, one contour per edge (shared edges once)."""
    seen, pts, cid = [], [], []
    for f in faces:
        if f.normal @ (eye - f.polygon.mean(0)) <= 0:
            continue  # a back face
        for a, b in zip(f.polygon, np.roll(f.polygon, -1, axis=0)):
            key = tuple(sorted((tuple(np.round(a, 4)), tuple(np.round(b, 4)))))
            if key in seen:
                continue
            seen.append(key)
            length = np.linalg.norm(b - a)
            t = np.arange(cut, length - cut, step) / length
            if len(t) < 6:
                continue
            x = a + t[:, None] * (b - a)
            pts.append(x + rng.normal(0, noise, x.shape))
            cid.append(np.full(len(x), len(cid)))
    c = np.mean(np.concatenate(pts), 0)
    for _ in range(n_false):  # scattered false matches, each a short contour of its own
        x = c + rng.uniform(-0.1, 0.1, 3) + rng.normal(0, 0.003, (3, 3))
        x[:, 2] = np.abs(x[:, 2])
        pts.append(x)
        cid.append(np.full(3, len(cid)))
    pts, cid = np.concatenate(pts), np.concatenate(cid)
    prob = np.clip(rng.uniform(0.3, 0.7, len(pts)), 0, 1)
    is_max = np.zeros(len(pts), bool)
    is_max[rng.choice(len(pts), max(4, len(pts) // 12), replace=False)] = True
    return pts, cid, prob, is_max


def _on(face, X, tol=0.008):
    e1 = np.cross(face.normal, [1.0, 0, 0] if abs(face.normal[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(face.normal, e1)
    poly = np.stack([face.polygon @ e1, face.polygon @ e2], 1)
    uv = np.stack([X @ e1, X @ e2], 1)
    c = poly.mean(0)
    inside = np.ones(len(X), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        out = np.array([b[1] - a[1], a[0] - b[0]])
        out /= np.linalg.norm(out)
        out = -out if (c - a) @ out > 0 else out
        inside &= (uv - a) @ out <= tol
    return inside & (np.abs(X @ face.normal - face.offset) <= tol)


def _is_face(planes, q, pts, faces):
    X = pts[planes.inlier[q]]
    for f in faces:
        ang = math.degrees(math.acos(min(1.0, abs(float(planes.normal[q] @ f.normal)))))
        if ang <= 10 and abs(f.normal @ planes.centre[q] - f.offset) <= 0.008 \
                and _on(f, X).mean() >= 0.7:
            return True
    return False


def _is_table(planes, q):
    return abs(planes.normal[q, 2]) > math.cos(math.radians(15)) and planes.centre[q, 2] < 0.015


def _spans(planes, q, pts, faces):
    X = pts[planes.inlier[q]]
    return sum(_on(f, X).mean() >= 0.25 for f in faces) >= 2 and not _is_face(planes, q, pts,
                                                                               faces)


@pytest.mark.parametrize("seed", BOX_SEEDS)
def test_the_table_and_corner_planes_are_never_first_on_a_generated_box(seed, tmp_path):
    faces, eye = _scene(seed, tmp_path)
    for run in range(3):
        rng = np.random.default_rng([seed, run])
        pts, cid, prob, is_max = _edges_wireframe(faces, eye, rng)
        planes = pl.find_planes(pts, cid, prob, is_max, np.random.default_rng(run),
                                support=TABLE, viewpoint=eye)
        assert planes.q >= 1, (seed, run)
        assert not _is_table(planes, 0) and not _spans(planes, 0, pts, faces), (seed, run)
        assert _is_face(planes, 0, pts, faces), (seed, run, planes.normal[0])
        for q in range(planes.q):  # no plane at all is the table
            assert not _is_table(planes, q), (seed, run, q)


def test_a_corner_spanning_plane_is_seen_through():
    """Two parallel edges of different faces of a box (the top's far edge, a side's bottom
    edge) are coplanar; the plane through them cuts the box: the edge the two faces share lies
    in front of it, inside it as the camera sees it. With the camera's viewpoint it is dropped,
    and the faces stay."""
    rng = np.random.default_rng(0)
    s = 0.06  # a cube of 6 cm on the table, seen from (0.5, 0, 0.5)
    eye = np.array([0.5, 0.0, 0.5])

    def line(a, b):
        t = np.linspace(0.1, 0.9, 24)[:, None]
        return np.asarray(a) + t * (np.asarray(b) - np.asarray(a)) + rng.normal(0, 5e-4, (24, 3))

    edges = [line((-s / 2, -s / 2, s), (-s / 2, s / 2, s)),  # top, far edge
             line((s / 2, -s / 2, 0.001), (s / 2, s / 2, 0.001))]  # front side, bottom edge
    near = line((s / 2, -s / 2, s), (s / 2, s / 2, s))  # the shared edge, in front
    pts = np.concatenate(edges + [near])
    cid = np.repeat(np.arange(3), 24)
    prob = np.full(len(pts), 0.5)
    is_max = np.zeros(len(pts), bool)
    is_max[[5, 30]] = True
    diag = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)
    n = np.asarray(pl.find_planes(pts, cid, prob, is_max, 0).normal)
    assert any(abs(v @ diag) > 0.98 for v in n)  # without the viewpoint the diagonal is found
    seen = pl.find_planes(pts, cid, prob, is_max, 0, viewpoint=eye)
    assert not any(abs(v @ diag) > 0.98 for v in np.asarray(seen.normal))
    normal, centre, _, vec = pl.fit_plane(np.concatenate(edges))
    inl = np.r_[np.ones(48, bool), np.zeros(24, bool)]
    bad = pl.seen_through(pts, normal[None], np.array([normal @ centre]), inl[None], vec[None],
                          centre[None], eye, pl.PlaneConfig())
    assert bad[0] >= 12  # the shared edge (24 points, less the ends by the margin) is in front
    top = pts[:24]
    n_top, c_top, _, v_top = pl.fit_plane(np.concatenate([top, near]))
    ok = pl.seen_through(pts, n_top[None], np.array([n_top @ c_top]), np.r_[np.ones(24, bool),
                         np.zeros(24, bool), np.ones(24, bool)][None], v_top[None],
                         c_top[None], eye, pl.PlaneConfig())
    assert ok[0] == 0  # the top face hides nothing it should not
    with pytest.raises(ValueError, match="viewpoint"):
        pl.find_planes(pts, cid, prob, is_max, 0, viewpoint=np.zeros(2))

