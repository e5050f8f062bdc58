"""The benchmark, the project's main job: every agent, every scenario, both starts, into ``results/``.

    python baselines/evaluate.py                       # everything, into results/
    python baselines/evaluate.py --agents pd rbf-fuzzy-vsc --scenarios paper-disturbed --no-figures --out /tmp/r

A thin entry point: the benchmark is :mod:`sarf_gym.evaluation.cli` (installed as ``sarf-evaluate``), run
with this checkout as its root (``agents/models``, ``results``). It writes ``results/`` and nothing else
(the docs are built from those files). A partial selection (``--agents``, ``--scenarios``...) needs its
own ``--out``: it would replace the full set.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sarf_gym.evaluation import cli

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    return cli.main(argv, root=ROOT, prog="python baselines/evaluate.py", full_set=True)


if __name__ == "__main__":
    sys.exit(main())
