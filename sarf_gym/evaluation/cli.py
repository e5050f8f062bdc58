"""``sarf-evaluate`` (and ``python baselines/evaluate.py``): every agent, every scenario, both starts.

    sarf-evaluate                                  # everything, into ./results (trained agents from ./agents/models)
    sarf-evaluate --agents pd rbf-fuzzy-vsc --scenarios paper-disturbed --no-figures --out /tmp/r

Writes (atomically: a crash leaves the previous results intact):

- ``metrics.csv``: long form, columns ``agent, scenario, start, seed, joint, metric, value, train_seed``
  (``train_seed`` is empty for classical agents; RL agents have one row set per trained seed)
- ``summary.md``: the headline tables (worst joint per metric, mean over seeds; for RL agents the mean
  over trained seeds with a 95 % confidence interval, Student t)
- ``table2.md``: the paper's Table 2 next to the measured per-second network MSE (a priori, a posteriori,
  frozen), the frozen scores of the learning agents, and the tracker finding
- ``gains.md``: per scenario, each learning agent's gain over the same law on the nominal model
- ``rl_statistics.md``: rliable's interquartile mean over trained seeds and tasks, with bootstrap CIs
- ``figures/*.png``: the summary per start, the paper's Figs. 7-20 for rbf-fuzzy-vsc on both paper
  scenarios, the error and torque comparisons per scenario and start, the RL labels' performance profile
  and learning curves; ``figures/arm_paper-disturbed_rest.gif``: the arm under the paper's controller
  beside the best pure RL agent (``results/README.md`` describes each file)

Trained RL agents are found under ``agents/models/`` (``--models DIR``), each label (``sac``, ``ppo``...)
with all its trained seeds, and loaded from their safe files (:mod:`sarf_gym.rl.agent_files`: JSON and
safetensors, each checked against the agent's ``manifest.json`` before any episode). An agent saved in
SB3's pickled files only (``model.zip``, ``vecnormalize.pkl``) is refused, naming the file and the command
that converts it, unless ``--trust-pickle`` (unpickling runs any code the files hold). A run writes its
output directory and nothing else. In a checkout (``python baselines/evaluate.py``) a partial selection
(``--agents``, ``--scenarios``, ``--starts``, ``--seeds``, ``--models``, ``--no-figures``) is refused without
its own ``--out``, so that it cannot replace the full set in ``results/`` that the docs are built from.

Where the episodes run (the outputs are the same bytes however they ran, except the timing metric):

- ``--workers N`` (default: every core this process may use): N worker processes, each running whole
  episodes; the driver puts the results back in episode order and writes every file. ``--workers 1``
  runs them in this process.
- ``--ray [ADDRESS]``: the episodes as Ray tasks (the ``cluster`` extra): ``auto`` (the cluster this
  machine belongs to), ``ray://host:port`` (Ray Client) or ``host:port``; with no address, a local Ray
  instance of ``--workers`` CPUs on 127.0.0.1. Workers return rows and trajectories; only the driver
  writes. Trained agents travel with the tasks, so the nodes need sarf-gym installed but not the models.

Timing: ``compute_time_per_step_us`` is each agent's single-step ``act`` (``time.perf_counter``), replayed
in the driver after the episodes, with no worker running, on the observations of its own 1 s episode
(paper-disturbed from the reference start; the best of 3 replays; an RL label's first trained seed; a
learner's cost then is that of its first second, its networks still small):
:mod:`sarf_gym.evaluation.act_timing`. The episodes themselves run an RL label's seeds batched
(:mod:`sarf_gym.evaluation.batched_rollout`), where a per-row time would be a share of one call. The figure
still depends on the machine and its load: compare it between agents of one run. Every other output is
independent of where and in what order the episodes ran.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sarf_gym import agents as agent_registry
from sarf_gym._utils.provenance import git_commit
from sarf_gym._utils.validation import distinct, int_argument
from sarf_gym.evaluation.battery import AXES, DEFAULT_SIZE, QUICK_SIZE, BatterySize, axes_named, battery_episodes, run_battery
from sarf_gym.evaluation.benchmark import CLASSICAL_AGENTS, available_cores, episodes, run_episodes, saved_rl_agents
from sarf_gym.evaluation.rollout import EVAL_SCENARIOS, RANDOM_SCENARIOS, STARTS
from sarf_gym.reporting import report
from sarf_gym.rl.agent_files import CONVERT_COMMAND, check_agent
from sarf_gym.rl.cluster import address_argument  # no ray import: the address is checked as text
from sarf_gym.tasks.heldout import HELDOUT_COUNT

#: the metric of the agents' compute time, the only output that depends on the machine's load
TIMING_METRIC = "compute_time_per_step_us"

__all__ = ["main", "parse_args", "add_execution_args", "partial_selection", "SELECTION"]


def add_execution_args(parser: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--ray``: where the episodes run (see the module docstring)."""
    parser.add_argument(
        "--workers",
        type=int_argument(1),
        default=available_cores(),
        metavar="N",
        help="worker processes for the episodes (default: all %(default)s cores; 1: in this "
        "process); the outputs are the same but for the timing metric",
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        type=address_argument,
        metavar="ADDRESS",
        help="run the episodes as Ray tasks: 'auto', 'ray://host:port' or 'host:port' (a running "
        "cluster), or no address for a local Ray of --workers CPUs on 127.0.0.1 (needs the "
        "'cluster' extra)",
    )


def battery_size(quick: bool) -> BatterySize:
    return QUICK_SIZE if quick else DEFAULT_SIZE


def default_agents(rl_agents: dict, battery: bool = False, quick: bool = False) -> list[str]:
    """The agents of a full run: every classical agent and every saved RL label; for the battery, its size's
    classical agents and those of its RL labels that are saved."""
    if not battery:
        return list(CLASSICAL_AGENTS) + list(rl_agents)
    size = battery_size(quick)
    return list(size.classical) + [label for label in size.rl_labels if label in rl_agents]


def _add_battery_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--battery",
        action="store_true",
        help="run the graded robustness battery instead (results/robustness/; docs/robustness.md)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="with --battery: a first look (%d reference, agents %s, no RL)"
        % (QUICK_SIZE.references, ", ".join(QUICK_SIZE.classical)),
    )
    parser.add_argument(
        "--references",
        type=int_argument(1),
        default=None,
        metavar="N",
        help="with --battery: the held-out references per seed, >= 1 (default: %d; --quick %d; the distribution "
        "holds %d per seed)" % (DEFAULT_SIZE.references, QUICK_SIZE.references, HELDOUT_COUNT),
    )
    parser.add_argument(
        "--axes",
        nargs="+",
        default=[axis.name for axis in AXES],
        metavar="NAME",
        help=f"with --battery: the axes (known: {', '.join(axis.name for axis in AXES)})",
    )


def _build_parser(root: Path, prog: str, rl_agents: dict, known_agents: list[str], battery=False, quick=False):
    """The benchmark's options, their defaults the full run: every classical agent and every saved RL label
    (the battery's: those of its size, :func:`default_agents`)."""
    parser = argparse.ArgumentParser(prog=prog, description="Run every agent on every scenario; write results/.")
    parser.add_argument(
        "--agents",
        nargs="+",
        default=default_agents(rl_agents, battery, quick),
        metavar="NAME",
        help=f"agents to run (known: {', '.join(known_agents)})",
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=list(EVAL_SCENARIOS),
        metavar="NAME",
        help=f"scenarios (known: {', '.join(EVAL_SCENARIOS)})",
    )
    parser.add_argument("--starts", nargs="+", default=list(STARTS), choices=STARTS)
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int_argument(0),
        default=[0] if battery else [0, 1, 2],
        help="seeds (integers >= 0) of the random scenarios (%s); the others are deterministic "
        "and run with the first seed only; with --battery, the seeds of the held-out references and of the "
        "noise (default 0)" % ", ".join(RANDOM_SCENARIOS),
    )
    parser.add_argument(
        "--models", default=str(root / "agents" / "models"), help="where trained RL agents are found (default: agents/models/)"
    )
    parser.add_argument(
        "--out",
        default=str(root / "results" / "robustness" if battery else root / "results"),
        help="output directory (default: results/, with --battery results/robustness/)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument(
        "--trust-pickle",
        action="store_true",
        help="also load trained agents saved in SB3's pickled files only (model.zip, vecnormalize.pkl), "
        "which runs any code they hold: only agents you trust (better, convert them once: "
        f"{CONVERT_COMMAND} DIR)",
    )
    add_execution_args(parser)
    _add_battery_args(parser)
    return parser


def _check_args(parser: argparse.ArgumentParser, args, root: Path, rl_agents: dict, known_agents: list[str], full_set: bool):
    """Each parsed value checked (a usage error naming it); sets ``args.partial``, ``args.into_results`` and
    ``args.rl_agents`` (the selected labels' agent directories, each checked against its manifest)."""
    if args.models != parser.get_default("models") and not Path(args.models).is_dir():
        parser.error(f"--models {args.models!r} is not a directory (it holds the trained agents)")
    for name in args.agents:
        if name not in known_agents:
            parser.error(f"unknown agent {name!r}; known agents: {', '.join(known_agents)}")
    for name in args.scenarios:
        if name not in EVAL_SCENARIOS:
            parser.error(f"unknown scenario {name!r}; known scenarios: {', '.join(EVAL_SCENARIOS)}")
    for option in ("agents", "scenarios", "starts", "seeds"):
        try:
            distinct(f"--{option}", getattr(args, option))
        except ValueError as exc:
            parser.error(str(exc))
    _check_battery_args(parser, args, root)
    args.partial = partial_selection(parser, args)
    committed = root / "results" / "robustness" if args.battery else root / "results"
    args.into_results = Path(args.out).resolve() == committed.resolve()
    if full_set and args.partial and args.into_results:
        parser.error(
            f"with {' '.join(args.partial)} the run writes part of the result set, which would replace "
            f"{committed.relative_to(root)}/ (the full set the docs are built from): give it its own --out DIR"
        )
    problem = report.output_problem(Path(args.out))
    if problem:
        parser.error(f"--out {args.out!r}: {problem}")
    args.rl_agents = {name: paths for name, paths in rl_agents.items() if name in args.agents}
    for paths in args.rl_agents.values():
        for path in paths:
            try:  # the manifest and every file's sha256 (SB3's zip's structure with --trust-pickle)
                check_agent(path, args.trust_pickle)
            except (ValueError, OSError) as exc:
                parser.error(str(exc))


def _check_battery_args(parser: argparse.ArgumentParser, args, root: Path) -> None:
    """The battery's options checked: ``--quick`` and ``--axes`` need ``--battery``, which takes no
    ``--scenarios``; neither job may write into the other's committed set."""
    if not args.battery:
        given = [
            flag
            for flag, name in (("--quick", "quick"), ("--axes", "axes"), ("--references", "references"))
            if getattr(args, name) != parser.get_default(name)
        ]
        if given:
            parser.error(f"{' '.join(given)} needs --battery")
        if Path(args.out).resolve() == (root / "results" / "robustness").resolve():
            parser.error("--out results/robustness is the robustness battery's set (--battery): the main job writes results/")
        return
    if args.scenarios != parser.get_default("scenarios"):
        parser.error("--battery runs the held-out references on paper-disturbed: --scenarios is the main job's")
    try:
        distinct("--axes", args.axes)
        axes_named(args.axes)
    except ValueError as exc:
        parser.error(str(exc))
    if Path(args.out).resolve() == (root / "results").resolve():
        parser.error("--battery writes results/robustness/ (or its --out DIR), never results/: that is the main job's set")


def parse_args(argv, root: Path, prog: str, full_set: bool = False):
    """The run's arguments, every one checked before any work: a bad one is a usage error (exit 2) naming
    the value and what is allowed, without a traceback. With ``full_set`` (the checkout's main job, whose
    ``results/`` the docs are built from), a partial selection must name its own ``--out``."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--models", default=str(root / "agents" / "models"))
    pre.add_argument("--battery", action="store_true")
    pre.add_argument("--quick", action="store_true")
    known = pre.parse_known_args(argv)[0]
    models = known.models
    try:
        rl_agents = saved_rl_agents(models)
    except (ValueError, OSError) as exc:  # a corrupt metadata.json under --models
        argparse.ArgumentParser(prog=prog).error(f"--models {models}: {exc}")
    known_agents = agent_registry.names() + list(rl_agents)
    parser = _build_parser(root, prog, rl_agents, known_agents, known.battery, known.quick)
    args = parser.parse_args(argv)
    _check_args(parser, args, root, rl_agents, known_agents, full_set)
    return args


#: the options that choose what the result set holds (``--workers`` and ``--ray`` only choose where it runs)
SELECTION = ("agents", "scenarios", "starts", "seeds", "models", "no_figures")
#: the same for the battery: ``--quick`` is a smaller set, ``--axes`` a part of it
BATTERY_SELECTION = ("agents", "starts", "seeds", "models", "no_figures", "quick", "axes", "references")


def partial_selection(parser: argparse.ArgumentParser, args) -> list[str]:
    """The options of :data:`SELECTION` (:data:`BATTERY_SELECTION` with ``--battery``) that differ from their
    defaults, as flags (``--agents``...): a run with any of them writes only part of the result set."""
    selection = BATTERY_SELECTION if getattr(args, "battery", False) else SELECTION
    return [f"--{name.replace('_', '-')}" for name in selection if getattr(args, name) != parser.get_default(name)]


def pure_rl_labels(rl_agents: dict) -> list[str]:
    """The RL labels whose agents act alone (no residual on a classical base): the animation shows the
    best of them, since a residual's tracking is mostly its base's."""
    from sarf_gym.rl.sb3_agent import load_metadata

    return [name for name, paths in rl_agents.items() if not load_metadata(paths[0]).get("residual")]


def output_files(rows, kept, args, provenance: str) -> dict[str, bytes]:
    """Every file of the result set, by path relative to the output directory. All but the two cheapest
    are jobs run in ``args.workers`` processes, the longest first: the statistics (a bootstrap), then the
    figures, Table 2 (with the tracker's episode) and the summary."""
    files = {"metrics.csv": report.metrics_csv(rows).encode()}
    gains = report.gains_file(rows, provenance)
    if gains is not None:
        files["gains.md"] = gains.encode()
    jobs = [(report.rl_statistics_files, (rows, args.agents, list(args.rl_agents), args.models, provenance, not args.no_figures))]
    if not args.no_figures:
        jobs += report.figure_jobs(
            kept, rows, args.agents, args.scenarios, args.starts, list(args.rl_agents), pure_rl_labels(args.rl_agents)
        )
    tracker = "rbf-fuzzy-vsc" in args.agents and "paper-disturbed" in args.scenarios and "reference" in args.starts
    jobs += [
        (report.table2_files, (report.table2_inputs(kept), provenance, "paper-disturbed" if tracker else None)),
        (report.summary_file, (rows, args.agents, args.scenarios, args.starts, args.seeds, provenance)),
    ]
    files.update(report.run_jobs(jobs, args.workers))
    return files


def main(argv=None, *, root: Path | str | None = None, prog: str = "sarf-evaluate", full_set: bool = False) -> int:
    """Run the benchmark. ``root`` is where ``agents/models`` and ``results`` are by default (the current
    directory for the installed command, the checkout for ``python baselines/evaluate.py``). With
    ``full_set`` (the checkout's main job: the docs are built from the full set in ``results/``), a partial
    selection must be written elsewhere (``--out``)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    root = Path.cwd() if root is None else Path(root)
    args = parse_args(argv, root, prog, full_set)
    commit, dirty = git_commit(root)  # before the run: the code that runs, not what HEAD is by its end
    provenance = report.provenance_line(" ".join([prog, *argv]), commit, dirty)
    if args.battery:
        return battery_main(args, provenance)
    started = time.perf_counter()
    jobs = episodes(args.agents, args.scenarios, args.starts, args.seeds, args.rl_agents, args.trust_pickle)
    rows, kept = run_episodes(jobs, args.seeds[0], workers=args.workers, runner=_runner(args))
    rows = with_act_times(rows, args)
    episodes_done = time.perf_counter()
    files = output_files(rows, kept, args, provenance)
    report.write_outputs(Path(args.out), files)
    done = time.perf_counter()
    print(
        f"wrote {len(files)} files to {args.out} in {done - started:.0f} s ({len(jobs)} episodes in "
        f"{episodes_done - started:.0f} s, then the files in {done - episodes_done:.0f} s)"
    )
    return 0


def with_act_times(rows: list[tuple], args) -> list[tuple]:
    """``rows`` with every agent's ``compute_time_per_step_us`` its single-step ``act`` replayed apart
    (:func:`~sarf_gym.evaluation.act_timing.act_times`), the same value on each of its rows."""
    from sarf_gym.evaluation.act_timing import act_times

    agents = [(name, str(args.rl_agents[name][0]) if name in args.rl_agents else None) for name in args.agents]
    seconds = act_times(
        agents, check=False, trust_pickle=args.trust_pickle
    )  # a user's agent need not replay its episode bit for bit
    return [(*row[:6], 1e6 * seconds[row[0]], row[7]) if row[5] == TIMING_METRIC else row for row in rows]


def _runner(args):
    """The Ray runner of ``--ray`` (None: the episodes run in ``--workers`` processes)."""
    if args.ray is None:
        return None
    from sarf_gym.rl.cluster import ray_runner

    def runner(tasks):
        return ray_runner(tasks, args.ray, num_cpus=args.workers)

    return runner


def _size_name(args) -> str:
    return "Quick size" if args.quick else "A partial run" if args.partial else "Default size"


def battery_main(args, provenance: str) -> int:
    """``--battery``: the robustness battery's episodes, then its set written to ``--out`` (results/robustness/)."""
    from sarf_gym.reporting.robustness import battery_files

    started = time.perf_counter()
    axes = axes_named(args.axes)
    references = battery_size(args.quick).references if args.references is None else args.references
    jobs = battery_episodes(args.agents, args.rl_agents, axes, references, args.starts, args.seeds, args.trust_pickle)
    rows = run_battery(jobs, workers=args.workers, runner=_runner(args))
    episodes_done = time.perf_counter()
    groups = {
        "classical": [a for a in args.agents if a not in args.rl_agents],
        "RL": [a for a in args.agents if a in args.rl_agents],
    }
    runs = sum(len(args.rl_agents.get(agent, [None])) for agent in args.agents)
    described = (
        f"{_size_name(args)}: {len(jobs)} episodes, {len(args.agents)} agents ({runs} runs), "
        f"{len(axes)} axes, {references} held-out reference(s) of seed(s) {', '.join(map(str, args.seeds))}, "
        f"starts {', '.join(args.starts)}"
    )
    files = battery_files(rows, axes, groups, provenance, described, not args.no_figures, args.workers)
    report.write_outputs(Path(args.out), files)
    done = time.perf_counter()
    print(
        f"wrote {len(files)} files to {args.out} in {done - started:.0f} s ({len(jobs)} episodes in "
        f"{episodes_done - started:.0f} s, then the files in {done - episodes_done:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
