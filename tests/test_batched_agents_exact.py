"""Batched classical agents that equal N single agents bit for bit: ``smc-dob`` (vectorised) and the agents
run as N single agents (:class:`~sarf_gym.agents.batched.BatchedSingleAgents`), over episodes that end and
restart (autoreset), each arm with its own seed, start and reference, the single agents driving their own
envs with their own actions."""

import gymnasium as gym
import numpy as np
import pytest

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym.agents.batched import BatchedSingleAgents, BatchedSmcDob, make_batched
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv

SCENARIOS = [{"scenario": "paper-disturbed", "start": "random"},
             {"scenario": "noisy", "start": "mixed", "reference": "random-sines", "mass_randomisation": (0.1, 0.1)}]


def _compare(name, kw, loop, n=4, steps=1300, horizon=0.4, **agent_kwargs):
    """Run the batched agent on the batched env and n single agents on n single envs; assert bit equality of
    the actions and observations at every step; return the batched agent and the number of resets seen."""
    kw = {**kw, "horizon": horizon}
    venv = ScaraRRPVectorEnv(n, autoreset_mode="same_step", **kw)
    singles = [gym.make("ScaraRRP-v0", **kw) for _ in range(n)]
    single_agents = [agents.make(name, env, **agent_kwargs) for env in singles]
    batched = make_batched(name, venv, loop=loop, **agent_kwargs)
    obs, _ = venv.reset(seed=11)
    single_obs = [env.reset(seed=11 + i)[0] for i, env in enumerate(singles)]
    for agent in single_agents:
        agent.reset()
    batched.reset()
    resets = 0
    for _ in range(steps):
        actions = batched.act(obs)
        expected = np.stack([agent.act(o, None) for agent, o in zip(single_agents, single_obs)])
        np.testing.assert_array_equal(actions, expected)
        obs, _, term, trunc, _ = venv.step(actions)
        done = term | trunc
        for i, env in enumerate(singles):
            single_obs[i], _, t_i, tr_i, _ = env.step(expected[i])
            assert (t_i or tr_i) == done[i]
            if done[i]:
                single_obs[i] = env.reset()[0]
                single_agents[i].reset()
        batched.reset(done)
        resets += int(done.sum())
        np.testing.assert_array_equal(obs, np.stack(single_obs))
    return batched, resets


@pytest.mark.parametrize("kw", SCENARIOS)
def test_smc_dob_vectorised_equals_n_single_agents_bit_for_bit(kw):
    batched, resets = _compare("smc-dob", kw, loop=False)
    assert isinstance(batched, BatchedSmcDob)
    assert resets >= 8  # every arm restarted at least twice: the observer state is reset per arm
    assert np.abs(batched._d_hat).max() > 0.1  # the observer is estimating something


def test_smc_dob_with_a_boundary_layer_and_no_filter_equals_single_agents():
    _compare("smc-dob", SCENARIOS[0], loop=False, steps=700, switching="sat", filter_time=0.0)


@pytest.mark.parametrize("name", ["rbf-fuzzy-vsc-measured", "smc-dob"])
def test_looped_agents_equal_n_single_agents_bit_for_bit(name):
    batched, resets = _compare(name, SCENARIOS[1], loop=True, n=3, steps=900)
    assert isinstance(batched, BatchedSingleAgents)
    assert len({id(a) for a in batched.agents}) == 3  # one agent per arm, no shared state
    assert resets >= 3


def test_an_arm_whose_base_is_not_reset_differs():
    """The comparison can fail: without resetting arm 0's observer at its episode's end, its torque differs."""
    kw = {**SCENARIOS[0], "horizon": 0.2}
    venv = ScaraRRPVectorEnv(2, autoreset_mode="same_step", **kw)
    batched, fresh = make_batched("smc-dob", venv), make_batched("smc-dob", venv)
    obs, _ = venv.reset(seed=3)
    for _ in range(200):
        obs, *_ = venv.step(batched.act(obs))
    assert not np.array_equal(batched.act(obs), fresh.act(obs))  # fresh: the new episode's first step
