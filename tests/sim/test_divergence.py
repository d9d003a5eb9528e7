"""A diverged simulation is reported as R_UNSTABLE in both engines, never as a physical code.

MuJoCo C warns (mjWARN_BADQVEL / BADQACC) and silently resets the state when it diverges; MJX
propagates NaN. The oracle is MuJoCo C's own warning (C) and a NaN state (MJX).
"""

import numpy as np

from tests.helpers import grasps_of, hand_cases

from mjxgrasp.execute import evaluate, make_runner
from mjxgrasp.sim import backend_c, outcomes
from mjxgrasp.types import R_G, R_UNSTABLE


def _pinches(sim, n=2):
    return grasps_of(hand_cases(sim)[:n])


def test_c_backend_reports_divergence(sim, monkeypatch):
    g = _pinches(sim)
    runner = make_runner(sim, "c", nthread=2)
    good = evaluate(runner, g)
    assert good.code[0] != R_UNSTABLE

    states = backend_c.initial_states(sim, g)
    m = sim.mj_model
    # FULLPHYSICS state = time, qpos, qvel, ...: a cup velocity far beyond mjMAXVAL in grasp 1
    qvel0 = 1 + m.nq
    obj_dof = m.jnt_dofadr[m.body_jntadr[sim.object_body[0]]]
    states[1, qvel0 + obj_dof] = 1e12
    monkeypatch.setattr(backend_c, "initial_states", lambda _sim, _g: states)
    out = evaluate(runner, g)
    assert out.code[1] == R_UNSTABLE and not out.held[1]
    assert out.code[0] == good.code[0]  # the healthy grasp in the same call is untouched


def test_mjx_divergence_flag():
    import jax.numpy as jnp
    import mujoco

    from mjxgrasp.sim import import_mjx
    from mjxgrasp.sim.rollout import diverged

    mjx = import_mjx()
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    d = mjx.make_data(mjx.put_model(m))
    assert not bool(diverged(d))
    assert bool(diverged(d.replace(qpos=d.qpos.at[2].set(jnp.nan))))
    assert bool(diverged(d.replace(qacc=d.qacc.at[0].set(1e11))))


def test_unstable_wins_over_every_code():
    from mjxgrasp.sim.protocol import default_config

    cfg = default_config()
    s = outcomes.init((2,), 1)
    s.opening_grasp[:] = 0.01
    s.side[:] = 10.0
    s.unstable_first[1] = 40
    out = outcomes.finalize(s, np.array([1, 1]), cfg)
    assert out.code[0] == R_G and out.code[1] == R_UNSTABLE
    assert not out.held[1]


def test_an_early_contact_before_the_divergence_stands():
    """R_fe decided at step 10 is physics; a blow-up at step 40 does not undo it, but one at
    the same step as the contact (the contact may come from the blow-up) does."""
    from mjxgrasp.sim.protocol import default_config
    from mjxgrasp.types import R_FE

    cfg = default_config()
    s = outcomes.init((3,), 1)
    s.opening_grasp[:] = 0.01
    s.fe_first[:] = 10
    s.unstable_first[:] = [40, 10, 5]
    out = outcomes.finalize(s, np.array([1, 1, 1]), cfg)
    assert list(out.code) == [R_FE, R_UNSTABLE, R_UNSTABLE]
    assert not out.held.any()
