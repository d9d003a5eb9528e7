"""Physics: the gripper, the scene compiled with it (`model`), grasp rollouts in MJX, MuJoCo C and
MuJoCo Warp, outcomes. The world description it builds on is `mjxgrasp.scene`."""


def import_mjx():
    """`mujoco.mjx`, imported without the notice it prints on stdout when warp is absent.

    mjxgrasp uses MJX's JAX backend (warp-lang is too large for the GPU machine's carry, docs/readings.md
    sec. 9), so the notice is noise in every command's output.
    """
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        from mujoco import mjx
    return mjx
