"""actuator_delay and sensor_delay: the torque is the action of d steps before (0 until one has arrived), the
observed q and q' the measurement of d steps before (the reset's until then), the reference never delayed;
the batched env is bit-equal to single envs with them, and bad values are refused by name."""

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from test_vector_env import assert_steps_equal, batched, singles

import sarf_gym  # noqa: F401
from sarf_gym.tasks.features import tracking_features
from sarf_gym.tasks.scenarios import make_config

BACKENDS = ["numba", "numpy"]
DT = 1e-3


def make(**kwargs):
    return gym.make("ScaraRRP-v0", **kwargs).unwrapped


def random_actions(count, seed=0, spread=1.3):
    """Actions beyond the limits too, so that the clip and ``saturated`` are delayed with them."""
    return list(np.random.default_rng(seed).uniform(-spread, spread, (count, 3)).astype(np.float32))


def clip(action):
    return [min(max(float(v), -1.0), 1.0) for v in action]


# --- (1) actuator_delay ------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("d", [1, 4])
def test_an_actuator_delay_drives_the_arm_with_the_actions_shifted_by_d(backend, d):
    """Bit for bit the undelayed env driven by d zero actions then the same actions: the same states, torque,
    saturation and observation; the reward's action terms price this step's command."""
    kw = {"scenario": "noisy", "start": "random", "horizon": 0.1, "backend": backend, "reward_weights": {"increment": 0.5}}
    delayed, plain = make(actuator_delay=d * DT, **kw), make(**kw)
    actions = random_actions(60)
    shifted = [np.zeros(3, np.float32)] * d + actions
    for seed in (3, 4):  # a second episode: the reset empties the delay line
        delayed.reset(seed=seed)
        plain.reset(seed=seed)
        previous = [0.0, 0.0, 0.0]
        for k, (action, applied) in enumerate(zip(actions, shifted), start=1):
            obs, _, _, _, info = delayed.step(action)
            obs0, _, _, _, info0 = plain.step(applied)
            np.testing.assert_array_equal(obs, obs0)
            for key in ("q", "qd", "tracking_error", "torque"):
                np.testing.assert_array_equal(info[key], info0[key], err_msg=key)
            assert info["saturated"] == info0["saturated"]
            expected = [0.0, 0.0, 0.0] if k <= d else clip(actions[k - 1 - d])
            assert info["torque"].tolist() == [u * 100.0 for u in expected]
            for term in ("position", "velocity"):
                assert info["reward_terms"][term] == info0["reward_terms"][term]
            u = clip(action)
            assert info["reward_terms"]["torque"] == -(0.001 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]))
            du = [a - p for a, p in zip(u, previous)]
            assert info["reward_terms"]["increment"] == -(0.5 * (du[0] * du[0] + du[1] * du[1] + du[2] * du[2]))
            assert delayed._previous == tuple(u)
            previous = u


def test_the_previous_action_feature_is_the_command_not_the_delayed_torque():
    env = make(actuator_delay=3 * DT, tracking_features=True, observe_previous_action=True, horizon=0.05)
    env.reset(seed=0)
    for action in random_actions(10):
        obs, _, _, _, info = env.step(action)
        np.testing.assert_array_equal(obs[27:30], np.array(clip(action), np.float32))


def test_an_action_that_is_not_finite_is_refused_at_the_step_it_is_given():
    env = make(actuator_delay=2 * DT, horizon=0.05)
    env.reset(seed=0)
    env.step(np.full(3, 0.5, np.float32))
    state = (env.q, env.qd, list(env._commands))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.1, np.nan, 0.0], np.float32))
    np.testing.assert_array_equal(env.q, state[0])
    np.testing.assert_array_equal(env.qd, state[1])
    assert env._commands == state[2]


# --- (2) sensor_delay --------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("d", [1, 5])
def test_a_sensor_delay_observes_the_measurement_of_d_steps_before(backend, d):
    """Entries 0-5 (q, q' with their noise) are the undelayed env's of step k - d (the reset's before), the
    reference entries those of step k; info's state is the true, undelayed one; the features follow the
    delayed measurement."""
    kw = {"scenario": "noisy", "start": "random", "horizon": 0.1, "backend": backend}
    for features in ({}, {"tracking_features": True}):
        delayed, plain = make(sensor_delay=d * DT, **kw, **features), make(**kw)
        for seed in (5, 6):  # a second episode: the reset refills the delay line
            obs, info = delayed.reset(seed=seed)
            obs0, info0 = plain.reset(seed=seed)
            seen, truth = [obs], [obs0]
            np.testing.assert_array_equal(info["q"], info0["q"])
            for action in random_actions(40, seed):
                obs, reward, _, _, info = delayed.step(action)
                obs0, reward0, _, _, info0 = plain.step(action)
                seen.append(obs)
                truth.append(obs0)
                assert reward == reward0  # the reward prices the true state
                for key in ("q", "qd", "tracking_error", "torque"):
                    np.testing.assert_array_equal(info[key], info0[key], err_msg=key)
                assert info["privileged"]["G"].tolist() == info0["privileged"]["G"].tolist()
            for k, obs in enumerate(seen):
                np.testing.assert_array_equal(obs[0:6], truth[max(k - d, 0)][0:6], err_msg=f"step {k}")
                np.testing.assert_array_equal(obs[6:15], truth[k][6:15], err_msg=f"step {k}")
                if features:
                    np.testing.assert_array_equal(obs, tracking_features(obs[:15]))
            assert not np.array_equal(seen[d + 1][0:6], truth[d + 1][0:6])  # delayed, not the same


def test_both_delays_together_are_the_actuator_delay_then_the_sensor_delay():
    kw = {"scenario": "noisy", "start": "reference", "horizon": 0.05}
    both, plain = make(actuator_delay=2 * DT, sensor_delay=3 * DT, **kw), make(**kw)
    actions = random_actions(30)
    shifted = [np.zeros(3, np.float32)] * 2 + actions
    seen, truth = [both.reset(seed=1)[0]], [plain.reset(seed=1)[0]]
    for action, applied in zip(actions, shifted):
        seen.append(both.step(action)[0])
        truth.append(plain.step(applied)[0])
    for k, obs in enumerate(seen):
        np.testing.assert_array_equal(obs[0:6], truth[max(k - 3, 0)][0:6])
        np.testing.assert_array_equal(obs[6:], truth[k][6:])


# --- (3) the batched env -----------------------------------------------------------------------------

DELAYED = [
    # diverges (termination, autoreset), with noise, features and every memory of the observation
    {
        "scenario": "payload",
        "dt": 0.03,
        "horizon": 3.0,
        "start": "reference",
        "actuator_delay": 0.06,
        "sensor_delay": 0.09,
        "position_noise": 1e-3,
        "velocity_noise": 1e-2,
        "tracking_features": True,
        "observe_previous_action": True,
        "observe_velocity_change": True,
        "observe_error_integral": True,
    },
    # truncations of short episodes, randomised references and masses, no noise
    {"scenario": "randomised", "horizon": 0.03, "actuator_delay": 0.005, "sensor_delay": 0.002},
    # one delay at a time
    {"scenario": "noisy", "horizon": 0.04, "start": "random", "actuator_delay": 0.003},
    {
        "scenario": "paper-disturbed",
        "horizon": 0.04,
        "start": "random",
        "sensor_delay": 0.004,
        "tracking_features": True,
        "observe_velocity_change": True,
    },
]


@pytest.mark.parametrize("autoreset_mode", ["next_step", pytest.param("same_step", marks=pytest.mark.integration)])
@pytest.mark.parametrize("backend", ["numba", pytest.param("numpy", marks=pytest.mark.integration)])
@pytest.mark.parametrize("kw", DELAYED, ids=["diverging", "randomised", "actuator", "sensor"])
def test_the_batched_env_with_delays_is_bit_equal_to_single_envs(kw, backend, autoreset_mode):
    """With full resets, reset_mask resets (each env's delay lines reset alone) and autoresets."""
    n = 5
    venv = batched(n, backend=backend, autoreset_mode=autoreset_mode, **kw)
    sync = singles(n, autoreset_mode=autoreset_mode, **kw)
    rng = np.random.default_rng(2)
    ends = 0
    for episode in range(2):
        o1, i1 = venv.reset(seed=10 + episode)
        o2, i2 = sync.reset(seed=10 + episode)
        np.testing.assert_array_equal(o1, o2)
        for k in range(100):
            if k % 23 == 11:
                mask = rng.random(n) < 0.5
                mask[k % n] = True
                seed = None if k % 2 else k
                o1, _ = venv.reset(seed=seed, options={"reset_mask": mask})
                o2, _ = sync.reset(seed=seed, options={"reset_mask": mask})
                np.testing.assert_array_equal(o1, o2)  # the other envs keep their delayed observation
            a = rng.uniform(-1.3, 1.3, (n, 3)).astype(np.float32)
            assert_steps_equal(venv.step(a), sync.step(a))
            ends += int(np.sum(sync._terminations | sync._truncations))
    assert ends > 0  # autoreset exercised


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_batched_env_refuses_a_non_finite_action_before_anything_changes(backend):
    kw = {"horizon": 0.002, "actuator_delay": 0.002, "sensor_delay": 0.001}
    venv, sync = batched(2, backend=backend, **kw), singles(2, **kw)
    venv.reset(seed=0)
    sync.reset(seed=0)
    a = np.full((2, 3), 0.4, np.float32)
    assert_steps_equal(venv.step(a), sync.step(a))
    bad = a.copy()
    bad[1, 2] = np.inf
    with pytest.raises(ValueError, match=r"action of env 1 must be finite"):
        venv.step(bad)
    assert_steps_equal(venv.step(a), sync.step(a))  # the episode ends here: both envs autoreset next
    assert sync._autoreset_envs.all()
    bad[0] = np.nan  # ignored: the envs only reset on this step, as with SyncVectorEnv
    bad[1] = 0.2
    assert_steps_equal(venv.step(bad), sync.step(bad))
    for _ in range(3):
        assert_steps_equal(venv.step(-a), sync.step(-a))


# --- (4) bad values ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["actuator_delay", "sensor_delay"])
@pytest.mark.parametrize(
    "value", [-0.001, 0.0015, 0.2, 0.1 + 1e-9, math.nan, math.inf, True, np.bool_(False), "0.003", None, [0.001], 1e-15]
)
def test_a_bad_delay_is_refused_with_its_value_named(name, value):
    message = rf"{name} must be a whole number of control periods dt = 0\.001 s .*at most 0\.1 s.*got {re.escape(repr(value))}"
    with pytest.raises(ValueError, match=message):
        make_config(**{name: value})
    with pytest.raises(ValueError, match=name):
        gym.make("ScaraRRP-v0", **{name: value})
    with pytest.raises(ValueError, match=name):
        batched(2, **{name: value})


def test_a_delay_of_more_than_a_thousand_periods_is_refused():
    with pytest.raises(ValueError, match=r"sensor_delay .*1000 periods, got 0\.01 \(10000 periods\)"):
        make_config(dt=1e-6, horizon=0.01, sensor_delay=0.01)


@pytest.mark.parametrize(
    "value, dt, steps",
    [
        (0.0, 1e-3, 0),
        (0.003, 1e-3, 3),
        (np.float64(0.002), 1e-3, 2),
        (0.1, 1e-3, 100),
        (0.003 * (1 + 1e-12), 1e-3, 3),
        (0.03, 0.01, 3),
        (0.09, 0.03, 3),
        (0.1, 0.05, 2),
    ],
)
def test_whole_periods_are_accepted(value, dt, steps):
    cfg = make_config(dt=dt, horizon=1.0, actuator_delay=value, sensor_delay=value)
    assert cfg.actuator_delay_steps == cfg.sensor_delay_steps == steps
    assert type(cfg.actuator_delay) is float


def test_the_defaults_are_no_delay():
    cfg = make_config()
    assert cfg.actuator_delay == cfg.sensor_delay == 0.0
    env = make()
    assert env._commands is None and env._measured is None


# --- (5) Gymnasium's checker -------------------------------------------------------------------------


def test_gymnasium_check_env_passes_with_delays():
    from gymnasium.utils.env_checker import check_env

    for kwargs in (
        {"actuator_delay": 0.002, "sensor_delay": 0.003},
        {
            "scenario": "noisy",
            "start": "random",
            "actuator_delay": 0.01,
            "sensor_delay": 0.001,
            "tracking_features": True,
            "observe_velocity_change": True,
        },
    ):
        env = gym.make("ScaraRRP-v0", **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
        env.close()
