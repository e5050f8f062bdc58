"""Run every benchmark once and rewrite ``benchmarks/README.md`` with the figures, machine and command.

    python benchmarks/run_all.py            # full sizes, a few minutes
    python benchmarks/run_all.py --out -    # print the table instead of writing the README

A thin entry point: the runner is :mod:`sarf_gym.benchmarks.run_all` (installed as ``sarf-bench``), run with
this checkout as its root (``benchmarks/README.md``, the commit measured).
"""

import sys
from pathlib import Path

from sarf_gym.benchmarks.run_all import main

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    sys.exit(main(root=ROOT, prog="python benchmarks/run_all.py"))
