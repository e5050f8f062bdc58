"""Batched classical controllers: row i of ``act`` over N arms is the single agent on arm i."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym.agents.batched import batched_names, make_batched
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv


@pytest.mark.parametrize("name", batched_names())
@pytest.mark.parametrize(
    "kw",
    [
        {"scenario": "paper-disturbed", "start": "random"},
        {"scenario": "noisy", "start": "mixed", "reference": "random-sines", "mass_randomisation": (0.1, 0.1)},
    ],
)
def test_batched_act_equals_n_single_agents_over_episodes(name, kw):
    n, steps = 5, 1500
    kw = {**kw, "horizon": 0.6}  # episodes end and restart: the agents are reset with them
    venv = ScaraRRPVectorEnv(n, autoreset_mode="same_step", **kw)
    singles = [gym.make("ScaraRRP-v0", **kw) for _ in range(n)]
    single_agents = [agents.make(name, env) for env in singles]
    batched = make_batched(name, venv)
    obs, _ = venv.reset(seed=7)
    single_obs = [env.reset(seed=7 + i)[0] for i, env in enumerate(singles)]
    for agent in single_agents:
        agent.reset()
    batched.reset()
    worst = 0.0
    for _ in range(steps):
        actions = batched.act(obs)
        expected = np.stack([agent.act(o, None) for agent, o in zip(single_agents, single_obs)])
        worst = max(worst, float(np.max(np.abs(actions - expected))))
        obs, _, term, trunc, _ = venv.step(actions)
        done = term | trunc
        for i, env in enumerate(singles):
            single_obs[i], _, t_i, tr_i, _ = env.step(actions[i])  # the same actions: the same arms
            assert (t_i or tr_i) == done[i]
            if done[i]:
                single_obs[i] = env.reset()[0]
                single_agents[i].reset()
        batched.reset(done)
        np.testing.assert_array_equal(obs, np.stack(single_obs))
    assert worst <= 1e-6  # float32 actions: at most one ulp apart where the float64 torques differ by rounding


def test_make_batched_names_what_it_cannot_batch():
    with pytest.raises(
        ValueError,
        match=r"agent 'rbf-fuzzy-vsc' has no batched act; batched agents: \['smc-sat'.*"
        r"reads the env's info",
    ):
        make_batched("rbf-fuzzy-vsc", ScaraRRPVectorEnv(2))


@pytest.mark.parametrize("name", ["smc-sat", "smc-dob", "rbf-fuzzy-vsc-measured"])  # vectorised, and one per arm
def test_a_batched_act_refuses_bad_observations_naming_the_arm(name):
    base = make_batched(name, ScaraRRPVectorEnv(2))
    with pytest.raises(ValueError, match=r"observations must have shape \(2, 15\)"):
        base.act(np.zeros((3, 15), np.float32))
    for arm, value in ((0, np.inf), (1, np.nan)):
        bad = np.zeros((2, 15), np.float32)
        bad[arm, 4] = value
        with pytest.raises(ValueError, match=f"observation of arm {arm} is not finite"):
            base.act(bad)
