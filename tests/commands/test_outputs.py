"""Every output flag of every command is checked before any work (`commands._common.output_file`,
`output_dir`): an unwritable folder, a directory given as a file, a file given as a folder.

Each case exits with status 2 and one line naming the flag, writes nothing, and runs no stage:
the stages that do the work (rendering, model building, hypothesis generation, training) are
replaced by a function that fails the test if it is called. The unwritable folder is /sys,
where no one may create a file, root included (`os.access` says root may: a file is tried).
And the messages of checked values name the flag and print plain numbers.
"""

import os
import tempfile

import numpy as np
import pytest
from tests.helpers import cli_fails, grasps_of, hand_cases

from mjxgrasp import io
from mjxgrasp.sim.model import build_model

UNWRITABLE = "/sys"


def _sys_is_unwritable() -> bool:
    try:
        fd, p = tempfile.mkstemp(dir=UNWRITABLE)
    except OSError:
        return True
    os.close(fd)
    os.remove(p)
    return False


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("out")
    io.save_grasps_csv(d / "H.csv", grasps_of(hand_cases(build_model("cup"))))
    (d / "R.csv").write_text("row\n")
    (d / "afile").write_text("x")
    return d


@pytest.fixture
def no_work(monkeypatch):
    def work(*a, **k):
        raise AssertionError("work started before the output check")

    from mjxgrasp.pipelines import reflex
    from mjxgrasp.erg import cues
    from mjxgrasp.ivc import train
    from mjxgrasp.pipelines import ivc as pipeline
    from mjxgrasp.sim import model
    from mjxgrasp.scene import catalogue as scenes
    from mjxgrasp.vision import extract, synthetic

    for mod, name in ((model, "build_model"), (extract, "scene_primitives"),
                      (extract, "extract_3d"), (pipeline, "ivc_scene"), (pipeline, "ivc_frame"),
                      (cues, "generate"),
                      (synthetic, "scene"), (reflex, "run"), (train, "training_set"),
                      (scenes, "layout")):
        monkeypatch.setattr(mod, name, work)


def _commands(d, out):
    """(argv, flag) for every output flag, the output set to `out(name)`."""
    h = d / "H.csv"
    return [
        (["hypotheses", "--synthetic", "cup", "--out", out("H.csv")], "--out"),
        (["evaluate", "--scene", "cup", "--grasps", h, "--out", out("R.csv")], "--out"),
        (["show", "--scene", "cup", "--grasps", h, "--row", "0", "--out", out("g.png")], "--out"),
        (["primitives", "--scene", "cup", "--out", out("P.npz")], "--out"),
        (["primitives", "--scene", "cup", "--out", d / "P.npz", "--plot", out("f.png")],
         "--plot"),
        (["export", "--scene", "cup", "--grasps", h, "--out", out("G.npz")], "--out"),
        (["scenes", "cup", "--xml", out("c.xml")], "--xml"),
        (["reflex", "--scene", "cup", "--log", out("s.csv")], "--log"),
        (["reflex", "--scene", "cup", "--record", out("e.npz")], "--record"),
        (["reflex", "--scene", "cup", "--images", out("frames")], "--images"),
        (["ivc-train", "--out", out("M.npz")], "--out"),
        (["ivc-train", "--out", d / "M.npz", "--dataset", out("D.npz")], "--dataset"),
        (["ivc-train", "--labels", "outcomes", "--out", d / "M.npz", "--outcomes-file",
          out("O.npz")],
         "--outcomes-file"),
        (["run", "--out-dir", out("run")], "--out-dir"),
        (["ivc", "--scene", "canister", "--out", out("ivc")], "--out"),
        (["report", str(d), "--out", out("report.html")], "--out"),
    ]


def test_unwritable_folder_before_any_work(files, capsys, no_work):
    assert _sys_is_unwritable(), "the test needs a folder where no file can be created"
    before = sorted(os.listdir(files))
    for argv, flag in _commands(files, lambda name: f"{UNWRITABLE}/{name}"):
        err = cli_fails(capsys, argv, flag, UNWRITABLE, "cannot write")
        assert "Errno" not in err and ".tmp" not in err, err
    assert sorted(os.listdir(files)) == before


def test_folder_given_as_a_file_and_file_as_a_folder(files, capsys, no_work):
    before = sorted(os.listdir(files))
    for argv, flag in _commands(files, lambda name: files if "." in name else files / "afile"):
        cli_fails(capsys, argv, flag)
    for argv, flag in _commands(files, lambda name: files / "afile" / name):
        cli_fails(capsys, argv, flag, "afile")
    assert sorted(os.listdir(files)) == before


def test_messages_name_the_flag_and_print_plain_numbers(tmp_path, capsys, no_work):
    """A fixation outside the user's left image: named as --fixation, numbers as typed (not
    `np.float64(5000.0)`), before any stage (a --scene's own image size: test_ivc_cli)."""
    import cv2

    from mjxgrasp.rig import StereoRig

    w, h = 320, 240
    k = np.array([[300.0, 0, (w - 1) / 2], [0, 300.0, (h - 1) / 2], [0, 0, 1]])
    StereoRig(k, np.zeros(5), k, np.zeros(5), np.eye(3), [-0.1, 0, 0], (w, h)).to_yaml(
        tmp_path / "c.yaml")
    for side in "LR":
        cv2.imwrite(str(tmp_path / f"{side}.png"), np.full((h, w, 3), 128, np.uint8))
    own = ["ivc", "--left", tmp_path / "L.png", "--right", tmp_path / "R.png", "--calib",
           tmp_path / "c.yaml", "--out", tmp_path / "ivc"]
    err = cli_fails(capsys, [*own, "--fixation", "5000", "5000"], "--fixation", "5000 5000",
                    "320x240")
    assert "np." not in err and "float64" not in err, err
    assert not (tmp_path / "ivc").exists()
