"""The contract of every registered engine (`mjxgrasp.sim.engines`), run over the registry.

Each engine, on the cup scene of the reflex loop's world (table contacts 'all') with a chunk of
`CHUNK` grasps (MJX on the CPU: one small compile per runner):
- the reinforcement taxonomy on the hand-built grasps of tests/helpers.py, whose codes are
  the physics of the case and far from every threshold (a rim pinch holds the cup, closing on
  air ends fully closed, a grasp into the wall touches it long before the target pose), so
  float32 cannot flip them;
- the same grasps give the same numbers twice (same seed, same result);
- the early exit changes no code, and the grasps it did not stop are the full run's;
- execution from a world state: the state of the scene as built gives the numbers of no
  state, bit for bit; the cup moved (the grasps moved with it) gives the same taxonomy; and
  from the reflex world's state after it settled (objects still moving a little) every engine
  gives the codes of the reflex attempt, MuJoCo C stepped one step at a time
  (`reflex.World.attempt`), which the C runner equals bit for bit.
An engine that lacks a capability is checked to refuse it with a clear error.
"""

import dataclasses

import numpy as np
import pytest
from tests.helpers import grasps_of, hand_cases

from mjxgrasp import execute
from mjxgrasp.sim import engines
from mjxgrasp.sim import state as world_state
from mjxgrasp.types import R_FE, R_FH, R_FC, R_FL, R_FT, R_G, concat, take

CLOSING_FAILURES = (R_FL, R_FT, R_FH, R_FC)

CHUNK = 16
NAMES = engines.names()


def _params(keep=lambda e: True):
    """The available engines with `keep`; those that compile (all but float64 C) are slow on
    a CPU (an MJX compile is a minute or more) and marked so."""
    out = []
    for n in NAMES:
        e = engines.ENGINES[n]
        if e.is_available() and keep(e):
            out.append(pytest.param(n, marks=() if e.float64 else pytest.mark.slow))
    return out


AVAILABLE = _params()
EARLY = _params(lambda e: e.early_exit)
FROM_STATE = _params(lambda e: e.from_state)
SHIFT = np.array([0.06, -0.04, 0.0])  # m, the cup moved along the table


@pytest.fixture(scope="module")
def world(cup_world):
    """The reflex loop's world of the cup scene (conftest's `cup_world`)."""
    return cup_world


@pytest.fixture(scope="module")
def cases(world):
    cs = hand_cases(world.sim)
    return cs, grasps_of(cs)


_RUNNERS: dict = {}


def runner(world, name: str, early_exit: bool):
    key = (name, early_exit)
    if key not in _RUNNERS:
        _RUNNERS[key] = execute.make_runner(world.sim, name, chunk=CHUNK, early_exit=early_exit)
    return _RUNNERS[key]


def _fields(o):
    return {f.name: np.asarray(getattr(o, f.name)) for f in dataclasses.fields(o)}


def _assert_same(a, b, exact=True, where=""):
    for k, v in _fields(a).items():
        w = _fields(b)[k]
        if exact or v.dtype.kind in "biu":
            np.testing.assert_array_equal(v, w, err_msg=f"{where} {k}")
        else:
            np.testing.assert_allclose(v, w, atol=1e-4, err_msg=f"{where} {k}")


def _taxonomy(cases, out, where):
    for i, (name, *_, code, lifted) in enumerate(cases):
        assert out.code[i] == code, (where, name, int(out.code[i]))
        assert bool(out.lifted[i]) == lifted, (where, name)
    assert not (out.held & (out.code != R_G)).any()  # held is a subset of R_g


def test_the_registry_names_every_choice_and_resolves_auto_once():
    import jax

    assert engines.choices() == ("auto", *NAMES) and {"mjx", "c"} <= set(NAMES)
    for name in NAMES:
        e = engines.ENGINES[name]
        assert e.name in engines.help_text()
        assert not e.early_exit_default or e.early_exit
        if e.is_available():
            assert e.load().backend == name  # the runner names itself as registered
    platform = jax.default_backend()
    expected = next(e.name for e in engines.ENGINES.values() if platform in e.auto)
    assert engines.resolve("auto") == execute.resolve_backend("auto") == expected
    assert engines.resolve("auto", "cpu") == "c" and engines.resolve("auto", "gpu") == "mjx"
    with pytest.raises(ValueError, match="unknown backend 'gpu'"):
        engines.resolve("gpu")
    with pytest.raises(ValueError, match="already registered"):
        engines.register(engines.ENGINES["c"])


@pytest.mark.parametrize("name", NAMES)
def test_unavailable_or_unsupported_options_are_refused(world, name):
    e = engines.ENGINES[name]
    if not e.is_available():
        with pytest.raises(ValueError, match="needs"):
            execute.make_runner(world.sim, name)
        return
    if not e.threads:
        with pytest.raises(ValueError, match="nthread"):
            execute.make_runner(world.sim, name, nthread=2)
    if not e.early_exit:
        with pytest.raises(ValueError, match="no early exit"):
            execute.make_runner(world.sim, name, early_exit=True)
    with pytest.raises(ValueError, match="chunk must be >= 1"):
        execute.make_runner(world.sim, name, chunk=0)


@pytest.mark.parametrize("name", AVAILABLE)
def test_taxonomy_on_hand_built_grasps_and_the_same_result_twice(world, cases, name):
    cs, g = cases
    r = runner(world, name, False)
    out = execute.evaluate(r, g)
    _taxonomy(cs, out, name)
    assert (out.steps == world.sim.cfg.n_steps).all() and out.executed.all()
    lifted = out.lifted
    assert (out.object_index[lifted] == 0).all()
    assert np.all(np.abs(out.rise[lifted] - world.sim.cfg.lift_height) < 0.02)
    _assert_same(out, execute.evaluate(r, g), where=f"{name} again")


@pytest.mark.parametrize("name", EARLY)
def test_early_exit_equals_the_full_run(world, cases, name):
    e = engines.ENGINES[name]
    cs, g = cases
    full = execute.evaluate(runner(world, name, False), g)
    fast = execute.evaluate(runner(world, name, True), g)
    np.testing.assert_array_equal(fast.code, full.code)
    np.testing.assert_array_equal(fast.held, full.held)
    stopped = fast.steps < world.sim.cfg.n_steps
    # stopped: R_fe at its first touch, or (C, `early_exit_options`) a closing failure at the
    # end of the dwell, where it is decided
    closing = np.isin(fast.code, CLOSING_FAILURES)
    assert (fast.code[stopped] == R_FE).sum() >= 2
    assert np.all((fast.code[stopped] == R_FE) | closing[stopped])
    if "stop_decided" in e.early_exit_options:
        assert closing.any() and stopped[closing].all()
        assert (fast.steps[closing] == world.sim.cfg.phases.dwell).all()
    assert not fast.lifted[stopped].any() and not fast.held[stopped].any()
    for k, v in _fields(fast).items():
        w = _fields(full)[k]
        if e.float64 or v.dtype.kind in "biu":
            np.testing.assert_array_equal(v[~stopped], w[~stopped], err_msg=k)
        else:
            np.testing.assert_allclose(v[~stopped], w[~stopped], atol=1e-4, err_msg=k)
    default = execute.make_runner(world.sim, name, chunk=CHUNK)
    assert default.early_exit == e.early_exit_default


def _moved(world, g):
    s0 = world_state.initial(world.sim)
    moved = world_state.with_pose(s0, 0, s0.obj_pos[0] + SHIFT, s0.obj_quat[0])
    return moved, dataclasses.replace(g, position=np.asarray(g.position) + SHIFT)


@pytest.mark.parametrize("name", AVAILABLE)
def test_execution_from_a_world_state(world, cases, name):
    e = engines.ENGINES[name]
    cs, g = cases
    r = runner(world, name, False)
    moved, g_moved = _moved(world, g)
    if not e.from_state:
        with pytest.raises(ValueError, match="cannot start from a world state"):
            execute.evaluate(r, g, state=moved)
        return
    # the scene as built, given as a state: the numbers of no state, bit for bit
    _assert_same(execute.evaluate(r, g, state=world_state.initial(world.sim)),
                 execute.evaluate(r, g), where=name)
    # the cup 7 cm away, the grasps moved with it: the same physics, the same taxonomy
    _taxonomy(cs, execute.evaluate(r, g_moved, state=moved), f"{name} moved")
    # a state of the wrong size is refused before any work
    bad = dataclasses.replace(moved, obj_pos=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="obj_pos has shape"):
        execute.evaluate(r, g, state=bad)


@pytest.mark.parametrize("name", FROM_STATE)
def test_every_engine_gives_the_reflex_attempts_codes_from_the_settled_world(world, cases, name):
    """The reflex world after its settle (the cup still moving a little): each hand-built
    grasp attempted by the reflex loop, and the same grasps run by the engine from the
    world's state. C: every field bit for bit with the reflex's early exit (R_fe only: the
    loop goes on from the world a failed closing leaves, so it runs those through)."""
    e = engines.ENGINES[name]
    cs, g = cases
    before = world.state()
    ws = world.world_state()
    assert np.abs(ws.obj_vel).max() > 0  # a real state, not the scene as built
    attempts = []
    for i in range(g.m):
        att = world.attempt(take(g, [i]))
        attempts.append(att.outcome)
        world.set_state(before)
    ref = concat(attempts)
    early = e.early_exit
    out = execute.evaluate(runner(world, name, early), g, state=ws)
    np.testing.assert_array_equal(out.code, ref.code, err_msg=name)
    np.testing.assert_array_equal(out.held, ref.held, err_msg=name)
    if name == "c":
        from mjxgrasp.sim.backend_c import CRunner

        first_touch = execute.evaluate(CRunner(world.sim, chunk=CHUNK, early_exit=True), g,
                                       state=ws)
        _assert_same(first_touch, ref, where="C runner vs reflex attempt")

