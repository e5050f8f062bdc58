"""The batched ScaraRRP-v0 (both backends) against SyncVectorEnv of single envs, and SB3 PPO's training
FPS on it against DummyVecEnv, measured in one run.

    python -m sarf_gym.benchmarks.vector_env [--sizes 1 64 1024 4096 16384] [--sync-max 256] [--ppo-envs 16]

Env-steps per second with one fixed action array drawn uniformly in [-1, 1] (seed 0), the same for every
env type. SyncVectorEnv is measured up to ``--sync-max`` envs (it scales linearly: its rate per env-step
is flat), and the ratio at larger N uses its rate at that N. Single thread: the numba kernels are not
parallel and numpy does not thread these element-wise operations.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import sarf_gym  # noqa: F401
from sarf_gym._utils.optional import require
from sarf_gym._utils.validation import description, distinct, int_argument, positive_argument

__all__ = ["rate", "ppo_fps", "main"]


def rate(venv, n_envs: int, seconds: float) -> float:
    venv.reset(seed=0)
    action = np.random.default_rng(0).uniform(-1.0, 1.0, (n_envs, 3)).astype(np.float32)
    venv.step(action)
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(action)
        steps += 1
    return steps * n_envs / (time.perf_counter() - t0)


def ppo_fps(venv, timesteps: int) -> float:
    torch = require("torch", "rl", "The PPO benchmark")
    PPO = require("stable_baselines3", "rl", "The PPO benchmark").PPO
    from sarf_gym.rl.training import silent_logger

    torch.set_num_threads(1)
    n = venv.num_envs
    model = PPO("MlpPolicy", venv, n_steps=max(2048 // n, 8), batch_size=256, n_epochs=2, seed=0, device="cpu")
    model.set_logger(silent_logger())
    t0 = time.perf_counter()
    model.learn(timesteps)
    return timesteps / (time.perf_counter() - t0)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument(
        "--sizes",
        type=int_argument(1),
        nargs="+",
        default=[1, 64, 1024, 4096, 16384],
        help="batched env sizes N, each >= 1 and once",
    )
    parser.add_argument("--sync-max", type=int_argument(1), default=256, help="largest SyncVectorEnv measured, >= 1")
    parser.add_argument("--seconds", type=positive_argument, default=2.0, help="timing window per measurement, > 0")
    parser.add_argument("--ppo-envs", type=int_argument(1), default=16, help="envs of the PPO measurement, >= 1")
    parser.add_argument("--ppo-steps", type=int_argument(1), default=16384, help="agent steps of the PPO measurement, >= 1")
    args = parser.parse_args(argv)
    try:
        distinct("--sizes", args.sizes)
    except ValueError as exc:
        parser.error(str(exc))

    results = {"batched": {}, "numpy": {}, "sync": {}}
    print("env-steps/s; ratio = batched / SyncVectorEnv")
    print(f"{'N':>6} {'numba (default)':>16} {'numpy backend':>14} {'SyncVectorEnv':>14} {'ratio':>7} {'numpy ratio':>12}")
    for n in args.sizes:
        rates = {}
        for backend in ("numba", "numpy"):
            venv = gym.make_vec("ScaraRRP-v0", num_envs=n, vectorization_mode="vector_entry_point", backend=backend)
            rates[backend] = rate(venv, n, args.seconds)
        results["batched"][n], results["numpy"][n] = rates["numba"], rates["numpy"]
        m = min(n, args.sync_max)
        if m not in results["sync"]:
            sync = gym.vector.SyncVectorEnv([lambda: gym.make("ScaraRRP-v0") for _ in range(m)])
            results["sync"][m] = rate(sync, m, args.seconds)
        sync_rate = results["sync"][m]
        note = "" if m == n else f" (SyncVectorEnv at N = {m})"
        print(
            f"{n:>6} {rates['numba']:>16,.0f} {rates['numpy']:>14,.0f} {sync_rate:>14,.0f} "
            f"{rates['numba'] / sync_rate:>7.1f} {rates['numpy'] / sync_rate:>12.1f}{note}"
        )

    DummyVecEnv = require("stable_baselines3.common.vec_env", "rl", "The PPO benchmark").DummyVecEnv
    from sarf_gym.rl.vec_env import make_sb3_vec_env

    n = args.ppo_envs
    fps_batched = ppo_fps(make_sb3_vec_env(n), args.ppo_steps)
    fps_dummy = ppo_fps(DummyVecEnv([lambda: gym.make("ScaraRRP-v0") for _ in range(n)]), args.ppo_steps)
    print(
        f"SB3 PPO, {n} envs, {args.ppo_steps} steps: batched {fps_batched:,.0f} FPS, DummyVecEnv "
        f"{fps_dummy:,.0f} FPS, ratio {fps_batched / fps_dummy:.2f}"
    )
    results["ppo"] = {"batched": fps_batched, "dummy": fps_dummy}
    return results


if __name__ == "__main__":
    main()
