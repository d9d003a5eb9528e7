"""mjxgrasp: early reactive grasping from stereo primitives, executed in parallel in MuJoCo MJX."""

import os as _os

# MuJoCo picks its OpenGL backend when `mujoco` is first imported. Offscreen EGL works on a
# headless CPU machine (Mesa llvmpipe) and on the GPU machines; set it before any submodule
# imports mujoco, unless the user chose another backend.
_os.environ.setdefault("MUJOCO_GL", "egl")
# JAX takes 75 % of a GPU's memory at its first use unless told otherwise; MuJoCo Warp (the GPU
# engine) allocates beside it, so JAX allocates what it uses (unless the user chose).
_os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

__version__ = "0.1.0"
