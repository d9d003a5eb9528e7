"""`mjxgrasp.cluster`: grasps on a local Dask cluster of two worker processes (MuJoCo C).

The oracle is the one-process C run of the same grasps: a cluster run's result file, and the
full-run archive of the pipeline, must be identical to it, after a resume, and after a worker
was killed (SIGKILL) at the start of a chosen chunk.
"""

import os
import signal
import socket
import sys

import cloudpickle
import distributed
import numpy as np
import pytest
from conftest import cli_fails, grasps_of, hand_cases

from mjxgrasp import cli, execute, io, pipeline, synthetic
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import concat

# the plugin below is defined here: send it to the workers by value, not as `test_cluster`
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None,  # no dashboard, any free port
                                  scheduler_kwargs={"dashboard_address": ":0"}) as lc, distributed.Client(lc) as c:
        yield c


@pytest.fixture(scope="module")
def grasp_file(tmp_path_factory):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), mixed_grasps(object_boxes(sim), 86, seed=4)])
    g.valid[13] = False  # never simulated: not_run, in its place
    path = tmp_path_factory.mktemp("cluster") / "H.csv"
    io.save_grasps_csv(path, g)
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class KillOnce(distributed.WorkerPlugin):
    """SIGKILLs the worker that starts executing chunk `chunk` of a stream, the first time only
    (the marker file, created exclusively, records the pid killed)."""

    def __init__(self, marker: str, chunk: int):
        self.marker, self.chunk = marker, chunk

    def transition(self, key, start, finish, **kwargs):
        if finish != "executing" or not str(key).endswith(f"-{self.chunk}"):
            return
        try:
            fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return  # the retry: let it run
        os.write(fd, str(os.getpid()).encode())
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)


def test_evaluate_on_cluster_equals_one_process(client, grasp_file, tmp_path, capsys):
    args = ["evaluate", "--scene", "cup", "--grasps", grasp_file, "--chunk", 16, "--early-exit",
            "--no-progress"]
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    assert cli.main([str(a) for a in [*args, "--backend", "c", "--nthread", 1, "--out", one]]) == 0
    # the first 40 rows on a local cluster started by the command, resumed on `client`'s
    assert cli.main([str(a) for a in [*args, "--workers", 1, "--out", two, "--limit", 40]]) == 0
    capsys.readouterr()
    on = [*args, "--cluster", client.scheduler.address, "--nthread", 1, "--out", two]
    assert cli.main([str(a) for a in on]) == 0
    assert "(56 simulated, c)" in capsys.readouterr().err
    text = two.read_text()
    assert text == one.read_text()
    rows = [line.split(",")[0] for line in text.splitlines()[1:]]
    assert rows == [str(k) for k in range(96)]
    codes = {line.split(",")[18] for line in text.splitlines()[1:]}
    assert {"R_g", "R_fe", "not_run"} <= codes  # the set is not one code
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.csv", "two.csv"]


def test_full_run_archive_survives_interrupt_and_killed_worker(client, tmp_path):
    full = synthetic.scene("cup", seed=0)
    pick = np.arange(0, full.n, 15)  # 8 primitives of the cup's edges: 28 pairs, 224 grasps
    prims = io.make_primitives(**{k: np.asarray(getattr(full, k))[pick] for k in
                                  ("position", "direction", "phase", "color", "xy", "theta")},
                               viewpoint=full.viewpoint)
    kw = dict(cues=pipeline.ALL_CUES, backend="c", primitives=prims, early_exit=True, chunk=24,
              nthread=1)
    ref_ckpt = tmp_path / "one.partial"
    ref = pipeline.erg_scene("cup", checkpoint=ref_ckpt, **kw)
    pipeline.save_full(tmp_path / "one.npz", ref)

    ckpt = tmp_path / "cup.s0.partial"
    calls = []

    def stop_after_two(n, total):
        calls.append(n)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pipeline.erg_scene("cup", cluster=client, checkpoint=ckpt, progress=stop_after_two, **kw)
    marker = tmp_path / "killed"
    client.register_plugin(KillOnce(str(marker), 1), name="kill-once")
    try:
        run = pipeline.erg_scene("cup", cluster=client, checkpoint=ckpt, **kw)
    finally:
        client.unregister_worker_plugin("kill-once")
    assert run.resumed == sum(calls) > 0 and run.executed == ref.executed  # 2 chunks kept
    pid = int(marker.read_text())  # the worker that started the resumed run's chunk 1 ...
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # ... is gone
    pipeline.save_full(tmp_path / "two.npz", run)
    a, b = np.load(tmp_path / "one.npz"), np.load(tmp_path / "two.npz")
    assert a.files == b.files
    for k in a.files:
        assert np.array_equal(a[k], b[k]), k
    assert len(set(a["code"].tolist())) > 1
    # the checkpoint holds every distinct grasp once, in order: the one-process run's bytes
    assert ckpt.read_bytes() == ref_ckpt.read_bytes()


@pytest.mark.parametrize("extra,fragment", [
    (["--cluster", "tcp://127.0.0.1:{port}", "--cluster-timeout", "1"], "--cluster"),
    (["--workers", "0"], "--workers"),
    (["--cluster", "tcp://127.0.0.1:{port}", "--workers", "2"], "--workers"),
    (["--cluster", "tcp://127.0.0.1:{port}", "--backend", "mjx"], "--backend c"),
    (["--cluster", "tcp://127.0.0.1:{port}", "--distributed"], "--distributed"),
    (["--workers", "1", "--cluster-timeout", "0"], "--cluster-timeout"),
])
def test_bad_cluster_flags(capsys, grasp_file, tmp_path, extra, fragment):
    port = _free_port()  # nothing listens there
    extra = [e.format(port=port) for e in extra]
    out = tmp_path / "R.csv"
    cli_fails(capsys, ["evaluate", "--scene", "cup", "--grasps", grasp_file, "--out", out,
                       *extra], fragment)
    assert list(tmp_path.iterdir()) == []


def test_run_full_unreachable_cluster_fails_before_vision(capsys, tmp_path):
    out = tmp_path / "run"
    err = cli_fails(capsys, ["run", "--scene", "cup", "--full", "--out-dir", out, "--cluster",
                             f"tcp://127.0.0.1:{_free_port()}", "--cluster-timeout", "1"],
                    "--cluster", "1 s")
    assert "rendering" not in err and not out.exists()
