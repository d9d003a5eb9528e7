"""Bad input through the command line, as a new user would give it: every case exits with
status 2 and one line naming the argument or file and the problem, with no traceback, and
leaves no output file behind (or the complete previous one untouched)."""

import os

import numpy as np
import pytest
from tests.helpers import cli_fails, grasps_of, hand_cases

from mjxgrasp import cli, io
from mjxgrasp.sim.model import build_model


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    g = grasps_of(hand_cases(build_model("cup")))
    io.save_grasps_csv(d / "H.csv", g)
    prims = _prims()
    io.save_primitives(d / "P.npz", prims)
    return d, g


def _prims():
    from tests.helpers import random_primitives

    return random_primitives(np.random.default_rng(0), 12)




def _evaluate(d, *extra):
    return ["evaluate", "--scene", "cup", "--no-progress", "--backend", "c", *extra]


# ---------------------------------------------------------------- files that are not what they say

def test_npy_saved_as_npz(files, capsys):
    d, _ = files
    np.save(d / "arr.npy", np.zeros((4, 3)))
    os.replace(d / "arr.npy", d / "arr.npz")
    cli_fails(capsys, ["hypotheses", "--primitives", d / "arr.npz", "--count-only"],
           "arr.npz", "single .npy array")


def test_garbage_npz_never_suggests_unsafe_loading(files, capsys):
    d, _ = files
    (d / "junk.npz").write_bytes(os.urandom(200))
    err = cli_fails(capsys, ["hypotheses", "--primitives", d / "junk.npz", "--count-only"],
                 "junk.npz", "not a zip archive")
    assert "allow_pickle" not in err and "pickle" not in err


def test_calibration_that_is_not_yaml(files, capsys):
    d, _ = files
    (d / "c.yaml").write_text("this: [is, {not opencv\n")
    (d / "L.png").write_bytes(b"")
    cli_fails(capsys, ["primitives", "--left", d / "L.png", "--right", d / "L.png",
                    "--calib", d / "c.yaml", "--out", d / "P2.npz"], "cannot parse calibration")
    assert not (d / "P2.npz").exists()


def test_binary_grasp_csv(files, capsys):
    d, _ = files
    (d / "bin.csv").write_bytes(bytes(range(256)) * 4)
    cli_fails(capsys, _evaluate(d, "--grasps", d / "bin.csv", "--out", d / "R_bin.csv"),
           "bin.csv", "not a text file")
    assert not (d / "R_bin.csv").exists()


def test_torn_grasp_row(files, capsys):
    d, _ = files
    lines = (d / "H.csv").read_text().split("\n")
    (d / "torn.csv").write_text("\n".join(lines[:3] + [lines[3][:20]]) + "\n")
    err = cli_fails(capsys, _evaluate(d, "--grasps", d / "torn.csv", "--out", d / "R_torn.csv"),
                 "torn.csv", "row 2 has")
    assert "usecols" not in err
    assert not (d / "R_torn.csv").exists()


def test_nan_row_names_the_file(files, capsys):
    d, _ = files
    lines = (d / "H.csv").read_text().split("\n")
    cells = lines[2].split(",")
    cells[3] = "nan"
    (d / "nan.csv").write_text("\n".join(lines[:2] + [",".join(cells)] + lines[3:]))
    cli_fails(capsys, _evaluate(d, "--grasps", d / "nan.csv", "--out", d / "R_nan.csv"),
           "nan.csv", "NaN at rows [1]")


def test_directories_given_as_files(files, capsys):
    d, _ = files
    cli_fails(capsys, _evaluate(d, "--grasps", d, "--out", d / "R_dir.csv"), "--grasps", "directory")
    cli_fails(capsys, _evaluate(d, "--grasps", d / "H.csv", "--out", d), "--out", "directory")
    cli_fails(capsys, ["hypotheses", "--primitives", d / "P.npz", "--out", d], "--out", "directory")


# ---------------------------------------------------------------- arguments out of range

@pytest.mark.parametrize("n", [-3, 0])
def test_nthread_must_be_positive(files, capsys, n):
    d, _ = files
    out = d / f"R_n{n}.csv"
    cli_fails(capsys, _evaluate(d, "--grasps", d / "H.csv", "--out", out, "--nthread", n),
           "--nthread must be >= 1")
    assert not out.exists() and not os.path.exists(f"{out}.partial")


def test_output_folder_missing_is_named(files, capsys):
    d, _ = files
    err = cli_fails(capsys, _evaluate(d, "--grasps", d / "H.csv", "--out", "/nodir/R.csv"),
                 "/nodir/R.csv", "folder '/nodir' does not exist")
    assert ".partial" not in err and ".tmp" not in err


@pytest.mark.parametrize("size,fragment", [("10000x10000", "16..4096"), ("0x0", "16..4096"),
                                           ("big", "must be WxH")])
def test_show_size(files, capsys, size, fragment):
    d, _ = files
    cli_fails(capsys, ["show", "--scene", "cup", "--grasps", d / "H.csv", "--row", 0,
                    "--out", d / "s.png", "--size", size], "--size", fragment)
    assert not (d / "s.png").exists()


def test_show_output_without_image_type(files, capsys):
    d, _ = files
    cli_fails(capsys, ["show", "--scene", "cup", "--grasps", d / "H.csv", "--row", 0,
                    "--out", d / "noext"], "file type must be one of")
    assert not (d / "noext").exists()


@pytest.mark.parametrize("extra,fragment", [
    (["--width", 20, "--height", 20], "--width must be >= 64"),
    (["--min-depth", 3, "--max-depth", 1], "min_depth < max_depth"),
    (["--min-depth", 0], "--min-depth must be > 0"),
])
def test_primitives_render_arguments(files, capsys, extra, fragment):
    d, _ = files
    cli_fails(capsys, ["primitives", "--scene", "cup", "--out", d / "P3.npz", *extra], fragment)
    assert not (d / "P3.npz").exists()


def test_primitives_bad_plot_path_before_any_work(files, capsys):
    d, _ = files
    cli_fails(capsys, ["primitives", "--scene", "cup", "--out", d / "P4.npz",
                    "--plot", "/nodir/fig.png"], "--plot", "does not exist")
    assert not (d / "P4.npz").exists()


@pytest.mark.parametrize("cues,fragment", [("", "comma-separated"), ("gr,,pl", "comma-separated"),
                                           ("gr+xx", "unknown cues")])
def test_run_cues(files, capsys, cues, fragment):
    d, _ = files
    cli_fails(capsys, ["run", "--scene", "cup", "--cues", cues, "--out-dir", d / "run_c"], fragment)
    assert not (d / "run_c").exists()


def test_hypotheses_empty_cues(files, capsys):
    d, _ = files
    cli_fails(capsys, ["hypotheses", "--primitives", d / "P.npz", "--cues", "", "--out",
                    d / "Hc.csv"], "empty cues")


def test_run_out_dir_is_a_file(files, capsys):
    d, _ = files
    cli_fails(capsys, ["run", "--scene", "cup", "--out-dir", d / "H.csv"], "existing file")


def test_unknown_set_name(files, capsys):
    d, _ = files
    cli_fails(capsys, _evaluate(d, "--grasps", d / "H.csv", "--out", d / "R_set.csv",
                             "--set", "dtt=1"), "unknown setting", "dtt")
    cli_fails(capsys, _evaluate(d, "--grasps", d / "H.csv", "--out", d / "R_set.csv",
                             "--set", "dt"), "NAME=VALUE")


# ---------------------------------------------------------------- nothing half-written

def test_interrupted_hypotheses_leave_the_previous_file(files, capsys, monkeypatch):
    d, _ = files
    out = d / "Hint.csv"
    assert cli.main(["hypotheses", "--primitives", str(d / "P.npz"), "--cues", "none",
                     "--out", str(out)]) == 0
    before = out.read_bytes()

    def torn(f, table, **kw):  # write half, then Ctrl-C
        f.write("1,2,3")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savetxt", torn)
    rc = cli.main(["hypotheses", "--primitives", str(d / "P.npz"), "--cues", "none",
                   "--out", str(out)])
    assert rc == 130 and "nothing was written" in capsys.readouterr().err
    assert out.read_bytes() == before
    assert [p.name for p in d.iterdir() if p.name.startswith(".Hint")] == []


def test_interrupted_run_keeps_previous_outputs(files, capsys, monkeypatch):
    from mjxgrasp.pipelines import erg as pipeline

    d, _ = files
    out = d / "run_prev"
    out.mkdir()
    (out / "primitives.npz").write_bytes(b"previous")
    (out / "table1.csv").write_text("previous\n")

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "erg_scene", interrupted)
    import mjxgrasp.vision.extract as extract

    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (_prims(), {}))
    rc = cli.main(["run", "--scene", "cup", "--backend", "c", "--out-dir", str(out)])
    assert rc == 130 and "nothing was written" in capsys.readouterr().err
    assert (out / "primitives.npz").read_bytes() == b"previous"
    assert (out / "table1.csv").read_text() == "previous\n"


def test_interrupted_evaluate_says_where_the_rows_are(files, capsys, monkeypatch):
    from mjxgrasp import execute

    d, g = files
    out = d / "R_int.csv"
    real = execute.run_chunks

    def one_chunk_then_stop(runner, grasps, state=None):
        it = real(runner, grasps, state)
        yield next(it)
        raise KeyboardInterrupt

    monkeypatch.setattr(execute, "run_chunks", one_chunk_then_stop)
    rc = cli.main(_evaluate(d, "--grasps", str(d / "H.csv"), "--out", str(out), "--chunk", "4"))
    err = capsys.readouterr().err
    assert rc == 130 and f"{out}.partial" in err and "resume" in err
    rows = open(f"{out}.partial").read().strip().split("\n")
    assert len(rows) == 1 + 4 and not out.exists()
    monkeypatch.undo()
    assert cli.main(_evaluate(d, "--grasps", str(d / "H.csv"), "--out", str(out))) == 0
    assert len(open(out).read().strip().split("\n")) == 1 + g.m


def test_grasps_of_another_scene_are_flagged(files, capsys):
    from mjxgrasp.frames import make_grasps

    d, _ = files
    far = make_grasps([[1.5, 1.5, 0.3], [1.6, 1.5, 0.3]], [[0, 0, -1.0]] * 2, [[0, 1.0, 0]] * 2,
                      1, 0.04)
    io.save_grasps_csv(d / "far.csv", far)
    assert cli.main(_evaluate(d, "--grasps", str(d / "far.csv"), "--out",
                              str(d / "R_far.csv"))) == 0
    err = capsys.readouterr().err
    assert "2 of 2 grasps" in err and "another scene" in err


# ---------------------------------------------------------------- bad input vs the package's bugs

def test_dataset_without_grasps(files, capsys, tmp_path):
    """An empty grasp dataset is one line naming the file and what is missing (it was numpy's
    "cannot reshape array of size 0"), and nothing is written."""
    empty = tmp_path / "G0.npz"
    np.savez(empty, **{"grasps/transforms": np.zeros((0, 4, 4))})
    out = tmp_path / "E0.npz"
    cli_fails(capsys, ["evaluate", "--scene", "cup", "--grasps", empty, "--grasp-frame",
                       "acronym", "--out", out, "--backend", "c", "--no-progress"],
              "G0.npz", "no grasps")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["G0.npz"]


def test_a_bug_is_not_reported_as_bad_input(files, capsys, monkeypatch):
    """Only `InputError` is "bad input" (exit 2, one line): a ValueError from the package's own
    code (here a reader made to fail) shows its traceback and exits 1."""
    d, _ = files

    def broken(path):
        raise ValueError("cannot reshape array of size 0 into shape (0,newaxis)")

    monkeypatch.setattr(io, "load_grasps_csv", broken)
    rc = cli.main(_evaluate(d, "--grasps", str(d / "H.csv"), "--out", str(d / "R_bug.csv")))
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "Traceback" in err and "in broken" in err and "internal error" in err
    assert "error: cannot reshape" not in err
    assert not (d / "R_bug.csv").exists()


def test_user_input_errors_keep_their_kind():
    from mjxgrasp.errors import InputError, MissingInput, user_input

    with pytest.raises(InputError, match="^f.yaml: objects.0.: bad$"):
        with user_input("f.yaml: "):
            raise ValueError("objects[0]: bad")
    with pytest.raises(MissingInput) as e:
        with user_input():
            raise FileNotFoundError("mesh.obj: no such file")
    assert isinstance(e.value, FileNotFoundError) and isinstance(e.value, ValueError)
    with pytest.raises(KeyError):  # not about input: passes through unchanged
        with user_input():
            raise KeyError("x")


def test_run_writes_each_scene_in_its_own_folder_with_meta(tmp_path, capsys, monkeypatch):
    """`run` without --out-dir: out/run/<scene>/ (seed > 0: <scene>.s<seed>), so a second
    scene leaves the first one's tables alone; every output has its .meta.json naming the
    run (scene, seed, backend) and the commit."""
    import json

    import mjxgrasp.vision.extract as extract

    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (_prims(), {}))
    monkeypatch.chdir(tmp_path)
    for scene, seed in (("cup", 0), ("plate", 0), ("cup", 2)):
        assert cli.main(["run", "--scene", scene, "--seed", str(seed), "--cues", "none",
                         "--backend", "c"]) == 0, capsys.readouterr().err
    capsys.readouterr()
    base = tmp_path / "out" / "run"
    assert sorted(p.name for p in base.iterdir()) == ["cup", "cup.s2", "plate"]
    names = ["outcomes", "primitives", "table1", "table2"]
    for label, scene, seed in (("cup", "cup", 0), ("plate", "plate", 0), ("cup.s2", "cup", 2)):
        d = base / label
        assert sorted(p.name for p in d.iterdir()) == sorted(
            [f"{n}.csv" for n in names if n != "primitives"] + ["primitives.npz"]
            + [f"{n}.meta.json" for n in names])
        for n in names:
            meta = json.loads((d / f"{n}.meta.json").read_text())
            run = meta["runs"][-1]
            assert run["config"]["scene"] == scene and run["config"]["seed"] == seed
            assert run["config"]["backend"] == "c" and run["git"]["commit"]
        rows = (d / "table1.csv").read_text().splitlines()
        assert rows[1].startswith(f"{scene},{seed},none,")  # its own scene's table


def test_an_interrupt_ends_the_process_at_once(monkeypatch):
    """After Ctrl-C (`main` returns 130) the console script leaves without the interpreter's
    teardown (which crashed with SIGSEGV ~1 in 10 with JAX, MuJoCo or EGL threads alive): the
    worker processes it started are terminated, then `os._exit(130)`; any other status goes
    through `sys.exit` as usual."""
    import multiprocessing
    import time

    child = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(60,))
    child.start()
    exits = []

    def fake_exit(code):
        exits.append(code)
        raise SystemExit(code)

    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    monkeypatch.setattr(cli, "main", lambda: 130)
    with pytest.raises(SystemExit):
        cli.entry()
    child.join(10)
    assert exits == [130] and not child.is_alive()
    monkeypatch.setattr(cli, "main", lambda: 2)
    with pytest.raises(SystemExit) as e:
        cli.entry()
    assert e.value.code == 2 and exits == [130]
