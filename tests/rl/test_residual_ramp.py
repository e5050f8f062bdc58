"""The ramped residual (``ramp=True``): training (BatchedResidualAction on the batched env) and evaluation
(SB3Agent on the 1 kHz env) apply the same torques, across episode ends."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.rl.sb3_agent import SB3Agent
from sarf_gym.rl.wrappers import BatchedResidualAction, ResidualAction


class _LinearPolicy:
    """A deterministic stand-in for an SB3 model, with actions inside [-1, 1] (SB3 clips them for the env)."""

    def __init__(self, seed=0):
        self.weights = np.random.default_rng(seed).normal(0, 3.0, (3, 15))

    def predict(self, x, deterministic=True):
        return np.tanh(self.weights @ np.asarray(x, float)).astype(np.float32), None


def _evaluated(ramp, kw, agent_steps, seed=4):
    env = gym.make("ScaraRRP-v0", **kw)
    agent = SB3Agent(
        env, _LinearPolicy(), action_repeat=10, residual={"base": "smc-dob", "scale": 0.05, **({"ramp": True} if ramp else {})}
    )
    obs, info = env.reset(seed=seed)
    agent.reset()
    out = []
    for _ in range(agent_steps):
        for _ in range(10):
            obs, _, term, trunc, info = env.step(agent.act(obs, info))
            if term or trunc:
                break
        if term or trunc:
            obs, info = env.reset()
            agent.reset()
        out.append(obs)
    return np.array(out)


def test_ramped_residual_trains_as_it_is_evaluated_bit_for_bit():
    kw = {"scenario": "paper-disturbed", "start": "random", "horizon": 0.1}  # episodes of 10 agent steps
    venv = BatchedResidualAction(
        ScaraRRPVectorEnv(1, autoreset_mode="same_step", **kw), base="smc-dob", scale=0.05, repeat=10, ramp=True
    )
    policy = _LinearPolicy()
    obs, _ = venv.reset(seed=4)
    trained, ends = [], 0
    for _ in range(35):
        obs, _, term, trunc, _ = venv.step(policy.predict(obs[0])[0][None])
        ends += int(term[0] or trunc[0])
        trained.append(obs[0])
    assert ends == 3
    np.testing.assert_array_equal(np.array(trained), _evaluated(True, kw, 35))
    assert not np.array_equal(np.array(trained), _evaluated(False, kw, 35))  # the ramp changes the torques


def test_ramp_needs_the_batched_wrapper_and_a_bool():
    with pytest.raises(ValueError, match="only BatchedResidualAction knows"):
        ResidualAction(gym.make("ScaraRRP-v0"), base="smc-sat", scale=0.05, ramp=True)
    with pytest.raises(ValueError, match="ramp must be True or False, got 1"):
        BatchedResidualAction(ScaraRRPVectorEnv(1, autoreset_mode="same_step"), ramp=1)


@pytest.mark.parametrize("ramp", [True, False])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])  # an action map may hand back either
@pytest.mark.parametrize("shape", [(3,), (5, 3)])  # one arm in evaluation, N in training
def test_a_holds_residuals_are_the_one_step_formula_at_each_step(ramp, dtype, shape):
    """The residuals of a hold, computed at its decision, equal to the bit what each step of it computed
    before (``residual``, or ``from + (residual - from) x float32((k + 1) / repeat)``)."""
    from sarf_gym.rl.wrappers import hold_residuals

    rng = np.random.default_rng(2)
    for _ in range(50):
        residual = 0.05 * rng.uniform(-1, 1, shape).astype(dtype)
        previous = (0.05 * rng.uniform(-1, 1, shape)).astype(np.float32)
        rows = hold_residuals(previous, residual, 7, ramp)
        assert rows.shape == (7, *shape)
        for k in range(7):
            step = previous + (residual - previous) * np.float32((k + 1) / 7) if ramp else residual
            assert rows[k].dtype == step.dtype and rows[k].tobytes() == step.tobytes()
