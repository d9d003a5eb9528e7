"""The execution stage (`mjxgrasp.execute`): backend choice, chunking over invalid rows,
de-duplication, and the resumable checkpoint, against direct C-engine runs."""

import dataclasses

import numpy as np
import pytest
from tests.helpers import grasps_of, hand_cases

from mjxgrasp import execute
from mjxgrasp.sim import outcomes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import concat, take


@pytest.fixture(scope="module")
def setup():
    sim = build_model("cup")
    g = grasps_of(hand_cases(sim))
    runner = execute.make_runner(sim, "c", nthread=2, chunk=3)
    return sim, g, runner, execute.evaluate(execute.make_runner(sim, "c", nthread=1), g)


def test_auto_is_the_registrys_engine_for_this_platform_and_bad_values_are_refused(setup):
    import jax

    from mjxgrasp.sim import engines

    sim, *_ = setup
    platform = jax.default_backend()
    auto = [e.name for e in engines.ENGINES.values() if platform in e.auto][0]
    assert execute.resolve_backend("auto") == auto
    # (making a runner compiles nothing: MJX compiles on its first chunk)
    assert execute.backend_name(execute.make_runner(sim, chunk=1)) == auto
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
    with open(ck, "a") as f:
        f.write("3,1,2,3,0.0")  # a row torn half-way through its write
    resumed, from_ck = [], []
    res = execute.execute_unique(runner, {"all": g}, lambda n, t: resumed.append(n),
                                 checkpoint=ck, on_resume=from_ck.append)
    assert resumed[0] == 3 and sum(resumed) == g.m and from_ck == [3]
    recorded = outcomes.as_recorded(ref, sim.cfg.n_steps)  # stopped rows: not measured
    for f in dataclasses.fields(ref):  # the rows read back are the rows run, exactly
        np.testing.assert_array_equal(getattr(res["all"], f.name), getattr(recorded, f.name))
    # the checkpoint is a result file of the one row format, every row once, in order
    lines = open(ck).read().splitlines()
    assert lines[0] == ",".join(execute.row_header()) and len(lines) == g.m + 1
    assert [int(line.split(",")[0]) for line in lines[1:]] == list(range(g.m))
    other = concat([take(g, [1]), take(g, [0])])
    with pytest.raises(ValueError, match="computed for other grasps"):
        execute.execute_unique(runner, {"x": other}, checkpoint=ck)
    ck.write_bytes(b"\x93NUMPY an old checkpoint")
    with pytest.raises(ValueError, match="not a result file"):
        execute.execute_unique(runner, {"all": g}, checkpoint=ck)


def test_result_rows_carry_their_grasps(setup):
    """A grasp rebuilt from its result row (`grasps_of_rows`) replays to the same outcome."""
    import csv
    import io as _io

    sim, g, runner, ref = setup
    lines = execute.result_lines(g, np.arange(g.m), ref, sim.object_names)
    rows = list(csv.DictReader(_io.StringIO("\n".join([",".join(execute.row_header()), *lines]))))
    back = execute.grasps_of_rows(rows)
    for f in ("pair_i", "pair_j", "ega", "valid"):
        np.testing.assert_array_equal(getattr(back, f), getattr(g, f))
    np.testing.assert_allclose(back.position, g.position, atol=1e-8)  # %.9g cells
    again = execute.evaluate(execute.make_runner(sim, "c", nthread=1), back)
    np.testing.assert_array_equal(again.code, ref.code)
    rows_out, parsed = execute.parse_results(lines, sim.object_names)
    np.testing.assert_array_equal(rows_out, np.arange(g.m))
    for f in dataclasses.fields(ref):
        np.testing.assert_array_equal(getattr(parsed, f.name), getattr(ref, f.name))


# -- what the outputs say: lifted measured or not, the physical opening ------------------------


@pytest.fixture(scope="module")
def on_off(setup):
    """The hand-made cup grasps in MuJoCo C, early exit on and off, written as result rows."""
    sim, g, _, _ = setup
    runs = {}
    for ee in (True, False):
        runner = execute.make_runner(sim, "c", nthread=1, early_exit=ee)
        runs[ee] = execute.evaluate(runner, g)
    return sim, g, runs


def _rows(tmp_path, sim, g, early_exit):
    import csv

    path = tmp_path / f"R_{early_exit}.csv"
    runner = execute.make_runner(sim, "c", nthread=1, early_exit=early_exit)
    done, _ = execute.execute_rows(runner, g, np.arange(g.m), str(path))
    with open(path, newline="") as f:
        return done, list(csv.DictReader(f))


def test_early_exit_leaves_lifted_and_opening_unmeasured_not_false(on_off, tmp_path):
    """With the early exit the stopped failures never reach the lift: their rows say "not
    measured" (empty lifted/opening/rise) instead of lifted 0 and the width at the stop. Every
    row that ran through says what the run without the early exit says (the engine resumes
    bit-identically), and the pinch across the whole cup, R_ft either way, is lifted when run
    through: the value the early exit would have hidden."""
    sim, g, runs = on_off
    n = sim.cfg.n_steps
    on, off = runs[True], runs[False]
    np.testing.assert_array_equal(on.code, off.code)
    np.testing.assert_array_equal(on.held, off.held)
    stopped = on.steps < n
    assert (off.steps == n).all() and stopped.sum() >= 5
    done_on, rows_on = _rows(tmp_path, sim, g, True)
    done_off, rows_off = _rows(tmp_path, sim, g, False)
    for k, (a, b) in enumerate(zip(rows_on, rows_off)):
        assert (a["code"], a["held"]) == (b["code"], b["held"])
        if stopped[k]:
            assert (a["lifted"], a["opening"], a["rise"]) == ("", "", ""), a
            assert int(a["steps"]) < n and b["lifted"] in ("0", "1") and b["opening"] != ""
        else:
            for c in ("lifted", "opening", "rise", "object", "steps"):
                assert a[c] == b[c], (k, c)
    np.testing.assert_array_equal(outcomes.measured(done_on), ~stopped)
    assert outcomes.measured(done_off).all()
    across = [k for k, c in enumerate(hand_cases(sim)) if c[0] == "EGA1 across the whole cup"]
    k = across[0]
    assert rows_off[k]["code"] == rows_on[k]["code"] == "R_ft"
    assert rows_off[k]["lifted"] == "1" and rows_on[k]["lifted"] == ""
    # in memory (`evaluate`) the engine's raw values stay: the stopped ones lifted nothing
    assert not on.lifted[stopped].any() and np.isfinite(on.opening).all()


def test_reported_opening_is_physical(on_off):
    """Closing on nothing, the finger joints' sum goes below 0 (MuJoCo's soft joint limits give
    way to the grip force) and fully open past the maximum; the reported opening is clipped to
    the joints' range 0 .. max, and the codes (decided at the dwell) stay the paper's."""
    from mjxgrasp.sim.gripper import MAX_OPENING
    from mjxgrasp.types import R_FH, R_FL

    sim, g, runs = on_off
    off = runs[False]
    assert off.opening.min() >= 0.0 and off.opening.max() <= MAX_OPENING
    cases = hand_cases(sim)
    for k, c in enumerate(cases):
        if c[6] not in (R_FL, R_FH):
            continue
        end = execute.replay(sim, g, k).end  # the state after the last step, from MuJoCo
        raw = float(end.qpos[sim.finger_qadr].sum())
        assert off.code[k] == c[6], c[0]
        if c[6] == R_FL:  # closed on nothing: squeezed past zero, reported as closed
            assert raw < -1e-3 and off.opening[k] == 0.0, (c[0], raw)
        else:  # fully open: past the maximum, reported as the maximum
            assert raw > MAX_OPENING + 1e-3 and off.opening[k] == MAX_OPENING, (c[0], raw)
