"""The agents on the paper-disturbed scenario, 5 s at 1 kHz: what the baseline must show."""

import gymnasium as gym
import numpy as np
import pytest

from sarf_gym import agents
from sarf_gym.agents.classical import DEFAULT_K_MAX
from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout
from sarf_gym.evaluation.table2 import per_second_mse


def run(name, start, scenario="paper-disturbed", seed=0, **kwargs):
    env = make_eval_env(scenario, seed, start)
    return rollout(env, agents.make(name, env, **kwargs), seed)


@pytest.fixture(scope="module")
def vsc_reference():
    return run("rbf-fuzzy-vsc", "reference")


@pytest.fixture(scope="module")
def vsc_rest():
    return run("rbf-fuzzy-vsc", "rest")


def test_registry_names_and_errors():
    assert {"rbf-fuzzy-vsc", "rbf-fuzzy-vsc-kd", "fuzzy-vsc-nominal", "smc-sign", "smc-sat", "computed-torque",
            "pd"} <= set(agents.names())
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(ValueError, match=r"unknown agent 'lqr'; known agents: \[.*'pd'"):
        agents.make("lqr", env)
    with pytest.raises(ValueError, match="switching"):
        agents.make("smc-sign", env, switching="tanh")
    with pytest.raises(ValueError, match="lam"):
        agents.make("rbf-fuzzy-vsc", env, lam=-1)
    with pytest.raises(ValueError, match=r"unknown network hyperparameter\(s\) \['rate'\]"):
        agents.make("rbf-fuzzy-vsc", env, network={"rate": 1})
    with pytest.raises(ValueError, match="training must be 'privileged' or 'measured'"):
        agents.make("rbf-fuzzy-vsc", env, training="oracle")
    with pytest.raises(ValueError, match="filter_time"):
        agents.make("rbf-fuzzy-vsc-measured", env, filter_time=-1)


def test_rbf_fuzzy_vsc_tracks_smoothly_from_the_reference(vsc_reference):
    m = episode_metrics(vsc_reference)
    assert m["rms_error_after_1s"].max() <= 2e-3
    assert np.all(m["torque_tv_per_s"] <= 200)
    assert np.all(m["torque_reversals_per_s"] <= 50)
    assert not vsc_reference.diverged


def test_sign_smc_at_the_same_k_max_chatters():
    traj = run("smc-sign", "reference", k_max=DEFAULT_K_MAX)
    m = episode_metrics(traj)
    assert np.all(m["torque_tv_per_s"] > 5000)  # rbf-fuzzy-vsc: below 200
    assert np.all(m["torque_reversals_per_s"] > 300)  # rbf-fuzzy-vsc: below 50
    assert np.all(m["torque_hf_share"] > 0.1)


def test_from_rest_the_paper_law_reaches_slowly(vsc_rest):
    settling = episode_metrics(vsc_rest)["settling_time"]
    assert settling.max() > 2.0  # no linear term in s: K saturates at k_max far from the surface
    assert np.all(np.isfinite(settling))


def test_the_linear_term_option_reaches_within_one_second_without_chattering():
    traj = run("rbf-fuzzy-vsc-kd", "rest")
    m = episode_metrics(traj)
    after_1s = traj.t >= 1.0
    assert np.abs(traj.q - traj.q_des)[after_1s].max() < 1e-2
    assert np.all(m["torque_tv_per_s"] <= 200)
    assert np.all(m["torque_reversals_per_s"] <= 50)


def test_network_errors_two_ways_differ(vsc_reference):
    t = vsc_reference.step_times
    for net in ("M", "C", "F"):
        prior = per_second_mse(t, vsc_reference.telemetry["prior_mse"][net])
        frozen = per_second_mse(t, vsc_reference.extras["frozen_mse"][net])
        assert np.all(np.isfinite(prior)) and np.all(np.isfinite(frozen))
        assert prior[-1] < prior[0]  # online, the a-priori error falls as the network adapts
        # the network frozen at the end has not learned the whole trajectory: it tracked it
        assert frozen[1:].mean() > 10 * prior[1:].mean()
    sizes = vsc_reference.telemetry["n_neurons"]
    assert all(sizes[n][-1] >= 1 for n in ("M", "C", "F"))


def test_telemetry_exposes_s_k_and_network_outputs(vsc_reference):
    tel = vsc_reference.telemetry
    for key in ("s", "K", "M_hat", "C_hat", "F_hat", "n_neurons", "prior_mse"):
        assert key in tel
    assert tel["s"].shape == (5000, 3) and tel["K"].shape == (5000, 3) and tel["M_hat"].shape == (5000, 4)
    assert np.all(tel["K"] >= 0) and np.all(tel["K"] <= DEFAULT_K_MAX)
    # the learned inertia is close to the true one along the run
    m_true = make_eval_env("paper-disturbed").unwrapped.plant.mass_matrix(vsc_reference.q[:-1])
    np.testing.assert_allclose(tel["M_hat"][1000:, 0], m_true[1000:, 0, 0], rtol=0.05)


@pytest.mark.parametrize("name", ["rbf-fuzzy-vsc", "smc-sat"])
def test_two_runs_with_one_seed_give_identical_torques(name):
    a = run(name, "reference", scenario="noisy", seed=3)
    b = run(name, "reference", scenario="noisy", seed=3)
    np.testing.assert_array_equal(a.torque, b.torque)


def test_nan_observation_is_a_clear_error():
    env = make_eval_env("paper-disturbed", 0)
    obs, info = env.reset(seed=0)
    for name in agents.names():
        agent = agents.make(name, env)
        agent.reset()
        bad = obs.copy()
        bad[4] = np.nan
        with pytest.raises(ValueError, match="observation entry 4 is nan"):
            agent.act(bad, info)
        with pytest.raises(ValueError, match=r"shape \(15,\)"):
            agent.act(obs[:10], info)


def test_predict_follows_sb3_and_refuses_without_info():
    env = make_eval_env("paper-disturbed", 0)
    obs, info = env.reset(seed=0)
    for name in ("pd", "computed-torque", "smc-sign", "smc-sat", "fuzzy-vsc-nominal"):
        action, state = agents.make(name, env).predict(obs, deterministic=True)
        assert action.shape == (3,) and action.dtype == np.float32 and state is None
    with pytest.raises(TypeError, match="needs the env's info"):
        agents.make("rbf-fuzzy-vsc", env).predict(obs)
    with pytest.raises(ValueError, match="needs info"):
        agents.make("rbf-fuzzy-vsc", env).act(obs, {})


def test_a_small_ds_scale_makes_the_fuzzy_gain_chatter():
    # the README's argument for ds_scale = 1000: with 20, s' from a 1 kHz backward difference switches K
    smooth = episode_metrics(run("fuzzy-vsc-nominal", "reference"))
    rough = episode_metrics(run("fuzzy-vsc-nominal", "reference", ds_scale=20.0))
    assert np.all(smooth["torque_reversals_per_s"] <= 50)
    assert rough["torque_reversals_per_s"][:2].min() > 300


@pytest.fixture(scope="module")
def measured_reference():
    return run("rbf-fuzzy-vsc-measured", "reference")


def test_measured_training_needs_no_privileged_info_and_beats_the_nominal_model(measured_reference):
    env = make_eval_env("paper-disturbed", 0)
    agent = agents.make("rbf-fuzzy-vsc-measured", env)
    assert not agent.uses_privileged_info and not agent.needs_info
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)  # no info at all
    assert action.shape == (3,)
    measured = episode_metrics(measured_reference)
    nominal = episode_metrics(run("fuzzy-vsc-nominal", "reference"))
    assert measured["rms_error_after_1s"].max() < nominal["rms_error_after_1s"].max() / 2
    assert np.all(measured["torque_tv_per_s"] <= 200) and np.all(measured["torque_reversals_per_s"] <= 50)


def test_measured_training_survives_measurement_noise():
    m = episode_metrics(run("rbf-fuzzy-vsc-measured", "reference", scenario="noisy"))
    assert m["rms_error_after_1s"].max() < 2e-3


def test_measured_training_with_the_linear_term_reaches_from_rest():
    traj = run("rbf-fuzzy-vsc-measured", "rest", k_d=10.0)
    assert np.abs(traj.q - traj.q_des)[traj.t >= 1.0].max() < 1e-2


@pytest.mark.parametrize("name", [n for n in agents.names()])
def test_every_agent_without_info_runs_under_sb3_evaluate_policy(name):
    """SB3's evaluate_policy passes (n, 15) batches and episode_start masks: each arm is its own episode, so
    two arms give the same return as one."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return Monitor(gym.make("ScaraRRP-v0", scenario="paper-disturbed", start="reference", horizon=0.1))

    agent = agents.make(name, make())
    if agent.needs_info:
        with pytest.raises(TypeError, match="needs the env's info"):
            agent.predict(np.zeros(15, dtype=np.float32))
        return
    one, _ = evaluate_policy(agent, DummyVecEnv([make]), n_eval_episodes=1)
    two, spread = evaluate_policy(agents.make(name, make()), DummyVecEnv([make, make]), n_eval_episodes=2)
    assert np.isfinite(one) and two == pytest.approx(one, rel=1e-6) and spread == pytest.approx(0.0, abs=1e-6 * abs(one))
