"""Whether different trained policies can share one batched call with each row keeping its own bits.

    python experiments/scale/stacked_policies.py [--labels LABEL ...] [--seeds-per-label N]

The route left to the 60 s aim batches the agents themselves: one batched env per (scenario, start, seed)
whose rows are every trained seed, and one call per decision for all of them. Two things it needs, checked
here on the committed models:

- the policies of one architecture stacked (their weights as ``(N, in, out)``) and run as ``torch.bmm`` of
  1-row matrices for the hidden layers and ``torch.addmv`` row by row for the last: does every row get the
  bits of its own policy's decision path on its own input?
- the tracking features of ``(N, 15)`` observations: does every row get the bits of ``tracking_features``
  on its own ``(15,)`` observation (numpy's SIMD ``tanh`` on a longer array)?

It prints the share of rows that differ, and the time of the stacked forward against the rows' own
forwards (warm loop, one torch thread). Measured 2026-12-24: 0 % of rows differ for all five architectures
of the committed seeds (65 policies) when each stacked weight is its ``w`` viewed as ``w.T``, the layout
``F.linear`` hands BLAS; stacking ``w.T`` itself (a contiguous copy) makes 40-100 % of rows differ. The
features of 2000 rows at once: 0 % differ.
"""

import argparse
import time

import numpy as np
import torch
from batched_decisions import mlp_layers, policy_inputs

from sarf_gym.evaluation.benchmark import Episode, build_agent, saved_rl_agents
from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import mean_action_forward
from sarf_gym.tasks.features import tracking_features


def stacked_forward(layer_sets, x):
    """Row i through ``layer_sets[i]`` (all of one shape), in one call a layer."""
    n_layers = len(layer_sets[0])
    last = max(i for i, layer in enumerate(layer_sets[0]) if type(layer) is tuple)
    for k in range(n_layers):
        layer = layer_sets[0][k]
        if type(layer) is not tuple:
            x = layer(x)
        elif k < last:
            w = torch.stack([s[k][0] for s in layer_sets]).transpose(1, 2)  # each w.T as a view, as F.linear reads it
            b = torch.stack([s[k][1] for s in layer_sets])
            x = torch.bmm(x[:, None, :], w)[:, 0] + b
        else:
            x = torch.stack([torch.addmv(s[k][1], s[k][0], row) for s, row in zip(layer_sets, x)])
    return x


def policies(labels=None, seeds_per_label=None):
    """``{architecture: [(label, seed path, policy, layers)]}`` over the committed trained seeds (of ``labels``,
    the first ``seeds_per_label`` of each; default all)."""
    groups = {}
    for label, paths in saved_rl_agents("agents/models", "agents/retired").items():
        if labels and label not in labels:
            continue
        for path in paths[:seeds_per_label]:
            agent, _ = build_agent(Episode(label, str(path), "paper-nominal", "reference", 0), make_eval_env("paper-nominal"))
            agent.reset()
            layers = mlp_layers(agent._policy)
            if layers is None:
                continue
            shape = tuple(tuple(layer[0].shape) if type(layer) is tuple else layer.__name__ for layer in layers)
            groups.setdefault(shape, []).append((label, str(path), agent._policy, layers))
    return groups


def check_features() -> None:
    rng = np.random.default_rng(0)
    obs = (rng.standard_normal((2000, 15)) * 10.0 ** rng.uniform(-5, 1, (2000, 15))).astype(np.float32)
    previous = rng.uniform(-1, 1, (2000, 3)).astype(np.float32)
    batched = tracking_features(obs, previous)
    alone = np.stack([tracking_features(o, p) for o, p in zip(obs, previous)])
    print(f"tracking features of 2000 rows at once: rows differing from each row alone {np.mean((batched != alone).any(1)):.1%}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labels", nargs="+", default=None, help="default: every committed label")
    parser.add_argument("--seeds-per-label", type=int, default=None, help="default: every trained seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    check_features()
    for shape, members in policies(args.labels, args.seeds_per_label).items():
        x = torch.from_numpy(np.concatenate([policy_inputs(label, path, 1) for label, path, _, _ in members]))
        forwards = [mean_action_forward(policy) for _, _, policy, _ in members]
        with torch.no_grad():
            alone = torch.cat([f(x[i : i + 1]) for i, f in enumerate(forwards)])
            together = stacked_forward([layers for *_, layers in members], x)
            start = time.perf_counter()
            for _ in range(20):
                [f(x[i : i + 1]) for i, f in enumerate(forwards)]
            own = (time.perf_counter() - start) / 20
            start = time.perf_counter()
            for _ in range(20):
                stacked_forward([layers for *_, layers in members], x)
            stacked = (time.perf_counter() - start) / 20
        differ = (alone != together).any(1).float().mean().item()
        print(
            f"{len(members)} policies of layers {shape}: rows differing {differ:.0%}; their own forwards "
            f"{1e6 * own:.0f} us, stacked {1e6 * stacked:.0f} us (weights stacked on each call)"
        )


if __name__ == "__main__":
    main()
