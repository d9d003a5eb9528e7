"""MuJoCo's warnings and the codes agree: a grasp whose simulation diverged is coded `unstable`,
`evaluate`'s message counts exactly the CSV's unstable / overflow rows, `show` says so.

`--set dt=0.05` (25 times the default step) makes MuJoCo C diverge on some of the cup's
committed `gr` hypotheses. The oracle is MuJoCo itself: each grasp rolled out alone by
`mujoco.rollout` in a fresh `MjData`, whose warning counters then belong to that grasp only.
The batch runs with 2 threads and chunks of 8, so every batch mixes diverging and calm grasps
(`mujoco.rollout` clears the counters per trajectory: a batch's counters tell only of each
thread's last grasp, which is how 29 warnings once came with 0 unstable rows).
"""

import csv

import mujoco
import numpy as np
import pytest
from mujoco import rollout as mj_rollout

from mjxgrasp import cli, config, io
from mjxgrasp.sim import backend_c, protocol
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import take
from tests.helpers import ROOT

GRASPS = ROOT / "results" / "erg" / "hypotheses" / "cup.gr.csv"
N = 40
DT = ["--set", "dt=0.05"]


@pytest.fixture(scope="module")
def diverged():
    """(grasps, bool per grasp: MuJoCo warned of a divergence when it ran alone)."""
    cfg = config.replace(protocol.default_config(), config.parse_sets(["dt=0.05"]))
    sim = build_model("cup", cfg)
    g = take(io.load_grasps_csv(GRASPS), np.arange(N))
    s0, u = backend_c.initial_states(sim, g), backend_c.controls(sim, g)
    bad = np.zeros(N, bool)
    with backend_c.install_warning_log().muted():
        for i in range(N):
            d = mujoco.MjData(sim.mj_model)
            mj_rollout.rollout(sim.mj_model, [d], s0[i:i + 1], u[i:i + 1])
            bad[i] = any(d.warning[w].number > 0 for w in backend_c._UNSTABLE_WARNINGS)
    assert 0 < bad.sum() < N, "the step must make some grasps diverge and not others"
    return g, bad


def _codes(path):
    with open(path, newline="") as f:
        return [r["code"] for r in csv.DictReader(f)]


@pytest.mark.parametrize("early_exit", [False, True])
def test_warned_grasps_are_coded_unstable_and_counted(diverged, tmp_path, capsys, early_exit):
    g, bad = diverged
    h = tmp_path / "H.csv"
    io.save_grasps_csv(h, g)
    out = tmp_path / "R.csv"
    argv = ["evaluate", "--scene", "cup", "--grasps", h, "--backend", "c", "--nthread", "2",
            "--chunk", "8", "--no-progress", "--out", out, *DT]
    flag = "--early-exit" if early_exit else "--no-early-exit"  # (C's default: the early exit)
    assert cli.main([str(a) for a in argv + [flag]]) == 0
    err = capsys.readouterr().err
    codes = np.array(_codes(out))
    unstable = codes == "unstable"
    if early_exit:
        # a grasp stopped at its first contact never reaches the steps where it would diverge
        assert unstable.sum() >= 1 and not (unstable & ~bad).any()
    else:
        np.testing.assert_array_equal(unstable, bad)
    line = next(x for x in err.splitlines() if "coded unstable" in x)
    assert f"{unstable.sum()} grasp(s) coded unstable" in line, line
    assert f"{(codes == 'overflow').sum()} overflow" in line, line
    log = tmp_path / "R.log"
    assert log.is_file() and str(log) in line
    n_msg = len(log.read_text().splitlines())
    assert f"{n_msg} MuJoCo warning message(s)" in line
    assert n_msg == unstable.sum()  # one per diverged grasp
    assert all("unstable" in m for m in log.read_text().splitlines())


def test_show_says_the_simulation_was_unstable(diverged, tmp_path, capsys):
    g, bad = diverged
    h = tmp_path / "H.csv"
    io.save_grasps_csv(h, g)
    base = ["show", "--scene", "cup", "--grasps", str(h), "--size", "64x48", *DT]
    row = int(np.flatnonzero(bad)[0])
    assert cli.main([*base, "--row", str(row), "--out", str(tmp_path / "bad.png")]) == 0
    err = capsys.readouterr().err
    assert f"row {row}: the simulation was unstable" in err and "QACC" in err, err
    assert "after: unstable" in err and "opening" not in err, err
    calm = int(np.flatnonzero(~bad)[0])
    assert cli.main([*base, "--row", str(calm), "--out", str(tmp_path / "ok.png")]) == 0
    err = capsys.readouterr().err
    assert "unstable" not in err and "opening" in err, err
