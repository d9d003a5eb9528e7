"""`--cluster ADDRESS` / `--workers N`: the grasps of `evaluate` and `run` on a Dask cluster.

The flags, their checks (one line naming the flag, before any work) and the client's lifetime;
the work itself is `mjxgrasp.cluster`.
"""

from __future__ import annotations

import argparse
import contextlib

from mjxgrasp.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("cluster (Dask distributed; MuJoCo C on the workers)")
    g.add_argument("--cluster", metavar="ADDRESS",
                   help="run the grasps on the workers of the Dask scheduler at ADDRESS "
                        "(tcp://host:8786; `dask scheduler`, dask-jobqueue), chunk by chunk, "
                        "one C thread each (evaluate: --nthread); needs "
                        "`pip install 'mjxgrasp[cluster]'`")
    g.add_argument("--workers", type=int, metavar="N",
                   help="start a local Dask cluster of N worker processes for this command")
    g.add_argument("--cluster-timeout", type=float, default=30.0, metavar="S",
                   help="seconds to wait for the scheduler and for its first worker (default 30)")


def wanted(args) -> bool:
    return args.cluster is not None or args.workers is not None


def check(args, backend: str) -> None:
    """The cluster flags make sense together and `distributed` is there (InputError)."""
    if args.cluster is not None and args.workers is not None:
        raise InputError("give --cluster ADDRESS or --workers N, not both")
    flag = "--cluster" if args.cluster is not None else "--workers"
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if not args.cluster_timeout > 0:
        raise InputError(f"--cluster-timeout must be > 0 s, got {args.cluster_timeout}")
    if backend not in ("auto", "c"):
        raise InputError(f"{flag} runs MuJoCo C on the workers: use --backend c or auto, "
                         f"not {backend}")
    if getattr(args, "distributed", False):
        raise InputError(f"{flag} and --distributed are two ways to spread the work: give one")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError(f"{flag} needs Dask's 'distributed' package: "
                         "pip install 'mjxgrasp[cluster]'") from None


@contextlib.contextmanager
def client(args):
    """The `distributed.Client` of --cluster or --workers (InputError naming the flag when no
    scheduler or worker answers within --cluster-timeout)."""
    from mjxgrasp import cluster
    from mjxgrasp.commands._common import say

    flag = f"--cluster {args.cluster}" if args.cluster is not None else f"--workers {args.workers}"
    if args.workers is not None:
        say(f"starting a local Dask cluster of {args.workers} worker processes ...")
    with contextlib.ExitStack() as stack:
        try:
            c = stack.enter_context(cluster.connect(args.cluster, workers=args.workers,
                                                    timeout=args.cluster_timeout))
        except (ConnectionError, ValueError) as e:
            raise InputError(f"{flag}: {e}") from None
        say(f"Dask cluster at {c.scheduler.address}: {len(c.nthreads())} worker(s)")
        yield c


@contextlib.contextmanager
def runner(args, cfg):
    """`evaluate`'s `ClusterRunner` of --scene/--seed/--chunk/--nthread/--early-exit, the
    flags checked first; None without --cluster and --workers."""
    from mjxgrasp import cluster

    if not wanted(args):
        yield None
        return
    check(args, args.backend)
    with client(args) as c:
        yield cluster.ClusterRunner(c, args.scene, cfg, args.seed,
                                    chunk=args.chunk or cluster.CHUNK, nthread=args.nthread or 1,
                                    early_exit=args.early_exit)
