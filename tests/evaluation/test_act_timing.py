"""Each agent's act timed on its own recorded episode: the replay is that episode, step for step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sarf_gym.evaluation.act_timing import act_time, act_times, env_step_time, record

PPO = str(Path(__file__).resolve().parents[2] / "agents" / "retired" / "ppo-tracking" / "randomised" / "seed0")


@pytest.mark.parametrize("name, model", [("smc-dob", None), ("rbf-fuzzy-vsc", None), ("ppo-tracking", PPO)])
def test_the_replay_of_a_recorded_episode_acts_as_the_episode_did(name, model):
    steps, actions = record(name, model, 0.05)
    assert len(steps) == len(actions) == 50
    assert act_time(name, model, steps, 2, actions) > 0  # each replayed action checked against its record


def test_a_replay_that_leaves_the_episode_is_an_error():
    steps, actions = record("smc-dob", None, 0.02)
    actions[7] = np.asarray(actions[7]) + np.float32(1e-3)
    with pytest.raises(ValueError, match="step 7 differs"):
        act_time("smc-dob", None, steps, 1, actions)


def test_act_times_and_the_env_step_reference():
    times = act_times([("pd", None), ("ppo-tracking", PPO)], horizon=0.02, repeats=1)
    assert set(times) == {"pd", "ppo-tracking"} and all(t > 0 for t in times.values())
    _, actions = record("pd", None, 0.02)
    assert env_step_time(actions, 0.02, 1) > 0
