"""The cost of observation noise in the batched ScaraRRP-v0: a step with the ``noisy`` scenario's noise
against the same step without noise, in the same run (both backends).

    python -m sarf_gym.benchmarks.observation_noise [--envs 1024] [--seconds 2] [--repeats 3]

Env-steps per second with one fixed action array drawn uniformly in [-1, 1] (seed 0); ``noise cost`` is
the noisy step's time over the noise-free step's (1.0 means free). The two envs differ only in
``position_noise`` and ``velocity_noise`` (1e-3, 1e-2), each measured ``--repeats`` times interleaved, best
rate kept. Runs on any checkout of the package (it uses only ``gym.make_vec``), so the same script
measures a commit before a change and after it.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import sarf_gym  # noqa: F401
from sarf_gym._utils.validation import description, distinct, int_argument, positive_argument
from sarf_gym.benchmarks.vector_env import rate
from sarf_gym.physics.backends import BACKENDS

__all__ = ["NOISE", "rate", "main"]

NOISE = {"position_noise": 1e-3, "velocity_noise": 1e-2}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--envs", type=int_argument(1), default=1024, help="batched envs, >= 1")
    parser.add_argument("--seconds", type=positive_argument, default=2.0, help="timing window per measurement, > 0")
    parser.add_argument("--repeats", type=int_argument(1), default=3, help="measurements per env (best kept), >= 1")
    parser.add_argument("--backends", nargs="+", default=["numba", "numpy"], choices=BACKENDS)
    args = parser.parse_args(argv)
    try:
        distinct("--backends", args.backends)
    except ValueError as exc:
        parser.error(str(exc))
    n = args.envs
    results = {}
    print(f"N = {n}; env-steps/s (best of {args.repeats}); noise cost = noise-free rate / noisy rate")
    print(f"{'backend':>8} {'noise-free':>12} {'noisy':>12} {'us/env-step free':>17} {'noisy':>8} {'noise cost':>11}")
    for backend in args.backends:
        envs = {
            kind: gym.make_vec(
                "ScaraRRP-v0",
                num_envs=n,
                vectorization_mode="vector_entry_point",
                scenario="paper-disturbed",
                backend=backend,
                **options,
            )
            for kind, options in (("free", {}), ("noisy", NOISE))
        }
        best = {"free": 0.0, "noisy": 0.0}
        for _ in range(args.repeats):
            for kind, venv in envs.items():
                best[kind] = max(best[kind], rate(venv, n, args.seconds))
        cost = best["free"] / best["noisy"]
        results[backend] = {**best, "cost": cost}
        print(
            f"{backend:>8} {best['free']:>12.4g} {best['noisy']:>12.4g} {1e6 / best['free']:>17.3f} "
            f"{1e6 / best['noisy']:>8.3f} {cost:>10.2f}x"
        )
    return results


if __name__ == "__main__":
    main()
