"""MJX grasp rollouts: hand-built grasps with known outcomes, determinism, overflow, invalid rows.

Expected codes are the physics of the case (a rim pinch must hold the cup, closing on air
must end fully closed, ...), checked in MJX and in MuJoCo's C engine.
One MJX compile for the module (chunk `helpers.MJX_CHUNK`, shared through JAX's persistent cache with
tests/sim/test_backends.py and tests/commands/test_evaluate_cli.py).
"""

import numpy as np
import pytest
from tests.helpers import DOWN, MJX_CHUNK, grasps_of, hand_cases


from mjxgrasp.execute import evaluate, make_runner
from mjxgrasp.frames import make_grasps
from mjxgrasp.sim.fixtures import object_boxes
from mjxgrasp.sim.model import build_model
from mjxgrasp.types import EGA1, EGA3, R_FE, R_G, R_OVERFLOW, take

@pytest.fixture(scope="module")
def mjx_runner(sim):
    return make_runner(sim, "mjx", chunk=MJX_CHUNK)


@pytest.fixture(scope="module")
def hand(sim, mjx_runner):
    cases = hand_cases(sim)
    g = grasps_of(cases)
    return cases, g, evaluate(mjx_runner, g)


@pytest.mark.parametrize("engine", ["mjx", "c"])
def test_hand_built_cases(sim, hand, engine):
    cases, g, out_mjx = hand
    out = out_mjx if engine == "mjx" else evaluate(make_runner(sim, "c", nthread=2,
                                                               early_exit=False), g)
    for i, (name, *_, code, held) in enumerate(cases):
        if code is not None:
            assert out.code[i] == code, (engine, name, out.code[i])
        if held is not None:
            assert bool(out.lifted[i]) == held, (engine, name)
            assert bool(out.held[i]) == (held and out.code[i] == R_G), (engine, name)
    assert out.executed.all() and (out.steps == sim.cfg.n_steps).all()
    assert not (out.held & (out.code != R_G)).any()  # held is a subset of R_g
    # lifted grasps raised the cup by about the lift height and report it
    lifted = out.lifted
    assert (out.object_index[lifted] == 0).all()
    assert np.all(np.abs(out.rise[lifted] - sim.cfg.lift_height) < 0.02)
    # a rim pinch ends with the pads about one wall (4 mm) apart
    assert 0.001 < out.opening[0] < 0.008


def test_solid_box_is_early_failure():
    """A grasp centred inside the solid cereal box: contact long before the target (C engine;
    MJX agreement on such cases is tests/sim/test_backends.py)."""
    sim = build_model("box_cup_bottle")
    k = sim.object_names.index("cereal_box")
    (lo, hi) = object_boxes(sim)[k]
    centre = (lo + hi) / 2
    g = make_grasps([centre, centre], [DOWN, [1.0, 0, 0]], [[1.0, 0, 0], [0, 0, 1.0]],
                    [EGA1, EGA3], [0.04, 0.04], orthonormalize=True)
    out = evaluate(make_runner(sim, "c", nthread=2), g)
    assert (out.code == R_FE).all()


def test_deterministic(mjx_runner, hand):
    _, g, out = hand
    again = evaluate(mjx_runner, g)
    for f in ("code", "held", "lifted", "opening", "rise", "object_index"):
        np.testing.assert_array_equal(getattr(out, f), getattr(again, f))


def test_invalid_rows_not_run(sim, mjx_runner, hand):
    cases, g, out = hand
    valid = np.ones(g.m, bool)
    valid[[1, 4]] = False
    g2 = take(g, np.arange(g.m))
    g2 = type(g2)(**{**g2.__dict__, "valid": valid})
    out2 = evaluate(mjx_runner, g2)
    assert (out2.code[~valid] == -1).all() and not out2.executed[~valid].any()
    np.testing.assert_array_equal(out2.code[valid], out.code[valid])
    assert not out2.held[~valid].any()


@pytest.mark.parametrize("early_exit", [False, True])
def test_contact_overflow_is_reported_c(sim, early_exit):
    """With an 8 kB arena the C engine cannot hold the constraints (it drops them and warns):
    R_OVERFLOW, never a silent code, also when the early exit steps the grasps one by one.
    (MuJoCo 4 ignores `nconmax`; the arena is the limit.)"""
    from mjxgrasp.sim import model as M
    from mjxgrasp.scene import catalogue as scenes

    g = grasps_of(hand_cases(sim)[:2])
    spec = scenes.build_scene("cup", table_contacts=sim.cfg.table_contacts)
    spec.memory = 8000
    out = evaluate(make_runner(M.build_model(spec, sim.cfg), "c", nthread=2,
                               early_exit=early_exit), g)
    assert (out.code == R_OVERFLOW).all() and not out.held.any()


def test_contact_overflow_flag_mjx(sim):
    """MJX keeps the `max_contact_points` most penetrating contacts: a step is flagged when all
    kept slots penetrate (some may be lost), not when one is free."""
    import dataclasses
    import types

    import jax.numpy as jnp
    from mujoco.mjx._src import collision_driver as cd

    from mjxgrasp.sim.rollout import _overflow_fn

    cfg = dataclasses.replace(sim.cfg, max_contact_points=4)
    small = build_model("cup", cfg)
    k = len(cd.make_condim(small.mj_model))
    fn = _overflow_fn(small)

    def fake(dist):
        return types.SimpleNamespace(geom_xpos=None, _impl=types.SimpleNamespace(
            contact=types.SimpleNamespace(dist=jnp.asarray(dist))))

    assert k == 4
    assert bool(fn(fake([-1e-3, -2e-4, -1e-5, -1e-3])))
    assert not bool(fn(fake([-1e-3, -2e-4, 0.01, -1e-3])))


def test_overflow_after_early_contact_keeps_r_fe(sim):
    """An early contact seen before contacts could be lost stands; a later overflow wins."""
    from mjxgrasp.sim import outcomes

    s = outcomes.init((4,), 1)
    s.fe_first[:] = [5, 10, 50, outcomes.NEVER]
    s.overflow_first[:] = [20, 10, 10, 10]
    s.opening_grasp[:] = 0.005
    out = outcomes.finalize(s, np.array([EGA1] * 4), sim.cfg)
    assert list(out.code) == [R_FE, R_FE, R_OVERFLOW, R_OVERFLOW]
