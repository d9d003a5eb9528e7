"""`mjxgrasp.cluster`: grasps on a local Dask cluster of two worker processes (MuJoCo C).

The oracle is the one-process C run of the same grasps: a cluster run's result file, and the
full-run archive of the pipeline, must be identical to it, after a resume, and after a worker
was killed (SIGKILL) at the start of a chosen chunk.
"""

import os
import signal
import sys

import cloudpickle
import distributed
import numpy as np
import pytest
from tests.helpers import cli_fails, free_port, grasps_of, hand_cases

from mjxgrasp import cli, cluster, execute, io
from mjxgrasp.cluster import ClusterRunner
from mjxgrasp.pipelines import erg as pipeline
from mjxgrasp.erg.cues import CUES
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.sim.protocol import default_config
from mjxgrasp.types import concat
from mjxgrasp.vision import synthetic

# the plugin below is defined here: send it to the workers by value, not as `test_cluster`
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def client():
    no_dashboard = dict(dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"})
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  **no_dashboard) as lc, distributed.Client(lc) as c:
        yield c


@pytest.fixture(scope="module")
def grasp_file(tmp_path_factory):
    sim = build_model("cup")
    g = concat([grasps_of(hand_cases(sim)), mixed_grasps(object_boxes(sim), 86, seed=4)])
    g.valid[13] = False  # never simulated: not_run, in its place
    path = tmp_path_factory.mktemp("cluster") / "H.csv"
    io.save_grasps_csv(path, g)
    return path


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
    assert cli.main([str(a) for a in [*args, "--backend", "c", "--out", one]]) == 0  # all cores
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


@pytest.fixture(scope="module")
def prims():
    full = synthetic.scene("cup", seed=0)
    pick = np.arange(0, full.n, 15)  # 8 primitives of the cup's edges: 28 pairs, 224 grasps
    return io.make_primitives(**{k: np.asarray(getattr(full, k))[pick] for k in
                                 ("position", "direction", "phase", "color", "xy", "theta")},
                              viewpoint=full.viewpoint)


def test_run_full_on_cluster_writes_the_same_archive(client, prims, tmp_path, monkeypatch):
    import mjxgrasp.vision.extract as extract

    monkeypatch.setattr(extract, "scene_primitives", lambda *a, **k: (prims, {}))  # no vision
    run = ["run", "--scene", "cup", "--full", "--out-dir"]
    assert cli.main([*run, str(tmp_path / "one"), "--backend", "c"]) == 0
    assert cli.main([*run, str(tmp_path / "two"), "--cluster", client.scheduler.address]) == 0
    a, b = np.load(tmp_path / "one" / "cup.s0.npz"), np.load(tmp_path / "two" / "cup.s0.npz")
    assert a.files == b.files and a["code"].shape == (224,)
    for k in a.files:  # (NaN: an opening not measured, the early exit stopped the grasp)
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    for name in ("table1.csv", "table2.csv", "outcomes.csv"):
        assert (tmp_path / "one" / name).read_text() == (tmp_path / "two" / name).read_text()
    assert not list((tmp_path / "two").glob("*.partial"))


def test_full_run_archive_survives_interrupt_and_killed_worker(client, prims, tmp_path):
    kw = dict(cues=CUES, backend="c", primitives=prims, early_exit=True, chunk=24,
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
    assert pid not in client.run(os.getpid).values()  # ... is gone (its nanny started another)
    pipeline.save_full(tmp_path / "two.npz", run)
    a, b = np.load(tmp_path / "one.npz"), np.load(tmp_path / "two.npz")
    assert a.files == b.files
    for k in a.files:  # (NaN: an opening not measured, the early exit stopped the grasp)
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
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
    port = free_port()  # nothing listens there
    extra = [e.format(port=port) for e in extra]
    out = tmp_path / "R.csv"
    cli_fails(capsys, ["evaluate", "--scene", "cup", "--grasps", grasp_file, "--out", out,
                       *extra], fragment)
    assert list(tmp_path.iterdir()) == []


def test_without_distributed_the_flags_say_what_to_install(capsys, grasp_file, tmp_path,
                                                           monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    cli_fails(capsys, ["evaluate", "--scene", "cup", "--grasps", grasp_file, "--out",
                       tmp_path / "R.csv", "--workers", "2"], "--workers", "mjxgrasp[cluster]")
    assert list(tmp_path.iterdir()) == []


def test_run_full_unreachable_cluster_fails_before_vision(capsys, tmp_path):
    out = tmp_path / "run"
    err = cli_fails(capsys, ["run", "--scene", "cup", "--full", "--out-dir", out, "--cluster",
                             f"tcp://127.0.0.1:{free_port()}", "--cluster-timeout", "1"],
                    "--cluster", "1 s")
    assert "rendering" not in err and not out.exists()


def test_worker_with_another_model_is_refused(client):
    runner = ClusterRunner(client, "cup", chunk=8, nthread=1)
    runner.fingerprint = "a model built by another MuJoCo"
    g = mixed_grasps(object_boxes(runner.sim), 12, seed=1)
    with pytest.raises(RuntimeError, match="another model"):
        execute.evaluate(runner, g)


def test_worker_cache_builds_once_per_spec():
    cfg = default_config()
    a = cluster.worker_runner(cluster.WorkerSpec("cup", 0, cfg, nthread=1))
    assert cluster.worker_runner(cluster.WorkerSpec("cup", 0, cfg, nthread=1)) is a
    b = cluster.worker_runner(cluster.WorkerSpec("cup", 1, cfg, nthread=1))  # another seed
    assert b is not a and b[1] != a[1]
    assert a[1] == cluster.model_fingerprint(build_model("cup", cfg).mj_model)
    for k in range(cluster.CACHE_SIZE):  # the oldest is dropped
        cluster.worker_runner(cluster.WorkerSpec("cup", 0, cfg, chunk=1 + k, nthread=1))
    assert cluster.worker_runner(cluster.WorkerSpec("cup", 0, cfg, nthread=1)) is not a
    assert len(cluster._RUNNERS) == cluster.CACHE_SIZE
