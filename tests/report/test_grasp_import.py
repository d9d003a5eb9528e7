"""`mjxgrasp evaluate --grasps G.npz|G.h5`: grasps of other planners in the ACRONYM/GraspGen
layout (`mjxgrasp.report.grasp_dataset.import_grasps`, `write_evaluated`).

Round trip against `export`: the hand-made cup grasps (tests/helpers.py) and one not-run row are
exported without results (G.npz), read back through `evaluate --grasps G.npz` in the C engine,
and the file written must equal, key by key, what `export --results` writes from the grasp
CSV's own evaluation. The same file as HDF5, with a foreign key and an attribute, keeps both.
The ACRONYM frame is checked against poses built independently (scipy rotations, the Franka
TCP offset added along the z column by hand).
"""

import os

import h5py
import numpy as np
import pytest
import trimesh
from tests.helpers import cli_fails, grasps_of, hand_cases
from scipy.spatial.transform import Rotation

from mjxgrasp import cli, io
from mjxgrasp.frames import make_grasps, pose_matrix
from mjxgrasp.report import grasp_dataset as export
from mjxgrasp.sim import gripper as G
from mjxgrasp.sim.model import build_model
from mjxgrasp.sim.state import object_frame
from mjxgrasp.types import EGA1, EGA5, R_FT, R_G, concat

_Q = "grasps/qualities/mujoco/"


def _evaluate(*extra):
    return ["evaluate", "--scene", "cup", "--backend", "c", "--no-progress", *map(str, extra)]


def _write_h5(path, arrays, attrs=None):
    with h5py.File(path, "w") as f:
        for k, v in arrays.items():
            v = np.asarray(v)
            f.create_dataset(k, data=v.astype(object) if v.dtype.kind == "U" else v,
                             dtype=h5py.string_dtype() if v.dtype.kind == "U" else None)
        f.attrs.update(attrs or {})


def _same(a, b):
    """Equal arrays; floats (widths [m]) within 0.1 um: the two paths start from poses that
    differ by ~1e-9 (a CSV's 9 digits vs the re-orthonormalised frames), and result files
    keep every digit of the outcome (`execute.result_cells`)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.dtype.kind == "f":
        return np.allclose(a, b, rtol=0, atol=1e-7, equal_nan=True)
    return np.array_equal(a, b)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), grasps_of(hand_cases(sim)[:1])])
    g.valid[1] = False
    d = tmp_path_factory.mktemp("import")
    h, r = d / "H.csv", d / "R.csv"
    io.save_grasps_csv(h, g, scene="cup", seed=0)
    # like with like: a dataset runs without the early exit (its lifted quality is measured)
    assert cli.main(_evaluate("--grasps", h, "--out", r, "--no-early-exit")) == 0
    assert cli.main(["export", "--grasps", str(h), "--scene", "cup", "--out", str(d / "G.npz")]) == 0
    assert cli.main(["export", "--grasps", str(h), "--results", str(r), "--scene", "cup",
                     "--out", str(d / "GR.npz")]) == 0
    return sim, d, io.load_grasps_csv(h), h


def test_round_trip_through_export(files, capsys):
    sim, d, g, h = files
    imp = export.import_grasps(d / "G.npz")
    assert imp.frame == "mjxgrasp" and imp.ega_from == "grasps/ega"
    assert imp.width_from == "grasps/width" and tuple(imp.made_for) == ("cup", 0)
    # export re-orthonormalises the CSV's 9-digit frames; the import returns those poses
    proper = make_grasps(g.position, g.approach, g.normal, g.ega, g.delta, orthonormalize=True)
    np.testing.assert_allclose(pose_matrix(imp.grasps), pose_matrix(proper), rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose_matrix(imp.grasps), pose_matrix(g), rtol=0, atol=1e-8)
    np.testing.assert_allclose(imp.grasps.delta, g.delta, rtol=0, atol=1e-15)
    for f in ("ega", "pair_i", "pair_j", "valid"):
        np.testing.assert_array_equal(getattr(imp.grasps, f), getattr(g, f), err_msg=f)

    out = d / "E.npz"
    assert cli.main(_evaluate("--grasps", d / "G.npz", "--out", out)) == 0
    err = capsys.readouterr().err
    assert "frame mjxgrasp" in err and f"wrote {out}:" in err
    # the rows file is gone when the dataset is written: never announced as written
    assert not os.path.exists(str(out) + ".rows.csv") and ".rows.csv" not in err, err
    want, got = export.read_arrays(d / "GR.npz"), export.read_arrays(out)
    assert set(got) == set(want)
    differ = [k for k in want if not _same(want[k], got[k])]
    assert differ == [], differ
    ds = export.load_grasps_npz(out)  # and the file is a valid export
    assert ds.held[0] and not ds.executed[1] and ds.executed[2:].all()
    assert (ds.measured == ds.executed).all()  # no early exit: every lift measured


def test_early_exit_on_a_dataset_flags_what_it_did_not_measure(files):
    """`--early-exit` on a dataset: the same codes and held as without it, but the stopped
    grasps are `measured` False with final_width NaN (not their width at the stop), and every
    measured grasp has the lifted and final_width of the run without it."""
    sim, d, g, h = files
    out = d / "E_early.npz"
    assert cli.main(_evaluate("--grasps", d / "G.npz", "--out", out, "--early-exit")) == 0
    early, full = export.load_grasps_npz(out), export.load_grasps_npz(d / "GR.npz")
    np.testing.assert_array_equal(early.code, full.code)
    np.testing.assert_array_equal(early.held, full.held)
    assert full.measured[full.executed].all()
    stopped = early.executed & ~early.measured
    assert stopped.sum() >= 3 and np.isnan(early.final_width[stopped]).all()
    assert not early.lifted[stopped].any() and full.lifted[stopped].any()  # the R_ft across the cup
    m = early.measured
    np.testing.assert_array_equal(early.lifted[m], full.lifted[m])
    np.testing.assert_allclose(early.final_width[m], full.final_width[m], rtol=0, atol=1e-7)


def test_hdf5_keeps_the_input_keys(files):
    sim, d, g, h = files
    arrays = export.read_arrays(d / "G.npz")
    extra = np.arange(g.m) % 2  # a planner's own label, kept as it is
    src = d / "G.h5"
    _write_h5(src, {**arrays, "grasps/qualities/flex/object_in_gripper": extra},
              attrs={"planner": "test"})
    out = d / "E.h5"
    assert cli.main(_evaluate("--grasps", src, "--out", out)) == 0
    got, want = export.read_arrays(out), export.read_arrays(d / "GR.npz")
    np.testing.assert_array_equal(got["grasps/qualities/flex/object_in_gripper"], extra)
    differ = [k for k in want if not _same(want[k], got[k])]
    assert differ == [], differ
    with h5py.File(out) as f:
        assert f.attrs["planner"] == "test"
        assert f[_Q + "reinforcement"].dtype == np.int8


def test_acronym_frame(tmp_path):
    """Franka hand frame: p = origin + 0.1034 m along the z column, x closing, y = a; the
    opening is twice the finger joint of gripper/configuration; EGA5 by default."""
    rot = Rotation.random(6, random_state=3).as_matrix()
    origin = np.random.default_rng(3).uniform(-0.2, 0.2, (6, 3))
    t = np.tile(np.eye(4), (6, 1, 1))
    t[:, :3, :3], t[:, :3, 3] = rot, origin
    src = tmp_path / "A.h5"
    _write_h5(src, {"grasps/transforms": t, "gripper/type": np.str_("panda"),
                    "gripper/configuration": np.array([0.04]),
                    "grasps/qualities/flex/object_in_gripper": np.ones(6, np.int64)})
    imp = export.import_grasps(src)
    assert imp.frame == "acronym" and imp.ega_from == "default"
    np.testing.assert_allclose(imp.grasps.position, origin + 0.1034 * rot[:, :, 2], atol=1e-15)
    np.testing.assert_allclose(imp.grasps.approach, rot[:, :, 2], atol=1e-15)
    np.testing.assert_allclose(imp.grasps.normal, rot[:, :, 1], atol=1e-15)
    np.testing.assert_allclose(pose_matrix(imp.grasps)[:, :3, :3], rot, atol=1e-15)
    np.testing.assert_array_equal(imp.grasps.delta, 0.08)
    assert (imp.grasps.ega == EGA5).all() and imp.made_for is None
    # no width anywhere: fully open; an explicit --ega wins
    np.savez(tmp_path / "B.npz", **{"grasps/transforms": t})
    imp = export.import_grasps(tmp_path / "B.npz", frame="acronym", ega=EGA1)
    assert (imp.grasps.delta == G.MAX_OPENING).all() and (imp.grasps.ega == EGA1).all()


def test_ega_choice_decides_the_wide_grasp(files, tmp_path):
    """The 10 cm grasp around the cup: held as EGA5 (the default for another planner's
    grasp), R_ft as EGA1 (the paper's pinch test: halted on the walls, wider than Delta_min),
    though the cup is lifted either way."""
    sim = files[0]
    case = [c for c in hand_cases(sim) if c[0] == "wide EGA5 around the cup"]
    g = grasps_of(case)
    t = pose_matrix(g) @ export._tz(-export.FRANKA_TCP_DEPTH)
    src = tmp_path / "W.npz"
    np.savez(src, **{"grasps/transforms": t, "grasps/width": g.delta})
    for ega, code, held in ((None, R_G, True), (EGA1, R_FT, False)):
        out = tmp_path / f"W{ega}.npz"
        extra = [] if ega is None else ["--ega", ega]
        assert cli.main(_evaluate("--grasps", src, "--grasp-frame", "acronym", *extra,
                                  "--out", out)) == 0
        z = export.read_arrays(out)
        assert z[_Q + "reinforcement"][0] == code and z["grasps/object_in_gripper"][0] == held
        assert z[_Q + "lifted"][0]


def test_wide_grasps_are_counted_and_flagged(files, tmp_path, capsys):
    sim, d, g, h = files
    arrays = export.read_arrays(d / "G.npz")
    width = arrays["grasps/width"].copy()
    width[[3, 5]] = 0.12
    src = tmp_path / "wide.npz"
    np.savez(src, **{**arrays, "grasps/width": width})
    out = tmp_path / "E.npz"
    assert cli.main(_evaluate("--grasps", src, "--out", out, "--limit", 0)) == 0
    err = capsys.readouterr().err
    assert "2 of 11 grasps" in err and "[3, 5]" in err and "maximum opening" in err
    z = export.read_arrays(out)
    np.testing.assert_array_equal(np.flatnonzero(z[_Q + "width_exceeds_max"]), [3, 5])
    np.testing.assert_array_equal(z["grasps/width"], width)  # not clipped
    assert not z["grasps/executed"].any()  # --limit 0: nothing run, nothing invented


@pytest.mark.parametrize("case,fragments", [
    ("nan", ("grasps/transforms", "NaN", "[2]")),
    ("skew", ("grasps/transforms", "[1, 4]", "rigid")),
    ("mirror", ("grasps/transforms", "[0]", "rigid")),
    ("no_transforms", ("grasps/transforms",)),
    ("negative_width", ("grasps/width", "[6]")),
    ("unknown_frame", ("--grasp-frame", "acronym")),
    ("contradicting_frame", ("--grasp-frame acronym", "mjxgrasp")),
    ("out_type", ("--out", ".npz")),
    ("scene", ("--scene", "cup", "plate", "--any-scene")),
])
def test_bad_datasets_refused(files, tmp_path, capsys, case, fragments):
    sim, d, g, h = files
    arrays = export.read_arrays(d / "G.npz")
    t = arrays["grasps/transforms"].copy()
    args, out = [], tmp_path / "E.npz"
    if case == "nan":
        t[2, 0, 3] = np.nan
    elif case == "skew":
        t[[1, 4], :3, 0] *= 1.01
    elif case == "mirror":
        t[0, :3, 0] *= -1
    elif case == "no_transforms":
        arrays.pop("grasps/transforms")
    elif case == "negative_width":
        arrays["grasps/width"] = arrays["grasps/width"].copy()
        arrays["grasps/width"][6] = -0.01
    elif case == "unknown_frame":
        arrays = {"grasps/transforms": t}
    elif case == "contradicting_frame":
        args = ["--grasp-frame", "acronym"]
    elif case == "out_type":
        out = tmp_path / "E.h5"
    if "grasps/transforms" in arrays:
        arrays["grasps/transforms"] = t
    src = tmp_path / "G.npz"
    np.savez(src, **arrays)
    argv = _evaluate("--grasps", src, "--out", out, *args)
    if case == "scene":
        argv[argv.index("cup")] = "plate"
    cli_fails(capsys, argv, *fragments)
    assert not os.path.exists(out) and not os.path.exists(str(out) + ".rows.csv")
    assert not os.path.exists(str(out) + ".rows.csv.partial")


def test_dataset_flags_need_a_dataset(files, tmp_path, capsys):
    from mjxgrasp.commands import evaluate

    assert evaluate.GRASP_FRAMES == export.FRAMES  # the CLI's choices, kept without the import
    sim, d, g, h = files
    for flag, value in (("--ega", 1), ("--grasp-frame", "acronym")):
        cli_fails(capsys, _evaluate("--grasps", h, "--out", tmp_path / "R.csv", flag, value),
                  flag, "dataset")
    assert not os.path.exists(tmp_path / "R.csv")


def test_hdf5_without_h5py_is_one_clear_line(files, tmp_path, capsys, monkeypatch):
    import sys

    sim, d, g, h = files
    src = tmp_path / "A.h5"
    _write_h5(src, export.read_arrays(d / "G.npz"))
    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py -> ImportError
    cli_fails(capsys, _evaluate("--grasps", src, "--out", tmp_path / "E.h5"), "h5py", ".npz")
    assert not os.path.exists(tmp_path / "E.h5")


def test_per_object_grasps_land_on_the_placed_object(tmp_path, capsys):
    """`--object NAME`: ACRONYM-style grasps in a mesh's own frame. The box mesh (5 x 4 x 3 cm,
    centred at (0.1, 0.2, 0.3) in its file, turned 90 deg by `rotate`) is placed at x 0.05,
    y 0.02, yaw 30 deg; a top-down grasp 1 cm under its top face, closing along the file's y
    (the 4 cm side), must land 2 cm above the table at (0.05, 0.02) closing along
    yaw 30 + 90 + 90 deg (worked out by hand), and, executed, hold the box."""
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    box.apply_translation((0.1, 0.2, 0.3))
    box.export(str(tmp_path / "box.stl"))
    scene = tmp_path / "b.yaml"
    scene.write_text("objects:\n  - {name: box, mesh: box.stl, rotate: [0, 0, 90], "
                     "density: 300, friction: 1.0, pose: [0.05, 0.02, 30]}\n")
    t = np.eye(4)
    t[:3, :3] = np.column_stack([[0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])  # x closing, z down
    t[:3, 3] = (0.1, 0.2, 0.3 + 0.015 - 0.01 + export.FRANKA_TCP_DEPTH)  # base above the TCP
    src = tmp_path / "box_grasps.npz"
    np.savez(src, **{"grasps/transforms": t[None], "grasps/width": np.array([0.07])})
    out = tmp_path / "E.npz"
    args = ["evaluate", "--scene", str(scene), "--backend", "c", "--no-progress", "--grasps",
            str(src), "--grasp-frame", "acronym", "--object", "box", "--out", str(out)]
    frame = object_frame(build_model(str(scene)), "box", str(scene))
    imp = export.import_grasps(src, frame="acronym", world_from=frame)
    np.testing.assert_allclose(imp.grasps.position[0][:2], (0.05, 0.02), atol=1e-9)
    assert abs(imp.grasps.position[0][2] - 0.02) < 2e-3  # the box rests within 2 mm of z = 0
    yaw = np.radians(30 + 90 + 90)  # closing: the file's y, turned by rotate and by the pose
    closing = np.cross(imp.grasps.approach[0], imp.grasps.normal[0])
    assert abs(abs(closing @ (np.cos(yaw), np.sin(yaw), 0)) - 1) < 1e-9
    assert cli.main(args) == 0
    z = export.read_arrays(out)
    assert z["grasps/object_in_gripper"][0] and z[_Q + "reinforcement"][0] == R_G
    np.testing.assert_array_equal(z["grasps/transforms"], t[None])  # kept as given
    capsys.readouterr()
    cli_fails(capsys, args[:-4] + ["--object", "nothing", "--out", str(tmp_path / "F.npz")],
              "--object", "nothing", "box")
    assert not (tmp_path / "F.npz").exists()
