"""Figures with matplotlib: the paper's Figs. 7-20 for one run, and agent comparisons.

They are built with matplotlib's object API (:class:`matplotlib.figure.Figure`), not pyplot: no backend is
selected, no GUI is touched, and nothing global changes when this module is imported.
"""

from __future__ import annotations

from functools import lru_cache

from matplotlib.figure import Figure

__all__ = ["paper_figures", "summary_figure", "error_comparison_figure", "torque_small_multiples", "comparison_figure"]

JOINT_UNITS = ("rad", "rad", "m")


def _three_panels(title, ylabel):
    fig = Figure(figsize=(7, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    fig.suptitle(title)
    for j, ax in enumerate(axes):
        ax.set_ylabel(f"joint {j + 1} [{ylabel[j] if isinstance(ylabel, tuple) else ylabel}]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    return fig, axes


def paper_figures(traj, label: str) -> dict[str, Figure]:
    """The paper's figures for one run: positions (Figs. 7-9), position errors (10-12), velocity errors
    (13-15), torques (16-18), sliding surfaces (19) and the fuzzy gain K (20)."""
    t = traj.t
    ts = traj.step_times
    figs = {}
    fig, axes = _three_panels(f"Desired and real positions (Figs. 7-9): {label}", JOINT_UNITS)
    for j, ax in enumerate(axes):
        ax.plot(t, traj.q_des[:, j], "k--", lw=1, label="desired")
        ax.plot(t, traj.q[:, j], lw=1.2, label="real")
    axes[0].legend(loc="upper right")
    figs["positions"] = fig
    fig, axes = _three_panels(f"Position errors (Figs. 10-12): {label}", JOINT_UNITS)
    for j, ax in enumerate(axes):
        ax.plot(t, traj.q[:, j] - traj.q_des[:, j], lw=1)
    figs["position_errors"] = fig
    fig, axes = _three_panels(f"Velocity errors (Figs. 13-15): {label}", ("rad/s", "rad/s", "m/s"))
    for j, ax in enumerate(axes):
        ax.plot(t, traj.qd[:, j] - traj.qd_des[:, j], lw=1)
    figs["velocity_errors"] = fig
    fig, axes = _three_panels(f"Control torques (Figs. 16-18): {label}", ("N m", "N m", "N"))
    for j, ax in enumerate(axes):
        ax.plot(ts, traj.torque[:, j], lw=0.8)
    figs["torques"] = fig
    if "s" in traj.telemetry:
        fig, axes = _three_panels(f"Sliding surfaces (Fig. 19): {label}", ("rad/s", "rad/s", "m/s"))
        for j, ax in enumerate(axes):
            ax.plot(ts, traj.telemetry["s"][:, j], lw=0.8)
        figs["sliding_surfaces"] = fig
    if "K" in traj.telemetry:
        fig, axes = _three_panels(f"Switching gain K (Fig. 20): {label}", ("N m", "N m", "N"))
        for j, ax in enumerate(axes):
            ax.plot(ts, traj.telemetry["K"][:, j], lw=0.8)
        figs["gain_K"] = fig
    return figs


#: Line styles cycled with the colours, so that agents stay apart in print and for colour-blind readers.
LINE_STYLES = ("-", "--", "-.", ":")
ENVELOPE = 0.02  # s: |e| is drawn as its running maximum over this window (a log axis has no zero)


def distinct_colours() -> tuple:
    """14 colours that stay apart as thin lines on white: tab10, three dark ones of tab20b (navy, olive,
    plum) and black. A figure shows at most 13 agents in one panel (the classical or the RL ones), so
    each of them has a colour of its own; tab10 alone gave three pairs of RL labels one colour."""
    import matplotlib

    dark = matplotlib.colormaps["tab20b"].colors
    return (*matplotlib.colormaps["tab10"].colors, dark[0], dark[4], dark[16], (0.0, 0.0, 0.0))


def distinct_styles(names) -> dict:
    """A distinct (colour, line style) per name: the 14 :func:`distinct_colours`, then the same colours
    dashed, and so on. The report builds it once from the run's agents, so that an agent looks alike in
    every figure of a run."""
    colours = distinct_colours()
    n = len(colours)
    return {name: (colours[i % n], LINE_STYLES[(i // n) % len(LINE_STYLES)]) for i, name in enumerate(names)}


def _envelope(t, x, window: float = ENVELOPE):
    """Running maximum of ``|x|`` over ``window`` seconds (trailing), per column."""
    import numpy as np

    steps = max(int(round(window / float(t[1] - t[0]))), 1)
    ax = np.abs(np.asarray(x))
    padded = np.concatenate([np.repeat(ax[:1], steps - 1, axis=0), ax])
    windows = np.lib.stride_tricks.sliding_window_view(padded, steps, axis=0)
    return windows.max(axis=-1)


def summary_figure(scores: dict, agents, scenarios, title: str, metric: str = "worst-joint RMS e after 1 s") -> Figure:
    """Dot plot, one panel per scenario, one row per agent: ``scores[(agent, scenario)] = (centre, low,
    high)`` on a log axis; an interval (``low < high``) is drawn as a bar (RL agents across trained seeds)."""
    import numpy as np

    fig = Figure(figsize=(2.0 + 1.75 * len(scenarios), 1.2 + 0.3 * len(agents)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(scenarios), sharey=True, sharex=True))
    fig.suptitle(title)
    rows = np.arange(len(agents))[::-1]
    for ax, scenario in zip(axes, scenarios):
        for y, agent in zip(rows, agents):
            if (agent, scenario) not in scores:
                continue
            centre, low, high = scores[(agent, scenario)]
            if not np.isfinite(centre):
                ax.plot([], [])
                ax.annotate("n/a", (0.98, y), xycoords=("axes fraction", "data"), ha="right", va="center", fontsize=7)
                continue
            interval = high > low
            ax.errorbar(centre, y, xerr=[[centre - low], [high - centre]] if interval else None,
                        fmt="o", ms=4, color="tab:red" if interval else "black", capsize=2 if interval else 0)
        ax.set_xscale("log")
        ax.set_title(scenario, fontsize=9)
        ax.grid(True, which="major", axis="x", alpha=0.3)
        ax.tick_params(axis="x", labelsize=7)
    axes[0].set_yticks(rows, list(agents), fontsize=8)
    axes[0].set_ylim(-0.7, len(agents) - 0.3)
    fig.supxlabel(f"{metric} [rad | m], log scale; black: one run, red: trained seeds (mean, 95 % CI)", fontsize=8)
    return fig


def error_comparison_figure(groups: dict, title: str, styles: dict | None = None) -> Figure:
    """``|e|`` (its running maximum over 20 ms) on a log axis, one column per group of agents
    (``groups = {"classical": {name: traj}, "RL": {...}}``), one row per joint. The axis starts below the
    smallest errors after the first 0.1 s. ``styles`` (name -> (colour, line style), the run's one
    :func:`distinct_styles`) keeps an agent's look the same in every figure; default: per column."""
    import numpy as np

    groups = {g: trajs for g, trajs in groups.items() if trajs}
    fig = Figure(figsize=(5.0 * len(groups) + 0.5, 7.0), layout="constrained")
    axes = fig.subplots(3, len(groups), sharex=True, sharey=True, squeeze=False)
    fig.suptitle(title)
    floor = np.inf
    for col, (group, trajs) in enumerate(groups.items()):
        column_styles = distinct_styles(trajs) if styles is None else styles
        for name, traj in trajs.items():
            envelope = _envelope(traj.t, traj.q - traj.q_des)
            colour, style = column_styles[name]
            for j in range(3):
                axes[j, col].plot(traj.t, envelope[:, j], color=colour, ls=style, lw=1.0, label=name)
            # the lower limit follows the data after the first 0.1 s (at t = 0 a start on the reference has e = 0)
            later = envelope[traj.t >= 0.1]
            if later.size and np.all(np.isfinite(later)):
                floor = min(floor, float(np.percentile(later[later > 0], 1)) if np.any(later > 0) else floor)
        axes[0, col].set_title(f"{group} agents", fontsize=10)
        axes[-1, col].set_xlabel("t [s]")
        axes[-1, col].legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.3), frameon=False)
    for j in range(3):
        axes[j, 0].set_ylabel(f"joint {j + 1}: |e| [{JOINT_UNITS[j]}]")
        for ax in axes[j]:
            ax.set_yscale("log")
            ax.grid(True, which="major", alpha=0.3)
    if np.isfinite(floor):
        axes[0, 0].set_ylim(bottom=0.3 * floor)
    return fig


def torque_small_multiples(trajectories: dict, title: str) -> Figure:
    """One row per agent, one column per joint, the same scale down each column."""
    names = list(trajectories)
    height = 0.4 + 0.85 * len(names)
    # margins in inches, set here: a constrained layout of 3 n axes costs twice the drawing itself. The left
    # one holds the longest name (7 pt, its outline's width) beside the tick labels; the panels keep their width.
    left = max(1.9, max(_label_width_pt(name) for name in names) / 72.0 + 0.65)
    width = 7.1 + left
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=left / width, right=1 - 0.15 / width, top=1 - 0.75 / height, bottom=0.45 / height,
                        wspace=0.22, hspace=0.3)
    axes = fig.subplots(len(names), 3, sharex=True, sharey="col", squeeze=False)
    fig.suptitle(title, y=1 - 0.1 / height, va="top")
    for row, name in enumerate(names):
        traj = trajectories[name]
        for j in range(3):
            axes[row, j].plot(traj.step_times, traj.torque[:, j], lw=0.5, color="tab:blue")
            axes[row, j].grid(True, alpha=0.3)
            axes[row, j].tick_params(labelsize=6)
        axes[row, 0].set_ylabel(name, fontsize=7, rotation=0, ha="right", va="center")
    for j, unit in enumerate(("N m", "N m", "N")):
        axes[0, j].set_title(f"joint {j + 1} torque [{unit}]", fontsize=9)
        axes[-1, j].set_xlabel("t [s]")
    return fig


@lru_cache(maxsize=256)
def _label_width_pt(name: str) -> float:
    """The width in points of ``name``'s outline at 7 pt. Kept per process: an outline costs about 30 ms,
    and the same names label every torque figure of a run."""
    from matplotlib.textpath import TextPath

    return TextPath((0, 0), name, size=7).get_extents().width


def comparison_figure(trajectories: dict, quantity: str, title: str) -> Figure:
    """Position errors (``quantity="error"``) or torques (``"torque"``) of several agents on one scenario."""
    if quantity == "error":
        return error_comparison_figure({"all": trajectories}, title)
    if quantity == "torque":
        return torque_small_multiples(trajectories, title)
    raise ValueError(f"quantity must be 'error' or 'torque', got {quantity!r}")
