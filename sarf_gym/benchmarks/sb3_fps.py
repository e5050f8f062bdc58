"""SB3 training FPS on ScaraRRP-v0 (as :mod:`sarf_gym.rl.training` sets it up) next to the same algorithm and
hyperparameters on gymnasium's Pendulum-v1, measured in one run.

    python -m sarf_gym.benchmarks.sb3_fps [--steps 3000] [--algos ppo sac td3]

torch runs on one thread (faster for these small MLPs on 2 cores, and immune to a busy neighbour).
ScaraRRP-v0 is wrapped as in training: ActionRepeat(10), so one agent step is 10 env steps.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from sarf_gym._utils.optional import require
from sarf_gym._utils.validation import description, distinct, int_argument
from sarf_gym.rl.agent_files import FEEDFORWARD_ALGOS
from sarf_gym.rl.sb3_agent import ALGOS  # names only: SB3 and torch are imported by main, after the arguments

__all__ = ["fps", "main"]

PURPOSE = "The SB3 FPS benchmark"


def fps(train, algo: str, env_id: str, steps: int) -> float:
    Monitor = require("stable_baselines3.common.monitor", "rl", PURPOSE).Monitor
    vec_env = require("stable_baselines3.common.vec_env", "rl", PURPOSE)
    hp = train.load_hyperparams(algo)
    kwargs, normalize, n_envs, _ = train.split_hyperparams(hp, algo)
    if algo == "ppo":
        kwargs["n_steps"] = min(kwargs.get("n_steps", 512), max(steps // n_envs, 64))
        kwargs["batch_size"] = min(kwargs.get("batch_size", 64), kwargs["n_steps"] * n_envs)
    if algo in ("sac", "td3"):
        kwargs["learning_starts"] = min(kwargs.get("learning_starts", 100), steps // 4)
    if env_id == "ScaraRRP-v0":
        specs = train.wrapper_specs(hp)
        make = lambda: Monitor(train.wrap(gym.make(env_id, **hp.get("env_kwargs", {})), specs))  # noqa: E731
    else:
        make = lambda: Monitor(gym.make(env_id))  # noqa: E731
        kwargs.pop("action_noise", None)
        if hp.get("noise_type") == "normal":
            NormalActionNoise = require("stable_baselines3.common.noise", "rl", PURPOSE).NormalActionNoise
            kwargs["action_noise"] = NormalActionNoise(np.zeros(1), hp.get("noise_std", 0.1) * np.ones(1))
    venv = vec_env.DummyVecEnv([make for _ in range(n_envs)])
    if normalize is not None:
        venv = vec_env.VecNormalize(venv, **normalize)
    model = train.model_class(algo, kwargs)(env=venv, seed=0, device="cpu", **kwargs)
    model.set_logger(train.silent_logger())
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=description(__doc__))
    parser.add_argument("--steps", type=int_argument(1), default=3000, help="agent steps per measurement, >= 1")
    parser.add_argument("--algos", nargs="+", default=list(FEEDFORWARD_ALGOS), choices=ALGOS)
    args = parser.parse_args(argv)
    try:
        distinct("--algos", args.algos)
    except ValueError as exc:
        parser.error(str(exc))
    require("torch", "rl", PURPOSE).set_num_threads(1)
    from sarf_gym.rl import training as train

    results = {}
    print(f"{'algo':<5} {'ScaraRRP-v0 FPS':>16} {'Pendulum-v1 FPS':>16} {'ratio':>6}   (torch threads: 1)")
    for algo in args.algos:
        scara = fps(train, algo, "ScaraRRP-v0", args.steps)
        pend = fps(train, algo, "Pendulum-v1", args.steps)
        results[algo] = {"scara": scara, "pendulum": pend}
        print(f"{algo:<5} {scara:>16,.0f} {pend:>16,.0f} {scara / pend:>6.2f}")
    return results


if __name__ == "__main__":
    main()
