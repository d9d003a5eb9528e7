"""mjxgrasp: early reactive grasping from stereo primitives, executed in parallel in MuJoCo MJX."""

import os as _os

# MuJoCo picks its OpenGL backend when `mujoco` is first imported. Offscreen EGL works on a
# headless CPU machine (Mesa llvmpipe) and on the GPU machines; set it before any submodule
# imports mujoco, unless the user chose another backend.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
