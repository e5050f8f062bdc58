"""rliable statistics on a small synthetic case with known answers."""

import numpy as np
import pytest
from scipy import stats

from sarf_gym.evaluation.rl_statistics import (
    interquartile_mean,
    iqm_markdown,
    iqm_summary,
    performance_profile_figure,
    performance_profiles,
    score_distribution,
    score_matrices,
)

TASKS = [("paper-disturbed", "reference"), ("paper-disturbed", "rest"), ("multi-sine", "reference")]


def synthetic_rows():
    """Agent "good": errors 1e-3 x seed factor; "bad": 1e-1; joint 2 is each episode's worst; the noisy
    task has two evaluation seeds whose errors average."""
    rows = []
    for agent, level in (("good", 1e-3), ("bad", 1e-1)):
        for run in range(5):
            for scenario, start in TASKS:
                for seed in (0, 1) if scenario == "multi-sine" else (0,):
                    error = level * (1 + run) * (1 + seed)
                    for joint, share in ((1, 0.5), (2, 1.0), (3, 0.1)):
                        rows.append((agent, scenario, start, seed, joint, "rms_error_after_1s", error * share, str(run)))
                        rows.append((agent, scenario, start, seed, joint, "iae", 99.0, str(run)))
    rows.append(("pd", "paper-disturbed", "reference", 0, 1, "rms_error_after_1s", 0.07, ""))
    return rows


def test_score_matrices_take_the_worst_joint_and_average_evaluation_seeds():
    scores, tasks = score_matrices(synthetic_rows(), labels={"good", "bad"})
    assert tasks == sorted(TASKS) and set(scores) == {"good", "bad"} and scores["good"].shape == (5, 3)
    col = tasks.index(("multi-sine", "reference"))
    np.testing.assert_allclose(10 ** -scores["good"][2, col], np.mean([3e-3, 6e-3]))
    np.testing.assert_allclose(10 ** -scores["bad"][:, tasks.index(("paper-disturbed", "rest"))], 1e-1 * np.arange(1, 6))
    with pytest.raises(ValueError, match=r"agent 'pd' has no 'rms_error_after_1s' rows for task\(s\)"):
        score_matrices(synthetic_rows(), tasks=TASKS)


def test_iqm_is_the_interquartile_mean_of_log_errors_with_a_seeded_bootstrap_ci():
    scores, _ = score_matrices(synthetic_rows(), labels={"good", "bad"})
    summary = iqm_summary(scores, reps=500, seed=3)
    for label, matrix in scores.items():
        expected = 10 ** -stats.trim_mean(matrix.ravel(), 0.25)
        value, low, high = summary[label]
        assert value == pytest.approx(expected, rel=1e-12)
        assert low <= value <= high
    assert summary["good"][2] < summary["bad"][1]  # disjoint intervals: good tracks 100x better
    assert iqm_summary(scores, reps=500, seed=3) == summary  # seeded
    wider = iqm_summary(scores, reps=500, seed=3, task_bootstrap=True)["good"]
    assert wider[2] / wider[1] >= summary["good"][2] / summary["good"][1]
    table = iqm_markdown(summary, scores, sorted(TASKS))
    assert table.index("| good | 5 |") < table.index("| bad | 5 |")


def test_performance_profile_is_the_fraction_of_episodes_within_each_error():
    scores, _ = score_matrices(synthetic_rows(), labels={"good", "bad"})
    errors, profiles, cis = performance_profiles(scores, errors=[1e-4, 2.5e-3, 5e-3, 1.0], reps=200)
    # good: runs 1..5 give 1e-3 x run on two tasks and 1.5e-3 x run on multi-sine
    good = scores["good"]
    for k, threshold in enumerate(errors):
        assert profiles["good"][k] == pytest.approx(np.mean(10**-good <= threshold))
    np.testing.assert_allclose(profiles["bad"], [0, 0, 0, 1])
    assert np.all(cis["good"][0] <= profiles["good"] + 1e-12) and np.all(profiles["good"] <= cis["good"][1] + 1e-12)
    fig = performance_profile_figure(errors, profiles, cis)
    assert len(fig.axes[0].lines) == 2


def test_the_score_distribution_is_rliables_to_the_bit(monkeypatch):
    """The one-comparison score distribution gives rliable's numbers, ties at a threshold and NaN included,
    and so the same bootstrapped profiles and bands."""
    from rliable import library as rly

    rng = np.random.default_rng(5)
    taus = np.linspace(-1, 4, 41)
    for shape in ((5, 16), (1, 1), (3, 7)):
        scores = rng.uniform(-1, 4, shape)
        scores.flat[: shape[1]] = taus[rng.integers(0, 41, shape[1])]  # exactly at a threshold
        if scores.size > 3:
            scores.flat[3] = np.nan
        assert score_distribution(scores, taus).tobytes() == rly.score_distributions(scores, taus).tobytes()
    matrices, _ = score_matrices(synthetic_rows(), labels={"good", "bad"})
    ours = performance_profiles(matrices, reps=100)
    import sarf_gym.evaluation.rl_statistics as module

    monkeypatch.setattr(module, "score_distribution", rly.score_distributions)
    theirs = performance_profiles(matrices, reps=100)
    for label in matrices:
        assert ours[1][label].tobytes() == theirs[1][label].tobytes()
        assert ours[2][label].tobytes() == theirs[2][label].tobytes()


def test_the_interquartile_mean_is_rliables_to_the_bit(monkeypatch):
    """The IQM without scipy's wrapper gives rliable's bytes (ties, inf, NaN, a single score, no score), and
    so the same bootstrapped summary."""
    import warnings

    from rliable import metrics

    rng = np.random.default_rng(11)
    for shape in ((5, 16), (1, 1), (3, 7), (4, 4), (13, 2), (0, 3)):
        for case in ("plain", "ties", "inf", "nan"):
            scores = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 6, shape)
            if scores.size > 2:
                if case == "ties":
                    scores.flat[::2] = scores.flat[1]
                elif case == "inf":
                    scores.flat[1] = np.inf
                elif case == "nan":
                    scores.flat[2] = np.nan
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # scipy warns on the empty matrix
                expected = metrics.aggregate_iqm(scores)
            ours = interquartile_mean(scores)
            assert type(ours) is type(expected) and np.array(ours).tobytes() == np.array(expected).tobytes(), (shape, case)
    matrices, _ = score_matrices(synthetic_rows(), labels={"good", "bad"})
    ours = iqm_summary(matrices, reps=300, seed=2, task_bootstrap=True)
    import sarf_gym.evaluation.rl_statistics as module

    monkeypatch.setattr(module, "interquartile_mean", metrics.aggregate_iqm)
    assert iqm_summary(matrices, reps=300, seed=2, task_bootstrap=True) == ours


def test_the_command_writes_the_table_and_the_profile_from_a_metrics_csv(tmp_path):
    import csv

    from sarf_gym.evaluation.rl_statistics import main

    path = tmp_path / "metrics.csv"
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed"])
        writer.writerows(r for r in synthetic_rows() if r[0] != "pd")
    assert main([str(path), "--out", str(tmp_path / "out"), "--reps", "100"]) == 0
    assert "| good | 5 |" in (tmp_path / "out" / "rl_iqm.md").read_text()
    assert (tmp_path / "out" / "performance_profile.png").stat().st_size > 10_000


def test_the_profile_gives_every_label_its_own_line_past_ten_labels():
    errors = np.array([1e-3, 1e-2])
    profiles = {f"label-{k:02d}": np.array([0.1 * (k % 10), 1.0]) for k in range(12)}
    cis = {label: (p, p) for label, p in profiles.items()}
    fig = performance_profile_figure(errors, profiles, cis)
    looks = {(line.get_color(), line.get_linestyle()) for line in fig.axes[0].lines}
    assert len(looks) == 12
    assert [t.get_text() for t in fig.legends[0].get_texts()] == list(profiles)
