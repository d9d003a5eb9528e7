"""benchmarks/full_run.py --engine warp on Warp's CPU device: a few hypotheses of two scenes,
their hypotheses regenerated in worker processes, the pools side by side; the rows compared
with the archived C run, and a second run with the same arguments resumes (runs nothing)."""

import csv
import json
import subprocess
import sys

import pytest

from mjxgrasp.sim import backend_warp
from tests.helpers import ROOT


@pytest.mark.slow
@pytest.mark.skipif(not backend_warp.available(),
                    reason="MuJoCo Warp not installed (the `warp` extra)")
def test_full_run_on_warp_agrees_with_the_archive_and_resumes(tmp_path):
    out = tmp_path / "full_run.csv"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "full_run.py"), "--engine", "warp",
           "--scenes", "plate", "cup", "--sample", "24", "--nworld", "8", "--out", str(out)]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["scene"] for r in rows] == ["plate", "cup", "total"]
    for r in rows:
        assert r["engine"] == "warp" and r["device"] == "cpu"
        # float32 Warp against the float64 C archive: marginal grasps may differ, most agree
        assert float(r["code_agree"]) >= 0.9 and float(r["held_agree"]) >= 0.9, r
    assert int(rows[-1]["grasps"]) == 48 and "side_by_side" in rows[-1]["options"]
    timeline = json.loads(out.with_suffix(".meta.json").read_text())["runs"][-1]["config"][
        "timeline"]
    for scene in ("plate", "cup"):  # each scene's steps in order
        assert (timeline[f"{scene}:prepared"] <= timeline[f"{scene}:started"]
                <= timeline[f"{scene}:done"] <= timeline["executed"])
    # the same arguments again: every scene found done, the same outcomes
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr[-2000:]
    assert second.stdout.count("done in an earlier session") == 2
    with open(out, newline="") as f:
        again = list(csv.DictReader(f))[3:]
    for a, b in zip(rows, again):
        assert (a["code_diff"], a["held_diff"]) == (b["code_diff"], b["held_diff"])
