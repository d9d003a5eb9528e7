"""Where the report's results come from and which code drew it.

`provenance(res)` gives the page's first paragraph and its last line: the commit that the
results say computed them (the last run in `table1.meta.json`: its command, commit and dirty
flag), the git commit that holds the three tables as they are read (or that they have
uncommitted changes, or are not in git), and the commit of the code that drew the page (with a
note when `mjxgrasp/` has uncommitted changes). `tracked_files` lets `mjxgrasp report` refuse
to overwrite files tracked by git unless asked (`--force`); `scripts/erg_report.sh`
regenerates the committed report.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from mjxgrasp.report.tables import REQUIRED_FILES, Results

CODE_DIR = Path(__file__).resolve().parent.parent  # mjxgrasp/, whose state the page names

def _git(cwd: Path, *args: str) -> str | None:
    """`git args` in `cwd` (stdout, stripped), None where git or the repository is missing."""
    import subprocess

    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def tracked_files(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Those of `paths` (existing files) that git tracks, in the repository they lie in."""
    out = []
    for p in map(Path, paths):
        if p.is_file() and _git(p.resolve().parent, "ls-files", "--error-unmatch", "--",
                                p.name) is not None:
            out.append(p)
    return out


def provenance(res: Results) -> tuple[str, str]:
    """(where the results come from, which code drew the page): plain text (module
    docstring)."""
    runs = (res.meta or {}).get("runs") or []
    if runs:
        run, git = runs[-1], runs[-1].get("git") or {}
        commit = str(git.get("commit") or "unknown")[:10]
        dirty = {True: " with uncommitted changes", None: " (dirty state unknown)"}.get(
            git.get("dirty"), "")
        made = (f"Computed by {' '.join(map(str, run.get('argv') or ['?']))} at commit "
                f"{commit}{dirty}, {run.get('time_utc', '?')} (table1.meta.json, last of "
                f"{len(runs)} run(s)).")
    else:
        made = "No table1.meta.json: which commit computed them is unknown."
    names = list(REQUIRED_FILES)
    root = res.root.resolve()
    if _git(root, "ls-files", "--error-unmatch", "--", *names) is None:
        held = "The tables are not (all) in a git repository."
    elif _git(root, "status", "--porcelain", "--untracked-files=no", "--", *names):
        held = "The tables have uncommitted changes."
    else:
        c = _git(root, "log", "-1", "--format=%h %cs", "--", *names) or "? ?"
        held = f"The tables as committed in {c.split()[0]} ({c.split()[-1]})."
    code = CODE_DIR
    head = _git(code, "rev-parse", "--short=10", "HEAD")
    if head is None:
        drawn = f"code commit {os.environ.get('GIT_COMMIT', 'unknown')} (no git repository)"
    else:
        changed = _git(code, "status", "--porcelain", "--untracked-files=no", "--", ".")
        drawn = f"code at commit {head}" + (" with uncommitted changes in mjxgrasp/"
                                            if changed else "")
    return f"{made} {held}", drawn
