"""Provenance sidecar for benchmark and experiment outputs: `<csv stem>.meta.json`.

`write_meta(csv_path, config)` records the run's config, the package versions (read from the
installed distributions, so MuJoCo is not imported just to be named), the git commit (with a
dirty flag; `GIT_COMMIT` in the environment where the tree has no `.git`, e.g. a device copy),
the JAX devices, the host and the command line. With `append=True` the run is added to the runs
already recorded (for CSVs appended to from several machines).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

PACKAGES = ("jax", "jaxlib", "numpy", "scipy", "mujoco", "mujoco-mjx", "opencv-python-headless")


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git(root: Path) -> dict:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, check=True, timeout=10).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                    capture_output=True, text=True, timeout=10).stdout.strip())
        return {"commit": commit, "dirty": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"commit": os.environ.get("GIT_COMMIT", "unknown"), "dirty": None}


def _devices() -> list[str]:
    if "jax" not in sys.modules:  # do not import (or initialise) JAX for a NumPy-only script
        return []
    import jax

    return [f"{d.platform}:{d.device_kind}" for d in jax.devices()]


def meta_path(csv_path: str | os.PathLike) -> Path:
    p = Path(csv_path)
    return p.with_name(p.stem + ".meta.json")


def write_meta(csv_path: str | os.PathLike, config: dict, append: bool = False) -> Path:
    """Write (or, with append, extend) the sidecar of `csv_path`; returns its path."""
    root = Path(__file__).resolve().parent.parent
    run = {
        "time_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "argv": sys.argv,
        "config": config,
        "versions": _versions(),
        "git": _git(root),
        "devices": _devices(),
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
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"csv": Path(csv_path).name, "runs": runs}, indent=2, default=str) + "\n")
    return path


def write_csv(path: str | os.PathLike, rows: list[dict], columns=None, append: bool = False) -> Path:
    """Write `rows` (dicts) as a CSV with a header, or with `append` add them to an existing file
    (header only if the file is new); `columns` defaults to the first row's keys."""
    import csv

    p = Path(path)
    if append and not rows:  # nothing to add: leave the file (and its header) as it is
        return p
    p.parent.mkdir(parents=True, exist_ok=True)
    new = not (append and p.exists() and p.stat().st_size > 0)
    with open(p, "w" if new else "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns or (rows[0] if rows else [])))
        if new:
            w.writeheader()
        w.writerows(rows)
        f.flush()
    return p
