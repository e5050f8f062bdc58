"""RL: the zoo-format YAML, smoke training of each algorithm, loading, bad files, wrappers, evaluation."""

import importlib.util
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym.agents.rl import SB3Agent, find_saved_agents, load_metadata
from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.wrappers import ActionRepeat, ResidualAction

ROOT = Path(__file__).resolve().parents[1]


def load_script(rel, name):
    spec = importlib.util.spec_from_file_location(name, ROOT / rel)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def train_module():
    from sarf_gym import training

    return training


@pytest.fixture(scope="module")
def trained(train_module, tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    paths = {}
    for algo in ("ppo", "sac", "td3"):
        paths[algo] = train_module.train(algo, timesteps=300, out=out, eval_freq=10**9, progress_bar=False)
    paths["residual"] = train_module.train("ppo", timesteps=300, residual="computed-torque", out=out,
                                           eval_freq=10**9, progress_bar=False)
    paths["batched"] = train_module.train("ppo", timesteps=300, batched=True, label="ppo-batched", out=out,
                                          eval_freq=10**9, progress_bar=False)
    return out, paths


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_hyperparams_are_rl_zoo_format(algo, train_module):
    data = yaml.safe_load((ROOT / "sarf_gym" / "hyperparams" / f"{algo}.yml").read_text())
    entry = data["ScaraRRP-v0"]
    assert {"n_timesteps", "policy", "env_kwargs", "env_wrapper", "normalize"} <= set(entry)
    kwargs, normalize, n_envs, steps = train_module.split_hyperparams(entry, algo)
    assert isinstance(kwargs["policy_kwargs"], dict) and isinstance(normalize, dict) and steps > 0
    env = train_module.wrap(gym.make("ScaraRRP-v0", **entry["env_kwargs"]), train_module.wrapper_specs(entry))
    assert isinstance(env, ActionRepeat)


def test_smoke_training_saves_models_with_metadata(trained):
    out, paths = trained
    for path in paths.values():
        meta = load_metadata(path)
        assert (path / "model.zip").is_file() and (path / "vecnormalize.pkl").is_file()
        for field in ("algo", "seed", "timesteps", "wall_time_s", "machine", "git_commit", "hyperparameters",
                      "action_repeat"):
            assert field in meta
    assert load_metadata(paths["residual"])["residual"] == {"base": "computed-torque", "scale": 0.2}
    assert set(find_saved_agents(out)) == {"ppo", "sac", "td3", "ppo-residual-computed-torque", "ppo-batched"}


def test_metadata_records_the_commit_the_training_started_on(train_module, tmp_path, monkeypatch):
    """A long run outlives HEAD: the commit is read before learn(); a modified checkout is flagged."""
    states = iter([("at-start", True), ("at-end", False)])
    monkeypatch.setattr(train_module.provenance, "git_commit", lambda root: next(states))
    path = train_module.train("ppo", timesteps=64, out=tmp_path / "models", eval_freq=10**9, progress_bar=False)
    assert load_metadata(path)["git_commit"] == "at-start-dirty"


def test_batched_training_runs_the_same_arm_at_the_held_rate(trained, train_module):
    """--batched replaces ActionRepeat(10) at 1 kHz by a 10 ms control period in 10 substeps: the same
    arm with the same torque held for the same time (up to the ulps of the substep times)."""
    _, paths = trained
    meta = load_metadata(paths["batched"])
    assert meta["batched_env"] is True and meta["action_repeat"] == 10 and meta["label"] == "ppo-batched"
    assert meta["train_env_kwargs"]["dt"] == pytest.approx(0.01) and meta["train_env_kwargs"]["substeps"] == 10
    assert paths["batched"].parts[-3] == "ppo-batched"
    kwargs, repeat = train_module.batched_env_kwargs({"scenario": "payload", "start": "random"},
                                                     [("sarf_gym.wrappers.ActionRepeat", {"repeat": 10})])
    held = ActionRepeat(gym.make("ScaraRRP-v0", scenario="payload", start="reference"), repeat=10)
    coarse = gym.make("ScaraRRP-v0", **{**kwargs, "start": "reference"})
    held.reset(seed=0)
    coarse.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        _, _, _, _, i1 = held.step(a)
        _, _, _, _, i2 = coarse.step(a)
        np.testing.assert_allclose(i2["q"], i1["q"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(i2["qd"], i1["qd"], rtol=0, atol=1e-11)
    assert i2["t"] == pytest.approx(i1["t"])


def test_batched_training_refuses_what_it_cannot_do(train_module):
    with pytest.raises(ValueError, match="--batched cannot train a residual"):
        train_module.train("ppo", timesteps=10, batched=True, residual="pd")
    with pytest.raises(ValueError, match=r"supports only the ActionRepeat wrapper, not \['my.Wrapper'\]"):
        train_module.batched_env_kwargs({}, [("my.Wrapper", {})])
    with pytest.raises(ValueError, match="--batched needs reward normalisation"):
        train_module.train("sac", timesteps=10, batched=True)  # sac.yml does not normalise rewards


def test_labels_cannot_shadow_other_agents(train_module, trained):
    out, _ = trained
    for bad in ("a/b", "..", "-x", "a b"):
        with pytest.raises(ValueError, match="label must be letters, digits"):
            train_module.train("ppo", timesteps=10, label=bad, out=out, progress_bar=False)
    with pytest.raises(ValueError, match="label 'pd' is a classical agent's name"):
        train_module.train("ppo", timesteps=10, label="pd", out=out, progress_bar=False)
    with pytest.raises(ValueError, match="label 'ppo' already holds ppo agents"):
        train_module.train("sac", timesteps=10, label="ppo", out=out, progress_bar=False)


def test_a_saved_model_is_evaluated_by_the_same_rollout(trained):
    _, paths = trained
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.2, max_episode_steps=200)
    for path in paths.values():
        agent = SB3Agent.load(path, env=env)
        a = rollout(env, agent, 0)
        b = rollout(env, SB3Agent.load(path, env=env), 0)
        assert a.steps == 200 and np.all(np.abs(a.action) <= 1.0)
        np.testing.assert_array_equal(a.torque, b.torque)  # deterministic
        # the action is held for action_repeat control periods
        held = a.action[: agent.action_repeat] if agent.base is None else None
        if held is not None:
            assert np.all(held == held[0])


def test_missing_and_corrupt_files_are_clear_errors(trained, tmp_path):
    _, paths = trained
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(FileNotFoundError, match="metadata.json is missing"):
        SB3Agent.load(tmp_path / "nothing", env=env)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.json").write_text(Path(paths["sac"], "metadata.json").read_text())
    (bad / "model.zip").write_bytes(b"this is not a zip")
    with pytest.raises(ValueError, match="corrupt model file .*not a zip"):
        SB3Agent.load(bad, env=env)
    (bad / "model.zip").write_bytes(Path(paths["sac"], "model.zip").read_bytes()[:2000])
    with pytest.raises(ValueError, match="corrupt model file"):
        SB3Agent.load(bad, env=env)
    (bad / "metadata.json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt agent metadata"):
        SB3Agent.load(bad, env=env)
    (bad / "metadata.json").write_text(json.dumps({"algo": "sac"}))
    with pytest.raises(ValueError, match="lacks"):
        SB3Agent.load(bad, env=env)


def test_action_repeat_sums_rewards_and_residual_adds_to_the_base():
    env = gym.make("ScaraRRP-v0", start="reference")
    rep = ActionRepeat(gym.make("ScaraRRP-v0", start="reference"), repeat=5)
    env.reset(seed=0)
    rep.reset(seed=0)
    a = np.array([0.1, -0.2, 0.3], np.float32)
    total = sum(env.step(a)[1] for _ in range(5))
    assert rep.step(a)[1] == pytest.approx(total, rel=1e-12)
    with pytest.raises(ValueError, match="repeat"):
        ActionRepeat(env, repeat=0)

    res = ResidualAction(gym.make("ScaraRRP-v0", start="reference"), base="computed-torque", scale=0.5)
    plain = gym.make("ScaraRRP-v0", start="reference")
    base = agents.make("computed-torque", plain)
    obs, info = plain.reset(seed=0)
    res.reset(seed=0)
    expected = np.clip(base.act(obs, info) + 0.5 * a, -1, 1)
    _, _, _, _, info_res = res.step(a)
    np.testing.assert_allclose(info_res["torque"], expected.astype(np.float32) * 100.0, rtol=1e-6)


def test_evaluate_finds_and_tables_trained_agents(trained, tmp_path):
    out, _ = trained
    evaluate = load_script("baselines/evaluate.py", "evaluate_rl")
    res = tmp_path / "res"
    evaluate.main(["--models", str(out), "--agents", "pd", "sac", "--scenarios", "paper-disturbed",
                   "--starts", "reference", "--no-figures", "--out", str(res)])
    text = (res / "metrics.csv").read_text()
    assert "\nsac,paper-disturbed,reference,0,1,rms_error," in text
    assert "| sac |" in (res / "summary.md").read_text()
