"""Each agent's single-step ``act`` on recorded observations, and the RL labels' batched episodes against their
episodes one by one, measured in one run.

    python -m sarf_gym.benchmarks.act_time [--agents NAME ...] [--labels LABEL ...] [--horizon 1.0]
                                           [--batched-labels LABEL ...] [--models DIR]

**act per step.** For each classical agent and each trained RL label (its first trained seed) one episode of
paper-disturbed from the reference start is recorded (``obs``, ``info`` and the actions), then replayed: the
agent reset, ``act`` called on each recorded step in order and timed (``time.perf_counter``; an agent whose
state follows its own actions sees exactly the episode it made; each replayed action is checked against its
record): :mod:`sarf_gym.evaluation.act_timing`. The figure is the mean wall time a step, the best of
``--repeats``, against the env's own step on the same actions (``env.unwrapped.step`` replayed; the two
replays alternate, so that both see the load of the moment): ``ratio`` is act / env step. It is the
per-agent compute cost that a batched RL episode cannot give (a batched step's time is shared by its
rows), and the figure a per-agent ``compute_time_per_step_us`` column takes.

**batched episodes.** For each of ``--batched-labels`` (default ``ppo-tracking-64envs`` and ``ppo-residual-smc-dob``),
all its episodes of the main job (every trained seed, scenario, start, and the noisy scenario's three seeds)
run one by one (``run_episode``, as ``--workers 1`` runs them) and then batched
(:func:`~sarf_gym.evaluation.batched_rollout.run_rl_episodes_batched`, one batched env a scenario), both in
this process after a warm-up; the ratio is the speed-up. The rows are compared too (equal but for the
timing metric).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sarf_gym._utils.validation import description, int_argument, number_argument
from sarf_gym.evaluation.act_timing import act_time, env_step_time, record
from sarf_gym.evaluation.benchmark import CLASSICAL_AGENTS, Episode, build_agent, episodes, run_episode, saved_rl_agents
from sarf_gym.evaluation.rollout import EVAL_SCENARIOS, STARTS

__all__ = ["batched_speedup", "main", "BATCHED_LABELS"]

#: The labels whose main-job episodes are timed one by one and batched: a pure policy and a vectorised base.
BATCHED_LABELS = ("ppo-tracking-64envs", "ppo-residual-smc-dob")
TIMING = "compute_time_per_step_us"


def _untimed(rows) -> list:
    return [row for row in rows if row[5] != TIMING]


def batched_speedup(label: str, paths, scenarios=EVAL_SCENARIOS, seeds=(0, 1, 2)) -> dict:
    """Wall time of the label's main-job episodes (of ``scenarios``) one by one and batched (after a warm-up
    of each path)."""
    from sarf_gym.evaluation.batched_rollout import run_rl_episodes_batched

    jobs = episodes([label], list(scenarios), list(STARTS), list(seeds), {label: paths})
    warm = [Episode(label, str(paths[0]), "paper-nominal", "reference", 0)]
    run_episode(warm[0], False)
    run_rl_episodes_batched(warm, False, build_agent)
    start = time.perf_counter()
    single = [run_episode(job, False)[0] for job in jobs]
    one_by_one = time.perf_counter() - start
    start = time.perf_counter()
    batched = [rows for rows, _ in run_rl_episodes_batched(jobs, False, build_agent)]
    together = time.perf_counter() - start
    equal = all(_untimed(a) == _untimed(b) for a, b in zip(single, batched))
    return {"episodes": len(jobs), "one_by_one": one_by_one, "batched": together, "rows_equal": equal}


def _parser(root: Path) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m sarf_gym.benchmarks.act_time", description=description(__doc__))
    parser.add_argument("--agents", nargs="*", default=list(CLASSICAL_AGENTS), help="classical agents (default: the run's)")
    parser.add_argument("--labels", nargs="*", default=None, help="RL labels (default: every one under --models)")
    parser.add_argument("--batched-labels", nargs="*", default=list(BATCHED_LABELS), help="labels timed batched")
    parser.add_argument(
        "--batched-scenarios", nargs="+", default=list(EVAL_SCENARIOS), choices=EVAL_SCENARIOS, help="default: the run's"
    )
    parser.add_argument("--models", default=str(root / "agents" / "models"), help="the trained agents (default: agents/models)")
    parser.add_argument("--horizon", type=number_argument(gt=0.0), default=1.0, help="recorded episode, s (default 1)")
    parser.add_argument("--repeats", type=int_argument(1), default=3, help="replays, the best kept (default 3)")
    return parser


def _act_rows(args, rl: dict) -> dict:
    """``{agent: (act s/step, env s/step)}`` for the classical agents and the labels' first trained seeds."""
    from sarf_gym.rl.sb3_agent import use_one_torch_thread

    use_one_torch_thread()
    out = {}
    agents = [(name, None) for name in args.agents] + [(label, str(rl[label][0])) for label in args.labels]
    for name, model in agents:
        steps, actions = record(name, model, args.horizon)
        # the two replays alternate, so that both see the machine's load of the moment; the best of each kept
        pairs = [(act_time(name, model, steps, 1, actions), env_step_time(actions, args.horizon, 1)) for _ in range(args.repeats)]
        act, env = min(a for a, _ in pairs), min(e for _, e in pairs)
        out[name] = (act, env)
        print(f"{name:38s} {1e6 * act:9.1f} {1e6 * env:9.1f} {act / env:7.2f}", flush=True)
    return out


def main(argv=None, *, root: Path | str | None = None) -> dict:
    """Measure, print and return ``{"act": {agent: (act s, env step s)}, "batched": {label: walls}}``; ``root``
    holds ``agents/models`` (default: the current directory)."""
    args = _parser(Path.cwd() if root is None else Path(root)).parse_args(argv)
    rl = saved_rl_agents(Path(args.models))
    args.labels = list(rl) if args.labels is None else args.labels
    for label in [*args.labels, *args.batched_labels]:
        if label not in rl:
            raise SystemExit(f"unknown RL label {label!r} under {args.models}; known: {', '.join(rl)}")
    print(
        f"act per step on recorded paper-disturbed observations ({args.horizon:g} s, best of {args.repeats}); "
        "ratio = act / env step"
    )
    print(f"{'agent':38s} {'act us':>9s} {'env us':>9s} {'ratio':>7s}")
    acts = _act_rows(args, rl)
    batched = {}
    for label in args.batched_labels:
        batched[label] = result = batched_speedup(label, rl[label], args.batched_scenarios)
        print(
            f"{label}: {result['episodes']} main-job episodes one by one {result['one_by_one']:.1f} s, batched "
            f"{result['batched']:.1f} s, speed-up {result['one_by_one'] / result['batched']:.1f}x; rows equal but "
            f"for the timing: {result['rows_equal']}",
            flush=True,
        )
    return {"act": acts, "batched": batched}


if __name__ == "__main__":
    main()
