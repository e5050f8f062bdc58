"""Which code produced a file: the git commit of a checkout, and whether its tracked files differ from it.

The training script, the benchmark and the benchmarks' runner stamp their outputs with this. They read it
before the work starts: a run of minutes or hours can outlive HEAD.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["git_commit", "commit_label", "machine", "cpu_features", "stamp"]


def git_commit(root: str | Path) -> tuple[str, bool]:
    """``(short commit, dirty)`` of the checkout at ``root``; ``("unknown", False)`` outside git.

    ``dirty`` is True when tracked files (staged or not) differ from the commit; untracked files do not
    count, so freshly written outputs or models do not make a checkout dirty.
    """
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True)
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True, text=True
        )
    except OSError:  # no git
        return "unknown", False
    if head.returncode != 0:
        return "unknown", False
    return head.stdout.strip(), bool(status.stdout.strip())


def commit_label(commit: str, dirty: bool) -> str:
    """``commit``, with ``-dirty`` when the checkout differed from it (as metadata records it)."""
    return commit + ("-dirty" if dirty else "")


def cpu_model() -> str:
    """The processor's name (``/proc/cpuinfo``'s model name on Linux, else ``platform.processor()``), or
    "unknown CPU". Part of what a run reproduces on: numpy's BLAS picks kernels by CPU, and their last bits
    differ between CPUs (README, "The measured training signal")."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def cpu_features() -> str:
    """What numpy dispatches to on this CPU and the OpenBLAS kernel asked for, e.g. ``numpy SIMD X86_V2 +
    X86_V3 X86_V4 AVX512_ICL; OPENBLAS_CORETYPE Haswell``. The agents' numbers do not depend on either
    (``tests/reliability/test_cpu_independence.py``); the timing figures do."""
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    enabled = [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]
    blas = os.environ.get("OPENBLAS_CORETYPE") or "auto"
    return f"numpy SIMD {' '.join(__cpu_baseline__[-1:])} + {' '.join(enabled) or 'none'}; OPENBLAS_CORETYPE {blas}"


def machine() -> str:
    """``x86_64 (AMD EPYC), 2 CPUs, Python 3.11.7, Linux``: what a figure was measured on."""
    return f"{platform.machine()} ({cpu_model()}), {os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()}"


def stamp(verb: str, command: str, commit: str, dirty: bool) -> str:
    """The sentence outputs open with: ``{verb} by `command` on DATE, commit C; machine: ...``."""
    return (
        f"{verb} by `{command}` on {dt.date.today().isoformat()}, commit {commit}"
        f"{' (with uncommitted changes)' if dirty else ''}; machine: {machine()}; CPU features: {cpu_features()}."
    )
