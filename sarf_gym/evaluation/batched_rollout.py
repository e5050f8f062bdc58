"""The RL labels' episodes run together on the batched env: each row the trajectory of its single rollout.

    results = run_rl_episodes_batched(jobs)      # jobs: Episodes of trained agents; [(rows, trajectory)]

:func:`run_rl_episodes_batched` groups a run's RL episodes by label and scenario (a batched env holds one
scenario), and the robustness battery's also by env options and held-out reference (:func:`_group_key`):
the trained seeds x noise seeds x starts of a group step together on one
:class:`~sarf_gym.envs.scara_rrp_vector.ScaraRRPVectorEnv`, each row through its own seed's policy
(:class:`~sarf_gym.rl.batched_sb3.BatchedSB3Agents`), and each episode gets what
:func:`~sarf_gym.evaluation.benchmark.run_episode` returns for it alone: every array of its
:class:`~sarf_gym.evaluation.rollout.Trajectory` bit for bit, and so every metric row, but for the timing.
``tests/evaluation/test_batched_rollout.py`` compares them.

Timing: ``compute_time[k]`` of a batched trajectory is the wall time of the rows' one ``act`` call at step k
divided by the rows still running, a share of a batched call and not the cost of one controller's step;
its ``compute_time_per_step_us`` metric is that share's mean, which the benchmark replaces by the per-agent
cost of a single step, measured on its own (:mod:`sarf_gym.evaluation.act_timing`; ``python benchmarks/bench_act.py``).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from sarf_gym.evaluation.metrics import metric_rows
from sarf_gym.evaluation.rollout import Trajectory, _recorded_arrays, make_eval_env, rollout

__all__ = ["batched_rollouts", "run_rl_episodes_batched", "make_batched_eval_env", "episode_units"]


def make_batched_eval_env(scenario: str, num_envs: int, **overrides):
    """The batched env of ``scenario`` whose row i steps as ``make_eval_env(scenario, ..., **overrides)`` does
    (the start is a reset option: :func:`batched_rollouts` resets each row from its own)."""
    make_eval_env(scenario)  # the scenario checked, with its error
    return gym.make_vec("ScaraRRP-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", scenario=scenario, **overrides)


def _reset(env, seeds, starts):
    """Reset every row with its seed and start: one reset per start, the later ones masked to their rows."""
    kinds = list(dict.fromkeys(starts))
    obs, info = env.reset(seed=list(seeds), options={"start": kinds[0]})
    for kind in kinds[1:]:
        mask = np.array([start == kind for start in starts])
        obs, info = env.reset(seed=list(seeds), options={"start": kind, "reset_mask": mask})
    return obs, info


def batched_rollouts(env, agent, seeds, starts) -> list[Trajectory]:
    """One episode a row of the batched ``env`` (``seeds`` and ``starts`` per row) under the batched ``agent``
    (``reset(seeds)``, ``act(obs, active)``): row i's trajectory is that of ``rollout`` on the single env of
    its start, reset with its seed, under its own agent (see the module docstring for ``compute_time``)."""
    n = env.num_envs
    if len(seeds) != n or len(starts) != n:
        raise ValueError(f"batched_rollouts needs {n} seeds and starts (one per row), got {len(seeds)} and {len(starts)}")
    obs, info = _reset(env, seeds, starts)
    agent.reset(seeds)
    ts, buffers, actions, rewards, times = [info["t"]], [info["q"].base], [], [], []
    active = np.ones(n, dtype=bool)
    running = n
    steps = np.zeros(n, dtype=np.int64)
    terminated = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    clock = time.perf_counter
    while running:
        start = clock()
        action = agent.act(obs, None if running == n else active)
        times.append((clock() - start) / running)
        obs, reward, term, trunc, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        ts.append(info["t"])
        buffers.append(info["q"].base)
        if term.any() or trunc.any():  # the rows that end here (the others go on; an ended row's next step resets it)
            ended = active & (term | trunc)
            steps[ended] = len(actions)
            terminated[ended] = term[ended]
            diverged[ended] = info["diverged"][ended]
            active &= ~ended
            running = int(np.count_nonzero(active))
    return _trajectories(env, steps, terminated, diverged, ts, buffers, actions, rewards, times)


def _trajectories(env, steps, terminated, diverged, ts, buffers, actions, rewards, times) -> list[Trajectory]:
    """Each row's :class:`Trajectory` from the batch's records (row i's first ``steps[i]`` steps)."""
    ts, buffers, actions, rewards = np.array(ts), np.array(buffers), np.array(actions), np.array(rewards)
    times = np.array(times)
    base = env.unwrapped
    out = []
    for i, t in enumerate(steps.tolist()):
        out.append(
            Trajectory(
                t=np.ascontiguousarray(ts[: t + 1, i]),
                **_recorded_arrays(buffers[: t + 1, i], True),
                action=np.ascontiguousarray(actions[:t, i]),
                reward=np.ascontiguousarray(rewards[:t, i]),
                compute_time=times[:t].copy(),
                terminated=bool(terminated[i]),
                diverged=bool(diverged[i]),
                torque_limit=tuple(base.config.torque_limit),
                dt=float(base.dt),
                telemetry={},  # a trained agent records none
            )
        )
    return out


def _loader():
    """``build_agent(episode, env) -> (agent, train seed)`` loading each trained seed once (the benchmark's
    ``build_agent`` caches across calls; pass it as ``build_agent``)."""
    from sarf_gym.rl.sb3_agent import SB3Agent, use_one_torch_thread

    loaded = {}

    def build_agent(episode, env):
        use_one_torch_thread()
        key = (episode.model, episode.trust_pickle)
        if key not in loaded:
            loaded[key] = SB3Agent.load(episode.model, env=make_eval_env(episode.scenario), trust_pickle=episode.trust_pickle)
        agent = loaded[key].for_env(env)
        return agent, str(agent.metadata["seed"])

    return build_agent


def _group_key(episode) -> tuple:
    """What the episodes of one batch share: the label and the scenario, and for the battery's episodes their
    env options and held-out reference (the seed that draws it, its index and speed). The main job's episodes
    of a scenario (trained seeds x noise seeds x starts) are one batch."""
    if episode.reference is None and not episode.options:
        return (episode.agent, episode.scenario)
    return (episode.agent, episode.scenario, episode.options, episode.seed, episode.reference, episode.reference_speed)


def _groups(jobs) -> dict:
    """The indices of ``jobs`` by :func:`_group_key`, in the order of the jobs."""
    groups = {}
    for i, episode in enumerate(jobs):
        if episode.model is None:
            raise ValueError(f"episode {i} ({episode.agent!r}) is not a trained agent's: run it with run_episode")
        groups.setdefault(_group_key(episode), []).append(i)
    return groups


def batchable(episode) -> bool:
    """Whether ``episode`` runs in a batch: a trained agent's (the battery's too: a batch shares their env
    options and reference, :func:`_group_key`)."""
    return episode.model is not None


def episode_units(jobs) -> list[list[int]]:
    """The indices of a run's episodes ``jobs`` by unit of work: each RL label's episodes of a scenario together
    (one :func:`run_rl_episodes_batched` call, the longest units, first), then every other episode alone
    (the classical ones, and those :func:`batchable` refuses)."""
    rl_indices = [i for i, job in enumerate(jobs) if batchable(job)]
    rl = _groups([jobs[i] for i in rl_indices])
    alone = [[i] for i, job in enumerate(jobs) if not batchable(job)]
    return [[rl_indices[k] for k in unit] for unit in rl.values()] + alone


def run_rl_episodes_batched(jobs, keep_trajectory=True, build_agent=None) -> list[tuple]:
    """``[(rows, trajectory)]`` of the trained agents' episodes ``jobs`` (``Episode``s with a ``model``), in
    their order, each as :func:`~sarf_gym.evaluation.benchmark.run_episode` returns it: the same rows (the
    timing metric aside) and trajectory, with the episodes of a label and scenario run together (see the
    module docstring). ``keep_trajectory`` is one bool or one per episode (False: None instead of the
    trajectory); ``build_agent(episode, env) -> (agent, train_seed)`` is the benchmark's (each trained seed
    loaded once per call when not given). A label whose agents have no batched form (a policy that is not a
    plain MLP, a recurrent one, a base that reads ``info``) runs one episode at a time, as ``run_episode``."""
    jobs = list(jobs)
    keep = [keep_trajectory] * len(jobs) if isinstance(keep_trajectory, bool) else list(keep_trajectory)
    if len(keep) != len(jobs):
        raise ValueError(f"keep_trajectory must be a bool or one per episode ({len(jobs)}), got {len(keep)}")
    build_agent = _loader() if build_agent is None else build_agent
    results = [None] * len(jobs)
    for indices in _groups(jobs).values():
        group = [jobs[i] for i in indices]
        for i, episode, (traj, train_seed) in zip(indices, group, _group_trajectories(group, build_agent)):
            results[i] = (metric_rows(episode, traj, train_seed), traj if keep[i] else None)
    return results


def _group_trajectories(group: list, build_agent) -> list[tuple]:
    """``[(trajectory, train_seed)]`` of one batch of a label's episodes (:func:`_group_key`: one scenario and
    env options): batched, or one by one if the agents have no batched form."""
    from sarf_gym.rl.batched_sb3 import BatchedSB3Agents

    scenario, options = group[0].scenario, group[0].env_options()
    envs, agents, train_seeds = {}, [], []
    for episode in group:  # one single env per (seed, start) to build the rows' agents on, as run_episode's
        key = (episode.seed, episode.start)
        if key not in envs:
            envs[key] = make_eval_env(scenario, episode.seed, episode.start, **options)
        agent, train_seed = build_agent(episode, envs[key])
        agents.append(agent)
        train_seeds.append(train_seed)
    try:
        batched = BatchedSB3Agents(agents)
    except ValueError:  # no batched form (checked before any step): the single rollouts
        return [(_single(episode, build_agent), seed) for episode, seed in zip(group, train_seeds)]
    env = make_batched_eval_env(scenario, len(group), **options)
    trajectories = batched_rollouts(env, batched, [e.seed for e in group], [e.start for e in group])
    env.close()
    return list(zip(trajectories, train_seeds))


def _single(episode, build_agent) -> Trajectory:
    env = make_eval_env(episode.scenario, episode.seed, episode.start, **episode.env_options())
    traj = rollout(env, build_agent(episode, env)[0], episode.seed)
    env.close()
    return traj
