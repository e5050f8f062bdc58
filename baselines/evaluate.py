"""The benchmark: every agent, every scenario, both starts, the same rollout and metrics.

    python baselines/evaluate.py                       # everything, into results/
    python baselines/evaluate.py --agents pd rbf-fuzzy-vsc --scenarios paper-disturbed --no-figures --out /tmp/r

Writes (atomically: a crash leaves the previous results intact):

- ``metrics.csv``: long form, columns ``agent, scenario, start, seed, joint, metric, value, train_seed``
  (``train_seed`` is empty for classical agents; RL agents have one row set per trained seed)
- ``summary.md``: the headline tables (worst joint per metric, mean over seeds; for RL agents the mean
  over trained seeds with a 95 % confidence interval, Student t)
- ``table2.md``: the paper's Table 2 next to the measured per-second network MSE, two ways
- ``figures/*.png``: the paper's Figs. 7-20 for rbf-fuzzy-vsc on both paper scenarios, and comparisons

Trained RL agents are found under ``agents/models/`` (``--models DIR``), each label (``sac``, ``ppo``,
``ppo-residual-computed-torque``...) with all its trained seeds. With the default ``--out results`` it
also rewrites the README section between the ``<!-- results:begin -->`` and ``<!-- results:end -->`` markers.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import io
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sarf_gym import agents as agent_registry  # noqa: E402
from sarf_gym.evaluation import EVAL_SCENARIOS, RANDOM_SCENARIOS, STARTS, episode_metrics, make_eval_env, rollout  # noqa: E402
from sarf_gym.evaluation.table2 import table2_markdown, table2_rows  # noqa: E402
from sarf_gym.provenance import git_commit  # noqa: E402

MODELS = ROOT / "agents" / "models"

#: The classical agents of the default run (the registry may hold more).
CLASSICAL_AGENTS = ("rbf-fuzzy-vsc", "rbf-fuzzy-vsc-kd", "rbf-fuzzy-vsc-measured", "fuzzy-vsc-nominal", "smc-sign", "smc-sat",
                    "computed-torque", "pd")
HEADLINE = [("rms_error_after_1s", "RMS e after 1 s", ".2e"), ("max_error_after_1s", "max abs e after 1 s", ".2e"),
            ("settling_time", "settling (1e-2) [s]", ".3f"), ("torque_tv_per_s", "torque TV [/s]", ".3g"),
            ("torque_reversals_per_s", "reversals [/s]", ".3g"), ("torque_hf_share", "torque > 5 Hz", ".1e"),
            ("saturation_share", "at limit", ".3f"), ("compute_time_per_step_us", "compute [us/step]", ".3g")]


def saved_rl_agents(models_dir) -> dict:
    from sarf_gym.agents.rl import find_saved_agents

    return find_saved_agents(models_dir) if Path(models_dir).is_dir() else {}


def parse_args(argv=None):
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--models", default=str(MODELS))
    rl_agents = saved_rl_agents(pre.parse_known_args(argv)[0].models)
    known_agents = agent_registry.names() + list(rl_agents)
    parser = argparse.ArgumentParser(description="Run every agent on every scenario; write results/.")
    parser.add_argument("--agents", nargs="+", default=list(CLASSICAL_AGENTS) + list(rl_agents), metavar="NAME",
                        help=f"agents to run (known: {', '.join(known_agents)})")
    parser.add_argument("--scenarios", nargs="+", default=list(EVAL_SCENARIOS), metavar="NAME",
                        help=f"scenarios (known: {', '.join(EVAL_SCENARIOS)})")
    parser.add_argument("--starts", nargs="+", default=list(STARTS), choices=STARTS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2],
                        help="seeds of the random scenarios (%s); the others are deterministic and run "
                             "with the first seed only" % ", ".join(RANDOM_SCENARIOS))
    parser.add_argument("--models", default=str(MODELS), help="where trained RL agents are found (default: agents/models/)")
    parser.add_argument("--out", default=str(ROOT / "results"), help="output directory (default: results/)")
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


def episodes(args):
    for scenario in args.scenarios:
        seeds = args.seeds if scenario in RANDOM_SCENARIOS else args.seeds[:1]
        for start in args.starts:
            for seed in seeds:
                for agent in args.agents:
                    for path in args.rl_agents.get(agent, [None]):
                        yield agent, path, scenario, start, seed


def build_agent(name, path, env):
    if path is None:
        return agent_registry.make(name, env), ""
    from sarf_gym.agents.rl import SB3Agent

    agent = SB3Agent.load(env, path)
    return agent, str(agent.metadata["seed"])


def run(args):
    from tqdm import tqdm

    jobs = list(episodes(args))
    rows, kept = [], {}
    for agent_name, path, scenario, start, seed in tqdm(jobs, desc="episodes", unit="ep"):
        env = make_eval_env(scenario, seed, start)
        agent, train_seed = build_agent(agent_name, path, env)
        traj = rollout(env, agent, seed)
        env.close()
        for metric, values in episode_metrics(traj).items():
            for joint, value in enumerate(values, start=1):
                rows.append((agent_name, scenario, start, seed, joint, metric, float(value), train_seed))
        # keep what the figures and Table 2 need: one seed (and the first trained seed) per case
        if seed == args.seeds[0] and (agent_name, scenario, start) not in kept:
            kept[(agent_name, scenario, start)] = traj
    return rows, kept


def metrics_csv(rows) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["agent", "scenario", "start", "seed", "joint", "metric", "value", "train_seed"])
    writer.writerows((a, s, st, seed, j, m, repr(v), ts) for a, s, st, seed, j, m, v, ts in rows)
    return buf.getvalue()


def mean_and_ci(values) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student t; 0 for one value)."""
    from scipy import stats

    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float(values.mean()), 0.0
    half = stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values))
    return float(values.mean()), float(half)


def summary_tables(rows, args) -> str:
    """Per scenario and start: one row per agent, worst joint (max over joints) of the mean over seeds;
    for trained agents, the mean over trained seeds of that, with a 95 % confidence interval."""
    values = {}
    for agent, scenario, start, _seed, joint, metric, value, train_seed in rows:
        values.setdefault((agent, scenario, start, metric, train_seed), {}).setdefault(joint, []).append(value)
    lines = []
    for scenario in args.scenarios:
        for start in args.starts:
            n_seeds = len(args.seeds) if scenario in RANDOM_SCENARIOS else 1
            lines += [f"#### {scenario}, start {start} ({n_seeds} seed{'s' if n_seeds > 1 else ''}; worst joint)", "",
                      "| agent | " + " | ".join(h for _, h, _ in HEADLINE) + " |",
                      "|---|" + "---:|" * len(HEADLINE)]
            for agent in args.agents:
                train_seeds = sorted({k[4] for k in values if k[0] == agent and k[1] == scenario and k[2] == start})
                cells = []
                for metric, _, fmt in HEADLINE:
                    worst = [max(np.mean(values[(agent, scenario, start, metric, ts)][j]) for j in (1, 2, 3))
                             for ts in train_seeds]
                    worst = np.asarray(worst)
                    if np.any(np.isnan(worst)):
                        cells.append("n/a")
                    elif len(worst) == 1:
                        cells.append(format(worst[0], fmt))
                    elif not np.all(np.isfinite(worst)):  # e.g. a settling time that never came
                        finite = worst[np.isfinite(worst)]
                        cells.append("inf" if finite.size == 0 else
                                     f"inf in {worst.size - finite.size}/{worst.size} (others {format(finite.mean(), fmt)})")
                    else:
                        mean, half = mean_and_ci(worst)
                        cells.append(f"{format(mean, fmt)} ± {format(half, fmt)}")
                label = agent if len(train_seeds) <= 1 else f"{agent} ({len(train_seeds)} trained seeds)"
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines)


def provenance(argv) -> str:
    commit, dirty = git_commit(ROOT)
    command = "python baselines/evaluate.py" + ("" if not argv else " " + " ".join(argv))
    return (f"Generated by `{command}` on {dt.date.today().isoformat()}, commit {commit}"
            f"{' (with uncommitted changes)' if dirty else ''}; machine: {platform.machine()}, "
            f"{os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()}.")


def write_outputs(out: Path, files: dict[str, bytes]) -> None:
    """Write every file to a staging directory first, then move each into place (atomic per file)."""
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        for rel, data in files.items():
            path = staging / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        for rel in files:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def figure_files(kept, args) -> dict[str, bytes]:
    import matplotlib.pyplot as plt

    from sarf_gym.evaluation.figures import comparison_figure, paper_figures

    files = {}

    def png(fig):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        return buf.getvalue()

    for scenario in ("paper-nominal", "paper-disturbed"):
        for start in args.starts:
            traj = kept.get(("rbf-fuzzy-vsc", scenario, start))
            if traj is None:
                continue
            for name, fig in paper_figures(traj, f"rbf-fuzzy-vsc, {scenario}, start {start}").items():
                files[f"figures/{scenario}_{start}_{name}.png"] = png(fig)
    for scenario in args.scenarios:
        for start in args.starts:
            group = {a: kept[(a, scenario, start)] for a in args.agents if (a, scenario, start) in kept}
            if len(group) < 2:
                continue
            for quantity in ("error", "torque"):
                title = f"{'Position errors' if quantity == 'error' else 'Torques'}: {scenario}, start {start}"
                files[f"figures/compare_{scenario}_{start}_{quantity}.png"] = png(comparison_figure(group, quantity, title))
    return files


def update_readme(summary_md: str, table2_md: str, prov: str) -> None:
    readme = ROOT / "README.md"
    text = readme.read_text()
    begin, end = "<!-- results:begin -->", "<!-- results:end -->"
    if begin not in text or end not in text:
        return
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    key = [line for line in summary_md.splitlines()]
    wanted = []
    for section in ("paper-disturbed, start reference", "paper-disturbed, start rest"):
        block, take = [], False
        for line in key:
            if line.startswith("#### "):
                take = section in line
            if take:
                block.append(line)
        wanted += block
    body = "\n".join([
        "", prov, "",
        *wanted, "",
        "Table 2 (per-second MSE of the networks, rbf-fuzzy-vsc from the reference start):", "",
        table2_md, "",
        "All scenarios: [`results/summary.md`](results/summary.md); long form: "
        "[`results/metrics.csv`](results/metrics.csv); figures: [`results/figures/`](results/figures/).", "",
    ])
    tmp = readme.with_suffix(".md.tmp")
    tmp.write_text(head + begin + body + end + tail)
    os.replace(tmp, readme)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    prov = provenance(argv)  # before the run: the code that runs, not what HEAD is by its end
    started = time.perf_counter()
    rows, kept = run(args)
    summary = "\n".join(["# Benchmark summary", "", prov, "",
                         "Worst joint of each metric, mean over seeds; definitions in `sarf_gym/evaluation/metrics.py`.",
                         "", summary_tables(rows, args)])
    files = {"metrics.csv": metrics_csv(rows).encode(), "summary.md": summary.encode()}
    t2 = {s: kept[("rbf-fuzzy-vsc", s, "reference")] for s in ("paper-nominal", "paper-disturbed")
          if ("rbf-fuzzy-vsc", s, "reference") in kept}
    table2_md = ""
    if t2:
        table2_md = table2_markdown(table2_rows(t2))
        files["table2.md"] = "\n".join(["# Table 2 reproduced", "", prov, "",
                                        "Per-second MSE of the networks of rbf-fuzzy-vsc (privileged training), "
                                        "start on the reference. See the README for why the columns differ.", "",
                                        table2_md]).encode()
    if not args.no_figures:
        files.update(figure_files(kept, args))
    out = Path(args.out)
    write_outputs(out, files)
    if out.resolve() == (ROOT / "results").resolve() and argv == []:
        update_readme(summary, table2_md, prov)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
