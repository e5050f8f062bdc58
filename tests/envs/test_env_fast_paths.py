"""The single env's fast paths equal the one definition they skip (:func:`sarf_gym.physics.integrator.saturate`), and its
compiled step the reference on Python floats."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.physics.integrator import saturate
from sarf_gym.tasks.scenarios import SCENARIOS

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


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scenario": "paper-disturbed"},
        {"scenario": "noisy", "start": "rest"},
        {"scenario": "randomised", "tracking_features": True, "observe_previous_action": True},
        {"dt": 0.03, "horizon": 30.0},  # RK4 outside its stability region: the episode diverges
    ],
)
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


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_the_noisy_observation_clip_is_np_clip(scenario):
    """The observation's clip is ``minimum(maximum(.))``, which equals ``np.clip`` bit for bit except for a zero
    whose sign differs from a zero bound: no scenario has a zero bound, and on every other value they agree
    (the bounds themselves, both zeros, values beyond them, NaN)."""
    env = gym.make("ScaraRRP-v0", scenario=scenario).unwrapped
    low, high = env._obs_low, env._obs_high
    assert np.all(low != 0.0) and np.all(high != 0.0)
    rng = np.random.default_rng(3)
    rows = [rng.uniform(2 * low - 1, 2 * high + 1) for _ in range(200)]
    rows += [low.copy(), high.copy(), np.zeros(15), -np.zeros(15), np.full(15, np.nan), np.nextafter(high, np.inf)]
    for x in rows:
        ours = np.minimum(np.maximum(x, low), high)
        assert ours.tobytes() == np.clip(x, low, high).tobytes()


def test_the_noise_of_an_observation_is_its_std_times_its_standard_normal():
    """Each noisy observation is q, q' plus std x the block's standard normal of that step, from the env's
    generator, clipped: the block is scaled once, which gives the same products."""
    from sarf_gym.envs.scara_rrp import NOISE_BLOCK

    env = gym.make("ScaraRRP-v0", scenario="noisy", position_noise=0.2, velocity_noise=3.0).unwrapped
    obs, info = env.reset(seed=4)
    generator = np.random.default_rng()
    generator.bit_generator.state = env.np_random.bit_generator.state  # after the reset's draws
    for k in range(1, 3 * NOISE_BLOCK + 5):
        obs, _, terminated, truncated, info = env.step(np.array([0.3, -0.2, 0.1], np.float32))
        if k % NOISE_BLOCK == 0 or k == 1:
            block = generator.standard_normal((NOISE_BLOCK, 6)) if k % NOISE_BLOCK == 0 else None
        if block is None:
            continue  # the reset's block, drawn before the copy
        true = np.concatenate([info["q"], info["qd"], info["q_des"], info["qd_des"], info["qdd_des"]])
        true[0:6] += np.repeat([0.2, 3.0], 3) * block[k % NOISE_BLOCK]
        assert obs.tobytes() == np.clip(true, env._obs_low, env._obs_high).astype(np.float32).tobytes()
        assert not (terminated or truncated)
