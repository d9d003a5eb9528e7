"""The one status line of the package: `say`.

Commands, pipelines, experiments and benchmarks report progress with `say` ("wrote ...",
progress notes): on stderr by default, so stdout carries data; above a progress bar when tqdm
is in use (tqdm's `write`, which keeps the bar intact).
"""

from __future__ import annotations

import sys


def say(message: str, file=None) -> None:
    """Print the status line `message` on `file` (default: stderr), flushed; through tqdm's
    `write` when tqdm is imported (a bar may be shown)."""
    file = sys.stderr if file is None else file
    if "tqdm" in sys.modules:
        from tqdm import tqdm

        tqdm.write(message, file=file)
        file.flush()
    else:
        print(message, file=file, flush=True)
