"""MJX against MuJoCo's C engine on the same grasps: same protocol, same outcome function.

The grasp set is the fixed mixed set of `mjxgrasp.sim.fixtures.mixed_grasps` on the cup (rim pinches,
inverted and wide grasps, side grasps, grasps inside the object's box, each EGA in empty air),
plus the hand-built cases of tests/helpers.py. The C engine is the oracle.

Margins. MJX runs in float32 and some of these grasps are marginal (an object that tilts in the
fingers), so the agreement is asserted as fractions with room for a few grasps that rounding
decides: with and without FMA (`XLA_FLAGS=--xla_cpu_max_isa=SSE4_2`) all 58 codes agreed and,
where both engines held, 17 of 19 final openings were within 0.8 mm (the other two 1.1-1.6 and
2.9-3.3 mm) and every lift within 4.3 mm.
(What every registered engine must do on its own is the contract test, tests/sim/test_engines.py.)
"""

import numpy as np
import pytest
from tests.helpers import MJX_CHUNK, grasps_of, hand_cases


from mjxgrasp.execute import evaluate, make_runner
from mjxgrasp.sim import backend_c
from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import CODE_NAMES, R_FC, R_FE, R_FH, R_FL, R_G, concat, take

N_MIXED = 48


@pytest.fixture(scope="module")
def results():
    sim = build_model("cup")
    mixed = mixed_grasps(object_boxes(sim), N_MIXED, seed=0)
    g = concat([mixed, grasps_of(hand_cases(sim))])
    out_c = evaluate(make_runner(sim, "c", nthread=2, early_exit=False), g)  # every step
    out_m = evaluate(make_runner(sim, "mjx", chunk=MJX_CHUNK), g)
    return sim, g, out_c, out_m


def test_codes_agree(results):
    sim, g, out_c, out_m = results
    same = out_c.code == out_m.code
    bad = [(i, int(g.ega[i]), CODE_NAMES[int(out_c.code[i])], CODE_NAMES[int(out_m.code[i])])
           for i in np.nonzero(~same)[0]]
    assert (~same).sum() <= 3, bad  # 0 of 58 differ here, with and without FMA
    # the set is mixed: several codes occur, so agreement is not trivially "all R_fl"
    assert {R_G, R_FE, R_FL, R_FH, R_FC} <= set(out_c.code.tolist())


def test_physical_success_and_opening_agree(results):
    _, _, out_c, out_m = results
    same = out_c.code == out_m.code
    assert (out_c.held == out_m.held)[same].mean() >= 0.9
    assert (out_c.lifted == out_m.lifted)[same].mean() >= 0.9
    assert out_c.held.sum() >= 4
    # where both hold the object, the final openings and lifts mostly match (an object that
    # tilts in the fingers may settle differently: chaotic, not a protocol difference)
    both = out_c.held & out_m.held
    assert both.sum() >= 4
    d_open = np.abs(out_m.opening - out_c.opening)[both]
    assert np.median(d_open) < 1e-3 and (d_open < 2e-3).mean() >= 0.8  # 0.36 mm; 18 of 19
    assert (np.abs(out_m.rise - out_c.rise)[both] < 5e-3).mean() >= 0.8


def test_c_early_exit_changes_no_code(results):
    """The first-contact exit alone (`CRunner(early_exit=True)`; the engine's default adds
    `stop_decided` and `sweep`, tests/sim/test_c_fast.py): stopping the grasps decided by an early
    contact changes no code; the stopped ones ran up to their first contact only (the step
    where MuJoCo's own `rollout` of the whole protocol first shows a touch above f_contact) and
    lift nothing; every other grasp, resumed after the settle phase from its state and warm
    start, is bit-identical to the full run."""
    import mujoco
    from mujoco import rollout as mj_rollout

    sim, g, out_c, _ = results
    fast = evaluate(backend_c.CRunner(sim, nthread=2, early_exit=True), g)
    np.testing.assert_array_equal(fast.code, out_c.code)
    stopped = fast.steps < sim.cfg.n_steps
    assert stopped.sum() >= 5 and (fast.code[stopped] == R_FE).all()
    assert not fast.lifted[stopped].any()
    # the oracle: the first touching step in the raw sensordata of an uninterrupted rollout
    ok = np.asarray(g.valid, bool)
    gv = take(g, np.flatnonzero(ok))
    _, sens = mj_rollout.rollout(sim.mj_model, [mujoco.MjData(sim.mj_model)],
                                 backend_c.initial_states(sim, gv), backend_c.controls(sim, gv))
    settle = sim.cfg.phases.settle
    touch = sens[:, :settle, sim.sens.touch_all].sum(-1) > sim.cfg.f_contact
    first = np.where(touch.any(1), touch.argmax(1), -1)
    st = stopped[ok]
    assert (first[st] >= 0).all() and (first[~st] == -1).all()
    np.testing.assert_array_equal(fast.steps[ok][st], first[st] + 1)
    assert (first[st] < settle - 1).any()  # some stop before the target pose
    for f in ("held", "lifted", "opening", "rise", "object_index", "steps"):
        np.testing.assert_array_equal(getattr(fast, f)[~stopped], getattr(out_c, f)[~stopped])


def test_mjx_early_exit_matches_the_full_mjx_run(results):
    """MJX with the early exit: the grasps decided by an early contact stop at the end of the
    settle phase; the others, gathered into a smaller batch and resumed from their `Data`,
    give what the uninterrupted MJX run gives."""
    from mjxgrasp.sim.backend_mjx import MJXRunner

    sim, g, _, out_m = results
    # sub-batches of 8: both phases also run through the lax.map path (chunk 16 = 2 x 8)
    runner = MJXRunner(sim, chunk=MJX_CHUNK, sub_batch=8, early_exit=True)
    assert runner.chunk == MJX_CHUNK and runner.bucket(3) == 8 and runner.bucket(9) == 16
    fast = evaluate(runner, g)
    np.testing.assert_array_equal(fast.code, out_m.code)
    stopped = fast.steps < sim.cfg.n_steps
    assert stopped.sum() >= 5 and (fast.code[stopped] == R_FE).all()
    assert (fast.steps[stopped] == sim.cfg.phases.settle).all() and not fast.lifted[stopped].any()
    assert (~stopped).sum() >= 5 and runner.bucket(int((~stopped).sum())) <= runner.chunk
    for f in ("held", "lifted", "object_index", "steps"):
        np.testing.assert_array_equal(getattr(fast, f)[~stopped], getattr(out_m, f)[~stopped])
    np.testing.assert_allclose(fast.opening[~stopped], out_m.opening[~stopped], atol=1e-4)


def test_same_controls_both_engines(results):
    """The C backend's control array equals the controls MJX applies inside its rollout: the
    MJX state after step t (`rollout.make_state_at`) carries ctrl(t) of the traced float32
    `protocol.controls`."""
    import jax

    from mjxgrasp.sim.backend_mjx import grasp_arrays
    from mjxgrasp.sim.rollout import make_state_at

    sim, g, _, _ = results
    sub = take(g, np.arange(3))
    u = backend_c.controls(sim, sub)
    state_at = jax.jit(make_state_at(sim))
    arrays = grasp_arrays(sub)
    for t in (0, 17, 40):
        for i in range(2):
            ctrl = np.asarray(state_at(t + 1, *(a[i] for a in arrays)).ctrl)
            np.testing.assert_allclose(ctrl, u[i, t], atol=2e-6)
