"""The benchmark's episodes: which agent runs on which scenario, start and seed, and running them.

Every agent (classical, or a trained seed of an RL label) goes through the same evaluation env
(:func:`~sarf_gym.evaluation.rollout.make_eval_env`), rollout and metrics. An episode is identified by
``(agent, model path, scenario, start, seed)``; its rows and trajectory depend on nothing else, so the
episodes can run in any order and in any process: :func:`run_episodes` takes a *runner* (in this process,
:func:`process_runner` for a pool of worker processes, or :func:`sarf_gym.rl.cluster.ray_runner` for Ray tasks)
and assembles the results in episode order, so that the output files do not depend on how they ran.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from sarf_gym import agents as agent_registry
from sarf_gym.evaluation.metrics import DIVERGED, metric_rows
from sarf_gym.evaluation.rollout import RANDOM_SCENARIOS, make_eval_env, rollout
from sarf_gym.tasks.heldout import heldout_reference
from sarf_gym.tasks.references import time_scaled
from sarf_gym.tasks.scenarios import ScaraRRPConfig

__all__ = [
    "CLASSICAL_AGENTS",
    "Episode",
    "episode_reference",
    "HELDOUT_DRAW_HORIZON",
    "episodes",
    "run_episode",
    "run_episodes",
    "episode_results",
    "DIVERGED",
    "saved_rl_agents",
    "kept_episodes",
    "serial_runner",
    "process_runner",
    "agent_factories",
    "available_cores",
]

#: The classical agents of the default run (the registry may hold more).
CLASSICAL_AGENTS = (
    "rbf-fuzzy-vsc",
    "rbf-fuzzy-vsc-kd",
    "rbf-fuzzy-vsc-measured",
    "rbf-fuzzy-vsc-ls",
    "rbf-fuzzy-vsc-ls-kd",
    "fuzzy-vsc-nominal",
    "fuzzy-vsc-nominal-kd",
    "smc-dob",
    "smc-integral",
    "smc-sign",
    "smc-sat",
    "computed-torque",
    "pd",
)


@dataclass(frozen=True)
class Episode:
    """One evaluation episode; ``model`` is a trained agent's directory (None for a classical agent).
    ``trust_pickle`` lets a directory with SB3's pickled files only be loaded (``--trust-pickle``): it travels
    with the episode to the worker process or Ray task that loads the agent.

    The robustness battery's episodes also carry ``options``, env options over the scenario's as ``(name,
    value)`` pairs (hashable and picklable), and ``reference``, the index of the held-out reference of
    ``seed`` the env tracks (:func:`episode_reference`), played ``reference_speed`` times faster. The
    reference is rebuilt where the episode runs, from these numbers: an episode stays a few bytes."""

    agent: str
    model: str | None
    scenario: str
    start: str
    seed: int
    trust_pickle: bool = False
    options: tuple[tuple[str, object], ...] = ()
    reference: int | None = None
    reference_speed: float = 1.0

    def env_options(self) -> dict:
        """The options :func:`run_episode` gives :func:`~sarf_gym.evaluation.rollout.make_eval_env`."""
        options = dict(self.options)
        if self.reference is not None:
            options["reference"] = episode_reference(self.seed, self.reference, self.reference_speed)
        return options


#: The metric of an episode on a held-out reference that says whether it diverged (1) or not (0).

#: Held-out references are drawn over this horizon (s), whatever an episode's: played up to
#: ``HELDOUT_DRAW_HORIZON / horizon`` times faster, the same draw still covers the episode, so that a faster
#: level of the battery's reference axis plays the same path as the nominal one.
HELDOUT_DRAW_HORIZON = 12.0


@lru_cache(maxsize=256)
def episode_reference(seed: int, index: int, speed: float = 1.0):
    """The ``index``-th held-out reference of ``seed`` (:func:`~sarf_gym.tasks.heldout.heldout_reference`,
    drawn over :data:`HELDOUT_DRAW_HORIZON` inside the default env's envelope), played ``speed`` times
    faster (:func:`~sarf_gym.tasks.references.time_scaled`); kept per process (a draw takes about 20 ms)."""
    reference = heldout_reference(seed, index, ScaraRRPConfig(horizon=HELDOUT_DRAW_HORIZON))
    return reference if speed == 1.0 else time_scaled(reference, speed)


def saved_rl_agents(*models_dirs) -> dict[str, list[Path]]:
    """Trained agents under ``models_dirs`` by label, in their order (nothing from a directory that does not
    exist; a label in several is the last one's)."""
    from sarf_gym.rl.sb3_agent import find_saved_agents

    found = {}
    for models_dir in models_dirs:
        found.update(find_saved_agents(models_dir) if Path(models_dir).is_dir() else {})
    return found


def episodes(agents, scenarios, starts, seeds, rl_agents: dict, trust_pickle: bool = False) -> list[Episode]:
    """Every episode of a run, in the order of the output files. Deterministic scenarios run with the
    first seed only; an RL label runs once per trained seed (its episodes carry ``trust_pickle``)."""
    out = []
    for scenario in scenarios:
        scenario_seeds = seeds if scenario in RANDOM_SCENARIOS else seeds[:1]
        for start in starts:
            for seed in scenario_seeds:
                for agent in agents:
                    for path in rl_agents.get(agent, [None]):
                        out.append(
                            Episode(
                                agent,
                                None if path is None else str(path),
                                scenario,
                                start,
                                seed,
                                trust_pickle and path is not None,
                            )
                        )
    return out


def build_agent(episode: Episode, env):
    """The episode's agent for ``env`` and its trained seed ("" for a classical agent)."""
    if episode.model is None:
        return agent_registry.make(episode.agent, env), ""
    from sarf_gym.rl.sb3_agent import use_one_torch_thread

    use_one_torch_thread()
    files = Path(episode.model)
    loaded = _load_saved_agent(
        str(files), episode.trust_pickle, *(f.stat().st_mtime_ns for f in sorted(files.iterdir()) if f.is_file())
    )
    agent = loaded.for_env(env)  # a fresh agent around the loaded policy
    return agent, str(agent.metadata["seed"])


@lru_cache(maxsize=64)
def _load_saved_agent(path: str, trust_pickle: bool, *mtimes):
    """A saved agent loaded once per process (an RL label runs on every scenario and start): from its safe
    files, or SB3's pickled ones only with ``trust_pickle`` (:meth:`SB3Agent.load`). The files' modification
    times are part of the key, so a retrained agent is loaded again."""
    from sarf_gym.evaluation.rollout import make_eval_env
    from sarf_gym.rl.sb3_agent import SB3Agent

    return SB3Agent.load(path, env=make_eval_env("paper-nominal"), trust_pickle=trust_pickle)


def run_episode(episode: Episode, keep_trajectory: bool = True):
    """``(rows, trajectory)`` of one episode; a row is ``(agent, scenario, start, seed, joint, metric,
    value, train_seed)``, the metrics :func:`~sarf_gym.evaluation.metrics.episode_metrics`'s, and for an
    episode on a held-out reference also :data:`DIVERGED` (1 on every joint if the arm left its box, else 0).
    The trajectory is None unless ``keep_trajectory`` (it is large: a worker sends back only those the
    figures and Table 2 need)."""
    env = make_eval_env(episode.scenario, episode.seed, episode.start, **episode.env_options())
    agent, train_seed = build_agent(episode, env)
    traj = rollout(env, agent, episode.seed)
    env.close()
    rows = metric_rows(episode, traj, train_seed)
    return rows, (traj if keep_trajectory else None)


def kept_episodes(jobs: list[Episode], first_seed: int) -> set[int]:
    """Indices of the episodes whose trajectories the figures and Table 2 need: the first seed (and the
    first trained seed) of each (agent, scenario, start)."""
    seen, keep = set(), set()
    for i, episode in enumerate(jobs):
        key = (episode.agent, episode.scenario, episode.start)
        if episode.seed == first_seed and key not in seen:
            seen.add(key)
            keep.add(i)
    return keep


def available_cores() -> int:
    """The cores this process may run on (its affinity mask, which ``taskset`` or a container may narrow)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def agent_factories(jobs: list[Episode]) -> dict:
    """The registry's factories of the classical agents in ``jobs``, to register in other processes:
    an agent registered at run time (``sarf_gym.agents.register``) exists only in the driver's registry."""
    return {name: agent_registry._REGISTRY[name] for name in dict.fromkeys(e.agent for e in jobs if e.model is None)}


def register_factories(factories: dict) -> None:
    """Register in this process the factories it does not know yet (a worker's registry starts as the
    package's)."""
    for name, factory in factories.items():
        if name not in agent_registry.names():
            agent_registry.register(name, factory)


def run_unit(tasks) -> list[tuple]:
    """The results of one unit of work (:func:`~sarf_gym.evaluation.batched_rollout.episode_units`): an
    episode alone, or an RL label's episodes of a scenario stepped together on the batched env, each as
    :func:`run_episode` returns it (the same bits; the timing metric aside, see :mod:`~sarf_gym.evaluation.cli`)."""
    from sarf_gym.evaluation.batched_rollout import run_rl_episodes_batched

    if len(tasks) == 1:
        return [run_episode(*tasks[0])]
    return run_rl_episodes_batched([episode for episode, _ in tasks], [keep for _, keep in tasks], build_agent)


def task_units(tasks) -> list[list[int]]:
    """The indices of ``(episode, keep_trajectory)`` tasks by unit of work."""
    from sarf_gym.evaluation.batched_rollout import episode_units

    return episode_units([episode for episode, _ in tasks])


def serial_runner(tasks):
    """Run ``(episode, keep_trajectory)`` tasks in this process, a unit at a time; yields ``(index, result)``."""
    for unit in task_units(tasks):
        yield from zip(unit, run_unit([tasks[i] for i in unit]))


def _init_worker(pickled_factories: bytes) -> None:
    import cloudpickle

    register_factories(cloudpickle.loads(pickled_factories))


def process_runner(tasks, workers: int):
    """Run the tasks in ``workers`` processes (forkserver: a clean process forked from a server that has
    imported the evaluation once; no state of the driver leaks in but the agent factories); yields
    ``(index, result)`` in the order they finish."""
    import cloudpickle

    factories = agent_factories([episode for episode, _ in tasks])
    try:
        pickled = cloudpickle.dumps(factories)
    except Exception as exc:  # a factory that closes over a lock, a file...
        raise ValueError(
            f"the agent factories of {sorted(factories)} cannot be sent to worker processes "
            f"({type(exc).__name__}: {exc}); run with --workers 1"
        ) from exc
    context = multiprocessing.get_context("forkserver")
    # imported once by the server, not by every worker (the server starts with the first pool)
    rl = ["sarf_gym.rl.sb3_agent", "stable_baselines3"] if any(episode.model for episode, _ in tasks) else []
    context.set_forkserver_preload(["sarf_gym.evaluation.benchmark", *rl])
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker, initargs=(pickled,))
    try:
        # the longest units (an RL label's batched episodes) first, so that no worker ends on one alone
        futures = {pool.submit(run_unit, [tasks[i] for i in unit]): unit for unit in task_units(tasks)}
        for future in as_completed(futures):
            yield from zip(futures[future], future.result())
    finally:  # on an error (or an interrupted driver) drop the queued episodes instead of running them
        pool.shutdown(wait=True, cancel_futures=True)


def process_map(function, items, workers: int) -> list:
    """``[function(item) for item in items]`` in ``workers`` forkserver processes (``function`` a module-level
    function, the items picklable), in order."""
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(min(workers, len(items)), mp_context=context) as pool:
        return list(pool.map(function, items))


def episode_results(jobs: list[Episode], keep: set[int], progress: bool = True, workers: int = 1, runner=None) -> list:
    """``(rows, trajectory)`` of every episode, in episode order, the trajectories of ``keep`` (indices) only.

    ``runner(tasks)`` runs ``(episode, keep_trajectory)`` tasks and yields ``(index, result)`` in any order;
    the default is :func:`serial_runner` for ``workers == 1`` (or a single episode), else
    :func:`process_runner`. Results are put back in episode order, so the output does not depend on it.
    """
    from tqdm import tqdm

    tasks = [(episode, i in keep) for i, episode in enumerate(jobs)]
    if runner is None:
        workers = min(workers, len(tasks))
        runner = serial_runner if workers <= 1 else (lambda t: process_runner(t, workers))
    results = [None] * len(tasks)
    with tqdm(total=len(tasks), desc="episodes", unit="ep", disable=not progress) as bar:
        for i, result in runner(tasks):
            results[i] = result
            bar.update()
    return results


def run_episodes(jobs: list[Episode], first_seed: int, progress: bool = True, workers: int = 1, runner=None):
    """Rows of every episode, and the trajectories the figures and Table 2 need (see :func:`kept_episodes`),
    run as :func:`episode_results` says."""
    results = episode_results(jobs, kept_episodes(jobs, first_seed), progress, workers, runner)
    rows, kept = [], {}
    for episode, (episode_rows, traj) in zip(jobs, results):
        rows += episode_rows
        if traj is not None:
            kept[(episode.agent, episode.scenario, episode.start)] = traj
    return rows, kept
