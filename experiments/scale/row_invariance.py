"""Whether a batched torch forward gives each row the bits it gets alone (``F.linear`` on one row, what
SB3's ``predict`` runs in the benchmark: a gemv), float32, one thread.

    python experiments/scale/row_invariance.py [--rows 100]

For each layer shape of a [64, 64] policy (15 -> 64 -> 64 -> 3), the share of B = 100 rows whose output
differs from the row's ``F.linear`` alone: batched ``F.linear`` (a gemm), ``torch.bmm`` of 1-row matrices,
and ``torch.mv`` row by row; then a whole tanh MLP with bmm for the hidden layers and ``mv`` row by row for
the output layer.
"""

import argparse

import torch
from torch.nn.functional import linear

ROWS = 100


def bmm_layer(x, w, b):
    return torch.bmm(x[:, None, :], w.T.expand(x.shape[0], *w.T.shape))[:, 0] + b


def mv_layer(x, w, b):
    return torch.stack([torch.addmv(b, w, row) for row in x])


def share(batch, alone) -> str:
    return f"{(batch != alone).any(1).float().mean():4.0%}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=ROWS)
    rows = parser.parse_args(argv).rows
    torch.set_num_threads(1)
    torch.manual_seed(0)
    sizes = [(15, 64), (64, 64), (64, 3)]
    policy = [(torch.randn(o, i) / i**0.5, torch.randn(o) * 0.1) for i, o in sizes]
    for (i, o), (w, b) in zip(sizes, policy):
        x = torch.randn(rows, i)
        alone = torch.cat([linear(x[j : j + 1], w, b) for j in range(rows)])
        print(
            f"{i:2d} -> {o:2d}: rows differing from F.linear alone: batched F.linear {share(linear(x, w, b), alone)}, "
            f"bmm {share(bmm_layer(x, w, b), alone)}, mv row by row {share(mv_layer(x, w, b), alone)}"
        )
    x = torch.randn(rows, 15)
    alone, mixed = x, x
    for k, (w, b) in enumerate(policy):
        last = k == len(policy) - 1
        alone = torch.cat([linear(alone[j : j + 1], w, b) for j in range(rows)])
        mixed = mv_layer(mixed, w, b) if last else bmm_layer(mixed, w, b)
        if not last:
            alone, mixed = torch.tanh(alone), torch.tanh(mixed)
    print(f"tanh MLP, bmm hidden layers and mv output layer: rows differing from F.linear alone {share(mixed, alone)}")


if __name__ == "__main__":
    main()
