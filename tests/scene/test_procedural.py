"""The procedural object generator (`mjxgrasp.scene.procedural`): every kind is a closed,
consistently wound surface whose volume matches an independent oracle (a closed form from the
drawn parameters, trimesh's volume, or a winding-number grid), within its declared sizes,
physically sane, and the same seed gives the same bytes."""

import numpy as np
import pytest

from mjxgrasp.scene import meshes, procedural as P

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def objects():
    return {(k, s): P.draw_object(k, np.random.default_rng([7, 1, s]), f"t{s}_{k}")
            for k in P.KINDS for s in SEEDS}


# the polygon approximation of a curved surface sits inside it: the closed forms of the smooth
# shapes are met within this; the polygonal ones exactly (to float rounding)
TOLERANCE = {"superquadric": 0.03, "flat": 0.03, "handled": 0.01, "blob": 0.02}


@pytest.mark.parametrize("kind", P.KINDS)
def test_each_kind_is_closed_and_its_volume_matches_an_oracle(objects, kind):
    import trimesh

    for s in SEEDS:
        o = objects[(kind, s)]
        m = o.mesh
        assert o.kind == kind
        d = meshes.diagnose(m)
        assert d.closed and d.components == 1, (kind, s, d.problems())
        assert m.is_watertight and m.is_winding_consistent
        meshes.check_mesh(m, kind)  # the package takes it as it is
        # trimesh's volume of the surface read back from its OBJ text
        back = trimesh.load(trimesh.util.wrap_as_stream(P.obj_text(m)), file_type="obj",
                            force="mesh")
        assert back.volume == pytest.approx(o.volume, rel=1e-6)
        assert o.volume > 0
        oracle, how = P.oracle_volume(o)
        assert o.volume == pytest.approx(oracle, rel=TOLERANCE.get(kind, 1e-6)), (kind, s, how)


@pytest.mark.parametrize("kind", P.KINDS)
def test_sizes_masses_frictions_within_their_ranges(objects, kind):
    lo, hi = P.SIZES[kind]
    for s in SEEDS:
        o = objects[(kind, s)]
        ext = np.asarray(o.mesh.extents)
        assert lo <= ext.max() <= hi, (kind, s, ext)
        assert ext.min() >= P.MIN_THICKNESS - 1e-9, (kind, s, ext)
        assert P.MASS_RANGE[0] <= o.mass <= P.MASS_RANGE[1]
        assert P.FRICTION_RANGE[0] <= o.friction <= P.FRICTION_RANGE[1]
        assert (o.rgba is None) != (o.texture is None)
        if o.texture is not None:
            assert o.texture.shape == (P.TEXTURE_SIZE, P.TEXTURE_SIZE, 3)
            assert o.texture.dtype == np.uint8
        for key, (a, b) in P.PARAMS[kind].items():
            v = o.params[key]
            for x in (v if isinstance(v, list) else [] if v is None else [v]):
                assert a <= x <= b, (kind, key, x)


def test_sizes_over_many_draws_stay_declared():
    """Forty draws of each cheap kind: the declared largest extents hold beyond three seeds."""
    for kind in P.KINDS:
        if kind == "blob":
            continue
        lo, hi = P.SIZES[kind]
        for s in range(40):
            o = P.draw_object(kind, np.random.default_rng([11, s]), "x")
            ext = np.asarray(o.mesh.extents)
            assert lo <= ext.max() <= hi and ext.min() >= P.MIN_THICKNESS - 1e-9, (kind, s, ext)


def test_same_seed_same_bytes():
    for i in range(len(P.KINDS)):
        a, b, c = P.make_object(i, 3), P.make_object(i, 3), P.make_object(i, 4)
        assert a.kind == b.kind and a.name == b.name
        assert P.obj_text(a.mesh) == P.obj_text(b.mesh)
        assert P.scene_text([a]) == P.scene_text([b])
        assert (a.texture is None and b.texture is None) or a.texture.tobytes() == b.texture.tobytes()
        assert P.obj_text(a.mesh) != P.obj_text(c.mesh) or a.kind != c.kind


def test_kinds_are_balanced_and_splits_are_by_kind():
    kinds = [P.object_kind(i, 0) for i in range(3 * len(P.KINDS))]
    assert sorted(set(kinds)) == sorted(P.KINDS)
    assert all(kinds.count(k) == 3 for k in P.KINDS)
    splits = P.kind_splits(P.KINDS, 0)
    assert set(splits) == set(P.KINDS)
    assert set(splits.values()) == set(P.SPLITS)  # every split holds at least one kind
    assert splits == P.kind_splits(reversed(P.KINDS), 0)  # by kind, not by order


def test_an_unknown_kind_is_one_clear_error():
    with pytest.raises(ValueError, match="unknown object kind 'teapot'; the kinds are "):
        P.check_kinds(["blob", "teapot"])
    with pytest.raises(ValueError, match="no object kinds"):
        P.check_kinds([])


def test_scene_text_is_a_valid_scene_file(tmp_path):
    """Two objects written as OBJ and a scene file load through `scenefile` (closed, sized,
    masses and frictions as drawn)."""
    from mjxgrasp.scene import scenefile

    # two convex kinds (no decomposition to wait for)
    objs = [P.make_object(i, 0) for i in range(len(P.KINDS))
            if P.object_kind(i, 0) in ("superquadric", "flat")]
    (tmp_path / "meshes").mkdir()
    (tmp_path / "textures").mkdir()
    for o in objs:
        (tmp_path / "meshes" / f"{o.name}.obj").write_text(P.obj_text(o.mesh))
        if o.texture is not None:
            import cv2

            cv2.imwrite(str(tmp_path / "textures" / f"{o.name}.png"), o.texture[..., ::-1])
    path = tmp_path / "s.yaml"
    path.write_text(P.scene_text(objs))
    sf = scenefile.load(path)
    for o, rep in zip(objs, sf.reports):
        assert rep.name == o.name
        assert rep.mass == pytest.approx(o.mass)
        assert rep.volume == pytest.approx(o.volume, rel=1e-6)  # OBJ text: 9 digits
