"""The CAPS smoothness phase of PPO (sarf_gym.rl.smoothness): its pairs, its loss, what it changes, what it
refuses, and that a model trained with it saves and loads as a plain PPO model."""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch as th
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer

from sarf_gym.evaluation import make_eval_env, rollout
from sarf_gym.rl.agent_files import rehash
from sarf_gym.rl.sb3_agent import SB3Agent
from sarf_gym.rl.smoothness import PolicySmoothness, SmoothPPO, consecutive_steps, smoothness_loss, temporal_pairs

ROOT = Path(__file__).resolve().parents[2]


def test_temporal_pairs_follow_sb3s_flattening_and_stop_at_episode_starts():
    n_steps, n_envs = 5, 3
    # each entry names its own (step, env), flattened as SB3's rollout buffer flattens it after its update
    codes = np.array([[(step, env) for env in range(n_envs)] for step in range(n_steps)], dtype=float)
    flat = RolloutBuffer.swap_and_flatten(codes)
    starts = np.zeros((n_steps, n_envs), dtype=np.float32)
    starts[3, 1] = 1.0  # env 1 begins a new episode at step 3: (2, 3) is no pair of env 1
    first, second = temporal_pairs(starts)
    pairs = {(tuple(flat[i]), tuple(flat[j])) for i, j in zip(first, second)}
    expected = {((s, e), (s + 1, e)) for e in range(n_envs) for s in range(n_steps - 1) if not (e == 1 and s == 2)}
    assert pairs == expected and len(first) == len(expected)


def test_triples_stop_at_episode_starts_and_begin_with_the_pairs():
    n_steps, n_envs = 6, 2
    codes = np.array([[(step, env) for env in range(n_envs)] for step in range(n_steps)], dtype=float)
    flat = RolloutBuffer.swap_and_flatten(codes)
    starts = np.zeros((n_steps, n_envs), dtype=np.float32)
    starts[0, :] = 1.0  # an episode's first step may begin a triple
    starts[3, 0] = 1.0  # env 0: (1, 2, 3) and (2, 3, 4) cross into the next episode
    runs = consecutive_steps(starts, 3)
    triples = {tuple(tuple(flat[i]) for i in run) for run in zip(*runs)}
    expected = {
        ((s, e), (s + 1, e), (s + 2, e)) for e in range(n_envs) for s in range(n_steps - 2) if not (e == 0 and s in (1, 2))
    }
    assert triples == expected and len(runs[0]) == len(expected)
    pairs = set(zip(*temporal_pairs(starts)))
    assert set(zip(runs[0], runs[1])) <= pairs


def test_the_loss_is_the_anchor_plus_the_weighted_mean_squared_differences():
    weights = th.tensor([[1.0, -2.0, 0.5]])

    def mean_action(x):
        return x[:, :1] * weights

    obs = th.tensor([[0.1], [0.4]])
    following = th.tensor([[0.3], [0.1]])
    anchor = th.zeros(2, 3)
    settings = PolicySmoothness(temporal=2.0, spatial=0.0)
    mu, mu_next = mean_action(obs), mean_action(following)
    expected = (mu**2).mean() + 2.0 * ((mu - mu_next) ** 2).mean()
    assert smoothness_loss(mean_action, obs, anchor, following, settings).item() == pytest.approx(expected.item())
    # the spatial term: a linear map moves by its slope times the noise, whatever the state
    spatial = PolicySmoothness(temporal=0.0, spatial=3.0, sigma=0.1)
    generator = th.Generator().manual_seed(0)
    noise = th.randn(obs.shape, generator=th.Generator().manual_seed(0)) * 0.1
    expected = (mu**2).mean() + 3.0 * ((noise * weights) ** 2).mean()
    got = smoothness_loss(mean_action, obs, anchor, following, spatial, generator=generator)
    assert got.item() == pytest.approx(expected.item())
    # the curvature term: the squared second difference over three consecutive observations
    after = th.tensor([[0.2], [-0.5]])
    curved = PolicySmoothness(temporal=0.0, curvature=4.0)
    second = mu - 2.0 * mu_next + mean_action(after)
    expected = (mu**2).mean() + 4.0 * (second**2).mean()
    got = smoothness_loss(mean_action, obs, anchor, following, curved, after_next_observations=after)
    assert got.item() == pytest.approx(expected.item())
    assert smoothness_loss(mean_action, obs, anchor, following, curved).item() == pytest.approx((mu**2).mean().item())


def test_the_curvature_term_prices_a_zigzag_far_above_a_smooth_ramp():
    settings = PolicySmoothness(temporal=0.0, curvature=1.0)

    def cost(u0, u1, u2):
        return smoothness_loss(
            lambda x: x,
            th.tensor([[u0]]),
            th.tensor([[u0]]),
            th.tensor([[u1]]),
            settings,
            after_next_observations=th.tensor([[u2]]),
        ).item()

    assert cost(1.0, -1.0, 1.0) == pytest.approx(16.0)  # a period-2 zigzag of amplitude 1
    assert cost(0.0, 1.0, 2.0) == pytest.approx(0.0)  # a ramp of the same step: no curvature


@pytest.mark.parametrize(
    "config, match",
    [
        ({"temporal": -1.0}, r"policy_smoothness.temporal must be .*>= 0, got -1.0"),
        ({"temporal": 0.0, "spatial": 0.0}, "needs temporal, spatial or curvature > 0"),
        ({"curvature": -0.5}, r"policy_smoothness.curvature must be .*>= 0, got -0.5"),
        ({"sigma": 0.0}, r"policy_smoothness.sigma must be .*> 0, got 0.0"),
        ({"epochs": 1.5}, r"policy_smoothness.epochs must be an integer >= 1, got 1.5"),
        (
            {"temporal": 1.0, "lambda": 2},
            r"unknown key\(s\) \['lambda'\]; allowed: \['temporal', 'spatial', 'sigma', 'epochs', 'curvature'\]",
        ),
        ([1.0], "policy_smoothness must be a mapping"),
    ],
)
def test_bad_settings_are_named(config, match):
    with pytest.raises(ValueError, match=match):
        PolicySmoothness.from_config(config)


def _tiny_yaml(tmp_path, smoothness) -> str:
    hp = yaml.safe_load((ROOT / "sarf_gym" / "rl" / "hyperparams" / "ppo-tracking-wide.yml").read_text())["ScaraRRP-v0"]
    # a constant rate: the label's lin_3e-4 is 0 at the one update a training this short makes
    hp.update({"n_steps": 32, "batch_size": 64, "n_epochs": 1, "learning_rate": 3.0e-4})
    if smoothness is not None:
        hp["policy_smoothness"] = smoothness
    path = tmp_path / "tiny-smooth.yml"
    path.write_text(yaml.safe_dump({"ScaraRRP-v0": hp}))
    return str(path)


def test_a_bad_or_misplaced_setting_stops_training_before_anything_is_built(tmp_path):
    from sarf_gym.rl.training import train

    with pytest.raises(ValueError, match=r"unknown key\(s\) \['weight'\]"):
        train(
            "ppo",
            hyperparams=_tiny_yaml(tmp_path, {"weight": 1.0}),
            timesteps=64,
            batched=True,
            out=tmp_path / "models",
            root=tmp_path,
            progress_bar=False,
        )
    with pytest.raises(ValueError, match="policy_smoothness is a PPO option .*algo is 'sac'"):
        train(
            "sac",
            hyperparam_overrides={"policy_smoothness": {"temporal": 1.0}},
            timesteps=64,
            out=tmp_path / "models",
            root=tmp_path,
            progress_bar=False,
        )
    assert not (tmp_path / "models").exists()


def test_training_with_the_phase_is_seeded_and_saves_a_plain_ppo_model(tmp_path):
    from sarf_gym.rl.training import train

    yml = _tiny_yaml(tmp_path, {"temporal": 1.0, "spatial": 0.5, "sigma": 0.05})
    paths = [
        train(
            "ppo",
            hyperparams=yml,
            timesteps=128,
            batched=True,
            out=tmp_path / name,
            eval_freq=10**9,
            progress_bar=False,
            root=tmp_path,
        )
        for name in ("a", "b")
    ]
    with zipfile.ZipFile(paths[0] / "model.zip") as z:
        data = z.read("data")
    # nothing of ours pickled: PPO.load needs no sarf_gym class
    assert "policy_smoothness" not in json.loads(data)
    plain = train(
        "ppo",
        hyperparams=_tiny_yaml(tmp_path, None),
        timesteps=128,
        batched=True,
        out=tmp_path / "c",
        eval_freq=10**9,
        progress_bar=False,
        root=tmp_path,
    )
    models = [PPO.load(p / "model.zip", device="cpu") for p in [*paths, plain]]
    for (name, a), (_, b) in zip(models[0].policy.state_dict().items(), models[1].policy.state_dict().items()):
        assert th.equal(a, b), name  # same seed, same bits, phase and spatial noise included
    actor = models[0].policy.action_net.weight
    assert not th.equal(actor, models[2].policy.action_net.weight)  # and the phase did run: the same seed without it
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.1, max_episode_steps=100)
    traj = rollout(env, SB3Agent.load(paths[0], env=env), 0)
    assert traj.steps == 100 and np.all(np.isfinite(traj.torque))


def test_the_yaml_key_picks_the_class():
    from sarf_gym.rl.training import model_class

    assert model_class("ppo", {"policy_smoothness": PolicySmoothness()}) is SmoothPPO
    assert model_class("ppo", {}) is PPO


def _venv():
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: make_eval_env("paper-disturbed", 0, "reference", horizon=0.5, max_episode_steps=500)])


def _collect_and_update(model) -> None:
    """One rollout of 64 steps and SB3's PPO update on it, the phase not yet run: the optimiser then holds
    moments for every parameter, and the buffer is flattened as the phase finds it."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Nothing(BaseCallback):
        def _on_step(self):
            return True

    model._setup_learn(64, callback=None)
    callback = Nothing()
    callback.init_callback(model)
    model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=64)
    PPO.train(model)


def _consecutive_change(model, first, second, observations) -> float:
    with th.no_grad():
        mu = model._mean_action(observations)
    return float(((mu[first] - mu[second]) ** 2).mean())


def test_the_phase_makes_consecutive_actions_alike_and_leaves_the_value_net_alone():
    model = SmoothPPO(
        "MlpPolicy",
        _venv(),
        n_steps=64,
        batch_size=16,
        seed=0,
        device="cpu",
        policy_kwargs={"log_std_init": 0.0},
        policy_smoothness={"temporal": 50.0, "epochs": 20},
    )
    model.policy.action_net.weight.data *= 30.0  # a stiff policy: consecutive states act very differently
    _collect_and_update(model)
    buffer = model.rollout_buffer
    observations = th.as_tensor(buffer.observations.reshape(64, -1))
    first, second = temporal_pairs(buffer.episode_starts)
    before = _consecutive_change(model, first, second, observations)
    actor = ("mlp_extractor.policy_net.", "action_net.")
    others = {n: p.detach().clone() for n, p in model.policy.named_parameters() if not n.startswith(actor)}
    assert any(n.startswith("mlp_extractor.value_net.") for n in others) and "log_std" in others
    model._smoothness_phase()
    after = _consecutive_change(model, first, second, observations)
    assert after < 0.5 * before
    for name, p in model.policy.named_parameters():
        if name in others:
            assert th.equal(p, others[name]), name  # Adam's moments would move them, had they a gradient


def _second_difference(model, runs, observations) -> float:
    with th.no_grad():
        mu = model._mean_action(observations)
    return float(((mu[runs[0]] - 2.0 * mu[runs[1]] + mu[runs[2]]) ** 2).mean())


def test_the_curvature_phase_straightens_consecutive_actions():
    model = SmoothPPO(
        "MlpPolicy",
        _venv(),
        n_steps=64,
        batch_size=16,
        seed=0,
        device="cpu",
        policy_kwargs={"log_std_init": 0.0},
        policy_smoothness={"temporal": 0.0, "curvature": 50.0, "epochs": 20},
    )
    model.policy.action_net.weight.data *= 30.0
    _collect_and_update(model)
    buffer = model.rollout_buffer
    observations = th.as_tensor(buffer.observations.reshape(64, -1))
    runs = consecutive_steps(buffer.episode_starts, 3)
    before = _second_difference(model, runs, observations)
    model._smoothness_phase()
    assert _second_difference(model, runs, observations) < 0.5 * before


def test_the_phase_passes_each_triple_in_order(monkeypatch):
    """The loss gets (s_t, s_t+1, s_t+2) of one run row for row: a swapped or repeated step would still
    smooth, so the wiring is checked itself."""
    import sarf_gym.rl.smoothness as smoothness

    model = SmoothPPO(
        "MlpPolicy",
        _venv(),
        n_steps=64,
        batch_size=16,
        seed=0,
        device="cpu",
        policy_smoothness={"temporal": 0.0, "curvature": 1.0},
    )
    _collect_and_update(model)
    observations = th.as_tensor(model.rollout_buffer.observations.reshape(64, -1))
    runs = consecutive_steps(model.rollout_buffer.episode_starts, 3)
    row_of = {tuple(o.tolist()): k for k, o in enumerate(observations)}
    seen = []
    real_loss = smoothness.smoothness_loss

    def spy(mean_action, obs, anchor, following, settings, generator=None, after_next_observations=None):
        seen.extend(zip(*[[row_of[tuple(o.tolist())] for o in x] for x in (obs, following, after_next_observations)]))
        return real_loss(mean_action, obs, anchor, following, settings, generator, after_next_observations)

    monkeypatch.setattr(smoothness, "smoothness_loss", spy)
    model._smoothness_phase()
    assert sorted(seen) == sorted(zip(*(r.tolist() for r in runs))) and len(seen) == len(runs[0]) > 0


def test_the_phase_refuses_a_dict_observation_space():
    from stable_baselines3.common.envs import SimpleMultiObsEnv

    with pytest.raises(ValueError, match="SmoothPPO takes a Box observation space"):
        SmoothPPO("MultiInputPolicy", SimpleMultiObsEnv(), device="cpu")


def test_a_warm_start_continues_a_saved_agent_under_another_yaml(tmp_path):
    """rl-zoo's --trained-agent: the new YAML's training starts from the saved policy and statistics, the
    metadata says which, and an agent whose inputs differ is refused by name, before anything is saved."""
    from stable_baselines3.common.vec_env import VecNormalize

    from sarf_gym.rl.training import _setup, main, make_training_venv, model_class, train, warm_start

    first = train(
        "ppo",
        hyperparams=_tiny_yaml(tmp_path, None),
        timesteps=128,
        batched=True,
        out=tmp_path / "a",
        eval_freq=10**9,
        progress_bar=False,
        root=tmp_path,
    )
    yml = _tiny_yaml(tmp_path, {"temporal": 1.0})  # the same inputs, another training
    s = _setup("ppo", None, None, None, 0.2, tmp_path / "b", True, None, tmp_path, yml, None)
    venv = make_training_venv(s.env_kwargs, s.train_env_kwargs, s.specs, s.n_envs, 1, True, s.normalize)
    model = model_class("ppo", s.kwargs)(env=venv, seed=1, device="cpu", **s.kwargs)
    started = warm_start(first, model, "ppo", s)
    assert started["label"] == "tiny-smooth" and started["seed"] == 0 and started["timesteps"] == 128
    saved = PPO.load(first / "model.zip", device="cpu").policy.state_dict()
    for name, value in model.policy.state_dict().items():
        assert th.equal(value, saved[name]), name
    stats = VecNormalize.load(str(first / "vecnormalize.pkl"), venv.venv)
    np.testing.assert_array_equal(model.get_vec_normalize_env().obs_rms.mean, stats.obs_rms.mean)
    assert model.num_timesteps == 0  # the new YAML's schedules run from their start
    meta_file = first / "metadata.json"  # an agent saved before an observation option existed had its default
    meta = json.loads(meta_file.read_text())
    del meta["observation"]["scheduled_errors"]
    meta_file.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="metadata.json fails its checksum"):
        warm_start(first, model, "ppo", s)
    rehash(first)
    assert warm_start(first, model, "ppo", s)["timesteps"] == 128

    out = tmp_path / "c"
    assert (
        main(
            [
                "--algo",
                "ppo",
                "--hyperparams",
                yml,
                "--batched",
                "--timesteps",
                "64",
                "--out",
                str(out),
                "--eval-freq",
                "1000000000",
                "--no-progress-bar",
                "--trained-agent",
                str(first),
            ],
            root=tmp_path,
        )
        == 0
    )
    meta = json.loads((out / "tiny-smooth" / "randomised" / "seed0" / "metadata.json").read_text())
    assert meta["trained_agent"]["path"] == str(first) and meta["trained_agent"]["timesteps"] == 128

    hp = yaml.safe_load(Path(yml).read_text())
    hp["ScaraRRP-v0"]["env_kwargs"]["observe_previous_action"] = False
    (tmp_path / "other.yml").write_text(yaml.safe_dump(hp))
    with pytest.raises(ValueError, match=r"--trained-agent .*: its observation is .*'observe_previous_action': True"):
        train(
            "ppo",
            hyperparams=str(tmp_path / "other.yml"),
            timesteps=64,
            batched=True,
            out=tmp_path / "d",
            progress_bar=False,
            root=tmp_path,
            trained_agent=first,
        )
    with pytest.raises(SystemExit):  # a usage error, not a traceback
        main(
            [
                "--algo",
                "ppo",
                "--hyperparams",
                str(tmp_path / "other.yml"),
                "--batched",
                "--timesteps",
                "64",
                "--out",
                str(tmp_path / "e"),
                "--no-progress-bar",
                "--trained-agent",
                str(first),
            ],
            root=tmp_path,
        )
    hp = yaml.safe_load(Path(yml).read_text())
    hp["ScaraRRP-v0"]["normalize"] = "{'norm_obs': False, 'norm_reward': True}"
    (tmp_path / "raw.yml").write_text(yaml.safe_dump(hp))
    with pytest.raises(ValueError, match=r"its normalisation's norm_obs is True, this training's False"):
        train(
            "ppo",
            hyperparams=str(tmp_path / "raw.yml"),
            timesteps=64,
            batched=True,
            out=tmp_path / "f",
            progress_bar=False,
            root=tmp_path,
            trained_agent=first,
        )
    with pytest.raises(SystemExit):
        main(["--algo", "ppo", "--hyperparams", yml, "--batched", "--trained-agent", str(tmp_path / "nothing")], root=tmp_path)
    assert not any((tmp_path / d).exists() for d in ("d", "e", "f"))  # nothing saved by a refused start
