"""Learning curves of the trained agents: the evaluation metric against agent steps and training wall time.

Every saved agent has a ``learning_curve.csv`` beside its model (written by :mod:`sarf_gym.rl.training`: the
worst-joint RMS error after 1 s and reversals per second of each evaluation case, every ``--eval-freq``
agent steps). This module gathers them per label and draws one figure per x axis::

    python -m sarf_gym.reporting.learning_curves --models agents/models --out results/figures

writes ``learning_curves_steps.png`` and ``learning_curves_wall.png``: one panel per evaluation case, per
label the median over trained seeds and the band between the best and the worst seed.
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from sarf_gym._utils.validation import description

__all__ = ["load_learning_curves", "learning_curve_figure", "write_learning_curve_figures"]

X_AXES = {"agent_steps": "agent steps", "wall_time_s": "training wall time [s] (evaluations excluded)"}


def load_learning_curves(models_root) -> dict:
    """``{label: {(scenario, start): [(x values per axis, errors) per seed]}}`` from every saved agent with a
    ``learning_curve.csv`` below ``models_root``."""
    from sarf_gym.rl.sb3_agent import load_metadata

    curves: dict = defaultdict(lambda: defaultdict(list))
    for path in sorted(Path(models_root).glob("**/learning_curve.csv")):
        label = load_metadata(path.parent)["label"]
        per_case = defaultdict(lambda: {"agent_steps": [], "wall_time_s": [], "error": []})
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                case = per_case[(row["scenario"], row["start"])]
                case["agent_steps"].append(float(row["agent_steps"]))
                case["wall_time_s"].append(float(row["wall_time_s"]))
                case["error"].append(float(row["worst_rms_error_after_1s"]))
        for case, values in per_case.items():
            curves[label][case].append({key: np.asarray(v) for key, v in values.items()})
    return {label: dict(cases) for label, cases in curves.items()}


def learning_curve_figure(curves: dict, x: str = "agent_steps", styles: dict | None = None):
    """One panel per evaluation case; per label the median over seeds (on the first seed's x grid) and the
    min-max band. A matplotlib Figure (no pyplot). ``styles`` as in
    :func:`sarf_gym.reporting.figures.error_comparison_figure` (default: the labels', sorted)."""
    from matplotlib.figure import Figure

    from sarf_gym.reporting.figures import distinct_styles

    if x not in X_AXES:
        raise ValueError(f"x must be one of {list(X_AXES)}, got {x!r}")
    cases = sorted({case for label in curves.values() for case in label})
    legend_rows = math.ceil(len(curves) / 4)  # the legend below the panels, 4 labels a row
    fig = Figure(figsize=(4.2 * max(len(cases), 1), 3.8 + 0.25 * legend_rows), layout="constrained")
    axes = fig.subplots(1, max(len(cases), 1), squeeze=False)[0]
    styles = distinct_styles(sorted(curves)) if styles is None else styles
    for ax, case in zip(axes, cases):
        for label, per_case in sorted(curves.items()):
            seeds = per_case.get(case)
            if not seeds:
                continue
            n = min(len(s["error"]) for s in seeds)
            grid = np.median(np.stack([s[x][:n] for s in seeds]), axis=0)
            errors = np.stack([s["error"][:n] for s in seeds])
            colour, style = styles[label]
            ax.plot(grid, np.median(errors, axis=0), marker=".", color=colour, ls=style, label=f"{label} ({len(seeds)} seeds)")
            ax.fill_between(grid, errors.min(axis=0), errors.max(axis=0), color=colour, alpha=0.2, linewidth=0)
        ax.set_yscale("log")
        ax.set_title(f"{case[0]}, start {case[1]}", fontsize="medium")
        ax.set_xlabel(X_AXES[x])
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("worst-joint RMS error after 1 s")
    named = {}  # every label once, from whichever panel has it
    for ax in axes:
        named.update(zip(*reversed(ax.get_legend_handles_labels())))
    if named:  # below the panels: inside one it hides the curves it names
        fig.legend(list(named.values()), list(named), loc="outside lower center", ncols=min(len(named), 4), fontsize="small")
    return fig


def write_learning_curve_figures(models_root, out_dir) -> list[Path]:
    """``learning_curves_steps.png`` and ``learning_curves_wall.png`` in ``out_dir``; returns their paths."""
    curves = load_learning_curves(models_root)
    if not curves:
        raise ValueError(f"no learning_curve.csv below {models_root}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for x, name in (("agent_steps", "learning_curves_steps.png"), ("wall_time_s", "learning_curves_wall.png")):
        path = out_dir / name
        learning_curve_figure(curves, x).savefig(path, dpi=110)
        paths.append(path)
    return paths


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--models", default="agents/models")
    parser.add_argument("--out", default="results/figures")
    args = parser.parse_args(argv)
    for path in write_learning_curve_figures(args.models, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
