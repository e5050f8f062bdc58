"""A recurrent policy (sb3-contrib's RecurrentPPO, algo ``ppo_lstm``): trained, saved in the safe format, loaded
and run through the evaluation path with its LSTM state carried from decision to decision."""

import json
import shutil

import numpy as np
import pytest

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.evaluation.batched_rollout import run_rl_episodes_batched
from sarf_gym.evaluation.benchmark import Episode, run_episode
from sarf_gym.rl import agent_files
from sarf_gym.rl.batched_sb3 import BatchedSB3Agents
from sarf_gym.rl.sb3_agent import SB3Agent, is_recurrent, mean_action_forward, mean_action_layers

pytestmark = pytest.mark.integration

#: A training of a few rollouts: enough for weights that act differently with and without the state.
SMALL = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}


@pytest.fixture(scope="module")
def recurrent_agent(tmp_path_factory):
    from sarf_gym.rl.training import train

    out = tmp_path_factory.mktemp("models")
    return train(
        "ppo_lstm",
        timesteps=512,
        batched=True,
        label="ppo-lstm-test",
        out=out,
        eval_freq=10**9,
        progress_bar=False,
        root=out,
        hyperparam_overrides=SMALL,
    )


def _pickled_only(recurrent_agent, tmp_path):
    """A copy of the agent in SB3's files only (its metadata, model.zip and vecnormalize.pkl)."""
    pickled = tmp_path / "pickled"
    pickled.mkdir()
    for name in (agent_files.METADATA, *agent_files.PICKLED):
        shutil.copy(recurrent_agent / name, pickled / name)
    return pickled


def _torques(agent, env, seed=0, steps=400):
    obs, info = env.reset(seed=seed)
    agent.reset(seed)
    torques = []
    for _ in range(steps):
        obs, *_, info = env.step(agent.act(obs, info))
        torques.append(info["torque"])
    return np.array(torques)


def test_a_recurrent_agent_is_saved_in_the_safe_format(recurrent_agent):
    meta = agent_files.load_metadata(recurrent_agent)
    spec = json.loads((recurrent_agent / agent_files.POLICY).read_text())
    assert meta["algo"] == "ppo_lstm" and spec["policy"] == "MlpLstmPolicy"
    assert spec["policy_kwargs"]["lstm_hidden_size"] == 64
    agent_files.check_agent(recurrent_agent)
    agent = SB3Agent.load(recurrent_agent, env=make_eval_env("paper-disturbed", 0, "reference"))
    assert agent.recurrent and is_recurrent(agent.model.policy)


def test_the_safe_files_act_as_the_pickled_model_with_its_state(recurrent_agent, tmp_path):
    """The policy rebuilt from JSON and safetensors gives the torques of SB3's own model.zip bit for bit, and
    the same again after a reset (the state starts from zeros each episode)."""
    env = make_eval_env("paper-disturbed", 0, "rest")
    safe = SB3Agent.load(recurrent_agent, env=env)
    with pytest.warns(UserWarning, match="trust_pickle"):
        pickled = SB3Agent.load(_pickled_only(recurrent_agent, tmp_path), env=env, trust_pickle=True)
    first = _torques(safe, env)
    np.testing.assert_array_equal(_torques(pickled, env), first)
    np.testing.assert_array_equal(_torques(safe, env), first)


def test_the_state_is_carried_from_decision_to_decision(recurrent_agent):
    """At each decision the agent's action is the model's with the state of the previous decision; with the
    state dropped at every decision the actions differ, so the memory is used."""
    env = make_eval_env("paper-disturbed", 0, "rest")
    agent = SB3Agent.load(recurrent_agent, env=env)
    seen, actions = [], []
    predict = agent.model.predict

    def recording(x, state=None, episode_start=None, deterministic=False):
        seen.append(np.array(x))
        action, new_state = predict(x, state=state, episode_start=episode_start, deterministic=deterministic)
        actions.append(np.array(action))
        return action, new_state

    agent.model.predict = recording
    _torques(agent, env, steps=300)
    assert len(seen) == 30  # a decision every 10 periods
    state, carried, stateless = None, [], []
    for k, x in enumerate(seen):
        action, state = predict(x, state=state, episode_start=np.array([k == 0]), deterministic=True)
        carried.append(action)
        stateless.append(predict(x, state=None, episode_start=np.array([True]), deterministic=True)[0])
    np.testing.assert_array_equal(np.array(carried), np.array(actions))
    assert np.abs(np.array(stateless) - np.array(carried)).max() > 1e-6


def test_a_recurrent_label_runs_one_by_one_in_the_batched_evaluation(recurrent_agent):
    """It has no batched form (its state is its own), so a batch of its episodes runs them singly: the rows of
    run_episode, the timing metric aside."""
    episodes = [Episode("ppo-lstm-test", str(recurrent_agent), "paper-disturbed", start, 0) for start in ("reference", "rest")]
    env = make_eval_env("paper-disturbed", 0, "reference")
    with pytest.raises(ValueError, match="recurrent"):
        BatchedSB3Agents([SB3Agent.load(recurrent_agent, env=env)])
    batched = run_rl_episodes_batched(episodes)
    for episode, (rows, traj) in zip(episodes, batched):
        alone_rows, alone = run_episode(episode)
        np.testing.assert_array_equal(traj.torque, alone.torque)
        assert [r for r in rows if "time" not in r[5]] == [r for r in alone_rows if "time" not in r[5]]


def test_a_recurrent_agent_runs_under_sb3_evaluate_policy_on_several_arms(recurrent_agent):
    """Each arm keeps its own state: two arms give one arm's return."""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return Monitor(gym.make("ScaraRRP-v0", scenario="paper-disturbed", start="reference", horizon=0.2))

    one, _ = evaluate_policy(SB3Agent.load(recurrent_agent, env=make()), DummyVecEnv([make]), n_eval_episodes=1)
    two, spread = evaluate_policy(SB3Agent.load(recurrent_agent, env=make()), DummyVecEnv([make, make]), n_eval_episodes=2)
    assert np.isfinite(one) and two == pytest.approx(one, rel=1e-6) and spread == pytest.approx(0.0, abs=1e-6 * abs(one))


def test_the_feedforward_shortcuts_refuse_a_recurrent_policy(recurrent_agent):
    policy = SB3Agent.load(recurrent_agent, env=make_eval_env("paper-disturbed", 0, "reference")).model.policy
    assert mean_action_layers(policy) is None
    with pytest.raises(ValueError, match="recurrent"):
        mean_action_forward(policy)


def _edited(recurrent_agent, tmp_path, edit):
    bad = tmp_path / "bad"
    shutil.copytree(recurrent_agent, bad)
    spec = json.loads((bad / agent_files.POLICY).read_text())
    edit(spec)
    (bad / agent_files.POLICY).write_text(json.dumps(spec))
    agent_files.rehash(bad, [agent_files.POLICY])
    return bad


def test_a_recurrent_policy_file_is_checked_against_its_algorithm(recurrent_agent, tmp_path):
    bad = _edited(recurrent_agent, tmp_path, lambda spec: spec.update(policy="MlpPolicy"))
    with pytest.raises(
        agent_files.AgentFileError, match=r"policy must be one of \['MlpLstmPolicy'\] \(for algo 'ppo_lstm'\), got 'MlpPolicy'"
    ):
        agent_files.load(bad)
    shutil.rmtree(bad)
    bad = _edited(recurrent_agent, tmp_path, lambda spec: spec["policy_kwargs"].update(lstm_hidden_size=10**6))
    with pytest.raises(agent_files.AgentFileError, match=r"lstm_hidden_size must be an integer in \[1, 4096\], got 1000000"):
        agent_files.load(bad)


def test_a_recurrent_zip_is_told_from_a_ppo_zip(recurrent_agent):
    with pytest.raises(agent_files.AgentFileError, match="holds a ppo_lstm model, but its metadata.json says algo 'ppo'"):
        agent_files.check_model_file(recurrent_agent / agent_files.MODEL_ZIP, "ppo")
    agent_files.check_model_file(recurrent_agent / agent_files.MODEL_ZIP, "ppo_lstm")


def test_a_recurrent_agent_is_converted_from_sb3s_files(recurrent_agent, tmp_path):
    """convert writes the safe files of a pickled-only RecurrentPPO agent, and they act as the originals."""
    pickled_only = _pickled_only(recurrent_agent, tmp_path)
    assert agent_files.main(["convert", str(pickled_only)]) == 0
    env = make_eval_env("paper-disturbed", 0, "rest")
    np.testing.assert_array_equal(
        _torques(SB3Agent.load(pickled_only, env=env), env), _torques(SB3Agent.load(recurrent_agent, env=env), env)
    )
    assert rollout(env, SB3Agent.load(pickled_only, env=env), 0).diverged is False
