"""Argument checks shared by the commands: every check runs before any work is done.

Each raises `mjxgrasp.errors.InputError` (`MissingInput` for a missing file) with one line
naming the argument, the file and the problem; `mjxgrasp.cli` prints it and exits with status
2 (and only for that error type: anything else is a bug, shown with its traceback).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from mjxgrasp.errors import InputError, MissingInput
from mjxgrasp.log import say  # noqa: F401  (the commands' status line)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pdf", ".svg")


def input_file(flag: str, path: str) -> str:
    """`path` must be an existing regular file."""
    if not os.path.exists(path):
        raise MissingInput(f"{flag} {path!r}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{flag} {path!r} is a directory, not a file")
    return path


def _writable_folder(flag: str, path: str, folder: Path) -> None:
    """Create and remove a temporary file in `folder`: the only honest test (`os.access` says
    yes to root on read-only filesystems such as /sys, and knows nothing of full disks)."""
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".mjxgrasp-probe-", dir=folder)
    except OSError as e:
        raise InputError(f"{flag} {path!r}: cannot write in folder {str(folder)!r} "
                         f"({e.strerror or e})") from None
    os.close(fd)
    os.remove(probe)


def output_file(flag: str, path: str, suffixes: tuple[str, ...] | None = None) -> str:
    """`path` must be writable as a file: not a directory, its folder existing and writable
    (a temporary file is created and removed there), and (when `suffixes` is given) one of
    those file types. Call it before any work, for every output flag."""
    p = Path(path)
    if not str(path):
        raise InputError(f"{flag}: empty file name")
    if p.is_dir():
        raise InputError(f"{flag} {path!r} is a directory, not a file name")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise InputError(f"{flag} {path!r}: the file type must be one of {', '.join(suffixes)}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise InputError(f"{flag} {path!r}: folder {str(parent)!r} {what}")
    _writable_folder(flag, path, parent)
    return path


def output_dir(flag: str, path: str) -> Path:
    """`path` must be a writable directory, or creatable as one: not an existing file, its
    nearest existing ancestor a directory in which a file can be created (tried, as in
    `output_file`). Nothing is created; call it before any work."""
    if not str(path):
        raise InputError(f"{flag}: empty folder name")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{flag} {path!r} is an existing file, not a directory")
    for folder in (p, *p.parents):
        if folder.exists():
            if not folder.is_dir():
                raise InputError(f"{flag} {path!r}: {str(folder)!r} is a file, not a directory")
            _writable_folder(flag, path, folder)
            break
    return p


SEED_HELP = "scene seed (clutter layout; pose jitter of the fixed scenes for seed > 0)"


def add_scene_arguments(parser, *, required: bool = False, default: str | None = None,
                        help: str | None = "scene name (see `mjxgrasp scenes`)",
                        seed_help: str = SEED_HELP, scene: bool = True) -> None:
    """--scene (unless `scene` is False) and --seed, the same in every command."""
    if scene:
        kw = {"required": True} if required else {"default": default}
        parser.add_argument("--scene", help=help, **kw)
    parser.add_argument("--seed", type=int, default=0, help=seed_help)


def add_engine_argument(parser, *, help_prefix: str = "physics engine: ") -> None:
    """--backend: a registered engine or 'auto' (`mjxgrasp.sim.engines`), default auto."""
    from mjxgrasp.sim import engines

    parser.add_argument("--backend", choices=engines.choices(), default="auto",
                        help=help_prefix + engines.help_text())


def add_override_argument(parser, help: str) -> None:
    """--set NAME=VALUE (repeatable): overrides of a config's fields (`config.parse_sets`)."""
    parser.add_argument("--set", action="append", metavar="NAME=VALUE", default=[], help=help)


def add_source_arguments(parser, what: str = "") -> None:
    """--scene/--seed or --left/--right/--calib: a rendered scene or a user's calibrated pair."""
    add_scene_arguments(parser, help=f"render this scene (see `mjxgrasp scenes`; or a scene "
                        f"file FILE.yaml){what}", seed_help="scene seed (default 0)")
    parser.add_argument("--left", metavar="L.png", help="left image of your own stereo pair")
    parser.add_argument("--right", metavar="R.png", help="right image of your own stereo pair")
    parser.add_argument("--calib", metavar="C.yaml", help="OpenCV YAML calibration of the pair")


def check_source(args) -> None:
    """Exactly one source: --scene, or all of --left, --right, --calib (existing files)."""
    own = [a for a in ("left", "right", "calib") if getattr(args, a)]
    if args.scene and own:
        raise InputError("give either --scene or --left/--right/--calib, not both")
    if not args.scene:
        if len(own) != 3:
            missing = [f"--{a}" for a in ("left", "right", "calib") if not getattr(args, a)]
            raise InputError(f"own images need --left, --right and --calib (missing "
                             f"{', '.join(missing)}), or use --scene")
        for a in ("left", "right", "calib"):
            input_file(f"--{a}", getattr(args, a))


def at_least(flag: str, value, minimum):
    """`value` (may be None: the default) must be >= `minimum`."""
    if value is not None and value < minimum:
        raise InputError(f"{flag} must be >= {minimum}, got {value}")
    return value


def image_size(flag: str, text: str, largest: int = 4096) -> tuple[int, int]:
    """'WxH' -> (w, h), each in [16, largest] (the offscreen framebuffer's practical range)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"{flag} must be WxH, e.g. 640x480, got {text!r}") from None
    if not (16 <= w <= largest and 16 <= h <= largest):
        raise InputError(f"{flag} {text!r}: width and height must be in 16..{largest} px")
    return w, h


PROGRESS_ENV = "MJXGRASP_PROGRESS"  # 1: always show the stage bars, 0: never; unset: a terminal


class Stages:
    """A long command's progress through its stages: one tqdm bar on stderr whose text names
    the stage running and how many there are ("[3/7] stereo contour matching", or
    "attempt 2/10: executing" with `unit`), with the time elapsed.

    Shown on a terminal only (tqdm's own rule), and cleared when done (or on an error, so a
    failing command still ends with its one error line); `MJXGRASP_PROGRESS=1` shows it
    everywhere (a log), `=0` nowhere. Use as a context manager; `stage(text)` starts the next
    stage (the previous one is done), `write(line)` prints a line to stdout above the bar.
    """

    def __init__(self, total: int, unit: str = ""):
        from tqdm import tqdm

        self.total, self.n, self.unit = int(total), 0, unit
        disable = {"1": False, "0": True}.get(os.environ.get(PROGRESS_ENV, "").strip())
        self._bar = tqdm(total=self.total, file=sys.stderr, disable=disable, leave=False,
                         bar_format="{desc} [{elapsed}]")

    def stage(self, text: str, k: int | None = None) -> None:
        """Start stage `k` (1-based; default: the next one) described by `text`."""
        k = self.n + 1 if k is None else int(k)
        self._bar.update(max(0, k - 1 - self._bar.n))
        self.n = k
        head = f"{self.unit} {k}/{self.total}:" if self.unit else f"[{k}/{self.total}]"
        self._bar.set_description_str(f"{head} {text}")

    def note(self, text: str) -> None:
        """Say what runs between stages (imports, loading), without counting a stage."""
        self._bar.set_description_str(text)

    def write(self, line: str) -> None:
        """`line` on stdout, flushed, without tearing the bar."""
        self._bar.write(line, file=sys.stdout)
        sys.stdout.flush()

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> "Stages":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, with the command's own word on what was kept (`mjxgrasp.cli` prints it)."""
