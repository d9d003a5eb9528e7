"""Procedurally generated objects: many kinds, random sizes, masses, frictions and looks.

Every object is a closed, consistently wound surface built face by face (no boolean
operations), so `scenefile` takes it as it is (`meshes.check_mesh`), decomposes it when it is
concave (CoACD, cached) and thickens any collision part under 2 mm (`meshes.thicken_part`).
Kinds (`KINDS`; each maker draws its parameters from a numpy Generator, `PARAMS` their ranges,
`SIZES` the resulting largest extent):

  superquadric  a superellipsoid |x/a|^(2/e2) ... of semi-axes a, b (1.5-6 cm) and c (1.5-5
                cm), exponents e1 (0.15-0.5: flat top and bottom, so it stands; rounder
                ones rocked past the drop's 5 s) and e2 (0.3-1.6: boxy to round
                cross-sections); convex (exponents under 2), so one collision part.
                Oracle: 2 a b c e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2) (Jaklic et al.).
  revolved      a random smooth profile r(z) (4 control radii 1.5-4.5 cm, 4-18 cm high)
                turned about z, solid (a bottle, a vase) or, half of them, hollow with a wall
                (3-6 mm) and a floor (a cup without a handle). Oracle: the polygonal lathe's
                exact volume, k_n sum dz (r1^2 + r1 r2 + r2^2) / 3 over the profile
                (k_n = n sin(2 pi / n) / 2, `lathe_volume`).
  handled       a revolved cup with a D handle (`meshes.mug`: radius 2.8-5 cm, 6-12 cm high,
                a handle bar 3-5 mm, reaching 1.5-3.5 cm past the wall). Oracle: the n-gon
                cup plus the bar's section times its centre line (`mug_volume`).
  extrusion     a random star-shaped polygon (5-9 corners, radii 2-6 cm) extruded 1-5 cm,
                lying flat (`prism`). Oracle: the shoelace area times the thickness.
  bent_plate    a plate 2.5-5 mm thick, 3-8 cm wide, of 2-3 straight legs (3-8 cm) with
                bends of 30-120 deg (mitred), the cross-section extruded across its width,
                put down in its most probable resting pose (trimesh's `compute_stable_poses`).
                Oracle: thickness x centre-line length x width (a mitred band's area is its
                centre line times its thickness).
  blob          an icosphere pushed in and out by ten seeded Gaussian bumps, its lowest fifth
                cut flat (`blob`, the novel objects' maker), scaled 0.7-1.4; concave (CoACD).
                Oracle: the winding-number volume on a grid (`grid_volume`: no closed form).
  flat          a thin flat object, a card or a coin: a superellipse outline (semi-axes 1.5-6
                cm, exponent 0.3-1) 2-8 mm thick, lying flat. Oracle: the superellipse's area
                4 a b G(1 + e/2)^2 / G(1 + e) times the thickness (within the polygon's error).
  ring          a torus lying flat (`torus`: major radius 2.5-4.5 cm, tube 0.6-1.5 cm).
                Oracle: the polygonal lathe's exact volume of its tube's polygon.

Mass, friction, look (`draw_object`): density 300-2500 kg/m^3 times the mesh's volume, the mass
then kept within `MASS_RANGE` (20 g - 1 kg); sliding friction 0.4-1.2 (`FRICTION_RANGE`); a
colour of random hue (saturation 0.3-0.9, value 0.3-0.95) or, for `TEXTURE_SHARE` (30 %) of
the objects, a texture: stripes, a checker or blotches of two colours (`texture_image`, a 64 x
64 RGB array; the pipeline writes it as PNG).

Kind-level splits (`kind_splits`): the kinds, never the scenes, are cut into train,
validation and test (`SPLIT_SHARES`: 60/15/25 % of the kinds, at least one each) by a seeded
permutation; every object carries its kind's split, so a model can be tested on kinds it never
saw, whatever scene an object lies in.

Same seed, same bytes: a maker draws only from the Generator it is given, the meshes are
written as OBJ text without trimesh's header (`obj_text`), and numbers in scene files with
`repr`'s exact digits (`scene_text`).

`prism`, `torus`, `blob` and `triangulate` are the novel objects' makers too
(`examples/novel/make_objects.py` imports them from here).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from mjxgrasp.scene import meshes

KINDS = ("superquadric", "revolved", "handled", "extrusion", "bent_plate", "blob", "flat",
         "ring")
MASS_RANGE = (0.02, 1.0)  # kg
FRICTION_RANGE = (0.4, 1.2)  # sliding
DENSITY_RANGE = (300.0, 2500.0)  # kg/m^3
TEXTURE_SHARE = 0.3
TEXTURE_SIZE = 64  # px
SPLITS = ("train", "validation", "test")
SPLIT_SHARES = (0.60, 0.15, 0.25)  # of the kinds

# the makers' parameter ranges (uniform), as documented above
PARAMS = {
    "superquadric": dict(a=(0.015, 0.06), b=(0.015, 0.06), c=(0.015, 0.05), e1=(0.15, 0.5),
                         e2=(0.3, 1.6)),
    "revolved": dict(height=(0.04, 0.18), radii=(0.015, 0.045), wall=(0.003, 0.006),
                     floor=(0.004, 0.010)),
    "handled": dict(radius=(0.028, 0.05), wall=(0.003, 0.005), height=(0.06, 0.12),
                    floor=(0.005, 0.008), bar=(0.003, 0.005), reach=(0.015, 0.035)),
    "extrusion": dict(corners=(5, 9), radius=(0.02, 0.06), thickness=(0.01, 0.05)),
    "bent_plate": dict(thickness=(0.0025, 0.005), width=(0.03, 0.08), legs=(2, 3),
                       leg=(0.03, 0.08), bend=(30.0, 120.0)),
    "blob": dict(scale=(0.7, 1.4)),
    "flat": dict(a=(0.015, 0.06), b=(0.015, 0.06), e=(0.3, 1.0), thickness=(0.002, 0.008)),
    "ring": dict(major=(0.025, 0.045), minor=(0.006, 0.015)),
}
# largest extent [m] each kind's ranges allow (the tests hold every object within)
SIZES = {
    "superquadric": (0.03, 0.12), "revolved": (0.03, 0.18), "handled": (0.07, 0.135),
    "extrusion": (0.02, 0.12), "bent_plate": (0.03, 0.24), "blob": (0.03, 0.13),
    "flat": (0.03, 0.12), "ring": (0.06, 0.12),
}
MIN_THICKNESS = 0.002  # m, the smallest extent of any object


@dataclasses.dataclass(frozen=True)
class ProceduralObject:
    """One generated object.

    Fields:
      name: unique in its dataset (letters, digits, _); kind: one of `KINDS`.
      mesh: trimesh.Trimesh, metres, closed and outward.
      params: the maker's drawn parameters (JSON-able).
      mass [kg], friction (sliding), rgba (4,) or None with a texture (64, 64, 3) uint8.
    `oracle_volume(obj)` gives an independent volume (module docstring).
    """

    name: str
    kind: str
    mesh: object
    params: dict
    mass: float
    friction: float
    rgba: tuple | None
    texture: np.ndarray | None

    @property
    def volume(self) -> float:
        return float(self.mesh.volume)


# ---------------------------------------------------------------- shared makers


def triangulate(poly) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple polygon (n, 2), counter-clockwise."""
    poly = np.asarray(poly, float)
    idx = list(range(len(poly)))
    tris = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    while len(idx) > 3:
        for t in range(len(idx)):
            a, b, c = idx[t - 1], idx[t], idx[(t + 1) % len(idx)]
            pa, pb, pc = poly[a], poly[b], poly[c]
            if cross(pa, pb, pc) <= 1e-12:
                continue  # a reflex corner is no ear
            inside = any(cross(pa, pb, poly[q]) >= 0 and cross(pb, pc, poly[q]) >= 0
                         and cross(pc, pa, poly[q]) >= 0 for q in idx if q not in (a, b, c))
            if not inside:
                tris.append((a, b, c))
                idx.pop(t)
                break
        else:
            raise ValueError("triangulate: not a simple counter-clockwise polygon")
    tris.append(tuple(idx))
    return tris


def prism(poly, thickness: float, axes: str = "xyz"):
    """A prism: the polygon (n, 2) in the plane of the first two of `axes`, extruded by
    `thickness` along the third (from 0)."""
    poly = np.asarray(poly, float)
    if np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]) < 0:
        poly = poly[::-1]
    n = len(poly)
    local = np.vstack([np.column_stack([poly, np.full(n, w)]) for w in (0.0, thickness)])
    verts = np.zeros_like(local)
    for k, ax in enumerate(axes):
        verts[:, "xyz".index(ax)] = local[:, k]
    caps = triangulate(poly)
    faces = [(c, b, a) for a, b, c in caps] + [(a + n, b + n, c + n) for a, b, c in caps]
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, j + n), (i, j + n, i + n)]
    return meshes._closed(verts, faces)


def torus(major: float, minor: float, n_major: int = 24, n_minor: int = 10):
    """A ring lying flat on z = 0: tube of radius `minor` around a circle of radius `major`."""
    u = 2 * np.pi * (np.arange(n_major) + 0.5) / n_major
    v = 2 * np.pi * np.arange(n_minor) / n_minor
    verts = [((major + minor * math.cos(b)) * math.cos(a),
              (major + minor * math.cos(b)) * math.sin(a), minor + minor * math.sin(b))
             for a in u for b in v]
    faces = []
    for i in range(n_major):
        for j in range(n_minor):
            nxt = ((i + 1) % n_major) * n_minor
            a, b = i * n_minor + j, i * n_minor + (j + 1) % n_minor
            c, d = nxt + (j + 1) % n_minor, nxt + j
            faces += [(a, b, c), (a, c, d)]
    return meshes._closed(verts, faces)


def blob(rng: np.random.Generator, bumps: int = 10, scale: float = 1.0):
    """An irregular closed blob: an icosphere (2 subdivisions) pushed in and out by `bumps`
    seeded Gaussian bumps on a random ellipsoid of semi-axes 3.2-4.2, 2.8-3.6 and 2.4-3 cm
    (times `scale`), its lowest fifth cut flat (a round blob rolls off the table). Star-shaped,
    so never self-intersecting."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    u = np.asarray(sphere.vertices, float)
    centres = rng.normal(size=(bumps, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    amp = rng.uniform(-0.5, 0.6, bumps)
    width = rng.uniform(0.12, 0.35, bumps)
    r = 1.0 + (amp * np.exp(-(1.0 - u @ centres.T) / width)).sum(1)
    radii = np.array([rng.uniform(0.032, 0.042), rng.uniform(0.028, 0.036),
                      rng.uniform(0.024, 0.03)])
    v = u * np.maximum(r, 0.4)[:, None] * radii
    if scale != 1.0:
        v = v * scale
    # a flat underside (the lowest fifth cut off by a plane): a round blob rolls for ever
    z0 = v[:, 2].min() + 0.2 * np.ptp(v[:, 2])
    v[:, 2] = np.maximum(v[:, 2], z0)
    return meshes._closed(v, np.asarray(sphere.faces))


def obj_text(mesh) -> str:
    """OBJ text of a mesh without the header comment trimesh writes (it names its version)."""
    text = mesh.export(file_type="obj", include_normals=False, include_texture=False)
    return "\n".join(line for line in text.splitlines() if not line.startswith("#")) + "\n"


# ---------------------------------------------------------------- oracles


def superquadric_volume(a, b, c, e1, e2) -> float:
    """The closed-form volume of a superellipsoid (Jaklic, Leonardis and Solina, 2000)."""
    def beta(x, y):
        return math.exp(math.lgamma(x) + math.lgamma(y) - math.lgamma(x + y))

    return 2 * a * b * c * e1 * e2 * beta(e1 / 2 + 1, e1) * beta(e2 / 2, e2 / 2)


def lathe_volume(profile, n: int) -> float:
    """The exact volume of `meshes.lathe(profile, n)` closed as a surface: each profile
    segment sweeps a frustum between similar n-gons, k_n dz (r1^2 + r1 r2 + r2^2) / 3."""
    k = n * math.sin(2 * math.pi / n) / 2
    p = np.asarray(profile, float)
    r1, z1, r2, z2 = p[:-1, 0], p[:-1, 1], p[1:, 0], p[1:, 1]
    return float(k * np.sum((z2 - z1) * (r1 ** 2 + r1 * r2 + r2 ** 2) / 3))


def superellipse_area(a, b, e) -> float:
    """Area of |x/a|^(2/e) + |y/b|^(2/e) = 1: 4 a b G(1 + e/2)^2 / G(1 + e)."""
    return 4 * a * b * math.exp(2 * math.lgamma(1 + e / 2) - math.lgamma(1 + e))


def grid_volume(mesh, n: int = 32) -> float:
    """Volume estimate independent of the divergence theorem: the share of an n^3 grid of cell
    centres over the bounding box whose winding number about the surface is above 1/2 (van
    Oosterom and Strackee's solid angles, vectorised), times the box's volume."""
    lo, hi = np.asarray(mesh.bounds[0], float), np.asarray(mesh.bounds[1], float)
    axes = [lo[k] + (np.arange(n) + 0.5) * (hi[k] - lo[k]) / n for k in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    tri = np.asarray(mesh.triangles, float)
    inside = 0
    for s in range(0, len(pts), 256):
        r = tri[None] - pts[s:s + 256, None, None, :]  # (P, F, 3, 3)
        a, b, c = r[:, :, 0], r[:, :, 1], r[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc
               + np.einsum("pfi,pfi->pf", b, c) * la + np.einsum("pfi,pfi->pf", c, a) * lb)
        w = np.sum(2 * np.arctan2(num, den), axis=1) / (4 * math.pi)
        inside += int(np.sum(w > 0.5))
    return float(inside / len(pts) * np.prod(hi - lo))


# ---------------------------------------------------------------- the kinds


def _u(rng, lo_hi):
    return float(rng.uniform(*lo_hi))


def _spow(t, e):
    return np.sign(t) * np.abs(t) ** e


def superquadric(rng: np.random.Generator, n_eta: int = 16, n_omega: int = 32):
    """(mesh, params): a superellipsoid (module docstring), poles on z."""
    P = PARAMS["superquadric"]
    a, b, c, e1, e2 = (_u(rng, P[k]) for k in ("a", "b", "c", "e1", "e2"))
    eta = np.linspace(-math.pi / 2, math.pi / 2, n_eta + 1)[1:-1]
    om = 2 * np.pi * (np.arange(n_omega) + 0.5) / n_omega
    verts, rings = [[0.0, 0.0, -c]], [[0]]
    for h in eta:
        ce, se = _spow(math.cos(h), e1), _spow(math.sin(h), e1)
        ring = np.column_stack([a * ce * _spow(np.cos(om), e2), b * ce * _spow(np.sin(om), e2),
                                np.full(n_omega, c * se)])
        rings.append(list(range(len(verts), len(verts) + n_omega)))
        verts += ring.tolist()
    rings.append([len(verts)])
    verts.append([0.0, 0.0, c])
    mesh = meshes._closed(verts, meshes._ring_faces(rings, n_omega))
    return mesh, dict(a=a, b=b, c=c, e1=e1, e2=e2, n_eta=n_eta, n_omega=n_omega)


def revolved(rng: np.random.Generator, n: int = 24, levels: int = 12):
    """(mesh, params): a random surface of revolution, solid or hollow."""
    P = PARAMS["revolved"]
    h = _u(rng, P["height"])
    ctrl = rng.uniform(*P["radii"], size=4)
    ctrl[0] = max(ctrl[0], 0.6 * ctrl.max())  # a base wide enough to stand on
    hollow = bool(rng.random() < 0.5)
    wall, floor = _u(rng, P["wall"]), _u(rng, P["floor"])
    z = np.linspace(0.0, h, levels)
    # a smooth profile through the control radii (cosine-eased between them)
    t = z / h * 3
    k = np.minimum(t.astype(int), 2)
    f = (1 - np.cos(np.pi * (t - k))) / 2
    r = ctrl[k] * (1 - f) + ctrl[k + 1] * f
    if hollow:
        r = np.maximum(r, wall + 0.006)
    profile = [(0.0, 0.0)] + [(float(ri), float(zi)) for ri, zi in zip(r, z)]
    if hollow:
        inner = [(float(ri - wall), float(zi)) for ri, zi in zip(r[::-1], z[::-1])
                 if zi > floor + 1e-4]
        profile += inner + [(float(r[0] - wall), floor), (0.0, floor)]
    else:
        profile += [(0.0, h)]
    verts, rings = meshes.lathe(profile, n)
    mesh = meshes._closed(verts, meshes._ring_faces(rings, n))
    return mesh, dict(height=h, radii=[float(x) for x in ctrl], hollow=hollow,
                      wall=wall if hollow else None, floor=floor if hollow else None, n=n,
                      profile=[[float(r_), float(z_)] for r_, z_ in profile])


def handled(rng: np.random.Generator):
    """(mesh, params): a cup with a D handle (`meshes.mug`)."""
    P = PARAMS["handled"]
    radius, wall, height, floor, bar, reach = (_u(rng, P[k]) for k in (
        "radius", "wall", "height", "floor", "bar", "reach"))
    za = height * float(rng.uniform(0.15, 0.35))
    zb = height * float(rng.uniform(0.65, 0.85))
    za = max(za, floor + bar + 0.001)
    zb = min(zb, height - bar - 0.001)
    mesh = meshes.mug(radius=radius, wall=wall, height=height, floor=floor, handle=(za, zb),
                      reach=reach, bar=bar)
    return mesh, dict(radius=radius, wall=wall, height=height, floor=floor, handle=[za, zb],
                      reach=reach, bar=bar)


def _star_polygon(rng, corners: int, radius: float) -> np.ndarray:
    gaps = rng.uniform(0.5, 1.5, corners)
    ang = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
    rad = radius * rng.uniform(0.45, 1.0, corners)
    return np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])


def _shoelace(poly) -> float:
    p = np.asarray(poly, float)
    return float(abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])) / 2)


def extrusion(rng: np.random.Generator):
    """(mesh, params): a star-shaped polygon extruded, lying flat."""
    P = PARAMS["extrusion"]
    corners = int(rng.integers(P["corners"][0], P["corners"][1] + 1))
    radius, t = _u(rng, P["radius"]), _u(rng, P["thickness"])
    poly = _star_polygon(rng, corners, radius)
    mesh = prism(poly, t, "xyz")
    return mesh, dict(corners=corners, radius=radius, thickness=t,
                      polygon=[[float(x), float(y)] for x, y in poly])


def _band(points, t: float) -> np.ndarray:
    """The polygon of a polyline (k + 1, 2) thickened by t about it, mitred at the bends."""
    p = np.asarray(points, float)
    d = np.diff(p, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    nrm = np.column_stack([-d[:, 1], d[:, 0]])
    off = [nrm[0]]
    for a, b in zip(nrm[:-1], nrm[1:]):
        off.append((a + b) / (1 + a @ b))
    off.append(nrm[-1])
    off = np.asarray(off) * (t / 2)
    return np.vstack([p + off, (p - off)[::-1]])


def bent_plate(rng: np.random.Generator):
    """(mesh, params): a plate of straight legs with mitred bends."""
    P = PARAMS["bent_plate"]
    t, w = _u(rng, P["thickness"]), _u(rng, P["width"])
    legs = int(rng.integers(P["legs"][0], P["legs"][1] + 1))
    lengths = rng.uniform(*P["leg"], size=legs)
    bends = np.radians(rng.uniform(*P["bend"], size=legs - 1))
    signs = np.where(rng.random(legs - 1) < 0.5, -1.0, 1.0)
    heading, pts = 0.0, [np.zeros(2)]
    for i, length in enumerate(lengths):
        if i:
            heading += signs[i - 1] * bends[i - 1]
        pts.append(pts[-1] + length * np.array([math.cos(heading), math.sin(heading)]))
    poly = _band(pts, t)
    mesh = prism(poly, w, "xzy")
    # put it down in its most probable resting pose (on a face of its hull over which its
    # centre of mass lies: trimesh's quasi-static estimate, deterministic with one sample),
    # so the drop does not have to topple it
    import trimesh

    poses, _ = trimesh.poses.compute_stable_poses(mesh, n_samples=1)
    mesh.apply_transform(poses[0])
    return mesh, dict(thickness=t, width=w, legs=legs, leg=[float(x) for x in lengths],
                      bend=[float(math.degrees(b)) for b in bends],
                      turn=[float(x) for x in signs])


def blob_kind(rng: np.random.Generator):
    """(mesh, params): `blob` scaled."""
    scale = _u(rng, PARAMS["blob"]["scale"])
    mesh = blob(rng, scale=scale)
    return mesh, dict(scale=scale)


def flat(rng: np.random.Generator, n: int = 24):
    """(mesh, params): a card or coin: a superellipse outline, thin, lying flat."""
    P = PARAMS["flat"]
    a, b, e, t = (_u(rng, P[k]) for k in ("a", "b", "e", "thickness"))
    om = 2 * np.pi * (np.arange(n) + 0.5) / n
    poly = np.column_stack([a * _spow(np.cos(om), e), b * _spow(np.sin(om), e)])
    mesh = prism(poly, t, "xyz")
    return mesh, dict(a=a, b=b, e=e, thickness=t, n=n)


def ring(rng: np.random.Generator, n_major: int = 24, n_minor: int = 10):
    """(mesh, params): a torus lying flat."""
    P = PARAMS["ring"]
    major, minor = _u(rng, P["major"]), _u(rng, P["minor"])
    mesh = torus(major, minor, n_major, n_minor)
    return mesh, dict(major=major, minor=minor, n_major=n_major, n_minor=n_minor)


def mug_volume(radius, wall, height, floor, handle, reach, bar, n: int = 32,
               arc: int = 12) -> float:
    """The volume of `meshes.mug`'s surface from its parameters alone: the n-gon cup (outer
    prism less the inner one above the floor) plus the handle bar's section (2 bar x the
    wall segment's chord) times its centre line (two straight runs and the chords of its
    half circle), which a mitred tube of that section encloses (the bar's vertex sections
    are not widened at the bends: about 1 % less on the arc)."""
    k = n * math.sin(2 * math.pi / n) / 2
    cup = k * (radius ** 2 * height - (radius - wall) ** 2 * (height - floor))
    za, zb = handle
    rr = (zb - za) / 2
    straight = 2 * (reach - rr)
    chords = (arc - 1) * 2 * rr * math.sin(math.pi / (2 * (arc - 1)))
    section = 2 * bar * 2 * radius * math.sin(math.pi / n)
    return cup + section * (straight + chords)


def oracle_volume(obj: ProceduralObject) -> tuple[float, str]:
    """(volume [m^3], how): an independent volume of `obj`'s mesh from its parameters (a
    closed form, module docstring) or, for blobs, `grid_volume`."""
    p = obj.params
    if obj.kind == "superquadric":
        return superquadric_volume(p["a"], p["b"], p["c"], p["e1"], p["e2"]), "closed form"
    if obj.kind == "revolved":
        return lathe_volume(p["profile"], p["n"]), "closed form (polygonal lathe)"
    if obj.kind == "handled":
        return (mug_volume(p["radius"], p["wall"], p["height"], p["floor"], p["handle"],
                           p["reach"], p["bar"]), "closed form (cup + handle bar)")
    if obj.kind == "extrusion":
        return (_shoelace(p["polygon"]) * p["thickness"],
                "closed form (shoelace area x thickness)")
    if obj.kind == "bent_plate":
        return (p["thickness"] * sum(p["leg"]) * p["width"],
                "closed form (thickness x centre line x width)")
    if obj.kind == "flat":
        return (superellipse_area(p["a"], p["b"], p["e"]) * p["thickness"],
                "closed form (superellipse x thickness)")
    if obj.kind == "ring":
        v = 2 * np.pi * np.arange(p["n_minor"] + 1) / p["n_minor"]
        tube = np.column_stack([p["major"] + p["minor"] * np.cos(v),
                                p["minor"] + p["minor"] * np.sin(v)])
        return lathe_volume(tube, p["n_major"]), "closed form (polygonal lathe of the tube)"
    return grid_volume(obj.mesh), "winding-number grid"


MAKERS = {"superquadric": superquadric, "revolved": revolved, "handled": handled,
          "extrusion": extrusion, "bent_plate": bent_plate, "blob": blob_kind, "flat": flat,
          "ring": ring}


def check_kinds(kinds) -> tuple:
    """`kinds` as a tuple, each one of `KINDS`; ValueError naming an unknown one."""
    kinds = tuple(kinds)
    if not kinds:
        raise ValueError("no object kinds given")
    for k in kinds:
        if k not in MAKERS:
            raise ValueError(f"unknown object kind {k!r}; the kinds are {', '.join(KINDS)}")
    return kinds


# ---------------------------------------------------------------- looks, masses, frictions


def _hsv(rng) -> np.ndarray:
    import colorsys

    h, s, v = rng.uniform(0, 1), rng.uniform(0.3, 0.9), rng.uniform(0.3, 0.95)
    return np.array(colorsys.hsv_to_rgb(h, s, v))


def texture_image(rng: np.random.Generator, size: int = TEXTURE_SIZE) -> np.ndarray:
    """(size, size, 3) uint8: stripes, a checker or blotches of two random colours."""
    c0, c1 = _hsv(rng), _hsv(rng)
    pattern = int(rng.integers(0, 3))
    y, x = np.mgrid[0:size, 0:size] / size
    if pattern == 0:
        period, ang = rng.uniform(0.1, 0.3), rng.uniform(0, np.pi)
        m = (np.cos(ang) * x + np.sin(ang) * y) / period % 1.0 < 0.5
    elif pattern == 1:
        k = int(rng.integers(2, 6))
        m = (np.floor(x * k) + np.floor(y * k)) % 2 == 0
    else:
        centres = rng.uniform(0, 1, (6, 2))
        rad = rng.uniform(0.08, 0.2, 6)
        m = np.zeros((size, size), bool)
        for (cx, cy), r in zip(centres, rad):
            m |= (x - cx) ** 2 + (y - cy) ** 2 < r ** 2
    img = np.where(m[..., None], c0, c1)
    return np.clip(np.rint(img * 255), 0, 255).astype(np.uint8)


def draw_object(kind: str, rng: np.random.Generator, name: str) -> ProceduralObject:
    """One object of `kind` (module docstring), everything drawn from `rng`."""
    check_kinds([kind])
    mesh, params = MAKERS[kind](rng)
    density = _u(rng, DENSITY_RANGE)
    mass = float(np.clip(density * float(mesh.volume), *MASS_RANGE))
    friction = _u(rng, FRICTION_RANGE)
    if rng.random() < TEXTURE_SHARE:
        rgba, tex = None, texture_image(rng)
    else:
        rgba, tex = (*map(float, _hsv(rng)), 1.0), None
    params = dict(params, density=density)
    return ProceduralObject(name=name, kind=kind, mesh=mesh, params=params, mass=mass,
                            friction=friction, rgba=rgba, texture=tex)


def object_kind(index: int, seed: int, kinds=KINDS) -> str:
    """The kind of object `index`: the kinds in a seeded order, each block of len(kinds)
    objects a new permutation (so every kind has within one of the same count)."""
    kinds = check_kinds(kinds)
    block, k = divmod(int(index), len(kinds))
    perm = np.random.default_rng([int(seed), 3, block]).permutation(len(kinds))
    return kinds[int(perm[k])]


def make_object(index: int, seed: int, kinds=KINDS) -> ProceduralObject:
    """Object `index` of the dataset of `seed`: its kind (`object_kind`) and its draw from
    numpy's PCG64 seeded by [seed, 1, index] (independent of every other object)."""
    kind = object_kind(index, seed, kinds)
    return draw_object(kind, np.random.default_rng([int(seed), 1, int(index)]),
                       f"o{int(index):05d}_{kind}")


def kind_splits(kinds=KINDS, seed: int = 0) -> dict:
    """{kind: 'train' | 'validation' | 'test'}: the kinds in a permutation seeded by
    [seed, 5], cut by `SPLIT_SHARES` (at least one kind each where there are three)."""
    kinds = sorted(check_kinds(kinds))
    n = len(kinds)
    perm = [kinds[i] for i in np.random.default_rng([int(seed), 5]).permutation(n)]
    if n < 3:
        return {k: "train" for k in perm}
    n_test = max(1, round(SPLIT_SHARES[2] * n))
    n_val = max(1, round(SPLIT_SHARES[1] * n))
    out = {}
    for i, k in enumerate(perm):
        out[k] = "test" if i < n_test else "validation" if i < n_test + n_val else "train"
    return out


# ---------------------------------------------------------------- scene files


def _num(x) -> str:
    return repr(float(x))


def scene_text(objs, *, mesh_dir: str = "meshes", texture_dir: str = "textures",
               placement_seed: int = 0, region=(0.40, 0.30), description: str = "") -> str:
    """The YAML scene file of `objs` (`ProceduralObject`s) dropped in `region` (x, y [m]) at
    `placement_seed`; meshes `mesh_dir/<name>.obj`, textures `texture_dir/<name>.png`."""
    lines = ["# generated by mjxgrasp.scene.procedural (do not edit: build it again)",
             f"description: {json.dumps(description or ', '.join(o.name for o in objs))}",
             "objects:"]
    for o in objs:
        lines += [f"  - name: {o.name}", f"    mesh: {mesh_dir}/{o.name}.obj",
                  f"    mass: {_num(o.mass)}", f"    friction: {_num(o.friction)}"]
        if o.texture is not None:
            lines.append(f"    texture: {texture_dir}/{o.name}.png")
        else:
            lines.append(f"    color: [{', '.join(_num(c) for c in o.rgba[:3])}]")
        lines.append("    pose: drop")
    lines += ["placement:", f"  seed: {int(placement_seed)}",
              f"  region: [{_num(region[0])}, {_num(region[1])}]"]
    return "\n".join(lines) + "\n"
