"""Errors in what the user gave: the one kind `mjxgrasp.cli` reports as one line (exit 2).

- `InputError(ValueError)`: an argument, a file, a setting or a name the user gave cannot be
  used; its message is one line naming it and the problem. Raised where input is validated:
  the commands' argument checks (`mjxgrasp.commands._common`), the readers of user files
  (grasp CSVs, primitive sets, grasp datasets, result files, calibrations, models, scene
  files), the look-ups of user-given names (scenes, cues, settings).
- `MissingInput(InputError, FileNotFoundError)`: a file the user named does not exist (still a
  `FileNotFoundError` for callers that catch that).
- `user_input()`: a context manager that turns a `ValueError` or `OSError` raised inside its
  block into an `InputError` with the same message, for a block that does nothing but read
  and check a user's file through code that raises plain `ValueError` (another module's
  parser, a third-party reader).

Anything else that escapes a command is a bug of the package (or of its environment): the
command line shows its traceback and exits with status 1, never "bad input". A library
function's own argument checks (shapes, ranges of arrays the package builds) stay
`ValueError`: reached from a command, they are such a bug.
"""

from __future__ import annotations

import contextlib
from typing import Iterator


class InputError(ValueError):
    """Bad user input: one line naming the argument or file and the problem."""


class MissingInput(InputError, FileNotFoundError):
    """A file the user named does not exist."""


@contextlib.contextmanager
def user_input(prefix: str = "") -> Iterator[None]:
    """Re-raise a `ValueError` / `OSError` of the block as an `InputError` (`MissingInput` for
    a missing file), its message prefixed by `prefix` (e.g. "--check my.yaml: ")."""
    try:
        yield
    except InputError:
        raise
    except FileNotFoundError as e:
        raise MissingInput(prefix + _text(e)) from None
    except (ValueError, OSError) as e:
        raise InputError(prefix + _text(e)) from None


def _text(e: BaseException) -> str:
    if isinstance(e, OSError) and e.strerror and e.filename is not None:
        return f"{e.filename}: {e.strerror}"
    return str(e)
