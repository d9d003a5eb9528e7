"""The `mjxgrasp` command: one subcommand per pipeline stage, plus `run` for the whole job.

Each subcommand lives in `mjxgrasp/commands/<name>.py` and exposes `HELP` (one line),
`add_arguments(parser)` and `run(args) -> int`. Command modules import the heavy libraries
(JAX, MuJoCo, OpenCV) inside `run`, so `mjxgrasp --help` stays fast.

Exit status: 0 done; 2 bad input (`mjxgrasp.errors.InputError`: one line on stderr naming the
argument or file and the problem, no traceback); 130 interrupted (Ctrl-C); 1 anything else, a
bug of the package, shown with its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback

# Order is the order of the pipeline, and the order shown by --help.
COMMANDS = ("run", "scenes", "primitives", "hypotheses", "evaluate", "show", "report", "export",
            "ivc", "ivc-train", "reflex")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mjxgrasp",
        description="Stereo primitives -> grasp hypotheses -> batched grasp execution in MuJoCo MJX.",
    )
    from mjxgrasp import __version__

    parser.add_argument("--version", action="version", version=f"mjxgrasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = f"mjxgrasp.commands.{name.replace('-', '_')}"
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:  # a stage not built yet must not break the others
            if e.name != module:
                raise
            continue
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "_run"):
        parser.print_help()
        return 2
    from mjxgrasp.commands._common import Interrupted
    from mjxgrasp.errors import InputError

    try:
        return int(args._run(args) or 0)
    except InputError as e:
        # Bad input is reported as one clear line, not a traceback. Only `InputError`: any
        # other exception is the package's own bug, shown with its traceback (exit 1).
        print(f"mjxgrasp {args.command}: error: {e}", file=sys.stderr)
        return 2
    except Interrupted as e:
        print(f"mjxgrasp {args.command}: {e}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(f"mjxgrasp {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Exception:
        traceback.print_exc()
        print(f"mjxgrasp {args.command}: internal error: the traceback above is a bug in "
              "mjxgrasp, not a problem with your input; please report it", file=sys.stderr)
        return 1


def entry() -> None:
    """The console script (and `python -m mjxgrasp.cli`): `main`, then the exit.

    After an interrupt the process ends at once (`os._exit(130)`, streams flushed, worker
    processes terminated), without the interpreter's teardown: with JAX's compiler threads,
    MuJoCo's rollout threads or an EGL context still alive, that teardown crashed (SIGSEGV) in
    about one Ctrl-C out of ten. By then every output is complete or absent (`atomic_output`,
    the resumable files' fsynced rows), so nothing is lost by skipping it.
    """
    code = main()
    if code == 130:
        import multiprocessing

        for child in multiprocessing.active_children():
            child.terminate()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    entry()
