"""Wall time of a 5 s paper episode (env + rbf-fuzzy-vsc, online learning included) against 5 s of
simulated time, and the per-step cost of each part, measured in one run.

    python benchmarks/bench_baseline.py [--repeats 3] [--horizon 5.0]

Parts: the env step alone (replaying the episode's actions), the agent's ``act`` (all of it), the GAP-EKF
updates of the three networks (replaying the episode's samples into fresh networks), the privileged
terms read from ``info``, and the fuzzy gain (replaying the episode's s and s').
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation import make_eval_env
from sarf_gym.learning import GapEkfRBF


def one_episode(horizon: float):
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=horizon, max_episode_steps=int(round(horizon / 1e-3)))
    agent = agents.make("rbf-fuzzy-vsc", env)
    obs, info = env.reset(seed=0)
    agent.reset()
    actions, s_log, ds_log = [], [], []
    act_time = 0.0
    clock = time.perf_counter
    t0 = clock()
    done = False
    while not done:
        a0 = clock()
        action = agent.act(obs, info)
        act_time += clock() - a0
        actions.append(action)
        s_log.append(agent.telemetry["s"])
        ds_log.append(agent.telemetry["ds"])
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    wall = clock() - t0
    return env, agent, actions, s_log, ds_log, wall, act_time


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=5.0, help="simulated seconds per episode")
    args = parser.parse_args(argv)

    one_episode(min(args.horizon, 0.05))  # warm-up: numba compile or cache load
    walls, acts, envs, nets, privs, fuzzies = [], [], [], [], [], []
    steps = 0
    for _ in range(args.repeats):
        env, agent, actions, s_log, ds_log, wall, act_time = one_episode(args.horizon)
        steps = len(actions)
        walls.append(wall)
        acts.append(act_time / steps)
        base = env.unwrapped
        base.reset(seed=0, options={"start": "reference"})
        t0 = time.perf_counter()
        infos = []
        for a in actions:
            infos.append(base.step(a)[4])
        envs.append((time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for info in infos:
            p = info["privileged"]
            p["M"], p["C"], p["F"]
        privs.append((time.perf_counter() - t0) / steps)
        fresh = {name: GapEkfRBF(net.n_inputs, net.n_outputs, **agent.network_params) for name, net in agent.networks.items()}
        data = {name: (np.array(xs), np.array(ys)) for name, (xs, ys) in agent.samples.items()}
        t0 = time.perf_counter()
        for k in range(steps):
            for name, net in fresh.items():
                xs, ys = data[name]
                net.update_unchecked(xs[k], ys[k])
        nets.append((time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for s, ds in zip(s_log, ds_log):
            agent.fuzzy.gains(s, ds)
        fuzzies.append((time.perf_counter() - t0) / steps)

    wall = statistics.median(walls)
    print(f"rbf-fuzzy-vsc on paper-disturbed, {args.horizon:g} s at 1 kHz ({steps} steps), "
          f"GAP-EKF backend {agent.networks['M'].backend}")
    print(f"  episode wall time        {wall:8.3f} s   -> {args.horizon / wall:6.1f}x faster than real time (aim: >= 10x)")
    print(f"  per step: env.step       {1e6 * statistics.median(envs):8.1f} us")
    print(f"  per step: agent.act      {1e6 * statistics.median(acts):8.1f} us, of which")
    print(f"    3 GAP-EKF updates      {1e6 * statistics.median(nets):8.1f} us")
    print(f"    privileged M, C, F     {1e6 * statistics.median(privs):8.1f} us")
    print(f"    fuzzy gain (3 joints)  {1e6 * statistics.median(fuzzies):8.1f} us")
    return {"horizon": args.horizon, "wall": wall, "real_time_factor": args.horizon / wall,
            "env_us": 1e6 * statistics.median(envs), "act_us": 1e6 * statistics.median(acts),
            "networks_us": 1e6 * statistics.median(nets)}


if __name__ == "__main__":
    main()
