"""Probe (not adopted): the benchmark's episodes that differ only in their agent, stepped together on the
batched env, each agent on its own arm. Measured on 2026-12-23: bit for bit equal to the single-env rollouts,
and not faster (``docs/tried.md``, "Scale and speed").

    python experiments/scale/lockstep.py [--scenario noisy --start rest --seed 1] [--seeds-per-label 1] [--reps 3]
        [--agents NAME ...]

The episodes of one scenario, start and seed start from the same state and see the same disturbance and
noise; only the agent differs. :func:`rollouts_in_lockstep` runs them as the rows of one
:class:`~sarf_gym.envs.scara_rrp_vector.ScaraRRPVectorEnv` (equal to that many single envs bit for bit):
every agent is built on its own single evaluation env, as the benchmark builds it, and is called with its
arm's row of the observation and the single env's info for that arm. The script checks every trajectory
array against :func:`~sarf_gym.evaluation.rollout.rollout` on single envs, then times the two, alternating,
after a warm-up pass of each (numba and torch load on first use).
"""

from __future__ import annotations

import time

import numpy as np

from sarf_gym.envs.scara_rrp import PrivilegedTerms
from sarf_gym.envs.scara_rrp_vector import ScaraRRPVectorEnv
from sarf_gym.evaluation.rollout import Trajectory, _stack_telemetry
from sarf_gym.tasks.scenarios import REWARD_TERMS

__all__ = ["rollouts_in_lockstep", "row_infos"]

_ARRAY_KEYS = ("q", "qd", "q_des", "qd_des", "qdd_des", "tracking_error", "torque")
_RECORDED = ("q", "qd", "q_des", "qd_des", "qdd_des")


def row_infos(info: dict, plants, rows) -> dict[int, dict]:
    """The single env's ``info`` of each arm in ``rows``, from the batched env's: the same keys in the same
    order and of the same types (Python floats and bools, ``(3,)`` float64 views, the arm's
    :class:`~sarf_gym.envs.scara_rrp.PrivilegedTerms`)."""
    t = info["t"].tolist()
    saturated = info["saturated"].tolist()
    diverged = info["diverged"].tolist()
    # iterating an (N, 3) array yields its rows as views in one C loop (indexing row by row costs 2x)
    q, qd, q_des, qd_des, qdd_des, error, torque = (list(info[key]) for key in _ARRAY_KEYS)
    terms = np.column_stack([info["reward_terms"][key] for key in REWARD_TERMS]).tolist()
    out = {}
    for i in rows:
        out[i] = {
            "t": t[i],
            "q": q[i],
            "qd": qd[i],
            "q_des": q_des[i],
            "qd_des": qd_des[i],
            "qdd_des": qdd_des[i],
            "tracking_error": error[i],
            "torque": torque[i],
            "saturated": saturated[i],
            "diverged": diverged[i],
            "privileged": PrivilegedTerms(plants[i], q[i], qd[i], t[i]),
            "reward_terms": dict(zip(REWARD_TERMS, terms[i])),
        }
    return out


def _act_all(agents, obs, infos, rows, actions, record) -> None:
    """Each agent in ``rows`` acts on its arm; its action goes into ``actions`` and, with its ``act`` wall time
    and telemetry, into its record."""
    clock = time.perf_counter
    for i in rows:
        agent = agents[i]
        start = clock()
        action = agent.act(obs[i], infos[i])
        elapsed = clock() - start
        times, records, taken = record[i]
        times.append(elapsed)
        records.append(agent.telemetry)
        taken.append(action)
        actions[i] = action


def rollouts_in_lockstep(
    agents: list, scenario: str, start: str = "reference", seed: int | None = None, **overrides
) -> list[Trajectory]:
    """One episode of each agent on ``scenario`` from ``start``, every env reset with ``seed``: the
    trajectories :func:`~sarf_gym.evaluation.rollout.rollout` gives on ``make_eval_env(scenario, seed, start,
    **overrides)`` for each agent, in order. Each agent must have been built for such an env."""
    n = len(agents)
    if n == 0:
        return []
    env = ScaraRRPVectorEnv(n, scenario=scenario, start=start, **overrides)
    obs, info = env.reset(seed=[seed] * n)
    for agent in agents:
        agent.reset(seed=seed)
    history = {key: [info[key]] for key in _RECORDED}
    times, rewards = [info["t"]], []
    record = [([], [], []) for _ in range(n)]
    ends = np.zeros(n, dtype=np.int64)  # the step count at which each episode ended
    terminated = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    rows = list(range(n))
    k = 0
    while rows:
        actions = np.zeros((n, 3))
        _act_all(agents, obs, row_infos(info, env.plants, rows), rows, actions, record)
        obs, reward, term, trunc, info = env.step(actions)
        k += 1
        for key in _RECORDED:
            history[key].append(info[key])
        history.setdefault("torque", []).append(info["torque"])
        times.append(info["t"])
        rewards.append(reward)
        done = term | trunc
        if done.any():
            ended = [i for i in rows if done[i]]
            for i in ended:
                ends[i], terminated[i], diverged[i] = k, term[i], info["diverged"][i]
            rows = [i for i in rows if not done[i]]
    env.close()
    return _trajectories(
        agents,
        history,
        np.array(times),
        np.array(rewards),
        record,
        ends,
        terminated,
        diverged,
        tuple(env.config.torque_limit),
        float(env.dt),
    )


def _trajectories(agents, history, times, rewards, record, ends, terminated, diverged, torque_limit, dt):
    """The per-agent :class:`Trajectory` from the batched history (rows past an episode's end are dropped)."""
    stacked = {key: np.stack(values, axis=1) for key, values in history.items()}  # (N, steps, 3)
    out = []
    for i, agent in enumerate(agents):
        end = int(ends[i])
        step_times, records, taken = record[i]
        traj = Trajectory(
            t=times[: end + 1, i].copy(),
            q=stacked["q"][i, : end + 1].copy(),
            qd=stacked["qd"][i, : end + 1].copy(),
            q_des=stacked["q_des"][i, : end + 1].copy(),
            qd_des=stacked["qd_des"][i, : end + 1].copy(),
            qdd_des=stacked["qdd_des"][i, : end + 1].copy(),
            torque=stacked["torque"][i, :end].copy(),
            action=np.array(taken),
            reward=rewards[:end, i].copy(),
            compute_time=np.array(step_times),
            terminated=bool(terminated[i]),
            diverged=bool(diverged[i]),
            torque_limit=torque_limit,
            dt=dt,
            telemetry=_stack_telemetry(records),
        )
        if hasattr(agent, "frozen_errors"):
            traj.extras["frozen_mse"] = agent.frozen_errors()
        out.append(traj)
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a == b


FIELDS = (
    "t",
    "q",
    "qd",
    "q_des",
    "qd_des",
    "qdd_des",
    "torque",
    "action",
    "reward",
    "terminated",
    "diverged",
    "torque_limit",
    "dt",
    "telemetry",
    "extras",
)


def main(argv=None) -> None:
    import argparse

    from sarf_gym.evaluation.benchmark import CLASSICAL_AGENTS, Episode, build_agent, saved_rl_agents
    from sarf_gym.evaluation.rollout import make_eval_env, rollout

    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="noisy")
    parser.add_argument("--start", default="rest")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--seeds-per-label", type=int, default=1)
    parser.add_argument("--agents", nargs="*", help="default: every classical agent and every RL label")
    parser.add_argument("--reps", type=int, default=3)
    args = parser.parse_args(argv)
    rl = saved_rl_agents("agents/models", "agents/retired")
    names = args.agents or [*CLASSICAL_AGENTS, *sorted(rl)]
    jobs = [
        Episode(name, None if name not in rl else str(path), args.scenario, args.start, args.seed)
        for name in names
        for path in (rl[name][: args.seeds_per_label] if name in rl else [None])
    ]

    def built():
        envs = [make_eval_env(e.scenario, e.seed, e.start) for e in jobs]
        return envs, [build_agent(e, env)[0] for e, env in zip(jobs, envs)]

    def single():
        envs, agents = built()
        return [rollout(env, agent, args.seed) for env, agent in zip(envs, agents)]

    def lockstep():
        return rollouts_in_lockstep(built()[1], args.scenario, args.start, args.seed)

    first, second = single(), lockstep()  # also the warm-up
    differ = [f"{e.agent}:{f}" for e, a, b in zip(jobs, first, second) for f in FIELDS if not _same(getattr(a, f), getattr(b, f))]
    print(
        f"{len(jobs)} episodes of {args.scenario} from {args.start}, seed {args.seed}: "
        f"{'every trajectory array equal' if not differ else 'DIFFER: ' + ', '.join(differ)}"
    )
    steps = sum(t.steps for t in first)
    for rep in range(args.reps):
        for name, run in (("single", single), ("lockstep", lockstep)):
            start = time.perf_counter()
            trajectories = run()
            wall = time.perf_counter() - start
            act = sum(t.compute_time.sum() for t in trajectories)
            print(
                f"  {name:8s} rep {rep}: {wall:6.2f} s, {wall / steps * 1e6:5.1f} us an episode step, "
                f"of which act {act / steps * 1e6:5.1f}, the rest {(wall - act) / steps * 1e6:5.1f}"
            )


if __name__ == "__main__":
    main()
