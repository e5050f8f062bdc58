"""A learning curve as a table: worst-joint RMS error after 1 s / torque reversals per second per case.
python notes/reach/curve.py agents/models/LABEL/randomised/seedN [...]"""
import collections
import csv
import sys
from pathlib import Path

for directory in sys.argv[1:]:
    rows = list(csv.DictReader(open(Path(directory) / "learning_curve.csv")))
    by_steps = collections.defaultdict(dict)
    for r in rows:
        by_steps[int(r["agent_steps"])][(r["scenario"], r["start"])] = (
            float(r["worst_rms_error_after_1s"]), float(r["worst_torque_reversals_per_s"]), float(r["wall_time_s"]))
    print(directory)
    for steps, cases in sorted(by_steps.items()):
        wall = next(iter(cases.values()))[2]
        print(f"  {steps:>8} {wall:6.0f} s  " + "  ".join(f"{s[:5]}/{st[:3]} {e:.2e}/{rev:.0f}"
                                                       for (s, st), (e, rev, _) in cases.items()))
