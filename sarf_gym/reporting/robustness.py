"""The robustness battery's result set (``results/robustness/``), built from its rows alone: ``metrics.csv``
(the main job's columns plus ``axis`` and ``level``), ``summary.md`` (the robustness scores and, per axis, each
agent's success rate and error quartiles per level), ``figures/{axis}.png`` (error and success against
the level, classical and RL agents apart) and ``figures/overview.png`` (agents x axes).

The same rows give the same bytes, however the episodes ran (:mod:`sarf_gym.evaluation.battery` has the
scores; these functions only lay them out).
"""

from __future__ import annotations

import csv
import io

import numpy as np

from sarf_gym.evaluation.battery import (
    ERROR_BAND,
    HORIZON,
    OVERALL,
    REVERSAL_RATE,
    level_scores,
    outcomes,
    robustness_scores,
)
from sarf_gym.reporting.report import CSV_COLUMNS, run_jobs

__all__ = [
    "BATTERY_COLUMNS",
    "battery_csv",
    "summary_markdown",
    "axis_figure",
    "overview_figure",
    "battery_files",
    "ERROR_CEILING",
]

BATTERY_COLUMNS = [*CSV_COLUMNS, "axis", "level"]
#: Errors above this (rad | m), and diverged episodes, are drawn at it: the figure's ceiling.
ERROR_CEILING = 10.0


def battery_csv(rows) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(BATTERY_COLUMNS)
    writer.writerows((a, s, st, seed, j, m, repr(v), ts, axis, repr(level)) for a, s, st, seed, j, m, v, ts, axis, level in rows)
    return buf.getvalue()


def _score_cell(score) -> str:
    if score.runs == 1:
        return f"{score.value:.2f}"
    return f"{score.value:.2f} [{score.low:.2f}, {score.high:.2f}]"


def _label(agent: str, runs: int) -> str:
    return agent if runs <= 1 else f"{agent} ({runs} trained seeds)"


def _score_table(scores, agents, axes) -> list[str]:
    lines = [
        "| agent | " + " | ".join(axis.name for axis in axes) + f" | {OVERALL} |",
        "|---|" + "---:|" * (len(axes) + 1),
    ]
    for agent in agents:
        if (agent, OVERALL) not in scores:
            continue
        cells = [_score_cell(scores[(agent, axis.name)]) for axis in axes] + [f"**{_score_cell(scores[(agent, OVERALL)])}**"]
        lines.append(f"| {_label(agent, scores[(agent, OVERALL)].runs)} | " + " | ".join(cells) + " |")
    return lines


def _level_cell(score) -> str:
    return f"{100 * score.success:.0f} % · {score.median:.2g} [{score.q1:.2g}, {score.q3:.2g}]"


def _axis_table(levels, scores, agents, axis) -> list[str]:
    head = " | ".join(f"{level:g} {axis.unit}" for level in axis.levels)
    lines = [f"### {axis.title} (`{axis.name}`)", "", f"| agent | {head} |", "|---|" + "---:|" * len(axis.levels)]
    for agent in agents:
        if (agent, axis.name, axis.nominal) not in levels:
            continue
        cells = [_level_cell(levels[(agent, axis.name, level)]) for level in axis.levels]
        lines.append(f"| {_label(agent, scores[(agent, OVERALL)].runs)} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def summary_markdown(levels, scores, axes, agents, provenance: str, size: str) -> str:
    """``summary.md``: the thresholds, the robustness scores (agents x axes and overall, ``scores`` of
    :func:`~sarf_gym.evaluation.battery.robustness_scores`) and per axis each agent's success rate and error
    quartiles at every level (``levels`` of :func:`~sarf_gym.evaluation.battery.level_scores`)."""
    lines = [
        "# Robustness battery",
        "",
        provenance,
        "",
        f"{size}. Each level runs every agent on the held-out references from both starts, {HORIZON:g} s each, "
        "one thing changed from `paper-disturbed`. An episode succeeds when it does not diverge, its worst-joint "
        f"RMS error after 1 s is at most {ERROR_BAND:g} rad (m) and its worst-joint significant torque reversals "
        f"are at most {REVERSAL_RATE:g} per second; definitions in `sarf_gym/evaluation/battery.py`.",
        "",
        "## Robustness scores",
        "",
        "The area under each axis's success curve over its level index, normalised to [0, 1] (1: every episode of "
        "every level succeeds); overall: the mean over the axes. RL labels: the interquartile mean over their "
        "trained seeds with its 95 % stratified-bootstrap interval (rliable).",
        "",
        *_score_table(scores, agents, axes),
        "",
        "## Per axis and level",
        "",
        "Each cell: the share of the episodes that succeed · the median [first, third quartile] of the worst-joint "
        "RMS error after 1 s (rad | m; a diverged episode counts as inf), over the references, starts and "
        "trained seeds.",
        "",
    ]
    for axis in axes:
        lines += _axis_table(levels, scores, agents, axis)
    return "\n".join(lines)


def _level_curves(levels, agent, axis):
    """``(median, q1, q3, success)`` of ``agent`` along ``axis``, errors clipped to :data:`ERROR_CEILING`."""
    found = [levels[(agent, axis.name, level)] for level in axis.levels]
    clip = lambda values: np.minimum(np.array(values, dtype=float), ERROR_CEILING)  # noqa: E731
    return (
        clip([s.median for s in found]),
        clip([s.q1 for s in found]),
        clip([s.q3 for s in found]),
        np.array([s.success for s in found]),
    )


def axis_figure(levels, axis, groups: dict, styles: dict):
    """Error (median and quartile band, log scale) and success rate against ``axis``'s levels, one line per
    agent, one column per group of agents (``{"classical": [...], "RL": [...]}``)."""
    from matplotlib.figure import Figure

    groups = {name: agents for name, agents in groups.items() if agents}
    fig = Figure(figsize=(5.2 * len(groups) + 0.8, 6.4), layout="constrained")
    axes = fig.subplots(2, len(groups), sharex=True, sharey="row", squeeze=False, height_ratios=(2.2, 1.0))
    fig.suptitle(f"Robustness: {axis.title}")
    x = np.arange(len(axis.levels))
    for col, (group, agents) in enumerate(groups.items()):
        error_ax, success_ax = axes[0, col], axes[1, col]
        for agent in agents:
            colour, style = styles[agent]
            median, q1, q3, success = _level_curves(levels, agent, axis)
            error_ax.plot(x, median, color=colour, ls=style, marker="o", ms=3, lw=1.2, label=agent)
            error_ax.fill_between(x, q1, q3, color=colour, alpha=0.08, linewidth=0)
            success_ax.plot(x, success, color=colour, ls=style, marker="o", ms=3, lw=1.2)
        error_ax.axhline(ERROR_BAND, color="black", ls=":", lw=0.9)
        error_ax.set_title(f"{group} agents", fontsize=10)
        error_ax.set_yscale("log")
        error_ax.grid(True, which="major", alpha=0.3)
        success_ax.set_ylim(-0.05, 1.05)
        success_ax.grid(True, alpha=0.3)
        success_ax.set_xticks(x, [f"{level:g}" for level in axis.levels])
        success_ax.set_xlabel(f"{axis.name} [{axis.unit}]")
        success_ax.legend(*error_ax.get_legend_handles_labels(), fontsize=7, ncol=2, loc="upper center",
                          bbox_to_anchor=(0.5, -0.38), frameon=False)  # fmt: skip
    axes[0, 0].set_ylabel(f"worst-joint RMS e after 1 s [rad | m]\nmedian, quartiles; dotted: the band {ERROR_BAND:g}")
    axes[0, 0].set_ylim(top=2 * ERROR_CEILING)
    axes[1, 0].set_ylabel("success rate")
    return fig


def overview_figure(scores, groups: dict, axes):
    """Agents x axes (and overall): each cell the robustness score (an RL label's IQM over its seeds), as a
    colour from 0 (red) to 1 (green) and as a number; classical agents above the line, RL labels below."""
    from matplotlib.figure import Figure

    agents = [agent for members in groups.values() for agent in members if (agent, OVERALL) in scores]
    columns = [axis.name for axis in axes] + [OVERALL]
    values = np.array([[scores[(agent, column)].value for column in columns] for agent in agents])
    fig = Figure(figsize=(3.2 + 0.78 * len(columns), 1.6 + 0.36 * len(agents)), layout="constrained")
    ax = fig.add_subplot()
    image = ax.imshow(values, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    for (row, col), value in np.ndenumerate(values):
        ax.text(
            col,
            row,
            f"{value:.2f}",
            ha="center",
            va="center",
            fontsize=7,
            color="white" if value < 0.15 else "black",  # the darkest reds
            fontweight="bold" if col == len(axes) else None,
        )
    ax.set_xticks(range(len(columns)), columns, rotation=35, ha="right", fontsize=8)
    labels = [agent if scores[(agent, OVERALL)].runs == 1 else f"{agent} (IQM)" for agent in agents]
    ax.set_yticks(range(len(agents)), labels, fontsize=8)
    ax.axvline(len(axes) - 0.5, color="black", lw=1.5)
    classical = sum(1 for agent in groups.get("classical", ()) if (agent, OVERALL) in scores)
    if 0 < classical < len(agents):
        ax.axhline(classical - 0.5, color="black", lw=1.5)
    ax.set_title("Robustness score per axis (area under the success curve, 0-1)", fontsize=10)
    fig.colorbar(image, ax=ax, shrink=0.8, label="robustness score")
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def axis_png(levels, axis, groups, styles) -> dict[str, bytes]:
    return {f"figures/{axis.name}.png": _png(axis_figure(levels, axis, groups, styles))}


def overview_png(scores, groups, axes) -> dict[str, bytes]:
    return {"figures/overview.png": _png(overview_figure(scores, groups, axes))}


def battery_files(rows, axes, groups: dict, provenance: str, size: str, figures: bool = True, workers: int = 1):
    """Every file of the battery's set, by path relative to its directory; ``groups`` the agents as
    ``{"classical": [...], "RL": [...]}``, in table order. The figures are drawn in ``workers`` processes."""
    from sarf_gym.reporting.figures import distinct_styles

    agents = [agent for members in groups.values() for agent in members]
    results = outcomes(rows)
    levels, scores = level_scores(results), robustness_scores(results, axes)
    files = {
        "metrics.csv": battery_csv(rows).encode(),
        "summary.md": summary_markdown(levels, scores, axes, agents, provenance, size).encode(),
    }
    if figures:
        styles = distinct_styles(agents)
        jobs = [(overview_png, (scores, groups, axes))] + [(axis_png, (levels, axis, groups, styles)) for axis in axes]
        files.update(run_jobs(jobs, workers))
    return files
