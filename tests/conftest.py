"""Shared test set-up and fixtures (helpers that are not fixtures: tests/helpers.py).

- JAX's persistent compilation cache, set once for the whole session: the MJX tests compile the
  same rollout shapes (chunk `helpers.MJX_CHUNK`) and share them through it.
- `sim`: the cup scene with the gripper (`build_model("cup")`), built once per test module.
- `cup_world`: the reflex loop's `World` of the cup scene, once per test module, closed after.
"""

import os
import tempfile

import jax
import pytest

jax.config.update("jax_compilation_cache_dir",
                  os.path.join(tempfile.gettempdir(), "mjxgrasp_jax_cache"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


@pytest.fixture(scope="module")
def sim():
    from mjxgrasp.sim.model import build_model

    return build_model("cup")


@pytest.fixture(scope="module")
def cup_world():
    from mjxgrasp.pipelines import reflex

    w = reflex.World("cup")
    yield w
    w.close()
