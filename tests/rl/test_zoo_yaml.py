"""A YAML from elsewhere cannot run code: its expressions are read, its names imported only from lists."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from sarf_gym.rl import training, zoo_yaml

ROOT = Path(__file__).resolve().parents[2]
HYPERPARAMS = sorted((ROOT / "sarf_gym" / "rl" / "hyperparams").glob("*.yml"))


def payloads(marker: Path) -> dict[str, str]:
    """Expressions that would create ``marker`` if anything evaluated them."""
    m = repr(str(marker))
    return {
        "import": f"__import__('os').system('touch ' + {m})",
        "open": f"dict(net_arch=[64], log_std_init=open({m}, 'w'))",
        "lambda": f"dict(activation_fn=(lambda: open({m}, 'w'))())",
        "attribute": f"nn.ReLU.__init__.__globals__['__builtins__']['open']({m}, 'w')",
        "comprehension": f"[open({m}, 'w') for _ in [0]]",
        "star": f"dict(**{{'a': open({m}, 'w')}})",
        "subscript": "().__class__.__bases__[0].__subclasses__()",
    }


@pytest.mark.parametrize("key", ["policy_kwargs", "normalize"])
def test_a_payload_in_an_expression_is_refused_and_leaves_no_trace(tmp_path, key):
    marker = tmp_path / "marker"
    for name, text in payloads(marker).items():
        hp = {"n_timesteps": 100, key: text}
        with pytest.raises(ValueError, match=f"{key}: .* is not allowed"):
            training.split_hyperparams(hp, "ppo")
        assert not marker.exists(), name


def test_an_env_wrapper_off_the_list_is_not_imported(tmp_path, monkeypatch):
    marker = tmp_path / "marker"
    (tmp_path / "evil_wrappers.py").write_text(f"open({str(marker)!r}, 'w').close()\nclass W:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("evil_wrappers.W", "os.system", "subprocess.Popen"):
        with pytest.raises(ValueError, match=f"env_wrapper: '{name}' is not an allowed wrapper"):
            training.wrapper_specs({"env_wrapper": [{name: {"x": 1}}]})
    assert not marker.exists() and "evil_wrappers" not in sys.modules


def test_a_callback_entry_is_refused(tmp_path):
    with pytest.raises(ValueError, match="callback: .* is not run"):
        training.split_hyperparams({"n_timesteps": 100, "callback": ["os.system"]}, "ppo")


def test_the_training_cli_refuses_a_payload_yaml_before_any_work(tmp_path):
    marker = tmp_path / "marker"
    entry = {"n_timesteps": 1000, "policy": "MlpPolicy", "policy_kwargs": payloads(marker)["import"]}
    path = tmp_path / "payload.yml"
    path.write_text(yaml.safe_dump({"ScaraRRP-v0": entry}))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "sarf_gym.rl.training",
            "--algo",
            "ppo",
            "--hyperparams",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert result.returncode == 2 and "policy_kwargs" in result.stderr and "Traceback" not in result.stderr
    assert not marker.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("path", HYPERPARAMS, ids=[p.name for p in HYPERPARAMS])
def test_every_shipped_yaml_reads_as_eval_read_it(path):
    """The committed YAMLs give the same values as the zoo's eval gave (evaluated here, on our own files)."""
    import torch.nn as nn  # noqa: F401  (what the zoo's eval had in scope)

    (entry,) = yaml.safe_load(path.read_text()).values()
    for key in ("policy_kwargs", "normalize"):
        if isinstance(entry.get(key), str):
            assert zoo_yaml.literal(entry[key], key) == eval(entry[key])  # noqa: S307  (our own files only)
    training.wrapper_specs(entry)


#: The kinds of string that rl-baselines3-zoo's hyperparams/*.yml hold in policy_kwargs and normalize
#: (each of its files was read: every string there is one of these shapes).
ZOO_STYLE = {
    "dict(net_arch=[400, 300])": {"net_arch": [400, 300]},
    "dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=dict(pi=[256], vf=[256]))": None,
    "dict(net_arch=dict(pi=[256, 256], qf=[1024, 1024]))": {"net_arch": {"pi": [256, 256], "qf": [1024, 1024]}},
    "dict(optimizer_class=RMSpropTFLike, optimizer_kwargs=dict(eps=1e-5))": None,
    "dict(use_expln=True, log_std_init=-3.67, net_arch=[64, 64], n_critics=1)": None,
    "dict(enable_critic_lstm=False, lstm_hidden_size=128, activation_fn=nn.GELU)": None,
    "dict(norm_obs=True, norm_reward=False)": {"norm_obs": True, "norm_reward": False},
    "{'norm_obs': False, 'norm_reward': True}": {"norm_obs": False, "norm_reward": True},
    "dict(activation_fn=th.nn.Tanh, optimizer_class=th.optim.Adam)": None,
}


@pytest.mark.parametrize("text", ZOO_STYLE)
def test_zoo_style_strings_read(text):
    value = zoo_yaml.literal(text, "policy_kwargs")
    if ZOO_STYLE[text] is not None:
        assert value == ZOO_STYLE[text]
    import torch

    if "nn.ReLU" in text:
        assert value["activation_fn"] is torch.nn.ReLU
    if "RMSpropTFLike" in text:
        assert value["optimizer_class"].__name__ == "RMSpropTFLike"
