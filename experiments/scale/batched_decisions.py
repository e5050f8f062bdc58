"""What batching one trained model's decisions over its episodes would give, and whether it keeps the bits.

    python experiments/scale/batched_decisions.py [ROWS] [--labels LABEL ...]

A trained seed runs on 20 episodes of the default run (8 scenarios, 2 starts, 3 noise seeds). Stepped in
lockstep on their own single envs, the 20 would share one policy forward per decision instead of 20. For the
first trained seed of every committed label this probe takes ROWS (default 20) real policy inputs (the
normalised inputs of the label's first decisions on paper-disturbed and noisy episodes) and compares, row by
row, the policy's own decision path (``mean_action_forward``, what the benchmark runs) with a batched
forward: each linear layer but the last as ``torch.bmm`` of 1-row matrices plus the bias, the last as
``torch.addmv`` row by row (``row_invariance.py`` found these equal to a one-row ``F.linear`` on random
weights). It prints the share of rows whose action differs by a bit, and the time of ROWS single forwards
against one batched forward (best of 20, one torch thread). ``--labels`` chooses fewer labels.
"""

import argparse
import time

import numpy as np
import torch

from sarf_gym.evaluation.benchmark import Episode, build_agent, saved_rl_agents
from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import _plain_mlp, mean_action_forward


def policy_inputs(label, model, rows):
    """The normalised policy inputs of the label's first decisions, ``rows`` of them."""
    inputs = []
    for scenario in ("paper-disturbed", "noisy"):
        env = make_eval_env(scenario, 0, "rest")
        agent, _ = build_agent(Episode(label, model, scenario, "rest", 0), env)
        obs, info = env.reset(seed=0)
        agent.reset(seed=0)
        for k in range(10 * rows):
            if k % agent.action_repeat == 0:
                x = agent.policy_input(obs)
                inputs.append(x if agent._normalize is None else agent._normalize(x))
                agent._k = 0  # policy_input advanced the agent's memory as a decision does
            obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
            if terminated or truncated:
                break
    return np.array(inputs[:rows], dtype=np.float32)


def mlp_layers(policy):
    """The (weight, bias) and activations of the decision path when it is a plain MLP, else None."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    if isinstance(policy, ActorCriticPolicy):
        modules = [*policy.mlp_extractor.policy_net, policy.action_net]
        extractor = policy.pi_features_extractor
    elif isinstance(policy, SACPolicy):
        modules = [*policy.actor.latent_pi, policy.actor.mu, torch.nn.Tanh()]
        extractor = policy.actor.features_extractor
    else:
        modules, extractor = list(policy.actor.mu), policy.actor.features_extractor
    if _plain_mlp(policy, extractor, modules) is None:
        return None
    activations = {torch.nn.Tanh: torch.tanh, torch.nn.ReLU: torch.relu}
    return [(m.weight, m.bias) if isinstance(m, torch.nn.Linear) else activations[type(m)] for m in modules]


def batched_forward(layers, x):
    last = max(i for i, layer in enumerate(layers) if type(layer) is tuple)
    for i, layer in enumerate(layers):
        if type(layer) is not tuple:
            x = layer(x)
        elif i < last:
            w, b = layer
            x = torch.bmm(x[:, None, :], w.T.expand(x.shape[0], *w.T.shape))[:, 0] + b
        else:
            w, b = layer
            x = torch.stack([torch.addmv(b, w, row) for row in x])
    return x


def best(function, repeats=20) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rows", nargs="?", type=int, default=20)
    parser.add_argument("--labels", nargs="+", default=None, help="default: every committed label")
    args = parser.parse_args(argv)
    rows = args.rows
    torch.set_num_threads(1)
    for label, paths in saved_rl_agents("agents/models", "agents/retired").items():
        if args.labels and label not in args.labels:
            continue
        model = str(paths[0])
        env = make_eval_env("paper-disturbed", 0, "rest")
        agent, _ = build_agent(Episode(label, model, "paper-disturbed", "rest", 0), env)
        agent.reset(seed=0)
        policy = agent._policy
        layers = mlp_layers(policy)
        if layers is None:
            print(f"{label}: not a plain MLP")
            continue
        x = torch.from_numpy(policy_inputs(label, model, rows))
        forward = mean_action_forward(policy)
        with torch.no_grad():
            alone = torch.cat([forward(x[i : i + 1]) for i in range(len(x))])
            together = batched_forward(layers, x)
            single = best(lambda forward=forward, x=x: [forward(x[i : i + 1]) for i in range(len(x))])
            batch = best(lambda layers=layers, x=x: batched_forward(layers, x))
        differ = (alone != together).any(1).float().mean().item()
        print(
            f"{label}: {len(x)} rows, differing {differ:4.0%}; {len(x)} forwards {1e6 * single:6.0f} us, "
            f"batched {1e6 * batch:5.0f} us ({single / batch:4.1f}x)"
        )


if __name__ == "__main__":
    main()
