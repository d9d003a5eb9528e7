"""Progress of the long commands (`mjxgrasp.commands._common.Stages`, `run`'s grasp bar): what
they show, with its totals, on a terminal (forced here by MJXGRASP_PROGRESS=1), and that
nothing of it is left where the output is a log or a pipe."""

import numpy as np
import pytest
from tests.helpers import random_primitives

from mjxgrasp import cli
from mjxgrasp.commands._common import PROGRESS_ENV, Stages


def test_stages_count_and_stay_off_a_pipe(capsys, monkeypatch):
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    with Stages(3) as bar:  # stderr is not a terminal here: nothing shown
        bar.stage("one")
        bar.write("data line")
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == "data line\n"
    monkeypatch.setenv(PROGRESS_ENV, "1")
    with Stages(3) as bar:
        bar.stage("one")
        bar.stage("three", 3)
    err = capsys.readouterr().err
    assert "[1/3] one" in err and "[3/3] three" in err and "[2/3]" not in err
    with Stages(4, unit="attempt") as bar:
        bar.stage("executing", 2)
    assert "attempt 2/4: executing" in capsys.readouterr().err
    monkeypatch.setenv(PROGRESS_ENV, "0")
    with Stages(2) as bar:
        bar.stage("one")
    assert capsys.readouterr().err == ""


def test_run_bar_has_its_total_from_the_start(tmp_path, capsys, monkeypatch):
    """`run`'s grasp bar is made with the number of distinct grasps (it was made empty and
    given its total later), and counts up to it."""
    import tqdm

    import mjxgrasp.vision.extract as extract

    prims = random_primitives(np.random.default_rng(0), 12)
    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (prims, {}))
    made = []
    real = tqdm.tqdm

    class Recording(real):
        def __init__(self, *a, **k):
            made.append(k)
            super().__init__(*a, **k)
            self.counted = []
            made[-1]["bar"] = self

        def update(self, n=1):
            self.counted.append(n)
            return super().update(n)

    monkeypatch.setattr(tqdm, "tqdm", Recording)
    assert cli.main(["run", "--scene", "cup", "--cues", "gr,none", "--backend", "c",
                     "--out-dir", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    grasp_bars = [k for k in made if k.get("unit") == "grasp"]
    assert len(grasp_bars) == 1
    total = grasp_bars[0]["total"]
    rows = (tmp_path / "r" / "table1.csv").read_text().splitlines()
    assert total > 0 and sum(grasp_bars[0]["bar"].counted) == total
    # the ungrouped set holds every hypothesis of the others: its count is the distinct total
    none = [r for r in rows[1:] if r.split(",")[2] == "none"][0]
    header = rows[0].split(",")
    assert total == int(none.split(",")[header.index("executed")])


@pytest.mark.parametrize("progress", ["1", None])
def test_ivc_shows_its_stages_and_still_ends_with_one_error_line(tmp_path, capsys, monkeypatch,
                                                                 progress):
    """A user's pair with no stereo match: on a terminal the stages run are shown, counted
    (7 for a pair: no rendering, no execution), and the bar is cleared, so the error is the
    last line; elsewhere the error is the only line."""
    from .test_ivc_cli import _no_match_pair, _rig

    if progress is None:
        monkeypatch.delenv(PROGRESS_ENV, raising=False)
    else:
        monkeypatch.setenv(PROGRESS_ENV, progress)
    calib = _rig(tmp_path)
    lp, rp = _no_match_pair(tmp_path)
    rc = cli.main(["ivc", "--left", str(lp), "--right", str(rp), "--calib", str(calib),
                   "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    assert last.startswith("mjxgrasp ivc: error: ") and "no contour matches" in last
    if progress is None:
        assert err.count("\n") == 1, err
    else:
        for k, what in ((1, "segmentation"), (2, "contours"), (3, "stereo contour matching")):
            assert f"[{k}/7]" in err and what in err, err
        assert "[4/7]" not in err
