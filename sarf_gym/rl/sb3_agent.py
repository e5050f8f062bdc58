"""Trained stable-baselines3 policies as agents of the evaluation's interface.

A saved agent is a directory written by ``sarf-train`` (``agents/train.py``), in the format of
:mod:`sarf_gym.rl.agent_files`: ``manifest.json`` (the sha256 of every file the loader reads),
``metadata.json`` (algo, seed, timesteps, wall time, machine, commit, hyperparameters, action repeat,
residual base, observation: the features the policy was trained on), ``policy.json`` and
``policy.safetensors`` (the policy, rebuilt from JSON and its weights), ``normalizer.json`` (the frozen
observation normalisation, if the run normalised). :meth:`SB3Agent.load` reads these and nothing that can
run code; SB3's pickled ``model.zip`` and ``vecnormalize.pkl`` only with ``trust_pickle=True``.

:class:`SB3Agent` runs such a policy on the ordinary 1 kHz evaluation env: it acts every
``action_repeat`` control periods and holds its action in between (as ``ActionRepeat`` did in training);
with a residual base it adds ``scale * action`` to the base controller's action at every period. A policy
trained with ``tracking_features`` computes them itself (:func:`sarf_gym.tasks.features.tracking_features`)
from the standard 15-entry observation and, with ``observe_previous_action``, its own previous action
(clipped, as the env clips it): the evaluation env is the same for every agent. A policy trained with
``action_map: inverse-dynamics`` commands accelerations: the agent maps its action to torque with the
nominal model's inverse dynamics at the decision (:mod:`sarf_gym.rl.action_maps`, as the training env did)
and holds that torque; its previous action is then that torque, what the env was given. A recurrent policy
(sb3-contrib's RecurrentPPO, algo ``ppo_lstm``) carries its LSTM state from decision to decision within an
episode, from zeros at each reset, as its training rollouts did.
"""

from __future__ import annotations

import copy
import os
import warnings
from pathlib import Path

import numpy as np

from sarf_gym._utils.validation import integer, three_positive
from sarf_gym.agents.base import Agent, split_observation
from sarf_gym.rl import agent_files
from sarf_gym.rl.action_maps import InverseDynamicsMap, check_action_map
from sarf_gym.rl.agent_files import ALGOS, check_model_file, load_metadata  # here before the format had its module
from sarf_gym.rl.wrappers import hold_residuals
from sarf_gym.tasks.features import (
    FEATURE_ONLY_OPTIONS,
    OBSERVATION_DEFAULTS,
    OBSERVATION_OPTIONS,
    disturbance_estimate,
    error_integral_step,
    integral_decay,
    tracking_features,
    velocity_memory_step,
)
from sarf_gym.tasks.scenarios import ScaraRRPConfig

__all__ = [
    "SB3Agent",
    "ALGOS",
    "deterministic_action",
    "mean_action_forward",
    "mean_action_layers",
    "find_saved_agents",
    "load_metadata",
    "use_one_torch_thread",
    "check_model_file",
    "torque_gain",
    "is_recurrent",
]


def use_one_torch_thread() -> None:
    """One torch thread, as in training: a policy this small gains nothing from more, and on a machine whose
    cores the benchmark's workers share, torch's threads wait on each other (TD3's [256, 256] took 450 us a
    step, not 10)."""
    import torch

    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def _load_arguments(path, env):
    """``(path, env)`` of ``load(path, env=...)``; the older ``load(env, path)`` order with a warning."""
    if hasattr(path, "unwrapped") and isinstance(env, (str, os.PathLike)):
        warnings.warn(
            "SB3Agent.load(env, path) is deprecated: use SB3Agent.load(path, env=env), SB3's order",
            DeprecationWarning,
            stacklevel=3,
        )
        path, env = env, path
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"SB3Agent.load(path, env=...): path must be a directory (str or Path), got {path!r}")
    if env is None:
        raise ValueError("SB3Agent.load(path, env=...) needs env: the ScaraRRP-v0 env the agent will drive")
    return Path(path), env


class SB3Agent(Agent):
    """An SB3 policy (deterministic actions) as an evaluation agent.

    Build it from a saved directory with :meth:`load`, or from a model in memory (the training
    callback does, with the live normalisation statistics).
    """

    def __init__(
        self,
        env,
        model,
        *,
        normalizer=None,
        action_repeat: int = 1,
        residual: dict | None = None,
        label: str = "rl",
        metadata: dict | None = None,
        observation: dict | None = None,
        action_map: str | None = None,
    ):
        super().__init__(env)
        self.model = model
        self.normalizer = normalizer
        self.action_repeat = integer("action_repeat", action_repeat)
        self.name = label
        self.metadata = metadata or {}
        self.observation = _observation_spec(observation, residual)
        self.base = None
        self.action_map = None
        if check_action_map(action_map) is not None:
            if residual:
                raise ValueError(f"action_map {action_map!r} maps a policy's whole action; a residual adds to a base's")
            self.action_map = InverseDynamicsMap(env.unwrapped.nominal_plant, env.unwrapped.config.torque_limit)
        # an action map gives torques (normalised by this env's limits); a plain action is a share of the
        # limits the policy was trained with, so it is rescaled where this env's differ
        self._torque_gain = None if self.action_map is not None else torque_gain(self.metadata, env)
        if self.observation["observe_disturbance_estimate"] and self.action_map is not None:
            raise ValueError(
                f"observe_disturbance_estimate reads the torque from the previous action, which action_map "
                f"{action_map!r} does not command: a trained agent has one or the other"
            )
        # the disturbance estimate's units and period: the torque limit and decision period it was trained with
        self._trained_limit = trained_torque_limit(self.metadata, env)
        self._nominal_plant = env.unwrapped.nominal_plant
        if residual:
            from sarf_gym import agents

            self.base = agents.make(residual["base"], env)
            self.base.records_telemetry = False  # nothing reads a base's telemetry (10 us a step of the paper's)
            self.scale = float(residual["scale"])
            self.needs_info = self.base.needs_info
        # the residual ramps from its previous value over the hold, as BatchedResidualAction(ramp=True) did
        self.ramp = bool(residual.get("ramp", False)) if residual else False
        self._ramp_from = np.zeros(3, dtype=np.float32)
        self._residuals = None  # the current hold's, one row per step (hold_residuals)
        self._held = None
        self._previous = np.zeros(3, dtype=np.float32)
        # the integral advances once per decision, as on the batched env it was trained on (one step per hold)
        self._decay = integral_decay(self.action_repeat * self.dt, self.observation["error_integral_time"])
        self._integral = np.zeros(3)
        self._observed_velocity = None  # q' at the previous decision (observe_velocity_change)
        self._k = 0
        # the normalizer's statistics as they are now, read again at each reset (act before reset: the same bits)
        self._normalize = None if normalizer is None else frozen_normalization(normalizer)
        self._policy = None  # set by reset (act before reset calls predict: the same bits)
        self.recurrent = is_recurrent(getattr(model, "policy", None))
        self._recurrent_state = None  # a recurrent policy's LSTM state after its last decision (None: zeros)

    @classmethod
    def load(cls, path, env=None, *, trust_pickle: bool = False) -> "SB3Agent":
        """The agent saved in directory ``path`` (see the module docstring), to drive ``env``; SB3's argument
        order (``load(env, path)`` still works, with a DeprecationWarning). The manifest is checked first
        (a changed or missing file is an error naming it), then every file before it is used: a clear error
        names the file, the value and what is allowed. Nothing that can run code is read.

        A directory with SB3's pickled files only (no manifest) is refused, naming the file and the command that
        converts it, unless ``trust_pickle``: then ``model.zip`` and ``vecnormalize.pkl`` are unpickled, which
        runs any code they hold (a UserWarning names the file). Only for files you trust."""
        path, env = _load_arguments(path, env)
        if trust_pickle and agent_files.has_pickled_files(path):
            warnings.warn(
                f"{path / agent_files.MODEL_ZIP}: loading SB3's pickled files (trust_pickle=True), which runs "
                f"any code they hold; convert the agent once: {agent_files.CONVERT_COMMAND} {path}",
                UserWarning,
                stacklevel=2,
            )
            meta, model, normalizer = agent_files.read_pickled(path)
            source = path / agent_files.MODEL_ZIP
        else:
            meta, model, normalizer = agent_files.load(path)
            source = path / agent_files.POLICY
        if model.action_space.shape != env.action_space.shape:
            raise ValueError(
                f"{source}: the saved agent acts in shape {model.action_space.shape}; ScaraRRP-v0 takes {env.action_space.shape}"
            )
        return cls(
            env,
            model,
            normalizer=normalizer,
            action_repeat=meta["action_repeat"],
            residual=meta.get("residual"),
            label=meta["label"],
            metadata=meta,
            observation=meta.get("observation"),
            action_map=meta.get("action_map"),
        )

    def for_env(self, env) -> "SB3Agent":
        """A fresh agent around this one's policy and frozen statistics, to drive ``env``: evaluation reads
        them, never writes them, so agents made so share them without changing a number (a test holds this)."""
        meta = self.metadata
        return SB3Agent(
            env,
            self.model,
            normalizer=self.normalizer,
            action_repeat=self.action_repeat,
            residual=meta.get("residual"),
            label=self.name,
            metadata=meta,
            observation=meta.get("observation"),
            action_map=meta.get("action_map"),
        )

    #: What the arms of a batch share (:meth:`~sarf_gym.agents.base.Agent.predict` copies the agent per arm):
    #: the policy and the frozen normalisation, which evaluation only reads; the rest is each arm's own state.
    _SHARED = ("model", "normalizer", "metadata", "_policy", "_forward", "_normalize", "_device")

    def __deepcopy__(self, memo):
        """A copy for another arm: the policy and the statistics shared, the memory, hold and base copied. (A
        loaded VecNormalize cannot be deep-copied at all: its ``__getattr__`` recurses.)"""
        clone = object.__new__(type(self))
        memo[id(self)] = clone
        for key, value in vars(self).items():
            shared = key in self._SHARED or key == "_batch_arms"
            setattr(clone, key, value if shared else copy.deepcopy(value, memo))
        clone._batch_arms = None
        return clone

    def reset(self, seed=None) -> None:
        super().reset(seed)
        self._held = None
        self._previous = np.zeros(3, dtype=np.float32)
        self._integral = np.zeros(3)
        self._observed_velocity = None
        self._ramp_from = np.zeros(3, dtype=np.float32)
        self._k = 0
        self._recurrent_state = None
        # an SB3 policy takes the shortcut past predict; any other model with SB3's predict is called as is (a
        # recurrent policy too: its predict carries the state)
        self._policy = getattr(self.model, "policy", None)
        if not hasattr(self._policy, "_predict") or self.recurrent:
            self._policy = None
        else:  # once per episode, not per action as predict does (it walks every module to set the mode)
            self._policy.set_training_mode(False)
            self._device = self._policy.device
            self._forward = mean_action_forward(self._policy)
        self._normalize = None if self.normalizer is None else frozen_normalization(self.normalizer)
        if self.base is not None:
            self.base.reset(seed)

    def policy_input(self, obs) -> np.ndarray:
        """What the policy was trained to see, from the standard observation: the observation itself, or
        its tracking features (with this agent's previous action and error integral, if it was trained to
        observe them). Called once per decision: it advances the error integral."""
        spec = self.observation
        if not spec["tracking_features"]:
            return obs
        integral = None
        if spec["observe_error_integral"]:
            self._integral = integral = error_integral_step(self._integral, obs, self._decay, spec["feature_scales"][0])
        previous_velocity = disturbance = None
        if spec["observe_velocity_change"]:  # the change since the previous decision, as the batched env saw it
            previous_velocity, self._observed_velocity = velocity_memory_step(self._observed_velocity, obs)
        if spec["observe_disturbance_estimate"]:
            disturbance = disturbance_estimate(
                self._nominal_plant,
                obs,
                previous_velocity,
                self._previous,
                self._trained_limit,
                self.action_repeat * self.dt,
            )
        return tracking_features(
            obs,
            self._previous if spec["observe_previous_action"] else None,
            spec["feature_scales"],
            integral,
            spec["invariant_positions"],
            spec["scheduled_errors"],
            previous_velocity,
            disturbance,
        )

    def act(self, obs, info) -> np.ndarray:
        split_observation(obs)  # shape and finiteness
        k = self._k % self.action_repeat
        if k == 0:
            if self.ramp and self._held is not None:
                self._ramp_from = self.scale * self._held
            x = self.policy_input(obs)
            x = x if self._normalize is None else self._normalize(x)
            if self.recurrent:
                start = np.array([self._recurrent_state is None])  # the episode's first decision
                action, self._recurrent_state = self.model.predict(
                    x, state=self._recurrent_state, episode_start=start, deterministic=True
                )
            elif self._policy is None:
                action, _ = self.model.predict(x, deterministic=True)
            else:
                action = deterministic_action(self._policy, x, self._device, self._forward)
            self._held = np.asarray(action, dtype=np.float32).reshape(3)
            if self.action_map is not None:  # the torque the training env applied for this action
                self._held = self.action_map.torque(obs[None], self._held[None])[0]
            self._previous = np.minimum(np.maximum(self._held, -1.0), 1.0)  # np.clip's bits, without its wrapper
            if self.base is not None:
                self._residuals = hold_residuals(self._ramp_from, self.scale * self._held, self.action_repeat, self.ramp)
        self._k += 1
        gain = self._torque_gain
        if self.base is None:
            return self._held.copy() if gain is None else self._held * gain
        combined = self.base.act(obs, info) + (self._residuals[k] if gain is None else self._residuals[k] * gain)
        # np.clip's bits (float32 in, float32 out, NaN kept) without its Python wrapper
        return np.minimum(np.maximum(combined, -1.0), 1.0).astype(np.float32, copy=False)


def is_recurrent(policy) -> bool:
    """Whether ``policy`` keeps a state between decisions (sb3-contrib's ``RecurrentActorCriticPolicy``, told
    by its LSTM without importing sb3-contrib): its action is not a function of the observation alone."""
    return hasattr(policy, "lstm_actor")


def trained_torque_limit(metadata: dict, env) -> np.ndarray:
    """Per joint, the torque limit a saved agent was trained with (``train_env_kwargs``, else the env's
    default), float64; ``env``'s own for an agent not loaded from files."""
    if "train_env_kwargs" not in metadata:
        return np.asarray(env.unwrapped.config.torque_limit, dtype=np.float64)
    limit = metadata["train_env_kwargs"].get("torque_limit", ScaraRRPConfig().torque_limit)
    return np.asarray(three_positive("torque_limit", limit), dtype=np.float64)


def torque_gain(metadata: dict, env) -> np.ndarray | None:
    """Per joint, :func:`trained_torque_limit` over ``env``'s, as float32; None where they are equal or the
    agent was not loaded from files. Times it, the policy's action commands the torque it was trained to
    command, and ``env`` saturates that at its own limit (an action of 1 on an env with a quarter of the limit
    is a quarter of the torque)."""
    if "train_env_kwargs" not in metadata:
        return None
    trained = trained_torque_limit(metadata, env)
    here = np.asarray(env.unwrapped.config.torque_limit)
    return None if np.array_equal(trained, here) else (trained / here).astype(np.float32)


def frozen_normalization(normalizer):
    """``normalizer.normalize_obs`` (SB3's ``VecNormalize``) for one Box observation with the statistics it has
    now: the same operations on the same values (so the same bits: ``tests/rl/test_rl.py``), without its
    per-call deep copy of the observation and square root of the variance, which a 100 Hz evaluation pays
    500 times an episode. Its clip is ``minimum(maximum(.))``, which is what ``np.clip`` computes."""
    if not normalizer.norm_obs:
        return lambda obs: obs
    mean = np.array(normalizer.obs_rms.mean)
    std = np.sqrt(normalizer.obs_rms.var + normalizer.epsilon)
    bound = normalizer.clip_obs

    def normalize(obs):
        return np.minimum(np.maximum((obs - mean) / std, -bound), bound).astype(np.float32)

    return normalize


def mean_action_forward(policy):
    """The shortest path to ``policy._predict(obs, deterministic=True)``: the same operations in the same order
    (so the same bits), without building the action distribution whose mode is the mean. PPO/A2C's
    Gaussian, SAC's squashed Gaussian (without gSDE) and TD3's actor take it; any other policy keeps
    ``_predict``. Where the path is a plain MLP on a flattened vector (SB3's ``MlpPolicy``) it runs as the
    functional ops of its layers (:func:`_plain_mlp`), without ``nn.Module``'s call machinery: a third of
    the time of a [64, 64] policy's modules. Gradients flow as through the modules (``sarf_gym.rl.smoothness``
    trains through it)."""
    import torch as th
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
    from stable_baselines3.common.torch_layers import MlpExtractor
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    if is_recurrent(policy):
        raise ValueError(
            f"{type(policy).__name__} is recurrent: its action depends on its LSTM state, so it acts through "
            "predict(observation, state, episode_start)"
        )
    if isinstance(policy, ActorCriticPolicy) and type(policy.action_dist) is DiagGaussianDistribution:
        if type(policy.mlp_extractor) is MlpExtractor:
            mlp = _plain_mlp(policy, policy.pi_features_extractor, [*policy.mlp_extractor.policy_net, policy.action_net])
            if mlp is not None:
                return mlp

        def forward(obs):
            # the base class's extract_features: the actor's extractor, shared with the value net or not (the
            # subclass's returns both nets' features when they are not shared)
            features = BasePolicy.extract_features(policy, obs, policy.pi_features_extractor)
            return policy.action_net(policy.mlp_extractor.forward_actor(features))

        return forward
    if isinstance(policy, SACPolicy) and not policy.actor.use_sde:
        actor = policy.actor
        mlp = _plain_mlp(policy, actor.features_extractor, [*actor.latent_pi, actor.mu, th.nn.Tanh()])
        if mlp is not None:
            return mlp

        def forward(obs):
            return th.tanh(actor.mu(actor.latent_pi(actor.extract_features(obs, actor.features_extractor))))

        return forward
    if isinstance(policy, TD3Policy) and isinstance(policy.actor.mu, th.nn.Sequential):
        mlp = _plain_mlp(policy, policy.actor.features_extractor, list(policy.actor.mu))
        if mlp is not None:
            return mlp
    return lambda obs: policy._predict(obs, deterministic=True)


def _plain_mlp(policy, extractor, layers):
    """``forward(obs)`` computing ``layers`` (``nn.Linear``, ``nn.Tanh``, ``nn.ReLU``) on the observation as SB3's
    ``FlattenExtractor`` passes it (a float tensor of shape (n, d): ``preprocess_obs`` is ``obs.float()``, the
    flatten a view), with each module's own functional op on its own parameters; None if the policy is any
    other (an image or non-vector observation, another extractor or layer)."""
    import torch as th
    from gymnasium import spaces
    from stable_baselines3.common.torch_layers import FlattenExtractor

    space = policy.observation_space
    if type(extractor) is not FlattenExtractor or not isinstance(space, spaces.Box) or len(space.shape) != 1:
        return None
    activations = {th.nn.Tanh: th.tanh, th.nn.ReLU: th.relu}  # what their forward calls (in place or not: the same values)
    steps = []
    for layer in layers:
        if type(layer) is th.nn.Linear:
            steps.append((layer.weight, layer.bias))
        elif type(layer) in activations:
            steps.append(activations[type(layer)])
        else:
            return None
    linear = th.nn.functional.linear

    def forward(obs):
        x = obs.float()
        for step in steps:
            x = linear(x, *step) if type(step) is tuple else step(x)
        return x

    forward.steps = steps  # what mean_action_layers hands the stacked form of several policies
    return forward


def mean_action_layers(policy) -> list | None:
    """The steps :func:`mean_action_forward` runs as functional ops where the decision path is a plain MLP: each
    a ``(weight, bias)`` of a linear layer or an activation (``torch.tanh``, ``torch.relu``), in order; None
    where it runs the policy's modules or is recurrent. :class:`sarf_gym.rl.stacked_policy.StackedPolicies`
    stacks them."""
    if is_recurrent(policy):
        return None
    return getattr(mean_action_forward(policy), "steps", None)


def deterministic_action(policy, observation, device=None, forward=None) -> np.ndarray:
    """``policy.predict(observation, deterministic=True)[0]`` for one Box observation, with the same
    operations in the same order (so the same bits: ``tests/rl/test_rl.py`` compares them), without predict's
    per-call work that an evaluation at 100 Hz pays 500 times an episode: setting the training mode (done
    once per episode by :meth:`SB3Agent.reset`), the checks of the observation's type and shape
    (:func:`~sarf_gym.agents.base.split_observation` has checked it) and the action distribution
    (``forward``, from :func:`mean_action_forward`; ``_predict`` when not given). About a quarter of
    predict's time. ``device`` is ``policy.device`` (a walk over the parameters when not given)."""
    import torch as th

    device = policy.device if device is None else device
    obs = np.asarray(observation).reshape((1, *policy.observation_space.shape))
    # the same tensor as_tensor makes of it (the array's own memory), at a third of its cost
    obs = th.from_numpy(obs) if device.type == "cpu" and obs.dtype.kind == "f" else th.as_tensor(obs, device=device)
    with th.no_grad():
        actions = policy._predict(obs, deterministic=True) if forward is None else forward(obs)
    actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
    if policy.squash_output:
        actions = policy.unscale_action(actions)
    else:
        actions = np.minimum(np.maximum(actions, policy.action_space.low), policy.action_space.high)  # np.clip's bits
    return actions[0]


def _observation_spec(observation: dict | None, residual) -> dict:
    """The observation options of a trained policy (the defaults: the standard observation), checked."""
    spec = dict(OBSERVATION_DEFAULTS)
    unknown = sorted(set(observation or {}) - set(OBSERVATION_OPTIONS))
    if unknown:
        raise ValueError(f"unknown observation option(s) {unknown} of a trained agent; known: {list(OBSERVATION_OPTIONS)}")
    spec.update(observation or {})
    spec["feature_scales"] = tuple(float(v) for v in spec["feature_scales"])
    spec["error_integral_time"] = float(spec["error_integral_time"])
    for option in FEATURE_ONLY_OPTIONS:
        if spec[option] and not spec["tracking_features"]:
            raise ValueError(f"a trained agent's {option} needs its tracking_features")
    if residual and spec["observe_previous_action"]:
        raise ValueError(
            "a residual agent cannot observe its previous action: the env sees the base's plus the "
            "residual's, which the residual cannot reproduce at evaluation"
        )
    return spec


def find_saved_agents(root) -> dict[str, list[Path]]:
    """Saved agent directories below ``root`` (any depth), grouped by label, sorted by seed."""
    groups: dict[str, list[tuple[int, Path]]] = {}
    for meta_file in sorted(Path(root).glob("**/metadata.json")):
        meta = load_metadata(meta_file.parent)
        groups.setdefault(meta["label"], []).append((int(meta["seed"]), meta_file.parent))
    return {label: [p for _, p in sorted(items)] for label, items in sorted(groups.items())}
