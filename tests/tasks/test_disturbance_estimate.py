"""The disturbance estimate (``observe_disturbance_estimate``): the nominal model's reading of the torque held
over the last decision against the motion it made, the same in the single env, the batched env and a trained
agent, and close to the true disturbance where the nominal model is the arm's."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sarf_gym.agents.classical import nominal_torque
from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import SB3Agent
from sarf_gym.tasks.features import disturbance_estimate, feature_size, tracking_features

ESTIMATE = {
    "tracking_features": True,
    "observe_previous_action": True,
    "observe_velocity_change": True,
    "observe_disturbance_estimate": True,
}
SLOW = {"dt": 0.01, "substeps": 10}


def _by_nominal_torque(plant, obs, last, previous, limit, period):
    """The ceiling's reading (``HeldFeedback._estimate``): the nominal torque through matmul, one row."""
    velocity = obs[3:6].astype(np.float64)
    acceleration = (velocity - last[3:6].astype(np.float64)) / period
    model = np.array(nominal_torque(plant, obs[0:3].astype(np.float64), velocity, velocity, acceleration))
    return (np.asarray(previous, dtype=np.float64) * limit - model) / limit


@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
def test_the_estimate_is_the_held_torque_minus_the_nominal_arm_last_in_the_observation(scenario):
    """After the velocity change, last: the documented formula on the standard observations (noise
    included), which the nominal torque of the classical agents gives to rounding; the rest unchanged."""
    plain = gym.make("ScaraRRP-v0", scenario=scenario, start="random", **SLOW)
    featured = gym.make("ScaraRRP-v0", scenario=scenario, start="random", **SLOW, **ESTIMATE)
    env = featured.unwrapped
    limit = np.asarray(env.config.torque_limit)
    assert featured.observation_space.shape == (feature_size(True, velocity_change=True, disturbance_estimate=True),)
    rng = np.random.default_rng(2)
    for seed in (5, 6):
        o1, _ = plain.reset(seed=seed)
        o2, _ = featured.reset(seed=seed)
        first = disturbance_estimate(env.nominal_plant, o1, o1[3:6], np.zeros(3), limit, 0.01)
        np.testing.assert_array_equal(o2[33:36], first.astype(np.float32))
        for _ in range(40):
            a = rng.uniform(-1.2, 1.2, 3).astype(np.float32)
            last = o1
            o1, *_ = plain.step(a)
            o2, *_ = featured.step(a)
            held = np.clip(a, -1, 1)
            np.testing.assert_array_equal(o2[:33], tracking_features(o1, held, previous_velocity=last[3:6]))
            expected = disturbance_estimate(env.nominal_plant, o1, last[3:6], held, limit, 0.01)
            np.testing.assert_array_equal(o2[33:36], expected.astype(np.float32))
            reference = _by_nominal_torque(env.nominal_plant, o1, last, held, limit, 0.01)
            np.testing.assert_allclose(expected, reference, rtol=1e-12, atol=1e-12)
            assert featured.observation_space.contains(o2)


def test_on_the_nominal_arm_the_estimate_reads_the_disturbance_it_cannot_observe():
    """paper-disturbed's arm is the nominal model plus Gamma_d = 5 sin 2t and the 3 sin 3t friction wobble:
    under a smooth torque held at 1 kHz, once the start's transient has passed (0.2 s), the estimate is that
    sum at the middle of the last step within 0.1 N m (friction and Coriolis read at the step's last
    velocity, not its mean; the 1 g mass error; the float32 observation)."""
    env = gym.make("ScaraRRP-v0", scenario="paper-disturbed", **ESTIMATE).unwrapped
    obs, _ = env.reset(seed=0)
    errors = []
    for k in range(500):
        obs, *_, info = env.step(np.float32(0.2) * np.sin(np.float32(k * 0.004) + np.arange(3, dtype=np.float32)))
        middle = info["t"] - env.dt / 2
        truth = 5.0 * np.sin(2.0 * middle) + 3.0 * np.sin(3.0 * middle)
        if k >= 200:
            errors.append(obs[33:36] * np.asarray(env.config.torque_limit) - truth)
    assert np.abs(errors).max() < 0.1  # N m, of a disturbance up to 8 N m


class _LinearPolicy:
    """A deterministic policy on featured observations of ``size`` entries (SB3's ``predict``)."""

    def __init__(self, size: int):
        self.weights = np.random.default_rng(7).normal(0.0, 0.3, (size, 3))

    def predict(self, obs, deterministic=True):
        return np.tanh(np.asarray(obs, dtype=np.float64) @ self.weights).astype(np.float32), None


def test_an_agent_computes_the_estimate_its_training_env_observed():
    """On a 100 Hz env, as the batched training env: the agent's own estimate gives the featured env's
    torques bit for bit; on the 1 kHz evaluation env with a hold of 10 it reads over its decision period."""
    policy = _LinearPolicy(36)
    featured = gym.make("ScaraRRP-v0", scenario="noisy", start="random", **SLOW, **ESTIMATE)
    obs, _ = featured.reset(seed=4)
    torques = []
    for _ in range(60):
        obs, *_, info = featured.step(policy.predict(obs)[0])
        torques.append(info["torque"])
    env = make_eval_env("noisy", 0, "random", **SLOW)
    agent = SB3Agent(env, policy, action_repeat=1, observation=ESTIMATE)
    obs, info = env.reset(seed=4)
    agent.reset()
    for k in range(60):
        obs, *_, info = env.step(agent.act(obs, info))
        np.testing.assert_array_equal(info["torque"], torques[k])

    seen = []
    recording = _LinearPolicy(36)
    recording.predict = lambda x, deterministic=True: seen.append(x) or policy.predict(x)
    env = make_eval_env("paper-disturbed", 0, "random")
    agent = SB3Agent(env, recording, action_repeat=10, observation=ESTIMATE)
    obs, info = env.reset(seed=2)
    agent.reset()
    decisions, held = [], []
    for k in range(300):
        if k % 10 == 0:
            decisions.append(obs.copy())
        action = agent.act(obs, info)
        if k % 10 == 0:
            held.append(np.clip(action, -1, 1))
        obs, *_, info = env.step(action)
    limit = np.asarray(env.unwrapped.config.torque_limit)
    plant = env.unwrapped.nominal_plant
    for i in range(1, len(decisions)):
        expected = disturbance_estimate(plant, decisions[i], decisions[i - 1][3:6], held[i - 1], limit, 0.01)
        np.testing.assert_array_equal(seen[i][33:36], expected.astype(np.float32))


def test_the_estimate_needs_the_previous_action_and_the_velocity_change():
    for missing in ("observe_previous_action", "observe_velocity_change"):
        with pytest.raises(ValueError, match=f"observe_disturbance_estimate=True needs .*{missing}=False"):
            gym.make("ScaraRRP-v0", **{**ESTIMATE, missing: False})
    with pytest.raises(ValueError, match="observe_disturbance_estimate=True needs tracking_features=True"):
        gym.make("ScaraRRP-v0", tracking_features=False, observe_disturbance_estimate=True)
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(ValueError, match="a trained agent's observe_disturbance_estimate needs its tracking_features"):
        SB3Agent(env, _LinearPolicy(15), observation={"observe_disturbance_estimate": True})
    with pytest.raises(ValueError, match="observe_disturbance_estimate reads the torque from the previous action"):
        SB3Agent(env, _LinearPolicy(36), observation=ESTIMATE, action_map="inverse-dynamics")
