"""Synthetic primitive sets sampled on the 3D edges of known shapes, for tests and demos.

It stands in for the vision stage (`vision.extract`): the same `Primitives3D` a stereo
reconstruction of these shapes would give, without images, a renderer or OpenCV, so the
geometry stages (`mjxgrasp.erg`) can be tested on sets whose shapes are known.

A scene is a few objects standing on a table (world frame, z up, table at z = 0), seen by the
left camera of a stereo rig (pinhole, x right, y down, z forward). Primitives are placed along
the object edges that the camera can see, about `spacing_px` apart in the image, and carry what
a stereo reconstruction would give: noisy 3D position and direction, the left-image 2D position
and orientation, the colours on both sides of the edge, a phase, neighbours along the same edge
and the object id. `viewpoint` is the camera centre (positions are in the world frame).

Shapes (all sizes in metres):
- `Box`: the 12 edges of a box; an edge is kept when one of its two faces faces the camera
  (the bottom face never does). Faces are shaded with a fixed light; a face turned away from
  the camera shows the table behind the edge instead.
- `Cup`: open cylinder with a wall: outer and inner top rims, the front arc of the bottom
  circle and the two vertical silhouette lines.
- `Plate`: flat disc: top rim circle and the front arc of the bottom circle.
Occlusion between objects and self-occlusion beyond the face test are not modelled.

Choices: 2D primitives lie at the noiseless projection plus `px_sigma` pixel noise; the phase is
+pi/2 when the left side is brighter than the right, -pi/2 otherwise (step edges); the middle
colour is the mean of the two sides. Randomness only from the `numpy.random.Generator` passed in.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from mjxgrasp.io import make_primitives, validate_primitives
from mjxgrasp.types import Primitives3D

TABLE_COLOR = (0.45, 0.35, 0.25)  # RGB of the table around the objects
_LIGHT = np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0])


@dataclasses.dataclass(frozen=True)
class Camera:
    """Pinhole camera. K (3, 3) intrinsics in px; R (3, 3) world-from-camera rotation (columns
    = camera x right, y down, z forward, in world coordinates); center (3,) m; image size in px."""

    K: np.ndarray
    R: np.ndarray
    center: np.ndarray
    width: int = 640
    height: int = 480

    def project(self, X: np.ndarray) -> np.ndarray:
        """(M, 3) world points -> (M, 2) pixels."""
        Xc = (np.asarray(X) - self.center) @ self.R  # camera coordinates
        uvw = Xc @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]


def look_at(center, target, focal_px: float = 600.0, width: int = 640, height: int = 480) -> Camera:
    """Camera at `center` looking at `target` with the world z axis up in the image."""
    center = np.asarray(center, dtype=np.float64)
    fwd = np.asarray(target, dtype=np.float64) - center
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("look_at: viewing direction parallel to the world up axis")
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    K = np.array([[focal_px, 0.0, width / 2.0], [0.0, focal_px, height / 2.0], [0.0, 0.0, 1.0]])
    return Camera(K=K, R=np.stack([right, down, fwd], axis=1), center=center, width=width, height=height)


def default_camera() -> Camera:
    """Left camera of the default stereo rig: 0.55 m in front of the table origin, 0.45 m up."""
    return look_at(center=(0.0, -0.55, 0.45), target=(0.0, 0.0, 0.03))


# An edge: curve(s) -> (M, 3) points and tangents for s in [0, 1], and the two sides:
# side(s) -> (M, 3) unit offsets into that side's region, colour (M, 3).
@dataclasses.dataclass(frozen=True)
class _Edge:
    curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    side_a: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    side_b: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    closed: bool


def _shade(color, normal) -> np.ndarray:
    normal = np.atleast_2d(normal)
    s = 0.55 + 0.45 * np.clip(normal @ _LIGHT, 0.0, 1.0)
    return np.clip(np.asarray(color)[None, :] * s[:, None], 0.0, 1.0)


def _const(vec, color):
    vec, color = np.asarray(vec, float), np.asarray(color, float)
    return lambda s: (np.broadcast_to(vec, (s.size, 3)), np.broadcast_to(color, (s.size, 3)))


@dataclasses.dataclass(frozen=True)
class Box:
    center: tuple[float, float] = (0.0, 0.0)
    size: tuple[float, float, float] = (0.08, 0.06, 0.10)
    yaw: float = 0.3
    color: tuple[float, float, float] = (0.80, 0.20, 0.20)

    def edges(self, cam: Camera) -> list[_Edge]:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        axes = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # box axes in world
        half = np.asarray(self.size) / 2.0
        origin = np.array([self.center[0], self.center[1], half[2]])
        faces = {}  # (axis, sign) -> (centre, outward normal, visible)
        for ax in range(3):
            for sg in (-1, 1):
                nrm = sg * axes[ax]
                ctr = origin + sg * half[ax] * axes[ax]
                visible = not (ax == 2 and sg < 0) and float((cam.center - ctr) @ nrm) > 0
                faces[(ax, sg)] = (ctr, nrm, visible)
        edges = []
        for ax in range(3):  # edge parallel to box axis `ax`
            o1, o2 = [k for k in range(3) if k != ax]
            for s1 in (-1, 1):
                for s2 in (-1, 1):
                    f1, f2 = faces[(o1, s1)], faces[(o2, s2)]
                    if not (f1[2] or f2[2]):
                        continue
                    base = origin + s1 * half[o1] * axes[o1] + s2 * half[o2] * axes[o2]
                    p0, p1 = base - half[ax] * axes[ax], base + half[ax] * axes[ax]
                    tangent = axes[ax]
                    # into face 1 means moving along -s2 * axis o2 (and vice versa)
                    sides = []
                    for (ctr, nrm, vis), into in ((f1, -s2 * axes[o2]), (f2, -s1 * axes[o1])):
                        col = _shade(self.color, nrm)[0] if vis else np.asarray(TABLE_COLOR)
                        sides.append(_const(into if vis else -into, col))
                    curve = (lambda p0, p1, t: lambda s: (
                        p0[None, :] + s[:, None] * (p1 - p0)[None, :],
                        np.broadcast_to(t, (s.size, 3))))(p0, p1, tangent)
                    edges.append(_Edge(curve, sides[0], sides[1], closed=False))
        return edges


def _circle(center_xy, radius, z, phi0=0.0, phi1=2 * np.pi):
    cx, cy = center_xy

    def curve(s):
        phi = phi0 + s * (phi1 - phi0)
        e = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
        t = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=1)
        return np.array([cx, cy, z])[None, :] + radius * e, t

    def radial(s):
        phi = phi0 + s * (phi1 - phi0)
        return np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)

    return curve, radial


def _front_arc(center_xy, radius, cam: Camera) -> tuple[float, float]:
    """Angles of the circle arc whose outward normal faces the camera (between the tangents)."""
    dx, dy = cam.center[0] - center_xy[0], cam.center[1] - center_xy[1]
    rho = np.hypot(dx, dy)
    psi = np.arctan2(dy, dx)
    half = np.arccos(min(1.0, radius / max(rho, 1e-9)))
    return psi - half, psi + half


def _sides_radial(radial, color_in, color_out, z_in, z_out, sign_in=-1.0):
    """Sides of a horizontal circle edge: one region toward/away from the axis, one vertical."""
    def side_a(s):
        r = radial(s)
        off = sign_in * r if z_in == 0 else np.broadcast_to([0.0, 0.0, z_in], r.shape)
        return off, color_in(r)

    def side_b(s):
        r = radial(s)
        off = -sign_in * r if z_out == 0 else np.broadcast_to([0.0, 0.0, z_out], r.shape)
        return off, color_out(r)

    return side_a, side_b


@dataclasses.dataclass(frozen=True)
class Cup:
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.04
    height: float = 0.10
    wall: float = 0.005
    color: tuple[float, float, float] = (0.90, 0.90, 0.85)

    def edges(self, cam: Camera) -> list[_Edge]:
        r, h, w = self.radius, self.height, self.wall
        top = lambda rr: _shade(self.color, np.broadcast_to([0.0, 0.0, 1.0], rr.shape))  # noqa: E731
        table = lambda rr: np.broadcast_to(TABLE_COLOR, rr.shape)  # noqa: E731
        inside = lambda rr: np.clip(0.5 * np.asarray(self.color)[None, :] + 0 * rr, 0, 1)  # noqa: E731
        cpos = np.asarray(cam.center)

        def outer_wall(rr):  # wall seen where it faces the camera, else the table behind it
            pts = np.array([self.center[0], self.center[1], h])[None, :] + r * rr
            facing = np.sum((cpos[None, :] - pts) * rr, axis=1) > 0
            return np.where(facing[:, None], _shade(self.color, rr), TABLE_COLOR)

        edges = []
        curve, radial = _circle(self.center, r, h)
        a, b = _sides_radial(radial, top, outer_wall, 0, -1.0)
        edges.append(_Edge(curve, a, b, closed=True))
        curve, radial = _circle(self.center, r - w, h)
        a, b = _sides_radial(radial, top, inside, 0, -1.0, sign_in=1.0)
        edges.append(_Edge(curve, a, b, closed=True))
        phi0, phi1 = _front_arc(self.center, r, cam)
        curve, radial = _circle(self.center, r, 0.0, phi0, phi1)
        wall = lambda rr: _shade(self.color, rr)  # noqa: E731
        a, b = _sides_radial(radial, wall, table, 1.0, 0)
        # side b of the bottom arc is the table, outward
        b = (lambda radial: lambda s: (radial(s), table(radial(s))))(radial)
        edges.append(_Edge(curve, a, b, closed=False))
        for phi in (phi0, phi1):
            e = np.array([np.cos(phi), np.sin(phi), 0.0])
            p0 = np.array([self.center[0], self.center[1], 0.0]) + r * e
            p1 = p0 + np.array([0.0, 0.0, h])
            curve = (lambda p0, p1: lambda s: (
                p0[None, :] + s[:, None] * (p1 - p0)[None, :],
                np.broadcast_to([0.0, 0.0, 1.0], (s.size, 3))))(p0, p1)
            edges.append(_Edge(curve, _const(-e, _shade(self.color, e)[0]),
                               _const(e, TABLE_COLOR), closed=False))
        return edges


@dataclasses.dataclass(frozen=True)
class Plate:
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.11
    thickness: float = 0.02
    color: tuple[float, float, float] = (0.20, 0.40, 0.80)

    def edges(self, cam: Camera) -> list[_Edge]:
        r, t = self.radius, self.thickness
        top = lambda rr: _shade(self.color, np.broadcast_to([0.0, 0.0, 1.0], rr.shape))  # noqa: E731
        table = lambda rr: np.broadcast_to(TABLE_COLOR, rr.shape)  # noqa: E731
        cpos = np.asarray(cam.center)

        def band(rr):
            pts = np.array([self.center[0], self.center[1], t])[None, :] + r * rr
            facing = np.sum((cpos[None, :] - pts) * rr, axis=1) > 0
            return np.where(facing[:, None], _shade(self.color, rr), TABLE_COLOR)

        curve, radial = _circle(self.center, r, t)
        a, b = _sides_radial(radial, top, band, 0, -1.0)
        edges = [_Edge(curve, a, b, closed=True)]
        phi0, phi1 = _front_arc(self.center, r, cam)
        curve, radial = _circle(self.center, r, 0.0, phi0, phi1)
        a = (lambda radial: lambda s: (np.broadcast_to([0.0, 0.0, 1.0], (s.size, 3)),
                                       _shade(self.color, radial(s))))(radial)
        b = (lambda radial: lambda s: (radial(s), table(radial(s))))(radial)
        edges.append(_Edge(curve, a, b, closed=False))
        return edges


SCENES = {
    "box": (Box(),),
    "cup": (Cup(),),
    "plate": (Plate(),),
    "cup+box": (Cup(center=(-0.07, 0.02)), Box(center=(0.08, 0.0))),
    "box+cup+plate": (Box(center=(-0.16, 0.05)), Cup(center=(0.0, 0.08)), Plate(center=(0.12, -0.04), radius=0.07)),
}


def _sample_edge(edge: _Edge, cam: Camera, spacing_px: float) -> np.ndarray:
    """Parameters s of samples ~spacing_px apart along the projected edge."""
    dense = np.linspace(0.0, 1.0, 801)
    pts, _ = edge.curve(dense)
    uv = cam.project(pts)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(uv, axis=0), axis=1))])
    length = arc[-1]
    if edge.closed:
        m = max(3, int(round(length / spacing_px)))
        targets = np.arange(m) * (length / m)
    else:
        m = max(2, int(round(length / spacing_px)) + 1)
        targets = np.linspace(0.0, length, m)
    return np.interp(targets, arc, dense)


def primitives(objects, camera: Camera | None = None, rng: np.random.Generator | None = None,
               spacing_px: float = 5.0, pos_sigma: float = 0.0005, dir_sigma: float = 0.02,
               px_sigma: float = 0.2, color_sigma: float = 0.02, k_neighbors: int = 2) -> Primitives3D:
    """Sample the primitives of a scene.

    Args:
      objects: sequence of Box / Cup / Plate.
      camera: left camera (default `default_camera()`).
      rng: numpy Generator for the noise (default: seed 0).
      spacing_px: target distance between consecutive primitives in the image, px.
      pos_sigma: 3D position noise, m (per axis). dir_sigma: direction noise, rad (per axis).
      px_sigma: 2D position noise, px. color_sigma: colour noise (RGB units).
      k_neighbors: neighbour slots along the same edge (k/2 before and after; even).
    Returns:
      NumPy `Primitives3D` with neighbors (N, k_neighbors), object_id and viewpoint.
    """
    cam = camera or default_camera()
    rng = rng if rng is not None else np.random.default_rng(0)
    if k_neighbors < 0 or k_neighbors % 2:
        raise ValueError(f"k_neighbors must be even and >= 0, got {k_neighbors}")
    chunks = []
    start = 0
    for oid, obj in enumerate(objects):
        for edge in obj.edges(cam):
            s = _sample_edge(edge, cam, spacing_px)
            pts, tan = edge.curve(s)
            offa, cola = edge.side_a(s)
            _, colb = edge.side_b(s)
            m = s.size
            uv = cam.project(pts)
            o = cam.project(pts + 1e-3 * tan) - uv
            o /= np.maximum(np.linalg.norm(o, axis=1, keepdims=True), 1e-12)
            # theta is stored in [0, pi): left/right are relative to that orientation vector
            o = np.where((np.mod(np.arctan2(o[:, 1], o[:, 0]), 2 * np.pi) >= np.pi)[:, None], -o, o)
            qa = cam.project(pts + 5e-3 * np.asarray(offa)) - uv
            a_left = (o[:, 0] * qa[:, 1] - o[:, 1] * qa[:, 0]) > 0
            left = np.where(a_left[:, None], cola, colb)
            right = np.where(a_left[:, None], colb, cola)
            color = np.stack([left, 0.5 * (left + right), right], axis=1)
            idx = np.arange(m)
            nb = np.full((m, k_neighbors), -1, dtype=np.int64)
            for slot, off in enumerate([d for k in range(1, k_neighbors // 2 + 1) for d in (-k, k)]):
                j = idx + off
                if edge.closed:
                    j = j % m
                    ok = np.ones(m, bool) if m > abs(off) else np.zeros(m, bool)
                else:
                    ok = (j >= 0) & (j < m)
                nb[ok, slot] = j[ok] + start
            chunks.append(dict(pts=pts, tan=tan, uv=uv, o=o, color=color, nb=nb,
                               oid=np.full(m, oid, dtype=np.int64)))
            start += m
    if not chunks:
        raise ValueError("no visible edges in the scene")
    cat = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    n = cat["pts"].shape[0]
    pos = cat["pts"] + rng.normal(0.0, pos_sigma, (n, 3))
    dirn = cat["tan"] + rng.normal(0.0, dir_sigma, (n, 3))
    dirn /= np.linalg.norm(dirn, axis=1, keepdims=True)
    xy = cat["uv"] + rng.normal(0.0, px_sigma, (n, 2))
    theta = np.mod(np.arctan2(cat["o"][:, 1], cat["o"][:, 0]), np.pi)
    color = np.clip(cat["color"] + rng.normal(0.0, color_sigma, (n, 3, 3)), 0.0, 1.0)
    lum = color.mean(axis=2)
    phase = np.where(lum[:, 0] >= lum[:, 2], np.pi / 2, -np.pi / 2)
    prims = make_primitives(position=pos, direction=dirn, phase=phase, color=color, xy=xy,
                            theta=theta, neighbors=cat["nb"], object_id=cat["oid"],
                            viewpoint=cam.center)
    validate_primitives(prims)
    return prims


def scene(name: str, seed: int = 0, **kwargs) -> Primitives3D:
    """A named demo scene (keys of `SCENES`), noise from `numpy.random.default_rng(seed)`."""
    if name not in SCENES:
        raise ValueError(f"unknown synthetic scene {name!r}; valid: {', '.join(SCENES)}")
    return primitives(SCENES[name], rng=np.random.default_rng(seed), **kwargs)
