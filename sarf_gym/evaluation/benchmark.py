"""The benchmark's episodes: which agent runs on which scenario, start and seed, and running them.

Every agent (classical, or a trained seed of an RL label) goes through the same evaluation env
(:func:`~sarf_gym.evaluation.rollout.make_eval_env`), rollout and metrics. An episode is identified by
``(agent, model path, scenario, start, seed)``; its rows and trajectory depend on nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sarf_gym import agents as agent_registry
from sarf_gym.evaluation.metrics import episode_metrics
from sarf_gym.evaluation.rollout import RANDOM_SCENARIOS, make_eval_env, rollout

__all__ = ["CLASSICAL_AGENTS", "Episode", "episodes", "run_episode", "run_episodes", "saved_rl_agents"]

#: The classical agents of the default run (the registry may hold more).
CLASSICAL_AGENTS = ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-kd", "rbf-fuzzy-vsc-measured", "fuzzy-vsc-nominal", "smc-sign",
                    "smc-sat", "computed-torque", "pd")


@dataclass(frozen=True)
class Episode:
    """One evaluation episode; ``model`` is a trained agent's directory (None for a classical agent)."""

    agent: str
    model: str | None
    scenario: str
    start: str
    seed: int


def saved_rl_agents(models_dir) -> dict[str, list[Path]]:
    """Trained agents under ``models_dir`` by label (nothing if the directory does not exist)."""
    from sarf_gym.agents.rl import find_saved_agents

    return find_saved_agents(models_dir) if Path(models_dir).is_dir() else {}


def episodes(agents, scenarios, starts, seeds, rl_agents: dict) -> list[Episode]:
    """Every episode of a run, in the order of the output files. Deterministic scenarios run with the
    first seed only; an RL label runs once per trained seed."""
    out = []
    for scenario in scenarios:
        scenario_seeds = seeds if scenario in RANDOM_SCENARIOS else seeds[:1]
        for start in starts:
            for seed in scenario_seeds:
                for agent in agents:
                    for path in rl_agents.get(agent, [None]):
                        out.append(Episode(agent, None if path is None else str(path), scenario, start, seed))
    return out


def build_agent(episode: Episode, env):
    """The episode's agent for ``env`` and its trained seed ("" for a classical agent)."""
    if episode.model is None:
        return agent_registry.make(episode.agent, env), ""
    from sarf_gym.agents.rl import SB3Agent

    agent = SB3Agent.load(env, episode.model)
    return agent, str(agent.metadata["seed"])


def run_episode(episode: Episode):
    """``(rows, trajectory)`` of one episode; a row is ``(agent, scenario, start, seed, joint, metric,
    value, train_seed)``."""
    env = make_eval_env(episode.scenario, episode.seed, episode.start)
    agent, train_seed = build_agent(episode, env)
    traj = rollout(env, agent, episode.seed)
    env.close()
    rows = [(episode.agent, episode.scenario, episode.start, episode.seed, joint, metric, float(value), train_seed)
            for metric, values in episode_metrics(traj).items() for joint, value in enumerate(values, start=1)]
    return rows, traj


def run_episodes(jobs: list[Episode], first_seed: int, progress: bool = True):
    """Rows of every episode, and the trajectories the figures and Table 2 need: the first seed (and the
    first trained seed) of each (agent, scenario, start)."""
    from tqdm import tqdm

    rows, kept = [], {}
    for episode in tqdm(jobs, desc="episodes", unit="ep", disable=not progress):
        episode_rows, traj = run_episode(episode)
        rows += episode_rows
        key = (episode.agent, episode.scenario, episode.start)
        if episode.seed == first_seed and key not in kept:
            kept[key] = traj
    return rows, kept
