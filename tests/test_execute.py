"""The execution stage (`mjxgrasp.execute`): backend choice, chunking over invalid rows,
de-duplication, and the resumable checkpoint, against direct C-engine runs."""

import numpy as np
import pytest
from conftest import grasps_of, hand_cases

from mjxgrasp import execute
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import concat, take


@pytest.fixture(scope="module")
def setup():
    sim = build_model("cup")
    g = grasps_of(hand_cases(sim))
    runner = execute.make_runner(sim, "c", nthread=2, chunk=3)
    return sim, g, runner, execute.evaluate(execute.make_runner(sim, "c", nthread=1), g)


def test_auto_backend_is_c_on_a_cpu_and_bad_values_are_refused(setup):
    sim, *_ = setup
    assert execute.resolve_backend("auto") == "c"  # the tests run without an accelerator
    assert execute.backend_name(execute.make_runner(sim)) == "c"
    with pytest.raises(ValueError, match="unknown backend"):
        execute.make_runner(sim, "gpu")
    with pytest.raises(ValueError, match="nthread must be >= 1"):
        execute.make_runner(sim, "c", nthread=0)
    with pytest.raises(ValueError, match="chunk must be >= 1"):
        execute.make_runner(sim, "c", chunk=0)


def test_chunks_cover_every_row_and_skip_invalid_ones(setup):
    sim, g, runner, ref = setup
    valid = np.ones(g.m, bool)
    valid[[0, 1, 5, 9]] = False
    g2 = take(g, np.arange(g.m))
    g2.valid[:] = valid
    spans = [(a, b) for a, b, _ in execute.run_chunks(runner, g2)]
    assert spans[0][0] == 0 and spans[-1][1] == g.m
    assert all(b0 == a1 for (_, b0), (a1, _) in zip(spans, spans[1:]))
    out = execute.evaluate(runner, g2)
    np.testing.assert_array_equal(out.code[valid], ref.code[valid])
    assert (out.code[~valid] == -1).all() and not out.executed[~valid].any()


def test_duplicates_run_once_and_every_set_gets_its_outcomes(setup):
    sim, g, runner, ref = setup
    sets = {"a": g, "b": take(g, [3, 1, 3, 0])}
    seen = []
    res = execute.execute_unique(runner, sets, lambda n, total: seen.append((n, total)))
    assert sum(n for n, _ in seen) == g.m and {t for _, t in seen} == {g.m}
    np.testing.assert_array_equal(res["a"].code, ref.code)
    np.testing.assert_array_equal(res["b"].code, ref.code[[3, 1, 3, 0]])


def test_checkpoint_resumes_after_an_interruption(setup, tmp_path):
    sim, g, runner, ref = setup
    ck = tmp_path / "run.partial"
    calls = []

    def stop_after_first(n, total):
        calls.append(n)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute.execute_unique(runner, {"all": g}, stop_after_first, checkpoint=ck)
    assert calls == [3]  # one chunk of 3 finished (and written) before the interruption
    with open(ck, "ab") as f:
        f.write(b"\x93NUMPY torn")  # a record torn half-way through its write
    resumed, from_ck = [], []
    res = execute.execute_unique(runner, {"all": g}, lambda n, t: resumed.append(n),
                                 checkpoint=ck, on_resume=from_ck.append)
    assert resumed[0] == 3 and sum(resumed) == g.m and from_ck == [3]
    for f in ("code", "lifted", "steps"):
        np.testing.assert_array_equal(getattr(res["all"], f), getattr(ref, f))
    other = concat([take(g, [1]), take(g, [0])])
    with pytest.raises(ValueError, match="written for other grasps"):
        execute.execute_unique(runner, {"x": other}, checkpoint=ck)
