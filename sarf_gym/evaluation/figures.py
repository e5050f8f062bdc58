"""Figures with matplotlib: the paper's Figs. 7-20 for one run, and agent comparisons.

They are built with matplotlib's object API (:class:`matplotlib.figure.Figure`), not pyplot: no backend is
selected, no GUI is touched, and nothing global changes when this module is imported.
"""

from __future__ import annotations

from matplotlib.figure import Figure

__all__ = ["paper_figures", "comparison_figure"]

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


def comparison_figure(trajectories: dict, quantity: str, title: str) -> Figure:
    """Position errors (``quantity="error"``, symlog scale) or torques of several agents on one scenario."""
    units = JOINT_UNITS if quantity == "error" else ("N m", "N m", "N")
    fig, axes = _three_panels(title, units)
    for name, traj in trajectories.items():
        for j, ax in enumerate(axes):
            if quantity == "error":
                ax.plot(traj.t, traj.q[:, j] - traj.q_des[:, j], lw=0.9, label=name)
            else:
                ax.plot(traj.step_times, traj.torque[:, j], lw=0.7, label=name)
    if quantity == "error":
        for ax in axes:
            ax.set_yscale("symlog", linthresh=1e-3)
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    return fig
