"""``sarf-sweep`` (and ``python agents/sweep.py``): training sweeps as Ray Tune trials.

    sarf-sweep grid --algos ppo sac td3 --seeds 0 1 2 --scenarios paper-disturbed payload
    sarf-sweep grid --algos ppo --labels "{algo}" "{algo}-6m:timesteps=6000000,batched=true"
    sarf-sweep search --algo ppo --trials 16 --timesteps 100000       # Optuna through Ray Tune
    sarf-sweep search --algo td3 --yaml td3-tracking --batched --evaluate-yaml --trials 5 --timesteps 100000
    sarf-sweep grid ... --address auto                                 # on a running Ray cluster
    sarf-sweep record-tuning agents/models/sweeps/NAME.json agents/models/td3-tracking

Every trial runs :func:`sarf_gym.rl.training.train`, the one training code path of ``sarf-train``, and its
agent lands in ``agents/models/{label}/{scenario}/seed{seed}/`` with its ``metadata.json`` as after
``sarf-train``, plus a ``sweep`` entry: the sweep's name and kind, the trial, its hyperparameter
overrides, and the sweep's budget (trials x agent steps). The driver also writes
``agents/models/sweeps/{name}.json``: every trial, its objective and the budget per algorithm, for the
README's fairness table.

- **grid**: algorithm x seed x scenario x label. A label is a name, ``{algo}`` standing for the algorithm,
  optionally followed by ``:`` and training options (``timesteps``, ``batched``, ``residual``,
  ``residual_scale``, ``eval_freq``, ``yaml``: the YAML trained, default ``{algo}.yml``), e.g.
  ``"{algo}-long:timesteps=1000000"``.
- **search**: ``--trials`` trials of one algorithm, seed and scenario, hyperparameters drawn by Optuna's
  TPE sampler (:class:`ray.tune.search.optuna.OptunaSearch`) from :data:`SEARCH_SPACES`, on top of
  ``--yaml NAME`` (default ``{algo}.yml``; ``--batched`` as in ``sarf-train``). ``--evaluate-yaml`` makes
  the YAML's own values of the searched hyperparameters the first trial (Optuna's ``points_to_evaluate``,
  counted in ``--trials``): "keep the YAML" is then an outcome of the same budget. The objective
  is the worst-joint RMS position error after 1 s of the *final* agent, on the benchmark's episode of the
  training scenario from the reference start: a searched agent is tuned on that episode, and its score
  there is a training score. Trial ``k`` is saved under the label ``{label}-{trial id}``.

- **record-tuning**: writes a ``tuning`` entry into the ``metadata.json`` of every agent of the labels
  given (:func:`tuning_entry`): the search, its trials and agent steps per trial, and whether the
  label's hyperparameters are the search's best; the fairness table's tuning column reads it.

Where trials run: ``--address`` (default: a local Ray instance of ``--cpus`` CPUs on 127.0.0.1; see
:mod:`sarf_gym.rl.cluster`). One CPU per trial; torch on one thread as in ``sarf-train``.

Resumable: the sweep's state lives in ``--storage`` (default ``agents/logs/sweeps``) under ``--name``
(default: a hash of everything that defines the trials, so the same command finds the same sweep).
Rerunning a killed driver's command restores the sweep (``Tuner.restore``): finished trials are not
rerun, unfinished and errored ones continue from their last checkpoint. Tune's state is restored from the copy
the driver pins at every save (``sarf_sweep/tune_state.tar``), not from Tune's own upload, which a kill can leave
torn (docs/tried.md#tried-reliability). Fault tolerant: every
``--checkpoint-freq`` agent steps a trial reports a checkpoint (model, optimiser, normalisation, replay
buffer; :func:`sarf_gym.rl.training.save_checkpoint`); a trial whose worker dies is retried from it, up to
``--max-failures`` times. A retried trial's metadata records ``resumed_from_timesteps``; its
``wall_time_s`` and ``fps`` count the last attempt. Trials do not write into ``agents/models``: each one
reports its final agent as its last checkpoint and the driver copies it there, so a cluster needs
only a shared ``--storage``.

Needs the ``cluster`` extra (ray[tune], optuna) and the ``rl`` extra.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import itertools
import json
import math
import os
import shutil
import sys
import tarfile
import tempfile
import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path

import sarf_gym
from sarf_gym._utils.validation import choice, distinct, flag, int_argument, integer, positive
from sarf_gym.rl.agent_files import FEEDFORWARD_ALGOS
from sarf_gym.rl.cluster import LOCAL, address_argument, connect
from sarf_gym.rl.sb3_agent import ALGOS
from sarf_gym.tasks.scenarios import SCENARIOS

__all__ = [
    "SEARCH_SPACES",
    "searched_values",
    "yaml_point",
    "tuning_entry",
    "record_tuning",
    "Variant",
    "parse_variant",
    "grid_trials",
    "SweepSpec",
    "check_sweep",
    "run_sweep",
    "run_trial",
    "sweep_name",
    "main",
]

#: The hyperparameters a search draws, per algorithm (names of rl-baselines3-zoo; ranges around its
#: defaults and ours): ``(kind, arguments)`` with kind a ``ray.tune`` sampler. TD3's exploration noise
#: (``noise_std``, of the action in [-1, 1]) and target policy smoothing (``target_policy_noise``) are
#: searched, and its network size (SB3's TD3 default is [400, 300]; the tracking YAMLs use [64, 64]):
#: TD3 failed where SAC, same formulation and budget, tracked (docs/tried.md#tried-tuning).
SEARCH_SPACES = {
    "ppo": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "gamma": ("choice", ([0.95, 0.98, 0.99, 0.995],)),
        "clip_range": ("choice", ([0.1, 0.2, 0.3],)),
        "n_epochs": ("choice", ([5, 10, 20],)),
    },
    "sac": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "gamma": ("choice", ([0.95, 0.98, 0.99, 0.995],)),
        "tau": ("choice", ([0.005, 0.01, 0.02],)),
        "batch_size": ("choice", ([64, 128, 256],)),
    },
    "td3": {
        "learning_rate": ("loguniform", (1e-5, 1e-3)),
        "gamma": ("choice", ([0.95, 0.98, 0.99, 0.995],)),
        "tau": ("choice", ([0.005, 0.01, 0.02],)),
        "noise_std": ("choice", ([0.05, 0.1, 0.2, 0.3],)),
        "target_policy_noise": ("choice", ([0.05, 0.1, 0.2],)),
        "policy_kwargs": ("choice", (["dict(net_arch=[64, 64])", "dict(net_arch=[256, 256])"],)),
    },
}
#: Values of searched hyperparameters a YAML may leave out, where :func:`sarf_gym.rl.training.train` (not
#: the algorithm's constructor) supplies the default.
TRAINING_DEFAULTS = {"noise_std": 0.1}


def _boolean(text: str) -> bool:
    if text.lower() not in ("1", "true", "yes", "0", "false", "no"):
        raise ValueError(text)  # "maybe" was read as False
    return text.lower() in ("1", "true", "yes")


#: Training options a grid label may set (keyword arguments of :func:`sarf_gym.rl.training.train`), each read
#: from its text here and its value checked by :func:`check_sweep` (:data:`OPTION_CHECKS`).
VARIANT_OPTIONS = {"timesteps": int, "batched": _boolean, "residual": str, "residual_scale": float, "eval_freq": int, "yaml": str}
FINAL = "agent"  # the directory of a trial's last checkpoint that holds its saved agent
TRIAL_KEYS = ("kind", "algo", "seed", "scenario", "label", "options")  # of every trial's config (_trial_config)
#: sarf-sweep's own files in a sweep's Tune directory: a subdirectory, because Tune copies every top-level
#: .json and .pkl file of it down on a restore and back up, in place, at every save (tearable by a kill)
STATE_DIR = "sarf_sweep"
PIN = "tune_state.tar"  # in STATE_DIR: Tune's state files of its last save (_tune_state_pin)
OBJECTIVE = "worst-joint rms_error_after_1s of the final agent, benchmark episode (training scenario, start reference)"


@dataclass(frozen=True)
class Variant:
    """A grid label: a name (``{algo}`` stands for the algorithm) and the training options it sets."""

    label: str
    options: dict = field(default_factory=dict)


def parse_variant(text: str) -> Variant:
    """``"NAME"`` or ``"NAME:key=value,key=value"`` (keys of :data:`VARIANT_OPTIONS`)."""
    label, _, rest = text.partition(":")
    options = {}
    for item in filter(None, rest.split(",")):
        key, sep, value = item.partition("=")
        if not sep or key not in VARIANT_OPTIONS:
            raise ValueError(f"label option {item!r} in {text!r}: use key=value with key in {list(VARIANT_OPTIONS)}")
        try:
            options[key] = VARIANT_OPTIONS[key](value)
        except ValueError:
            raise ValueError(f"label option {item!r} in {text!r}: {value!r} is not a valid {key}") from None
    if not label:
        raise ValueError(f"label {text!r} has no name")
    return Variant(label, options)


def parse_hyperparams(items) -> dict:
    """rl-baselines3-zoo's ``--hyperparams key:value`` (values read as YAML: numbers, booleans, strings)."""
    import yaml

    out = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"hyperparameter {item!r}: use key:value, e.g. learning_rate:0.001")
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise ValueError(f"hyperparameter {item!r}: {value!r} is not a YAML value") from None
    return out


def grid_trials(algos, seeds, scenarios, variants) -> list[dict]:
    """One trial per algorithm x seed x scenario x label, in that nesting order."""
    return [
        {
            "algo": algo,
            "seed": int(seed),
            "scenario": scenario,
            "label": variant.label.format(algo=algo),
            "options": dict(variant.options),
        }
        for algo, variant, scenario, seed in itertools.product(algos, variants, scenarios, seeds)
    ]


@dataclass
class SweepSpec:
    """Everything that defines a sweep's trials (and so its default name)."""

    kind: str  # "grid" or "search"
    trials: list[dict]  # grid: every trial; search: one template (algo, seed, scenario, label, options)
    num_samples: int = 1  # search: trials drawn
    hyperparams: dict = field(default_factory=dict)  # fixed overrides of the YAML, every trial
    checkpoint_freq: int = 10_000
    search_seed: int = 0
    points_to_evaluate: list[dict] = field(default_factory=list)  # search: hyperparameters tried first

    def timesteps(self, trial: dict) -> int:
        from sarf_gym.rl.training import load_hyperparams

        return int(
            trial["options"].get("timesteps")
            or self.hyperparams.get("n_timesteps")
            or load_hyperparams(trial["options"].get("yaml") or trial["algo"])["n_timesteps"]
        )

    def budget(self) -> dict:
        """Trials and agent steps per algorithm (a search: ``num_samples`` trials of its one template)."""
        out = {}
        for trial in self.trials:
            n = self.num_samples if self.kind == "search" else 1
            entry = out.setdefault(trial["algo"], {"trials": 0, "agent_steps": 0})
            entry["trials"] += n
            entry["agent_steps"] += n * self.timesteps(trial)
        return out


def sweep_name(spec: SweepSpec) -> str:
    definition = asdict(spec)
    if not definition["points_to_evaluate"]:  # the names of sweeps from before the option stay the same
        del definition["points_to_evaluate"]
    digest = hashlib.sha1(json.dumps(definition, sort_keys=True, default=str).encode()).hexdigest()[:10]
    return f"{spec.kind}-{digest}"


def searched_values(algo: str, hp: dict) -> dict:
    """The values of the hyperparameters :data:`SEARCH_SPACES` searches for ``algo`` that the zoo-format
    entry ``hp`` trains with (the defaults where it leaves one out)."""
    import inspect

    from sarf_gym.rl.agent_files import algo_class

    if algo not in SEARCH_SPACES:
        raise ValueError(f"unknown algo {algo!r}; known: {list(SEARCH_SPACES)}")
    defaults = {name: p.default for name, p in inspect.signature(algo_class(algo)).parameters.items()}
    return {
        name: hp.get(name, TRAINING_DEFAULTS.get(name, defaults.get(name, inspect.Parameter.empty)))
        for name in SEARCH_SPACES[algo]
    }


def yaml_point(algo: str, yaml: str | None = None) -> dict:
    """The values the YAML (default ``{algo}.yml``) trains with of the hyperparameters :data:`SEARCH_SPACES`
    searches for ``algo`` (:func:`searched_values`), checked to lie in the space: the point a search
    evaluates first with ``--evaluate-yaml``."""
    from sarf_gym.rl.training import load_hyperparams

    point = searched_values(algo, load_hyperparams(yaml or algo))
    for name, (kind, args) in SEARCH_SPACES[algo].items():
        value = point[name]
        inside = value in args[0] if kind == "choice" else (isinstance(value, (int, float)) and args[0] <= value <= args[1])
        if not inside:
            shown = Path(yaml or algo).name
            shown = shown if shown.endswith((".yml", ".yaml")) else f"{shown}.yml"
            raise ValueError(
                f"{shown} trains {algo} with {name}={value!r}, outside the search space "
                f"{kind}{args}: widen SEARCH_SPACES[{algo!r}] or leave out --evaluate-yaml"
            )
    return point


def tuning_entry(summary: dict, meta: dict, summary_path: str, searched_yaml: str | None = None) -> dict:
    """The ``tuning`` entry of a trained agent's metadata: the search (a sweep's summary) its label's
    hyperparameters came out of or were measured against, its budget, and whether the agent's values of
    the searched hyperparameters are the search's best trial's. Refused if the search trained another
    algorithm or YAML than the agent, unless ``searched_yaml`` names the search's YAML: the agent's YAML
    then declares itself a variant of it (recorded as ``searched_yaml``, e.g. one more env option)."""
    from sarf_gym.rl.training import yaml_label

    algo = meta["algo"]
    if summary.get("kind") != "search" or algo not in summary["budget"]:
        raise ValueError(
            f"{summary_path} is not a search of {algo} (kind {summary.get('kind')!r}, "
            f"algorithms {sorted(summary.get('budget', {}))})"
        )
    yaml = yaml_label(summary["trials"][0]["options"].get("yaml") or algo)
    if yaml != (searched_yaml or yaml_label(meta["hyperparameters_file"])):
        raise ValueError(
            f"{summary_path} searched {yaml}.yml; the agent {meta['label']} seed {meta['seed']} "
            f"trained {meta['hyperparameters_file']}"
            + ("" if searched_yaml is None else f" (declared a variant of {searched_yaml}.yml)")
        )
    budget, best = summary["budget"][algo], summary["best"]
    if best is None:
        raise ValueError(f"{summary_path}: no trial of the search finished")
    values = searched_values(algo, meta["hyperparameters"])
    done = [t for t in summary["trials"] if t["status"] == "done"]
    same = [t for t in done if t["search"] == values]
    per_trial = budget["agent_steps"] // budget["trials"]
    # a search stopped early (its summary lists its unfinished trials as errors) counts what it trained
    variant = {} if searched_yaml is None else {"searched_yaml": f"{searched_yaml}.yml"}
    return {
        "sweep": summary["name"],
        "summary": summary_path,
        **variant,
        "objective": summary["objective"],
        "searched": list(summary["search_space"]),
        "trials": len(done),
        "trials_planned": budget["trials"],
        "agent_steps_per_trial": per_trial,
        "agent_steps_total": len(done) * per_trial,
        "best_trial_objective": best["objective"],
        "this_config_trial_objective": same[0]["objective"] if same else None,
        "config_is_search_best": values == best["search"],
    }


def record_tuning(summary_file: Path, labels: list[Path], searched_yaml: str | None = None) -> list[Path]:
    """Write :func:`tuning_entry` into the ``metadata.json`` of every saved agent below each of ``labels``
    (only that entry changes: the policy and normalisation files are left alone), and its new sha256 into
    the agent's ``manifest.json`` (:func:`sarf_gym.rl.agent_files.rehash`; the other files' entries are kept)."""
    from sarf_gym.rl.agent_files import MANIFEST, read_verified, rehash

    summary = json.loads(Path(summary_file).read_text())
    entries = []
    for label in labels:
        files = sorted(Path(label).glob("**/metadata.json"))
        if not files:
            raise FileNotFoundError(f"no saved agent below {label}")
        for meta_file in files:
            if (meta_file.parent / MANIFEST).is_file():
                read_verified(meta_file.parent)  # its files as saved: the new sha256 blesses only this edit
            meta = json.loads(meta_file.read_text())
            meta["tuning"] = tuning_entry(summary, meta, str(summary_file), searched_yaml)
            entries.append((meta_file, meta))
    for meta_file, meta in entries:  # only once every entry is made: a refused agent leaves every file as it was
        meta_file.write_text(json.dumps(meta, indent=2, default=str) + "\n")
        rehash(meta_file.parent)
    return [meta_file for meta_file, _ in entries]


def _final_score(path: Path, scenario: str) -> float:
    """The objective: the benchmark's own episode of the saved agent (see the module docstring)."""
    from sarf_gym.evaluation.benchmark import Episode, run_episode

    rows, _ = run_episode(Episode("trial", str(path), scenario, "reference", 0), keep_trajectory=False)
    values = [value for *_, metric, value, _ts in rows if metric == "rms_error_after_1s"]
    worst = max(values)
    return worst if math.isfinite(worst) else float("inf")


def _report_final(tune, saved: Path, config: dict, label: str) -> None:
    """Report the trained agent at ``saved`` with its score, as the trial's final checkpoint."""
    meta = json.loads((saved / "metadata.json").read_text())
    result = {
        "objective": _final_score(saved, config["scenario"]),
        "timesteps": meta["timesteps"],
        "final": True,
        "label": label,
        "wall_time_s": meta["wall_time_s"],
        "resumed_from_timesteps": meta.get("resumed_from_timesteps", 0),
    }
    with tempfile.TemporaryDirectory() as final:
        shutil.copytree(saved, Path(final) / FINAL)
        (Path(final) / "result.json").write_text(json.dumps(result) + "\n")
        tune.report(result, checkpoint=tune.Checkpoint.from_directory(final))


def run_trial(config: dict) -> None:
    """A Ray Tune trial: train one agent with :func:`sarf_gym.rl.training.train`, checkpointing on the way,
    and report the saved agent as the last checkpoint. Restarted from a checkpoint, it continues the
    training; restarted from its final checkpoint (its training had finished), it only reports it again."""
    from ray import tune

    from sarf_gym.rl import training

    config = _trial_config(config)
    trial_id = tune.get_context().get_trial_id()
    label = config["label"] if config["kind"] == "grid" else f"{config['label']}-{trial_id}"
    checkpoint = tune.get_checkpoint()
    with checkpoint.as_directory() if checkpoint is not None else nullcontext() as resume:
        resume = Path(resume) if resume is not None else None
        if resume is not None and (resume / FINAL / "metadata.json").is_file():
            tune.report(json.loads((resume / "result.json").read_text()), checkpoint=checkpoint)
            return
        sampled = config.get("search") or {}
        hyperparams = {**config["hyperparams"], **sampled}
        extra = {
            "sweep": {**config["sweep"], "trial_id": trial_id, "overrides": hyperparams},
            "git_commit": training.git_commit(_code_root()),
        }

        def report_checkpoint(model):
            with tempfile.TemporaryDirectory() as tmp:
                training.save_checkpoint(Path(tmp), model)
                tune.report(
                    {"objective": float("inf"), "timesteps": int(model.num_timesteps), "final": False},
                    checkpoint=tune.Checkpoint.from_directory(tmp),
                )

        with tempfile.TemporaryDirectory() as models:
            options = config["options"]
            saved = training.train(
                config["algo"],
                config["scenario"],
                config["seed"],
                options.get("timesteps"),
                options.get("residual"),
                options.get("residual_scale", 0.2),
                Path(models),
                options.get("eval_freq", config["eval_freq"]),
                progress_bar=False,
                batched=options.get("batched", False),
                label=label,
                root=_logs_root(config["root"]),
                hyperparams=options.get("yaml"),
                hyperparam_overrides=hyperparams,
                checkpoint_freq=config["checkpoint_freq"],
                on_checkpoint=report_checkpoint,
                resume_from=resume,
                extra_metadata=extra,
            )
            _report_final(tune, saved, config, label)


def _code_root() -> Path:
    """The checkout the running sarf_gym comes from (its commit is the code that trains)."""
    return Path(sarf_gym.__file__).resolve().parents[1]


def _logs_root(root: str) -> Path:
    """TensorBoard logs go to ``root/agents/logs`` where that exists on this node, else the trial's directory."""
    return Path(root) if Path(root).is_dir() else Path.cwd()


def _trial_dirname(trial) -> str:
    return trial.trial_id


def _search_space(algo: str) -> dict:
    from ray import tune

    return {name: getattr(tune, kind)(*args) for name, (kind, args) in SEARCH_SPACES[algo].items()}


def _make_tuner(
    spec: SweepSpec, name: str, storage: Path, root: Path, eval_freq: int, max_failures: int, max_concurrent: int | None
):
    from ray import tune

    trainable = tune.with_resources(run_trial, {"cpu": 1})
    path = storage / name
    if tune.Tuner.can_restore(str(path)):
        pinned = _unpin_tune_state(path)
        _check_tune_state(path)
        print(
            f"resuming sweep {name} from {path}" + (" (Tune's state as pinned at its last save)" if pinned else ""),
            file=sys.stderr,
        )
        # no param_space: were Tune still to fall back to a new experiment, it would rerun every trial from
        # scratch; without one that fallback runs an empty config, which _trial_config and _check_results refuse
        return tune.Tuner.restore(str(path), trainable=trainable, resume_errored=True)
    budget = spec.budget()
    common = {
        "kind": spec.kind,
        "hyperparams": spec.hyperparams,
        "checkpoint_freq": spec.checkpoint_freq,
        "eval_freq": eval_freq,
        "root": str(root),
        "sweep": {"name": name, "kind": spec.kind, "budget": budget, "objective": OBJECTIVE if spec.kind == "search" else None},
    }
    if spec.kind == "grid":
        param_space = {**common, "trial": tune.grid_search(spec.trials)}
        search_alg = None
    else:
        (template,) = spec.trials
        param_space = {**common, **template, "search": _search_space(template["algo"])}
        param_space["sweep"]["search_space"] = SEARCH_SPACES[template["algo"]]
        from ray.tune.search.optuna import OptunaSearch

        points = [{f"search/{name}": value for name, value in point.items()} for point in spec.points_to_evaluate]
        param_space["sweep"]["points_to_evaluate"] = spec.points_to_evaluate
        search_alg = OptunaSearch(metric="objective", mode="min", seed=spec.search_seed, points_to_evaluate=points or None)
    run_config = tune.RunConfig(
        name=name,
        storage_path=str(storage),
        verbose=1,
        failure_config=tune.FailureConfig(max_failures=max_failures),
        checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
        callbacks=[_tune_state_pin()],
    )
    tune_config = tune.TuneConfig(
        num_samples=spec.num_samples if spec.kind == "search" else 1,
        search_alg=search_alg,
        max_concurrent_trials=max_concurrent,
        trial_dirname_creator=_trial_dirname,
    )
    return tune.Tuner(trainable, param_space=param_space, tune_config=tune_config, run_config=run_config)


def _trial_config(config: dict) -> dict:
    """A grid trial's config has its algo/seed/scenario/label under ``trial``; a search trial's at the top.
    A config without them is refused: Ray Tune runs one when it gives up restoring a sweep and starts a new
    experiment without the sweep's param_space (it does not keep it in ``tuner.pkl``)."""
    merged = {**config, **config.get("trial", {})}
    missing = [key for key in TRIAL_KEYS if key not in merged]
    if missing:
        shown = sorted(key for key in config if not key.startswith("__"))
        raise ValueError(
            f"trial config with keys {shown} lacks {missing} (a sweep trial has {list(TRIAL_KEYS)}): "
            "Ray Tune did not restore the sweep's trials; look for 'Failed to restore the run state' "
            "in the driver's log"
        )
    return merged


def _check_results(spec: SweepSpec, configs: list[dict], path: Path) -> None:
    """The trials Tune returns must be the sweep's: a grid's every trial once, a search's ``num_samples`` draws
    of its template. Anything else means Tune ran another experiment than the one it restored."""
    if spec.kind == "grid":
        got = sorted(json.dumps(config["trial"], sort_keys=True) for config in configs)
        want = sorted(json.dumps(trial, sort_keys=True) for trial in spec.trials)
        ok = got == want
    else:
        (template,) = spec.trials
        ok = len(configs) == spec.num_samples and all(
            all(config[key] == value for key, value in template.items()) for config in configs
        )
    if not ok:
        raise RuntimeError(
            f"Ray Tune returned {len(configs)} trial(s) from {path} that are not the sweep's "
            f"{spec.kind} of {spec.num_samples if spec.kind == 'search' else len(spec.trials)} trial(s); "
            "look for 'Failed to restore the run state' in the driver's log"
        )


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _claim_record(path: Path, spec: SweepSpec) -> tuple[Path, str]:
    """``(file, text)`` of the sweep's definition in its directory, checked against the one recorded there (a
    name resumes the sweep it was given to, not another one); reads only."""
    record, legacy = path / STATE_DIR / "spec.json", path / "sarf_sweep_spec.json"
    # sweeps started before the record moved out of Tune's reach (see STATE_DIR) are checked against theirs
    existing = record if record.is_file() or not legacy.is_file() else legacy
    text = json.dumps(asdict(spec), sort_keys=True, indent=1, default=str) + "\n"
    if existing.is_file() and existing.read_text() != text:
        raise ValueError(
            f"sweep {path.name!r} in {path.parent} was started with other trials ({existing}); "
            "rerun its own command to resume it, or choose another --name"
        )
    return record, text


def _claim(path: Path, spec: SweepSpec) -> None:
    """Record the sweep's definition in its directory, or check it against the one recorded (:func:`_claim_record`)."""
    record, text = _claim_record(path, spec)
    record.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(record, text.encode())


def _session_files(directory: Path) -> list[Path]:
    """Tune's experiment state of the newest session in ``directory`` and what Tune saved beside it in the
    same save (the searcher's state: ``basic-variant-state-S.json``, ``search_gen_state-S.json``, ...)."""
    states = sorted(directory.glob("experiment_state-*.json"))
    if not states:
        return []
    session = states[-1].name[len("experiment_state-") : -len(".json")]
    return sorted(p for p in directory.iterdir() if p.is_file() and p.name.endswith((f"-{session}.json", f"-{session}.pkl")))


def _pin_tune_state(staging: Path, experiment: Path) -> None:
    """Copy Tune's state files of one save from the driver's staging directory into one tar in the
    experiment directory, replaced atomically: a pair that can never be torn or mixed."""
    files = _session_files(staging)
    if not files:
        return
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tar:
        for file in files:
            tar.add(file, arcname=file.name)
    (experiment / STATE_DIR).mkdir(parents=True, exist_ok=True)
    _write_atomic(experiment / STATE_DIR / PIN, buffer.getvalue())


def _unpin_tune_state(path: Path) -> bool:
    """Put the pinned state files (:func:`_pin_tune_state`) back in place of Tune's uploaded ones; False if
    the sweep has no pin (started before pinning)."""
    pin = path / STATE_DIR / PIN
    if not pin.is_file():
        return False
    with tarfile.open(pin) as tar:
        for member in tar.getmembers():
            if not member.isfile() or Path(member.name).name != member.name or member.name.startswith("."):
                raise ValueError(f"{pin}: unexpected member {member.name!r}; it holds only Tune's state files")
            _write_atomic(path / member.name, tar.extractfile(member).read())
    return True


def _check_tune_state(path: Path) -> None:
    """Refuse to restore from state files that do not load: Tune would log the error and start a new
    experiment with empty trial configs instead of resuming."""
    import ray.cloudpickle

    files = _session_files(path)
    if not files:
        raise ValueError(
            f"sweep state in {path} has no experiment_state-*.json: Tune cannot restore it; "
            "remove the directory to start the sweep again, or choose another --name"
        )
    for file in files:
        try:
            if file.name.startswith("experiment_state-"):
                for trial_state, _ in json.loads(file.read_text())["trial_data"]:
                    _trial_config(json.loads(trial_state)["config"])
            else:
                ray.cloudpickle.loads(file.read_bytes())
        except Exception as exc:  # whatever Tune would fail on, named with its file
            raise ValueError(
                f"sweep state file {file} does not load ({type(exc).__name__}: {exc}): the driver was "
                f"probably killed while Ray Tune was writing it (a sweep started before sarf-sweep "
                f"pinned Tune's state in {STATE_DIR}/{PIN} has no copy to restore it from); "
                "remove the directory to start the sweep again, or choose another --name"
            ) from None


def _tune_state_pin():
    """A Tune callback that pins Tune's state (:func:`_pin_tune_state`) at every experiment save.

    Tune writes its experiment state and its searcher's state into the driver's staging directory and then
    uploads them, file by file and in place, from a background thread: a driver killed during that upload
    leaves a torn file, or an experiment state newer than the searcher state beside it. Restoring from
    the first, Tune gives up and starts a new experiment with an empty config; from the second, a grid
    with ``--max-concurrent`` waits forever for a trial its searcher still counts as running. Tune calls
    its callbacks' ``get_state`` after writing both files and before uploading them, which is the one
    moment at which the pair in the staging directory is whole.

    Defined here, not at module level, because the class subclasses Ray's and sarf_gym.rl.sweep imports
    without Ray; ``tuner.pkl`` keeps it (Ray's cloudpickle stores the class by value)."""
    from ray import tune

    class TuneStatePin(tune.Callback):
        def __init__(self):
            self._trials = []

        def on_step_begin(self, iteration, trials, **info):
            self._trials = trials  # Tune's own list: it holds every trial added later too

        def get_state(self):
            if self._trials:
                storage = self._trials[0].storage
                _pin_tune_state(Path(storage.experiment_driver_staging_path), Path(storage.experiment_fs_path))
            return None  # nothing of its own to save

    return TuneStatePin()


#: The value checks of the label options (:data:`VARIANT_OPTIONS`), as :func:`sarf_gym.rl.training.train` takes them.
OPTION_CHECKS = {
    "timesteps": lambda v: integer("timesteps", v, 1),
    "eval_freq": lambda v: integer("eval_freq", v, 1),
    "batched": lambda v: flag("batched", v),
    "residual_scale": lambda v: positive("residual_scale", v),
    "residual": lambda v: choice("residual", v, _agent_names()),
    "yaml": lambda v: _yaml_name(v),
}


def _agent_names() -> list[str]:
    from sarf_gym import agents

    return agents.names()


def _yaml_name(value) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"yaml must be a YAML's name or path, got {value!r}")
    return value


def check_sweep(
    spec: SweepSpec,
    *,
    out: Path,
    storage: Path,
    name: str | None = None,
    cpus: int | None = None,
    max_failures: int = 2,
    max_concurrent: int | None = None,
    eval_freq: int = 5000,
) -> str:
    """Everything :func:`run_sweep` would refuse, as a ValueError naming the value and what is allowed, before
    any file is written or Ray is contacted; returns the sweep's name. Checked: the counts (``max_failures``
    is Ray Tune's: -1 retries without end; ``checkpoint_freq`` 0 makes no checkpoint before the last), the
    name, the directories, every trial as :func:`sarf_gym.rl.training.train` would take it (its YAML, the
    overrides against the algorithm's constructor, the label options, the label), each trial once, and that
    the name does not hold another sweep."""
    integer("cpus", cpus, 1, allow_none=True)
    integer("max_concurrent", max_concurrent, 1, allow_none=True)
    integer("max_failures", max_failures, -1)
    integer("eval_freq", eval_freq, 1)
    integer("checkpoint_freq", spec.checkpoint_freq, 0)
    integer("num_samples", spec.num_samples, 1)
    choice("kind", spec.kind, ["grid", "search"])
    if spec.kind == "search" and len(spec.trials) != 1:
        raise ValueError(f"a search has one trial template, got {len(spec.trials)}")
    from sarf_gym.rl.training import LABEL_CHARACTERS

    name = name or sweep_name(spec)
    if not LABEL_CHARACTERS.fullmatch(name):
        raise ValueError(f"sweep name must be letters, digits, '.', '_' or '-' (not first), got {name!r}")
    for what, directory in (("out", out), ("storage", storage), ("storage", storage / name)):
        if directory.exists() and not directory.is_dir():
            raise ValueError(f"{what} {str(directory)!r} exists and is not a directory")
    _check_trials(spec, out)
    _claim_record(storage / name, spec)
    return name


def _check_trials(spec: SweepSpec, out: Path) -> None:
    """Each trial once, with an algorithm, scenario and seed ``train`` takes, each label of one algorithm, and
    its YAML, label and options through the training's own checks (:func:`_check_training`), once per distinct
    training."""
    seen, trainings, algo_of = set(), set(), {}
    for trial in spec.trials:
        if trial["algo"] not in ALGOS:
            raise ValueError(f"unknown algo {trial['algo']!r}; known: {list(ALGOS)}")
        if trial["scenario"] not in SCENARIOS:
            raise ValueError(f"unknown scenario {trial['scenario']!r}; known scenarios: {list(SCENARIOS)}")
        integer("seed", trial["seed"], 0)
        key = (trial["algo"], trial["label"], trial["scenario"], trial["seed"])
        if key in seen:
            raise ValueError(
                f"the sweep has the trial {trial['algo']} {trial['label']!r} on {trial['scenario']}, "
                f"seed {trial['seed']}, more than once: each saves into the same directory"
            )
        seen.add(key)
        other = algo_of.setdefault(trial["label"], trial["algo"])
        if other != trial["algo"]:
            raise ValueError(
                f"label {trial['label']!r} would hold {other} and {trial['algo']} agents; a label groups "
                "the seeds of one algorithm (put {algo} in it)"
            )
        training = json.dumps([trial["algo"], trial["label"], trial["scenario"], trial["options"]], sort_keys=True)
        if training not in trainings:
            trainings.add(training)
            _check_training(trial, spec.hyperparams, out)


def _check_training(trial: dict, hyperparams: dict, out: Path) -> None:
    """A trial's training as :func:`sarf_gym.rl.training.train` would refuse it, before anything is built."""
    from sarf_gym.rl import training

    options = trial["options"]
    where = f"{trial['algo']} label {trial['label']!r} on {trial['scenario']}"
    unknown = sorted(set(options) - set(OPTION_CHECKS))
    if unknown:
        raise ValueError(f"{where}: unknown label option(s) {unknown}; allowed: {list(OPTION_CHECKS)}")
    try:
        for key, value in options.items():
            OPTION_CHECKS[key](value)
        training.check_training(
            trial["algo"],
            trial["scenario"],
            options.get("timesteps"),
            options.get("residual"),
            options.get("residual_scale", 0.2),
            out,
            options.get("batched", False),
            trial["label"],
            out,
            options.get("yaml"),
            hyperparams,
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _install(src: Path, dest: Path) -> None:
    """Copy a saved agent into the models directory, replacing what was there as a whole."""
    staging = dest.with_name(dest.name + ".incoming")
    shutil.rmtree(staging, ignore_errors=True)
    shutil.copytree(src, staging)
    if dest.exists():
        shutil.rmtree(dest)
    os.replace(staging, dest)


def _install_trials(results, configs: list[dict], out: Path) -> tuple[list[dict], list[str]]:
    """Each finished trial's agent installed under ``out`` (its label, scenario and seed); returns the
    summary's entry of every trial and the errors of those that failed."""
    trials, errors = [], []
    for result, config in zip(results, configs):
        entry = {
            "algo": config["algo"],
            "scenario": config["scenario"],
            "seed": config["seed"],
            "options": config["options"],
            "search": config.get("search"),
            "path": str(result.path),
        }
        if result.error is not None or not (result.metrics or {}).get("final"):
            errors.append(f"{result.path}: {result.error}")
            trials.append({**entry, "status": "error", "error": str(result.error)})
            continue
        with result.checkpoint.as_directory() as ckpt:
            meta = json.loads((Path(ckpt) / FINAL / "metadata.json").read_text())
            dest = out / meta["label"] / meta["scenario"] / f"seed{meta['seed']}"
            _install(Path(ckpt) / FINAL, dest)
        trials.append(
            {
                **entry,
                "status": "done",
                "label": meta["label"],
                "model": str(dest),
                "objective": result.metrics["objective"],
                "timesteps": meta["timesteps"],
                "wall_time_s": meta["wall_time_s"],
                "resumed_from_timesteps": meta.get("resumed_from_timesteps", 0),
            }
        )
    return trials, errors


def run_sweep(
    spec: SweepSpec,
    *,
    root: Path,
    out: Path,
    storage: Path,
    name: str | None = None,
    address: str = LOCAL,
    cpus: int | None = None,
    max_failures: int = 2,
    max_concurrent: int | None = None,
    eval_freq: int = 5000,
    command: str = "sarf-sweep",
) -> dict:
    """Run (or resume) the sweep; install every finished trial's agent under ``out`` and write
    ``out/sweeps/{name}.json``. Returns that summary."""
    from sarf_gym.rl import training

    name = check_sweep(
        spec,
        out=out,
        storage=storage,
        name=name,
        cpus=cpus,
        max_failures=max_failures,
        max_concurrent=max_concurrent,
        eval_freq=eval_freq,
    )
    _claim(storage / name, spec)
    commit = training.git_commit(root)
    started = connect(address, cpus)
    try:
        tuner = _make_tuner(spec, name, storage.resolve(), root, eval_freq, max_failures, max_concurrent)
        wall = time.perf_counter()
        results = tuner.fit()
        wall = time.perf_counter() - wall
    finally:
        if started:
            import ray

            ray.shutdown()
    configs = [_trial_config(result.config or {}) for result in results]
    _check_results(spec, configs, storage / name)
    trials, errors = _install_trials(results, configs, out)
    summary = {
        "name": name,
        "kind": spec.kind,
        "command": command,
        "git_commit": commit,
        "storage": str(storage / name),
        "objective": OBJECTIVE if spec.kind == "search" else None,
        "search_space": SEARCH_SPACES[spec.trials[0]["algo"]] if spec.kind == "search" else None,
        "hyperparams": spec.hyperparams,
        "points_to_evaluate": spec.points_to_evaluate,
        "budget": spec.budget(),
        "driver_wall_time_s": round(wall, 1),
        "trials": trials,
    }
    if spec.kind == "search":
        done = [t for t in trials if t["status"] == "done"]
        summary["best"] = min(done, key=lambda t: t["objective"]) if done else None
    (out / "sweeps").mkdir(parents=True, exist_ok=True)
    (out / "sweeps" / f"{name}.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    if errors:
        raise RuntimeError(f"{len(errors)} trial(s) of sweep {name} failed:\n" + "\n".join(errors))
    return summary


def _add_grid(sub) -> argparse.ArgumentParser:
    """The ``grid`` subcommand: algorithm x seed x scenario x label."""
    grid = sub.add_parser("grid", help="algorithm x seed x scenario x label")
    grid.add_argument("--algos", nargs="+", default=list(FEEDFORWARD_ALGOS), choices=ALGOS)
    grid.add_argument(
        "--seeds",
        nargs="+",
        type=int_argument(0),
        default=[0, 1, 2],
        help="training seeds, integers >= 0, each once (default: 0 1 2)",
    )
    grid.add_argument("--scenarios", nargs="+", default=["paper-disturbed"], choices=list(SCENARIOS))
    grid.add_argument(
        "--labels",
        nargs="+",
        default=["{algo}"],
        metavar="LABEL[:key=value,...]",
        help="saved agents' names, {algo} for the algorithm, with options "
        f"({', '.join(VARIANT_OPTIONS)}), e.g. '{{algo}}-long:timesteps=1000000'",
    )
    return grid


def _add_search(sub) -> argparse.ArgumentParser:
    """The ``search`` subcommand: an Optuna search over one algorithm's hyperparameters."""
    search = sub.add_parser("search", help="an Optuna search (TPE) over the algorithm's hyperparameters")
    search.add_argument("--algo", required=True, choices=ALGOS)
    search.add_argument("--trials", type=int_argument(1), default=16, help="trials drawn, >= 1 (default 16)")
    search.add_argument(
        "--seed", type=int_argument(0), default=0, help="training seed of every trial (and the sampler's), >= 0 (default 0)"
    )
    search.add_argument(
        "--scenario", default=None, choices=list(SCENARIOS), help="training scenario (default: the YAML's, else paper-disturbed)"
    )
    search.add_argument("--label", default=None, help="prefix of the trials' labels (default: YAML-search)")
    search.add_argument(
        "--yaml",
        default=None,
        metavar="NAME",
        help="sarf_gym/rl/hyperparams/NAME.yml (or a path) the trials train, the searched "
        "hyperparameters on top (default: ALGO.yml)",
    )
    search.add_argument("--batched", action="store_true", help="train on the batched env (as sarf-train)")
    search.add_argument(
        "--evaluate-yaml",
        action="store_true",
        help="the first trial trains the YAML's own values of the searched hyperparameters",
    )
    return search


def _add_record(sub) -> argparse.ArgumentParser:
    """The ``record-tuning`` subcommand: a search's budget into the trained agents' metadata."""
    record = sub.add_parser("record-tuning", help="write a search's budget into trained agents' metadata (tuning)")
    record.add_argument("summary", help="the search's summary, e.g. agents/models/sweeps/NAME.json")
    record.add_argument("labels", nargs="+", help="label directories, e.g. agents/models/td3-tracking")
    record.add_argument(
        "--variant-of",
        default=None,
        metavar="YAML",
        help="the search's YAML, of which the labels' YAML is a variant (e.g. ppo-tracking for ppo-tracking-integral)",
    )
    return record


def _add_training_options(p: argparse.ArgumentParser) -> None:
    """The options a grid and a search share: the budget, the overrides, the cluster, the storage, the retries."""
    p.add_argument("--timesteps", type=int_argument(1), default=None, help="agent steps per trial, >= 1 (default: the YAML's)")
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="overrides of the YAML for every trial (rl-baselines3-zoo's syntax)",
    )
    p.add_argument(
        "--address",
        default=LOCAL,
        type=address_argument,
        help="Ray cluster: 'auto', 'ray://host:port', 'host:port', or 'local' (default: a local Ray instance on 127.0.0.1)",
    )
    p.add_argument("--cpus", type=int_argument(1), default=None, help="CPUs of the local Ray instance, >= 1 (default: all)")
    p.add_argument("--max-concurrent", type=int_argument(1), default=None, help="trials at once, >= 1 (default: one per CPU)")
    p.add_argument("--storage", default=None, help="sweep state directory (default: agents/logs/sweeps)")
    p.add_argument("--name", default=None, help="sweep name (default: a hash of the trials' definition)")
    p.add_argument("--out", default=None, help="models directory (default: agents/models)")
    p.add_argument(
        "--checkpoint-freq",
        type=int_argument(0),
        default=10_000,
        help="agent steps between trial checkpoints, >= 0; 0: none, a retried trial starts over (default 10000)",
    )
    p.add_argument(
        "--max-failures",
        type=int_argument(-1),
        default=2,
        help="retries of a trial whose worker died (Ray Tune's FailureConfig): 0 none, -1 without end, N at most N (default 2)",
    )
    p.add_argument(
        "--eval-freq",
        type=int_argument(1),
        default=5000,
        help="agent steps between evaluations, >= 1 (as sarf-train; default 5000)",
    )


def build_parser(prog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description="Training sweeps (grid, or an Optuna search) as Ray Tune trials.")
    sub = parser.add_subparsers(dest="kind", required=True)
    grid, search, record = _add_grid(sub), _add_search(sub), _add_record(sub)
    for p in (grid, search, record):
        p.set_defaults(subparser=p)  # the subcommand's own usage line in main's errors
    for p in (grid, search):
        _add_training_options(p)
    return parser


def _yaml_scenario(yaml: str) -> str:
    from sarf_gym.rl.training import load_hyperparams

    return (load_hyperparams(yaml).get("env_kwargs") or {}).get("scenario", "paper-disturbed")


def spec_from_args(args) -> SweepSpec:
    """The sweep the parsed arguments define; a ValueError names a bad value (:func:`main` makes it a usage error)."""
    from sarf_gym.rl.training import yaml_label

    hyperparams = parse_hyperparams(args.hyperparams)
    if args.kind == "grid":
        for option in ("algos", "seeds", "scenarios"):
            distinct(f"--{option}", getattr(args, option))
        variants = [parse_variant(text) for text in args.labels]
        distinct("--labels", [variant.label for variant in variants])
        trials = grid_trials(args.algos, args.seeds, args.scenarios, variants)
        num_samples = 1
    else:
        options = {**({"yaml": args.yaml} if args.yaml else {}), **({"batched": True} if args.batched else {})}
        scenario = args.scenario or _yaml_scenario(args.yaml or args.algo)
        trials = [
            {
                "algo": args.algo,
                "seed": args.seed,
                "scenario": scenario,
                "label": args.label or f"{yaml_label(args.yaml) if args.yaml else args.algo}-search",
                "options": options,
            }
        ]
        num_samples = args.trials
        points = [yaml_point(args.algo, args.yaml)] if args.evaluate_yaml else []
    if args.timesteps is not None:
        for trial in trials:
            trial["options"].setdefault("timesteps", args.timesteps)
    return SweepSpec(
        args.kind,
        trials,
        num_samples,
        hyperparams,
        args.checkpoint_freq,
        getattr(args, "seed", 0) if args.kind == "search" else 0,
        points if args.kind == "search" else [],
    )


def main(argv=None, *, root: Path | str | None = None, prog: str = "sarf-sweep") -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(prog).parse_args(argv)
    root = Path.cwd() if root is None else Path(root)
    if args.kind == "record-tuning":
        try:
            written = record_tuning(Path(args.summary), [Path(label) for label in args.labels], args.variant_of)
        except KeyError as exc:
            args.subparser.error(f"{args.summary} (a sweep's summary) or an agent's metadata.json lacks the entry {exc}")
        except (ValueError, OSError) as exc:
            args.subparser.error(str(exc))
        print(f"tuning of {args.summary} recorded in {len(written)} agents' metadata")
        return 0
    out = Path(args.out) if args.out else root / "agents" / "models"
    storage = Path(args.storage) if args.storage else root / "agents" / "logs" / "sweeps"
    run = {
        "name": args.name,
        "cpus": args.cpus,
        "max_failures": args.max_failures,
        "max_concurrent": args.max_concurrent,
        "eval_freq": args.eval_freq,
    }
    if args.cpus is not None and args.address != LOCAL:  # a cluster has the CPUs its nodes were started with
        args.subparser.error(
            f"--cpus {args.cpus} sizes a local Ray instance; with --address {args.address} the "
            "cluster's nodes have the CPUs they were started with (ray start --num-cpus)"
        )
    try:  # every refusal a usage error here, before run_sweep writes the sweep's state or contacts Ray
        spec = spec_from_args(args)
        check_sweep(spec, out=out, storage=storage, **run)
    except (ValueError, OSError) as exc:
        args.subparser.error(str(exc))
    summary = run_sweep(spec, root=root, out=out, storage=storage, address=args.address, **run, command=" ".join([prog, *argv]))
    done = sum(t["status"] == "done" for t in summary["trials"])
    print(
        f"sweep {summary['name']}: {done} trials done; agents in {args.out or root / 'agents' / 'models'}; "
        f"summary in sweeps/{summary['name']}.json"
    )
    return 0


if __name__ == "__main__":  # python -m sarf_gym.rl.sweep: run the module's own copy, whose trial Ray can import
    from sarf_gym.rl.sweep import main as _main

    sys.exit(_main())
