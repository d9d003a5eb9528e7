# Source at the start of every GPU-machine command (after benchmarks/gpu_install.sh ran there).
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 MUJOCO_GL=egl
# JAX must not take the GPU's memory: MuJoCo Warp allocates beside it
export XLA_PYTHON_CLIENT_PREALLOCATE=false
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-/tmp/jax_cache}
