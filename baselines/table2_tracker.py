"""Why an a-priori or a-posteriori Table 2 cannot tell a tracker from a learner.

    python baselines/table2_tracker.py [--scenario paper-disturbed]

Runs rbf-fuzzy-vsc with the paper's GAP-EKF settings and R = 1e-8 and prints its Table 2 with the
a-priori, a-posteriori and frozen columns, and the floor that the 3 sin 3t term puts under any F(q')
(:func:`sarf_gym.evaluation.table2.tracker_report`).
"""

from __future__ import annotations

import argparse
import sys

from sarf_gym._utils.validation import description
from sarf_gym.evaluation.table2 import tracker_report
from sarf_gym.tasks.scenarios import scenario_names


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--scenario", default="paper-disturbed", choices=scenario_names())
    args = parser.parse_args(argv)
    print(tracker_report(args.scenario))
    return 0


if __name__ == "__main__":
    sys.exit(main())
