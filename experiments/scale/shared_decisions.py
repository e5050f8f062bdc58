"""Probe (not built into the benchmark): one trained seed's episodes stepped together on their own single
envs, sharing one policy forward per decision; bit for bit against the benchmark's single rollouts, and timed.

    python experiments/scale/shared_decisions.py [LABEL ...] [--reps 2] [--episodes N]

A trained seed runs 20 episodes of the default run (8 scenarios x 2 starts, noisy with 3 seeds). Here they
run in lockstep: each on its own evaluation env with its own :class:`~sarf_gym.rl.sb3_agent.SB3Agent` (built as
the benchmark builds it: its own features, holds, normaliser and residual base), and at each decision the
rows' policy inputs go through one forward (``batched_decisions.batched_forward``: bmm hidden layers, addmv
output rows), then each row finishes its decision as ``SB3Agent.act`` does. The decision path of ``act`` is
transcribed here (:func:`_decide`, :func:`_finish`), which a real build would share with ``act`` instead.

For each label it checks every trajectory array (states, references, torques, actions, rewards, flags)
against ``rollout`` on the single agent, then times the 20 single rollouts and the lockstep run,
alternating, best of ``--reps``. ``--episodes N`` takes the first N of the 20 only.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from batched_decisions import batched_forward, mlp_layers

from sarf_gym.agents.base import split_observation
from sarf_gym.evaluation.benchmark import build_agent, episodes, saved_rl_agents
from sarf_gym.evaluation.rollout import EVAL_SCENARIOS, STARTS, make_eval_env, rollout
from sarf_gym.rl.wrappers import hold_residuals

FIELDS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "torque", "action", "reward")


def _decide(agent, obs):
    """``act``'s decision up to the forward: the policy's input, normalised (float32, one row)."""
    if agent.ramp and agent._held is not None:
        agent._ramp_from = agent.scale * agent._held
    x = agent.policy_input(obs)
    return x if agent._normalize is None else agent._normalize(x)


def _finish(agent, obs, action) -> None:
    """``act``'s decision after the forward (``action``: ``deterministic_action``'s result for the row)."""
    agent._held = np.asarray(action, dtype=np.float32).reshape(3)
    if agent.action_map is not None:
        agent._held = agent.action_map.torque(obs[None], agent._held[None])[0]
    agent._previous = np.minimum(np.maximum(agent._held, -1.0), 1.0)
    if agent.base is not None:
        agent._residuals = hold_residuals(agent._ramp_from, agent.scale * agent._held, agent.action_repeat, agent.ramp)


def _step_action(agent, obs, info, k):
    """``act`` after the decision: the held action, or the base's plus the residual."""
    agent._k += 1
    if agent.base is None:
        return agent._held.copy()
    combined = agent.base.act(obs, info) + agent._residuals[k]
    return np.minimum(np.maximum(combined, -1.0), 1.0).astype(np.float32, copy=False)


def _forward(policy, layers, inputs):
    """``deterministic_action`` for the stacked rows: the forward, then its unscaling or clip (elementwise)."""
    with torch.no_grad():
        actions = batched_forward(layers, torch.from_numpy(np.stack(inputs))).cpu().numpy().reshape((-1, 3))
    if policy.squash_output:
        return policy.unscale_action(actions)
    return np.minimum(np.maximum(actions, policy.action_space.low), policy.action_space.high)


def lockstep(jobs):
    """The episodes of one trained seed in lockstep: ``{field: array}`` per episode."""
    envs = [make_eval_env(e.scenario, e.seed, e.start) for e in jobs]
    agents = [build_agent(e, env)[0] for e, env in zip(jobs, envs)]
    policy, layers = agents[0]._policy, None
    records, obs, infos = [], [], []
    for env, agent, e in zip(envs, agents, jobs):
        o, info = env.reset(seed=e.seed)
        agent.reset(seed=e.seed)
        layers = mlp_layers(agent._policy) if layers is None else layers
        policy = agent._policy
        obs.append(o)
        infos.append(info)
        records.append({"t": [info["t"]], **{f: [info[f].copy()] for f in FIELDS[1:6]}, "torque": [], "action": [], "reward": []})
    active = list(range(len(jobs)))
    while active:
        k = agents[active[0]]._k % agents[active[0]].action_repeat  # the rows started together: one k
        for i in active:
            split_observation(obs[i])
        if k == 0:
            actions = _forward(policy, layers, [_decide(agents[i], obs[i]) for i in active])
            for row, i in enumerate(active):
                _finish(agents[i], obs[i], actions[row])
        still = []
        for i in active:
            action = _step_action(agents[i], obs[i], infos[i], k)
            obs[i], reward, terminated, truncated, infos[i] = envs[i].step(action)
            rec = records[i]
            rec["action"].append(action)
            rec["reward"].append(reward)
            rec["t"].append(infos[i]["t"])
            for f in FIELDS[1:7]:
                rec[f].append(infos[i][f].copy())
            if not (terminated or truncated):
                still.append(i)
        active = still
    return [{f: np.array(r[f]) for f in FIELDS} for r in records]


def single(jobs):
    out = []
    for e in jobs:
        env = make_eval_env(e.scenario, e.seed, e.start)
        traj = rollout(env, build_agent(e, env)[0], e.seed)
        out.append({f: getattr(traj, f) for f in FIELDS})
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("labels", nargs="*")
    parser.add_argument("--reps", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=None, help="the first N episodes of each label (default 20)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    saved = saved_rl_agents("agents/models", "agents/retired")
    for label in args.labels or list(saved):
        jobs = [e for e in episodes([label], EVAL_SCENARIOS, STARTS, [0, 1, 2], {label: saved[label][:1]})][: args.episodes]
        probe = build_agent(jobs[0], make_eval_env("paper-nominal"))[0]
        probe.reset()  # sets its policy
        if mlp_layers(probe._policy) is None:
            print(f"{label}: not a plain MLP")
            continue
        alone, together = single(jobs), lockstep(jobs)
        equal = all(
            a[f].shape == b[f].shape and a[f].dtype == b[f].dtype and a[f].tobytes() == b[f].tobytes()
            for a, b in zip(alone, together)
            for f in FIELDS
        )
        times = {"single": [], "lockstep": []}
        for _ in range(args.reps):
            for name, run in (("single", single), ("lockstep", lockstep)):
                start = time.perf_counter()
                run(jobs)
                times[name].append(time.perf_counter() - start)
        a, b = min(times["single"]), min(times["lockstep"])
        print(
            f"{label}: {len(jobs)} episodes, every array equal: {equal}; single rollouts {a:.2f} s, "
            f"lockstep with a shared forward {b:.2f} s ({a / b:.2f}x)"
        )


if __name__ == "__main__":
    main()
