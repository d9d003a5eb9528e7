"""Model files: NumPy `.npz` arrays with a JSON `header` (format, version, metadata).

The grasp-point SVM (`ivc.svm`) and the hypothesis ranking model (`erg.ranking`) are stored
this way (no pickle); each checks its own format, version and array shapes after `read`.
"""

from __future__ import annotations

import json
import os
import pathlib


def read(path: str | os.PathLike, what: str, fmt: str) -> tuple[dict, dict]:
    """(arrays, header) of a model file.

    Args:
      path: the file.
      what: what it should hold, for the message ("a ranking model").
      fmt: the format it should be, for the message ("an mjxgrasp.ivc.svm").
    Raises:
      ValueError: naming the file, when it cannot be read as an `.npz` or has no JSON header.
    """
    import numpy as np

    path = pathlib.Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            files = dict(z)
    except (OSError, ValueError, EOFError) as e:
        raise ValueError(f"{path}: cannot read {what} ({e})") from None
    try:
        header = json.loads(str(files["header"]))
    except (KeyError, json.JSONDecodeError, TypeError):
        raise ValueError(f"{path}: no valid JSON header; not {fmt} file") from None
    return files, header
