"""The paper's Table 2 (per-second MSE of the M, C and F networks over the 5 s), measured three ways.

- **a priori**: the error on each new sample before the network learns it (``telemetry["prior_mse"]``).
  This is what an online training log shows, and what the paper seems to report.
- **a posteriori**: the error on the same sample just after the update (``telemetry["posterior_mse"]``).
- **frozen**: the networks as they are at the end of the run, scored on the kept samples of the run
  (:meth:`~sarf_gym.agents.rbf_fuzzy_vsc.RbfFuzzyVscAgent.frozen_errors`): what they have learned.

A tracker (a network whose nearest neuron follows its target) scores small a-priori and tiny a-posteriori
errors and a large frozen one; only the frozen column tells it from a learner. :func:`tracker_report`
shows it: a one-neuron GAP-EKF with R = 1e-8 prints paper-like a-priori and a-posteriori values while its
frozen score stays orders of magnitude worse. :func:`wobble_floor` is the floor that the 3 sin 3t term in
F puts under any estimate of F from q'.

Averaging convention: each sample's squared error is averaged over the entries the network learns
(M11, M12, M22, M33; C11, C12, C21; F1, F2, F3), in physical units, then averaged over the samples of
each second ``[k - 1, k)``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PAPER_TABLE2",
    "NETWORKS",
    "COLUMNS",
    "UNITS",
    "per_second_mse",
    "table2_rows",
    "table2_markdown",
    "table2_header",
    "frozen_scores",
    "frozen_markdown",
    "FROZEN_FROM",
    "wobble_floor",
    "tracker_report",
    "TRACKER_NETWORK",
]

NETWORKS = ("M", "C", "F")
#: measured columns per network, in table order
COLUMNS = ("a_priori", "a_posteriori", "frozen")
#: units of the squared errors (M33 is a mass, kg^2; F3 and C's joint-3 entries are forces, N^2)
UNITS = {"M": "kg^2 m^4", "C": "kg^2 m^4 / s^2", "F": "N^2 m^2"}

#: The paper's Table 2: second -> {scenario: (M, C, F)}. Its header says "without disturbances and
#: uncertainties" twice; the text makes the second block the disturbed case. It states neither units nor
#: averaging.
PAPER_TABLE2 = {
    "paper-nominal": {
        1: (5.41e-6, 4.53e-8, 1.16e-16),
        2: (6.27e-8, 4.45e-8, 2.22e-17),
        3: (2.49e-8, 7.92e-8, 8.88e-17),
        4: (1.56e-8, 3.33e-8, 3.05e-17),
        5: (2.85e-8, 9.74e-8, 8.72e-17),
    },
    "paper-disturbed": {
        1: (2.62e-5, 9.21e-8, 3.88e-15),
        2: (3.54e-7, 6.55e-8, 3.29e-16),
        3: (4.02e-7, 8.22e-8, 1.24e-16),
        4: (8.23e-7, 5.36e-8, 5.86e-16),
        5: (5.14e-7, 1.94e-7, 2.11e-16),
    },
}


def per_second_mse(t, squared_errors, seconds: int = 5) -> np.ndarray:
    """Mean of ``squared_errors`` over each second ``[k - 1, k)``, k = 1..seconds (NaN where empty).

    ``squared_errors`` may be shorter than ``t``: it then belongs to the last samples (a bounded window
    of kept samples ends with the episode)."""
    t = np.asarray(t)
    values = np.asarray(squared_errors, dtype=float)
    t = t[len(t) - len(values) :]
    out = np.full(seconds, np.nan)
    for k in range(seconds):
        window = (t >= k) & (t < k + 1) & np.isfinite(values)
        if window.any():
            out[k] = values[window].mean()
    return out


def table2_rows(trajectories: dict) -> list[dict]:
    """Rows ``{scenario, second, network, paper, a_priori, a_posteriori, frozen}`` from ``{scenario:
    Trajectory}`` of runs of an agent with privileged training (its telemetry and ``frozen_mse``)."""
    rows = []
    for scenario, traj in trajectories.items():
        t = traj.step_times
        for i, net in enumerate(NETWORKS):
            columns = {
                "a_priori": per_second_mse(t, traj.telemetry["prior_mse"][net]),
                "a_posteriori": per_second_mse(t, traj.telemetry["posterior_mse"][net]),
                "frozen": per_second_mse(t, traj.extras["frozen_mse"][net]),
            }
            for k in range(5):
                rows.append(
                    {
                        "scenario": scenario,
                        "second": k + 1,
                        "network": net,
                        "paper": PAPER_TABLE2.get(scenario, {}).get(k + 1, (np.nan,) * 3)[i],
                        **{c: float(v[k]) for c, v in columns.items()},
                    }
                )
    return rows


def table2_header() -> str:
    """The units and averaging convention, for the head of a Table 2."""
    units = ", ".join(f"{n}: {u}" for n, u in UNITS.items())
    return (
        "Per-second mean squared error of each network, physical units (" + units + "; M33 in kg^2, the "
        "joint-3 entries of F in N^2); each sample's squared error is the mean over the entries the network "
        "learns (M11, M12, M22, M33; C11, C12, C21; F1-F3), then averaged over the samples of second "
        "[k-1, k). **a priori**: the sample before the update; **a posteriori**: the same sample after it; "
        "**frozen**: the networks as at the end of the run, scored on the run's samples. The paper's "
        "column states neither units nor averaging."
    )


def table2_markdown(rows: list[dict]) -> str:
    """One table per scenario: seconds down; paper, a priori, a posteriori, frozen for M, C, F across."""
    labels = {"paper": "paper", "a_priori": "a priori", "a_posteriori": "a posteriori", "frozen": "frozen"}
    lines = []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        lines += [
            f"**{scenario}**",
            "",
            "| s | " + " | ".join(f"{n} {labels[c]}" for n in NETWORKS for c in labels) + " |",
            "|---|" + "---:|" * (len(labels) * len(NETWORKS)),
        ]
        for second in range(1, 6):
            cells = []
            for net in NETWORKS:
                (row,) = [r for r in rows if r["scenario"] == scenario and r["second"] == second and r["network"] == net]
                cells += [f"{row[c]:.2e}" for c in labels]
            lines.append(f"| {second} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


#: The frozen score is taken over the samples from this time, s: after 1 s only q2 in [1, 2] has been seen
#: (the reference starts at 1 and rises), so the first meaningful frozen score is after 2 s.
FROZEN_FROM = 2.0


def frozen_scores(traj, t0: float = FROZEN_FROM) -> dict[str, dict[str, float]]:
    """``{network: {"frozen", "a_priori", "ratio"}}``: the networks as at the end of the run and the a-priori
    errors, both averaged over the kept samples with ``t >= t0`` (physical units, mean over the entries)."""
    t = traj.step_times
    out = {}
    for net, frozen in traj.extras["frozen_mse"].items():
        times = t[len(t) - len(frozen) :]
        prior = np.asarray(traj.telemetry["prior_mse"][net])[len(t) - len(frozen) :]
        keep = times >= t0
        f, p = float(np.mean(frozen[keep])), float(np.mean(prior[keep]))
        out[net] = {"frozen": f, "a_priori": p, "ratio": f / p if p > 0 else float("nan")}
    return out


def frozen_markdown(runs: dict) -> str:
    """One row per ``(agent, scenario)`` of ``runs`` (``{(agent, scenario): Trajectory}``): frozen and a-priori
    scores after :data:`FROZEN_FROM` of M, C, F (and G if learned), and frozen / a priori."""
    lines = [
        f"Frozen at the end of the run and scored on its samples from t = {FROZEN_FROM:g} s, next to the "
        "a-priori error on the same samples (physical units, mean over the learned entries; "
        "frozen / a priori < 1: the network learned the map; >> 1: it followed its targets).",
        "",
        "| agent | scenario | " + " | ".join(f"{n} frozen | {n} a priori | {n} ratio" for n in NETWORKS) + " |",
        "|---|---|" + "---:|" * (3 * len(NETWORKS)),
    ]
    for (agent, scenario), traj in runs.items():
        scores = frozen_scores(traj)
        cells = [
            f"{scores[n][c]:.2e}" if c != "ratio" else f"{scores[n][c]:.3g}"
            for n in NETWORKS
            for c in ("frozen", "a_priori", "ratio")
        ]
        lines.append(f"| {agent} | {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def wobble_floor(t, qd, amplitude: float = 3.0, frequency: float = 3.0, bins: int = 400) -> tuple[float, float]:
    """Two floors under the squared error of any estimate of F from q' alone, when F's target holds the
    wobble ``w = amplitude sin(frequency t)`` (N m): ``(mean w^2, mean (w - E[w | q'])^2)``.

    The first is the error of any F(q') that does not correlate with the wobble (4.65 over the paper's 5 s);
    the second that of the best function of q' along this run: the wobble's mean over the samples that
    share a value of q' (``bins`` quantile bins of joint 1's q', which all joints share on the reference)."""
    t = np.asarray(t, dtype=float)
    w = amplitude * np.sin(frequency * t)
    v = np.asarray(qd, dtype=float)[:, 0]
    edges = np.quantile(v, np.linspace(0, 1, bins + 1))
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, bins - 1)
    mean_in_bin = np.bincount(idx, w, bins) / np.maximum(np.bincount(idx, minlength=bins), 1)
    return float(np.mean(w * w)), float(np.mean((w - mean_in_bin[idx]) ** 2))


#: The tracker of :func:`tracker_report`: the paper's GAP-EKF settings (no departure) with R = 1e-8.
TRACKER_NETWORK = {"r": 1e-8}


def tracker_report(scenario: str = "paper-disturbed") -> str:
    """Run ``rbf-fuzzy-vsc`` with the paper's GAP-EKF settings and R = 1e-8 (nominal G, no blending: the
    controller as the paper describes it) from the reference start, and return its Table 2 and the
    wobble floor as markdown. The networks end with one or two neurons that follow their targets: the
    a-priori and a-posteriori columns look like the paper's, the frozen one shows nothing was learned."""
    from sarf_gym import agents
    from sarf_gym.agents.rbf_fuzzy_vsc import PAPER_NETWORK
    from sarf_gym.evaluation.rollout import make_eval_env, rollout

    env = make_eval_env(scenario, 0, "reference")
    agent = agents.make("rbf-fuzzy-vsc", env, network={**PAPER_NETWORK, **TRACKER_NETWORK}, learn_gravity=False, bumpless=False)
    traj = rollout(env, agent, 0)
    env.close()
    sizes = ", ".join(f"{name} {net.n_neurons}" for name, net in agent.networks.items())
    t = traj.step_times
    mean_sq, best = wobble_floor(
        t, traj.qd[:-1], env.unwrapped.plant.friction_disturbance, env.unwrapped.plant.friction_disturbance_frequency
    )
    return "\n".join(
        [
            f"A GAP-EKF tracker: rbf-fuzzy-vsc with the paper's settings and R = 1e-8, {scenario}, reference start "
            f"(neurons at the end: {sizes}).",
            "",
            table2_header(),
            "",
            table2_markdown(table2_rows({scenario: traj})),
            f"The 3 sin 3t term in F's target puts a floor under any F(q'): its mean square over the run is "
            f"{mean_sq:.2f} (N m)^2, and the best function of q' along this run (the wobble's mean at each q') "
            f"still leaves {best:.2f}.",
            "",
        ]
    )
