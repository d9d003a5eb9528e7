"""`mjxgrasp evaluate --distributed`: two local processes joined by jax.distributed (CPU) share
the grasps and one merged result comes out, identical to a one-process run."""

import os
import subprocess
import sys

from tests.helpers import free_port, grasps_of, hand_cases

from mjxgrasp import cli, io
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import concat


def test_two_processes_equal_one(tmp_path):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), mixed_grasps(object_boxes(sim), 7, seed=2)])
    h = tmp_path / "H.csv"
    io.save_grasps_csv(h, g)
    args = ["evaluate", "--scene", "cup", "--grasps", str(h), "--backend", "c", "--nthread", "1",
            "--chunk", "4", "--no-progress"]
    assert cli.main([*args, "--out", str(tmp_path / "one.csv")]) == 0
    port = free_port()
    procs = []
    for k in range(2):
        env = {**os.environ, "JAX_COORDINATOR_ADDRESS": f"127.0.0.1:{port}",
               "JAX_NUM_PROCESSES": "2", "JAX_PROCESS_ID": str(k), "JAX_PLATFORMS": "cpu"}
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "mjxgrasp.cli", *args, "--distributed",
             "--out", str(tmp_path / "two.csv")], env=env, stderr=subprocess.PIPE, text=True))
    errs = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    assert "process 0/2" in errs[0] and "process 1/2" in errs[1] and "merged 2 parts" in errs[0]
    assert (tmp_path / "two.csv").read_text() == (tmp_path / "one.csv").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["H.csv", "one.csv", "two.csv"]


def _start(tmp_path, port, n, rank, timeout="2"):
    env = {**os.environ, "JAX_COORDINATOR_ADDRESS": f"127.0.0.1:{port}",
           "JAX_NUM_PROCESSES": str(n), "JAX_PROCESS_ID": str(rank), "JAX_PLATFORMS": "cpu"}
    return subprocess.Popen(
        [sys.executable, "-m", "mjxgrasp.cli", "evaluate", "--scene", "cup", "--grasps",
         str(tmp_path / "H.csv"), "--backend", "c", "--no-progress", "--distributed",
         "--join-timeout", timeout, "--out", str(tmp_path / "R.csv")],
        env=env, stderr=subprocess.PIPE, text=True)


def _one_line(p):
    err = p.communicate(timeout=120)[1]
    assert p.returncode == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_a_process_that_never_comes_is_named(tmp_path):
    """Two processes, only process 0 started: exit 2 after --join-timeout with one line naming
    process 1 (not JAX's abort after 5 minutes); three, process 1 missing: processes 0 and 2
    both name it. Nothing is written."""
    sim = build_model("cup")
    io.save_grasps_csv(tmp_path / "H.csv", grasps_of(hand_cases(sim)[:2]))
    ports = [free_port() for _ in range(3)]  # all four started at once: one wait in all
    procs = [_start(tmp_path, ports[0], 2, 0), _start(tmp_path, ports[1], 3, 0),
             _start(tmp_path, ports[1], 3, 2), _start(tmp_path, ports[2], 2, 1, timeout="1")]
    err, *errs, alone = [_one_line(p) for p in procs]
    assert "--distributed" in err and "process 1 of 0..1 did not join" in err
    assert "--join-timeout" in err and "1 of 2 joined" in err
    assert all("process 1 of 0..2 did not join" in e and "2 of 3 joined" in e for e in errs), errs
    assert "process 1 of 2: process 0" in alone and "did not answer" in alone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["H.csv"]
