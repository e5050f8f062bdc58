"""The files of a saved agent, and reading them without unpickling anything.

A saved agent is a directory (``agents/models/{label}/{scenario}/seed{N}/``)::

    manifest.json          the sha256 of every file below that a loader reads; checked before any is parsed
    metadata.json          algo, label, seed, scenario, budget, action repeat, residual, observation options,
                           wall time, machine, commit, hyperparameters
    policy.json            how to rebuild the policy: the algorithm, the policy class by name (``MlpPolicy``;
                           ``MlpLstmPolicy`` for sb3-contrib's RecurrentPPO, algo ``ppo_lstm``),
                           its keyword arguments as plain JSON (activation function and optimiser by name,
                           from the allow-list of the YAML files: ``sarf_gym.rl.zoo_yaml.ALLOWED_NAMES``), and the
                           observation and action spaces as boxes (shape, dtype, low, high)
    policy.safetensors     the policy's weights: its state dict (the actor, and the critics or value net)
    normalizer.json        if the agent normalised its observations: VecNormalize's statistics (obs_rms and
                           ret_rms: mean, var, count) and settings (clip_obs, clip_reward, epsilon, gamma,
                           norm_obs, norm_reward; training false: frozen)
    optimizer.safetensors  the optimisers' state (tensors, and their layout and settings as JSON in the
                           safetensors header): read only by a warm start (``sarf-train --trained-agent``)
    learning_curve.csv     the evaluation metric along the training (the reports read it, no loader does)

:func:`load` reads ``manifest.json`` (JSON), reads every file it lists and checks its sha256 (a missing or changed
file is an error naming it, as is a file of the format present but not listed), and only then parses them:
the JSON files with :func:`json.loads`, the weights with safetensors (a JSON header and raw little-endian
tensors: no code). The policy is rebuilt from ``policy.json`` (the algorithm from ``ALGOS``, the class and
the names from allow-lists; no space, class or function is unpickled) and the weights are loaded into it
with torch's strict ``load_state_dict`` (every name and shape). Only what acting needs is restored: the policy
and the frozen normalisation, not the optimisers.

The manifest is an integrity check (a file damaged, truncated, or swapped for another), not a signature:
whoever can write the directory can rewrite it. What makes a directory from elsewhere safe to load is
that none of its files is parsed by anything that can run code.

SB3's own files are pickles and run code when loaded: ``model.zip`` (its ``data`` holds cloudpickles, its
``.pth`` members are torch files) and ``vecnormalize.pkl``. Only :func:`read_pickled` reads them: for
``SB3Agent.load(path, env=env, trust_pickle=True)`` (the benchmark's ``--trust-pickle``) on a directory without
a manifest, and for :func:`convert`. ``sarf-train`` writes them beside the safe files, for SB3's own tools
(``PPO.load``, rl-baselines3-zoo); nothing here reads them unless asked.

Convert agents saved in SB3's files only (each is unpickled once, so: agents you trust), and check agents::

    python -m sarf_gym.rl.agent_files convert agents/models    # the safe files beside SB3's, checked against them
    python -m sarf_gym.rl.agent_files verify agents/models     # every agent's manifest and files, loaded safely
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import math
import os
import pickle
import sys
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sarf_gym._utils.optional import require
from sarf_gym._utils.validation import integer, positive
from sarf_gym.rl.action_maps import ACTION_MAPS, check_action_map
from sarf_gym.rl.zoo_yaml import ALLOWED_NAMES

__all__ = [
    "ALGOS",
    "FEEDFORWARD_ALGOS",
    "FORMAT",
    "MANIFEST",
    "METADATA",
    "POLICY",
    "WEIGHTS",
    "NORMALIZER",
    "OPTIMIZER",
    "PICKLED",
    "CONVERT_COMMAND",
    "AgentFileError",
    "PickledAgentError",
    "SavedPolicy",
    "LoadedAgent",
    "TrainingState",
    "load",
    "load_metadata",
    "read_verified",
    "read_training_state",
    "read_pickled",
    "save",
    "write_manifest",
    "rehash",
    "convert",
    "verify",
    "check_agent",
    "check_policy_kwargs",
    "check_model_file",
    "algo_class",
    "has_pickled_files",
    "main",
]

ALGOS = ("ppo", "sac", "td3", "ppo_lstm")
#: The algorithms whose policies act on the current observation alone (``ppo_lstm``, sb3-contrib's
#: RecurrentPPO, carries an LSTM state from decision to decision): the sweeps' and benchmarks' defaults.
FEEDFORWARD_ALGOS = ("ppo", "sac", "td3")
METADATA_KEYS = ("algo", "label", "seed", "scenario", "timesteps", "action_repeat")
FORMAT = "sarf-gym-agent"
VERSION = 1
MANIFEST = "manifest.json"
METADATA = "metadata.json"
POLICY = "policy.json"
WEIGHTS = "policy.safetensors"
NORMALIZER = "normalizer.json"
OPTIMIZER = "optimizer.safetensors"
#: The files of the format a manifest may list (nothing else: no path outside the directory), and those it must.
SAFE_FILES = (METADATA, POLICY, WEIGHTS, NORMALIZER, OPTIMIZER)
REQUIRED = (METADATA, POLICY, WEIGHTS)
#: SB3's own files: pickles, read only when asked (``trust_pickle``) and by :func:`convert`.
MODEL_ZIP = "model.zip"
PICKLED_NORMALIZER = "vecnormalize.pkl"
PICKLED = (MODEL_ZIP, PICKLED_NORMALIZER)
CONVERT_COMMAND = "python -m sarf_gym.rl.agent_files convert"
#: Sizes past which a file is refused unread (the committed agents' largest file is 0.6 MB).
MAX_BYTES = {".json": 16 << 20, ".safetensors": 1 << 30}
#: The policy class each algorithm's saved agents name (its alias for its MLP policy; RecurrentPPO's has an
#: LSTM before the MLP).
POLICY_CLASS = {"ppo": "MlpPolicy", "sac": "MlpPolicy", "td3": "MlpPolicy", "ppo_lstm": "MlpLstmPolicy"}
#: ``policy_kwargs`` that hold a class: by name from the YAML files' allow-list (activation functions, optimisers).
CLASS_KWARGS = {"activation_fn": "torch.nn", "optimizer_class": ("torch.optim", "stable_baselines3")}
#: ``policy_kwargs`` refused: an extractor is code of its own (the default flattens the observation).
REFUSED_KWARGS = ("features_extractor_class",)
SPACE_DTYPES = ("float32", "float64")
#: What SB3 writes into every model zip (``data`` is JSON; the others are torch files).
ZIP_MEMBERS = ("data", "policy.pth")
#: A key of the zip's ``data`` that only this algorithm saves (and its policy module), to tell them apart
#: without unpickling anything.
_ALGO_SIGNATURES = {
    "ppo": ("n_epochs", "stable_baselines3.common.policies"),
    "sac": ("target_entropy", "stable_baselines3.sac.policies"),
    "td3": ("policy_delay", "stable_baselines3.td3.policies"),
    "ppo_lstm": ("n_epochs", "sb3_contrib.common.recurrent.policies"),
}


class AgentFileError(ValueError):
    """A file of a saved agent that cannot be used; the message names the file."""


class PickledAgentError(AgentFileError):
    """A saved agent in SB3's pickled files only: refused unless the caller trusts them."""


class SavedPolicy:
    """The policy of a saved agent rebuilt from its safe files: what the evaluation uses of an SB3 model (its
    ``policy``, ``predict`` and spaces), without the rest of the algorithm (optimisers, buffers, schedules)."""

    def __init__(self, algo: str, policy):
        self.algo = algo
        self.policy = policy
        self.observation_space = policy.observation_space
        self.action_space = policy.action_space

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        """SB3's ``BaseAlgorithm.predict``: the policy's."""
        return self.policy.predict(observation, state, episode_start, deterministic)

    def __repr__(self) -> str:
        return f"SavedPolicy({self.algo}, {type(self.policy).__name__})"


class LoadedAgent(NamedTuple):
    metadata: dict
    model: object  # a SavedPolicy (safe files) or an SB3 algorithm (pickled files)
    normalizer: object | None  # a frozen VecNormalize, or None


class TrainingState(NamedTuple):
    """What a warm start takes of a saved agent."""

    metadata: dict
    policy: dict  # the policy's state dict
    optimizers: dict | None  # SB3's optimiser state dicts by attribute name ("policy.optimizer", ...); None if not saved
    normalizer: object | None


# --- metadata.json ---------------------------------------------------------------------------------------


def algo_class(algo: str):
    """The SB3 (or sb3-contrib) class of ``algo``, one of :data:`ALGOS`."""
    import stable_baselines3 as sb3

    if algo == "ppo_lstm":
        return require("sb3_contrib", "rl", "A recurrent agent (algo ppo_lstm)").RecurrentPPO
    try:
        return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    except KeyError:
        raise ValueError(f"unknown algo {algo!r}; known: {list(ALGOS)}") from None


def load_metadata(path) -> dict:
    """``metadata.json`` of a saved agent directory, checked (JSON only: finding agents reads nothing else)."""
    path = Path(path)
    meta_file = path / METADATA
    if not meta_file.is_file():
        raise FileNotFoundError(f"no saved agent at {path}: {meta_file.name} is missing")
    return parse_metadata(_read_capped(meta_file), meta_file)


def parse_metadata(data: bytes, meta_file: Path) -> dict:
    try:  # Infinity and NaN as Python's json writes them: a training that never evaluated records an infinite score
        meta = json.loads(data.decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise AgentFileError(f"corrupt agent metadata {meta_file}: {exc}") from None
    if not isinstance(meta, dict):
        raise AgentFileError(f"agent metadata {meta_file} must be a JSON object, got {type(meta).__name__}")
    missing = [k for k in METADATA_KEYS if k not in meta]
    if missing:
        raise AgentFileError(f"agent metadata {meta_file} lacks {missing}")
    _check_metadata(meta, meta_file)
    return meta


def _check_metadata(meta: dict, meta_file: Path) -> None:
    """The entries the loader uses, each a ValueError naming the file, the value and what is allowed."""

    def bad(key, allowed):
        return AgentFileError(f"agent metadata {meta_file}: {key} must be {allowed}, got {meta[key]!r}")

    if meta["algo"] not in ALGOS:
        raise bad("algo", f"one of {list(ALGOS)}")
    for key, allowed in (("label", "a non-empty string"), ("scenario", "a non-empty string")):
        if not isinstance(meta[key], str) or not meta[key]:
            raise bad(key, allowed)
    for key, low in (("seed", 0), ("timesteps", 1), ("action_repeat", 1)):
        try:
            integer(key, meta[key], minimum=low)
        except ValueError:
            raise bad(key, f"an integer >= {low}") from None
    repeat = _trained_repeat(meta)
    if repeat is not None and repeat != meta["action_repeat"]:
        raise bad("action_repeat", f"{repeat}, the ActionRepeat of its own hyperparameters (env_wrapper)")
    residual = meta.get("residual")
    if residual is not None:
        from sarf_gym import agents

        if not isinstance(residual, dict) or residual.get("base") not in agents.names():
            raise bad("residual", f"null or {{'base': one of {agents.names()}, 'scale': a number > 0}}")
        try:
            positive("scale", residual.get("scale"))
        except ValueError:
            raise bad("residual", "a residual whose scale is a finite number > 0") from None
        if not isinstance(residual.get("ramp", False), bool):
            raise bad("residual", "a residual whose ramp (if given) is true or false")
    try:
        check_action_map(meta.get("action_map"))
    except ValueError:
        raise bad("action_map", f"null or one of {list(ACTION_MAPS)}") from None


def _trained_repeat(meta: dict) -> int | None:
    """The action repeat the agent was trained with, from the wrappers its metadata records (None if the
    metadata records no hyperparameters)."""
    hp = meta.get("hyperparameters")
    if not isinstance(hp, dict):
        return None
    wrappers = hp.get("env_wrapper") or []
    wrappers = [wrappers] if isinstance(wrappers, (str, dict)) else wrappers
    # the zoo's format, as sarf_gym.rl.training reads it: names, or {name: kwargs}; ActionRepeat's default is 10
    specs = [
        (item, {}) if isinstance(item, str) else next(iter(item.items()), ("", {}))
        for item in wrappers
        if isinstance(item, (str, dict))
    ]
    return next(((kwargs or {}).get("repeat", 10) for name, kwargs in specs if str(name).endswith("ActionRepeat")), 1)


# --- manifest.json ---------------------------------------------------------------------------------------


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def _read_capped(file: Path) -> bytes:
    """The bytes of ``file``, refused unread past its kind's size (:data:`MAX_BYTES`), or if it is a link."""
    if file.is_symlink():
        raise AgentFileError(f"{file} is a symbolic link; a saved agent's files are plain files")
    size = file.stat().st_size
    limit = MAX_BYTES.get(file.suffix, MAX_BYTES[".json"])
    if size > limit:
        raise AgentFileError(f"{file} has {size} bytes, more than the {limit} a saved agent's {file.suffix} file may have")
    return file.read_bytes()


def _json(data: bytes, file: Path, what: str):
    try:
        return json.loads(data.decode("utf-8"), parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise AgentFileError(f"corrupt {what} {file}: not JSON ({type(exc).__name__}: {exc})") from None


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def has_pickled_files(path) -> bool:
    """Whether ``path`` holds SB3's pickled files and no manifest (a directory :func:`convert` has not seen)."""
    path = Path(path)
    return not (path / MANIFEST).exists() and any((path / name).exists() for name in PICKLED)


def pickled_refusal(path) -> PickledAgentError:
    path = Path(path)
    found = next((path / name for name in PICKLED if (path / name).exists()), path / MODEL_ZIP)
    return PickledAgentError(
        f"{found}: SB3's pickled format, not loaded (unpickling runs any code the file holds) and {path} has no "
        f"{MANIFEST}. Convert it once, if you trust it: {CONVERT_COMMAND} {path} (or load it as it is with "
        "trust_pickle=True, the benchmark's --trust-pickle)"
    )


def _manifest(path: Path) -> dict:
    """``manifest.json`` of ``path``, checked: the format, and a sha256 for each required file and known names only."""
    manifest_file = path / MANIFEST
    if not manifest_file.is_file():
        if has_pickled_files(path):
            raise pickled_refusal(path)
        if not (path / METADATA).is_file():
            raise FileNotFoundError(f"no saved agent at {path}: {METADATA} is missing")
        raise FileNotFoundError(f"saved agent {path}: {MANIFEST} is missing (the sha256 of each file the loader reads)")
    manifest = _json(_read_capped(manifest_file), manifest_file, "manifest")
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT or manifest.get("version") != VERSION:
        raise AgentFileError(
            f"manifest {manifest_file} is not a {FORMAT} manifest of version {VERSION} "
            f"(a JSON object with format {FORMAT!r}, version {VERSION} and files)"
        )
    files = manifest.get("files")
    if not isinstance(files, dict):
        raise AgentFileError(f"manifest {manifest_file}: files must be an object of file name: sha256, got {files!r}")
    unknown = sorted(set(files) - set(SAFE_FILES))
    missing = [name for name in REQUIRED if name not in files]
    if unknown or missing:
        raise AgentFileError(
            f"manifest {manifest_file} lists {sorted(files)}: it must list {list(REQUIRED)} and may list "
            f"{[n for n in SAFE_FILES if n not in REQUIRED]}, nothing else"
        )
    for name, digest in files.items():
        if not (isinstance(digest, str) and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)):
            raise AgentFileError(f"manifest {manifest_file}: the sha256 of {name} must be 64 hex digits, got {digest!r}")
    return manifest


def read_verified(path) -> dict[str, bytes]:
    """The bytes of every file ``manifest.json`` lists, each checked against its sha256 before anything parses
    it (and parsed from these bytes, not read again). A missing file is a FileNotFoundError naming it, a
    changed one or one of the format present but not listed an :class:`AgentFileError` naming it."""
    path = Path(path)
    files = _manifest(path)["files"]
    out = {}
    for name in SAFE_FILES:
        file = path / name
        if name not in files:
            if file.exists():
                raise AgentFileError(
                    f"{file} is not listed in {path / MANIFEST}: an agent's manifest lists every file the loader reads"
                )
            continue
        if not file.is_file():
            raise FileNotFoundError(f"saved agent {path}: {name} is missing (listed in {MANIFEST})")
        data = _read_capped(file)
        if _sha256(data) != files[name]:
            raise AgentFileError(
                f"{file} fails its checksum: sha256 {_sha256(data)}, {MANIFEST} lists {files[name]} "
                "(changed or damaged since it was saved)"
            )
        out[name] = data
    return out


def write_manifest(path, converted_from: dict | None = None) -> Path:
    """``manifest.json`` for the files of the format in ``path`` (written last: a directory with a manifest is
    whole). ``converted_from`` records the sha256 of the SB3 files the safe ones were converted from."""
    path = Path(path)
    files = {name: _sha256((path / name).read_bytes()) for name in SAFE_FILES if (path / name).is_file()}
    missing = [name for name in REQUIRED if name not in files]
    if missing:
        raise FileNotFoundError(f"saved agent {path} lacks {missing}: no manifest written")
    manifest = {"format": FORMAT, "version": VERSION, "files": files}
    if converted_from:
        manifest["converted_from"] = converted_from
    return _write(path / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def rehash(path, names=(METADATA,)) -> None:
    """Record in ``path``'s manifest the sha256 of ``names`` as they are now (after an edit of the metadata,
    e.g. ``sarf-sweep record-tuning``); the other entries are kept. Nothing happens without a manifest."""
    path = Path(path)
    if not (path / MANIFEST).is_file():
        return
    manifest = _manifest(path)
    for name in names:
        if name not in SAFE_FILES:
            raise ValueError(f"{name} is not a file of the format ({list(SAFE_FILES)})")
        manifest["files"][name] = _sha256((path / name).read_bytes())
    _write(path / MANIFEST, json.dumps(manifest, indent=2) + "\n")


def _write(file: Path, data: str | bytes) -> Path:
    """``file`` replaced as a whole (a temporary file beside it, then renamed)."""
    tmp = file.with_name(file.name + ".tmp")
    tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    os.replace(tmp, file)
    return file


# --- policy.json and the weights -------------------------------------------------------------------------


def _allowed_classes(key: str) -> dict[str, tuple[str, str]]:
    """The names ``policy_kwargs[key]`` may take, as the allow-list writes them in full (``torch.nn.ReLU``,
    ``torch.optim.Adam``, ``RMSpropTFLike``), and the (module, attribute) of each."""
    return {
        name: where
        for name, where in ALLOWED_NAMES.items()
        if name.startswith(("torch.", "RMSpropTFLike")) and where[0].startswith(CLASS_KWARGS[key])
    }


def _class_name(key: str, value) -> str:
    """The allow-list's name of the class ``value`` of ``policy_kwargs[key]``."""
    for name, (module, attribute) in _allowed_classes(key).items():
        if getattr(importlib.import_module(module), attribute) is value:
            return name
    raise ValueError(f"policy_kwargs {key} {value!r} is not one of {sorted(_allowed_classes(key))}")


#: Bounds on what a policy file may build before its weights are checked (a net's widths and depth, critics).
MAX_WIDTH, MAX_DEPTH, MAX_CRITICS = 4096, 8, 8
_LSTM_BOUNDS = {"lstm_hidden_size": MAX_WIDTH, "n_lstm_layers": MAX_DEPTH}


def _check_net_arch(net_arch, file: Path) -> None:
    layers = list(net_arch.values()) if isinstance(net_arch, dict) else [net_arch]
    if not (
        layers
        and (not isinstance(net_arch, dict) or set(net_arch) <= {"pi", "vf", "qf"})
        and all(
            isinstance(widths, list) and len(widths) <= MAX_DEPTH and all(type(w) is int and 1 <= w <= MAX_WIDTH for w in widths)
            for widths in layers
        )
    ):
        raise AgentFileError(
            f"policy file {file}: net_arch must be a list of at most {MAX_DEPTH} widths in [1, "
            f"{MAX_WIDTH}], or an object of such lists under pi, vf, qf; got {net_arch!r}"[:2000]
        )


def _plain(value, where: str):
    """``value`` as plain JSON (tuples as lists), or a ValueError naming ``where``."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise ValueError(f"{where} is {value!r}: not a finite number")
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _plain(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise ValueError(f"{where} is {value!r}, not plain JSON (numbers, strings, booleans, lists, objects)")


def encode_policy_kwargs(kwargs: dict) -> dict:
    """``policy_kwargs`` as plain JSON: the classes by their allow-listed names; a ValueError names what cannot be."""
    refused = [k for k in REFUSED_KWARGS if k in kwargs]
    if refused:
        raise ValueError(
            f"policy_kwargs {refused} cannot be saved safely: a saved agent's policy uses SB3's "
            "default extractor (the observation flattened)"
        )
    return {
        key: _class_name(key, value) if key in CLASS_KWARGS else _plain(value, f"policy_kwargs {key}")
        for key, value in kwargs.items()
    }


def check_policy_kwargs(kwargs: dict, source: str) -> None:
    """That ``policy_kwargs`` (of a YAML, before a training) can be saved in the safe format."""
    try:
        encode_policy_kwargs(kwargs)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None


def _decode_policy_kwargs(kwargs, file: Path) -> dict:
    if not isinstance(kwargs, dict):
        raise AgentFileError(f"policy file {file}: policy_kwargs must be a JSON object, got {kwargs!r}")
    out = {}
    for key, value in kwargs.items():
        if key in REFUSED_KWARGS:
            raise AgentFileError(f"policy file {file}: policy_kwargs {key} is refused (a class of its own)")
        if key in CLASS_KWARGS:
            allowed = _allowed_classes(key)
            if not isinstance(value, str) or value not in allowed:
                raise AgentFileError(f"policy file {file}: policy_kwargs {key} must be one of {sorted(allowed)}, got {value!r}")
            module, attribute = allowed[value]
            value = getattr(importlib.import_module(module), attribute)
        elif key == "net_arch":
            _check_net_arch(value, file)
        elif key == "n_critics" and not (type(value) is int and 1 <= value <= MAX_CRITICS):
            raise AgentFileError(f"policy file {file}: n_critics must be an integer in [1, {MAX_CRITICS}], got {value!r}")
        elif key in _LSTM_BOUNDS and not (type(value) is int and 1 <= value <= _LSTM_BOUNDS[key]):
            raise AgentFileError(f"policy file {file}: {key} must be an integer in [1, {_LSTM_BOUNDS[key]}], got {value!r}")
        elif key == "optimizer_kwargs" and isinstance(value, dict):  # Adam's betas are a tuple
            value = {k: tuple(v) if isinstance(v, list) else v for k, v in value.items()}
        out[key] = value
    return out


def _space_json(space) -> dict:
    from gymnasium import spaces

    if type(space) is not spaces.Box or space.dtype.name not in SPACE_DTYPES:
        raise ValueError(f"{space!r} is not a Box of {SPACE_DTYPES}: the safe format saves Box spaces only")

    def bounds(values):
        return [v if math.isfinite(v) else ("inf" if v > 0 else "-inf") for v in values.reshape(-1).tolist()]

    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": space.dtype.name,
        "low": bounds(space.low),
        "high": bounds(space.high),
    }


def _space(spec, file: Path, key: str):
    from gymnasium import spaces

    def bad(allowed):
        return AgentFileError(f"policy file {file}: {key} must be {allowed}, got {spec!r}"[:2000])

    if not isinstance(spec, dict) or spec.get("type") != "Box" or spec.get("dtype") not in SPACE_DTYPES:
        raise bad(f"a Box ({{'type': 'Box', 'dtype': one of {list(SPACE_DTYPES)}, 'shape', 'low', 'high'}})")
    shape = spec.get("shape")
    if not (
        isinstance(shape, list)
        and 1 <= len(shape) <= 3
        and all(type(n) is int and n >= 1 for n in shape)
        and math.prod(shape) <= 1 << 16
    ):
        raise bad("a Box whose shape is a list of 1 to 3 integers >= 1, of at most 65536 entries")
    size = math.prod(shape)
    bounds = []
    for side in ("low", "high"):
        values = spec.get(side)
        if not (
            isinstance(values, list)
            and len(values) == size
            and all(type(v) in (int, float) or v in ("inf", "-inf") for v in values)
        ):
            raise bad(f"a Box whose {side} is a list of {size} numbers (or 'inf', '-inf')")
        bounds.append(np.array([float(v) for v in values], dtype=spec["dtype"]).reshape(shape))
    if not np.all(bounds[0] <= bounds[1]):
        raise bad("a Box whose low is at most its high")
    return spaces.Box(low=bounds[0], high=bounds[1], shape=tuple(shape), dtype=spec["dtype"])


POLICY_KEYS = ("format", "algo", "policy", "policy_kwargs", "observation_space", "action_space", "versions")


def policy_json(algo: str, model) -> dict:
    """``policy.json`` of an SB3 model of ``algo``: the keyword arguments its policy was built with (SB3's
    ``policy_kwargs``, with the on-policy algorithms' ``use_sde``, which they pass on their own)."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    policy_class = algo_class(algo).policy_aliases[POLICY_CLASS[algo]]
    if type(model.policy) is not policy_class:
        raise ValueError(
            f"the model's policy is a {type(model.policy).__name__}; the safe format saves {algo}'s "
            f"{POLICY_CLASS[algo]} ({policy_class.__name__}) only"
        )
    kwargs = dict(model.policy_kwargs or {})
    if isinstance(model, OnPolicyAlgorithm):
        kwargs["use_sde"] = bool(model.use_sde)
    return {
        "format": FORMAT,
        "algo": algo,
        "policy": POLICY_CLASS[algo],
        "policy_kwargs": encode_policy_kwargs(kwargs),
        "observation_space": _space_json(model.policy.observation_space),
        "action_space": _space_json(model.policy.action_space),
        "versions": {"stable_baselines3": sb3.__version__, "torch": torch.__version__},
    }


def parse_policy(data: bytes, file: Path, algo: str) -> dict:
    """``policy.json``, checked against the allow-lists and the metadata's ``algo``."""
    spec = _json(data, file, "policy file")
    if not isinstance(spec, dict) or set(spec) - set(POLICY_KEYS) or spec.get("format") != FORMAT:
        raise AgentFileError(f"policy file {file} must be a JSON object of format {FORMAT!r} with keys {list(POLICY_KEYS)}")
    if spec.get("algo") != algo:
        raise AgentFileError(f"policy file {file} holds a {spec.get('algo')!r} policy, but its {METADATA} says algo {algo!r}")
    if spec.get("policy") != POLICY_CLASS[algo]:
        raise AgentFileError(
            f"policy file {file}: policy must be one of {[POLICY_CLASS[algo]]} (for algo {algo!r}), got {spec.get('policy')!r}"
        )
    return {
        "algo": algo,
        "policy": spec["policy"],
        "policy_kwargs": _decode_policy_kwargs(spec.get("policy_kwargs"), file),
        "observation_space": _space(spec.get("observation_space"), file, "observation_space"),
        "action_space": _space(spec.get("action_space"), file, "action_space"),
    }


def _no_learning(_progress: float) -> float:
    """The learning-rate schedule a rebuilt policy's optimiser is built with: it never steps."""
    return 0.0


def build_policy(spec: dict, state: dict, files: tuple[Path, Path]):
    """The SB3 policy of ``spec`` (:func:`parse_policy`) with the weights ``state``, in evaluation mode.
    ``files`` are the policy and weights files, named by the errors."""
    policy_file, weights_file = files
    policy_class = algo_class(spec["algo"]).policy_aliases[spec["policy"]]
    try:
        policy = policy_class(spec["observation_space"], spec["action_space"], _no_learning, **spec["policy_kwargs"])
    except (TypeError, ValueError, AssertionError, KeyError, RuntimeError) as exc:
        raise AgentFileError(
            f"policy file {policy_file}: {policy_class.__name__} refuses its policy_kwargs ({type(exc).__name__}: {exc})"
        ) from None
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise AgentFileError(f"weights file {weights_file} does not fit the policy of {policy_file}: {exc}"[:3000]) from None
    policy.set_training_mode(False)
    return policy


def _tensors(data: bytes, file: Path, what: str = "weights file") -> dict:
    """The tensors of a safetensors file (floating point only)."""
    load_tensors = require("safetensors.torch", "rl", "Reading a saved agent").load

    if not data:
        raise AgentFileError(f"corrupt {what} {file}: empty (0 bytes)")
    try:
        tensors = load_tensors(data)
    except Exception as exc:  # safetensors raises its own SafetensorError (an Exception) for any bad header
        raise AgentFileError(f"corrupt {what} {file}: not a safetensors file ({type(exc).__name__}: {exc})") from None
    bad = sorted(name for name, t in tensors.items() if not t.is_floating_point())
    if bad:
        raise AgentFileError(f"{what} {file}: tensors {bad[:5]} are not floating point")
    return tensors


def _header_metadata(data: bytes) -> dict:
    """The ``__metadata__`` of a safetensors file that :func:`_tensors` has read (its header is JSON)."""
    length = int.from_bytes(data[:8], "little")
    return json.loads(data[8 : 8 + length].decode("utf-8")).get("__metadata__") or {}


# --- the optimisers' state -------------------------------------------------------------------------------


def _optimizer_bytes(optimizers: dict) -> bytes:
    """SB3's optimiser state dicts (``{"policy.optimizer": {...}}``) as a safetensors file: each state tensor
    as ``{name}/{index}/{key}``, the rest (param groups, non-tensor state) as JSON in its header."""
    import torch

    save_tensors = require("safetensors.torch", "rl", "Saving an agent").save
    tensors, layout = {}, {}
    for name, state_dict in optimizers.items():
        state = {}
        for index, entries in state_dict["state"].items():
            state[str(index)] = {}
            for key, value in entries.items():
                if torch.is_tensor(value):
                    tensors[f"{name}/{index}/{key}"] = value.detach().cpu().contiguous()
                    state[str(index)][key] = {"tensor": f"{name}/{index}/{key}"}
                else:
                    state[str(index)][key] = _plain(value, f"{name} state {index} {key}")
        layout[name] = {"state": state, "param_groups": _plain(state_dict["param_groups"], f"{name} param_groups")}
    # one entry: safetensors writes its header's metadata in no fixed order, and the file's bytes must be the same
    return save_tensors(tensors, metadata={"optimizers": json.dumps({"format": FORMAT, "optimizers": layout})})


def _parse_optimizers(data: bytes, file: Path) -> dict:
    tensors = _tensors(data, file, "optimiser file")
    try:
        layout = json.loads(_header_metadata(data)["optimizers"], parse_constant=_no_constant)
        if layout["format"] != FORMAT:
            raise ValueError(f"format {layout['format']!r}, not {FORMAT!r}")
        optimizers = {}
        for name, entry in layout["optimizers"].items():
            state = {
                int(index): {
                    key: tensors[value["tensor"]] if isinstance(value, dict) else value for key, value in entries.items()
                }
                for index, entries in entry["state"].items()
            }
            groups = [
                {k: tuple(v) if isinstance(v, list) and k != "params" else v for k, v in group.items()}
                for group in entry["param_groups"]
            ]
            optimizers[name] = {"state": state, "param_groups": groups}
    except (KeyError, TypeError, ValueError, AttributeError, RecursionError) as exc:
        raise AgentFileError(f"corrupt optimiser file {file}: its layout does not fit ({type(exc).__name__}: {exc})") from None
    return optimizers


# --- normalizer.json -------------------------------------------------------------------------------------

NORMALIZER_KEYS = (
    "format",
    "obs_rms",
    "ret_rms",
    "clip_obs",
    "clip_reward",
    "epsilon",
    "gamma",
    "norm_obs",
    "norm_reward",
    "training",
)


def normalizer_json(normalizer) -> dict:
    """The statistics and settings of an SB3 ``VecNormalize`` of a Box observation, frozen (training false)."""
    if not hasattr(normalizer.obs_rms, "mean"):
        raise ValueError("the safe format saves the normalisation of a Box observation only (not a Dict's)")

    def rms(stats):
        mean, var = np.asarray(stats.mean, np.float64), np.asarray(stats.var, np.float64)
        return {
            "shape": list(mean.shape),
            "mean": _plain(mean.reshape(-1).tolist(), "mean"),
            "var": _plain(var.reshape(-1).tolist(), "var"),
            "count": _plain(float(stats.count), "count"),
        }

    return {
        "format": FORMAT,
        "obs_rms": rms(normalizer.obs_rms),
        "ret_rms": rms(normalizer.ret_rms),
        **{key: _plain(float(getattr(normalizer, key)), key) for key in ("clip_obs", "clip_reward", "epsilon", "gamma")},
        "norm_obs": bool(normalizer.norm_obs),
        "norm_reward": bool(normalizer.norm_reward),
        "training": False,
    }


def _running_stats(entry, file: Path, key: str):
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    def bad(allowed):
        return AgentFileError(f"normalisation file {file}: {key} must be {allowed}")

    if not isinstance(entry, dict) or set(entry) != {"shape", "mean", "var", "count"}:
        raise bad("an object of shape, mean, var and count")
    shape = entry["shape"]
    if not (
        isinstance(shape, list)
        and len(shape) <= 3
        and all(type(n) is int and n >= 1 for n in shape)
        and math.prod(shape) <= 1 << 16
    ):
        raise bad("an object whose shape is a list of at most 3 integers >= 1, of at most 65536 entries")
    stats = RunningMeanStd(shape=tuple(shape))
    for name in ("mean", "var"):
        values = entry[name]
        if not (isinstance(values, list) and len(values) == math.prod(shape) and all(type(v) in (int, float) for v in values)):
            raise bad(f"an object whose {name} is a list of {math.prod(shape)} numbers")
        setattr(stats, name, np.array(values, dtype=np.float64).reshape(shape))
    if np.any(stats.var < 0) or type(entry["count"]) not in (int, float) or not entry["count"] > 0:
        raise bad("an object whose variances are >= 0 and count > 0")
    stats.count = float(entry["count"])
    return stats


def parse_normalizer(data: bytes, file: Path, observation_space, action_space):
    """A frozen SB3 ``VecNormalize`` (``training`` false, no env: it only normalises) from ``normalizer.json``:
    built as unpickling builds one (``__setstate__``), from checked values only."""
    from stable_baselines3.common.vec_env import VecNormalize

    stats = _json(data, file, "normalisation file")
    if not isinstance(stats, dict) or set(stats) != set(NORMALIZER_KEYS) or stats["format"] != FORMAT:
        raise AgentFileError(
            f"normalisation file {file} must be a JSON object of format {FORMAT!r} with keys {list(NORMALIZER_KEYS)}"
        )
    for key in ("clip_obs", "clip_reward", "epsilon", "gamma"):
        value = stats[key]
        if type(value) not in (int, float) or not (0 < value if key != "gamma" else 0 <= value <= 1):
            raise AgentFileError(f"normalisation file {file}: {key} must be a number > 0 (gamma: in [0, 1]), got {value!r}")
    for key in ("norm_obs", "norm_reward", "training"):
        if not isinstance(stats[key], bool):
            raise AgentFileError(f"normalisation file {file}: {key} must be true or false, got {stats[key]!r}")
    obs_rms = _running_stats(stats["obs_rms"], file, "obs_rms")
    ret_rms = _running_stats(stats["ret_rms"], file, "ret_rms")
    if stats["norm_obs"] and obs_rms.mean.shape != observation_space.shape:
        raise AgentFileError(
            f"normalisation file {file} normalises observations of shape {obs_rms.mean.shape}, but the "
            f"policy takes {observation_space.shape}"
        )
    normalizer = VecNormalize.__new__(VecNormalize)
    normalizer.__setstate__(
        {
            "num_envs": 1,
            "observation_space": observation_space,
            "action_space": action_space,
            "render_mode": None,
            "reset_infos": [{}],
            "_seeds": [None],
            "_options": [{}],
            "metadata": {"render_modes": []},
            "norm_obs": stats["norm_obs"],
            "norm_reward": stats["norm_reward"],
            "norm_obs_keys": None,
            "obs_rms": obs_rms,
            "ret_rms": ret_rms,
            "clip_obs": float(stats["clip_obs"]),
            "clip_reward": float(stats["clip_reward"]),
            "gamma": float(stats["gamma"]),
            "epsilon": float(stats["epsilon"]),
            "training": False,
            "old_obs": np.array([]),
            "old_reward": np.array([]),
        }
    )
    return normalizer


# --- save and load ---------------------------------------------------------------------------------------


def save(path, model, normalizer=None, *, algo: str, converted_from: dict | None = None) -> Path:
    """Write the safe files of ``model`` (an SB3 PPO, SAC or TD3, or sb3-contrib's RecurrentPPO, of ``algo``)
    and its ``normalizer`` (a ``VecNormalize``, or None) into ``path``, which holds its ``metadata.json``; the
    manifest last. Returns it."""
    save_tensors = require("safetensors.torch", "rl", "Saving an agent").save

    path = Path(path)
    spec = policy_json(algo, model)
    state = {name: tensor.detach().cpu().contiguous() for name, tensor in model.policy.state_dict().items()}
    optimizers = {name: value for name, value in model.get_parameters().items() if name != "policy"}
    _write(path / POLICY, json.dumps(spec, indent=2) + "\n")
    _write(path / WEIGHTS, save_tensors(state, metadata={"format": FORMAT}))
    _write(path / OPTIMIZER, _optimizer_bytes(optimizers))
    if normalizer is not None:
        _write(path / NORMALIZER, json.dumps(normalizer_json(normalizer), indent=2) + "\n")
    elif (path / NORMALIZER).exists():
        (path / NORMALIZER).unlink()
    return write_manifest(path, converted_from)


def _parts(path: Path):
    """The verified bytes, metadata and policy spec of the saved agent at ``path``."""
    files = read_verified(path)
    meta = parse_metadata(files[METADATA], path / METADATA)
    spec = parse_policy(files[POLICY], path / POLICY, meta["algo"])
    return files, meta, spec


def load(path) -> LoadedAgent:
    """The metadata, policy and frozen normalisation of the saved agent at ``path``, from its safe files,
    every one checked (manifest, then content) before it is used; a clear error names the file."""
    path = Path(path)
    files, meta, spec = _parts(path)
    state = _tensors(files[WEIGHTS], path / WEIGHTS)
    policy = build_policy(spec, state, (path / POLICY, path / WEIGHTS))
    normalizer = None
    if NORMALIZER in files:
        normalizer = parse_normalizer(files[NORMALIZER], path / NORMALIZER, spec["observation_space"], spec["action_space"])
    return LoadedAgent(meta, SavedPolicy(meta["algo"], policy), normalizer)


def read_training_state(path) -> TrainingState:
    """What a warm start continues from, from the safe files (checked as by :func:`load`)."""
    path = Path(path)
    files, meta, spec = _parts(path)
    state = _tensors(files[WEIGHTS], path / WEIGHTS)
    optimizers = _parse_optimizers(files[OPTIMIZER], path / OPTIMIZER) if OPTIMIZER in files else None
    normalizer = None
    if NORMALIZER in files:
        normalizer = parse_normalizer(files[NORMALIZER], path / NORMALIZER, spec["observation_space"], spec["action_space"])
    return TrainingState(meta, state, optimizers, normalizer)


def check_agent(path, trust_pickle: bool = False) -> None:
    """A saved agent as the benchmark checks it before any episode: its manifest and every file's sha256 (or,
    with ``trust_pickle`` and SB3's files only, the zip's structure); an error names the file."""
    path = Path(path)
    if has_pickled_files(path) and trust_pickle:
        check_model_file(path / MODEL_ZIP, load_metadata(path)["algo"])
        return
    read_verified(path)


# --- SB3's pickled files (trusted only) ------------------------------------------------------------------


def check_model_file(model_file: Path, algo: str) -> None:
    """A whole SB3 zip of ``algo``, before anything is unpickled: not empty, a zip, SB3's members present,
    every member's CRC right (SB3 stores uncompressed, so half a file can still open), and its ``data``
    that of ``algo``."""
    if not model_file.is_file():
        raise FileNotFoundError(f"no model file {model_file}")
    if model_file.stat().st_size == 0:
        raise AgentFileError(f"corrupt model file {model_file}: empty (0 bytes); an SB3 model is a zip written by model.save")
    if not zipfile.is_zipfile(model_file):
        raise AgentFileError(
            f"corrupt model file {model_file}: not a zip archive (SB3 saves zips), {model_file.stat().st_size} bytes"
        )
    try:
        with zipfile.ZipFile(model_file) as archive:
            missing = [m for m in ZIP_MEMBERS if m not in archive.namelist()]
            if missing:
                raise AgentFileError(
                    f"corrupt model file {model_file}: lacks {missing} (members: {archive.namelist()}); "
                    "SB3 zips hold data and policy.pth"
                )
            broken = archive.testzip()
            if broken is not None:
                raise AgentFileError(
                    f"corrupt model file {model_file}: member {broken!r} fails its CRC check (truncated or damaged)"
                )
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, EOFError, OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AgentFileError(f"corrupt model file {model_file}: {type(exc).__name__}: {exc}") from None
    saved = next(
        (
            a
            for a, (key, module) in _ALGO_SIGNATURES.items()
            if key in data and (data.get("policy_class") or {}).get("__module__") == module
        ),
        None,
    )
    if saved != algo:
        raise AgentFileError(
            f"model file {model_file} holds a {saved or 'unknown'} model, but its metadata.json says "
            f"algo {algo!r}; allowed: the algorithm the zip was saved by"
        )


def _read_pickled_normalizer(norm_file: Path):
    """The VecNormalize of ``norm_file`` (unpickled: trusted files only), checked to be one."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(norm_file, "rb") as f:
            normalizer = pickle.load(f)
    except Exception as exc:  # an unpickler raises whatever the pickled code raises
        raise AgentFileError(f"corrupt normalisation file {norm_file}: {type(exc).__name__}: {exc}") from None
    if not isinstance(normalizer, VecNormalize):
        raise AgentFileError(
            f"normalisation file {norm_file} holds a {type(normalizer).__name__}, not the "
            "stable_baselines3 VecNormalize that VecNormalize.save writes"
        )
    return normalizer


def read_pickled(path) -> LoadedAgent:
    """The saved agent of SB3's files at ``path``: ``model.zip`` and ``vecnormalize.pkl`` UNPICKLED, which runs
    any code they hold. Only for files you trust; the zip's structure is checked first."""
    path = Path(path)
    meta = load_metadata(path)
    model_file = path / MODEL_ZIP
    check_model_file(model_file, meta["algo"])
    norm_file = path / PICKLED_NORMALIZER
    normalizer = _read_pickled_normalizer(norm_file) if norm_file.exists() else None
    try:
        model = algo_class(meta["algo"]).load(model_file, device="cpu")
    except Exception as exc:  # SB3's loader asserts, and unpickling raises whatever the pickled code raises
        raise AgentFileError(f"corrupt model file {model_file}: {type(exc).__name__}: {exc}") from None
    if normalizer is not None:
        shape = getattr(getattr(normalizer, "obs_rms", None), "mean", np.zeros(0)).shape
        if normalizer.norm_obs and shape != model.observation_space.shape:
            raise AgentFileError(
                f"normalisation file {norm_file} normalises observations of shape {shape}, but the "
                f"model takes {model.observation_space.shape}"
            )
        normalizer.training = False
    return LoadedAgent(meta, model, normalizer)


# --- convert and verify ----------------------------------------------------------------------------------


def convert(path, inputs: int = 256) -> Path:
    """Write the safe files of the agent saved in SB3's files at ``path`` (which are unpickled: trusted agents
    only) beside them, and check them: the same weights (bit for bit), spaces, policy arguments, statistics,
    and the same actions on ``inputs`` observations. A mismatch removes what was written and raises."""
    path = Path(path)
    old = read_pickled(path)
    digests = {name: _sha256((path / name).read_bytes()) for name in PICKLED if (path / name).exists()}
    save(path, old.model, old.normalizer, algo=old.metadata["algo"], converted_from=digests)
    try:
        check_same(old, load(path), inputs)
    except Exception:
        for name in (MANIFEST, POLICY, WEIGHTS, NORMALIZER, OPTIMIZER):
            (path / name).unlink(missing_ok=True)
        raise
    return path


def check_same(old: LoadedAgent, new: LoadedAgent, inputs: int = 256) -> None:
    """That the safe load ``new`` is the pickled load ``old``: weights, spaces and constructor arguments of the
    policy, the normalisation's statistics, and actions on ``inputs`` observations (drawn around and far from
    the normalisation's statistics), all bit for bit. An AssertionError says what differs."""
    import torch

    a, b = old.model.policy, new.model.policy
    sa, sb = a.state_dict(), b.state_dict()
    assert list(sa) == list(sb), f"state dict names differ: {list(sa)} != {list(sb)}"
    for name in sa:
        assert sa[name].dtype == sb[name].dtype and torch.equal(sa[name], sb[name]), f"weights {name} differ"
    for space in ("observation_space", "action_space"):
        x, y = getattr(a, space), getattr(b, space)
        assert (x.shape, x.dtype) == (y.shape, y.dtype) and np.array_equal(x.low, y.low) and np.array_equal(x.high, y.high), (
            f"{space} differs: {x} != {y}"
        )
    pa, pb = a._get_constructor_parameters(), b._get_constructor_parameters()
    for params in (pa, pb):
        for key in ("lr_schedule", "observation_space", "action_space"):
            params.pop(key, None)
    assert pa == pb, f"policy arguments differ: {pa} != {pb}"
    assert (old.normalizer is None) == (new.normalizer is None), "one has a normaliser, the other not"
    rng = np.random.default_rng(0)
    shape = a.observation_space.shape
    if old.normalizer is not None:
        for key in ("clip_obs", "clip_reward", "epsilon", "gamma", "norm_obs", "norm_reward"):
            assert getattr(old.normalizer, key) == getattr(new.normalizer, key), f"normaliser {key} differs"
        for stats in ("obs_rms", "ret_rms"):
            x, y = getattr(old.normalizer, stats), getattr(new.normalizer, stats)
            assert x.count == y.count and np.array_equal(x.mean, y.mean) and np.array_equal(x.var, y.var), f"{stats} differ"
        mean, std = old.normalizer.obs_rms.mean, np.sqrt(old.normalizer.obs_rms.var)
        raw = [mean + std * rng.normal(size=shape) * scale for scale in (1.0, 3.0, 30.0) for _ in range(inputs // 3)]
    else:
        raw = [rng.normal(scale=scale, size=shape) for scale in (1.0, 3.0, 30.0) for _ in range(inputs // 3)]
    for x in raw:
        x = x.astype(np.float32)
        xa = x if old.normalizer is None else old.normalizer.normalize_obs(x)
        xb = x if new.normalizer is None else new.normalizer.normalize_obs(x)
        assert xa.tobytes() == xb.tobytes(), "normalised observations differ"
        ya, yb = old.model.predict(xa, deterministic=True)[0], new.model.predict(xb, deterministic=True)[0]
        assert ya.dtype == yb.dtype and ya.tobytes() == yb.tobytes(), f"actions differ: {ya} != {yb}"


def agent_dirs(roots) -> list[Path]:
    """Every saved agent directory (one with a metadata.json) below each of ``roots``, sorted."""
    return sorted({meta.parent for root in roots for meta in Path(root).glob(f"**/{METADATA}")})


def verify(path) -> LoadedAgent:
    """The saved agent at ``path`` loaded from its safe files (every check of :func:`load`)."""
    return load(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sarf_gym.rl.agent_files",
        description="Convert saved agents from SB3's pickled files to the safe format, or check agents in the safe format.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    conv = sub.add_parser(
        "convert",
        help="write the safe files beside SB3's model.zip and vecnormalize.pkl (which are "
        "unpickled: only agents you trust), checked to act as SB3's",
    )
    conv.add_argument("dirs", nargs="+", metavar="DIR", help="agent directories, or directories below which to find them")
    check = sub.add_parser("verify", help="load every agent below DIR from its safe files (manifest, checksums, content)")
    check.add_argument("dirs", nargs="+", metavar="DIR")
    args = parser.parse_args(argv)
    missing = [d for d in args.dirs if not Path(d).is_dir()]
    if missing:
        parser.error(f"not a directory: {missing[0]}")
    dirs = agent_dirs(args.dirs)
    if not dirs:
        parser.error(f"no saved agent (a directory with a {METADATA}) below {' '.join(args.dirs)}")
    failed = 0
    for path in dirs:
        try:
            if args.command == "convert" and not (path / MODEL_ZIP).exists():
                print(f"{path}: no {MODEL_ZIP}, nothing to convert")
                continue
            convert(path) if args.command == "convert" else verify(path)
            print(f"{path}: {'converted' if args.command == 'convert' else 'ok'}")
        except (AgentFileError, AssertionError, OSError, ValueError) as exc:
            failed += 1
            print(f"{path}: FAILED: {exc}", file=sys.stderr)
    print(f"{len(dirs) - failed} of {len(dirs)} agents {'converted or already safe' if args.command == 'convert' else 'ok'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
