"""`mjxgrasp evaluate --distributed`: two local processes joined by jax.distributed (CPU) share
the grasps and one merged result comes out, identical to a one-process run."""

import os
import socket
import subprocess
import sys

from conftest import grasps_of, hand_cases

from mjxgrasp import cli, io
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import concat


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_equal_one(tmp_path):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), mixed_grasps(object_boxes(sim), 7, seed=2)])
    h = tmp_path / "H.csv"
    io.save_grasps_csv(h, g)
    args = ["evaluate", "--scene", "cup", "--grasps", str(h), "--backend", "c", "--nthread", "1",
            "--chunk", "4", "--no-progress"]
    assert cli.main([*args, "--out", str(tmp_path / "one.csv")]) == 0
    port = _free_port()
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
