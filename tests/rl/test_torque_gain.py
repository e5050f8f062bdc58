"""A saved agent on an env with another torque limit commands the torques it was trained to command, which
the env saturates at its own limit (the battery's torque-limit axis), instead of scaling its whole action."""

import numpy as np
import pytest

from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import SB3Agent, torque_gain


class ConstantModel:
    """SB3's ``predict`` interface, one action whatever the observation."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        return self.action, None


TRAINED = {"train_env_kwargs": {"scenario": "randomised"}}


def test_the_gain_is_the_trained_limit_over_the_envs():
    assert torque_gain(TRAINED, make_eval_env("paper-disturbed")) is None
    assert torque_gain({}, make_eval_env("paper-disturbed", torque_limit=(25.0, 25.0, 25.0))) is None  # not from files
    np.testing.assert_array_equal(
        torque_gain(TRAINED, make_eval_env("paper-disturbed", torque_limit=(25.0, 50.0, 100.0))), np.float32([4.0, 2.0, 1.0])
    )
    own = {"train_env_kwargs": {"torque_limit": [50.0, 50.0, 50.0]}}
    np.testing.assert_array_equal(
        torque_gain(own, make_eval_env("paper-disturbed", torque_limit=(25.0,) * 3)), np.float32([2.0] * 3)
    )
    with pytest.raises(ValueError, match="torque_limit"):
        torque_gain({"train_env_kwargs": {"torque_limit": [0.0, 1.0, 1.0]}}, make_eval_env("paper-disturbed"))


def test_a_lower_limit_saturates_the_commanded_torque_instead_of_scaling_it():
    action = [0.1, -0.2, 0.5]  # 10, -20 and 50 N m at the trained 100 N m
    torques = {}
    for limit in (100.0, 25.0):
        env = make_eval_env("paper-disturbed", 0, "reference", torque_limit=(limit,) * 3, horizon=0.01)
        agent = SB3Agent(env, ConstantModel(action), metadata=TRAINED)
        obs, info = env.reset(seed=0)
        agent.reset(seed=0)
        _, _, _, _, info = env.step(agent.act(obs, info))
        torques[limit] = info["torque"]
    np.testing.assert_allclose(torques[100.0], [10.0, -20.0, 50.0], rtol=1e-6)
    np.testing.assert_allclose(torques[25.0], [10.0, -20.0, 25.0], rtol=1e-6)  # the same commands, joint 3 saturated
