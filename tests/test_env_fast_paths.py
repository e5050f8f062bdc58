"""The single env's fast paths equal the one definition they skip (:func:`sarf_gym.integrator.saturate`), and its
compiled step the reference on Python floats."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.integrator import saturate

EDGES = [0.0, -0.0, 0.5, -0.999999, 1.0, -1.0, np.nextafter(1.0, 0.0), np.nextafter(1.0, 2.0), 1.5, -7.0, 1e4, -1e-30]


def actions():
    rng = np.random.default_rng(0)
    rows = [np.array(row) for row in rng.choice(EDGES, size=(200, 3))]
    rows += list(rng.uniform(-1.5, 1.5, size=(200, 3)))
    rows += list(rng.uniform(-1.0, 1.0, size=(200, 3)))
    return rows


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.float16])
def test_the_applied_action_is_saturate_of_the_action(dtype):
    env = gym.make("ScaraRRP-v0").unwrapped
    env.reset(seed=0)
    limit = np.asarray(env.config.torque_limit)
    for action in actions():
        action = action.astype(dtype)
        reference = saturate(*(float(v) for v in action))
        _, _, terminated, truncated, info = env.step(action)
        assert info["torque"].tolist() == [a * lim for a, lim in zip(reference, limit)]
        assert env._previous == reference and all(type(v) is float for v in env._previous)
        assert info["saturated"] == any(abs(a) == 1.0 for a in reference)
        if terminated or truncated:
            env.reset(seed=0)


@pytest.mark.parametrize("action", [[True, False, True], [1, 0, -3], (0.5, -2, 1.0)])
def test_ints_bools_and_sequences_take_the_same_clip(action):
    env = gym.make("ScaraRRP-v0").unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.asarray(action) if isinstance(action, list) else action)
    reference = saturate(*(float(v) for v in action))
    assert env._previous == reference and all(type(v) is float for v in env._previous)
    assert info["torque"].tolist() == [a * lim for a, lim in zip(reference, env.config.torque_limit)]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_action_is_refused_on_either_path(bad):
    env = gym.make("ScaraRRP-v0").unwrapped
    env.reset(seed=0)
    state = env._state
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, bad, 0.0]))
    assert env._state == state


@pytest.mark.parametrize("kwargs", [
    {"scenario": "paper-disturbed"},
    {"scenario": "noisy", "start": "rest"},
    {"scenario": "randomised", "tracking_features": True, "observe_previous_action": True},
    {"dt": 0.03, "horizon": 30.0},  # RK4 outside its stability region: the episode diverges
])
def test_the_numba_backend_steps_as_the_reference_on_python_floats(kwargs):
    """Whole episodes (resets with drawn references and arms included) of the two backends: every observation,
    reward, flag and info entry the same bits."""
    envs = [gym.make("ScaraRRP-v0", backend=backend, **kwargs) for backend in ("numba", "numpy")]
    assert [env.unwrapped.backend for env in envs] == ["numba", "numpy"]
    rng = np.random.default_rng(5)
    outs = [env.reset(seed=3) for env in envs]
    for k in range(1500):
        action = rng.uniform(-1.2, 1.2, 3).astype(np.float32)
        outs = [env.step(action) for env in envs]
        (obs, reward, terminated, truncated, info), (obs2, reward2, terminated2, truncated2, info2) = outs
        np.testing.assert_array_equal(obs, obs2)
        assert (reward, terminated, truncated) == (reward2, terminated2, truncated2)
        for key in ("t", "q", "qd", "torque", "diverged"):
            np.testing.assert_array_equal(info[key], info2[key])
        assert info["reward_terms"] == info2["reward_terms"]
        if terminated or truncated:
            if kwargs.get("dt"):
                assert terminated and info["diverged"]
                return
            outs = [env.reset(seed=k) for env in envs]
    assert not kwargs.get("dt"), "the unstable step size should have diverged"
