"""``sarf-evaluate`` (and ``python baselines/evaluate.py``): every agent, every scenario, both starts.

    sarf-evaluate                                  # everything, into ./results (trained agents from ./agents/models)
    sarf-evaluate --agents pd rbf-fuzzy-vsc --scenarios paper-disturbed --no-figures --out /tmp/r

Writes (atomically: a crash leaves the previous results intact):

- ``metrics.csv``: long form, columns ``agent, scenario, start, seed, joint, metric, value, train_seed``
  (``train_seed`` is empty for classical agents; RL agents have one row set per trained seed)
- ``summary.md``: the headline tables (worst joint per metric, mean over seeds; for RL agents the mean
  over trained seeds with a 95 % confidence interval, Student t)
- ``table2.md``: the paper's Table 2 next to the measured per-second network MSE
- ``figures/*.png``: the paper's Figs. 7-20 for rbf-fuzzy-vsc on both paper scenarios, and comparisons

Trained RL agents are found under ``agents/models/`` (``--models DIR``), each label (``sac``, ``ppo``...)
with all its trained seeds. Rewriting the project README's results section is a separate step
(:mod:`sarf_gym.evaluation.readme`) that ``python baselines/evaluate.py`` runs after a default run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sarf_gym import agents as agent_registry
from sarf_gym.evaluation import report
from sarf_gym.evaluation.benchmark import CLASSICAL_AGENTS, episodes, run_episodes, saved_rl_agents
from sarf_gym.evaluation.rollout import EVAL_SCENARIOS, RANDOM_SCENARIOS, STARTS
from sarf_gym.provenance import git_commit

__all__ = ["main", "parse_args"]


def parse_args(argv, root: Path, prog: str):
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--models", default=str(root / "agents" / "models"))
    rl_agents = saved_rl_agents(pre.parse_known_args(argv)[0].models)
    known_agents = agent_registry.names() + list(rl_agents)
    parser = argparse.ArgumentParser(prog=prog, description="Run every agent on every scenario; write results/.")
    parser.add_argument("--agents", nargs="+", default=list(CLASSICAL_AGENTS) + list(rl_agents), metavar="NAME",
                        help=f"agents to run (known: {', '.join(known_agents)})")
    parser.add_argument("--scenarios", nargs="+", default=list(EVAL_SCENARIOS), metavar="NAME",
                        help=f"scenarios (known: {', '.join(EVAL_SCENARIOS)})")
    parser.add_argument("--starts", nargs="+", default=list(STARTS), choices=STARTS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2],
                        help="seeds of the random scenarios (%s); the others are deterministic and run "
                             "with the first seed only" % ", ".join(RANDOM_SCENARIOS))
    parser.add_argument("--models", default=str(root / "agents" / "models"),
                        help="where trained RL agents are found (default: agents/models/)")
    parser.add_argument("--out", default=str(root / "results"), help="output directory (default: results/)")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    args = parser.parse_args(argv)
    for name in args.agents:
        if name not in known_agents:
            parser.error(f"unknown agent {name!r}; known agents: {', '.join(known_agents)}")
    for name in args.scenarios:
        if name not in EVAL_SCENARIOS:
            parser.error(f"unknown scenario {name!r}; known scenarios: {', '.join(EVAL_SCENARIOS)}")
    args.rl_agents = {name: paths for name, paths in rl_agents.items() if name in args.agents}
    return args


def output_files(rows, kept, args, provenance: str) -> dict[str, bytes]:
    """Every file of the result set, by path relative to the output directory."""
    files = {"metrics.csv": report.metrics_csv(rows).encode(),
             "summary.md": report.summary_markdown(rows, args.agents, args.scenarios, args.starts, args.seeds,
                                                   provenance).encode()}
    table2 = report.table2_file(kept, provenance)
    if table2 is not None:
        files["table2.md"] = table2.encode()
    if not args.no_figures:
        files.update(report.figure_files(kept, rows, args.agents, args.scenarios, args.starts, list(args.rl_agents)))
    return files


def main(argv=None, *, root: Path | str | None = None, prog: str = "sarf-evaluate") -> int:
    """Run the benchmark. ``root`` is where ``agents/models`` and ``results`` are by default (the current
    directory for the installed command, the checkout for ``python baselines/evaluate.py``)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    root = Path.cwd() if root is None else Path(root)
    args = parse_args(argv, root, prog)
    commit, dirty = git_commit(root)  # before the run: the code that runs, not what HEAD is by its end
    provenance = report.provenance_line(" ".join([prog, *argv]), commit, dirty)
    started = time.perf_counter()
    jobs = episodes(args.agents, args.scenarios, args.starts, args.seeds, args.rl_agents)
    rows, kept = run_episodes(jobs, args.seeds[0])
    files = output_files(rows, kept, args, provenance)
    report.write_outputs(Path(args.out), files)
    print(f"wrote {len(files)} files to {args.out} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
