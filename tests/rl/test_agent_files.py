"""The safe format of saved agents (:mod:`sarf_gym.rl.agent_files`): a crafted pickle in any file a loader reads
runs nothing and is refused naming the file; the manifest catches a changed or missing file; SB3's pickled
files are read only when asked (``trust_pickle``, ``--trust-pickle``), and the flag travels with the episode;
each converted agent acts bit for bit as the pickled one it came from; a warm start restores what SB3's zip did.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from sarf_gym.evaluation import benchmark, make_eval_env  # noqa: E402
from sarf_gym.rl import agent_files  # noqa: E402
from sarf_gym.rl.agent_files import (  # noqa: E402
    CONVERT_COMMAND,
    MANIFEST,
    METADATA,
    NORMALIZER,
    OPTIMIZER,
    POLICY,
    WEIGHTS,
    PickledAgentError,
    SavedPolicy,
    read_training_state,
    read_verified,
    rehash,
)
from sarf_gym.rl.sb3_agent import SB3Agent  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "agents" / "models"
RETIRED = ROOT / "agents" / "retired"  # labels no longer scored, kept for the docs and as fixtures
SAFE = RETIRED / "ppo-tracking" / "randomised" / "seed0"  # normalised, with optimisers: every file of the format
#: One seed per algorithm, a residual, and observation options (velocity memory, error integral).
SAMPLE = ["ppo-tracking", "sac-tracking", "td3-tracking", "ppo-residual-smc-sat", "ppo-tracking-memory", "ppo-tracking-integral"]


#: The serialized (cloudpickled) fields of the ``data`` of the SB3 zips that agents/models held.
SERIALIZED_FIELDS = (
    "_last_episode_starts",
    "_last_obs",
    "_last_original_obs",
    "action_noise",
    "action_space",
    "clip_range",
    "ep_info_buffer",
    "ep_success_buffer",
    "learning_rate",
    "lr_schedule",
    "observation_space",
    "policy_class",
    "replay_buffer_class",
    "rollout_buffer_class",
    "train_freq",
)


class Payload:
    """A pickle that creates the directory ``marker`` when it is unpickled (as a shell command would run)."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        import os

        return (os.mkdir, (self.marker,))


def payload(marker: Path) -> bytes:
    import pickle

    return pickle.dumps(Payload(marker))


@pytest.fixture
def agent(tmp_path) -> Path:
    path = tmp_path / "agent"
    shutil.copytree(SAFE, path)
    return path


def load(path, **kwargs):
    return SB3Agent.load(path, env=make_eval_env("paper-nominal"), **kwargs)


def crafted_zip(path: Path, tmp_path: Path) -> list[Path]:
    """An SB3 zip at ``path`` whose every ``:serialized:`` field of ``data`` (and ``policy.pth``) is a pickle that
    creates a marker of its own; returns the markers."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    PPO("MlpPolicy", gym.make("Pendulum-v1"), device="cpu", n_steps=64, batch_size=64).save(tmp_path / "sb3.zip")
    with zipfile.ZipFile(tmp_path / "sb3.zip") as source:
        members = {name: source.read(name) for name in source.namelist()}
    data, markers = json.loads(members["data"]), []
    keys = {key for key, value in data.items() if isinstance(value, dict) and ":serialized:" in value}
    for key in sorted(keys | set(SERIALIZED_FIELDS)):
        markers.append(tmp_path / f"marker-{key}")
        kept = data[key] if isinstance(data.get(key), dict) else {":type:": "<class 'object'>"}
        data[key] = {**kept, ":serialized:": base64.b64encode(payload(markers[-1])).decode()}
    markers.append(tmp_path / "marker-policy.pth")
    members.update({"data": json.dumps(data).encode(), "policy.pth": payload(markers[-1])})
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    return markers


# --- crafted payloads ----------------------------------------------------------------------------------


@pytest.mark.parametrize("rehashed", [False, True], ids=["manifest-as-saved", "manifest-rewritten"])
@pytest.mark.parametrize("name", [NORMALIZER, WEIGHTS, POLICY, METADATA, OPTIMIZER])
def test_a_payload_in_a_file_a_loader_reads_runs_nothing_and_is_refused_naming_the_file(agent, tmp_path, name, rehashed):
    """Both loaders (the evaluation's and the warm start's), with the manifest as saved (the checksum refuses
    it) and rewritten to match, as a forger would (the parser refuses it). The evaluation does not read the
    optimisers' file at all."""
    marker = tmp_path / "marker"
    (agent / name).write_bytes(payload(marker))
    if rehashed:
        rehash(agent, [name])
    for loader in (load, read_training_state):
        if loader is load and name == OPTIMIZER and rehashed:
            assert isinstance(load(agent).model, SavedPolicy)  # not a file the evaluation reads
            continue
        with pytest.raises(ValueError) as info:
            loader(agent)
        assert str(agent / name) in str(info.value), info.value
        assert ("fails its checksum" in str(info.value)) is not rehashed, info.value
    assert not marker.exists()


def test_a_payload_as_the_manifest_runs_nothing_and_is_refused_naming_it(agent, tmp_path):
    marker = tmp_path / "marker"
    (agent / MANIFEST).write_bytes(payload(marker))
    for loader in (load, read_training_state, agent_files.check_agent):
        with pytest.raises(ValueError, match=re.escape(f"corrupt manifest {agent / MANIFEST}: not JSON")):
            loader(agent)
    assert not marker.exists()


def test_sb3s_pickled_files_are_never_read_without_trust_pickle(agent, tmp_path):
    """Beside the safe files they are ignored (with trust_pickle too: the safe files come first); alone they are
    refused, naming the file and the command that converts it; trusted, they do run (the payloads are live)."""
    markers = crafted_zip(agent / "model.zip", tmp_path)
    markers.append(tmp_path / "marker-vecnormalize")
    (agent / "vecnormalize.pkl").write_bytes(payload(markers[-1]))
    assert isinstance(load(agent).model, SavedPolicy)
    assert isinstance(load(agent, trust_pickle=True).model, SavedPolicy)
    read_training_state(agent)
    alone = tmp_path / "alone"
    alone.mkdir()
    for name in (METADATA, "model.zip", "vecnormalize.pkl"):
        shutil.copy(agent / name, alone / name)
    named = [re.escape(str(alone / "model.zip")), re.escape(f"{CONVERT_COMMAND} {alone}")]
    episode = benchmark.Episode("ppo-tracking", str(alone), "paper-nominal", "reference", 0)
    for refused in (
        lambda: load(alone),
        lambda: read_training_state(alone),
        lambda: agent_files.check_agent(alone),
        lambda: benchmark.build_agent(episode, make_eval_env("paper-nominal")),
    ):
        with pytest.raises(PickledAgentError) as info:
            refused()
        assert all(re.search(n, str(info.value)) for n in named), info.value
    assert not any(marker.exists() for marker in markers)
    with pytest.warns(UserWarning, match=re.escape(str(alone / "model.zip"))):
        with pytest.raises(ValueError, match="not the stable_baselines3 VecNormalize"):
            load(alone, trust_pickle=True)
    assert markers[-1].exists()  # the control: trusting SB3's files runs what they hold


# --- the manifest ------------------------------------------------------------------------------------


def test_a_tampered_weight_file_fails_its_checksum(agent):
    data = bytearray((agent / WEIGHTS).read_bytes())
    data[len(data) // 2] ^= 0x01  # one bit of one weight
    (agent / WEIGHTS).write_bytes(bytes(data))
    with pytest.raises(ValueError, match=re.escape(f"{agent / WEIGHTS} fails its checksum")):
        load(agent)


@pytest.mark.parametrize("name", [WEIGHTS, POLICY, METADATA, NORMALIZER, MANIFEST])
def test_a_missing_file_is_named(agent, name):
    (agent / name).unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(name)):
        load(agent)


def test_the_manifest_lists_the_formats_files_and_nothing_else(agent):
    manifest = json.loads((agent / MANIFEST).read_text())
    for files, named in (
        ({**manifest["files"], "../../outside.json": "0" * 64}, "nothing else"),
        ({k: v for k, v in manifest["files"].items() if k != WEIGHTS}, "it must list"),
        ({**manifest["files"], WEIGHTS: "not a digest"}, "must be 64 hex digits"),
    ):
        (agent / MANIFEST).write_text(json.dumps({**manifest, "files": files}))
        with pytest.raises(ValueError, match=named):
            load(agent)
    unlisted = {k: v for k, v in manifest["files"].items() if k != NORMALIZER}
    (agent / MANIFEST).write_text(json.dumps({**manifest, "files": unlisted}))
    with pytest.raises(ValueError, match=re.escape(f"{agent / NORMALIZER} is not listed in")):
        load(agent)  # an agent that would silently drop its normalisation
    (agent / MANIFEST).write_text(json.dumps({**manifest, "version": 2}))
    with pytest.raises(ValueError, match="is not a sarf-gym-agent manifest of version 1"):
        load(agent)


def test_the_policy_file_names_only_allow_listed_classes(agent):
    spec = json.loads((agent / POLICY).read_text())
    cases = [
        ({"policy": "CnnPolicy"}, "policy must be one of"),
        ({"policy_kwargs": {**spec["policy_kwargs"], "activation_fn": "os.system"}}, "activation_fn must be one of"),
        ({"policy_kwargs": {**spec["policy_kwargs"], "activation_fn": ["torch.nn.ReLU"]}}, "activation_fn must be one of"),
        ({"policy_kwargs": {**spec["policy_kwargs"], "net_arch": [10**6, 10**6]}}, "net_arch must be a list of at most"),
        ({"policy_kwargs": {**spec["policy_kwargs"], "features_extractor_class": "x"}}, "is refused"),
        ({"policy_kwargs": {**spec["policy_kwargs"], "no_such_kwarg": 1}}, "refuses its policy_kwargs"),
        ({"observation_space": {**spec["observation_space"], "type": "Dict"}}, "observation_space must be a Box"),
        ({"algo": "sac"}, "holds a 'sac' policy, but its metadata.json says algo 'ppo'"),
    ]
    for change, named in cases:
        (agent / POLICY).write_text(json.dumps({**spec, **change}))
        rehash(agent, [POLICY])
        with pytest.raises(ValueError, match=named):
            load(agent)


def test_every_committed_agent_is_in_the_safe_format_only():
    dirs = agent_files.agent_dirs([MODELS, RETIRED])
    assert len(dirs) >= 13
    for path in dirs:
        assert set(read_verified(path)) >= {METADATA, POLICY, WEIGHTS}, path
    if shutil.which("git") and (ROOT / ".git").exists():
        tracked = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "agents/models", "agents/retired"], capture_output=True, text=True, check=True
        ).stdout.split()
        assert tracked and not [f for f in tracked if f.endswith(("model.zip", ".pkl"))]


# --- the converted agents act as the pickled ones --------------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize("label", SAMPLE)
def test_a_converted_agent_acts_bit_for_bit_as_the_pickled_one(label, pickled_agent):
    """The same observations through both loaders' agents (the pickled one's episode), actions compared as bytes."""
    path = next(root / label / "randomised" / "seed0" for root in (MODELS, RETIRED) if (root / label).is_dir())
    legacy = pickled_agent(path)
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=0.5, max_episode_steps=500)
    with pytest.warns(UserWarning, match=re.escape(str(legacy / "model.zip"))):
        old = SB3Agent.load(legacy, env=env, trust_pickle=True)
    new = SB3Agent.load(path, env=env)
    assert isinstance(new.model, SavedPolicy) and not isinstance(old.model, SavedPolicy)
    obs, info = env.reset(seed=0)
    old.reset(0)
    new.reset(0)
    for _ in range(500):
        a, b = old.act(obs, info), new.act(obs, info)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (a, b)
        obs, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break


@pytest.mark.integration
def test_convert_writes_the_safe_files_beside_sb3s_and_verify_loads_them(pickled_agent, tmp_path, capsys):
    legacy = pickled_agent(RETIRED / "sac-tracking" / "randomised" / "seed1")
    assert agent_files.main(["convert", str(legacy.parent)]) == 0
    assert "converted" in capsys.readouterr().out
    assert {MANIFEST, POLICY, WEIGHTS, NORMALIZER, OPTIMIZER} <= {p.name for p in legacy.iterdir()}
    manifest = json.loads((legacy / MANIFEST).read_text())
    committed = json.loads((RETIRED / "sac-tracking" / "randomised" / "seed1" / MANIFEST).read_text())
    assert manifest == committed  # the same bytes as the committed conversion
    assert agent_files.main(["verify", str(legacy)]) == 0
    (legacy / WEIGHTS).write_bytes(b"")
    assert agent_files.main(["verify", str(legacy)]) == 1
    assert "fails its checksum" in capsys.readouterr().err


# --- --trust-pickle reaches the loader, in this process, a worker process and a Ray task -------------------


@pytest.mark.integration
def test_trust_pickle_travels_with_the_episode_to_the_loader(pickled_agent, tmp_path):
    from sarf_gym.rl.cluster import _run_remote, model_files

    legacy = pickled_agent(MODELS / "td3-tracking" / "randomised" / "seed0")
    jobs = benchmark.episodes(
        ["pd", "td3-tracking"], ["paper-nominal"], ["reference"], [0], {"td3-tracking": [legacy]}, trust_pickle=True
    )
    assert [e.trust_pickle for e in jobs] == [False, True]  # a classical agent loads nothing
    episode = jobs[1]
    assert replace(episode, model="elsewhere").trust_pickle  # as a Ray task unpacks the agent
    env = make_eval_env("paper-nominal")
    benchmark._load_saved_agent.cache_clear()
    with pytest.raises(PickledAgentError, match=re.escape(str(legacy / "model.zip"))):
        benchmark.build_agent(replace(episode, trust_pickle=False), env)
    with pytest.warns(UserWarning, match="trust_pickle=True"):
        agent, seed = benchmark.build_agent(episode, env)
    assert seed == "0" and not isinstance(agent.model, SavedPolicy)
    rows, _ = benchmark.run_episode(episode, keep_trajectory=False)
    with pytest.warns(UserWarning, match="trust_pickle=True"):  # the Ray task's function, without Ray
        remote, _ = _run_remote(episode, False, model_files(legacy), {})
    assert [r[:6] for r in remote] == [r[:6] for r in rows] and [r[6] for r in remote if r[5] != "compute_time_per_step_us"] == [
        r[6] for r in rows if r[5] != "compute_time_per_step_us"
    ]
    with pytest.raises(PickledAgentError):
        _run_remote(replace(episode, trust_pickle=False), False, model_files(legacy), {})
    [(_, (worker, _))] = list(benchmark.process_runner([(episode, False)], 1))  # a forkserver worker
    assert [r[:6] for r in worker] == [r[:6] for r in rows]
    with pytest.raises(PickledAgentError):
        list(benchmark.process_runner([(replace(episode, trust_pickle=False), False)], 1))


@pytest.mark.integration
def test_the_cli_refuses_a_pickled_agent_without_trust_pickle_and_runs_it_with(pickled_agent, tmp_path, capsys):
    from sarf_gym.evaluation import cli

    models = tmp_path / "models"
    shutil.copytree(pickled_agent(MODELS / "td3-tracking" / "randomised" / "seed0"), models / "td3" / "seed0")
    argv = [
        "--agents",
        "pd",
        "td3-tracking",
        "--scenarios",
        "paper-nominal",
        "--starts",
        "reference",
        "--models",
        str(models),
        "--out",
        str(tmp_path / "r"),
        "--no-figures",
        "--workers",
        "1",
    ]
    with pytest.raises(SystemExit) as info:
        cli.main(argv, root=tmp_path)
    err = capsys.readouterr().err
    assert info.value.code == 2 and str(models / "td3" / "seed0" / "model.zip") in err and CONVERT_COMMAND in err
    assert not (tmp_path / "r").exists()
    with pytest.warns(UserWarning, match=re.escape(str(models / "td3" / "seed0" / "model.zip"))):
        assert cli.main([*argv, "--trust-pickle"], root=tmp_path) == 0
    assert "| td3-tracking |" in (tmp_path / "r" / "summary.md").read_text()


# --- training writes the format; a warm start reads it -----------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_warm_start_from_the_safe_files_restores_what_sb3s_zip_did(algo, tmp_path):
    """The policy and every optimiser's state (Adam's moments and step counts, its settings) as
    ``set_parameters`` of SB3's own zip (written beside) restores them, and the same statistics."""
    import torch as th
    from stable_baselines3.common.vec_env import VecNormalize

    from sarf_gym.rl.training import _setup, make_training_venv, model_class, train, warm_start

    overrides = {"n_envs": 2, **({"learning_starts": 32, "batch_size": 32} if algo == "sac" else {})}
    first = train(
        algo,
        hyperparams=f"{algo}-tracking",
        timesteps=128,
        batched=True,
        out=tmp_path / "a",
        eval_freq=10**9,
        progress_bar=False,
        root=tmp_path,
        hyperparam_overrides=overrides,
    )
    assert {MANIFEST, POLICY, WEIGHTS, NORMALIZER, OPTIMIZER, "model.zip", "vecnormalize.pkl"} <= {
        p.name for p in first.iterdir()
    }
    s = _setup(algo, None, None, None, 0.2, tmp_path / "b", True, None, tmp_path, f"{algo}-tracking", overrides)
    models = []
    for _ in range(2):
        venv = make_training_venv(s.env_kwargs, s.train_env_kwargs, s.specs, s.n_envs, 1, True, s.normalize)
        models.append(model_class(algo, s.kwargs)(env=venv, seed=1, device="cpu", **s.kwargs))
    warm_start(first, models[0], algo, s)
    models[1].set_parameters(str(first / "model.zip"), exact_match=True, device="cpu")
    ours, sb3s = models[0].get_parameters(), models[1].get_parameters()
    assert list(ours) == list(sb3s) and len(ours) >= 2
    for name in ours:
        if name == "policy":
            assert all(th.equal(ours[name][k], sb3s[name][k]) for k in sb3s[name])
            continue
        assert ours[name]["param_groups"] == sb3s[name]["param_groups"], name
        assert ours[name]["state"].keys() == sb3s[name]["state"].keys() and ours[name]["state"], name
        for index, entries in sb3s[name]["state"].items():
            for key, value in entries.items():
                assert th.equal(ours[name]["state"][index][key], value), (name, index, key)
    saved = VecNormalize.load(str(first / "vecnormalize.pkl"), models[1].get_vec_normalize_env().venv)
    stats = models[0].get_vec_normalize_env()
    for rms in ("obs_rms", "ret_rms"):
        for key in ("mean", "var", "count"):
            assert np.array_equal(getattr(getattr(stats, rms), key), getattr(getattr(saved, rms), key)), (rms, key)


def test_a_yaml_whose_policy_cannot_be_saved_safely_is_refused_before_training():
    from sarf_gym.rl.training import check_algo_kwargs

    with pytest.raises(ValueError, match=r"x.yml: policy_kwargs \['features_extractor_class'\] cannot be saved safely"):
        check_algo_kwargs("ppo", {"policy_kwargs": {"features_extractor_class": object}}, "x.yml")
    with pytest.raises(ValueError, match=r"x.yml: policy_kwargs activation_fn .* is not one of"):
        check_algo_kwargs("ppo", {"policy_kwargs": {"activation_fn": object}}, "x.yml")
    import torch

    check_algo_kwargs("ppo", {"policy_kwargs": {"activation_fn": torch.nn.ReLU, "net_arch": [8]}}, "x.yml")
