"""Wall time of a 5 s paper episode (env + a learning agent, online learning included) against 5 s of
simulated time, and the per-step cost of each part, measured in one run.

    python -m sarf_gym.benchmarks.baseline [--repeats 3] [--horizon 5.0] [--agents rbf-fuzzy-vsc rbf-fuzzy-vsc-ls]

Parts: the env step alone (replaying the episode's actions), the agent's ``act`` (all of it), the network
updates (replaying the episode's kept samples into fresh networks), the true terms as the agent evaluates
them (:class:`~sarf_gym.agents.model_terms.ModelTerms`) and as the env's ``info["privileged"]`` mapping
computes them on read, and the fuzzy gain (replaying the episode's s and s'). Besides the wall time, the
episode's CPU time (``time.process_time``) is reported: on a shared machine it is the figure that does not
count the time spent waiting for a core. The default learning agent is
``rbf-fuzzy-vsc`` (aim: >= 15x real time, 50x wished); ``rbf-fuzzy-vsc-ls`` runs the jointly
least-squares learner.
"""

from __future__ import annotations

import argparse
import statistics
import time

from sarf_gym import agents
from sarf_gym._utils.validation import description, distinct, int_argument, number_argument
from sarf_gym.agents.model_terms import ModelTerms
from sarf_gym.evaluation import make_eval_env

__all__ = ["DEFAULT_AGENTS", "measurable", "one_episode", "measure", "main"]

DEFAULT_AGENTS = ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-ls")
DT = 1e-3  # the paper episode's control period: the shortest horizon is one step


def measurable() -> list[str]:
    """The agents this benchmark can time: the learning ones, which take network hyperparameters (the
    rbf-fuzzy-vsc family). It replays their networks' updates and times their fuzzy gain; the others have
    no networks (and the PD and computed-torque agents no sliding surface either)."""
    return [name for name in agents.names() if "network" in (agents.parameters(name) or [])]


def one_episode(name: str, horizon: float):
    env = make_eval_env("paper-disturbed", 0, "reference", horizon=horizon, max_episode_steps=int(round(horizon / DT)))
    agent = agents.make(name, env)
    obs, info = env.reset(seed=0)
    agent.reset()
    actions, s_log, ds_log = [], [], []
    act_time = 0.0
    clock = time.perf_counter
    t0 = clock()
    c0 = time.process_time()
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
    return env, agent, actions, s_log, ds_log, wall, time.process_time() - c0, act_time


def _replayed_update_time(agent) -> float | None:
    """Seconds per step of the agent's network updates, replaying its kept samples into fresh networks; None
    for an agent that keeps none (``training="measured"`` learns through the measured torque's output map)."""
    data = agent.kept_samples()
    kept = min((len(xs) for xs, _ in data.values()), default=0)
    if kept == 0:
        return None
    fresh = {n: type(net)(net.n_inputs, net.n_outputs, **agent.network_params) for n, net in agent.networks.items()}
    t0 = time.perf_counter()
    for k in range(kept):
        for n, net in fresh.items():
            xs, ys = data[n]
            net.update_unchecked(xs[k], ys[k])
    return (time.perf_counter() - t0) / kept


def measure(name: str, horizon: float, repeats: int) -> dict:
    one_episode(name, min(horizon, 0.05))  # warm-up: numba compile or cache load
    walls, cpus, acts, envs, nets, privs, terms, fuzzies = [], [], [], [], [], [], [], []
    steps = 0
    for _ in range(repeats):
        env, agent, actions, s_log, ds_log, wall, cpu, act_time = one_episode(name, horizon)
        steps = len(actions)
        walls.append(wall)
        cpus.append(cpu)
        acts.append(act_time / steps)
        base = env.unwrapped
        base.reset(seed=0, options={"start": "reference"})
        t0 = time.perf_counter()
        infos = [base.step(a)[4] for a in actions]
        envs.append((time.perf_counter() - t0) / steps)
        t0 = time.perf_counter()
        for info in infos:
            p = info["privileged"]
            p["M"], p["C"], p["F"], p["G"]
        privs.append((time.perf_counter() - t0) / steps)
        true_terms = ModelTerms(base.plant)
        states = [(i["q"].tolist(), i["qd"].tolist(), i["t"]) for i in infos]
        t0 = time.perf_counter()
        for q, qd, t in states:
            true_terms.entries(q, qd, t)
        terms.append((time.perf_counter() - t0) / steps)
        nets.append(_replayed_update_time(agent))
        t0 = time.perf_counter()
        for s, ds in zip(s_log, ds_log):
            agent.fuzzy.gains(s, ds)
        fuzzies.append((time.perf_counter() - t0) / steps)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {
        "agent": name,
        "horizon": horizon,
        "steps": steps,
        "wall": wall,
        "real_time_factor": horizon / wall,
        "cpu": cpu,
        "cpu_real_time_factor": horizon / cpu,
        "terms_us": 1e6 * statistics.median(terms),
        "env_us": 1e6 * statistics.median(envs),
        "act_us": 1e6 * statistics.median(acts),
        "networks_us": None if None in nets else 1e6 * statistics.median(nets),
        "privileged_us": 1e6 * statistics.median(privs),
        "fuzzy_us": 1e6 * statistics.median(fuzzies),
        "n_networks": len(agent.networks),
        "backend": next(iter(agent.networks.values())).backend,
    }


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--repeats", type=int_argument(1), default=3, help="episodes per agent (median reported)")
    parser.add_argument(
        "--horizon", type=number_argument(ge=DT), default=5.0, help=f"simulated seconds per episode, >= {DT:g} (one step)"
    )
    parser.add_argument(
        "--agents",
        nargs="+",
        default=list(DEFAULT_AGENTS),
        choices=measurable(),
        metavar="AGENT",
        help=f"learning agents to time, among {', '.join(measurable())} (default: {' '.join(DEFAULT_AGENTS)})",
    )
    args = parser.parse_args(argv)
    try:
        distinct("--agents", args.agents)
    except ValueError as exc:
        parser.error(str(exc))
    results = {}
    for name in args.agents:
        r = measure(name, args.horizon, args.repeats)
        results[name] = r
        aim = " (aim: >= 15x, 50x wished)" if name == DEFAULT_AGENTS[0] else ""
        print(f"{name} on paper-disturbed, {args.horizon:g} s at 1 kHz ({r['steps']} steps), backend {r['backend']}")
        print(f"  episode wall time        {r['wall']:8.3f} s   -> {r['real_time_factor']:6.1f}x faster than real time{aim}")
        print(f"  episode CPU time         {r['cpu']:8.3f} s   -> {r['cpu_real_time_factor']:6.1f}x")
        print(f"  per step: env.step       {r['env_us']:8.1f} us")
        print(f"  per step: agent.act      {r['act_us']:8.1f} us, of which")
        updates = "     n/a (no kept samples to replay)" if r["networks_us"] is None else f"{r['networks_us']:8.1f} us"
        print(f"    {r['n_networks']} network updates      {updates}")
        print(
            f"    true terms (ModelTerms) {r['terms_us']:7.1f} us   (the env's info['privileged'] "
            f"mapping: {r['privileged_us']:.1f} us)"
        )
        print(f"    fuzzy gain (3 joints)  {r['fuzzy_us']:8.1f} us")
    first = results[args.agents[0]]
    return {**first, "agents": results}


if __name__ == "__main__":
    main()
