"""Results written one way: CSV tables (whole or appended) and their provenance sidecar.

Every command, experiment and benchmark writes its tables through this module:

- `write_csv(path, rows, columns, append=False)` writes dict rows with a header, or appends
  them to an existing table (header only when the file is new). A new table is written to a
  temporary name in the same folder and renamed, so a table that exists is complete; an
  appended batch goes in one write and is flushed to disk.
- `write_meta(csv_path, config, append=False)` writes `<csv stem>.meta.json` beside it: the
  run's config, the package versions (read from the installed distributions, so MuJoCo is
  not imported just to be named), the git commit with a dirty flag (`GIT_COMMIT` from the
  environment where it is set, e.g. on the GPU machine's copy of the tree), the JAX devices
  (only if JAX is already imported), the host and the command line. With `append=True` the
  run is added to the runs already recorded (tables appended to from several machines).
- `atomic_output(path)` is a context manager giving a temporary path to write to; on success
  it is renamed to `path`, on any error (or Ctrl-C) it is removed: a half-written output never
  takes the real name.
"""

from __future__ import annotations

import contextlib
import csv
import datetime
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Iterator, Sequence

from mjxgrasp.errors import InputError

PACKAGES = ("jax", "jaxlib", "numpy", "scipy", "mujoco", "mujoco-mjx", "mujoco-warp",
            "warp-lang", "opencv-python-headless", "optax")


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git() -> dict:
    if os.environ.get("GIT_COMMIT"):  # named by whoever copied the tree (the GPU machine's copy)
        return {"commit": os.environ["GIT_COMMIT"], "dirty": None}
    here = Path(__file__).resolve().parent.parent
    for root in (Path.cwd(), here):
        try:
            commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                    text=True, check=True, timeout=10).stdout.strip()
            dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                        cwd=root, capture_output=True, text=True,
                                        timeout=10).stdout.strip())
            return {"commit": commit, "dirty": dirty}
        except (OSError, subprocess.SubprocessError):
            continue
    return {"commit": os.environ.get("GIT_COMMIT", "unknown"), "dirty": None}


def devices() -> list[str]:
    """`platform:device_kind` of every JAX device, or [] when JAX is not imported yet."""
    if "jax" not in sys.modules:  # do not import (or initialise) JAX for a NumPy-only script
        return []
    import jax

    return [f"{d.platform}:{d.device_kind}" for d in jax.devices()]


def meta_path(csv_path: str | os.PathLike) -> Path:
    """`dir/name.csv` -> `dir/name.meta.json`."""
    p = Path(csv_path)
    return p.with_name(p.stem + ".meta.json")


def write_meta(csv_path: str | os.PathLike, config: dict, append: bool = False) -> Path:
    """Write (or, with append, extend) the sidecar of `csv_path` (a table, or any output whose
    name without suffix names the sidecar); returns its path."""
    run = {
        "time_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "argv": sys.argv,
        "config": config,
        "versions": _versions(),
        "git": _git(),
        "devices": devices(),
        "host": {"platform": platform.platform(), "machine": platform.machine(),
                 "cpu_count": os.cpu_count()},
    }
    path = meta_path(csv_path)
    runs = []
    if append and path.exists():
        try:
            runs = json.loads(path.read_text()).get("runs", [])
        except (ValueError, AttributeError):
            runs = []
    runs.append(run)
    text = json.dumps({"output": Path(csv_path).name, "runs": runs}, indent=2, default=str) + "\n"
    with atomic_output(path) as tmp:
        Path(tmp).write_text(text)
    return path


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it to `path` if the block succeeds.

    Raises:
      ValueError: `path` is an existing directory, or its folder cannot be created.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"output {os.fspath(p)!r} is a directory, not a file name")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InputError(f"cannot create the folder of {os.fspath(p)!r}: a file is in the "
                         "way") from None
    tmp = p.with_name(f".{p.name}.tmp{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_csv(path: str | os.PathLike, rows: Sequence[dict], columns=None,
              append: bool = False) -> Path:
    """Write `rows` (dicts) as a CSV with a header, or with `append` add them to an existing file
    (header only if the file is new); `columns` defaults to the first row's keys."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"output {os.fspath(p)!r} is a directory, not a file name")
    if append and not rows:  # nothing to add: leave the file (and its header) as it is
        return p
    fields = list(columns or (rows[0] if rows else []))
    if append and p.exists() and p.stat().st_size > 0:
        with open(p, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=fields).writerows(rows)
            f.flush()
            os.fsync(f.fileno())
        return p
    with atomic_output(p) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
    return p
