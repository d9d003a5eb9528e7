"""Every `.npz` file of the package, written and read one way: arrays plus a JSON header.

A model or archive file (the grasp-point SVM, the ranking model, the full-run and regroup
archives, reflex episodes, the IVC patch datasets and outcome labels, the mesh decomposition
cache, the experiments' caches) is one `.npz` with

  header   () str, a JSON object: "format" (what the file is, e.g. "mjxgrasp.ivc.svm"),
           "version" (of that format) and whatever else its reader needs (configs, metadata,
           the scene it came from: small values, not arrays)
  <name>   the arrays, one per key; no object arrays (nothing is pickled, on either side)

`write(path, arrays, header)` writes it to a temporary name beside `path` and renames it
(`results.atomic_output`): a file that exists is complete, an interrupted write leaves the old
one. `read(path, what)` gives (arrays, header) and `check(path, header, fmt, versions, what)`
refuses another format or version; every error is one ValueError that names the file.

Interchange files are the exception: a primitive set (`mjxgrasp.io`) and a grasp dataset
(`mjxgrasp.report.grasp_dataset`) have documented key layouts that other programs write and
read, so they carry no header (`write(..., header=None)`) and their readers validate every key
(`load` is the one `np.load` under all of them).

Files written before this module wrote them all (issue 20) stay readable: the SVM, the
ranking model, reflex episodes, patch datasets and outcome labels had this header already;
the full-run archives (results/erg/full/), the regroup archives (results/erg/variation/regroup/)
and the mesh cache kept their metadata in 0-d arrays, which `read(..., legacy=names)` moves into
the header; the held-gap and learned-ranking caches (results/sim/held_gap/,
results/erg/ranking_data/) had no header (`read` gives {}). tests/test_npzfile.py reads every
committed `.npz` through `read`.
"""

from __future__ import annotations

import json
import os
import pathlib
import zipfile
from collections.abc import Mapping, Sequence

import numpy as np

from mjxgrasp.errors import InputError

HEADER = "header"  # the key of the JSON header


def write(path: str | os.PathLike, arrays: Mapping, header: Mapping | None, *,
          compress: bool = True) -> pathlib.Path:
    """Write `arrays` and `header` as one `.npz` at `path`, atomically (module docstring).

    Args:
      path: the file (its name is kept as given: numpy appends no ".npz").
      arrays: {key: array-like}; no object arrays, no key "header" (but in an interchange
        file, whose keys are its layout's).
      header: JSON-able dict with "format" and "version"; None only for an interchange file.
      compress: zip-deflate the arrays (`np.savez_compressed`).
    Returns:
      the path.
    Raises:
      ValueError: an object array, the key "header" among the arrays, a header without
        format and version or not JSON-able; nothing is written then.
    """
    from mjxgrasp.results import atomic_output

    path = pathlib.Path(path)
    data = {str(k): np.asarray(v) for k, v in arrays.items()}
    if header is not None and HEADER in data:
        raise ValueError(f"{path}: {HEADER!r} is the header's key, not an array's")
    obj = [k for k, v in data.items() if v.dtype == object]
    if obj:
        raise ValueError(f"{path}: object arrays {obj} would be pickled; store numbers or str")
    if header is not None:
        if "format" not in header or "version" not in header:
            raise ValueError(f"{path}: a header needs 'format' and 'version'")
        try:
            data[HEADER] = np.array(json.dumps(dict(header)))
        except TypeError as e:
            raise ValueError(f"{path}: header is not JSON-able ({e})") from None
    save = np.savez_compressed if compress else np.savez
    with atomic_output(path) as tmp, open(tmp, "wb") as f:
        save(f, **data)
    return path


def load(path: str | os.PathLike) -> dict:
    """{key: array} of every array of the `.npz` at `path`, nothing unpickled.

    Raises:
      ValueError: the file is missing, not an `.npz` (zip of arrays), truncated, or holds
        object arrays; the message is numpy's reason, without the file name (the callers
        name the file and what it should be).
    """
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz of named arrays")
        with z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise ValueError(str(e)) from None
    except ValueError as e:
        raise ValueError(str(e).replace("allow_pickle=False", "object arrays are refused")
                         ) from None


def read(path: str | os.PathLike, what: str, *, legacy: Sequence[str] = ()
         ) -> tuple[dict, dict]:
    """(arrays, header) of a file of `write`, or of a file written before it.

    Args:
      path: the file.
      what: what it should hold, for the messages ("a ranking model").
      legacy: names of 0-d arrays that files without a header carry their metadata in; in
        such a file they are taken out of the arrays and into the header (as Python scalars).
    Returns:
      arrays: {key: array}, without the header.
      header: the JSON header; for a file without one, the `legacy` values found ({} if none).
    Raises:
      ValueError: naming the file, when it cannot be read or its header is not a JSON object.
    """
    path = pathlib.Path(path)
    try:
        arrays = load(path)
    except ValueError as e:
        raise InputError(f"{path}: not {what} ({e})") from None
    if HEADER in arrays:
        try:
            header = json.loads(str(arrays.pop(HEADER)))
        except (json.JSONDecodeError, TypeError):
            header = None
        if not isinstance(header, dict):
            raise InputError(f"{path}: its header is not a JSON object; not {what}")
        return arrays, header
    header = {k: arrays.pop(k).item() for k in legacy if k in arrays and arrays[k].ndim == 0}
    return arrays, header


def check(path: str | os.PathLike, header: Mapping, fmt: str, versions, what: str) -> None:
    """Refuse a file whose header is not of format `fmt` at one of `versions` (an int or a
    tuple of ints), with one line naming the file, what it holds and what is read.

    Raises:
      ValueError: no header, another format, or another version.
    """
    versions = (versions,) if isinstance(versions, int) else tuple(versions)
    if "format" not in header:
        raise InputError(f"{path}: no header (format, version); not {what}")
    got, ver = header.get("format"), header.get("version")
    if got != fmt or ver not in versions:
        want = " or ".join(map(str, versions))
        raise InputError(f"{path}: format {got!r} version {ver!r}; {what} is format {fmt!r} "
                         f"version {want}")
