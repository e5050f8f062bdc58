"""``smc-integral``'s reaching transient: the surface starts at zero, and from rest the torque cannot jump."""

import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.integral_smc import REACH_TIME
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout
from sarf_gym.tasks.heldout import heldout_references

#: the largest torque step from rest allowed: about smc-dob's (25-38 N m on the same references)
MAX_STEP = 40.0


def test_reach_time_is_checked():
    env = make_eval_env("paper-disturbed", 0, "rest")
    for bad in (-0.1, float("inf"), True, "1"):
        with pytest.raises(ValueError, match="reach_time must be a finite number >= 0"):
            agents.make("smc-integral", env, reach_time=bad)


def test_from_rest_the_surface_starts_at_zero_and_the_transient_ends_at_reach_time():
    env = make_eval_env("paper-disturbed", 0, "rest", horizon=1.0)
    agent = agents.make("smc-integral", env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    assert np.abs(info["q"] - info["q_des"]).max() > 0.9  # the paper's reference starts at 1, the arm at 0
    first = None
    while True:
        action = agent.act(obs, info)
        first = agent.telemetry["s"] if first is None else first
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    # e = q - (q_d + (q - q_d)) is zero up to rounding, and so are e' and the integral: no reaching phase
    assert np.abs(first).max() < 1e-12
    # after reach_time (0.8 s) the law tracks the env's own reference
    assert info["t"] > REACH_TIME and np.abs(info["q"] - info["q_des"]).max() < 1e-3


def test_without_the_transient_the_law_is_the_old_one_from_the_reference_start():
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.2)
    with_transient = rollout(env, agents.make("smc-integral", env), 0)
    without = rollout(env, agents.make("smc-integral", env, reach_time=0), 0)
    np.testing.assert_array_equal(with_transient.torque, without.torque)  # the offset is zero: same bits


@pytest.mark.integration
@pytest.mark.parametrize("reference", ["paper", 0, 1, 2, 3, 4, 5])
def test_from_rest_the_torque_does_not_jump_and_tracking_after_1s_holds(reference):
    # before the transient (reach_time=0): steps of 67-180 N m within one period on these references, the
    # equivalent torque's lam^2 e term sweeping through the torque range as a joint left saturation
    override = {} if reference == "paper" else {"reference": heldout_references(0)[reference]}
    env = make_eval_env("paper-disturbed", 0, "rest", **override)
    runs = {}
    for reach_time in (REACH_TIME, 0.0):
        traj = rollout(env, agents.make("smc-integral", env, reach_time=reach_time), 0)
        runs[reach_time] = (np.abs(np.diff(traj.torque, axis=0)).max(), episode_metrics(traj)["rms_error_after_1s"].max())
    (step, rms), (old_step, old_rms) = runs[REACH_TIME], runs[0.0]
    assert old_step > 60.0  # the test can fail: the old law jumps on every one of these references
    assert step <= MAX_STEP
    assert rms <= 1.1 * old_rms  # tracking after 1 s not worse (measured: equal to 3 digits, or better)
