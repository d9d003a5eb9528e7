"""`mjxgrasp export` / `mjxgrasp.report.grasp_dataset`: grasps + outcomes -> an ACRONYM /
GraspGen-style .npz.

Hand-made cup grasps (tests/helpers.py) plus one with valid == 0 are executed in C for the first 8
rows only (`evaluate --limit 8`), so the file holds results, rows without one and a not-run
row. Round trip: the loaded poses equal `frames.pose_matrix`, the labels equal R.csv.
"""

import csv

import numpy as np
import pytest
from tests.helpers import grasps_of, hand_cases

from mjxgrasp import cli, io
from mjxgrasp.frames import pose_matrix, rpy_to_matrix
from mjxgrasp.report import grasp_dataset as export
from mjxgrasp.sim import gripper as G
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import CODE_NAMES, concat

LIMIT = 8
TOL = 1e-8  # the grasp CSV's 9 digits; export re-orthonormalises the frames within that


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), grasps_of(hand_cases(sim)[:1])])
    g.valid[1] = False  # the "inverted EGA2": not run
    d = tmp_path_factory.mktemp("export")
    h, r = d / "H.csv", d / "R.csv"
    io.save_grasps_csv(h, g)
    assert cli.main(["evaluate", "--scene", "cup", "--grasps", str(h), "--out", str(r),
                     "--backend", "c", "--limit", str(LIMIT), "--no-progress"]) == 0
    g = io.load_grasps_csv(h)  # what the command exports (the CSV keeps 9 digits)
    out = d / "G.npz"
    assert cli.main(["export", "--grasps", str(h), "--results", str(r), "--scene", "cup",
                     "--out", str(out)]) == 0
    return sim, d, g, h, r, out


def test_round_trip(files, capsys):
    sim, d, g, h, r, out = files
    ds = export.load_grasps_npz(out)
    assert ds.m == g.m and ds.scene == "cup" and ds.object_names == ("cup",)
    np.testing.assert_allclose(ds.poses, pose_matrix(g), rtol=0, atol=TOL)
    back = export.to_grasps(ds)
    for f in ("position", "approach", "normal", "delta"):
        np.testing.assert_allclose(getattr(back, f), getattr(g, f), rtol=0, atol=TOL,
                                   err_msg=f)
    for f in ("ega", "pair_i", "pair_j", "valid"):
        np.testing.assert_array_equal(getattr(back, f), getattr(g, f), err_msg=f)
    # rpy is recomputed from the pose: the CSV's 9-digit angles give the same rotation
    np.testing.assert_allclose(rpy_to_matrix(back.rpy), rpy_to_matrix(g.rpy), atol=1e-8)

    with open(r, newline="") as f:
        rows = {int(x["row"]): x for x in csv.DictReader(f)}
    assert sorted(rows) == list(range(LIMIT))
    for i in range(g.m):
        x = rows.get(i)
        if x is None or x["code"] == "not_run":  # beyond --limit, or valid == 0
            assert not ds.executed[i] and ds.code[i] == -1 and np.isnan(ds.score[i])
            assert not ds.held[i] and np.isnan(ds.final_width[i])
            continue
        assert ds.executed[i] and CODE_NAMES[int(ds.code[i])] == x["code"]
        assert ds.held[i] == bool(int(x["held"]))
        if x["lifted"] == "":  # stopped by the early exit: not measured, not shown as measured
            assert x["opening"] == "" and int(x["steps"]) < sim.cfg.n_steps
            assert not ds.measured[i] and not ds.lifted[i] and np.isnan(ds.final_width[i])
            continue
        assert ds.measured[i] and ds.lifted[i] == bool(int(x["lifted"]))
        np.testing.assert_allclose(ds.final_width[i], float(x["opening"]), atol=1e-6)
        assert ds.lifted_object[i] == (0 if x["object"] else -1)
        want = 1.0 if x["held"] == "1" else 0.5 if x["code"] == "R_g" else 0.0
        assert ds.score[i] == want
    assert ds.held[0] and ds.score[0] == 1.0  # the rim pinch
    # evaluate's early exit (C's default for a CSV) stopped some failures before the lift
    assert (ds.executed & ~ds.measured).sum() >= 2 and ds.measured[0]
    assert not ds.executed[1] and ds.valid[1] == 0
    assert (ds.object == 0).all()


def test_frame_convention(files):
    """ACRONYM/GraspGen: z approach, x closing, origin at the gripper base, `depth` behind p."""
    sim, d, g, h, r, out = files
    ds = export.load_grasps_npz(out)
    t = ds.transforms
    rot = t[:, :3, :3]
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(rot, 1, 2) @ rot,
                               np.broadcast_to(np.eye(3), rot.shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rot[:, :, 2], g.approach, rtol=0, atol=TOL)  # z = n
    np.testing.assert_allclose(rot[:, :, 1], g.normal, rtol=0, atol=TOL)  # y = a
    np.testing.assert_allclose(np.sum(rot[:, :, 0] * g.approach, 1), 0, rtol=0, atol=TOL)
    np.testing.assert_allclose(t[:, :3, 3] + ds.depth * g.approach, g.position, rtol=0,
                               atol=TOL)
    # the base origin is the wrist face of the palm in the compiled gripper
    m = sim.mj_model
    palm = m.geom("palm")
    assert ds.depth == pytest.approx(-(palm.pos[2] - palm.size[2]), abs=1e-12)
    assert ds.depth == pytest.approx(0.06) and ds.max_width == G.MAX_OPENING
    with np.load(out) as z:  # the dataset keys of ACRONYM and GraspGen are there, as named
        assert z["grasps/transforms"].shape == (g.m, 4, 4)
        np.testing.assert_array_equal(z["grasps/object_in_gripper"],
                                      z["grasps/qualities/mujoco/object_in_gripper"])
    np.testing.assert_allclose(ds.object_transforms[0, 3], [0, 0, 0, 1])


def test_nearest_object_and_no_results(files, tmp_path):
    boxes = np.array([[[0, 0, 0], [1, 1, 1]], [[2, 0, 0], [3, 1, 1]]], float)
    np.testing.assert_array_equal(
        export.nearest_object(np.array([[0.5, 0.5, 0.5], [2.4, 0, 3], [1.6, 0.5, 0.5]]), boxes),
        [0, 1, 1])
    sim, d, g, h, r, out = files
    bare = tmp_path / "bare.npz"
    assert cli.main(["export", "--grasps", str(h), "--scene", "cup", "--out", str(bare)]) == 0
    ds = export.load_grasps_npz(bare)
    assert not ds.executed.any() and (ds.code == -1).all() and np.isnan(ds.score).all()
    np.testing.assert_allclose(ds.poses, pose_matrix(g), rtol=0, atol=TOL)


def test_bad_input(files, tmp_path, capsys):
    sim, d, g, h, r, out = files

    def export_rc(*args):
        return cli.main(["export", "--scene", "cup", *map(str, args)])

    assert export_rc("--grasps", tmp_path / "none.csv", "--out", tmp_path / "G.npz") == 2
    assert export_rc("--grasps", h, "--out", tmp_path / "G.csv") == 2
    assert export_rc("--grasps", h, "--results", tmp_path / "none.csv",
                     "--out", tmp_path / "G.npz") == 2
    assert cli.main(["export", "--scene", "no_such_scene", "--grasps", str(h),
                     "--out", str(tmp_path / "G.npz")]) == 2
    capsys.readouterr()
    lines = r.read_text().splitlines()
    other = tmp_path / "R_other.csv"  # a result computed for another grasp (x changed)
    cells = lines[1].split(",")
    cells[4] = str(float(cells[4]) + 0.01)
    other.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    assert export_rc("--grasps", h, "--results", other, "--out", tmp_path / "G.npz") == 2
    assert "other grasps" in capsys.readouterr().err
    twice = tmp_path / "R_twice.csv"
    twice.write_text("\n".join([*lines, lines[1]]) + "\n")
    assert export_rc("--grasps", h, "--results", twice, "--out", tmp_path / "G.npz") == 2
    assert "twice" in capsys.readouterr().err
    assert not (tmp_path / "G.npz").exists()

    with pytest.raises(FileNotFoundError):
        export.load_grasps_npz(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="readable"):
        export.load_grasps_npz(h)
    with np.load(out) as z:
        arrays = {k: z[k] for k in z.files}
    for name, change in (("format", lambda a: a.pop("format")),
                         ("missing keys", lambda a: a.pop("grasps/score")),
                         ("rigid", lambda a: a.__setitem__("grasps/transforms",
                                                           a["grasps/transforms"] * 1.01)),
                         ("rows", lambda a: a.__setitem__("grasps/ega", a["grasps/ega"][:-1]))):
        bad = dict(arrays)
        change(bad)
        p = tmp_path / f"bad_{name.replace(' ', '_')}.npz"
        np.savez(p, **bad)
        with pytest.raises(ValueError, match="format" if name == "format" else name):
            export.load_grasps_npz(p)


def test_library_round_trip_exact(files, tmp_path):
    """From grasps in memory (no 9-digit CSV): the poses come back to float64 rounding."""
    sim = files[0]
    g = grasps_of(hand_cases(sim))
    export.export_grasps(tmp_path / "G.npz", g, sim, seed=3)
    ds = export.load_grasps_npz(tmp_path / "G.npz")
    np.testing.assert_allclose(ds.poses, pose_matrix(g), rtol=0, atol=1e-12)
    assert ds.seed == 3 and not ds.executed.any()


def test_scene_and_partial_results(files, tmp_path, capsys):
    """The grasp CSV's scene must be --scene's; partial results are counted on stderr and
    refused with --require-all (exit 2, nothing written)."""
    from tests.helpers import cli_fails

    sim, d, g, h, r, out = files
    stamped = tmp_path / "H.csv"
    io.save_grasps_csv(stamped, g, scene="cup", seed=0)
    dest = tmp_path / "G.npz"
    cli_fails(capsys, ["export", "--scene", "plate", "--grasps", stamped, "--out", dest],
              "--scene", "'cup' seed 0", "'plate' seed 0", "--any-scene")
    cli_fails(capsys, ["export", "--scene", "cup", "--grasps", stamped, "--results", r,
                       "--out", dest, "--require-all"],
              "--require-all", f"{g.m - LIMIT} of {int(g.valid.sum())} valid grasps")
    cli_fails(capsys, ["export", "--scene", "cup", "--grasps", stamped, "--out", dest,
                       "--require-all"], "--require-all", "--results")
    assert not dest.exists()
    assert cli.main(["export", "--scene", "cup", "--grasps", str(stamped), "--results", str(r),
                     "--out", str(dest)]) == 0
    err = capsys.readouterr().err
    assert f"{g.m - LIMIT} of {int(g.valid.sum())} valid grasps" in err and "no result" in err
    assert export.load_grasps_npz(dest).scene == "cup"
    assert cli.main(["export", "--scene", "plate", "--grasps", str(stamped), "--out",
                     str(tmp_path / "P.npz"), "--any-scene"]) == 0


def test_hdf5_export_holds_the_npz_keys(files, tmp_path):
    """`export --out G.h5` (the flow of docs/datasets.md: export, then `evaluate --grasps G.h5`): the
    same keys and values as the `.npz`, read back by the same loader."""
    pytest.importorskip("h5py")
    sim, d, g, h, r, out = files
    h5 = tmp_path / "G.h5"
    assert cli.main(["export", "--grasps", str(h), "--results", str(r), "--scene", "cup",
                     "--out", str(h5)]) == 0
    want, got = export.read_arrays(out), export.read_arrays(h5)
    assert set(got) == set(want)
    for k in want:
        if want[k].dtype.kind == "f":
            np.testing.assert_array_equal(got[k], want[k], err_msg=k)  # nan where nan
        else:
            assert np.array_equal(got[k], want[k]), k
    a, b = export.load_grasps_npz(h5), export.load_grasps_npz(out)
    np.testing.assert_array_equal(a.transforms, b.transforms)
    np.testing.assert_array_equal(a.measured, b.measured)
    assert a.scene == b.scene == "cup" and a.object_names == b.object_names
    assert sorted(p.name for p in tmp_path.iterdir()) == ["G.h5"]  # no temporary left
