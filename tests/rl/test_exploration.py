"""The falling ceiling on PPO's exploration noise (``log_std_ceiling``, sarf_gym.rl.exploration): its schedule, what
it refuses, and that every rollout of a training is collected under it."""

from pathlib import Path

import pytest
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from sarf_gym.rl.exploration import LogStdCeiling

ROOT = Path(__file__).resolve().parents[2]


def test_the_ceiling_falls_linearly_from_start_to_end():
    ceiling = LogStdCeiling.from_config({"start": -1, "end": -4.0})
    assert [ceiling.at(f) for f in (0.0, 0.5, 1.0, 2.0, -1.0)] == [-1.0, -2.5, -4.0, -4.0, -1.0]
    assert LogStdCeiling.from_config({"start": -2.0, "end": -2.0}).at(0.3) == -2.0


@pytest.mark.parametrize(
    "config, match",
    [
        ({"start": -1.0}, "must be a mapping {start: c0, end: c1}"),
        ([-1.0, -4.0], "must be a mapping"),
        ({"start": -1.0, "end": -4.0, "rate": 1}, "must be a mapping"),
        ({"start": "-1", "end": -4.0}, "start must be a finite number, got '-1'"),
        ({"start": -1.0, "end": float("nan")}, "end must be a finite number, got nan"),
        ({"start": True, "end": -4.0}, "start must be a finite number, got True"),
        ({"start": -4.0, "end": -1.0}, r"end \(-1.0\) is above its start \(-4.0\)"),
    ],
)
def test_bad_settings_are_named(config, match):
    with pytest.raises(ValueError, match=match):
        LogStdCeiling.from_config(config)


def _tiny_yaml(tmp_path, ceiling) -> str:
    hp = yaml.safe_load((ROOT / "sarf_gym" / "rl" / "hyperparams" / "ppo-tracking-memory.yml").read_text())["ScaraRRP-v0"]
    hp.update({"n_steps": 16, "batch_size": 64, "n_epochs": 1, "learning_rate": 3.0e-4, "log_std_ceiling": ceiling})
    path = tmp_path / "tiny-ceiling.yml"
    path.write_text(yaml.safe_dump({"ScaraRRP-v0": hp}))
    return str(path)


def test_every_rollout_of_a_training_is_collected_under_the_ceiling(tmp_path, monkeypatch):
    """The label's log_std starts at -1; the ceiling from -1.5 to -3 clips it before each of the 4 rollouts,
    to the ceiling of its agent step, and the metadata records the key."""
    import json

    import sarf_gym.rl.training as training

    seen = []

    class Record(BaseCallback):  # after the ceiling's hook: what the rollout is collected with
        def _on_rollout_start(self):
            seen.append((self.model.num_timesteps, self.model.policy.log_std.detach().clone()))

        def _on_step(self):
            return True

    original = training._exploration_hooks
    monkeypatch.setattr(training, "_exploration_hooks", lambda s: [*original(s), Record()])
    path = training.train(
        "ppo",
        hyperparams=_tiny_yaml(tmp_path, {"start": -1.5, "end": -3.0}),
        timesteps=256,
        batched=True,
        out=tmp_path / "models",
        eval_freq=10**9,
        progress_bar=False,
        root=tmp_path,
    )
    ceiling = LogStdCeiling(-1.5, -3.0)
    assert [steps for steps, _ in seen] == [0, 64, 128, 192]
    for steps, log_std in seen:
        assert th.all(log_std <= ceiling.at(steps / 256)), (steps, log_std)
    assert th.all(seen[0][1] == -1.5)  # the initial -1 was clipped
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["hyperparameters"]["log_std_ceiling"] == {"start": -1.5, "end": -3.0}


def test_a_misplaced_ceiling_stops_training_before_anything_is_built(tmp_path):
    from sarf_gym.rl.training import train

    with pytest.raises(ValueError, match="log_std_ceiling is a PPO option .*algo is 'sac'"):
        train(
            "sac",
            hyperparam_overrides={"log_std_ceiling": {"start": -1.0, "end": -3.0}},
            timesteps=64,
            out=tmp_path / "models",
            root=tmp_path,
            progress_bar=False,
        )
    with pytest.raises(ValueError, match="with use_sde the noise is state-dependent"):
        train(
            "ppo",
            hyperparams=_tiny_yaml(tmp_path, {"start": -1.0, "end": -3.0}),
            hyperparam_overrides={"use_sde": True},
            timesteps=64,
            batched=True,
            out=tmp_path / "models",
            root=tmp_path,
            progress_bar=False,
        )
    with pytest.raises(ValueError, match="end .* is above its start"):
        train(
            "ppo",
            hyperparams=_tiny_yaml(tmp_path, {"start": -3.0, "end": -1.0}),
            timesteps=64,
            batched=True,
            out=tmp_path / "models",
            root=tmp_path,
            progress_bar=False,
        )
    assert not (tmp_path / "models").exists()
