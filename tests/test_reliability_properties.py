"""Property-based tests (hypothesis) of the env's documented contract, for the single env and the batched
env (both backends, both autoreset modes), over options, reset options and actions:

- every observation is finite, float32, and inside the observation space; every reward is finite;
- a step that leaves the box (``diverged``) terminates, and only such a step terminates;
- the applied torque is ``clip(action, -1, 1) * torque_limit``;
- options or reset options that break the contract are refused with a ValueError/TypeError at
  construction or reset, never later.

The CI sample runs a few dozen examples (``@pytest.mark.slow(sample=True)``). The soak, at least 1e6 env
steps, is ``SARF_FUZZ=soak .venv/bin/python -m pytest -q --slow=all -s tests/test_reliability_properties.py``;
it prints the steps fuzzed and the inputs tried (notes/reliability.md has the last run's figures).
"""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.scenarios import FLOAT32_MAX, SCENARIOS, START_MODES

SOAK = os.environ.get("SARF_FUZZ") == "soak"
EXAMPLES = {"single": 3000 if SOAK else 25, "batched": 600 if SOAK else 6}
STEPS = 400 if SOAK else 60  # steps per example (at most)
COUNTS = {"env steps": 0, "examples": 0, "refused options": 0, "refused resets": 0}

# Floats from tiny to float32's limits and beyond, and the extremes that break naive code.
EXTREME = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e38, -1e38, 3.4e38, -3.4e38, 1e300, -1e300, 1.0000001])
ACTION_VALUE = st.one_of(st.floats(-2.0, 2.0), st.floats(width=32, allow_nan=False, allow_infinity=False), EXTREME)


def positive_float(low, high):
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


OPTIONS = st.fixed_dictionaries({}, optional={
    "scenario": st.sampled_from(list(SCENARIOS)),
    "dt": positive_float(1e-4, 0.05),
    "substeps": st.integers(1, 3),
    "disturbance": st.booleans(),
    "disturbance_sign": st.sampled_from([1, -1, 1.0, -1.0]),
    "friction": st.booleans(),
    "mass_uncertainty": positive_float(-0.79, 100.0),
    "payload": st.one_of(positive_float(0.0, 100.0), st.just(1e30)),
    "torque_limit": st.one_of(positive_float(1e-3, 1e6), st.tuples(*[positive_float(1e-3, 1e30)] * 3)),
    "position_noise": positive_float(0.0, 10.0),
    "velocity_noise": positive_float(0.0, 100.0),
    "reward_weights": st.fixed_dictionaries({}, optional={k: positive_float(0.0, 1e6)
                                                          for k in ("position", "velocity", "torque")}),
    "reference": st.sampled_from(["paper", "multi-sine"]),
    "start": st.sampled_from(START_MODES),
    "start_noise": positive_float(0.0, 5.0),
    "position_limit": st.one_of(positive_float(1e-3, 1e3), st.sampled_from([1e30, FLOAT32_MAX])),
    "velocity_limit": st.one_of(positive_float(1e-3, 1e4), st.sampled_from([1e30, FLOAT32_MAX])),
})
RESET_OPTIONS = st.one_of(st.none(), st.fixed_dictionaries({}, optional={
    "start": st.sampled_from(START_MODES),
    "start_noise": positive_float(0.0, 5.0),
    "q0": st.lists(positive_float(-5.0, 5.0), min_size=3, max_size=3),
    "qd0": st.lists(positive_float(-50.0, 50.0), min_size=3, max_size=3),
}))
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                derandomize=not SOAK)


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    print(f"\nreliability fuzz: {COUNTS}")


def horizon_options(options: dict) -> dict:
    """A short episode, so that truncation and autoreset happen within the steps of an example."""
    dt = options.get("dt", 1e-3)
    return {**options, "horizon": dt * 40}


def make_single(options):
    try:
        return gym.make("ScaraRRP-v0", **horizon_options(options))
    except ValueError as exc:  # refused up front, with the option named
        COUNTS["refused options"] += 1
        assert any(name in str(exc) for name in (*options, "reward", "reference")), exc
        return None


def check_observation(space, obs):
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs)), obs
    assert space.contains(obs), (obs, space)


def expected_torque(action, limit):
    return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * np.asarray(limit)


@pytest.mark.slow(sample=True)
@settings(max_examples=EXAMPLES["single"], **SETTINGS)
@given(options=OPTIONS, reset_options=RESET_OPTIONS, seed=st.integers(0, 2**32 - 1),
       actions=st.lists(st.tuples(ACTION_VALUE, ACTION_VALUE, ACTION_VALUE), min_size=1, max_size=8))
def test_single_env_keeps_its_contract(options, reset_options, seed, actions):
    env = make_single(options)
    if env is None:
        return
    COUNTS["examples"] += 1
    base = env.unwrapped
    try:
        obs, info = env.reset(seed=seed, options=reset_options)
    except ValueError as exc:  # only an explicit start outside the box, or reset options drawing outside it
        COUNTS["refused resets"] += 1
        assert "lies outside" in str(exc) or "draws |q0| up to" in str(exc), exc
        return
    check_observation(base.observation_space, obs)
    limit = base.config.torque_limit
    rng = np.random.default_rng(seed)
    for k in range(STEPS):
        action = np.asarray(actions[k % len(actions)], dtype=np.float64) if k < len(actions) else \
            rng.uniform(-1.5, 1.5, 3).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        COUNTS["env steps"] += 1
        check_observation(base.observation_space, obs)
        assert math.isfinite(reward)
        assert terminated == info["diverged"]
        np.testing.assert_array_equal(info["torque"], expected_torque(action, limit))
        if terminated or truncated:
            obs, info = env.reset(options=reset_options)
            check_observation(base.observation_space, obs)


@pytest.mark.slow(sample=True)
@settings(max_examples=EXAMPLES["batched"], **SETTINGS)
@given(options=OPTIONS, seed=st.integers(0, 2**32 - 1), n=st.integers(1, 24),
       backend=st.sampled_from(["numba", "numpy"]), autoreset_mode=st.sampled_from(["next_step", "same_step"]),
       scale=st.sampled_from([1.0, 1.5, 1e3, 3.4e38]))
def test_batched_env_keeps_its_contract(options, seed, n, backend, autoreset_mode, scale):
    try:
        venv = ScaraRRPVectorEnv(n, backend=backend, autoreset_mode=autoreset_mode, **horizon_options(options))
    except ValueError:
        COUNTS["refused options"] += 1
        return
    COUNTS["examples"] += 1
    try:
        obs, _ = venv.reset(seed=seed)
    except ValueError as exc:
        COUNTS["refused resets"] += 1
        assert "lies outside" in str(exc) or "draws |q0| up to" in str(exc), exc
        return
    space = venv.single_observation_space
    for row in obs:
        check_observation(space, row)
    rng = np.random.default_rng(seed)
    limit = venv.config.torque_limit
    needs_reset = np.zeros(n, bool)
    for _ in range(STEPS):
        actions = (rng.uniform(-1.0, 1.0, (n, 3)) * scale).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(actions)
        COUNTS["env steps"] += n
        assert np.all(np.isfinite(reward))
        for i in range(n):
            check_observation(space, obs[i])
            if "final_obs" in info and info["_final_obs"][i]:
                check_observation(space, info["final_obs"][i])
        diverged = info["final_info"]["diverged"] if "final_info" in info else info["diverged"]
        np.testing.assert_array_equal(terminated, diverged)
        stepped = ~needs_reset  # next-step autoreset: those envs only reset, and apply no torque
        torque = info["final_info"]["torque"] if "final_info" in info else info["torque"]
        done = terminated | truncated
        expected = expected_torque(actions, limit)
        if autoreset_mode == "same_step":
            np.testing.assert_array_equal(torque[done], expected[done])
            np.testing.assert_array_equal(info["torque"][~done], expected[~done])
        else:
            np.testing.assert_array_equal(torque[stepped], expected[stepped])
            needs_reset = done
