"""Which batched form of several trained policies gives every row the bits of its own policy alone.

    python experiments/scale/stacked_forms.py [--labels LABEL ...] [--rows N]

For each committed label (all its trained seeds), N real policy inputs per seed (the normalised inputs of
its first decisions on paper-disturbed and noisy episodes, ``batched_decisions.policy_inputs``), shuffled
across seeds, go through each form below, row i through its own seed's weights; it prints the share of rows
whose action differs in a bit from the policy's own decision path on that row alone (``mean_action_forward``
on a (1, in) tensor, what ``SB3Agent`` runs).

- ``bmm+addmv``: hidden layers as one ``torch.bmm`` of (B, 1, in) by the stacked weights viewed as ``w.T``,
  plus the bias; the last layer as ``torch.addmv`` row by row (``StackedPolicies``);
- ``bmm all``: the last layer as ``bmm`` too; ``baddbmm all``: the bias inside; ``contiguous w.T``: the stacked
  ``w.T`` copied to contiguous memory;
- ``vmap``: ``torch.func.vmap`` of the one-row ``F.linear`` path over the stacked weights;
- ``grouped``: the rows of each seed as one matrix through that seed's own ``F.linear``.

Measured 2026-12-25 (60 inputs a seed, 300 rows a label, every committed label: 65 policies):
``bmm+addmv`` 0 % on every label; every other form 87-100 % on the [64, 64] policies of PPO and SAC
(``bmm all``, ``baddbmm all`` and ``vmap`` 0 % on TD3's [256, 256] only, ``contiguous w.T`` and ``grouped``
91-93 % there too).
"""

import argparse

import numpy as np
import torch
from batched_decisions import policy_inputs

from sarf_gym.evaluation.benchmark import Episode, build_agent, saved_rl_agents
from sarf_gym.evaluation.rollout import make_eval_env
from sarf_gym.rl.sb3_agent import mean_action_forward, mean_action_layers
from sarf_gym.rl.stacked_policy import StackedPolicies

linear = torch.nn.functional.linear


def _bmm(x, w, b):
    return torch.bmm(x[:, None, :], w.transpose(1, 2))[:, 0] + b


def _baddbmm(x, w, b):
    return torch.baddbmm(b[:, None, :], x[:, None, :], w.transpose(1, 2))[:, 0]


def _contiguous(x, w, b):
    return torch.bmm(x[:, None, :], w.transpose(1, 2).contiguous())[:, 0] + b


def _stacked(rows, x, hidden, last=None):
    """Row i through ``rows[i]`` (functional steps of one shape): each linear layer one batched call."""
    final = max(k for k, s in enumerate(rows[0]) if type(s) is tuple)
    for k, step in enumerate(rows[0]):
        if type(step) is not tuple:
            x = step(x)
            continue
        w, b = torch.stack([r[k][0] for r in rows]), torch.stack([r[k][1] for r in rows])
        x = (last or hidden)(x, w, b) if k == final else hidden(x, w, b)
    return x


def _vmapped(rows, x):
    flat = [torch.stack([r[k][j] for r in rows]) for k, s in enumerate(rows[0]) if type(s) is tuple for j in (0, 1)]

    def one(xi, *params):
        it = iter(params)
        for step in rows[0]:
            xi = linear(xi[None], next(it), next(it))[0] if type(step) is tuple else step(xi)
        return xi

    return torch.func.vmap(one)(x, *flat)


def _grouped(rows, x, owner):
    out = torch.empty(x.shape[0], 3)
    for p in np.unique(owner):
        index = np.flatnonzero(owner == p)
        y = x[index]
        for step in rows[index[0]]:
            y = linear(y, *step) if type(step) is tuple else step(y)
        out[index] = y
    return out


def forms(rows, x, owner, policies) -> dict:
    return {
        "bmm+addmv": torch.from_numpy(StackedPolicies(policies).forward(x).numpy()),
        "bmm all": _stacked(rows, x, _bmm),
        "baddbmm all": _stacked(rows, x, _baddbmm),
        "contiguous w.T": _stacked(rows, x, _contiguous),
        "vmap": _vmapped(rows, x),
        "grouped": _grouped(rows, x, owner),
    }


def label_inputs(label, paths, rows):
    """``(x, owner, policies)``: the label's policy inputs shuffled across its seeds, and each seed's policy."""
    xs, owner, policies = [], [], []
    for p, path in enumerate(paths):
        agent, _ = build_agent(Episode(label, str(path), "paper-nominal", "rest", 0), make_eval_env("paper-nominal"))
        agent.reset()
        policies.append(agent._policy)
        xs.append(policy_inputs(label, str(path), rows))
        owner += [p] * len(xs[-1])
    order = np.random.default_rng(0).permutation(len(owner))
    return torch.from_numpy(np.concatenate(xs)[order]), np.array(owner)[order], policies


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labels", nargs="+", default=None, help="default: every committed label")
    parser.add_argument("--rows", type=int, default=60, help="policy inputs per trained seed (default 60)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    for label, paths in saved_rl_agents("agents/models", "agents/retired").items():
        if args.labels and label not in args.labels:
            continue
        x, owner, policies = label_inputs(label, paths, args.rows)
        with torch.no_grad():
            alone = torch.cat([mean_action_forward(policies[p])(x[i : i + 1]) for i, p in enumerate(owner)])
            rows = [mean_action_layers(policies[p]) for p in owner]
            results = forms(rows, x, owner, [policies[p] for p in owner])
        shares = ", ".join(f"{name} {(y != alone).any(1).float().mean().item():.0%}" for name, y in results.items())
        print(f"{label} ({len(owner)} rows of {len(paths)} seeds): rows differing: {shares}", flush=True)


if __name__ == "__main__":
    main()
