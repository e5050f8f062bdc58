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
            ax.errorbar(
                centre,
                y,
                xerr=[[centre - low], [high - centre]] if interval else None,
                fmt="o",
                ms=4,
                color="tab:red" if interval else "black",
                capsize=2 if interval else 0,
            )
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
    """One band per agent, one column per joint, the same scale down each column.

    The bands of a column are drawn in one axes, each shifted by a fixed pitch, with its own tick labels
    and grid: the same picture as 3 n axes of their own (one scale per column), at a fraction of the cost.
    matplotlib spent 2.9 of a figure's 4 s creating and drawing the ticks of 78 axes (26 agents)."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, MaxNLocator

    names = list(trajectories)
    height = 0.4 + 0.85 * len(names)
    left = _torque_margin(names)
    width = 7.1 + left
    fig = Figure(figsize=(width, height))
    # margins in inches, set here: a constrained layout costs more than the drawing itself
    fig.subplots_adjust(left=left / width, right=1 - 0.15 / width, top=1 - 0.75 / height, bottom=0.45 / height, wspace=0.22)
    axes = fig.subplots(1, 3, sharex=True)
    fig.suptitle(title, y=1 - 0.1 / height, va="top")
    for j, (ax, unit) in enumerate(zip(axes, ("N m", "N m", "N"))):
        low, high = _column_limits([trajectories[name].torque[:, j] for name in names])
        pitch = (high - low) * BAND_PITCH
        ticks = [v for v in MaxNLocator(nbins=2, steps=[1, 2, 2.5, 5, 10]).tick_values(low, high) if low <= v <= high]
        positions, labels = [], []
        for row, name in enumerate(names):
            offset = -row * pitch
            traj = trajectories[name]
            ax.plot(traj.step_times, traj.torque[:, j] + offset, lw=0.5, color="tab:blue")
            positions += [v + offset for v in ticks]
            labels += [f"{v:g}" for v in ticks]
            if row:  # the gap between two bands, as between two panels
                ax.axhspan(offset + high, offset + high + pitch - (high - low), color="white", zorder=1.8, lw=0)
                ax.axhline(offset + high, color="black", lw=0.8, zorder=2.5)
                ax.axhline(offset + high + pitch - (high - low), color="black", lw=0.8, zorder=2.5)
            if j == 0:
                ax.annotate(
                    name,
                    (0.0, offset + 0.5 * (low + high)),
                    xycoords=ax.get_yaxis_transform(),
                    xytext=(-TORQUE_NAME_PAD, 0),
                    textcoords="offset points",
                    ha="right",
                    va="center",
                    fontsize=7,
                )
        ax.yaxis.set_major_locator(FixedLocator(positions))
        ax.yaxis.set_major_formatter(FixedFormatter(labels))
        ax.set_ylim(low - (len(names) - 1) * pitch, high)
        ax.tick_params(labelsize=6)
        ax.grid(True, alpha=0.3)
        ax.set_title(f"joint {j + 1} torque [{unit}]", fontsize=9)
        ax.set_xlabel("t [s]")
    return fig


#: the pitch of the bands, in band heights: a band and the gap below it
BAND_PITCH = 1.3
#: points between the axis and a band's name: the tick labels (6 pt) and their ticks
TORQUE_NAME_PAD = 28.0


def _column_limits(columns) -> tuple[float, float]:
    """The y-limits one axes shared by these signals would take: their range and matplotlib's 5 % margins."""
    import numpy as np

    finite = [c[np.isfinite(c)] for c in columns]
    finite = [c for c in finite if c.size]
    low = min(float(c.min()) for c in finite) if finite else -1.0
    high = max(float(c.max()) for c in finite) if finite else 1.0
    if high - low <= 0:
        low, high = low - 1.0, high + 1.0
    margin = 0.05 * (high - low)
    return low - margin, high + margin


def _torque_margin(names) -> float:
    """The figure's left margin in inches: the longest name (7 pt, its outline's width) beside the tick labels."""
    return max(1.9, max(_label_width_pt(name) for name in names) / 72.0 + (TORQUE_NAME_PAD + 12.0) / 72.0)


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
