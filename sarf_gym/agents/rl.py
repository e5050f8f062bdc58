"""Trained stable-baselines3 policies as agents of the evaluation's interface.

A saved agent is a directory written by ``agents/train.py``::

    model.zip          the SB3 model
    vecnormalize.pkl   observation-normalisation statistics (if the run normalised), frozen here
    metadata.json      algo, seed, timesteps, wall time, machine, commit, hyperparameters, action repeat,
                       residual base, observation (the features the policy was trained on)

:class:`SB3Agent` runs such a policy on the ordinary 1 kHz evaluation env: it acts every
``action_repeat`` control periods and holds its action in between (as ``ActionRepeat`` did in training);
with a residual base it adds ``scale * action`` to the base controller's action at every period. A policy
trained with ``tracking_features`` computes them itself (:func:`sarf_gym.features.tracking_features`)
from the standard 15-entry observation and, with ``observe_previous_action``, its own previous action
(clipped, as the env clips it): the evaluation env is the same for every agent.

SB3 zips and ``vecnormalize.pkl`` hold pickles: loading one runs code from it. Load only files you trust
(those committed here were written by ``agents/train.py``).
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path

import numpy as np

from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.features import OBSERVATION_OPTIONS, tracking_features

__all__ = ["SB3Agent", "ALGOS", "find_saved_agents", "load_metadata"]

ALGOS = ("ppo", "sac", "td3")
METADATA_KEYS = ("algo", "label", "seed", "scenario", "timesteps", "action_repeat")


def _algo_class(algo: str):
    import stable_baselines3 as sb3

    try:
        return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    except KeyError:
        raise ValueError(f"unknown algo {algo!r}; known: {list(ALGOS)}") from None


def load_metadata(path) -> dict:
    """``metadata.json`` of a saved agent directory, checked."""
    path = Path(path)
    meta_file = path / "metadata.json"
    if not meta_file.is_file():
        raise FileNotFoundError(f"no saved agent at {path}: {meta_file.name} is missing")
    try:
        meta = json.loads(meta_file.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"corrupt agent metadata {meta_file}: {exc}") from None
    missing = [k for k in METADATA_KEYS if k not in meta]
    if missing:
        raise ValueError(f"agent metadata {meta_file} lacks {missing}")
    return meta


class SB3Agent(Agent):
    """An SB3 policy (deterministic actions) as an evaluation agent.

    Build it from a saved directory with :meth:`load`, or from a model in memory (the training
    callback does, with the live normalisation statistics).
    """

    def __init__(self, env, model, *, normalizer=None, action_repeat: int = 1, residual: dict | None = None,
                 label: str = "rl", metadata: dict | None = None, observation: dict | None = None):
        super().__init__(env)
        self.model = model
        self.normalizer = normalizer
        self.action_repeat = int(action_repeat)
        self.name = label
        self.metadata = metadata or {}
        self.observation = _observation_spec(observation, residual)
        self.base = None
        if residual:
            from sarf_gym import agents

            self.base = agents.make(residual["base"], env)
            self.scale = float(residual["scale"])
            self.needs_info = self.base.needs_info
        self._held = None
        self._previous = np.zeros(3, dtype=np.float32)
        self._k = 0

    @classmethod
    def load(cls, env, path) -> "SB3Agent":
        """The agent saved in directory ``path`` (see the module docstring). Only load trusted files."""
        path = Path(path)
        meta = load_metadata(path)
        model_file = path / "model.zip"
        if not model_file.is_file():
            raise FileNotFoundError(f"no model file {model_file}")
        if not zipfile.is_zipfile(model_file):
            raise ValueError(f"corrupt model file {model_file}: not a zip archive (SB3 saves zips)")
        try:
            model = _algo_class(meta["algo"]).load(model_file, device="cpu")
        except (zipfile.BadZipFile, KeyError, EOFError, pickle.UnpicklingError, RuntimeError, ValueError) as exc:
            raise ValueError(f"corrupt model file {model_file}: {type(exc).__name__}: {exc}") from None
        normalizer = None
        norm_file = path / "vecnormalize.pkl"
        if norm_file.exists():
            try:
                with open(norm_file, "rb") as f:
                    normalizer = pickle.load(f)
            except (pickle.UnpicklingError, EOFError, AttributeError, ValueError) as exc:
                raise ValueError(f"corrupt normalisation file {norm_file}: {exc}") from None
            normalizer.training = False
        return cls(env, model, normalizer=normalizer, action_repeat=meta["action_repeat"],
                   residual=meta.get("residual"), label=meta["label"], metadata=meta,
                   observation=meta.get("observation"))

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self._held = None
        self._previous = np.zeros(3, dtype=np.float32)
        self._k = 0
        if self.base is not None:
            self.base.reset(seed)

    def policy_input(self, obs) -> np.ndarray:
        """What the policy was trained to see, from the standard observation: the observation itself, or
        its tracking features (with this agent's previous action, if it was trained to observe it)."""
        spec = self.observation
        if not spec["tracking_features"]:
            return obs
        return tracking_features(obs, self._previous if spec["observe_previous_action"] else None,
                                 spec["feature_scales"])

    def act(self, obs, info) -> np.ndarray:
        split_observation(obs)  # shape and finiteness
        if self._k % self.action_repeat == 0:
            x = self.policy_input(obs)
            x = x if self.normalizer is None else self.normalizer.normalize_obs(x)
            action, _ = self.model.predict(x, deterministic=True)
            self._held = np.asarray(action, dtype=np.float32).reshape(3)
            self._previous = np.clip(self._held, -1.0, 1.0)
        self._k += 1
        if self.base is None:
            return self._held.copy()
        combined = self.base.act(obs, info) + self.scale * self._held
        return np.clip(combined, -1.0, 1.0).astype(np.float32)


def _observation_spec(observation: dict | None, residual) -> dict:
    """The observation options of a trained policy (the defaults: the standard observation), checked."""
    spec = {"tracking_features": False, "feature_scales": (0.02, 0.2), "observe_previous_action": False}
    unknown = sorted(set(observation or {}) - set(OBSERVATION_OPTIONS))
    if unknown:
        raise ValueError(f"unknown observation option(s) {unknown} of a trained agent; known: {list(OBSERVATION_OPTIONS)}")
    spec.update(observation or {})
    spec["feature_scales"] = tuple(float(v) for v in spec["feature_scales"])
    if residual and spec["observe_previous_action"]:
        raise ValueError("a residual agent cannot observe its previous action: the env sees the base's plus the "
                         "residual's, which the residual cannot reproduce at evaluation")
    return spec


def find_saved_agents(root) -> dict[str, list[Path]]:
    """Saved agent directories below ``root`` (any depth), grouped by label, sorted by seed."""
    groups: dict[str, list[tuple[int, Path]]] = {}
    for meta_file in sorted(Path(root).glob("**/metadata.json")):
        meta = load_metadata(meta_file.parent)
        groups.setdefault(meta["label"], []).append((int(meta["seed"]), meta_file.parent))
    return {label: [p for _, p in sorted(items)] for label, items in sorted(groups.items())}
