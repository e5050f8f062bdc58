"""RL: the zoo-format YAML, smoke training of each algorithm, loading, bad files, wrappers, evaluation."""

import importlib.util
import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO

import sarf_gym  # noqa: F401
from sarf_gym import agents
from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.rl.sb3_agent import SB3Agent, find_saved_agents, load_metadata
from sarf_gym.rl.wrappers import ActionRepeat, ResidualAction

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def load_script(rel, name):
    spec = importlib.util.spec_from_file_location(name, ROOT / rel)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def train_module():
    from sarf_gym.rl import training

    return training


@pytest.fixture(scope="module")
def trained(train_module, tmp_path_factory):
    out = tmp_path_factory.mktemp("models")
    paths = {}
    for algo in ("ppo", "sac", "td3"):
        paths[algo] = train_module.train(algo, timesteps=300, out=out, eval_freq=10**9, progress_bar=False)
    paths["residual"] = train_module.train(
        "ppo", timesteps=300, residual="computed-torque", out=out, eval_freq=10**9, progress_bar=False
    )
    paths["batched"] = train_module.train(
        "ppo", timesteps=300, batched=True, label="ppo-batched", out=out, eval_freq=10**9, progress_bar=False
    )
    return out, paths


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "ppo_lstm"])
def test_hyperparams_are_rl_zoo_format(algo, train_module):
    data = yaml.safe_load((ROOT / "sarf_gym" / "rl" / "hyperparams" / f"{algo}.yml").read_text())
    entry = data["ScaraRRP-v0"]
    assert {"n_timesteps", "policy", "env_kwargs", "env_wrapper", "normalize"} <= set(entry)
    kwargs, normalize, n_envs, steps = train_module.split_hyperparams(entry, algo)
    assert isinstance(kwargs["policy_kwargs"], dict) and isinstance(normalize, dict) and steps > 0
    env = train_module.wrap(gym.make("ScaraRRP-v0", **entry["env_kwargs"]), train_module.wrapper_specs(entry))
    assert isinstance(env, ActionRepeat)


def test_zoo_linear_schedules(train_module):
    entry = {"n_timesteps": 10, "learning_rate": "lin_3e-4", "clip_range": "lin_0.2"}
    kwargs, *_ = train_module.split_hyperparams(entry, "ppo")
    assert [kwargs["learning_rate"](p) for p in (1.0, 0.5, 0.0)] == pytest.approx([3e-4, 1.5e-4, 0.0], abs=1e-15)
    assert kwargs["clip_range"](1.0) == pytest.approx(0.2)
    for bad in ("3e-4", "lin_", "lin_x", "lin_-1", "lin_nan", "exp_3e-4"):
        with pytest.raises(ValueError, match=f"learning_rate: '{re.escape(bad)}' is not a schedule"):
            train_module.split_hyperparams({"n_timesteps": 10, "learning_rate": bad}, "ppo")


def test_training_with_a_linear_schedule_saves_a_loadable_agent(train_module, tmp_path):
    yml = tmp_path / "lin.yml"
    yml.write_text(
        yaml.safe_dump(
            {
                "ScaraRRP-v0": {
                    "n_timesteps": 128,
                    "policy": "MlpPolicy",
                    "n_steps": 64,
                    "batch_size": 64,
                    "learning_rate": "lin_1e-3",
                }
            }
        )
    )
    path = train_module.train("ppo", hyperparams=str(yml), out=tmp_path, eval_freq=10**9, progress_bar=False)
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["hyperparameters"]["learning_rate"] == "lin_1e-3"
    model = PPO.load(path / "model.zip")
    assert model.lr_schedule(0.25) == pytest.approx(2.5e-4)


def test_smoke_training_saves_models_with_metadata(trained):
    out, paths = trained
    for path in paths.values():
        meta = load_metadata(path)
        assert {"manifest.json", "policy.json", "policy.safetensors", "normalizer.json", "optimizer.safetensors"} <= {
            p.name for p in path.iterdir()
        }
        assert (path / "model.zip").is_file() and (path / "vecnormalize.pkl").is_file()  # SB3's, for SB3's tools
        for field in ("algo", "seed", "timesteps", "wall_time_s", "machine", "git_commit", "hyperparameters", "action_repeat"):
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
    kwargs, repeat = train_module.batched_env_kwargs(
        {"scenario": "payload", "start": "random"}, [("sarf_gym.rl.wrappers.ActionRepeat", {"repeat": 10})]
    )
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
    with pytest.raises(ValueError, match="agent 'rbf-fuzzy-vsc' has no batched act"):
        train_module.train("ppo", timesteps=10, batched=True, residual="rbf-fuzzy-vsc")
    with pytest.raises(ValueError, match=r"supports only the ActionRepeat and ResidualAction wrappers, not \['my.Wrapper'\]"):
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


def test_a_yamls_label_is_its_file_name_without_the_yaml_suffix():
    from sarf_gym.rl.training import yaml_label

    assert yaml_label("experiments/wide/ppo-wide-curv0.25.yml") == "ppo-wide-curv0.25"  # was cut at the first dot
    assert yaml_label("a/ppo-x.yaml") == "ppo-x"
    assert yaml_label("ppo-tracking-wide") == "ppo-tracking-wide"  # a YAML given by its label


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
    import shutil
    import warnings

    from sarf_gym.rl.agent_files import rehash

    _, paths = trained
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(FileNotFoundError, match="metadata.json is missing"):
        SB3Agent.load(tmp_path / "nothing", env=env)
    bad = tmp_path / "bad"
    shutil.copytree(paths["sac"], bad)
    (bad / "policy.safetensors").write_bytes(Path(paths["sac"], "policy.safetensors").read_bytes()[:2000])
    with pytest.raises(ValueError, match="policy.safetensors fails its checksum"):
        SB3Agent.load(bad, env=env)
    rehash(bad, ["policy.safetensors"])
    with pytest.raises(ValueError, match="corrupt weights file .*policy.safetensors"):
        SB3Agent.load(bad, env=env)
    for text, named in (("{not json", "corrupt agent metadata"), (json.dumps({"algo": "sac"}), "lacks")):
        (bad / "metadata.json").write_text(text)
        rehash(bad)
        with pytest.raises(ValueError, match=named):
            SB3Agent.load(bad, env=env)
    pickled = tmp_path / "pickled"  # SB3's own files, with trust_pickle
    pickled.mkdir()
    (pickled / "metadata.json").write_text(Path(paths["sac"], "metadata.json").read_text())
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r".*\(trust_pickle=True\)", UserWarning)
        for data, named in (
            (b"this is not a zip", "corrupt model file .*not a zip"),
            (Path(paths["sac"], "model.zip").read_bytes()[:2000], "corrupt model file"),
        ):
            (pickled / "model.zip").write_bytes(data)
            with pytest.raises(ValueError, match=named):
                SB3Agent.load(pickled, env=env, trust_pickle=True)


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
    evaluate.main(
        [
            "--models",
            str(out),
            "--agents",
            "pd",
            "sac",
            "--scenarios",
            "paper-disturbed",
            "--starts",
            "reference",
            "--no-figures",
            "--out",
            str(res),
        ]
    )
    text = (res / "metrics.csv").read_text()
    assert "\nsac,paper-disturbed,reference,0,1,rms_error," in text
    assert "| sac |" in (res / "summary.md").read_text()


class _FixedPolicy:
    """A deterministic stand-in for an SB3 model: tanh of a fixed linear map of its input."""

    def __init__(self, size, seed=0):
        self.weights = np.random.default_rng(seed).normal(0, 0.3, (3, size))

    def predict(self, x, deterministic=True):
        return np.tanh(self.weights @ np.asarray(x, float)).astype(np.float32) * 1.2, None  # some beyond +-1


@pytest.mark.parametrize("invariant, scheduled", [(False, False), (True, False), (False, True), (True, True)])
@pytest.mark.parametrize("scenario", ["paper-disturbed", "noisy"])
def test_an_agent_computes_its_training_features_on_the_standard_env(scenario, invariant, scheduled):
    """SB3Agent on the standard 1 kHz env acts as its policy did on the featured env with ActionRepeat:
    the same torques, bit for bit (features from the standard observation and its own previous action;
    with invariant positions, cos q2 and sin q2 in place of q and q_d)."""
    spec = {
        "tracking_features": True,
        "feature_scales": [0.01, 0.1],
        "observe_previous_action": True,
        "invariant_positions": invariant,
        "scheduled_errors": scheduled,
    }
    policy = _FixedPolicy((26 if invariant else 30) + (6 if scheduled else 0))
    featured = ActionRepeat(gym.make("ScaraRRP-v0", scenario=scenario, start="random", **spec), repeat=10)
    obs, _ = featured.reset(seed=4)
    torques = []
    for _ in range(60):
        obs, *_, info = featured.step(policy.predict(obs)[0])
        torques.append(info["torque"])
    env = make_eval_env(scenario, 0, "random")
    agent = SB3Agent(env, policy, action_repeat=10, observation=spec)
    obs, info = env.reset(seed=4)
    agent.reset()
    for k in range(600):
        obs, *_, info = env.step(agent.act(obs, info))
        if k % 10 == 9:
            np.testing.assert_array_equal(info["torque"], torques[k // 10])


def _integral_of_decisions(decision_obs):
    from sarf_gym.tasks.features import error_integral_step, integral_decay

    u, out = np.zeros(3), []
    for obs in decision_obs:
        u = error_integral_step(u, obs, integral_decay(0.01, 0.05), 0.01)
        out.append(u.astype(np.float32))
    return out


def _velocity_change_of_decisions(decision_obs):
    last = [decision_obs[0]] + decision_obs[:-1]
    return [(obs[3:6].astype(float) - before[3:6]).astype(np.float32) for obs, before in zip(decision_obs, last)]


@pytest.mark.parametrize(
    "option, reference",
    [("observe_error_integral", _integral_of_decisions), ("observe_velocity_change", _velocity_change_of_decisions)],
)
def test_an_agent_with_a_memory_computes_what_its_training_env_observed(option, reference):
    """On a 100 Hz env (one step one decision, as the batched training env) the agent's own memory (the error
    integral, the velocity change) gives the featured env's torques bit for bit; on the 1 kHz evaluation env
    with a hold of 10 it advances once per decision (the integral with h = 10 dt), so its policy sees the
    recurrence of the decision observations."""
    spec = {
        "tracking_features": True,
        "feature_scales": [0.01, 0.1],
        "observe_previous_action": True,
        option: True,
        "error_integral_time": 0.05,
    }
    policy = _FixedPolicy(33)
    slow = {"dt": 0.01, "substeps": 10}
    featured = gym.make("ScaraRRP-v0", scenario="noisy", start="random", **slow, **spec)
    obs, _ = featured.reset(seed=4)
    torques = []
    for _ in range(60):
        obs, *_, info = featured.step(policy.predict(obs)[0])
        torques.append(info["torque"])
    assert np.abs(obs[30:33]).max() > 1e-3
    env = make_eval_env("noisy", 0, "random", **slow)
    agent = SB3Agent(env, policy, action_repeat=1, observation=spec)
    obs, info = env.reset(seed=4)
    agent.reset()
    for k in range(60):
        obs, *_, info = env.step(agent.act(obs, info))
        np.testing.assert_array_equal(info["torque"], torques[k])

    seen = []
    recording = _FixedPolicy(33)
    recording.predict = lambda x, deterministic=True: seen.append(x) or policy.predict(x)
    env = make_eval_env("paper-disturbed", 0, "random")
    agent = SB3Agent(env, recording, action_repeat=10, observation=spec)
    obs, info = env.reset(seed=2)
    agent.reset()
    decision_obs = []
    for k in range(300):
        if k % 10 == 0:
            decision_obs.append(obs.copy())
        obs, *_, info = env.step(agent.act(obs, info))
    np.testing.assert_array_equal(np.array(seen)[:, 30:33], np.array(reference(decision_obs)))


@pytest.mark.parametrize("option", ["observe_error_integral", "observe_velocity_change"])
def test_a_per_step_memory_under_an_action_repeat_trains_only_on_the_batched_env(tmp_path, option):
    from sarf_gym.rl.training import train

    overrides = {"env_kwargs": {"scenario": "randomised", "tracking_features": True, option: True}}
    with pytest.raises(ValueError, match=f"{option} with an action repeat of 10 trains only on the batched env"):
        train("ppo", hyperparams="ppo-tracking", timesteps=64, out=tmp_path, hyperparam_overrides=overrides)


def test_a_residuals_base_records_no_telemetry():
    """Nothing reads it: the residual's own telemetry is empty, and the base skips its own (10 us a step of
    the paper's controller); test_agents holds that this changes no action."""
    env = make_eval_env("paper-disturbed", 0)
    for base in ("rbf-fuzzy-vsc-measured", "smc-dob", "smc-sat", "fuzzy-vsc-nominal-kd"):
        agent = SB3Agent(env, _FixedPolicy(15), residual={"base": base, "scale": 0.05})
        assert agent.base.records_telemetry is False
        obs, info = env.reset(seed=0)
        agent.reset(seed=0)
        for _ in range(20):
            obs, _, _, _, info = env.step(agent.act(obs, info))
        assert agent.base.telemetry == {} and agent.telemetry == {}


def test_observation_specs_are_checked():
    env = make_eval_env("paper-disturbed", 0)
    with pytest.raises(ValueError, match=r"unknown observation option\(s\) \['frames'\]"):
        SB3Agent(env, _FixedPolicy(15), observation={"frames": 4})
    for option in ("observe_error_integral", "invariant_positions", "scheduled_errors", "observe_velocity_change"):
        with pytest.raises(ValueError, match=f"a trained agent's {option} needs its tracking_features"):
            SB3Agent(env, _FixedPolicy(15), observation={option: True})
    with pytest.raises(ValueError, match="a residual agent cannot observe its previous action"):
        SB3Agent(
            env,
            _FixedPolicy(30),
            residual={"base": "smc-sat", "scale": 0.05},
            observation={"tracking_features": True, "observe_previous_action": True},
        )


def test_batched_residual_steps_as_single_envs_with_residual_and_action_repeat():
    """BatchedResidualAction (batched base at 1 kHz under a held residual) equals a DummyVecEnv of
    ActionRepeat(ResidualAction(env)): observations, summed rewards, dones, final observations."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
    from sarf_gym.rl.vec_env import SB3VecEnv
    from sarf_gym.rl.wrappers import BatchedResidualAction

    n, kw = 3, {"scenario": "randomised", "horizon": 0.3, "tracking_features": True, "reward": "log"}
    ours = SB3VecEnv(
        BatchedResidualAction(ScaraRRPVectorEnv(n, autoreset_mode="same_step", **kw), base="smc-sat", scale=0.05, repeat=10)
    )
    dummy = DummyVecEnv(
        [
            lambda: ActionRepeat(ResidualAction(gym.make("ScaraRRP-v0", **kw), base="smc-sat", scale=0.05), repeat=10)
            for _ in range(n)
        ]
    )
    ours.seed(2)
    dummy.seed(2)
    np.testing.assert_array_equal(ours.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(75):
        a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        np.testing.assert_allclose(o1, o2, rtol=0, atol=1e-6)
        np.testing.assert_allclose(r1, r2, rtol=1e-6)
        np.testing.assert_array_equal(d1, d2)
        for i in np.flatnonzero(d2):
            np.testing.assert_allclose(i1[i]["terminal_observation"], i2[i]["terminal_observation"], atol=1e-6)
            assert i1[i]["TimeLimit.truncated"] == i2[i]["TimeLimit.truncated"]
            ends += 1
    assert ends >= 2 * n


def test_training_from_a_formulation_yaml_records_it_and_evaluates_on_the_standard_env(train_module, tmp_path):
    """A YAML per label: the formulation's env options train on the batched env (a pure policy and a
    residual at the base's 1 kHz); the metadata records the observation options and the learning curve."""
    hp = yaml.safe_load((ROOT / "sarf_gym" / "rl" / "hyperparams" / "ppo-tracking.yml").read_text())["ScaraRRP-v0"]
    hp.update({"n_steps": 32, "batch_size": 64, "n_epochs": 1})
    (tmp_path / "tiny-tracking.yml").write_text(yaml.safe_dump({"ScaraRRP-v0": hp}))
    residual = {
        **hp,
        "env_kwargs": {**hp["env_kwargs"], "observe_previous_action": False},
        "env_wrapper": [
            {"sarf_gym.rl.wrappers.ResidualAction": {"base": "smc-sat", "scale": 0.05}},
            {"sarf_gym.rl.wrappers.ActionRepeat": {"repeat": 10}},
        ],
    }
    (tmp_path / "tiny-residual.yml").write_text(yaml.safe_dump({"ScaraRRP-v0": residual}))
    out = tmp_path / "models"
    paths = [
        train_module.train(
            "ppo",
            hyperparams=str(tmp_path / f"{name}.yml"),
            timesteps=256,
            batched=True,
            out=out,
            eval_freq=128,
            progress_bar=False,
            root=tmp_path,
        )
        for name in ("tiny-tracking", "tiny-residual")
    ]
    assert [p.parts[-3:] for p in paths] == [("tiny-tracking", "randomised", "seed0"), ("tiny-residual", "randomised", "seed0")]
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.2, max_episode_steps=200)
    for path, previous, residual_meta in zip(paths, (True, False), (None, {"base": "smc-sat", "scale": 0.05})):
        meta = load_metadata(path)
        assert meta["observation"] == {
            "tracking_features": True,
            "feature_scales": [0.02, 0.2],
            "observe_previous_action": previous,
            "observe_error_integral": False,
            "error_integral_time": 1.0,
            "invariant_positions": False,
            "scheduled_errors": False,
            "observe_velocity_change": False,
            "observe_disturbance_estimate": False,
        }
        assert meta["residual"] == residual_meta and meta["action_repeat"] == 10
        assert meta["train_env_kwargs"].get("dt", 1e-3) == (1e-3 if residual_meta else pytest.approx(0.01))
        curve = (path / "learning_curve.csv").read_text().splitlines()
        assert curve[0] == "agent_steps,wall_time_s,scenario,start,worst_rms_error_after_1s,worst_torque_reversals_per_s"
        assert len(curve) == 1 + 2 * 4 and ",chirp,reference," in curve[-1]
        agent = SB3Agent.load(path, env=env)
        traj = rollout(env, agent, 0)
        assert traj.steps == 200 and np.all(np.isfinite(traj.torque))
    with pytest.raises(ValueError, match="a residual cannot observe its previous action"):
        train_module.train(
            "ppo",
            hyperparams=str(tmp_path / "tiny-tracking.yml"),
            residual="smc-sat",
            timesteps=10,
            out=out,
            progress_bar=False,
            root=tmp_path,
            label="x",
        )
    with pytest.raises(ValueError, match=r"no hyperparameters 'nope'.*known: \[.*'ppo-tracking'"):
        train_module.load_hyperparams("nope")


def test_learning_curves_are_gathered_per_label_and_drawn(train_module, tmp_path):
    from sarf_gym.reporting.learning_curves import load_learning_curves, write_learning_curve_figures

    hp = yaml.safe_load((ROOT / "sarf_gym" / "rl" / "hyperparams" / "ppo-tracking.yml").read_text())["ScaraRRP-v0"]
    hp.update({"n_steps": 32, "batch_size": 64, "n_epochs": 1})
    (tmp_path / "tiny.yml").write_text(yaml.safe_dump({"ScaraRRP-v0": hp}))
    for seed in (0, 1):
        train_module.train(
            "ppo",
            hyperparams=str(tmp_path / "tiny.yml"),
            timesteps=256,
            batched=True,
            seed=seed,
            out=tmp_path / "models",
            eval_freq=128,
            progress_bar=False,
            root=tmp_path,
        )
    curves = load_learning_curves(tmp_path / "models")
    assert set(curves) == {"tiny"} and len(curves["tiny"]) == 4
    seeds = curves["tiny"][("paper-disturbed", "rest")]
    assert len(seeds) == 2 and list(seeds[0]["agent_steps"]) == [128.0, 256.0]
    paths = write_learning_curve_figures(tmp_path / "models", tmp_path / "figures")
    assert [p.name for p in paths] == ["learning_curves_steps.png", "learning_curves_wall.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def _committed_models():
    """The first seed of every committed label, the retired ones (``agents/retired/``) included."""
    agents = Path(__file__).parents[2] / "agents"
    return [paths[0] for root in ("models", "retired") for paths in find_saved_agents(agents / root).values()]


@pytest.mark.parametrize("which", ["ppo", "sac", "td3", "residual", "committed"])
def test_the_evaluation_forward_gives_predicts_bits(trained, which):
    """``deterministic_action`` is the evaluation's shortcut past ``predict`` (and ``frozen_normalization``
    past ``VecNormalize.normalize_obs``): it must give the same bits as SB3's own (the reference), for every
    algorithm (squashed and clipped action spaces), on the
    observations of a real episode (normalised: float64) and on far ones (clipped actions)."""
    from sarf_gym.rl.sb3_agent import deterministic_action, frozen_normalization, mean_action_forward

    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.3, max_episode_steps=300)
    paths = _committed_models() if which == "committed" else [trained[1][which]]
    assert paths
    rng = np.random.default_rng(3)
    for path in paths:
        agent = SB3Agent.load(path, env=env)
        obs, info = env.reset(seed=0)
        agent.reset(0)
        inputs = []
        for k in range(300):
            if k % 7 == 0:
                inputs.append(agent.policy_input(obs))
            obs, *_, info = env.step(agent.act(obs, info))
        inputs += [rng.normal(scale=50.0, size=np.shape(inputs[0])).astype(np.float32) for _ in range(20)]
        normalize = None if agent.normalizer is None else frozen_normalization(agent.normalizer)
        for x in inputs:
            if agent.normalizer is not None:  # the evaluation's frozen copy of SB3's, bit for bit (clips too)
                np.testing.assert_array_equal(normalize(x), agent.normalizer.normalize_obs(x))
                x = agent.normalizer.normalize_obs(x)
            expected, _ = agent.model.predict(x, deterministic=True)
            np.testing.assert_array_equal(deterministic_action(agent.model.policy, x), expected)
            forward = mean_action_forward(agent.model.policy)
            # every MlpPolicy takes the functional ops of its layers, past the modules and the distribution
            assert forward.__qualname__ == "_plain_mlp.<locals>.forward"
            np.testing.assert_array_equal(deterministic_action(agent.model.policy, x, forward=forward), expected)


def test_a_normalised_agent_acts_the_same_before_its_first_reset(trained):
    """The frozen normalisation exists from construction: an agent called before reset normalises its input as
    after one (without it the policy would see the raw observation)."""
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.2, max_episode_steps=200)
    obs, info = env.reset(seed=0)
    fresh = SB3Agent.load(trained[1]["ppo"], env=env)
    assert fresh.normalizer is not None
    before = fresh.act(obs, info)
    after = SB3Agent.load(trained[1]["ppo"], env=env)
    after.reset(0)
    np.testing.assert_array_equal(before, after.act(obs, info))


def test_the_evaluation_forward_takes_a_policy_whose_value_net_has_its_own_extractor():
    import warnings

    from sarf_gym.rl.sb3_agent import deterministic_action, mean_action_forward

    model = PPO("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"share_features_extractor": False}, device="cpu", seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 warns when handed an extractor it ignores
        for x in np.random.default_rng(0).normal(size=(20, 3)).astype(np.float32):
            expected, _ = model.predict(x, deterministic=True)
            np.testing.assert_array_equal(
                deterministic_action(model.policy, x, forward=mean_action_forward(model.policy)), expected
            )


@pytest.mark.parametrize("activation, plain", [("Tanh", True), ("ReLU", True), ("ELU", False)])
def test_the_evaluation_forward_runs_plain_mlps_as_functional_ops_and_others_as_modules(activation, plain):
    """An MlpPolicy of Linear and Tanh/ReLU layers takes the functional path; any other layer keeps the modules.
    Both give predict's bits, and the functional path gives the modules' gradients (``sarf_gym.rl.smoothness``
    trains through it)."""
    import torch as th

    from sarf_gym.rl.sb3_agent import deterministic_action, mean_action_forward

    model = PPO(
        "MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs={"activation_fn": getattr(th.nn, activation)}, device="cpu", seed=0
    )
    forward = mean_action_forward(model.policy)
    assert (forward.__qualname__ == "_plain_mlp.<locals>.forward") == plain
    xs = np.random.default_rng(0).normal(scale=3.0, size=(20, 3)).astype(np.float32)
    for x in xs:
        expected, _ = model.predict(x, deterministic=True)
        np.testing.assert_array_equal(deterministic_action(model.policy, x, forward=forward), expected)
    batch = th.as_tensor(xs)
    grads = []
    for path in (forward, lambda obs: model.policy.get_distribution(obs).distribution.mean):
        model.policy.zero_grad()
        path(batch).square().sum().backward()
        grads.append([p.grad.clone() for p in model.policy.mlp_extractor.policy_net.parameters()])
    for functional, modules in zip(*grads):
        th.testing.assert_close(functional, modules, rtol=0, atol=0)


def test_a_batched_residual_cli_run_takes_any_base_that_needs_no_info(tmp_path):
    """make_batched's rule at the command line: pd has no vectorised act and runs one per arm."""
    from sarf_gym.rl.training import main

    assert (
        main(
            [
                "--algo",
                "ppo",
                "--residual",
                "pd",
                "--batched",
                "--timesteps",
                "64",
                "--eval-freq",
                "1000000",
                "--no-progress-bar",
                "--out",
                str(tmp_path),
            ],
            root=tmp_path,
        )
        == 0
    )
    meta = load_metadata(tmp_path / "ppo-residual-pd" / "paper-disturbed" / "seed0")
    assert meta["residual"]["base"] == "pd" and meta["batched_env"]


@pytest.mark.parametrize("label", ["ppo-tracking-memory", "ppo-residual-smc-sat", "td3-tracking"])
def test_a_committed_agent_runs_under_sb3_evaluate_policy_on_several_arms(label):
    """A batch of n arms copies the agent per arm (its memory, hold and base), sharing the frozen policy and
    statistics: two arms give one arm's return. (The copy deep-copied the loaded VecNormalize, which recursed.)"""
    import gymnasium as gym
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    def make():
        return Monitor(gym.make("ScaraRRP-v0", scenario="paper-disturbed", start="reference", horizon=0.1))

    path = next(p for p in _committed_models() if p.parts[-3] == label)
    one, _ = evaluate_policy(SB3Agent.load(path, env=make()), DummyVecEnv([make]), n_eval_episodes=1)
    agent = SB3Agent.load(path, env=make())
    two, spread = evaluate_policy(agent, DummyVecEnv([make, make]), n_eval_episodes=2)
    assert np.isfinite(one) and two == pytest.approx(one, rel=1e-6) and spread == pytest.approx(0.0, abs=1e-6 * abs(one))
    other = agent._batch_arms[1]
    assert other.model is agent.model and other.normalizer is agent.normalizer  # shared, not copied
    assert other._integral is not agent._integral and (agent.base is None or other.base is not agent.base)
