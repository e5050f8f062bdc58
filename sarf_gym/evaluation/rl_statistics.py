"""RL statistics as RL researchers report them (Agarwal et al. 2021, "Deep RL at the edge of the
statistical precipice"), with their library rliable: the interquartile mean (IQM) across trained seeds and
scenarios with stratified-bootstrap confidence intervals, and performance profiles.

The benchmark's metric is an error spanning decades (1e-4 to 1 rad), so the score aggregated here is its
precision in decades, ``score = -log10(worst-joint RMS error after 1 s)`` (3 means 1e-3; higher is
better, as rliable assumes): an IQM of scores is then the IQM of log errors, reported back as an error
(``10 ** -IQM``). A task is one (scenario, start) pair; a run is one trained seed (a classical controller
is one run: its CI comes from the tasks' spread alone when ``task_bootstrap`` is on, else it is a point).

    rows = ...                                        # metrics.csv rows, as the benchmark writes them
    scores, tasks = score_matrices(rows)              # label -> (runs, tasks) scores
    summary = iqm_summary(scores)                     # label -> (IQM error, CI low, CI high)
    taus, profiles, cis = performance_profiles(scores)
    performance_profile_figure(taus, profiles, cis).savefig("profile.png")

Needs the ``stats`` extra (rliable). Bootstraps are seeded: the same rows give the same numbers.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

__all__ = [
    "score_matrices",
    "iqm_summary",
    "iqm_intervals",
    "interquartile_mean",
    "performance_profiles",
    "score_distribution",
    "performance_profile_figure",
    "iqm_markdown",
    "read_metrics_csv",
    "METRIC",
]

METRIC = "rms_error_after_1s"
#: An error floor for the log score: a perfect (0) or diverged (NaN, inf) episode is clipped into [1e-9, 1e3].
_ERROR_RANGE = (1e-9, 1e3)


def _to_score(error: float) -> float:
    if not np.isfinite(error):
        error = _ERROR_RANGE[1]
    return -float(np.log10(np.clip(error, *_ERROR_RANGE)))


def score_matrices(rows, metric: str = METRIC, tasks=None, labels=None) -> tuple[dict, list]:
    """Per agent label, the ``(runs, tasks)`` matrix of scores ``-log10(worst-joint metric)``.

    ``rows`` are the benchmark's long-form rows ``(agent, scenario, start, seed, joint, metric, value,
    train_seed)``. The worst joint is taken per episode, then the mean over evaluation seeds (the noisy
    scenario's), as the summary tables do. ``tasks`` (``(scenario, start)`` pairs) defaults to every task
    that every selected agent has; ``labels`` to every agent.
    """
    worst = defaultdict(lambda: -np.inf)
    for agent, scenario, start, seed, _joint, name, value, train_seed in rows:
        if name != metric or (labels is not None and agent not in labels):
            continue
        key = (agent, str(train_seed), scenario, start, seed)
        value = float(value)
        worst[key] = max(worst[key], value if np.isfinite(value) else np.inf)
    per_seed = defaultdict(list)
    for (agent, run, scenario, start, _seed), value in worst.items():
        per_seed[(agent, run, (scenario, start))].append(value)
    runs = defaultdict(set)
    have = defaultdict(set)
    for agent, run, task in per_seed:
        runs[agent].add(run)
        have[agent].add(task)
    if not runs:
        raise ValueError(f"no rows of metric {metric!r}" + (f" for agents {sorted(labels)}" if labels else ""))
    if tasks is None:
        tasks = sorted(set.intersection(*(have[a] for a in runs)))
    tasks = [tuple(t) for t in tasks]
    scores = {}
    for agent in sorted(runs):
        missing = [t for t in tasks if t not in have[agent]]
        if missing:
            raise ValueError(f"agent {agent!r} has no {metric!r} rows for task(s) {missing}")
        ordered = sorted(runs[agent], key=lambda r: (r != "", int(r) if r.isdigit() else r))
        scores[agent] = np.array([[_to_score(np.mean(per_seed[(agent, run, task)])) for task in tasks] for run in ordered])
    return scores, tasks


def _intervals(score_dict, func, reps: int, seed: int, task_bootstrap: bool):
    """rliable's stratified-bootstrap point and interval estimates, seeded per label.

    rliable 1.2 draws its resamples from numpy's global generator (it ignores ``random_state``): each
    label is bootstrapped from the global generator seeded with ``seed``, whose state is restored after.
    """
    import warnings

    from rliable import library as rly

    points, intervals = {}, {}
    state = np.random.get_state()
    try:
        for label, scores in score_dict.items():
            np.random.seed(seed)
            with warnings.catch_warnings():
                # rliable passes random_state to arch's bootstrap, which arch 7 deprecates (unused here)
                warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
                point, interval = rly.get_interval_estimates({label: scores}, func, reps=reps, task_bootstrap=task_bootstrap)
            points[label], intervals[label] = point[label], interval[label]
    finally:
        np.random.set_state(state)
    return points, intervals


def iqm_intervals(score_dict: dict, reps: int = 2000, seed: int = 0, task_bootstrap: bool = False) -> dict:
    """Per label ``(IQM, CI low, CI high)`` of its ``(runs, tasks)`` scores, as they are (any score where
    higher is better): the interquartile mean over runs and tasks with its 95 % stratified-bootstrap
    interval (runs resampled within each task; tasks too with ``task_bootstrap``)."""
    point, interval = _intervals(score_dict, lambda x: np.array([interquartile_mean(x)]), reps, seed, task_bootstrap)
    return {label: (float(point[label][0]), float(interval[label][0, 0]), float(interval[label][1, 0])) for label in score_dict}


def iqm_summary(score_dict: dict, reps: int = 2000, seed: int = 0, task_bootstrap: bool = False) -> dict:
    """Per label ``(IQM error, CI low, CI high)``: :func:`iqm_intervals` of the log scores, converted back to
    errors (so ``CI low`` is the smaller error)."""
    return {
        label: (10.0**-point, 10.0**-high, 10.0**-low)
        for label, (point, low, high) in iqm_intervals(score_dict, reps, seed, task_bootstrap).items()
    }


def interquartile_mean(scores: np.ndarray) -> np.float64:
    """rliable's ``aggregate_iqm`` (scipy's ``trim_mean(scores, 0.25, axis=None)``) without scipy's
    argument-checking wrapper, which took 150 of its 160 us, and 8 s of the benchmark's 2001 x 26 IQMs. The
    same operations (the same partition, the same slice, the same mean), so the same bits; NaN (or no
    score) gives NaN, as scipy's default ``nan_policy`` does (tests/evaluation/test_rl_statistics.py holds the two equal)."""
    flat = np.ravel(np.asarray(scores, dtype=float))
    if flat.size == 0 or np.isnan(flat).any():
        return np.float64(np.nan)
    cut = int(0.25 * flat.size)
    return np.mean(np.partition(flat, (cut, flat.size - cut - 1), 0)[cut : flat.size - cut], axis=0)


def performance_profiles(score_dict: dict, errors=None, reps: int = 2000, seed: int = 0, task_bootstrap: bool = False):
    """``(errors, profiles, cis)``: for each error threshold, the fraction of (run, task) episodes of each
    label that track within it (rliable's score distribution), with 95 % stratified-bootstrap bands."""
    errors = np.logspace(-4, 0, 41) if errors is None else np.asarray(errors, dtype=float)
    taus = -np.log10(errors)
    # "score > tau" in rliable is "error < threshold"; the 1e-12 keeps an error exactly at a threshold inside
    shifted = taus - 1e-12
    profiles, cis = _intervals(score_dict, lambda x: score_distribution(x, shifted), reps, seed, task_bootstrap)
    return errors, profiles, cis


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """rliable's ``score_distributions`` (the fraction of ``scores`` above each tau) in one comparison: its
    ``np.vectorize`` over the taus cost 13 s of the benchmark's bootstraps. The same numbers: a count over the
    size, as ``np.mean`` of booleans gives it (tests/evaluation/test_rl_statistics.py holds the two equal)."""
    flat = np.asarray(scores).reshape(-1, 1)
    return np.count_nonzero(flat > np.asarray(taus).reshape(1, -1), axis=0) / flat.shape[0]


def performance_profile_figure(errors, profiles: dict, cis: dict, title: str = "Performance profile", styles: dict | None = None):
    """A matplotlib Figure (no pyplot): fraction of episodes within each error, one line and band per label;
    ``styles`` as in :func:`sarf_gym.reporting.figures.error_comparison_figure` (default: the labels')."""
    from matplotlib.figure import Figure

    from sarf_gym.reporting.figures import distinct_styles

    fig = Figure(figsize=(9.5, max(4.5, 0.22 * len(profiles))), layout="constrained")
    ax = fig.add_subplot()
    # more labels than tab10 has colours must not share a line's look
    styles = distinct_styles(profiles) if styles is None else styles
    for label, profile in profiles.items():
        colour, style = styles[label]
        ax.plot(errors, profile, label=label, color=colour, ls=style)
        ax.fill_between(errors, cis[label][0], cis[label][1], color=colour, alpha=0.2, linewidth=0)
    ax.set_xscale("log")
    ax.set_xlabel("worst-joint RMS error after 1 s (rad | m)")
    ax.set_ylabel("fraction of episodes within it")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    fig.legend(fontsize="small", loc="outside right upper")  # beside the axes: inside, it hid the curves
    return fig


def iqm_markdown(summary: dict, score_dict: dict, tasks: list) -> str:
    """A Markdown table of :func:`iqm_summary`, best first, with the runs and tasks behind each row."""
    lines = [
        f"IQM of the worst-joint RMS error after 1 s over runs x tasks ({len(tasks)} tasks: "
        + ", ".join(f"{s}/{st}" for s, st in tasks)
        + "), 95 % stratified-bootstrap CI",
        "",
        "| agent | runs | IQM error | 95 % CI |",
        "|---|---:|---:|---|",
    ]
    for label, (value, low, high) in sorted(summary.items(), key=lambda item: item[1][0]):
        lines.append(f"| {label} | {score_dict[label].shape[0]} | {value:.3g} | [{low:.3g}, {high:.3g}] |")
    return "\n".join(lines) + "\n"


def read_metrics_csv(path) -> list[tuple]:
    """The rows of a benchmark ``metrics.csv`` (values as floats), as :func:`score_matrices` takes them."""
    import csv

    with open(path, newline="") as f:
        return [
            (
                r["agent"],
                r["scenario"],
                r["start"],
                int(r["seed"]),
                int(r["joint"]),
                r["metric"],
                float(r["value"]),
                r["train_seed"],
            )
            for r in csv.DictReader(f)
        ]


def main(argv=None) -> int:
    """``python -m sarf_gym.evaluation.rl_statistics results/metrics.csv --out DIR``: ``rl_iqm.md`` and
    ``performance_profile.png`` for the given agents (default: every agent) over every task they share."""
    import argparse
    from pathlib import Path

    parser = argparse.ArgumentParser(description="IQM and performance profiles (rliable) of a benchmark run")
    parser.add_argument("metrics", help="metrics.csv written by the benchmark")
    parser.add_argument("--agents", nargs="+", default=None)
    parser.add_argument("--scenarios", nargs="+", default=None, help="restrict the tasks to these scenarios")
    parser.add_argument("--out", default=".")
    parser.add_argument("--reps", type=int, default=2000)
    args = parser.parse_args(argv)
    rows = [r for r in read_metrics_csv(args.metrics) if args.scenarios is None or r[1] in args.scenarios]
    scores, tasks = score_matrices(rows, labels=None if args.agents is None else set(args.agents))
    summary = iqm_summary(scores, reps=args.reps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "rl_iqm.md").write_text(iqm_markdown(summary, scores, tasks))
    errors, profiles, cis = performance_profiles(scores, reps=args.reps)
    performance_profile_figure(errors, profiles, cis).savefig(out / "performance_profile.png", dpi=110)
    print((out / "rl_iqm.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
