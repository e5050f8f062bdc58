"""The rollout's record of an episode: the env's step buffer kept whole when nothing between the env and the
rollout can change ``info``, the info arrays one by one otherwise, and the same trajectory either way."""

import gymnasium as gym
import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.envs.scara_rrp import STEP_BUFFER, ScaraRRPEnv
from sarf_gym.evaluation.rollout import _records_step_buffer, make_eval_env, rollout

FIELDS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "torque", "action", "reward", "compute_time")


class PassInfo(gym.Wrapper):
    """A wrapper the rollout does not know: it must read ``info`` key by key."""


class ShiftedPositions(gym.Wrapper):
    """Reports q one higher in ``info`` (a new array, as a wrapper that edits ``info`` makes)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {**info, "q": info["q"] + 1.0}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "q": info["q"] + 1.0}


class OwnEnv(ScaraRRPEnv):
    """A subclass may build ``info`` its own way."""


def short_env(scenario="noisy"):
    return make_eval_env(scenario, 1, "rest", horizon=0.4)


def test_the_step_buffer_holds_every_info_array_of_every_step():
    env = gym.make("ScaraRRP-v0", scenario="noisy", start="rest", horizon=0.2).unwrapped
    _, info = env.reset(seed=0)
    infos = [info]
    while True:
        _, _, terminated, truncated, info = env.step(np.array([0.9, -0.4, 0.2], np.float32))
        infos.append(info)
        if terminated or truncated:
            break
    for info in infos:
        base = info["q"].base
        assert base.shape == (21,) and base.dtype == np.float64
        for name, where in STEP_BUFFER.items():
            assert info[name].base is base, name
            offset = info[name].__array_interface__["data"][0] - base.__array_interface__["data"][0]
            assert offset == where.start * base.itemsize and info[name].shape == (where.stop - where.start,), name


def test_the_buffer_is_kept_only_through_the_wrappers_gym_make_adds():
    assert _records_step_buffer(make_eval_env("paper-nominal"))
    assert _records_step_buffer(gym.make("ScaraRRP-v0", max_episode_steps=10))  # with a TimeLimit
    assert _records_step_buffer(ScaraRRPEnv())
    assert not _records_step_buffer(PassInfo(make_eval_env("paper-nominal")))
    assert not _records_step_buffer(OwnEnv())


@pytest.mark.parametrize("name", ["smc-sat", "rbf-fuzzy-vsc", "pd"])
def test_both_records_give_the_same_trajectory(name):
    env, wrapped = short_env(), PassInfo(short_env())
    fast = rollout(env, agents.make(name, env), 1)
    slow = rollout(wrapped, agents.make(name, wrapped), 1)
    for field in FIELDS[:-1]:
        a, b = getattr(fast, field), getattr(slow, field)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), field
        assert a.flags.c_contiguous, field
    assert fast.q.shape == (fast.steps + 1, 3) and fast.torque.shape == (fast.steps, 3)
    assert fast.telemetry.keys() == slow.telemetry.keys()


def test_a_wrapper_that_edits_info_is_recorded_as_it_edited_it():
    env, wrapped = short_env("paper-disturbed"), ShiftedPositions(short_env("paper-disturbed"))
    plain = rollout(env, agents.make("pd", env), 1)  # pd acts on the observation, which the wrapper leaves
    shifted = rollout(wrapped, agents.make("pd", wrapped), 1)
    np.testing.assert_array_equal(shifted.q, plain.q + 1.0)
    np.testing.assert_array_equal(shifted.torque, plain.torque)


class NoTorque(gym.Wrapper):
    """Drops the applied torque from a step's ``info`` (a reset's may lack it)."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {k: v for k, v in info.items() if k != "torque"}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {k: v for k, v in info.items() if k != "torque"}


class ResetWithoutTorque(NoTorque):
    step = gym.Wrapper.step


def test_a_step_without_the_torque_is_an_error_but_a_reset_may_lack_it():
    wrapped = NoTorque(short_env("paper-nominal"))
    with pytest.raises(KeyError, match="torque"):
        rollout(wrapped, agents.make("pd", wrapped), 1)
    env, reset_only = short_env("paper-nominal"), ResetWithoutTorque(short_env("paper-nominal"))
    plain = rollout(env, agents.make("pd", env), 1)
    assert rollout(reset_only, agents.make("pd", reset_only), 1).torque.tobytes() == plain.torque.tobytes()
