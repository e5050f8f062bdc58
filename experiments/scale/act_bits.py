"""Whether a change to the classical agents kept their bits: record every registered agent's actions and a
digest of its telemetry over five 1.5 s cases, on each checkout, then compare the two records.

    python experiments/scale/act_bits.py OUT.npz [--agents NAME ...] [--smoke]
    python experiments/scale/act_bits.py --compare A.npz B.npz

Every speed-up of an agent's ``act`` (``docs/tried.md``, "Scale and speed") was held to its previous bits this
way (130 records: 13 agents x 5 cases x actions and telemetry), besides the tests and the main job's
``metrics.csv``. ``--smoke`` records two agents on one case.
"""

import argparse
import hashlib

import numpy as np

from sarf_gym import agents
from sarf_gym.evaluation import make_eval_env

CASES = (
    ("paper-disturbed", "reference"),
    ("paper-disturbed", "rest"),
    ("noisy", "reference"),
    ("payload", "rest"),
    ("multi-sine", "rest"),
)


def record(name: str, scenario: str, start: str) -> tuple[np.ndarray, np.ndarray]:
    """The agent's float32 actions over one 1.5 s episode, and a SHA-256 digest of its telemetry."""
    env = make_eval_env(scenario, 0, start, horizon=1.5, max_episode_steps=1500)
    agent = agents.make(name, env)
    obs, info = env.reset(seed=0)
    agent.reset()
    acts, tel = [], hashlib.sha256()
    done = False
    while not done:
        a = agent.act(obs, info)
        acts.append(np.asarray(a, dtype=np.float32))
        tel.update(repr(sorted((k, repr(v)) for k, v in agent.telemetry.items())).encode())
        obs, _, term, trunc, info = env.step(a)
        done = term or trunc
    return np.array(acts), np.frombuffer(tel.digest(), dtype=np.uint8)


def differing(a_path, b_path) -> tuple[int, list[str]]:
    """(records in A, the names of those that differ from B's or are missing there)."""
    a, b = np.load(a_path), np.load(b_path)
    return len(a.files), [k for k in a.files if k not in b.files or not np.array_equal(a[k], b[k])]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", metavar="OUT.npz")
    parser.add_argument("--agents", nargs="+", default=None, help="default: every registered agent")
    parser.add_argument("--smoke", action="store_true", help="pd and smc-sat on paper-disturbed from the reference")
    parser.add_argument("--compare", nargs=2, metavar=("A.npz", "B.npz"))
    args = parser.parse_args(argv)
    if args.compare:
        count, bad = differing(*args.compare)
        print(count, "records;", "differ:", bad if bad else "none")
        return
    if args.out is None:
        parser.error("give OUT.npz, or --compare A.npz B.npz")
    names = args.agents or (["pd", "smc-sat"] if args.smoke else agents.names())
    out = {}
    for name in names:
        for scenario, start in CASES[:1] if args.smoke else CASES:
            actions, digest = record(name, scenario, start)
            out[f"{name}|{scenario}|{start}"] = actions
            out[f"{name}|{scenario}|{start}|telemetry"] = digest
    np.savez(args.out, **out)
    print(len(out), "records")


if __name__ == "__main__":
    main()
