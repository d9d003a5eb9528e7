"""MJX against MuJoCo's C engine on the same grasps: same protocol, same outcome function.

The grasp set is the fixed mixed set of `protocol.mixed_grasps` on the cup (rim pinches,
inverted and wide grasps, side grasps, grasps inside the object's box, each EGA in empty air),
plus the hand-built cases of tests/test_rollout.py. The C engine is the oracle.
"""

import os
import tempfile

import jax
import numpy as np
import pytest

jax.config.update("jax_compilation_cache_dir", os.path.join(tempfile.gettempdir(), "mjxgrasp_jax_cache"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

from mjxgrasp.sim import backend_c, batch, protocol  # noqa: E402
from mjxgrasp.sim.model import build_model, object_boxes  # noqa: E402
from mjxgrasp.types import CODE_NAMES, R_FC, R_FE, R_FH, R_FL, R_G, take  # noqa: E402

CHUNK = 16  # same compiled shape as tests/test_rollout.py
N_MIXED = 48


@pytest.fixture(scope="module")
def results():
    from test_rollout import grasps_of, hand_cases

    sim = build_model("cup")
    mixed = protocol.mixed_grasps(object_boxes(sim), N_MIXED, seed=0)
    hand = grasps_of(hand_cases(sim))
    g = take(mixed, np.arange(mixed.m))
    g = type(g)(**{f: np.concatenate([getattr(g, f), getattr(hand, f)]) for f in g.__dict__})
    out_c = batch.evaluate(backend_c.CRunner(sim, nthread=2), g)
    out_m = batch.evaluate(batch.MJXRunner(sim, chunk=CHUNK), g)
    return sim, g, out_c, out_m


def test_codes_agree(results):
    sim, g, out_c, out_m = results
    same = out_c.code == out_m.code
    bad = [(i, int(g.ega[i]), CODE_NAMES[int(out_c.code[i])], CODE_NAMES[int(out_m.code[i])])
           for i in np.nonzero(~same)[0]]
    assert same.mean() >= 0.97, bad
    # the set is mixed: several codes occur, so agreement is not trivially "all R_fl"
    assert {R_G, R_FE, R_FL, R_FH, R_FC} <= set(out_c.code.tolist())


def test_physical_success_and_opening_agree(results):
    _, _, out_c, out_m = results
    same = out_c.code == out_m.code
    assert (out_c.held == out_m.held)[same].mean() >= 0.9
    assert out_c.held.sum() >= 4
    # where both hold the object, the final openings and lifts mostly match (an object that
    # tilts in the fingers may settle differently: chaotic, not a protocol difference)
    both = out_c.held & out_m.held
    assert both.sum() >= 4
    assert (np.abs(out_m.opening - out_c.opening)[both] < 3e-3).mean() >= 0.9
    assert (np.abs(out_m.lifted - out_c.lifted)[both] < 5e-3).mean() >= 0.9


def test_same_controls_both_engines(results):
    """The C backend's control array is `protocol.controls` evaluated step by step, as MJX does."""
    sim, g, _, _ = results
    sub = take(g, np.arange(3))
    u = backend_c.CRunner(sim, nthread=1).controls(sub)
    for t in (0, 17, sim.cfg.n_steps - 1):
        for i in range(3):
            expect = protocol.controls(t, sub.position[i], sub.approach[i], sub.rpy[i],
                                       sub.delta[i], sub.ega[i], sim.cfg)
            np.testing.assert_array_equal(u[i, t], expect)
