"""External mesh tools (CoACD, MeshFix) run in a child process under a time limit.

CoACD can hang (a 396-face low-poly mesh turned by exactly 90 deg never left its CDT
triangulation) and a hang inside a C++ extension cannot be interrupted from Python, so every
call of such a tool runs in its own process, which is killed when its time is up.

Choices:
- A plain `subprocess.Popen` of this interpreter (not `multiprocessing`): it works where
  `multiprocessing` cannot start a child (inside a daemonic worker process, a Dask worker's
  pool), re-imports no `__main__`, and imports only this light module and the tool. The
  child gets the parent's `sys.path` (so it runs the same mjxgrasp).
- Arguments and result travel as pickles in files of a private temporary folder (the tools
  print on stdout and stderr from C++, which must not mix with the result); the child's
  stderr is kept to name a crash.
- `run` waits `seconds` of wall-clock time; then the child is killed (SIGKILL), reaped and
  `TimeLimit` raised. A child that dies or raises gives `ToolError` with its last line.
- The tool functions are given by module and function name (`coacd_parts`, `meshfix`
  below), so any importable function can run this way (the tests run one that sleeps).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile

_BOOT = """\
import os, pickle, sys
with open(sys.argv[1], "rb") as f:
    job = pickle.load(f)
sys.path[:0] = [p for p in job["path"] if p not in sys.path]
import importlib
try:
    fn = getattr(importlib.import_module(job["module"]), job["function"])
    out = ("ok", fn(*job["args"]))
except BaseException as e:
    out = ("error", f"{type(e).__name__}: {e}")
with open(sys.argv[2] + ".part", "wb") as f:
    pickle.dump(out, f, protocol=pickle.HIGHEST_PROTOCOL)
os.replace(sys.argv[2] + ".part", sys.argv[2])
"""


class TimeLimit(Exception):
    """The tool did not finish in its time (its process was killed)."""

    def __init__(self, what: str, seconds: float):
        super().__init__(f"{what} did not finish in {seconds:g} s")
        self.what, self.seconds = what, seconds


class ToolError(Exception):
    """The tool raised, or its process died (the message: its last words)."""


def run(module: str, function: str, args: tuple, seconds: float, what: str):
    """`module.function(*args)` in a child process (module docstring); its return value.

    Raises TimeLimit after `seconds` of wall-clock time (the child killed), ToolError when it
    raised or died."""
    with tempfile.TemporaryDirectory(prefix="mjxgrasp_tool_") as tmp:
        job, out, err = (os.path.join(tmp, n) for n in ("job.pkl", "out.pkl", "stderr.txt"))
        with open(job, "wb") as f:
            pickle.dump({"path": list(sys.path), "module": module, "function": function,
                         "args": tuple(args)}, f, protocol=pickle.HIGHEST_PROTOCOL)
        with open(err, "wb") as ef:
            proc = subprocess.Popen([sys.executable, "-c", _BOOT, job, out],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=ef)
            try:
                proc.wait(timeout=seconds)
            except subprocess.TimeoutExpired:
                raise TimeLimit(what, seconds) from None
            finally:
                if proc.poll() is None:  # timed out, or interrupted (Ctrl-C) while waiting
                    proc.kill()
                    proc.wait()
        if not os.path.isfile(out):
            with open(err, "rb") as f:
                lines = f.read().decode(errors="replace").strip().splitlines()
            last = lines[-1] if lines else f"exit status {proc.returncode}"
            raise ToolError(f"{what} died ({last})")
        with open(out, "rb") as f:
            status, value = pickle.load(f)
    if status != "ok":
        raise ToolError(f"{what} failed ({value})")
    return value


# ---------------------------------------------------------------- the tools (run in the child)


def coacd_parts(vertices, faces, kw: dict) -> list:
    """CoACD's convex parts of the mesh (vertices (V, 3) float, faces (F, 3) int): a list of
    (n, 3) float64 vertex arrays. `kw`: `coacd.run_coacd`'s keyword arguments."""
    import coacd
    import numpy as np

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, float), np.asarray(faces, np.int64)),
                            **kw)
    return [np.asarray(v, float) for v, _ in parts]


def meshfix(pieces) -> list:
    """MeshFix (`pymeshfix`) on each (vertices, faces) of `pieces`: a list of (points, faces)
    arrays (empty arrays where MeshFix left nothing)."""
    import numpy as np
    import pymeshfix

    out = []
    for v, f in pieces:
        mf = pymeshfix.MeshFix(np.asarray(v, float), np.asarray(f, np.int32))
        mf.repair()
        out.append((np.asarray(mf.points, float).reshape(-1, 3),
                    np.asarray(mf.faces, np.int64).reshape(-1, 3)))
    return out
