"""A trained agent's learning curve as a table: at each evaluation of its training, the worst-joint RMS error
after 1 s / the torque reversals per second of each case the training callback scores.

    python experiments/rl/curve.py agents/models/LABEL/randomised/seedN [...]

It reads ``learning_curve.csv`` beside the saved model (written by ``sarf-train``); the cells of every probe
table in ``docs/tried.md`` are the last line of this table (the final agent).
"""

import argparse
import collections
import csv
from pathlib import Path


def curve(directory) -> dict[int, dict]:
    """``{agent steps: {(scenario, start): (error, reversals per second, wall time)}}``."""
    by_steps = collections.defaultdict(dict)
    with open(Path(directory) / "learning_curve.csv", newline="") as f:
        for r in csv.DictReader(f):
            by_steps[int(r["agent_steps"])][(r["scenario"], r["start"])] = (
                float(r["worst_rms_error_after_1s"]),
                float(r["worst_torque_reversals_per_s"]),
                float(r["wall_time_s"]),
            )
    return dict(sorted(by_steps.items()))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directories", nargs="+", metavar="DIR")
    args = parser.parse_args(argv)
    for directory in args.directories:
        print(directory)
        for steps, cases in curve(directory).items():
            wall = next(iter(cases.values()))[2]
            print(
                f"  {steps:>8} {wall:6.0f} s  "
                + "  ".join(f"{s[:5]}/{st[:3]} {e:.2e}/{rev:.0f}" for (s, st), (e, rev, _) in cases.items())
            )


if __name__ == "__main__":
    main()
