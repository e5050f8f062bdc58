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

SCENARIOS = [
    {"scenario": "paper-disturbed", "start": "random"},
    {"scenario": "noisy", "start": "mixed", "reference": "random-sines", "mass_randomisation": (0.1, 0.1)},
]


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


class _DivergesOnce:
    """A stand-in single agent whose model 'diverges' at its third act of its first episode."""

    name = "diverges-once"

    def __init__(self):
        self.episodes, self.calls = 0, 0

    def reset(self, seed=None):
        self.episodes += 1
        self.calls = 0

    def act(self, obs, info):
        self.calls += 1
        if self.episodes == 1 and self.calls == 3:
            raise FloatingPointError("its model diverged")
        return np.full(3, 0.1 * self.episodes, dtype=np.float32)


def test_a_looped_agent_whose_model_diverges_is_restarted_and_counted():
    """The residual trainer's base: the failing arm's agent is reset and acts again on the same observation
    (its fresh episode's action); the other arms are untouched; a second failure at once is an error."""
    singles = [_DivergesOnce(), _DivergesOnce()]
    singles[1].episodes = 2  # this arm never fails
    base = BatchedSingleAgents(singles)  # resets both: episodes 1 and 3
    obs = np.zeros((2, 15), dtype=np.float32)
    for _ in range(2):
        np.testing.assert_allclose(base.act(obs), [[0.1] * 3, [0.3] * 3], rtol=1e-6)
    np.testing.assert_allclose(base.act(obs), [[0.2] * 3, [0.3] * 3], rtol=1e-6)  # arm 0 restarted: its second episode
    assert base.restarts == 1 and singles[0].episodes == 2 and singles[1].episodes == 3

    class _AlwaysDiverges(_DivergesOnce):
        def act(self, obs, info):
            raise FloatingPointError("its model diverged")

    with pytest.raises(FloatingPointError, match="diverged"):
        BatchedSingleAgents([_AlwaysDiverges()]).act(np.zeros((1, 15), dtype=np.float32))


def test_the_trainer_finds_the_restart_count_under_its_wrappers():
    from sarf_gym.rl.training import _base_restarts, make_training_venv

    specs = [
        ("sarf_gym.rl.wrappers.ResidualAction", {"base": "pd", "scale": 0.05}),
        ("sarf_gym.rl.wrappers.ActionRepeat", {"repeat": 10}),
    ]
    kwargs = {"scenario": "paper-disturbed", "horizon": 0.2}
    looped = make_training_venv(kwargs, kwargs, specs, 2, 0, True, {"norm_obs": True, "norm_reward": True})
    assert _base_restarts(looped) == {"base_restarts": 0}  # pd runs as N single agents
    vectorised = make_training_venv(
        kwargs, kwargs, [("sarf_gym.rl.wrappers.ResidualAction", {"base": "smc-sat"})], 2, 0, True, None
    )
    assert _base_restarts(vectorised) == {}  # smc-sat's vectorised law has no learner to restart
