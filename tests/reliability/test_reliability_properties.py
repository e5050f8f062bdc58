"""Property-based tests (hypothesis) of the env's documented contract, for the single env and the batched
env (both backends, both autoreset modes), over options (every scenario, and the learning formulation's
options: features, the previous action, the log reward, reward_scale, the increment weight, mixed starts,
random-sines and chirp references, mass randomisation), reset options (a partial reset too) and actions:

- every observation is finite, float32, of the space's shape and inside the observation space;
- every reward is finite and a cost (<= 0), and its terms in ``info["reward_terms"]`` are finite and add up
  to it;
- a step that leaves the box (``diverged``) terminates, and only such a step terminates;
- the applied torque is ``clip(action, -1, 1) * torque_limit``;
- options or reset options that break the contract are refused with a ValueError/TypeError at
  construction (naming the option) or reset, never later.

The CI sample runs 120 single-env and 24 batched-env examples (``@pytest.mark.slow(sample=True)``). The soak, at least 1e6 env
steps, is ``SARF_FUZZ=soak .venv/bin/python -m pytest -q --slow=all -s tests/reliability/test_reliability_properties.py``;
it prints the steps fuzzed, the inputs tried and how often each formulation option was drawn (docs/tried.md#tried-soak
has the last run's figures).
"""

from __future__ import annotations

import math
import os
from collections import Counter

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.tasks.references import REFERENCE_FAMILIES, REFERENCES
from sarf_gym.tasks.scenarios import FLOAT32_MAX, REWARD_MODES, REWARD_TERMS, REWARD_WEIGHT_KEYS, SCENARIOS, START_MODES

SOAK = os.environ.get("SARF_FUZZ") == "soak"
EXAMPLES = {"single": 3000 if SOAK else 120, "batched": 600 if SOAK else 24}
STEPS = 400 if SOAK else 60  # steps per example (at most)
COUNTS = {"env steps": 0, "examples": 0, "refused options": 0, "refused resets": 0, "resets": 0}
FORMULATION_COUNTS = Counter()  # accepted examples using each option of the learning formulation

# Floats from tiny to float32's limits and beyond, and the extremes that break naive code.
EXTREME = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e38, -1e38, 3.4e38, -3.4e38, 1e300, -1e300, 1.0000001])
ACTION_VALUE = st.one_of(st.floats(-2.0, 2.0), st.floats(width=32, allow_nan=False, allow_infinity=False), EXTREME)


def positive_float(low, high):
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


# extremes a third of the time (1e300 overflows any cost and is refused; 5e-324 is the smallest float)
WEIGHT = st.one_of(positive_float(0.0, 1e6), positive_float(0.0, 10.0), st.sampled_from([1e300, 5e-324]))
OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "scenario": st.sampled_from(list(SCENARIOS)),
        "dt": positive_float(1e-4, 0.05),
        "substeps": st.integers(1, 3),
        "disturbance": st.booleans(),
        "disturbance_sign": st.sampled_from([1, -1, 1.0, -1.0]),
        "friction": st.booleans(),
        "mass_uncertainty": positive_float(-0.79, 100.0),
        "payload": st.one_of(positive_float(0.0, 100.0), positive_float(0.0, 2.0), st.just(1e30)),
        "torque_limit": st.one_of(positive_float(1e-3, 1e6), st.tuples(*[positive_float(1e-3, 1e30)] * 3)),
        "position_noise": positive_float(0.0, 10.0),
        "velocity_noise": positive_float(0.0, 100.0),
        "reward_weights": st.fixed_dictionaries({}, optional={k: WEIGHT for k in REWARD_WEIGHT_KEYS}),
        "reference": st.sampled_from([*REFERENCES, *REFERENCE_FAMILIES]),
        "start": st.sampled_from(START_MODES),
        "start_noise": positive_float(0.0, 5.0),
        "position_limit": st.one_of(positive_float(1e-3, 1e3), st.sampled_from([1e30, FLOAT32_MAX])),
        "velocity_limit": st.one_of(positive_float(1e-3, 1e4), st.sampled_from([1e30, FLOAT32_MAX])),
        # the learning formulation (issue 10)
        "reference_start_share": positive_float(0.0, 1.0),
        "mass_randomisation": st.tuples(positive_float(0.0, 0.85), positive_float(0.0, 0.55)),  # m2 = 0.8, m3 = 0.5
        "reward": st.sampled_from(REWARD_MODES),
        "reward_sigma": st.one_of(positive_float(1e-9, 10.0), st.sampled_from([5e-324, 1e-300, 1e300])),
        "reward_scale": st.one_of(positive_float(1e-6, 1e3), st.sampled_from([1e-300, 1e300])),
        "tracking_features": st.booleans(),
        "feature_scales": st.tuples(
            *[st.one_of(positive_float(1e-6, 10.0), positive_float(1e-3, 1.0), st.sampled_from([5e-324, 1e-250, 1e300]))] * 2
        ),
        "observe_previous_action": st.booleans(),
        "error_integral_time": st.one_of(positive_float(1e-6, 100.0), st.sampled_from([5e-324, 1e300])),
    },
)
# the formulation's options drawn more often: without them most examples would keep the defaults
FORMULATION = st.fixed_dictionaries(
    {},
    optional={
        "scenario": st.sampled_from(["randomised", "chirp"]),
        "reference": st.sampled_from(["random-sines", "chirp"]),
        "reward": st.just("log"),
        "tracking_features": st.just(True),
        "observe_previous_action": st.just(True),
        "observe_error_integral": st.just(True),
        "start": st.just("mixed"),
        "reward_weights": st.fixed_dictionaries({"increment": positive_float(0.0, 10.0)}),
    },
)
ENV_OPTIONS = st.one_of(OPTIONS, st.tuples(OPTIONS, FORMULATION).map(lambda pair: {**pair[0], **pair[1]}))
RESET_OPTIONS = st.one_of(
    st.none(),
    st.fixed_dictionaries(
        {},
        optional={
            "start": st.sampled_from(START_MODES),
            "start_noise": positive_float(0.0, 5.0),
            "q0": st.lists(positive_float(-5.0, 5.0), min_size=3, max_size=3),
            "qd0": st.lists(positive_float(-50.0, 50.0), min_size=3, max_size=3),
        },
    ),
)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], derandomize=not SOAK)


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    print(f"\nreliability fuzz: {COUNTS}\nformulation options among the examples: {dict(sorted(FORMULATION_COUNTS.items()))}")


def horizon_options(options: dict) -> dict:
    """A short episode, so that truncation and autoreset happen within the steps of an example."""
    dt = options.get("dt", 1e-3)
    return {**options, "horizon": dt * 40}


def refused(exc: Exception, options: dict) -> None:
    """A refusal at construction names the option (or the scenario's option) it is about."""
    names = (*options, *(SCENARIOS[options["scenario"]].options if "scenario" in options else ()))
    assert any(name in str(exc) for name in names), exc
    COUNTS["refused options"] += 1


def count_formulation(config) -> None:
    """Which options of the learning formulation an accepted example's config uses (scenarios included)."""
    reference = config.reference if isinstance(config.reference, str) else type(config.reference).__name__
    used = {
        "tracking_features": config.tracking_features,
        "observe_previous_action": config.tracking_features and config.observe_previous_action,
        "observe_error_integral": config.observe_error_integral,
        "reward=log": config.reward == "log",
        "reward_scale != 1": config.reward_scale != 1.0,
        "increment weight > 0": config.reward_weights["increment"] > 0,
        "start=mixed": config.start == "mixed",
        f"reference={reference}": reference in ("random-sines", "chirp"),
        "mass_randomisation": config.mass_randomisation != (0.0, 0.0),
    }
    FORMULATION_COUNTS.update(name for name, on in used.items() if on)


def make_single(options):
    try:
        return gym.make("ScaraRRP-v0", **horizon_options(options))
    except ValueError as exc:  # refused up front, with the option named
        refused(exc, options)
        return None


def refused_reset(exc: Exception) -> None:
    """Only an explicit start outside the box, or reset options drawing outside it, is refused at reset."""
    assert "lies outside" in str(exc) or "draws |q0| up to" in str(exc), exc
    COUNTS["refused resets"] += 1


def check_observation(space, obs):
    assert obs.dtype == np.float32 and obs.shape == space.shape and np.all(np.isfinite(obs)), obs
    assert space.contains(obs), (obs, space)


def check_reward(reward, terms):
    """A finite cost (never a gain), whose terms in info are finite and add up to it."""
    values = [terms[key] for key in REWARD_TERMS]
    assert np.all(np.isfinite(reward)) and np.all(reward <= 0), reward
    assert all(np.all(np.isfinite(v)) for v in values), terms
    np.testing.assert_allclose(np.sum(values, axis=0), reward, rtol=1e-9, atol=1e-300)


def expected_torque(action, limit):
    return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * np.asarray(limit)


@pytest.mark.slow(sample=True)
@settings(max_examples=EXAMPLES["single"], **SETTINGS)
@given(
    options=ENV_OPTIONS,
    reset_options=RESET_OPTIONS,
    seed=st.integers(0, 2**32 - 1),
    actions=st.lists(st.tuples(ACTION_VALUE, ACTION_VALUE, ACTION_VALUE), min_size=1, max_size=8),
)
def test_single_env_keeps_its_contract(options, reset_options, seed, actions):
    env = make_single(options)
    if env is None:
        return
    COUNTS["examples"] += 1
    base = env.unwrapped
    count_formulation(base.config)
    try:
        obs, info = env.reset(seed=seed, options=reset_options)
    except ValueError as exc:
        refused_reset(exc)
        return
    check_observation(base.observation_space, obs)
    check_reward(0.0, info["reward_terms"])
    limit = base.config.torque_limit
    rng = np.random.default_rng(seed)
    for k in range(STEPS):
        action = (
            np.asarray(actions[k % len(actions)], dtype=np.float64)
            if k < len(actions)
            else rng.uniform(-1.5, 1.5, 3).astype(np.float32)
        )
        obs, reward, terminated, truncated, info = env.step(action)
        COUNTS["env steps"] += 1
        check_observation(base.observation_space, obs)
        assert isinstance(reward, float) and math.isfinite(reward)
        check_reward(reward, info["reward_terms"])
        assert terminated == info["diverged"]
        np.testing.assert_array_equal(info["torque"], expected_torque(action, limit))
        if terminated or truncated:
            obs, info = env.reset(options=reset_options)
            COUNTS["resets"] += 1
            check_observation(base.observation_space, obs)


BATCHED_RESET_OPTIONS = st.one_of(
    st.none(),
    st.fixed_dictionaries(
        {},
        optional={
            "start": st.sampled_from(START_MODES),
            "start_noise": positive_float(0.0, 5.0),
            "q0": st.lists(positive_float(-5.0, 5.0), min_size=3, max_size=3).map(np.array),
        },
    ),
)


@pytest.mark.slow(sample=True)
@settings(max_examples=EXAMPLES["batched"], **SETTINGS)
@given(
    options=ENV_OPTIONS,
    reset_options=BATCHED_RESET_OPTIONS,
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 24),
    backend=st.sampled_from(["numba", "numpy"]),
    autoreset_mode=st.sampled_from(["next_step", "same_step"]),
    scale=st.sampled_from([1.0, 1.5, 1e3, 3.4e38]),
    partial_reset=st.booleans(),
)
def test_batched_env_keeps_its_contract(options, reset_options, seed, n, backend, autoreset_mode, scale, partial_reset):
    try:
        venv = ScaraRRPVectorEnv(n, backend=backend, autoreset_mode=autoreset_mode, **horizon_options(options))
    except ValueError as exc:
        refused(exc, options)
        return
    COUNTS["examples"] += 1
    count_formulation(venv.config)
    try:
        obs, info = venv.reset(seed=seed, options=reset_options)
    except ValueError as exc:
        refused_reset(exc)
        return
    space = venv.single_observation_space
    assert obs.shape == (n, *space.shape)
    for row in obs:
        check_observation(space, row)
    check_reward(np.zeros(n), info["reward_terms"])
    rng = np.random.default_rng(seed)
    limit = venv.config.torque_limit
    needs_reset = np.zeros(n, bool)
    for k in range(STEPS):
        if partial_reset and k == STEPS // 2:  # some envs reset mid-run; the others keep their episode
            mask = rng.random(n) < 0.5
            mask[rng.integers(n)] = True
            obs, info = venv.reset(options={**(reset_options or {}), "reset_mask": mask})
            for row in obs:
                check_observation(space, row)
            needs_reset[mask] = False
        actions = (rng.uniform(-1.0, 1.0, (n, 3)) * scale).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(actions)
        COUNTS["env steps"] += n
        assert obs.shape == (n, *space.shape)
        for i in range(n):
            check_observation(space, obs[i])
            if "final_obs" in info and info["_final_obs"][i]:
                check_observation(space, info["final_obs"][i])
        final = info.get("final_info", info)  # same-step autoreset: the ended envs' step is in final_info
        diverged = final["diverged"]
        np.testing.assert_array_equal(terminated, diverged)
        done = terminated | truncated
        terms = {key: np.where(done, final["reward_terms"][key], info["reward_terms"][key]) for key in REWARD_TERMS}
        check_reward(reward, terms)
        if "final_info" in info:  # the envs just reset start with zero terms
            assert all(np.all(info["reward_terms"][key][done] == 0.0) for key in REWARD_TERMS)
        COUNTS["resets"] += int(done.sum())
        stepped = ~needs_reset  # next-step autoreset: those envs only reset, and apply no torque
        torque = final["torque"]
        expected = expected_torque(actions, limit)
        if autoreset_mode == "same_step":
            np.testing.assert_array_equal(torque[done], expected[done])
            np.testing.assert_array_equal(info["torque"][~done], expected[~done])
        else:
            np.testing.assert_array_equal(torque[stepped], expected[stepped])
            assert np.all(reward[needs_reset] == 0.0)
            needs_reset = done
