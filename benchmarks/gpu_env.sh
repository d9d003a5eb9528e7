# Source at the start of every GPU-machine command (after benchmarks/gpu_install.sh ran there).
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 MUJOCO_GL=egl
# JAX must not take the GPU's memory: MuJoCo Warp allocates beside it
export XLA_PYTHON_CLIENT_PREALLOCATE=false
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
# JAX's persistent compilation cache keeps every program (by default only those that took > 1 s
# to compile): the hypotheses of each scene and the Warp engine's fold compile once a machine
export JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=0 JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES=-1
