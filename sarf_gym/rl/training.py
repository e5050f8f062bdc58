"""``sarf-train`` (and ``python agents/train.py``): train an SB3 agent on ScaraRRP-v0 with the
hyperparameters of ``sarf_gym/rl/hyperparams/{algo}.yml``.

    sarf-train --algo sac [--scenario paper-disturbed] [--seed 0] [--timesteps 30000]
    sarf-train --algo ppo --residual computed-torque     # residual RL on a classical base
    sarf-train --algo ppo --hyperparams ppo-tracking --batched --seed 1   # a committed label, on the batched env

The YAML is rl-baselines3-zoo's format (``n_timesteps``, ``policy``, ``n_envs``, ``env_kwargs``,
``env_wrapper``, ``normalize``, ``policy_kwargs`` as a string, ``noise_type``/``noise_std``, the rest
passed to the algorithm), so ``python -m rl_zoo3.train --algo sac --env ScaraRRP-v0 --gym-packages
sarf_gym -conf sarf_gym/rl/hyperparams/sac.yml`` reads the same file (``agents/hyperparams`` links to it).
Three keys are ours, not the zoo's: ``policy_smoothness`` (PPO only) trains with CAPS's smoothness phase
(:class:`sarf_gym.rl.smoothness.SmoothPPO`); the zoo would hand it to PPO, which refuses it. ``action_map:
inverse-dynamics`` (``--batched`` only) makes the action an acceleration command that the nominal model's
inverse dynamics maps to torque (:mod:`sarf_gym.rl.action_maps`); the metadata records it and the trained
agent applies it. ``log_std_ceiling: {start: c0, end: c1}`` (PPO only) clips the exploration noise's
``log_std`` before each rollout to a ceiling falling linearly from c0 to c1 over the training
(:mod:`sarf_gym.rl.exploration`).

Conventions of rl-baselines3-zoo: a progress bar, TensorBoard logs (``agents/logs/``, not committed), an
EvalCallback on an env from :func:`sarf_gym.evaluation.make_eval_env` scored by the evaluation's metrics
(worst-joint RMS position error after 1 s; the best model goes to the log directory), and the final model
saved with its frozen VecNormalize statistics and a ``metadata.json`` under
``agents/models/{label}/{scenario}/seed{seed}/``, where the benchmark finds it: in the safe format of
:mod:`sarf_gym.rl.agent_files` (JSON, safetensors and a manifest of their sha256), which is what the
benchmark and a warm start read, and SB3's own ``model.zip`` and ``vecnormalize.pkl`` beside it for SB3's
tools (``PPO.load``, rl-baselines3-zoo), which nothing here reads unless asked (they are pickles; git ignores
them under ``agents/models/``). The final model, not the
best one, is what the benchmark evaluates: choosing by the evaluation scenario's score would tune on the
test. Paths are relative to ``root``: the current directory for ``sarf-train``, the checkout for
``python agents/train.py``.

``--batched`` trains on the batched env (:mod:`sarf_gym.rl.vec_env`, one process, no Python loop over
envs) instead of a ``DummyVecEnv`` of single envs. The YAML's ``ActionRepeat(repeat)`` then becomes the
equivalent env option: a control period ``repeat * dt`` integrated in ``repeat * substeps`` RK4
substeps, i.e. the same arm with the torque held for the same time. One difference: the reward of an
agent step is the cost sampled at the end of the period, not the sum of the ``repeat`` costs inside it.
The saved agent is evaluated like any other (1 kHz env, action held ``repeat`` steps). A residual
(``--residual AGENT`` or a ``ResidualAction`` wrapper in the YAML) runs on the batched env at the base's
1 kHz: :class:`sarf_gym.rl.wrappers.BatchedResidualAction` holds the residual for ``repeat`` periods while a
batched base (:mod:`sarf_gym.agents.batched`) acts at every one.

``--hyperparams NAME`` reads ``sarf_gym/rl/hyperparams/NAME.yml`` (or a path) instead of ``{algo}.yml`` and
names the agent ``NAME``: one YAML per label, so that ``sarf-train --algo ppo --hyperparams ppo-tracking
--batched --seed N`` reproduces that label. Its ``env_kwargs`` may name the training scenario (the
``--scenario`` flag overrides it) and the formulation's options (:mod:`sarf_gym.tasks.features`,
:mod:`sarf_gym.tasks.cost`); the metadata records the observation options, which the saved agent applies
itself at evaluation on the standard env.

The evaluation callback scores the policy every ``--eval-freq`` agent steps on the benchmark's envs
(``EVAL_CASES``: paper-disturbed from both starts, multi-sine and the held-out chirp) and writes the
learning curve (each case's worst-joint RMS error after 1 s and reversals per second against agent steps
and training wall time, evaluation time excluded) to ``learning_curve.csv`` beside the model.

torch runs on one thread: for these small MLPs on 2 cores it was faster, and immune to a busy neighbour.
Needs the ``rl`` extra (stable-baselines3, torch, pyyaml).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import sys
import time
from importlib import resources
from pathlib import Path

import gymnasium as gym
import numpy as np

from sarf_gym._utils import provenance
from sarf_gym._utils.optional import require
from sarf_gym._utils.validation import int_argument, positive_argument
from sarf_gym.rl import agent_files, zoo_yaml
from sarf_gym.rl.action_maps import check_action_map
from sarf_gym.tasks.scenarios import SCENARIOS, make_config

require("stable_baselines3", "rl", "Training")
require("yaml", "rl", "Training")

import torch  # noqa: E402
import yaml  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402
from stable_baselines3.common.utils import LinearSchedule  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize  # noqa: E402

from sarf_gym.evaluation import episode_metrics, make_eval_env, rollout  # noqa: E402
from sarf_gym.rl.sb3_agent import ALGOS, SB3Agent  # noqa: E402
from sarf_gym.tasks.features import OBSERVATION_DEFAULTS, observation_options  # noqa: E402

__all__ = [
    "train",
    "main",
    "silent_logger",
    "load_hyperparams",
    "split_hyperparams",
    "wrapper_specs",
    "batched_env_kwargs",
    "check_label",
    "MetricsEvalCallback",
    "HYPERPARAMS",
    "EVAL_CASES",
    "save_checkpoint",
    "load_checkpoint",
    "CheckpointHook",
    "warm_start",
    "WarmStartError",
    "model_class",
    "check_algo_kwargs",
    "check_training",
]

#: The YAMLs, shipped in the package (``agents/hyperparams`` in a checkout links here).
HYPERPARAMS = resources.files("sarf_gym.rl") / "hyperparams"
ENV_ID = "ScaraRRP-v0"
ZOO_KEYS = (
    "n_timesteps",
    "policy",
    "n_envs",
    "env_kwargs",
    "env_wrapper",
    "normalize",
    "policy_kwargs",
    "noise_type",
    "noise_std",
)
#: Keys of ours that shape the training env, not the algorithm (see the module docstring).
ENV_SHAPING_KEYS = ("action_map",)
#: Keys of ours that a callback applies during training (see the module docstring).
CALLBACK_KEYS = ("log_std_ceiling",)
#: Entries that may be a schedule, written as the zoo writes them: ``lin_3e-4`` decays linearly to 0.
SCHEDULE_KEYS = ("learning_rate", "clip_range")
LABEL_CHARACTERS = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: (scenario, start) of the learning curve; the first two (paper-disturbed from both starts) give the score.
EVAL_CASES = (("paper-disturbed", "reference"), ("paper-disturbed", "rest"), ("multi-sine", "reference"), ("chirp", "reference"))
CURVE_COLUMNS = ("agent_steps", "wall_time_s", "scenario", "start", "worst_rms_error_after_1s", "worst_torque_reversals_per_s")


def load_hyperparams(algo: str) -> dict:
    """The ScaraRRP-v0 entry of ``sarf_gym/rl/hyperparams/{algo}.yml`` (``algo`` may also be a YAML name or path)."""
    path = Path(algo) if str(algo).endswith((".yml", ".yaml")) else HYPERPARAMS / f"{algo}.yml"
    if not path.is_file():
        known = sorted(p.name[:-4] for p in HYPERPARAMS.iterdir() if p.name.endswith(".yml"))
        raise ValueError(f"no hyperparameters {algo!r}: no file {path}; known: {known}")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or ENV_ID not in data:
        raise ValueError(f"{path} has no {ENV_ID} entry")
    return dict(data[ENV_ID])


def wrapper_specs(hp: dict) -> list[tuple[str, dict]]:
    """``(dotted name, kwargs)`` of the YAML's ``env_wrapper`` entries, each name checked against
    :data:`~sarf_gym.rl.zoo_yaml.ALLOWED_WRAPPERS` (nothing is imported yet)."""
    specs = []
    for item in hp.get("env_wrapper") or []:
        if isinstance(item, str):
            specs.append((item, {}))
        else:
            ((name, kwargs),) = item.items()
            specs.append((name, dict(kwargs or {})))
    for name, _ in specs:
        if name not in zoo_yaml.ALLOWED_WRAPPERS:
            zoo_yaml.wrapper_class(name)  # raises, naming the allowed ones
    return specs


def wrap(env, specs):
    for name, kwargs in specs:
        env = zoo_yaml.wrapper_class(name)(env, **kwargs)
    return env


def action_repeat(specs) -> int:
    """The ``repeat`` of the ActionRepeat wrapper among ``specs`` (1 without one)."""
    return next((kw.get("repeat", 10) for name, kw in specs if name.endswith("ActionRepeat")), 1)


def split_hyperparams(hp: dict, algo: str):
    """(algo kwargs, normalize kwargs or None, n_envs, timesteps) from a zoo-format entry."""
    zoo_yaml.check_no_callback(hp)
    kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS + ENV_SHAPING_KEYS + CALLBACK_KEYS}
    kwargs["policy"] = hp.get("policy", "MlpPolicy")
    if "policy_kwargs" in hp:  # the zoo runs eval on it; here it is read (zoo_yaml), never run
        policy_kwargs = hp["policy_kwargs"]
        if isinstance(policy_kwargs, str):
            policy_kwargs = zoo_yaml.literal(policy_kwargs, "policy_kwargs")
        kwargs["policy_kwargs"] = policy_kwargs
    for key in SCHEDULE_KEYS:
        if isinstance(kwargs.get(key), str):
            kwargs[key] = linear_schedule(key, kwargs[key])
    if hp.get("noise_type") == "normal":
        kwargs["action_noise"] = NormalActionNoise(np.zeros(3), hp.get("noise_std", 0.1) * np.ones(3))
    normalize = hp.get("normalize", False)
    if isinstance(normalize, str):
        normalize = zoo_yaml.literal(normalize, "normalize")
    if normalize is True:
        normalize = {}
    return kwargs, (normalize or None), int(hp.get("n_envs", 1)), int(hp["n_timesteps"])


def linear_schedule(key: str, text: str) -> LinearSchedule:
    """rl-baselines3-zoo's ``lin_X``: X at the start, decaying linearly to 0 at the end of training."""
    value = None
    if text.startswith("lin_"):
        try:
            value = float(text[len("lin_") :])
        except ValueError:
            pass
    if value is None or not np.isfinite(value) or value <= 0:
        raise ValueError(
            f"{key}: {text!r} is not a schedule; allowed: a number, or 'lin_X' with X a finite "
            f"number > 0 (X decaying linearly to 0). YAML reads 3e-4 as a string: write 3.0e-4"
        )
    return LinearSchedule(value, 0.0, 1.0)


class MetricsEvalCallback(EvalCallback):
    """EvalCallback whose score is the evaluation's metric: minus the worst-joint RMS position error after
    1 s, the worse of paper-disturbed from both starts, each one deterministic episode on
    :func:`make_eval_env`; every case of ``cases`` goes into the learning curve (``self.curve``)."""

    def __init__(
        self,
        scenario,
        seed,
        action_repeat,
        residual,
        label,
        normalize,
        observation=None,
        cases=EVAL_CASES,
        action_map=None,
        **kwargs,
    ):
        placeholder = make_eval_env(cases[0][0], seed, cases[0][1])
        eval_venv = DummyVecEnv([lambda: placeholder])
        if normalize is not None:  # same wrapper type as training (SB3 checks); the live stats are used
            eval_venv = VecNormalize(eval_venv, training=False, **normalize)
        super().__init__(eval_venv, **kwargs)
        self.cases = tuple(cases)
        self.envs = {case: make_eval_env(case[0], seed, case[1]) for case in self.cases}
        self.scenario, self.seed, self.action_repeat, self.residual, self.label = scenario, seed, action_repeat, residual, label
        self.observation, self.action_map = observation, action_map
        self.curve: list[dict] = []
        self.eval_seconds = 0.0
        self.started = None

    def _on_training_start(self) -> None:
        self.started = time.perf_counter()

    def _evaluate(self) -> dict:
        """Each case's worst-joint RMS error after 1 s and reversals per second (live normalisation stats)."""
        normalizer = self.model.get_vec_normalize_env()
        was_training = normalizer.training if normalizer is not None else None
        if normalizer is not None:
            normalizer.training = False
        scores = {}
        for case, env in self.envs.items():
            agent = SB3Agent(
                env,
                self.model,
                normalizer=normalizer,
                action_repeat=self.action_repeat,
                residual=self.residual,
                label=self.label,
                observation=self.observation,
                action_map=self.action_map,
            )
            metrics = episode_metrics(rollout(env, agent, self.seed))
            scores[case] = (float(np.nanmax(metrics["rms_error_after_1s"])), float(np.nanmax(metrics["torque_reversals_per_s"])))
        if normalizer is not None:
            normalizer.training = was_training
        return scores

    def _on_step(self) -> bool:
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq != 0:
            return True
        began = time.perf_counter()
        scores = self._evaluate()
        wall = began - (self.started or began) - self.eval_seconds
        for (scenario, start), (error, reversals) in scores.items():
            self.logger.record(f"eval/{scenario}_{start}/worst_rms_error_after_1s", error)
            self.logger.record(f"eval/{scenario}_{start}/worst_torque_reversals_per_s", reversals)
            self.curve.append(dict(zip(CURVE_COLUMNS, (self.num_timesteps, round(wall, 2), scenario, start, error, reversals))))
        self.eval_seconds += time.perf_counter() - began
        score = -max(error for (scenario, _), (error, _) in scores.items() if scenario == self.cases[0][0])
        self.last_mean_reward = score
        if score > self.best_mean_reward:
            self.best_mean_reward = score
            if self.best_model_save_path is not None:
                self.model.save(os.path.join(self.best_model_save_path, "best_model"))
        return True


def silent_logger():
    """An SB3 logger that writes nothing and makes no directory, for a ``learn`` whose logs nobody reads
    (a benchmark): SB3's default makes an empty ``<tmp>/SB3-<date-time>`` directory at every ``learn``."""
    from stable_baselines3.common.logger import Logger

    return Logger(folder=None, output_formats=[])


def git_commit(root: Path) -> str:
    """The commit of the code as it is now, ``-dirty`` if tracked files differ from it."""
    return provenance.commit_label(*provenance.git_commit(root))


def batched_env_kwargs(env_kwargs: dict, specs: list[tuple[str, dict]]) -> tuple[dict, int]:
    """The batched env's options equivalent to single envs with these wrappers, and the action repeat.

    ``ActionRepeat`` becomes a longer control period; with ``ResidualAction`` the env keeps its control
    period (the base runs at every one, under :class:`BatchedResidualAction`). Other wrappers are refused.
    """
    others = [name for name, _ in specs if not name.endswith(("ActionRepeat", "ResidualAction"))]
    if others:
        raise ValueError(f"--batched supports only the ActionRepeat and ResidualAction wrappers, not {others}")
    repeat = action_repeat(specs)
    if _residual_spec(specs) is not None:
        return dict(env_kwargs), repeat
    cfg = make_config(env_kwargs.get("scenario"), **{k: v for k, v in env_kwargs.items() if k != "scenario"})
    return {**env_kwargs, "dt": cfg.dt * repeat, "substeps": cfg.substeps * repeat}, repeat


def _residual_spec(specs) -> dict | None:
    return next((dict(kw) for name, kw in specs if name.endswith("ResidualAction")), None)


def yaml_label(hyperparams) -> str:
    """The label a YAML trains by default: its file name without ``.yml`` or ``.yaml`` (a label name as given),
    so that ``ppo-x0.25.yml`` trains ``ppo-x0.25``."""
    name = Path(hyperparams).name
    for suffix in (".yml", ".yaml"):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name


def check_label(label: str, algo: str, models: Path) -> None:
    """A label names a directory of ``models`` that the benchmark shows as one agent: it must be a plain
    name, not a classical agent's, and not already hold another algorithm's seeds."""
    from sarf_gym.agents import names

    if not LABEL_CHARACTERS.fullmatch(label):
        raise ValueError(f"label must be letters, digits, '.', '_' or '-' (not first), got {label!r}")
    if label in names():
        raise ValueError(f"label {label!r} is a classical agent's name; choose another")
    for meta_file in sorted((models / label).glob("*/seed*/metadata.json")):
        other = json.loads(meta_file.read_text()).get("algo")
        if other != algo:
            raise ValueError(
                f"label {label!r} already holds {other} agents ({meta_file.parent}); a label groups the seeds of one algorithm"
            )


def _residual_specs(specs, algo, residual, scale):
    """(wrapper specs, residual metadata, default label): ``--residual`` puts the residual wrapper first,
    under the action repeat, so that the base runs at every control period; a YAML may list it itself."""
    if residual:
        specs = [("sarf_gym.rl.wrappers.ResidualAction", {"base": residual, "scale": scale})] + list(specs)
    meta = _residual_spec(specs)
    if meta is not None:
        meta = {
            "base": meta.get("base", "computed-torque"),
            "scale": float(meta.get("scale", 0.2)),
            **({"ramp": meta["ramp"]} if meta.get("ramp") else {}),
        }
    return specs, meta, f"{algo}-residual-{residual}" if residual else algo


def make_training_venv(env_kwargs, train_env_kwargs, specs, n_envs, seed, batched, normalize, action_map=None):
    """The training VecEnv: the batched env (under the batched residual wrapper for a residual, or the
    action map), or a DummyVecEnv of wrapped single envs (env i seeded seed + i)."""

    def make_one(rank):
        def thunk():
            env = Monitor(wrap(gym.make(ENV_ID, **env_kwargs), specs))
            env.reset(seed=seed + rank)
            env.action_space.seed(seed + rank)
            return env

        return thunk

    if batched:
        from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
        from sarf_gym.rl.vec_env import InverseDynamicsActions, SB3VecEnv
        from sarf_gym.rl.wrappers import BatchedResidualAction

        vector_env = ScaraRRPVectorEnv(num_envs=n_envs, autoreset_mode="same_step", **train_env_kwargs)
        residual = _residual_spec(specs)
        if residual is not None:
            vector_env = BatchedResidualAction(vector_env, repeat=action_repeat(specs), **residual)
        venv = SB3VecEnv(vector_env)
        venv = VecMonitor(InverseDynamicsActions(venv) if action_map == "inverse-dynamics" else venv)
    else:
        venv = DummyVecEnv([make_one(i) for i in range(n_envs)])
    venv.seed(seed)
    return venv if normalize is None else VecNormalize(venv, **normalize)


def write_learning_curve(path: Path, curve: list[dict]) -> None:
    """The evaluation callback's learning curve as CSV (columns ``CURVE_COLUMNS``)."""
    import csv

    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CURVE_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(curve)


def save_agent(out: Path, model, venv, normalized: bool, meta: dict) -> None:
    """The trained agent into ``out``: ``metadata.json`` and the safe files (:func:`sarf_gym.rl.agent_files.save`:
    the policy's weights, the frozen normalisation if the run normalised, the optimisers' state for a warm
    start, the manifest last), and SB3's own ``model.zip`` and ``vecnormalize.pkl`` beside them for SB3's tools
    (never read here by default)."""
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / agent_files.MODEL_ZIP)
    if normalized:
        venv.save(str(out / agent_files.PICKLED_NORMALIZER))
    (out / agent_files.METADATA).write_text(json.dumps(meta, indent=2, default=str) + "\n")
    agent_files.save(out, model, venv if normalized else None, algo=meta["algo"])


CHECKPOINT_STATE = "checkpoint.json"


def save_checkpoint(path: Path, model) -> None:
    """Everything :func:`load_checkpoint` needs to continue ``model``'s training: its parameters and
    optimiser state, the normalisation statistics, the replay buffer (off-policy), and the step count.

    In SB3's own files (pickles): a checkpoint is written and read by the same training (a sweep's trial and
    its restart, through Ray Tune's storage), never shared or evaluated, unlike a saved agent
    (:func:`save_agent`, the safe format)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    model.save(path / "model.zip")
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        normalizer.save(str(path / "vecnormalize.pkl"))
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(path / "replay_buffer.pkl")
    (path / CHECKPOINT_STATE).write_text(json.dumps({"num_timesteps": int(model.num_timesteps)}) + "\n")


def load_checkpoint(path: Path, model) -> int:
    """Put the state saved by :func:`save_checkpoint` into a freshly built ``model`` (same algorithm and
    hyperparameters); returns the agent steps already trained. It unpickles the checkpoint: only this
    training's own (see :func:`save_checkpoint`)."""
    path = Path(path)
    state = json.loads((path / CHECKPOINT_STATE).read_text())
    model.set_parameters(str(path / "model.zip"), exact_match=True, device="cpu")
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        saved = VecNormalize.load(str(path / "vecnormalize.pkl"), normalizer.venv)
        normalizer.obs_rms, normalizer.ret_rms = saved.obs_rms, saved.ret_rms
    if (path / "replay_buffer.pkl").exists():
        model.load_replay_buffer(path / "replay_buffer.pkl")
    model.num_timesteps = int(state["num_timesteps"])
    return model.num_timesteps


class WarmStartError(ValueError):
    """A saved agent that a warm start cannot continue under this YAML (``sarf-train`` reports it as a usage
    error)."""


def _mismatch(path, theirs: dict, ours: dict) -> None:
    ours = json.loads(json.dumps(ours, default=str))  # as the metadata holds them (tuples as lists)
    for key in theirs:
        if theirs[key] != ours[key]:
            raise WarmStartError(
                f"--trained-agent {path}: its {key} is {theirs[key]!r}, this training's "
                f"{ours[key]!r}; a warm start keeps the policy's inputs and outputs"
            )


def warm_start(path: Path, model, algo: str, setup: "_Setup") -> dict:
    """Put a saved agent's parameters and normalisation statistics into a freshly built ``model`` whose YAML
    may differ in anything that leaves the policy's inputs and outputs as they were (rl-baselines3-zoo's
    ``--trained-agent``); the step count starts at 0, so the new YAML's schedules run from their start. The
    optimiser's state comes with the parameters, its settings included: the new YAML's learning rate
    applies (SB3 sets it at every update), its other ``optimizer_kwargs`` do not. Returns what the metadata
    records of the agent it started from. A :class:`WarmStartError` names what does not match: the
    algorithm, the observation options, the action repeat, the residual, the normalisation, the nets.

    It reads the agent's safe files (:func:`sarf_gym.rl.agent_files.read_training_state`, checked against
    its manifest first), never SB3's pickled ones: an agent saved in those only is refused, naming the command
    that converts it. One saved without the optimisers' state starts with fresh optimisers."""
    path = Path(path)
    try:
        saved_state = agent_files.read_training_state(path)
    except (ValueError, OSError) as exc:
        raise WarmStartError(f"--trained-agent {path}: {exc}") from None
    meta = saved_state.metadata
    # an option the saved metadata predates was at its default when the agent trained
    observation = {**OBSERVATION_DEFAULTS, **(meta.get("observation") or {})}
    _mismatch(
        path,
        {
            "algo": meta["algo"],
            "observation": observation,
            "action_repeat": meta["action_repeat"],
            "residual": meta.get("residual"),
            "action_map": meta.get("action_map"),
            "normalisation": saved_state.normalizer is not None,
        },
        {
            "algo": algo,
            "observation": setup.observation,
            "action_repeat": setup.repeat,
            "residual": setup.residual_meta,
            "action_map": setup.action_map,
            "normalisation": setup.normalize is not None,
        },
    )
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        saved = saved_state.normalizer
        settings = ("norm_obs", "clip_obs", "epsilon")  # what the policy's inputs depend on
        _mismatch(
            path,
            {f"normalisation's {k}": getattr(saved, k) for k in settings},
            {f"normalisation's {k}": getattr(normalizer, k) for k in settings},
        )
    try:
        if saved_state.optimizers is None:
            model.policy.load_state_dict(saved_state.policy, strict=True)
        else:
            model.set_parameters({"policy": saved_state.policy, **saved_state.optimizers}, exact_match=True, device="cpu")
    except (RuntimeError, ValueError, KeyError) as exc:
        raise WarmStartError(f"--trained-agent {path}: its nets do not fit this YAML's ({exc})") from None
    if normalizer is not None:
        normalizer.obs_rms, normalizer.ret_rms = saved.obs_rms, saved.ret_rms
    return {
        "path": str(path),
        "label": meta["label"],
        "seed": meta["seed"],
        "timesteps": meta["timesteps"],
        "git_commit": meta.get("git_commit"),
    }


class CheckpointHook(BaseCallback):
    """Calls ``on_checkpoint(model)`` every ``every`` agent steps (a sweep saves and reports it there)."""

    def __init__(self, every: int, on_checkpoint):
        super().__init__()
        self.every, self.on_checkpoint, self._next = int(every), on_checkpoint, None

    def _on_training_start(self) -> None:
        self._next = self.model.num_timesteps + self.every

    def _on_step(self) -> bool:
        if self.model.num_timesteps >= self._next:
            self._next = self.model.num_timesteps + self.every
            self.on_checkpoint(self.model)
        return True


@dataclasses.dataclass(frozen=True)
class _Setup:
    """What :func:`train` derives from its arguments and the YAML, checked, before it builds anything."""

    hp: dict
    kwargs: dict
    normalize: dict | None
    n_envs: int
    n_timesteps: int
    scenario: str
    env_kwargs: dict
    train_env_kwargs: dict
    specs: list
    residual_meta: dict | None
    repeat: int
    label: str
    models: Path
    observation: dict
    action_map: str | None = None
    log_std_ceiling: object = None  # a sarf_gym.rl.exploration.LogStdCeiling


def _setup(
    algo, scenario, timesteps, residual, residual_scale, out, batched, label, root, hyperparams, hyperparam_overrides
) -> _Setup:
    """:func:`train`'s settings, or a ValueError naming the bad one (in this order: scenario, label, residual
    with the previous action, batched without a reward scale, an error integral on an env that steps more
    often than the agent decides, an action map it cannot train with)."""
    hp = {**load_hyperparams(hyperparams or algo), **(hyperparam_overrides or {})}
    kwargs, normalize, n_envs, n_timesteps = split_hyperparams(hp, algo)
    _check_policy_smoothness(kwargs, algo)
    n_timesteps = timesteps or n_timesteps
    yaml_env_kwargs = dict(hp.get("env_kwargs") or {})
    scenario = scenario or yaml_env_kwargs.get("scenario", "paper-disturbed")
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; known scenarios: {list(SCENARIOS)}")
    env_kwargs = {**yaml_env_kwargs, "scenario": scenario}
    specs, residual_meta, default_label = _residual_specs(wrapper_specs(hp), algo, residual, residual_scale)
    repeat = action_repeat(specs)
    label = label or (yaml_label(hyperparams) if hyperparams else default_label)
    models = Path(out) if out is not None else root / "agents" / "models"
    check_label(label, algo, models)
    config = make_config(**env_kwargs)
    observation = observation_options(config)
    if residual_meta is not None and config.observe_previous_action:
        raise ValueError(
            "a residual cannot observe its previous action (observe_previous_action): the env "
            "sees the base's action plus the residual's"
        )
    train_env_kwargs = env_kwargs
    if batched:
        if (normalize is None or not normalize.get("norm_reward", True)) and "reward_scale" not in env_kwargs:
            raise ValueError(
                "--batched needs reward normalisation (normalize: norm_reward: True) or an explicit "
                f"reward_scale in env_kwargs: one cost sample per agent step instead of the sum of "
                f"{repeat} changes the reward's scale"
            )
        train_env_kwargs, repeat = batched_env_kwargs(env_kwargs, specs)
    per_step = [
        name
        for name in ("observe_error_integral", "observe_velocity_change", "observe_disturbance_estimate")
        if getattr(config, name)
    ]
    if per_step and repeat > 1 and not (batched and residual_meta is None):
        # the env advances them once per env step, a trained agent once per decision (SB3Agent)
        raise ValueError(
            f"{per_step[0]} with an action repeat of {repeat} trains only on the batched env "
            "(--batched) without a residual, where one env step is one decision"
        )
    action_map = _checked_action_map(hp, batched, residual_meta, config)
    return _Setup(
        hp,
        kwargs,
        normalize,
        n_envs,
        n_timesteps,
        scenario,
        env_kwargs,
        train_env_kwargs,
        specs,
        residual_meta,
        repeat,
        label,
        models,
        observation,
        action_map,
        _checked_log_std_ceiling(hp, algo),
    )


def _checked_log_std_ceiling(hp: dict, algo: str):
    """The YAML's ``log_std_ceiling`` (:mod:`sarf_gym.rl.exploration`), or a ValueError naming why it cannot train."""
    if "log_std_ceiling" not in hp:
        return None
    if algo != "ppo":
        raise ValueError(f"log_std_ceiling is a PPO option (a learned state-independent log_std); algo is {algo!r}")
    if hp.get("use_sde"):
        raise ValueError("log_std_ceiling bounds white exploration noise; with use_sde the noise is state-dependent")
    from sarf_gym.rl.exploration import LogStdCeiling

    return LogStdCeiling.from_config(hp["log_std_ceiling"])


def _checked_action_map(hp: dict, batched: bool, residual_meta, config) -> str | None:
    """The YAML's ``action_map`` (:mod:`sarf_gym.rl.action_maps`), or a ValueError naming why it cannot train."""
    action_map = check_action_map(hp.get("action_map"))
    if action_map is None:
        return None
    if not batched:
        raise ValueError(
            f"action_map: {action_map} trains only on the batched env (--batched), where one env step "
            "is one decision and the map is applied once per decision, as a trained agent applies it"
        )
    if residual_meta is not None:
        raise ValueError(f"action_map: {action_map} maps a policy's whole action; a residual adds to a base's")
    if config.invariant_positions:
        raise ValueError(f"action_map: {action_map} reads q from the observation, which invariant_positions hides")
    if config.observe_disturbance_estimate:
        raise ValueError(
            f"action_map: {action_map} commands torques the previous action does not give, from which "
            "observe_disturbance_estimate reads the disturbance"
        )
    return action_map


def _check_policy_smoothness(kwargs: dict, algo: str) -> None:
    """``policy_smoothness`` (ours, not the zoo's: :mod:`sarf_gym.rl.smoothness`) is a PPO option, checked here."""
    if "policy_smoothness" not in kwargs:
        return
    if algo != "ppo":
        raise ValueError(f"policy_smoothness is a PPO option (sarf_gym.rl.smoothness.SmoothPPO); algo is {algo!r}")
    from sarf_gym.rl.smoothness import PolicySmoothness

    kwargs["policy_smoothness"] = PolicySmoothness.from_config(kwargs["policy_smoothness"])


def model_class(algo: str, kwargs: dict):
    """The SB3 class that trains ``algo`` with these algorithm kwargs: PPO with a ``policy_smoothness``
    phase is :class:`~sarf_gym.rl.smoothness.SmoothPPO` (saved as, and loaded by, PPO)."""
    if "policy_smoothness" in kwargs:
        from sarf_gym.rl.smoothness import SmoothPPO

        return SmoothPPO
    return agent_files.algo_class(algo)


def train(
    algo: str,
    scenario: str | None = None,
    seed: int = 0,
    timesteps: int | None = None,
    residual: str | None = None,
    residual_scale: float = 0.2,
    out: Path | None = None,
    eval_freq: int = 5000,
    progress_bar: bool = True,
    verbose: int = 0,
    batched: bool = False,
    label: str | None = None,
    root: Path | None = None,
    hyperparams: str | None = None,
    *,
    hyperparam_overrides: dict | None = None,
    checkpoint_freq: int = 0,
    on_checkpoint=None,
    resume_from: Path | None = None,
    extra_metadata: dict | None = None,
    trained_agent: Path | None = None,
) -> Path:
    """Train one agent and save it; returns its directory. ``out`` is the models directory (default
    ``root/agents/models``); logs go to ``root/agents/logs`` (``root`` defaults to the current directory).
    ``hyperparams`` names the YAML (default ``algo``); ``scenario`` defaults to the YAML's, else
    paper-disturbed.

    For sweeps: ``hyperparam_overrides`` overrides entries of the YAML (a search's trial);
    ``on_checkpoint(model)`` is called every ``checkpoint_freq`` agent steps (see :func:`save_checkpoint`);
    ``resume_from`` is such a checkpoint to continue from (the remaining steps are trained);
    ``extra_metadata`` is added to ``metadata.json`` (a sweep records its budget there).

    ``trained_agent`` (a saved agent's directory) starts from that agent's policy and statistics instead
    of fresh ones (:func:`warm_start`); the metadata records it under ``trained_agent``."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; known: {list(ALGOS)}")
    root = Path.cwd() if root is None else Path(root)
    torch.set_num_threads(1)
    s = _setup(algo, scenario, timesteps, residual, residual_scale, out, batched, label, root, hyperparams, hyperparam_overrides)
    out = s.models / s.label / s.scenario / f"seed{seed}"
    logs = root / "agents" / "logs" / s.label / s.scenario / f"seed{seed}"
    venv = make_training_venv(s.env_kwargs, s.train_env_kwargs, s.specs, s.n_envs, seed, batched, s.normalize, s.action_map)
    model = model_class(algo, s.kwargs)(env=venv, seed=seed, device="cpu", verbose=verbose, tensorboard_log=str(logs), **s.kwargs)
    callback = MetricsEvalCallback(
        s.scenario,
        seed,
        s.repeat,
        s.residual_meta,
        s.label,
        s.normalize,
        observation=s.observation,
        action_map=s.action_map,
        eval_freq=max(eval_freq // s.n_envs, 1),
        best_model_save_path=str(logs),
        verbose=0,
    )
    started_from = warm_start(Path(trained_agent), model, algo, s) if trained_agent is not None else None
    callbacks, resumed_at = _sweep_hooks(model, callback, checkpoint_freq, on_checkpoint, resume_from, _exploration_hooks(s))
    commit = git_commit(root)  # before training: the code that trains, not what HEAD is by the time it ends
    started = time.perf_counter()
    model.learn(
        total_timesteps=s.n_timesteps - resumed_at,
        callback=callbacks,
        progress_bar=progress_bar,
        reset_num_timesteps=not resumed_at,
    )
    wall = time.perf_counter() - started
    run = {"wall": wall, "commit": commit, "resumed_at": resumed_at, "resumed": resume_from is not None}
    meta = _training_metadata(algo, seed, s, batched, hyperparams, callback, venv, run, started_from, extra_metadata)
    n_timesteps = s.n_timesteps
    save_agent(out, model, venv, s.normalize is not None, meta)
    write_learning_curve(out / "learning_curve.csv", callback.curve)
    print(f"saved {s.label} seed {seed} to {out} ({n_timesteps} steps in {wall:.0f} s, {n_timesteps / wall:.0f} FPS)")
    return out


def _training_metadata(algo, seed, s: "_Setup", batched, hyperparams, callback, venv, run: dict, started_from, extra) -> dict:
    """What ``metadata.json`` records of a finished training: the agent's definition, its budget, wall
    time and machine, the commit, the hyperparameters and where the training started from."""
    wall, resumed_at, n_timesteps = run["wall"], run["resumed_at"], s.n_timesteps
    return {
        "algo": algo,
        "label": s.label,
        "seed": seed,
        "scenario": s.scenario,
        "timesteps": n_timesteps,
        "env_steps": n_timesteps * s.repeat,
        "action_repeat": s.repeat,
        "residual": s.residual_meta,
        "observation": s.observation,
        "action_map": s.action_map,
        "batched_env": batched,
        "n_envs": s.n_envs,
        "train_env_kwargs": s.train_env_kwargs,
        "wall_time_s": round(wall, 1),
        "evaluation_time_s": round(callback.eval_seconds, 1),
        "fps": round(n_timesteps / wall, 1),
        "machine": provenance.machine(),
        "torch_threads": torch.get_num_threads(),
        "git_commit": run["commit"],
        "hyperparameters": s.hp,
        "hyperparameters_file": Path(hyperparams).name
        if str(hyperparams).endswith((".yml", ".yaml"))
        else f"{hyperparams or algo}.yml",
        "env_kwargs": s.env_kwargs,
        "best_eval_worst_rms_error_after_1s": -float(callback.best_mean_reward),
        "learning_curve": "learning_curve.csv",
        **({"resumed_from_timesteps": resumed_at, "fps": round((n_timesteps - resumed_at) / wall, 1)} if run["resumed"] else {}),
        **({"trained_agent": started_from} if started_from else {}),
        **_base_restarts(venv),
        **(extra or {}),
    }


def _base_restarts(venv) -> dict:
    """``{"base_restarts": n}`` when the training env's residual base restarts diverged learners
    (:class:`~sarf_gym.agents.batched.BatchedSingleAgents`), else nothing: found along the wrappers' ``venv``
    and ``env`` attributes."""
    env = venv
    while env is not None:
        restarts = getattr(getattr(env, "base", None), "restarts", None)
        if restarts is not None:
            return {"base_restarts": int(restarts)}
        env = getattr(env, "venv", None) or getattr(env, "env", None)
    return {}


def _exploration_hooks(s: _Setup) -> list:
    """The YAML's ``log_std_ceiling`` as a callback (none without it)."""
    if s.log_std_ceiling is None:
        return []
    from sarf_gym.rl.exploration import LogStdCeilingCallback

    return [LogStdCeilingCallback(s.log_std_ceiling, s.n_timesteps)]


def _sweep_hooks(model, eval_callback, checkpoint_freq, on_checkpoint, resume_from, extra=()):
    """The callbacks of :func:`train` (``extra``, then the evaluation, and the checkpoint hook if asked) and the
    agent steps already trained (0, or a checkpoint's). With a resume, ``wall_time_s`` and ``fps`` count this
    run only."""
    resumed_at = load_checkpoint(Path(resume_from), model) if resume_from is not None else 0
    checkpoints = [CheckpointHook(checkpoint_freq, on_checkpoint)] if on_checkpoint and checkpoint_freq else []
    hooks = [*extra, eval_callback, *checkpoints]
    return CallbackList(hooks), resumed_at


def build_parser(prog: str) -> argparse.ArgumentParser:
    from sarf_gym.agents import names

    parser = argparse.ArgumentParser(
        prog=prog,
        description="Train an SB3 agent on ScaraRRP-v0 with the "
        "hyperparameters of a YAML (rl-baselines3-zoo's format) and save it with "
        "its metadata.",
    )
    parser.add_argument("--algo", required=True, choices=ALGOS)
    parser.add_argument(
        "--scenario", default=None, choices=list(SCENARIOS), help="training scenario (default: the YAML's, else paper-disturbed)"
    )
    parser.add_argument(
        "--hyperparams",
        default=None,
        metavar="NAME",
        help="sarf_gym/rl/hyperparams/NAME.yml (or a path) instead of ALGO.yml; names the agent NAME",
    )
    parser.add_argument("--seed", type=int_argument(0), default=0)
    parser.add_argument("--timesteps", type=int_argument(1), default=None, help="override n_timesteps of the YAML")
    parser.add_argument(
        "--residual",
        default=None,
        metavar="AGENT",
        choices=names(),
        help="train a residual on this classical agent (e.g. computed-torque, rbf-fuzzy-vsc)",
    )
    parser.add_argument("--residual-scale", type=positive_argument, default=0.2)
    parser.add_argument("--out", default=None, help="models directory (default agents/models)")
    parser.add_argument("--eval-freq", type=int_argument(1), default=5000, help="agent steps between evaluations")
    parser.add_argument("--no-progress-bar", action="store_true")
    parser.add_argument(
        "--batched", action="store_true", help="train on the batched env (ActionRepeat becomes a longer control period)"
    )
    parser.add_argument("--label", default=None, help="name of the saved agent (default: the algo, or algo-residual-AGENT)")
    parser.add_argument(
        "-i",
        "--trained-agent",
        default=None,
        metavar="DIR",
        help="start from this saved agent's policy and statistics (rl-baselines3-zoo's -i)",
    )
    return parser


def check_arguments(parser: argparse.ArgumentParser, args, root: Path) -> None:
    """Everything ``train`` would refuse, refused before any work as a usage error (exit 2, no traceback)."""
    if args.residual and args.batched:
        from sarf_gym import agents
        from sarf_gym.agents.batched import batched_names
        from sarf_gym.envs.scara_rrp import ScaraRRPEnv

        # the rule of make_batched: vectorised, or one single agent per arm for any that needs no info
        if agents.make(args.residual, ScaraRRPEnv()).needs_info:
            parser.error(
                f"--batched trains a residual only on a base that needs no info (vectorised: "
                f"{batched_names()}; any other runs one per arm), not {args.residual!r}, which reads "
                "the env's info"
            )
    models = Path(args.out) if args.out else root / "agents" / "models"
    if models.exists() and not models.is_dir():
        parser.error(f"--out {str(models)!r} exists and is not a directory (it holds the trained agents)")
    label = args.label or (
        yaml_label(args.hyperparams)
        if args.hyperparams
        else f"{args.algo}-residual-{args.residual}"
        if args.residual
        else args.algo
    )
    try:
        check_label(label, args.algo, models)
    except (ValueError, OSError) as exc:
        parser.error(f"--label: {exc}")
    if args.trained_agent:
        try:  # its manifest and every file's sha256 (a directory of SB3's pickled files only is refused)
            agent_files.check_agent(args.trained_agent)
        except (ValueError, OSError) as exc:
            parser.error(f"--trained-agent: {exc}")
    _check_yaml(parser, args, models, root)


def _check_yaml(parser: argparse.ArgumentParser, args, models: Path, root: Path) -> None:
    """The YAML: it must load, pass every check :func:`train` makes of it and of the flags with it (its
    ``_setup``: nothing is built), and give the algorithm only keyword arguments it takes, else a usage error
    naming it."""
    try:
        load_hyperparams(args.hyperparams or args.algo)
    except (ValueError, OSError, yaml.YAMLError) as exc:
        parser.error(f"--hyperparams: {exc}")
    try:
        check_training(
            args.algo,
            args.scenario,
            args.timesteps,
            args.residual,
            args.residual_scale,
            models,
            args.batched,
            args.label,
            root,
            args.hyperparams,
        )
    except ValueError as exc:
        parser.error(str(exc))


def check_training(
    algo, scenario, timesteps, residual, residual_scale, out, batched, label, root, hyperparams, hyperparam_overrides=None
) -> None:
    """What :func:`train` would refuse of these arguments (its ``_setup``, and the algorithm's keyword arguments
    against its constructor), before anything is built: a ValueError naming the YAML and the value. The one
    check of ``sarf-train``'s arguments and of each trial of ``sarf-sweep``."""
    name = hyperparams or algo
    shown = Path(name).name if str(name).endswith((".yml", ".yaml")) else f"{name}.yml"
    try:
        s = _setup(
            algo, scenario, timesteps, residual, residual_scale, out, batched, label, root, hyperparams, hyperparam_overrides
        )
    except KeyError as exc:  # an entry every YAML needs (n_timesteps)
        raise ValueError(f"{shown} has no {exc} entry") from None
    except (ValueError, TypeError, SyntaxError, NameError, OSError) as exc:  # the 2 from policy_kwargs' text
        raise ValueError(f"{shown}: {exc}") from None
    check_algo_kwargs(algo, s.kwargs, shown + (" with --hyperparams" if hyperparam_overrides else ""))


#: What :func:`train` gives the algorithm's constructor itself: a YAML that set one would give it twice.
TRAIN_SETS = ("env", "seed", "device", "verbose", "tensorboard_log")
#: What each algorithm gives its policy's constructor itself, besides the spaces and the learning rate.
ALGO_SETS_POLICY = {"ppo": ("use_sde",)}


def keyword_names(cls) -> list[str] | None:
    """The keyword arguments ``cls(...)`` takes: its ``__init__``'s, and through a ``**kwargs`` its bases' (the
    way SmoothPPO passes on to PPO); None if the chain ends in a ``**kwargs`` nobody names."""
    import inspect

    names = []
    for klass in cls.__mro__:
        if "__init__" not in vars(klass) or klass is object:
            continue
        params = inspect.signature(klass.__init__).parameters.values()
        names += [p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"]
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            return sorted(set(names))
    return None


def check_algo_kwargs(algo: str, kwargs: dict, source: str) -> None:
    """The algorithm's keyword arguments of a YAML (``kwargs`` as :func:`split_hyperparams` gives them, after
    ``_setup``'s checks) against the constructor of the class that trains them (:func:`model_class`), and its
    ``policy_kwargs`` against the policy's: a ValueError naming the unknown keys, the algorithm and ``source``
    (the YAML), where SB3 would raise a TypeError only once the training envs are built."""
    cls = model_class(algo, kwargs)
    allowed = keyword_names(cls)
    if allowed is not None:
        allowed = [k for k in allowed if k not in TRAIN_SETS and not k.startswith("_")]
        unknown = sorted(set(kwargs) - set(allowed))
        if unknown:
            raise ValueError(
                f"{source} gives {algo} ({cls.__name__}) unknown keyword argument(s) {unknown}; "
                f"it takes {allowed} (sarf-train sets {list(TRAIN_SETS)} itself)"
            )
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"{source}: policy_kwargs must be a dict, got {policy_kwargs!r}")
    agent_files.check_policy_kwargs(policy_kwargs, source)  # the trained agent is saved in the safe format
    policy = kwargs.get("policy", "MlpPolicy")
    aliases = getattr(cls, "policy_aliases", {})
    if isinstance(policy, str) and policy not in aliases:
        raise ValueError(f"{source}: policy {policy!r} is not one of {algo}'s {sorted(aliases)}")
    allowed = keyword_names(aliases[policy] if isinstance(policy, str) else policy)
    if allowed is not None:
        set_by = ("observation_space", "action_space", "lr_schedule", *ALGO_SETS_POLICY.get(algo, ()))
        allowed = [k for k in allowed if k not in set_by]
        unknown = sorted(set(policy_kwargs) - set(allowed))
        if unknown:
            raise ValueError(f"{source} gives {algo}'s policy unknown policy_kwargs {unknown}; it takes {allowed}")


def main(argv=None, *, root: Path | str | None = None, prog: str = "sarf-train") -> int:
    parser = build_parser(prog)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    check_arguments(parser, args, Path.cwd() if root is None else Path(root))
    try:
        train(
            args.algo,
            args.scenario,
            args.seed,
            args.timesteps,
            args.residual,
            args.residual_scale,
            Path(args.out) if args.out else None,
            args.eval_freq,
            not args.no_progress_bar,
            batched=args.batched,
            label=args.label,
            root=None if root is None else Path(root),
            hyperparams=args.hyperparams,
            trained_agent=Path(args.trained_agent) if args.trained_agent else None,
        )
    except WarmStartError as exc:  # found once the YAML's model is built, before any training
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
