"""Sharding over devices: 8 fake CPU devices give the same outcomes as one device.

Runs in a subprocess because the device count is fixed when JAX starts
(`XLA_FLAGS=--xla_force_host_platform_device_count=8`). The scene is the small `puncher`
(3 boxes) to keep the two compiles short; the batching code is the same for any scene.
"""

import json
import os
import subprocess
import sys
import textwrap
from tests.helpers import ROOT


SCRIPT = textwrap.dedent("""
    import json, os, sys, tempfile
    import jax
    jax.config.update("jax_compilation_cache_dir",
                      os.path.join(tempfile.gettempdir(), "mjxgrasp_jax_cache"))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    import numpy as np
    from mjxgrasp.execute import evaluate, make_runner
    from mjxgrasp.sim.fixtures import mixed_grasps, object_boxes
    from mjxgrasp.sim.model import build_model

    assert len(jax.devices()) == 8, jax.devices()
    sim = build_model("puncher")
    g = mixed_grasps(object_boxes(sim), 20, seed=3)   # 20: padded to 24 = 8 x 3
    sharded = make_runner(sim, "mjx", chunk=24)
    single = make_runner(sim, "mjx", chunk=24, devices=jax.devices()[:1])
    a, b = evaluate(sharded, g), evaluate(single, g)
    fields = ("code", "held", "opening", "lifted", "object_index")
    print(json.dumps({
        "chunk": [sharded.chunk, single.chunk],
        "devices": [len(sharded.devices), len(single.devices)],
        "codes": [a.code.tolist(), b.code.tolist()],
        "equal": {f: bool(np.array_equal(getattr(a, f), getattr(b, f))) for f in fields},
        "max_opening_diff": float(np.abs(a.opening - b.opening).max()),
    }))
""")


def test_sharded_equals_unsharded():
    env = dict(os.environ)
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=8").strip()
    env["JAX_PLATFORMS"] = "cpu"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True,
                         timeout=900, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["devices"] == [8, 1]
    assert out["chunk"] == [24, 24]
    codes_sharded, codes_single = out["codes"]
    assert len(codes_sharded) == 20
    assert codes_sharded == codes_single
    assert len(set(codes_single)) >= 3  # a mixed set, not one code everywhere
    assert out["equal"]["held"] and out["equal"]["object_index"]
    assert out["max_opening_diff"] < 1e-4, out
