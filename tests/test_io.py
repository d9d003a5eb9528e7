"""Interchange formats (.npz primitives, grasp CSV) and the rpy helpers (scipy as oracle)."""

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.helpers import random_primitives

from mjxgrasp import io
from mjxgrasp.frames import frame_to_rpy, make_grasps
from mjxgrasp.io import make_primitives

FIELDS = ("position", "direction", "phase", "color", "xy", "theta", "neighbors", "object_id", "viewpoint")


def _replace(p, **kw):
    d = {f: getattr(p, f) for f in FIELDS}
    d.update(kw)
    return make_primitives(**d)


def _random_grasps(rng, m):
    rot = Rotation.random(m, random_state=int(rng.integers(1 << 31))).as_matrix()
    n, a = rot[:, :, 2], rot[:, :, 1]
    return make_grasps(pair_i=rng.integers(0, 50, m), pair_j=rng.integers(0, 50, m),
                       ega=rng.integers(1, 6, m), position=rng.normal(size=(m, 3)),
                       rpy=frame_to_rpy(n, a), delta=rng.uniform(0, 0.1, m), approach=n,
                       normal=a, valid=rng.random(m) < 0.7)


def _with(g, **changes):
    """`g` with some fields replaced (no re-validation)."""
    import dataclasses

    return dataclasses.replace(g, **changes)


def _imported(modules: str) -> set:
    code = (f"import sys; import {modules}; "
            "print(' '.join(m for m in ('cv2', 'mujoco', 'mjxgrasp.io') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return set(out.stdout.split())


def test_layering_geometry_and_physics_need_no_file_formats_nor_opencv():
    """The geometry imports neither the file formats, OpenCV nor MuJoCo; the simulator and the
    execution stage import no OpenCV (the GPU machine has none) and no file formats."""
    geometry = ("mjxgrasp.erg.relations, mjxgrasp.erg.egas, mjxgrasp.erg.grouping, "
                "mjxgrasp.erg.cues, mjxgrasp.frames, mjxgrasp.config, mjxgrasp.results")
    assert _imported(geometry) == set()
    physics = ("mjxgrasp.execute, mjxgrasp.sim.backend_c, mjxgrasp.sim.backend_mjx, "
               "mjxgrasp.sim.rollout, mjxgrasp.sim.fixtures, mjxgrasp.sim.contacts, "
               "mjxgrasp.sim.state")
    assert _imported(physics) == {"mujoco"}
    assert _imported("mjxgrasp.io") == {"mjxgrasp.io"}  # numpy only


# ---------------------------------------------------------------- primitives

def test_primitives_roundtrip(tmp_path):
    p = random_primitives(np.random.default_rng(1), 9, k=3)
    path = tmp_path / "p.npz"
    io.save_primitives(path, p)
    q = io.load_primitives(path)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(p, f), getattr(q, f), err_msg=f)


def test_optional_keys_default(tmp_path):
    p = random_primitives(np.random.default_rng(2), 5)
    path = tmp_path / "p.npz"
    np.savez(path, **{f: getattr(p, f) for f in io.PRIMITIVE_REQUIRED})
    q = io.load_primitives(path)
    assert q.neighbors.shape == (5, 0) and (q.object_id == -1).all() and (q.viewpoint == 0).all()


@pytest.mark.parametrize("change, match", [
    (lambda p: {"position": _rows_set(p.position, [3, 17], np.nan)},
     r"primitives contain NaN at rows \[3, 17\] \(field position\)"),
    (lambda p: {"theta": _rows_set(p.theta, [4], np.inf)}, r"primitives contain inf at rows \[4\]"),
    (lambda p: {"color": _rows_set(p.color, [2], np.nan)}, r"NaN at rows \[2\] \(field color\)"),
    (lambda p: {"direction": _rows_set(p.direction, [1, 5], 0.5)}, r"direction is not unit length at rows \[1, 5\]"),
    (lambda p: {"xy": p.xy[:, :1]}, r"xy must have shape \(20, 2\), got \(20, 1\)"),
    (lambda p: {"color": p.color[:, :2]}, r"color must have shape \(20, 3, 3\)"),
    (lambda p: {"viewpoint": np.zeros(2)}, r"viewpoint must have shape \(3,\)"),
    (lambda p: {"color": _rows_set(p.color, [7], 1.5)}, r"color outside \[0, 1\] at rows \[7\]"),
    (lambda p: {"neighbors": _rows_set(np.full((20, 2), -1), [6], 20)}, r"neighbors out of range \[-1, 20\) at rows \[6\]"),
    (lambda p: {"neighbors": np.zeros(20, dtype=int)}, r"neighbors must have shape \(N, K\)"),
])
def test_validate_primitives_names_the_problem(change, match):
    p = random_primitives(np.random.default_rng(3), 20)
    with pytest.raises(ValueError, match=match):
        io.validate_primitives(_replace(p, **change(p)))


def _rows_set(arr, rows, value):
    arr = np.array(arr, dtype=np.float64 if np.asarray(arr).dtype.kind == "f" else None)
    arr[rows] = value
    return arr


def test_too_few_primitives(tmp_path):
    p = random_primitives(np.random.default_rng(4), 1)
    with pytest.raises(ValueError, match="need at least 2 primitives, got N = 1"):
        io.validate_primitives(p)
    with pytest.raises(ValueError, match="at least 2"):
        io.save_primitives(tmp_path / "x.npz", p)


def test_malformed_npz(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"this is not a zip file")
    with pytest.raises(ValueError, match="malformed .npz"):
        io.load_primitives(bad)
    p = random_primitives(np.random.default_rng(5), 4)
    part = tmp_path / "part.npz"
    np.savez(part, position=p.position, direction=p.direction)
    with pytest.raises(ValueError, match=r"missing keys \['phase', 'color', 'xy', 'theta'\]"):
        io.load_primitives(part)
    nan = tmp_path / "nan.npz"
    np.savez(nan, **{f: getattr(p, f) for f in FIELDS} | {"phase": np.array([0, np.nan, 0, 0])})
    with pytest.raises(ValueError, match=r"NaN at rows \[1\]"):
        io.load_primitives(nan)
    flt = tmp_path / "flt.npz"
    np.savez(flt, **{f: getattr(p, f) for f in FIELDS} | {"neighbors": np.full((4, 2), 1.5)})
    with pytest.raises(ValueError, match="neighbors must be integer, got dtype float64"):
        io.load_primitives(flt)
    with pytest.raises(FileNotFoundError):
        io.load_primitives(tmp_path / "missing.npz")


# ---------------------------------------------------------------- grasps

def test_grasp_csv_roundtrip(tmp_path):
    g = _random_grasps(np.random.default_rng(6), 40)
    path = tmp_path / "g.csv"
    io.save_grasps_csv(path, g)
    header = path.read_text().splitlines()[0]
    assert header == "pair_i,pair_j,ega,x,y,z,roll,pitch,yaw,delta,nx,ny,nz,ax,ay,az,valid"
    h = io.load_grasps_csv(path)
    for f in ("pair_i", "pair_j", "ega", "valid"):
        np.testing.assert_array_equal(getattr(g, f), getattr(h, f))
    for f in ("position", "rpy", "delta", "approach", "normal"):
        np.testing.assert_allclose(getattr(g, f), getattr(h, f), rtol=1e-8, atol=1e-9)


def test_empty_grasp_csv_roundtrip(tmp_path):
    g = _random_grasps(np.random.default_rng(7), 0)
    path = tmp_path / "g.csv"
    io.save_grasps_csv(path, g)
    assert io.load_grasps_csv(path).m == 0


def _csv_with(tmp_path, g, edit):
    path = tmp_path / "g.csv"
    io.save_grasps_csv(path, g)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


def _set_cell(lines, row, col, value):
    cols = lines[0].split(",")
    cells = lines[row + 1].split(",")
    cells[cols.index(col)] = value
    return lines[: row + 1] + [",".join(cells)] + lines[row + 2:]


@pytest.mark.parametrize("edit, match", [
    (lambda ls: [ls[0].replace(",nz", "")] + [",".join(l.split(",")[:12] + l.split(",")[13:]) for l in ls[1:]],
     r"missing columns \['nz'\]"),
    (lambda ls: _set_cell(ls, 2, "x", "abc"), "malformed grasp CSV"),
    (lambda ls: _set_cell(ls, 3, "y", "nan"), r"grasps contain NaN at rows \[3\] \(field position\)"),
    (lambda ls: _set_cell(ls, 1, "ega", "7"), r"ega outside 1..5 at rows \[1\]"),
    (lambda ls: _set_cell(ls, 4, "delta", "-0.01"), r"negative delta at rows \[4\]"),
    (lambda ls: _set_cell(ls, 0, "nx", "2.0"), r"approach n is not unit length at rows \[0\]"),
    (lambda ls: _set_cell(ls, 2, "valid", "3"), "valid not 0/1"),
    (lambda ls: _set_cell(ls, 2, "pair_i", "1.5"), "column pair_i is not integer"),
    (lambda ls: ls[:2] + [ls[2] + ",5"], r"malformed grasp CSV .*row 1 has 18 values"),
    (lambda ls: ls[:3] + [ls[3][: len(ls[3]) // 2]], r"malformed grasp CSV .*row 2 has \d+ values"),
    (lambda ls: [], "empty file"),
])
def test_malformed_grasp_csv(tmp_path, edit, match):
    g = _random_grasps(np.random.default_rng(8), 6)
    with pytest.raises(ValueError, match=match):
        io.load_grasps_csv(_csv_with(tmp_path, g, edit))


def test_validate_grasps_frame_errors():
    g = _random_grasps(np.random.default_rng(9), 6)
    a = g.normal.copy()
    a[2] = g.approach[2]  # a = n: not orthogonal
    with pytest.raises(ValueError, match=r"not orthogonal at rows \[2\]"):
        io.validate_grasps(_with(g, normal=a))
    rpy = g.rpy.copy()
    rpy[5, 2] += 0.1
    with pytest.raises(ValueError, match=r"rpy inconsistent .* at rows \[5\]"):
        io.validate_grasps(_with(g, rpy=rpy))
    # the (n x a, a, n) matrix of types.py would be a reflection: the rpy of the proper
    # rotation (a x n, a, n) is what validates
    with pytest.raises(ValueError, match="rpy inconsistent"):
        io.validate_grasps(_with(g, rpy=frame_to_rpy(g.approach, -g.normal)))


# ---------------------------------------------------------------- the scene grasps were made for

def test_grasp_csv_scene_line(tmp_path):
    """The scene line sits after the header: io, numpy's loadtxt and genfromtxt all read the
    same numbers as from a file without it; the csv module sees the header first."""
    import csv

    g = _random_grasps(np.random.default_rng(10), 12)
    old, new = tmp_path / "old.csv", tmp_path / "new.csv"
    io.save_grasps_csv(old, g)
    io.save_grasps_csv(new, g, scene="cup_knife", seed=3)
    lines = new.read_text().splitlines()
    assert lines[1] == "# scene=cup_knife seed=3" and lines[0] == old.read_text().splitlines()[0]
    assert io.read_scene(new) == ("cup_knife", 3) and io.read_scene(old) is None
    a, b = io.load_grasps_csv(old), io.load_grasps_csv(new)
    for f in ("position", "rpy", "delta", "approach", "normal", "ega", "valid"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    np.testing.assert_array_equal(np.loadtxt(new, delimiter=",", skiprows=1),
                                  np.loadtxt(old, delimiter=",", skiprows=1))
    rec = np.genfromtxt(new, delimiter=",", names=True)
    assert rec.dtype.names == tuple(io.GRASP_COLUMNS)
    np.testing.assert_allclose(rec["x"], g.position[:, 0], rtol=1e-8, atol=1e-9)
    with open(new, newline="") as f:
        assert csv.reader(f).__next__() == list(io.GRASP_COLUMNS)
    # a scene given as a file keeps its path; a comment before the header is read as well
    io.save_grasps_csv(new, g, scene="scenes/my table.yaml", seed=0)
    assert io.read_scene(new) == ("scenes/my table.yaml", 0)
    body = old.read_text()
    (tmp_path / "first.csv").write_text("# scene=plate seed=1\n" + body)
    assert io.read_scene(tmp_path / "first.csv") == ("plate", 1)
    assert io.load_grasps_csv(tmp_path / "first.csv").m == g.m
    # a comment further down the data is not a scene line of the file
    rows = body.splitlines()
    (tmp_path / "late.csv").write_text("\n".join([rows[0], rows[1], "# scene=plate seed=1",
                                                  *rows[2:]]) + "\n")
    assert io.read_scene(tmp_path / "late.csv") is None


def test_primitives_scene_record(tmp_path):
    p = random_primitives(np.random.default_rng(11), 5)
    io.save_primitives(tmp_path / "a.npz", p, scene="cup", seed=2)
    io.save_primitives(tmp_path / "b.npz", p)
    assert io.read_scene(tmp_path / "a.npz") == ("cup", 2)
    assert io.read_scene(tmp_path / "b.npz") is None
    np.testing.assert_array_equal(io.load_primitives(tmp_path / "a.npz").position, p.position)


def test_check_scene():
    made = io.GraspScene("cup", 0)
    io.check_scene("H.csv", made, "cup", 0)
    io.check_scene("H.csv", made, "scenes/cup.yaml", 0)  # a scene file: by its stem
    io.check_scene("H.csv", None, "plate", 4)  # records nothing: nothing to check
    io.check_scene("H.csv", made, "plate", 0, any_scene=True)
    with pytest.raises(ValueError, match=r"^--scene: H.csv was made for scene 'cup' seed 0, "
                                         r"not for scene 'plate' seed 0 .*--any-scene"):
        io.check_scene("H.csv", made, "plate", 0)
    with pytest.raises(ValueError, match=r"^--seed: .*seed 0, not for scene 'cup' seed 1"):
        io.check_scene("H.csv", made, "cup", 1)
    assert io.scene_key("a/b/plate.yml") == "plate" and io.scene_key("cup_knife") == "cup_knife"


def test_hypotheses_carry_the_scene(tmp_path):
    """`hypotheses` stamps its CSV with the scene of the primitives, ranked (with the score
    column added) or not; primitives without a scene give a CSV without the line."""
    from mjxgrasp import cli

    p = random_primitives(np.random.default_rng(12), 8)
    io.save_primitives(tmp_path / "P.npz", p, scene="plate", seed=5)
    io.save_primitives(tmp_path / "Q.npz", p)
    for extra in ([], ["--rank", "learned", "--top", "5"]):
        out = tmp_path / "H.csv"
        assert cli.main(["hypotheses", "--primitives", str(tmp_path / "P.npz"), "--cues",
                         "none", "--out", str(out), *extra]) == 0
        assert io.read_scene(out) == ("plate", 5)
        lines = out.read_text().splitlines()
        assert lines[1] == "# scene=plate seed=5"
        g = io.load_grasps_csv(out)
        assert g.m == (5 if extra else 8 * 28) == len(lines) - 2
        if extra:
            assert lines[0].endswith(",score") and all(ln.count(",") == 17 for ln in lines[2:])
    assert cli.main(["hypotheses", "--primitives", str(tmp_path / "Q.npz"), "--cues", "none",
                     "--out", str(tmp_path / "H2.csv")]) == 0
    assert io.read_scene(tmp_path / "H2.csv") is None


def test_primitives_command_records_the_scene(tmp_path, monkeypatch):
    """`primitives --scene` writes scene and seed into P.npz (the extraction is replaced by
    a fixed primitive set: what is tested is the record, not the vision)."""
    from types import SimpleNamespace

    from mjxgrasp import cli
    from mjxgrasp.vision import extract

    p = random_primitives(np.random.default_rng(13), 6)
    ex = {"frame": SimpleNamespace(left=None, right=None), "left2d": SimpleNamespace(xy=[0] * 6),
          "right2d": SimpleNamespace(xy=[0] * 6), "matches": SimpleNamespace(rejected=0)}
    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (p, ex))
    assert cli.main(["primitives", "--scene", "cup", "--seed", "4", "--out",
                     str(tmp_path / "P.npz")]) == 0
    assert io.read_scene(tmp_path / "P.npz") == ("cup", 4)
