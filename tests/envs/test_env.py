"""ScaraRRP-v0: Gymnasium and SB3 conventions, options, bad input, divergence, determinism."""

import hashlib
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym.envs.scara_rrp import ScaraRRPEnv
from sarf_gym.physics.integrator import integrate
from sarf_gym.tasks.scenarios import SCENARIOS


def make(**kwargs):
    return gym.make("ScaraRRP-v0", **kwargs)


def test_gymnasium_check_env_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env

    for kwargs in ({}, {"scenario": "noisy", "start": "random", "render_mode": "rgb_array"}):
        env = make(**kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped, skip_render_check=False)
        env.close()


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(make(), warn=True)


def test_spaces_are_float32_boxes_with_the_documented_layout():
    env = make()
    assert env.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    assert env.observation_space.dtype == np.float32 and env.observation_space.shape == (15,)
    obs, info = env.reset(seed=0, options={"start": "reference"})
    assert obs.dtype == np.float32
    np.testing.assert_allclose(obs[0:3], info["q"], rtol=1e-6)
    np.testing.assert_allclose(obs[3:6], info["qd"], rtol=1e-6)
    np.testing.assert_allclose(obs[6:9], info["q_des"], rtol=1e-6)
    np.testing.assert_allclose(obs[9:12], info["qd_des"], rtol=1e-6)
    np.testing.assert_allclose(obs[12:15], info["qdd_des"], rtol=1e-6, atol=1e-6)
    # on the reference at t = 0: q = 1, q' = pi
    np.testing.assert_allclose(info["q"], 1.0)
    np.testing.assert_allclose(info["qd"], np.pi)


def test_registration_truncates_after_five_seconds():
    env = make()
    assert env.spec.max_episode_steps is None  # one truncation: the env's own horizon, no TimeLimit
    assert "TimeLimit" not in str(env)
    env.reset(seed=1)
    zero = np.zeros(3, np.float32)
    for k in range(5000):  # noqa: B007 (k is checked after the loop)
        _, _, terminated, truncated, info = env.step(zero)
        assert not terminated
        if truncated:
            break
    assert k == 4999 and truncated
    assert info["t"] == pytest.approx(5.0)


@pytest.mark.parametrize("max_episode_steps", [None, 30_000])
def test_horizon_sets_the_episode_length_and_the_penalty_through_gym_make(max_episode_steps):
    """gym.make("ScaraRRP-v0", horizon=10) runs 10 s, with or without a longer max_episode_steps, and a
    divergence costs the steps really left (10,000 - k), not those of a 5 s registration limit."""
    kw = {} if max_episode_steps is None else {"max_episode_steps": max_episode_steps}
    env = make(horizon=10.0, **kw)
    env.reset(seed=0)
    zero = np.zeros(3, np.float32)
    for k in range(1, 10_001):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated and truncated == (k == 10_000), k
    fast = make(horizon=10.0, velocity_limit=0.5, **kw)
    fast.reset(seed=0)
    for k in range(1, 100):  # noqa: B007 (k is used after the loop)
        _, reward, terminated, _, info = fast.step(np.ones(3, np.float32))
        if terminated:
            break
    assert terminated and info["diverged"]
    cost = -reward / (1 + 10_000 - k)  # the step's own cost: q, q' on the box edge, the action at 1
    q, qd = info["q"] - info["q_des"], info["qd"] - info["qd_des"]
    assert cost == pytest.approx(q @ q + 0.01 * qd @ qd + 0.003, rel=1e-9)


def test_own_horizon_truncates_with_another_dt():
    env = make(dt=2e-3, horizon=1.0)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, _, truncated, info = env.step(np.zeros(3, np.float32))
        steps += 1
    assert steps == 500 and info["t"] == pytest.approx(1.0)


def test_the_step_integrates_the_true_plant():
    env = make(scenario="payload").unwrapped
    env.reset(seed=0, options={"q0": [0.1, 0.2, 0.3], "qd0": [0.5, -0.5, 0.1]})
    action = np.array([0.3, -0.2, 0.5], np.float32)
    for _ in range(200):
        _, _, _, _, info = env.step(action)
    torque = action.astype(float) * 100.0
    q, qd = integrate(env.plant, [0.1, 0.2, 0.3], [0.5, -0.5, 0.1], torque, 0.0, 0.2, 1e-3)
    np.testing.assert_allclose(env.q, q, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(env.qd, qd, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(info["torque"], torque)
    assert env.t == pytest.approx(0.2)


def test_true_and_nominal_plants():
    env = make(scenario="paper-disturbed").unwrapped
    assert env.plant.m2 == pytest.approx(0.801) and env.nominal_plant.m2 == 0.8
    assert env.plant.disturbance_amplitude == 5.0
    assert env.nominal_plant.disturbance_amplitude == 0.0 and env.nominal_plant.friction_disturbance == 0.0
    q = np.array([0.1, 0.5, 0.2])
    assert not np.allclose(env.plant.mass_matrix(q), env.nominal_plant.mass_matrix(q), rtol=1e-6, atol=0)
    nominal = make(scenario="paper-nominal").unwrapped
    assert nominal.plant.m2 == 0.8 and nominal.plant.disturbance_amplitude == 0.0
    assert nominal.plant.friction_disturbance == 3.0  # the paper files 3 sin 3t under friction
    payload = make(scenario="payload").unwrapped
    assert payload.plant.m3 == pytest.approx(1.0) and payload.nominal_plant.m3 == 0.5
    frictionless = make(friction=False).unwrapped
    np.testing.assert_array_equal(frictionless.plant.friction(np.ones(3), 0.3), 0.0)
    flipped = make(disturbance_sign=-1).unwrapped
    np.testing.assert_allclose(flipped.plant.disturbance(0.5), -5 * np.sin(1.0))


def test_info_carries_the_documented_keys_and_privileged_terms():
    env = make()
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.2, 0.1, -0.1], np.float32))
    for key in ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "tracking_error", "torque", "saturated", "diverged", "privileged"):
        assert key in info
    np.testing.assert_allclose(info["tracking_error"], info["q"] - info["q_des"])
    u = env.unwrapped
    priv = info["privileged"]
    assert set(priv) == {"M", "C", "G", "F", "disturbance"}
    np.testing.assert_array_equal(priv["M"], u.plant.mass_matrix(u.q))
    np.testing.assert_array_equal(priv["C"], u.plant.coriolis_matrix(u.q, u.qd))
    np.testing.assert_array_equal(priv["G"], u.plant.gravity(u.q))
    np.testing.assert_array_equal(priv["F"], u.plant.friction(u.qd, u.t))
    np.testing.assert_array_equal(priv["disturbance"], u.plant.disturbance(u.t))
    with pytest.raises(KeyError, match="privileged terms are"):
        priv["qdd"]
    # info arrays are not overwritten by later steps
    kept = info["q"].copy()
    env.step(np.ones(3, np.float32))
    np.testing.assert_array_equal(info["q"], kept)


def test_actions_are_clipped_to_the_torque_limits():
    env = make(torque_limit=(50, 40, 30))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([2.0, -3.0, 0.5], np.float32))
    np.testing.assert_allclose(info["torque"], [50.0, -40.0, 15.0])
    assert info["saturated"]
    _, _, _, _, info = env.step(np.array([0.2, 0.0, 0.0], np.float32))
    assert not info["saturated"]


def test_reward_is_the_documented_tracking_cost():
    w = {"position": 2.0, "velocity": 0.5, "torque": 0.1}
    env = make(reward_weights=w)
    env.reset(seed=0)
    a = np.array([0.5, -0.25, 1.5], np.float32)
    _, reward, _, _, info = env.step(a)
    e = info["tracking_error"]
    ed = info["qd"] - info["qd_des"]
    u = np.clip(a.astype(float), -1, 1)
    assert reward == pytest.approx(-(2.0 * e @ e + 0.5 * ed @ ed + 0.1 * u @ u), rel=1e-12)


@pytest.mark.parametrize("start", ["rest", "reference", "random"])
def test_start_modes(start):
    env = make(start=start)
    _, info = env.reset(seed=3)
    if start == "rest":
        np.testing.assert_array_equal(info["q"], 0.0)
        np.testing.assert_array_equal(info["qd"], 0.0)
    elif start == "reference":
        np.testing.assert_allclose(info["q"], info["q_des"])
        np.testing.assert_allclose(info["qd"], info["qd_des"])
    else:
        _, other = env.reset(seed=4)
        assert not np.allclose(info["q"], other["q"])
        assert np.all(np.abs(info["q"] - 1.0) <= 1.5)
        assert np.all(np.abs(info["qd"]) <= np.pi)


def test_reset_options_set_the_initial_state_and_noise_randomises_it():
    env = make()
    _, info = env.reset(seed=0, options={"q0": [0.1, -0.2, 0.3], "qd0": (0.0, 1.0, 0.0)})
    np.testing.assert_array_equal(info["q"], [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(info["qd"], [0.0, 1.0, 0.0])
    _, a = env.reset(seed=5, options={"start_noise": 0.1})
    _, b = env.reset(seed=5, options={"start_noise": 0.1})
    _, c = env.reset(seed=6, options={"start_noise": 0.1})
    np.testing.assert_array_equal(a["q"], b["q"])
    assert not np.array_equal(a["q"], c["q"])
    assert 0 < np.abs(a["q"]).max() <= 0.1


def rollout_digest(seed: int, scenario: str = "noisy") -> str:
    env = make(scenario=scenario, start="random", start_noise=0.05)
    obs, _ = env.reset(seed=seed)
    h = hashlib.sha256(obs.tobytes())
    for k in range(300):
        a = np.array([np.sin(0.01 * k), np.cos(0.02 * k), 0.1], np.float32)
        obs, reward, *_ = env.step(a)
        h.update(obs.tobytes())
        h.update(np.float64(reward).tobytes())
    return h.hexdigest()


@pytest.mark.integration
def test_same_seed_same_rollout_in_this_process_and_another():
    assert rollout_digest(11) == rollout_digest(11)
    assert rollout_digest(11) != rollout_digest(12)
    here = os.path.dirname(os.path.abspath(__file__))  # this file's folder, wherever pytest runs from
    code = f"import sys; sys.path.insert(0, {here!r}); from test_env import rollout_digest; print(rollout_digest(11))"
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert other.stdout.strip() == rollout_digest(11)


def test_observation_noise_leaves_info_true():
    env = make(scenario="noisy")
    obs, info = env.reset(seed=0)
    assert not np.allclose(obs[:6], np.concatenate([info["q"], info["qd"]]), atol=1e-5)
    np.testing.assert_allclose(obs[6:], np.concatenate([info["q_des"], info["qd_des"], info["qdd_des"]]), atol=1e-6)


def test_divergence_ends_the_episode_with_a_flag_and_no_nan():
    # dt = 30 ms puts RK4 outside its stability region for the viscous term (h * 169 1/s > 2.8)
    env = make(dt=0.03, horizon=30.0, max_episode_steps=1000)
    obs, _ = env.reset(seed=0, options={"start": "reference"})
    terminated = False
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        assert env.observation_space.contains(obs)
        if terminated:
            break
    assert terminated and info["diverged"]
    assert reward < -1e6  # the cost of the steps left: ending early never pays


def test_stable_runs_do_not_flag_divergence():
    env = make(start="reference")
    env.reset(seed=0)
    for _ in range(100):
        *_, terminated, _, info = env.step(np.ones(3, np.float32))
    assert not terminated and not info["diverged"]


@pytest.mark.parametrize(
    "action,match",
    [
        (np.array([np.nan, 0, 0], np.float32), "finite"),
        (np.array([0, np.inf, 0], np.float32), "finite"),
        (np.zeros(2, np.float32), r"shape \(3,\)"),
        (np.zeros((3, 1), np.float32), r"shape \(3,\)"),
        ([0.0, 0.0], r"shape \(3,\)"),
        ("abc", r"3 numbers"),
        (None, r"3 numbers"),
    ],
)
def test_bad_actions_raise_clear_errors(action, match):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)


def test_step_before_reset_is_a_clear_error():
    env = ScaraRRPEnv()
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        _ = env.q


@pytest.mark.parametrize(
    "kwargs,exc,match",
    [
        ({"dtt": 1e-3}, TypeError, r"got an unexpected keyword argument 'dtt'; allowed"),
        ({"scenario": "paper"}, ValueError, r"unknown scenario 'paper'.*paper-nominal"),
        ({"dt": 0.0}, ValueError, "dt must be"),
        ({"dt": float("nan")}, ValueError, "dt must be"),
        ({"substeps": 0}, ValueError, "substeps"),
        ({"substeps": 1.5}, ValueError, "substeps"),
        ({"disturbance": "yes"}, ValueError, "disturbance must be True or False"),
        ({"disturbance_sign": 2}, ValueError, "disturbance_sign"),
        ({"mass_uncertainty": -1.0}, ValueError, "mass_uncertainty"),
        ({"payload": -0.1}, ValueError, "payload"),
        ({"torque_limit": (1, 2)}, ValueError, "torque_limit"),
        ({"torque_limit": -5}, ValueError, "torque_limit"),
        ({"position_noise": -1}, ValueError, "position_noise"),
        ({"reward_weights": {"pos": 1}}, ValueError, r"unknown reward_weights key\(s\) \['pos'\]"),
        ({"reward_weights": {"torque": -1}}, ValueError, "reward_weights"),
        (
            {"reference": "square"},
            ValueError,
            r"reference must be one of \['chirp', 'multi-sine', 'paper', 'random-sines', 'random-sines-wide'\]",
        ),
        ({"start": "home"}, ValueError, r"start must be one of \['rest', 'reference', 'random', 'mixed'\]"),
        ({"horizon": 1e-4}, ValueError, "horizon"),
        ({"render_mode": "ansi"}, ValueError, "render_mode"),
    ],
)
def test_bad_options_name_the_value_and_what_is_allowed(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ScaraRRPEnv(**kwargs)


def test_bad_options_through_gym_make_keep_their_message():
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        gym.make("ScaraRRP-v0", dtt=1)


@pytest.mark.parametrize(
    "options,match",
    [
        ({"q0": [0, 0]}, "q0 must be 3 finite numbers"),
        ({"qd0": [0, np.nan, 0]}, "qd0 must be 3 finite numbers"),
        ({"start": "x"}, "start must be one of"),
        ({"start_noise": -1}, "start_noise"),
        ({"x0": 1}, r"unknown reset option\(s\) \['x0'\]"),
        ({"q0": [1e6, 0, 0]}, "outside"),
    ],
)
def test_bad_reset_options(options, match):
    with pytest.raises(ValueError, match=match):
        make().reset(seed=0, options=options)


def test_scenarios_are_selectable_and_explicit_options_win():
    for name in SCENARIOS:
        env = make(scenario=name)
        env.reset(seed=0)
        env.step(np.zeros(3, np.float32))
    env = make(scenario="paper-nominal", disturbance=True).unwrapped
    assert env.plant.disturbance_amplitude == 5.0 and env.plant.m2 == 0.8
    assert make(scenario="multi-sine").unwrapped.reference.components[0][0][1] == pytest.approx(1.3)


def test_rgb_array_render_draws_the_arm():
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8
    env.unwrapped.reset(options={"q0": [1.5, 0.5, 0.8]})
    other = env.render()
    assert (frame != other).any()  # the drawing follows the state
    assert (frame < 255).any() and (frame == 255).any()
    env.close()


def test_human_render_runs_headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    env = make(render_mode="human", horizon=0.1)
    env.reset(seed=0)
    for _ in range(40):
        env.step(np.zeros(3, np.float32))
    env.close()


def test_limits_up_to_float32_max_keep_observations_finite_and_divergence_flagged():
    """The largest limits allowed (float32's max) still give finite observations inside the space: an
    unstable step size drives the state to overflow, and the episode ends as diverged."""
    from sarf_gym.tasks.scenarios import FLOAT32_MAX

    env = make(
        dt=0.05,
        horizon=100.0,
        position_limit=FLOAT32_MAX,
        velocity_limit=FLOAT32_MAX,
        reward_weights={"position": 0.0, "velocity": 0.0, "torque": 1.0},
    )
    obs, _ = env.reset(seed=0, options={"start": "reference"})
    for _ in range(2000):
        obs, reward, terminated, _, info = env.step(np.ones(3, np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs) and np.isfinite(reward)
        if terminated:
            break
    assert terminated and info["diverged"]
    with pytest.raises(ValueError, match="position_limit must be a finite number > 0 and <= 3.40"):
        make(position_limit=1e39)


def test_observation_noise_is_drawn_in_blocks_from_the_envs_generator():
    """The documented stream: after the start state, a block of NOISE_BLOCK x 6 standard normals, row j
    for the j-th observation since the block began (q, then q'), scaled by the noise's std, then clipped."""
    from sarf_gym.envs.scara_rrp import NOISE_BLOCK

    env = make(scenario="noisy", start="reference")
    obs, info = env.reset(seed=7)
    rng = np.random.default_rng(np.random.SeedSequence(7))  # gymnasium's np_random(seed)
    std = np.repeat([1e-3, 1e-2], 3)
    blocks = [rng.standard_normal((NOISE_BLOCK, 6))]
    zero = np.zeros(3, np.float32)
    for k in range(1, 2 * NOISE_BLOCK + 3):
        obs, _, _, _, info = env.step(zero)
        if k % NOISE_BLOCK == 0:
            blocks.append(rng.standard_normal((NOISE_BLOCK, 6)))
        true = np.concatenate([info["q"], info["qd"]])
        expected = (true + std * blocks[-1][k % NOISE_BLOCK]).astype(np.float32)
        np.testing.assert_array_equal(obs[:6], expected)


def test_the_signatures_show_every_option_with_its_default():
    import dataclasses
    import inspect

    from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
    from sarf_gym.tasks.scenarios import ScaraRRPConfig

    defaults = ScaraRRPConfig()
    vector_own = ["num_envs", "scenario", "max_episode_steps", "autoreset_mode", "render_mode", "backend"]
    for cls, own in ((ScaraRRPEnv, ["render_mode", "scenario", "backend"]), (ScaraRRPVectorEnv, vector_own)):
        params = inspect.signature(cls).parameters
        options = [f.name for f in dataclasses.fields(ScaraRRPConfig)]
        assert list(params) == own + options
        for name in options:
            assert params[name].kind is inspect.Parameter.KEYWORD_ONLY
            assert params[name].default == getattr(defaults, name)
    assert "horizon: 'float' = 5.0" in str(inspect.signature(ScaraRRPEnv))


def test_an_unknown_option_is_refused_in_pythons_own_words():
    """torchrl's GymEnv passes frameskip and retries without it when the error says, as Python does, "got an
    unexpected keyword argument 'frameskip'"; several unknown names are all listed, then the allowed ones."""
    with pytest.raises(TypeError, match=r"got an unexpected keyword argument 'frameskip'; allowed: \['scenario'"):
        gym.make("ScaraRRP-v0", frameskip=4)
    with pytest.raises(TypeError, match=r"argument 'a' \(unknown options: \['a', 'b'\]\); allowed"):
        gym.make("ScaraRRP-v0", b=1, a=2)
