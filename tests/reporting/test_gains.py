"""The gain of each learning agent over the same law on the nominal model."""

import math

from sarf_gym.reporting.gains import NOMINAL_COUNTERPART, gains_markdown, learning_gains


def rows(agent, scenario, values, start="reference", metric="rms_error_after_1s", seeds=(0,)):
    return [
        (agent, scenario, start, seed, joint, metric, value, "") for seed in seeds for joint, value in enumerate(values, start=1)
    ]


def test_gain_is_the_worst_joint_ratio_per_scenario():
    data = (
        rows("rbf-fuzzy-vsc", "heavy-payload", [1e-3, 2e-3, 1e-3])
        + rows("fuzzy-vsc-nominal", "heavy-payload", [0.1, 0.4, 0.2])
        + rows("rbf-fuzzy-vsc", "paper-disturbed", [1e-3, 1e-3, 1e-3])
        + rows("fuzzy-vsc-nominal", "paper-disturbed", [5e-4, 1e-3, 5e-4])
        + rows("rbf-fuzzy-vsc", "paper-disturbed", [9.0, 9.0, 9.0], metric="settling_time")
        + rows("pd", "paper-disturbed", [0.07, 0.07, 0.07])
    )
    gains = learning_gains(data)
    assert [(g["scenario"], g["agent"], g["nominal"]) for g in gains] == [
        ("heavy-payload", "rbf-fuzzy-vsc", "fuzzy-vsc-nominal"),
        ("paper-disturbed", "rbf-fuzzy-vsc", "fuzzy-vsc-nominal"),
    ]
    assert math.isclose(gains[0]["gain"], 0.4 / 2e-3) and math.isclose(gains[1]["gain"], 1.0)
    text = gains_markdown(gains)
    assert "| heavy-payload | 200 (2.00e-03 / 4.00e-01) |" in text


def test_mappings_and_seeds_and_missing_counterparts():
    data = [
        dict(zip(("agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed"), r))
        for r in rows("rbf-fuzzy-vsc-kd", "noisy", [2e-3, 1e-3, 1e-3], seeds=(0, 1))
        + rows("fuzzy-vsc-nominal-kd", "noisy", [1e-3, 1e-3, 1e-3], seeds=(0, 1))
        + rows("rbf-fuzzy-vsc-ls", "noisy", [1e-3, 1e-3, 1e-3])
    ]
    gains = learning_gains(data)  # rbf-fuzzy-vsc-ls has no fuzzy-vsc-nominal run: left out
    assert len(gains) == 1 and gains[0]["agent"] == "rbf-fuzzy-vsc-kd" and math.isclose(gains[0]["gain"], 0.5)
    assert set(NOMINAL_COUNTERPART.values()) == {"fuzzy-vsc-nominal", "fuzzy-vsc-nominal-kd"}
