"""The engine registry: every physics engine that executes grasps, registered once.

An engine is a `Runner` class (`mjxgrasp.execute.Runner`) in its own module plus one
`register(Engine(...))` line below: its name, what it can do and its defaults. Everything
else reads this table: `execute.make_runner` (defaults, option checks, the early exit),
`resolve` (the one place where 'auto' becomes an engine), every `--backend` choice list and
help text (`choices`, `help_text`), and the contract test over all engines
(tests/sim/test_engines.py). Nothing here imports the engines (or JAX, or MuJoCo): a class is
imported when a runner is made, so `mjxgrasp --help` stays fast and an engine whose optional
package is missing costs nothing until it is asked for.

The runner class is constructed as `cls(sim, chunk=..., early_exit=..., [nthread=...],
[devices=...])` (the last two only for engines with `threads` / `devices_option`), has a class
attribute `backend` = its registered name, and `stream(grasps, state=None)` yields `(start,
stop, RolloutSummary)` over consecutive chunks of valid grasps, starting from the
`types.WorldState` `state` (None: the scene as built) when the engine has `from_state`.

'auto' (`resolve`): among the engines whose `auto` lists JAX's default platform
(`jax.default_backend()`: 'cpu', 'gpu' or 'tpu') and that may be picked here
(`auto_available`), the one of highest `auto_rank`: MuJoCo Warp on a GPU where it is installed
and Warp sees a CUDA device (measured fastest there: benchmarks/NOTES_speed.md), else MJX on an
accelerator; MuJoCo C on a CPU (MJX on a CPU is ~50x slower than C threads; it is for tests).

Early exit: stopping the grasps whose code is decided before the lift (R_fe at an early
contact; with the C and Warp engines also the closing failures R_fl, R_ft, R_fh, R_fc at the
end of the dwell, `early_exit_options`); they lift nothing, so `lifted`, `opening`, `rise`
and `steps` of those grasps differ from a full run, no code and no `held` does. Each engine
says whether it can (`early_exit`) and whether it does unless told (`early_exit_default`):
the C engine does (it steps each grasp to its first contact and resumes the others bit for
bit), MuJoCo Warp does (each world of its pool takes the next grasp the step its own is
decided), MJX does not (its early exit is one device only and gives up the overlap of
dispatch and fetch). A caller passes `early_exit=None` for the engine's choice, or True /
False where what it computes needs one (a comparison of `lifted` between engines needs
False).
"""

from __future__ import annotations

import dataclasses
import importlib


@dataclasses.dataclass(frozen=True)
class Engine:
    """One registered engine.

    Fields:
      name: what `--backend` and `make_runner` call it.
      runner: 'module:Class' of its `Runner`, imported on first use.
      summary: a few words for `--help`.
      platforms: JAX platforms it runs on ('cpu', 'gpu', 'tpu'); the C engine: ('cpu',).
      auto: platforms on which 'auto' picks it (module docstring).
      early_exit: it can stop grasps decided by an early contact.
      early_exit_default: it does so unless told otherwise (`make_runner(early_exit=None)`).
      early_exit_options: the runner's keyword flags that its early exit also turns on (C:
        `stop_decided`, the closing failures stop where they are decided, and `sweep`, the
        approach is swept kinematically up to the first contact; `backend_c`): with them the
        early exit stops every failure the step its code is decided.
      float64: it computes in double precision (C; MJX and Warp in float32).
      from_state: it starts from any `types.WorldState` (`stream(g, state)`).
      threads: it takes `nthread` (CPU threads; default all cores).
      devices_option: it takes `devices` (JAX devices to shard over).
      chunk_cpu, chunk_accelerator: default grasps per chunk on a CPU / an accelerator (JAX's
        default platform); equal for engines that do not care; None: the runner's own default
        (Warp picks by its own device, which need not be JAX's).
      available: 'module:function' -> bool, whether its optional packages are installed
        (None: always).
      auto_available: 'module:function' -> bool, whether 'auto' may pick it here (Warp: its
        packages installed and a CUDA GPU seen; None: `available`).
      auto_rank: among the engines 'auto' may pick on a platform, the highest rank wins (ties:
        registration order).
      install: what it needs when it is not available ("<what>: pip install ...").
    """

    name: str
    runner: str
    summary: str
    platforms: tuple = ("cpu",)
    auto: tuple = ()
    early_exit: bool = False
    early_exit_default: bool = False
    early_exit_options: tuple = ()
    float64: bool = False
    from_state: bool = False
    threads: bool = False
    devices_option: bool = False
    chunk_cpu: int | None = 256
    chunk_accelerator: int | None = 256
    available: str | None = None
    auto_available: str | None = None
    auto_rank: int = 1
    install: str = ""

    def load(self) -> type:
        """The runner class (imports its module)."""
        module, cls = self.runner.split(":")
        return getattr(importlib.import_module(module), cls)

    def is_available(self) -> bool:
        return _call(self.available)

    def is_auto_available(self) -> bool:
        return _call(self.auto_available or self.available)


def _call(spec: str | None) -> bool:
    """'module:function' -> its bool (None: True; an ImportError: False)."""
    if spec is None:
        return True
    module, fn = spec.split(":")
    try:
        return bool(getattr(importlib.import_module(module), fn)())
    except ImportError:
        return False


ENGINES: dict[str, Engine] = {}
AUTO = "auto"


def register(engine: Engine) -> Engine:
    """Add `engine` to the registry (once per name)."""
    if engine.name in ENGINES or engine.name == AUTO:
        raise ValueError(f"engine {engine.name!r} is already registered")
    if engine.early_exit_default and not engine.early_exit:
        raise ValueError(f"engine {engine.name!r}: early_exit_default without early_exit")
    ENGINES[engine.name] = engine
    return engine


register(Engine(
    name="mjx", runner="mjxgrasp.sim.backend_mjx:MJXRunner",
    summary="MuJoCo MJX, vmap over grasps on every local JAX device",
    platforms=("cpu", "gpu", "tpu"), auto=("gpu", "tpu"), early_exit=True,
    early_exit_default=False, float64=False, from_state=True, devices_option=True,
    # CPU: compiled in vmaps of 32 (larger vmaps can hang XLA:CPU, `backend_mjx`)
    chunk_cpu=128, chunk_accelerator=4096))
register(Engine(
    name="c", runner="mjxgrasp.sim.backend_c:CRunner",
    summary="MuJoCo C, threaded mujoco.rollout on all cores",
    platforms=("cpu",), auto=("cpu",), early_exit=True, early_exit_default=True,
    early_exit_options=("stop_decided", "sweep"), float64=True, from_state=True, threads=True, chunk_cpu=256, chunk_accelerator=256))
register(Engine(
    name="warp", runner="mjxgrasp.sim.backend_warp:WarpRunner",
    summary="MuJoCo Warp, a pool of worlds refilled as grasps are decided, on a CUDA GPU or "
            "Warp's CPU device (the 'warp' extra)",
    platforms=("cpu", "gpu"), auto=("gpu",), auto_rank=2, early_exit=True,
    early_exit_default=True, early_exit_options=("stop_decided",), float64=False,
    from_state=True,
    # WarpRunner: waves of 2^18 grasps through 16384 worlds on a GPU, 256 through 64 on the CPU
    chunk_cpu=None, chunk_accelerator=None,
    available="mjxgrasp.sim.backend_warp:available",
    auto_available="mjxgrasp.sim.backend_warp:cuda_available",
    install="MuJoCo Warp: pip install 'mjxgrasp[warp]' (mujoco-warp, warp-lang)"))


def names() -> tuple[str, ...]:
    """The registered engines, in registration order."""
    return tuple(ENGINES)


def choices() -> tuple[str, ...]:
    """What a `--backend` flag accepts: 'auto' and every registered engine."""
    return (AUTO, *ENGINES)


def help_text() -> str:
    """'auto (...), mjx (...), c (...)': the `--backend` help of every command."""
    auto = ", ".join(f"{e.name} on {'/'.join(e.auto)}" for e in ENGINES.values() if e.auto)
    return "; ".join([f"{AUTO}: {auto}"] + [f"{e.name}: {e.summary}" for e in ENGINES.values()])


def get(name: str) -> Engine:
    """The engine `name` ('auto' resolved first).

    Raises:
      ValueError: an unknown name, or an engine whose optional packages are missing.
    """
    e = ENGINES.get(resolve(name))
    if not e.is_available():
        raise ValueError(f"backend {e.name!r} needs {e.install}")
    return e


def resolve(name: str, platform: str | None = None) -> str:
    """'auto' -> the engine for `platform` (default: JAX's default backend; module
    docstring); any other registered name unchanged.

    Raises:
      ValueError: an unknown name, or no engine for the platform.
    """
    if name != AUTO:
        if name not in ENGINES:
            raise ValueError(f"unknown backend {name!r}; valid: {', '.join(choices())}")
        return name
    if platform is None:
        platform = default_platform()
    fits = [e for e in ENGINES.values() if platform in e.auto]
    for e in sorted(fits, key=lambda e: -e.auto_rank):  # stable: registration order in a rank
        if e.is_auto_available():
            return e.name
    raise ValueError(f"no engine runs on JAX platform {platform!r} (registered: "
                     f"{', '.join(ENGINES)}); give --backend")


def default_platform() -> str:
    """JAX's default platform ('cpu', 'gpu', 'tpu'; imports JAX)."""
    import jax

    return jax.default_backend()
