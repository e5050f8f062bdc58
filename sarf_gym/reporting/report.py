"""The benchmark's output files, built from its rows and trajectories: ``metrics.csv``, ``summary.md``,
``table2.md`` and the figures, and the one function that writes them.

Everything here is a pure function of what the run produced, so that the same episodes give the same bytes
however they were run.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from sarf_gym._utils.provenance import stamp
from sarf_gym.evaluation import transaction
from sarf_gym.evaluation.rollout import RANDOM_SCENARIOS
from sarf_gym.evaluation.table2 import frozen_markdown, table2_header, table2_markdown, table2_rows
from sarf_gym.reporting.gains import gains_markdown, learning_gains

__all__ = [
    "HEADLINE",
    "CSV_COLUMNS",
    "metrics_csv",
    "mean_and_ci",
    "summary_tables",
    "summary_markdown",
    "summary_file",
    "table2_file",
    "table2_inputs",
    "table2_files",
    "gains_file",
    "provenance_line",
    "figure_files",
    "figure_jobs",
    "run_jobs",
    "animation_files",
    "animation_runs",
    "best_rl_agent",
    "worst_by_train_seed",
    "write_outputs",
    "output_problem",
    "TABLE2_BEGIN",
    "TABLE2_AGENTS",
]

output_problem = transaction.output_problem

CSV_COLUMNS = ["agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed"]
HEADLINE = [
    ("rms_error_after_1s", "RMS e after 1 s", ".2e"),
    ("max_error_after_1s", "max abs e after 1 s", ".2e"),
    ("settling_time", "settling (1e-2) [s]", ".3f"),
    ("torque_tv_per_s", "torque TV [/s]", ".3g"),
    ("torque_significant_reversals_per_s", "significant reversals [/s]", ".3g"),
    ("max_torque_step_after_50ms", "largest step after 50 ms [N m]", ".3g"),
    ("torque_hf_share", "torque > 5 Hz", ".1e"),
    ("saturation_share", "at limit", ".3f"),
    ("compute_time_per_step_us", "compute [us/step]", ".3g"),
]
#: The line of ``table2.md`` after which the tables start (the README step copies what follows).
TABLE2_BEGIN = "<!-- tables -->"


def metrics_csv(rows) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows((a, s, st, seed, j, m, repr(v), ts) for a, s, st, seed, j, m, v, ts in rows)
    return buf.getvalue()


def mean_and_ci(values) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t; 0 for one value)."""
    from scipy import stats

    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float(values.mean()), 0.0
    half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values))
    return float(values.mean()), float(half)


def _cell(worst: np.ndarray, fmt: str) -> str:
    if np.any(np.isnan(worst)):
        return "n/a"
    if len(worst) == 1:
        return format(worst[0], fmt)
    if not np.all(np.isfinite(worst)):  # e.g. a settling time that never came
        finite = worst[np.isfinite(worst)]
        if finite.size == 0:
            return "inf"
        return f"inf in {worst.size - finite.size}/{worst.size} (others {format(finite.mean(), fmt)})"
    mean, half = mean_and_ci(worst)
    return f"{format(mean, fmt)} ± {format(half, fmt)}"


def summary_tables(rows, agents, scenarios, starts, seeds) -> str:
    """Per scenario and start: one row per agent, worst joint (max over joints) of the mean over seeds;
    for trained agents, the mean over trained seeds of that, with a 95 % confidence interval."""
    values = {}
    for agent, scenario, start, _seed, joint, metric, value, train_seed in rows:
        values.setdefault((agent, scenario, start, metric, train_seed), {}).setdefault(joint, []).append(value)
    lines = []
    for scenario in scenarios:
        for start in starts:
            n_seeds = len(seeds) if scenario in RANDOM_SCENARIOS else 1
            lines += [
                f"#### {scenario}, start {start} ({n_seeds} seed{'s' if n_seeds > 1 else ''}; worst joint)",
                "",
                "| agent | " + " | ".join(h for _, h, _ in HEADLINE) + " |",
                "|---|" + "---:|" * len(HEADLINE),
            ]
            for agent in agents:
                train_seeds = sorted({k[4] for k in values if k[0] == agent and k[1] == scenario and k[2] == start})
                cells = [
                    _cell(
                        np.asarray(
                            [
                                max(np.mean(values[(agent, scenario, start, metric, ts)][j]) for j in (1, 2, 3))
                                for ts in train_seeds
                            ]
                        ),
                        fmt,
                    )
                    for metric, _, fmt in HEADLINE
                ]
                label = agent if len(train_seeds) <= 1 else f"{agent} ({len(train_seeds)} trained seeds)"
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines)


def summary_markdown(rows, agents, scenarios, starts, seeds, provenance: str) -> str:
    return "\n".join(
        [
            "# Benchmark summary",
            "",
            provenance,
            "",
            "Worst joint of each metric, mean over seeds; definitions in `sarf_gym/evaluation/metrics.py`.",
            "",
            summary_tables(rows, agents, scenarios, starts, seeds),
        ]
    )


#: the agents whose networks Table 2 shows: the paper's learner and the jointly least-squares one
TABLE2_AGENTS = ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-ls")


def table2_file(kept, provenance: str, tracker: str | None = None) -> str | None:
    """``table2.md``: per agent of :data:`TABLE2_AGENTS`, the three-column Table 2 of its runs of the two paper
    scenarios from the reference start, the frozen scores of every privileged learning agent, and (if given)
    the tracker report of :func:`~sarf_gym.evaluation.table2.tracker_report`."""
    sections = []
    for agent in TABLE2_AGENTS:
        runs = {s: kept[(agent, s, "reference")] for s in ("paper-nominal", "paper-disturbed") if (agent, s, "reference") in kept}
        if runs:
            sections += [f"### {agent}", "", table2_markdown(table2_rows(runs))]
    if not sections:
        return None
    frozen = {
        (a, s): traj
        for (a, s, start), traj in kept.items()
        if start == "reference" and "frozen_mse" in traj.extras and traj.extras["frozen_mse"]
    }
    body = [
        "# Table 2 reproduced",
        "",
        provenance,
        "",
        table2_header(),
        "",
        TABLE2_BEGIN,
        *sections,
        "### Frozen scores",
        "",
        frozen_markdown(frozen),
    ]
    if tracker is not None:
        body += ["### Why the paper's columns cannot tell learning from tracking", "", tracker]
    return "\n".join(body)


def table2_inputs(kept) -> dict:
    """The kept trajectories :func:`table2_file` reads (runs from the reference start): what a job drawing
    it in another process needs to be sent, not every trajectory of the run."""
    return {
        key: traj
        for key, traj in kept.items()
        if key[2] == "reference" and (key[0] in TABLE2_AGENTS or ("frozen_mse" in traj.extras and traj.extras["frozen_mse"]))
    }


def table2_files(kept, provenance: str, tracker_scenario: str | None = None) -> dict[str, bytes]:
    """``{"table2.md": bytes}`` (nothing without a Table 2 agent's run), with the tracker report of
    ``tracker_scenario`` (:func:`~sarf_gym.evaluation.table2.tracker_report`: one more episode) if given."""
    tracker = None
    if tracker_scenario is not None:
        from sarf_gym.evaluation.table2 import tracker_report

        tracker = tracker_report(tracker_scenario)
    table2 = table2_file(kept, provenance, tracker)
    return {} if table2 is None else {"table2.md": table2.encode()}


def summary_file(rows, agents, scenarios, starts, seeds, provenance: str) -> dict[str, bytes]:
    """``{"summary.md": bytes}``: :func:`summary_markdown` as a job of :func:`run_jobs`."""
    return {"summary.md": summary_markdown(rows, agents, scenarios, starts, seeds, provenance).encode()}


def gains_file(rows, provenance: str) -> str | None:
    """``gains.md``: per scenario and start, each learning agent against the same law on the nominal model."""
    gains = learning_gains(rows)
    if not gains:
        return None
    return "\n".join(["# What learning buys", "", provenance, "", gains_markdown(gains)])


def provenance_line(command: str, commit: str, dirty: bool) -> str:
    return stamp("Generated", command, commit, dirty)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def worst_by_train_seed(rows, metric: str) -> dict:
    """``{(agent, scenario, start): [worst joint of the mean over seeds, per trained seed]}``."""
    values = {}
    for agent, scenario, start, _seed, joint, name, value, train_seed in rows:
        if name == metric:
            values.setdefault((agent, scenario, start), {}).setdefault(train_seed, {}).setdefault(joint, []).append(value)
    return {
        key: [max(np.mean(joints[j]) for j in joints) for _, joints in sorted(by_seed.items())] for key, by_seed in values.items()
    }


def _centre_and_interval(values) -> tuple[float, float, float]:
    values = np.asarray(values, dtype=float)
    if len(values) == 1 or not np.all(np.isfinite(values)):
        centre = float(values[0]) if len(values) == 1 else float("nan")
        return centre, centre, centre
    mean, half = mean_and_ci(values)
    return mean, max(mean - half, float(values.min()) * 0.5), mean + half


def best_rl_agent(rows, rl_names, scenario: str = "paper-disturbed") -> str | None:
    """The RL label with the lowest mean worst-joint RMS error after 1 s on ``scenario`` (both starts)."""
    worst = worst_by_train_seed(rows, "rms_error_after_1s")
    scores = {name: [v for (a, s, _), vals in worst.items() if a == name and s == scenario for v in vals] for name in rl_names}
    # a label without runs of the scenario has no score (a run of other scenarios only), not a NaN mean
    means = {name: np.mean(values) for name, values in scores.items() if values}
    finite = {name: m for name, m in means.items() if np.isfinite(m)}
    return min(finite, key=finite.get) if finite else None


def figure_jobs(kept, rows, agents, scenarios, starts, rl_names=(), pure_rl_names=None) -> list[tuple]:
    """The figures of :func:`figure_files` as independent ``(function, args)`` jobs, each function returning
    ``{path: bytes}`` from its arguments alone (so a job draws the same bytes in any process). The longest
    come first (a comparison's 78 torque panels take about 4 s, a summary 2 s), so that no worker is left
    with a long job while the others have finished."""
    from sarf_gym.reporting.figures import distinct_styles

    styles = distinct_styles(agents)
    comparisons, paper, summaries = [], [], []
    for scenario in scenarios:
        for start in starts:
            group = {a: kept[(a, scenario, start)] for a in agents if (a, scenario, start) in kept}
            if len(group) >= 2:
                comparisons.append((comparison_pngs, (scenario, start, group, [a for a in group if a in rl_names], styles)))
    runs = animation_runs(kept, rows, rl_names if pure_rl_names is None else pure_rl_names)
    animation = [(animation_gif, (runs,))] if runs else []
    for scenario in ("paper-nominal", "paper-disturbed"):
        for start in starts:
            if ("rbf-fuzzy-vsc", scenario, start) in kept:
                paper.append((paper_pngs, (scenario, start, kept[("rbf-fuzzy-vsc", scenario, start)])))
    worst = worst_by_train_seed(rows, "rms_error_after_1s")
    for start in starts:
        scores = {(a, s): _centre_and_interval(worst[(a, s, start)]) for a in agents for s in scenarios if (a, s, start) in worst}
        summaries.append((summary_png, (start, scores, agents, scenarios)))
    return comparisons + animation + paper + summaries


def figure_files(kept, rows, agents, scenarios, starts, rl_names=(), pure_rl_names=None, workers: int = 1) -> dict[str, bytes]:
    """The summary figure per start, the paper's figures for rbf-fuzzy-vsc on both paper scenarios, the
    agent comparisons, and the arm animation (paper's controller beside the best of ``pure_rl_names``, the
    RL labels without a classical base; default: every RL label), drawn in ``workers`` processes."""
    return run_jobs(figure_jobs(kept, rows, agents, scenarios, starts, rl_names, pure_rl_names), workers)


def run_jobs(jobs, workers: int = 1) -> dict[str, bytes]:
    """The files of ``(function, args)`` jobs, merged in job order: the same dict whether the jobs ran
    here (``workers == 1``) or in worker processes."""
    if workers <= 1 or len(jobs) < 2:
        results = [function(*args) for function, args in jobs]
    else:
        from sarf_gym.evaluation.benchmark import process_map

        results = process_map(_run_job, jobs, workers)
    files = {}
    for result in results:
        files.update(result)
    return files


def _run_job(job) -> dict[str, bytes]:
    function, args = job
    return function(*args)


def summary_png(start, scores, agents, scenarios) -> dict[str, bytes]:
    from sarf_gym.reporting.figures import summary_figure

    return {f"figures/summary_{start}.png": _png(summary_figure(scores, agents, scenarios, f"Tracking, start {start}"))}


def paper_pngs(scenario, start, traj) -> dict[str, bytes]:
    from sarf_gym.reporting.figures import paper_figures

    return {
        f"figures/{scenario}_{start}_{name}.png": _png(fig)
        for name, fig in paper_figures(traj, f"rbf-fuzzy-vsc, {scenario}, start {start}").items()
    }


def comparison_pngs(scenario, start, group: dict, rl_names, styles: dict | None = None) -> dict[str, bytes]:
    """The error figure (classical and RL agents in separate columns) and the torques of one (scenario, start)."""
    from sarf_gym.reporting.figures import error_comparison_figure, torque_small_multiples

    split = {
        "classical": {a: t for a, t in group.items() if a not in rl_names},
        "RL": {a: t for a, t in group.items() if a in rl_names},
    }
    return {
        f"figures/compare_{scenario}_{start}_error.png": _png(
            error_comparison_figure(split, f"Position errors: {scenario}, start {start}", styles)
        ),
        f"figures/compare_{scenario}_{start}_torque.png": _png(
            torque_small_multiples(group, f"Torques: {scenario}, start {start}")
        ),
    }


ANIMATION_KEY = ("paper-disturbed", "rest")


def animation_runs(kept, rows, rl_names) -> dict:
    """The runs of the arm animation: rbf-fuzzy-vsc beside the best of the RL labels ``rl_names`` (its first
    trained seed), from rest on paper-disturbed; empty if either run is missing."""
    best = best_rl_agent(rows, rl_names)
    # the case on a line of its own: a long agent name and the case do not fit one panel's width
    runs = {
        f"{name}\n({ANIMATION_KEY[0]}, from rest)": kept[(name, *ANIMATION_KEY)]
        for name in ("rbf-fuzzy-vsc", best)
        if name is not None and (name, *ANIMATION_KEY) in kept
    }
    return runs if len(runs) == 2 else {}


def animation_gif(runs: dict) -> dict[str, bytes]:
    from sarf_gym.reporting.animation import arm_animation

    return {f"figures/arm_{ANIMATION_KEY[0]}_{ANIMATION_KEY[1]}.gif": arm_animation(runs)}


def animation_files(kept, rows, rl_names) -> dict[str, bytes]:
    """``figures/arm_paper-disturbed_rest.gif`` (see :func:`animation_runs`); nothing if a run is missing."""
    runs = animation_runs(kept, rows, rl_names)
    return animation_gif(runs) if runs else {}


def rl_statistics_files(rows, agents, rl_names, models_dir, provenance: str, figures: bool) -> dict[str, bytes]:
    """``rl_statistics.md`` (rliable's IQM over trained seeds and (scenario, start) tasks, with stratified-
    bootstrap CIs, for every agent of the run), the performance profile, and the learning curves of the RL
    labels; nothing without RL agents or without the ``stats`` extra."""
    import importlib.util

    if not rl_names or importlib.util.find_spec("rliable") is None:  # the stats extra is optional
        return {}
    from sarf_gym.evaluation import rl_statistics

    scores, tasks = rl_statistics.score_matrices(rows, labels=list(agents))
    files = {
        "rl_statistics.md": "\n".join(
            [
                "# RL statistics",
                "",
                provenance,
                "",
                "Classical agents are one run each; RL labels one run per trained seed. Score: -log10 of the worst-joint "
                "RMS error after 1 s (mean over the noisy scenario's seeds); `sarf_gym/evaluation/rl_statistics.py`.",
                "",
                rl_statistics.iqm_markdown(rl_statistics.iqm_summary(scores), scores, tasks),
            ]
        ).encode()
    }
    if figures:
        from sarf_gym.reporting.figures import distinct_styles
        from sarf_gym.reporting.learning_curves import learning_curve_figure, load_learning_curves

        chosen = {name: scores[name] for name in scores if name in rl_names or name in PROFILE_REFERENCES}
        errors, profiles, cis = rl_statistics.performance_profiles(chosen)
        styles = distinct_styles(agents)  # the run's, as in figure_jobs: an agent looks alike in every figure
        files["figures/performance_profile.png"] = _png(
            rl_statistics.performance_profile_figure(
                errors, profiles, cis, f"Performance profile over {len(tasks)} (scenario, start) tasks", styles
            )
        )
        curves = {label: c for label, c in load_learning_curves(models_dir).items() if label in rl_names}
        for x, name in (("agent_steps", "steps"), ("wall_time_s", "wall")):
            if curves:
                files[f"figures/learning_curves_{name}.png"] = _png(learning_curve_figure(curves, x, styles))
    return files


#: Classical agents drawn in the performance profile beside the RL labels, as references.
PROFILE_REFERENCES = ("rbf-fuzzy-vsc", "smc-sat", "smc-dob", "pd")


def write_outputs(out: Path, files: dict[str, bytes]) -> None:
    """Replace the result set in ``out`` with ``files`` all at once: a run killed at any point leaves the old
    set or the new one, never a mix (:mod:`sarf_gym.evaluation.transaction`)."""
    transaction.commit(out, files)
