"""The public API (`mjxgrasp/__init__.py`): its docstring examples run, `help` lists it, and
`import mjxgrasp` stays cheap."""

import doctest
import os
import subprocess
import sys

import mjxgrasp


def test_the_docstring_examples_run():
    result = doctest.testmod(mjxgrasp, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0


def test_help_lists_the_api():
    out = subprocess.run([sys.executable, "-c", "import mjxgrasp; help(mjxgrasp)"],
                         capture_output=True, text=True, check=True,
                         env={**os.environ, "PAGER": "cat"}).stdout
    for name in mjxgrasp.__all__:
        if not name.startswith("_"):
            assert name in out, name


def test_import_is_light():
    code = ("import sys, mjxgrasp; print(' '.join(m for m in ('jax', 'mujoco', 'cv2', "
            "'mjxgrasp.pipelines', 'mjxgrasp.sim') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == []
    assert os.environ.get("XLA_PYTHON_CLIENT_PREALLOCATE")
