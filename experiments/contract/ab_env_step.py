"""A/B of the single env's step: another revision's ``sarf_gym/envs/scara_rrp.py`` against this checkout's,
with Pendulum-v1, in one process (the machine's load then slows all three alike).

    python experiments/contract/ab_env_step.py 2637045 [--blocks 40] [--steps 2000]

The other revision's env module is loaded beside this checkout's (it uses this checkout's physics, cost and
signature functions, so only the env module differs); the three envs are stepped with a zero action in
alternating blocks, each timed in thread CPU time; the minimum per env is printed, with the ratios
Pendulum-v1 / env (>= 1: faster than Pendulum-v1). An A/B for a loaded machine (its load slows the three envs
alike), not a benchmark: ``python benchmarks/bench_env_step.py`` is the benchmark.
"""

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from sarf_gym.envs.scara_rrp import ScaraRRPEnv
from sarf_gym.envs.signature import OPTIONS_MARKER

ROOT = Path(__file__).resolve().parents[2]


def env_module_at(revision: str):
    source = subprocess.run(
        ["git", "show", f"{revision}:sarf_gym/envs/scara_rrp.py"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout
    if OPTIONS_MARKER not in source:  # revisions before the docstring spec: give the decorator its marker
        source = source.replace(
            "class ScaraRRPEnv(gym.Env):\n", f'class ScaraRRPEnv(gym.Env):\n    """\n    {OPTIONS_MARKER}\n    """\n', 1
        )
    path = Path(tempfile.mkdtemp()) / "other_scara_rrp.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("other_scara_rrp", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision")
    parser.add_argument("--blocks", type=int, default=40)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args(argv)
    envs = {
        args.revision: env_module_at(args.revision).ScaraRRPEnv(),
        "this": ScaraRRPEnv(),
        "Pendulum-v1": gym.make("Pendulum-v1").unwrapped,
    }
    actions = {name: np.zeros(1 if name == "Pendulum-v1" else 3, np.float32) for name in envs}
    best = dict.fromkeys(envs, float("inf"))
    for _ in range(args.blocks):
        for name, env in envs.items():
            env.reset(seed=0)
            step, action = env.step, actions[name]
            t0 = time.thread_time()
            for _ in range(args.steps):
                step(action)
            best[name] = min(best[name], (time.thread_time() - t0) / args.steps * 1e6)
    for name, us in best.items():
        print(f"{name:<12} {us:6.2f} us/step   ratio Pendulum-v1 / env {best['Pendulum-v1'] / us:.3f}")
    return best


if __name__ == "__main__":
    main(sys.argv[1:])
