"""Shared test set-up and fixtures (helpers that are not fixtures: tests/helpers.py).

- JAX's persistent compilation cache, set once for the whole session: the MJX tests compile the
  same rollout shapes (chunk `helpers.MJX_CHUNK`) and share them through it.
"""

import os
import tempfile

import jax

jax.config.update("jax_compilation_cache_dir",
                  os.path.join(tempfile.gettempdir(), "mjxgrasp_jax_cache"))
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

