"""Table 2 with three measured columns, its conventions, the tracker finding and the wobble floor."""

import numpy as np
import pytest

from sarf_gym.evaluation.table2 import (
    COLUMNS,
    NETWORKS,
    per_second_mse,
    table2_header,
    table2_markdown,
    table2_rows,
    tracker_report,
    wobble_floor,
)


def test_per_second_mse_averages_each_second_and_aligns_a_shorter_window_to_the_end():
    t = np.arange(5000) * 1e-3
    values = np.repeat(np.arange(1.0, 6.0), 1000)
    np.testing.assert_array_equal(per_second_mse(t, values), [1, 2, 3, 4, 5])
    tail = per_second_mse(t, values[-1500:])  # a window of the last 1500 samples: seconds 4 (half) and 5
    assert np.all(np.isnan(tail[:3])) and tail[3] == 4.0 and tail[4] == 5.0


class FakeTrajectory:
    def __init__(self):
        self.step_times = np.arange(5000) * 1e-3
        ones = np.ones(5000)
        self.telemetry = {"prior_mse": {n: 1e-3 * ones for n in NETWORKS}, "posterior_mse": {n: 1e-6 * ones for n in NETWORKS}}
        self.extras = {"frozen_mse": {n: 1e-2 * ones for n in NETWORKS}}


def test_rows_and_markdown_have_the_three_columns_per_network():
    rows = table2_rows({"paper-disturbed": FakeTrajectory()})
    assert len(rows) == 15 and set(COLUMNS) <= set(rows[0])
    for column, value in (("a_priori", 1e-3), ("a_posteriori", 1e-6), ("frozen", 1e-2)):
        assert [r[column] for r in rows] == pytest.approx([value] * 15)
    text = table2_markdown(rows)
    header = next(line for line in text.splitlines() if line.startswith("| s |"))
    assert header.count("a priori") == 3 and header.count("a posteriori") == 3 and header.count("frozen") == 3
    assert "| 1 | 2.62e-05 | 1.00e-03 | 1.00e-06 | 1.00e-02 |" in text  # the paper's value, then ours
    assert "kg^2 m^4" in table2_header() and "averaged over the samples of second" in table2_header()


def test_the_wobble_puts_a_floor_under_any_estimate_of_f_from_qd():
    t = np.arange(5000) * 1e-3
    qd = np.repeat((np.pi * np.cos(np.pi * t))[:, None], 3, axis=1)
    mean_square, best = wobble_floor(t, qd)
    assert mean_square == pytest.approx(9 * (0.5 - np.sin(30.0) / 60), rel=1e-3)  # 4.65
    assert 3.5 < best < mean_square  # a function of q' recovers only a little of the wobble


def test_a_one_neuron_tracker_prints_paper_like_columns_and_learns_nothing():
    text = tracker_report("paper-disturbed")
    rows = {
        int(line.split("|")[1]): [float(c) for c in line.split("|")[2:-1]]
        for line in text.splitlines()
        if line.startswith("| ") and line.split("|")[1].strip().isdigit()
    }
    for second in (2, 3, 4, 5):  # M: paper, a priori, a posteriori, frozen
        paper, prior, posterior, frozen = rows[second][:4]
        assert 1e-7 <= prior <= 1e-6  # the paper's order (3e-8 to 8e-7)
        assert posterior < 1e-10 < prior
        assert frozen > 1e-2  # frozen at the end, the network knows nothing of the run
    assert "M 1," in text and "4.65 (N m)^2" in text


def test_table2_inputs_keep_what_table2_reads_and_send_nothing_else():
    from sarf_gym.reporting.report import table2_file, table2_inputs

    unlearned = FakeTrajectory()
    unlearned.extras = {}  # a classical agent: no frozen scores
    scaled = FakeTrajectory()
    scaled.extras = {"frozen_mse": {n: 3e-2 * np.ones(5000) for n in NETWORKS}}
    kept = {
        ("rbf-fuzzy-vsc", "paper-nominal", "reference"): FakeTrajectory(),
        ("rbf-fuzzy-vsc", "paper-disturbed", "reference"): scaled,
        ("rbf-fuzzy-vsc", "paper-disturbed", "rest"): FakeTrajectory(),
        ("rbf-fuzzy-vsc-kd", "payload", "reference"): scaled,
        ("rbf-fuzzy-vsc-kd", "payload", "rest"): scaled,
        ("pd", "paper-disturbed", "reference"): unlearned,
    }
    inputs = table2_inputs(kept)
    assert set(inputs) == {
        ("rbf-fuzzy-vsc", "paper-nominal", "reference"),
        ("rbf-fuzzy-vsc", "paper-disturbed", "reference"),
        ("rbf-fuzzy-vsc-kd", "payload", "reference"),
    }
    assert table2_file(inputs, "provenance", "tracker") == table2_file(kept, "provenance", "tracker")
