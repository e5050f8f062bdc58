"""Which code produced a file: the git commit of a checkout, and whether its tracked files differ from it.

The training script, the benchmark and the benchmarks' runner stamp their outputs with this. They read it
before the work starts: a run of minutes or hours can outlive HEAD.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

__all__ = ["git_commit"]


def git_commit(root: str | Path) -> tuple[str, bool]:
    """``(short commit, dirty)`` of the checkout at ``root``; ``("unknown", False)`` outside git.

    ``dirty`` is True when tracked files (staged or not) differ from the commit; untracked files do not
    count, so freshly written outputs or models do not make a checkout dirty.
    """
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True)
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                capture_output=True, text=True)
    except OSError:  # no git
        return "unknown", False
    if head.returncode != 0:
        return "unknown", False
    return head.stdout.strip(), bool(status.stdout.strip())
